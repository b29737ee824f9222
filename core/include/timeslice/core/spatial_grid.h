// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

namespace timeslice::core {

/// \brief Points bucketed into a uniform grid of square cells, for finding
/// the points near a position (the matching's candidates within the search
/// radius, a shape context's neighbours within its outer radius).
///
/// The cells are at least the query radius wide, so a query visits at most
/// 3x3 cells. Points spread far apart would make many empty cells: the cells
/// are widened (by max(1.25, sqrt(cells / limit)) at a time) until there are
/// at most 4n + 64 of them for n points. Non-finite points are left out.
/// \context Immutable after construction; visit() may be called from several
///          threads at once.
class SpatialGrid
{
public:
	/// \brief Buckets \p points (indices into the span are what visit()
	/// reports) into cells at least \p minCell wide.
	/// \param[in] points Pixels; copied, not kept.
	/// \param[in] minCell The smallest cell width, pixels, > 0 (the largest
	///            radius that queries will use).
	SpatialGrid(std::span<const cv::Point2f> points, float minCell);

	/// \brief Calls f(i) for every point i in the cells that overlap the
	/// square of half-side \p radius around \p p: every point within
	/// \p radius of p and some farther ones, which the caller tests. The
	/// cells are visited row by row, and each lists its points in index
	/// order, so the order of the calls is fixed.
	template <typename F> void visit(cv::Point2f p, float radius, F &&f) const
	{
		const int x0 = std::max(
		        0, static_cast<int>(std::floor((p.x - radius - originX_) / cell_)));
		const int x1 =
		        std::min(width_ - 1,
		                 static_cast<int>(std::floor((p.x + radius - originX_) / cell_)));
		const int y0 = std::max(
		        0, static_cast<int>(std::floor((p.y - radius - originY_) / cell_)));
		const int y1 =
		        std::min(height_ - 1,
		                 static_cast<int>(std::floor((p.y + radius - originY_) / cell_)));
		for (int y = y0; y <= y1; ++y)
			for (int x = x0; x <= x1; ++x) {
				const int c = y * width_ + x;
				for (int k = cellStart_[c]; k < cellStart_[c + 1]; ++k)
					f(items_[k]);
			}
	}

	/// \brief The cell width, pixels (>= minCell).
	float cellSize() const { return cell_; }
	/// \brief The number of cells across and down.
	cv::Size cells() const { return { width_, height_ }; }

private:
	int cellIndex(cv::Point2f p) const;

	float originX_ = 0.0f, originY_ = 0.0f;
	float cell_ = 1.0f;
	int width_ = 1, height_ = 1;
	std::vector<int> cellStart_; ///< width * height + 1 offsets into items_.
	std::vector<int> items_; ///< Point indices, by cell, ascending within a cell.
};

} // namespace timeslice::core
