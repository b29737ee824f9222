// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/bilinear.h"

#include <cstring>
#include <random>

#include <gtest/gtest.h>

namespace timeslice::core {
namespace {

/// A CV_32F image of the plane f(x, y) = a + b x + c y, which bilinear
/// interpolation reproduces exactly (up to rounding) between pixel centres.
cv::Mat plane(cv::Size size, float a, float b, float c)
{
	cv::Mat m(size, CV_32F);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			m.at<float>(y, x) =
			        a + b * static_cast<float>(x) + c * static_cast<float>(y);
	return m;
}

TEST(Bilinear, TapOfAnInteriorPointIsItsPixelAndFraction)
{
	const BilinearTap tap = bilinearTap({ 10, 8 }, 3.25f, 5.75f);
	EXPECT_EQ(tap.x0, 3);
	EXPECT_EQ(tap.x1, 4);
	EXPECT_EQ(tap.y0, 5);
	EXPECT_EQ(tap.y1, 6);
	EXPECT_FLOAT_EQ(tap.fx, 0.25f);
	EXPECT_FLOAT_EQ(tap.fy, 0.75f);
}

TEST(Bilinear, TapClampsToTheFrameAndReplicatesTheLastPixel)
{
	const cv::Size size(10, 8);
	BilinearTap tap = bilinearTap(size, -3.0f, 20.0f);
	EXPECT_EQ(tap.x0, 0);
	EXPECT_EQ(tap.y0, 7);
	EXPECT_EQ(tap.y1, 7); // the last row has no row below
	EXPECT_EQ(tap.fx, 0.0f);
	EXPECT_EQ(tap.fy, 0.0f);
	tap = bilinearTap(size, 9.0f, 0.5f);
	EXPECT_EQ(tap.x0, 9);
	EXPECT_EQ(tap.x1, 9);
	EXPECT_EQ(tap.fx, 0.0f);
}

TEST(Bilinear, PixelCentresReadTheirPixelExactly)
{
	cv::Mat image(6, 7, CV_32F);
	cv::randu(image, -50.0, 50.0);
	for (int y = 0; y < image.rows; ++y)
		for (int x = 0; x < image.cols; ++x)
			EXPECT_EQ(sampleBilinear<float>(image, float(x), float(y)),
			          image.at<float>(y, x));
}

TEST(Bilinear, ReproducesAPlaneBetweenCentres)
{
	const cv::Mat image = plane({ 40, 30 }, 3.0f, 0.5f, -1.25f);
	std::mt19937 rng(7);
	std::uniform_real_distribution<float> ux(0.0f, 39.0f), uy(0.0f, 29.0f);
	for (int i = 0; i < 500; ++i) {
		const float x = ux(rng), y = uy(rng);
		EXPECT_NEAR(sampleBilinear<float>(image, x, y), 3.0f + 0.5f * x - 1.25f * y, 1e-4f)
		        << "at (" << x << ", " << y << ")";
	}
}

TEST(Bilinear, OutsideTheFrameReadsTheNearestBorderPoint)
{
	const cv::Mat image = plane({ 20, 10 }, 1.0f, 2.0f, 3.0f);
	EXPECT_FLOAT_EQ(sampleBilinear<float>(image, -5.0f, 4.5f),
	                sampleBilinear<float>(image, 0.0f, 4.5f));
	EXPECT_FLOAT_EQ(sampleBilinear<float>(image, 30.0f, -2.0f), image.at<float>(0, 19));
	EXPECT_FLOAT_EQ(sampleBilinear<float>(image, 19.0f, 9.0f), image.at<float>(9, 19));
}

TEST(Bilinear, ThreeChannelReadsEqualTheirChannelsReadAlone)
{
	cv::Mat bytes(12, 9, CV_8UC3);
	cv::randu(bytes, 0, 256);
	cv::Mat floats;
	bytes.convertTo(floats, CV_32F);
	std::vector<cv::Mat> channels;
	cv::split(floats, channels);
	std::mt19937 rng(3);
	std::uniform_real_distribution<float> ux(-1.0f, 10.0f), uy(-1.0f, 13.0f);
	for (int i = 0; i < 300; ++i) {
		const float x = ux(rng), y = uy(rng);
		const cv::Vec3f fromBytes = sampleBilinear<cv::Vec3b>(bytes, x, y);
		const cv::Vec3f fromFloats = sampleBilinear<cv::Vec3f>(floats, x, y);
		for (int c = 0; c < 3; ++c) {
			const float alone = sampleBilinear<float>(channels[c], x, y);
			// The same operations in the same order: the same bits.
			EXPECT_EQ(std::memcmp(&fromBytes[c], &alone, sizeof(float)), 0)
			        << x << ", " << y;
			EXPECT_EQ(std::memcmp(&fromFloats[c], &alone, sizeof(float)), 0)
			        << x << ", " << y;
		}
	}
}

TEST(Bilinear, FieldReadsEqualTheirComponentsReadAlone)
{
	cv::Mat field(7, 11, CV_32FC2);
	cv::randu(field, -20.0f, 20.0f);
	std::vector<cv::Mat> components;
	cv::split(field, components);
	std::mt19937 rng(5);
	std::uniform_real_distribution<float> ux(-2.0f, 12.0f), uy(-2.0f, 8.0f);
	for (int i = 0; i < 300; ++i) {
		const float x = ux(rng), y = uy(rng);
		const cv::Vec2f v = sampleBilinear<cv::Vec2f>(field, x, y);
		for (int c = 0; c < 2; ++c) {
			const float alone = sampleBilinear<float>(components[c], x, y);
			EXPECT_EQ(std::memcmp(&v[c], &alone, sizeof(float)), 0) << x << ", " << y;
		}
	}
}

TEST(Bilinear, OneTapServesSeveralImagesOfOneSize)
{
	const cv::Mat a = plane({ 16, 16 }, 0.0f, 1.0f, 0.0f);
	const cv::Mat b = plane({ 16, 16 }, 0.0f, 0.0f, 1.0f);
	const BilinearTap tap = bilinearTap(a.size(), 4.5f, 7.25f);
	EXPECT_FLOAT_EQ(sampleBilinear<float>(a, tap), 4.5f);
	EXPECT_FLOAT_EQ(sampleBilinear<float>(b, tap), 7.25f);
}

} // namespace
} // namespace timeslice::core
