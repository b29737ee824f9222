// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/confidence.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace timeslice::effects {
namespace {

TEST(Confidence, ValidIsOneAndInvalidIsTheInvalidConfidence)
{
	cv::Mat mask(2, 3, CV_8UC1, cv::Scalar(255));
	mask.at<uint8_t>(0, 1) = 0;
	mask.at<uint8_t>(1, 2) = 0;
	const cv::Mat c = confidenceFromValidity(mask, 0.25f);
	ASSERT_EQ(c.type(), CV_32FC1);
	ASSERT_EQ(c.size(), mask.size());
	for (int y = 0; y < 2; ++y)
		for (int x = 0; x < 3; ++x)
			EXPECT_FLOAT_EQ(c.at<float>(y, x), mask.at<uint8_t>(y, x) ? 1.0f : 0.25f)
			        << x << ", " << y;
}

TEST(Confidence, IntermediateMaskValuesAreLinear)
{
	const cv::Mat mask(1, 1, CV_8UC1, cv::Scalar(102)); // 0.4 of the way
	EXPECT_NEAR(confidenceFromValidity(mask, 0.5f).at<float>(0, 0), 0.5f + 0.5f * 0.4f, 1e-6f);
	EXPECT_NEAR(confidenceFromValidity(mask, 0.0f).at<float>(0, 0), 0.4f, 1e-6f);
}

TEST(Confidence, EmptyMaskGivesEmptyConfidence)
{
	EXPECT_TRUE(confidenceFromValidity(cv::Mat(), 0.25f).empty());
}

TEST(Confidence, ARenderableFieldHasNoNonFiniteVectorAndNoConfidenceThere)
{
	cv::Mat flow(2, 3, CV_32FC2, cv::Scalar(1.5f, -2.0f));
	const float nan = std::numeric_limits<float>::quiet_NaN();
	const float inf = std::numeric_limits<float>::infinity();
	flow.at<cv::Vec2f>(0, 0) = cv::Vec2f(nan, 1.0f);
	flow.at<cv::Vec2f>(1, 2) = cv::Vec2f(2.0f, inf);
	cv::Mat mask(2, 3, CV_8UC1, cv::Scalar(255));
	mask.at<uint8_t>(0, 1) = 0;
	for (const bool withMask : { true, false }) {
		const RenderableField r = renderableField(flow, withMask ? mask : cv::Mat(), 0.25f);
		ASSERT_EQ(r.field.type(), CV_32FC2);
		ASSERT_EQ(r.confidence.type(), CV_32FC1);
		for (int y = 0; y < 2; ++y)
			for (int x = 0; x < 3; ++x) {
				const bool bad = (x == 0 && y == 0) || (x == 2 && y == 1);
				const cv::Vec2f f = r.field.at<cv::Vec2f>(y, x);
				EXPECT_EQ(f, bad ? cv::Vec2f(0.0f, 0.0f) : cv::Vec2f(1.5f, -2.0f));
				const float expected =
				        bad ? 0.0f : (withMask && x == 1 && y == 0 ? 0.25f : 1.0f);
				EXPECT_FLOAT_EQ(r.confidence.at<float>(y, x), expected)
				        << x << ", " << y;
			}
	}
	// The input is not changed.
	EXPECT_TRUE(std::isnan(flow.at<cv::Vec2f>(0, 0)[0]));
}

} // namespace
} // namespace timeslice::effects
