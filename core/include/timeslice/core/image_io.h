// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <filesystem>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief Reads an image file as 8-bit BGR (CV_8UC3).
///
/// Grey images are expanded to three channels, alpha is dropped, 16-bit and
/// float images are scaled to 8 bits.
///
/// \param[in] path The image file (PNG, JPEG, TIFF, EXR, ... through OpenImageIO).
/// \return The image.
/// \retval ErrorCode::NotFound The file does not exist.
/// \retval ErrorCode::InvalidData The file is empty, truncated, not an image,
///         smaller than 2x2 pixels, or larger than 16384 pixels per side or
///         64 Mi pixels in all (refused before decoding). The message names the file.
Result<cv::Mat> readImage(const std::filesystem::path &path);

/// \brief Writes an 8-bit BGR or grey image (format from the extension).
///
/// CV_16UC3 and CV_16UC1 are accepted too and written as 16-bit where the
/// format allows it (PNG, TIFF). The file is written to a temporary name in
/// the same folder (".<stem>.tmp-<pid>-<n><ext>") and renamed into place, so
/// a failure never leaves a half-written file behind. The folder must exist;
/// it is not created.
///
/// \retval ErrorCode::IoError The file cannot be written, or its folder does
///         not exist; the message names it.
/// \retval ErrorCode::InvalidArgument The image is empty or of an unsupported
///         type, or no OpenImageIO plugin writes the file's extension.
Result<void> writeImage(const std::filesystem::path &path, const cv::Mat &image);

/// \brief Checks that two images can be paired: same size, at least 2x2.
///
/// \param[in] a, b The images; \p nameA, \p nameB are used in the message.
/// \retval ErrorCode::InvalidArgument They differ in size, or one is too small.
Result<void> checkPair(const cv::Mat &a, const cv::Mat &b, const std::string &nameA,
                       const std::string &nameB);

} // namespace timeslice::core
