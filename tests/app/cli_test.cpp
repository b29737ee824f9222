// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The timeslice command line, run as a user would: exit codes, messages
// that name the file at fault, and no output left behind on failure.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_support.h"
#include "timeslice/core/field_io.h"

namespace fs = std::filesystem;

namespace {

using CliRun = timeslice::test::ShellRun;

/// Runs timeslice with \p args; \p environment (e.g. "NAME=value ") is
/// prefixed to the shell command. stdout and stderr together.
CliRun runTimeslice(const std::string &args, const std::string &environment = {})
{
	return timeslice::test::runShell(environment + timeslice::test::builtProgram().string() +
	                                 " " + args);
}

class Cli : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		a_ = path("a.png");
		b_ = path("b.png");
		const cv::Mat a = timeslice::test::texturedImage(cv::Size(96, 72), 5);
		cv::imwrite(a_, a);
		cv::imwrite(b_, timeslice::test::sampleAlong(
		                        a, timeslice::test::constantField(a.size(), -2.0f, 1.0f)));
	}
	std::string path(const std::string &name) const { return (dir_ / name).string(); }

	/// A failing run: non-zero exit, the message names \p culprit, no output.
	void expectFailure(const std::string &args, const std::string &culprit,
	                   const std::string &output)
	{
		const CliRun run = runTimeslice(args);
		EXPECT_NE(run.exitCode, 0) << run.output;
		EXPECT_NE(run.output.find(culprit), std::string::npos) << run.output;
		EXPECT_FALSE(fs::exists(output)) << output << " was left behind";
	}

	std::string a_, b_;
};

} // namespace

TEST_F(Cli, HelpTeachesEveryCommand)
{
	for (const char *cmd : { "--help", "field --help", "interpolate --help", "eval --help" }) {
		const CliRun run = runTimeslice(cmd);
		EXPECT_EQ(run.exitCode, 0) << cmd;
		EXPECT_NE(run.output.find("--"), std::string::npos) << cmd;
	}
	EXPECT_NE(runTimeslice("field --help").output.find("--preset"), std::string::npos);
}

TEST_F(Cli, OptionsAreListedAndSettable)
{
	const CliRun list = runTimeslice("options --preset perceptual");
	EXPECT_EQ(list.exitCode, 0) << list.output;
	EXPECT_NE(list.output.find("matching.occlusionCost = "), std::string::npos) << list.output;
	const std::string out = path("o.flo");
	const CliRun ok = runTimeslice("field " + a_ + " " + b_ + " -o " + out +
	                               " -q --preset perceptual --opt outerIterations=1");
	EXPECT_EQ(ok.exitCode, 0) << ok.output;
	EXPECT_TRUE(fs::exists(out));
	expectFailure("field " + a_ + " " + b_ + " -o " + path("p.flo") + " --opt nosuch=1",
	              "nosuch", path("p.flo"));
	expectFailure("field " + a_ + " " + b_ + " -o " + path("p.flo") +
	                      " --opt outerIterations=x",
	              "outerIterations", path("p.flo"));
}

TEST_F(Cli, FieldWritesAFieldFile)
{
	const std::string out = path("ab.flo");
	const CliRun run = runTimeslice("field " + a_ + " " + b_ + " -o " + out + " --quiet");
	ASSERT_EQ(run.exitCode, 0) << run.output;
	auto field = timeslice::core::readField(out);
	ASSERT_TRUE(field.has_value());
	EXPECT_EQ(field->size(), cv::Size(96, 72));
	const cv::Vec2f centre = field->at<cv::Vec2f>(36, 48);
	EXPECT_NEAR(centre[0], 2.0f, 1.0f);
	EXPECT_NEAR(centre[1], -1.0f, 1.0f);
}

TEST_F(Cli, InterpolateWritesFramesIntoAFolder)
{
	const std::string out = path("frames");
	const CliRun run =
	        runTimeslice("interpolate " + a_ + " " + b_ + " --frames 3 -o " + out + " -q");
	ASSERT_EQ(run.exitCode, 0) << run.output;
	for (int i = 1; i <= 3; ++i) {
		char name[32];
		std::snprintf(name, sizeof(name), "frame_%04d.png", i);
		EXPECT_FALSE(cv::imread((fs::path(out) / name).string()).empty()) << name;
	}
	EXPECT_FALSE(fs::exists(fs::path(out) / "frame_0004.png"));
}

TEST_F(Cli, GlAndCpuRenderersAgreeAndGlFallsBackToCpu)
{
	const std::string gl = path("gl.png"), cpu = path("cpu.png"), fallback = path("fb.png");
	const std::string common = "interpolate " + a_ + " " + b_ + " --t 0.4 --preset flow ";
	const CliRun glRun = runTimeslice(common + "--renderer gl -o " + gl);
	ASSERT_EQ(glRun.exitCode, 0) << glRun.output;
	ASSERT_EQ(runTimeslice(common + "--renderer cpu -q -o " + cpu).exitCode, 0);
	const cv::Mat glImage = cv::imread(gl), cpuImage = cv::imread(cpu);
	ASSERT_FALSE(glImage.empty());
	ASSERT_FALSE(cpuImage.empty());
	if (glRun.output.find("using the CPU renderer") == std::string::npos) {
		EXPECT_LE(cv::norm(glImage, cpuImage, cv::NORM_INF), 2.0) << glRun.output;
	}

	// Without any EGL vendor library no GL context can be made: the CLI says
	// so once and renders on the CPU, giving the CPU's image.
	const CliRun run = runTimeslice(common + "-q -o " + fallback,
	                                "__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent ");
	ASSERT_EQ(run.exitCode, 0) << run.output;
	const auto first = run.output.find("using the CPU renderer");
	ASSERT_NE(first, std::string::npos) << run.output;
	EXPECT_EQ(run.output.find("using the CPU renderer", first + 1), std::string::npos);
	EXPECT_EQ(cv::norm(cv::imread(fallback), cpuImage, cv::NORM_INF), 0.0);

	expectFailure(common + "--renderer vulkan -o " + path("v.png"), "--renderer",
	              path("v.png"));
}

TEST_F(Cli, MissingInputIsNamed)
{
	expectFailure("interpolate " + path("nope.png") + " " + b_ + " -o " + path("o.png"),
	              "nope.png", path("o.png"));
}

TEST_F(Cli, EmptyTruncatedAndNonImageFilesAreNamed)
{
	std::ofstream(path("empty.png")).close();
	std::ofstream(path("text.png")) << "this is not an image\n";
	{
		std::ifstream in(a_, std::ios::binary);
		std::string bytes((std::istreambuf_iterator<char>(in)), {});
		std::ofstream(path("cut.png"), std::ios::binary)
		        << bytes.substr(0, bytes.size() / 2);
	}
	for (const char *bad : { "empty.png", "text.png", "cut.png" })
		expectFailure("field " + a_ + " " + path(bad) + " -o " + path("o.flo"), bad,
		              path("o.flo"));
}

TEST_F(Cli, DifferentSizesAndTinyImagesAreRejected)
{
	cv::imwrite(path("small.png"), timeslice::test::texturedImage(cv::Size(50, 40), 2));
	expectFailure("interpolate " + a_ + " " + path("small.png") + " -o " + path("o.png"),
	              "small.png", path("o.png"));
	cv::imwrite(path("dot.png"), cv::Mat(1, 1, CV_8UC3, cv::Scalar(1, 2, 3)));
	expectFailure("field " + path("dot.png") + " " + path("dot.png") + " -o " + path("o.flo"),
	              "dot.png", path("o.flo"));
}

TEST_F(Cli, BadOutputAndOptionsAreRejected)
{
	expectFailure("field " + a_ + " " + b_ + " -o " + path("o.txt"), "o.txt", path("o.txt"));
	expectFailure("interpolate " + a_ + " " + b_ + " --t 1.5 -o " + path("o.png"), "--t",
	              path("o.png"));
	expectFailure("field " + a_ + " " + b_ + " --preset fast -o " + path("o.flo"), "fast",
	              path("o.flo"));
}

TEST_F(Cli, UniformImagesGiveAZeroField)
{
	cv::imwrite(path("u1.png"), cv::Mat(40, 50, CV_8UC3, cv::Scalar(9, 99, 199)));
	cv::imwrite(path("u2.png"), cv::Mat(40, 50, CV_8UC3, cv::Scalar(10, 98, 200)));
	const std::string out = path("u.exr");
	const CliRun run = runTimeslice("field " + path("u1.png") + " " + path("u2.png") + " -o " +
	                                out + " -q --preset perceptual");
	ASSERT_EQ(run.exitCode, 0) << run.output;
	auto field = timeslice::core::readField(out);
	ASSERT_TRUE(field.has_value());
	EXPECT_LT(cv::norm(*field, cv::NORM_INF), 1e-3);
}

/// A ring of eight views with a capture gap and a retake from the other
/// hemisphere, as the temple ring has: eval rebuilds only the views that
/// lie halfway between their key views, says how many it skipped, keeps
/// them all with --uneven-views, and names the line of a bad angles file.
TEST_F(Cli, EvalKeepsOnlyRingViewsHalfwayBetweenTheirKeys)
{
	const fs::path ring = dir_ / "data" / "templering";
	fs::create_directories(ring);
	const cv::Mat base = timeslice::test::texturedImage(cv::Size(48, 36), 3);
	const double longitude[8] = { 0, 10, 20, 30, 40, 90, 100, 100 };
	std::ofstream angles(ring / "templeR_ang.txt");
	for (int k = 1; k <= 8; ++k) {
		char name[32];
		std::snprintf(name, sizeof(name), "templeR%04d.png", k);
		cv::imwrite(
		        (ring / name).string(),
		        timeslice::test::sampleAlong(
		                base, timeslice::test::constantField(base.size(), 0.5f * k, 0.0f)));
		angles << (k == 8 ? "80" : "-80") << ' ' << longitude[k - 1] << ' ' << name << '\n';
	}
	angles.close();
	const std::string common = "eval " + (dir_ / "data").string() +
	                           " --sets templering-1 --methods blend -q --csv ";

	auto csvCases = [](const std::string &file) {
		std::ifstream in(file);
		std::string line, cases;
		std::getline(in, line); // header
		while (std::getline(in, line))
			cases += line.substr(line.find(',') + 1, 15) + " ";
		return cases;
	};
	const CliRun even = runTimeslice(common + path("even.csv"));
	ASSERT_EQ(even.exitCode, 0) << even.output;
	EXPECT_EQ(csvCases(path("even.csv")), "templeR0002.png templeR0003.png templeR0004.png ");
	EXPECT_NE(even.output.find("3 of 6 held-out views skipped"), std::string::npos)
	        << even.output;
	EXPECT_NE(even.output.find("usual step 10.00 degrees"), std::string::npos) << even.output;

	const CliRun all = runTimeslice(common + path("all.csv") + " --uneven-views");
	ASSERT_EQ(all.exitCode, 0) << all.output;
	EXPECT_EQ(csvCases(path("all.csv")), "templeR0002.png templeR0003.png templeR0004.png "
	                                     "templeR0005.png templeR0006.png templeR0007.png ");
	EXPECT_EQ(all.output.find("skipped"), std::string::npos) << all.output;

	std::ofstream(ring / "templeR_ang.txt")
	        << "-80 0 templeR0001.png\n\n-80 ten templeR0002.png\n";
	const CliRun bad = runTimeslice(common + path("bad.csv"));
	EXPECT_NE(bad.exitCode, 0) << bad.output;
	EXPECT_NE(bad.output.find("templeR_ang.txt:3:"), std::string::npos) << bad.output;
	EXPECT_FALSE(fs::exists(path("bad.csv")));
}

namespace {

/// Scores of one eval CSV: "set t method" -> PSNR (dB).
std::map<std::string, double> csvPsnr(const std::string &csv)
{
	std::ifstream in(csv);
	std::string line;
	std::getline(in, line);
	std::map<std::string, double> psnr;
	while (std::getline(in, line)) {
		std::stringstream fields(line);
		std::string set, name, t, method, value;
		std::getline(fields, set, ',');
		std::getline(fields, name, ',');
		std::getline(fields, t, ',');
		std::getline(fields, method, ',');
		std::getline(fields, value, ',');
		psnr[set + " " + t + " " + method] = std::stod(value);
	}
	return psnr;
}

} // namespace

/// The flow peers combine both flows as Super SloMo's linear approximation:
/// on a zoom by 1.2 (where the flow back is not minus the flow forth) the
/// midpoint comes out better than with each side's own flow (-oneway),
/// which lands points up to a pixel off at the frame's edge; each of the
/// four flows rebuilds it far better than a blend.
TEST_F(Cli, EvalFlowPeersCombineBothFlows)
{
	const fs::path triplet = dir_ / "data" / "middlebury-other" / "zoom";
	fs::create_directories(triplet);
	const cv::Mat base = timeslice::test::texturedImage(cv::Size(192, 144), 5, 40);
	const cv::Point2f centre(95.5f, 71.5f);
	// Points move linearly from A to B: q -> centre + scale (q - centre),
	// scale = 1 + 0.2 t, so frame t shows base at centre + (p - centre) / scale.
	auto frame = [&](double t) {
		const float scale = static_cast<float>(1.0 + 0.2 * t);
		cv::Mat field(base.size(), CV_32FC2);
		for (int y = 0; y < field.rows; ++y)
			for (int x = 0; x < field.cols; ++x) {
				const cv::Point2f p(static_cast<float>(x), static_cast<float>(y));
				const cv::Point2f q = centre + (p - centre) * (1.0f / scale);
				field.at<cv::Vec2f>(y, x) = cv::Vec2f(q.x - p.x, q.y - p.y);
			}
		return timeslice::test::sampleAlong(base, field);
	};
	cv::imwrite((triplet / "frame10.png").string(), frame(0.0));
	cv::imwrite((triplet / "frame11.png").string(), frame(1.0));
	cv::imwrite((triplet / "frame10i11.png").string(), frame(0.5));
	const std::string csv = path("flows.csv");
	const CliRun run = runTimeslice("eval " + (dir_ / "data").string() +
	                                " --sets middlebury-other --methods "
	                                "blend,dis,dis-oneway,farneback,deepflow,tvl1 -q --csv " +
	                                csv);
	ASSERT_EQ(run.exitCode, 0) << run.output;
	auto psnr = csvPsnr(csv);
	ASSERT_EQ(psnr.size(), 6u) << run.output;
	const std::string key = "middlebury-other 0.5 ";
	EXPECT_GT(psnr[key + "dis"], psnr[key + "dis-oneway"] + 0.5)
	        << psnr[key + "dis"] << " vs " << psnr[key + "dis-oneway"];
	for (const char *peer : { "dis", "farneback", "deepflow", "tvl1" })
		EXPECT_GT(psnr[key + peer], psnr[key + "blend"] + 3.0)
		        << peer << ": " << psnr[key + peer] << " vs blend " << psnr[key + "blend"];
}

/// The minterpolate peer runs FFmpeg's filter in-process: it rebuilds the
/// midpoint of a textured image moving by (2, 1) pixels far better than a
/// blend, and the held-out frames at 1/3 and 2/3 (from one run) each at
/// their own position.
TEST_F(Cli, EvalRunsTheMinterpolatePeer)
{
	const fs::path triplet = dir_ / "data" / "middlebury-other" / "moving";
	const fs::path selfie = dir_ / "data" / "davis-selfie";
	fs::create_directories(triplet);
	fs::create_directories(selfie);
	const cv::Mat base = timeslice::test::texturedImage(cv::Size(256, 192), 11);
	auto shifted = [&](float k) {
		return timeslice::test::sampleAlong(
		        base, timeslice::test::constantField(base.size(), 2.0f * k, 1.0f * k));
	};
	cv::imwrite((triplet / "frame10.png").string(), shifted(0.0f));
	cv::imwrite((triplet / "frame11.png").string(), shifted(1.0f));
	cv::imwrite((triplet / "frame10i11.png").string(), shifted(0.5f));
	for (int k = 0; k <= 3; ++k) {
		char name[16];
		std::snprintf(name, sizeof(name), "%03d.png", k);
		cv::imwrite((selfie / name).string(), shifted(k / 3.0f));
	}

	if (runTimeslice("eval --help").output.find("tvl1, minterpolate") == std::string::npos) {
		const CliRun refused = runTimeslice("eval " + (dir_ / "data").string() +
		                                    " --methods minterpolate");
		EXPECT_NE(refused.exitCode, 0);
		EXPECT_NE(refused.output.find("libavfilter"), std::string::npos) << refused.output;
		GTEST_SKIP() << "this build has no FFmpeg libavfilter";
	}
	const std::string csv = path("scores.csv");
	const CliRun run = runTimeslice("eval " + (dir_ / "data").string() +
	                                " --sets middlebury-other,davis-selfie-k3"
	                                " --methods blend,minterpolate -q --csv " +
	                                csv);
	ASSERT_EQ(run.exitCode, 0) << run.output;
	auto psnr = csvPsnr(csv);
	ASSERT_EQ(psnr.size(), 6u) << run.output;
	// A whole (2, 1) step between the pair: far better than a blend. A
	// third of it is sub-pixel, where a blend is already close, but a
	// frame from the wrong position (1/3 and 2/3 swapped) would fall
	// several dB below the blend.
	EXPECT_GT(psnr["middlebury-other 0.5 minterpolate"],
	          psnr["middlebury-other 0.5 blend"] + 6.0);
	for (const char *key : { "davis-selfie-k3 0.333333", "davis-selfie-k3 0.666667" }) {
		const std::string k = key;
		EXPECT_GT(psnr[k + " minterpolate"], psnr[k + " blend"] + 0.2) << k;
	}
}
