// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/shape_context.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <numbers>
#include <string>

#include <opencv2/core/utility.hpp>

namespace timeslice::core {

Validation ShapeContextOptions::validate()
{
	std::string message;
	auto fail = [&message](const std::string &what) {
		if (!message.empty())
			message += "; ";
		message += what;
	};
	if (radialBins < 1)
		fail("radialBins must be >= 1 (got " + std::to_string(radialBins) + ")");
	if (angularBins < 1)
		fail("angularBins must be >= 1 (got " + std::to_string(angularBins) + ")");
	if (!(innerRadius > 0.0f) || !std::isfinite(innerRadius))
		fail("innerRadius must be finite and > 0 (got " + std::to_string(innerRadius) +
		     ")");
	if (!(outerRadius > innerRadius) || !std::isfinite(outerRadius))
		fail("outerRadius must be finite and > innerRadius (got " +
		     std::to_string(outerRadius) + ")");
	if (message.empty())
		return {};
	return { Validity::Invalid, "ShapeContextOptions: " + message };
}

namespace {

/// Edglets bucketed into square cells at least outerRadius wide, so the
/// neighbours of a point lie in its own cell and the eight around it.
struct Grid {
	float originX = 0.0f, originY = 0.0f;
	float cell = 1.0f;
	int width = 1, height = 1;
	std::vector<int> start; ///< width * height + 1 offsets into order.
	std::vector<int> order; ///< Edglet indices, by cell, ascending within a cell.

	int cellX(float x) const { return std::clamp(int((x - originX) / cell), 0, width - 1); }
	int cellY(float y) const { return std::clamp(int((y - originY) / cell), 0, height - 1); }
};

Grid buildGrid(const std::vector<Edglet> &edglets, float outerRadius)
{
	Grid grid;
	float minX = edglets[0].position.x, maxX = minX;
	float minY = edglets[0].position.y, maxY = minY;
	for (const Edglet &e : edglets) {
		minX = std::min(minX, e.position.x), maxX = std::max(maxX, e.position.x);
		minY = std::min(minY, e.position.y), maxY = std::max(maxY, e.position.y);
	}
	grid.originX = minX, grid.originY = minY;
	// Widen the cells if the points are so spread out that the grid would be
	// much larger than the point set (correct for any cell >= outerRadius).
	const double limit = 4.0 * static_cast<double>(edglets.size()) + 64.0;
	double cell = outerRadius;
	for (;;) {
		const double w = std::floor((static_cast<double>(maxX) - minX) / cell) + 1.0;
		const double h = std::floor((static_cast<double>(maxY) - minY) / cell) + 1.0;
		if (w * h <= limit) {
			grid.width = static_cast<int>(w), grid.height = static_cast<int>(h);
			break;
		}
		cell *= std::max(1.25, std::sqrt(w * h / limit));
	}
	grid.cell = static_cast<float>(cell);

	const size_t cells = static_cast<size_t>(grid.width) * grid.height;
	std::vector<int> cellOf(edglets.size());
	grid.start.assign(cells + 1, 0);
	for (size_t i = 0; i < edglets.size(); ++i) {
		const cv::Point2f p = edglets[i].position;
		cellOf[i] = grid.cellY(p.y) * grid.width + grid.cellX(p.x);
		++grid.start[cellOf[i] + 1];
	}
	for (size_t c = 0; c < cells; ++c)
		grid.start[c + 1] += grid.start[c];
	grid.order.resize(edglets.size());
	std::vector<int> fill(grid.start.begin(), grid.start.end() - 1);
	for (size_t i = 0; i < edglets.size(); ++i)
		grid.order[fill[cellOf[i]]++] = static_cast<int>(i);
	return grid;
}

/// Fills the descriptor rows [begin, end).
class ShapeContextBody : public cv::ParallelLoopBody
{
public:
	ShapeContextBody(const std::vector<Edglet> &edglets, const ShapeContextOptions &options,
	                 const Grid &grid, cv::Mat &out, int stripes)
	    : edglets_(edglets), options_(options), grid_(grid), out_(out), stripes_(stripes)
	{
		// Squared interior ring edges: ring = number of edges <= r^2.
		const double ratio = static_cast<double>(options.outerRadius) / options.innerRadius;
		for (int r = 1; r < options.radialBins; ++r) {
			const double edge = options.innerRadius *
			                    std::pow(ratio, double(r) / options.radialBins);
			ringEdges2_.push_back(static_cast<float>(edge * edge));
		}
		outer2_ = options.outerRadius * options.outerRadius;
		const double extent = options.oriented ? std::numbers::pi : 2.0 * std::numbers::pi;
		sectorScale_ = static_cast<float>(options.angularBins / extent);
	}

	void operator()(const cv::Range &range) const override
	{
		const int n = static_cast<int>(edglets_.size());
		for (int stripe = range.start; stripe < range.end; ++stripe) {
			const int begin =
			        static_cast<int>(static_cast<long long>(n) * stripe / stripes_);
			const int end = static_cast<int>(static_cast<long long>(n) * (stripe + 1) /
			                                 stripes_);
			for (int i = begin; i < end; ++i)
				computeRow(i);
		}
	}

private:
	void computeRow(int i) const
	{
		const Edglet &self = edglets_[i];
		float *row = out_.ptr<float>(i);
		const int angular = options_.angularBins;
		const float twoPi = static_cast<float>(2.0 * std::numbers::pi);
		float c = 1.0f, s = 0.0f;
		if (options_.oriented) {
			c = std::cos(self.orientation);
			s = std::sin(self.orientation);
		}
		const int cx = grid_.cellX(self.position.x), cy = grid_.cellY(self.position.y);
		for (int gy = std::max(0, cy - 1); gy <= std::min(grid_.height - 1, cy + 1); ++gy)
			for (int gx = std::max(0, cx - 1); gx <= std::min(grid_.width - 1, cx + 1);
			     ++gx) {
				const int cellIndex = gy * grid_.width + gx;
				for (int k = grid_.start[cellIndex]; k < grid_.start[cellIndex + 1];
				     ++k) {
					const int j = grid_.order[k];
					if (j == i)
						continue;
					const Edglet &other = edglets_[j];
					float dx = other.position.x - self.position.x;
					float dy = other.position.y - self.position.y;
					const float d2 = dx * dx + dy * dy;
					if (d2 > outer2_)
						continue;
					int ring = 0;
					while (ring < static_cast<int>(ringEdges2_.size()) &&
					       d2 >= ringEdges2_[ring])
						++ring;
					float theta;
					if (options_.oriented) {
						// Direction in the edglet's frame, folded into [0,
						// pi].
						float u = c * dx + s * dy, v = -s * dx + c * dy;
						if (v < 0.0f || (v == 0.0f && u < 0.0f))
							u = -u, v = -v;
						theta = std::atan2(v, u);
					} else {
						theta = std::atan2(dy, dx);
						if (theta < 0.0f)
							theta += twoPi;
					}
					const int sector =
					        std::min(angular - 1,
					                 static_cast<int>(theta * sectorScale_));
					row[ring * angular + sector] +=
					        options_.weightByStrength ? other.strength : 1.0f;
				}
			}
		double sum = 0.0;
		for (int b = 0; b < out_.cols; ++b)
			sum += row[b];
		if (sum > 0.0) {
			const float inv = static_cast<float>(1.0 / sum);
			for (int b = 0; b < out_.cols; ++b)
				row[b] *= inv;
		}
	}

	const std::vector<Edglet> &edglets_;
	const ShapeContextOptions &options_;
	const Grid &grid_;
	cv::Mat &out_;
	int stripes_;
	std::vector<float> ringEdges2_;
	float outer2_ = 0.0f;
	float sectorScale_ = 0.0f;
};

} // namespace

Result<cv::Mat> computeShapeContexts(const std::vector<Edglet> &edglets,
                                     const ShapeContextOptions &options)
{
	ShapeContextOptions checked = options;
	if (const Validation v = checked.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, "computeShapeContexts: " + v.message);
	for (size_t i = 0; i < edglets.size(); ++i) {
		const Edglet &e = edglets[i];
		bool ok = std::isfinite(e.position.x) && std::isfinite(e.position.y);
		if (checked.oriented)
			ok = ok && std::isfinite(e.orientation);
		if (checked.weightByStrength)
			ok = ok && std::isfinite(e.strength) && e.strength >= 0.0f;
		if (!ok)
			return makeError(
			        ErrorCode::InvalidArgument,
			        "computeShapeContexts: edglet " + std::to_string(i) +
			                " has a non-finite position, orientation or strength, "
			                "or a negative strength");
	}

	try {
		cv::Mat out =
		        cv::Mat::zeros(static_cast<int>(edglets.size()), checked.size(), CV_32F);
		if (edglets.empty())
			return out;
		const Grid grid = buildGrid(edglets, checked.outerRadius);
		// A fixed stripe count: each row is computed by one task in a fixed
		// order, so the result does not depend on the number of threads.
		const int stripes = static_cast<int>(std::min<size_t>(64, edglets.size()));
		ShapeContextBody body(edglets, checked, grid, out, stripes);
		cv::parallel_for_(cv::Range(0, stripes), body, stripes);
		return out;
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidArgument,
		                 std::string("computeShapeContexts: OpenCV failed: ") + e.what());
	} catch (const std::bad_alloc &) {
		return makeError(ErrorCode::InvalidArgument, "computeShapeContexts: out of memory");
	}
}

} // namespace timeslice::core
