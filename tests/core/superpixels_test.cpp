// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/superpixels.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "test_support.h"

namespace {

using timeslice::core::Edglet;
using timeslice::core::ErrorCode;
using timeslice::core::Segmentation;
using timeslice::core::SegmentationOptions;
using timeslice::core::segmentImage;
using timeslice::core::SuperpixelCache;

const cv::Scalar kColours[4] = { cv::Scalar(200, 30, 30), cv::Scalar(30, 200, 30),
	                         cv::Scalar(30, 30, 200), cv::Scalar(220, 220, 40) };

/// Four flat quadrants split at (splitX, splitY): top-left, top-right,
/// bottom-left, bottom-right in kColours order.
cv::Mat quadrants(cv::Size size, int splitX, int splitY)
{
	cv::Mat image(size, CV_8UC3);
	image(cv::Rect(0, 0, splitX, splitY)).setTo(kColours[0]);
	image(cv::Rect(splitX, 0, size.width - splitX, splitY)).setTo(kColours[1]);
	image(cv::Rect(0, splitY, splitX, size.height - splitY)).setTo(kColours[2]);
	image(cv::Rect(splitX, splitY, size.width - splitX, size.height - splitY))
	        .setTo(kColours[3]);
	return image;
}

/// Quadrant (0..3, kColours order) of a pixel.
int quadrantOf(int x, int y, int splitX, int splitY)
{
	return (y >= splitY ? 2 : 0) + (x >= splitX ? 1 : 0);
}

/// Edglets every \p step pixels along the two quadrant borders, \p inset
/// pixels away from the border line on both sides of it.
std::vector<Edglet> borderEdglets(cv::Size size, int splitX, int splitY, int step, int inset)
{
	std::vector<Edglet> edglets;
	for (int y = step / 2; y < size.height; y += step)
		for (int x : { splitX - 1 - inset, splitX + inset })
			edglets.push_back({ cv::Point2f(float(x), float(y)), 0.5f, 0.0f });
	for (int x = step / 2; x < size.width; x += step)
		for (int y : { splitY - 1 - inset, splitY + inset })
			edglets.push_back({ cv::Point2f(float(x), float(y)), 0.5f, 1.5707f });
	return edglets;
}

cv::Point pixelOf(const Edglet &e)
{
	return cv::Point(int(std::lround(e.position.x)), int(std::lround(e.position.y)));
}

/// Checks every structural promise of a Segmentation for these edglets.
void expectConsistent(const Segmentation &s, const cv::Mat &image,
                      const std::vector<Edglet> &edglets)
{
	ASSERT_EQ(s.labels.type(), CV_32S);
	ASSERT_EQ(s.labels.size(), image.size());
	ASSERT_GE(s.count, 1);
	double lo = 0, hi = 0;
	cv::minMaxLoc(s.labels, &lo, &hi);
	EXPECT_EQ(lo, 0.0);
	EXPECT_EQ(hi, s.count - 1.0);

	// Every label is used, and labels appear for the first time in order.
	int nextNew = 0;
	for (int y = 0; y < s.labels.rows; ++y)
		for (int x = 0; x < s.labels.cols; ++x) {
			const int l = s.labels.at<int>(y, x);
			ASSERT_LE(l, nextNew) << "at " << x << "," << y;
			if (l == nextNew)
				++nextNew;
		}
	EXPECT_EQ(nextNew, s.count);

	ASSERT_EQ(static_cast<int>(s.edgletsOfSegment.size()), s.count);
	std::vector<int> seen;
	for (int l = 0; l < s.count; ++l) {
		const auto &list = s.edgletsOfSegment[l];
		EXPECT_TRUE(std::is_sorted(list.begin(), list.end()));
		for (int i : list) {
			EXPECT_EQ(s.labels.at<int>(pixelOf(edglets[i])), l);
			seen.push_back(i);
		}
	}
	std::sort(seen.begin(), seen.end());
	std::vector<int> all(edglets.size());
	std::iota(all.begin(), all.end(), 0);
	EXPECT_EQ(seen, all);

	// Brute-force 4-connected adjacency.
	std::vector<std::set<int>> adjacency(s.count);
	for (int y = 0; y < s.labels.rows; ++y)
		for (int x = 0; x < s.labels.cols; ++x) {
			const int a = s.labels.at<int>(y, x);
			if (x + 1 < s.labels.cols && s.labels.at<int>(y, x + 1) != a) {
				adjacency[a].insert(s.labels.at<int>(y, x + 1));
				adjacency[s.labels.at<int>(y, x + 1)].insert(a);
			}
			if (y + 1 < s.labels.rows && s.labels.at<int>(y + 1, x) != a) {
				adjacency[a].insert(s.labels.at<int>(y + 1, x));
				adjacency[s.labels.at<int>(y + 1, x)].insert(a);
			}
		}
	ASSERT_EQ(static_cast<int>(s.neighbours.size()), s.count);
	for (int l = 0; l < s.count; ++l)
		EXPECT_EQ(s.neighbours[l],
		          std::vector<int>(adjacency[l].begin(), adjacency[l].end()))
		        << "segment " << l;
}

TEST(Superpixels, FourQuadrantsGiveFourAlignedSegments)
{
	const cv::Size size(160, 120);
	const cv::Mat image = quadrants(size, 80, 60);
	const std::vector<Edglet> edglets = borderEdglets(size, 80, 60, 6, 0);
	SegmentationOptions options;
	options.sigma = 0.0; // No blur: the flat quadrants are exactly FH's components.
	auto result = segmentImage(image, edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	expectConsistent(*result, image, edglets);
	ASSERT_EQ(result->count, 4);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			ASSERT_EQ(result->labels.at<int>(y, x), quadrantOf(x, y, 80, 60))
			        << "at " << x << "," << y;
	// Diagonal quadrants touch only at a corner: not 4-neighbours.
	EXPECT_EQ(result->neighbours[0], (std::vector<int> { 1, 2 }));
	EXPECT_EQ(result->neighbours[1], (std::vector<int> { 0, 3 }));
	EXPECT_EQ(result->neighbours[2], (std::vector<int> { 0, 3 }));
	EXPECT_EQ(result->neighbours[3], (std::vector<int> { 1, 2 }));
	for (size_t i = 0; i < edglets.size(); ++i) {
		const cv::Point p = pixelOf(edglets[i]);
		const auto &list = result->edgletsOfSegment[quadrantOf(p.x, p.y, 80, 60)];
		EXPECT_TRUE(std::binary_search(list.begin(), list.end(), int(i)));
	}
}

TEST(Superpixels, BlurStripsWithoutEdgletsAreMergedAway)
{
	// With the default sigma, FH leaves thin strips of blurred colour along
	// each border; they carry no edglets, so the merging must remove them.
	const cv::Size size(160, 120);
	const cv::Mat image = quadrants(size, 80, 60);
	const std::vector<Edglet> edglets = borderEdglets(size, 80, 60, 6, 4);
	const SegmentationOptions options;
	SegmentationOptions noMerge = options;
	noMerge.minEdgletsPerSegment = 1;
	auto unmerged = segmentImage(image, edglets, noMerge);
	ASSERT_TRUE(unmerged) << unmerged.error().message;
	EXPECT_GT(unmerged->count, 4) << "FH was expected to leave blur strips";

	auto result = segmentImage(image, edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	expectConsistent(*result, image, edglets);
	ASSERT_EQ(result->count, 4);
	// Away from the blurred borders every quadrant is one distinct segment.
	std::set<int> distinct;
	for (int q = 0; q < 4; ++q) {
		const int x = (q & 1) ? 120 : 40, y = (q & 2) ? 90 : 30;
		const int label = result->labels.at<int>(y, x);
		distinct.insert(label);
		for (int yy = 0; yy < size.height; ++yy)
			for (int xx = 0; xx < size.width; ++xx)
				if (quadrantOf(xx, yy, 80, 60) == q && std::abs(xx - 80) > 4 &&
				    std::abs(yy - 60) > 4) {
					ASSERT_EQ(result->labels.at<int>(yy, xx), label);
				}
	}
	EXPECT_EQ(distinct.size(), 4u);
}

/// Two halves (x < 60: A, x >= 60: B) and a rectangle S of a third colour
/// straddling the midline; A and B get 10 edglets each, S gets \p inS.
struct MergeCase {
	cv::Mat image;
	std::vector<Edglet> edglets;
	cv::Rect square;
};

MergeCase mergeCase(cv::Rect square, int inS)
{
	MergeCase c;
	c.square = square;
	c.image.create(80, 120, CV_8UC3);
	c.image(cv::Rect(0, 0, 60, 80)).setTo(kColours[0]);
	c.image(cv::Rect(60, 0, 60, 80)).setTo(kColours[1]);
	c.image(square).setTo(kColours[2]);
	for (int i = 0; i < 10; ++i) {
		c.edglets.push_back({ cv::Point2f(59.0f, 5.0f + 2 * i), 0.5f, 0.0f });
		c.edglets.push_back({ cv::Point2f(60.0f, 5.0f + 2 * i), 0.5f, 0.0f });
	}
	for (int i = 0; i < inS; ++i)
		c.edglets.push_back({ cv::Point2f(float(square.x + 2 + 3 * i), float(square.y)),
		                      0.5f, 1.5707f });
	return c;
}

TEST(Superpixels, SparseSegmentMergesIntoLongestBorderNeighbour)
{
	// S spans x in [40, 70), y in [30, 50): it shares 20 + 2 * 20 = 60 border
	// pairs with A and 20 + 2 * 10 = 40 with B, so it must join A.
	SegmentationOptions options;
	options.sigma = 0.0;
	for (int inS = 0; inS <= 3; ++inS) {
		const MergeCase c = mergeCase(cv::Rect(40, 30, 30, 20), inS);
		auto result = segmentImage(c.image, c.edglets, options);
		ASSERT_TRUE(result) << result.error().message;
		expectConsistent(*result, c.image, c.edglets);
		ASSERT_EQ(result->count, 2) << inS << " edglets in S";
		for (int y = 0; y < 80; ++y)
			for (int x = 0; x < 120; ++x) {
				const bool inA = x < 60 || c.square.contains(cv::Point(x, y));
				ASSERT_EQ(result->labels.at<int>(y, x), inA ? 0 : 1)
				        << "at " << x << "," << y << " with " << inS
				        << " edglets in S";
			}
		EXPECT_EQ(result->edgletsOfSegment[0].size(), 10u + inS);
		EXPECT_EQ(result->edgletsOfSegment[1].size(), 10u);
	}

	// Mirrored, S at x in [50, 80): 40 pairs with A, 60 with B, so it joins B.
	const MergeCase c = mergeCase(cv::Rect(50, 30, 30, 20), 2);
	auto result = segmentImage(c.image, c.edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	ASSERT_EQ(result->count, 2);
	EXPECT_EQ(result->labels.at<int>(40, 55), 1);
	EXPECT_EQ(result->labels.at<int>(40, 45), 0);
	EXPECT_EQ(result->edgletsOfSegment[1].size(), 12u);
}

TEST(Superpixels, BorderTieGoesToSmallerLabel)
{
	// S spans x in [45, 75): 50 border pairs with A (label 0) and 50 with B
	// (label 1); the tie goes to A.
	SegmentationOptions options;
	options.sigma = 0.0;
	const MergeCase c = mergeCase(cv::Rect(45, 30, 30, 20), 1);
	auto result = segmentImage(c.image, c.edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	ASSERT_EQ(result->count, 2);
	EXPECT_EQ(result->labels.at<int>(40, 70), 0);
	EXPECT_EQ(result->labels.at<int>(40, 80), 1);
}

TEST(Superpixels, SegmentWithEnoughEdgletsStays)
{
	SegmentationOptions options;
	options.sigma = 0.0;
	const MergeCase c = mergeCase(cv::Rect(40, 30, 30, 20), 4);
	auto result = segmentImage(c.image, c.edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	expectConsistent(*result, c.image, c.edglets);
	ASSERT_EQ(result->count, 3);
	EXPECT_EQ(result->labels.at<int>(40, 50), 2);
	EXPECT_EQ(result->edgletsOfSegment[2].size(), 4u);
	EXPECT_EQ(result->neighbours[2], (std::vector<int> { 0, 1 }));
}

TEST(Superpixels, NoEdgletsGiveOneSegment)
{
	const cv::Mat image = timeslice::test::texturedImage(cv::Size(200, 150), 3);
	auto result = segmentImage(image, {}, SegmentationOptions {});
	ASSERT_TRUE(result) << result.error().message;
	ASSERT_EQ(result->count, 1);
	EXPECT_EQ(cv::countNonZero(result->labels), 0);
	EXPECT_EQ(result->labels.size(), image.size());
	ASSERT_EQ(result->edgletsOfSegment.size(), 1u);
	EXPECT_TRUE(result->edgletsOfSegment[0].empty());
	ASSERT_EQ(result->neighbours.size(), 1u);
	EXPECT_TRUE(result->neighbours[0].empty());
}

TEST(Superpixels, TooFewEdgletsInTotalGiveOneSegment)
{
	const cv::Mat image = quadrants(cv::Size(160, 120), 80, 60);
	std::vector<Edglet> edglets = { { cv::Point2f(10, 10), 0.5f, 0.0f },
		                        { cv::Point2f(150, 110), 0.5f, 0.0f },
		                        { cv::Point2f(20, 100), 0.5f, 0.0f } };
	SegmentationOptions options;
	options.sigma = 0.0;
	auto result = segmentImage(image, edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	expectConsistent(*result, image, edglets);
	EXPECT_EQ(result->count, 1);
	EXPECT_EQ(result->edgletsOfSegment[0], (std::vector<int> { 0, 1, 2 }));
}

TEST(Superpixels, DownscaledSegmentationIsUpsampledToFullSize)
{
	// 400x320 works at 100x80: the borders fall on working-pixel edges, so
	// the upsampled labels are exactly the quadrants.
	const cv::Size size(400, 320);
	const cv::Mat image = quadrants(size, 200, 160);
	const std::vector<Edglet> edglets = borderEdglets(size, 200, 160, 10, 0);
	SegmentationOptions options;
	options.sigma = 0.0;
	options.minSize = 5;
	options.maxWorkingSize = 100;
	auto result = segmentImage(image, edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	expectConsistent(*result, image, edglets);
	ASSERT_EQ(result->count, 4);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			ASSERT_EQ(result->labels.at<int>(y, x), quadrantOf(x, y, 200, 160));
}

std::vector<Edglet> randomEdglets(cv::Size size, int count, unsigned seed)
{
	cv::RNG rng(seed);
	std::vector<Edglet> edglets(count);
	for (Edglet &e : edglets) {
		e.position = cv::Point2f(rng.uniform(-0.49f, size.width - 0.51f),
		                         rng.uniform(-0.49f, size.height - 0.51f));
		e.strength = rng.uniform(0.1f, 1.0f);
		e.orientation = rng.uniform(0.0f, 3.14159f);
	}
	return edglets;
}

TEST(Superpixels, TexturedImageEverySegmentHasEnoughEdglets)
{
	const cv::Size size(320, 240);
	const cv::Mat image = timeslice::test::texturedImage(size, 7, 20);
	const std::vector<Edglet> edglets = randomEdglets(size, 600, 11);
	const SegmentationOptions options;
	auto result = segmentImage(image, edglets, options);
	ASSERT_TRUE(result) << result.error().message;
	expectConsistent(*result, image, edglets);
	EXPECT_GT(result->count, 10);
	for (int l = 0; l < result->count; ++l)
		EXPECT_GE(static_cast<int>(result->edgletsOfSegment[l].size()),
		          options.minEdgletsPerSegment)
		        << "segment " << l;
}

TEST(Superpixels, DeterministicAcrossRunsAndThreadCounts)
{
	const cv::Size size(480, 270);
	const cv::Mat image = timeslice::test::texturedImage(size, 5, 20);
	const std::vector<Edglet> edglets = randomEdglets(size, 1500, 2);
	SegmentationOptions options;
	options.maxWorkingSize = 320;
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	auto one = segmentImage(image, edglets, options);
	cv::setNumThreads(2);
	auto two = segmentImage(image, edglets, options);
	auto again = segmentImage(image, edglets, options);
	cv::setNumThreads(threads);
	ASSERT_TRUE(one && two && again);
	for (const auto *other : { &*two, &*again }) {
		ASSERT_EQ(one->count, other->count);
		EXPECT_EQ(cv::norm(one->labels, other->labels, cv::NORM_INF), 0.0);
		EXPECT_EQ(one->edgletsOfSegment, other->edgletsOfSegment);
		EXPECT_EQ(one->neighbours, other->neighbours);
	}
}

void expectSame(const Segmentation &a, const Segmentation &b, const char *what)
{
	ASSERT_EQ(a.count, b.count) << what;
	EXPECT_EQ(cv::norm(a.labels, b.labels, cv::NORM_INF), 0.0) << what;
	EXPECT_EQ(a.edgletsOfSegment, b.edgletsOfSegment) << what;
	EXPECT_EQ(a.neighbours, b.neighbours) << what;
}

TEST(Superpixels, CacheReusesTheCoarserLevelsSuperpixels)
{
	// A 640x360 frame works at 320x180, which is exactly its half-size
	// pyramid level: segmenting that level first lets the frame reuse it.
	const cv::Size size(640, 360);
	const cv::Mat frame = timeslice::test::texturedImage(size, 9, 20);
	cv::Mat half;
	cv::resize(frame, half, cv::Size(320, 180), 0, 0, cv::INTER_AREA);
	const std::vector<Edglet> frameEdglets = randomEdglets(size, 2000, 3);
	const std::vector<Edglet> halfEdglets = randomEdglets(half.size(), 600, 4);
	SegmentationOptions options;
	options.maxWorkingSize = 320;

	SuperpixelCache cache;
	auto halfCached = segmentImage(half, halfEdglets, options, &cache);
	EXPECT_EQ(cache.hits(), 0);
	auto frameCached = segmentImage(frame, frameEdglets, options, &cache);
	EXPECT_EQ(cache.hits(), 1);
	auto halfPlain = segmentImage(half, halfEdglets, options);
	auto framePlain = segmentImage(frame, frameEdglets, options);
	ASSERT_TRUE(halfCached && frameCached && halfPlain && framePlain);
	expectSame(*halfCached, *halfPlain, "half size");
	expectSame(*frameCached, *framePlain, "frame");
	EXPECT_GT(framePlain->count, 10);

	// Other FH options, or another image, are not served from the cache.
	SegmentationOptions coarser = options;
	coarser.k = 400.0f;
	auto other = segmentImage(frame, frameEdglets, coarser, &cache);
	ASSERT_TRUE(other);
	EXPECT_EQ(cache.hits(), 1);
	expectSame(*other, *segmentImage(frame, frameEdglets, coarser), "other options");
	cv::Mat shifted = frame.clone();
	shifted.at<cv::Vec3b>(100, 100) += cv::Vec3b(30, 30, 30);
	auto moved = segmentImage(shifted, frameEdglets, coarser, &cache);
	ASSERT_TRUE(moved);
	EXPECT_EQ(cache.hits(), 1);
	expectSame(*moved, *segmentImage(shifted, frameEdglets, coarser), "other image");
	// The same again is.
	auto again = segmentImage(shifted, frameEdglets, coarser, &cache);
	ASSERT_TRUE(again);
	EXPECT_EQ(cache.hits(), 2);
	expectSame(*again, *moved, "repeated");
}

TEST(Superpixels, InvalidInputsAreRejected)
{
	const cv::Mat image = quadrants(cv::Size(64, 48), 32, 24);
	const std::vector<Edglet> ok = { { cv::Point2f(5, 5), 0.5f, 0.0f } };
	const SegmentationOptions options;

	auto expectInvalid = [](const auto &result) {
		ASSERT_FALSE(result);
		EXPECT_EQ(result.error().code, ErrorCode::InvalidArgument);
		EXPECT_FALSE(result.error().message.empty());
	};
	expectInvalid(segmentImage(cv::Mat(), ok, options));
	expectInvalid(segmentImage(cv::Mat(48, 64, CV_8UC1, cv::Scalar(0)), ok, options));
	expectInvalid(segmentImage(cv::Mat(48, 64, CV_32FC3, cv::Scalar::all(0)), ok, options));
	for (cv::Point2f p : { cv::Point2f(-0.6f, 5), cv::Point2f(5, -0.6f), cv::Point2f(63.5f, 5),
	                       cv::Point2f(5, 47.5f), cv::Point2f(NAN, 5) })
		expectInvalid(segmentImage(image, { { p, 0.5f, 0.0f } }, options));
	// Just inside after rounding.
	EXPECT_TRUE(segmentImage(image, { { cv::Point2f(63.4f, 47.4f), 0.5f, 0.0f } }, options));

	auto bad = [&](auto change) {
		SegmentationOptions o;
		change(o);
		EXPECT_FALSE(o.validate().ok());
		expectInvalid(segmentImage(image, ok, o));
	};
	bad([](SegmentationOptions &o) { o.sigma = -0.1; });
	bad([](SegmentationOptions &o) { o.sigma = NAN; });
	bad([](SegmentationOptions &o) { o.k = 0.0f; });
	bad([](SegmentationOptions &o) { o.minSize = 0; });
	bad([](SegmentationOptions &o) { o.maxWorkingSize = 31; });
	bad([](SegmentationOptions &o) { o.maxWorkingSize = -1; });
	bad([](SegmentationOptions &o) { o.minEdgletsPerSegment = 0; });

	SegmentationOptions edge;
	edge.maxWorkingSize = 0;
	EXPECT_EQ(edge.validate().validity, timeslice::core::Validity::Valid);
	edge.maxWorkingSize = 32;
	EXPECT_EQ(edge.validate().validity, timeslice::core::Validity::Valid);
}

} // namespace
