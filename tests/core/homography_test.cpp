// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/homography.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace timeslice::core {
namespace {

TEST(Homography, IdentityAndTranslationAreExact)
{
	const cv::Point2d p(12.5, -3.25);
	EXPECT_EQ(applyHomography(cv::Matx33d::eye(), p), p);
	const cv::Matx33d shift(1, 0, 4.0, 0, 1, -2.5, 0, 0, 1);
	EXPECT_EQ(applyHomography(shift, p), cv::Point2d(16.5, -5.75));
}

TEST(Homography, ProjectiveMapDividesByW)
{
	// (x, y, w) = (2x + 1, y + 3, 0.5 x + 1): at (2, 4), (5, 7, 2).
	const cv::Matx33d h(2, 0, 1, 0, 1, 3, 0.5, 0, 1);
	const cv::Point2d q = applyHomography(h, { 2.0, 4.0 });
	EXPECT_DOUBLE_EQ(q.x, 2.5);
	EXPECT_DOUBLE_EQ(q.y, 3.5);
}

TEST(Homography, AgreesWithOpenCvPerspectiveTransform)
{
	const cv::Matx33d h(1.02, 0.03, 5.0, -0.01, 0.97, -3.0, 1e-4, -2e-4, 1.0);
	std::mt19937 rng(11);
	std::uniform_real_distribution<double> u(0.0, 640.0);
	std::vector<cv::Point2d> points(200), expected;
	for (cv::Point2d &p : points)
		p = { u(rng), u(rng) };
	cv::perspectiveTransform(points, expected, cv::Mat(h));
	for (std::size_t i = 0; i < points.size(); ++i) {
		const cv::Point2d q = applyHomography(h, points[i]);
		EXPECT_NEAR(q.x, expected[i].x, 1e-9);
		EXPECT_NEAR(q.y, expected[i].y, 1e-9);
	}
}

TEST(Homography, PointOnTheLineSentToInfinityHasNoFiniteImage)
{
	// w = x - 10: zero on the line x = 10.
	const cv::Matx33d h(1, 0, 0, 0, 1, 0, 1, 0, -10);
	const cv::Point2d onLine = applyHomography(h, { 10.0, 3.0 });
	EXPECT_TRUE(std::isnan(onLine.x));
	EXPECT_TRUE(std::isnan(onLine.y));
	// Within kHomographyMinW of it: still none, not a huge finite value.
	const cv::Point2d near = applyHomography(h, { 10.0 + 1e-13, 3.0 });
	EXPECT_TRUE(std::isnan(near.x));
	// Just past the threshold the image is finite (and large).
	const cv::Point2d past = applyHomography(h, { 10.0 + 1e-6, 3.0 });
	EXPECT_TRUE(std::isfinite(past.x));
	EXPECT_GT(past.x, 1e6);
}

TEST(Homography, NonFiniteInputGivesNaN)
{
	const cv::Matx33d h(1, 0, 0, 0, 1, 0, 0, 0, 1);
	EXPECT_TRUE(std::isnan(applyHomography(h, { std::nan(""), 1.0 }).x));
}

} // namespace
} // namespace timeslice::core
