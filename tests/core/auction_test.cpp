// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/auction.h"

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

/// Exact minimum of a dense rectangular cost matrix (n rows <= m columns)
/// by the O(n^2 m) Hungarian method with potentials.
double hungarian(const std::vector<std::vector<double>> &cost, std::vector<int> *colOfRow)
{
	const int n = static_cast<int>(cost.size());
	if (n == 0)
		return 0.0;
	const int m = static_cast<int>(cost[0].size());
	const double inf = std::numeric_limits<double>::infinity();
	std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
	std::vector<int> p(m + 1, 0), way(m + 1, 0);
	for (int i = 1; i <= n; ++i) {
		p[0] = i;
		int j0 = 0;
		std::vector<double> minv(m + 1, inf);
		std::vector<char> used(m + 1, 0);
		do {
			used[j0] = 1;
			const int i0 = p[j0];
			double delta = inf;
			int j1 = 0;
			for (int j = 1; j <= m; ++j) {
				if (used[j])
					continue;
				const double cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
				if (cur < minv[j]) {
					minv[j] = cur;
					way[j] = j0;
				}
				if (minv[j] < delta) {
					delta = minv[j];
					j1 = j;
				}
			}
			for (int j = 0; j <= m; ++j) {
				if (used[j]) {
					u[p[j]] += delta;
					v[j] -= delta;
				} else {
					minv[j] -= delta;
				}
			}
			j0 = j1;
		} while (p[j0] != 0);
		do {
			const int j1 = way[j0];
			p[j0] = p[j1];
			j0 = j1;
		} while (j0);
	}
	colOfRow->assign(n, -1);
	double total = 0.0;
	for (int j = 1; j <= m; ++j)
		if (p[j] != 0) {
			(*colOfRow)[p[j] - 1] = j - 1;
			total += cost[p[j] - 1][j - 1];
		}
	return total;
}

/// The exact optimum of a sparse problem: rows x (cols + rows) dense matrix,
/// column cols + i being row i's unassigned partner, forbidden pairs costly.
double exactOptimum(const AssignmentProblem &p)
{
	const double forbidden = 1e6;
	std::vector<std::vector<double>> dense(p.rows,
	                                       std::vector<double>(p.cols + p.rows, forbidden));
	for (int i = 0; i < p.rows; ++i) {
		for (int e = p.rowStart[i]; e < p.rowStart[i + 1]; ++e)
			dense[i][p.columns[e]] = p.costs[e];
		dense[i][p.cols + i] = p.unassignedCost[i];
	}
	std::vector<int> colOfRow;
	return hungarian(dense, &colOfRow);
}

AssignmentProblem randomProblem(cv::RNG &rng, int maxSize, bool quantised)
{
	AssignmentProblem p;
	p.rows = rng.uniform(1, maxSize + 1);
	p.cols = rng.uniform(1, maxSize + 1);
	const double density = rng.uniform(0.1, 0.9);
	auto cost = [&] {
		const double c = rng.uniform(0.0, 1.0);
		return quantised ? std::round(c * 100.0) / 100.0 : c;
	};
	p.rowStart.push_back(0);
	for (int i = 0; i < p.rows; ++i) {
		for (int j = 0; j < p.cols; ++j)
			if (rng.uniform(0.0, 1.0) < density) {
				p.columns.push_back(j);
				p.costs.push_back(cost());
			}
		p.rowStart.push_back(static_cast<int>(p.columns.size()));
		p.unassignedCost.push_back(quantised ? std::round(cost() * 120.0) / 100.0
		                                     : cost() * 1.2);
	}
	return p;
}

/// Checks that an assignment is feasible and that its cost is what it claims.
void expectFeasible(const AssignmentProblem &p, const Assignment &a)
{
	ASSERT_EQ(a.columnOfRow.size(), static_cast<std::size_t>(p.rows));
	std::vector<int> owner(p.cols, -1);
	double total = 0.0;
	for (int i = 0; i < p.rows; ++i) {
		const int j = a.columnOfRow[i];
		if (j < 0) {
			total += p.unassignedCost[i];
			continue;
		}
		ASSERT_LT(j, p.cols);
		EXPECT_EQ(owner[j], -1) << "column " << j << " used twice";
		owner[j] = i;
		bool found = false;
		for (int e = p.rowStart[i]; e < p.rowStart[i + 1]; ++e)
			if (p.columns[e] == j) {
				total += p.costs[e];
				found = true;
			}
		EXPECT_TRUE(found) << "row " << i << " got non-candidate column " << j;
	}
	EXPECT_NEAR(total, a.totalCost, 1e-9);
}

TEST(Auction, RandomSmallProblemsMatchHungarian)
{
	cv::RNG rng(20260101);
	const AuctionOptions options;
	for (int t = 0; t < 300; ++t) {
		const AssignmentProblem p = randomProblem(rng, 12, false);
		auto a = solveAuction(p, options);
		ASSERT_TRUE(a.has_value()) << a.error().message;
		expectFeasible(p, *a);
		const double exact = exactOptimum(p);
		EXPECT_NEAR(a->totalCost, exact, options.costResolution * p.rows)
		        << "problem " << t << " (" << p.rows << "x" << p.cols << ")";
		EXPECT_GE(a->totalCost, exact - 1e-9);
	}
}

TEST(Auction, QuantisedCostsAreSolvedExactly)
{
	// Costs on a 0.01 grid are multiples of the resolution: the auction's
	// optimum must equal the exact one, for several epsilon factors.
	cv::RNG rng(7);
	for (double factor : { 2.0, 5.0, 10.0 }) {
		AuctionOptions options;
		options.costResolution = 0.01;
		options.epsilonFactor = factor;
		for (int t = 0; t < 100; ++t) {
			const AssignmentProblem p = randomProblem(rng, 10, true);
			auto a = solveAuction(p, options);
			ASSERT_TRUE(a.has_value()) << a.error().message;
			expectFeasible(p, *a);
			EXPECT_NEAR(a->totalCost, exactOptimum(p), 1e-9) << "factor " << factor;
		}
	}
}

TEST(Auction, EmptyProblem)
{
	AssignmentProblem p;
	auto a = solveAuction(p);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	EXPECT_TRUE(a->columnOfRow.empty());
	EXPECT_EQ(a->totalCost, 0.0);

	p.rowStart = { 0 };
	p.cols = 5;
	a = solveAuction(p);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	EXPECT_TRUE(a->columnOfRow.empty());
}

TEST(Auction, RowsWithoutCandidatesAreUnassigned)
{
	AssignmentProblem p;
	p.rows = 3;
	p.cols = 0;
	p.rowStart = { 0, 0, 0, 0 };
	p.unassignedCost = { 0.5, 0.25, 1.0 };
	auto a = solveAuction(p);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	EXPECT_EQ(a->columnOfRow, (std::vector<int> { -1, -1, -1 }));
	EXPECT_NEAR(a->totalCost, 1.75, 1e-12);
}

TEST(Auction, AllRowsPreferUnassigned)
{
	AssignmentProblem p;
	p.rows = 4;
	p.cols = 4;
	p.rowStart.push_back(0);
	for (int i = 0; i < p.rows; ++i) {
		for (int j = 0; j < p.cols; ++j) {
			p.columns.push_back(j);
			p.costs.push_back(0.5 + 0.1 * ((i + j) % 3));
		}
		p.rowStart.push_back(static_cast<int>(p.columns.size()));
		p.unassignedCost.push_back(0.2);
	}
	auto a = solveAuction(p);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	EXPECT_EQ(a->columnOfRow, (std::vector<int> { -1, -1, -1, -1 }));
	EXPECT_NEAR(a->totalCost, 0.8, 1e-12);
}

TEST(Auction, OneByOne)
{
	AssignmentProblem p;
	p.rows = 1;
	p.cols = 1;
	p.rowStart = { 0, 1 };
	p.columns = { 0 };
	p.costs = { 0.3 };
	p.unassignedCost = { 0.5 };
	auto a = solveAuction(p);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	EXPECT_EQ(a->columnOfRow, (std::vector<int> { 0 }));
	EXPECT_NEAR(a->totalCost, 0.3, 1e-12);

	p.costs = { 0.7 };
	a = solveAuction(p);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	EXPECT_EQ(a->columnOfRow, (std::vector<int> { -1 }));
	EXPECT_NEAR(a->totalCost, 0.5, 1e-12);
}

TEST(Auction, ContendedColumnGoesToTheBestRow)
{
	// Three rows want column 0; only row 1 has a cheap second choice, so the
	// optimum gives column 0 to row 2 (its unassigned cost is the highest).
	AssignmentProblem p;
	p.rows = 3;
	p.cols = 2;
	p.rowStart = { 0, 1, 3, 4 };
	p.columns = { 0, 0, 1, 0 };
	p.costs = { 0.1, 0.1, 0.2, 0.1 };
	p.unassignedCost = { 0.5, 0.9, 0.8 };
	auto a = solveAuction(p);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	expectFeasible(p, *a);
	EXPECT_NEAR(a->totalCost, exactOptimum(p), 1e-12);
	EXPECT_EQ(a->columnOfRow[1], 1);
	EXPECT_EQ(a->columnOfRow[0] + a->columnOfRow[2], -1); // one of them takes 0
	EXPECT_NEAR(a->totalCost, 0.1 + 0.2 + 0.5, 1e-12);
}

TEST(Auction, IdenticalCostsDoNotStallInAPriceWar)
{
	// 40 rows want the same 30 columns at identical cost: without epsilon
	// scaling, the price war would take about 0.4 / resolution * rows bids.
	AssignmentProblem p;
	p.rows = 40;
	p.cols = 30;
	p.rowStart.push_back(0);
	for (int i = 0; i < p.rows; ++i) {
		for (int j = 0; j < p.cols; ++j) {
			p.columns.push_back(j);
			p.costs.push_back(0.1);
		}
		p.rowStart.push_back(static_cast<int>(p.columns.size()));
		p.unassignedCost.push_back(0.5);
	}
	AuctionOptions options;
	options.maxBids = 200000;
	auto a = solveAuction(p, options);
	ASSERT_TRUE(a.has_value()) << a.error().message;
	expectFeasible(p, *a);
	EXPECT_NEAR(a->totalCost, 30 * 0.1 + 10 * 0.5, 1e-9);
}

TEST(Auction, IsDeterministic)
{
	cv::RNG rng(99);
	const AssignmentProblem p = randomProblem(rng, 12, true);
	auto a = solveAuction(p);
	auto b = solveAuction(p);
	ASSERT_TRUE(a.has_value() && b.has_value());
	EXPECT_EQ(a->columnOfRow, b->columnOfRow);
	EXPECT_EQ(a->bids, b->bids);
}

AssignmentProblem validTwoByTwo()
{
	AssignmentProblem p;
	p.rows = 2;
	p.cols = 2;
	p.rowStart = { 0, 2, 3 };
	p.columns = { 0, 1, 1 };
	p.costs = { 0.1, 0.2, 0.3 };
	p.unassignedCost = { 1.0, 1.0 };
	return p;
}

TEST(Auction, InvalidProblemsAreRejected)
{
	ASSERT_TRUE(validTwoByTwo().check().has_value());
	std::vector<AssignmentProblem> bad;
	auto add = [&](auto edit) {
		AssignmentProblem p = validTwoByTwo();
		edit(p);
		bad.push_back(p);
	};
	add([](AssignmentProblem &p) { p.rows = -1; });
	add([](AssignmentProblem &p) { p.rowStart = { 0, 2 }; });
	add([](AssignmentProblem &p) { p.rowStart = { 1, 2, 3 }; });
	add([](AssignmentProblem &p) { p.rowStart = { 0, 2, 2 }; });
	add([](AssignmentProblem &p) { p.rowStart = { 0, 3, 2 }; });
	add([](AssignmentProblem &p) { p.costs.pop_back(); });
	add([](AssignmentProblem &p) { p.costs[1] = -0.1; });
	add([](AssignmentProblem &p) { p.costs[0] = std::nan(""); });
	add([](AssignmentProblem &p) { p.costs[2] = std::numeric_limits<double>::infinity(); });
	add([](AssignmentProblem &p) { p.columns[2] = 2; });
	add([](AssignmentProblem &p) { p.columns[0] = -1; });
	add([](AssignmentProblem &p) { p.columns[0] = 1; }); // duplicate in row 0
	add([](AssignmentProblem &p) { p.unassignedCost.pop_back(); });
	add([](AssignmentProblem &p) { p.unassignedCost[0] = -1.0; });
	for (std::size_t k = 0; k < bad.size(); ++k) {
		EXPECT_FALSE(bad[k].check().has_value()) << "case " << k;
		auto a = solveAuction(bad[k]);
		ASSERT_FALSE(a.has_value()) << "case " << k;
		EXPECT_EQ(a.error().code, ErrorCode::InvalidArgument);
	}
}

TEST(Auction, InvalidOptionsAreRejected)
{
	for (auto edit : { +[](AuctionOptions &o) { o.costResolution = 0.0; },
	                   +[](AuctionOptions &o) { o.costResolution = std::nan(""); },
	                   +[](AuctionOptions &o) { o.epsilonFactor = 1.0; },
	                   +[](AuctionOptions &o) { o.maxBids = -5; } }) {
		AuctionOptions o;
		edit(o);
		EXPECT_FALSE(o.validate().ok());
		auto a = solveAuction(validTwoByTwo(), o);
		ASSERT_FALSE(a.has_value());
		EXPECT_EQ(a.error().code, ErrorCode::InvalidArgument);
	}
	AuctionOptions good;
	EXPECT_EQ(good.validate().validity, Validity::Valid);
}

TEST(Auction, CostsTooLargeForResolutionAreRejected)
{
	AssignmentProblem p = validTwoByTwo();
	p.unassignedCost[0] = 1e14;
	auto a = solveAuction(p);
	ASSERT_FALSE(a.has_value());
	EXPECT_EQ(a.error().code, ErrorCode::InvalidArgument);
}

TEST(Auction, MaxBidsBoundIsEnforced)
{
	cv::RNG rng(5);
	AssignmentProblem p = randomProblem(rng, 12, false);
	while (p.rows < 6)
		p = randomProblem(rng, 12, false);
	auto unbounded = solveAuction(p);
	ASSERT_TRUE(unbounded.has_value());
	ASSERT_GT(unbounded->bids, 2);

	AuctionOptions options;
	options.maxBids = unbounded->bids;
	EXPECT_TRUE(solveAuction(p, options).has_value());
	options.maxBids = unbounded->bids - 1;
	auto a = solveAuction(p, options);
	ASSERT_FALSE(a.has_value());
	EXPECT_EQ(a.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(a.error().message.find("maxBids"), std::string::npos);
}

/// A matching-sized problem: 8000 rows and columns scattered over a
/// 960x540 frame, each row's 12 candidates are nearby columns; its true
/// twin (90 % of the rows) is cheap, the others cost more with distance.
AssignmentProblem matchingSizedProblem(unsigned seed)
{
	cv::RNG rng(seed);
	const int n = 8000;
	AssignmentProblem p;
	p.rows = n;
	p.cols = n;
	std::vector<cv::Point2f> colPos(n);
	for (auto &c : colPos)
		c = { rng.uniform(0.f, 960.f), rng.uniform(0.f, 540.f) };
	// Columns sorted along x so that neighbours are found in a window.
	std::vector<int> order(n);
	std::iota(order.begin(), order.end(), 0);
	std::sort(order.begin(), order.end(),
	          [&](int l, int r) { return colPos[l].x < colPos[r].x; });
	std::vector<int> rank(n);
	for (int k = 0; k < n; ++k)
		rank[order[k]] = k;
	p.rowStart.push_back(0);
	for (int i = 0; i < n; ++i) {
		const bool hasTwin = rng.uniform(0.0, 1.0) < 0.9;
		std::vector<std::pair<double, int>> cand;
		const int centre = rank[i];
		for (int k = std::max(0, centre - 60); k < std::min(n, centre + 60); ++k) {
			const int j = order[k];
			if (j == i && !hasTwin)
				continue;
			const double d = cv::norm(colPos[j] - colPos[i]);
			const double c =
			        j == i ? rng.uniform(0.0, 0.25)
			               : 0.5 / (1.0 + std::exp(-0.15 * d)) * rng.uniform(0.4, 2.0);
			cand.push_back({ std::min(c, 1.0), j });
		}
		std::sort(cand.begin(), cand.end());
		cand.resize(std::min<std::size_t>(12, cand.size()));
		std::sort(cand.begin(), cand.end(),
		          [](const auto &l, const auto &r) { return l.second < r.second; });
		for (const auto &[c, j] : cand) {
			p.columns.push_back(j);
			p.costs.push_back(c);
		}
		p.rowStart.push_back(static_cast<int>(p.columns.size()));
		p.unassignedCost.push_back(0.6);
	}
	return p;
}

TEST(Auction, MatchingSizedProblemTiming)
{
	// Prints (does not assert) the time; checks feasibility and that the
	// twins are mostly found.
	const AssignmentProblem p = matchingSizedProblem(3);
	ASSERT_TRUE(p.check().has_value());
	const auto t0 = std::chrono::steady_clock::now();
	auto a = solveAuction(p);
	const auto t1 = std::chrono::steady_clock::now();
	ASSERT_TRUE(a.has_value()) << a.error().message;
	expectFeasible(p, *a);
	int unassigned = 0;
	for (int j : a->columnOfRow)
		unassigned += j < 0;
	std::printf("auction %dx%d, %zu candidates: %.2f ms, %lld bids, cost %.3f, %d unassigned\n",
	            p.rows, p.cols, p.columns.size(),
	            std::chrono::duration<double, std::milli>(t1 - t0).count(),
	            static_cast<long long>(a->bids), a->totalCost, unassigned);
	EXPECT_LT(unassigned, p.rows / 5);
}

} // namespace
} // namespace timeslice::core
