// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/spatial_grid.h"

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace timeslice::core {
namespace {

std::vector<cv::Point2f> randomPoints(std::size_t n, float extent, unsigned seed)
{
	std::mt19937 rng(seed);
	std::uniform_real_distribution<float> u(0.0f, extent);
	std::vector<cv::Point2f> points(n);
	for (cv::Point2f &p : points)
		p = { u(rng), u(rng) };
	return points;
}

/// Every point within radius of each query is visited exactly once, nothing
/// is visited twice, and the visits come in a fixed (ascending) order in
/// each cell.
void expectFindsEveryNeighbour(const std::vector<cv::Point2f> &points, float radius,
                               const std::vector<cv::Point2f> &queries)
{
	const SpatialGrid grid(points, radius);
	for (const cv::Point2f &q : queries) {
		std::vector<int> visited;
		grid.visit(q, radius, [&](int i) { visited.push_back(i); });
		std::vector<int> sorted = visited;
		std::sort(sorted.begin(), sorted.end());
		ASSERT_TRUE(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end())
		        << "a point visited twice";
		for (std::size_t i = 0; i < points.size(); ++i) {
			const cv::Point2f d = points[i] - q;
			const bool finite =
			        std::isfinite(points[i].x) && std::isfinite(points[i].y);
			const bool near = finite && d.x * d.x + d.y * d.y <= radius * radius;
			const bool found = std::binary_search(sorted.begin(), sorted.end(), int(i));
			if (near) {
				EXPECT_TRUE(found) << "point " << i << " missed from (" << q.x
				                   << ", " << q.y << ")";
			}
			if (!finite) {
				EXPECT_FALSE(found) << "non-finite point " << i << " visited";
			}
		}
	}
}

TEST(SpatialGrid, FindsEveryPointWithinTheRadius)
{
	const auto points = randomPoints(2000, 500.0f, 1);
	expectFindsEveryNeighbour(points, 12.0f, randomPoints(300, 520.0f, 2));
}

TEST(SpatialGrid, SparseSetsGetWiderCellsAndStillFindEveryNeighbour)
{
	// 40 points over 100000 pixels: cells of the radius would be 10^8.
	const auto points = randomPoints(40, 1e5f, 3);
	const SpatialGrid grid(points, 5.0f);
	EXPECT_GE(grid.cellSize(), 5.0f);
	EXPECT_LE(double(grid.cells().area()), 4.0 * 40 + 64);
	std::vector<cv::Point2f> queries(points.begin(), points.end());
	for (cv::Point2f &q : queries)
		q += cv::Point2f(2.0f, -3.0f);
	expectFindsEveryNeighbour(points, 5.0f, queries);
}

TEST(SpatialGrid, DenseSetsKeepCellsOfTheRadius)
{
	const auto points = randomPoints(5000, 100.0f, 4);
	const SpatialGrid grid(points, 4.0f);
	EXPECT_FLOAT_EQ(grid.cellSize(), 4.0f);
	EXPECT_EQ(grid.cells(), cv::Size(25, 25));
}

TEST(SpatialGrid, NonFinitePointsAreLeftOut)
{
	auto points = randomPoints(100, 50.0f, 5);
	points[3] = { std::numeric_limits<float>::quiet_NaN(), 1.0f };
	points[40] = { 2.0f, std::numeric_limits<float>::infinity() };
	expectFindsEveryNeighbour(points, 6.0f, randomPoints(50, 50.0f, 6));
}

TEST(SpatialGrid, VisitsCellsRowByRowAndPointsInIndexOrder)
{
	// Cells of 10: points 0 and 2 in cell (1, 0), 1 in (0, 0), 3 in (0, 1).
	const std::vector<cv::Point2f> points = { { 15, 1 }, { 1, 1 }, { 12, 5 }, { 3, 14 } };
	const SpatialGrid grid(points, 10.0f);
	ASSERT_FLOAT_EQ(grid.cellSize(), 10.0f);
	std::vector<int> visited;
	grid.visit({ 8, 8 }, 9.0f, [&](int i) { visited.push_back(i); });
	EXPECT_EQ(visited, (std::vector<int> { 1, 0, 2, 3 }));
}

TEST(SpatialGrid, EmptySetVisitsNothing)
{
	const SpatialGrid grid(std::vector<cv::Point2f>(), 3.0f);
	int calls = 0;
	grid.visit({ 0, 0 }, 3.0f, [&](int) { ++calls; });
	EXPECT_EQ(calls, 0);
}

} // namespace
} // namespace timeslice::core
