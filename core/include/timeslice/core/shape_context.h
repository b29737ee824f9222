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
	bool oriented = false;

	Validation validate();
	int size() const { return radialBins * angularBins; }
};

/// \brief One descriptor per edglet.
/// \return CV_32F, rows = edglets.size(), cols = options.size(); each row sums
///         to 1 (an isolated edglet gets a zero row).
Result<cv::Mat> computeShapeContexts(const std::vector<Edglet> &edglets,
                                     const ShapeContextOptions &options);

} // namespace timeslice::core
