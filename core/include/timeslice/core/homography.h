// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <cmath>
#include <limits>

#include <opencv2/core.hpp>

namespace timeslice::core {

/// \brief |w| below which a point counts as lying on the line that a
/// homography sends to infinity (applyHomography()).
inline constexpr double kHomographyMinW = 1e-12;

/// \brief The image of \p pointInA under the homography \p bFromA:
/// (x / w, y / w) with (x, y, w) = bFromA (p.x, p.y, 1).
///
/// Where |w| < kHomographyMinW the point lies on (or within rounding of) the
/// line that bFromA sends to infinity and has no finite image: the result is
/// then (NaN, NaN), never a huge finite value or the point itself, so that
/// every caller decides what such a point means (a sample with no
/// evidence, a prediction that keeps its position, an outlier). An affine
/// transform (last row 0, 0, 1) always has a finite image.
/// \param[in] bFromA 3x3 homography from A's pixels to B's.
/// \param[in] pointInA Pixels in A.
/// \return Pixels in B, or (NaN, NaN) as above.
inline cv::Point2d applyHomography(const cv::Matx33d &bFromA, cv::Point2d pointInA)
{
	const double x = bFromA(0, 0) * pointInA.x + bFromA(0, 1) * pointInA.y + bFromA(0, 2);
	const double y = bFromA(1, 0) * pointInA.x + bFromA(1, 1) * pointInA.y + bFromA(1, 2);
	const double w = bFromA(2, 0) * pointInA.x + bFromA(2, 1) * pointInA.y + bFromA(2, 2);
	if (!(std::abs(w) >= kHomographyMinW))
		return { std::numeric_limits<double>::quiet_NaN(),
			 std::numeric_limits<double>::quiet_NaN() };
	return { x / w, y / w };
}

} // namespace timeslice::core
