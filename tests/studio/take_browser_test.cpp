// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take browser: a recorded take is listed and described with its slate
// and per-camera statistics; video files are imported as a take through
// `timeslice import`, and a file that is no video is refused, leaving nothing.
#include "take_browser.h"

#include <cstdlib>
#include <fstream>

#include <QSignalSpy>
#include <gtest/gtest.h>

#include "../capture/capture_test_support.h"
#include "studio_test_support.h"
#include "test_support.h"
#include "timeslice/capture/recorder.h"

namespace fs = std::filesystem;
using namespace timeslice::studio;

namespace {

class TakeBrowserTest : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		timeslice::test::studioApp();
		browser_ = std::make_unique<TakeBrowser>();
		browser_->resize(1000, 700);
	}
	std::unique_ptr<TakeBrowser> browser_;
};

} // namespace

TEST_F(TakeBrowserTest, DescribesTheSelectedTake)
{
	auto rig = timeslice::capture::parseRig(timeslice::test::smallVirtualRig(2), "t.yaml");
	ASSERT_TRUE(rig);
	timeslice::capture::RecorderOptions options;
	options.maxFramesPerCamera = 9;
	options.slate = { "2", "B", 5, "windy" };
	ASSERT_TRUE(timeslice::capture::record(*rig, dir_ / "take", options));
	QSignalSpy loaded(&browser_->model(), &TakeModel::loaded);
	browser_->setFolder(dir_);
	ASSERT_TRUE(loaded.wait(20000));
	ASSERT_TRUE(timeslice::test::waitUntil([&] { return browser_->selectedRow() == 0; }));
	const std::string text = browser_->detailText().toStdString();
	for (const char *part : { "scene 2 / shot B / take 5", "windy", "<td>c0</td>",
	                          "<td>c1</td>", "<td>9</td>", "stopped: max frames" })
		EXPECT_NE(text.find(part), std::string::npos) << part << " in\n" << text;
}

TEST_F(TakeBrowserTest, ImportsVideoFilesAsATakeAndRefusesWhatIsNoVideo)
{
	const char *bin = std::getenv("TIMESLICE_BIN");
	if (!bin || !fs::exists(fs::path(bin) / "timeslice"))
		GTEST_SKIP() << "TIMESLICE_BIN does not hold the timeslice program";
	if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0)
		GTEST_SKIP() << "no ffmpeg to make the test videos";
	for (const char *name : { "left", "right" }) {
		const std::string command = "ffmpeg -v error -y -f lavfi -i "
		                            "testsrc=size=96x64:rate=10 -t 1 -pix_fmt yuv420p " +
		                            (dir_ / (std::string(name) + ".mp4")).string();
		ASSERT_EQ(std::system(command.c_str()), 0) << command;
	}
	const fs::path takes = dir_ / "takes";
	fs::create_directories(takes);
	browser_->setImportProgram(QString::fromStdString((fs::path(bin) / "timeslice").string()));
	QSignalSpy loaded(&browser_->model(), &TakeModel::loaded);
	browser_->setFolder(takes);
	ASSERT_TRUE(loaded.wait(20000));
	EXPECT_EQ(browser_->model().rowCount(), 0);

	QSignalSpy imported(browser_.get(), &TakeBrowser::imported);
	ASSERT_TRUE(browser_->importFiles({ QString::fromStdString((dir_ / "left.mp4").string()),
	                                    QString::fromStdString((dir_ / "right.mp4").string()) },
	                                  QStringLiteral("imported")));
	EXPECT_FALSE(browser_->importFiles({ QStringLiteral("x") }, QStringLiteral("again")))
	        << "a second import while one runs";
	ASSERT_TRUE(imported.wait(30000));
	ASSERT_TRUE(imported.at(0).at(0).toBool()) << imported.at(0).at(1).toString().toStdString();
	ASSERT_TRUE(loaded.wait(20000));
	ASSERT_EQ(browser_->model().rowCount(), 1);
	const TakeInfo &t = browser_->model().take(0);
	ASSERT_TRUE(t.readable) << t.error.toStdString();
	ASSERT_EQ(t.manifest.cameras.size(), 2u);
	EXPECT_EQ(t.manifest.cameras[0].id, "left");
	EXPECT_EQ(t.manifest.cameras[0].frames, 10u);
	EXPECT_EQ(t.manifest.cameras[1].frames, 10u);
	EXPECT_FALSE(t.thumbnails[1].isNull());

	std::ofstream(dir_ / "notes.mp4") << "not a video";
	ASSERT_TRUE(browser_->importFiles({ QString::fromStdString((dir_ / "notes.mp4").string()) },
	                                  QStringLiteral("bad")));
	ASSERT_TRUE(imported.wait(30000));
	EXPECT_FALSE(imported.at(1).at(0).toBool());
	EXPECT_NE(imported.at(1).at(1).toString().toStdString().find("notes.mp4"),
	          std::string::npos)
	        << imported.at(1).at(1).toString().toStdString();
	EXPECT_FALSE(fs::exists(takes / "bad"));
	std::size_t entries = 0;
	for (const auto &e : fs::directory_iterator(takes))
		entries += e.path().filename() != "imported";
	EXPECT_EQ(entries, 0u) << "a failed import left something behind";
}
