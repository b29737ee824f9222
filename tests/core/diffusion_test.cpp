// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/diffusion.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "test_support.h"

namespace timeslice::core {
namespace {

using test::constantField;
using test::texturedImage;

double maxAbsDiff(const cv::Mat &a, const cv::Mat &b, const cv::Mat &mask = cv::Mat())
{
	return cv::norm(a, b, cv::NORM_INF, mask);
}

TEST(Diffusion, ConstantFieldStaysConstant)
{
	const cv::Size size(97, 61);
	const cv::Mat flow = constantField(size, 2.5f, -1.25f);
	auto out = diffuseField(flow, texturedImage(size, 3), cv::Mat(), cv::Mat(),
	                        DiffusionOptions {});
	ASSERT_TRUE(out) << out.error().message;
	ASSERT_EQ(out->type(), CV_32FC2);
	EXPECT_EQ(maxAbsDiff(*out, flow), 0.0);
}

/// A field that jumps from (0, 0) to (10, 0) at column size.width / 2.
cv::Mat stepField(cv::Size size)
{
	cv::Mat flow = constantField(size, 0.0f, 0.0f);
	flow.colRange(size.width / 2, size.width).setTo(cv::Scalar(10.0, 0.0));
	return flow;
}

TEST(Diffusion, StepAtImageEdgeIsKeptStepInFlatRegionIsSmoothed)
{
	const cv::Size size(80, 40);
	const int edge = size.width / 2;
	const cv::Mat flow = stepField(size);

	cv::Mat twoTone(size, CV_8UC1, cv::Scalar(50));
	twoTone.colRange(edge, size.width).setTo(200);
	auto kept = diffuseField(flow, twoTone, cv::Mat(), cv::Mat(), DiffusionOptions {});
	ASSERT_TRUE(kept) << kept.error().message;

	const cv::Mat flat(size, CV_8UC1, cv::Scalar(128));
	auto smoothed = diffuseField(flow, flat, cv::Mat(), cv::Mat(), DiffusionOptions {});
	ASSERT_TRUE(smoothed) << smoothed.error().message;

	for (int y = 0; y < size.height; ++y) {
		const cv::Vec2f kl = kept->at<cv::Vec2f>(y, edge - 1);
		const cv::Vec2f kr = kept->at<cv::Vec2f>(y, edge);
		// Across the image edge the field keeps its 10 px step to within 5%.
		EXPECT_NEAR(kl[0], 0.0f, 0.5f) << y;
		EXPECT_NEAR(kr[0], 10.0f, 0.5f) << y;
		EXPECT_NEAR(kl[1], 0.0f, 1e-6f) << y;
		// In a flat region the same step diffuses into a ramp.
		const cv::Vec2f sl = smoothed->at<cv::Vec2f>(y, edge - 1);
		const cv::Vec2f sr = smoothed->at<cv::Vec2f>(y, edge);
		EXPECT_LT(sr[0] - sl[0], 1.5f) << y;
		EXPECT_GT(sl[0], 3.0f) << y;
		EXPECT_LT(sr[0], 7.0f) << y;
	}
}

TEST(Diffusion, FixedPixelsKeepExactValues)
{
	const cv::Size size(64, 48);
	cv::Mat flow(size, CV_32FC2);
	cv::RNG rng(9);
	rng.fill(flow, cv::RNG::UNIFORM, cv::Scalar::all(-4.0), cv::Scalar::all(4.0));
	cv::Mat fixed(size, CV_8UC1);
	rng.fill(fixed, cv::RNG::UNIFORM, 0, 10);
	fixed = fixed == 0;
	ASSERT_GT(cv::countNonZero(fixed), 100);
	auto out =
	        diffuseField(flow, texturedImage(size, 4), fixed, cv::Mat(), DiffusionOptions {});
	ASSERT_TRUE(out) << out.error().message;
	EXPECT_EQ(maxAbsDiff(*out, flow, fixed), 0.0);
	EXPECT_GT(maxAbsDiff(*out, flow, fixed == 0), 0.5);
}

TEST(Diffusion, HoleInConstantFieldIsFilledWithTheConstant)
{
	const cv::Size size(120, 90);
	cv::Mat flow = constantField(size, 3.0f, -2.0f);
	const cv::Rect hole(30, 20, 50, 40);
	cv::Mat known(size, CV_8UC1, cv::Scalar(255));
	known(hole).setTo(0);
	flow(hole).setTo(cv::Scalar(100.0, 100.0)); // Garbage under known == 0.
	const cv::Mat expected = constantField(size, 3.0f, -2.0f);
	const cv::Mat image = texturedImage(size, 5);

	auto out = diffuseField(flow, image, cv::Mat(), known, DiffusionOptions {});
	ASSERT_TRUE(out) << out.error().message;
	EXPECT_LT(maxAbsDiff(*out, expected), 1e-4);

	// NaN marks unknown pixels just as known == 0 does.
	cv::Mat nanFlow = expected.clone();
	nanFlow(hole).setTo(cv::Scalar::all(std::numeric_limits<double>::quiet_NaN()));
	auto fromNan = diffuseField(nanFlow, image, cv::Mat(), cv::Mat(), DiffusionOptions {});
	ASSERT_TRUE(fromNan) << fromNan.error().message;
	EXPECT_LT(maxAbsDiff(*fromNan, expected), 1e-4);

	DiffusionOptions single;
	single.levels = 1;
	auto oneLevel = diffuseField(flow, image, cv::Mat(), known, single);
	ASSERT_TRUE(oneLevel) << oneLevel.error().message;
	EXPECT_LT(maxAbsDiff(*oneLevel, expected), 1e-4);
}

TEST(Diffusion, UnknownMiddleOfARampIsFilledLinearly)
{
	const cv::Size size(200, 40);
	const cv::Range hole(70, 130);
	cv::Mat flow(size, CV_32FC2);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			flow.at<cv::Vec2f>(y, x) = cv::Vec2f(0.05f * x, -0.02f * x);
	const cv::Mat truth = flow.clone();
	cv::Mat known(size, CV_8UC1, cv::Scalar(255));
	known.colRange(hole).setTo(0);
	flow.colRange(hole).setTo(cv::Scalar::all(0.0));
	const cv::Mat flat(size, CV_8UC1, cv::Scalar(90));
	auto out = diffuseField(flow, flat, cv::Mat(), known, DiffusionOptions {});
	ASSERT_TRUE(out) << out.error().message;
	// The ramp rises by 3 px across the hole; a nearest-value fill would be
	// 1.5 px off in the middle.
	const double error = maxAbsDiff(*out, truth);
	EXPECT_LT(error, 0.3);
	// Without the pyramid the same iterations leave the hole far from linear.
	DiffusionOptions single;
	single.levels = 1;
	auto flatFill = diffuseField(flow, flat, cv::Mat(), known, single);
	ASSERT_TRUE(flatFill) << flatFill.error().message;
	EXPECT_GT(maxAbsDiff(*flatFill, truth), 2.0 * error);
}

TEST(Diffusion, NothingKnownGivesZeros)
{
	const cv::Size size(20, 10);
	const cv::Mat known = cv::Mat::zeros(size, CV_8UC1);
	auto out = diffuseField(constantField(size, 1.0f, 1.0f), texturedImage(size, 1), cv::Mat(),
	                        known, DiffusionOptions {});
	ASSERT_TRUE(out) << out.error().message;
	EXPECT_EQ(cv::norm(*out, cv::NORM_INF), 0.0);
}

TEST(Diffusion, RejectsMismatchedInputs)
{
	const cv::Size size(32, 24);
	const cv::Mat flow = constantField(size, 1.0f, 0.0f);
	const cv::Mat image = texturedImage(size, 2);
	const DiffusionOptions options;
	auto expectInvalid = [](const Result<cv::Mat> &r) {
		ASSERT_FALSE(r);
		EXPECT_EQ(r.error().code, ErrorCode::InvalidArgument);
		EXPECT_FALSE(r.error().message.empty());
	};
	expectInvalid(diffuseField(flow, texturedImage(cv::Size(31, 24), 2), cv::Mat(), cv::Mat(),
	                           options));
	expectInvalid(diffuseField(flow, image, cv::Mat::zeros(cv::Size(32, 23), CV_8UC1),
	                           cv::Mat(), options));
	expectInvalid(diffuseField(flow, image, cv::Mat(), cv::Mat::zeros(size, CV_32F), options));
	expectInvalid(diffuseField(cv::Mat(size, CV_32FC1, cv::Scalar(0)), image, cv::Mat(),
	                           cv::Mat(), options));
	expectInvalid(diffuseField(cv::Mat(), image, cv::Mat(), cv::Mat(), options));
	cv::Mat floatImage;
	image.convertTo(floatImage, CV_32FC3);
	expectInvalid(diffuseField(flow, floatImage, cv::Mat(), cv::Mat(), options));
	DiffusionOptions bad;
	bad.timeStep = 0.3;
	expectInvalid(diffuseField(flow, image, cv::Mat(), cv::Mat(), bad));
}

TEST(Diffusion, OptionsValidate)
{
	DiffusionOptions ok;
	EXPECT_EQ(ok.validate().validity, Validity::Valid);
	for (auto breakIt : std::vector<void (*)(DiffusionOptions &)> {
	             [](DiffusionOptions &o) { o.iterations = -1; },
	             [](DiffusionOptions &o) { o.timeStep = 0.0; },
	             [](DiffusionOptions &o) { o.timeStep = 0.26; },
	             [](DiffusionOptions &o) { o.kappaField = 0.0; },
	             [](DiffusionOptions &o) { o.kappaImage = -1.0; },
	             [](DiffusionOptions &o) { o.levels = 0; },
	             [](DiffusionOptions &o) { o.levels = 9; } }) {
		DiffusionOptions o;
		breakIt(o);
		const Validation v = o.validate();
		EXPECT_EQ(v.validity, Validity::Invalid);
		EXPECT_FALSE(v.message.empty());
	}
	DiffusionOptions zero;
	zero.iterations = 0;
	EXPECT_TRUE(zero.validate().ok());
}

TEST(Diffusion, DeterministicAcrossThreadCounts)
{
	const cv::Size size(321, 203);
	cv::Mat flow(size, CV_32FC2);
	cv::RNG rng(12);
	rng.fill(flow, cv::RNG::UNIFORM, cv::Scalar::all(-6.0), cv::Scalar::all(6.0));
	cv::GaussianBlur(flow, flow, cv::Size(0, 0), 4.0);
	cv::Mat known(size, CV_8UC1, cv::Scalar(255));
	cv::circle(known, cv::Point(100, 80), 40, cv::Scalar(0), cv::FILLED);
	cv::rectangle(known, cv::Rect(200, 20, 90, 160), cv::Scalar(0), cv::FILLED);
	cv::Mat fixed(size, CV_8UC1);
	rng.fill(fixed, cv::RNG::UNIFORM, 0, 20);
	fixed = fixed == 0;
	const cv::Mat image = texturedImage(size, 8);
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	auto one = diffuseField(flow, image, fixed, known, DiffusionOptions {});
	cv::setNumThreads(2);
	auto two = diffuseField(flow, image, fixed, known, DiffusionOptions {});
	cv::setNumThreads(threads);
	ASSERT_TRUE(one && two);
	ASSERT_EQ(one->size(), size);
	EXPECT_EQ(cv::norm(*one, *two, cv::NORM_INF), 0.0);
	EXPECT_GT(cv::norm(*one, flow, cv::NORM_INF), 0.0);
	EXPECT_EQ(cv::countNonZero(one->reshape(1) != one->reshape(1)), 0); // No NaN left.
}

} // namespace
} // namespace timeslice::core
