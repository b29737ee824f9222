// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/confidence.h"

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

} // namespace
} // namespace timeslice::effects
