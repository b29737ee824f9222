// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/spatial_grid.h"

namespace timeslice::core {

namespace {

bool finite(cv::Point2f p)
{
	return std::isfinite(p.x) && std::isfinite(p.y);
}

} // namespace

SpatialGrid::SpatialGrid(std::span<const cv::Point2f> points, float minCell)
{
	float minX = 0.0f, minY = 0.0f, maxX = 0.0f, maxY = 0.0f;
	bool any = false;
	for (const cv::Point2f &p : points) {
		if (!finite(p))
			continue;
		if (!any) {
			minX = maxX = p.x;
			minY = maxY = p.y;
			any = true;
		}
		minX = std::min(minX, p.x), maxX = std::max(maxX, p.x);
		minY = std::min(minY, p.y), maxY = std::max(maxY, p.y);
	}
	originX_ = minX, originY_ = minY;
	// Any cell at least minCell wide is correct; a wider one keeps the grid
	// from being much larger than the point set.
	const double limit = 4.0 * static_cast<double>(points.size()) + 64.0;
	double cell = minCell;
	for (;;) {
		const double w = std::floor((static_cast<double>(maxX) - minX) / cell) + 1.0;
		const double h = std::floor((static_cast<double>(maxY) - minY) / cell) + 1.0;
		if (w * h <= limit) {
			width_ = static_cast<int>(w), height_ = static_cast<int>(h);
			break;
		}
		cell *= std::max(1.25, std::sqrt(w * h / limit));
	}
	cell_ = static_cast<float>(cell);

	const std::size_t cells = static_cast<std::size_t>(width_) * height_;
	std::vector<int> cellOf(points.size(), -1);
	cellStart_.assign(cells + 1, 0);
	for (std::size_t i = 0; i < points.size(); ++i)
		if (finite(points[i])) {
			cellOf[i] = cellIndex(points[i]);
			++cellStart_[cellOf[i] + 1];
		}
	for (std::size_t c = 0; c < cells; ++c)
		cellStart_[c + 1] += cellStart_[c];
	items_.resize(cellStart_.back());
	std::vector<int> fill(cellStart_.begin(), cellStart_.end() - 1);
	// Filled in index order, so each cell lists its points in index order.
	for (std::size_t i = 0; i < points.size(); ++i)
		if (cellOf[i] >= 0)
			items_[fill[cellOf[i]]++] = static_cast<int>(i);
}

int SpatialGrid::cellIndex(cv::Point2f p) const
{
	const int x = std::clamp(static_cast<int>((p.x - originX_) / cell_), 0, width_ - 1);
	const int y = std::clamp(static_cast<int>((p.y - originY_) / cell_), 0, height_ - 1);
	return y * width_ + x;
}

} // namespace timeslice::core
