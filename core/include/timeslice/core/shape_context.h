// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/edglets.h"
#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief Options of the localized shape-context descriptor (Belongie et al.
/// 2002, restricted to a neighbourhood of each edglet; seed paper ch. 4.5).
struct ShapeContextOptions {
	int radialBins = 5; ///< Log-spaced rings between innerRadius and outerRadius.
	int angularBins = 12;
	float innerRadius = 2.0f; ///< Pixels.
	float outerRadius = 24.0f; ///< Pixels; only edglets this close contribute.
	/// Measure angles relative to the edglet's own orientation, making the
	/// descriptor invariant to rotation (orientation is mod pi, so the
	/// histogram is folded accordingly).
	///
	/// Unoriented, the angularBins sectors split [0, 2 pi) of the absolute
	/// direction atan2(dy, dx) (x right, y down, so angles grow clockwise on
	/// screen). Oriented, the direction relative to the edglet's orientation is
	/// folded mod pi (a neighbour and its point reflection through the edglet
	/// are indistinguishable, as the orientation itself is) and the
	/// angularBins sectors split [0, pi): same bin count, half the angular
	/// extent, no bin left unused.
	bool oriented = false;
	/// Each neighbour adds its Edglet::strength to its bin instead of 1, so
	/// strong edges dominate weak ones (rows are still normalised to sum 1; an
	/// edglet whose neighbours all have strength 0 gets a zero row).
	bool weightByStrength = false;

	Validation validate() const;
	int size() const { return radialBins * angularBins; }
};

/// \brief One descriptor per edglet.
///
/// Row i is the histogram of the other edglets j within outerRadius of edglet
/// i (distance <= outerRadius), binned by ring * angularBins + sector. Ring
/// edges are innerRadius * (outerRadius / innerRadius)^(r / radialBins),
/// r = 0 .. radialBins; points closer than innerRadius (including coincident
/// ones, which go to sector 0) fall into ring 0.
/// \return CV_32F, rows = edglets.size(), cols = options.size(); each row sums
///         to 1 (an isolated edglet gets a zero row).
/// \retval ErrorCode::InvalidArgument Invalid options, a non-finite position
///         (or orientation when oriented, or strength when weightByStrength),
///         or a negative strength when weightByStrength.
/// \context Deterministic, whatever the thread count.
Result<cv::Mat> computeShapeContexts(const std::vector<Edglet> &edglets,
                                     const ShapeContextOptions &options);

} // namespace timeslice::core
