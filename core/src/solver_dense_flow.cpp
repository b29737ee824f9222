// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "solver_internal.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace timeslice::core::solver_detail {

namespace {

/// p + d(p) for every pixel p: the remap() table that samples the target
/// image along a field.
cv::Mat targetPositions(const cv::Mat &flow)
{
	cv::Mat map(flow.size(), CV_32FC2);
	for (int y = 0; y < flow.rows; ++y) {
		const cv::Vec2f *d = flow.ptr<cv::Vec2f>(y);
		cv::Vec2f *m = map.ptr<cv::Vec2f>(y);
		for (int x = 0; x < flow.cols; ++x)
			m[x] = cv::Vec2f(x + d[x][0], y + d[x][1]);
	}
	return map;
}

/// Per-pixel photometric cost of a field: |A(p) - B(p + d(p))| summed over
/// the colour channels, averaged over a (2 r + 1)^2 window.
cv::Mat warpCost(const cv::Mat &a, const cv::Mat &b, const cv::Mat &flow, int radius)
{
	const cv::Mat map = targetPositions(flow);
	cv::Mat warped, diff, cost;
	cv::remap(b, warped, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
	cv::absdiff(a, warped, diff);
	diff.convertTo(diff, CV_32FC3);
	cv::transform(diff, cost, cv::Matx13f(1.0f, 1.0f, 1.0f));
	cv::blur(cost, cost, cv::Size(2 * radius + 1, 2 * radius + 1), cv::Point(-1, -1),
	         cv::BORDER_REPLICATE);
	return cost;
}

} // namespace

/// Forward-backward error |d_ab(p) + d_ba(p + d_ab(p))|, pixels (CV_32F);
/// +infinity where p + d_ab(p) leaves the image.
cv::Mat consistencyError(const cv::Mat &flowAB, const cv::Mat &flowBA)
{
	const cv::Mat map = targetPositions(flowAB);
	cv::Mat back;
	cv::remap(flowBA, back, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
	          cv::Scalar(std::nanf(""), std::nanf("")));
	cv::Mat error(flowAB.size(), CV_32F);
	for (int y = 0; y < flowAB.rows; ++y) {
		const cv::Vec2f *d = flowAB.ptr<cv::Vec2f>(y);
		const cv::Vec2f *b = back.ptr<cv::Vec2f>(y);
		const cv::Vec2f *m = map.ptr<cv::Vec2f>(y);
		float *e = error.ptr<float>(y);
		for (int x = 0; x < flowAB.cols; ++x) {
			const bool inside =
			        insideFrame(flowAB.size(), cv::Point2f(m[x][0], m[x][1]));
			e[x] = inside ? std::hypot(d[x][0] + b[x][0], d[x][1] + b[x][1])
			              : std::numeric_limits<float>::infinity();
		}
	}
	return error;
}

/// valid(p) = |d_ab(p) + d_ba(p + d_ab(p))| < tolerance, as a CV_8U mask.
cv::Mat consistency(const cv::Mat &flowAB, const cv::Mat &flowBA, float tolerance)
{
	const cv::Mat error = consistencyError(flowAB, flowBA);
	cv::Mat valid = error < tolerance; // NaN and +inf compare false: invalid.
	return valid;
}

cv::Mat grey(const cv::Mat &bgr)
{
	cv::Mat g;
	cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
	return g;
}

cv::Mat disFlow(const cv::Mat &greyA, const cv::Mat &greyB)
{
	cv::Ptr<cv::DISOpticalFlow> dis =
	        cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
	cv::Mat flow;
	dis->calc(greyA, greyB, flow);
	return flow;
}

/// Hybrid fusion: per pixel, the perceptual field where it explains the
/// images at least as well as the dense flow (within \p margin), the dense
/// flow elsewhere and within fusionBorder pixels of the image border.
/// Perceptual motion wins large displacements and wide baselines, where
/// dense flow breaks; dense flow wins fine non-rigid detail.
/// \p perceptualError and \p denseError are the fields' consistencyError().
cv::Mat fuse(const cv::Mat &a, const cv::Mat &b, const cv::Mat &perceptualAB,
             const cv::Mat &perceptualError, const cv::Mat &denseAB, const cv::Mat &denseError,
             const SolverOptions &options)
{
	// Photometric cost plus the forward-backward error (capped): a field
	// that explains the colours but not the way back is overfitting.
	auto cost = [&](const cv::Mat &ab, const cv::Mat &error) {
		cv::Mat e = cv::min(error, options.fusionConsistencyCap);
		cv::blur(e, e, cv::Size(2 * options.fusionRadius + 1, 2 * options.fusionRadius + 1),
		         cv::Point(-1, -1), cv::BORDER_REPLICATE);
		return warpCost(a, b, ab, options.fusionRadius) +
		       options.fusionConsistencyWeight * e;
	};
	const cv::Mat costP = cost(perceptualAB, perceptualError);
	const cv::Mat costD = cost(denseAB, denseError);
	cv::Mat out = perceptualAB.clone();
	const int border = options.fusionBorder;
	for (int y = 0; y < out.rows; ++y) {
		const float *cp = costP.ptr<float>(y);
		const float *cd = costD.ptr<float>(y);
		const cv::Vec2f *d = denseAB.ptr<cv::Vec2f>(y);
		cv::Vec2f *o = out.ptr<cv::Vec2f>(y);
		const bool edgeRow = y < border || y >= out.rows - border;
		for (int x = 0; x < out.cols; ++x)
			if (edgeRow || x < border || x >= out.cols - border ||
			    cd[x] + options.fusionMargin < cp[x])
				o[x] = d[x];
	}
	return out;
}

/// Hybrid: the fused field refined by OpenCV's variational refinement
/// (brightness and gradient constancy with smoothness, a few fixed-point
/// iterations at full size). It polishes sub-pixel detail; it moves every
/// pixel, so motion discontinuities are softened by about its smoothness.
void refine(const cv::Mat &greyA, const cv::Mat &greyB, cv::Mat &flow, const SolverOptions &options)
{
	if (options.refinementIterations <= 0)
		return;
	cv::Ptr<cv::VariationalRefinement> vr = cv::VariationalRefinement::create();
	vr->setFixedPointIterations(options.refinementIterations);
	vr->setSorIterations(5);
	vr->setAlpha(options.refinementAlpha);
	vr->setDelta(options.refinementDelta);
	vr->setGamma(options.refinementGamma);
	vr->calc(greyA, greyB, flow);
}

} // namespace timeslice::core::solver_detail
