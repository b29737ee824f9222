// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/divergence.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

namespace timeslice::core {
namespace {

/// u = a x, v = b y: divergence a + b everywhere the stencil fits.
cv::Mat linearField(cv::Size size, float a, float b)
{
	cv::Mat f(size, CV_32FC2);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			f.at<cv::Vec2f>(y, x) = cv::Vec2f(a * float(x), b * float(y));
	return f;
}

TEST(Divergence, LinearFieldHasItsTraceInside)
{
	const cv::Mat f = linearField({ 30, 20 }, 0.5f, -0.125f);
	for (int r : { 1, 2, 3 })
		for (int y = r; y < f.rows - r; ++y)
			for (int x = r; x < f.cols - r; ++x)
				ASSERT_FLOAT_EQ(divergenceAt(f, x, y, r), 0.375f)
				        << x << ", " << y << " r " << r;
}

TEST(Divergence, IndicesAreClampedAtTheBorder)
{
	const cv::Mat f = linearField({ 10, 10 }, 1.0f, 0.0f);
	// At x = 0 with r = 2: (u(2) - u(0)) / 4 = 0.5; at x = 9: (u(9) - u(7)) / 4.
	EXPECT_FLOAT_EQ(divergenceAt(f, 0, 5, 2), 0.5f);
	EXPECT_FLOAT_EQ(divergenceAt(f, 9, 5, 2), 0.5f);
	EXPECT_FLOAT_EQ(divergenceAt(f, 1, 5, 2), 0.75f); // (u(3) - u(0)) / 4
	const cv::Mat g = linearField({ 10, 10 }, 0.0f, 2.0f);
	EXPECT_FLOAT_EQ(divergenceAt(g, 4, 0, 1), 1.0f); // (v(1) - v(0)) / 2
}

TEST(Divergence, ConstantFieldHasNone)
{
	const cv::Mat f(12, 9, CV_32FC2, cv::Scalar(3.5, -7.0));
	for (int y = 0; y < f.rows; ++y)
		for (int x = 0; x < f.cols; ++x)
			EXPECT_EQ(divergenceAt(f, x, y, 2), 0.0f);
}

TEST(Divergence, NonFiniteFieldGivesNonFiniteDivergence)
{
	cv::Mat f = linearField({ 10, 10 }, 1.0f, 1.0f);
	f.at<cv::Vec2f>(5, 7) = cv::Vec2f(std::numeric_limits<float>::quiet_NaN(), 0.0f);
	EXPECT_FALSE(std::isfinite(divergenceAt(f, 5, 5, 2))); // reads u(7, 5)
	EXPECT_TRUE(std::isfinite(divergenceAt(f, 5, 2, 2)));
}

TEST(Divergence, AccessorFormGivesTheSameBitsAsTheMatrixForm)
{
	cv::Mat f(17, 23, CV_32FC2);
	cv::randu(f, -20.0, 20.0);
	const auto scaled = [&f](int x, int y) { return f.at<cv::Vec2f>(y, x); };
	for (int y = 0; y < f.rows; ++y)
		for (int x = 0; x < f.cols; ++x) {
			const float a = divergenceAt(f, x, y, 3);
			const float b = divergenceAt(scaled, x, y, f.size(), 3);
			EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
			// And as written out: du / 2r + dv / 2r in float.
			const float du = f.at<cv::Vec2f>(y, std::min(x + 3, 22))[0] -
			                 f.at<cv::Vec2f>(y, std::max(x - 3, 0))[0];
			const float dv = f.at<cv::Vec2f>(std::min(y + 3, 16), x)[1] -
			                 f.at<cv::Vec2f>(std::max(y - 3, 0), x)[1];
			EXPECT_NEAR(a, (du + dv) / 6.0f, 1e-5f);
		}
}

} // namespace
} // namespace timeslice::core
