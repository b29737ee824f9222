// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "translet_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "timeslice/core/homography.h"

namespace timeslice::core::translet_detail {

namespace {

/// Models from the richest down; the fallback ladder walks this list from the
/// requested model towards pure translation.
enum class Fit { Perspective, Affine, Similarity, Translation };

Fit fitOf(TransformModel model)
{
	switch (model) {
	case TransformModel::Perspective:
		return Fit::Perspective;
	case TransformModel::Similarity:
		return Fit::Similarity;
	case TransformModel::Affine:
		break;
	}
	return Fit::Affine;
}

/// Matches a model needs before it is tried: one more than its minimal sample,
/// so that every RANSAC hypothesis is checked against at least one other match
/// (a minimal sample fits any points exactly, outliers included).
size_t matchesNeeded(Fit fit)
{
	switch (fit) {
	case Fit::Perspective:
		return 5;
	case Fit::Affine:
		return 4;
	case Fit::Similarity:
		return 3;
	case Fit::Translation:
		break;
	}
	return 1;
}

uint64_t splitMix(uint64_t x)
{
	x += 0x9e3779b97f4a7c15ull;
	x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
	x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
	return x ^ (x >> 31);
}

} // namespace

uint64_t rngState(unsigned seed, uint64_t a, uint64_t b)
{
	const uint64_t s = splitMix(splitMix(splitMix(seed) ^ a) ^ (b * 0x2545f4914f6cdd1dull));
	return s ? s : 0x853c49e6748fea9bull;
}

std::vector<Box> segmentBoxes(const Segmentation &segmentation)
{
	std::vector<Box> boxes(segmentation.count);
	const cv::Mat &labels = segmentation.labels;
	// Labels are piecewise constant along a row: update once per run.
	for (int y = 0; y < labels.rows; ++y) {
		const int *row = labels.ptr<int>(y);
		for (int x = 0; x < labels.cols;) {
			const int l = row[x];
			int end = x + 1;
			while (end < labels.cols && row[end] == l)
				++end;
			if (l >= 0 && l < segmentation.count)
				boxes[l].add(Box { x, y, end - 1, y });
			x = end;
		}
	}
	return boxes;
}

namespace {

/// A transform is plausible when it is finite, keeps w > 0 over the support
/// (no horizon crosses it) and its Jacobian at the support's corners scales
/// by [1 / maxScale, maxScale] without reflection. The Jacobian of a projective
/// map is extreme at the corners of a box, so checking them bounds the box.
bool plausible(const cv::Matx33d &h, const Box &box, double maxScale)
{
	for (int i = 0; i < 9; ++i)
		if (!std::isfinite(h.val[i]))
			return false;
	if (box.empty())
		return false;
	const double xs[2] = { double(box.x0), double(box.x1) };
	const double ys[2] = { double(box.y0), double(box.y1) };
	for (double x : xs)
		for (double y : ys) {
			const double w = h(2, 0) * x + h(2, 1) * y + h(2, 2);
			if (!(w > 1e-9))
				return false;
			const cv::Point2d q = applyHomography(h, { x, y });
			const cv::Matx22d jac(
			        (h(0, 0) - q.x * h(2, 0)) / w, (h(0, 1) - q.x * h(2, 1)) / w,
			        (h(1, 0) - q.y * h(2, 0)) / w, (h(1, 1) - q.y * h(2, 1)) / w);
			if (cv::determinant(jac) <= 0.0)
				return false;
			cv::Matx21d sv;
			cv::SVD::compute(jac, sv, cv::SVD::NO_UV);
			if (!(sv(0) <= maxScale && sv(1) >= 1.0 / maxScale))
				return false;
		}
	return true;
}

/// Standard deviation of \p points across their principal direction: the
/// square root of the smaller eigenvalue of their covariance, pixels.
double spreadOf(const std::vector<int> &indices, const std::vector<cv::Point2f> &points)
{
	if (indices.size() < 2)
		return 0.0;
	double mx = 0, my = 0;
	for (int i : indices) {
		mx += points[i].x;
		my += points[i].y;
	}
	mx /= double(indices.size());
	my /= double(indices.size());
	double sxx = 0, syy = 0, sxy = 0;
	for (int i : indices) {
		const double dx = points[i].x - mx, dy = points[i].y - my;
		sxx += dx * dx;
		syy += dy * dy;
		sxy += dx * dy;
	}
	sxx /= double(indices.size());
	syy /= double(indices.size());
	sxy /= double(indices.size());
	const double half = 0.5 * (sxx + syy);
	const double disc = std::sqrt(std::max(0.0, 0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy));
	return std::sqrt(std::max(0.0, half - disc));
}

std::vector<int> inliersOf(const cv::Matx33d &h, const std::vector<int> &edglets,
                           const std::vector<cv::Point2f> &pointsA,
                           const std::vector<cv::Point2f> &pointsB, double threshold)
{
	std::vector<int> inliers;
	const double t2 = threshold * threshold;
	for (int e : edglets) {
		const cv::Point2d q = applyHomography(h, cv::Point2d(pointsA[e]));
		const double dx = q.x - pointsB[e].x, dy = q.y - pointsB[e].y;
		if (dx * dx + dy * dy <= t2)
			inliers.push_back(e);
	}
	return inliers;
}

/// Median displacement, then the mean displacement of the matches within the
/// threshold of it.
cv::Matx33d fitTranslation(const std::vector<int> &edglets, const std::vector<cv::Point2f> &pointsA,
                           const std::vector<cv::Point2f> &pointsB, double threshold)
{
	std::vector<double> dx, dy;
	dx.reserve(edglets.size());
	dy.reserve(edglets.size());
	for (int e : edglets) {
		dx.push_back(double(pointsB[e].x) - pointsA[e].x);
		dy.push_back(double(pointsB[e].y) - pointsA[e].y);
	}
	auto median = [](std::vector<double> v) {
		const size_t mid = v.size() / 2;
		std::nth_element(v.begin(), v.begin() + mid, v.end());
		return v[mid];
	};
	const double mx = median(dx), my = median(dy);
	double sx = 0.0, sy = 0.0;
	int n = 0;
	for (size_t i = 0; i < dx.size(); ++i)
		if ((dx[i] - mx) * (dx[i] - mx) + (dy[i] - my) * (dy[i] - my) <=
		    threshold * threshold) {
			sx += dx[i];
			sy += dy[i];
			++n;
		}
	cv::Matx33d h = cv::Matx33d::eye();
	h(0, 2) = n ? sx / n : mx;
	h(1, 2) = n ? sy / n : my;
	return h;
}

/// RANSAC fit of one model into \p h, with this thread's cv::theRNG() set to
/// \p state for the call (and restored after); false when OpenCV
/// finds no model.
bool fitModel(Fit fit, const std::vector<cv::Point2f> &a, const std::vector<cv::Point2f> &b,
              const TransletOptions &options, uint64_t state, cv::Matx33d &h)
{
	struct RngGuard {
		cv::RNG &rng;
		uint64_t saved;
		~RngGuard() { rng.state = saved; }
	} guard { cv::theRNG(), cv::theRNG().state };
	guard.rng.state = state;
	cv::Mat m;
	switch (fit) {
	case Fit::Perspective:
		m = cv::findHomography(a, b, cv::RANSAC, options.ransacThreshold, cv::noArray(),
		                       options.ransacIterations, 0.995);
		break;
	case Fit::Affine:
		m = cv::estimateAffine2D(a, b, cv::noArray(), cv::RANSAC, options.ransacThreshold,
		                         size_t(options.ransacIterations), 0.99, 0);
		break;
	case Fit::Similarity:
		m = cv::estimateAffinePartial2D(a, b, cv::noArray(), cv::RANSAC,
		                                options.ransacThreshold,
		                                size_t(options.ransacIterations), 0.99, 0);
		break;
	case Fit::Translation:
		break;
	}
	if (m.empty())
		return false;
	m.convertTo(m, CV_64F);
	h = cv::Matx33d::eye();
	for (int r = 0; r < m.rows; ++r)
		for (int c = 0; c < 3; ++c)
			h(r, c) = m.at<double>(r, c);
	if (m.rows == 3) {
		if (!(std::abs(h(2, 2)) > 1e-12))
			return false;
		h *= 1.0 / h(2, 2);
	}
	return true;
}

/// Linear least-squares fit of an affine (or, with \p similarity, a 4-dof
/// similarity) transform to the given matches. The reprojection error of
/// these models is linear in their parameters, so this is the exact optimum
/// that OpenCV's Levenberg-Marquardt refinement would iterate towards, at a
/// fraction of its cost on large merged translets. False when degenerate.
bool leastSquares(const std::vector<int> &matches, const std::vector<cv::Point2f> &pointsA,
                  const std::vector<cv::Point2f> &pointsB, bool similarity, cv::Matx33d &h)
{
	const double n = double(matches.size());
	if (matches.size() < (similarity ? 2u : 3u))
		return false;
	// Centre both point sets for conditioning.
	double ax = 0, ay = 0, bx = 0, by = 0;
	for (int e : matches) {
		ax += pointsA[e].x;
		ay += pointsA[e].y;
		bx += pointsB[e].x;
		by += pointsB[e].y;
	}
	ax /= n;
	ay /= n;
	bx /= n;
	by /= n;
	double sxx = 0, sxy = 0, syy = 0, sxu = 0, syu = 0, sxv = 0, syv = 0;
	for (int e : matches) {
		const double x = pointsA[e].x - ax, y = pointsA[e].y - ay;
		const double u = pointsB[e].x - bx, v = pointsB[e].y - by;
		sxx += x * x;
		sxy += x * y;
		syy += y * y;
		sxu += x * u;
		syu += y * u;
		sxv += x * v;
		syv += y * v;
	}
	cv::Matx22d lin;
	if (similarity) {
		const double norm = sxx + syy;
		if (!(norm > 1e-9 * n))
			return false;
		const double a = (sxu + syv) / norm, b = (sxv - syu) / norm;
		lin = cv::Matx22d(a, -b, b, a);
	} else {
		const double det = sxx * syy - sxy * sxy;
		if (!(std::abs(det) > 1e-9 * (sxx + syy) * (sxx + syy)))
			return false;
		// Rows of the linear part solve [sxx sxy; sxy syy] r = [sxu syu] (and v).
		lin = cv::Matx22d((syy * sxu - sxy * syu) / det, (sxx * syu - sxy * sxu) / det,
		                  (syy * sxv - sxy * syv) / det, (sxx * syv - sxy * sxv) / det);
	}
	h = cv::Matx33d(lin(0, 0), lin(0, 1), bx - lin(0, 0) * ax - lin(0, 1) * ay, lin(1, 0),
	                lin(1, 1), by - lin(1, 0) * ax - lin(1, 1) * ay, 0, 0, 1);
	return true;
}

} // namespace

/// The fallback ladder: the requested model, then each simpler one (perspective
/// -> affine -> similarity -> translation by median displacement). A rung is
/// skipped when there are too few matches for it (matchesNeeded), when OpenCV
/// finds no model, when the model is implausible, or when it keeps fewer than
/// minInliers inliers. If no rung succeeds the translet is invalid.
FitResult fitTranslet(const std::vector<int> &edglets, const std::vector<cv::Point2f> &pointsA,
                      const std::vector<cv::Point2f> &pointsB, const Box &box,
                      const TransletOptions &options, uint64_t state)
{
	FitResult result;
	const size_t minInliers = size_t(options.minInliers);
	if (edglets.size() < minInliers || edglets.empty())
		return result;
	std::vector<cv::Point2f> a, b;
	a.reserve(edglets.size());
	b.reserve(edglets.size());
	for (int e : edglets) {
		a.push_back(pointsA[e]);
		b.push_back(pointsB[e]);
	}
	for (int rung = int(fitOf(options.model)); rung <= int(Fit::Translation); ++rung) {
		const Fit fit = Fit(rung);
		if (edglets.size() < matchesNeeded(fit))
			continue;
		cv::Matx33d h;
		if (fit == Fit::Translation)
			h = fitTranslation(edglets, pointsA, pointsB, options.ransacThreshold);
		else if (!fitModel(fit, a, b, options, state, h))
			continue;
		std::vector<int> inliers =
		        inliersOf(h, edglets, pointsA, pointsB, options.ransacThreshold);
		// Affine and similarity RANSAC run without OpenCV's refinement; refit
		// on the consensus set instead, twice so the set can settle.
		for (int round = 0; round < 2 && (fit == Fit::Affine || fit == Fit::Similarity);
		     ++round) {
			cv::Matx33d refined;
			if (!leastSquares(inliers, pointsA, pointsB, fit == Fit::Similarity,
			                  refined))
				break;
			std::vector<int> again = inliersOf(refined, edglets, pointsA, pointsB,
			                                   options.ransacThreshold);
			if (again.size() < inliers.size())
				break;
			h = refined;
			const bool settled = again == inliers;
			inliers = std::move(again);
			if (settled)
				break;
		}
		if (!plausible(h, box, options.maxScaleChange))
			continue;
		if (inliers.size() < minInliers ||
		    double(inliers.size()) < options.minInlierRatio * double(edglets.size()))
			continue;
		// Three or more inliers along one straight edge leave the motion
		// along it free (the aperture problem): such a fit is unreliable.
		// Fewer points cannot show a line; minInliers governs those.
		if (inliers.size() >= 3 && spreadOf(inliers, pointsA) < options.minInlierSpread)
			continue;
		result.bFromA = h;
		result.inliers = std::move(inliers);
		result.valid = true;
		return result;
	}
	return result;
}

} // namespace timeslice::core::translet_detail
