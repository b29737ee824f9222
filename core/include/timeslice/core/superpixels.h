// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/edglets.h"
#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief Options of the homogeneous-region decomposition (seed paper ch. 4.4).
struct SegmentationOptions {
	/// Felzenszwalb-Huttenlocher parameters (OpenCV ximgproc GraphSegmentation).
	double sigma = 0.8;
	float k = 100.0f;
	int minSize = 20;
	/// The segmentation runs on an image downscaled so its longer side is at
	/// most this many pixels (labels are upsampled back); 0 = full size.
	int maxWorkingSize = 480;
	/// Segments with fewer edglets than this are merged into neighbours.
	int minEdgletsPerSegment = 4;

	Validation validate() const;
};

/// \brief A partition of the image into segments that together cover it.
struct Segmentation {
	cv::Mat labels; ///< CV_32S, values 0 .. count-1, every pixel labelled.
	int count = 0;
	/// For each segment, the indices (into the EdgletSet) of its edglets.
	std::vector<std::vector<int>> edgletsOfSegment;
	/// Symmetric adjacency: neighbours[i] lists the segments sharing a border with i, sorted.
	std::vector<std::vector<int>> neighbours;
};

/// \brief The FH superpixels of the last working image segmented, for reuse.
///
/// segmentImage() runs FH on the image downscaled to maxWorkingSize. The
/// solver segments every level of its pyramid, and a level's working image
/// is often exactly the next coarser level's image (960x540 or 1920x1080
/// frames with the default 480): given the same cache for both, the second
/// segmentation reuses the superpixels of the first. The result is the same
/// with or without a cache; a cache serves one thread at a time.
class SuperpixelCache
{
public:
	/// The FH labels (CV_32S, at the working size) of \p working under \p
	/// options, or nullptr when the cache holds another image or options.
	const cv::Mat *find(const cv::Mat &working, const SegmentationOptions &options) const;
	/// Keeps \p labels as the FH labels of \p working (both are copied).
	void store(const cv::Mat &working, const SegmentationOptions &options,
	           const cv::Mat &labels);
	/// How often find() has returned labels.
	int hits() const { return hits_; }

private:
	cv::Mat working_, labels_;
	double sigma_ = 0.0;
	float k_ = 0.0f;
	int minSize_ = 0;
	mutable int hits_ = 0;
};

/// \brief FH superpixels combined with the edglets: segments with fewer than
/// minEdgletsPerSegment edglets are merged into spatial neighbours (the one
/// with the longest shared border, ties broken by the smaller label).
/// An image with no edglets at all gives a single segment.
///
/// Each edglet belongs to the segment of its pixel (position rounded to the
/// nearest pixel centre). Sparse segments are merged fewest edglets first
/// (ties: smaller label), each into the neighbour with which it shares the
/// most 4-connected pixel pairs, until every segment has at least
/// minEdgletsPerSegment edglets or one segment is left; fewer edglets in all
/// than minEdgletsPerSegment give a single segment. Labels are numbered in
/// order of first appearance in a row-major scan; edgletsOfSegment lists
/// ascending edglet indices; neighbours use 4-connectivity.
/// \param[in] bgr CV_8UC3 image.
/// \param[in] edglets Edglets of that image, in its pixel coordinates.
/// \param[in,out] cache Optional: superpixels to reuse, and where this
///                call's are kept.
/// \retval ErrorCode::InvalidArgument Invalid options, an empty or
///         non-CV_8UC3 image, an edglet whose rounded position lies outside
///         the image, or an OpenCV failure.
/// \context Deterministic for given inputs, whatever the thread count.
Result<Segmentation> segmentImage(const cv::Mat &bgr, const std::vector<Edglet> &edglets,
                                  const SegmentationOptions &options,
                                  SuperpixelCache *cache = nullptr);

} // namespace timeslice::core
