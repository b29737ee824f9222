// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// `timeslice demo`, README's main job, at README's settings but for the
// solver preset (which changes how fields are solved, not the take or its
// alignment): it records, aligns by the flash to within a tenth of a frame
// interval of the rig's true start offsets, renders its three clips and a
// contact sheet, and each clip reads back with the frames and rate its
// shot asks for.
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace fs = std::filesystem;

TEST(Demo, WritesItsClipsAndContactSheet)
{
	const fs::path out =
	        fs::temp_directory_path() / ("timeslice_demo_" + std::to_string(::getpid()));
	fs::remove_all(out);
	// The flow preset keeps the test quick; README's demo uses the default.
	const auto r = timeslice::test::runShell(timeslice::test::builtProgram().string() +
	                                         " demo --out " + out.string() + " --preset flow");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	// The virtual cameras start at known offsets (their first device
	// timestamps); the flash must put them back on one clock to within
	// 4 ms of those (25 fps: a tenth of a frame interval).
	{
		std::ifstream manifestIn(out / "take" / "manifest.json");
		const auto manifest = nlohmann::json::parse(manifestIn);
		std::ifstream alignmentIn(out / "take" / "alignment.json");
		const auto alignment = nlohmann::json::parse(alignmentIn);
		const auto &cameras = manifest["cameras"];
		ASSERT_EQ(alignment["cameras"].size(), cameras.size());
		const double first0 = cameras[0]["first_device_ns"].get<double>();
		for (std::size_t c = 0; c < cameras.size(); ++c) {
			const auto &a = alignment["cameras"][c];
			ASSERT_EQ(a["id"], cameras[c]["id"]);
			EXPECT_EQ(a["method"], "visual") << a["id"];
			const double truth =
			        (cameras[c]["first_device_ns"].get<double>() - first0) * 1e-6;
			EXPECT_NEAR(a["offset_ms"].get<double>(), truth, 4.0) << a["id"];
		}
	}
	for (const char *clip : { "frozen_moment", "time_ramp", "long_exposure" }) {
		const fs::path mp4 = out / (std::string(clip) + ".mp4");
		ASSERT_TRUE(fs::exists(mp4)) << r.output;
		EXPECT_NE(r.output.find(mp4.string()), std::string::npos) << "demo names " << mp4;
		std::ifstream in(out / (std::string(clip) + ".json"));
		const auto shot = nlohmann::json::parse(in);
		// The sidecar records the shot it was rendered from.
		std::ifstream side(out / (std::string(clip) + ".mp4.json"));
		EXPECT_EQ(nlohmann::json::parse(side)["shot"]["frames"], shot["frames"]);
		// Read back by FFmpeg: every frame decoded and counted.
		const auto probe = timeslice::test::runShell(
		        "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
		        "stream=codec_name,width,height,r_frame_rate,nb_read_frames -of json " +
		                mp4.string(),
		        true);
		ASSERT_EQ(probe.exitCode, 0) << probe.output;
		const auto stream = nlohmann::json::parse(probe.output)["streams"][0];
		EXPECT_EQ(stream["codec_name"], "h264");
		EXPECT_EQ(stream["width"], shot["width"]);
		EXPECT_EQ(stream["height"], shot["height"]);
		EXPECT_EQ(stream["r_frame_rate"], "25/1");
		EXPECT_EQ(std::stoi(stream["nb_read_frames"].get<std::string>()),
		          shot["frames"].get<int>());
	}
	EXPECT_TRUE(fs::exists(out / "frozen_moment_sheet.png"));
	EXPECT_TRUE(fs::exists(out / "take" / "alignment.json"));
	// A second run refuses to overwrite.
	const auto again = timeslice::test::runShell(timeslice::test::builtProgram().string() +
	                                             " demo --out " + out.string());
	EXPECT_NE(again.exitCode, 0);
	EXPECT_NE(again.output.find("exists already"), std::string::npos);
	fs::remove_all(out);
}
