// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take format: round trip, repair after a killed writer (torn journal
// record, torn frame, stale manifest), and clear errors for unreadable takes.
#include "timeslice/core/take.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::core;

namespace {

TakeManifest twoCameras()
{
	TakeManifest m;
	m.name = "t";
	m.startTimeUtc = "2026-12-12T16:00:00Z";
	m.rigSnapshot = "version: 1\n";
	TakeCamera a;
	a.id = "a";
	a.backend = "virtual";
	a.format = PixelFormat::BayerRggb8;
	a.width = 8;
	a.height = 6;
	a.rate = 30;
	TakeCamera b = a;
	b.id = "b";
	b.format = PixelFormat::Bgr8;
	m.cameras = { a, b };
	return m;
}

std::vector<std::uint8_t> pattern(std::size_t size, std::uint64_t seq, int cam)
{
	std::vector<std::uint8_t> v(size);
	for (std::size_t i = 0; i < size; ++i)
		v[i] = static_cast<std::uint8_t>(i * 7 + seq * 13 +
		                                 static_cast<std::uint64_t>(cam) * 101);
	return v;
}

class Take : public timeslice::test::ScratchDirTest
{
protected:
	/// Writes \p n frames per camera (sequence 10, 11, 13, ...: one gap after
	/// 11) and one dropped frame on camera b; leaves the manifest as created
	/// unless \p finish.
	void record(int n, bool finish)
	{
		TakeManifest m = twoCameras();
		auto writer = TakeWriter::create(take_, m);
		ASSERT_TRUE(writer) << writer.error().message;
		for (int c = 0; c < 2; ++c) {
			const auto &cam = m.cameras[static_cast<std::size_t>(c)];
			const std::size_t size = frameBytes(cam.format, cam.width, cam.height);
			for (int i = 0; i < n; ++i) {
				const std::uint64_t seq =
				        10 + static_cast<std::uint64_t>(i) + (i >= 2 ? 1 : 0);
				auto data = pattern(size, seq, c);
				ASSERT_TRUE((*writer)
				                    ->camera(static_cast<std::size_t>(c))
				                    .writeFrame(seq, 1000 * i, 2000 * i,
				                                data.data(), size));
			}
		}
		ASSERT_TRUE((*writer)->camera(1).recordDropped(100, 5, 6));
		if (finish) {
			m.complete = true;
			m.stopReason = "duration";
			// Statistics as the recorder keeps them: those of the journals.
			auto reader = TakeReader::open(take_);
			ASSERT_TRUE(reader);
			m.cameras = reader->manifest().cameras;
			ASSERT_TRUE((*writer)->writeManifest(m));
		}
	}
	fs::path take_;

	void SetUp() override
	{
		ScratchDirTest::SetUp();
		take_ = dir_ / "take";
	}
};

} // namespace

TEST(PixelFormat, NamesRoundTripAndSizes)
{
	for (auto f : { PixelFormat::Mono8, PixelFormat::Bgr8, PixelFormat::BayerRggb8 }) {
		auto parsed = parsePixelFormat(pixelFormatName(f));
		ASSERT_TRUE(parsed);
		EXPECT_EQ(*parsed, f);
	}
	EXPECT_FALSE(parsePixelFormat("yuv420"));
	EXPECT_EQ(frameBytes(PixelFormat::Bgr8, 4, 2), 24u);
	EXPECT_EQ(frameBytes(PixelFormat::BayerRggb8, 4, 2), 8u);
}

TEST(PixelFormat, BayerRggbDemosaicsToTheRightColours)
{
	// A pure red scene seen through an RGGB filter: only the (even, even)
	// sites see light.
	cv::Mat raw(8, 8, CV_8UC1, cv::Scalar(0));
	for (int y = 0; y < 8; y += 2)
		for (int x = 0; x < 8; x += 2)
			raw.at<std::uint8_t>(y, x) = 200;
	const cv::Mat bgr = frameToBgr(PixelFormat::BayerRggb8, raw);
	const cv::Vec3b centre = bgr.at<cv::Vec3b>(4, 4);
	EXPECT_GT(centre[2], 150);
	EXPECT_LT(centre[0], 20);
	EXPECT_LT(centre[1], 20);
}

TEST_F(Take, RoundTripIsBitExactAndKeepsStatistics)
{
	record(5, true);
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_TRUE(reader->repairNote().empty()) << reader->repairNote();
	EXPECT_TRUE(reader->manifest().complete);
	ASSERT_EQ(reader->manifest().cameras.size(), 2u);
	for (std::size_t c = 0; c < 2; ++c) {
		const auto &cam = reader->manifest().cameras[c];
		EXPECT_EQ(cam.frames, 5u);
		// Camera b's dropped frame 100 follows 15: 84 more frames skipped.
		EXPECT_EQ(cam.sequenceGaps, c == 0 ? 1u : 1u + 84u);
		EXPECT_EQ(cam.firstSequence, 10u);
		EXPECT_EQ(cam.lastSequence, 15u);
		const auto frames = reader->frames(c);
		ASSERT_EQ(frames.size(), 5u);
		for (const auto &r : frames) {
			auto data = reader->readFrame(c, r);
			ASSERT_TRUE(data);
			EXPECT_EQ(*data, pattern(r.size, r.sequence, static_cast<int>(c)));
		}
	}
	EXPECT_EQ(reader->manifest().cameras[1].dropped, 1u);
	auto idx = reader->cameraIndex("b");
	ASSERT_TRUE(idx);
	EXPECT_EQ(*idx, 1u);
	EXPECT_FALSE(reader->cameraIndex("zz"));
}

TEST_F(Take, NeverOverwritesAnExistingFolder)
{
	fs::create_directories(take_);
	std::ofstream(take_ / "keep.txt") << "x";
	auto writer = TakeWriter::create(take_, twoCameras());
	ASSERT_FALSE(writer);
	EXPECT_NE(writer.error().message.find(take_.string()), std::string::npos);
	EXPECT_TRUE(fs::exists(take_ / "keep.txt"));
	EXPECT_FALSE(fs::exists(take_ / "manifest.json"));
}

TEST_F(Take, RejectsDuplicateAndUnsafeCameraIds)
{
	TakeManifest m = twoCameras();
	m.cameras[1].id = "a";
	EXPECT_FALSE(TakeWriter::create(take_, m));
	m.cameras[1].id = "../x";
	EXPECT_FALSE(TakeWriter::create(take_, m));
	EXPECT_FALSE(fs::exists(take_));
}

TEST_F(Take, RepairsTheManifestOfAKilledWriter)
{
	record(4, false);
	// A killed writer: half a journal record and half a frame at the ends.
	{
		std::ofstream j(journalPath(take_, "a"), std::ios::binary | std::ios::app);
		j.write("\x01\x00\x00\x00garbage", 11);
		std::ofstream f(framesPath(take_, "a"), std::ios::binary | std::ios::app);
		f.write("torn", 4);
	}
	const auto journalBytes = fs::file_size(journalPath(take_, "a"));
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_FALSE(reader->repairNote().empty());
	const auto &m = reader->manifest();
	EXPECT_TRUE(m.repaired);
	EXPECT_FALSE(m.complete);
	EXPECT_EQ(m.cameras[0].frames, 4u);
	EXPECT_EQ(m.cameras[1].frames, 4u);
	EXPECT_EQ(m.cameras[1].dropped, 1u);
	// Reading wrote nothing: the torn ends are still there.
	EXPECT_EQ(fs::file_size(framesPath(take_, "a")), 4u * 48u + 4u);
	EXPECT_EQ(fs::file_size(journalPath(take_, "a")), journalBytes);
	auto changes = repairTake(take_);
	ASSERT_TRUE(changes) << changes.error().message;
	EXPECT_FALSE(changes->empty());
	EXPECT_EQ(fs::file_size(framesPath(take_, "a")), 4u * 48u);
	EXPECT_EQ(fs::file_size(journalPath(take_, "a")), journalBytes - 11u);
	// The repair was written: a second open needs none, and reads the same.
	auto again = TakeReader::open(take_);
	ASSERT_TRUE(again);
	EXPECT_TRUE(again->repairNote().empty()) << again->repairNote();
	EXPECT_EQ(again->manifest().cameras[0].frames, 4u);
	for (const auto &r : again->frames(0)) {
		auto data = again->readFrame(0, r);
		ASSERT_TRUE(data);
		EXPECT_EQ(*data, pattern(r.size, r.sequence, 0));
	}
}

TEST_F(Take, DropsAJournalRecordWhoseFrameIsCut)
{
	record(3, true);
	// The last frame's bytes lost half their length (its record survived).
	const auto size = fs::file_size(framesPath(take_, "b"));
	fs::resize_file(framesPath(take_, "b"), size - 10);
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader);
	EXPECT_EQ(reader->manifest().cameras[1].frames, 2u);
	EXPECT_FALSE(reader->repairNote().empty());
	// Without repair nothing was written.
	EXPECT_EQ(fs::file_size(framesPath(take_, "b")), size - 10);
}

TEST_F(Take, UnreadableTakesNameTheFile)
{
	auto missing = TakeReader::open(dir_ / "nope");
	ASSERT_FALSE(missing);
	EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
	EXPECT_NE(missing.error().message.find("nope"), std::string::npos);

	record(2, true);
	std::ofstream(journalPath(take_, "b"), std::ios::binary | std::ios::trunc)
	        << "not a journal";
	auto badJournal = TakeReader::open(take_);
	ASSERT_FALSE(badJournal);
	EXPECT_EQ(badJournal.error().code, ErrorCode::InvalidData);
	EXPECT_NE(badJournal.error().message.find(journalPath(take_, "b").string()),
	          std::string::npos)
	        << badJournal.error().message;

	std::ofstream(take_ / "manifest.json", std::ios::trunc) << "{ \"format\": ";
	auto badJson = TakeReader::open(take_);
	ASSERT_FALSE(badJson);
	EXPECT_NE(badJson.error().message.find("manifest.json"), std::string::npos);

	std::ofstream(take_ / "manifest.json", std::ios::trunc)
	        << R"({"format": "timeslice-take", "version": 99, "cameras": []})";
	auto future = TakeReader::open(take_);
	ASSERT_FALSE(future);
	EXPECT_NE(future.error().message.find("version 99"), std::string::npos);

	fs::remove(take_ / "manifest.json");
	auto noManifest = TakeReader::open(take_);
	ASSERT_FALSE(noManifest);
	EXPECT_NE(noManifest.error().message.find("manifest.json"), std::string::npos);
}

TEST(TakeManifest, RefusesIdsOutsideTheTakeDuplicatesAndHugeFrames)
{
	// Camera ids that would lead out of the take, twice the same id, and a
	// frame size no camera has are refused before any file is opened.
	const auto manifestWith = [](const std::string &id, const std::string &id2, int width) {
		TakeManifest m = twoCameras();
		m.cameras[0].id = id;
		m.cameras[1].id = id2;
		m.cameras[0].width = width;
		return manifestToJson(m);
	};
	for (const auto &[text, expected] :
	     { std::pair { manifestWith("../outside", "b", 8), "'../outside'" },
	       std::pair { manifestWith("/etc", "b", 8), "'/etc'" },
	       std::pair { manifestWith("b", "b", 8), "two cameras share the id 'b'" },
	       std::pair { manifestWith("a", "b", 20000), "20000x6" } }) {
		auto bad = manifestFromJson(text, "bad.json");
		ASSERT_FALSE(bad) << expected;
		EXPECT_NE(bad.error().message.find(expected), std::string::npos)
		        << bad.error().message;
	}
}

namespace {

/// Three cameras, one per pixel format, at an odd size (rows that are not
/// a multiple of any alignment), stored as FFV1.
TakeManifest ffv1Cameras(const Ffv1Options &options)
{
	TakeManifest m = twoCameras();
	m.storage = "ffv1";
	m.ffv1 = options;
	TakeCamera mono = m.cameras[0];
	mono.id = "m";
	mono.format = PixelFormat::Mono8;
	m.cameras.push_back(mono);
	for (auto &c : m.cameras) {
		c.width = 37;
		c.height = 21;
	}
	return m;
}

/// A frame with texture, flat areas and noise, as a camera sees a scene.
std::vector<std::uint8_t> scene(std::size_t size, std::uint64_t seq, int cam)
{
	std::vector<std::uint8_t> v(size);
	std::uint32_t noise = static_cast<std::uint32_t>(seq * 2654435761u + cam * 97u + 1u);
	for (std::size_t i = 0; i < size; ++i) {
		noise = noise * 1664525u + 1013904223u;
		const auto base = static_cast<std::uint8_t>((i / 5 + seq * 3) % 200);
		v[i] = static_cast<std::uint8_t>(base + ((noise >> 24) & 7u));
	}
	if (size > 2) {
		v[0] = 0;
		v[1] = 255;
	}
	return v;
}

/// Writes \p n frames per camera of \p m (sequences 1..n); finishes the
/// take (complete manifest) when \p finish. Returns each packet's size.
std::vector<std::vector<std::uint32_t>> writeScene(const fs::path &take, TakeManifest m, int n,
                                                   bool finish)
{
	std::vector<std::vector<std::uint32_t>> sizes(m.cameras.size());
	auto writer = TakeWriter::create(take, m);
	EXPECT_TRUE(writer) << writer.error().message;
	if (!writer)
		return sizes;
	for (std::size_t c = 0; c < m.cameras.size(); ++c) {
		const auto &cam = m.cameras[c];
		const std::size_t size = frameBytes(cam.format, cam.width, cam.height);
		for (int i = 1; i <= n; ++i) {
			const auto seq = static_cast<std::uint64_t>(i);
			const auto data = scene(size, seq, static_cast<int>(c));
			auto r = (*writer)->camera(c).writeFrame(seq, 1000 * i, 2000 * i,
			                                         data.data(), size);
			EXPECT_TRUE(r) << r.error().message;
			if (r)
				sizes[c].push_back(r->size);
		}
	}
	if (finish) {
		m.complete = true;
		m.stopReason = "duration";
		auto reader = TakeReader::open(take);
		EXPECT_TRUE(reader);
		if (reader)
			m.cameras = reader->manifest().cameras;
		EXPECT_TRUE((*writer)->writeManifest(m));
	}
	return sizes;
}

void expectScene(const TakeReader &reader, int n)
{
	for (std::size_t c = 0; c < reader.manifest().cameras.size(); ++c) {
		const auto &cam = reader.manifest().cameras[c];
		const auto frames = reader.frames(c);
		ASSERT_EQ(frames.size(), static_cast<std::size_t>(n)) << cam.id;
		for (const auto &r : frames) {
			auto data = reader.readFrame(c, r);
			ASSERT_TRUE(data) << data.error().message;
			ASSERT_EQ(*data, scene(frameBytes(cam.format, cam.width, cam.height),
			                       r.sequence, static_cast<int>(c)))
			        << cam.id << " (" << pixelFormatName(cam.format) << ") frame "
			        << r.sequence;
		}
	}
}

} // namespace

TEST_F(Take, Ffv1RoundTripIsBitExactForEveryPixelFormat)
{
	if (!ffv1StorageAvailable()) {
		// A build without FFmpeg refuses the storage by name, leaving nothing.
		auto writer = TakeWriter::create(take_, ffv1Cameras({}));
		ASSERT_FALSE(writer);
		EXPECT_EQ(writer.error().code, ErrorCode::Unsupported);
		EXPECT_NE(writer.error().message.find("ffv1"), std::string::npos);
		EXPECT_FALSE(fs::exists(take_));
		return;
	}
	// The default (Golomb-Rice, small contexts) and the other coder and
	// context model: both decode to the input, and the manifest says which.
	const Ffv1Options variants[] = { {}, { 1, 1, "range_def" } };
	for (const auto &options : variants) {
		const fs::path take = take_ / options.coder;
		const auto sizes = writeScene(take, ffv1Cameras(options), 4, true);
		auto reader = TakeReader::open(take);
		ASSERT_TRUE(reader) << reader.error().message;
		EXPECT_TRUE(reader->repairNote().empty()) << reader->repairNote();
		EXPECT_EQ(reader->manifest().storage, "ffv1");
		EXPECT_EQ(reader->manifest().ffv1.coder, options.coder);
		EXPECT_EQ(reader->manifest().ffv1.contextModel, options.contextModel);
		EXPECT_EQ(reader->manifest().ffv1.version, 1);
		expectScene(*reader, 4);
		for (std::size_t c = 0; c < 3; ++c) {
			const auto &cam = reader->manifest().cameras[c];
			EXPECT_FALSE(fs::exists(framesPath(take, cam.id)));
			std::uintmax_t total = 0;
			for (auto s : sizes[c])
				total += s;
			EXPECT_EQ(fs::file_size(framesPath(take, cam.id, "ffv1")), total);
			// Packets, not frames: the records say where each one is.
			const auto frames = reader->frames(c);
			EXPECT_EQ(frames[1].offset, frames[0].size);
			EXPECT_NE(frames[0].size, frameBytes(cam.format, cam.width, cam.height));
		}
	}
}

TEST_F(Take, Ffv1KilledWriterIsRepairedAndKeepsEveryAcknowledgedFrame)
{
	if (!ffv1StorageAvailable())
		GTEST_SKIP() << "built without FFmpeg: no FFV1 storage";
	const auto sizes = writeScene(take_, ffv1Cameras({}), 4, false);
	// Killed while writing a fifth packet (half of it on disk, no record)
	// and its record's first bytes.
	const fs::path frames = framesPath(take_, "b", "ffv1");
	const auto before = fs::file_size(frames);
	{
		std::ifstream in(frames, std::ios::binary);
		std::vector<char> first(sizes[1][0] / 2);
		in.read(first.data(), static_cast<std::streamsize>(first.size()));
		std::ofstream f(frames, std::ios::binary | std::ios::app);
		f.write(first.data(), static_cast<std::streamsize>(first.size()));
		std::ofstream j(journalPath(take_, "b"), std::ios::binary | std::ios::app);
		j.write("\x01\x00\x00\x00torn", 8);
	}
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_TRUE(reader->manifest().repaired);
	EXPECT_NE(reader->repairNote().find("b:"), std::string::npos) << reader->repairNote();
	EXPECT_EQ(fs::file_size(frames), before + sizes[1][0] / 2);
	expectScene(*reader, 4);
	auto changes = repairTake(take_);
	ASSERT_TRUE(changes) << changes.error().message;
	EXPECT_EQ(fs::file_size(frames), before);
	auto again = TakeReader::open(take_);
	ASSERT_TRUE(again);
	EXPECT_TRUE(again->repairNote().empty()) << again->repairNote();
	expectScene(*again, 4);
}

TEST_F(Take, Ffv1CutLastPacketIsDroppedWithItsRecord)
{
	if (!ffv1StorageAvailable())
		GTEST_SKIP() << "built without FFmpeg: no FFV1 storage";
	writeScene(take_, ffv1Cameras({}), 3, true);
	const fs::path frames = framesPath(take_, "m", "ffv1");
	fs::resize_file(frames, fs::file_size(frames) - 10);
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_EQ(reader->manifest().cameras[2].frames, 2u);
	EXPECT_EQ(reader->manifest().cameras[0].frames, 3u);
	for (const auto &r : reader->frames(2)) {
		auto data = reader->readFrame(2, r);
		ASSERT_TRUE(data) << data.error().message;
		EXPECT_EQ(*data, scene(37 * 21, r.sequence, 2));
	}
}

TEST_F(Take, Ffv1OptionsOutOfRangeCreateNothing)
{
	for (const Ffv1Options &options :
	     { Ffv1Options { 3, 0, "rice" }, Ffv1Options { 1, 2, "rice" },
	       Ffv1Options { 1, 0, "huffman" } }) {
		auto writer = TakeWriter::create(take_, ffv1Cameras(options));
		ASSERT_FALSE(writer);
		EXPECT_EQ(writer.error().code, ffv1StorageAvailable() ? ErrorCode::InvalidArgument
		                                                      : ErrorCode::Unsupported);
		EXPECT_FALSE(fs::exists(take_));
	}
	TakeManifest m = twoCameras();
	m.storage = "mkv";
	auto writer = TakeWriter::create(take_, m);
	ASSERT_FALSE(writer);
	EXPECT_NE(writer.error().message.find("raw, ffv1"), std::string::npos);
	EXPECT_FALSE(fs::exists(take_));
}

TEST_F(Take, TheSlateIsKeptAndOldManifestsWithoutOneStillRead)
{
	TakeManifest m = twoCameras();
	m.slate = TakeSlate { "Scene 4", "12B", 7, "wind from the left\nsecond line" };
	auto back = manifestFromJson(manifestToJson(m), "m.json");
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_EQ(back->slate, m.slate);

	// A manifest written before slates existed has no "slate" key at all.
	TakeManifest old = twoCameras();
	const std::string oldText = manifestToJson(old);
	EXPECT_EQ(oldText.find("slate"), std::string::npos);
	auto oldBack = manifestFromJson(oldText, "old.json");
	ASSERT_TRUE(oldBack) << oldBack.error().message;
	EXPECT_TRUE(oldBack->slate.empty());

	// A slate of a later format is refused, naming the file.
	std::string future = manifestToJson(m);
	const auto at = future.find("\"version\": 1", future.find("\"slate\""));
	ASSERT_NE(at, std::string::npos) << future;
	future.replace(at, 12, "\"version\": 5");
	auto refused = manifestFromJson(future, "future.json");
	ASSERT_FALSE(refused);
	EXPECT_EQ(refused.error().code, ErrorCode::InvalidData);
	EXPECT_NE(refused.error().message.find("future.json: take slate version 5"),
	          std::string::npos)
	        << refused.error().message;
}

TEST_F(Take, TheSlateSurvivesTheRepairOfAKilledWriter)
{
	TakeManifest m = twoCameras();
	m.slate = TakeSlate { "1", "A", 3, "" };
	auto writer = TakeWriter::create(take_, m);
	ASSERT_TRUE(writer) << writer.error().message;
	const std::size_t size = frameBytes(m.cameras[0].format, 8, 6);
	auto data = pattern(size, 0, 0);
	ASSERT_TRUE((*writer)->camera(0).writeFrame(0, 0, 0, data.data(), size));
	writer->reset(); // killed: the manifest still says incomplete
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_FALSE(reader->repairNote().empty());
	EXPECT_EQ(reader->manifest().slate, m.slate);
	EXPECT_EQ(reader->manifest().cameras[0].frames, 1u);
}
