// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Time alignment of a take's cameras: where each camera's frames sit on the
// take's common clock.
//
// Every camera has its own clock: the device timestamps its journal records
// (the sensor's or the file's, with the camera's own frame intervals). A
// frame's local time is its device timestamp minus that of the camera's
// first frame (so every camera's local clock starts at 0), and its time on
// the common clock is local time + the camera's offset:
//
//   t(c, k) = (device(c, k) - device(c, 0)) / 1e9 + offset(c)     (seconds)
//
// The offsets are what alignment estimates. With method "timestamps" they
// come from the recorded timestamps themselves, offset(c) = (ts(c, 0) -
// min over cameras of ts(., 0)) / 1e9, on a clock the cameras share: the
// device clock for backends whose device timestamps are on one clock for
// every camera of a rig (virtual: the scene's clock; v4l2 and libcamera:
// the kernel's CLOCK_MONOTONIC), the host's arrival times otherwise (aravis:
// each camera has its own clock; a recorded file camera's host times). An
// imported take has no shared clock at all: its cameras all start at 0.
// Audio and visual alignment replace the offsets with ones measured from
// the footage; a user sets one by hand. The recorded timestamps are never
// changed: the alignment is a file of its own in the take folder,
// alignment.json, beside what the recorder wrote.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "timeslice/core/result.h"
#include "timeslice/core/take.h"

namespace timeslice::core {

/// \brief How a camera's offset was found.
enum class AlignmentMethod {
	Timestamps, ///< From the recorded timestamps (the default of every take).
	Audio, ///< Cross-correlation of the cameras' sound.
	Visual, ///< Global brightness events (a flash, a light switched on).
	Manual, ///< Set by hand (timeslice align --set CAM=MS).
};

/// \brief "timestamps", "audio", "visual", "manual".
std::string_view alignmentMethodName(AlignmentMethod method);
/// \retval ErrorCode::InvalidArgument Unknown name; the message lists the names.
Result<AlignmentMethod> parseAlignmentMethod(std::string_view name);

/// \brief Where one camera's local clock sits on the common clock.
struct CameraAlignment {
	std::string camera; ///< Camera id.
	double offsetS = 0; ///< Added to the camera's local time (seconds).
	AlignmentMethod method = AlignmentMethod::Timestamps;
	/// How sure the method is, in [0, 1] (1 for timestamps and manual).
	double confidence = 1;
	/// The camera's place on a line or arc rig when the rig file did not
	/// give one: estimated from image similarity or set by the user
	/// (timeslice align --order); replaces the take's position.
	std::optional<double> position;
};

/// \brief The alignment of every camera of a take (alignment.json, version 1).
struct TakeAlignment {
	static constexpr int kVersion = 1;
	std::vector<CameraAlignment> cameras;

	/// \brief The entry of camera \p id, or nullptr.
	const CameraAlignment *find(std::string_view id) const;
	CameraAlignment *find(std::string_view id);
};

/// \brief Whether camera \p camera's device timestamps are on a clock shared
/// by every camera of its rig (see the top of this file).
bool deviceClockShared(const TakeCamera &camera);

/// \brief The timestamp of \p record on the clock the cameras share, which
/// method Timestamps reads for \p camera: deviceNs where the device clock is
/// shared, hostNs otherwise.
std::int64_t alignmentTimestampNs(const TakeCamera &camera, const JournalRecord &record);

/// \brief Offsets from the recorded timestamps (method Timestamps) for
/// every camera of \p take that holds frames.
TakeAlignment timestampAlignment(const TakeReader &take);

/// \brief The alignment file of take \p takeDir.
std::filesystem::path alignmentPath(const std::filesystem::path &takeDir);

/// \brief Reads the take's alignment.json; a take without one gets
/// timestampAlignment(), and cameras the file does not name get their
/// timestamp offsets too.
/// \retval ErrorCode::InvalidData The file is not valid alignment JSON, is of
///         another version, or names a camera the take does not have; the
///         message names the file.
Result<TakeAlignment> loadAlignment(const TakeReader &take, const std::filesystem::path &takeDir);

/// \brief Writes alignment.json atomically (temporary file, then rename).
/// \retval ErrorCode::IoError The file cannot be written; the message names it.
Result<void> saveAlignment(const std::filesystem::path &takeDir, const TakeAlignment &alignment);

} // namespace timeslice::core
