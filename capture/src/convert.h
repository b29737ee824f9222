// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Pixel conversions shared by the backends that decode to BGR first.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "timeslice/capture/source.h"

namespace timeslice::capture::internal {

/// \brief Converts an 8-bit BGR image into \p format at \p out
/// (frameBytes(format, bgr.cols, bgr.rows) bytes): a copy, OpenCV's
/// BGR2GRAY, or RGGB Bayer sampling (red at even rows and columns).
void convertFromBgr(const cv::Mat &bgr, PixelFormat format, std::uint8_t *out);

} // namespace timeslice::capture::internal
