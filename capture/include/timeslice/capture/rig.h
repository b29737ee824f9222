// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Rig files (rigs/*.yaml, version 1): the cameras of a rig and how a take
// is recorded, parsed once into typed structs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "timeslice/capture/source.h"
#include "timeslice/core/result.h"

namespace timeslice::capture {

/// \brief How takes of a rig are recorded (the rig file's "recording:").
struct RecordingSettings {
	/// Frame store: "raw" (fixed-size frames, append-only) or "ffv1" (one
	/// lossless intra-only FFV1 packet per frame, through libavcodec).
	std::string codec = "raw";
	std::string layout = "per-camera"; ///< Take folder layout: one folder per camera.
	int queueDepth = 16; ///< Frames buffered per camera before frames are dropped.
	std::uint64_t minFreeMb = 512; ///< Recording stops cleanly below this much free disk.
	/// Frame data and journals are synced to the disk this often (data
	/// first); a power cut loses at most about this long of acknowledged
	/// frames. 0: after every frame (slowest, safest).
	int syncIntervalMs = 200;
	SourceLocation where; ///< The "recording:" entry.
};

/// \brief A rig: its cameras and recording settings.
struct Rig {
	static constexpr int kVersion = 1;
	int version = kVersion;
	std::string name;
	std::filesystem::path file; ///< The file it was read from (empty if built in code).
	std::string text; ///< The file's text (kept in every take's manifest).
	RecordingSettings recording;
	std::vector<CameraConfig> cameras;

	/// \brief Checks every value: known backend, unique ids, sane size, rate,
	/// exposure, format; each problem's message starts "file:line:col: ".
	core::Validation validate() const;
};

/// \brief Parses rig YAML; \p sourceName names it in messages.
///
/// Camera entries inherit from an optional "defaults:" mapping; unknown keys
/// are errors (they are usually typos).
/// \retval ErrorCode::InvalidData Bad YAML, a wrong type, an unknown key, or
///         validate() fails; the message starts "file:line:col: ".
Result<Rig> parseRig(const std::string &text, const std::string &sourceName);

/// \brief Reads and parses a rig file.
/// \retval ErrorCode::NotFound The file does not exist; else as parseRig().
Result<Rig> loadRig(const std::filesystem::path &file);

} // namespace timeslice::capture
