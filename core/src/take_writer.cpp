// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// TakeWriter and TakeCameraWriter: a take's folder, frame stores and
// journals as they are recorded, and the sync schedule that makes them
// durable.
#include <cerrno>
#include <ctime>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ffv1_codec.h"
#include "io_internal.h"
#include "take_journal.h"
#include "timeslice/core/take.h"

namespace timeslice::core {

namespace {

namespace fs = std::filesystem;
using internal::errnoText;
using internal::writeAll;

std::int64_t monotonicNs()
{
	timespec ts {};
	::clock_gettime(CLOCK_MONOTONIC, &ts);
	return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Creates \p path for writing; \p flags are added to O_WRONLY | O_CREAT | O_EXCL.
Result<int> createFile(const fs::path &path, int flags)
{
	const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | flags, 0644);
	if (fd < 0)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot create (" + errnoText(errno) + ")");
	return fd;
}

/// Checks the cameras' ids before anything is created.
Result<void> checkIds(const TakeManifest &manifest)
{
	for (std::size_t i = 0; i < manifest.cameras.size(); ++i) {
		const auto &id = manifest.cameras[i].id;
		if (!internal::validCameraId(id))
			return makeError(
			        ErrorCode::InvalidArgument,
			        "camera id '" + id +
			                "' cannot name a folder (use letters, digits, _ - .)");
		for (std::size_t k = 0; k < i; ++k)
			if (manifest.cameras[k].id == id)
				return makeError(ErrorCode::InvalidArgument,
				                 "two cameras share the id '" + id + "'");
	}
	return {};
}

} // namespace

TakeCameraWriter::TakeCameraWriter(int framesFd, int journalFd, std::size_t frameSize,
                                   const TakeWriterOptions &options)
    : framesFd_(framesFd), journalFd_(journalFd), frameSize_(frameSize), options_(options)
{
	journalBytes_ = internal::kJournalHeaderSize;
	durable_.atNs = now();
}

TakeCameraWriter::~TakeCameraWriter()
{
	if (framesFd_ >= 0)
		::close(framesFd_);
	if (journalFd_ >= 0)
		::close(journalFd_);
}

std::int64_t TakeCameraWriter::now() const
{
	return options_.clock ? options_.clock() : monotonicNs();
}

Result<void> TakeCameraWriter::appendRecord(const JournalRecord &record)
{
	std::array<std::uint8_t, internal::kRecordSizeV2> bytes {};
	internal::encodeRecord(record, 2, bytes.data());
	int err = 0;
	if (!writeAll(journalFd_, bytes.data(), bytes.size(), err))
		return makeError(ErrorCode::IoError, journalPath_ +
		                                             ": cannot write journal record (" +
		                                             errnoText(err) + ")");
	journalBytes_ += bytes.size();
	++records_;
	return {};
}

Result<void> TakeCameraWriter::sync()
{
	// Data first: a journal record that reaches the disk before its frame
	// would point at bytes a power cut can still take away (the checksum
	// catches that, but a record synced after its data never needs it).
	if (::fdatasync(framesFd_) != 0)
		return makeError(ErrorCode::IoError, framesPath_ + ": cannot sync to the disk (" +
		                                             errnoText(errno) + ")");
	if (::fdatasync(journalFd_) != 0)
		return makeError(ErrorCode::IoError, journalPath_ + ": cannot sync to the disk (" +
		                                             errnoText(errno) + ")");
	durable_ = Durable { offset_, journalBytes_, records_, now() };
	return {};
}

Result<void> TakeCameraWriter::syncIfDue()
{
	if (records_ == durable_.records)
		return {};
	const std::int64_t interval =
	        std::chrono::duration_cast<std::chrono::nanoseconds>(options_.syncInterval).count();
	if (interval > 0 && now() - durable_.atNs < interval)
		return {};
	return sync();
}

Result<JournalRecord> TakeCameraWriter::writeFrame(std::uint64_t sequence, std::int64_t deviceNs,
                                                   std::int64_t hostNs, const std::uint8_t *data,
                                                   std::size_t size)
{
	if (size != frameSize_)
		return makeError(ErrorCode::InvalidArgument,
		                 journalPath_ + ": frame of " + std::to_string(size) +
		                         " bytes, the camera's frames have " +
		                         std::to_string(frameSize_));
	if (encoder_) {
		if (auto ok = encoder_->encode(data, packet_); !ok)
			return makeError(ok.error().code, framesPath_ + ": frame " +
			                                          std::to_string(sequence) + ": " +
			                                          ok.error().message);
		data = packet_.data();
		size = packet_.size();
	}
	int err = 0;
	if (!writeAll(framesFd_, data, size, err)) {
		// Put the file back to its last whole frame so later frames stay at
		// their journalled offsets.
		if (::ftruncate(framesFd_, static_cast<off_t>(offset_)) == 0)
			::lseek(framesFd_, static_cast<off_t>(offset_), SEEK_SET);
		return makeError(ErrorCode::IoError,
		                 framesPath_ + ": cannot write frame (" + errnoText(err) + ")");
	}
	JournalRecord r { JournalKind::Frame,
		          sequence,
		          deviceNs,
		          hostNs,
		          offset_,
		          static_cast<std::uint32_t>(size),
		          internal::dataChecksum(data, size) };
	offset_ += size;
	if (auto ok = appendRecord(r); !ok)
		return std::unexpected(ok.error());
	if (auto ok = syncIfDue(); !ok)
		return std::unexpected(ok.error());
	return r;
}

Result<void> TakeCameraWriter::recordDropped(std::uint64_t sequence, std::int64_t deviceNs,
                                             std::int64_t hostNs)
{
	return appendRecord(
	        JournalRecord { JournalKind::Dropped, sequence, deviceNs, hostNs, 0, 0, 0 });
}

Result<void> TakeCameraWriter::recordLost(std::int64_t hostNs)
{
	return appendRecord(JournalRecord { JournalKind::Lost, 0, 0, hostNs, 0, 0, 0 });
}

Result<std::unique_ptr<TakeWriter>> TakeWriter::create(const fs::path &dir,
                                                       const TakeManifest &manifest,
                                                       const TakeWriterOptions &options)
{
	std::error_code ec;
	if (fs::exists(dir, ec)) {
		if (const auto holder = internal::takeLockHolder(dir))
			return makeError(ErrorCode::Busy,
			                 dir.string() +
			                         ": another recorder is writing this "
			                         "take (" +
			                         *holder + ")");
		return makeError(ErrorCode::InvalidArgument,
		                 dir.string() + ": exists already; a take is never overwritten");
	}
	if (manifest.storage != "raw" && manifest.storage != "ffv1")
		return makeError(ErrorCode::InvalidArgument,
		                 "frame storage '" + manifest.storage + "' is unknown (raw, ffv1)");
	if (options.syncInterval.count() < 0)
		return makeError(ErrorCode::InvalidArgument,
		                 "sync interval " + std::to_string(options.syncInterval.count()) +
		                         " ms: must be 0 (every frame) or more");
	// Open the encoders before creating anything: a build without FFmpeg,
	// or options out of range, leave no folder behind.
	std::vector<std::unique_ptr<internal::Ffv1Encoder>> encoders(manifest.cameras.size());
	if (manifest.storage == "ffv1")
		for (std::size_t i = 0; i < manifest.cameras.size(); ++i) {
			const auto &cam = manifest.cameras[i];
			auto encoder = internal::Ffv1Encoder::create(cam.format, cam.width,
			                                             cam.height, manifest.ffv1);
			if (!encoder)
				return makeError(encoder.error().code,
				                 "camera '" + cam.id +
				                         "': " + encoder.error().message);
			encoders[i] = std::move(*encoder);
		}
	if (auto ok = checkIds(manifest); !ok)
		return std::unexpected(ok.error());
	if (dir.has_parent_path())
		fs::create_directories(dir.parent_path(), ec);
	if (::mkdir(dir.c_str(), 0755) != 0) {
		const int err = errno;
		return makeError(err == EEXIST ? ErrorCode::InvalidArgument : ErrorCode::IoError,
		                 dir.string() + ": cannot create take folder (" + errnoText(err) +
		                         ")");
	}
	auto writer = std::unique_ptr<TakeWriter>(new TakeWriter());
	writer->dir_ = dir;
	auto lock = internal::lockTake(dir);
	if (!lock)
		return std::unexpected(lock.error());
	writer->lockFd_ = *lock;
	for (std::size_t i = 0; i < manifest.cameras.size(); ++i) {
		const auto &cam = manifest.cameras[i];
		const fs::path camDir = dir / cam.id;
		if (::mkdir(camDir.c_str(), 0755) != 0)
			return makeError(ErrorCode::IoError, camDir.string() + ": cannot create (" +
			                                             errnoText(errno) + ")");
		const fs::path frames = framesPath(dir, cam.id, manifest.storage);
		const fs::path journal = journalPath(dir, cam.id);
		auto framesFd = createFile(frames, 0);
		if (!framesFd)
			return std::unexpected(framesFd.error());
		auto journalFd = createFile(journal, O_APPEND);
		if (!journalFd) {
			::close(*framesFd);
			return std::unexpected(journalFd.error());
		}
		const std::size_t size = frameBytes(cam.format, cam.width, cam.height);
		auto camWriter = std::unique_ptr<TakeCameraWriter>(
		        new TakeCameraWriter(*framesFd, *journalFd, size, options));
		camWriter->journalPath_ = journal.string();
		camWriter->framesPath_ = frames.string();
		camWriter->encoder_ = std::move(encoders[i]);
		const auto header = internal::journalHeader(2, size);
		int err = 0;
		if (!writeAll(*journalFd, header.data(), header.size(), err))
			return makeError(ErrorCode::IoError, journal.string() + ": cannot write (" +
			                                             errnoText(err) + ")");
		writer->cameras_.push_back(std::move(camWriter));
		if (auto ok = writer->cameras_.back()->sync(); !ok)
			return std::unexpected(ok.error());
		if (auto ok = internal::syncFolder(camDir); !ok)
			return std::unexpected(ok.error());
	}
	TakeManifest first = manifest;
	first.syncIntervalMs = static_cast<int>(options.syncInterval.count());
	if (auto ok = writer->writeManifest(first); !ok)
		return std::unexpected(ok.error());
	// The take's own name, in its parent.
	if (auto ok = internal::syncFolder(dir.parent_path()); !ok)
		return std::unexpected(ok.error());
	return writer;
}

TakeWriter::~TakeWriter()
{
	cameras_.clear();
	if (lockFd_ >= 0)
		::close(lockFd_);
}

Result<void> TakeWriter::writeManifest(const TakeManifest &manifest)
{
	const fs::path path = dir_ / "manifest.json";
	if (auto ok = internal::writeTextAtomic(path, manifestToJson(manifest)); !ok)
		return ok;
	return internal::syncFolder(dir_);
}

} // namespace timeslice::core
