// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The simplified mesh of the GL renderer (effects/src/gl_mesh.cpp), checked
// in the vertex grid without GL: it must tile the padded grid exactly
// (watertight, no overlap) and interpolate the grid within the tolerance of
// the per-pixel mesh (at every vertex and half-pixel step it covers), for
// image sizes with and without margins, across motion discontinuities and on
// smooth motion where the quadtree merges.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "gl_mesh.h"

namespace timeslice::effects {
namespace {

/// (u, v, div, confidence) per pixel from \p motion(x, y) and
/// \p divergence(x, y) (0 by default).
template <typename Motion>
cv::Mat attributes(
        cv::Size size, Motion motion, float (*divergence)(int, int) = [](int, int) { return 0.0f; })
{
	cv::Mat m(size, CV_32FC4);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x) {
			const cv::Vec2f d = motion(x, y);
			m.at<cv::Vec4f>(y, x) = cv::Vec4f(d[0], d[1], divergence(x, y), 1.0f);
		}
	return m;
}

/// Calls \p f(px, py, l0, l1, l2) at every point of the grid refined by
/// \p steps per quad inside the triangle (x, y) (of determinant \p det, not
/// zero), with its barycentric coordinates.
template <typename F>
void forEachPointIn(const int (&x)[3], const int (&y)[3], double det, int steps, F f)
{
	const int x0 = std::min({ x[0], x[1], x[2] }), x1 = std::max({ x[0], x[1], x[2] });
	const int y0 = std::min({ y[0], y[1], y[2] }), y1 = std::max({ y[0], y[1], y[2] });
	for (int hy = steps * y0; hy <= steps * y1; ++hy)
		for (int hx = steps * x0; hx <= steps * x1; ++hx) {
			const double px = double(hx) / steps, py = double(hy) / steps;
			const double l1 =
			        ((px - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (py - y[0])) / det;
			const double l2 =
			        ((x[1] - x[0]) * (py - y[0]) - (px - x[0]) * (y[1] - y[0])) / det;
			const double l0 = 1.0 - l1 - l2;
			if (l0 >= -1e-9 && l1 >= -1e-9 && l2 >= -1e-9)
				f(px, py, l0, l1, l2);
		}
}

/// The largest difference, over the grid vertices inside the mesh's
/// triangles, between the connectedness 1 - div^2 (clamped to [0, 1]) that
/// the renderer computes at the triangle's vertices and interpolates, and
/// the vertex's own, which the per-pixel mesh draws.
double worstConnectedness(const std::vector<uint32_t> &indices, const cv::Mat &field)
{
	const int cols = field.cols + 2;
	auto connectedness = [&](int vx, int vy) {
		const float div = field.at<cv::Vec4f>(std::clamp(vy - 1, 0, field.rows - 1),
		                                      std::clamp(vx - 1, 0, field.cols - 1))[2];
		return std::clamp(1.0 - double(div) * div, 0.0, 1.0);
	};
	double worst = 0.0;
	for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
		int x[3], y[3];
		for (int e = 0; e < 3; ++e) {
			x[e] = int(indices[t + e] % uint32_t(cols));
			y[e] = int(indices[t + e] / uint32_t(cols));
		}
		const double det =
		        double(x[1] - x[0]) * (y[2] - y[0]) - double(x[2] - x[0]) * (y[1] - y[0]);
		forEachPointIn(
		        x, y, det, 1, [&](double px, double py, double l0, double l1, double l2) {
			        const double c = l0 * connectedness(x[0], y[0]) +
			                         l1 * connectedness(x[1], y[1]) +
			                         l2 * connectedness(x[2], y[2]);
			        worst = std::max(worst,
			                         std::abs(c - connectedness(int(px), int(py))));
		        });
	}
	return worst;
}

struct MeshCheck {
	std::size_t triangles = 0;
	double area = 0.0; ///< sum of the triangles' areas in the vertex grid
	int badEdges = 0; ///< edges not shared by exactly two triangles (one on the border)
	int degenerate = 0; ///< triangles of zero area
	double worstError = 0.0; ///< largest |u, v - the per-pixel mesh's| at half-pixel steps
};

MeshCheck check(const std::vector<uint32_t> &indices, const cv::Mat &field)
{
	const int cols = field.cols + 2, rows = field.rows + 2;
	auto value = [&](int vx, int vy) {
		return field.at<cv::Vec4f>(std::clamp(vy - 1, 0, field.rows - 1),
		                           std::clamp(vx - 1, 0, field.cols - 1));
	};
	MeshCheck result;
	result.triangles = indices.size() / 3;
	std::map<std::pair<uint32_t, uint32_t>, int> edges;
	for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
		int x[3], y[3];
		for (int e = 0; e < 3; ++e) {
			uint32_t a = indices[t + e], b = indices[t + (e + 1) % 3];
			edges[{ std::min(a, b), std::max(a, b) }]++;
			x[e] = int(indices[t + e] % uint32_t(cols));
			y[e] = int(indices[t + e] / uint32_t(cols));
		}
		const double det =
		        double(x[1] - x[0]) * (y[2] - y[0]) - double(x[2] - x[0]) * (y[1] - y[0]);
		if (det == 0.0) {
			++result.degenerate;
			continue;
		}
		result.area += std::abs(det) / 2.0;
		// Every vertex and every midpoint of a quad's sides and diagonal
		// (half-pixel steps) inside the triangle, against the per-pixel
		// mesh's interpolation there: a strip across a discontinuity is
		// stretched, so its inside counts as much as its vertices.
		forEachPointIn(
		        x, y, det, 2, [&](double px, double py, double l0, double l1, double l2) {
			        // The reference quad's triangle: (v00, v10, v11) where
			        // fx >= fy, else (v00, v11, v01).
			        const int qx = std::min(int(px), cols - 2),
			                  qy = std::min(int(py), rows - 2);
			        const double fx = px - qx, fy = py - qy;
			        for (int c = 0; c < 2; ++c) {
				        const double v = l0 * value(x[0], y[0])[c] +
				                         l1 * value(x[1], y[1])[c] +
				                         l2 * value(x[2], y[2])[c];
				        const double v00 = value(qx, qy)[c],
				                     v11 = value(qx + 1, qy + 1)[c];
				        const double want =
				                fx >= fy
				                        ? v00 + fx * (value(qx + 1, qy)[c] - v00) +
				                                  fy * (v11 - value(qx + 1, qy)[c])
				                        : v00 + fy * (value(qx, qy + 1)[c] - v00) +
				                                  fx * (v11 - value(qx, qy + 1)[c]);
				        result.worstError =
				                std::max(result.worstError, std::abs(v - want));
			        }
		        });
	}
	for (const auto &[edge, uses] : edges) {
		const int ax = int(edge.first % uint32_t(cols)),
		          ay = int(edge.first / uint32_t(cols));
		const int bx = int(edge.second % uint32_t(cols)),
		          by = int(edge.second / uint32_t(cols));
		const bool border = (ax == bx && (ax == 0 || ax == cols - 1)) ||
		                    (ay == by && (ay == 0 || ay == rows - 1));
		if (uses != (border ? 1 : 2))
			++result.badEdges;
	}
	return result;
}

/// How many triangles' bounding boxes in the vertex grid (x0, x1, y0, y1)
/// satisfy \p test.
template <typename Test>
int countTriangles(const std::vector<uint32_t> &indices, int cols, Test test)
{
	int count = 0;
	for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
		int x0 = cols, x1 = 0, y0 = std::numeric_limits<int>::max(), y1 = 0;
		for (int e = 0; e < 3; ++e) {
			const int x = int(indices[t + e] % uint32_t(cols));
			const int y = int(indices[t + e] / uint32_t(cols));
			x0 = std::min(x0, x), x1 = std::max(x1, x);
			y0 = std::min(y0, y), y1 = std::max(y1, y);
		}
		count += test(x0, x1, y0, y1);
	}
	return count;
}

// As the renderer's default: 0.1 px, the connectedness within 0.1 / 16.
const cv::Vec4f kTolerance(0.1f, 0.1f, 0.1f / 16.0f, 0.0f);

TEST(GlMesh, ZeroToleranceIsThePerPixelMesh)
{
	const cv::Mat field = attributes(
	        cv::Size(7, 5), [](int x, int y) { return cv::Vec2f(0.5f * x, -0.25f * y); });
	const std::vector<cv::Mat> fields { field };
	const std::vector<uint32_t> indices = meshIndices(7, 5, fields, cv::Vec4f(0.0f), 8, 64);
	ASSERT_EQ(indices.size(), std::size_t(8 * 6 * 6));
	// Quad (qx, qy) row-major: (v00, v10, v11), (v00, v11, v01).
	const uint32_t cols = 9;
	for (uint32_t qy = 0; qy < 6; ++qy)
		for (uint32_t qx = 0; qx < 8; ++qx) {
			const std::size_t at = (qy * 8 + qx) * 6;
			const uint32_t v00 = qy * cols + qx;
			const std::vector<uint32_t> want { v00, v00 + 1,        v00 + cols + 1,
				                           v00, v00 + cols + 1, v00 + cols };
			EXPECT_TRUE(
			        std::equal(want.begin(), want.end(), indices.begin() + long(at)))
			        << "quad " << qx << ", " << qy;
		}
}

TEST(GlMesh, TilesTheGridAndInterpolatesWithinTheTolerance)
{
	struct Case {
		const char *name;
		cv::Size size;
		// 0 affine, 1 a discontinuity that tears (the far side moves away),
		// 2 smooth but curved, 3 a tearing discontinuity whose jump changes
		// along it (shear), 4 one that folds (the near side moves over the
		// far one), 5 a translation.
		int motion;
	};
	// 331 x 251: quads between pixels 330 x 250, margins 2 (blocks of 8);
	// 336 x 256: margins 7 (an even strip of 6 and an odd column).
	const Case cases[] = {
		{ "affine, margins 2", cv::Size(331, 251), 0 },
		{ "affine, margins 7", cv::Size(336, 256), 0 },
		{ "discontinuity", cv::Size(336, 256), 1 },
		{ "curved", cv::Size(331, 256), 2 },
		{ "sheared discontinuity", cv::Size(331, 251), 3 },
		{ "folding discontinuity", cv::Size(331, 251), 4 },
		{ "translation", cv::Size(331, 251), 5 },
		{ "smaller than a block", cv::Size(6, 5), 0 },
	};
	for (const Case &c : cases) {
		const cv::Mat field = attributes(c.size, [&](int x, int y) {
			switch (c.motion) {
			case 0:
				return cv::Vec2f(0.02f * x + 1.5f, -0.01f * y + 0.003f * x);
			case 1:
				return cv::Vec2f(x > 150 && y > 60 && y < 170 ? 6.0f : 0.5f, 0.0f);
			case 2:
				return cv::Vec2f(3.0f * std::sin(0.02f * x),
				                 2.0f * std::cos(0.03f * y));
			case 3:
				return x > 150 ? cv::Vec2f(130.0f, 1.0f)
				               : cv::Vec2f(0.5f + 0.5f * y, 0.02f * x);
			case 4:
				return cv::Vec2f(x > 150 ? 0.5f : 6.0f, 0.0f);
			default:
				return cv::Vec2f(2.5f, -1.25f);
			}
		});
		const std::vector<cv::Mat> fields { field };
		for (const int blockSize : { 2, 8 }) {
			const std::vector<uint32_t> indices = meshIndices(
			        c.size.width, c.size.height, fields, kTolerance, blockSize, 64);
			const MeshCheck m = check(indices, field);
			const double full = double(c.size.width + 1) * (c.size.height + 1);
			const double share = double(m.triangles) / (2.0 * full);
			std::printf("%s, blocks of %d: %zu triangles (%.1f%% of the per-pixel "
			            "mesh), worst error %.4f\n",
			            c.name, blockSize, m.triangles, 100.0 * share, m.worstError);
			const std::string name =
			        std::string(c.name) + ", blocks of " + std::to_string(blockSize);
			EXPECT_EQ(m.degenerate, 0) << name;
			EXPECT_EQ(m.badEdges, 0) << name;
			EXPECT_DOUBLE_EQ(m.area, full) << name;
			// Each vertex is within the tolerance of its cell's linear
			// function, which interpolates the grid within it: twice the
			// tolerance.
			EXPECT_LE(m.worstError, 2.0 * 0.1 + 1e-5) << name;
			if (c.motion == 0 && c.size.width > 100) {
				// Affine motion: fans of up to 64 pixels, the margins
				// as fans and strips too; the ring around the image
				// stays per pixel (1.4% here), as its motion is not
				// constant. Margins of 7 per pixel would add 7%.
				EXPECT_LT(share, 0.04) << name;
			}
			if (c.motion == 5) {
				// Constant motion: the ring as strips too.
				EXPECT_LT(share, 0.02) << name;
			}
			if (c.motion == 0) {
				// Motion that changes along the border: the ring per
				// pixel, every triangle on the outer side one quad
				// long.
				const int cols = c.size.width + 2, rows = c.size.height + 2;
				const int outerLong = countTriangles(
				        indices, cols, [&](int x0, int x1, int y0, int y1) {
					        const bool outer = x0 == 0 || y0 == 0 ||
					                           x1 == cols - 1 || y1 == rows - 1;
					        return outer && (x1 - x0 > 1 || y1 - y0 > 1);
				        });
				EXPECT_EQ(outerLong, 0) << name;
			}
			if (c.motion == 1) {
				// A straight jump: strips one pixel wide across it and
				// beside it (per-pixel quads there instead: 4.4% with
				// blocks of 2, 5.8% with blocks of 8).
				EXPECT_LT(share, blockSize == 2 ? 0.04 : 0.025) << name;
			}
			if (c.motion == 4) {
				// No strip across a fold: every triangle with vertices
				// on both sides of the jump (vertex columns 151 and
				// 152) spans one row at most.
				const int acrossLong = countTriangles(
				        indices, c.size.width + 2,
				        [](int x0, int x1, int y0, int y1) {
					        return x0 <= 151 && x1 >= 152 && y1 - y0 > 1;
				        });
				EXPECT_EQ(acrossLong, 0) << name;
			}
		}
	}
}

TEST(GlMesh, ConnectednessStaysWithinItsTolerance)
{
	// Affine motion, so only the divergence limits the cells: near 0 on the
	// left (where the connectedness hardly changes with it), strong and
	// curved on the right. Then a linear ramp of the divergence through 1,
	// where the connectedness clamps to 0: linear, so only the clamp's bend
	// limits the cells there.
	const cv::Size size(331, 251);
	auto motion = [](int x, int y) { return cv::Vec2f(0.01f * x, 0.02f * y); };
	const cv::Mat curved = attributes(size, motion, [](int x, int y) {
		return x < 120 ? 0.01f * std::sin(0.05f * y)
		               : 0.6f * std::sin(0.03f * x) * std::cos(0.02f * y);
	});
	const cv::Mat ramp =
	        attributes(size, motion, [](int x, int) { return 0.8f + 0.4f * x / 330.0f; });
	const std::pair<const char *, cv::Mat> cases[] = { { "curved", curved }, { "ramp", ramp } };
	for (const auto &[name, field] : cases)
		for (const int blockSize : { 2, 8 }) {
			const std::vector<cv::Mat> fields { field };
			const std::vector<uint32_t> indices = meshIndices(
			        size.width, size.height, fields, kTolerance, blockSize, 64);
			const double worst = worstConnectedness(indices, field);
			const double share = double(indices.size() / 3) /
			                     (2.0 * (size.width + 1) * (size.height + 1));
			std::printf("%s, blocks of %d: %.1f%% of the triangles, worst "
			            "connectedness error %.5f\n",
			            name, blockSize, 100.0 * share, worst);
			// Within the tolerance at every vertex of a cell; a fan's
			// side takes its neighbours' corners too, which may double
			// it.
			EXPECT_LE(worst, 2.0 * kTolerance[2])
			        << name << ", blocks of " << blockSize;
			EXPECT_LT(share, 0.08) << name << ", blocks of " << blockSize;
		}
}

} // namespace
} // namespace timeslice::effects
