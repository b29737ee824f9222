// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "solver_internal.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "timeslice/core/bilinear.h"

namespace timeslice::core::solver_detail {

namespace {

/// The bilinear tap of \p q in an image of \p size; false where q lies
/// outside the frame (insideFrame()), so that no border is replicated.
bool footprint(cv::Size size, cv::Point2f q, BilinearTap &b)
{
	if (!insideFrame(size, q))
		return false;
	b = bilinearTap(size, q.x, q.y);
	return true;
}

/// Mean truncated grey difference |A(p) - B(H p)| over those of \p samples
/// that H maps inside B; the truncation where it maps none inside. A sample
/// that leaves B's frame is no evidence against H: charged as a misfit, it
/// made the true motion of a segment at the border, where content leaves
/// the view, cost more than any wrong motion that stays in the frame. A
/// sample with no finite image under H (applyHomography()) is no evidence
/// either.
float photometricCost(const cv::Mat &greyA, const cv::Mat &greyB,
                      const std::vector<cv::Point> &samples, const cv::Matx33d &h, float truncation)
{
	double sum = 0.0;
	size_t inside = 0;
	BilinearTap b;
	for (const cv::Point &p : samples) {
		const cv::Point2f q =
		        apply(h, cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)));
		if (!footprint(greyB.size(), q, b))
			continue;
		sum += std::min(truncation,
		                std::abs(greyA.at<float>(p) - sampleBilinear<float>(greyB, b)));
		++inside;
	}
	return inside == 0 ? truncation : static_cast<float>(sum / inside);
}

/// Fewest sample pixels a segment needs for its six affine parameters to be
/// refined (four per parameter).
constexpr int kMinRefinementSamples = 24;

/// Gauss-Newton refinement of an affine transform from A to B on the
/// sample pixels of one segment: minimises the Huber-weighted grey
/// difference B(H p) - A(p), with a little Levenberg-Marquardt damping. The
/// parameters are taken about the samples' centroid, which keeps the normal
/// equations well conditioned. Stops early where the samples no longer
/// determine the parameters (a flat segment, too few samples inside B) or
/// the step is below a thousandth of a pixel.
cv::Matx33d refineAffine(const Prepared &from, const Prepared &to,
                         const std::vector<cv::Point> &samples, const cv::Matx33d &h,
                         const SolverOptions &options)
{
	cv::Point2d c(0.0, 0.0);
	for (const cv::Point &p : samples)
		c += cv::Point2d(p.x, p.y);
	c *= 1.0 / static_cast<double>(samples.size());
	// q = M (p - c) + t with M the linear part of h and t = h(c).
	cv::Vec6d theta(h(0, 0), h(0, 1), h(0, 0) * c.x + h(0, 1) * c.y + h(0, 2), h(1, 0), h(1, 1),
	                h(1, 0) * c.x + h(1, 1) * c.y + h(1, 2));
	const double k = options.photometricHuber;
	BilinearTap b;
	for (int it = 0; it < options.photometricRefinement; ++it) {
		cv::Matx66d normal = cv::Matx66d::zeros();
		cv::Vec6d gradient(0, 0, 0, 0, 0, 0);
		int used = 0;
		for (const cv::Point &p : samples) {
			const double dx = p.x - c.x, dy = p.y - c.y;
			const cv::Point2f q(
			        static_cast<float>(theta[0] * dx + theta[1] * dy + theta[2]),
			        static_cast<float>(theta[3] * dx + theta[4] * dy + theta[5]));
			if (!footprint(to.greyF.size(), q, b))
				continue;
			const double r =
			        sampleBilinear<float>(to.greyF, b) - from.greyF.at<float>(p);
			const double gx = sampleBilinear<float>(to.gradX, b),
			             gy = sampleBilinear<float>(to.gradY, b);
			const double w = std::abs(r) <= k ? 1.0 : k / std::abs(r);
			const cv::Vec6d j(gx * dx, gx * dy, gx, gy * dx, gy * dy, gy);
			normal += w * j * j.t();
			gradient += w * r * j;
			++used;
		}
		if (used < kMinRefinementSamples)
			break;
		for (int i = 0; i < 6; ++i)
			normal(i, i) = normal(i, i) * 1.01 + 1e-6;
		cv::Vec6d step;
		if (!cv::solve(normal, -gradient, step, cv::DECOMP_CHOLESKY))
			break;
		theta += step;
		if (std::abs(step[2]) + std::abs(step[5]) < 1e-3)
			break;
	}
	return cv::Matx33d(theta[0], theta[1], theta[2] - theta[0] * c.x - theta[1] * c.y, theta[3],
	                   theta[4], theta[5] - theta[3] * c.x - theta[4] * c.y, 0.0, 0.0, 1.0);
}

} // namespace

/// Photometric verification of the translets, segment by segment: each
/// segment takes whichever of its own translet's transform, its neighbours'
/// translets' transforms and the identity best explains its pixels (mean
/// truncated grey difference after warping). Matching can go wrong on
/// repetitive texture and at occlusions (seed ch. 6 names "identifying
/// invalid correspondences" as the open problem); the images themselves tell
/// which of the nearby motions is right.
void verifySegments(TransletSet &translets, const Prepared &from, const Prepared &to,
                    const SolverOptions &options)
{
	const Segmentation &seg = from.segmentation;
	// The identity is one more candidate translet.
	Translet identity;
	identity.valid = true;
	const int identityIndex = static_cast<int>(translets.translets.size());
	translets.translets.push_back(identity);

	std::vector<int> chosen(seg.count);
	cv::parallel_for_(cv::Range(0, seg.count), [&](const cv::Range &range) {
		for (int s = range.start; s < range.end; ++s) {
			const int own = translets.transletOfSegment[s];
			std::vector<int> candidates = { own };
			for (int n : seg.neighbours[s])
				candidates.push_back(translets.transletOfSegment[n]);
			// The identity competes only against a transform of the segment's
			// own: in a flat region it is as good as any motion.
			if (translets.translets[own].valid)
				candidates.push_back(identityIndex);
			std::sort(candidates.begin() + 1, candidates.end());
			candidates.erase(std::unique(candidates.begin() + 1, candidates.end()),
			                 candidates.end());
			int best = own;
			// A segment without a transform of its own adopts another only
			// if it explains the pixels well; otherwise diffusion fills it.
			float bestCost =
			        translets.translets[own].valid
			                ? photometricCost(from.greyF, to.greyF, from.samples[s],
			                                  translets.translets[own].bFromA,
			                                  options.photometricTruncation)
			                : options.photometricAdopt;
			for (size_t c = 1; c < candidates.size(); ++c) {
				const Translet &t = translets.translets[candidates[c]];
				if (!t.valid || candidates[c] == own)
					continue;
				const float cost =
				        photometricCost(from.greyF, to.greyF, from.samples[s],
				                        t.bFromA, options.photometricTruncation);
				if (cost + options.photometricMargin < bestCost) {
					bestCost = cost;
					best = candidates[c];
				}
			}
			chosen[s] = best;
		}
	});
	translets.transletOfSegment = std::move(chosen);
}

/// Photometric refinement after the verification: each segment's affine
/// transform refined on its own pixels (refineAffine), kept where it
/// explains them better (lower photometricCost) and stays plausible (scale
/// change within translets.maxScaleChange). A refined segment gets a
/// translet of its own; of its former translet's inliers it keeps those
/// within translets.ransacThreshold of the refined transform, moved onto it
/// (a match lands on a whole edglet position of B, the refined transform
/// between them).
void refineSegments(TransletSet &translets, const Prepared &from, const Prepared &to,
                    std::vector<cv::Point2f> &pointsB, const SolverOptions &options)
{
	const Segmentation &seg = from.segmentation;
	std::vector<std::optional<cv::Matx33d>> refined(seg.count);
	cv::parallel_for_(cv::Range(0, seg.count), [&](const cv::Range &range) {
		for (int s = range.start; s < range.end; ++s) {
			const Translet &t = translets.translets[translets.transletOfSegment[s]];
			const cv::Matx33d &h = t.bFromA;
			if (!t.valid || from.samples[s].size() < size_t(kMinRefinementSamples) ||
			    h(2, 0) != 0.0 || h(2, 1) != 0.0 || h(2, 2) != 1.0)
				continue;
			const cv::Matx33d r = refineAffine(from, to, from.samples[s], h, options);
			const cv::Matx22d m(r(0, 0), r(0, 1), r(1, 0), r(1, 1));
			cv::Vec2d sv;
			cv::SVD::compute(m, sv, cv::SVD::NO_UV);
			const double maxScale = options.translets.maxScaleChange;
			if (!(cv::determinant(m) > 0.0 && sv[0] <= maxScale &&
			      sv[1] >= 1.0 / maxScale))
				continue;
			const float before = photometricCost(from.greyF, to.greyF, from.samples[s],
			                                     h, options.photometricTruncation);
			const float after = photometricCost(from.greyF, to.greyF, from.samples[s],
			                                    r, options.photometricTruncation);
			if (after < before)
				refined[s] = r;
		}
	});
	const float threshold = static_cast<float>(options.translets.ransacThreshold);
	for (int s = 0; s < seg.count; ++s) {
		if (!refined[s])
			continue;
		const Translet &former = translets.translets[translets.transletOfSegment[s]];
		Translet own;
		own.valid = true;
		own.segments = { s };
		own.bFromA = *refined[s];
		for (int i : former.inliers) {
			const cv::Point2f p = from.points[i];
			if (seg.labels.at<int>(cvRound(p.y), cvRound(p.x)) != s)
				continue;
			own.edglets.push_back(i);
			const cv::Point2f q = apply(own.bFromA, p);
			const cv::Point2f d = q - pointsB[i];
			if (std::hypot(d.x, d.y) <= threshold) {
				own.inliers.push_back(i);
				pointsB[i] = q;
			}
		}
		translets.transletOfSegment[s] = static_cast<int>(translets.translets.size());
		translets.translets.push_back(std::move(own));
	}
}

} // namespace timeslice::core::solver_detail
