// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <filesystem>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// Field files are CV_32FC2 on the reference image's pixel grid:
/// (u, v) in pixels from reference to target, so ref(p) ~ tgt(p + d(p)).
/// NaN marks a pixel with no valid correspondence.

/// \brief Writes a field as Middlebury .flo or 2-channel float EXR (by
/// extension; "u" and "v" channels in EXR). Atomic: temp file then rename.
///
/// In .flo (little-endian float32) a NaN component is written as 1e10, which
/// Middlebury tools read as unknown (|value| > 1e9); EXR keeps NaN as NaN, in
/// 32-bit float with lossless ZIP compression. The extension is matched
/// without regard to case; the folder must exist.
/// \retval ErrorCode::InvalidArgument Not CV_32FC2, empty, or unknown extension.
/// \retval ErrorCode::IoError Cannot write; the message names the file.
Result<void> writeField(const std::filesystem::path &path, const cv::Mat &flowRefToTgt);

/// \brief Reads a .flo or EXR field written by writeField() or by other tools
/// (Middlebury's unknown-flow value 1e9 becomes NaN).
///
/// In .flo a pixel with either component non-finite or |value| >= 1e9 is
/// unknown and reads as (NaN, NaN). From EXR the channels "u" and "v" are
/// taken if present, else "R" and "G" (motion vectors as other tools write
/// them), else the first two channels.
/// \return The field, CV_32FC2.
/// \retval ErrorCode::NotFound, ErrorCode::InvalidData (bad magic, truncated,
///         bad size, wrong channel count); the message names the file.
/// \retval ErrorCode::InvalidArgument The extension is neither .flo nor .exr.
Result<cv::Mat> readField(const std::filesystem::path &path);

/// \brief Middlebury colour-wheel visualisation of a field (CV_8UC3 BGR).
///
/// \param[in] maxMagnitude Magnitude mapped to full saturation; <= 0 means the
///            field's own maximum finite magnitude. NaN pixels are black,
///            zero motion is white, motion beyond \p maxMagnitude is darkened.
/// \return The picture, or an empty matrix if \p flowRefToTgt is empty or
///         not CV_32FC2.
/// \context Thread-safe; the result does not depend on the thread count.
cv::Mat visualizeField(const cv::Mat &flowRefToTgt, float maxMagnitude = 0.0f);

} // namespace timeslice::core
