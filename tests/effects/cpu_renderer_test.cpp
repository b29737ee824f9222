// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/cpu_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "test_support.h"

namespace timeslice::effects {
namespace {

using test::constantField;
using test::realisticField;
using test::texturedImage;

double maxAbsDiff(const cv::Mat &a, const cv::Mat &b)
{
	return cv::norm(a, b, cv::NORM_INF);
}

/// (1 - alpha) a + alpha b, rounded to nearest.
cv::Mat linearBlend(const cv::Mat &a, const cv::Mat &b, double alpha)
{
	cv::Mat out;
	cv::addWeighted(a, 1.0 - alpha, b, alpha, 0.0, out);
	return out;
}

/// Image a: background with a foreground disk or square; b: the same with the
/// foreground moved by shift; fields: shift inside the foreground, 0 outside.
struct MovingShape {
	cv::Mat a, b, flowAToB, flowBToA;
};

MovingShape movingShape(cv::Size size, const cv::Mat &background, cv::Rect square, cv::Point shift,
                        cv::Scalar colour)
{
	MovingShape s;
	s.a = background.clone();
	s.b = background.clone();
	s.a(square).setTo(colour);
	s.b(square + shift).setTo(colour);
	s.flowAToB = constantField(size, 0, 0);
	s.flowBToA = constantField(size, 0, 0);
	s.flowAToB(square).setTo(cv::Scalar(shift.x, shift.y));
	s.flowBToA(square + shift).setTo(cv::Scalar(-shift.x, -shift.y));
	return s;
}

MovingShape movingDisk(cv::Size size, cv::Scalar background, cv::Point centre, int radius,
                       cv::Point shift, cv::Scalar colour)
{
	MovingShape s;
	s.a = cv::Mat(size, CV_8UC3, background);
	s.b = s.a.clone();
	cv::circle(s.a, centre, radius, colour, cv::FILLED, cv::LINE_8);
	cv::circle(s.b, centre + shift, radius, colour, cv::FILLED, cv::LINE_8);
	s.flowAToB = constantField(size, 0, 0);
	s.flowBToA = constantField(size, 0, 0);
	cv::circle(s.flowAToB, centre, radius, cv::Scalar(shift.x, shift.y), cv::FILLED,
	           cv::LINE_8);
	cv::circle(s.flowBToA, centre + shift, radius, cv::Scalar(-shift.x, -shift.y), cv::FILLED,
	           cv::LINE_8);
	return s;
}

cv::Mat interpolateOrDie(const MovingShape &s, float alpha, const RenderOptions &options = {})
{
	auto out = interpolatePair(s.a, s.b, s.flowAToB, s.flowBToA, alpha, options);
	EXPECT_TRUE(out.has_value()) << (out ? "" : out.error().message);
	return out ? *out : cv::Mat();
}

TEST(CpuRenderer, ZeroFieldsGiveTheLinearBlend)
{
	const cv::Size size(97, 61);
	const cv::Mat a = texturedImage(size, 1);
	const cv::Mat b = texturedImage(size, 2);
	const cv::Mat zero = constantField(size, 0, 0);
	for (float alpha : { 0.25f, 0.5f, 0.8f }) {
		auto out = interpolatePair(a, b, zero, zero, alpha);
		ASSERT_TRUE(out.has_value()) << out.error().message;
		EXPECT_LE(maxAbsDiff(*out, linearBlend(a, b, alpha)), 1.0) << "alpha " << alpha;
	}
}

TEST(CpuRenderer, AlphaZeroAndOneReproduceTheEndImages)
{
	const cv::Size size(120, 80);
	const cv::Mat a = texturedImage(size, 3);
	const cv::Mat b = texturedImage(size, 4);
	const cv::Mat fab = realisticField(size, 5, 4.0f);
	const cv::Mat fba = realisticField(size, 6, 4.0f);
	auto at0 = interpolatePair(a, b, fab, fba, 0.0f);
	auto at1 = interpolatePair(a, b, fab, fba, 1.0f);
	ASSERT_TRUE(at0.has_value() && at1.has_value());
	EXPECT_EQ(maxAbsDiff(*at0, a), 0.0);
	EXPECT_EQ(maxAbsDiff(*at1, b), 0.0);
}

TEST(CpuRenderer, IntegerTranslationGivesTheHalfwayShift)
{
	const cv::Mat big = texturedImage(cv::Size(160, 120), 7);
	// b(x, y) = a(x - 5, y - 3).
	const cv::Mat a = big(cv::Rect(10, 10, 140, 100)).clone();
	const cv::Mat b = big(cv::Rect(5, 7, 140, 100)).clone();
	const cv::Size size = a.size();
	auto out =
	        interpolatePair(a, b, constantField(size, 5, 3), constantField(size, -5, -3), 0.5f);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	// Reference R(p) = a(p - (2.5, 1.5)).
	const cv::Mat reference = test::sampleAlong(a, constantField(size, -2.5f, -1.5f));
	const cv::Rect interior(8, 8, size.width - 16, size.height - 16);
	const double psnr = cv::PSNR((*out)(interior), reference(interior));
	EXPECT_GT(psnr, 35.0);
	// The unshifted blend is a different picture: the test can tell.
	EXPECT_LT(cv::PSNR(linearBlend(a, b, 0.5)(interior), reference(interior)), 30.0);
}

/// Bilinear sample in double, clamped to the image (the renderer's rule).
cv::Vec3d bilinear(const cv::Mat &image, double x, double y)
{
	x = std::clamp(x, 0.0, image.cols - 1.0);
	y = std::clamp(y, 0.0, image.rows - 1.0);
	const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
	const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
	const double fx = x - x0, fy = y - y0;
	const auto at = [&](int yy, int xx) { return cv::Vec3d(image.at<cv::Vec3b>(yy, xx)); };
	return (1 - fy) * ((1 - fx) * at(y0, x0) + fx * at(y0, x1)) +
	       fy * ((1 - fx) * at(y1, x0) + fx * at(y1, x1));
}

TEST(CpuRenderer, AffineWarpMatchesInverseSampling)
{
	// An affine map is affine on every triangle, so the interpolated source
	// coordinate at p is exactly the inverse map of p (up to the 1/256 pixel
	// vertex snapping): a watertight mesh gives R(p) = I(M^-1 p) everywhere
	// inside.
	const cv::Size size(120, 90);
	const cv::Mat image = texturedImage(size, 27);
	const cv::Matx23d forward = cv::getRotationMatrix2D(cv::Point2f(60.5f, 44.0f), 7.0, 1.04);
	cv::Matx23d inverse;
	cv::invertAffineTransform(forward, inverse);
	cv::Mat field(size, CV_32FC2);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x) {
			const cv::Vec3d p(x, y, 1.0);
			field.at<cv::Vec2f>(y, x) = cv::Vec2f(float((forward.row(0) * p)(0) - x),
			                                      float((forward.row(1) * p)(0) - y));
		}
	RenderOptions options;
	options.feather = false;
	auto out = renderLayers({ { image, field, 1.0f } }, options);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	int checked = 0;
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x) {
			const cv::Vec3d p(x, y, 1.0);
			const double sx = (inverse.row(0) * p)(0), sy = (inverse.row(1) * p)(0);
			if (sx < 1 || sy < 1 || sx > size.width - 2 || sy > size.height - 2)
				continue;
			const cv::Vec3d expected = bilinear(image, sx, sy);
			const cv::Vec3b got = out->at<cv::Vec3b>(y, x);
			for (int k = 0; k < 3; ++k)
				ASSERT_NEAR(got[k], expected[k], 1.0) << x << "," << y;
			++checked;
		}
	EXPECT_GT(checked, size.area() / 2);
}

TEST(CpuRenderer, DepthTiesKeepTheFirstTriangle)
{
	// Two halves collide with equal speed |D| = 3: in triangle order (row by
	// row, left to right) the left half's triangles come first and keep the
	// overlap [17, 22).
	const cv::Size size(40, 12);
	cv::Mat image(size, CV_8UC3, cv::Scalar(0, 0, 255));
	image(cv::Rect(20, 0, 20, 12)).setTo(cv::Scalar(255, 0, 0));
	cv::Mat field = constantField(size, 3, 0);
	field(cv::Rect(20, 0, 20, 12)).setTo(cv::Scalar(-3, 0));
	RenderOptions options;
	options.feather = false;
	auto out = renderLayers({ { image, field, 1.0f } }, options);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	for (int y = 1; y < 11; ++y) {
		for (int x = 17; x < 22; ++x)
			EXPECT_EQ(out->at<cv::Vec3b>(y, x), cv::Vec3b(0, 0, 255)) << x << "," << y;
		EXPECT_EQ(out->at<cv::Vec3b>(y, 22), cv::Vec3b(255, 0, 0));
	}
}

TEST(CpuRenderer, TinyImages)
{
	for (cv::Size size : { cv::Size(1, 1), cv::Size(5, 1), cv::Size(1, 4), cv::Size(2, 2) }) {
		const cv::Mat a(size, CV_8UC3, cv::Scalar(10, 100, 200));
		const cv::Mat b(size, CV_8UC3, cv::Scalar(210, 0, 50));
		auto out = interpolatePair(a, b, constantField(size, 0, 0),
		                           constantField(size, 0, 0), 0.25f);
		ASSERT_TRUE(out.has_value()) << out.error().message;
		EXPECT_LE(maxAbsDiff(*out, linearBlend(a, b, 0.25)), 1.0) << size;
	}
}

TEST(CpuRenderer, FasterPixelsWinAtFoldOversInOneLayer)
{
	const cv::Size size(90, 60);
	const cv::Scalar fg(250, 10, 240);
	cv::Mat image = texturedImage(size, 8, 0);
	const cv::Rect square(30, 20, 20, 20);
	image(square).setTo(fg);
	cv::Mat field = constantField(size, 0, 0);
	field(square).setTo(cv::Scalar(6, 0));
	RenderOptions options;
	options.feather = false;
	auto out = renderLayers({ WarpLayer { image, field, 1.0f } }, options);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	// The square's vertices land on [36, 55] x [20, 39], over static
	// background; the fill rule leaves the fold line x = 55 to the background.
	for (int y = 21; y < 39; ++y)
		for (int x = 50; x < 55; ++x)
			EXPECT_EQ(out->at<cv::Vec3b>(y, x), cv::Vec3b(250, 10, 240))
			        << x << "," << y;
	// Beyond the fold-over the background is untouched.
	for (int y = 21; y < 39; ++y)
		EXPECT_EQ(out->at<cv::Vec3b>(y, 60), image.at<cv::Vec3b>(y, 60));
}

TEST(CpuRenderer, FasterPixelsWinAtFoldOversBetweenTwoImages)
{
	const cv::Size size(100, 60);
	const cv::Scalar fg(250, 10, 240);
	const MovingShape s = movingShape(size, texturedImage(size, 9, 0), cv::Rect(30, 20, 20, 20),
	                                  { 10, 0 }, fg);
	RenderOptions options;
	options.feather = false;
	const cv::Mat out = interpolateOrDie(s, 0.5f, options);
	ASSERT_FALSE(out.empty());
	// A's square folds over [50, 54), B's over [35, 40).
	for (int y = 22; y < 38; ++y) {
		for (int x : { 35, 37, 39, 50, 52, 53 })
			EXPECT_LE(cv::norm(cv::Vec3d(out.at<cv::Vec3b>(y, x)) -
			                   cv::Vec3d(250, 10, 240)),
			          1.8)
			        << x << "," << y;
	}
}

TEST(CpuRenderer, StretchedRegionsCountWithTheConnectednessFloor)
{
	const cv::Size size(100, 60);
	const cv::Mat background = texturedImage(size, 10, 0);
	const MovingShape s = movingShape(size, background, cv::Rect(30, 20, 20, 20), { 10, 0 },
	                                  { 250, 10, 240 });
	const float alpha = 0.5f;
	// A's square moves by 5 and leaves [30, 35) behind, covered by A's
	// stretched triangles between the columns 29 and 30 (drawn at 29 and 35),
	// whose vertices have connectedness 0.
	const cv::Mat c = connectedness(alpha * s.flowAToB, 2);
	for (int y = 22; y < 38; ++y) {
		EXPECT_EQ(c.at<float>(y, 29), 0.0f);
		EXPECT_EQ(c.at<float>(y, 30), 0.0f);
	}
	// B shows its unmoved background there with connectedness 1, so the
	// output is (f A_s + B) / (1 + f) for the floor f (none, the default, a
	// high one), A_s being A sampled along the stretched triangle: with
	// f = 0, B alone.
	for (float floorC : { 0.0f, RenderOptions {}.minConnectedness, 0.3f }) {
		RenderOptions options;
		options.feather = false;
		options.minConnectedness = floorC;
		const cv::Mat out = interpolateOrDie(s, alpha, options);
		ASSERT_FALSE(out.empty());
		double worst = 0.0;
		for (int y = 22; y < 38; ++y)
			for (int x = 31; x < 35; ++x) {
				// Drawn from 29 to 35, the triangle samples 29 + (x - 29) / 6.
				const cv::Vec3d sampled = bilinear(s.a, 29 + (x - 29) / 6.0, y);
				const cv::Vec3d expected =
				        (floorC * sampled + cv::Vec3d(s.b.at<cv::Vec3b>(y, x))) /
				        (1.0 + floorC);
				worst = std::max(
				        worst,
				        cv::norm(cv::Vec3d(out.at<cv::Vec3b>(y, x)) - expected,
				                 cv::NORM_INF));
			}
		EXPECT_LE(worst, 0.51) << "floor " << floorC;
	}
}

TEST(CpuRenderer, ConnectednessKnownAnswers)
{
	const cv::Size size(40, 30);
	const cv::Mat constant = connectedness(constantField(size, 3.5f, -2.0f), 2);
	ASSERT_EQ(constant.type(), CV_32F);
	EXPECT_EQ(cv::countNonZero(constant != 1.0f), 0);

	// u = x / 4, v = y / 4: div = 0.5, c = 0.75 away from the clamped border.
	cv::Mat field(size, CV_32FC2);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			field.at<cv::Vec2f>(y, x) = cv::Vec2f(0.25f * x, 0.25f * y);
	for (int radius : { 1, 2, 3 }) {
		const cv::Mat c = connectedness(field, radius);
		for (int y = radius; y < size.height - radius; ++y)
			for (int x = radius; x < size.width - radius; ++x)
				ASSERT_NEAR(c.at<float>(y, x), 0.75f, 1e-6f)
				        << radius << ": " << x << "," << y;
	}
	// div = 2 clamps to 0.
	EXPECT_NEAR(connectedness(4.0f * field, 2).at<float>(15, 20), 0.0f, 0.0f);
	EXPECT_TRUE(connectedness(cv::Mat(size, CV_32FC3), 2).empty());
	EXPECT_TRUE(connectedness(field, 0).empty());
}

/// Second differences of the grey image, squared, summed over a mask.
double jaggedness(const cv::Mat &image, const cv::Mat &mask)
{
	cv::Mat grey;
	cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
	grey.convertTo(grey, CV_64F);
	double sum = 0.0;
	for (int y = 1; y + 1 < grey.rows; ++y)
		for (int x = 1; x + 1 < grey.cols; ++x) {
			if (!mask.at<uint8_t>(y, x))
				continue;
			const double c = grey.at<double>(y, x);
			const double dxx =
			        grey.at<double>(y, x - 1) - 2 * c + grey.at<double>(y, x + 1);
			const double dyy =
			        grey.at<double>(y - 1, x) - 2 * c + grey.at<double>(y + 1, x);
			sum += dxx * dxx + dyy * dyy;
		}
	return sum;
}

TEST(CpuRenderer, FeatheringIsLocalAndSmoothsFoldOvers)
{
	const cv::Size size(120, 90);
	const cv::Point centre(45, 45);
	const int radius = 22;
	const cv::Point shift(12, 6);
	const MovingShape s =
	        movingDisk(size, { 30, 60, 90 }, centre, radius, shift, { 220, 200, 40 });
	RenderOptions sharp;
	sharp.feather = false;
	const cv::Mat feathered = interpolateOrDie(s, 0.5f);
	const cv::Mat unfeathered = interpolateOrDie(s, 0.5f, sharp);
	ASSERT_FALSE(feathered.empty() || unfeathered.empty());

	// The motion discontinuity is the disk's boundary as it moves from its
	// position in a to its position in b; pixels more than 2 pixels (plus one
	// for the rasterised circle) from any of those boundaries must not change.
	cv::Mat nearBoundary(size, CV_8U, cv::Scalar(0));
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			for (int k = 0; k <= 20; ++k) {
				const double t = k / 20.0;
				const double d = std::hypot(x - centre.x - t * shift.x,
				                            y - centre.y - t * shift.y);
				if (std::abs(d - radius) <= 3.0)
					nearBoundary.at<uint8_t>(y, x) = 1;
			}
	cv::Mat diff;
	cv::absdiff(feathered, unfeathered, diff);
	cv::Mat changed;
	cv::transform(diff, changed, cv::Matx13f(1, 1, 1));
	changed = changed > 0;
	EXPECT_GT(cv::countNonZero(changed), 20);
	EXPECT_EQ(cv::countNonZero(changed & (nearBoundary == 0)), 0);

	// Jaggedness along the rendered boundary (the disk at its halfway place).
	cv::Mat ring(size, CV_8U, cv::Scalar(0));
	cv::circle(ring, centre + cv::Point(shift.x / 2, shift.y / 2), radius, cv::Scalar(1), 5);
	const double jaggedFeathered = jaggedness(feathered, ring);
	const double jaggedSharp = jaggedness(unfeathered, ring);
	EXPECT_LT(jaggedFeathered, 0.8 * jaggedSharp);
}

TEST(CpuRenderer, ThreeLayerBlends)
{
	const cv::Size size(64, 48);
	const cv::Mat i1 = texturedImage(size, 11);
	const cv::Mat i2 = texturedImage(size, 12);
	const cv::Mat i3 = texturedImage(size, 13);
	const cv::Mat zero = constantField(size, 0, 0);
	auto only1 = renderLayers({ { i1, zero, 1.0f }, { i2, zero, 0.0f }, { i3, zero, 0.0f } });
	ASSERT_TRUE(only1.has_value()) << only1.error().message;
	EXPECT_EQ(maxAbsDiff(*only1, i1), 0.0);

	auto mixed = renderLayers({ { i1, zero, 0.2f }, { i2, zero, 0.3f }, { i3, zero, 0.5f } });
	ASSERT_TRUE(mixed.has_value()) << mixed.error().message;
	cv::Mat expected;
	cv::Mat sum = 0.2 * cv::Mat_<cv::Vec3d>(i1) + 0.3 * cv::Mat_<cv::Vec3d>(i2) +
	              0.5 * cv::Mat_<cv::Vec3d>(i3);
	sum.convertTo(expected, CV_8UC3);
	EXPECT_LE(maxAbsDiff(*mixed, expected), 1.0);
}

TEST(CpuRenderer, UncoveredPixelsFallBackToTheUnwarpedBlend)
{
	const cv::Size size(64, 48);
	const cv::Mat image = texturedImage(size, 14);
	auto out = renderLayers({ { image, constantField(size, 20, 0), 1.0f } });
	ASSERT_TRUE(out.has_value()) << out.error().message;
	// The mesh (with its one-pixel ring) starts at x = 19 after the move.
	EXPECT_EQ(maxAbsDiff((*out)(cv::Rect(0, 0, 19, 48)), image(cv::Rect(0, 0, 19, 48))), 0.0);
	EXPECT_EQ(maxAbsDiff((*out)(cv::Rect(19, 0, 1, 48)), image(cv::Rect(0, 0, 1, 48))), 0.0);
	EXPECT_EQ(maxAbsDiff((*out)(cv::Rect(20, 0, 44, 48)), image(cv::Rect(0, 0, 44, 48))), 0.0);
}

TEST(CpuRenderer, NanFieldEntriesHaveNoMotionAndNoWeight)
{
	const cv::Size size(50, 40);
	const cv::Mat a = texturedImage(size, 15);
	const cv::Mat b = texturedImage(size, 16);
	const float nan = std::numeric_limits<float>::quiet_NaN();
	cv::Mat fab = constantField(size, 4, 2);
	cv::Mat fba = constantField(size, nan, nan);
	fab(cv::Rect(0, 0, 50, 40)).setTo(cv::Scalar(nan, nan));
	// Nothing is usable: every pixel falls back to the un-warped blend.
	auto out = interpolatePair(a, b, fab, fba, 0.3f);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	EXPECT_LE(maxAbsDiff(*out, linearBlend(a, b, 0.3)), 1.0);

	// A NaN-free a->b with a NaN b->a: only A counts, warped by alpha * d.
	auto onlyA = interpolatePair(a, b, constantField(size, 4, 2), fba, 0.5f);
	ASSERT_TRUE(onlyA.has_value());
	auto warpedA = renderLayers({ { a, constantField(size, 2, 1), 1.0f } });
	ASSERT_TRUE(warpedA.has_value());
	const cv::Rect interior(4, 4, 42, 32);
	EXPECT_EQ(maxAbsDiff((*onlyA)(interior), (*warpedA)(interior)), 0.0);
}

TEST(CpuRenderer, RejectsInvalidInput)
{
	const cv::Size size(32, 24);
	const cv::Mat image = texturedImage(size, 17);
	const cv::Mat zero = constantField(size, 0, 0);
	const auto rejected = [](const core::Result<cv::Mat> &r) {
		return !r.has_value() && r.error().code == core::ErrorCode::InvalidArgument &&
		       !r.error().message.empty();
	};
	EXPECT_TRUE(rejected(renderLayers({})));
	EXPECT_TRUE(rejected(renderLayers({ { image, zero, 0.5f }, { image, zero, 0.4f } })));
	EXPECT_TRUE(rejected(renderLayers({ { image, zero, 1.5f }, { image, zero, -0.5f } })));
	cv::Mat nanField = zero.clone();
	nanField.at<cv::Vec2f>(5, 7)[1] = std::numeric_limits<float>::quiet_NaN();
	EXPECT_TRUE(rejected(renderLayers({ { image, nanField, 1.0f } })));
	cv::Mat infField = zero.clone();
	infField.at<cv::Vec2f>(5, 7)[0] = std::numeric_limits<float>::infinity();
	EXPECT_TRUE(rejected(renderLayers({ { image, infField, 1.0f } })));
	const cv::Mat smaller = texturedImage(cv::Size(31, 24), 18);
	EXPECT_TRUE(rejected(renderLayers({ { image, zero, 0.5f }, { smaller, zero, 0.5f } })));
	EXPECT_TRUE(
	        rejected(renderLayers({ { image, constantField(cv::Size(31, 24), 0, 0), 1.0f } })));
	cv::Mat grey;
	cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
	EXPECT_TRUE(rejected(renderLayers({ { grey, zero, 1.0f } })));
	cv::Mat doubleField;
	zero.convertTo(doubleField, CV_64FC2);
	EXPECT_TRUE(rejected(renderLayers({ { image, doubleField, 1.0f } })));
	RenderOptions bad;
	bad.connectednessRadius = 0;
	EXPECT_TRUE(rejected(renderLayers({ { image, zero, 1.0f } }, bad)));
	// Within 1e-4 of 1 is accepted.
	EXPECT_TRUE(renderLayers({ { image, zero, 0.50004f }, { image, zero, 0.5f } }).has_value());

	EXPECT_TRUE(rejected(interpolatePair(image, image, zero, zero, 1.5f)));
	EXPECT_TRUE(rejected(interpolatePair(image, image, zero, zero, -0.1f)));
	EXPECT_TRUE(rejected(interpolatePair(image, image, zero, zero,
	                                     std::numeric_limits<float>::quiet_NaN())));
	EXPECT_TRUE(rejected(interpolatePair(image, smaller, zero, zero, 0.5f)));
	EXPECT_TRUE(rejected(
	        interpolatePair(image, image, constantField(cv::Size(31, 24), 0, 0), zero, 0.5f)));
	EXPECT_TRUE(rejected(interpolatePair(image, image, zero, doubleField, 0.5f)));
	EXPECT_TRUE(rejected(interpolatePair(image, image, zero, zero, 0.5f, bad)));
}

TEST(CpuRenderer, OutputDoesNotDependOnTheThreadCount)
{
	const cv::Size size(320, 200);
	const cv::Mat a = texturedImage(size, 19);
	const cv::Mat b = texturedImage(size, 20);
	const cv::Mat fab = realisticField(size, 21, 6.0f);
	const cv::Mat fba = realisticField(size, 22, 6.0f);
	const int threads = cv::getNumThreads();
	std::vector<cv::Mat> outs;
	for (int n : { 1, 2, 3 }) {
		cv::setNumThreads(n);
		auto out = interpolatePair(a, b, fab, fba, 0.4f);
		ASSERT_TRUE(out.has_value()) << out.error().message;
		outs.push_back(*out);
	}
	cv::setNumThreads(threads);
	EXPECT_EQ(maxAbsDiff(outs[0], outs[1]), 0.0);
	EXPECT_EQ(maxAbsDiff(outs[0], outs[2]), 0.0);
}

// Its speed is measured by bench/render_bench.cpp (960x540 and larger), not
// here: at this size the image spans many row bands and quad segments.
TEST(CpuRenderer, EvenTranslationGivesTheExactHalfwayShiftAt960x540)
{
	const cv::Size size(960, 540);
	const cv::Mat big = texturedImage(cv::Size(990, 560), 23, 40);
	// b(x, y) = a(x - 8, y - 4): halfway, both layers read a(p - (4, 2)) at
	// integer positions, so the blend is that pixel exactly.
	const cv::Mat a = big(cv::Rect(12, 8, 960, 540)).clone();
	const cv::Mat b = big(cv::Rect(4, 4, 960, 540)).clone();
	const cv::Mat fab = constantField(size, 8, 4), fba = constantField(size, -8, -4);
	const int threads = cv::getNumThreads();
	cv::setNumThreads(2);
	auto two = interpolatePair(a, b, fab, fba, 0.5f);
	cv::setNumThreads(1);
	auto one = interpolatePair(a, b, fab, fba, 0.5f);
	cv::setNumThreads(threads);
	ASSERT_TRUE(two.has_value()) << two.error().message;
	ASSERT_TRUE(one.has_value()) << one.error().message;
	const cv::Mat reference = big(cv::Rect(8, 6, 960, 540));
	const cv::Rect interior(16, 16, size.width - 32, size.height - 32);
	EXPECT_EQ(maxAbsDiff((*two)(interior), reference(interior)), 0.0);
	EXPECT_EQ(maxAbsDiff(*one, *two), 0.0);
	// The unshifted blend is a different picture: the test can tell.
	EXPECT_GT(maxAbsDiff(linearBlend(a, b, 0.5)(interior), reference(interior)), 50.0);
}

} // namespace
} // namespace timeslice::effects
