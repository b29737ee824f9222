// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/edglets.h"
#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief Options of the flank colours: the colour on each side of an edglet.
///
/// A shape context sees only where the edglets are. The two edges of a
/// column, or of a row of windows, have nearly the same neighbourhood; what
/// tells them apart is which side is bright and which is dark. The Compass
/// operator finds an edglet where the colours of its two half-discs differ;
/// the flank colours keep those two colours for the matching.
struct FlankOptions {
	/// Distance (pixels) from the edglet along its normal, each way, at
	/// which the colours are read.
	float offset = 1.5f;
	/// Gaussian sigma (pixels) of the smoothing applied before reading.
	double sigma = 0.5;

	Validation validate() const;
};

/// Columns of a flank-colour row: CIE Lab at p + offset n, then at p - offset n.
inline constexpr int kFlankColumns = 6;

/// \brief The CIE Lab colours on both flanks of each edglet.
///
/// Row i holds L, a, b (L in [0, 100]) at e_i + offset n_i and then at
/// e_i - offset n_i, with n_i = (cos theta_i, sin theta_i) the edglet's
/// normal, read bilinearly from the image smoothed by sigma (the border
/// replicated).
/// \param[in] image The image the edglets were detected in: CV_8UC3 BGR,
///            or its CV_32FC3 CIE Lab as CompassResponse::lab holds it (which
///            saves converting it again; the result is the same).
/// \return CV_32F, rows = edglets.size(), kFlankColumns columns.
/// \retval ErrorCode::InvalidArgument Empty, or neither CV_8UC3 nor CV_32FC3 image, invalid
///         options, or an edglet with a non-finite position or orientation.
/// \context Deterministic, whatever the thread count.
Result<cv::Mat> computeFlankColours(const cv::Mat &image, const std::vector<Edglet> &edglets,
                                    const FlankOptions &options);

/// \brief How different two edglets' flanks are: the mean CIE Lab distance
/// of their facing flanks, divided by 100 (the range of L).
///
/// Orientations are taken mod pi, so two edglets along the same line can
/// have normals that point opposite ways; \p opposite (cos(theta - theta')
/// < 0) pairs each flank with the other's far flank, so that the bright
/// side of an edge is always compared with the bright side of its partner.
/// \param[in] a,b Rows of computeFlankColours() (kFlankColumns floats each).
float flankDistance(const float *a, const float *b, bool opposite);

} // namespace timeslice::core
