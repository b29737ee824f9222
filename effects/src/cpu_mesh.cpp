// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "cpu_mesh.h"

#include <opencv2/core/utility.hpp>

#include "timeslice/core/divergence.h"

namespace timeslice::effects::cpu_detail {

namespace {

/// floor(v / 2^kSubpixelBits) and ceil(v / 2^kSubpixelBits) for fixed-point v.
inline int64_t floorPixel(int64_t v)
{
	return v >> kSubpixelBits;
}
inline int64_t ceilPixel(int64_t v)
{
	return (v + kSubpixelOne - 1) >> kSubpixelBits;
}

/// Draws the triangles of one mesh into the rows [rowBegin, rowEnd) of a
/// layer's fragment buffer.
class BandRasteriser
{
public:
	BandRasteriser(const Mesh &mesh, Fragment *out, int width, int rowBegin, int rowEnd)
	    : mesh_(mesh), out_(out), width_(width), rowBegin_(rowBegin), rowEnd_(rowEnd)
	{}

	void run()
	{
		for (std::size_t i = std::size_t(rowBegin_) * width_;
		     i < std::size_t(rowEnd_) * width_; ++i)
			out_[i].depth = -1.0f;

		const int64_t bandLow = int64_t(rowBegin_) << kSubpixelBits;
		const int64_t bandHigh = int64_t(rowEnd_ - 1) << kSubpixelBits;
		const int cols = mesh_.cols;
		const Vertex *vertices = mesh_.vertices;
		for (int qy = 0; qy + 1 < mesh_.rows; ++qy) {
			const int32_t *low0 = &mesh_.segLow[std::size_t(qy) * mesh_.segments];
			const int32_t *low1 = low0 + mesh_.segments;
			const int32_t *high0 = &mesh_.segHigh[std::size_t(qy) * mesh_.segments];
			const int32_t *high1 = high0 + mesh_.segments;
			for (int s = 0; s < mesh_.segments; ++s) {
				// The segment's triangles lie within [low, high] in y; it
				// matters only if a pixel-centre row of the band is inside.
				if (std::max(high0[s], high1[s]) < bandLow ||
				    std::min(low0[s], low1[s]) > bandHigh)
					continue;
				const int begin = s * kSegmentQuads;
				const int end = std::min(begin + kSegmentQuads, cols - 1);
				for (int qx = begin; qx < end; ++qx) {
					const Vertex *v00 = vertices + std::size_t(qy) * cols + qx;
					const Vertex *v10 = v00 + 1;
					const Vertex *v01 = v00 + cols;
					const Vertex *v11 = v01 + 1;
					const float sx = float(qx - 1);
					const float sy = float(qy - 1);
					triangle(*v00, sx, sy, *v10, sx + 1.0f, sy, *v11, sx + 1.0f,
					         sy + 1.0f);
					triangle(*v00, sx, sy, *v11, sx + 1.0f, sy + 1.0f, *v01, sx,
					         sy + 1.0f);
				}
			}
		}
	}

private:
	static bool topLeft(int64_t ux, int64_t uy, int64_t vx, int64_t vy)
	{
		return vy < uy || (vy == uy && vx > ux);
	}

	void triangle(const Vertex &va, float sxa, float sya, const Vertex &vb0, float sxb,
	              float syb, const Vertex &vc0, float sxc, float syc)
	{
		const Vertex *vb = &vb0;
		const Vertex *vc = &vc0;
		const int64_t ax = va.x, ay = va.y;
		int64_t bx = vb->x, by = vb->y;
		int64_t cx = vc->x, cy = vc->y;
		int64_t area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
		if (area == 0)
			return;
		const int64_t px0 = std::max<int64_t>(0, ceilPixel(std::min({ ax, bx, cx })));
		const int64_t px1 =
		        std::min<int64_t>(width_ - 1, floorPixel(std::max({ ax, bx, cx })));
		const int64_t py0 =
		        std::max<int64_t>(rowBegin_, ceilPixel(std::min({ ay, by, cy })));
		const int64_t py1 =
		        std::min<int64_t>(rowEnd_ - 1, floorPixel(std::max({ ay, by, cy })));
		if (px0 > px1 || py0 > py1)
			return;
		if (area < 0) {
			std::swap(vb, vc);
			std::swap(bx, cx);
			std::swap(by, cy);
			std::swap(sxb, sxc);
			std::swap(syb, syc);
			area = -area;
		}

		// Edge u->v: E(p) = ex (p.y - u.y) - ey (p.x - u.x). Stepping one
		// pixel adds -ey * one in x and ex * one in y. The bias makes
		// "E + bias >= 0" mean "E > 0, or E == 0 on a top-left edge".
		const int64_t ex0 = cx - bx, ey0 = cy - by; // b->c, weight of a
		const int64_t ex1 = ax - cx, ey1 = ay - cy; // c->a, weight of b
		const int64_t ex2 = bx - ax, ey2 = by - ay; // a->b, weight of c
		const int64_t bias0 = topLeft(bx, by, cx, cy) ? 0 : -1;
		const int64_t bias1 = topLeft(cx, cy, ax, ay) ? 0 : -1;
		const int64_t bias2 = topLeft(ax, ay, bx, by) ? 0 : -1;
		const int64_t startX = px0 << kSubpixelBits;
		const int64_t startY = py0 << kSubpixelBits;
		int64_t row0 = ex0 * (startY - by) - ey0 * (startX - bx) + bias0;
		int64_t row1 = ex1 * (startY - cy) - ey1 * (startX - cx) + bias1;
		int64_t row2 = ex2 * (startY - ay) - ey2 * (startX - ax) + bias2;
		const int64_t stepX0 = -ey0 * kSubpixelOne, stepY0 = ex0 * kSubpixelOne;
		const int64_t stepX1 = -ey1 * kSubpixelOne, stepY1 = ex1 * kSubpixelOne;
		const int64_t stepX2 = -ey2 * kSubpixelOne, stepY2 = ex2 * kSubpixelOne;

		const double invArea = 1.0 / double(area);
		const float za = va.depth, dzb = vb->depth - za, dzc = vc->depth - za;
		const float ca = va.conn, dcb = vb->conn - ca, dcc = vc->conn - ca;
		const float ua = va.du, dub = vb->du - ua, duc = vc->du - ua;
		const float wa = va.dv, dwb = vb->dv - wa, dwc = vc->dv - wa;
		const float dsxb = sxb - sxa, dsxc = sxc - sxa;
		const float dsyb = syb - sya, dsyc = syc - sya;

		for (int64_t py = py0; py <= py1; ++py) {
			int64_t e0 = row0, e1 = row1, e2 = row2;
			Fragment *out = out_ + std::size_t(py) * width_;
			for (int64_t px = px0; px <= px1; ++px) {
				if ((e0 | e1 | e2) >= 0) {
					// Undo the bias for the weights: exact integers.
					const float lb = float(double(e1 - bias1) * invArea);
					const float lc = float(double(e2 - bias2) * invArea);
					const float z = za + lb * dzb + lc * dzc;
					Fragment &f = out[px];
					if (z > f.depth) {
						f.depth = z;
						f.sx = sxa + lb * dsxb + lc * dsxc;
						f.sy = sya + lb * dsyb + lc * dsyc;
						f.conn = ca + lb * dcb + lc * dcc;
						f.du = ua + lb * dub + lc * duc;
						f.dv = wa + lb * dwb + lc * dwc;
					}
				}
				e0 += stepX0;
				e1 += stepX1;
				e2 += stepX2;
			}
			row0 += stepY0;
			row1 += stepY1;
			row2 += stepY2;
		}
	}

	const Mesh &mesh_;
	Fragment *out_;
	int width_;
	int rowBegin_;
	int rowEnd_;
};

} // namespace

void buildMesh(const LayerInput &layer, const RenderOptions &options, Mesh &mesh)
{
	const int width = layer.field.cols;
	const int height = layer.field.rows;
	const int cols = mesh.cols;
	Vertex *vertices = mesh.vertices;
	const float scale = layer.scale;

	// Pass 1: the scaled displacement of every interior vertex.
	cv::parallel_for_(cv::Range(0, height), [&](const cv::Range &range) {
		for (int y = range.start; y < range.end; ++y) {
			const auto *f = layer.field.ptr<cv::Vec2f>(y);
			Vertex *v = vertices + std::size_t(y + 1) * cols + 1;
			for (int x = 0; x < width; ++x) {
				const bool ok = std::isfinite(f[x][0]) && std::isfinite(f[x][1]);
				v[x].du = ok ? scale * f[x][0] : 0.0f;
				v[x].dv = ok ? scale * f[x][1] : 0.0f;
			}
		}
	});

	// Pass 2: connectedness, position and depth of every vertex, the ring
	// copying its nearest interior vertex. Reads only interior du, dv, which
	// this pass does not write.
	const int r = options.connectednessRadius;
	const float floorC = options.minConnectedness;
	// The scaled interior displacement (du, dv) at field pixel (x, y).
	const auto interior = [vertices, cols](int x, int y) {
		const Vertex &v = vertices[std::size_t(y + 1) * cols + 1 + x];
		return cv::Vec2f(v.du, v.dv);
	};
	cv::parallel_for_(cv::Range(0, mesh.rows), [&](const cv::Range &range) {
		for (int vy = range.start; vy < range.end; ++vy) {
			const int sy = std::clamp(vy - 1, 0, height - 1);
			const auto *f = layer.field.ptr<cv::Vec2f>(sy);
			const Vertex *src = vertices + std::size_t(sy + 1) * cols + 1;
			Vertex *row = vertices + std::size_t(vy) * cols;
			const bool ringRow = vy == 0 || vy == mesh.rows - 1;
			for (int vx = 0; vx < cols; ++vx) {
				const int sx = std::clamp(vx - 1, 0, width - 1);
				const float u = src[sx].du;
				const float v = src[sx].dv;
				const float c = connectednessOf(
				        core::divergenceAt(interior, sx, sy, { width, height }, r));
				const bool bad = layer.allowInvalid && !(std::isfinite(f[sx][0]) &&
				                                         std::isfinite(f[sx][1]));
				Vertex &out = row[vx];
				if (ringRow || vx == 0 || vx == cols - 1) {
					out.du = u;
					out.dv = v;
				}
				const double px = std::clamp(double(vx - 1) + u, -kMaxCoordinate,
				                             kMaxCoordinate);
				const double py = std::clamp(double(vy - 1) + v, -kMaxCoordinate,
				                             kMaxCoordinate);
				out.x = cvRound(px * double(kSubpixelOne));
				out.y = cvRound(py * double(kSubpixelOne));
				out.depth = std::sqrt(u * u + v * v);
				const float conf = layer.confidence.empty()
				                           ? 1.0f
				                           : layer.confidence.ptr<float>(sy)[sx];
				out.conn = bad ? 0.0f : std::max(c, floorC) * conf;
			}
			for (int s = 0; s < mesh.segments; ++s) {
				const int begin = s * kSegmentQuads;
				const int end = std::min(begin + kSegmentQuads, cols - 1);
				int32_t low = row[begin].y;
				int32_t high = low;
				for (int vx = begin + 1; vx <= end; ++vx) {
					low = std::min(low, row[vx].y);
					high = std::max(high, row[vx].y);
				}
				mesh.segLow[std::size_t(vy) * mesh.segments + s] = low;
				mesh.segHigh[std::size_t(vy) * mesh.segments + s] = high;
			}
		}
	});
}

void rasteriseBand(const Mesh &mesh, Fragment *out, int width, int rowBegin, int rowEnd)
{
	BandRasteriser(mesh, out, width, rowBegin, rowEnd).run();
}

} // namespace timeslice::effects::cpu_detail
