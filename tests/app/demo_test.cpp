// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// `timeslice demo`, README's main job, at a small size: it records, aligns,
// renders its three clips and a contact sheet, and each clip reads back
// with the frames and rate its shot asks for.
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
	                                         " demo --out " + out.string() +
	                                         " --width 128 --preset flow");
	ASSERT_EQ(r.exitCode, 0) << r.output;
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
