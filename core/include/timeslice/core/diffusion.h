// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief Options of the Perona-Malik diffusion of the field (seed paper
/// ch. 4.8): d_t = div(g(min(|grad d|, |grad I|)) grad d), g(s) = 1 / (1 + (s/kappa)^2),
/// with the two gradients each normalised by its own kappa before the min.
struct DiffusionOptions {
	int iterations = 60; ///< Explicit steps per pyramid level.
	double timeStep = 0.2; ///< <= 0.25 for stability of the 4-neighbour scheme.
	double kappaField = 1.0; ///< Field gradient scale, pixels per pixel.
	double kappaImage = 12.0; ///< Image gradient scale, 8-bit grey levels per pixel.
	/// Coarse-to-fine: unknown regions are first filled on a pyramid of this
	/// many levels, then refined at full size.
	int levels = 4;

	Validation validate() const;
};

/// \brief Diffuses \p flow (CV_32FC2) guided by \p image (CV_8UC3 or CV_8UC1
/// of the same size). Pixels with fixed != 0 keep their value (boundary
/// values: inlier edglet motions); pixels with known == 0 have no initial
/// value and are filled from their neighbours. Empty masks mean none fixed /
/// all known. A fixed pixel counts as known; a non-finite (NaN) vector is
/// unknown and not held. With nothing known the result is all zero.
/// \return The diffused field, CV_32FC2, finite everywhere.
/// \retval ErrorCode::InvalidArgument Wrong types or sizes, or invalid options.
/// \context Deterministic, whatever the thread count.
Result<cv::Mat> diffuseField(const cv::Mat &flow, const cv::Mat &image, const cv::Mat &fixed,
                             const cv::Mat &known, const DiffusionOptions &options);

} // namespace timeslice::core
