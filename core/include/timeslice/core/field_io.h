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
/// \retval ErrorCode::InvalidArgument Not CV_32FC2, empty, or unknown extension.
/// \retval ErrorCode::IoError Cannot write; the message names the file.
Result<void> writeField(const std::filesystem::path &path, const cv::Mat &flowRefToTgt);

/// \brief Reads a .flo or EXR field written by writeField() or by other tools
/// (Middlebury's unknown-flow value 1e9 becomes NaN).
/// \retval ErrorCode::NotFound, ErrorCode::InvalidData (bad magic, truncated,
///         wrong channel count); the message names the file.
Result<cv::Mat> readField(const std::filesystem::path &path);

/// \brief Middlebury colour-wheel visualisation of a field (CV_8UC3 BGR).
///
/// \param[in] maxMagnitude Magnitude mapped to full saturation; <= 0 means the
///            field's own maximum finite magnitude. NaN pixels are black.
cv::Mat visualizeField(const cv::Mat &flowRefToTgt, float maxMagnitude = 0.0f);

} // namespace timeslice::core
