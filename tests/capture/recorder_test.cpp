// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The recorder: every frame of every camera reaches the take bit-exact,
// drops and device gaps are counted, a lost camera leaves the others
// running, a free-space floor stops cleanly, and bad starts leave nothing.
#include "timeslice/capture/recorder.h"

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include "capture_test_support.h"
#include "test_support.h"
#include "timeslice/capture/virtual_scene.h"
#include "timeslice/core/take.h"

namespace fs = std::filesystem;
using namespace timeslice::capture;
using timeslice::core::JournalKind;
using timeslice::core::TakeReader;

namespace {

class Recorder : public timeslice::test::ScratchDirTest
{
protected:
	Rig rig(const std::string &text)
	{
		auto parsed = parseRig(text, "test.yaml");
		EXPECT_TRUE(parsed) << parsed.error().message;
		return parsed ? *parsed : Rig {};
	}

	/// Checks every frame of the take against the virtual ground truth.
	void expectGroundTruth(const TakeReader &take, const Rig &r)
	{
		for (std::size_t c = 0; c < r.cameras.size(); ++c) {
			auto index = take.cameraIndex(r.cameras[c].id);
			ASSERT_TRUE(index);
			for (const auto &rec : take.frames(*index)) {
				auto data = take.readFrame(*index, rec);
				ASSERT_TRUE(data) << data.error().message;
				auto truth = virtualFrameBytes(r.cameras[c], rec.sequence);
				ASSERT_TRUE(truth);
				ASSERT_EQ(*data, *truth)
				        << r.cameras[c].id << " frame " << rec.sequence;
				auto settings = virtualSettings(r.cameras[c]);
				ASSERT_TRUE(settings);
				EXPECT_EQ(rec.deviceNs, settings->timing.deviceNsOf(rec.sequence));
			}
		}
	}

	fs::path take() const { return dir_ / "take"; }
};

std::uint64_t freeBytes(const fs::path &dir)
{
	struct statvfs s {
	};
	::statvfs(dir.c_str(), &s);
	return static_cast<std::uint64_t>(s.f_bavail) * s.f_frsize;
}

} // namespace

TEST_F(Recorder, EveryFrameOfEveryCameraIsWrittenBitExact)
{
	const Rig r = rig(timeslice::test::smallVirtualRig(3));
	RecorderOptions options;
	options.maxFramesPerCamera = 20;
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_TRUE(summary->manifest.complete);
	EXPECT_EQ(summary->manifest.stopReason, "max frames");
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_TRUE(reader->repairNote().empty()) << reader->repairNote();
	ASSERT_EQ(reader->manifest().cameras.size(), 3u);
	for (const auto &cam : reader->manifest().cameras) {
		EXPECT_EQ(cam.frames, 20u) << cam.id;
		EXPECT_EQ(cam.dropped, 0u);
		EXPECT_EQ(cam.sequenceGaps, 0u);
		EXPECT_EQ(cam.firstSequence, 0u);
		EXPECT_EQ(cam.lastSequence, 19u);
		EXPECT_FALSE(cam.lost);
	}
	EXPECT_EQ(reader->manifest().rigSnapshot, r.text);
	expectGroundTruth(*reader, r);
}

TEST_F(Recorder, DeviceSequenceGapsAreCounted)
{
	const Rig r = rig(timeslice::test::smallVirtualRig(2, "mono8", "skip_every: 4"));
	RecorderOptions options;
	options.maxFramesPerCamera = 12;
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	for (const auto &cam : summary->manifest.cameras) {
		EXPECT_EQ(cam.frames, 12u);
		// Sequence numbers 0-3, 5-8, 10-13: 4 and 9 never came.
		EXPECT_EQ(cam.sequenceGaps, 2u);
		ASSERT_EQ(cam.gaps.size(), 2u);
		EXPECT_EQ(cam.gaps[0].afterSequence, 3u);
		EXPECT_EQ(cam.gaps[1].afterSequence, 8u);
		EXPECT_EQ(cam.lastSequence, 13u);
	}
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader);
	expectGroundTruth(*reader, r);
}

TEST_F(Recorder, ALostCameraLeavesTheOthersRecording)
{
	std::string text = timeslice::test::smallVirtualRig(3);
	// Camera c1 fails after 5 frames.
	const std::string c1 = "  - id: c1\n    options: { start_offset_ms: 3";
	const auto at = text.find(c1);
	ASSERT_NE(at, std::string::npos);
	text.insert(at + c1.size(), ", fail_after: 5");
	const Rig r = rig(text);
	RecorderOptions options;
	options.maxFramesPerCamera = 40;
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_NE(summary->manifest.stopReason.find("a camera was lost"), std::string::npos);
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader);
	const auto &cams = reader->manifest().cameras;
	EXPECT_EQ(cams[0].frames, 40u);
	EXPECT_EQ(cams[2].frames, 40u);
	EXPECT_FALSE(cams[0].lost);
	EXPECT_EQ(cams[1].frames, 5u);
	EXPECT_TRUE(cams[1].lost);
	ASSERT_EQ(cams[1].gaps.size(), 1u);
	EXPECT_EQ(cams[1].gaps[0].afterSequence, 4u);
	EXPECT_NE(cams[1].gaps[0].reason.find("device lost"), std::string::npos)
	        << cams[1].gaps[0].reason;
	// The journal says so too, so a repair would know.
	EXPECT_EQ(reader->journal(1).back().kind, JournalKind::Lost);
	expectGroundTruth(*reader, r);
}

TEST_F(Recorder, AFullQueueDropsFramesAndCountsThem)
{
	const Rig r = rig(timeslice::test::smallVirtualRig(2, "bgr8"));
	RecorderOptions options;
	options.maxFramesPerCamera = 300;
	options.queueDepth = 1;
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader);
	for (std::size_t c = 0; c < 2; ++c) {
		const auto &cam = reader->manifest().cameras[c];
		// Nothing is lost silently: every delivered frame is written or
		// journalled as dropped.
		EXPECT_EQ(cam.frames + cam.dropped, 300u) << cam.id;
		std::uint64_t droppedRecords = 0;
		for (const auto &rec : reader->journal(c))
			droppedRecords += rec.kind == JournalKind::Dropped;
		EXPECT_EQ(droppedRecords, cam.dropped);
		EXPECT_EQ(cam.sequenceGaps, 0u);
	}
	expectGroundTruth(*reader, r);
}

TEST_F(Recorder, FreeSpaceFloorStopsTheTakeCleanly)
{
	const std::uint64_t free = freeBytes(dir_);
	ASSERT_GT(free, 200'000'000u) << "the test needs 200 MB of free disk";
	std::string text = timeslice::test::smallVirtualRig(2, "bgr8");
	const auto size = text.find("[64, 48]");
	text.replace(size, 8, "[640, 480]");
	const Rig r = rig(text);
	RecorderOptions options;
	options.maxFramesPerCamera = 2000; // 1.8 GB: the floor comes first
	options.minFreeBytes = static_cast<std::int64_t>(free - 40'000'000);
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_TRUE(summary->manifest.complete);
	EXPECT_NE(summary->manifest.stopReason.find("below the floor"), std::string::npos)
	        << summary->manifest.stopReason;
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader);
	for (const auto &cam : reader->manifest().cameras) {
		EXPECT_GT(cam.frames, 0u);
		EXPECT_LT(cam.frames, 2000u);
	}
}

TEST_F(Recorder, BelowTheFloorNothingIsCreated)
{
	const Rig r = rig(timeslice::test::smallVirtualRig(1));
	RecorderOptions options;
	options.maxFramesPerCamera = 5;
	options.minFreeBytes = std::int64_t { 1 } << 60;
	auto summary = record(r, take(), options);
	ASSERT_FALSE(summary);
	EXPECT_NE(summary.error().message.find("below the floor"), std::string::npos);
	EXPECT_FALSE(fs::exists(take()));
}

TEST_F(Recorder, AnExistingTakeIsNeverOverwritten)
{
	fs::create_directories(take());
	timeslice::test::writeFile(take() / "precious.txt", "keep");
	auto summary = record(rig(timeslice::test::smallVirtualRig(1)), take(), RecorderOptions {});
	ASSERT_FALSE(summary);
	EXPECT_NE(summary.error().message.find("never overwritten"), std::string::npos);
	EXPECT_EQ(listing().size(), 1u);
	EXPECT_TRUE(fs::exists(take() / "precious.txt"));
	EXPECT_FALSE(fs::exists(take() / "manifest.json"));
}

TEST_F(Recorder, AMissingDeviceStartsNothing)
{
	std::string text = timeslice::test::smallVirtualRig(2);
	text += "  - id: ghost\n    device: /dev/video9\n";
	auto summary = record(rig(text), take(), RecorderOptions {});
	ASSERT_FALSE(summary);
	EXPECT_EQ(summary.error().code, timeslice::core::ErrorCode::NotFound);
	EXPECT_NE(summary.error().message.find("test.yaml:"), std::string::npos)
	        << summary.error().message;
	EXPECT_NE(summary.error().message.find("/dev/video9"), std::string::npos);
	EXPECT_FALSE(fs::exists(take()));
}

TEST_F(Recorder, AStopRequestEndsAPacedTakeWithStatus)
{
	std::string text = timeslice::test::smallVirtualRig(2);
	for (auto at = text.find("paced: false"); at != std::string::npos;
	     at = text.find("paced: false"))
		text.replace(at, 12, "paced: true");
	const Rig r = rig(text);
	RecorderOptions options;
	std::atomic<int> statuses { 0 };
	std::atomic<bool> stop { false };
	options.statusInterval = std::chrono::milliseconds(50);
	options.onStatus = [&](const RecorderStatus &s) {
		EXPECT_EQ(s.cameras.size(), 2u);
		EXPECT_GT(s.freeBytes, 0u);
		if (++statuses >= 3)
			stop = true;
	};
	options.stopRequested = [&] { return stop.load(); };
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_EQ(summary->manifest.stopReason, "interrupted");
	EXPECT_GE(statuses.load(), 3);
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader);
	EXPECT_TRUE(reader->manifest().complete);
	expectGroundTruth(*reader, r);
}

TEST_F(Recorder, AWriteErrorStopsTheTakeCleanly)
{
#if defined(__SANITIZE_THREAD__)
	// The child of a process with threads cannot start its own under
	// ThreadSanitizer ("dup thread with used id"); the other two builds run it.
	GTEST_SKIP() << "ThreadSanitizer does not support threads in a forked child";
#endif
	// A child whose files may not grow past 1 MB: writes fail with EFBIG as
	// they would with ENOSPC on a full disk.
	std::string text = timeslice::test::smallVirtualRig(2, "bgr8");
	text.replace(text.find("[64, 48]"), 8, "[320, 240]");
	const Rig r = rig(text);
	const pid_t child = ::fork();
	ASSERT_GE(child, 0);
	if (child == 0) {
		std::signal(SIGXFSZ, SIG_IGN);
		const rlimit limit { 1 << 20, 1 << 20 };
		::setrlimit(RLIMIT_FSIZE, &limit);
		RecorderOptions options;
		options.maxFramesPerCamera = 100; // 23 MB per camera
		auto summary = record(r, take(), options);
		const bool clean = summary && summary->manifest.complete &&
		                   summary->manifest.stopReason.starts_with("write failed");
		::_exit(clean ? 0 : 1);
	}
	int status = 0;
	ASSERT_EQ(::waitpid(child, &status, 0), child);
	ASSERT_TRUE(WIFEXITED(status));
	EXPECT_EQ(WEXITSTATUS(status), 0) << "the recorder did not stop cleanly on a write error";
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_TRUE(reader->manifest().complete);
	EXPECT_NE(reader->manifest().stopReason.find("File too large"), std::string::npos)
	        << reader->manifest().stopReason;
	// The first camera to hit the limit stops both: on a loaded machine the
	// other may not have written a frame by then.
	std::uint64_t written = 0;
	for (const auto &cam : reader->manifest().cameras) {
		written += cam.frames;
		EXPECT_LT(cam.frames, 100u);
	}
	EXPECT_GT(written, 0u);
	// What was acknowledged before the error reads back bit-exact.
	expectGroundTruth(*reader, r);
}

namespace {

/// Bytes of every file in \p dir (recursively).
std::uintmax_t folderBytes(const fs::path &dir)
{
	std::uintmax_t total = 0;
	for (const auto &e : fs::recursive_directory_iterator(dir))
		if (e.is_regular_file())
			total += e.file_size();
	return total;
}

} // namespace

TEST_F(Recorder, Ffv1TakesReadBackBitExactAndAreSmallerThanRaw)
{
	if (!timeslice::core::ffv1StorageAvailable()) {
		// Without FFmpeg a rig asking for FFV1 is refused, naming the codec,
		// before anything is created.
		std::string text = timeslice::test::smallVirtualRig(2, "mono8");
		text.replace(text.find("recording: {"), 12, "recording: { codec: ffv1,");
		auto refused = parseRig(text, "test.yaml");
		ASSERT_FALSE(refused);
		EXPECT_NE(refused.error().message.find("codec 'ffv1'"), std::string::npos)
		        << refused.error().message;
		GTEST_SKIP() << "this build has no FFmpeg: no FFV1 frame store";
	}
	for (const std::string format : { "bayer_rggb8", "bgr8", "mono8" }) {
		std::string text = timeslice::test::smallVirtualRig(2, format);
		text.replace(text.find("size: [64, 48]"), 14, "size: [320, 240]");
		const Rig raw = rig(text);
		text.replace(text.find("recording: {"), 12, "recording: { codec: ffv1,");
		const Rig ffv1 = rig(text);
		ASSERT_EQ(ffv1.recording.codec, "ffv1");
		const fs::path rawTake = dir_ / ("raw-" + format);
		const fs::path ffv1Take = dir_ / ("ffv1-" + format);
		RecorderOptions options;
		options.maxFramesPerCamera = 12;
		auto rawSummary = record(raw, rawTake, options);
		ASSERT_TRUE(rawSummary) << rawSummary.error().message;
		auto summary = record(ffv1, ffv1Take, options);
		ASSERT_TRUE(summary) << summary.error().message;
		auto reader = TakeReader::open(ffv1Take);
		ASSERT_TRUE(reader) << reader.error().message;
		EXPECT_TRUE(reader->repairNote().empty()) << reader->repairNote();
		EXPECT_EQ(reader->manifest().storage, "ffv1");
		for (const auto &cam : reader->manifest().cameras) {
			EXPECT_EQ(cam.frames, 12u) << cam.id;
			EXPECT_EQ(cam.dropped, 0u) << cam.id;
			EXPECT_TRUE(fs::exists(ffv1Take / cam.id / "frames.ffv1"));
		}
		expectGroundTruth(*reader, ffv1);
		const auto rawBytes = folderBytes(rawTake);
		const auto ffv1Bytes = folderBytes(ffv1Take);
		EXPECT_LT(ffv1Bytes, rawBytes) << format;
		const double ratio = static_cast<double>(rawBytes) / static_cast<double>(ffv1Bytes);
		// Bayer is coded as colour planes: interleaved, the mosaic would
		// hardly compress (about 1.04 on this scene).
		if (format == "bayer_rggb8") {
			EXPECT_GT(ratio, 1.5);
		}
		RecordProperty("compression_" + format, std::to_string(ratio));
		std::printf("%s 320x240, textured virtual scene: raw %ju bytes, ffv1 %ju bytes, "
		            "ratio %.2f\n",
		            format.c_str(), rawBytes, ffv1Bytes, ratio);
	}
}

TEST_F(Recorder, AnUnknownCodecIsRefusedListingTheKnownOnes)
{
	std::string text = timeslice::test::smallVirtualRig(1);
	text.replace(text.find("recording: {"), 12, "recording: { codec: h264,");
	auto parsed = parseRig(text, "test.yaml");
	const bool refused = !parsed || !parsed->validate().ok();
	ASSERT_TRUE(refused);
	const std::string message = parsed ? parsed->validate().message : parsed.error().message;
	EXPECT_NE(message.find("raw, ffv1"), std::string::npos) << message;
	EXPECT_FALSE(parsed && record(*parsed, take(), {}));
	EXPECT_FALSE(fs::exists(take()));
}

TEST_F(Recorder, ThePreviewTapHandsOutTheLatestFramesWithoutSlowingTheWriter)
{
	// Paced at 200 fps: 60 frames take 0.3 s, several preview rounds.
	// (Rendering the ground truth is what takes this test's time.)
	std::string text = timeslice::test::smallVirtualRig(3);
	text.replace(text.find("paced: false"), 12, "paced: true");
	text.replace(text.find("rate: 30"), 8, "rate: 200");
	const Rig r = rig(text);
	RecorderOptions options;
	options.maxFramesPerCamera = 60;
	options.previewInterval = std::chrono::milliseconds(1);
	options.slate = timeslice::core::TakeSlate { "4", "B", 2, "tap" };
	std::mutex mutex;
	std::vector<std::vector<FramePtr>> seen(3);
	std::atomic<int> inside { 0 };
	std::atomic<bool> overlapped { false };
	options.onPreview = [&](std::size_t camera, const FramePtr &frame) {
		if (inside.fetch_add(1) != 0)
			overlapped = true;
		{
			const std::lock_guard lock(mutex);
			ASSERT_LT(camera, seen.size());
			seen[camera].push_back(frame);
		}
		// A slow consumer (a UI painting): frames keep being written meanwhile.
		std::this_thread::sleep_for(std::chrono::milliseconds(20));
		inside.fetch_sub(1);
	};
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_FALSE(overlapped.load()) << "the callback is called from one thread";
	auto reader = TakeReader::open(take());
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_EQ(reader->manifest().slate, options.slate);
	for (std::size_t c = 0; c < 3; ++c) {
		EXPECT_EQ(reader->manifest().cameras[c].frames, 60u);
		EXPECT_EQ(reader->manifest().cameras[c].dropped, 0u);
		ASSERT_FALSE(seen[c].empty()) << "camera " << c << " never previewed";
		// Each preview is a frame exactly as delivered (and written).
		for (const auto &frame : seen[c]) {
			ASSERT_EQ(frame->width, 64);
			auto truth = virtualFrameBytes(r.cameras[c], frame->sequence);
			ASSERT_TRUE(truth);
			EXPECT_EQ(frame->data, *truth);
		}
		// Latest frames only, never the same one twice, in order.
		for (std::size_t k = 1; k < seen[c].size(); ++k)
			EXPECT_GT(seen[c][k]->sequence, seen[c][k - 1]->sequence);
	}
}

TEST_F(Recorder, MonitorOnlyRunsTheCamerasAndWritesNothing)
{
	std::string text = timeslice::test::smallVirtualRig(2);
	text.replace(text.find("paced: false"), 12, "paced: true");
	text.replace(text.find("rate: 30"), 8, "rate: 200");
	const Rig r = rig(text);
	RecorderOptions options;
	options.monitorOnly = true;
	options.maxFramesPerCamera = 25;
	std::atomic<int> previews { 0 };
	options.previewInterval = std::chrono::milliseconds(1);
	options.onPreview = [&](std::size_t, const FramePtr &) { ++previews; };
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_FALSE(fs::exists(take()));
	EXPECT_TRUE(listing().empty());
	ASSERT_EQ(summary->manifest.cameras.size(), 2u);
	for (const auto &cam : summary->manifest.cameras) {
		EXPECT_EQ(cam.frames, 25u);
		EXPECT_EQ(cam.lastSequence, 24u);
	}

	// A camera that cannot open fails the monitor as it fails a take.
	std::string ghost = text + "  - id: ghost\n    device: /dev/video9\n";
	auto refused = record(rig(ghost), take(), options);
	ASSERT_FALSE(refused);
	EXPECT_NE(refused.error().message.find("/dev/video9"), std::string::npos);
	EXPECT_GT(previews.load(), 0); // from the first run only
	EXPECT_FALSE(fs::exists(take()));
}

TEST_F(Recorder, StatusReportsDriftAgainstTheOtherCameras)
{
	const Rig r = rig(timeslice::test::smallVirtualRig(3));
	RecorderOptions options;
	options.maxFramesPerCamera = 400;
	options.statusInterval = std::chrono::milliseconds(1);
	std::vector<RecorderStatus> statuses;
	options.onStatus = [&](const RecorderStatus &s) { statuses.push_back(s); };
	auto summary = record(r, take(), options);
	ASSERT_TRUE(summary) << summary.error().message;
	for (const auto &s : statuses) {
		ASSERT_EQ(s.cameras.size(), 3u);
		// Median-relative: with three cameras one of them is the median.
		int zeros = 0;
		bool all = true;
		for (const auto &c : s.cameras) {
			EXPECT_TRUE(std::isfinite(c.driftMs));
			zeros += c.driftMs == 0.0;
			all = all && c.frames > 0;
		}
		if (all) {
			EXPECT_GE(zeros, 1);
		}
	}
}
