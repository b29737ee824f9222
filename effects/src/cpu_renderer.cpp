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

#include "cpu_mesh.h"
#include "timeslice/core/bilinear.h"
#include "timeslice/core/divergence.h"
#include "timeslice/effects/confidence.h"

/*
 * CPU reference of the interpolation renderer (seed paper ch. 5).
 *
 * This comment is the specification a GPU implementation (vertex + fragment
 * shader) is tested against, so every step is defined exactly here; the mesh
 * and its rasteriser are in cpu_mesh.cpp, the blend below.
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

using namespace cpu_detail;

namespace {

constexpr int kBandRows = 16;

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
				        rasteriseBand(mesh, frags, width, band * kBandRows,
				                      std::min(height, (band + 1) * kBandRows));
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
	const core::Validation v = options.validate();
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
