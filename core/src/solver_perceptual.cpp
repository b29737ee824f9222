// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "solver_internal.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include "timeslice/core/diffusion.h"
#include "timeslice/core/image_io.h"

namespace timeslice::core::solver_detail {

namespace {

/// Every \p stride -th pixel in both directions, grouped by segment.
std::vector<std::vector<cv::Point>> segmentSamples(const Segmentation &segmentation, int stride)
{
	std::vector<std::vector<cv::Point>> samples(segmentation.count);
	for (int y = stride / 2; y < segmentation.labels.rows; y += stride) {
		const int *label = segmentation.labels.ptr<int>(y);
		for (int x = stride / 2; x < segmentation.labels.cols; x += stride)
			samples[label[x]].emplace_back(x, y);
	}
	return samples;
}

Result<Prepared> prepare(const cv::Mat &image, const SolverOptions &options,
                         SuperpixelCache &superpixels)
{
	Prepared p;
	p.image = image;
	auto edglets = detectEdglets(image, options.edglets);
	if (!edglets)
		return std::unexpected(edglets.error());
	p.edglets = std::move(*edglets);
	auto segmentation =
	        segmentImage(image, p.edglets.edglets, options.segmentation, &superpixels);
	if (!segmentation)
		return std::unexpected(segmentation.error());
	p.segmentation = std::move(*segmentation);
	auto descriptors = computeShapeContexts(p.edglets.edglets, options.shapeContext);
	if (!descriptors)
		return std::unexpected(descriptors.error());
	p.descriptors = std::move(*descriptors);
	if (options.matching.colourWeight > 0.0) {
		auto flanks = computeFlankColours(p.edglets.response.lab, p.edglets.edglets,
		                                  options.flanks);
		if (!flanks)
			return std::unexpected(flanks.error());
		p.flanks = std::move(*flanks);
	}
	p.samples = segmentSamples(p.segmentation, options.photometricStride);
	cv::Mat grey;
	cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
	grey.convertTo(p.greyF, CV_32F);
	cv::GaussianBlur(p.greyF, p.greyF, cv::Size(5, 5), 1.0);
	if (options.photometricRefinement > 0) {
		cv::Sobel(p.greyF, p.gradX, CV_32F, 1, 0, 3, 1.0 / 8.0);
		cv::Sobel(p.greyF, p.gradY, CV_32F, 0, 1, 3, 1.0 / 8.0);
	}
	p.points.reserve(p.edglets.edglets.size());
	for (const Edglet &e : p.edglets.edglets)
		p.points.push_back(e.position);
	return p;
}

cv::Point2f centroid(const std::vector<cv::Point2f> &polygon)
{
	cv::Point2f c(0.0f, 0.0f);
	for (const cv::Point2f &p : polygon)
		c += p;
	return c * (1.0f / static_cast<float>(polygon.size()));
}

/// First-round predictions: each edglet moved by the coarser level's field
/// (when there is one), and, from the user's corrections, an edglet inside a
/// region of A looked for around the same place relative to the
/// corresponding region of B (offset of the polygons' centroids), so a
/// correction also works beyond the search radius. Empty when neither exists.
std::vector<cv::Point2f> initialPredictions(const std::vector<cv::Point2f> &points,
                                            const cv::Mat &initial, const Constraints &constraints)
{
	if (constraints.empty() && initial.empty())
		return {};
	std::vector<cv::Point2f> predicted = points;
	if (!initial.empty())
		for (cv::Point2f &p : predicted) {
			const cv::Vec2f d = initial.at<cv::Vec2f>(cvRound(p.y), cvRound(p.x));
			p += cv::Point2f(d[0], d[1]);
		}
	for (const RegionCorrespondence &r : constraints.regions) {
		const cv::Point2f offset = centroid(r.regionInB) - centroid(r.regionInA);
		for (size_t i = 0; i < points.size(); ++i)
			if (cv::pointPolygonTest(r.regionInA, points[i], false) >= 0)
				predicted[i] = points[i] + offset;
	}
	return predicted;
}

/// An edglet predicted outside B's frame has left the view: it has no
/// partner to find, and the nearest edglets inside are wrong ones. A
/// non-finite prediction gives it no candidates, so it takes its occlusion
/// partner.
void dropPredictionsOutside(std::vector<cv::Point2f> &predicted, cv::Size sizeB)
{
	constexpr float nan = std::numeric_limits<float>::quiet_NaN();
	for (cv::Point2f &q : predicted)
		if (!insideFrame(sizeB, q))
			q = cv::Point2f(nan, nan);
}

/// What the rounds of matching found: the last round's translets, each
/// edglet's matched position in B (its own where it was not matched), and
/// how many were matched.
struct Rounds {
	TransletSet translets;
	std::vector<cv::Point2f> pointsB;
	int matched = 0;
};

/// One direction's field, with its last round's counts (SolveStats).
struct DirectionField {
	cv::Mat flow;
	int matched = 0;
	int translets = 0;
};

/// The next round's predictions (H_{k-1} e_i, eq. 4.1): each edglet moved by
/// its segment's translet. One under an invalid translet is predicted at
/// its position, or with \p keepPrevious where \p previous put it (empty:
/// at its position); one with no finite prediction (no finite image under
/// its translet, applyHomography(), or none before) at its position.
std::vector<cv::Point2f> predictionsFromTranslets(const Prepared &from,
                                                  const TransletSet &translets,
                                                  const std::vector<cv::Point2f> &previous,
                                                  bool keepPrevious)
{
	std::vector<cv::Point2f> predicted(from.points.size());
	for (size_t i = 0; i < from.points.size(); ++i) {
		const cv::Point2f p = from.points[i];
		const int seg = from.segmentation.labels.at<int>(cvRound(p.y), cvRound(p.x));
		const Translet &t = translets.translets[translets.transletOfSegment[seg]];
		cv::Point2f q = p;
		if (t.valid)
			q = apply(t.bFromA, p);
		else if (keepPrevious && !previous.empty())
			q = previous[i];
		predicted[i] = std::isfinite(q.x) && std::isfinite(q.y) ? q : p;
	}
	return predicted;
}

/// The iterated match -> translets -> merge loop (ch. 4.5-4.7) from \p from
/// to \p to, its first round predicted by initialPredictions().
Result<Rounds> matchRounds(const Prepared &from, const Prepared &to, const Constraints &constraints,
                           const cv::Mat &initial, const SolverOptions &options)
{
	const size_t n = from.points.size();
	MatchingInput input;
	input.edgletsA = &from.edglets.edglets;
	input.descriptorsA = &from.descriptors;
	input.edgletsB = &to.edglets.edglets;
	input.descriptorsB = &to.descriptors;
	if (!from.flanks.empty() && !to.flanks.empty()) {
		input.flanksA = &from.flanks;
		input.flanksB = &to.flanks;
	}
	input.constraints = constraints.empty() ? nullptr : &constraints;
	input.predictedInB = initialPredictions(from.points, initial, constraints);

	Rounds rounds;
	rounds.pointsB.resize(n);
	std::vector<bool> matched(n, false);
	double threshold = options.translets.mergeThreshold;
	for (int k = 0; k < options.outerIterations; ++k) {
		input.iteration = k;
		dropPredictionsOutside(input.predictedInB, to.image.size());
		auto matches = matchEdglets(input, options.matching);
		if (!matches)
			return std::unexpected(matches.error());
		rounds.matched = 0;
		for (size_t i = 0; i < n; ++i) {
			const int j = matches->targetOfSource[i];
			matched[i] = j >= 0;
			rounds.pointsB[i] = j >= 0 ? to.points[j] : from.points[i];
			rounds.matched += j >= 0;
		}
		auto estimated = estimateTranslets(from.segmentation, from.points, rounds.pointsB,
		                                   matched, options.translets);
		if (!estimated)
			return std::unexpected(estimated.error());
		rounds.translets = std::move(*estimated);
		auto merged = mergeTranslets(rounds.translets, from.segmentation, from.points,
		                             rounds.pointsB, threshold, options.translets);
		if (!merged)
			return std::unexpected(merged.error());
		threshold = std::max(options.translets.mergeThresholdFloor(),
		                     threshold * options.translets.mergeThresholdDecay);
		input.predictedInB =
		        predictionsFromTranslets(from, rounds.translets, input.predictedInB,
		                                 options.invalidTransletKeepsPrediction);
	}
	return rounds;
}

/// Field from \p from to \p to: matchRounds(), the photometric checks, then
/// the dense field and its diffusion (ch. 4.8).
///
/// The paper diffuses inside every round. The next round's matching needs
/// only H_{k-1} e_i (eq. 4.1), which the translets give directly, so the
/// dense field is built and diffused once, after the last round; the result
/// of the last round is the same, at a fraction of the cost.
Result<DirectionField> solveDirection(const Prepared &from, const Prepared &to,
                                      const Constraints &constraints, const cv::Mat &initial,
                                      const SolverOptions &options)
{
	auto rounds = matchRounds(from, to, constraints, initial, options);
	if (!rounds)
		return std::unexpected(rounds.error());
	TransletSet &translets = rounds->translets;
	const std::vector<cv::Point2f> &pointsB = rounds->pointsB;
	if (options.photometricCheck)
		verifySegments(translets, from, to, options);
	if (options.photometricRefinement > 0)
		refineSegments(translets, from, to, rounds->pointsB, options);

	DenseField dense = denseFieldFromTranslets(translets, from.segmentation);

	// Inlier edglets keep their matched motion (moved onto the refined
	// transform where their segment was refined) as boundary values, where
	// their segment still has their translet.
	cv::Mat fixed = cv::Mat::zeros(dense.flow.size(), CV_8U);
	for (size_t t = 0; t < translets.translets.size(); ++t) {
		if (!translets.translets[t].valid)
			continue;
		for (int i : translets.translets[t].inliers) {
			const cv::Point2f p = from.points[i];
			const int x = cvRound(p.x), y = cvRound(p.y);
			if (translets.transletOfSegment[from.segmentation.labels.at<int>(y, x)] !=
			    static_cast<int>(t))
				continue;
			dense.flow.at<cv::Vec2f>(y, x) =
			        cv::Vec2f(pointsB[i].x - p.x, pointsB[i].y - p.y);
			dense.known.at<uchar>(y, x) = 255;
			fixed.at<uchar>(y, x) = 255;
		}
	}
	auto flow = diffuseField(dense.flow, from.image, fixed, dense.known, options.diffusion);
	if (!flow)
		return std::unexpected(flow.error());
	return DirectionField { std::move(*flow), rounds->matched,
		                static_cast<int>(translets.translets.size()) };
}

/// The first round's seeds of the next finer level: the pair solved at
/// half size with \p levels - 1 levels (fewer rounds and edglets, no
/// refinement), its fields scaled up to \p a's size.
Result<std::pair<cv::Mat, cv::Mat>> coarseSeeds(const cv::Mat &a, const cv::Mat &b,
                                                const Constraints &constraints,
                                                const SolverOptions &options, int levels,
                                                SuperpixelCache &superpixelsA,
                                                SuperpixelCache &superpixelsB)
{
	const cv::Size half((a.cols + 1) / 2, (a.rows + 1) / 2);
	cv::Mat ha, hb;
	cv::resize(a, ha, half, 0, 0, cv::INTER_AREA);
	cv::resize(b, hb, half, 0, 0, cv::INTER_AREA);
	SolverOptions coarse = options;
	coarse.outerIterations = options.coarseIterations;
	// Refined on a coarse level, a segment of uniform colour can slide
	// to wherever its colour matches and mislead the next level's
	// matching; on the wide baselines (temple ring k+-2, Middlebury
	// 2006 from views 0 and 6) that cost more than it gained elsewhere:
	// refinement is a polish of the full-size field only.
	coarse.photometricRefinement = 0;
	coarse.edglets.minEdglets = std::max(1, options.edglets.minEdglets / 2);
	coarse.edglets.targetEdglets =
	        std::max(coarse.edglets.minEdglets, options.edglets.targetEdglets / 2);
	const float sx = static_cast<float>(half.width) / a.cols;
	const float sy = static_cast<float>(half.height) / a.rows;
	Constraints scaled = constraints;
	for (RegionCorrespondence &r : scaled.regions)
		for (auto *polygon : { &r.regionInA, &r.regionInB })
			for (cv::Point2f &p : *polygon)
				p = cv::Point2f(p.x * sx, p.y * sy);
	SolveStats coarseStats;
	auto fields = solvePerceptual(ha, hb, scaled, coarse, levels - 1, {}, coarseStats,
	                              superpixelsA, superpixelsB);
	if (!fields)
		return std::unexpected(fields.error());
	auto upsample = [&](const cv::Mat &f) {
		cv::Mat up;
		cv::resize(f, up, a.size(), 0, 0, cv::INTER_LINEAR);
		cv::multiply(up, cv::Scalar(1.0f / sx, 1.0f / sy), up);
		return up;
	};
	return std::make_pair(upsample(fields->first), upsample(fields->second));
}

} // namespace

/// The perceptual fields both ways (ch. 4), coarse to fine: with
/// levels > 1 the pair is first solved at half size, and that field seeds
/// the first round of matching here, so motions beyond the search radius
/// are found. \p superpixelsA and \p superpixelsB carry each image's FH
/// superpixels from a level to the next finer one, whose working image is
/// often the coarser level's image.
Result<std::pair<cv::Mat, cv::Mat>>
solvePerceptual(const cv::Mat &a, const cv::Mat &b, const Constraints &constraints,
                const SolverOptions &options, int levels, const ProgressCallback &progress,
                SolveStats &st, SuperpixelCache &superpixelsA, SuperpixelCache &superpixelsB)
{
	cv::Mat initAB, initBA;
	if (levels > 1 && std::min(a.cols, a.rows) >= 2 * options.pyramidMinSize) {
		auto seeds =
		        coarseSeeds(a, b, constraints, options, levels, superpixelsA, superpixelsB);
		if (!seeds)
			return std::unexpected(seeds.error());
		std::tie(initAB, initBA) = std::move(*seeds);
	}

	// Seeded by a coarser level, motion is already known to about a coarse
	// pixel or two: the search can stay local.
	SolverOptions level = options;
	if (!initAB.empty())
		level.matching.searchRadius =
		        std::min(options.matching.searchRadius, options.pyramidSearchRadius);
	if (!report(progress, "edglets, segments, descriptors", 0.1))
		return cancelled();
	Result<Prepared> pa, pb;
	both([&] { pa = prepare(a, options, superpixelsA); },
	     [&] { pb = prepare(b, options, superpixelsB); });
	if (!pa)
		return std::unexpected(pa.error());
	if (!pb)
		return std::unexpected(pb.error());
	st.edgletsA = static_cast<int>(pa->points.size());
	st.edgletsB = static_cast<int>(pb->points.size());
	st.segmentsA = pa->segmentation.count;
	st.segmentsB = pb->segmentation.count;

	if (pa->points.empty() || pb->points.empty()) {
		// No edges in one image: nothing can be matched, and a uniform
		// image is best explained by no motion.
		const cv::Mat zero = cv::Mat::zeros(a.size(), CV_32FC2);
		return std::make_pair(zero.clone(), zero.clone());
	}
	if (!report(progress, "matching, translets, diffusion", 0.4))
		return cancelled();
	const Constraints reversed = constraints.reversed();
	Result<DirectionField> ab, ba;
	both([&] { ab = solveDirection(*pa, *pb, constraints, initAB, level); },
	     [&] { ba = solveDirection(*pb, *pa, reversed, initBA, level); });
	if (!ab)
		return std::unexpected(ab.error());
	if (!ba)
		return std::unexpected(ba.error());
	st.matchedAToB = ab->matched;
	st.transletsAToB = ab->translets;
	st.matchedBToA = ba->matched;
	st.transletsBToA = ba->translets;
	return std::make_pair(std::move(ab->flow), std::move(ba->flow));
}

} // namespace timeslice::core::solver_detail
