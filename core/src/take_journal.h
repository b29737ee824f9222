// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The journal's bytes and the take's files, shared by the take's writer and
// its reader: record encoding, the data checksum, whole writes and syncs,
// and the recorder's lock.
//
// A journal starts with a 16-byte header: an 8-byte magic, the record size
// and the frame size (u32 each). Version 2 ("TSJOURN2", records of 56
// bytes) stores the XXH3-64 of each frame's stored bytes; version 1
// ("TSJOURN1", 48 bytes, takes of manifest version 1) has no data checksum.
//
//   offset  0  u32 kind          4  u32 size         8  u64 sequence
//          16  i64 device ns    24  i64 host ns     32  u64 offset
//          40  u64 data XXH3-64 (version 2 only)
//   then   u32 FNV-1a of the bytes before it, u32 marker "TSRJ"
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "timeslice/core/internal/file_io.h"
#include "timeslice/core/result.h"
#include "timeslice/core/take.h"

namespace timeslice::core::internal {

constexpr std::size_t kJournalHeaderSize = 16;
constexpr std::size_t kRecordSizeV1 = 48;
constexpr std::size_t kRecordSizeV2 = 56;
/// Largest frame side a take holds (a frame of 16384 x 16384 BGR is 768 MiB).
constexpr int kMaxFrameSide = 16384;

/// \brief Whether \p id can name a camera's folder inside a take: 1 to 64
/// letters, digits, '_', '-' or '.', and not "." or "..".
bool validCameraId(const std::string &id);

/// \brief The journal header of \p version (1 or 2) for frames of \p frameSize bytes.
std::array<std::uint8_t, kJournalHeaderSize> journalHeader(int version, std::size_t frameSize);

/// \brief Record size of journal \p version.
std::size_t recordSize(int version);

/// \brief Encodes \p record in the layout of journal \p version into \p out
/// (recordSize(version) bytes).
void encodeRecord(const JournalRecord &record, int version, std::uint8_t *out);

/// \brief Decodes one record; false when its check or marker fails.
bool decodeRecord(const std::uint8_t *bytes, int version, JournalRecord &record);

/// \brief The checksum journal version 2 keeps of a frame's stored bytes.
std::uint64_t dataChecksum(const std::uint8_t *data, std::size_t size);

/// \brief A journal as found on disk.
struct JournalScan {
	int version = 2; ///< 1: no data checksums.
	std::vector<JournalRecord> records; ///< Every record slot that checks out, in order.
	/// Record slots that do not check out, before the last one that does
	/// (holes a power cut left in the page cache's write-back).
	std::uint64_t badSlots = 0;
	/// Bytes after the last record that checks out (a torn tail).
	std::uint64_t tornBytes = 0;
	std::uint64_t fileBytes = 0;
};

/// \brief Reads the journal at \p path of a camera whose frames have \p frameSize bytes.
/// \retval ErrorCode::NotFound There is no journal.
/// \retval ErrorCode::InvalidData The header is not a Timeslice journal's,
///         or its sizes disagree with \p frameSize.
Result<JournalScan> scanJournal(const std::filesystem::path &path, std::size_t frameSize);

/// \brief The system's text for \p err.
std::string errnoText(int err);

/// \brief fsync()s the folder \p dir (so that names created, renamed or
/// removed in it survive a power cut).
/// \retval ErrorCode::IoError The folder cannot be opened or synced.
Result<void> syncFolder(const std::filesystem::path &dir);

/// \brief The recorder's lock file of take \p dir.
std::filesystem::path lockPath(const std::filesystem::path &dir);

/// \brief Takes the recorder's exclusive lock on take \p dir (an open file
/// description lock on lockPath(), released when the returned descriptor is
/// closed or the process ends) and writes who holds it into the file.
/// \retval ErrorCode::Busy Another recorder holds it; the message says who.
/// \retval ErrorCode::IoError The lock file cannot be created.
Result<int> lockTake(const std::filesystem::path &dir);

/// \brief Who holds the recorder's lock of take \p dir ("pid 123 on host"),
/// or nothing when no live process does. Tests the lock without taking it,
/// and writes nothing.
std::optional<std::string> takeLockHolder(const std::filesystem::path &dir);

} // namespace timeslice::core::internal
