// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The window: the last rig, take folder and slate persist (QSettings), a rig
// that cannot be opened falls back to the built-in one saying why, and the
// rig actions carry their shortcuts.
#include "main_window.h"

#include <fstream>

#include <QSettings>
#include <gtest/gtest.h>

#include "studio_test_support.h"
#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::studio;

namespace {

class MainWindowTest : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		timeslice::test::studioApp();
		QSettings::setPath(QSettings::NativeFormat, QSettings::UserScope,
		                   QString::fromStdString((dir_ / "settings").string()));
		QSettings().clear();
	}
};

} // namespace

TEST_F(MainWindowTest, TheLastRigTakeFolderAndSlateAreRestored)
{
	const fs::path rigFile = dir_ / "two.yaml";
	std::ofstream(rigFile) << timeslice::test::pacedVirtualRig(2);
	const fs::path takes = dir_ / "takes";
	{
		StudioOptions options;
		options.rigFile = rigFile;
		options.takesDir = takes;
		MainWindow window(options);
		window.show();
		window.manager().setSlate({ "12", "4A", 7, "" });
		window.close();
	}
	StudioOptions none;
	MainWindow window(none);
	EXPECT_EQ(window.editor().file(), rigFile);
	EXPECT_EQ(window.manager().session().rig().cameras.size(), 2u);
	EXPECT_EQ(window.manager().takeFolder(), takes);
	EXPECT_EQ(window.browser().model().folder(), takes);
	EXPECT_EQ(window.manager().slate(), (timeslice::core::TakeSlate { "12", "4A", 7, "" }));
	EXPECT_EQ(window.manager().nextTakeName().toStdString(), "s12_4A_take007");
	window.close();
}

TEST_F(MainWindowTest, ARigThatCannotBeOpenedFallsBackToTheBuiltInOne)
{
	const fs::path bad = dir_ / "bad.yaml";
	std::ofstream(bad)
	        << "version: 1\nname: bad\ncameras:\n  - { id: a, backend: virtual, rate: 0 }\n";
	StudioOptions options;
	options.rigFile = bad;
	options.takesDir = dir_ / "takes";
	options.persist = false;
	MainWindow window(options);
	EXPECT_EQ(window.manager().session().rig().name, builtInRig().name);
	EXPECT_EQ(window.manager().tiles().size(), 4u);
	const std::string log = window.manager().logText().toStdString();
	EXPECT_NE(log.find("Cannot open the rig: " + bad.string() + ":4:"), std::string::npos)
	        << log;
	EXPECT_TRUE(window.editor().file().empty()) << "the built-in rig has no file to save over";
}

TEST_F(MainWindowTest, TheRigActionsHaveTheirShortcutsAndNextTakeCountsUp)
{
	StudioOptions options;
	options.takesDir = dir_ / "takes";
	options.persist = false;
	MainWindow window(options);
	EXPECT_EQ(window.armAction()->shortcut(), QKeySequence(Qt::Key_F5));
	EXPECT_EQ(window.recordAction()->shortcut(), QKeySequence(Qt::Key_F6));
	EXPECT_EQ(window.stopAction()->shortcut(), QKeySequence(Qt::Key_F7));
	EXPECT_EQ(window.nextTakeAction()->shortcut(), QKeySequence(Qt::Key_F8));
	const int take = window.manager().slate().take;
	window.nextTakeAction()->trigger();
	EXPECT_EQ(window.manager().slate().take, take + 1);
	EXPECT_EQ(window.pages().count(), 4);
}
