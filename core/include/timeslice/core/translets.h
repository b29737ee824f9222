// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <algorithm>

#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"
#include "timeslice/core/superpixels.h"

namespace timeslice::core {

/// \brief Transformation model of a translet (seed paper ch. 4.6).
enum class TransformModel {
	Similarity, ///< 4 dof, estimateAffinePartial2D.
	Affine, ///< 6 dof, estimateAffine2D.
	Perspective, ///< 8 dof, findHomography.
};

/// \brief Options of translet estimation and merging (ch. 4.6-4.7).
struct TransletOptions {
	TransformModel model = TransformModel::Similarity;
	/// RANSAC inlier threshold, pixels of reprojection error.
	double ransacThreshold = 2.0;
	int ransacIterations = 500;
	/// RANSAC seed; the same seed gives the same transforms.
	unsigned seed = 1;
	/// A translet needs at least this many inlier matches to own a transform;
	/// otherwise it is marked invalid and its motion is filled by diffusion.
	int minInliers = 4;
	/// ... and at least this fraction of its matched edglets must be inliers;
	/// a translet whose matches mostly disagree is left to diffusion.
	double minInlierRatio = 0.5;
	/// Largest plausible change of scale: the Jacobian's singular values
	/// must lie in [1 / maxScaleChange, maxScaleChange] over the support.
	double maxScaleChange = 2.0;
	/// Inliers must spread at least this far (pixels, standard deviation
	/// across their principal direction): inliers on one straight edge leave
	/// the motion along it undetermined (the aperture problem). Off by
	/// default: on real footage the solver's photometric verification and
	/// the pyramid catch these cases, and the check discards more good
	/// translets than bad (measured on Middlebury and the temple ring).
	double minInlierSpread = 0.0;
	/// Merging: neighbours whose transforms differ by less than this (mean
	/// displacement difference over the union of both supports, pixels) are
	/// merged greedily, most similar first. Lowered per outer iteration by
	/// mergeThresholdDecay, not below mergeThresholdFloor().
	double mergeThreshold = 3.0;
	double mergeThresholdDecay = 0.6;
	double mergeThresholdMin = 0.5;
	/// A merge is rejected when the re-estimated transform keeps fewer than
	/// this fraction of the two translets' inliers taken together.
	double mergeMinInlierRatio = 0.8;

	/// \brief The floor of the merge threshold: mergeThresholdMin, or
	/// mergeThreshold where that is lower (the threshold only decreases).
	double mergeThresholdFloor() const { return std::min(mergeThresholdMin, mergeThreshold); }

	/// \brief Checks every field without changing any: Invalid, naming each
	/// unusable field; Adjusted where mergeThresholdMin is above
	/// mergeThreshold (mergeThresholdFloor() then uses mergeThreshold);
	/// otherwise Valid.
	Validation validate() const;
};

/// \brief A segment (or union of merged segments) with its edglets and
/// the transform from its A-pixels to B.
struct Translet {
	std::vector<int> segments; ///< Segment labels of its spatial support.
	std::vector<int> edglets; ///< Indices of A's edglets inside the support that have a match.
	std::vector<int> inliers; ///< Subset of edglets that are RANSAC inliers.
	cv::Matx33d bFromA = cv::Matx33d::eye(); ///< Homogeneous transform, A pixels -> B pixels.
	bool valid = false; ///< False when too few inliers to estimate bFromA.
};

/// \brief The partition of A into translets.
struct TransletSet {
	std::vector<Translet> translets;
	std::vector<int> transletOfSegment; ///< Segment label -> translet index.
};

/// \brief One translet per segment, transforms estimated with RANSAC from the
/// matched edglets (pointsA[i] -> pointsB[i]; matched[i] false = occluded).
///
/// Too few matches for options.model fall back to simpler models in turn
/// (perspective -> affine -> similarity -> translation by the median
/// displacement); a model is tried only with more matches than its minimal
/// sample. Transforms that are non-finite, send a point of the segment's
/// bounding box to infinity, reflect, or scale by less than
/// 1 / options.maxScaleChange or more than options.maxScaleChange (the
/// singular values of the Jacobian at the box's corners; 0.5 and 2 by
/// default) are rejected; a translet with fewer than minInliers inliers under
/// every model is invalid.
/// \retval ErrorCode::InvalidArgument Sizes disagree, an index is out of
/// range, or the options are invalid.
/// \context Deterministic for a given seed, whatever the thread count.
Result<TransletSet> estimateTranslets(const Segmentation &segmentation,
                                      const std::vector<cv::Point2f> &pointsA,
                                      const std::vector<cv::Point2f> &pointsB,
                                      const std::vector<bool> &matched,
                                      const TransletOptions &options);

/// \brief Greedy merging of similarly transformed neighbouring translets
/// (ch. 4.7) until no neighbouring pair is closer than \p threshold; merged
/// translets are re-estimated with RANSAC. Returns the number of merges.
///
/// The dissimilarity of two neighbours is the mean |H1 p - H2 p| over their
/// inlier A-points (at most 64 of each, evenly sampled). A merge is refused
/// when the re-estimated transform keeps fewer than mergeMinInlierRatio of
/// both translets' inliers. Invalid translets are never merged: they keep no
/// transform, so their motion is left to the diffusion. On return the
/// translets are compacted (survivors in their previous order) and
/// transletOfSegment points into the new list.
Result<int> mergeTranslets(TransletSet &translets, const Segmentation &segmentation,
                           const std::vector<cv::Point2f> &pointsA,
                           const std::vector<cv::Point2f> &pointsB, double threshold,
                           const TransletOptions &options);

/// \brief Dense field d(p) = H_t p - p (eq. 4.3), CV_32FC2 on A's grid, and
/// the mask of pixels whose translet is valid (CV_8U, 255 = valid).
struct DenseField {
	cv::Mat flow; ///< CV_32FC2, pixels; 0 where invalid.
	cv::Mat known; ///< CV_8U, 255 where a valid translet defined the vector.
};
DenseField denseFieldFromTranslets(const TransletSet &translets, const Segmentation &segmentation);

} // namespace timeslice::core
