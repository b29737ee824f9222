// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take's sound in rendered clips, through the CLI: a file camera whose
// video has a click track (made here by the ffmpeg CLI, the sound starting
// 0.2 s after the picture) is recorded with `timeslice record`, placed 137 ms
// late on the take's clock, and rendered at real-time speed to MP4 (AAC),
// MKV (FLAC) and MOV (PCM); decoded by FFmpeg, every click is within one
// output frame of where its scene time is in the clip. A frozen moment's
// track is silent; --no-audio, --audio and their errors.
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using timeslice::test::ShellRun;

/// Where the clicks are on the camera file's clock (its first video frame
/// at 0), seconds.
const std::vector<double> kClicks = { 0.52, 1.03, 1.61, 2.27 };
/// The clicks camera's offset on the take's clock, seconds.
constexpr double kOffsetS = 0.137;

std::string quoted(const fs::path &p)
{
	// Built up in steps: GCC 12 warns falsely (-Wrestrict) on "'" + s + "'".
	std::string q(1, '\'');
	q.append(p.string());
	q.push_back('\'');
	return q;
}

ShellRun run(const std::string &args, bool stdoutOnly = false)
{
	return timeslice::test::runShell(timeslice::test::builtProgram().string() + " " + args,
	                                 stdoutOnly);
}

json readJson(const fs::path &file)
{
	std::ifstream in(file);
	try {
		return json::parse(in);
	} catch (const std::exception &e) {
		ADD_FAILURE() << file << " is not JSON: " << e.what();
		return json::object();
	}
}

/// The audio streams of \p clip as ffprobe sees them.
json audioStreams(const fs::path &clip)
{
	const ShellRun r =
	        timeslice::test::runShell("ffprobe -v error -select_streams a -show_entries "
	                                  "stream=codec_name,sample_rate,channels -of json " +
	                                          quoted(clip),
	                                  true);
	EXPECT_EQ(r.exitCode, 0) << r.output;
	try {
		return json::parse(r.output).value("streams", json::array());
	} catch (const std::exception &e) {
		ADD_FAILURE() << "ffprobe " << clip << ": " << e.what();
		return json::array();
	}
}

/// The first audio stream of \p clip decoded by FFmpeg: mono float at its
/// own rate \p rate.
std::vector<float> decodeSound(const fs::path &clip, int rate)
{
	const ShellRun r = timeslice::test::runShell("ffmpeg -v error -i " + quoted(clip) +
	                                                     " -map 0:a:0 -ac 1 -ar " +
	                                                     std::to_string(rate) + " -f f32le -",
	                                             true);
	EXPECT_EQ(r.exitCode, 0);
	std::vector<float> samples(r.output.size() / sizeof(float));
	std::memcpy(samples.data(), r.output.data(), samples.size() * sizeof(float));
	return samples;
}

/// Onsets of the clicks in \p samples, seconds: where |x| first exceeds
/// 0.3 after at least 50 ms below it.
std::vector<double> onsets(const std::vector<float> &samples, int rate)
{
	std::vector<double> out;
	long last = -rate;
	for (std::size_t i = 0; i < samples.size(); ++i)
		if (std::abs(samples[i]) > 0.3f) {
			if (static_cast<long>(i) - last > rate / 20)
				out.push_back(static_cast<double>(i) / rate);
			last = static_cast<long>(i);
		}
	return out;
}

/// Output time at which the shot's (increasing, piecewise linear) time path
/// reaches scene time \p t, or NaN outside it.
double outputTimeOf(const json &shot, double t)
{
	const json &keys = shot["time"];
	for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
		EXPECT_EQ(keys[i]["easing"], "linear");
		const double u0 = keys[i]["at"], v0 = keys[i]["value"];
		const double u1 = keys[i + 1]["at"], v1 = keys[i + 1]["value"];
		if (t >= v0 && t <= v1 && v1 > v0)
			return u0 + (t - v0) * (u1 - u0) / (v1 - v0);
	}
	return std::nan("");
}

class RenderAudio : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		if (std::system("ffmpeg -version >/dev/null 2>&1") != 0 ||
		    std::system("ffprobe -version >/dev/null 2>&1") != 0)
			GTEST_SKIP()
			        << "the ffmpeg and ffprobe command-line tools are not installed";
		if (run("cameras --backend file").exitCode != 0)
			GTEST_SKIP()
			        << "this build has no file backend (FFmpeg's libraries not found)";
		// 3 s of testsrc at 25 fps; 2 ms clicks at 44.1 kHz in a sound stream
		// that starts 0.2 s after the picture (its own times are 0.2 s less).
		std::string clicks;
		for (double c : kClicks) {
			if (!clicks.empty())
				clicks += '+';
			clicks += "between(t," + std::to_string(c - 0.2) + "," +
			          std::to_string(c - 0.2 + 0.002) + ")";
		}
		const std::string make =
		        "ffmpeg -v error -y -f lavfi -i testsrc=size=160x96:rate=25:duration=3 "
		        "-itsoffset 0.2 -f lavfi -i \"aevalsrc='0.8*(" +
		        clicks + ")':s=44100:d=2.8\" -c:v ffv1 -c:a pcm_s16le " +
		        quoted(dir_ / "clicks.mkv") +
		        " && ffmpeg -v error -y -f lavfi -i "
		        "testsrc2=size=160x96:rate=25:duration=3 -c:v ffv1 " +
		        quoted(dir_ / "plain.mkv");
		ASSERT_EQ(std::system(make.c_str()), 0) << make;
		std::ofstream(dir_ / "rig.yaml")
		        << "version: 1\nname: clicks\nrecording: { min_free_mb: 16 }\n"
		           "defaults: { backend: file, format: bgr8, size: [160, 96], rate: 25, "
		           "options: { paced: false } }\ncameras:\n"
		           "  - { id: clicks, position: 0, device: "
		        << (dir_ / "clicks.mkv").string()
		        << " }\n  - { id: plain, position: 1, device: "
		        << (dir_ / "plain.mkv").string() << " }\n";
		const ShellRun rec = run("record " + quoted(dir_ / "rig.yaml") +
		                         " --duration 30 --out " + quoted(dir_) + " --take t");
		ASSERT_EQ(rec.exitCode, 0) << rec.output;
		ASSERT_TRUE(fs::exists(take() / "clicks" / "audio.wav"));
		ASSERT_FALSE(fs::exists(take() / "plain" / "audio.wav"));
		// The file's sound starts 0.2 s into its picture's clock.
		const json manifest = readJson(take() / "manifest.json");
		ASSERT_EQ(manifest["cameras"][0]["id"], "clicks");
		EXPECT_EQ(manifest["cameras"][0].value("audio_start_ns", std::int64_t { 0 }),
		          200'000'000);
		const ShellRun align = run("align " + quoted(take()) + " --set clicks=" +
		                           std::to_string(kOffsetS * 1e3) + " --set plain=0");
		ASSERT_EQ(align.exitCode, 0) << align.output;
	}

	fs::path take() const { return dir_ / "t"; }

	/// Writes shot \p name with `timeslice shot new PRESET take ARGS`.
	fs::path shot(const std::string &name, const std::string &preset, const std::string &args)
	{
		const fs::path file = dir_ / (name + ".json");
		const ShellRun r = run("shot new " + preset + " " + quoted(take()) + " " + args +
		                       " -o " + quoted(file));
		EXPECT_EQ(r.exitCode, 0) << r.output;
		return file;
	}

	/// Renders \p shotFile to \p clip (flow preset: a quick solve).
	ShellRun render(const fs::path &shotFile, const fs::path &clip,
	                const std::string &extra = {})
	{
		return run("render " + quoted(shotFile) + " -o " + quoted(clip) +
		           " --preset flow " + extra);
	}

	/// Checks that each click within the shot lands within one output frame
	/// of where its scene time is in \p clip; returns the largest error, s.
	double checkClicks(const fs::path &shotFile, const fs::path &clip, const std::string &codec)
	{
		const json shot = readJson(shotFile);
		const double fps = shot["fps"], frames = shot["frames"];
		const json streams = audioStreams(clip);
		EXPECT_EQ(streams.size(), 1u) << clip;
		if (streams.size() != 1)
			return INFINITY;
		EXPECT_EQ(streams[0]["codec_name"], codec);
		EXPECT_EQ(streams[0]["sample_rate"], "44100");
		EXPECT_EQ(streams[0]["channels"], 1);
		const std::vector<float> sound = decodeSound(clip, 44100);
		EXPECT_NEAR(static_cast<double>(sound.size()) / 44100, frames / fps, 0.05) << clip;
		std::vector<double> expected;
		for (double c : kClicks) {
			const double u = outputTimeOf(shot, c + kOffsetS);
			if (std::isfinite(u) && u < (frames - 1) / fps)
				expected.push_back(u);
		}
		EXPECT_GE(expected.size(), 3u) << "the shot covers the clicks";
		const std::vector<double> found = onsets(sound, 44100);
		EXPECT_EQ(found.size(), expected.size()) << clip;
		double worst = 0;
		for (std::size_t i = 0; i < std::min(found.size(), expected.size()); ++i) {
			const double error = std::abs(found[i] - expected[i]);
			worst = std::max(worst, error);
			EXPECT_LE(error, 1.0 / fps)
			        << clip << ": click " << i << " at " << found[i]
			        << " s, its scene time at " << expected[i] << " s (frame "
			        << std::floor(expected[i] * fps) << ")";
		}
		return worst;
	}
};

} // namespace

TEST_F(RenderAudio, ClicksLandOnTheirFrames)
{
	const fs::path real = shot("real", "slow_motion", "--factor 1 --camera clicks");
	ShellRun r = render(real, dir_ / "real.mp4");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	EXPECT_NE(r.output.find("sound from camera 'clicks'"), std::string::npos) << r.output;
	EXPECT_EQ(readJson(dir_ / "real.mp4.json")["audio"]["camera"], "clicks");
	const double mp4 = checkClicks(real, dir_ / "real.mp4", "aac");
	r = render(real, dir_ / "real.mkv", "-q");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	EXPECT_EQ(r.output, "") << "-q prints nothing";
	const double mkv = checkClicks(real, dir_ / "real.mkv", "flac");
	// 50 fps from the camera's own frame times: frames in between are
	// interpolated, the sound still runs at real speed.
	const fs::path frc = shot("frc", "frame_rate_conversion", "--camera clicks --fps 50");
	r = render(frc, dir_ / "frc.mov", "-q");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	const double mov = checkClicks(frc, dir_ / "frc.mov", "pcm_s24le");
	std::printf("largest click error: MP4 %.2f ms, MKV %.2f ms, MOV (50 fps) %.2f ms\n",
	            mp4 * 1e3, mkv * 1e3, mov * 1e3);
}

TEST_F(RenderAudio, FrozenMomentIsSilent)
{
	const fs::path frozen = shot("frozen", "frozen_moment", "--duration 1 --time 1.2");
	const ShellRun r = render(frozen, dir_ / "frozen.mp4");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	EXPECT_NE(r.output.find("the track is silent"), std::string::npos) << r.output;
	const json streams = audioStreams(dir_ / "frozen.mp4");
	ASSERT_EQ(streams.size(), 1u) << "the clip has a track, of silence";
	const std::vector<float> sound = decodeSound(dir_ / "frozen.mp4", 44100);
	ASSERT_GT(sound.size(), 40000u);
	float peak = 0;
	for (float x : sound)
		peak = std::max(peak, std::abs(x));
	EXPECT_LT(peak, 1e-4f);
	EXPECT_EQ(readJson(dir_ / "frozen.mp4.json")["audio"]["real_time_frames"], 0);
}

TEST_F(RenderAudio, ChoosingAndRefusingSound)
{
	// Seen from the camera without sound, the clip still gets the take's.
	const fs::path atPlain = shot("plain", "slow_motion", "--factor 1 --camera plain");
	ShellRun r = render(atPlain, dir_ / "at_plain.mkv");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	EXPECT_NE(r.output.find("sound from camera 'clicks'"), std::string::npos) << r.output;
	EXPECT_EQ(audioStreams(dir_ / "at_plain.mkv").size(), 1u);

	r = render(atPlain, dir_ / "mute.mkv", "--no-audio");
	ASSERT_EQ(r.exitCode, 0) << r.output;
	EXPECT_EQ(audioStreams(dir_ / "mute.mkv").size(), 0u);
	EXPECT_TRUE(readJson(dir_ / "mute.mkv.json")["audio"].is_null());

	auto refused = [&](const std::string &clip, const std::string &extra,
	                   const std::string &message) {
		const ShellRun bad = render(atPlain, dir_ / clip, extra);
		EXPECT_NE(bad.exitCode, 0) << extra;
		EXPECT_NE(bad.output.find(message), std::string::npos) << bad.output;
		for (const auto &e : fs::directory_iterator(dir_))
			EXPECT_EQ(e.path().filename().string().find(clip.substr(0, 3)),
			          std::string::npos)
			        << "left behind: " << e.path();
	};
	refused("bad1.mkv", "--audio plain", "camera 'plain' has no sound");
	refused("bad2.mkv", "--audio cam9", "cam9");
	refused("bad3_%04d.png", "--audio clicks", "carries no sound");
	refused("bad4.mkv", "--audio clicks --no-audio", "excludes");
}
