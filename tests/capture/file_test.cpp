// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The file backend: a clip made here with the ffmpeg CLI (testsrc + a sine
// tone) is delivered frame by frame with its timestamps, its audio kept;
// an image folder with timestamps.csv likewise; bad paths are named.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "capture_test_support.h"
#include "test_support.h"
#include "timeslice/capture/recorder.h"
#include "timeslice/capture/source.h"
#include "timeslice/core/take.h"

namespace fs = std::filesystem;
using namespace timeslice::capture;

namespace {

class FileBackend : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		if (!timeslice::test::hasBackend("file"))
			GTEST_SKIP()
			        << "this build has no file backend (FFmpeg's libraries not found)";
	}

	/// A 1 s, 25 fps, 160x120 lossless clip with a 440 Hz tone at 8 kHz, and
	/// its frames decoded by the ffmpeg CLI as raw BGR; false without ffmpeg.
	bool makeClip()
	{
		clip_ = dir_ / "clip.mkv";
		const std::string cmd =
		        "ffmpeg -loglevel error -y -f lavfi -i "
		        "testsrc=size=160x120:rate=25:duration=1 "
		        "-f lavfi -i sine=frequency=440:sample_rate=8000:duration=1 -c:v ffv1 "
		        "-pix_fmt bgr0 -c:a pcm_s16le " +
		        clip_.string() + " && ffmpeg -loglevel error -y -i " + clip_.string() +
		        " -f rawvideo -pix_fmt bgr24 " + (dir_ / "ref.bgr").string();
		return std::system(cmd.c_str()) == 0;
	}

	CameraConfig camera(PixelFormat format) const
	{
		CameraConfig c;
		c.id = "clip";
		c.backend = "file";
		c.device = clip_.string();
		c.format = format;
		c.width = 160;
		c.height = 120;
		c.rate = 25;
		c.options["paced"] = "false";
		return c;
	}

	fs::path clip_;
};

} // namespace

TEST_F(FileBackend, DeliversEveryFrameWithItsTimestamp)
{
	if (!makeClip())
		GTEST_SKIP() << "the ffmpeg command-line tool is not installed";
	std::ifstream refFile(dir_ / "ref.bgr", std::ios::binary);
	const std::vector<char> ref((std::istreambuf_iterator<char>(refFile)),
	                            std::istreambuf_iterator<char>());
	const std::size_t frameSize = 160 * 120 * 3;
	ASSERT_EQ(ref.size(), 25 * frameSize);

	auto source = openSource(camera(PixelFormat::Bgr8));
	ASSERT_TRUE(source) << source.error().message;
	EXPECT_TRUE((*source)->capabilities().audio);
	ASSERT_TRUE((*source)->start());
	int n = 0;
	for (;; ++n) {
		auto frame = (*source)->next();
		ASSERT_TRUE(frame) << frame.error().message;
		if (!*frame)
			break;
		EXPECT_EQ((*frame)->sequence, static_cast<std::uint64_t>(n));
		EXPECT_EQ((*frame)->deviceNs, n * 40'000'000ll);
		ASSERT_LT(n, 25);
		const cv::Mat expected(120, 160, CV_8UC3,
		                       const_cast<char *>(ref.data()) +
		                               n * static_cast<int>(frameSize));
		EXPECT_EQ(cv::norm((*frame)->mat(), expected, cv::NORM_INF), 0.0) << "frame " << n;
	}
	EXPECT_EQ(n, 25);

	auto audio = (*source)->audio();
	ASSERT_TRUE(audio) << audio.error().message;
	EXPECT_EQ(audio->sampleRate, 8000);
	EXPECT_EQ(audio->channels, 1);
	ASSERT_NEAR(static_cast<double>(audio->samples.size()), 8000.0, 1100.0);
	// A 440 Hz tone crosses zero 880 times a second.
	int crossings = 0;
	for (std::size_t i = 1; i < audio->samples.size(); ++i)
		crossings += (audio->samples[i - 1] < 0) != (audio->samples[i] < 0);
	const double seconds = static_cast<double>(audio->samples.size()) / 8000.0;
	EXPECT_NEAR(crossings / seconds, 880.0, 20.0);
}

TEST_F(FileBackend, RecordingAClipKeepsItsAudio)
{
	if (!makeClip())
		GTEST_SKIP() << "the ffmpeg command-line tool is not installed";
	Rig rig;
	rig.cameras = { camera(PixelFormat::BayerRggb8) };
	// An unpaced file waits for the writer: even a one-frame queue loses
	// nothing (a camera would drop there).
	RecorderOptions options;
	options.queueDepth = 1;
	auto summary = record(rig, dir_ / "take", options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_EQ(summary->manifest.stopReason, "end of stream");
	EXPECT_EQ(summary->manifest.cameras[0].frames, 25u);
	EXPECT_EQ(summary->manifest.cameras[0].dropped, 0u);
	EXPECT_GT(fs::file_size(dir_ / "take" / "clip" / "audio.wav"), 30000u);
}

TEST_F(FileBackend, ImageFolderWithTimestamps)
{
	const fs::path folder = dir_ / "seq";
	fs::create_directories(folder);
	std::ofstream csv(folder / "timestamps.csv");
	csv << "file,timestamp_ns\n";
	for (int i = 0; i < 3; ++i) {
		const std::string name = "f" + std::to_string(i) + ".png";
		cv::imwrite(
		        (folder / name).string(),
		        timeslice::test::texturedImage(cv::Size(80, 60), static_cast<unsigned>(i)));
		csv << name << "," << (1000 + 33'000'000ll * i) << "\n";
	}
	csv.close();
	CameraConfig c;
	c.id = "seq";
	c.backend = "file";
	c.device = folder.string();
	c.format = PixelFormat::Bgr8;
	c.width = 80;
	c.height = 60;
	c.options["paced"] = "false";
	auto source = openSource(c);
	ASSERT_TRUE(source) << source.error().message;
	ASSERT_TRUE((*source)->start());
	for (int i = 0; i < 3; ++i) {
		auto frame = (*source)->next();
		ASSERT_TRUE(frame && *frame);
		EXPECT_EQ((*frame)->deviceNs, 1000 + 33'000'000ll * i);
		const cv::Mat expected =
		        timeslice::test::texturedImage(cv::Size(80, 60), static_cast<unsigned>(i));
		EXPECT_EQ(cv::norm((*frame)->mat(), expected, cv::NORM_INF), 0.0);
	}
	auto end = (*source)->next();
	ASSERT_TRUE(end);
	EXPECT_FALSE(*end);

	timeslice::test::writeFile(folder / "timestamps.csv", "f0.png,5\nf1.png,oops\n");
	auto bad = openSource(c);
	ASSERT_FALSE(bad);
	EXPECT_NE(bad.error().message.find("timestamps.csv:2:"), std::string::npos)
	        << bad.error().message;
}

TEST_F(FileBackend, MissingFilesAreNamed)
{
	clip_ = dir_ / "absent.mkv";
	auto source = openSource(camera(PixelFormat::Bgr8));
	ASSERT_FALSE(source);
	EXPECT_EQ(source.error().code, timeslice::core::ErrorCode::NotFound);
	EXPECT_NE(source.error().message.find("absent.mkv"), std::string::npos);
	timeslice::test::writeFile(dir_ / "junk.mkv", "not a video at all");
	clip_ = dir_ / "junk.mkv";
	auto junk = openSource(camera(PixelFormat::Bgr8));
	ASSERT_FALSE(junk);
	EXPECT_NE(junk.error().message.find("junk.mkv"), std::string::npos);
}
