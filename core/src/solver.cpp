// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/solver.h"

#include <algorithm>
#include <cmath>
#include <future>
#include <limits>
#include <optional>
#include <string>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "timeslice/core/bilinear.h"
#include "timeslice/core/homography.h"
#include "timeslice/core/image_io.h"

namespace timeslice::core {

std::string_view presetName(Preset preset)
{
	switch (preset) {
	case Preset::Perceptual:
		return "perceptual";
	case Preset::Hybrid:
		return "hybrid";
	case Preset::Flow:
		return "flow";
	}
	return "unknown";
}

Result<Preset> parsePreset(std::string_view name)
{
	for (Preset p : { Preset::Perceptual, Preset::Hybrid, Preset::Flow })
		if (presetName(p) == name)
			return p;
	return makeError(ErrorCode::InvalidArgument,
	                 "unknown preset '" + std::string(name) +
	                         "' (choose perceptual, hybrid or flow)");
}

SolverOptions SolverOptions::forPreset(Preset preset)
{
	SolverOptions options;
	options.preset = preset;
	return options;
}

namespace {

void merge(Validation &into, Validation part, const char *what)
{
	if (part.validity == Validity::Valid)
		return;
	if (part.validity == Validity::Invalid || into.validity == Validity::Valid)
		into.validity = part.validity;
	into.message += std::string(what) + ": " + part.message + " ";
}

} // namespace

Validation SolverOptions::validate() const
{
	Validation v;
	merge(v, edglets.validate(), "edglets");
	merge(v, segmentation.validate(), "segmentation");
	merge(v, shapeContext.validate(), "shapeContext");
	merge(v, flanks.validate(), "flanks");
	merge(v, matching.validate(), "matching");
	merge(v, translets.validate(), "translets");
	merge(v, diffusion.validate(), "diffusion");
	Validation own;
	if (pyramidLevels < 1 || pyramidLevels > 6 || pyramidMinSize < 16 || coarseIterations < 1 ||
	    coarseIterations > 10 || !(pyramidSearchRadius > 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "pyramidLevels must be in [1, 6], pyramidMinSize >= 16, "
		               "coarseIterations in [1, 10], pyramidSearchRadius > 0; ";
	}
	if (outerIterations < 1 || outerIterations > 10) {
		own.validity = Validity::Invalid;
		own.message += "outerIterations must be in [1, 10]; ";
	}
	if (photometricStride < 1 || photometricStride > 16 || !(photometricTruncation > 0.0f) ||
	    !(photometricMargin >= 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "photometricStride must be in [1, 16], photometricTruncation > 0, "
		               "photometricMargin >= 0; ";
	}
	if (!(photometricAdopt >= 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "photometricAdopt must be >= 0; ";
	}
	if (photometricRefinement < 0 || photometricRefinement > 100 ||
	    !(photometricHuber > 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "photometricRefinement must be in [0, 100], photometricHuber > 0; ";
	}
	if (fusionRadius < 0 || fusionRadius > 32 || !std::isfinite(fusionMargin) ||
	    !(fusionConsistencyWeight >= 0.0f) || !(fusionConsistencyCap > 0.0f) ||
	    fusionBorder < 0 || fusionBorder > 256 ||
	    !(fusionMinConsistentFraction >= 0.0f && fusionMinConsistentFraction <= 1.0f)) {
		own.validity = Validity::Invalid;
		own.message += "fusionRadius must be in [0, 32], fusionMargin finite, "
		               "fusionConsistencyWeight >= 0, fusionConsistencyCap > 0, "
		               "fusionBorder in [0, 256], fusionMinConsistentFraction in [0, 1]; ";
	}
	if (!(consistencyTolerance > 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "consistencyTolerance must be > 0; ";
	}
	if (refinementIterations < 0 || !(refinementAlpha >= 0.0f) || !(refinementDelta >= 0.0f) ||
	    !(refinementGamma >= 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "refinement parameters must be >= 0; ";
	}
	merge(v, own, "solver");
	return v;
}

Result<std::unique_ptr<CorrespondenceSolver>>
CorrespondenceSolver::create(const SolverOptions &options)
{
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument,
		                 "invalid solver options: " + v.message);
	return std::unique_ptr<CorrespondenceSolver>(new CorrespondenceSolver(options));
}

namespace {

/// Per-image preprocessing shared by both directions (ch. 4.3-4.5).
struct Prepared {
	cv::Mat image;
	cv::Mat greyF; ///< CV_32F grey, lightly blurred: the photometric check's input.
	cv::Mat gradX, gradY; ///< CV_32F derivatives of greyF, grey levels per pixel.
	EdgletSet edglets;
	Segmentation segmentation;
	cv::Mat descriptors;
	cv::Mat flanks; ///< Flank colours; empty when the matching has no colour term.
	std::vector<cv::Point2f> points;
	/// Sample pixels of each segment (a regular sub-grid) for the photometric check.
	std::vector<std::vector<cv::Point>> samples;
};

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

/// H p in single precision (applyHomography()): (NaN, NaN) where p has no
/// finite image.
cv::Point2f apply(const cv::Matx33d &h, cv::Point2f p)
{
	return cv::Point2f(applyHomography(h, cv::Point2d(p.x, p.y)));
}

/// Whether \p q lies in [0, cols - 1] x [0, rows - 1] of an image of \p size
/// (false for a non-finite q).
bool insideFrame(cv::Size size, cv::Point2f q)
{
	return q.x >= 0.0f && q.y >= 0.0f && q.x <= static_cast<float>(size.width - 1) &&
	       q.y <= static_cast<float>(size.height - 1);
}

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

/// Field from \p from to \p to: the iterated match -> translets -> merge loop
/// (ch. 4.5-4.7), then the dense field and its diffusion (ch. 4.8).
///
/// The paper diffuses inside every round. The next round's matching needs
/// only H_{k-1} e_i (eq. 4.1), which the translets give directly, so the
/// dense field is built and diffused once, after the last round; the result
/// of the last round is the same, at a fraction of the cost.
Result<cv::Mat> solveDirection(const Prepared &from, const Prepared &to,
                               const Constraints &constraints, const cv::Mat &initial,
                               const SolverOptions &options, int *matchedOut, int *transletsOut)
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

	std::vector<cv::Point2f> pointsB(n);
	std::vector<bool> matched(n, false);
	TransletSet translets;
	double threshold = options.translets.mergeThreshold;

	for (int k = 0; k < options.outerIterations; ++k) {
		input.iteration = k;
		dropPredictionsOutside(input.predictedInB, to.image.size());
		auto matches = matchEdglets(input, options.matching);
		if (!matches)
			return std::unexpected(matches.error());
		int count = 0;
		for (size_t i = 0; i < n; ++i) {
			const int j = matches->targetOfSource[i];
			matched[i] = j >= 0;
			pointsB[i] = j >= 0 ? to.points[j] : from.points[i];
			count += j >= 0;
		}
		*matchedOut = count;

		auto estimated = estimateTranslets(from.segmentation, from.points, pointsB, matched,
		                                   options.translets);
		if (!estimated)
			return std::unexpected(estimated.error());
		translets = std::move(*estimated);
		auto merged = mergeTranslets(translets, from.segmentation, from.points, pointsB,
		                             threshold, options.translets);
		if (!merged)
			return std::unexpected(merged.error());
		threshold = std::max(options.translets.mergeThresholdFloor(),
		                     threshold * options.translets.mergeThresholdDecay);

		// Seed the next round with each edglet's translet transform.
		input.predictedInB.assign(n, cv::Point2f());
		for (size_t i = 0; i < n; ++i) {
			const cv::Point2f p = from.points[i];
			const int seg =
			        from.segmentation.labels.at<int>(cvRound(p.y), cvRound(p.x));
			const Translet &t = translets.translets[translets.transletOfSegment[seg]];
			// A point with no finite image under its translet (applyHomography())
			// keeps its position, as one under an invalid translet does.
			const cv::Point2f q = t.valid ? apply(t.bFromA, p) : p;
			input.predictedInB[i] = std::isfinite(q.x) && std::isfinite(q.y) ? q : p;
		}
	}
	*transletsOut = static_cast<int>(translets.translets.size());
	if (options.photometricCheck)
		verifySegments(translets, from, to, options);
	if (options.photometricRefinement > 0)
		refineSegments(translets, from, to, pointsB, options);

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
	return diffuseField(dense.flow, from.image, fixed, dense.known, options.diffusion);
}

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

bool report(const ProgressCallback &progress, std::string_view stage, double fraction)
{
	return !progress || progress(stage, fraction);
}

std::unexpected<Error> cancelled()
{
	return makeError(ErrorCode::Cancelled, "solve cancelled");
}

/// Runs \p first and \p second, at the same time when OpenCV may use more
/// than one thread. Both only write their own results, and every stage is
/// deterministic, so the output is the same either way; the A and B halves
/// of the solver are largely serial inside (graph segmentation, auction), so
/// running them side by side is what uses a second core.
template <typename F, typename G> void both(F &&first, G &&second)
{
	if (cv::getNumThreads() <= 1) {
		first();
		second();
		return;
	}
	auto other = std::async(std::launch::async, std::forward<G>(second));
	first();
	other.get();
}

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
		initAB = upsample(fields->first);
		initBA = upsample(fields->second);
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
	Result<cv::Mat> ab, ba;
	both(
	        [&] {
		        ab = solveDirection(*pa, *pb, constraints, initAB, level, &st.matchedAToB,
		                            &st.transletsAToB);
	        },
	        [&] {
		        ba = solveDirection(*pb, *pa, reversed, initBA, level, &st.matchedBToA,
		                            &st.transletsBToA);
	        });
	if (!ab)
		return std::unexpected(ab.error());
	if (!ba)
		return std::unexpected(ba.error());
	return std::make_pair(std::move(*ab), std::move(*ba));
}

} // namespace

Result<FieldPair> CorrespondenceSolver::solve(const cv::Mat &a, const cv::Mat &b,
                                              const Constraints &constraints,
                                              const ProgressCallback &progress,
                                              SolveStats *stats) const
{
	if (auto ok = checkPair(a, b, "image A", "image B"); !ok)
		return std::unexpected(ok.error());
	if (a.type() != CV_8UC3 || b.type() != CV_8UC3)
		return makeError(ErrorCode::InvalidArgument,
		                 "solver needs 8-bit BGR images (CV_8UC3)");

	SolveStats local;
	SolveStats &st = stats ? *stats : local;
	st = {};
	FieldPair out;

	try {
		if (cv::norm(a, b, cv::NORM_INF) == 0) {
			// Identical images: the exact answer is the zero field.
			out.flowAToB = cv::Mat::zeros(a.size(), CV_32FC2);
			out.flowBToA = cv::Mat::zeros(a.size(), CV_32FC2);
			out.validA = cv::Mat(a.size(), CV_8U, cv::Scalar(255));
			out.validB = out.validA.clone();
			report(progress, "done", 1.0);
			return out;
		}
		const cv::Mat greyA = grey(a), greyB = grey(b);

		if (options_.preset == Preset::Flow) {
			if (!report(progress, "dense flow", 0.0))
				return cancelled();
			out.flowAToB = disFlow(greyA, greyB);
			if (!report(progress, "dense flow", 0.5))
				return cancelled();
			out.flowBToA = disFlow(greyB, greyA);
		} else {
			SuperpixelCache superpixelsA, superpixelsB;
			auto fields =
			        solvePerceptual(a, b, constraints, options_, options_.pyramidLevels,
			                        progress, st, superpixelsA, superpixelsB);
			if (!fields)
				return std::unexpected(fields.error());
			out.flowAToB = std::move(fields->first);
			out.flowBToA = std::move(fields->second);
			if (options_.preset == Preset::Hybrid) {
				if (!report(progress, "fusion with dense flow", 0.85))
					return cancelled();
				cv::Mat denseAB, denseBA;
				both([&] { denseAB = disFlow(greyA, greyB); },
				     [&] { denseBA = disFlow(greyB, greyA); });
				// Where dense flow is consistent almost nowhere (wide
				// baselines), its per-pixel wins are coincidences of
				// colour: it is not used at all.
				const cv::Mat denseErrorAB = consistencyError(denseAB, denseBA);
				const double denseConsistent =
				        cv::countNonZero(denseErrorAB <
				                         options_.consistencyTolerance) /
				        static_cast<double>(a.total());
				if (denseConsistent >= options_.fusionMinConsistentFraction) {
					const cv::Mat denseErrorBA =
					        consistencyError(denseBA, denseAB);
					const cv::Mat perceptualErrorAB =
					        consistencyError(out.flowAToB, out.flowBToA);
					const cv::Mat perceptualErrorBA =
					        consistencyError(out.flowBToA, out.flowAToB);
					cv::Mat fusedAB, fusedBA;
					both(
					        [&] {
						        fusedAB = fuse(a, b, out.flowAToB,
						                       perceptualErrorAB, denseAB,
						                       denseErrorAB, options_);
					        },
					        [&] {
						        fusedBA = fuse(b, a, out.flowBToA,
						                       perceptualErrorBA, denseBA,
						                       denseErrorBA, options_);
					        });
					out.flowAToB = std::move(fusedAB);
					out.flowBToA = std::move(fusedBA);
				}
				if (!report(progress, "variational refinement", 0.9))
					return cancelled();
				both([&] { refine(greyA, greyB, out.flowAToB, options_); },
				     [&] { refine(greyB, greyA, out.flowBToA, options_); });
			}
		}
		out.validA = consistency(out.flowAToB, out.flowBToA, options_.consistencyTolerance);
		out.validB = consistency(out.flowBToA, out.flowAToB, options_.consistencyTolerance);
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidData, std::string("solver failed: ") + e.what());
	}
	report(progress, "done", 1.0);
	return out;
}

} // namespace timeslice::core
