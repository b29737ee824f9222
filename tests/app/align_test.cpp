// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// `timeslice align` on recorded takes: a virtual 8-camera rig at 25 fps
// with random start offsets and a flash is aligned by the flash to a tenth
// of a frame; offsets set by hand and camera orders are stored; a take
// without sound says so.
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using timeslice::test::ShellRun;

ShellRun run(const std::string &args, bool stdoutOnly = false)
{
	return timeslice::test::runShell(timeslice::test::builtProgram().string() + " " + args,
	                                 stdoutOnly);
}

json parse(const ShellRun &r)
{
	try {
		return json::parse(r.output);
	} catch (const std::exception &e) {
		ADD_FAILURE() << "not JSON: " << e.what() << "\n" << r.output;
		return json::object();
	}
}

class Align : public timeslice::test::ScratchDirTest
{
protected:
	/// Records 8 virtual cameras at 25 fps, start offsets uniform in 0-40 ms
	/// (drawn with \p seed), a 60 ms flash at 400 ms, 1 s long; returns the
	/// offsets given.
	std::vector<double> recordFlashTake(unsigned seed, const std::string &extra = {})
	{
		std::mt19937 rng(seed);
		std::uniform_real_distribution<double> offset(0.0, 40.0);
		std::vector<double> offsets;
		std::string rig = "version: 1\nname: flash\nrecording: { min_free_mb: 16 }\n"
		                  "defaults: { backend: virtual, format: bgr8, size: [160, 96], "
		                  "rate: 25" +
		                  extra +
		                  ", options: { seed: 5, objects: 4, paced: false, flash: \"400\", "
		                  "flash_ms: 60 } }\ncameras:\n";
		for (int c = 0; c < 8; ++c) {
			offsets.push_back(offset(rng));
			rig += "  - { id: cam" + std::to_string(c) +
			       ", position: " + std::to_string(c) +
			       ", options: { start_offset_ms: " + std::to_string(offsets.back()) +
			       " } }\n";
		}
		std::ofstream(dir_ / "rig.yaml") << rig;
		const ShellRun r =
		        run("record " + (dir_ / "rig.yaml").string() +
		            " --duration 30 --max-frames 25 --out " + dir_.string() + " --take t");
		EXPECT_EQ(r.exitCode, 0) << r.output;
		return offsets;
	}
	fs::path take() const { return dir_ / "t"; }
};

} // namespace

TEST_F(Align, VisualAlignmentRecoversRandomOffsetsWithinATenthOfAFrame)
{
	for (unsigned seed : { 1u, 2u }) {
		fs::remove_all(take());
		const std::vector<double> offsets = recordFlashTake(seed);
		const ShellRun r =
		        run("align " + take().string() + " --method visual --json", true);
		ASSERT_EQ(r.exitCode, 0) << r.output;
		const json j = parse(r);
		EXPECT_EQ(j["method"], "visual");
		ASSERT_EQ(j["cameras"].size(), 8u);
		// The common clock starts with the earliest camera.
		const double earliest = *std::min_element(offsets.begin(), offsets.end());
		double worst = 0;
		for (std::size_t c = 0; c < 8; ++c) {
			const json &cam = j["cameras"][c];
			EXPECT_EQ(cam["method"], "visual");
			const double error =
			        cam["offset_ms"].get<double>() - (offsets[c] - earliest);
			worst = std::max(worst, std::abs(error));
			EXPECT_LT(std::abs(error), 4.0) << "seed " << seed << " camera " << c;
		}
		std::printf("seed %u: largest visual offset error %.2f ms\n", seed, worst);
		// Stored in the take, and what the lattice uses.
		ASSERT_TRUE(fs::exists(take() / "alignment.json"));
		const json info = parse(run("lattice info " + take().string() + " --json", true));
		EXPECT_EQ(info["cameras"][3]["method"], "visual");
		EXPECT_DOUBLE_EQ(info["cameras"][3]["offset_ms"].get<double>(),
		                 j["cameras"][3]["offset_ms"].get<double>());
	}
}

TEST_F(Align, HalfOpenShutterStillPinsTheFlash)
{
	// 20 ms exposures at 25 fps: edges of the flash may fall between
	// exposures; its duration, shared by all cameras, pins them.
	const std::vector<double> offsets = recordFlashTake(3, ", exposure_us: 20000");
	const ShellRun r = run("align " + take().string() + " --method visual --json", true);
	ASSERT_EQ(r.exitCode, 0) << r.output;
	const json j = parse(r);
	const double earliest = *std::min_element(offsets.begin(), offsets.end());
	for (std::size_t c = 0; c < 8; ++c)
		EXPECT_LT(std::abs(j["cameras"][c]["offset_ms"].get<double>() -
		                   (offsets[c] - earliest)),
		          4.0)
		        << "camera " << c;
}

TEST_F(Align, ManualOffsetsOrdersAndMissingSound)
{
	recordFlashTake(4);
	// The recorded timestamps are the default.
	json info = parse(run("lattice info " + take().string() + " --json", true));
	EXPECT_EQ(info["cameras"][0]["method"], "timestamps");

	ShellRun r = run("align " + take().string() + " --set cam2=12.5");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	info = parse(run("lattice info " + take().string() + " --json", true));
	EXPECT_EQ(info["cameras"][2]["method"], "manual");
	EXPECT_DOUBLE_EQ(info["cameras"][2]["offset_ms"].get<double>(), 12.5);
	EXPECT_EQ(info["cameras"][1]["method"], "timestamps"); // The others are kept.

	// A given order places the cameras.
	r = run("align " + take().string() +
	                " --order cam7,cam6,cam5,cam4,cam3,cam2,cam1,cam0 --json",
	        true);
	ASSERT_EQ(r.exitCode, 0) << r.output;
	info = parse(run("lattice info " + take().string() + " --json", true));
	EXPECT_EQ(info["cameras"][0]["id"], "cam7");
	EXPECT_EQ(info["cameras"][7]["id"], "cam0");
	r = run("align " + take().string() + " --order cam0,cam1");
	EXPECT_NE(r.exitCode, 0);
	EXPECT_NE(r.output.find("cam2"), std::string::npos) << r.output;

	// Virtual cameras have no sound: a clear refusal, nothing changed.
	const std::string before = [&] {
		std::ifstream in(take() / "alignment.json");
		return std::string(std::istreambuf_iterator<char>(in), {});
	}();
	r = run("align " + take().string() + " --method audio");
	EXPECT_NE(r.exitCode, 0);
	EXPECT_NE(r.output.find("no usable audio"), std::string::npos) << r.output;
	std::ifstream in(take() / "alignment.json");
	EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), before);

	// auto falls back to the flash and says why.
	r = run("align " + take().string() + " --json", true);
	ASSERT_EQ(r.exitCode, 0) << r.output;
	EXPECT_EQ(parse(r)["method"], "visual");
	EXPECT_NE(parse(r)["notes"][0].get<std::string>().find("no usable audio"),
	          std::string::npos);

	for (const char *bad :
	     { "--set cam9=3", "--set cam1", "--set cam1=abc", "--reference zz" }) {
		r = run("align " + take().string() + " " + bad);
		EXPECT_NE(r.exitCode, 0) << bad;
	}
}
