// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/flanks.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace timeslice::core {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

/// CIE Lab of one BGR colour, as OpenCV converts float images.
cv::Vec3f labOf(cv::Vec3b bgr)
{
	cv::Mat px(1, 1, CV_8UC3, cv::Scalar(bgr[0], bgr[1], bgr[2]));
	px.convertTo(px, CV_32F, 1.0 / 255.0);
	cv::cvtColor(px, px, cv::COLOR_BGR2Lab);
	return px.at<cv::Vec3f>(0, 0);
}

Edglet at(float x, float y, float orientation)
{
	return { cv::Point2f(x, y), 1.0f, orientation };
}

void expectLab(const cv::Mat &row, int first, cv::Vec3f lab, const char *what)
{
	for (int c = 0; c < 3; ++c)
		EXPECT_NEAR(row.at<float>(0, first + c), lab[c], 0.05f) << what << " channel " << c;
}

/// Left half red, right half blue (edge between x = 39 and 40); top half
/// of a second image dark, bottom half light (edge between y = 29 and 30).
const cv::Vec3b kRed(0, 0, 220), kBlue(200, 40, 0), kDark(30, 30, 30), kLight(210, 210, 210);

cv::Mat verticalEdge()
{
	cv::Mat m(60, 80, CV_8UC3, cv::Scalar(kRed[0], kRed[1], kRed[2]));
	m.colRange(40, 80).setTo(cv::Scalar(kBlue[0], kBlue[1], kBlue[2]));
	return m;
}

TEST(Flanks, ReadTheColourAheadOfAndBehindTheNormal)
{
	const cv::Mat image = verticalEdge();
	FlankOptions o; // at 5 px both reads lie well beyond the default blur
	o.offset = 5.0f;
	// Normal +x: ahead is blue, behind is red; normal pointing to -x (the
	// same line, theta = pi - tiny) swaps them.
	auto f = computeFlankColours(image, { at(39.5f, 30.f, 0.0f), at(39.5f, 30.f, kPi - 1e-4f) },
	                             o);
	ASSERT_TRUE(f.has_value()) << f.error().message;
	ASSERT_EQ(f->rows, 2);
	ASSERT_EQ(f->cols, kFlankColumns);
	ASSERT_EQ(f->type(), CV_32F);
	expectLab(f->row(0), 0, labOf(kBlue), "theta 0 ahead");
	expectLab(f->row(0), 3, labOf(kRed), "theta 0 behind");
	expectLab(f->row(1), 0, labOf(kRed), "theta pi ahead");
	expectLab(f->row(1), 3, labOf(kBlue), "theta pi behind");

	// A horizontal edge, normal +y: ahead is the lower (light) half.
	cv::Mat rows(60, 80, CV_8UC3, cv::Scalar(kDark[0], kDark[1], kDark[2]));
	rows.rowRange(30, 60).setTo(cv::Scalar(kLight[0], kLight[1], kLight[2]));
	auto g = computeFlankColours(rows, { at(20.f, 29.5f, kPi / 2) }, o);
	ASSERT_TRUE(g.has_value());
	expectLab(g->row(0), 0, labOf(kLight), "theta pi/2 ahead");
	expectLab(g->row(0), 3, labOf(kDark), "theta pi/2 behind");
}

TEST(Flanks, ReadBilinearlyAndReplicateTheBorder)
{
	// A horizontal ramp: L grows with x, so a read half-way between two
	// pixel centres is the mean of both; beyond the border it is the edge.
	cv::Mat ramp(20, 20, CV_8UC3);
	for (int x = 0; x < 20; ++x)
		ramp.col(x).setTo(cv::Scalar::all(40 + 8 * x));
	FlankOptions o;
	o.sigma = 0.0;
	o.offset = 0.5f;
	auto f = computeFlankColours(ramp, { at(10.f, 10.f, 0.0f), at(0.2f, 5.f, 0.0f) }, o);
	ASSERT_TRUE(f.has_value());
	const float l10 = labOf(cv::Vec3b::all(120))[0], l11 = labOf(cv::Vec3b::all(128))[0];
	const float l9 = labOf(cv::Vec3b::all(112))[0], l0 = labOf(cv::Vec3b::all(40))[0];
	EXPECT_NEAR(f->at<float>(0, 0), 0.5f * (l10 + l11), 0.01f);
	EXPECT_NEAR(f->at<float>(0, 3), 0.5f * (l9 + l10), 0.01f);
	EXPECT_NEAR(f->at<float>(1, 3), l0, 0.01f); // x = -0.3 reads column 0
}

TEST(Flanks, DistancePairsTheFacingFlanks)
{
	const cv::Mat image = verticalEdge();
	FlankOptions o;
	o.offset = 5.0f;
	// The same edge seen with opposite normals, and an edge of the other
	// polarity (the blue half on the left) with the first edglet's normal.
	cv::Mat flipped;
	cv::flip(image, flipped, 1);
	auto f = computeFlankColours(image, { at(39.5f, 30.f, 0.0f), at(39.5f, 30.f, kPi - 1e-4f) },
	                             o);
	auto g = computeFlankColours(flipped, { at(39.5f, 30.f, 0.0f) }, o);
	ASSERT_TRUE(f.has_value() && g.has_value());
	const float *same = f->ptr<float>(0), *reversedNormal = f->ptr<float>(1);
	const float *otherPolarity = g->ptr<float>(0);
	EXPECT_NEAR(flankDistance(same, same, false), 0.0f, 1e-6f);
	EXPECT_NEAR(flankDistance(same, reversedNormal, true), 0.0f, 1e-4f);
	const cv::Vec3f red = labOf(kRed), blue = labOf(kBlue);
	const float apart = static_cast<float>(cv::norm(red - blue)) / 100.0f;
	EXPECT_NEAR(flankDistance(same, otherPolarity, false), apart, 1e-3f);
	EXPECT_NEAR(flankDistance(same, reversedNormal, false), apart, 1e-3f);
	EXPECT_GT(apart, 0.5f);
}

TEST(Flanks, TheCompassLabGivesTheSameColoursAsTheImage)
{
	// Two colour regions, a dark band and noise, so that the blur
	// and the bilinear reads see varied values.
	cv::Mat image = verticalEdge();
	cv::Mat noise(image.size(), CV_8UC3);
	cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(40));
	image += noise;
	image.rowRange(0, 20).setTo(cv::Scalar(kDark[0], kDark[1], kDark[2]));
	auto set = detectEdglets(image, {});
	ASSERT_TRUE(set.has_value());
	ASSERT_GT(set->edglets.size(), 20u);
	const cv::Mat lab = set->response.lab;
	ASSERT_EQ(lab.type(), CV_32FC3);
	ASSERT_EQ(lab.size(), image.size());
	const cv::Mat before = lab.clone();

	auto fromImage = computeFlankColours(image, set->edglets, {});
	auto fromLab = computeFlankColours(lab, set->edglets, {});
	ASSERT_TRUE(fromImage.has_value());
	ASSERT_TRUE(fromLab.has_value());
	EXPECT_EQ(cv::norm(*fromImage, *fromLab, cv::NORM_INF), 0.0);
	EXPECT_EQ(cv::norm(lab, before, cv::NORM_INF), 0.0) << "the caller's Lab was changed";
	// The Lab really is the image's: its top rows are the dark grey.
	const cv::Vec3f dark = labOf(kDark);
	for (int c = 0; c < 3; ++c)
		EXPECT_NEAR(lab.at<cv::Vec3f>(5, 5)[c], dark[c], 1e-3f) << "channel " << c;
}

TEST(Flanks, BadInputIsRejected)
{
	const cv::Mat image = verticalEdge();
	const std::vector<Edglet> one = { at(10.f, 10.f, 0.f) };
	auto expectInvalid = [](const Result<cv::Mat> &r, const char *what) {
		ASSERT_FALSE(r.has_value()) << what;
		EXPECT_EQ(r.error().code, ErrorCode::InvalidArgument) << what;
		EXPECT_NE(r.error().message.find("computeFlankColours"), std::string::npos) << what;
	};
	expectInvalid(computeFlankColours(cv::Mat(), one, {}), "empty image");
	cv::Mat grey;
	cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
	expectInvalid(computeFlankColours(grey, one, {}), "grey image");
	cv::Mat lab16;
	image.convertTo(lab16, CV_16UC3);
	expectInvalid(computeFlankColours(lab16, one, {}), "16-bit image");
	const float nan = std::numeric_limits<float>::quiet_NaN();
	expectInvalid(computeFlankColours(image, { at(nan, 1.f, 0.f) }, {}), "NaN position");
	expectInvalid(computeFlankColours(image, { at(1.f, 1.f, nan) }, {}), "NaN orientation");
	FlankOptions o;
	o.offset = 0.0f;
	EXPECT_FALSE(o.validate().ok());
	expectInvalid(computeFlankColours(image, one, o), "offset 0");
	o = {};
	o.sigma = -1.0;
	EXPECT_FALSE(o.validate().ok());
	expectInvalid(computeFlankColours(image, one, o), "negative sigma");
	EXPECT_TRUE(FlankOptions {}.validate().ok());

	auto none = computeFlankColours(image, {}, {});
	ASSERT_TRUE(none.has_value());
	EXPECT_EQ(none->rows, 0);
}

} // namespace
} // namespace timeslice::core
