// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The rig manager on virtual rigs: arming previews every camera, a take
// recorded from it holds what `timeslice record` would, and bad input (a
// camera that cannot open, a camera lost mid-take, a take folder that
// cannot be written) gives a clear message and loses nothing.
#include "rig_manager.h"

#include <cstdlib>
#include <fstream>

#include <QSignalSpy>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "studio_test_support.h"
#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::studio;
using timeslice::test::waitUntil;

namespace {

class RigManagerTest : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		timeslice::test::studioApp();
		manager_ = std::make_unique<RigManager>();
		manager_->resize(900, 600);
		takes_ = dir_ / "takes";
		fs::create_directories(takes_);
		manager_->setTakeFolder(takes_);
	}
	void TearDown() override
	{
		manager_->session().stop();
		manager_->session().waitIdle();
		manager_.reset();
		std::error_code ec;
		fs::permissions(takes_, fs::perms::owner_all, ec);
		ScratchDirTest::TearDown();
	}

	timeslice::capture::Rig rig(const std::string &text)
	{
		const fs::path file = dir_ / "rig.yaml";
		std::ofstream(file, std::ios::trunc) << text;
		auto r = timeslice::capture::loadRig(file);
		EXPECT_TRUE(r) << r.error().message;
		return r ? *r : timeslice::capture::Rig {};
	}

	bool idle()
	{
		return waitUntil(
		        [&] { return manager_->session().state() == RigSession::State::Idle; });
	}

	std::unique_ptr<RigManager> manager_;
	fs::path takes_;
};

std::string logOf(const RigManager &m)
{
	return m.logText().toStdString();
}

} // namespace

TEST_F(RigManagerTest, ArmingShowsEveryCameraAndATakeFromArmedComesBackArmed)
{
	ASSERT_TRUE(manager_->setRig(rig(timeslice::test::pacedVirtualRig(4))));
	manager_->arm();
	EXPECT_EQ(manager_->session().state(), RigSession::State::Armed);
	ASSERT_TRUE(waitUntil([&] {
		for (auto *tile : manager_->tiles())
			if (!tile->hasFrame() || tile->status().frames == 0)
				return false;
		return true;
	})) << logOf(*manager_);
	EXPECT_TRUE(fs::is_empty(takes_)) << "arming wrote something";
	// The tile's line carries fps, drops, drift, exposure and gain.
	const std::string stats = manager_->tiles()[0]->statsText().toStdString();
	for (const char *word : { "fps", "dropped", "drift", "exposure", "gain" })
		EXPECT_NE(stats.find(word), std::string::npos) << stats;
	EXPECT_NE(manager_->diskText().toStdString().find("left at this rate"), std::string::npos)
	        << manager_->diskText().toStdString();

	QSignalSpy recorded(manager_.get(), &RigManager::takeRecorded);
	manager_->setSlate({ "7", "C", 4, "from armed" });
	manager_->setTakeDuration(0.5);
	manager_->record();
	ASSERT_TRUE(recorded.wait(20000)) << logOf(*manager_);
	const fs::path dir = recorded.at(0).at(0).toString().toStdString();
	EXPECT_EQ(dir.filename(), "s7_C_take004");
	ASSERT_TRUE(
	        waitUntil([&] { return manager_->session().state() == RigSession::State::Armed; }));
	auto take = timeslice::core::TakeReader::open(dir);
	ASSERT_TRUE(take) << take.error().message;
	EXPECT_TRUE(take->manifest().complete);
	EXPECT_EQ(take->manifest().slate,
	          (timeslice::core::TakeSlate { "7", "C", 4, "from armed" }));
	for (const auto &c : take->manifest().cameras) {
		EXPECT_EQ(c.frames, 15u) << c.id;
		EXPECT_EQ(c.dropped, 0u);
	}
	// The take number counted up; the next name is free.
	EXPECT_EQ(manager_->slate().take, 5);
	EXPECT_EQ(manager_->nextTakeName().toStdString(), "s7_C_take005");
	manager_->stop();
	EXPECT_TRUE(idle());
}

TEST_F(RigManagerTest, ACameraThatCannotOpenStartsNothing)
{
	std::string text = timeslice::test::pacedVirtualRig(2);
	text += "  - id: ghost\n    device: /dev/video9\n";
	ASSERT_TRUE(manager_->setRig(rig(text)));
	QSignalSpy armFailed(&manager_->session(), &RigSession::armFailed);
	manager_->arm();
	ASSERT_TRUE(armFailed.wait(20000));
	EXPECT_TRUE(idle());
	EXPECT_NE(armFailed.at(0).at(0).toString().toStdString().find("/dev/video9"),
	          std::string::npos);
	EXPECT_NE(logOf(*manager_).find("Arming failed"), std::string::npos) << logOf(*manager_);

	QSignalSpy finished(&manager_->session(), &RigSession::takeFinished);
	manager_->record();
	ASSERT_TRUE(finished.wait(20000));
	EXPECT_FALSE(finished.at(0).at(0).toBool());
	EXPECT_TRUE(idle());
	EXPECT_NE(logOf(*manager_).find("Take not recorded"), std::string::npos)
	        << logOf(*manager_);
	EXPECT_TRUE(fs::is_empty(takes_)) << "a failed start left a take behind";
}

TEST_F(RigManagerTest, ACameraLostMidTakeIsShownOnItsTileAndInTheLogWhileTheOthersGoOn)
{
	ASSERT_TRUE(manager_->setRig(
	        rig(timeslice::test::pacedVirtualRig(3, 160, 120, "fail_after: 6"))));
	QSignalSpy recorded(manager_.get(), &RigManager::takeRecorded);
	manager_->setTakeDuration(1.5);
	manager_->record();
	ASSERT_TRUE(recorded.wait(20000)) << logOf(*manager_);
	EXPECT_TRUE(manager_->tiles()[1]->alertText().startsWith(QStringLiteral("LOST: ")))
	        << manager_->tiles()[1]->alertText().toStdString();
	EXPECT_TRUE(manager_->tiles()[0]->alertText().isEmpty());
	EXPECT_NE(logOf(*manager_).find("Camera cam1: LOST"), std::string::npos)
	        << logOf(*manager_);
	auto take =
	        timeslice::core::TakeReader::open(recorded.at(0).at(0).toString().toStdString());
	ASSERT_TRUE(take);
	const auto &cams = take->manifest().cameras;
	EXPECT_EQ(cams[0].frames, 45u);
	EXPECT_EQ(cams[2].frames, 45u);
	EXPECT_EQ(cams[1].frames, 6u);
	EXPECT_TRUE(cams[1].lost);
}

TEST_F(RigManagerTest, ATakeFolderThatCannotBeMadeIsAClearMessage)
{
	ASSERT_TRUE(manager_->setRig(rig(timeslice::test::pacedVirtualRig(2))));
	manager_->setTakeDuration(0.3);
	// A take folder below a plain file cannot be created, whoever runs this.
	std::ofstream(dir_ / "plain-file") << "x";
	manager_->setTakeFolder(dir_ / "plain-file");
	QSignalSpy finished(&manager_->session(), &RigSession::takeFinished);
	manager_->record();
	ASSERT_TRUE(finished.wait(20000));
	EXPECT_FALSE(finished.at(0).at(0).toBool());
	const std::string message = finished.at(0).at(2).toString().toStdString();
	EXPECT_NE(message.find("plain-file"), std::string::npos) << message;
	EXPECT_NE(logOf(*manager_).find("Take not recorded: " + message), std::string::npos);
	EXPECT_TRUE(idle());
}

TEST_F(RigManagerTest, AReadOnlyTakeFolderIsAClearMessage)
{
	if (::geteuid() == 0)
		GTEST_SKIP() << "running as root: a read-only folder is writable to root";
	ASSERT_TRUE(manager_->setRig(rig(timeslice::test::pacedVirtualRig(2))));
	manager_->setTakeDuration(0.3);
	fs::permissions(takes_, fs::perms::owner_read | fs::perms::owner_exec);
	QSignalSpy finished(&manager_->session(), &RigSession::takeFinished);
	manager_->record();
	ASSERT_TRUE(finished.wait(20000));
	EXPECT_FALSE(finished.at(0).at(0).toBool());
	EXPECT_NE(finished.at(0).at(2).toString().toStdString().find(takes_.string()),
	          std::string::npos)
	        << finished.at(0).at(2).toString().toStdString();
	EXPECT_TRUE(fs::is_empty(takes_));
	EXPECT_TRUE(idle());
}

TEST_F(RigManagerTest, TheStudioKeepsWhatTimesliceRecordKeeps)
{
	const char *bin = std::getenv("TIMESLICE_BIN");
	if (!bin || !fs::exists(fs::path(bin) / "timeslice"))
		GTEST_SKIP() << "TIMESLICE_BIN does not hold the timeslice program";
	const auto r = rig(timeslice::test::pacedVirtualRig(3));
	ASSERT_TRUE(manager_->setRig(r));
	QSignalSpy recorded(manager_.get(), &RigManager::takeRecorded);
	manager_->setTakeDuration(1.0);
	manager_->record();
	ASSERT_TRUE(recorded.wait(20000)) << logOf(*manager_);
	const fs::path cliTake = dir_ / "cli" / "take";
	const std::string command = std::string(bin) + "/timeslice record " + r.file.string() +
	                            " --duration 1 --out " + (dir_ / "cli").string() +
	                            " --take take --quiet";
	ASSERT_EQ(std::system(command.c_str()), 0) << command;

	auto studio =
	        timeslice::core::TakeReader::open(recorded.at(0).at(0).toString().toStdString());
	auto cli = timeslice::core::TakeReader::open(cliTake);
	ASSERT_TRUE(studio && cli);
	const auto &a = studio->manifest();
	const auto &b = cli->manifest();
	EXPECT_EQ(a.complete, b.complete);
	EXPECT_EQ(a.stopReason, b.stopReason);
	EXPECT_EQ(a.storage, b.storage);
	EXPECT_EQ(a.rigSnapshot, b.rigSnapshot);
	ASSERT_EQ(a.cameras.size(), b.cameras.size());
	for (std::size_t i = 0; i < a.cameras.size(); ++i) {
		const auto &x = a.cameras[i];
		const auto &y = b.cameras[i];
		EXPECT_EQ(x.id, y.id);
		EXPECT_EQ(x.frames, y.frames) << x.id;
		EXPECT_EQ(x.frames, 30u) << x.id;
		EXPECT_EQ(x.dropped, y.dropped) << x.id;
		EXPECT_EQ(x.sequenceGaps, y.sequenceGaps) << x.id;
		EXPECT_EQ(x.firstSequence, y.firstSequence) << x.id;
		EXPECT_EQ(x.lastSequence, y.lastSequence) << x.id;
		EXPECT_EQ(x.lost, y.lost) << x.id;
		EXPECT_EQ(x.format, y.format);
		EXPECT_EQ(x.width, y.width);
		// The same frames, byte for byte (the virtual scene is deterministic).
		const auto fa = studio->frames(i);
		const auto fb = cli->frames(i);
		ASSERT_EQ(fa.size(), fb.size());
		for (std::size_t k = 0; k < fa.size(); k += 7)
			EXPECT_EQ(*studio->readFrame(i, fa[k]), *cli->readFrame(i, fb[k]));
	}
}

TEST_F(RigManagerTest, ACameraLostWhileArmedIsShownAndTheOthersKeepPreviewing)
{
	ASSERT_TRUE(manager_->setRig(
	        rig(timeslice::test::pacedVirtualRig(3, 160, 120, "fail_after: 4"))));
	manager_->arm();
	ASSERT_TRUE(waitUntil([&] { return manager_->tiles()[1]->status().lost; }))
	        << logOf(*manager_);
	const auto before = manager_->tiles()[0]->status().frames;
	ASSERT_TRUE(waitUntil([&] { return manager_->tiles()[0]->status().frames > before + 5; }));
	EXPECT_EQ(manager_->session().state(), RigSession::State::Armed);
	EXPECT_TRUE(manager_->tiles()[1]->alertText().startsWith(QStringLiteral("LOST: ")));
	EXPECT_NE(logOf(*manager_).find("Camera cam1: LOST"), std::string::npos)
	        << logOf(*manager_);
	EXPECT_TRUE(fs::is_empty(takes_));
	manager_->stop();
	EXPECT_TRUE(idle());
}

TEST_F(RigManagerTest, ADiskBelowTheRigsFloorRecordsNothingAndSaysWhy)
{
	std::string text = timeslice::test::pacedVirtualRig(2);
	text.replace(text.find("min_free_mb: 1"), 14, "min_free_mb: 1000000000000");
	ASSERT_TRUE(manager_->setRig(rig(text)));
	QSignalSpy finished(&manager_->session(), &RigSession::takeFinished);
	manager_->setTakeDuration(0.3);
	manager_->record();
	ASSERT_TRUE(finished.wait(20000));
	EXPECT_FALSE(finished.at(0).at(0).toBool());
	const std::string message = finished.at(0).at(2).toString().toStdString();
	EXPECT_NE(message.find("below the floor"), std::string::npos) << message;
	EXPECT_NE(logOf(*manager_).find("Take not recorded: " + message), std::string::npos);
	EXPECT_TRUE(fs::is_empty(takes_));
	EXPECT_TRUE(idle());
}
