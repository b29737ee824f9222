// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take writer's durability: a power cut simulated at many moments (each
// file cut at an arbitrary offset past what was synced, its unsynced pages
// zero-filled at random, as a lost page cache leaves them) loses no frame
// acknowledged before the last sync window, returns no damaged frame as
// good, and loses nothing else that survived; and the recorder's lock.
#include "timeslice/core/take.h"

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::core;

namespace {

constexpr std::int64_t kFrameStepNs = 10'000'000; // frames every 10 ms
constexpr std::int64_t kSyncIntervalNs = 50'000'000; // synced every 50 ms
constexpr std::uint64_t kPage = 4096;
constexpr std::size_t kHeader = 16, kRecord = 56;

TakeManifest rig(const std::string &storage)
{
	TakeManifest m;
	m.name = "power";
	m.storage = storage;
	TakeCamera a;
	a.id = "a";
	a.backend = "virtual";
	a.format = PixelFormat::Mono8;
	a.width = 64; // 3072-byte frames: pages hold parts of two frames
	a.height = 48;
	a.rate = 100;
	TakeCamera b = a;
	b.id = "b";
	b.format = PixelFormat::Bgr8;
	b.width = 37;
	b.height = 29;
	m.cameras = { a, b };
	return m;
}

std::vector<std::uint8_t> frameBytesOf(std::size_t size, std::uint64_t seq, int cam)
{
	std::vector<std::uint8_t> v(size);
	std::uint32_t x = static_cast<std::uint32_t>(seq * 2654435761u + cam * 40503u + 7u);
	for (std::size_t i = 0; i < size; ++i) {
		x = x * 1664525u + 1013904223u;
		v[i] = static_cast<std::uint8_t>((i / 3 + seq) % 180 + ((x >> 28) & 7u));
	}
	return v;
}

/// One frame as written: where its record and bytes lie, and when it was
/// acknowledged on the writer's clock.
struct Written {
	std::uint64_t sequence = 0;
	std::uint64_t slot = 0; ///< Index of its record in the journal.
	std::uint64_t offset = 0, size = 0;
	std::int64_t ackNs = 0;
};

/// A moment to cut at: each file's length then and what was synced.
struct Cut {
	std::int64_t atNs = 0;
	std::uint64_t frameStore[2] = {}, journal[2] = {};
	std::uint64_t frameStoreDurable[2] = {}, journalDurable[2] = {};
};

std::vector<std::uint8_t> readAll(const fs::path &path)
{
	std::ifstream in(path, std::ios::binary);
	return { std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>() };
}

void writeAll(const fs::path &path, const std::vector<std::uint8_t> &bytes)
{
	std::ofstream out(path, std::ios::binary | std::ios::trunc);
	out.write(reinterpret_cast<const char *>(bytes.data()),
	          static_cast<std::streamsize>(bytes.size()));
}

/// What a power cut leaves of a file that was \p length bytes long with its
/// first \p durable bytes synced: cut somewhere past the synced part, maybe
/// longer with zeros (its size reached the disk, its data did not), and its
/// unsynced pages zeroed at random. \p zeroed receives the byte ranges that
/// no longer hold what was written.
std::vector<std::uint8_t>
afterPowerCut(const std::vector<std::uint8_t> &full, std::uint64_t length, std::uint64_t durable,
              std::mt19937 &rng, std::vector<std::pair<std::uint64_t, std::uint64_t>> &zeroed)
{
	std::uniform_int_distribution<std::uint64_t> pick(durable, length);
	const std::uint64_t kept = pick(rng);
	std::uniform_int_distribution<std::uint64_t> pickEnd(kept, length);
	const std::uint64_t end = pickEnd(rng);
	std::vector<std::uint8_t> out(full.begin(),
	                              full.begin() + static_cast<std::ptrdiff_t>(kept));
	out.resize(end, 0);
	zeroed.clear();
	zeroed.emplace_back(kept, ~std::uint64_t { 0 });
	std::bernoulli_distribution lose(0.5);
	for (std::uint64_t page = durable / kPage * kPage; page < kept; page += kPage) {
		if (!lose(rng))
			continue;
		const std::uint64_t from = std::max(page, durable),
		                    to = std::min(page + kPage, kept);
		std::fill(out.begin() + static_cast<std::ptrdiff_t>(from),
		          out.begin() + static_cast<std::ptrdiff_t>(to), 0);
		zeroed.emplace_back(from, to);
	}
	return out;
}

bool intact(std::uint64_t from, std::uint64_t size,
            const std::vector<std::pair<std::uint64_t, std::uint64_t>> &zeroed)
{
	return std::none_of(zeroed.begin(), zeroed.end(), [&](const auto &z) {
		return from < z.second && from + size > z.first;
	});
}

class PowerLoss : public timeslice::test::ScratchDirTest,
                  public ::testing::WithParamInterface<const char *>
{
};

} // namespace

TEST_P(PowerLoss, LosesNothingSyncedReportsDamageAndKeepsWhatSurvived)
{
	const std::string storage = GetParam();
	if (storage == "ffv1" && !ffv1StorageAvailable())
		GTEST_SKIP() << "built without FFmpeg: no FFV1 storage";
	const fs::path take = dir_ / "take";
	const TakeManifest manifest = rig(storage);
	std::int64_t clock = 0;
	TakeWriterOptions options;
	options.syncInterval = std::chrono::milliseconds(kSyncIntervalNs / 1'000'000);
	options.clock = [&clock] { return clock; };
	auto writer = TakeWriter::create(take, manifest, options);
	ASSERT_TRUE(writer) << writer.error().message;
	// The manifest as created (synced): a cut take never got another.
	const auto manifestBytes = readAll(take / "manifest.json");
	const std::string createdManifest(manifestBytes.begin(), manifestBytes.end());
	std::vector<Written> written[2];
	std::vector<Cut> cuts;
	std::uint64_t slots[2] = {};
	auto snapshot = [&] {
		Cut cut;
		cut.atNs = clock;
		for (int c = 0; c < 2; ++c) {
			const auto &cam = (*writer)->camera(static_cast<std::size_t>(c));
			cut.frameStore[c] = cam.bytesWritten();
			cut.journal[c] = kHeader + slots[c] * kRecord;
			cut.frameStoreDurable[c] = cam.durable().frameStoreBytes;
			cut.journalDurable[c] = cam.durable().journalBytes;
		}
		cuts.push_back(cut);
	};
	for (int i = 0; i < 160; ++i) {
		clock += kFrameStepNs;
		const auto seq = static_cast<std::uint64_t>(i);
		for (int c = 0; c < 2; ++c) {
			auto &cam = (*writer)->camera(static_cast<std::size_t>(c));
			const auto &spec = manifest.cameras[static_cast<std::size_t>(c)];
			if (c == 1 && i % 17 == 5) { // a dropped frame now and then
				ASSERT_TRUE(cam.recordDropped(seq, clock, clock));
				++slots[c];
				continue;
			}
			const auto data = frameBytesOf(
			        frameBytes(spec.format, spec.width, spec.height), seq, c);
			auto r = cam.writeFrame(seq, clock, clock, data.data(), data.size());
			ASSERT_TRUE(r) << r.error().message;
			written[c].push_back(
			        Written { seq, slots[c]++, r->offset, r->size, clock });
		}
		if (i % 3 == 1)
			snapshot();
	}
	// Every file as it is now: what each cut saw is a prefix of it (the
	// files only grow).
	std::vector<std::uint8_t> frameStores[2], journals[2];
	for (int c = 0; c < 2; ++c) {
		const auto &id = manifest.cameras[static_cast<std::size_t>(c)].id;
		frameStores[c] = readAll(framesPath(take, id, storage));
		journals[c] = readAll(journalPath(take, id));
	}
	writer->reset();

	std::mt19937 rng(20261220);
	std::size_t damagedSeen = 0, survivorsSeen = 0;
	for (std::size_t k = 0; k < cuts.size(); ++k) {
		const Cut &cut = cuts[k];
		const fs::path copy = dir_ / ("cut" + std::to_string(k));
		fs::create_directories(copy);
		std::ofstream(copy / "manifest.json") << createdManifest;
		std::vector<std::pair<std::uint64_t, std::uint64_t>> lostData[2], lostJournal[2];
		for (int c = 0; c < 2; ++c) {
			const auto &id = manifest.cameras[static_cast<std::size_t>(c)].id;
			fs::create_directories(copy / id);
			writeAll(framesPath(copy, id, storage),
			         afterPowerCut(frameStores[c], cut.frameStore[c],
			                       cut.frameStoreDurable[c], rng, lostData[c]));
			writeAll(journalPath(copy, id),
			         afterPowerCut(journals[c], cut.journal[c], cut.journalDurable[c],
			                       rng, lostJournal[c]));
		}
		auto reader = TakeReader::open(copy);
		ASSERT_TRUE(reader) << "cut " << k << ": " << reader.error().message;
		for (int c = 0; c < 2; ++c) {
			const auto cam = static_cast<std::size_t>(c);
			const auto &spec = manifest.cameras[cam];
			const std::size_t size = frameBytes(spec.format, spec.width, spec.height);
			auto damaged = reader->damagedFrames(cam);
			ASSERT_TRUE(damaged) << damaged.error().message;
			std::vector<std::uint64_t> damagedSeqs;
			for (const auto &r : *damaged)
				damagedSeqs.push_back(r.sequence);
			// Nothing read back is wrong: a frame reads exact or is damaged.
			std::vector<std::uint64_t> present;
			for (const auto &r : reader->frames(cam)) {
				present.push_back(r.sequence);
				auto data = reader->readFrame(cam, r);
				const bool listed =
				        std::find(damagedSeqs.begin(), damagedSeqs.end(),
				                  r.sequence) != damagedSeqs.end();
				if (!data) {
					EXPECT_EQ(data.error().code, ErrorCode::InvalidData);
					EXPECT_NE(data.error().message.find("damaged"),
					          std::string::npos)
					        << data.error().message;
					EXPECT_TRUE(listed)
					        << "cut " << k << " " << spec.id << " frame "
					        << r.sequence << " unreadable but not listed";
					++damagedSeen;
					continue;
				}
				EXPECT_FALSE(listed) << "cut " << k << " frame " << r.sequence;
				ASSERT_EQ(*data, frameBytesOf(size, r.sequence, c))
				        << "cut " << k << " " << spec.id << " frame " << r.sequence
				        << " returned wrong bytes as good";
			}
			for (const auto &w : written[c]) {
				if (w.ackNs > cut.atNs)
					break; // not written yet at this cut
				const bool isPresent = std::find(present.begin(), present.end(),
				                                 w.sequence) != present.end();
				// The documented window: what was acknowledged one sync
				// interval before the cut is on the disk, whatever the cut
				// took.
				if (w.ackNs <= cut.atNs - kSyncIntervalNs) {
					ASSERT_TRUE(isPresent)
					        << "cut " << k << " " << spec.id
					        << ": synced frame " << w.sequence << " lost";
					EXPECT_TRUE(std::find(damagedSeqs.begin(),
					                      damagedSeqs.end(),
					                      w.sequence) == damagedSeqs.end())
					        << "cut " << k << ": synced frame " << w.sequence
					        << " damaged";
				}
				// Nothing else is lost: a frame whose record and bytes both
				// survived the cut is there.
				if (intact(kHeader + w.slot * kRecord, kRecord, lostJournal[c]) &&
				    intact(w.offset, w.size, lostData[c])) {
					EXPECT_TRUE(isPresent) << "cut " << k << " " << spec.id
					                       << ": surviving frame " << w.sequence
					                       << " left out";
					++survivorsSeen;
				}
			}
		}
		// The repair keeps every frame that was readable.
		const auto before = reader->frames(0).size() + reader->frames(1).size();
		auto changes = repairTake(copy);
		ASSERT_TRUE(changes) << changes.error().message;
		auto again = TakeReader::open(copy);
		ASSERT_TRUE(again) << again.error().message;
		EXPECT_TRUE(again->repairNote().empty())
		        << "cut " << k << ": " << again->repairNote();
		EXPECT_EQ(again->frames(0).size() + again->frames(1).size(), before) << "cut " << k;
	}
	// The simulation did cut into frames and did keep some past the window.
	EXPECT_GT(damagedSeen, 0u);
	EXPECT_GT(survivorsSeen, 0u);
	std::printf("%zu cuts (%s): %zu damaged frames reported, %zu surviving frames kept\n",
	            cuts.size(), storage.c_str(), damagedSeen, survivorsSeen);
}

INSTANTIATE_TEST_SUITE_P(Storage, PowerLoss, ::testing::Values("raw", "ffv1"));

namespace {

class TakeLock : public timeslice::test::ScratchDirTest
{
};

} // namespace

TEST_F(TakeLock, ASecondWriterIsRefusedAndReadersSeeTheTakeIsRecording)
{
	const fs::path take = dir_ / "take";
	auto writer = TakeWriter::create(take, rig("raw"));
	ASSERT_TRUE(writer) << writer.error().message;
	auto second = TakeWriter::create(take, rig("raw"));
	ASSERT_FALSE(second);
	EXPECT_EQ(second.error().code, ErrorCode::Busy);
	EXPECT_NE(second.error().message.find("another recorder"), std::string::npos)
	        << second.error().message;
	EXPECT_NE(second.error().message.find("pid " + std::to_string(::getpid())),
	          std::string::npos)
	        << second.error().message;

	const auto data = frameBytesOf(64 * 48, 1, 0);
	ASSERT_TRUE((*writer)->camera(0).writeFrame(1, 0, 0, data.data(), data.size()));
	auto live = TakeReader::open(take);
	ASSERT_TRUE(live) << live.error().message;
	EXPECT_TRUE(live->recording());
	EXPECT_NE(live->recorder().find("pid"), std::string::npos) << live->recorder();
	EXPECT_TRUE(live->repairNote().empty()) << live->repairNote();
	EXPECT_EQ(live->frames(0).size(), 1u);
	auto refused = repairTake(take);
	ASSERT_FALSE(refused);
	EXPECT_EQ(refused.error().code, ErrorCode::Busy);

	writer->reset(); // the recorder ends (or dies): the lock goes with it
	auto after = TakeReader::open(take);
	ASSERT_TRUE(after);
	EXPECT_FALSE(after->recording());
	EXPECT_FALSE(after->repairNote().empty()) << "never closed: its manifest is stale";
	auto repaired = repairTake(take);
	ASSERT_TRUE(repaired) << repaired.error().message;
	EXPECT_FALSE(repaired->empty());
	auto third = TakeWriter::create(take, rig("raw"));
	ASSERT_FALSE(third);
	EXPECT_EQ(third.error().code, ErrorCode::InvalidArgument) << "exists, but nobody holds it";
}

TEST_F(TakeLock, SyncsOnScheduleAndEveryFrameAtZero)
{
	for (const int intervalMs : { 0, 30 }) {
		const fs::path take = dir_ / ("take" + std::to_string(intervalMs));
		std::int64_t clock = 0;
		TakeWriterOptions options;
		options.syncInterval = std::chrono::milliseconds(intervalMs);
		options.clock = [&clock] { return clock; };
		auto writer = TakeWriter::create(take, rig("raw"), options);
		ASSERT_TRUE(writer) << writer.error().message;
		auto &cam = (*writer)->camera(0);
		const auto data = frameBytesOf(64 * 48, 1, 0);
		std::vector<std::uint64_t> durableAfter;
		for (int i = 1; i <= 8; ++i) {
			clock += kFrameStepNs;
			ASSERT_TRUE(cam.writeFrame(static_cast<std::uint64_t>(i), clock, clock,
			                           data.data(), data.size()));
			durableAfter.push_back(cam.durable().records);
		}
		if (intervalMs == 0) {
			EXPECT_EQ(durableAfter,
			          (std::vector<std::uint64_t> { 1, 2, 3, 4, 5, 6, 7, 8 }));
		} else {
			// Synced at the first frame 30 ms after the last sync (frames
			// at 10, 20, ... ms; the take was created at 0).
			EXPECT_EQ(durableAfter,
			          (std::vector<std::uint64_t> { 0, 0, 3, 3, 3, 6, 6, 6 }));
			EXPECT_EQ(cam.durable().frameStoreBytes, 6u * data.size());
			clock += 5 * kFrameStepNs; // an idle writer syncs when due
			ASSERT_TRUE(cam.syncIfDue());
			EXPECT_EQ(cam.durable().records, 8u);
		}
		auto manifest = TakeReader::open(take);
		ASSERT_TRUE(manifest);
		EXPECT_EQ(manifest->manifest().syncIntervalMs, intervalMs);
	}
}
