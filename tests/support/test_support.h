// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Shared helpers for the test suites: where the real footage is, and
// synthetic images with known motion.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace timeslice::test {

/// Folder with the evaluation data sets (TIMESLICE_DATA), or empty if absent.
inline std::filesystem::path dataDir()
{
	const char *env = std::getenv("TIMESLICE_DATA");
	if (!env || !*env)
		return {};
	std::filesystem::path dir(env);
	return std::filesystem::is_directory(dir) ? dir : std::filesystem::path {};
}

/// Exit code and output of a shell command.
struct ShellRun {
	int exitCode = -1; ///< -1 if it could not run or did not exit normally.
	std::string output;
};

/// Runs \p command through the shell and collects its stdout, and its
/// stderr too unless \p stdoutOnly (then stderr is discarded).
inline ShellRun runShell(const std::string &command, bool stdoutOnly = false)
{
	ShellRun run;
	FILE *pipe = popen((command + (stdoutOnly ? " 2>/dev/null" : " 2>&1")).c_str(), "r");
	if (!pipe)
		return run;
	char buf[4096];
	std::size_t n;
	while ((n = std::fread(buf, 1, sizeof(buf), pipe)) > 0)
		run.output.append(buf, n);
	const int status = pclose(pipe);
	run.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
	return run;
}

/// A program built beside the timeslice CLI (TIMESLICE_BIN, set by ctest).
inline std::filesystem::path builtProgram(const std::string &name = "timeslice")
{
	const char *bin = std::getenv("TIMESLICE_BIN");
	return std::filesystem::path(bin ? bin : ".") / name;
}

/// Debian opencv-doc's sample data, or empty if not installed.
inline std::filesystem::path opencvSamples()
{
	std::filesystem::path dir("/usr/share/doc/opencv-doc/examples/data");
	return std::filesystem::exists(dir / "rubberwhale1.png") ? dir : std::filesystem::path {};
}

/// A colourful textured image with sharp-edged shapes: smooth random colour
/// noise plus filled rectangles and circles. Deterministic for a seed.
inline cv::Mat texturedImage(cv::Size size, unsigned seed, int shapes = 12)
{
	cv::RNG rng(seed);
	cv::Mat noise(size.height / 8 + 2, size.width / 8 + 2, CV_8UC3);
	rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(40), cv::Scalar::all(215));
	cv::Mat image;
	cv::resize(noise, image, size, 0, 0, cv::INTER_CUBIC);
	for (int i = 0; i < shapes; ++i) {
		cv::Scalar colour(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
		cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
		int r = rng.uniform(size.width / 30 + 3, size.width / 8 + 6);
		if (i % 2)
			cv::circle(image, c, r, colour, cv::FILLED, cv::LINE_8);
		else
			cv::rectangle(image, c - cv::Point(r, r / 2), c + cv::Point(r, r / 2),
			              colour, cv::FILLED, cv::LINE_8);
	}
	return image;
}

/// Samples \p image at p + flow(p) (bilinear, border replicated): if flow is
/// the field from the result R to the image I, then R(p) = I(p + flow(p)).
inline cv::Mat sampleAlong(const cv::Mat &image, const cv::Mat &flow)
{
	cv::Mat map(flow.size(), CV_32FC2);
	for (int y = 0; y < flow.rows; ++y)
		for (int x = 0; x < flow.cols; ++x) {
			cv::Vec2f d = flow.at<cv::Vec2f>(y, x);
			map.at<cv::Vec2f>(y, x) = cv::Vec2f(x + d[0], y + d[1]);
		}
	cv::Mat out;
	cv::remap(image, out, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
	return out;
}

/// A smooth random field (amplitude pixels) plus rectangles moving rigidly:
/// the kind of field the solver produces, with motion discontinuities.
inline cv::Mat realisticField(cv::Size size, unsigned seed, float amplitude)
{
	cv::RNG rng(seed);
	cv::Mat coarse(size.height / 60 + 2, size.width / 60 + 2, CV_32FC2);
	rng.fill(coarse, cv::RNG::UNIFORM, cv::Scalar::all(-amplitude), cv::Scalar::all(amplitude));
	cv::Mat field;
	cv::resize(coarse, field, size, 0, 0, cv::INTER_CUBIC);
	for (int i = 0; i < 3; ++i) {
		const cv::Point corner(rng.uniform(0, size.width * 3 / 4),
		                       rng.uniform(0, size.height * 3 / 4));
		const cv::Size extent(size.width / 5, size.height / 5);
		const cv::Scalar motion(rng.uniform(-3.0f * amplitude, 3.0f * amplitude),
		                        rng.uniform(-3.0f * amplitude, 3.0f * amplitude));
		field(cv::Rect(corner, extent) & cv::Rect(cv::Point(0, 0), size)).setTo(motion);
	}
	return field;
}

/// A constant field.
inline cv::Mat constantField(cv::Size size, float u, float v)
{
	return cv::Mat(size, CV_32FC2, cv::Scalar(u, v));
}

/// A test fixture with a fresh, empty scratch folder per test (named after
/// the suite, the test and the process), removed afterwards.
class ScratchDirTest : public ::testing::Test
{
protected:
	void SetUp() override
	{
		const auto *info = ::testing::UnitTest::GetInstance()->current_test_info();
		dir_ = std::filesystem::temp_directory_path() /
		       ("timeslice_" + std::string(info->test_suite_name()) + "_" +
		        std::to_string(::getpid()) + "_" + info->name());
		std::filesystem::remove_all(dir_);
		std::filesystem::create_directories(dir_);
	}
	void TearDown() override { std::filesystem::remove_all(dir_); }

	/// Names of the files now in the scratch folder.
	std::vector<std::string> listing() const
	{
		std::vector<std::string> names;
		for (const auto &entry : std::filesystem::directory_iterator(dir_))
			names.push_back(entry.path().filename().string());
		return names;
	}

	std::filesystem::path dir_;
};

} // namespace timeslice::test
