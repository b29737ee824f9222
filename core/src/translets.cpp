// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/translets.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iterator>
#include <queue>
#include <string>
#include <tuple>

#include <opencv2/calib3d.hpp>

#include "timeslice/core/homography.h"

namespace timeslice::core {

Validation TransletOptions::validate() const
{
	Validation v;
	auto invalid = [&v](const std::string &what) {
		v.validity = Validity::Invalid;
		v.message += (v.message.empty() ? "" : "; ") + what;
	};
	if (model != TransformModel::Similarity && model != TransformModel::Affine &&
	    model != TransformModel::Perspective)
		invalid("model is not a TransformModel");
	if (!(ransacThreshold > 0.0) || !std::isfinite(ransacThreshold))
		invalid("ransacThreshold must be > 0");
	if (ransacIterations < 1)
		invalid("ransacIterations must be >= 1");
	if (minInliers < 1)
		invalid("minInliers must be >= 1");
	if (!(minInlierRatio >= 0.0 && minInlierRatio <= 1.0))
		invalid("minInlierRatio must be in [0, 1]");
	if (!(maxScaleChange >= 1.0) || !std::isfinite(maxScaleChange))
		invalid("maxScaleChange must be >= 1");
	if (!(minInlierSpread >= 0.0) || !std::isfinite(minInlierSpread))
		invalid("minInlierSpread must be >= 0");
	if (!(mergeThreshold >= 0.0) || !std::isfinite(mergeThreshold))
		invalid("mergeThreshold must be >= 0");
	if (!(mergeThresholdDecay > 0.0 && mergeThresholdDecay <= 1.0))
		invalid("mergeThresholdDecay must be in (0, 1]");
	if (!(mergeThresholdMin >= 0.0) || !std::isfinite(mergeThresholdMin))
		invalid("mergeThresholdMin must be >= 0");
	if (!(mergeMinInlierRatio >= 0.0 && mergeMinInlierRatio <= 1.0))
		invalid("mergeMinInlierRatio must be in [0, 1]");
	if (v.validity == Validity::Valid && mergeThresholdMin > mergeThreshold) {
		v.validity = Validity::Adjusted;
		v.message = "mergeThresholdMin (" + std::to_string(mergeThresholdMin) +
		            ") is above mergeThreshold (" + std::to_string(mergeThreshold) +
		            "): the threshold stays at mergeThreshold";
	}
	return v;
}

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

/// RNG state for one RANSAC run, from the user seed and what is being fitted.
uint64_t rngState(unsigned seed, uint64_t a, uint64_t b)
{
	const uint64_t s = splitMix(splitMix(splitMix(seed) ^ a) ^ (b * 0x2545f4914f6cdd1dull));
	return s ? s : 0x853c49e6748fea9bull;
}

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

struct FitResult {
	cv::Matx33d bFromA = cv::Matx33d::eye();
	std::vector<int> inliers;
	bool valid = false;
};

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

Result<void> checkInputs(const Segmentation &segmentation, const std::vector<cv::Point2f> &pointsA,
                         const std::vector<cv::Point2f> &pointsB)
{
	if (segmentation.labels.empty() || segmentation.labels.type() != CV_32S)
		return makeError(ErrorCode::InvalidArgument,
		                 "translets: segmentation labels must be "
		                 "a non-empty CV_32S matrix");
	if (segmentation.count < 0 ||
	    segmentation.edgletsOfSegment.size() != size_t(segmentation.count) ||
	    segmentation.neighbours.size() != size_t(segmentation.count))
		return makeError(ErrorCode::InvalidArgument,
		                 "translets: segmentation count, edgletsOfSegment and neighbours "
		                 "disagree in size");
	if (pointsA.size() != pointsB.size())
		return makeError(ErrorCode::InvalidArgument,
		                 "translets: pointsA and pointsB differ in size");
	for (const auto &list : segmentation.edgletsOfSegment)
		for (int e : list)
			if (e < 0 || size_t(e) >= pointsA.size())
				return makeError(ErrorCode::InvalidArgument,
				                 "translets: edglet index " + std::to_string(e) +
				                         " out of range of the points");
	for (const auto &list : segmentation.neighbours)
		for (int n : list)
			if (n < 0 || n >= segmentation.count)
				return makeError(ErrorCode::InvalidArgument,
				                 "translets: neighbour label " + std::to_string(n) +
				                         " out of range");
	return {};
}

Result<TransletOptions> checkedOptions(const TransletOptions &options)
{
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, "translets: " + v.message);
	return options;
}

/// Points per translet that the dissimilarity samples: bounds the cost of
/// comparing a large merged translet with each of its many neighbours.
constexpr size_t kDissimilaritySamples = 64;

/// Mean |H1 p - H2 p| over the inlier A-points of both translets (an even
/// subsample of at most kDissimilaritySamples of each translet's inliers).
double dissimilarity(const Translet &t1, const Translet &t2,
                     const std::vector<cv::Point2f> &pointsA)
{
	double sum = 0.0;
	size_t n = 0;
	for (const Translet *t : { &t1, &t2 }) {
		const size_t count = t->inliers.size();
		const size_t samples = std::min(count, kDissimilaritySamples);
		for (size_t k = 0; k < samples; ++k) {
			const cv::Point2d p = pointsA[t->inliers[k * count / samples]];
			const cv::Point2d d =
			        applyHomography(t1.bFromA, p) - applyHomography(t2.bFromA, p);
			sum += std::sqrt(d.x * d.x + d.y * d.y);
			++n;
		}
	}
	if (n == 0)
		return 0.0;
	const double mean = sum / double(n);
	return std::isfinite(mean) ? mean : HUGE_VAL;
}

std::vector<int> sortedUnion(const std::vector<int> &a, const std::vector<int> &b)
{
	std::vector<int> out;
	out.reserve(a.size() + b.size());
	std::set_union(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
	return out;
}

} // namespace

Result<TransletSet> estimateTranslets(const Segmentation &segmentation,
                                      const std::vector<cv::Point2f> &pointsA,
                                      const std::vector<cv::Point2f> &pointsB,
                                      const std::vector<bool> &matched,
                                      const TransletOptions &options)
{
	try {
		auto opts = checkedOptions(options);
		if (!opts)
			return std::unexpected(opts.error());
		if (auto ok = checkInputs(segmentation, pointsA, pointsB); !ok)
			return std::unexpected(ok.error());
		if (matched.size() != pointsA.size())
			return makeError(ErrorCode::InvalidArgument,
			                 "estimateTranslets: matched and points differ in size");

		const std::vector<Box> boxes = segmentBoxes(segmentation);
		TransletSet set;
		set.translets.resize(segmentation.count);
		set.transletOfSegment.resize(segmentation.count);
		for (int s = 0; s < segmentation.count; ++s) {
			set.transletOfSegment[s] = s;
			Translet &t = set.translets[s];
			t.segments = { s };
			for (int e : segmentation.edgletsOfSegment[s])
				if (matched[e])
					t.edglets.push_back(e);
			std::sort(t.edglets.begin(), t.edglets.end());
			t.edglets.erase(std::unique(t.edglets.begin(), t.edglets.end()),
			                t.edglets.end());
		}
		// Each segment's RANSAC has its own seed and its own output slot, so
		// the result is the same however the range is split across threads.
		cv::parallel_for_(cv::Range(0, segmentation.count), [&](const cv::Range &range) {
			for (int s = range.start; s < range.end; ++s) {
				Translet &t = set.translets[s];
				FitResult fit =
				        fitTranslet(t.edglets, pointsA, pointsB, boxes[s], *opts,
				                    rngState(opts->seed, uint64_t(s), 0));
				t.bFromA = fit.bFromA;
				t.inliers = std::move(fit.inliers);
				t.valid = fit.valid;
			}
		});
		return set;
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidArgument,
		                 std::string("estimateTranslets: OpenCV: ") + e.what());
	} catch (const std::bad_alloc &) {
		return makeError(ErrorCode::InvalidArgument, "estimateTranslets: out of memory");
	}
}

Result<int> mergeTranslets(TransletSet &translets, const Segmentation &segmentation,
                           const std::vector<cv::Point2f> &pointsA,
                           const std::vector<cv::Point2f> &pointsB, double threshold,
                           const TransletOptions &options)
{
	try {
		auto opts = checkedOptions(options);
		if (!opts)
			return std::unexpected(opts.error());
		if (auto ok = checkInputs(segmentation, pointsA, pointsB); !ok)
			return std::unexpected(ok.error());
		if (!(threshold >= 0.0))
			return makeError(ErrorCode::InvalidArgument,
			                 "mergeTranslets: threshold must be >= 0");
		const int n = int(translets.translets.size());
		if (translets.transletOfSegment.size() != size_t(segmentation.count))
			return makeError(ErrorCode::InvalidArgument,
			                 "mergeTranslets: transletOfSegment does not cover the "
			                 "segmentation");
		for (int t : translets.transletOfSegment)
			if (t < 0 || t >= n)
				return makeError(
				        ErrorCode::InvalidArgument,
				        "mergeTranslets: transletOfSegment names a missing "
				        "translet");
		for (const Translet &t : translets.translets) {
			for (int e : t.edglets)
				if (e < 0 || size_t(e) >= pointsA.size())
					return makeError(
					        ErrorCode::InvalidArgument,
					        "mergeTranslets: edglet index out of range");
			for (int e : t.inliers)
				if (e < 0 || size_t(e) >= pointsA.size())
					return makeError(
					        ErrorCode::InvalidArgument,
					        "mergeTranslets: inlier index out of range");
		}

		std::vector<Translet> &nodes = translets.translets;
		const std::vector<Box> segBoxes = segmentBoxes(segmentation);
		std::vector<Box> boxes(n);
		for (int s = 0; s < segmentation.count; ++s)
			boxes[translets.transletOfSegment[s]].add(segBoxes[s]);
		for (Translet &t : nodes) {
			std::sort(t.segments.begin(), t.segments.end());
			std::sort(t.edglets.begin(), t.edglets.end());
		}

		// Adjacency of translets, from the segments' borders.
		std::vector<std::vector<int>> adjacent(n);
		for (int s = 0; s < segmentation.count; ++s) {
			const int ts = translets.transletOfSegment[s];
			for (int q : segmentation.neighbours[s]) {
				const int tq = translets.transletOfSegment[q];
				if (tq != ts) {
					adjacent[ts].push_back(tq);
					adjacent[tq].push_back(ts);
				}
			}
		}
		for (auto &list : adjacent) {
			std::sort(list.begin(), list.end());
			list.erase(std::unique(list.begin(), list.end()), list.end());
		}

		// Min-heap on (dissimilarity, i, j): ties go to the smaller indices.
		// Entries carry both translets' versions; an entry whose translet has
		// changed since is stale and skipped (lazy invalidation).
		using Entry = std::tuple<double, int, int, int, int>;
		std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
		std::vector<int> version(n, 0);
		std::vector<char> alive(n, 1);
		// Invalid translets are never merged: they have no transform to compare,
		// and absorbing them into a neighbour would impose that neighbour's motion
		// on a region without evidence. They stay unknown for the diffusion.
		auto push = [&](int i, int j) {
			if (!nodes[i].valid || !nodes[j].valid)
				return;
			const double d = dissimilarity(nodes[i], nodes[j], pointsA);
			if (d < threshold)
				queue.emplace(d, std::min(i, j), std::max(i, j),
				              version[std::min(i, j)], version[std::max(i, j)]);
		};
		for (int i = 0; i < n; ++i)
			for (int j : adjacent[i])
				if (j > i)
					push(i, j);

		int merges = 0;
		while (!queue.empty()) {
			const auto [d, i, j, vi, vj] = queue.top();
			queue.pop();
			if (!alive[i] || !alive[j] || version[i] != vi || version[j] != vj)
				continue;
			Translet &ti = nodes[i];
			Translet &tj = nodes[j];
			std::vector<int> edglets = sortedUnion(ti.edglets, tj.edglets);
			Box box = boxes[i];
			box.add(boxes[j]);
			FitResult fit =
			        fitTranslet(edglets, pointsA, pointsB, box, *opts,
			                    rngState(opts->seed, uint64_t(i) | (uint64_t(j) << 32),
			                             uint64_t(merges + 1)));
			const double combined = double(ti.inliers.size() + tj.inliers.size());
			if (!fit.valid ||
			    double(fit.inliers.size()) < opts->mergeMinInlierRatio * combined)
				continue;

			// j is absorbed into i (the smaller index).
			ti.segments = sortedUnion(ti.segments, tj.segments);
			ti.edglets = std::move(edglets);
			ti.inliers = std::move(fit.inliers);
			ti.bFromA = fit.bFromA;
			boxes[i] = box;
			for (int s : tj.segments)
				translets.transletOfSegment[s] = i;
			tj = Translet {};
			alive[j] = 0;
			++version[i];
			++merges;

			std::vector<int> around = sortedUnion(adjacent[i], adjacent[j]);
			around.erase(std::remove_if(around.begin(), around.end(),
			                            [&](int k) { return k == i || k == j; }),
			             around.end());
			adjacent[j].clear();
			for (int k : around) {
				auto &list = adjacent[k];
				list.erase(std::remove(list.begin(), list.end(), j), list.end());
				auto at = std::lower_bound(list.begin(), list.end(), i);
				if (at == list.end() || *at != i)
					list.insert(at, i);
			}
			adjacent[i] = std::move(around);
			for (int k : adjacent[i])
				push(i, k);
		}

		// Compact: surviving translets keep their relative order.
		std::vector<int> newIndex(n, -1);
		std::vector<Translet> compacted;
		compacted.reserve(n - merges);
		for (int i = 0; i < n; ++i)
			if (alive[i]) {
				newIndex[i] = int(compacted.size());
				compacted.push_back(std::move(nodes[i]));
			}
		translets.translets = std::move(compacted);
		for (int &t : translets.transletOfSegment)
			t = newIndex[t];
		return merges;
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidArgument,
		                 std::string("mergeTranslets: OpenCV: ") + e.what());
	} catch (const std::bad_alloc &) {
		return makeError(ErrorCode::InvalidArgument, "mergeTranslets: out of memory");
	}
}

DenseField denseFieldFromTranslets(const TransletSet &translets, const Segmentation &segmentation)
{
	DenseField field;
	const cv::Mat &labels = segmentation.labels;
	if (labels.empty() || labels.type() != CV_32S)
		return field;
	field.flow.create(labels.size(), CV_32FC2);
	field.known.create(labels.size(), CV_8U);

	// Per label: the row-major transform, or nothing when its translet is
	// invalid or missing.
	struct Coeffs {
		double h[9];
		bool valid;
		bool affine;
	};
	const int count = segmentation.count;
	std::vector<Coeffs> coeffs(std::max(count, 0));
	for (int s = 0; s < count; ++s) {
		Coeffs &c = coeffs[s];
		c.valid = false;
		c.affine = true;
		const int t = size_t(s) < translets.transletOfSegment.size()
		                      ? translets.transletOfSegment[s]
		                      : -1;
		if (t < 0 || size_t(t) >= translets.translets.size() ||
		    !translets.translets[t].valid)
			continue;
		const cv::Matx33d &h = translets.translets[t].bFromA;
		std::copy(h.val, h.val + 9, c.h);
		c.valid = true;
		c.affine = h(2, 0) == 0.0 && h(2, 1) == 0.0 && h(2, 2) == 1.0;
	}

	cv::parallel_for_(cv::Range(0, labels.rows), [&](const cv::Range &rows) {
		for (int y = rows.start; y < rows.end; ++y) {
			const int *lab = labels.ptr<int>(y);
			float *flow = field.flow.ptr<float>(y);
			uchar *known = field.known.ptr<uchar>(y);
			for (int x = 0; x < labels.cols; ++x) {
				const int l = lab[x];
				if (l < 0 || l >= count || !coeffs[l].valid) {
					flow[2 * x] = flow[2 * x + 1] = 0.0f;
					known[x] = 0;
					continue;
				}
				const double *h = coeffs[l].h;
				double u = h[0] * x + h[1] * y + h[2];
				double v = h[3] * x + h[4] * y + h[5];
				if (!coeffs[l].affine) {
					const double w = h[6] * x + h[7] * y + h[8];
					u /= w;
					v /= w;
				}
				flow[2 * x] = float(u - x);
				flow[2 * x + 1] = float(v - y);
				known[x] = 255;
			}
		}
	});
	return field;
}

} // namespace timeslice::core
