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

#include "timeslice/core/homography.h"
#include "translet_fit.h"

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

using namespace translet_detail;

namespace {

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
