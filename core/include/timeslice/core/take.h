// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take format: what a recording leaves on disk and how it is read back.
//
// A take is a folder:
//
//   <take>/manifest.json          versioned JSON: rig snapshot, start time,
//                                 per-camera statistics (written atomically)
//   <take>/recorder.lock          held (an open file description lock) by
//                                 the recorder while it writes the take
//   <take>/<camera id>/frames.raw append-only, fixed-size raw frames
//                                 (storage "raw"), or
//   <take>/<camera id>/frames.ffv1 append-only FFV1 packets, one per frame
//                                 (storage "ffv1", lossless)
//   <take>/<camera id>/journal.tsj one 56-byte record per frame (sequence,
//                                 device and host timestamps, byte offset,
//                                 size and the XXH3-64 of the stored bytes),
//                                 written right after the frame bytes
//
// FFV1 storage encodes each frame through libavcodec as an intra-only packet
// (gop_size 1, FFV1 version 1, one slice, one thread: every packet is a key
// frame that decodes alone, and the bytes do not depend on the machine), and
// appends the packet exactly where raw storage appends the frame: the
// journal record's offset and size point at the packet. Mono8 is coded as
// GRAY8; Bayer as GRAY8 too, the mosaic's four colour sites rearranged into
// four sub-images tiled 2x2 (manifest "bayer_layout": "planes"; a
// permutation of the sensor's samples, so lossless, and about twice as
// small as the interleaved mosaic, whose colour alternation defeats FFV1's
// predictor); Bgr8 as BGR0 in FFV1's RGB mode. Decoding gives back the
// input bit-exact. It is deliberately not a Matroska file: Matroska writes its
// index (cues) and final sizes when the file is closed, so a killed
// recorder would leave a file whose frames need recovery, while bare
// packets with the journal keep every acknowledged frame readable, and a
// torn last packet is dropped with its record like a torn raw frame.
//
// A frame counts as acknowledged once its journal record is written: the
// record is written with one write(2) after the frame's bytes, so a process
// killed at any moment leaves every acknowledged frame readable. Dropped
// frames and a lost camera are journal records too, so the manifest can be
// rebuilt from the journals alone (repairTake()).
//
// Durability. A killed process loses nothing acknowledged; a power cut or
// kernel crash loses what the page cache held. The writer syncs each
// camera's frame store and then its journal (fdatasync, data first) once
// TakeWriterOptions::syncInterval has passed since the last sync (the rig's
// recording.sync_interval_ms; 0 syncs after every frame), when a camera
// idles, and when the take is closed; every folder is synced after a name
// is created or renamed in it. A power cut therefore loses at most the
// frames acknowledged in the last sync interval plus the time one sync
// takes. Whatever survives of those is checked against its journal
// checksum: a frame whose bytes the cut zeroed reads as damaged, never as
// good.
//
// Readers never write: TakeReader::open() rebuilds what a killed recorder
// left unsaid in memory only, and a take still held by its recorder is read
// as far as it is journalled. repairTake() is the one function that trims
// torn tails and rewrites a manifest.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

namespace internal {
class Ffv1Encoder;
} // namespace internal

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
	Frame = 1, ///< A frame (or its FFV1 packet) written to the frame store at offset/size.
	Dropped = 2, ///< A frame the device delivered but the writer could not take in time.
	Lost = 3, ///< The camera stopped delivering (device error); nothing follows.
};

/// \brief Parameters of the FFV1 frame store (storage "ffv1"), recorded in
/// the manifest's "codec" object. Slices (1) and gop size (1) are fixed.
struct Ffv1Options {
	/// FFV1 bitstream version: 0 or 1. Versions 2 and 3 keep their
	/// configuration in the stream's extradata instead of each key frame,
	/// which bare packets would have to carry beside them.
	int version = 1;
	int contextModel = 0; ///< 0 (small) or 1 (large context model).
	/// Entropy coder: "rice" (Golomb-Rice, the fastest) or "range_def"
	/// (range coder, default table; smaller, slower).
	std::string coder = "rice";
};

/// \brief Whether this build can write and read storage "ffv1" (it was
/// built with FFmpeg's libavcodec).
bool ffv1StorageAvailable();

/// \brief One journal record. Timestamps in nanoseconds: deviceNs on the
/// camera's clock, hostNs on the host's CLOCK_MONOTONIC.
struct JournalRecord {
	JournalKind kind = JournalKind::Frame;
	std::uint64_t sequence = 0; ///< Device frame counter, extended to 64 bits.
	std::int64_t deviceNs = 0;
	std::int64_t hostNs = 0;
	std::uint64_t offset = 0; ///< Byte offset in the frame store (Frame only).
	std::uint32_t size =
	        0; ///< Bytes in the frame store (Frame only): the frame, or its packet.
	/// XXH3-64 of the stored bytes (Frame only); 0 in takes of manifest
	/// version 1, whose journals carry no data checksum.
	std::uint64_t checksum = 0;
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
	/// Second coordinate of a camera in a 2-D array ("position_y"), if any.
	std::optional<double> positionY;
	/// Whether the rig placed the camera; false when position is only its
	/// index in the rig file (the lattice may then estimate the order).
	bool positionGiven = true;
	double exposureUs = 0; ///< Exposure time set in the rig, microseconds; 0 = device default.
	/// Where the first sample of <id>/audio.wav (if any) lies on the device
	/// clock (the clock of JournalRecord::deviceNs), nanoseconds.
	std::int64_t audioStartNs = 0;

	// Statistics (rebuilt from the journal when a manifest is repaired).
	std::uint64_t frames = 0; ///< Frames held in the frame store.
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

/// \brief The slate of a take: what the clapperboard says (manifest "slate").
///
/// The slate object carries its own "version" (kVersion); a manifest
/// without one (written before slates existed) reads as an empty slate.
struct TakeSlate {
	static constexpr int kVersion = 1;
	std::string scene;
	std::string shot;
	int take = 0; ///< Take number within the shot; 0 = not numbered.
	std::string notes;

	/// \brief Whether nothing is set (an empty slate is not written).
	bool empty() const { return scene.empty() && shot.empty() && take == 0 && notes.empty(); }
	bool operator==(const TakeSlate &) const = default;
};

/// \brief The manifest of a take (manifest.json, "version": 2; version 1,
/// written before journals carried data checksums, is read too).
struct TakeManifest {
	static constexpr int kVersion = 2;
	int version = kVersion;
	std::string name;
	std::string startTimeUtc; ///< ISO 8601, e.g. "2026-12-12T16:00:00Z".
	std::int64_t startHostNs = 0; ///< CLOCK_MONOTONIC at the start.
	/// Frame store: "raw" (frames.raw) or "ffv1" (frames.ffv1, see the top of this file).
	std::string storage = "raw";
	Ffv1Options ffv1; ///< Codec parameters when storage is "ffv1" (JSON "codec").
	std::string rigFile; ///< The rig file the take was recorded from.
	std::string rigSnapshot; ///< The rig file's text at recording time.
	bool complete = false; ///< Set when the recorder closed the take cleanly.
	bool repaired = false; ///< Statistics were rebuilt from the journals.
	std::string stopReason; ///< Why recording stopped ("duration", "interrupted", ...).
	TakeSlate slate; ///< Scene, shot, take number and notes (JSON "slate", optional).
	/// The sync schedule the take was written with, milliseconds (JSON
	/// "sync_interval_ms"; -1: not recorded, as in version 1).
	int syncIntervalMs = -1;
	/// Write errors met while recording (JSON "errors"), each naming the
	/// file and the system's reason; empty for a take written cleanly.
	std::vector<std::string> errors;
	std::vector<TakeCamera> cameras;
};

/// \brief Converts a manifest to its JSON text (pretty-printed).
std::string manifestToJson(const TakeManifest &manifest);

/// \brief Parses manifest JSON; \p source names the file in errors.
/// \retval ErrorCode::InvalidData Not JSON, a missing field, or an unknown
///         version (of the manifest, or of its slate).
Result<TakeManifest> manifestFromJson(const std::string &text, const std::string &source);

/// \brief How a TakeWriter makes what it writes durable.
struct TakeWriterOptions {
	/// Each camera's frame store and journal are synced (data first) once
	/// this long has passed since its last sync; 0: after every frame.
	std::chrono::milliseconds syncInterval { 200 };
	/// The schedule's clock in nanoseconds (default CLOCK_MONOTONIC); tests
	/// give their own to cut a take at a known moment.
	std::function<std::int64_t()> clock;
};

/// \brief Writes one camera's frames and journal. Not thread-safe: one
/// writer thread per camera. Closes its files on destruction.
class TakeCameraWriter
{
public:
	TakeCameraWriter(const TakeCameraWriter &) = delete;
	TakeCameraWriter &operator=(const TakeCameraWriter &) = delete;
	~TakeCameraWriter();

	/// \brief Appends one frame: its bytes (raw) or its FFV1 packet (ffv1)
	/// to the frame store, then its journal record with the checksum of the
	/// stored bytes; then syncs both if the schedule says so. When this
	/// returns success the frame is acknowledged.
	/// \param[in] size Must equal frameBytes() of the camera.
	/// \return The journal record written (offset, size and checksum of the stored bytes).
	/// \retval ErrorCode::IoError A write or sync failed (the message says
	///         why, e.g. "No space left on device"); a frame whose write
	///         failed is not acknowledged.
	/// \retval ErrorCode::InvalidData The FFV1 encoder refused the frame.
	Result<JournalRecord> writeFrame(std::uint64_t sequence, std::int64_t deviceNs,
	                                 std::int64_t hostNs, const std::uint8_t *data,
	                                 std::size_t size);

	/// \brief Journals a frame that was delivered but not written.
	Result<void> recordDropped(std::uint64_t sequence, std::int64_t deviceNs,
	                           std::int64_t hostNs);

	/// \brief Journals that the camera stopped delivering (the device's
	/// message goes into the manifest's gap, not the journal).
	Result<void> recordLost(std::int64_t hostNs);

	/// \brief Syncs the frame store, then the journal, to the disk.
	/// \retval ErrorCode::IoError A sync failed; the message names the file.
	Result<void> sync();
	/// \brief sync() if the schedule's interval has passed since the last
	/// one and anything was written since (for a writer that idles).
	Result<void> syncIfDue();

	/// \brief What the last sync made durable.
	struct Durable {
		std::uint64_t frameStoreBytes = 0;
		std::uint64_t journalBytes = 0;
		std::uint64_t records = 0; ///< Journal records (of every kind).
		std::int64_t atNs = 0; ///< The schedule's clock at the sync.
	};
	const Durable &durable() const { return durable_; }

	/// \brief Bytes written to the frame store so far.
	std::uint64_t bytesWritten() const { return offset_; }

private:
	friend class TakeWriter;
	TakeCameraWriter(int framesFd, int journalFd, std::size_t frameSize,
	                 const TakeWriterOptions &options);
	Result<void> appendRecord(const JournalRecord &record);
	std::int64_t now() const;

	std::unique_ptr<internal::Ffv1Encoder> encoder_; ///< Set for storage "ffv1".
	std::vector<std::uint8_t> packet_; ///< The last FFV1 packet (reused buffer).

	int framesFd_ = -1;
	int journalFd_ = -1;
	std::size_t frameSize_ = 0;
	std::uint64_t offset_ = 0;
	std::uint64_t journalBytes_ = 0;
	std::uint64_t records_ = 0;
	TakeWriterOptions options_;
	Durable durable_;
	std::string journalPath_;
	std::string framesPath_;
};

/// \brief Creates a take folder and writes it. The folder must not exist
/// (a take is never overwritten); its parent is created if needed. The
/// writer holds the take's recorder lock until it is destroyed.
class TakeWriter
{
public:
	/// \brief Creates \p dir with one sub-folder per camera and an initial
	/// manifest (complete = false), takes the recorder's lock, and syncs the
	/// new files' names to the disk.
	/// \retval ErrorCode::InvalidArgument \p dir exists already, or two
	///         cameras share an id, or a camera id is not a plain name, or
	///         the storage is unknown or its FFV1 options are out of range.
	/// \retval ErrorCode::Busy Another recorder is writing \p dir.
	/// \retval ErrorCode::Unsupported Storage "ffv1" in a build without FFmpeg.
	/// \retval ErrorCode::IoError A folder or file cannot be created.
	static Result<std::unique_ptr<TakeWriter>> create(const std::filesystem::path &dir,
	                                                  const TakeManifest &manifest,
	                                                  const TakeWriterOptions &options = {});

	~TakeWriter();

	/// \brief The writer of camera \p index (order of the manifest).
	TakeCameraWriter &camera(std::size_t index) { return *cameras_[index]; }

	/// \brief Rewrites manifest.json atomically (temporary file, sync,
	/// rename, sync of the folder).
	Result<void> writeManifest(const TakeManifest &manifest);

	/// \brief The take folder.
	const std::filesystem::path &dir() const { return dir_; }

private:
	TakeWriter() = default;
	std::filesystem::path dir_;
	int lockFd_ = -1;
	std::vector<std::unique_ptr<TakeCameraWriter>> cameras_;
};

/// \brief Statistics of a journal: what TakeCamera holds, from the records.
void statsFromJournal(const std::vector<JournalRecord> &records, TakeCamera &camera);

/// \brief Opens a take for reading; never writes.
class TakeReader
{
public:
	/// \brief Opens the take in \p dir: reads manifest.json and every
	/// camera's journal. Journal records that do not check out (a torn tail,
	/// a zeroed page), and frame records whose bytes are not all on disk, are
	/// left out; a take its recorder did not close has its statistics
	/// rebuilt from the journals, in memory (repairNote() says what
	/// repairTake() would change). A take whose recorder still holds its
	/// lock is read as far as it is journalled (recording()).
	/// \retval ErrorCode::NotFound \p dir or its manifest.json does not exist.
	/// \retval ErrorCode::InvalidData The manifest or a journal is corrupt;
	///         the message names the file.
	static Result<TakeReader> open(const std::filesystem::path &dir);

	const TakeManifest &manifest() const { return manifest_; }
	/// \brief The take folder.
	const std::filesystem::path &dir() const { return dir_; }
	/// \brief What repairTake() would change (empty when the take's files
	/// agree with its manifest, and while it is being recorded).
	const std::string &repairNote() const { return repairNote_; }
	/// \brief Whether a live recorder holds the take (its files still grow).
	bool recording() const { return !recorder_.empty(); }
	/// \brief Who records it ("pid 123 on host"); empty when nobody does.
	const std::string &recorder() const { return recorder_; }
	/// \brief Whether camera \p camera's journal holds data checksums
	/// (manifest version 2 and later).
	bool hasChecksums(std::size_t camera) const { return cameras_[camera].version >= 2; }
	/// \brief Index of the camera named \p id.
	/// \retval ErrorCode::NotFound No such camera; the message lists the ids.
	Result<std::size_t> cameraIndex(std::string_view id) const;
	/// \brief Journal records of camera \p camera (all kinds, in order).
	const std::vector<JournalRecord> &journal(std::size_t camera) const
	{
		return cameras_[camera].records;
	}
	/// \brief Frame records of camera \p camera (kind Frame only, in order).
	std::vector<JournalRecord> frames(std::size_t camera) const;
	/// \brief Reads the raw bytes of \p record of camera \p camera, checked
	/// against the journal's checksum (an FFV1 packet is checked, then
	/// decoded: the result is the frame as it was written).
	/// \retval ErrorCode::IoError The frame store cannot be read; the message names it.
	/// \retval ErrorCode::InvalidData The frame is damaged (its bytes do not
	///         match its checksum), or an FFV1 packet does not decode.
	Result<std::vector<std::uint8_t>> readFrame(std::size_t camera,
	                                            const JournalRecord &record) const;
	/// \brief readFrame() as an owning cv::Mat (see frameMat()).
	Result<cv::Mat> readFrameMat(std::size_t camera, const JournalRecord &record) const;
	/// \brief The bytes of \p record as stored (the raw frame, or its FFV1
	/// packet undecoded), checked against the journal's checksum.
	/// \retval ErrorCode::IoError The frame store cannot be read.
	/// \retval ErrorCode::InvalidData The bytes do not match their checksum.
	Result<std::vector<std::uint8_t>> readStored(std::size_t camera,
	                                             const JournalRecord &record) const;
	/// \brief The frames of camera \p camera whose stored bytes do not match
	/// their checksum (reads every frame; none for a journal without checksums).
	/// \retval ErrorCode::IoError The frame store cannot be read.
	Result<std::vector<JournalRecord>> damagedFrames(std::size_t camera) const;

private:
	friend Result<std::vector<std::string>> repairTake(const std::filesystem::path &dir);

	/// What open() found of one camera's journal and frame store.
	struct CameraFiles {
		std::vector<JournalRecord> records; ///< Those kept: each frame wholly on disk.
		int version = 0; ///< The journal's format.
		/// The journal must be rewritten (records left out inside it), or
		/// only trimmed to journalKeep bytes; the frame store trimmed to
		/// frameStoreKeep bytes.
		bool rewrite = false;
		std::uint64_t journalKeep = 0;
		std::uint64_t journalFileBytes = 0;
		std::uint64_t frameStoreKeep = 0;
		std::uint64_t frameStoreFileBytes = 0;
	};
	/// Reads camera \p cam's files of the take in \p dir (frame store \p
	/// storage); what disagrees with a whole take goes into \p notes.
	static Result<CameraFiles> readCameraFiles(const std::filesystem::path &dir,
	                                           const std::string &storage,
	                                           const TakeCamera &cam,
	                                           std::vector<std::string> &notes);

	std::filesystem::path dir_;
	TakeManifest manifest_;
	std::vector<CameraFiles> cameras_;
	std::string repairNote_;
	std::string recorder_;
};

/// \brief Who is recording the take in \p dir ("pid 123 on host"), or
/// nothing when no live recorder holds its lock. Writes nothing.
std::optional<std::string> takeRecorder(const std::filesystem::path &dir);

/// \brief Repairs the take in \p dir after a recorder that did not close it:
/// trims journal records without their frame and torn bytes, trims frame
/// bytes that no record acknowledges, and rewrites the manifest from the
/// journals. Every frame the journals acknowledge and whose bytes are on
/// disk is kept (damaged ones stay listed as damaged).
/// \return What was changed, one line each (empty: nothing needed it).
/// \retval ErrorCode::Busy A recorder still holds the take.
/// \retval ErrorCode::IoError A file cannot be trimmed or rewritten.
/// \retval ErrorCode::NotFound, ErrorCode::InvalidData As TakeReader::open().
Result<std::vector<std::string>> repairTake(const std::filesystem::path &dir);

/// \brief The journal file of camera \p id in take \p dir.
std::filesystem::path journalPath(const std::filesystem::path &dir, std::string_view id);
/// \brief The frame store file of camera \p id in take \p dir:
/// frames.raw, or frames.ffv1 for \p storage "ffv1".
std::filesystem::path framesPath(const std::filesystem::path &dir, std::string_view id,
                                 std::string_view storage = "raw");

} // namespace timeslice::core
