// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/edglets.h"

#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "test_support.h"

namespace timeslice::core {
namespace {

const cv::Vec3b kColourA(70, 90, 110);
const cv::Vec3b kColourB(95, 120, 160);

cv::Vec3d labOf(const cv::Vec3b &bgr)
{
	cv::Mat px(1, 1, CV_32FC3, cv::Scalar(bgr[0] / 255.0, bgr[1] / 255.0, bgr[2] / 255.0));
	cv::Mat lab;
	cv::cvtColor(px, lab, cv::COLOR_BGR2Lab);
	return cv::Vec3d(lab.at<cv::Vec3f>(0, 0));
}

double groundDistance(const cv::Vec3d &a, const cv::Vec3d &b, double gamma)
{
	return 1.0 - std::exp(-cv::norm(a - b) / gamma);
}

/// Two-colour image: colour B where inside(x, y), A elsewhere.
template <typename Inside> cv::Mat twoColourImage(cv::Size size, Inside inside)
{
	cv::Mat image(size, CV_8UC3);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			image.at<cv::Vec3b>(y, x) = inside(x, y) ? kColourB : kColourA;
	return image;
}

/// Angular difference of two normals, modulo pi.
double normalDifference(double a, double b)
{
	double d = std::fmod(std::abs(a - b), std::numbers::pi);
	return std::min(d, std::numbers::pi - d);
}

EdgletOptions smallOptions()
{
	EdgletOptions options;
	options.minEdglets = 10;
	options.targetEdglets = 5000;
	options.maxEdglets = 10000;
	return options;
}

// Fraction of a half-disc's Gaussian mass beyond the centre column (x > 0.5)
// for a pixel next to a step edge: 2 (1 - Phi(0.5 / sigma)).
double expectedStepFraction(double sigma)
{
	return std::erfc(0.5 / sigma / std::numbers::sqrt2);
}

TEST(Edglets, VerticalStepEdgeGivesBoundaryColumnAndZeroOrientation)
{
	const int edge = 40; // columns < 40 are A, >= 40 are B
	const cv::Mat image =
	        twoColourImage(cv::Size(80, 60), [&](int x, int) { return x >= edge; });
	const EdgletOptions options = smallOptions();
	const auto result = detectEdglets(image, options);
	ASSERT_TRUE(result.has_value()) << result.error().message;
	const double d =
	        groundDistance(labOf(kColourA), labOf(kColourB), options.groundDistanceScale);
	ASSERT_GT(d, 0.3);
	ASSERT_LT(d, 0.9);
	const double expected = d * expectedStepFraction(options.sigma);
	int interior = 0;
	for (const Edglet &e : result->edglets) {
		EXPECT_TRUE(e.position.x == edge - 1 || e.position.x == edge) << e.position;
		if (e.position.y < 10 || e.position.y > 50)
			continue;
		++interior;
		EXPECT_LT(normalDifference(e.orientation, 0.0), 2.0 * std::numbers::pi / 180.0);
		EXPECT_NEAR(e.strength, expected, 0.02);
	}
	EXPECT_GE(interior, 40);
	// One edglet per row: NMS keeps a single pixel of the two equal ones.
	EXPECT_EQ(result->edglets.size(), 60u);
}

TEST(Edglets, HorizontalStepEdgeGivesHalfPiOrientation)
{
	const int edge = 30;
	const cv::Mat image =
	        twoColourImage(cv::Size(80, 60), [&](int, int y) { return y >= edge; });
	const EdgletOptions options = smallOptions();
	const auto result = detectEdglets(image, options);
	ASSERT_TRUE(result.has_value()) << result.error().message;
	const double d =
	        groundDistance(labOf(kColourA), labOf(kColourB), options.groundDistanceScale);
	int interior = 0;
	for (const Edglet &e : result->edglets) {
		EXPECT_TRUE(e.position.y == edge - 1 || e.position.y == edge) << e.position;
		if (e.position.x < 10 || e.position.x > 70)
			continue;
		++interior;
		EXPECT_LT(normalDifference(e.orientation, std::numbers::pi / 2.0),
		          2.0 * std::numbers::pi / 180.0);
		EXPECT_NEAR(e.strength, d * expectedStepFraction(options.sigma), 0.02);
	}
	EXPECT_GE(interior, 50);
}

TEST(Edglets, DiagonalEdgeGivesQuarterPiOrientation)
{
	// Boundary x + y = 70: normal (1, 1) / sqrt(2), i.e. pi / 4 with y down.
	const cv::Mat image =
	        twoColourImage(cv::Size(80, 80), [](int x, int y) { return x + y >= 70; });
	const auto result = detectEdglets(image, smallOptions());
	ASSERT_TRUE(result.has_value()) << result.error().message;
	int interior = 0;
	for (const Edglet &e : result->edglets) {
		const float sum = e.position.x + e.position.y;
		EXPECT_GE(sum, 68.0f) << e.position;
		EXPECT_LE(sum, 71.0f) << e.position;
		if (e.position.x < 15 || e.position.y < 15)
			continue;
		++interior;
		EXPECT_LT(normalDifference(e.orientation, std::numbers::pi / 4.0),
		          3.0 * std::numbers::pi / 180.0);
	}
	EXPECT_GE(interior, 30);
}

TEST(Edglets, UniformImageHasNoEdglets)
{
	const cv::Mat image(50, 70, CV_8UC3, cv::Scalar(30, 140, 200));
	const auto result = detectEdglets(image, EdgletOptions {});
	ASSERT_TRUE(result.has_value()) << result.error().message;
	EXPECT_TRUE(result->edglets.empty());
	EXPECT_EQ(cv::countNonZero(result->response.strength), 0);
	EXPECT_FLOAT_EQ(result->threshold, static_cast<float>(EdgletOptions {}.minStrength));
}

TEST(Edglets, TexturedImageCountWithinBounds)
{
	const cv::Mat image = test::texturedImage(cv::Size(640, 480), 7);
	const EdgletOptions options;
	const auto result = detectEdglets(image, options);
	ASSERT_TRUE(result.has_value()) << result.error().message;
	const auto n = static_cast<int>(result->edglets.size());
	EXPECT_GE(n, options.minEdglets);
	EXPECT_LE(n, options.maxEdglets);
	EXPECT_GE(result->threshold, options.minStrength);
	for (size_t i = 0; i < result->edglets.size(); ++i) {
		const Edglet &e = result->edglets[i];
		EXPECT_GE(e.strength, result->threshold);
		EXPECT_LE(e.strength, 1.0f);
		EXPECT_GE(e.orientation, 0.0f);
		EXPECT_LT(e.orientation, std::numbers::pi_v<float>);
		EXPECT_EQ(e.strength, result->response.strength.at<float>(e.position));
		if (i > 0) {
			const cv::Point2f &p = result->edglets[i - 1].position;
			EXPECT_TRUE(p.y < e.position.y ||
			            (p.y == e.position.y && p.x < e.position.x));
		}
	}
}

TEST(Edglets, TargetCountKeepsTheStrongest)
{
	const cv::Mat image = test::texturedImage(cv::Size(320, 240), 3);
	EdgletOptions options;
	options.minEdglets = 100;
	options.targetEdglets = 500;
	options.maxEdglets = 1000;
	const auto result = detectEdglets(image, options);
	ASSERT_TRUE(result.has_value()) << result.error().message;
	ASSERT_EQ(result->edglets.size(), 500u);
	EXPECT_GT(result->threshold, options.minStrength);
	float weakest = 1.0f;
	for (const Edglet &e : result->edglets)
		weakest = std::min(weakest, e.strength);
	EXPECT_EQ(weakest, result->threshold);
}

TEST(Edglets, IndependentOfThreadCount)
{
	const cv::Mat image = test::texturedImage(cv::Size(320, 240), 11);
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	const auto one = detectEdglets(image, EdgletOptions {});
	cv::setNumThreads(2);
	const auto two = detectEdglets(image, EdgletOptions {});
	cv::setNumThreads(threads);
	ASSERT_TRUE(one.has_value() && two.has_value());
	EXPECT_EQ(cv::norm(one->response.strength, two->response.strength, cv::NORM_INF), 0.0);
	EXPECT_EQ(cv::norm(one->response.orientation, two->response.orientation, cv::NORM_INF),
	          0.0);
	ASSERT_EQ(one->edglets.size(), two->edglets.size());
	for (size_t i = 0; i < one->edglets.size(); ++i) {
		EXPECT_EQ(one->edglets[i].position, two->edglets[i].position);
		EXPECT_EQ(one->edglets[i].strength, two->edglets[i].strength);
		EXPECT_EQ(one->edglets[i].orientation, two->edglets[i].orientation);
	}
	EXPECT_EQ(one->threshold, two->threshold);
}

TEST(Edglets, OrientationPruningDoesNotChangeTheResponse)
{
	// Many palette colours per disc, so the transportation solver and the
	// bounds are exercised; the exhaustive run solves every orientation.
	const cv::Mat image = test::texturedImage(cv::Size(160, 120), 9);
	EdgletOptions options;
	options.paletteSize = 24;
	const auto pruned = compassOperator(image, options);
	options.pruneOrientations = false;
	const auto exhaustive = compassOperator(image, options);
	ASSERT_TRUE(pruned.has_value() && exhaustive.has_value());
	EXPECT_EQ(cv::norm(pruned->strength, exhaustive->strength, cv::NORM_INF), 0.0);
	EXPECT_EQ(cv::norm(pruned->orientation, exhaustive->orientation, cv::NORM_INF), 0.0);
	EXPECT_GT(cv::countNonZero(exhaustive->strength), 1000);
}

TEST(Edglets, ExactEmdMatchesOpenCv)
{
	cv::RNG rng(12345);
	const int bins = 12;
	std::vector<cv::Vec3d> palette(bins);
	for (auto &c : palette)
		c = cv::Vec3d(rng.uniform(0.0, 100.0), rng.uniform(-80.0, 80.0),
		              rng.uniform(-80.0, 80.0));
	cv::Mat cost(bins, bins, CV_32F);
	for (int i = 0; i < bins; ++i)
		for (int j = 0; j < bins; ++j)
			cost.at<float>(i, j) =
			        static_cast<float>(groundDistance(palette[i], palette[j], 14.0));
	int nontrivial = 0;
	for (int trial = 0; trial < 200; ++trial) {
		// Sparse like half-disc histograms: each bin present with some probability.
		const double density = 0.3 + 0.7 * (trial % 5) / 4.0;
		std::vector<float> a(bins, 0.0f), b(bins, 0.0f);
		for (int i = 0; i < bins; ++i) {
			if (rng.uniform(0.0, 1.0) < density)
				a[i] = static_cast<float>(rng.uniform(0.0, 1.0));
			if (rng.uniform(0.0, 1.0) < density)
				b[i] = static_cast<float>(rng.uniform(0.0, 1.0));
		}
		a[trial % bins] += 0.1f;
		b[(trial * 7 + 3) % bins] += 0.1f;
		double sa = 0.0, sb = 0.0;
		for (int i = 0; i < bins; ++i) {
			sa += a[i];
			sb += b[i];
		}
		int supplies = 0, demands = 0;
		for (int i = 0; i < bins; ++i) {
			a[i] = static_cast<float>(a[i] / sa);
			b[i] = static_cast<float>(b[i] / sb);
			supplies += a[i] > b[i];
			demands += a[i] < b[i];
		}
		nontrivial += std::min(supplies, demands) >= 3;
		const cv::Mat sigA(bins, 1, CV_32F, a.data()), sigB(bins, 1, CV_32F, b.data());
		const float reference = cv::EMD(sigA, sigB, cv::DIST_USER, cost);
		const auto ours = earthMoversDistance(a, b, cost);
		ASSERT_TRUE(ours.has_value()) << ours.error().message;
		EXPECT_NEAR(*ours, reference, 1e-4) << "trial " << trial;
	}
	// The general transportation solver, not only the closed forms, was exercised.
	EXPECT_GE(nontrivial, 50);
}

TEST(Edglets, EmdRejectsUnequalMassAndBadSizes)
{
	const cv::Mat cost = cv::Mat::ones(3, 3, CV_32F) - cv::Mat::eye(3, 3, CV_32F);
	const std::vector<float> a { 0.5f, 0.5f, 0.0f }, b { 0.2f, 0.2f, 0.2f };
	EXPECT_FALSE(earthMoversDistance(a, b, cost).has_value());
	const std::vector<float> c { 0.5f, 0.5f };
	EXPECT_FALSE(earthMoversDistance(c, c, cost).has_value());
	const std::vector<float> negative { 1.5f, -0.5f, 0.0f };
	EXPECT_FALSE(earthMoversDistance(negative, a, cost).has_value());
	const std::vector<float> d { 0.0f, 0.5f, 0.5f };
	const auto ok = earthMoversDistance(a, d, cost);
	ASSERT_TRUE(ok.has_value());
	EXPECT_NEAR(*ok, 0.5, 1e-6);
	// More bins than the largest palette: refused, never written past the
	// solver's arrays.
	const cv::Mat wide = cv::Mat::ones(65, 65, CV_32F) - cv::Mat::eye(65, 65, CV_32F);
	std::vector<float> e(65, 0.0f), f(65, 0.0f);
	e[0] = f[64] = 1.0f;
	const auto tooWide = earthMoversDistance(e, f, wide);
	ASSERT_FALSE(tooWide.has_value());
	EXPECT_NE(tooWide.error().message.find("65 bins, at most 64"), std::string::npos)
	        << tooWide.error().message;
}

TEST(Edglets, ValidateRejectsBadValues)
{
	EXPECT_EQ(EdgletOptions {}.validate().validity, Validity::Valid);
	auto invalid = [](auto mutate, const char *field) {
		EdgletOptions options;
		mutate(options);
		const Validation v = options.validate();
		EXPECT_EQ(v.validity, Validity::Invalid) << field;
		EXPECT_NE(v.message.find(field), std::string::npos) << v.message;
	};
	invalid([](EdgletOptions &o) { o.sigma = 0.5; }, "sigma");
	invalid([](EdgletOptions &o) { o.sigma = 5.5; }, "sigma");
	invalid([](EdgletOptions &o) { o.orientations = 1; }, "orientations");
	invalid([](EdgletOptions &o) { o.orientations = 17; }, "orientations");
	invalid([](EdgletOptions &o) { o.paletteSize = 1; }, "paletteSize");
	invalid([](EdgletOptions &o) { o.paletteSize = 65; }, "paletteSize");
	invalid([](EdgletOptions &o) { o.minEdglets = 0; }, "minEdglets");
	invalid([](EdgletOptions &o) { o.targetEdglets = o.maxEdglets + 1; }, "targetEdglets");
	invalid([](EdgletOptions &o) { o.minEdglets = o.targetEdglets + 1; }, "minEdglets");
	invalid([](EdgletOptions &o) { o.minStrength = 1.0; }, "minStrength");
	invalid([](EdgletOptions &o) { o.minStrength = -0.1; }, "minStrength");
	invalid([](EdgletOptions &o) { o.groundDistanceScale = 0.0; }, "groundDistanceScale");
	invalid([](EdgletOptions &o) { o.candidateGradient = -1.0; }, "candidateGradient");
	EdgletOptions edge;
	edge.sigma = 5.0;
	edge.orientations = 16;
	edge.paletteSize = 64;
	edge.minEdglets = edge.targetEdglets = edge.maxEdglets = 1;
	edge.minStrength = 0.0;
	EXPECT_EQ(edge.validate().validity, Validity::Valid);
}

TEST(Edglets, BadInputReturnsError)
{
	EXPECT_EQ(detectEdglets(cv::Mat {}, EdgletOptions {}).error().code,
	          ErrorCode::InvalidArgument);
	EXPECT_EQ(compassOperator(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), EdgletOptions {})
	                  .error()
	                  .code,
	          ErrorCode::InvalidArgument);
	EXPECT_FALSE(detectEdglets(cv::Mat(10, 10, CV_32FC3, cv::Scalar::all(0)), EdgletOptions {})
	                     .has_value());
	EdgletOptions bad;
	bad.sigma = 0.0;
	const auto result = compassOperator(test::texturedImage(cv::Size(40, 30), 1), bad);
	ASSERT_FALSE(result.has_value());
	EXPECT_NE(result.error().message.find("sigma"), std::string::npos);
}

TEST(Edglets, CompassMatchesDetectResponse)
{
	const cv::Mat image = test::texturedImage(cv::Size(160, 120), 5);
	const auto dense = compassOperator(image, EdgletOptions {});
	const auto set = detectEdglets(image, EdgletOptions {});
	ASSERT_TRUE(dense.has_value() && set.has_value());
	EXPECT_EQ(cv::norm(dense->strength, set->response.strength, cv::NORM_INF), 0.0);
	double lo = 0.0, hi = 0.0;
	cv::minMaxLoc(dense->strength, &lo, &hi);
	EXPECT_GE(lo, 0.0);
	EXPECT_LE(hi, 1.0);
	EXPECT_GT(hi, 0.3);
}

} // namespace
} // namespace timeslice::core
