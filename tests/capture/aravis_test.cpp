// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The aravis backend against Aravis' own fakes: the in-process Fake
// interface, and arv-fake-gv-camera-0.8, a real GigE Vision camera
// simulator, on loopback: a 20-second take with every frame, monotonic
// timestamps and the 16-bit frame-id wrap; a camera lost mid-take (its
// process killed) while the other cameras go on.
#include <atomic>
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
#include "timeslice/core/take.h"

namespace fs = std::filesystem;
using namespace timeslice::capture;
using timeslice::core::TakeReader;

namespace {

constexpr const char *kFakeTool = "/usr/bin/arv-fake-gv-camera-0.8";

/// arv-fake-gv-camera-0.8 on 127.0.0.1, stopped (SIGKILL) when destroyed.
class FakeGigECamera
{
public:
	FakeGigECamera()
	{
		pid_ = ::fork();
		if (pid_ == 0) {
			::freopen("/dev/null", "w", stdout);
			::freopen("/dev/null", "w", stderr);
			::execl(kFakeTool, kFakeTool, "-i", "127.0.0.1",
			        static_cast<char *>(nullptr));
			::_exit(127);
		}
	}
	~FakeGigECamera() { kill(); }
	FakeGigECamera(const FakeGigECamera &) = delete;
	FakeGigECamera &operator=(const FakeGigECamera &) = delete;

	void kill()
	{
		if (pid_ > 0) {
			::kill(pid_, SIGKILL);
			::waitpid(pid_, nullptr, 0);
			pid_ = -1;
		}
	}
	bool running() const { return pid_ > 0; }

private:
	pid_t pid_ = -1;
};

CameraConfig aravisCamera(const std::string &id, const std::string &device)
{
	CameraConfig c;
	c.id = id;
	c.backend = "aravis";
	c.device = device;
	c.format = PixelFormat::Mono8;
	c.width = 320;
	c.height = 240;
	c.rate = 25;
	return c;
}

/// Opens \p config, retrying while the fake process starts up (up to ~5 s).
Result<std::unique_ptr<Source>> openWhenReady(const CameraConfig &config)
{
	Result<std::unique_ptr<Source>> source = openSource(config);
	for (int i = 0; i < 25 && !source; ++i) {
		std::this_thread::sleep_for(std::chrono::milliseconds(200));
		source = openSource(config);
	}
	return source;
}

class Aravis : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		if (!timeslice::test::hasBackend("aravis"))
			GTEST_SKIP() << "this build has no aravis backend (aravis-0.8 not found)";
	}

	void expectEveryFrame(const TakeReader &take, std::size_t camera)
	{
		const auto frames = take.frames(camera);
		const auto &cam = take.manifest().cameras[camera];
		ASSERT_FALSE(frames.empty());
		EXPECT_EQ(cam.dropped, 0u);
		EXPECT_EQ(cam.sequenceGaps, 0u);
		EXPECT_EQ(cam.lastSequence - cam.firstSequence + 1, frames.size());
		for (std::size_t i = 1; i < frames.size(); ++i) {
			ASSERT_EQ(frames[i].sequence, frames[i - 1].sequence + 1) << i;
			ASSERT_GT(frames[i].deviceNs, frames[i - 1].deviceNs) << i;
			ASSERT_GT(frames[i].hostNs, frames[i - 1].hostNs) << i;
		}
	}
};

} // namespace

// The GigE fake's stream, which runs over the loopback in real time, stalls
// under ThreadSanitizer (16 of 500 frames in 20 s): its timing-bound tests
// run in the other two builds; the in-process fake runs in all three.
#if defined(__SANITIZE_THREAD__)
#define SKIP_UNDER_THREAD_SANITIZER()                                                              \
	GTEST_SKIP() << "the GigE fake's real-time stream stalls under ThreadSanitizer"
#else
#define SKIP_UNDER_THREAD_SANITIZER() (void)0
#endif

TEST_F(Aravis, InProcessFakeCameraRecords)
{
	Rig rig;
	rig.cameras = { aravisCamera("fake", "Fake_1") };
	rig.cameras[0].rate = 100;
	RecorderOptions options;
	options.maxFramesPerCamera = 150; // crosses the 16-bit wrap (ids start near 65400)
	auto summary = record(rig, dir_ / "take", options);
	ASSERT_TRUE(summary) << summary.error().message;
	auto take = TakeReader::open(dir_ / "take");
	ASSERT_TRUE(take) << take.error().message;
	EXPECT_EQ(take->manifest().cameras[0].frames, 150u);
	expectEveryFrame(*take, 0);
	EXPECT_GT(take->manifest().cameras[0].lastSequence, 65535u);
}

TEST_F(Aravis, CapabilitiesAndBadRequests)
{
	auto source = openSource(aravisCamera("fake", "Fake_1"));
	ASSERT_TRUE(source) << source.error().message;
	const Capabilities caps = (*source)->capabilities();
	EXPECT_NE(std::find(caps.formats.begin(), caps.formats.end(), PixelFormat::BayerRggb8),
	          caps.formats.end());
	EXPECT_TRUE(caps.exposure);
	source->reset();

	auto missing = openSource(aravisCamera("ghost", "NoSuchCamera"));
	ASSERT_FALSE(missing);
	EXPECT_EQ(missing.error().code, timeslice::core::ErrorCode::NotFound);
	EXPECT_NE(missing.error().message.find("NoSuchCamera"), std::string::npos)
	        << missing.error().message;
	CameraConfig huge = aravisCamera("big", "Fake_1");
	huge.width = 9000;
	auto tooBig = openSource(huge);
	ASSERT_FALSE(tooBig);
	EXPECT_NE(tooBig.error().message.find("big"), std::string::npos);
}

TEST_F(Aravis, GigEFakeOnLoopbackTwentySecondsEveryFrame)
{
	SKIP_UNDER_THREAD_SANITIZER();
	if (!fs::exists(kFakeTool))
		GTEST_SKIP() << kFakeTool << " is not installed (Debian package aravis-tools-cli)";
	FakeGigECamera fake;
	const CameraConfig config = aravisCamera("gige", "127.0.0.1");
	{
		auto probe = openWhenReady(config);
		ASSERT_TRUE(probe) << probe.error().message;
	}
	Rig rig;
	rig.cameras = { config };
	RecorderOptions options;
	options.durationS = 20;
	auto summary = record(rig, dir_ / "take", options);
	ASSERT_TRUE(summary) << summary.error().message;
	EXPECT_EQ(summary->manifest.stopReason, "duration");
	auto take = TakeReader::open(dir_ / "take");
	ASSERT_TRUE(take) << take.error().message;
	const auto &cam = take->manifest().cameras[0];
	// 25 frames/s for 20 s: the fake's own timer may run slow on a loaded
	// machine (fewer frames made, none lost), so the bound is loose; the
	// frames must span the take and follow one another without a gap.
	EXPECT_GE(cam.frames, 400u);
	EXPECT_LE(cam.frames, 501u);
	EXPECT_GE(cam.lastDeviceNs - cam.firstDeviceNs, 18'500'000'000ll);
	expectEveryFrame(*take, 0);
	// The ids started near 65400: the take went through the wrap.
	EXPECT_LT(cam.firstSequence, 65535u);
	EXPECT_GT(cam.lastSequence, 65535u);
}

TEST_F(Aravis, AKilledCameraIsLostWhileTheOthersGoOn)
{
	SKIP_UNDER_THREAD_SANITIZER();
	if (!fs::exists(kFakeTool))
		GTEST_SKIP() << kFakeTool << " is not installed (Debian package aravis-tools-cli)";
	FakeGigECamera fake;
	{
		auto probe = openWhenReady(aravisCamera("gige", "127.0.0.1"));
		ASSERT_TRUE(probe) << probe.error().message;
	}
	std::string text = timeslice::test::smallVirtualRig(2, "mono8");
	text.replace(text.find("paced: false"), 12, "paced: true");
	auto rig = parseRig(text, "lost.yaml");
	ASSERT_TRUE(rig) << rig.error().message;
	rig->cameras.push_back(aravisCamera("gige", "127.0.0.1"));
	rig->cameras.back().options["timeout_ms"] = "500";
	const fs::path takeDir = dir_ / "take";
	// Kill the fake camera's process once it has delivered 25 frames.
	std::thread killer([&] {
		for (int i = 0; i < 1000; ++i) {
			std::error_code ec;
			const auto size =
			        fs::file_size(timeslice::core::journalPath(takeDir, "gige"), ec);
			if (!ec && size >= 16 + 25 * 56)
				break;
			std::this_thread::sleep_for(std::chrono::milliseconds(10));
		}
		fake.kill();
	});
	RecorderOptions options;
	options.durationS = 4;
	auto summary = record(*rig, takeDir, options);
	killer.join();
	ASSERT_TRUE(summary) << summary.error().message;
	auto take = TakeReader::open(takeDir);
	ASSERT_TRUE(take) << take.error().message;
	const auto &cams = take->manifest().cameras;
	ASSERT_EQ(cams.size(), 3u);
	for (std::size_t c = 0; c < 2; ++c) {
		EXPECT_FALSE(cams[c].lost);
		// 4 s at 30 frames/s; timing jitter may move one frame across either end.
		EXPECT_GE(cams[c].frames, 119u) << cams[c].id;
		EXPECT_LE(cams[c].frames, 121u) << cams[c].id;
	}
	EXPECT_TRUE(cams[2].lost);
	EXPECT_GE(cams[2].frames, 25u);
	EXPECT_LT(cams[2].frames, 100u);
	ASSERT_FALSE(cams[2].gaps.empty());
	EXPECT_NE(cams[2].gaps.back().reason.find("device lost"), std::string::npos)
	        << cams[2].gaps.back().reason;
	EXPECT_EQ(cams[2].gaps.back().afterSequence, cams[2].lastSequence);
}
