// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

// The Compass operator's colour palette (edglets.cpp): CIE Lab k-means and
// the palette index of every pixel.

#include <vector>

#include <opencv2/core.hpp>

namespace timeslice::core::edglet_detail {

/// Rows per parallel stripe: fixed, so the work split does not depend on the
/// thread count (each pixel is written by exactly one stripe anyway).
constexpr int kStripeRows = 8;

/// Deterministic k-means++ seeding plus Lloyd iterations on a stride grid of
/// pixels of \p lab (CV_32FC3); fewer than \p k centres when the image has
/// fewer distinct colours.
std::vector<cv::Vec3f> buildPalette(const cv::Mat &lab, int k, unsigned seed);

/// Palette index of every pixel (CV_8U; nearest centre, ties to the lower
/// index).
cv::Mat assignLabels(const cv::Mat &lab, const std::vector<cv::Vec3f> &palette);

} // namespace timeslice::core::edglet_detail
