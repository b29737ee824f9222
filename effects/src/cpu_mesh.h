// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

// The CPU renderer's per-layer mesh and its rasteriser (cpu_renderer.cpp,
// whose opening comment specifies both), and the working memory they share
// with the blend.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>

#include <opencv2/core.hpp>

#include "timeslice/effects/cpu_renderer.h"

namespace timeslice::effects::cpu_detail {

constexpr int kSubpixelBits = 8;
constexpr int64_t kSubpixelOne = int64_t { 1 } << kSubpixelBits;
constexpr double kMaxCoordinate = double(1 << 20);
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

/// The vertices of \p layer's padded mesh (position, depth, connectedness)
/// and each segment's row range, into \p mesh.
void buildMesh(const LayerInput &layer, const RenderOptions &options, Mesh &mesh);

/// Draws the triangles of \p mesh, in order, into the rows [rowBegin,
/// rowEnd) of a layer's fragment buffer \p out (width \p width).
void rasteriseBand(const Mesh &mesh, Fragment *out, int width, int rowBegin, int rowEnd);

} // namespace timeslice::effects::cpu_detail
