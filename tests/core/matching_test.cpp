// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/matching.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace timeslice::core {
namespace {

constexpr int kWidth = 32; ///< Descriptor width of the stand-in descriptors.

/// Stand-in for shape contexts: a random vector per identity; twins share one.
cv::Mat randomDescriptors(int n, cv::RNG &rng)
{
	cv::Mat d(n, kWidth, CV_32F);
	rng.fill(d, cv::RNG::UNIFORM, 0.0, 1.0);
	return d;
}

/// Points on a jittered lattice (spacing >= 20 px), so that twins are the
/// unique nearby perfect match.
std::vector<Edglet> latticeEdglets(int n, cv::RNG &rng, cv::Point2f offset = { 60.f, 60.f })
{
	std::vector<Edglet> out;
	for (int k = 0; static_cast<int>(out.size()) < n; ++k) {
		const int gx = k % 30, gy = k / 30;
		Edglet e;
		e.position = offset + cv::Point2f(gx * 28.f + rng.uniform(-4.f, 4.f),
		                                  gy * 28.f + rng.uniform(-4.f, 4.f));
		e.orientation = rng.uniform(0.f, static_cast<float>(CV_PI));
		e.strength = 0.5f;
		out.push_back(e);
	}
	return out;
}

/// B = A translated, in a shuffled order; perm[i] is the index of A's twin.
struct ShiftedPair {
	std::vector<Edglet> a, b;
	cv::Mat da, db;
	std::vector<int> twinOf;
};

ShiftedPair shiftedPair(int n, cv::Point2f shift, unsigned seed)
{
	cv::RNG rng(seed);
	ShiftedPair s;
	s.a = latticeEdglets(n, rng);
	s.da = randomDescriptors(n, rng);
	std::vector<int> order(n);
	std::iota(order.begin(), order.end(), 0);
	cv::randShuffle(order, 1.0, &rng);
	s.b.resize(n);
	s.db.create(n, kWidth, CV_32F);
	s.twinOf.resize(n);
	for (int k = 0; k < n; ++k) {
		const int i = order[k];
		s.b[k] = s.a[i];
		s.b[k].position += shift;
		s.da.row(i).copyTo(s.db.row(k));
		s.twinOf[i] = k;
	}
	return s;
}

/// A's and B's edglets and descriptors, the rest of the input at its
/// defaults; the arguments must outlive the result.
MatchingInput inputOf(const std::vector<Edglet> &a, const cv::Mat &da, const std::vector<Edglet> &b,
                      const cv::Mat &db)
{
	MatchingInput in;
	in.edgletsA = &a;
	in.descriptorsA = &da;
	in.edgletsB = &b;
	in.descriptorsB = &db;
	return in;
}

MatchingInput inputOf(const ShiftedPair &s)
{
	return inputOf(s.a, s.da, s.b, s.db);
}

TEST(Matching, TranslatedTwinsAreMatched)
{
	const ShiftedPair s = shiftedPair(300, { 7.f, -4.f }, 1);
	auto m = matchEdglets(inputOf(s), MatchingOptions {});
	ASSERT_TRUE(m.has_value()) << m.error().message;
	EXPECT_EQ(m->targetOfSource, s.twinOf);
	EXPECT_EQ(m->matched, 300);
	EXPECT_NEAR(m->totalCost, 0.0, 1e-9);
}

TEST(Matching, EdgletsWithoutTwinAreUnassigned)
{
	cv::RNG rng(2);
	ShiftedPair s = shiftedPair(200, { 3.f, 5.f }, 2);
	// 40 extra A edglets between the lattice points, with fresh descriptors.
	std::vector<Edglet> extra = latticeEdglets(40, rng, { 74.f, 74.f });
	const cv::Mat extraD = randomDescriptors(40, rng);
	s.a.insert(s.a.end(), extra.begin(), extra.end());
	cv::vconcat(s.da, extraD, s.da);
	MatchingOptions options;
	options.occlusionCost = 0.3;
	auto m = matchEdglets(inputOf(s), options);
	ASSERT_TRUE(m.has_value()) << m.error().message;
	for (int i = 0; i < 200; ++i)
		EXPECT_EQ(m->targetOfSource[i], s.twinOf[i]) << i;
	for (int i = 200; i < 240; ++i)
		EXPECT_EQ(m->targetOfSource[i], -1) << i;
	EXPECT_EQ(m->matched, 200);
	EXPECT_NEAR(m->totalCost, 40 * 0.3, 1e-9);
}

TEST(Matching, CostFollowsEquation41)
{
	std::vector<Edglet> a(1), b(2);
	a[0].position = { 10.f, 20.f };
	a[0].orientation = 0.2f;
	b[0].position = { 13.f, 24.f }; // distance 5
	b[0].orientation = 1.1f;
	b[1].position = { 10.f, 20.f }; // distance 0
	b[1].orientation = 0.2f;
	cv::Mat da = (cv::Mat_<float>(1, 3) << 0.f, 1.f, 2.f);
	cv::Mat db = (cv::Mat_<float>(2, 3) << 0.f, 1.f, 2.f, 1.f, 1.f, 0.f);
	MatchingInput in = inputOf(a, da, b, db);
	in.iteration = 2;
	MatchingOptions o;
	o.a = 2.0;
	o.b = 0.3;
	o.orientationWeight = 0.5;
	o.chiSquare = false; // eq. 4.1's Euclidean |S - S'|; chi-square is tested below
	auto p = buildMatchingProblem(in, o);
	ASSERT_TRUE(p.has_value()) << p.error().message;
	ASSERT_EQ(p->rowStart, (std::vector<int> { 0, 2 }));
	ASSERT_EQ(p->columns, (std::vector<int> { 0, 1 }));
	const double d0 = 2.0 / (1.0 + std::exp(-0.3 * 5.0));
	EXPECT_NEAR(p->costs[0], d0 * (0.0 + 0.5 * (1.0 - std::abs(std::cos(0.2 - 1.1)))), 1e-6);
	EXPECT_NEAR(p->costs[1], 1.0 * (std::sqrt(5.0) + 0.0), 1e-6);
	EXPECT_NEAR(p->unassignedCost[0], 0.6 * 0.8 * 0.8, 1e-12);
}

TEST(Matching, SearchRadiusShrinksToItsFloor)
{
	std::vector<Edglet> a(1), b(2);
	a[0].position = { 100.f, 100.f };
	b[0].position = { 120.f, 100.f }; // 20 px
	b[1].position = { 100.f, 105.f }; // 5 px
	cv::Mat da = cv::Mat::zeros(1, 4, CV_32F), db = cv::Mat::zeros(2, 4, CV_32F);
	MatchingInput in = inputOf(a, da, b, db);
	const MatchingOptions o; // 40 px, decay 0.6, floor 6 px
	auto columnsAt = [&](int iteration) {
		in.iteration = iteration;
		auto p = buildMatchingProblem(in, o);
		EXPECT_TRUE(p.has_value());
		return p ? p->columns : std::vector<int> {};
	};
	EXPECT_EQ(columnsAt(0), (std::vector<int> { 0, 1 })); // r = 40
	EXPECT_EQ(columnsAt(1), (std::vector<int> { 0, 1 })); // r = 24
	EXPECT_EQ(columnsAt(2), (std::vector<int> { 1 })); // r = 14.4
	EXPECT_EQ(columnsAt(20), (std::vector<int> { 1 })); // r = 6 (floor)
}

TEST(Matching, KeepsTheCheapestCandidates)
{
	// 30 B edglets at distances 1..30 px, identical descriptors: the cost
	// grows with distance, so the 12 nearest remain.
	std::vector<Edglet> a(1), b(30);
	a[0].position = { 200.f, 200.f };
	std::vector<int> order(30);
	std::iota(order.begin(), order.end(), 0);
	cv::RNG rng(4);
	cv::randShuffle(order, 1.0, &rng);
	for (int k = 0; k < 30; ++k) {
		const float angle = 0.7f * static_cast<float>(k);
		const float dist = 1.f + static_cast<float>(order[k]);
		b[k].position =
		        a[0].position + dist * cv::Point2f(std::cos(angle), std::sin(angle));
	}
	cv::Mat da = cv::Mat::ones(1, 4, CV_32F);
	cv::Mat db = cv::Mat::zeros(30, 4, CV_32F);
	MatchingInput in = inputOf(a, da, b, db);
	MatchingOptions o;
	o.orientationWeight = 0.0;
	auto p = buildMatchingProblem(in, o);
	ASSERT_TRUE(p.has_value());
	std::vector<int> expected;
	for (int k = 0; k < 30; ++k)
		if (order[k] < 12)
			expected.push_back(k);
	EXPECT_EQ(p->columns, expected);
	EXPECT_TRUE(std::is_sorted(p->columns.begin(), p->columns.end()));
}

TEST(Matching, ConstraintForcesMatchInsideRegion)
{
	std::vector<Edglet> a(2), b(2);
	a[0].position = { 100.f, 100.f };
	a[1].position = { 112.f, 130.f };
	b[0].position = { 102.f, 100.f }; // nearest to a[0], outside regionInB
	b[1].position = { 115.f, 100.f }; // inside regionInB
	cv::Mat da = cv::Mat::zeros(2, 4, CV_32F), db = cv::Mat::zeros(2, 4, CV_32F);
	MatchingInput in = inputOf(a, da, b, db);
	MatchingOptions o;
	o.occlusionCost = 5.0;

	auto free = matchEdglets(in, o);
	ASSERT_TRUE(free.has_value()) << free.error().message;
	EXPECT_EQ(free->targetOfSource, (std::vector<int> { 0, 1 }));

	Constraints c;
	c.regions.push_back(
	        { { { 90.f, 90.f }, { 105.f, 90.f }, { 105.f, 110.f }, { 90.f, 110.f } },
	          { { 108.f, 85.f }, { 130.f, 100.f }, { 108.f, 115.f } } });
	in.constraints = &c;
	auto p = buildMatchingProblem(in, o);
	ASSERT_TRUE(p.has_value()) << p.error().message;
	// a[0] (inside regionInA) may only see b[1]; a[1] (outside) may not see
	// b[1] (inside regionInB), only b[0].
	EXPECT_EQ(p->rowStart, (std::vector<int> { 0, 1, 2 }));
	EXPECT_EQ(p->columns, (std::vector<int> { 1, 0 }));
	auto m = matchEdglets(in, o);
	ASSERT_TRUE(m.has_value()) << m.error().message;
	EXPECT_EQ(m->targetOfSource, (std::vector<int> { 1, 0 }));

	// Seen from B to A, the reversed constraints impose the same pairing.
	MatchingInput back;
	back.edgletsA = &b;
	back.descriptorsA = &db;
	back.edgletsB = &a;
	back.descriptorsB = &da;
	const Constraints rc = c.reversed();
	back.constraints = &rc;
	auto mb = matchEdglets(back, o);
	ASSERT_TRUE(mb.has_value()) << mb.error().message;
	EXPECT_EQ(mb->targetOfSource, (std::vector<int> { 1, 0 }));
}

TEST(Matching, PredictionShiftsTheSearchWindow)
{
	const cv::Point2f shift(120.f, 30.f); // beyond the 40 px search radius
	const ShiftedPair s = shiftedPair(200, shift, 5);
	MatchingInput in = inputOf(s);
	const MatchingOptions o;

	auto without = matchEdglets(in, o);
	ASSERT_TRUE(without.has_value()) << without.error().message;
	for (int i = 0; i < 200; ++i)
		EXPECT_NE(without->targetOfSource[i], s.twinOf[i]) << i;

	for (const Edglet &e : s.a)
		in.predictedInB.push_back(e.position + shift + cv::Point2f(2.f, -1.f));
	auto with = matchEdglets(in, o);
	ASSERT_TRUE(with.has_value()) << with.error().message;
	EXPECT_EQ(with->targetOfSource, s.twinOf);
}

TEST(Matching, NonFinitePredictionLeavesTheEdgletOccluded)
{
	const ShiftedPair s = shiftedPair(100, { 6.f, 2.f }, 9);
	MatchingInput in = inputOf(s);
	for (const Edglet &e : s.a)
		in.predictedInB.push_back(e.position + cv::Point2f(6.f, 2.f));
	for (int i : { 3, 40, 77 })
		in.predictedInB[i] = { std::numeric_limits<float>::quiet_NaN(), 0.f };
	auto m = matchEdglets(in, MatchingOptions {});
	ASSERT_TRUE(m.has_value()) << m.error().message;
	for (int i = 0; i < 100; ++i)
		EXPECT_EQ(m->targetOfSource[i], (i == 3 || i == 40 || i == 77) ? -1 : s.twinOf[i])
		        << i;
	EXPECT_EQ(m->matched, 97);
}

TEST(Matching, ChiSquareComparesTheHistogramsBinByBin)
{
	// |S - S'|: Euclidean sqrt(0.25 + 0.25), chi-square
	// 1/2 (0.25 / 0.5 + 0.25 / 0.5); bins empty in both add nothing.
	std::vector<Edglet> a(1), b(2);
	a[0].position = b[0].position = { 30.f, 30.f };
	b[1].position = { 34.f, 33.f }; // 5 px away
	const cv::Mat da = (cv::Mat_<float>(1, 4) << 0.5f, 0.5f, 0.f, 0.f);
	const cv::Mat db = (cv::Mat_<float>(2, 4) << 0.5f, 0.f, 0.5f, 0.f, //
	                    0.f, 0.f, 0.25f, 0.75f);
	MatchingInput in = inputOf(a, da, b, db);
	MatchingOptions o;
	o.orientationWeight = 0.0;
	o.chiSquare = false;
	const double d0 = 0.5, d5 = 1.0 / (1.0 + std::exp(-0.15 * 5.0));
	auto l2 = buildMatchingProblem(in, o);
	o.chiSquare = true;
	auto chi = buildMatchingProblem(in, o);
	ASSERT_TRUE(l2.has_value() && chi.has_value());
	ASSERT_EQ(chi->columns, (std::vector<int> { 0, 1 }));
	EXPECT_NEAR(l2->costs[0], d0 * std::sqrt(0.5), 1e-6);
	EXPECT_NEAR(chi->costs[0], d0 * 0.5, 1e-6);
	// No bin shared: chi-square reaches its maximum, 1.
	EXPECT_NEAR(chi->costs[1], d5 * 1.0, 1e-6);
	EXPECT_NEAR(l2->costs[1], d5 * std::sqrt(0.25 + 0.25 + 0.0625 + 0.5625), 1e-6);
}

TEST(Matching, FlankColoursTellTheTwoEdgesOfABarApart)
{
	// One A edglet, dark on its left and bright on its right (normal +x),
	// and three B candidates 3 px away with the same shape context: the
	// mirror edge of a bar (bright on its left), the same edge, and the same
	// edge again with its normal stored the other way round (theta ~ pi),
	// whose flanks are therefore read the other way round too.
	const float pi = static_cast<float>(CV_PI);
	std::vector<Edglet> a(1), b(3);
	a[0].position = { 50.f, 50.f };
	b[0].position = { 47.f, 50.f };
	b[1].position = { 53.f, 50.f };
	b[2].position = { 50.f, 53.f };
	b[2].orientation = pi - 1e-6f;
	const cv::Mat da = cv::Mat::ones(1, 4, CV_32F), db = cv::Mat::ones(3, 4, CV_32F);
	// Lab rows: ahead of the normal, then behind it.
	const cv::Mat fa = (cv::Mat_<float>(1, 6) << 90.f, 0.f, 0.f, 20.f, 0.f, 0.f);
	const cv::Mat fb = (cv::Mat_<float>(3, 6) << 20.f, 0.f, 0.f, 90.f, 0.f, 0.f, //
	                    90.f, 0.f, 0.f, 20.f, 0.f, 0.f, //
	                    20.f, 0.f, 0.f, 90.f, 0.f, 0.f);
	MatchingInput in = inputOf(a, da, b, db);
	in.flanksA = &fa;
	in.flanksB = &fb;
	MatchingOptions o;
	o.orientationWeight = 0.0;
	o.colourWeight = 2.0;
	auto p = buildMatchingProblem(in, o);
	ASSERT_TRUE(p.has_value()) << p.error().message;
	ASSERT_EQ(p->columns, (std::vector<int> { 0, 1, 2 }));
	const double d3 = 1.0 / (1.0 + std::exp(-0.15 * 3.0));
	EXPECT_NEAR(p->costs[0], d3 * 2.0 * 0.7, 1e-6); // both flanks 70 L apart
	EXPECT_NEAR(p->costs[1], 0.0, 1e-9);
	EXPECT_NEAR(p->costs[2], 0.0, 1e-9);
	auto m = matchEdglets(in, o);
	ASSERT_TRUE(m.has_value());
	EXPECT_NE(m->targetOfSource[0], 0);

	// Without flank colours, or with their weight at 0, the three cost the
	// same: nothing tells the mirror edge apart.
	for (bool colours : { false, true }) {
		MatchingInput plain = in;
		MatchingOptions off = o;
		if (colours)
			off.colourWeight = 0.0;
		else
			plain.flanksA = plain.flanksB = nullptr;
		auto q = buildMatchingProblem(plain, off);
		ASSERT_TRUE(q.has_value());
		ASSERT_EQ(q->costs.size(), 3u);
		for (double cost : q->costs)
			EXPECT_DOUBLE_EQ(cost, 0.0);
	}
}

TEST(Matching, OcclusionCostDecaysWithIteration)
{
	// Edglet i has one candidate (same place, 100 px from the others) with
	// descriptor distance 0.3 + 0.05 i, i.e. cost 0.15 + 0.025 i (D(0) = a/2).
	const int n = 20;
	std::vector<Edglet> a(n), b(n);
	cv::Mat da = cv::Mat::zeros(n, kWidth, CV_32F), db = cv::Mat::zeros(n, kWidth, CV_32F);
	for (int i = 0; i < n; ++i) {
		a[i].position = b[i].position = { 50.f + 100.f * (i % 8), 50.f + 100.f * (i / 8) };
		db.at<float>(i, i % kWidth) = 0.3f + 0.05f * static_cast<float>(i);
	}
	MatchingInput in = inputOf(a, da, b, db);
	MatchingOptions o;
	o.orientationWeight = 0.0;
	o.chiSquare = false; // the distance is then the one non-zero entry
	int previous = n + 1;
	for (int k = 0; k < 5; ++k) {
		in.iteration = k;
		auto m = matchEdglets(in, o);
		ASSERT_TRUE(m.has_value()) << m.error().message;
		const double occlusion = 0.6 * std::pow(0.8, k);
		int expected = 0;
		for (int i = 0; i < n; ++i) {
			const bool match = 0.15 + 0.025 * i < occlusion;
			expected += match;
			EXPECT_EQ(m->targetOfSource[i], match ? i : -1) << "iteration " << k;
		}
		EXPECT_EQ(m->matched, expected);
		EXPECT_LT(m->matched, previous);
		previous = m->matched;
	}
}

TEST(Matching, InvalidInputsAreRejected)
{
	const ShiftedPair s = shiftedPair(10, { 1.f, 1.f }, 6);
	const MatchingOptions o;
	auto expectInvalid = [&](const MatchingInput &in, const MatchingOptions &opts,
	                         const char *what) {
		auto m = matchEdglets(in, opts);
		ASSERT_FALSE(m.has_value()) << what;
		EXPECT_EQ(m.error().code, ErrorCode::InvalidArgument) << what;
		EXPECT_FALSE(buildMatchingProblem(in, opts).has_value()) << what;
	};
	{
		MatchingInput in = inputOf(s);
		in.edgletsA = nullptr;
		expectInvalid(in, o, "null edgletsA");
		in = inputOf(s);
		in.descriptorsB = nullptr;
		expectInvalid(in, o, "null descriptorsB");
	}
	const cv::Mat shortRows = s.da.rowRange(0, 9).clone();
	const cv::Mat narrow = s.db.colRange(0, kWidth - 1).clone();
	cv::Mat doubles;
	s.da.convertTo(doubles, CV_64F);
	{
		MatchingInput in = inputOf(s);
		in.descriptorsA = &shortRows;
		expectInvalid(in, o, "descriptor rows");
		in = inputOf(s);
		in.descriptorsB = &narrow;
		expectInvalid(in, o, "descriptor widths");
		in = inputOf(s);
		in.descriptorsA = &doubles;
		expectInvalid(in, o, "descriptor type");
		in = inputOf(s);
		in.predictedInB.assign(3, { 0.f, 0.f });
		expectInvalid(in, o, "predictedInB size");
		in = inputOf(s);
		in.iteration = -1;
		expectInvalid(in, o, "iteration");
		const cv::Mat flanksA = cv::Mat::zeros(10, 6, CV_32F);
		const cv::Mat flanksShort = cv::Mat::zeros(9, 6, CV_32F);
		const cv::Mat flanksNarrow = cv::Mat::zeros(10, 3, CV_32F);
		in = inputOf(s);
		in.flanksA = &flanksA;
		expectInvalid(in, o, "flanks of A only");
		in.flanksB = &flanksShort;
		expectInvalid(in, o, "flank rows");
		in.flanksB = &flanksNarrow;
		expectInvalid(in, o, "flank columns");
		in.flanksB = &flanksA;
		EXPECT_TRUE(buildMatchingProblem(in, o).has_value());
		Constraints c;
		c.regions.push_back({ { { 0.f, 0.f }, { 1.f, 0.f } },
		                      { { 0.f, 0.f }, { 1.f, 0.f }, { 1.f, 1.f } } });
		in = inputOf(s);
		in.constraints = &c;
		expectInvalid(in, o, "constraint polygon");
	}
	const std::vector<void (*)(MatchingOptions &)> edits = {
		[](MatchingOptions &m) { m.a = 0.0; },
		[](MatchingOptions &m) { m.b = -1.0; },
		[](MatchingOptions &m) { m.searchRadius = 0.0f; },
		[](MatchingOptions &m) { m.minSearchRadius = -1.0f; },
		[](MatchingOptions &m) { m.radiusDecay = 0.0f; },
		[](MatchingOptions &m) { m.radiusDecay = 1.5f; },
		[](MatchingOptions &m) { m.maxCandidates = 0; },
		[](MatchingOptions &m) { m.occlusionCost = -0.1; },
		[](MatchingOptions &m) { m.occlusionDecay = 0.0; },
		[](MatchingOptions &m) { m.occlusionDecay = 1.01; },
		[](MatchingOptions &m) { m.orientationWeight = -1.0; },
		[](MatchingOptions &m) { m.colourWeight = -0.5; },
		[](MatchingOptions &m) { m.auction.epsilonFactor = 0.5; },
	};
	for (std::size_t k = 0; k < edits.size(); ++k) {
		MatchingOptions bad;
		edits[k](bad);
		EXPECT_FALSE(bad.validate().ok()) << "edit " << k;
		expectInvalid(inputOf(s), bad, "options");
	}
	MatchingOptions good;
	EXPECT_EQ(good.validate().validity, Validity::Valid);
}

TEST(Matching, EmptySetsGiveEmptyOrUnassignedMatches)
{
	const std::vector<Edglet> none;
	const cv::Mat noD;
	const ShiftedPair s = shiftedPair(5, { 0.f, 0.f }, 7);
	MatchingInput in = inputOf(s);
	in.edgletsB = &none;
	in.descriptorsB = &noD;
	auto m = matchEdglets(in, MatchingOptions {});
	ASSERT_TRUE(m.has_value()) << m.error().message;
	EXPECT_EQ(m->targetOfSource, std::vector<int>(5, -1));
	EXPECT_EQ(m->matched, 0);
	in = inputOf(s);
	in.edgletsA = &none;
	in.descriptorsA = &noD;
	m = matchEdglets(in, MatchingOptions {});
	ASSERT_TRUE(m.has_value()) << m.error().message;
	EXPECT_TRUE(m->targetOfSource.empty());
}

/// A 960x540 pair with about 8000 edglets each: B is A under a smooth
/// deformation plus 10 % replaced points; descriptors 60 wide (as a 5x12
/// shape context), perturbed by noise in B.
struct RealisticPair {
	std::vector<Edglet> a, b;
	cv::Mat da, db;
};

RealisticPair realisticPair(int n, unsigned seed)
{
	cv::RNG rng(seed);
	RealisticPair r;
	r.a.resize(n);
	r.b.resize(n);
	r.da.create(n, 60, CV_32F);
	rng.fill(r.da, cv::RNG::UNIFORM, 0.0, 0.2);
	r.db = r.da.clone();
	cv::Mat noise(n, 60, CV_32F);
	rng.fill(noise, cv::RNG::NORMAL, 0.0, 0.01);
	r.db += noise;
	for (int i = 0; i < n; ++i) {
		Edglet &e = r.a[i];
		e.position = { rng.uniform(0.f, 960.f), rng.uniform(0.f, 540.f) };
		e.orientation = rng.uniform(0.f, static_cast<float>(CV_PI));
		Edglet &f = r.b[i];
		f = e;
		f.position += cv::Point2f(6.f + 4.f * std::sin(e.position.y / 90.f),
		                          -3.f + 3.f * std::cos(e.position.x / 120.f));
		if (rng.uniform(0.0, 1.0) < 0.1) {
			f.position = { rng.uniform(0.f, 960.f), rng.uniform(0.f, 540.f) };
			rng.fill(r.db.row(i), cv::RNG::UNIFORM, 0.0, 0.2);
		}
	}
	return r;
}

TEST(Matching, ResultDoesNotDependOnThreadCount)
{
	const RealisticPair r = realisticPair(3000, 8);
	MatchingInput in = inputOf(r.a, r.da, r.b, r.db);
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	auto p1 = buildMatchingProblem(in, MatchingOptions {});
	auto m1 = matchEdglets(in, MatchingOptions {});
	cv::setNumThreads(2);
	auto p2 = buildMatchingProblem(in, MatchingOptions {});
	auto m2 = matchEdglets(in, MatchingOptions {});
	cv::setNumThreads(threads);
	ASSERT_TRUE(p1 && p2 && m1 && m2);
	EXPECT_EQ(p1->rowStart, p2->rowStart);
	EXPECT_EQ(p1->columns, p2->columns);
	EXPECT_EQ(p1->costs, p2->costs);
	EXPECT_EQ(m1->targetOfSource, m2->targetOfSource);
	EXPECT_EQ(m1->totalCost, m2->totalCost);
}

TEST(Matching, MatchingSizedTiming)
{
	// Prints (does not assert) the time of building and solving a 960x540
	// sized round; checks that the undisturbed points find their twins.
	const RealisticPair r = realisticPair(8000, 9);
	MatchingInput in = inputOf(r.a, r.da, r.b, r.db);
	const MatchingOptions o;
	for (int iteration : { 0, 2, 0 }) {
		in.iteration = iteration;
		const auto t0 = std::chrono::steady_clock::now();
		auto p = buildMatchingProblem(in, o);
		const auto t1 = std::chrono::steady_clock::now();
		ASSERT_TRUE(p.has_value()) << p.error().message;
		auto a = solveAuction(*p, o.auction);
		const auto t2 = std::chrono::steady_clock::now();
		ASSERT_TRUE(a.has_value()) << a.error().message;
		int twins = 0;
		for (int i = 0; i < 8000; ++i)
			twins += a->columnOfRow[i] == i;
		std::printf(
		        "matching 8000x8000 iteration %d (%d threads): build %.2f ms, auction %.2f "
		        "ms, %zu candidates, %lld bids, %d twins\n",
		        iteration, cv::getNumThreads(),
		        std::chrono::duration<double, std::milli>(t1 - t0).count(),
		        std::chrono::duration<double, std::milli>(t2 - t1).count(),
		        p->columns.size(), static_cast<long long>(a->bids), twins);
		EXPECT_GT(twins, 8000 * 85 / 100);
	}
}

} // namespace
} // namespace timeslice::core
