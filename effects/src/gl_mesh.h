// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The triangle list the GL renderer draws for one image: the per-pixel mesh
// of cpu_renderer.cpp, optionally simplified where the motion is affine.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

namespace timeslice::effects {

/// \brief Vertex indices (three per triangle, in drawing order) into the
/// padded (W + 2) x (H + 2) vertex grid of a W x H image: index
/// vy * (W + 2) + vx is image pixel (vx - 1, vy - 1), clamped to the image.
///
/// With tolerance[0] <= 0 this is exactly the reference mesh: every quad split
/// along its v00-v11 diagonal, T0 = (v00, v10, v11) before T1 = (v00, v11,
/// v01), quads row-major. Otherwise the quads between image pixels are cut
/// into blocks of \p blockSize x \p blockSize; a block where, for every
/// attribute image at every vertex, u, v and the confidence differ from their
/// interpolation over a fan of triangles from the block's centre vertex to
/// its corners by at most tolerance[0], [1] and [3], and the connectedness
/// clamp(1 - div^2, 0, 1) that the renderer computes at the fan's vertices
/// and interpolates differs from the vertex's own by at most tolerance[2]
/// (bounded from the divergence's deviation d, size M and range R as
/// 2 M d + d^2 + R^2 / 4, plus R / 2 where M >= 1, for the clamp's bend),
/// is drawn as that fan, so the renderer's interpolated vertex attributes
/// stay within the tolerances of the per-pixel mesh's.
/// Four such blocks in a 2 x 2 square are merged into one of twice the size
/// if it passes the same test, and so on up to \p maxBlockSize (a quadtree).
/// A fan's side takes every vertex on it that is a corner of a cell beyond
/// it (a pixel quad, a strip or a smaller fan), so the mesh stays watertight
/// (every edge is shared by exactly two triangles or lies on the outer
/// border) and the top-left rule still covers each pixel centre once. A
/// smallest block that is no fan is cut into strips one quad wide (its
/// columns or its rows), each drawn as the triangles between the marked
/// vertices of its two long sides where both sides are linear, its corners
/// lie on one plane (as above) and it cannot fold (at any weight its far
/// side stays half a pixel beyond the near one): a strip across a straight
/// motion discontinuity that tears. Otherwise per pixel. The margin right
/// and below that whole blocks leave is cut into blocks of its even width or
/// height, tested the same way, and a last odd column and row as strips. The
/// ring of quads around the image is cut into strips where the motion is
/// constant along it (its outer side is the mesh's border, and the renderer
/// snaps every vertex to 1/256 pixel, which a long edge only follows then),
/// else per pixel.
/// \param[in] attributes CV_32FC4 of size W x H, finite: (u, v, div,
///            confidence), what the vertex shader interpolates, or what it
///            combines linearly (the fields, with weights summing to at most
///            1, so the bounds hold for the combination too).
/// \param[in] blockSize Even, >= 2: the smallest fan.
/// \param[in] maxBlockSize blockSize times a power of two: the largest fan.
std::vector<uint32_t> meshIndices(int width, int height, std::span<const cv::Mat> attributes,
                                  const cv::Vec4f &tolerance, int blockSize, int maxBlockSize);

/// \brief meshIndices() into \p out, which is cleared first and keeps its
/// capacity: a caller building meshes again reuses the list's memory.
void meshIndices(int width, int height, std::span<const cv::Mat> attributes,
                 const cv::Vec4f &tolerance, int blockSize, int maxBlockSize,
                 std::vector<uint32_t> &out);

} // namespace timeslice::effects
