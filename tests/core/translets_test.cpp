// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/translets.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace timeslice::core {
namespace {

/// A grid of cols x rows square segments of side cell, with 4-adjacency.
Segmentation gridSegmentation(int cols, int rows, int cell)
{
	Segmentation seg;
	seg.count = cols * rows;
	seg.labels.create(rows * cell, cols * cell, CV_32S);
	for (int y = 0; y < seg.labels.rows; ++y)
		for (int x = 0; x < seg.labels.cols; ++x)
			seg.labels.at<int>(y, x) = (y / cell) * cols + x / cell;
	seg.edgletsOfSegment.resize(seg.count);
	seg.neighbours.resize(seg.count);
	for (int r = 0; r < rows; ++r)
		for (int c = 0; c < cols; ++c) {
			auto &n = seg.neighbours[r * cols + c];
			if (r > 0)
				n.push_back((r - 1) * cols + c);
			if (c > 0)
				n.push_back(r * cols + c - 1);
			if (c + 1 < cols)
				n.push_back(r * cols + c + 1);
			if (r + 1 < rows)
				n.push_back((r + 1) * cols + c);
		}
	return seg;
}

cv::Point2f map(const cv::Matx33d &h, cv::Point2f p)
{
	const double w = h(2, 0) * p.x + h(2, 1) * p.y + h(2, 2);
	return { float((h(0, 0) * p.x + h(0, 1) * p.y + h(0, 2)) / w),
		 float((h(1, 0) * p.x + h(1, 1) * p.y + h(1, 2)) / w) };
}

/// Matches inside the segments, mapped exactly by each segment's transform,
/// with a fraction of them displaced far off as outliers.
struct Scene {
	Segmentation seg;
	std::vector<cv::Point2f> a, b;
	std::vector<bool> matched;
	std::set<int> outliers;
};

Scene makeScene(int cols, int rows, int cell, const std::vector<cv::Matx33d> &transforms,
                int perSegment, double outlierFraction, unsigned seed)
{
	Scene s;
	s.seg = gridSegmentation(cols, rows, cell);
	cv::RNG rng(seed);
	for (int label = 0; label < s.seg.count; ++label) {
		const int cx = (label % cols) * cell, cy = (label / cols) * cell;
		const int outliers = int(std::lround(perSegment * outlierFraction));
		for (int k = 0; k < perSegment; ++k) {
			cv::Point2f p(float(cx + rng.uniform(1, cell - 1)),
			              float(cy + rng.uniform(1, cell - 1)));
			cv::Point2f q = map(transforms[label], p);
			const int index = int(s.a.size());
			if (k < outliers) {
				const double angle = rng.uniform(0.0, 2.0 * CV_PI);
				const double r = rng.uniform(10.0, 40.0);
				q += cv::Point2f(float(r * std::cos(angle)),
				                 float(r * std::sin(angle)));
				s.outliers.insert(index);
			}
			s.a.push_back(p);
			s.b.push_back(q);
			s.matched.push_back(true);
			s.seg.edgletsOfSegment[label].push_back(index);
		}
	}
	return s;
}

cv::Matx33d affine(double scale, double angle, double shear, double tx, double ty)
{
	const double c = std::cos(angle) * scale, s = std::sin(angle) * scale;
	return cv::Matx33d(c, -s + shear, tx, s, c, ty, 0, 0, 1);
}

double maxDiff(const cv::Matx33d &a, const cv::Matx33d &b)
{
	double m = 0.0;
	for (int i = 0; i < 9; ++i)
		m = std::max(m, std::abs(a.val[i] - b.val[i]));
	return m;
}

void expectRecovered(const Scene &scene, const TransletSet &set,
                     const std::vector<cv::Matx33d> &truth)
{
	ASSERT_EQ(int(set.translets.size()), scene.seg.count);
	for (int label = 0; label < scene.seg.count; ++label) {
		const Translet &t = set.translets[set.transletOfSegment[label]];
		ASSERT_TRUE(t.valid) << "segment " << label;
		EXPECT_LT(maxDiff(t.bFromA, truth[label]), 1e-3) << "segment " << label;
		std::vector<int> expected;
		for (int e : scene.seg.edgletsOfSegment[label])
			if (!scene.outliers.count(e))
				expected.push_back(e);
		EXPECT_EQ(t.inliers, expected) << "segment " << label;
		EXPECT_EQ(t.edglets, scene.seg.edgletsOfSegment[label]);
	}
}

TEST(Translets, RecoversAffineTransformsAndRejectsOutliers)
{
	std::vector<cv::Matx33d> truth;
	for (int i = 0; i < 6; ++i)
		truth.push_back(affine(0.9 + 0.04 * i, 0.05 * (i - 3), 0.03 * (i % 2),
		                       3.0 * i - 7.0, 2.0 - 1.5 * i));
	const Scene scene = makeScene(3, 2, 60, truth, 30, 0.2, 7);
	TransletOptions options;
	options.model = TransformModel::Affine;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set) << set.error().message;
	expectRecovered(scene, *set, truth);
}

TEST(Translets, RecoversSimilarityTransforms)
{
	std::vector<cv::Matx33d> truth;
	for (int i = 0; i < 6; ++i)
		truth.push_back(
		        affine(1.1 - 0.03 * i, 0.04 * (3 - i), 0.0, 5.0 - 2.0 * i, 1.0 * i));
	const Scene scene = makeScene(3, 2, 60, truth, 25, 0.2, 11);
	TransletOptions options;
	options.model = TransformModel::Similarity;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set) << set.error().message;
	expectRecovered(scene, *set, truth);
}

TEST(Translets, RecoversPerspectiveTransforms)
{
	std::vector<cv::Matx33d> truth;
	for (int i = 0; i < 6; ++i) {
		cv::Matx33d h =
		        affine(1.0 + 0.02 * i, 0.03 * (i - 2), 0.02, 4.0 - i, 2.0 + 0.5 * i);
		h(2, 0) = 2e-4 * (i - 2);
		h(2, 1) = -1.5e-4 * (i % 3);
		truth.push_back(h);
	}
	const Scene scene = makeScene(3, 2, 60, truth, 40, 0.2, 13);
	TransletOptions options;
	options.model = TransformModel::Perspective;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set) << set.error().message;
	expectRecovered(scene, *set, truth);
}

TEST(Translets, TooFewMatchesGiveInvalidTranslets)
{
	const std::vector<cv::Matx33d> truth(4, affine(1.0, 0.0, 0.0, 3.0, -2.0));
	Scene scene = makeScene(2, 2, 50, truth, 10, 0.0, 3);
	// Segment 1: only 3 of its matches survive (minInliers 4); segment 2: none.
	for (size_t k = 3; k < scene.seg.edgletsOfSegment[1].size(); ++k)
		scene.matched[scene.seg.edgletsOfSegment[1][k]] = false;
	for (int e : scene.seg.edgletsOfSegment[2])
		scene.matched[e] = false;
	TransletOptions options;
	options.minInliers = 4;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set) << set.error().message;
	EXPECT_TRUE(set->translets[0].valid);
	EXPECT_TRUE(set->translets[3].valid);
	EXPECT_FALSE(set->translets[1].valid);
	EXPECT_EQ(set->translets[1].edglets.size(), 3u);
	EXPECT_TRUE(set->translets[1].inliers.empty());
	EXPECT_FALSE(set->translets[2].valid);
	EXPECT_TRUE(set->translets[2].edglets.empty());
}

TEST(Translets, FallbackLadderUsesSimplerModelsForFewMatches)
{
	// Pure translations; 3 matches are too few for a checked affine fit, so the
	// ladder falls to the similarity; 1 match falls to the translation.
	const std::vector<cv::Matx33d> truth = { affine(1.0, 0.0, 0.0, 4.0, -1.0),
		                                 affine(1.0, 0.0, 0.0, -2.5, 6.0) };
	Scene scene = makeScene(2, 1, 50, truth, 3, 0.0, 5);
	for (size_t k = 1; k < scene.seg.edgletsOfSegment[1].size(); ++k)
		scene.matched[scene.seg.edgletsOfSegment[1][k]] = false;
	TransletOptions options;
	options.model = TransformModel::Perspective;
	options.minInliers = 1;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set) << set.error().message;
	for (int label = 0; label < 2; ++label) {
		const Translet &t = set->translets[label];
		ASSERT_TRUE(t.valid) << label;
		EXPECT_LT(maxDiff(t.bFromA, truth[label]), 1e-3) << label;
		EXPECT_EQ(t.inliers, t.edglets);
	}
	EXPECT_EQ(set->translets[1].inliers.size(), 1u);
}

TEST(Translets, ImplausibleScaleIsInvalid)
{
	const std::vector<cv::Matx33d> truth = { affine(8.0, 0.0, 0.0, 0.0, 0.0),
		                                 affine(1.0, 0.0, 0.0, 1.0, 1.0) };
	const Scene scene = makeScene(2, 1, 50, truth, 20, 0.0, 9);
	auto set =
	        estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, TransletOptions {});
	ASSERT_TRUE(set) << set.error().message;
	EXPECT_FALSE(set->translets[0].valid);
	EXPECT_TRUE(set->translets[1].valid);
}

TEST(Translets, RejectsInconsistentInputs)
{
	const std::vector<cv::Matx33d> truth(2, cv::Matx33d::eye());
	Scene scene = makeScene(2, 1, 40, truth, 8, 0.0, 1);
	TransletOptions options;
	std::vector<bool> shortMatched(scene.matched.begin(), scene.matched.end() - 1);
	EXPECT_FALSE(estimateTranslets(scene.seg, scene.a, scene.b, shortMatched, options));
	std::vector<cv::Point2f> shortB(scene.b.begin(), scene.b.end() - 1);
	EXPECT_FALSE(estimateTranslets(scene.seg, scene.a, shortB, scene.matched, options));
	Segmentation bad = scene.seg;
	bad.edgletsOfSegment[0].push_back(int(scene.a.size()));
	EXPECT_FALSE(estimateTranslets(bad, scene.a, scene.b, scene.matched, options));
	options.ransacThreshold = 0.0;
	auto r = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_FALSE(r);
	EXPECT_EQ(r.error().code, ErrorCode::InvalidArgument);

	auto set =
	        estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, TransletOptions {});
	ASSERT_TRUE(set);
	TransletSet broken = *set;
	broken.transletOfSegment.pop_back();
	EXPECT_FALSE(mergeTranslets(broken, scene.seg, scene.a, scene.b, 3.0, TransletOptions {}));
	EXPECT_FALSE(mergeTranslets(*set, scene.seg, scene.a, scene.b, -1.0, TransletOptions {}));
}

TEST(Translets, OptionsValidate)
{
	TransletOptions ok;
	EXPECT_EQ(ok.validate().validity, Validity::Valid);
	TransletOptions adjusted;
	adjusted.mergeThresholdMin = 10.0;
	const Validation adjustment = adjusted.validate();
	EXPECT_EQ(adjustment.validity, Validity::Adjusted);
	EXPECT_NE(adjustment.message.find("mergeThresholdMin"), std::string::npos)
	        << adjustment.message;
	// validate() changes nothing; the floor the threshold stops at says
	// what the adjustment means.
	EXPECT_EQ(adjusted.mergeThresholdMin, 10.0);
	EXPECT_EQ(adjusted.mergeThresholdFloor(), adjusted.mergeThreshold);
	EXPECT_EQ(ok.mergeThresholdFloor(), ok.mergeThresholdMin);
	for (auto breakIt : std::vector<void (*)(TransletOptions &)> {
	             [](TransletOptions &o) { o.ransacThreshold = -1.0; },
	             [](TransletOptions &o) { o.ransacIterations = 0; },
	             [](TransletOptions &o) { o.minInliers = 0; },
	             [](TransletOptions &o) { o.minInlierRatio = 1.5; },
	             [](TransletOptions &o) { o.maxScaleChange = 0.5; },
	             [](TransletOptions &o) { o.mergeThresholdDecay = 1.5; },
	             [](TransletOptions &o) { o.mergeMinInlierRatio = 2.0; },
	             [](TransletOptions &o) { o.model = TransformModel(7); } }) {
		TransletOptions o;
		breakIt(o);
		const Validation v = o.validate();
		EXPECT_EQ(v.validity, Validity::Invalid);
		EXPECT_FALSE(v.message.empty());
	}
}

/// Top row of a 3x2 grid moves by top, bottom row by bottom.
Scene twoGroupScene(const cv::Matx33d &top, const cv::Matx33d &bottom, unsigned seed)
{
	return makeScene(3, 2, 60, { top, top, top, bottom, bottom, bottom }, 20, 0.2, seed);
}

TEST(Translets, MergesNeighboursSharingATransform)
{
	const cv::Matx33d top = affine(1.02, 0.03, 0.0, 5.0, -3.0);
	const cv::Matx33d bottom = affine(0.97, -0.02, 0.01, -15.0, 12.0);
	const Scene scene = twoGroupScene(top, bottom, 21);
	TransletOptions options;
	options.model = TransformModel::Affine;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set);
	auto merges = mergeTranslets(*set, scene.seg, scene.a, scene.b, 3.0, options);
	ASSERT_TRUE(merges) << merges.error().message;
	EXPECT_EQ(*merges, 4);
	ASSERT_EQ(set->translets.size(), 2u);
	EXPECT_EQ(set->translets[0].segments, (std::vector<int> { 0, 1, 2 }));
	EXPECT_EQ(set->translets[1].segments, (std::vector<int> { 3, 4, 5 }));
	EXPECT_EQ(set->transletOfSegment, (std::vector<int> { 0, 0, 0, 1, 1, 1 }));
	EXPECT_LT(maxDiff(set->translets[0].bFromA, top), 1e-3);
	EXPECT_LT(maxDiff(set->translets[1].bFromA, bottom), 1e-3);
	for (const Translet &t : set->translets) {
		EXPECT_TRUE(t.valid);
		EXPECT_EQ(t.edglets.size(), 60u);
		EXPECT_EQ(t.inliers.size(), 48u);
		for (int e : t.inliers)
			EXPECT_FALSE(scene.outliers.count(e));
	}
}

TEST(Translets, MergeThatLosesInliersIsRejected)
{
	// The two groups are 20 px apart: a huge threshold lets them be tried, but
	// one affine transform cannot explain both, so the merge is refused.
	const Scene scene = twoGroupScene(affine(1.0, 0.0, 0.0, 10.0, 0.0),
	                                  affine(1.0, 0.0, 0.0, -10.0, 0.0), 22);
	TransletOptions options;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set);
	auto merges = mergeTranslets(*set, scene.seg, scene.a, scene.b, 1000.0, options);
	ASSERT_TRUE(merges);
	EXPECT_EQ(*merges, 4);
	EXPECT_EQ(set->translets.size(), 2u);
}

TEST(Translets, HigherThresholdMergesMore)
{
	// Groups 1.2 px apart: within RANSAC's 2 px one transform fits both.
	const Scene scene =
	        twoGroupScene(affine(1.0, 0.0, 0.0, 3.0, 1.0), affine(1.0, 0.0, 0.0, 4.2, 1.0), 23);
	TransletOptions options;
	auto base = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(base);
	TransletSet low = *base, high = *base, none = *base;
	auto m0 = mergeTranslets(none, scene.seg, scene.a, scene.b, 0.0, options);
	auto m1 = mergeTranslets(low, scene.seg, scene.a, scene.b, 0.5, options);
	auto m2 = mergeTranslets(high, scene.seg, scene.a, scene.b, 3.0, options);
	ASSERT_TRUE(m0 && m1 && m2);
	EXPECT_EQ(*m0, 0);
	EXPECT_EQ(none.translets.size(), 6u);
	EXPECT_EQ(*m1, 4);
	EXPECT_EQ(low.translets.size(), 2u);
	EXPECT_EQ(*m2, 5);
	ASSERT_EQ(high.translets.size(), 1u);
	EXPECT_EQ(high.translets[0].segments, (std::vector<int> { 0, 1, 2, 3, 4, 5 }));
	EXPECT_EQ(high.transletOfSegment, std::vector<int>(6, 0));
}

TEST(Translets, InvalidTransletsAreNotMerged)
{
	const cv::Matx33d h = affine(1.0, 0.0, 0.0, 2.0, 2.0);
	Scene scene = makeScene(3, 1, 50, { h, h, h }, 12, 0.0, 31);
	for (int e : scene.seg.edgletsOfSegment[1])
		scene.matched[e] = false;
	scene.seg.neighbours[0].push_back(2); // 0 and 2 also touch, so they can merge.
	scene.seg.neighbours[2].insert(scene.seg.neighbours[2].begin(), 0);
	TransletOptions options;
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	ASSERT_TRUE(set);
	auto merges = mergeTranslets(*set, scene.seg, scene.a, scene.b, 3.0, options);
	ASSERT_TRUE(merges);
	EXPECT_EQ(*merges, 1);
	ASSERT_EQ(set->translets.size(), 2u);
	EXPECT_EQ(set->translets[0].segments, (std::vector<int> { 0, 2 }));
	EXPECT_FALSE(set->translets[1].valid);
	EXPECT_EQ(set->transletOfSegment, (std::vector<int> { 0, 1, 0 }));
}

TEST(Translets, DenseFieldIsTransformMinusPosition)
{
	Segmentation seg = gridSegmentation(2, 1, 40);
	cv::Matx33d h = affine(1.05, 0.1, 0.02, 3.0, -4.0);
	h(2, 0) = 3e-4;
	h(2, 1) = -2e-4;
	TransletSet set;
	set.translets.resize(2);
	set.translets[0].segments = { 0 };
	set.translets[0].bFromA = h;
	set.translets[0].valid = true;
	set.translets[1].segments = { 1 };
	set.translets[1].valid = false;
	set.transletOfSegment = { 0, 1 };
	const DenseField field = denseFieldFromTranslets(set, seg);
	ASSERT_EQ(field.flow.type(), CV_32FC2);
	ASSERT_EQ(field.known.type(), CV_8U);
	ASSERT_EQ(field.flow.size(), seg.labels.size());
	for (int y = 0; y < seg.labels.rows; ++y)
		for (int x = 0; x < seg.labels.cols; ++x) {
			const cv::Vec2f d = field.flow.at<cv::Vec2f>(y, x);
			if (x < 40) {
				const double w = h(2, 0) * x + h(2, 1) * y + h(2, 2);
				const double u = (h(0, 0) * x + h(0, 1) * y + h(0, 2)) / w - x;
				const double v = (h(1, 0) * x + h(1, 1) * y + h(1, 2)) / w - y;
				ASSERT_NEAR(d[0], u, 1e-4) << x << "," << y;
				ASSERT_NEAR(d[1], v, 1e-4) << x << "," << y;
				ASSERT_EQ(field.known.at<uchar>(y, x), 255);
			} else {
				ASSERT_EQ(d, cv::Vec2f(0, 0));
				ASSERT_EQ(field.known.at<uchar>(y, x), 0);
			}
		}
}

TransletSet estimateAndMerge(const Scene &scene, const TransletOptions &options)
{
	auto set = estimateTranslets(scene.seg, scene.a, scene.b, scene.matched, options);
	EXPECT_TRUE(set);
	if (!set)
		return {};
	EXPECT_TRUE(mergeTranslets(*set, scene.seg, scene.a, scene.b, 2.0, options));
	return *set;
}

void expectSame(const TransletSet &x, const TransletSet &y)
{
	ASSERT_EQ(x.translets.size(), y.translets.size());
	EXPECT_EQ(x.transletOfSegment, y.transletOfSegment);
	for (size_t i = 0; i < x.translets.size(); ++i) {
		EXPECT_EQ(x.translets[i].segments, y.translets[i].segments);
		EXPECT_EQ(x.translets[i].inliers, y.translets[i].inliers);
		EXPECT_EQ(x.translets[i].valid, y.translets[i].valid);
		EXPECT_EQ(maxDiff(x.translets[i].bFromA, y.translets[i].bFromA), 0.0);
	}
}

TEST(Translets, DeterministicAcrossThreadCountsAndRuns)
{
	// Noisy matches (40% outliers, jittered inliers) so RANSAC's sampling matters.
	std::vector<cv::Matx33d> truth;
	for (int i = 0; i < 48; ++i)
		truth.push_back(affine(1.0 + 0.01 * (i % 5), 0.01 * (i % 7), 0.0, 0.3 * (i % 4),
		                       0.2 * (i % 3)));
	Scene scene = makeScene(8, 6, 40, truth, 25, 0.4, 41);
	cv::RNG jitter(5);
	for (cv::Point2f &q : scene.b)
		q += cv::Point2f(jitter.uniform(-1.5f, 1.5f), jitter.uniform(-1.5f, 1.5f));
	TransletOptions options;
	options.seed = 17;
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	const TransletSet one = estimateAndMerge(scene, options);
	cv::setNumThreads(2);
	const TransletSet two = estimateAndMerge(scene, options);
	const TransletSet again = estimateAndMerge(scene, options);
	cv::setNumThreads(threads);
	expectSame(one, two);
	expectSame(two, again);
	EXPECT_LT(one.translets.size(), 48u);
}

} // namespace

TEST(Translets, CollinearInliersAreInvalid)
{
	// The aperture problem: matches along one straight edge cannot tell the
	// motion along it, so such a translet must be left to diffusion.
	Segmentation seg;
	seg.labels = cv::Mat(40, 60, CV_32S, cv::Scalar(0));
	seg.count = 1;
	seg.neighbours = { {} };
	std::vector<cv::Point2f> a, b;
	for (int i = 0; i < 20; ++i) {
		a.emplace_back(10.0f + 2.0f * i, 20.0f);
		b.emplace_back(13.0f + 2.0f * i, 20.0f);
	}
	seg.edgletsOfSegment = { {} };
	for (int i = 0; i < 20; ++i)
		seg.edgletsOfSegment[0].push_back(i);
	const std::vector<bool> matched(a.size(), true);
	TransletOptions options;
	options.minInlierSpread = 0.75;
	auto line = estimateTranslets(seg, a, b, matched, options);
	ASSERT_TRUE(line);
	EXPECT_FALSE(line->translets[0].valid);

	// The same matches spread over two rows determine the motion.
	for (int i = 10; i < 20; ++i) {
		a[i].y = 30.0f;
		b[i].y = 30.0f;
	}
	auto spread = estimateTranslets(seg, a, b, matched, options);
	ASSERT_TRUE(spread);
	ASSERT_TRUE(spread->translets[0].valid);
	EXPECT_LT(maxDiff(spread->translets[0].bFromA, affine(1.0, 0.0, 0.0, 3.0, 0.0)), 1e-3);
}

} // namespace timeslice::core
