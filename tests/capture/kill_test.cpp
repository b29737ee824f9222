// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A recorder killed with SIGKILL mid-take: reopening the take repairs its
// manifest, and every acknowledged frame (every frame with a journal
// record) reads back bit-exact against the virtual ground truth.
#include <chrono>
#include <csignal>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "capture_test_support.h"
#include "test_support.h"
#include "timeslice/capture/recorder.h"
#include "timeslice/capture/virtual_scene.h"
#include "timeslice/core/take.h"

namespace fs = std::filesystem;
using namespace timeslice::capture;
using timeslice::core::TakeReader;

namespace {

class Kill : public timeslice::test::ScratchDirTest
{
};

/// Journal records on disk for camera \p id (the 16-byte header excluded).
std::uintmax_t journalRecords(const fs::path &take, const std::string &id)
{
	std::error_code ec;
	const auto size = fs::file_size(timeslice::core::journalPath(take, id), ec);
	return ec || size < 16 ? 0 : (size - 16) / 56;
}

/// Records a rig stored as \p codec in a child process, kills it with
/// SIGKILL mid-take, and checks every acknowledged frame bit-exact.
void killAndCheck(const fs::path &take, const std::string &codec)
{
	// Paced at 500 frames/s: fast enough to be killed mid-write, few enough
	// frames to check them all.
	std::string text = timeslice::test::smallVirtualRig(3, "bayer_rggb8");
	text.replace(text.find("paced: false"), 12, "paced: true");
	text.replace(text.find("rate: 30"), 8, "rate: 500");
	text.replace(text.find("recording: {"), 12, "recording: { codec: " + codec + ",");
	auto rig = parseRig(text, "kill.yaml");
	ASSERT_TRUE(rig) << rig.error().message;
	ASSERT_EQ(rig->recording.codec, codec);

	const pid_t child = ::fork();
	ASSERT_GE(child, 0);
	if (child == 0) {
		// Records with no end, until killed.
		RecorderOptions options;
		auto summary = record(*rig, take, options);
		::_exit(summary ? 0 : 3);
	}
	// Wait until every camera has journalled a good number of frames (or
	// the child died: then the test fails below).
	bool ready = false;
	for (int i = 0; i < 2000 && !ready; ++i) {
		ready = true;
		for (const auto &cam : rig->cameras)
			ready = ready && journalRecords(take, cam.id) >= 60;
		int status = 0;
		if (::waitpid(child, &status, WNOHANG) == child)
			FAIL() << "the recorder exited before it was killed (status " << status
			       << ")";
		std::this_thread::sleep_for(std::chrono::milliseconds(10));
	}
	::kill(child, SIGKILL);
	int status = 0;
	ASSERT_EQ(::waitpid(child, &status, 0), child);
	ASSERT_TRUE(WIFSIGNALED(status));
	ASSERT_TRUE(ready) << "the recorder wrote too slowly to be killed mid-take";

	auto reader = TakeReader::open(take);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_TRUE(reader->manifest().repaired);
	EXPECT_FALSE(reader->manifest().complete);
	EXPECT_FALSE(reader->repairNote().empty());
	for (std::size_t c = 0; c < rig->cameras.size(); ++c) {
		const auto frames = reader->frames(c);
		EXPECT_GE(frames.size(), 59u);
		EXPECT_EQ(reader->manifest().cameras[c].frames, frames.size());
		for (const auto &rec : frames) {
			auto data = reader->readFrame(c, rec);
			ASSERT_TRUE(data) << data.error().message;
			auto truth = virtualFrameBytes(rig->cameras[c], rec.sequence);
			ASSERT_TRUE(truth);
			ASSERT_EQ(*data, *truth) << rig->cameras[c].id << " frame " << rec.sequence;
		}
	}
	// Reading wrote nothing; the repair does, once: the next open finds
	// nothing to do and the same frames.
	auto changes = timeslice::core::repairTake(take);
	ASSERT_TRUE(changes) << changes.error().message;
	EXPECT_FALSE(changes->empty());
	auto again = TakeReader::open(take);
	ASSERT_TRUE(again);
	EXPECT_TRUE(again->repairNote().empty()) << again->repairNote();
	for (std::size_t c = 0; c < rig->cameras.size(); ++c)
		EXPECT_EQ(again->frames(c).size(), reader->frames(c).size());
	EXPECT_EQ(again->manifest().storage, codec);
}

} // namespace

TEST_F(Kill, EveryAcknowledgedFrameSurvivesSigkill)
{
	killAndCheck(dir_ / "take", "raw");
}

TEST_F(Kill, EveryAcknowledgedFfv1FrameSurvivesSigkill)
{
	if (!timeslice::core::ffv1StorageAvailable())
		GTEST_SKIP() << "built without FFmpeg: no FFV1 storage";
	killAndCheck(dir_ / "take", "ffv1");
	EXPECT_TRUE(fs::exists(dir_ / "take" / "c0" / "frames.ffv1"));
}
