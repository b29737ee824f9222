// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Reading a take: it never writes, damaged frames are reported and never
// returned as good, takes of format version 1 (no data checksums) still
// read, and repairTake() changes only what it says.
#include "timeslice/core/take.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <vector>

#include <gtest/gtest.h>

#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::core;

namespace {

TakeManifest oneCamera(PixelFormat format)
{
	TakeManifest m;
	m.name = "r";
	TakeCamera c;
	c.id = "c";
	c.backend = "virtual";
	c.format = format;
	c.width = 16;
	c.height = 10;
	c.rate = 30;
	m.cameras = { c };
	return m;
}

std::vector<std::uint8_t> bytesOf(std::size_t size, std::uint64_t seq)
{
	std::vector<std::uint8_t> v(size);
	for (std::size_t i = 0; i < size; ++i)
		v[i] = static_cast<std::uint8_t>(i * 11 + seq * 5);
	return v;
}

/// Every file of \p dir with its bytes.
std::map<std::string, std::string> snapshot(const fs::path &dir)
{
	std::map<std::string, std::string> files;
	for (const auto &e : fs::recursive_directory_iterator(dir)) {
		if (!e.is_regular_file())
			continue;
		std::ifstream in(e.path(), std::ios::binary);
		files[fs::relative(e.path(), dir).string()] = std::string(
		        std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
	}
	return files;
}

class TakeRead : public timeslice::test::ScratchDirTest
{
protected:
	/// Writes \p n frames and leaves the take as a killed recorder would.
	void write(int n, const std::string &storage = "raw")
	{
		TakeManifest m = oneCamera(PixelFormat::Mono8);
		m.storage = storage;
		auto writer = TakeWriter::create(take_, m);
		ASSERT_TRUE(writer) << writer.error().message;
		for (int i = 0; i < n; ++i) {
			const auto data = bytesOf(160, static_cast<std::uint64_t>(i));
			ASSERT_TRUE((*writer)->camera(0).writeFrame(
			        static_cast<std::uint64_t>(i), i, i, data.data(), data.size()));
		}
	}
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		take_ = dir_ / "take";
	}
	fs::path take_;
};

/// A journal record in the layout of format version 1 (48 bytes, no data
/// checksum), as takes recorded before version 2 hold them.
std::string recordV1(std::uint64_t seq, std::uint64_t offset, std::uint32_t size)
{
	std::uint8_t b[48] = {};
	const std::uint32_t kind = 1;
	std::memcpy(b, &kind, 4);
	std::memcpy(b + 4, &size, 4);
	std::memcpy(b + 8, &seq, 8);
	const std::int64_t ns = static_cast<std::int64_t>(seq) * 1000;
	std::memcpy(b + 16, &ns, 8);
	std::memcpy(b + 24, &ns, 8);
	std::memcpy(b + 32, &offset, 8);
	std::uint32_t h = 2166136261u;
	for (int i = 0; i < 40; ++i) {
		h ^= b[i];
		h *= 16777619u;
	}
	std::memcpy(b + 40, &h, 4);
	const std::uint32_t marker = 0x4a52'5354;
	std::memcpy(b + 44, &marker, 4);
	return std::string(reinterpret_cast<const char *>(b), 48);
}

} // namespace

TEST_F(TakeRead, OpeningATornTakeChangesNoByteOfIt)
{
	write(5);
	{ // killed mid-frame: half a frame and a torn record at the ends
		std::ofstream(framesPath(take_, "c"), std::ios::binary | std::ios::app) << "half";
		std::ofstream(journalPath(take_, "c"), std::ios::binary | std::ios::app) << "torn";
	}
	const auto before = snapshot(take_);
	for (int i = 0; i < 3; ++i) {
		auto reader = TakeReader::open(take_);
		ASSERT_TRUE(reader) << reader.error().message;
		EXPECT_EQ(reader->frames(0).size(), 5u);
		EXPECT_FALSE(reader->repairNote().empty());
		auto damaged = reader->damagedFrames(0);
		ASSERT_TRUE(damaged);
		EXPECT_TRUE(damaged->empty());
		for (const auto &r : reader->frames(0))
			ASSERT_TRUE(reader->readFrame(0, r));
	}
	EXPECT_EQ(snapshot(take_), before);
}

TEST_F(TakeRead, ADamagedFrameIsReportedNeverReturnedAsGood)
{
	for (const std::string storage : { "raw", "ffv1" }) {
		if (storage == "ffv1" && !ffv1StorageAvailable())
			continue;
		fs::remove_all(take_);
		write(4, storage);
		auto reader = TakeReader::open(take_);
		ASSERT_TRUE(reader);
		ASSERT_TRUE(reader->hasChecksums(0));
		const auto frames = reader->frames(0);
		ASSERT_EQ(frames.size(), 4u);
		{ // one bit of frame 2 flipped on the disk
			std::fstream f(framesPath(take_, "c", storage),
			               std::ios::binary | std::ios::in | std::ios::out);
			f.seekg(static_cast<std::streamoff>(frames[2].offset + frames[2].size / 2));
			char c = 0;
			f.get(c);
			f.seekp(static_cast<std::streamoff>(frames[2].offset + frames[2].size / 2));
			f.put(static_cast<char>(c ^ 0x10));
		}
		auto bad = reader->readFrame(0, frames[2]);
		ASSERT_FALSE(bad) << storage;
		EXPECT_EQ(bad.error().code, ErrorCode::InvalidData);
		EXPECT_NE(bad.error().message.find("frame 2"), std::string::npos);
		EXPECT_NE(bad.error().message.find("damaged"), std::string::npos)
		        << bad.error().message;
		auto damaged = reader->damagedFrames(0);
		ASSERT_TRUE(damaged);
		ASSERT_EQ(damaged->size(), 1u);
		EXPECT_EQ(damaged->front().sequence, 2u);
		for (const std::size_t i : { 0u, 1u, 3u }) {
			auto good = reader->readFrame(0, frames[i]);
			ASSERT_TRUE(good) << good.error().message;
			EXPECT_EQ(*good, bytesOf(160, i));
		}
	}
}

TEST_F(TakeRead, TakesOfVersionOneWithoutChecksumsStillRead)
{
	write(0);
	// Rewrite the take as version 1 wrote it: manifest version 1, journal
	// "TSJOURN1" with 48-byte records.
	TakeManifest m = oneCamera(PixelFormat::Mono8);
	m.version = 1;
	m.complete = true;
	m.stopReason = "duration";
	m.cameras[0].frames = 3;
	m.cameras[0].firstSequence = 0;
	m.cameras[0].lastSequence = 2;
	m.cameras[0].lastHostNs = 2000;
	m.cameras[0].lastDeviceNs = 2000;
	std::ofstream(take_ / "manifest.json", std::ios::trunc) << manifestToJson(m);
	std::string journal = "TSJOURN1";
	const std::uint32_t recordSize = 48, frameSize = 160;
	journal.append(reinterpret_cast<const char *>(&recordSize), 4);
	journal.append(reinterpret_cast<const char *>(&frameSize), 4);
	std::string frames;
	for (std::uint64_t i = 0; i < 3; ++i) {
		journal += recordV1(i, i * 160, 160);
		const auto data = bytesOf(160, i);
		frames.append(data.begin(), data.end());
	}
	std::ofstream(journalPath(take_, "c"), std::ios::binary | std::ios::trunc) << journal;
	std::ofstream(framesPath(take_, "c"), std::ios::binary | std::ios::trunc) << frames;
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_EQ(reader->manifest().version, 1);
	EXPECT_FALSE(reader->hasChecksums(0));
	EXPECT_TRUE(reader->repairNote().empty()) << reader->repairNote();
	ASSERT_EQ(reader->frames(0).size(), 3u);
	for (const auto &r : reader->frames(0)) {
		auto data = reader->readFrame(0, r);
		ASSERT_TRUE(data) << data.error().message;
		EXPECT_EQ(*data, bytesOf(160, r.sequence));
	}
	auto damaged = reader->damagedFrames(0);
	ASSERT_TRUE(damaged);
	EXPECT_TRUE(damaged->empty()) << "without checksums nothing can be told damaged";
}

TEST_F(TakeRead, RepairChangesOnlyWhatItReportsAndKeepsEveryWholeFrame)
{
	write(6);
	std::ofstream(framesPath(take_, "c"), std::ios::binary | std::ios::app) << "half a frame";
	std::ofstream(journalPath(take_, "c"), std::ios::binary | std::ios::app) << "torn";
	auto changes = repairTake(take_);
	ASSERT_TRUE(changes) << changes.error().message;
	std::string all;
	for (const auto &c : *changes)
		all += c + "\n";
	EXPECT_NE(all.find("journal.tsj: trimmed 4 torn bytes"), std::string::npos) << all;
	EXPECT_NE(all.find("frames.raw: trimmed 12 bytes"), std::string::npos) << all;
	EXPECT_NE(all.find("0 -> 6 frames"), std::string::npos) << all;
	auto reader = TakeReader::open(take_);
	ASSERT_TRUE(reader);
	EXPECT_TRUE(reader->repairNote().empty()) << reader->repairNote();
	EXPECT_TRUE(reader->manifest().repaired);
	ASSERT_EQ(reader->frames(0).size(), 6u);
	for (const auto &r : reader->frames(0)) {
		auto data = reader->readFrame(0, r);
		ASSERT_TRUE(data) << data.error().message;
		EXPECT_EQ(*data, bytesOf(160, r.sequence));
	}
	// A second repair finds nothing to do and changes nothing.
	const auto before = snapshot(take_);
	auto none = repairTake(take_);
	ASSERT_TRUE(none);
	EXPECT_TRUE(none->empty());
	EXPECT_EQ(snapshot(take_), before);
}
