// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::effects {

/// \brief Options of the interpolation renderer (seed paper ch. 5).
struct RenderOptions {
	/// Half-width (pixels) of the central differences used for div(d) in the
	/// connectedness c = 1 - div(d)^2; > 1 gives the "slightly larger support".
	int connectednessRadius = 2;
	/// Floor on the connectedness: a stretched layer is discounted at most
	/// about 7:1 against a connected one, and a pixel covered only by
	/// stretched triangles still shows the image rather than black. With
	/// solved fields a stretch is often where both layers are uncertain, and
	/// there the average of the two beats trusting one: against a floor of
	/// 0.02, 0.15 scores better on 91 of the 112 evaluation cases and worse
	/// on none (0.14 dB on average), where 0.2, 0.3 and 1 (no connectedness)
	/// lose up to 0.04, 0.17 and 0.9 dB on some.
	float minConnectedness = 0.15f;
	/// Feathering (ch. 5.3): pixels where the warped motion changes by more
	/// than featherThreshold pixels between neighbours get a 3x3 low-pass.
	bool feather = true;
	float featherThreshold = 2.0f;
	/// Connectedness factor of pixels the solver marked invalid (occluded or
	/// inconsistent both ways), when validity masks are given.
	float invalidConfidence = 0.25f;

	/// \brief Invalid, naming each value, when one is out of its range;
	/// nothing is adjusted.
	core::Validation validate() const;
};

/// \brief One image to warp into the output, with its displacement already
/// scaled to the output position (alpha * d in eq. 5.1) and its blend weight.
struct WarpLayer {
	cv::Mat image; ///< CV_8UC3.
	cv::Mat displacement; ///< CV_32FC2 on the image's grid, pixels; finite.
	float weight = 0.0f; ///< Blend weight alpha_i; the weights of all layers sum to 1.
	/// Optional CV_32F per-pixel confidence in [0, 1] on the image's grid,
	/// multiplied into the connectedness (empty = 1 everywhere).
	cv::Mat confidence;
};

/// \brief The checks renderLayers() makes (shared by the GL renderer):
/// at least one layer, CV_8UC3 images and finite CV_32FC2 displacements of
/// one size, weights finite, >= 0 and summing to 1 within 1e-4, confidence
/// CV_32FC1 in [0, 1] or empty.
/// \retval core::ErrorCode::InvalidArgument The first problem, prefixed by
///         \p caller and naming the layer.
core::Result<void> checkLayers(const std::vector<WarpLayer> &layers, const std::string &caller);

/// \brief Forward-warps each layer's per-pixel triangle mesh by its
/// displacement (z-buffer: larger motion magnitude in front), weights it by
/// connectedness times its blend weight, and blends (eq. 5.4-5.5 generalised
/// to N images). Output CV_8UC3.
///
/// The exact rules (mesh, fill rule, interpolation, sampling, depth ties,
/// feathering) are specified at the top of cpu_renderer.cpp, the reference a
/// GPU renderer is tested against. Layers with weight 0 are not drawn. A pixel
/// that no drawn layer covers with positive connectedness gets the weighted
/// average of the layers' un-warped pixels.
/// \retval core::ErrorCode::InvalidArgument No layers, sizes or types differ,
///         non-finite displacement, weights negative or not summing to 1
///         (within 1e-4), or invalid options.
/// \context Deterministic, whatever the thread count. Reentrant; each
///         calling thread keeps its working buffers (about 70 bytes per pixel)
///         for reuse.
core::Result<cv::Mat> renderLayers(const std::vector<WarpLayer> &layers,
                                   const RenderOptions &options = {});

/// \brief Two-image interpolation at \p alpha in [0, 1] (eq. 5.4): A warped by
/// alpha * flowAToB with weight 1 - alpha, B by (1 - alpha) * flowBToA with
/// weight alpha. NaN field entries are treated as zero motion with zero
/// connectedness.
/// \retval core::ErrorCode::InvalidArgument Images not CV_8UC3 of one size,
///         fields not CV_32FC2 of that size, alpha outside [0, 1], or invalid
///         options.
/// \context As renderLayers().
core::Result<cv::Mat> interpolatePair(const cv::Mat &a, const cv::Mat &b, const cv::Mat &flowAToB,
                                      const cv::Mat &flowBToA, float alpha,
                                      const RenderOptions &options = {});

/// \brief As above, with the solver's validity masks (CV_8UC1, 255 = the
/// correspondence is consistent both ways, 0 = occluded or unsure; empty =
/// all valid): an invalid pixel's connectedness is scaled by
/// RenderOptions::invalidConfidence, so the other image shows there.
core::Result<cv::Mat> interpolatePair(const cv::Mat &a, const cv::Mat &b, const cv::Mat &flowAToB,
                                      const cv::Mat &flowBToA, const cv::Mat &validA,
                                      const cv::Mat &validB, float alpha,
                                      const RenderOptions &options = {});

/// \brief Connectedness c = 1 - div(d)^2 clamped to [0, 1] (eq. 5.3), CV_32F.
///
/// div(d) = (u(x+r) - u(x-r)) / 2r + (v(y+r) - v(y-r)) / 2r with indices
/// clamped to the image; c is 0 where the divergence is not finite. The
/// renderer floors it at RenderOptions::minConnectedness.
/// \param[in] displacement CV_32FC2, pixels.
/// \param[in] radius r >= 1, pixels.
/// \return The connectedness, or an empty Mat if displacement is not a
///         non-empty CV_32FC2 or radius < 1.
cv::Mat connectedness(const cv::Mat &displacement, int radius);

} // namespace timeslice::effects
