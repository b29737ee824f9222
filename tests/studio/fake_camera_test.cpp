// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A camera unplugged under the studio: Aravis' fake GigE Vision camera runs
// as a process of its own beside two virtual cameras; its process is killed
// while the rig is armed and again while it records. The tile says the
// camera is lost, the log too, and the other cameras go on; the take keeps
// every frame the others delivered.
#include <chrono>
#include <csignal>
#include <fstream>
#include <thread>

#include <QSignalSpy>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../capture/capture_test_support.h"
#include "rig_manager.h"
#include "studio_test_support.h"
#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::studio;
using timeslice::test::waitUntil;

namespace {

constexpr const char *kFakeTool = "/usr/bin/arv-fake-gv-camera-0.8";

/// arv-fake-gv-camera-0.8 on 127.0.0.1, killed (SIGKILL) by kill() or when destroyed.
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

private:
	pid_t pid_ = -1;
};

class FakeCamera : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		if (!timeslice::test::hasBackend("aravis"))
			GTEST_SKIP() << "this build has no aravis backend";
		if (!fs::exists(kFakeTool))
			GTEST_SKIP() << kFakeTool << " is not installed (aravis-tools-cli)";
		timeslice::test::studioApp();
	}

	timeslice::capture::Rig rig()
	{
		// No "defaults:": the virtual cameras' options are not the aravis camera's.
		std::string text =
		        "version: 1\nname: gige\nrecording: { min_free_mb: 1 }\ncameras:\n";
		for (int i = 0; i < 2; ++i)
			text += "  - { id: cam" + std::to_string(i) +
			        ", backend: virtual, format: bgr8, size: [160, 120], rate: 30, "
			        "options: { seed: 3, paced: true } }\n";
		text += "  - id: gige\n    backend: aravis\n    device: 127.0.0.1\n    format: "
		        "mono8\n"
		        "    size: [320, 240]\n    rate: 25\n    options: { timeout_ms: 500 }\n";
		const fs::path file = dir_ / "gige.yaml";
		std::ofstream(file) << text;
		auto r = timeslice::capture::loadRig(file);
		EXPECT_TRUE(r) << r.error().message;
		return r ? *r : timeslice::capture::Rig {};
	}

	/// Starts the fake camera and waits until it answers (up to ~10 s);
	/// the last error when it does not.
	std::string startFake(std::unique_ptr<FakeGigECamera> &fake)
	{
		fake = std::make_unique<FakeGigECamera>();
		timeslice::capture::CameraConfig probe = rig().cameras.back();
		std::string error;
		for (int i = 0; i < 50; ++i) {
			auto source = timeslice::capture::openSource(probe);
			if (source)
				return {};
			error = source.error().message;
			std::this_thread::sleep_for(std::chrono::milliseconds(200));
		}
		return error.empty() ? "no answer" : error;
	}
};

} // namespace

TEST_F(FakeCamera, AKilledCameraIsShownLostWhileArmedAndWhileRecording)
{
	RigManager manager;
	const fs::path takes = dir_ / "takes";
	manager.setTakeFolder(takes);
	ASSERT_TRUE(manager.setRig(rig()));
	auto tile = [&](int i) { return manager.tiles()[static_cast<std::size_t>(i)]; };

	// Armed: the preview loses the camera, the others go on.
	std::unique_ptr<FakeGigECamera> fake;
	ASSERT_EQ(startFake(fake), "") << "the fake GigE camera did not answer";
	manager.arm();
	ASSERT_TRUE(waitUntil([&] { return tile(2)->status().frames >= 10; }))
	        << manager.logText().toStdString();
	fake->kill();
	ASSERT_TRUE(waitUntil([&] { return tile(2)->status().lost; }))
	        << manager.logText().toStdString();
	const auto before = tile(0)->status().frames;
	ASSERT_TRUE(waitUntil([&] { return tile(0)->status().frames > before + 10; }));
	EXPECT_TRUE(tile(2)->alertText().startsWith(QStringLiteral("LOST: ")));
	EXPECT_NE(manager.logText().toStdString().find("Camera gige: LOST"), std::string::npos);
	manager.stop();
	ASSERT_TRUE(
	        waitUntil([&] { return manager.session().state() == RigSession::State::Idle; }));

	// Recording: the same, and the take keeps what everyone delivered.
	ASSERT_EQ(startFake(fake), "") << "the fake GigE camera did not answer";
	QSignalSpy recorded(&manager, &RigManager::takeRecorded);
	manager.record();
	ASSERT_TRUE(waitUntil([&] { return tile(2)->status().frames >= 10; }))
	        << manager.logText().toStdString();
	fake->kill();
	ASSERT_TRUE(waitUntil([&] { return tile(2)->status().lost; }));
	const auto during = tile(1)->status().frames;
	ASSERT_TRUE(waitUntil([&] { return tile(1)->status().frames > during + 10; }));
	EXPECT_EQ(manager.session().state(), RigSession::State::Recording);
	manager.stop();
	ASSERT_TRUE(recorded.wait(20000));
	auto take =
	        timeslice::core::TakeReader::open(recorded.at(0).at(0).toString().toStdString());
	ASSERT_TRUE(take) << take.error().message;
	const auto &cams = take->manifest().cameras;
	ASSERT_EQ(cams.size(), 3u);
	EXPECT_TRUE(take->manifest().complete);
	EXPECT_FALSE(cams[0].lost);
	EXPECT_FALSE(cams[1].lost);
	EXPECT_EQ(cams[0].dropped, 0u);
	EXPECT_TRUE(cams[2].lost);
	EXPECT_GE(cams[2].frames, 10u);
	EXPECT_GT(cams[0].frames, cams[2].frames);
	EXPECT_EQ(take->frames(0).size(), cams[0].frames);
}
