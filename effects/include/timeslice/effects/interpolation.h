// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"
#include "timeslice/effects/cpu_renderer.h"

namespace timeslice::effects {

/// \brief Two to four images of one size and the correspondence fields
/// between them: the input of a multi-image interpolation (the seed paper's
/// eq. 5.4 generalised to a point inside a triangle or tetrahedron of the
/// camera/time lattice).
///
/// fields[i][j] (i != j) maps image i to image j on image i's pixel grid, in
/// pixels: image i at p corresponds to image j at p + fields[i][j](p).
/// fields[i][i] is unused. A field may be empty only where no interpolation
/// ever gives both images a positive weight; BlendInput::check() tells.
struct BlendInput {
	std::vector<cv::Mat> images; ///< CV_8UC3, all of one size.
	std::vector<std::vector<cv::Mat>> fields; ///< CV_32FC2, N x N, finite.
	/// Optional per-image confidence, CV_32FC1 in [0, 1] on the image's grid
	/// (empty vector or empty Mat = 1 everywhere), multiplied into the
	/// connectedness: a pixel the solver is unsure of gives way to the other
	/// images there.
	std::vector<cv::Mat> confidence;

	/// \brief Checks sizes, types, finiteness and ranges.
	/// \retval core::ErrorCode::InvalidArgument Fewer than 2 or more than 4
	///         images, images or fields of different sizes or types, a field
	///         with NaN or infinite entries, confidence outside [0, 1]. The
	///         message names the image or field (by index) and the problem.
	core::Result<void> check() const;
};

/// \brief Checks blend weights for \p imageCount images: one weight per
/// image, each finite and >= 0, summing to 1 within 1e-4.
/// \retval core::ErrorCode::InvalidArgument Otherwise; the message gives the
///         weights.
core::Result<void> checkWeights(std::span<const float> weights, std::size_t imageCount);

/// \brief The warp layers of a multi-image interpolation: image i moves by
/// D_i = sum_j w_j fields[i][j] (the point the weights describe, seen from
/// image i) and is blended with weight w_i. For two images and weights
/// (1 - alpha, alpha) this is eq. 5.4: A moves by alpha * d_AB and B by
/// (1 - alpha) * d_BA.
/// \retval core::ErrorCode::InvalidArgument As BlendInput::check() and
///         checkWeights(), or a field needed by a positive weight is empty.
core::Result<std::vector<WarpLayer>> warpLayers(const BlendInput &input,
                                                std::span<const float> weights);

/// \brief CPU multi-image interpolation: renderLayers(warpLayers(input,
/// weights)). Weights (1, 0, 0) reproduce image 0 exactly.
/// \retval core::ErrorCode::InvalidArgument As warpLayers() and
///         renderLayers().
/// \context As renderLayers().
core::Result<cv::Mat> interpolateImages(const BlendInput &input, std::span<const float> weights,
                                        const RenderOptions &options = {});

/// \brief The two-image BlendInput of interpolatePair(): fields a->b and
/// b->a, and the solver's validity masks (CV_8UC1, 255 = valid; empty = all
/// valid) turned into confidence (invalid pixels get
/// RenderOptions::invalidConfidence). NaN field entries become zero motion
/// with zero confidence, as in interpolatePair().
/// \retval core::ErrorCode::InvalidArgument Images, fields or masks of the
///         wrong type or size.
core::Result<BlendInput> pairInput(const cv::Mat &a, const cv::Mat &b, const cv::Mat &flowAToB,
                                   const cv::Mat &flowBToA, const cv::Mat &validA,
                                   const cv::Mat &validB, const RenderOptions &options = {});

} // namespace timeslice::effects
