// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// TakeReader, which reads a take without ever writing to it, and
// repairTake(), the one place that trims what a killed recorder or a power
// cut left and rewrites the manifest.
#include <algorithm>
#include <cerrno>
#include <fstream>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include "ffv1_codec.h"
#include "io_internal.h"
#include "take_journal.h"
#include "timeslice/core/take.h"

namespace timeslice::core {

namespace {

namespace fs = std::filesystem;
using internal::errnoText;

bool sameStats(const TakeCamera &a, const TakeCamera &b)
{
	return a.frames == b.frames && a.dropped == b.dropped && a.sequenceGaps == b.sequenceGaps &&
	       a.lost == b.lost && a.firstSequence == b.firstSequence &&
	       a.lastSequence == b.lastSequence && a.lastHostNs == b.lastHostNs &&
	       a.gaps.size() == b.gaps.size();
}

std::string count(std::uint64_t n, const std::string &what)
{
	return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

/// Truncates \p path to \p size bytes and syncs it.
Result<void> truncateDurably(const fs::path &path, std::uint64_t size)
{
	const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
	if (fd < 0)
		return makeError(ErrorCode::IoError, path.string() + ": cannot open to trim (" +
		                                             errnoText(errno) + ")");
	const bool ok = ::ftruncate(fd, static_cast<off_t>(size)) == 0 && ::fsync(fd) == 0;
	const int err = errno;
	::close(fd);
	if (!ok)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot trim (" + errnoText(err) + ")");
	return {};
}

/// Writes a journal of \p records in the layout of \p version atomically.
Result<void> rewriteJournal(const fs::path &path, int version, std::size_t frameSize,
                            const std::vector<JournalRecord> &records)
{
	const std::size_t size = internal::recordSize(version);
	std::string bytes(internal::kJournalHeaderSize + records.size() * size, '\0');
	auto *out = reinterpret_cast<std::uint8_t *>(bytes.data());
	const auto header = internal::journalHeader(version, frameSize);
	std::copy(header.begin(), header.end(), out);
	for (std::size_t i = 0; i < records.size(); ++i)
		internal::encodeRecord(records[i], version, out + header.size() + i * size);
	if (auto ok = internal::writeTextAtomic(path, bytes); !ok)
		return ok;
	return internal::syncFolder(path.parent_path());
}

} // namespace

Result<TakeReader::CameraFiles> TakeReader::readCameraFiles(const fs::path &dir,
                                                            const std::string &storage,
                                                            const TakeCamera &cam,
                                                            std::vector<std::string> &notes)
{
	const fs::path jPath = journalPath(dir, cam.id);
	const fs::path fPath = framesPath(dir, cam.id, storage);
	const std::size_t size = frameBytes(cam.format, cam.width, cam.height);
	auto scan = internal::scanJournal(jPath, size);
	if (!scan)
		return std::unexpected(scan.error());
	std::error_code ec;
	const std::uintmax_t framesBytes = fs::file_size(fPath, ec);
	if (ec)
		return makeError(ErrorCode::InvalidData,
		                 fPath.string() + ": missing frame store (" + ec.message() + ")");
	// Keep the records whose frame is wholly on disk, after the frame before
	// it: a frame whose bytes were cut (or never reached the disk before a
	// power cut took the file's length) is not there to read.
	const bool packets = storage == "ffv1";
	CameraFiles files;
	std::uint64_t frameEnd = 0, missing = 0;
	for (const auto &r : scan->records) {
		if (r.kind == JournalKind::Frame) {
			const bool sizeOk = packets ? r.size > 0 : r.size == size;
			if (!sizeOk || r.offset < frameEnd || r.offset + r.size > framesBytes) {
				++missing;
				continue;
			}
			frameEnd = r.offset + r.size;
		}
		files.records.push_back(r);
	}
	const std::uint64_t recordBytes = internal::recordSize(scan->version);
	files.version = scan->version;
	files.rewrite = scan->badSlots > 0 || missing > 0;
	files.journalKeep = internal::kJournalHeaderSize + scan->records.size() * recordBytes +
	                    scan->badSlots * recordBytes;
	files.journalFileBytes = scan->fileBytes;
	files.frameStoreKeep = frameEnd;
	files.frameStoreFileBytes = framesBytes;
	if (scan->tornBytes > 0)
		notes.push_back(cam.id + ": " + count(scan->tornBytes, "torn byte") +
		                " at the end of its journal");
	if (scan->badSlots > 0)
		notes.push_back(cam.id + ": " + count(scan->badSlots, "unreadable record") +
		                " inside its journal");
	if (missing > 0)
		notes.push_back(cam.id + ": " + count(missing, "journal record") +
		                " without their frame on disk");
	if (framesBytes > frameEnd)
		notes.push_back(cam.id + ": " + count(framesBytes - frameEnd, "byte") +
		                " of frame store that no record acknowledges");
	return files;
}

Result<TakeReader> TakeReader::open(const fs::path &dir)
{
	std::error_code ec;
	if (!fs::is_directory(dir, ec))
		return makeError(ErrorCode::NotFound, dir.string() + ": no such take folder");
	const fs::path manifestPath = dir / "manifest.json";
	if (!fs::exists(manifestPath, ec))
		return makeError(ErrorCode::NotFound, manifestPath.string() + ": missing; " +
		                                              dir.string() +
		                                              " is not a Timeslice take");
	bool readOk = false;
	const std::string text = internal::readText(manifestPath, readOk);
	if (!readOk)
		return makeError(ErrorCode::IoError, manifestPath.string() + ": cannot read");
	auto manifest = manifestFromJson(text, manifestPath.string());
	if (!manifest)
		return std::unexpected(manifest.error());

	TakeReader reader;
	reader.dir_ = dir;
	reader.manifest_ = std::move(*manifest);
	reader.recorder_ = internal::takeLockHolder(dir).value_or(std::string {});
	const bool live = reader.recording();
	bool needsRepair = !reader.manifest_.complete && !reader.manifest_.repaired;
	std::vector<std::string> notes;
	for (auto &cam : reader.manifest_.cameras) {
		auto files = readCameraFiles(dir, reader.manifest_.storage, cam, notes);
		if (!files)
			return std::unexpected(files.error());
		TakeCamera rebuilt = cam;
		statsFromJournal(files->records, rebuilt);
		// A recorder that closed the take counted frames it could no longer
		// journal (after a write error) as dropped: keep that count.
		if (reader.manifest_.complete)
			rebuilt.dropped = std::max(rebuilt.dropped, cam.dropped);
		if (files->rewrite || files->journalKeep < files->journalFileBytes ||
		    !sameStats(rebuilt, cam) || files->frameStoreKeep < files->frameStoreFileBytes)
			needsRepair = true;
		cam = rebuilt;
		reader.cameras_.push_back(std::move(*files));
	}
	// A take still being written disagrees with its manifest by nature: its
	// statistics are rebuilt in memory and nothing is to repair.
	if (needsRepair && !live) {
		reader.manifest_.repaired = true;
		if (reader.manifest_.stopReason.empty())
			reader.manifest_.stopReason = "recorder did not close the take";
		std::string note = "manifest statistics rebuilt from the journals";
		for (const auto &n : notes)
			note += "; " + n;
		reader.repairNote_ = note;
	}
	return reader;
}

Result<std::size_t> TakeReader::cameraIndex(std::string_view id) const
{
	std::string known;
	for (std::size_t i = 0; i < manifest_.cameras.size(); ++i) {
		if (manifest_.cameras[i].id == id)
			return i;
		known += (known.empty() ? "" : ", ") + manifest_.cameras[i].id;
	}
	return makeError(ErrorCode::NotFound, dir_.string() + ": no camera '" + std::string(id) +
	                                              "' (cameras: " + known + ")");
}

std::vector<JournalRecord> TakeReader::frames(std::size_t camera) const
{
	std::vector<JournalRecord> out;
	for (const auto &r : cameras_[camera].records)
		if (r.kind == JournalKind::Frame)
			out.push_back(r);
	return out;
}

Result<std::vector<std::uint8_t>> TakeReader::readStored(std::size_t camera,
                                                         const JournalRecord &record) const
{
	const auto &cam = manifest_.cameras[camera];
	const fs::path path = framesPath(dir_, cam.id, manifest_.storage);
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return makeError(ErrorCode::IoError, path.string() + ": cannot open");
	std::vector<std::uint8_t> data(record.size);
	in.seekg(static_cast<std::streamoff>(record.offset));
	if (!in.read(reinterpret_cast<char *>(data.data()),
	             static_cast<std::streamsize>(data.size())))
		return makeError(ErrorCode::IoError, path.string() + ": cannot read frame " +
		                                             std::to_string(record.sequence) +
		                                             " at byte " +
		                                             std::to_string(record.offset));
	if (hasChecksums(camera) &&
	    internal::dataChecksum(data.data(), data.size()) != record.checksum)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": frame " + std::to_string(record.sequence) +
		                         " at byte " + std::to_string(record.offset) +
		                         " is damaged (its bytes do not match the journal's "
		                         "checksum)");
	return data;
}

Result<std::vector<std::uint8_t>> TakeReader::readFrame(std::size_t camera,
                                                        const JournalRecord &record) const
{
	auto data = readStored(camera, record);
	if (!data || manifest_.storage != "ffv1")
		return data;
	const auto &cam = manifest_.cameras[camera];
	std::vector<std::uint8_t> frame(frameBytes(cam.format, cam.width, cam.height));
	if (auto ok = internal::ffv1Decode(cam.format, cam.width, cam.height, data->data(),
	                                   data->size(), frame.data());
	    !ok)
		return makeError(ok.error().code,
		                 framesPath(dir_, cam.id, manifest_.storage).string() + ": frame " +
		                         std::to_string(record.sequence) + " at byte " +
		                         std::to_string(record.offset) + ": " + ok.error().message);
	return frame;
}

Result<cv::Mat> TakeReader::readFrameMat(std::size_t camera, const JournalRecord &record) const
{
	auto data = readFrame(camera, record);
	if (!data)
		return std::unexpected(data.error());
	const auto &cam = manifest_.cameras[camera];
	return frameMat(cam.format, cam.width, cam.height, data->data()).clone();
}

Result<std::vector<JournalRecord>> TakeReader::damagedFrames(std::size_t camera) const
{
	std::vector<JournalRecord> damaged;
	if (!hasChecksums(camera))
		return damaged;
	const fs::path path = framesPath(dir_, manifest_.cameras[camera].id, manifest_.storage);
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return makeError(ErrorCode::IoError, path.string() + ": cannot open");
	std::vector<std::uint8_t> data;
	for (const auto &r : cameras_[camera].records) {
		if (r.kind != JournalKind::Frame)
			continue;
		data.resize(r.size);
		in.seekg(static_cast<std::streamoff>(r.offset));
		if (!in.read(reinterpret_cast<char *>(data.data()),
		             static_cast<std::streamsize>(data.size())))
			return makeError(ErrorCode::IoError,
			                 path.string() + ": cannot read frame " +
			                         std::to_string(r.sequence) + " at byte " +
			                         std::to_string(r.offset));
		if (internal::dataChecksum(data.data(), data.size()) != r.checksum)
			damaged.push_back(r);
	}
	return damaged;
}

std::optional<std::string> takeRecorder(const fs::path &dir)
{
	return internal::takeLockHolder(dir);
}

Result<std::vector<std::string>> repairTake(const fs::path &dir)
{
	if (const auto holder = internal::takeLockHolder(dir))
		return makeError(ErrorCode::Busy, dir.string() + ": is being recorded (" + *holder +
		                                          "); a take is repaired only once its "
		                                          "recorder has stopped");
	auto reader = TakeReader::open(dir);
	if (!reader)
		return std::unexpected(reader.error());
	std::vector<std::string> changes;
	if (reader->repairNote().empty())
		return changes;
	bool readOk = false;
	const fs::path manifestPath = dir / "manifest.json";
	const auto before =
	        manifestFromJson(internal::readText(manifestPath, readOk), manifestPath.string());
	const TakeManifest &after = reader->manifest();
	for (std::size_t i = 0; i < after.cameras.size(); ++i) {
		const TakeCamera &cam = after.cameras[i];
		const fs::path jPath = journalPath(dir, cam.id);
		const fs::path fPath = framesPath(dir, cam.id, after.storage);
		const std::size_t size = frameBytes(cam.format, cam.width, cam.height);
		const auto &files = reader->cameras_[i];
		if (files.rewrite) {
			if (auto ok = rewriteJournal(jPath, files.version, size, files.records);
			    !ok)
				return std::unexpected(ok.error());
			changes.push_back(jPath.string() + ": rewritten with its " +
			                  count(files.records.size(), "readable record") +
			                  " whose frames are on disk");
		} else if (files.journalKeep < files.journalFileBytes) {
			if (auto ok = truncateDurably(jPath, files.journalKeep); !ok)
				return std::unexpected(ok.error());
			changes.push_back(
			        jPath.string() + ": trimmed " +
			        count(files.journalFileBytes - files.journalKeep, "torn byte"));
		}
		if (files.frameStoreKeep < files.frameStoreFileBytes) {
			if (auto ok = truncateDurably(fPath, files.frameStoreKeep); !ok)
				return std::unexpected(ok.error());
			changes.push_back(
			        fPath.string() + ": trimmed " +
			        count(files.frameStoreFileBytes - files.frameStoreKeep, "byte") +
			        " after the last acknowledged frame");
		}
		const std::uint64_t was =
		        before && i < before->cameras.size() ? before->cameras[i].frames : 0;
		if (!before || was != cam.frames)
			changes.push_back(cam.id + ": " + std::to_string(was) + " -> " +
			                  count(cam.frames, "frame") + " in the manifest");
		auto damaged = reader->damagedFrames(i);
		if (!damaged)
			return std::unexpected(damaged.error());
		if (!damaged->empty())
			changes.push_back(cam.id + ": " + count(damaged->size(), "damaged frame") +
			                  " kept and reported as damaged (first: " +
			                  std::to_string(damaged->front().sequence) + ")");
	}
	if (auto ok = internal::writeTextAtomic(manifestPath, manifestToJson(after)); !ok)
		return std::unexpected(ok.error());
	if (auto ok = internal::syncFolder(dir); !ok)
		return std::unexpected(ok.error());
	changes.push_back(manifestPath.string() +
	                  ": rewritten from the journals (stop reason: " + after.stopReason + ")");
	return changes;
}

} // namespace timeslice::core
