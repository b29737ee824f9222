// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The studio driven as a user would, under an X server (xcb): a virtual
// 4-camera rig is loaded, a 3 s take recorded with the keyboard (F6, F7),
// the take appears in the browser with 4 cameras and 0 drops, is opened in
// the viewer and stepped through, and reads back complete from disk.
//
// Without a DISPLAY the test starts its own X server with xvfb-run and runs
// itself there; where none can be started it skips, saying so.
#include "main_window.h"

#include <cstdlib>
#include <fstream>

#include <QSignalSpy>
#include <gtest/gtest.h>
#include <unistd.h>

#include "studio_test_support.h"
#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::studio;
using timeslice::test::waitUntil;

namespace {

class StudioGui : public timeslice::test::ScratchDirTest
{
};

bool haveXvfbRun()
{
	return std::system("command -v xvfb-run >/dev/null 2>&1") == 0;
}

} // namespace

TEST_F(StudioGui, RecordsAFourCameraTakeAndStepsThroughIt)
{
	if (qEnvironmentVariableIsEmpty("DISPLAY")) {
		if (!haveXvfbRun())
			GTEST_SKIP() << "no DISPLAY and no xvfb-run: no X server for the GUI test";
		// Run this test again inside a fresh X server.
		const std::string self = fs::read_symlink("/proc/self/exe").string();
		const std::string command =
		        "QT_QPA_PLATFORM=xcb xvfb-run -a -s '-screen 0 1600x1000x24' " + self +
		        " --gtest_filter=StudioGui.* > " + (dir_ / "child.txt").string() + " 2>&1";
		const int status = std::system(command.c_str());
		std::ifstream in(dir_ / "child.txt");
		const std::string output(std::istreambuf_iterator<char>(in), {});
		if (output.find("cannot open display") != std::string::npos ||
		    output.find("could not connect to display") != std::string::npos ||
		    output.find("Xvfb failed to start") != std::string::npos)
			GTEST_SKIP() << "no X server could be started:\n" << output;
		EXPECT_EQ(status, 0) << output;
		EXPECT_NE(output.find("[  PASSED  ] 1 test"), std::string::npos) << output;
		return;
	}
	qputenv("QT_QPA_PLATFORM", "xcb");
	timeslice::test::studioApp();
	ASSERT_EQ(QGuiApplication::platformName().toStdString(), "xcb");

	const fs::path rigFile = dir_ / "rig4.yaml";
	std::ofstream(rigFile) << timeslice::test::pacedVirtualRig(4, 320, 240);
	const fs::path takes = dir_ / "takes";
	StudioOptions options;
	options.rigFile = rigFile;
	options.takesDir = takes;
	options.persist = false;
	MainWindow window(options);
	window.resize(1280, 800);
	window.show();
	ASSERT_TRUE(QTest::qWaitForWindowExposed(&window));
	ASSERT_EQ(window.editor().file(), rigFile);
	ASSERT_EQ(window.manager().tiles().size(), 4u);

	// Record with the keyboard: F6 starts, F7 stops after 3 s of status.
	QSignalSpy recorded(&window.manager(), &RigManager::takeRecorded);
	// Xvfb has no window manager to give the window focus.
	QApplication::setActiveWindow(&window);
	QTest::keyClick(&window, Qt::Key_F6);
	ASSERT_TRUE(waitUntil([&] {
		return window.manager().session().state() == RigSession::State::Recording;
	}));
	double elapsed = 0;
	QObject::connect(
	        &window.manager().session(), &RigSession::status, &window,
	        [&](const timeslice::capture::RecorderStatus &s) { elapsed = s.elapsedS; });
	ASSERT_TRUE(waitUntil([&] { return elapsed >= 3.0; }));
	for (auto *tile : window.manager().tiles())
		EXPECT_TRUE(tile->hasFrame()) << "a tile shows no picture while recording";
	QTest::keyClick(&window, Qt::Key_F7);
	ASSERT_TRUE(recorded.wait(20000)) << window.manager().logText().toStdString();
	const fs::path takeDir = recorded.at(0).at(0).toString().toStdString();

	// The browser lists it: 4 cameras, 0 drops.
	window.pages().setCurrentWidget(&window.browser());
	TakeModel &model = window.browser().model();
	ASSERT_TRUE(waitUntil([&] { return model.rowOf(takeDir) >= 0 && !model.loading(); }));
	const int row = model.rowOf(takeDir);
	EXPECT_EQ(model.data(model.index(row, TakeModel::Cameras), Qt::DisplayRole).toInt(), 4);
	EXPECT_EQ(model.data(model.index(row, TakeModel::Dropped), Qt::DisplayRole).toInt(), 0);
	EXPECT_EQ(model.take(row).thumbnails.size(), 4u);
	ASSERT_TRUE(waitUntil([&] { return window.browser().selectedRow() == row; }));

	// Open it as a user does (double click) and step through its frames.
	const QRect cell = window.browser().view().visualRect(model.index(row, 0));
	QWidget *viewport = window.browser().view().viewport();
	QTest::mouseClick(viewport, Qt::LeftButton, {}, cell.center());
	QTest::mouseDClick(viewport, Qt::LeftButton, {}, cell.center());
	ASSERT_TRUE(waitUntil([&] { return window.pages().currentWidget() == &window.viewer(); }));
	TakeViewer &viewer = window.viewer();
	ASSERT_TRUE(waitUntil([&] { return viewer.shown().step == 0; }));
	const int steps = viewer.steps();
	EXPECT_GE(steps, 90) << "3 s at 30 fps";
	QSignalSpy shown(&viewer, &TakeViewer::frameShown);
	// The arrow keys are the viewer's shortcuts: the focus must be inside it.
	QApplication::setActiveWindow(&window);
	viewer.setFocus();
	for (int k = 1; k <= 5; ++k) {
		QTest::keyClick(&viewer, Qt::Key_Right);
		ASSERT_TRUE(waitUntil([&] { return viewer.shown().step == k; })) << "step " << k;
		ASSERT_EQ(viewer.shown().images.size(), 4u);
		for (std::size_t c = 0; c < 4; ++c) {
			EXPECT_FALSE(viewer.shown().images[c].isNull());
			// Camera 0's k-th frame; the others the nearest in time.
			EXPECT_EQ(viewer.shown().sequences[0],
			          viewer.reader()->frames(0)[k].sequence);
		}
	}
	viewer.showStep(steps - 1);
	ASSERT_TRUE(waitUntil([&] { return viewer.shown().step == steps - 1; }));

	// The take on disk reads back complete, every frame.
	auto take = timeslice::core::TakeReader::open(takeDir);
	ASSERT_TRUE(take) << take.error().message;
	EXPECT_TRUE(take->manifest().complete);
	EXPECT_TRUE(take->repairNote().empty());
	EXPECT_EQ(take->manifest().stopReason, "interrupted");
	ASSERT_EQ(take->manifest().cameras.size(), 4u);
	for (std::size_t c = 0; c < 4; ++c) {
		const auto &cam = take->manifest().cameras[c];
		EXPECT_EQ(cam.dropped, 0u) << cam.id;
		EXPECT_EQ(cam.sequenceGaps, 0u) << cam.id;
		EXPECT_FALSE(cam.lost);
		EXPECT_GE(cam.frames, 90u) << cam.id;
		const auto frames = take->frames(c);
		EXPECT_EQ(frames.size(), cam.frames);
		for (const auto &record : frames)
			ASSERT_TRUE(take->readFrame(c, record))
			        << cam.id << " frame " << record.sequence;
	}
	window.close();
}
