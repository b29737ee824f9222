// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take browser's model: the takes of a folder with their cameras,
// frame and drop statistics, slate, state and a thumbnail per camera;
// unreadable takes are listed as such, and browsing rewrites nothing.
#include "take_model.h"

#include <fstream>

#include <QSignalSpy>
#include <gtest/gtest.h>

#include "../capture/capture_test_support.h"
#include "rig_session.h"
#include "studio_test_support.h"
#include "test_support.h"
#include "timeslice/capture/recorder.h"

namespace fs = std::filesystem;
using namespace timeslice::studio;
using timeslice::capture::RecorderOptions;

namespace {

class TakeModelTest : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		timeslice::test::studioApp();
	}

	timeslice::capture::TakeSummary record(const std::string &rigText, const std::string &name,
	                                       std::uint64_t frames,
	                                       const timeslice::core::TakeSlate &slate = {})
	{
		auto rig = timeslice::capture::parseRig(rigText, "test.yaml");
		EXPECT_TRUE(rig) << rig.error().message;
		RecorderOptions options;
		options.maxFramesPerCamera = frames;
		options.slate = slate;
		auto summary = timeslice::capture::record(*rig, dir_ / name, options);
		EXPECT_TRUE(summary) << summary.error().message;
		return *summary;
	}

	std::string cell(const TakeModel &model, int row, int column)
	{
		return model.data(model.index(row, column), Qt::DisplayRole)
		        .toString()
		        .toStdString();
	}
};

} // namespace

TEST_F(TakeModelTest, ListsEveryTakeWithItsStatisticsSlateAndThumbnails)
{
	const timeslice::core::TakeSlate slate { "4", "12B", 3, "rain" };
	const auto a = record(timeslice::test::smallVirtualRig(3), "a-take", 12, slate);
	// Camera c1 is lost after 5 frames.
	std::string lossy = timeslice::test::smallVirtualRig(2, "mono8");
	const std::string c1 = "  - id: c1\n    options: { start_offset_ms: 3";
	lossy.insert(lossy.find(c1) + c1.size(), ", fail_after: 5");
	const auto b = record(lossy, "b-take", 8);
	fs::create_directories(dir_ / "c-broken");
	std::ofstream(dir_ / "c-broken" / "manifest.json") << "{ not json";
	fs::create_directories(dir_ / "d-not-a-take");
	const std::string manifestBefore = [&] {
		std::ifstream in(dir_ / "b-take" / "manifest.json");
		return std::string(std::istreambuf_iterator<char>(in), {});
	}();

	TakeModel model;
	QSignalSpy loaded(&model, &TakeModel::loaded);
	model.setFolder(dir_);
	ASSERT_TRUE(loaded.wait(20000));
	ASSERT_EQ(model.rowCount(), 3);
	EXPECT_EQ(model.columnCount(), TakeModel::ColumnCount);

	EXPECT_EQ(cell(model, 0, TakeModel::Name), "a-take");
	EXPECT_EQ(cell(model, 0, TakeModel::Slate), "scene 4 / shot 12B / take 3");
	EXPECT_EQ(cell(model, 0, TakeModel::Cameras), "3");
	EXPECT_EQ(cell(model, 0, TakeModel::Frames), "36");
	EXPECT_EQ(cell(model, 0, TakeModel::Dropped), "0");
	EXPECT_EQ(cell(model, 0, TakeModel::State), "complete");
	EXPECT_EQ(model.take(0).manifest.slate, slate);
	// Length: first to last frame of the longest camera, plus one frame.
	double longest = 0;
	for (const auto &c : a.manifest.cameras)
		longest = std::max(longest,
		                   double(c.lastHostNs - c.firstHostNs) / 1e9 + 1.0 / c.rate);
	EXPECT_DOUBLE_EQ(model.take(0).lengthS, longest);

	EXPECT_EQ(cell(model, 1, TakeModel::Name), "b-take");
	EXPECT_EQ(cell(model, 1, TakeModel::Slate), "");
	EXPECT_EQ(cell(model, 1, TakeModel::Cameras), "2");
	std::uint64_t frames = 0;
	for (const auto &c : b.manifest.cameras)
		frames += c.frames;
	EXPECT_EQ(frames, 8u + 5u);
	EXPECT_EQ(cell(model, 1, TakeModel::Frames), std::to_string(frames));
	EXPECT_EQ(model.take(1).lostCameras, 1);
	EXPECT_EQ(cell(model, 1, TakeModel::State), "1 camera(s) lost");

	EXPECT_EQ(cell(model, 2, TakeModel::Name), "c-broken");
	EXPECT_FALSE(model.take(2).readable);
	EXPECT_EQ(cell(model, 2, TakeModel::State), "unreadable");
	EXPECT_NE(model.take(2).error.toStdString().find("manifest.json"), std::string::npos);

	// One thumbnail per camera: the middle frame, decoded (Bayer to colour).
	auto reader = timeslice::core::TakeReader::open(dir_ / "a-take");
	ASSERT_TRUE(reader);
	ASSERT_EQ(model.take(0).thumbnails.size(), 3u);
	for (std::size_t c = 0; c < 3; ++c) {
		const auto records = reader->frames(c);
		auto bytes = reader->readFrame(c, records[records.size() / 2]);
		ASSERT_TRUE(bytes);
		timeslice::capture::Frame f;
		f.format = timeslice::core::PixelFormat::BayerRggb8;
		f.width = 64;
		f.height = 48;
		f.data = *bytes;
		EXPECT_EQ(model.take(0).thumbnails[c], previewImage(f, QSize(160, 120)));
		EXPECT_EQ(model.take(0).thumbnails[c].size(), QSize(64, 48));
	}
	EXPECT_EQ(model.rowOf(dir_ / "b-take"), 1);
	EXPECT_EQ(model.rowOf(dir_ / "nope"), -1);

	// Browsing rewrote nothing.
	std::ifstream in(dir_ / "b-take" / "manifest.json");
	EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), manifestBefore);

	// A new take appears on refresh.
	record(timeslice::test::smallVirtualRig(1), "e-take", 3);
	model.refresh();
	ASSERT_TRUE(loaded.wait(20000));
	EXPECT_EQ(model.rowCount(), 4);
	EXPECT_EQ(cell(model, 3, TakeModel::Frames), "3");
}

TEST_F(TakeModelTest, AKilledRecordersTakeShowsWhatItsJournalsHold)
{
	record(timeslice::test::smallVirtualRig(2), "t", 10);
	// As a killed recorder leaves it: the manifest still says nothing was written.
	auto reader = timeslice::core::TakeReader::open(dir_ / "t");
	ASSERT_TRUE(reader);
	timeslice::core::TakeManifest stale = reader->manifest();
	stale.complete = false;
	for (auto &c : stale.cameras)
		c.frames = 0;
	std::ofstream(dir_ / "t" / "manifest.json", std::ios::trunc)
	        << timeslice::core::manifestToJson(stale);
	const TakeInfo info = readTakeInfo(dir_ / "t");
	ASSERT_TRUE(info.readable) << info.error.toStdString();
	EXPECT_EQ(info.frames, 20u);
	EXPECT_FALSE(info.manifest.complete);
}
