// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/cpu_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <optional>
#include <span>
#include <string>
#include <utility>

#include "timeslice/core/bilinear.h"
#include "timeslice/core/divergence.h"
#include "timeslice/effects/confidence.h"

/*
 * CPU reference of the interpolation renderer (seed paper ch. 5).
 *
 * This file is the specification a GPU implementation (vertex + fragment
 * shader) is tested against, so every step is defined exactly here.
 *
 * Coordinates. Image coordinates put pixel (x, y) (column x, row y, y down)
 * at the point (x, y): integer coordinates are pixel centres. A GL renderer
 * using window coordinates with centres at half integers adds 0.5 to the
 * vertex positions and must not flip y (upload rows as-is and read them back
 * as-is), otherwise the tie rule below is mirrored.
 *
 * Mesh. Each layer i (image I, scaled displacement D, weight w) is a regular
 * triangle mesh with one vertex per source pixel centre, padded by one ring of
 * vertices: vertex (x, y) for x in [-1, W], y in [-1, H]. A padded vertex takes
 * the displacement, connectedness and depth of the nearest image pixel
 * (clamp to edge); its texture coordinate is its own (x, y), which sampling
 * clamps to the image, i.e. CLAMP_TO_EDGE. The ring makes an undisplaced mesh
 * cover every output pixel (vertices at pixel centres alone would leave the
 * last column and row on the excluded side of the top-left rule) and extends
 * the image by one replicated pixel where it moves away from a border.
 * Vertex position: P = (x, y) + D(clamp(x), clamp(y)), snapped to a fixed-point
 * grid of 1/256 pixel (round to nearest, ties to even, as cvRound) and clamped
 * to +-2^20 pixels. Vertex attributes: texture coordinate (x, y), depth
 * z = |D| (Euclidean length, float), connectedness c (below) and D itself.
 *
 * Triangles. The quad with top-left vertex v00 = (x, y) and v10 = (x+1, y),
 * v01 = (x, y+1), v11 = (x+1, y+1) is split along the v00-v11 diagonal into
 * T0 = (v00, v10, v11) and T1 = (v00, v11, v01). Global triangle order is quad
 * row-major (y, then x, from the padded corner (-1, -1)), T0 before T1. That
 * is the index-buffer order a GPU draws in.
 *
 * Rasterisation. With positions in 1/256 pixel and integer arithmetic, the
 * signed doubled area is A = (b - a) x (c - a) (x = 2D cross product,
 * u.x v.y - u.y v.x). A == 0: the triangle is dropped. A < 0 (the triangle was
 * flipped by a fold-over): b and c are swapped so that A > 0; both orientations
 * are drawn (no culling). The edge function of edge u->v at point p is
 * E_uv(p) = (v.x - u.x)(p.y - u.y) - (v.y - u.y)(p.x - u.x), exact in int64.
 * Pixel centre p is covered iff for each of the edges a->b, b->c, c->a:
 * E > 0, or E == 0 and the edge is a top or left edge, where (y down, A > 0)
 * an edge u->v is "left" if v.y < u.y and "top" if v.y == u.y and v.x > u.x.
 * This is the Direct3D / Vulkan top-left rule; because the arithmetic is exact
 * and a shared edge is seen as u->v by one triangle and v->u by the other,
 * every pixel centre inside a watertight region is covered exactly once.
 *
 * Interpolation. Barycentric weights l_b = E_ca(p) / A and l_c = E_ab(p) / A,
 * computed as float(double(E) * (1.0 / double(A))) (exactly 0 or 1 at the
 * vertices); an attribute is q(p) = q_a + l_b (q_b - q_a) + l_c (q_c - q_a) in
 * float (screen-linear, "noperspective"), which is exact at the vertices. This gives the texture
 * coordinate s(p), the depth z(p), the connectedness c(p) and the warped displacement D(p).
 *
 * Regions are half-open, as with any fill rule: where a region folds over,
 * its right (or bottom) boundary vertex lies on an edge that both the region
 * and the flipped triangles beyond it exclude, so that pixel shows what is
 * behind. Its left (top) boundary vertex is drawn.
 *
 * Depth rule. Within a layer, a fragment replaces the stored one iff
 * z(p) > stored z (strictly: "faster in front", seed 5.2; on a tie the first
 * fragment in global triangle order stays, as with GL_GREATER). Layers have
 * separate depth buffers; each layer keeps one winning fragment per pixel.
 *
 * Sampling. The winner's colour is the bilinear sample of I at s(p): with
 * s clamped to [0, W-1] x [0, H-1], x0 = floor(s.x), fx = s.x - x0,
 * x1 = min(x0 + 1, W - 1) (same for y), colour =
 * (1-fy)((1-fx) I(x0,y0) + fx I(x1,y0)) + fy((1-fx) I(x0,y1) + fx I(x1,y1))
 * in float, per channel, on 0..255 values. Hardware GL_LINEAR quantises the
 * weights (often to 8 bits); a shader should filter by hand with texelFetch
 * to match to well below one grey level. Sampling the winner once is the same
 * as sampling in the fragment shader before the depth test.
 *
 * Connectedness (eq. 5.3). c = 1 - div(D)^2 clamped to [0, 1], where
 * div(D)(x, y) = (D.u(x+r, y) - D.u(x-r, y)) / (2r) + (D.v(x, y+r) - D.v(x, y-r)) / (2r)
 * with r = connectednessRadius and indices clamped to the image (the
 * denominator stays 2r). D is the scaled displacement, so c depends on alpha
 * like in the paper. The renderer floors c at minConnectedness, except at
 * vertices whose field entry was invalid (NaN in interpolatePair), which get
 * c = 0 and zero motion.
 *
 * Blend (eq. 5.4 - 5.5, N layers). Layers with w = 0 are not drawn. For each
 * output pixel p, over the layers that cover p:
 *   out(p) = sum_i w_i c_i(p) I_i(s_i(p)) / sum_i w_i c_i(p)
 * accumulated in float in layer order. If the denominator is 0 (no layer
 * covers p, or all covering fragments have c = 0), out(p) is the weighted
 * average of the layers' un-warped pixels, sum_i w_i I_i(p).
 *
 * Feathering (5.3, when enabled). A pixel p is marked if some drawn layer
 * covers p and one of its 4-neighbours q and |D_i(p) - D_i(q)| >
 * featherThreshold (Euclidean, on the interpolated warped displacement). The
 * mark is dilated by one pixel (3x3). At marked pixels only, the float blend
 * is replaced by its 3x3 binomial low-pass ([1 2 1]^T [1 2 1] / 16, indices
 * clamped to the image), reading the unfiltered blend. All other pixels are
 * unchanged, so no pixel farther than two pixels from a discontinuity changes.
 *
 * Output. Each channel is rounded to the nearest integer (ties to even, as
 * cvRound) and saturated to 0..255, CV_8UC3.
 *
 * Parallelism. The output is split into fixed bands of 16 rows. A band draws,
 * in global triangle order, every triangle whose bounding box reaches its rows,
 * into its own rows only. Triangles are binned hierarchically: each quad row is
 * cut into segments of 64 quads whose output row range is precomputed; a band
 * skips the segments that miss it and clips each triangle's bounding box to
 * its rows. A pixel's result depends only on the ordered triangles covering it,
 * so the output is identical for any thread count. The per-pixel passes
 * (connectedness, accumulation, blend, feathering) have no cross-pixel writes.
 *
 * Memory. The working buffers (mesh, per-layer fragments, accumulators, about
 * 70 bytes per pixel) are kept per calling thread and reused by later calls
 * of the same size or smaller.
 */

namespace timeslice::effects {
namespace {

constexpr int kSubpixelBits = 8;
constexpr int64_t kSubpixelOne = int64_t { 1 } << kSubpixelBits;
constexpr double kMaxCoordinate = double(1 << 20);
constexpr int kBandRows = 16;
constexpr int kSegmentQuads = 64;

/// One layer as the renderer sees it, after validation. The displacement
/// drawn is scale * field; with allowInvalid, entries with a non-finite
/// component become zero motion with zero connectedness.
struct LayerInput {
	cv::Mat image; ///< CV_8UC3.
	cv::Mat field; ///< CV_32FC2.
	float scale = 1.0f;
	float weight = 0.0f;
	bool allowInvalid = false;
	cv::Mat confidence; ///< CV_32F in [0, 1] or empty (all 1).
};

template <typename T> std::unique_ptr<T[]> uninitialised(std::size_t n)
{
	return std::make_unique_for_overwrite<T[]>(n);
}

/// floor(v / 2^kSubpixelBits) and ceil(v / 2^kSubpixelBits) for fixed-point v.
inline int64_t floorPixel(int64_t v)
{
	return v >> kSubpixelBits;
}
inline int64_t ceilPixel(int64_t v)
{
	return (v + kSubpixelOne - 1) >> kSubpixelBits;
}

/// Eq. 5.3 from the divergence (core::divergenceAt()). Shared by
/// connectedness() and the mesh so that both give the same bits.
inline float connectednessOf(float div)
{
	const float value = 1.0f - div * div;
	// A non-finite divergence (NaN or inf input) means no reliable mesh.
	return std::isfinite(value) ? std::clamp(value, 0.0f, 1.0f) : 0.0f;
}

struct Vertex {
	int32_t x, y; ///< Output position, 1/256 pixel.
	float depth, conn, du, dv;
};

/// Winning fragment of one layer at one pixel (depth < 0: not covered).
struct Fragment {
	float depth, sx, sy, conn, du, dv;
};

/// Blend accumulators of one pixel.
struct Accumulator {
	cv::Vec3f num;
	float den;
};

/// A grow-only buffer: the renderer's working memory (about 70 bytes per
/// pixel) is kept per calling thread, because first-touch page faults on
/// fresh allocations cost as much as the rendering itself.
template <typename T> class ScratchBuffer
{
public:
	T *get(std::size_t n)
	{
		if (n > size_) {
			data_.reset();
			data_ = uninitialised<T>(n);
			size_ = n;
		}
		return data_.get();
	}

private:
	std::unique_ptr<T[]> data_;
	std::size_t size_ = 0;
};

struct Scratch {
	ScratchBuffer<Vertex> vertices;
	ScratchBuffer<int32_t> segLow, segHigh;
	ScratchBuffer<Fragment> fragments;
	ScratchBuffer<Accumulator> accumulators;
	ScratchBuffer<uint8_t> marks;
};

/// Padded mesh of one layer: (W + 2) x (H + 2) vertices.
struct Mesh {
	int cols = 0;
	int rows = 0;
	int segments = 0; ///< Segments of kSegmentQuads quads per quad row.
	Vertex *vertices = nullptr;
	/// Per vertex row and segment: lowest and highest fixed-point y of the
	/// segment's vertices in that row.
	int32_t *segLow = nullptr;
	int32_t *segHigh = nullptr;

	Mesh(int width, int height, Scratch &scratch)
	    : cols(width + 2), rows(height + 2),
	      segments((cols - 1 + kSegmentQuads - 1) / kSegmentQuads),
	      vertices(scratch.vertices.get(std::size_t(cols) * rows)),
	      segLow(scratch.segLow.get(std::size_t(rows) * segments)),
	      segHigh(scratch.segHigh.get(std::size_t(rows) * segments))
	{}
};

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

cv::Mat render(std::span<const LayerInput> layers, const RenderOptions &options)
{
	const int width = layers.front().image.cols;
	const int height = layers.front().image.rows;
	const std::size_t pixels = std::size_t(width) * height;

	thread_local Scratch scratch;
	Accumulator *acc = scratch.accumulators.get(pixels);
	uint8_t *marks = scratch.marks.get(pixels);
	Fragment *frags = scratch.fragments.get(pixels);
	Mesh mesh(width, height, scratch);
	const float threshold2 = options.featherThreshold * options.featherThreshold;
	const int bands = (height + kBandRows - 1) / kBandRows;

	cv::parallel_for_(cv::Range(0, height), [&](const cv::Range &range) {
		for (std::size_t p = std::size_t(range.start) * width;
		     p < std::size_t(range.end) * width; ++p) {
			acc[p] = Accumulator { cv::Vec3f(0.0f, 0.0f, 0.0f), 0.0f };
			marks[p] = 0;
		}
	});

	for (const LayerInput &layer : layers) {
		if (!(layer.weight > 0.0f))
			continue;
		buildMesh(layer, options, mesh);
		cv::parallel_for_(
		        cv::Range(0, bands),
		        [&](const cv::Range &range) {
			        for (int band = range.start; band < range.end; ++band)
				        BandRasteriser(mesh, frags, width, band * kBandRows,
				                       std::min(height, (band + 1) * kBandRows))
				                .run();
		        },
		        bands);

		const float w = layer.weight;
		cv::parallel_for_(cv::Range(0, height), [&](const cv::Range &range) {
			for (int y = range.start; y < range.end; ++y) {
				const std::size_t row = std::size_t(y) * width;
				for (int x = 0; x < width; ++x) {
					const std::size_t p = row + x;
					const Fragment &f = frags[p];
					if (f.depth < 0.0f)
						continue;
					const float wc = w * f.conn;
					if (wc > 0.0f) {
						acc[p].num += wc * core::sampleBilinear<cv::Vec3b>(
						                           layer.image, f.sx, f.sy);
						acc[p].den += wc;
					}
					if (!options.feather || marks[p])
						continue;
					const auto differs = [&](std::size_t q) {
						if (frags[q].depth < 0.0f)
							return false;
						const float a = f.du - frags[q].du;
						const float b = f.dv - frags[q].dv;
						return a * a + b * b > threshold2;
					};
					if ((x > 0 && differs(p - 1)) ||
					    (x + 1 < width && differs(p + 1)) ||
					    (y > 0 && differs(p - width)) ||
					    (y + 1 < height && differs(p + width)))
						marks[p] = 1;
				}
			}
		});
	}

	// The blend at pixel q, or the un-warped fallback where nothing counts.
	const auto resolved = [&](std::size_t q) {
		if (acc[q].den > 0.0f)
			return cv::Vec3f(acc[q].num * (1.0f / acc[q].den));
		cv::Vec3f fallback(0.0f, 0.0f, 0.0f);
		for (const LayerInput &layer : layers) {
			const cv::Vec3b &c =
			        layer.image.at<cv::Vec3b>(int(q / width), int(q % width));
			fallback += layer.weight * cv::Vec3f(c[0], c[1], c[2]);
		}
		return fallback;
	};
	cv::Mat out(height, width, CV_8UC3);
	cv::parallel_for_(cv::Range(0, height), [&](const cv::Range &range) {
		for (int y = range.start; y < range.end; ++y) {
			const std::size_t ym = std::size_t(std::max(y - 1, 0)) * width;
			const std::size_t y0 = std::size_t(y) * width;
			const std::size_t yp = std::size_t(std::min(y + 1, height - 1)) * width;
			auto *o = out.ptr<cv::Vec3b>(y);
			for (int x = 0; x < width; ++x) {
				const std::size_t xm = std::size_t(std::max(x - 1, 0));
				const std::size_t xp = std::size_t(std::min(x + 1, width - 1));
				cv::Vec3f c = resolved(y0 + x);
				if (options.feather &&
				    (marks[ym + xm] | marks[ym + x] | marks[ym + xp] |
				     marks[y0 + xm] | marks[y0 + x] | marks[y0 + xp] |
				     marks[yp + xm] | marks[yp + x] | marks[yp + xp])) {
					const auto &n = resolved;
					const cv::Vec3f top =
					        n(ym + xm) + 2.0f * n(ym + x) + n(ym + xp);
					const cv::Vec3f mid =
					        n(y0 + xm) + 2.0f * n(y0 + x) + n(y0 + xp);
					const cv::Vec3f bottom =
					        n(yp + xm) + 2.0f * n(yp + x) + n(yp + xp);
					c = (top + 2.0f * mid + bottom) * (1.0f / 16.0f);
				}
				o[x] = cv::Vec3b(cv::saturate_cast<uint8_t>(c[0]),
				                 cv::saturate_cast<uint8_t>(c[1]),
				                 cv::saturate_cast<uint8_t>(c[2]));
			}
		}
	});
	return out;
}

std::unexpected<core::Error> invalid(std::string message)
{
	return core::makeError(core::ErrorCode::InvalidArgument, std::move(message));
}

std::optional<std::string> checkOptions(const RenderOptions &options)
{
	RenderOptions copy = options;
	const core::Validation v = copy.validate();
	if (!v.ok())
		return "render options: " + v.message;
	return std::nullopt;
}

std::string describe(const cv::Mat &m)
{
	return std::to_string(m.cols) + "x" + std::to_string(m.rows) + " " +
	       cv::typeToString(m.type());
}

} // namespace

cv::Mat connectedness(const cv::Mat &displacement, int radius)
{
	if (displacement.empty() || displacement.type() != CV_32FC2 || radius < 1)
		return {};
	const int width = displacement.cols;
	const int height = displacement.rows;
	cv::Mat out(height, width, CV_32F);
	cv::parallel_for_(cv::Range(0, height), [&](const cv::Range &range) {
		for (int y = range.start; y < range.end; ++y) {
			float *c = out.ptr<float>(y);
			for (int x = 0; x < width; ++x)
				c[x] = connectednessOf(
				        core::divergenceAt(displacement, x, y, radius));
		}
	});
	return out;
}

core::Result<void> checkLayers(const std::vector<WarpLayer> &layers, const std::string &caller)
{
	if (layers.empty())
		return invalid(caller + ": no layers");
	const cv::Mat &first = layers.front().image;
	if (first.empty() || first.type() != CV_8UC3)
		return invalid(caller + ": layer 0 image must be a non-empty CV_8UC3, got " +
		               describe(first));
	double sum = 0.0;
	for (std::size_t i = 0; i < layers.size(); ++i) {
		const WarpLayer &layer = layers[i];
		const std::string name = caller + ": layer " + std::to_string(i);
		if (layer.image.type() != CV_8UC3 || layer.image.size() != first.size())
			return invalid(name + " image must be CV_8UC3 of " + describe(first) +
			               "'s size, got " + describe(layer.image));
		if (layer.displacement.type() != CV_32FC2 ||
		    layer.displacement.size() != first.size())
			return invalid(name +
			               " displacement must be CV_32FC2 of the image size, got " +
			               describe(layer.displacement));
		if (!cv::checkRange(layer.displacement, true))
			return invalid(name + " displacement has non-finite (NaN or inf) entries");
		if (!std::isfinite(layer.weight) || layer.weight < 0.0f)
			return invalid(name + " weight must be finite and >= 0, got " +
			               std::to_string(layer.weight));
		if (!layer.confidence.empty() &&
		    (layer.confidence.type() != CV_32FC1 ||
		     layer.confidence.size() != first.size() ||
		     !cv::checkRange(layer.confidence, true, nullptr, 0.0, 1.0 + 1e-6)))
			return invalid(
			        name +
			        " confidence must be CV_32FC1 of the image size with values in "
			        "[0, 1], got " +
			        describe(layer.confidence));
		sum += layer.weight;
	}
	if (std::abs(sum - 1.0) > 1e-4)
		return invalid(caller + ": layer weights must sum to 1 (within 1e-4), got " +
		               std::to_string(sum));
	return {};
}

core::Result<cv::Mat> renderLayers(const std::vector<WarpLayer> &layers,
                                   const RenderOptions &options)
{
	try {
		if (auto problem = checkOptions(options))
			return invalid(*problem);
		if (auto ok = checkLayers(layers, "renderLayers"); !ok)
			return std::unexpected(ok.error());
		std::vector<LayerInput> inputs;
		inputs.reserve(layers.size());
		for (const WarpLayer &layer : layers)
			inputs.push_back(LayerInput { layer.image, layer.displacement, 1.0f,
			                              layer.weight, false, layer.confidence });
		return render(inputs, options);
	} catch (const cv::Exception &e) {
		return invalid(std::string("renderLayers: OpenCV error: ") + e.what());
	} catch (const std::bad_alloc &) {
		return invalid("renderLayers: out of memory");
	}
}

core::Result<cv::Mat> interpolatePair(const cv::Mat &a, const cv::Mat &b, const cv::Mat &flowAToB,
                                      const cv::Mat &flowBToA, float alpha,
                                      const RenderOptions &options)
{
	return interpolatePair(a, b, flowAToB, flowBToA, cv::Mat(), cv::Mat(), alpha, options);
}

core::Result<cv::Mat> interpolatePair(const cv::Mat &a, const cv::Mat &b, const cv::Mat &flowAToB,
                                      const cv::Mat &flowBToA, const cv::Mat &validA,
                                      const cv::Mat &validB, float alpha,
                                      const RenderOptions &options)
{
	try {
		if (auto problem = checkOptions(options))
			return invalid(*problem);
		if (a.empty() || a.type() != CV_8UC3)
			return invalid(
			        "interpolatePair: image a must be a non-empty CV_8UC3, got " +
			        describe(a));
		if (b.type() != CV_8UC3 || b.size() != a.size())
			return invalid("interpolatePair: image b must be CV_8UC3 of a's size (" +
			               describe(a) + "), got " + describe(b));
		if (flowAToB.type() != CV_32FC2 || flowAToB.size() != a.size())
			return invalid("interpolatePair: flowAToB must be CV_32FC2 of the image "
			               "size, got " +
			               describe(flowAToB));
		if (flowBToA.type() != CV_32FC2 || flowBToA.size() != a.size())
			return invalid("interpolatePair: flowBToA must be CV_32FC2 of the image "
			               "size, got " +
			               describe(flowBToA));
		if (!(alpha >= 0.0f && alpha <= 1.0f))
			return invalid("interpolatePair: alpha must be in [0, 1], got " +
			               std::to_string(alpha));
		for (const cv::Mat *mask : { &validA, &validB })
			if (!mask->empty() && (mask->type() != CV_8UC1 || mask->size() != a.size()))
				return invalid("interpolatePair: validity masks must be CV_8UC1 of "
				               "the image size, got " +
				               describe(*mask));
		// Pixels without a consistent correspondence (occluded or unsure)
		// keep a small share, so they still show where nothing else covers.
		const LayerInput inputs[] = {
			{ a, flowAToB, alpha, 1.0f - alpha, true,
			  confidenceFromValidity(validA, options.invalidConfidence) },
			{ b, flowBToA, 1.0f - alpha, alpha, true,
			  confidenceFromValidity(validB, options.invalidConfidence) },
		};
		return render(inputs, options);
	} catch (const cv::Exception &e) {
		return invalid(std::string("interpolatePair: OpenCV error: ") + e.what());
	} catch (const std::bad_alloc &) {
		return invalid("interpolatePair: out of memory");
	}
}

} // namespace timeslice::effects
