// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <opencv2/core.hpp>

namespace timeslice::effects {

/// \brief The renderer's per-pixel confidence from a solver validity mask.
///
/// c = invalidConfidence + (1 - invalidConfidence) * valid / 255: 1 where the
/// correspondence is consistent (255), \p invalidConfidence where it is
/// occluded or unsure (0), so that such a pixel keeps a small share and still
/// shows where nothing else covers it. interpolatePair(), pairInput() and
/// sampleInput() convert their masks with this (through renderableField()).
/// \param[in] valid CV_8UC1 (255 = valid, 0 = invalid), or empty.
/// \param[in] invalidConfidence The confidence of an invalid pixel, in [0, 1]
///            (RenderOptions::invalidConfidence).
/// \return CV_32FC1 of the mask's size; empty where \p valid is empty (all
///         valid: the renderer reads an empty confidence as 1).
cv::Mat confidenceFromValidity(const cv::Mat &valid, float invalidConfidence);

/// \brief A solved field as the renderer takes it, with its confidence.
struct RenderableField {
	cv::Mat field; ///< CV_32FC2: the field, its non-finite vectors set to 0.
	cv::Mat confidence; ///< CV_32FC1: confidenceFromValidity(), 0 where the field was not
	                    ///< finite.
};

/// \brief \p flow and \p valid made renderable: a vector with a NaN or an
/// infinity (a point the solver could not place) becomes 0 and gets no
/// confidence, so that no other image's pixel is drawn from it.
/// \param[in] flow CV_32FC2.
/// \param[in] valid CV_8UC1 of its size, or empty (all valid: confidence 1).
/// \param[in] invalidConfidence As for confidenceFromValidity().
RenderableField renderableField(const cv::Mat &flow, const cv::Mat &valid, float invalidConfidence);

} // namespace timeslice::effects
