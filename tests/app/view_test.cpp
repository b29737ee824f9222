// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice-view, the GLFW real-time viewer, run under Xvfb as a script
// would: --sweep draws frames from the first image to the last and quits.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_support.h"

namespace fs = std::filesystem;

namespace {

using timeslice::test::runShell;
using timeslice::test::ShellRun;

class View : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		viewer_ = timeslice::test::builtProgram("timeslice-view");
		if (!fs::exists(viewer_))
			GTEST_SKIP() << "timeslice-view not built (GLFW 3.3 missing)";
		if (runShell("command -v xvfb-run").exitCode != 0)
			GTEST_SKIP() << "xvfb-run not installed: no X server for the GLFW window";
		a_ = (dir_ / "a.png").string();
		b_ = (dir_ / "b.png").string();
		const cv::Mat a = timeslice::test::texturedImage(cv::Size(96, 72), 7);
		cv::imwrite(a_, a);
		cv::imwrite(b_, timeslice::test::sampleAlong(
		                        a, timeslice::test::constantField(a.size(), 3.0f, -1.0f)));
	}

	ShellRun view(const std::string &args)
	{
		return runShell("xvfb-run -a " + viewer_.string() + " " + args);
	}

	fs::path viewer_;
	std::string a_, b_;
};

} // namespace

TEST_F(View, SweepEndsOnTheLastImage)
{
	const std::string shot = (dir_ / "last.png").string();
	const ShellRun run =
	        view(a_ + " " + b_ + " --preset flow --renderer gl --sweep 6 --screenshot " + shot);
	ASSERT_EQ(run.exitCode, 0) << run.output;
	EXPECT_NE(run.output.find("6 frames drawn"), std::string::npos) << run.output;
	// The last frame of the sweep has all the weight on b, unmoved: b itself.
	const cv::Mat last = cv::imread(shot);
	ASSERT_FALSE(last.empty()) << run.output;
	EXPECT_EQ(cv::norm(last, cv::imread(b_), cv::NORM_INF), 0.0);
}

TEST_F(View, CpuRendererSweepAlsoEndsOnTheLastImage)
{
	const std::string shot = (dir_ / "last_cpu.png").string();
	const ShellRun run = view(a_ + " " + b_ +
	                          " --preset flow --renderer cpu --sweep 4 --screenshot " + shot);
	ASSERT_EQ(run.exitCode, 0) << run.output;
	EXPECT_NE(run.output.find("CPU reference renderer"), std::string::npos) << run.output;
	const cv::Mat last = cv::imread(shot);
	ASSERT_FALSE(last.empty()) << run.output;
	EXPECT_EQ(cv::norm(last, cv::imread(b_), cv::NORM_INF), 0.0);
}

TEST_F(View, BadInputIsNamed)
{
	ShellRun run = view(a_ + " --sweep 2");
	EXPECT_NE(run.exitCode, 0);
	const std::string small = (dir_ / "small.png").string();
	cv::imwrite(small, timeslice::test::texturedImage(cv::Size(40, 30), 1));
	run = view(a_ + " " + small + " --sweep 2");
	EXPECT_NE(run.exitCode, 0);
	EXPECT_NE(run.output.find("small.png"), std::string::npos) << run.output;
	run = view(a_ + " " + (dir_ / "missing.png").string() + " --sweep 2");
	EXPECT_NE(run.exitCode, 0);
	EXPECT_NE(run.output.find("missing.png"), std::string::npos) << run.output;
}

// A take's lattice: the sweep along the rig at one time ends on the last
// camera, where the view is the one `timeslice lattice render` gives there.
TEST_F(View, TakeSweepEndsOnTheLatticeViewOfTheLastCamera)
{
	const fs::path rig = dir_ / "rig.yaml";
	std::ofstream(rig) << "version: 1\nname: view-test\nrecording: { min_free_mb: 16 }\n"
	                      "defaults: { backend: virtual, format: bgr8, size: [128, 72], "
	                      "rate: 25, options: { seed: 11, objects: 3, step_deg: 4, paced: "
	                      "false } }\ncameras:\n"
	                      "  - { id: cam0, position: 0, options: { start_offset_ms: 0 } }\n"
	                      "  - { id: cam1, position: 1, options: { start_offset_ms: 17 } }\n"
	                      "  - { id: cam2, position: 2, options: { start_offset_ms: 9 } }\n";
	const std::string timeslice = timeslice::test::builtProgram().string();
	const ShellRun recorded =
	        runShell(timeslice + " record " + rig.string() +
	                 " --duration 30 --max-frames 5 --out " + dir_.string() + " --take t");
	ASSERT_EQ(recorded.exitCode, 0) << recorded.output;
	const fs::path take = dir_ / "t";
	const std::string shot = (dir_ / "sweep.png").string();
	const ShellRun run = view(take.string() +
	                          " --time 0.09 --preset flow --renderer cpu "
	                          "--sweep 5 --screenshot " +
	                          shot);
	ASSERT_EQ(run.exitCode, 0) << run.output;
	EXPECT_NE(run.output.find("5 frames drawn"), std::string::npos) << run.output;
	EXPECT_NE(run.output.find("3 cameras"), std::string::npos) << run.output;
	const std::string reference = (dir_ / "reference.png").string();
	const ShellRun rendered =
	        runShell(timeslice + " lattice render " + take.string() +
	                 " --s 2 --t 0.09 --preset flow --renderer cpu -q -o " + reference);
	ASSERT_EQ(rendered.exitCode, 0) << rendered.output;
	const cv::Mat last = cv::imread(shot), expected = cv::imread(reference);
	ASSERT_FALSE(last.empty());
	ASSERT_FALSE(expected.empty());
	EXPECT_EQ(cv::norm(last, expected, cv::NORM_INF), 0.0);

	// A camera the take lacks is named.
	const ShellRun excluded = view(take.string() + " --exclude cam9 --sweep 2");
	EXPECT_NE(excluded.exitCode, 0);
	EXPECT_NE(excluded.output.find("cam9"), std::string::npos) << excluded.output;
}
