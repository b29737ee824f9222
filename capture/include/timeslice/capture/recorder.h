// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The recorder: every camera of a rig at once into one take folder.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "timeslice/capture/rig.h"
#include "timeslice/core/result.h"
#include "timeslice/core/take.h"

namespace timeslice::capture {

/// \brief Live state of one camera during a take.
struct CameraStatus {
	std::string id;
	std::uint64_t frames = 0; ///< Written and acknowledged.
	std::uint64_t dropped = 0; ///< Delivered but not written in time (queue full).
	std::uint64_t sequenceGaps = 0; ///< Frames the device skipped.
	std::size_t queueDepth = 0; ///< Frames waiting for the writer now.
	double fps = 0; ///< Written frames per second over the last status interval.
	/// Timestamp drift against the other cameras, milliseconds: how far this
	/// camera's arrival times have slipped against its own device clock since
	/// its first frame, less the median slip of the rig's cameras.
	double driftMs = 0;
	bool lost = false;
	std::string error; ///< The device's message once lost.
};

/// \brief Live state of a take, passed to RecorderOptions::onStatus.
struct RecorderStatus {
	double elapsedS = 0;
	std::vector<CameraStatus> cameras;
	double diskMBps = 0; ///< Megabytes (10^6) written per second over the last interval.
	std::uint64_t freeBytes = 0; ///< Free space on the take's file system.
};

/// \brief How a take is recorded (the rig's recording settings give the defaults).
struct RecorderOptions {
	double durationS = 0; ///< Stop after this long; 0: until stopped or every camera ends.
	std::uint64_t maxFramesPerCamera =
	        0; ///< Stop each camera after so many frames; 0: no limit.
	int queueDepth = 0; ///< Frames buffered per camera; 0: the rig's queue_depth.
	/// Stop cleanly when free space falls below this; -1: the rig's min_free_mb.
	std::int64_t minFreeBytes = -1;
	std::function<bool()> stopRequested; ///< Polled; true stops the take (e.g. after SIGINT).
	std::function<void(const RecorderStatus &)> onStatus; ///< Called every statusInterval.
	std::chrono::milliseconds statusInterval { 500 };
	std::string takeName; ///< Manifest name; default: the take folder's name.
	core::TakeSlate slate; ///< Written into the take's manifest.
	/// The latest frame of each camera (by rig index), for showing: called at
	/// most once per previewInterval per camera, from a preview thread of its
	/// own, so a slow callback never blocks capture or writing (frames that
	/// arrive meanwhile simply replace the one waiting). Empty: no preview.
	std::function<void(std::size_t camera, const FramePtr &frame)> onPreview;
	std::chrono::milliseconds previewInterval { 100 };
	/// Preview only ("armed"): the cameras run, onPreview and onStatus are
	/// called, and nothing is written (takeDir is ignored; the summary's
	/// manifest holds the statistics of the frames seen).
	bool monitorOnly = false;
};

/// \brief What a finished take holds.
struct TakeSummary {
	std::filesystem::path dir;
	core::TakeManifest manifest; ///< As written (complete, with statistics).
};

/// \brief Records every camera of \p rig into the new folder \p takeDir.
///
/// Order: the folder must not exist; every camera is opened and configured
/// (if one fails, nothing is started and nothing is created); the take is
/// created; all cameras start. Each camera has a capture thread and a writer
/// thread with a bounded queue between them: a frame arriving at a full
/// queue is dropped and journalled as dropped. A camera that fails mid-take
/// is recorded as lost (with the device's message) while the others go on.
/// Running below the free-space floor, or a write error (disk full), stops
/// every camera cleanly; the stop reason names the cause.
///
/// With RecorderOptions::monitorOnly the same runs without a take (a live
/// preview before recording).
///
/// \return The take's summary, also for a take stopped early (see its
///         manifest's stopReason).
/// Frame data and journals are synced on the rig's recording.sync_interval_ms
/// schedule and once more before the final manifest (see core/take.h). Write
/// errors that do not stop the take (a camera's "lost" record, its sound, a
/// failed free-space check) are listed in the manifest's errors.
///
/// \retval ErrorCode::InvalidArgument \p takeDir exists, or the rig is invalid.
/// \retval ErrorCode::Busy Another recorder is writing \p takeDir.
/// \retval ErrorCode::NotFound A camera's device does not exist.
/// \retval ErrorCode::IoError The take cannot be created, or a camera fails to start.
Result<TakeSummary> record(const Rig &rig, const std::filesystem::path &takeDir,
                           const RecorderOptions &options);

/// \brief Writes \p track as a 32-bit float WAV file at \p path (how a
/// take keeps a camera's sound, <camera>/audio.wav).
/// \retval ErrorCode::IoError The file cannot be written whole (a full disk
///         shows when it is closed); nothing is left at \p path.
Result<void> writeWav(const std::filesystem::path &path, const AudioTrack &track);

} // namespace timeslice::capture
