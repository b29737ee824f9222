// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <opencv2/core.hpp>

namespace timeslice::core {

/// \brief PSNR over all RGB channels of two 8-bit images, dB (peak 255).
/// Identical images give +infinity.
double psnr(const cv::Mat &a, const cv::Mat &b);

/// \brief SSIM on luma (BT.601) with an 11x11 Gaussian window, sigma 1.5,
/// K1 = 0.01, K2 = 0.03 (Wang et al. 2004), mean over the image.
double ssim(const cv::Mat &a, const cv::Mat &b);

} // namespace timeslice::core
