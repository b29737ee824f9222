// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take format: what a recording leaves on disk and how it is read back.
//
// A take is a folder:
//
//   <take>/manifest.json          versioned JSON: rig snapshot, start time,
//                                 per-camera statistics (written atomically)
//   <take>/<camera id>/frames.raw append-only, fixed-size raw frames
//   <take>/<camera id>/journal.tsj one 48-byte record per frame (sequence,
//                                 device and host timestamps, byte offset and
//                                 size), written right after the frame bytes
//
// A frame counts as acknowledged once its journal record is written: the
// record is written with one write(2) after the frame's bytes, so a process
// killed at any moment leaves every acknowledged frame readable. Dropped
// frames and a lost camera are journal records too, so the manifest can be
// rebuilt from the journals alone (TakeReader::open repairs it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief Pixel layout of a raw camera frame (8 bits per sample).
enum class PixelFormat {
	Mono8, ///< One grey byte per pixel.
	Bgr8, ///< Three bytes per pixel, blue first (OpenCV's order).
	BayerRggb8, ///< One byte per pixel, colour filter RGGB (red at (0,0)).
};

/// \brief The name used in rig files and manifests: "mono8", "bgr8", "bayer_rggb8".
std::string_view pixelFormatName(PixelFormat format);

/// \brief Parses a name of pixelFormatName(); also accepts "rgb8"-style
/// spellings of the same names in any case.
/// \retval ErrorCode::InvalidArgument Unknown name; the message lists the known ones.
Result<PixelFormat> parsePixelFormat(std::string_view name);

/// \brief Bytes of one frame of \p format at \p width x \p height.
std::size_t frameBytes(PixelFormat format, int width, int height);

/// \brief Wraps raw frame bytes as a cv::Mat header (no copy): CV_8UC1 for
/// Mono8 and Bayer, CV_8UC3 for Bgr8.
cv::Mat frameMat(PixelFormat format, int width, int height, const std::uint8_t *data);

/// \brief A raw frame as 8-bit BGR for viewing and export (Bayer is
/// demosaiced bilinearly, grey is expanded).
cv::Mat frameToBgr(PixelFormat format, const cv::Mat &raw);

/// \brief Kind of a journal record.
enum class JournalKind : std::uint32_t {
	Frame = 1, ///< A frame written to frames.raw at offset/size.
	Dropped = 2, ///< A frame the device delivered but the writer could not take in time.
	Lost = 3, ///< The camera stopped delivering (device error); nothing follows.
};

/// \brief One journal record. Timestamps in nanoseconds: deviceNs on the
/// camera's clock, hostNs on the host's CLOCK_MONOTONIC.
struct JournalRecord {
	JournalKind kind = JournalKind::Frame;
	std::uint64_t sequence = 0; ///< Device frame counter, extended to 64 bits.
	std::int64_t deviceNs = 0;
	std::int64_t hostNs = 0;
	std::uint64_t offset = 0; ///< Byte offset in frames.raw (Frame only).
	std::uint32_t size = 0; ///< Bytes in frames.raw (Frame only).
};

/// \brief A gap in a camera's frames: frames the take does not hold.
struct TakeGap {
	std::uint64_t afterSequence = 0; ///< Last frame before the gap (held or dropped).
	std::uint64_t missing = 0; ///< Frames missing (device sequence gap); 0 for "lost".
	std::int64_t hostNs = 0; ///< Host time at which the gap was noticed.
	std::string reason; ///< "sequence" (device skipped numbers) or "lost: <device message>".
};

/// \brief One camera of a take: its settings and statistics.
struct TakeCamera {
	std::string id; ///< Folder name inside the take; unique.
	std::string backend;
	std::string device;
	PixelFormat format = PixelFormat::Bgr8;
	int width = 0;
	int height = 0;
	double rate = 0; ///< Requested frames per second.
	double position = 0; ///< Place along the rig (index or angle, as the rig says).

	// Statistics (rebuilt from the journal when a manifest is repaired).
	std::uint64_t frames = 0; ///< Frames held in frames.raw.
	std::uint64_t dropped = 0; ///< Frames delivered but not written (queue full).
	std::uint64_t sequenceGaps = 0; ///< Frames the device skipped (sequence numbers).
	std::uint64_t firstSequence = 0;
	std::uint64_t lastSequence = 0;
	std::int64_t firstDeviceNs = 0;
	std::int64_t lastDeviceNs = 0;
	std::int64_t firstHostNs = 0;
	std::int64_t lastHostNs = 0;
	bool lost = false; ///< The camera stopped mid-take.
	std::vector<TakeGap> gaps;
};

/// \brief The manifest of a take (manifest.json, "version": 1).
struct TakeManifest {
	static constexpr int kVersion = 1;
	int version = kVersion;
	std::string name;
	std::string startTimeUtc; ///< ISO 8601, e.g. "2026-12-12T16:00:00Z".
	std::int64_t startHostNs = 0; ///< CLOCK_MONOTONIC at the start.
	std::string storage = "raw"; ///< Frame store; "raw" (see TakeWriter).
	std::string rigFile; ///< The rig file the take was recorded from.
	std::string rigSnapshot; ///< The rig file's text at recording time.
	bool complete = false; ///< Set when the recorder closed the take cleanly.
	bool repaired = false; ///< Statistics were rebuilt from the journals.
	std::string stopReason; ///< Why recording stopped ("duration", "interrupted", ...).
	std::vector<TakeCamera> cameras;
};

/// \brief Converts a manifest to its JSON text (pretty-printed).
std::string manifestToJson(const TakeManifest &manifest);

/// \brief Parses manifest JSON; \p source names the file in errors.
/// \retval ErrorCode::InvalidData Not JSON, a missing field, or an unknown version.
Result<TakeManifest> manifestFromJson(const std::string &text, const std::string &source);

/// \brief Writes one camera's frames and journal. Not thread-safe: one
/// writer thread per camera. Closes its files on destruction.
class TakeCameraWriter
{
public:
	TakeCameraWriter(const TakeCameraWriter &) = delete;
	TakeCameraWriter &operator=(const TakeCameraWriter &) = delete;
	~TakeCameraWriter();

	/// \brief Appends one frame: its bytes to frames.raw, then its journal
	/// record. When this returns success the frame is acknowledged.
	/// \param[in] size Must equal frameBytes() of the camera.
	/// \retval ErrorCode::IoError A write failed (the message says why, e.g.
	///         "No space left on device"); the frame is not acknowledged.
	Result<void> writeFrame(std::uint64_t sequence, std::int64_t deviceNs, std::int64_t hostNs,
	                        const std::uint8_t *data, std::size_t size);

	/// \brief Journals a frame that was delivered but not written.
	Result<void> recordDropped(std::uint64_t sequence, std::int64_t deviceNs,
	                           std::int64_t hostNs);

	/// \brief Journals that the camera stopped delivering (the device's
	/// message goes into the manifest's gap, not the journal).
	Result<void> recordLost(std::int64_t hostNs);

	/// \brief Bytes written to frames.raw so far.
	std::uint64_t bytesWritten() const { return offset_; }

private:
	friend class TakeWriter;
	TakeCameraWriter(int framesFd, int journalFd, std::size_t frameSize);
	Result<void> appendRecord(const JournalRecord &record);

	int framesFd_ = -1;
	int journalFd_ = -1;
	std::size_t frameSize_ = 0;
	std::uint64_t offset_ = 0;
	std::string journalPath_;
	std::string framesPath_;
};

/// \brief Creates a take folder and writes it. The folder must not exist
/// (a take is never overwritten); its parent is created if needed.
class TakeWriter
{
public:
	/// \brief Creates \p dir with one sub-folder per camera and an initial
	/// manifest (complete = false).
	/// \retval ErrorCode::InvalidArgument \p dir exists already, or two
	///         cameras share an id, or a camera id is not a plain name.
	/// \retval ErrorCode::IoError A folder or file cannot be created.
	static Result<std::unique_ptr<TakeWriter>> create(const std::filesystem::path &dir,
	                                                  const TakeManifest &manifest);

	~TakeWriter();

	/// \brief The writer of camera \p index (order of the manifest).
	TakeCameraWriter &camera(std::size_t index) { return *cameras_[index]; }

	/// \brief Rewrites manifest.json atomically (temporary file + rename).
	Result<void> writeManifest(const TakeManifest &manifest);

	/// \brief The take folder.
	const std::filesystem::path &dir() const { return dir_; }

private:
	TakeWriter() = default;
	std::filesystem::path dir_;
	std::vector<std::unique_ptr<TakeCameraWriter>> cameras_;
};

/// \brief Statistics of a journal: what TakeCamera holds, from the records.
void statsFromJournal(const std::vector<JournalRecord> &records, TakeCamera &camera);

/// \brief Opens a take for reading.
class TakeReader
{
public:
	/// \brief Options of open().
	struct OpenOptions {
		/// Rebuild and rewrite the manifest when it disagrees with the
		/// journals (a killed recorder), and trim torn records.
		bool repair = true;
	};

	/// \brief Opens the take in \p dir: reads manifest.json and every
	/// camera's journal; a torn last journal record, and journal records
	/// whose frame bytes are not all on disk, are left out.
	/// \retval ErrorCode::NotFound \p dir or its manifest.json does not exist.
	/// \retval ErrorCode::InvalidData The manifest or a journal is corrupt;
	///         the message names the file.
	static Result<TakeReader> open(const std::filesystem::path &dir, OpenOptions options);
	/// \brief open() with default options (repair on).
	static Result<TakeReader> open(const std::filesystem::path &dir)
	{
		return open(dir, OpenOptions {});
	}

	const TakeManifest &manifest() const { return manifest_; }
	/// \brief What open() repaired (empty when nothing needed it).
	const std::string &repairNote() const { return repairNote_; }
	/// \brief Index of the camera named \p id.
	/// \retval ErrorCode::NotFound No such camera; the message lists the ids.
	Result<std::size_t> cameraIndex(std::string_view id) const;
	/// \brief Journal records of camera \p camera (all kinds, in order).
	const std::vector<JournalRecord> &journal(std::size_t camera) const
	{
		return journals_[camera];
	}
	/// \brief Frame records of camera \p camera (kind Frame only, in order).
	std::vector<JournalRecord> frames(std::size_t camera) const;
	/// \brief Reads the raw bytes of \p record of camera \p camera.
	/// \retval ErrorCode::IoError frames.raw cannot be read; the message names it.
	Result<std::vector<std::uint8_t>> readFrame(std::size_t camera,
	                                            const JournalRecord &record) const;
	/// \brief readFrame() as an owning cv::Mat (see frameMat()).
	Result<cv::Mat> readFrameMat(std::size_t camera, const JournalRecord &record) const;

private:
	std::filesystem::path dir_;
	TakeManifest manifest_;
	std::vector<std::vector<JournalRecord>> journals_;
	std::string repairNote_;
};

/// \brief The journal file of camera \p id in take \p dir.
std::filesystem::path journalPath(const std::filesystem::path &dir, std::string_view id);
/// \brief The frame store file of camera \p id in take \p dir.
std::filesystem::path framesPath(const std::filesystem::path &dir, std::string_view id);

} // namespace timeslice::core
