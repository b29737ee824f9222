// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/shape_context.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <numbers>
#include <string>

#include <opencv2/core/utility.hpp>

#include "timeslice/core/spatial_grid.h"

namespace timeslice::core {

Validation ShapeContextOptions::validate() const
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

/// Fills the descriptor rows [begin, end).
class ShapeContextBody : public cv::ParallelLoopBody
{
public:
	ShapeContextBody(const std::vector<Edglet> &edglets, const ShapeContextOptions &options,
	                 const SpatialGrid &grid, cv::Mat &out, int stripes)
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
		grid_.visit(self.position, options_.outerRadius, [&](int j) {
			if (j == i)
				return;
			const Edglet &other = edglets_[j];
			float dx = other.position.x - self.position.x;
			float dy = other.position.y - self.position.y;
			const float d2 = dx * dx + dy * dy;
			if (d2 > outer2_)
				return;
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
			        std::min(angular - 1, static_cast<int>(theta * sectorScale_));
			row[ring * angular + sector] +=
			        options_.weightByStrength ? other.strength : 1.0f;
		});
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
	const SpatialGrid &grid_;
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
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, "computeShapeContexts: " + v.message);
	for (size_t i = 0; i < edglets.size(); ++i) {
		const Edglet &e = edglets[i];
		bool ok = std::isfinite(e.position.x) && std::isfinite(e.position.y);
		if (options.oriented)
			ok = ok && std::isfinite(e.orientation);
		if (options.weightByStrength)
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
		        cv::Mat::zeros(static_cast<int>(edglets.size()), options.size(), CV_32F);
		if (edglets.empty())
			return out;
		std::vector<cv::Point2f> positions(edglets.size());
		std::transform(edglets.begin(), edglets.end(), positions.begin(),
		               [](const Edglet &e) { return e.position; });
		const SpatialGrid grid(positions, options.outerRadius);
		// A fixed stripe count: each row is computed by one task in a fixed
		// order, so the result does not depend on the number of threads.
		const int stripes = static_cast<int>(std::min<size_t>(64, edglets.size()));
		ShapeContextBody body(edglets, options, grid, out, stripes);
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
