// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

// Fitting one translet's transform (translets.cpp): the RANSAC fallback
// ladder from the requested model down to a translation, its seeds and the
// plausibility of what it finds.

#include <algorithm>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/translets.h"

namespace timeslice::core::translet_detail {

/// Axis-aligned bounding box of a support, pixel centres inclusive.
struct Box {
	int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
	bool empty() const { return x1 < x0; }
	void add(const Box &o)
	{
		if (o.empty())
			return;
		if (empty()) {
			*this = o;
			return;
		}
		x0 = std::min(x0, o.x0);
		y0 = std::min(y0, o.y0);
		x1 = std::max(x1, o.x1);
		y1 = std::max(y1, o.y1);
	}
};

/// The bounding box of every segment's pixels.
std::vector<Box> segmentBoxes(const Segmentation &segmentation);

/// RNG state for one RANSAC run, from the user seed and what is being fitted.
uint64_t rngState(unsigned seed, uint64_t a, uint64_t b);

/// A fitted transform and its inliers; valid false when no model fits.
struct FitResult {
	cv::Matx33d bFromA = cv::Matx33d::eye();
	std::vector<int> inliers;
	bool valid = false;
};

/// The fallback ladder: the requested model, then each simpler one (perspective
/// -> affine -> similarity -> translation by median displacement). A rung is
/// skipped when there are too few matches for it (matchesNeeded), when OpenCV
/// finds no model, when the model is implausible, or when it keeps fewer than
/// minInliers inliers. If no rung succeeds the translet is invalid.
FitResult fitTranslet(const std::vector<int> &edglets, const std::vector<cv::Point2f> &pointsA,
                      const std::vector<cv::Point2f> &pointsB, const Box &box,
                      const TransletOptions &options, uint64_t state);

} // namespace timeslice::core::translet_detail
