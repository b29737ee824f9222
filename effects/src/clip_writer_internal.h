// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Shared by clip_writer.cpp (names, checks, files), clip_writer_ffmpeg.cpp
// (MP4, MOV, MKV) and clip_writer_oiio.cpp (image sequences).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "timeslice/effects/clip_writer.h"

namespace timeslice::effects::internal {

/// \brief An image-sequence pattern split around its frame-number field.
struct SequencePattern {
	std::filesystem::path folder; ///< The pattern's folder ("" for the current one).
	std::string prefix; ///< File name before the field.
	int width = 0; ///< Zero-padded digits (0: as many as needed).
	std::string suffix; ///< File name after the field, extension included.

	/// \brief The file name of frame \p number (>= 0).
	std::filesystem::path frame(int number) const;
};

/// \brief Splits \p output's file name around its one `%d` / `%0Nd` field.
/// \retval core::ErrorCode::InvalidArgument No field, several, another `%`,
///         or N outside 1..9; the message names \p output.
core::Result<SequencePattern> parseSequencePattern(const std::filesystem::path &output);

/// \brief A hidden name in \p path's folder, unique per process and call:
/// ".<file name>.tmp-<pid>-<n><extension>" (the extension stays last, so a
/// muxer or image plugin chosen by the name is the same).
std::filesystem::path temporaryFor(const std::filesystem::path &path);

/// \brief The checks before writing \p path: its folder exists and is a
/// folder, and \p path does not exist unless \p overwrite (and is not a folder).
/// \retval core::ErrorCode::IoError No such folder; the message names \p path.
/// \retval core::ErrorCode::InvalidArgument \p path exists (and \p overwrite
///         is off), or is a folder.
core::Result<void> checkDestination(const std::filesystem::path &path, bool overwrite);

/// \brief Creates and removes a hidden file in \p path's folder, which shows
/// that the folder takes new files (permissions, read-only or full file
/// systems); \p path is named in the message.
/// \retval core::ErrorCode::IoError The file could not be created.
core::Result<void> probeFolder(const std::filesystem::path &path);

/// \brief fsync()s the written file \p temporary (\p path names it for messages).
/// \retval core::ErrorCode::IoError It could not be opened or synced.
core::Result<void> syncFile(const std::filesystem::path &temporary,
                            const std::filesystem::path &path);

/// \brief Renames \p temporary onto \p path. Without \p overwrite the rename
/// fails, atomically, when \p path exists (renameat2 RENAME_NOREPLACE, or
/// link() and unlink() where the file system lacks it). \p temporary stays
/// where it is on failure.
/// \retval core::ErrorCode::InvalidArgument \p path exists and \p overwrite is off.
/// \retval core::ErrorCode::IoError The rename failed otherwise.
core::Result<void> moveIntoPlace(const std::filesystem::path &temporary,
                                 const std::filesystem::path &path, bool overwrite);

/// \brief Writes \p text to a new hidden temporary beside \p path
/// (temporaryFor()) and syncs it; nothing is left behind on failure.
/// \return The temporary.
/// \retval core::ErrorCode::IoError Writing failed; the message names \p path.
core::Result<std::filesystem::path> stageText(const std::filesystem::path &path,
                                              const std::string &text);

/// \brief Puts a finished clip under its final names: writes
/// \p spec.sidecar (if any) to a synced temporary and renames it onto
/// sidecarPath(\p output), then runs \p place, which renames the clip's
/// own files (all or nothing); if \p place fails the sidecar is removed
/// again. See ClipSpec::sidecar.
/// \retval As moveIntoPlace() and stageText(), or \p place's error.
core::Result<void> placeWithSidecar(const std::filesystem::path &output, const ClipSpec &spec,
                                    const std::function<core::Result<void>()> &place);

/// \brief Removes \p path, ignoring errors (cleanup on a failure path).
void removeQuietly(const std::filesystem::path &path);

/// \brief The first frame's checks: \p frame has \p spec's size and is
/// CV_8UC3 or CV_32FC3, and (when \p type is not -1) that type.
/// \retval core::ErrorCode::InvalidArgument Otherwise; the message names
///         \p output and frame \p index.
core::Result<void> checkFrame(const std::filesystem::path &output, const ClipSpec &spec,
                              const cv::Mat &frame, int type, int index);

/// \brief A writer of MP4, MOV or MKV (clip_writer_ffmpeg.cpp); \p spec is
/// valid and \p output checked by checkDestination().
core::Result<std::unique_ptr<ClipWriter>> openVideoWriter(const std::filesystem::path &output,
                                                          ClipFormat format, const ClipSpec &spec,
                                                          const AudioClip *audio);

/// \brief Whether the FFmpeg encoders of \p format are in this build.
bool videoFormatAvailable(ClipFormat format);

/// \brief A writer of an image sequence (clip_writer_oiio.cpp); \p spec is valid.
core::Result<std::unique_ptr<ClipWriter>>
openSequenceWriter(const std::filesystem::path &output, ClipFormat format, const ClipSpec &spec);

/// \brief Whether OpenImageIO writes \p format's extension.
bool sequenceFormatAvailable(ClipFormat format);

} // namespace timeslice::effects::internal
