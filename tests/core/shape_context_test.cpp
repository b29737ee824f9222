// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/shape_context.h"

#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>

namespace {

using timeslice::core::computeShapeContexts;
using timeslice::core::Edglet;
using timeslice::core::ErrorCode;
using timeslice::core::ShapeContextOptions;

constexpr double kPi = std::numbers::pi;

Edglet at(double x, double y, double orientation = 0.0, float strength = 1.0f)
{
	return { cv::Point2f(float(x), float(y)), strength, float(orientation) };
}

/// Bin of a neighbour at distance r and direction phi (radians), computed from
/// the definition in the header with logarithms, independently of the
/// implementation's squared-edge comparison.
int expectedBin(const ShapeContextOptions &o, double r, double phi)
{
	int ring = 0;
	if (r >= o.innerRadius)
		ring = std::min(o.radialBins - 1,
		                int(std::floor(o.radialBins * std::log(r / o.innerRadius) /
		                               std::log(double(o.outerRadius) / o.innerRadius))));
	const double extent = o.oriented ? kPi : 2.0 * kPi;
	double a = std::fmod(phi, extent);
	if (a < 0)
		a += extent;
	const int sector = std::min(o.angularBins - 1, int(std::floor(a / extent * o.angularBins)));
	return ring * o.angularBins + sector;
}

/// Points along smooth random curves, like real edges: integer positions,
/// orientation = the curve's normal mod pi.
std::vector<Edglet> curveEdglets(cv::Size size, int count, unsigned seed)
{
	cv::RNG rng(seed);
	std::vector<Edglet> out;
	while (static_cast<int>(out.size()) < count) {
		double x = rng.uniform(0.0, double(size.width)),
		       y = rng.uniform(0.0, double(size.height));
		double heading = rng.uniform(0.0, 2.0 * kPi);
		const int length = rng.uniform(30, 200);
		for (int i = 0; i < length && static_cast<int>(out.size()) < count; ++i) {
			x += std::cos(heading), y += std::sin(heading);
			heading += rng.gaussian(0.08);
			if (x < 0 || y < 0 || x > size.width - 1 || y > size.height - 1)
				break;
			double o = std::fmod(heading + kPi / 2, kPi);
			if (o < 0)
				o += kPi;
			out.push_back(
			        at(std::round(x), std::round(y), o, float(rng.uniform(0.1, 1.0))));
		}
	}
	return out;
}

/// Brute-force reference: every pair, bins from expectedBin.
cv::Mat bruteForce(const std::vector<Edglet> &edglets, const ShapeContextOptions &o)
{
	cv::Mat out = cv::Mat::zeros(int(edglets.size()), o.size(), CV_64F);
	for (size_t i = 0; i < edglets.size(); ++i) {
		double sum = 0;
		for (size_t j = 0; j < edglets.size(); ++j) {
			if (i == j)
				continue;
			const double dx = double(edglets[j].position.x) - edglets[i].position.x;
			const double dy = double(edglets[j].position.y) - edglets[i].position.y;
			const double r = std::hypot(dx, dy);
			if (r > o.outerRadius)
				continue;
			double phi = std::atan2(dy, dx);
			if (o.oriented)
				phi -= edglets[i].orientation;
			out.at<double>(int(i), expectedBin(o, r, phi)) += 1.0;
			sum += 1.0;
		}
		if (sum > 0)
			out.row(int(i)) /= sum;
	}
	cv::Mat f;
	out.convertTo(f, CV_32F);
	return f;
}

TEST(ShapeContext, SingleNeighbourLandsInItsBin)
{
	ShapeContextOptions o;
	// (distance, direction in degrees), away from every bin edge; ring edges
	// are 2 * 12^(k/5): 3.29, 5.41, 8.89, 14.6.
	const double cases[][2] = { { 1.0, 10.0 },  { 2.5, 100.0 },  { 4.0, 200.0 },
		                    { 7.0, 275.0 }, { 10.0, 100.0 }, { 20.0, 340.0 },
		                    { 23.9, 46.0 } };
	for (bool oriented : { false, true }) {
		o.oriented = oriented;
		const double orientation = 0.75; // Radians (43 degrees); only used when oriented.
		for (const auto &c : cases) {
			const double r = c[0], phi = c[1] * kPi / 180.0;
			const std::vector<Edglet> pts = { at(100, 100, orientation),
				                          at(100 + r * std::cos(phi),
				                             100 + r * std::sin(phi), 1.3) };
			auto d = computeShapeContexts(pts, o);
			ASSERT_TRUE(d) << d.error().message;
			ASSERT_EQ(d->rows, 2);
			ASSERT_EQ(d->cols, o.size());
			ASSERT_EQ(d->type(), CV_32F);
			const int bin = expectedBin(o, r, oriented ? phi - orientation : phi);
			for (int b = 0; b < o.size(); ++b)
				EXPECT_EQ(d->at<float>(0, b), b == bin ? 1.0f : 0.0f)
				        << "r " << r << " phi " << c[1] << " oriented " << oriented
				        << " bin " << b;
		}
	}
}

TEST(ShapeContext, HandComputedBins)
{
	// Neighbour at r = 10 (ring 3: 8.89 <= 10 < 14.6), 100 degrees (sector 3
	// of 30 degrees): bin 3 * 12 + 3; seen from it, the first point lies at
	// 280 degrees: bin 3 * 12 + 9.
	ShapeContextOptions o;
	const double phi = 100.0 * kPi / 180.0;
	const std::vector<Edglet> pts = { at(50, 50),
		                          at(50 + 10 * std::cos(phi), 50 + 10 * std::sin(phi)) };
	auto d = computeShapeContexts(pts, o);
	ASSERT_TRUE(d);
	EXPECT_EQ(d->at<float>(0, 39), 1.0f);
	EXPECT_EQ(d->at<float>(1, 45), 1.0f);
	EXPECT_EQ(cv::sum(*d)[0], 2.0);

	// Oriented at 35 degrees: 100 - 35 = 65 degrees, sector 4 of 15 degrees
	// (folded over [0, 180)); the point reflection (280 degrees) folds onto
	// the same sector.
	o.oriented = true;
	const double orientation = 35.0 * kPi / 180.0;
	const std::vector<Edglet> both = { at(50, 50, orientation),
		                           at(50 + 10 * std::cos(phi), 50 + 10 * std::sin(phi)),
		                           at(50 - 10 * std::cos(phi), 50 - 10 * std::sin(phi)) };
	d = computeShapeContexts(both, o);
	ASSERT_TRUE(d);
	EXPECT_EQ(d->at<float>(0, 3 * 12 + 4), 1.0f);
}

TEST(ShapeContext, ClosePointsGoToFirstRingAndFarPointsAreIgnored)
{
	const ShapeContextOptions o;
	const std::vector<Edglet> pts = { at(10, 10), at(10.5, 10.5), at(40, 10) };
	auto d = computeShapeContexts(pts, o);
	ASSERT_TRUE(d);
	// 0.71 px away at 45 degrees: ring 0, sector 1; the point 30 px away is ignored.
	EXPECT_EQ(d->at<float>(0, 1), 1.0f);
	EXPECT_EQ(cv::sum(d->row(2))[0], 0.0);
}

TEST(ShapeContext, IsolatedEdgletsGetZeroRows)
{
	const ShapeContextOptions o;
	auto d = computeShapeContexts({ at(5, 5), at(100, 100), at(5, 60) }, o);
	ASSERT_TRUE(d);
	EXPECT_EQ(cv::countNonZero(*d), 0);
	d = computeShapeContexts({ at(5, 5) }, o);
	ASSERT_TRUE(d);
	EXPECT_EQ(d->rows, 1);
	EXPECT_EQ(cv::countNonZero(*d), 0);
	d = computeShapeContexts({}, o);
	ASSERT_TRUE(d);
	EXPECT_EQ(d->rows, 0);
}

TEST(ShapeContext, RowsSumToOne)
{
	const std::vector<Edglet> pts = curveEdglets(cv::Size(320, 240), 1500, 4);
	for (bool oriented : { false, true }) {
		ShapeContextOptions o;
		o.oriented = oriented;
		auto d = computeShapeContexts(pts, o);
		ASSERT_TRUE(d);
		ASSERT_EQ(d->rows, int(pts.size()));
		int nonEmpty = 0;
		for (int i = 0; i < d->rows; ++i) {
			const double s = cv::sum(d->row(i))[0];
			if (s == 0.0)
				continue;
			++nonEmpty;
			EXPECT_NEAR(s, 1.0, 1e-5) << "row " << i;
		}
		EXPECT_GT(nonEmpty, d->rows * 9 / 10);
	}
}

TEST(ShapeContext, MatchesBruteForce)
{
	// Random non-integer positions (no point exactly on a bin edge) and a few
	// points so far away that the grid must widen its cells.
	cv::RNG rng(17);
	std::vector<Edglet> pts;
	for (int i = 0; i < 800; ++i)
		pts.push_back(at(rng.uniform(0.0, 200.0), rng.uniform(0.0, 150.0),
		                 rng.uniform(0.0, kPi)));
	pts.push_back(at(1e6, -3e5, 0.3));
	pts.push_back(at(1e6 + 5.3, -3e5 + 2.1, 1.1));
	for (bool oriented : { false, true }) {
		ShapeContextOptions o;
		o.oriented = oriented;
		o.radialBins = 4;
		o.angularBins = 8;
		o.outerRadius = 18.0f;
		auto d = computeShapeContexts(pts, o);
		ASSERT_TRUE(d);
		const cv::Mat ref = bruteForce(pts, o);
		EXPECT_LT(cv::norm(*d, ref, cv::NORM_INF), 1e-6) << "oriented " << oriented;
		EXPECT_GT(
		        d->at<float>(int(pts.size()) - 1,
		                     expectedBin(o, std::hypot(5.3, 2.1),
		                                 std::atan2(-2.1, -5.3) - (oriented ? 1.1 : 0.0))),
		        0.99f);
	}
}

TEST(ShapeContext, TranslationInvariant)
{
	const std::vector<Edglet> pts = curveEdglets(cv::Size(480, 270), 3000, 8);
	std::vector<Edglet> shifted = pts;
	for (Edglet &e : shifted)
		e.position += cv::Point2f(137.0f, -61.0f);
	for (bool oriented : { false, true }) {
		ShapeContextOptions o;
		o.oriented = oriented;
		auto a = computeShapeContexts(pts, o);
		auto b = computeShapeContexts(shifted, o);
		ASSERT_TRUE(a && b);
		EXPECT_EQ(cv::norm(*a, *b, cv::NORM_INF), 0.0);
	}
}

/// Mean over rows of the L1 distance between two descriptor sets.
double meanL1(const cv::Mat &a, const cv::Mat &b)
{
	double total = 0;
	for (int i = 0; i < a.rows; ++i)
		total += cv::norm(a.row(i), b.row(i), cv::NORM_L1);
	return total / a.rows;
}

TEST(ShapeContext, OrientedIsRotationInvariant)
{
	const std::vector<Edglet> pts = curveEdglets(cv::Size(400, 300), 3000, 9);
	const double angle = 30.0 * kPi / 180.0;
	const double c = std::cos(angle), s = std::sin(angle);
	std::vector<Edglet> rotated = pts;
	for (Edglet &e : rotated) {
		const double x = e.position.x - 200.0, y = e.position.y - 150.0;
		e.position =
		        cv::Point2f(float(200.0 + c * x - s * y), float(150.0 + s * x + c * y));
		e.orientation = float(std::fmod(e.orientation + angle, kPi));
	}
	ShapeContextOptions o;
	o.oriented = true;
	auto a = computeShapeContexts(pts, o);
	auto b = computeShapeContexts(rotated, o);
	ASSERT_TRUE(a && b);
	const double oriented = meanL1(*a, *b);
	EXPECT_LT(oriented, 0.02);

	// Control: the unoriented descriptor does change under rotation.
	o.oriented = false;
	a = computeShapeContexts(pts, o);
	b = computeShapeContexts(rotated, o);
	ASSERT_TRUE(a && b);
	EXPECT_GT(meanL1(*a, *b), 0.5);
}

TEST(ShapeContext, StrengthWeighting)
{
	ShapeContextOptions o;
	o.weightByStrength = true;
	// Neighbours at 0 and 90 degrees, r = 10 (ring 3).
	const std::vector<Edglet> pts = { at(50, 50, 0.0, 1.0f), at(60, 50, 0.0, 0.25f),
		                          at(50, 60, 0.0, 0.75f) };
	auto d = computeShapeContexts(pts, o);
	ASSERT_TRUE(d);
	EXPECT_FLOAT_EQ(d->at<float>(0, 36 + 0), 0.25f);
	EXPECT_FLOAT_EQ(d->at<float>(0, 36 + 3), 0.75f);
	o.weightByStrength = false;
	d = computeShapeContexts(pts, o);
	ASSERT_TRUE(d);
	EXPECT_FLOAT_EQ(d->at<float>(0, 36 + 0), 0.5f);
	EXPECT_FLOAT_EQ(d->at<float>(0, 36 + 3), 0.5f);

	// Neighbours of strength zero only: a zero row.
	o.weightByStrength = true;
	d = computeShapeContexts({ at(50, 50), at(55, 50, 0.0, 0.0f) }, o);
	ASSERT_TRUE(d);
	EXPECT_EQ(cv::countNonZero(d->row(0)), 0);
	EXPECT_EQ(d->at<float>(1, 12 + 6), 1.0f); // r = 5: ring 1, 180 degrees: sector 6.
}

TEST(ShapeContext, DeterministicAcrossThreadCounts)
{
	const std::vector<Edglet> pts = curveEdglets(cv::Size(960, 540), 8000, 3);
	for (bool oriented : { false, true }) {
		ShapeContextOptions o;
		o.oriented = oriented;
		const int threads = cv::getNumThreads();
		cv::setNumThreads(1);
		auto one = computeShapeContexts(pts, o);
		cv::setNumThreads(2);
		auto two = computeShapeContexts(pts, o);
		cv::setNumThreads(threads);
		auto dflt = computeShapeContexts(pts, o);
		ASSERT_TRUE(one && two && dflt);
		EXPECT_EQ(cv::norm(*one, *two, cv::NORM_INF), 0.0);
		EXPECT_EQ(cv::norm(*one, *dflt, cv::NORM_INF), 0.0);
	}
}

TEST(ShapeContext, BadInputsRejected)
{
	auto bad = [](auto change) {
		ShapeContextOptions o;
		change(o);
		EXPECT_FALSE(o.validate().ok());
		auto d = computeShapeContexts({ at(1, 1), at(2, 2) }, o);
		ASSERT_FALSE(d);
		EXPECT_EQ(d.error().code, ErrorCode::InvalidArgument);
	};
	bad([](ShapeContextOptions &o) { o.radialBins = 0; });
	bad([](ShapeContextOptions &o) { o.angularBins = 0; });
	bad([](ShapeContextOptions &o) { o.innerRadius = 0.0f; });
	bad([](ShapeContextOptions &o) { o.innerRadius = NAN; });
	bad([](ShapeContextOptions &o) { o.outerRadius = 2.0f; });
	bad([](ShapeContextOptions &o) { o.outerRadius = INFINITY; });
	EXPECT_TRUE(ShapeContextOptions {}.validate().ok());

	ShapeContextOptions o;
	EXPECT_FALSE(computeShapeContexts({ at(1, 1), at(NAN, 2) }, o));
	EXPECT_TRUE(computeShapeContexts({ at(1, 1), at(2, 2, NAN) }, o)); // Orientation unused.
	o.oriented = true;
	EXPECT_FALSE(computeShapeContexts({ at(1, 1), at(2, 2, NAN) }, o));
	o.weightByStrength = true;
	EXPECT_FALSE(computeShapeContexts({ at(1, 1), at(2, 2, 0.0, -0.5f) }, o));
}

} // namespace
