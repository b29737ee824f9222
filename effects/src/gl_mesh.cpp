// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "gl_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace timeslice::effects {
namespace {

/// The padded vertex grid of one image and what the block test reads.
class VertexGrid
{
public:
	VertexGrid(int width, int height, std::span<const cv::Mat> fields)
	    : width_(width), height_(height), cols_(width + 2), fields_(fields)
	{}

	int cols() const { return cols_; }
	int rows() const { return height_ + 2; }
	uint32_t index(int vx, int vy) const
	{
		return uint32_t(vy) * uint32_t(cols_) + uint32_t(vx);
	}

	cv::Vec4f field(std::size_t k, int vx, int vy) const
	{
		return fields_[k].at<cv::Vec4f>(std::clamp(vy - 1, 0, height_ - 1),
		                                std::clamp(vx - 1, 0, width_ - 1));
	}
	std::size_t fieldCount() const { return fields_.size(); }

private:
	int width_, height_, cols_;
	std::span<const cv::Mat> fields_;
};

/// Interpolation of a value over the fan of four triangles from the centre
/// vertex (h, h) of a block [0, 2h]^2 to its corners, at local vertex (i, j).
/// Each triangle is (corner a, corner b, centre); the value is linear in it.
cv::Vec4f fanValue(int i, int j, int h, const cv::Vec4f corner[4], const cv::Vec4f &centre)
{
	// corner: 0 = (0, 0), 1 = (2h, 0), 2 = (2h, 2h), 3 = (0, 2h).
	const int rx = i - h, ry = j - h;
	if (rx == 0 && ry == 0)
		return centre;
	int a, b;
	if (-ry >= std::abs(rx)) {
		a = 0, b = 1; // top
	} else if (rx >= std::abs(ry)) {
		a = 1, b = 2; // right
	} else if (ry >= std::abs(rx)) {
		a = 2, b = 3; // bottom
	} else {
		a = 3, b = 0; // left
	}
	static const int cx[4] = { 0, 2, 2, 0 };
	static const int cy[4] = { 0, 0, 2, 2 };
	// p - m = la (A - m) + lb (B - m), solved by Cramer's rule.
	const double ax = (cx[a] - 1) * h, ay = (cy[a] - 1) * h;
	const double bx = (cx[b] - 1) * h, by = (cy[b] - 1) * h;
	const double det = ax * by - ay * bx;
	const double la = (rx * by - ry * bx) / det;
	const double lb = (ax * ry - ay * rx) / det;
	const double lm = 1.0 - la - lb;
	cv::Vec4f out;
	for (int c = 0; c < 4; ++c)
		out[c] = float(la * corner[a][c] + lb * corner[b][c] + lm * centre[c]);
	return out;
}

/// Whether the block with top-left vertex (x0, y0) and size b may be a fan.
bool blockIsAffine(const VertexGrid &grid, int x0, int y0, int b, const cv::Vec4f &tolerance)
{
	const int h = b / 2;
	for (std::size_t k = 0; k < grid.fieldCount(); ++k) {
		const cv::Vec4f corner[4] = { grid.field(k, x0, y0), grid.field(k, x0 + b, y0),
			                      grid.field(k, x0 + b, y0 + b),
			                      grid.field(k, x0, y0 + b) };
		const cv::Vec4f centre = grid.field(k, x0 + h, y0 + h);
		for (int j = 0; j <= b; ++j)
			for (int i = 0; i <= b; ++i) {
				const cv::Vec4f d = grid.field(k, x0 + i, y0 + j) -
				                    fanValue(i, j, h, corner, centre);
				for (int c = 0; c < 4; ++c)
					if (!(std::abs(d[c]) <= tolerance[c]))
						return false;
			}
	}
	return true;
}

/// The fan blocks of the simplified mesh: a quadtree over the blocks of the
/// smallest size, each cell merged with its three siblings into their parent
/// when all four are fans and the parent passes blockIsAffine() itself.
class BlockTree
{
public:
	BlockTree(const VertexGrid &grid, int cols, int rows, int blockSize, int maxBlockSize,
	          const cv::Vec4f &tolerance)
	{
		// Level 0: the smallest blocks; level l + 1 merges 2 x 2 of level l.
		for (int size = blockSize, c = cols, r = rows;
		     size <= maxBlockSize && c > 0 && r > 0; size *= 2, c /= 2, r /= 2) {
			const std::size_t level = levels_.size();
			levels_.push_back({ size, c, r, std::vector<uint8_t>(std::size_t(c) * r) });
			Level &here = levels_.back();
			cv::parallel_for_(cv::Range(0, r), [&](const cv::Range &range) {
				for (int by = range.start; by < range.end; ++by)
					for (int bx = 0; bx < c; ++bx) {
						bool children = true;
						if (level > 0) {
							const Level &below = levels_[level - 1];
							for (int k = 0; k < 4 && children; ++k)
								children =
								        below.fan(2 * bx + k % 2,
								                  2 * by + k / 2);
						}
						here.fans[std::size_t(by) * c + bx] =
						        children &&
						        blockIsAffine(grid, 1 + bx * size,
						                      1 + by * size, size,
						                      tolerance);
					}
			});
		}
	}

	/// The size of the fan that starts at the smallest block (bx, by), or 0
	/// where that block is not the top-left corner of a fan (inside one, or
	/// drawn per pixel).
	int fanAt(int bx, int by) const
	{
		int found = 0;
		for (std::size_t l = 0; l < levels_.size(); ++l) {
			const bool fan = levels_[l].fan(bx >> l, by >> l);
			const int mask = (1 << l) - 1;
			if ((bx & mask) != 0 || (by & mask) != 0)
				return fan ? 0 : found; // a fan of this level holds it
			if (!fan)
				break; // nor does any larger one, made of fans only
			found = levels_[l].size;
		}
		return found;
	}

	/// Whether the smallest block (bx, by) is drawn per pixel.
	bool fine(int bx, int by) const { return levels_.empty() || !levels_[0].fan(bx, by); }

private:
	struct Level {
		int size, cols, rows;
		std::vector<uint8_t> fans;
		bool fan(int bx, int by) const
		{
			return bx < cols && by < rows && fans[std::size_t(by) * cols + bx];
		}
	};

	std::vector<Level> levels_;
};

void addQuad(const VertexGrid &grid, int qx, int qy, std::vector<uint32_t> &out)
{
	const uint32_t v00 = grid.index(qx, qy), v10 = v00 + 1;
	const uint32_t v01 = grid.index(qx, qy + 1), v11 = v01 + 1;
	out.insert(out.end(), { v00, v10, v11, v00, v11, v01 });
}

} // namespace

std::vector<uint32_t> meshIndices(int width, int height, std::span<const cv::Mat> fields,
                                  const cv::Vec4f &tolerance, int blockSize, int maxBlockSize)
{
	const VertexGrid grid(width, height, fields);
	const int quadCols = grid.cols() - 1;
	const int quadRows = grid.rows() - 1;
	std::vector<uint32_t> out;
	if (!(tolerance[0] > 0.0f) || blockSize < 2 || blockSize % 2 != 0) {
		out.reserve(std::size_t(quadCols) * quadRows * 6);
		for (int qy = 0; qy < quadRows; ++qy)
			for (int qx = 0; qx < quadCols; ++qx)
				addQuad(grid, qx, qy, out);
		return out;
	}

	// Blocks tile the quads between image pixels, from pixel (0, 0) on; the
	// ring of quads around the image (whose outer vertices repeat the border
	// pixels, so are never affine with the inside) and the margin left over
	// right and below are drawn per pixel.
	const int b = blockSize;
	const int blockCols = std::max((quadCols - 2) / b, 0);
	const int blockRows = std::max((quadRows - 2) / b, 0);
	const BlockTree tree(grid, blockCols, blockRows, b, std::max(maxBlockSize, b), tolerance);

	// Every corner of every cell (a pixel quad or a fan) is marked. A fan's
	// side takes exactly the marked vertices on it: the corners of the cells
	// beyond it, which are the vertices their sides take in turn, so every
	// edge is shared by exactly two triangles or lies on the outer border.
	std::vector<uint8_t> corner(std::size_t(grid.cols()) * grid.rows(), 0);
	auto markQuad = [&](int qx, int qy) {
		for (int k = 0; k < 4; ++k)
			corner[grid.index(qx + k % 2, qy + k / 2)] = 1;
	};
	for (int qy = 0; qy < quadRows; ++qy)
		for (int qx = 0; qx < quadCols; ++qx) {
			const int bx = (qx - 1) / b, by = (qy - 1) / b;
			const bool inBlocks =
			        qx >= 1 && qy >= 1 && bx < blockCols && by < blockRows;
			if (!inBlocks || tree.fine(bx, by))
				markQuad(qx, qy);
		}
	for (int by = 0; by < blockRows; ++by)
		for (int bx = 0; bx < blockCols; ++bx)
			if (const int size = tree.fanAt(bx, by)) {
				const int x0 = 1 + bx * b, y0 = 1 + by * b;
				for (int k = 0; k < 4; ++k)
					corner[grid.index(x0 + size * (k % 2),
					                  y0 + size * (k / 2))] = 1;
			}
	auto marked = [&](int vx, int vy) { return corner[grid.index(vx, vy)] != 0; };
	auto quadRow = [&](int qy, int qx0, int qx1) {
		for (int qx = qx0; qx < qx1; ++qx)
			addQuad(grid, qx, qy, out);
	};

	out.reserve(std::size_t(quadCols) * quadRows); // a guess: mostly fans
	quadRow(0, 0, quadCols);
	std::vector<uint32_t> boundary;
	for (int by = 0; by < blockRows; ++by) {
		const int y0 = 1 + by * b;
		for (int qy = y0; qy < y0 + b; ++qy)
			quadRow(qy, 0, 1);
		for (int bx = 0; bx < blockCols; ++bx) {
			const int x0 = 1 + bx * b;
			if (tree.fine(bx, by)) {
				for (int qy = y0; qy < y0 + b; ++qy)
					quadRow(qy, x0, x0 + b);
				continue;
			}
			const int s = tree.fanAt(bx, by);
			if (s == 0)
				continue; // inside a larger fan, drawn from its corner
			// Boundary loop: top left to right, right top to bottom,
			// bottom right to left, left bottom to top.
			boundary.clear();
			for (int i = 0; i < s; ++i)
				if (marked(x0 + i, y0))
					boundary.push_back(grid.index(x0 + i, y0));
			for (int j = 0; j < s; ++j)
				if (marked(x0 + s, y0 + j))
					boundary.push_back(grid.index(x0 + s, y0 + j));
			for (int i = s; i > 0; --i)
				if (marked(x0 + i, y0 + s))
					boundary.push_back(grid.index(x0 + i, y0 + s));
			for (int j = s; j > 0; --j)
				if (marked(x0, y0 + j))
					boundary.push_back(grid.index(x0, y0 + j));
			const uint32_t centre = grid.index(x0 + s / 2, y0 + s / 2);
			for (std::size_t k = 0; k < boundary.size(); ++k)
				out.insert(out.end(), { centre, boundary[k],
				                        boundary[(k + 1) % boundary.size()] });
		}
		for (int qy = y0; qy < y0 + b; ++qy)
			quadRow(qy, 1 + blockCols * b, quadCols);
	}
	for (int qy = 1 + blockRows * b; qy < quadRows; ++qy)
		quadRow(qy, 0, quadCols);
	return out;
}

} // namespace timeslice::effects
