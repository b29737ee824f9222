// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "gl_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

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
	/// Field \p k's row of vertex row \p vy: vertex vx (1 <= vx <= W) at
	/// [vx - 1].
	const cv::Vec4f *row(std::size_t k, int vy) const
	{
		return fields_[k].ptr<cv::Vec4f>(std::clamp(vy - 1, 0, height_ - 1));
	}
	std::size_t fieldCount() const { return fields_.size(); }

private:
	int width_, height_, cols_;
	std::span<const cv::Mat> fields_;
};

/// Quads [x0, x0 + w) x [y0, y0 + h) of the vertex grid.
struct Rect {
	int x0, y0, w, h;
};

/// The fan of four triangles from the centre vertex (w / 2, h / 2) of a
/// block [0, w] x [0, h] (w, h even) to its corners, as planes: each
/// triangle (corner a, corner b, centre) interpolates linearly, so its value
/// at offset r from the centre is centre + gx * r.x + gy * r.y.
class Fan
{
public:
	Fan(int w, int h, const cv::Vec4f corner[4], const cv::Vec4f &centre)
	    : w_(w), h_(h), centre_(centre)
	{
		// corner: 0 = (0, 0), 1 = (w, 0), 2 = (w, h), 3 = (0, h);
		// triangle t spans corners t and t + 1 (top, right, bottom, left).
		static const int cx[4] = { -1, 1, 1, -1 };
		static const int cy[4] = { -1, -1, 1, 1 };
		for (int t = 0; t < 4; ++t) {
			const int a = t, b = (t + 1) % 4;
			const double ax = cx[a] * (w / 2), ay = cy[a] * (h / 2);
			const double bx = cx[b] * (w / 2), by = cy[b] * (h / 2);
			const double det = ax * by - ay * bx;
			for (int c = 0; c < 4; ++c) {
				const double va = double(corner[a][c]) - centre[c];
				const double vb = double(corner[b][c]) - centre[c];
				gx_[t][c] = (by * va - ay * vb) / det;
				gy_[t][c] = (ax * vb - bx * va) / det;
			}
		}
	}

	/// The interpolated value at local vertex (i, j).
	cv::Vec4d at(int i, int j) const
	{
		const int rx = i - w_ / 2, ry = j - h_ / 2;
		// The diagonals split the block: compare the offsets scaled by the
		// other side, rx / (w / 2) against ry / (h / 2).
		const long sx = long(rx) * h_, sy = long(ry) * w_;
		const int t = -sy >= std::abs(sx)  ? 0
		              : sx >= std::abs(sy) ? 1
		              : sy >= std::abs(sx) ? 2
		                                   : 3;
		cv::Vec4d out;
		for (int c = 0; c < 4; ++c)
			out[c] = centre_[c] + gx_[t][c] * rx + gy_[t][c] * ry;
		return out;
	}

private:
	int w_, h_;
	cv::Vec4d centre_;
	double gx_[4][4], gy_[4][4];
};

/// How a cell's vertices (in each of its fields) stray from the cell's
/// interpolation: the largest deviation per channel, and the divergence's
/// range and size, which bound the error of the connectedness the renderer
/// interpolates.
class Deviation
{
public:
	explicit Deviation(const cv::Vec4f &tolerance) : tolerance_(tolerance) {}

	/// Adds a vertex's \p value against the cell's \p interpolated one;
	/// false once the cell is out of tolerance.
	bool add(const cv::Vec4f &value, const cv::Vec4d &interpolated)
	{
		accumulate(value, interpolated);
		return within();
	}

	/// add() without the test: the deviations only grow, so a cell that
	/// leaves the tolerance stays out, and within() may be asked later.
	void accumulate(const cv::Vec4f &value, const cv::Vec4d &interpolated)
	{
		for (int c = 0; c < 4; ++c)
			worst_[c] =
			        std::max(worst_[c], std::abs(double(value[c]) - interpolated[c]));
		divMin_ = std::min(divMin_, double(value[2]));
		divMax_ = std::max(divMax_, double(value[2]));
	}

	/// u, v and the confidence within their tolerances; the connectedness
	/// c = clamp(1 - div^2, 0, 1), computed per vertex and interpolated
	/// over the cell, within tolerance[2] of each vertex's own: off by at
	/// most 2 M d + d^2 where the divergence is off by d and |div| <= M,
	/// plus R^2 / 4 for interpolating a square over a range R of the
	/// divergence, plus R / 2 where M >= 1: a combination of the fields may
	/// then cross |div| = 1 inside the cell, where the clamp bends the
	/// connectedness from slope 2 to 0.
	bool within() const
	{
		if (!(worst_[0] <= tolerance_[0] && worst_[1] <= tolerance_[1] &&
		      worst_[3] <= tolerance_[3]))
			return false;
		const double m = std::max(std::abs(divMin_), std::abs(divMax_));
		const double d = worst_[2], range = divMax_ - divMin_;
		const double clampBend = m >= 1.0 ? range / 2.0 : 0.0;
		return 2.0 * m * d + d * d + range * range / 4.0 + clampBend <= tolerance_[2];
	}

private:
	cv::Vec4f tolerance_;
	double worst_[4] = { 0.0, 0.0, 0.0, 0.0 };
	double divMin_ = std::numeric_limits<double>::infinity();
	double divMax_ = -std::numeric_limits<double>::infinity();
};

/// Whether the block \p r (even sides) may be a fan: its vertices within
/// the tolerances of the fan's interpolation (see Deviation).
bool blockIsAffine(const VertexGrid &grid, const Rect &r, const cv::Vec4f &tolerance)
{
	// One deviation over all fields: the bounds then hold for any
	// combination of them with weights summing to at most 1.
	Deviation deviation(tolerance);
	for (std::size_t k = 0; k < grid.fieldCount(); ++k) {
		const cv::Vec4f corner[4] = { grid.field(k, r.x0, r.y0),
			                      grid.field(k, r.x0 + r.w, r.y0),
			                      grid.field(k, r.x0 + r.w, r.y0 + r.h),
			                      grid.field(k, r.x0, r.y0 + r.h) };
		const Fan fan(r.w, r.h, corner, grid.field(k, r.x0 + r.w / 2, r.y0 + r.h / 2));
		// Blocks lie inside the ring (1 <= vx <= W): a row pointer each,
		// and the test once a row.
		for (int j = 0; j <= r.h; ++j) {
			const cv::Vec4f *row = grid.row(k, r.y0 + j) + (r.x0 - 1);
			for (int i = 0; i <= r.w; ++i)
				deviation.accumulate(row[i], fan.at(i, j));
			if (!deviation.within())
				return false;
		}
	}
	return true;
}

/// Whether the strip \p r, one quad wide (w == 1) or high (h == 1), may be
/// drawn as triangles between its two long sides alone: the vertices of each
/// side within the tolerances of the line between that side's ends, and the
/// four corners of one plane (the bilinear term f00 + f11 - f10 - f01 counts
/// as a deviation), so the triangles agree inside the strip too, which a
/// strip across a motion discontinuity stretches.
bool stripIsAffine(const VertexGrid &grid, const Rect &r, const cv::Vec4f &tolerance)
{
	const bool vertical = r.w == 1;
	const int length = vertical ? r.h : r.w;
	Deviation deviation(tolerance); // over all fields, as blockIsAffine()
	for (std::size_t k = 0; k < grid.fieldCount(); ++k) {
		// Side s (0: left or top, 1: right or bottom) at step i.
		auto at = [&](int side, int i) {
			return vertical ? grid.field(k, r.x0 + side, r.y0 + i)
			                : grid.field(k, r.x0 + i, r.y0 + side);
		};
		const cv::Vec4f a0 = at(0, 0), a1 = at(0, length);
		const cv::Vec4f b0 = at(1, 0), b1 = at(1, length);
		if (!deviation.add(a1, cv::Vec4d(a0) + cv::Vec4d(b1) - cv::Vec4d(b0)))
			return false;
		// No fold: at any weight up to 1 the far side stays at least half
		// a pixel beyond the near one. A folded strip's two surfaces meet
		// where their depths cross, which its long triangles would move.
		const int across = vertical ? 0 : 1;
		for (int i = 0; i <= length; ++i)
			if (!(at(1, i)[across] - at(0, i)[across] >= -0.5f))
				return false;
		for (int side = 0; side < 2; ++side) {
			const cv::Vec4d e0 = side == 0 ? a0 : b0, e1 = side == 0 ? a1 : b1;
			for (int i = 0; i <= length; ++i) {
				const double t = double(i) / length;
				if (!deviation.add(at(side, i), (1.0 - t) * e0 + t * e1))
					return false;
			}
		}
	}
	return true;
}

/// Whether u and v are the same at every vertex of \p r in every field.
bool motionIsConstant(const VertexGrid &grid, const Rect &r)
{
	for (std::size_t k = 0; k < grid.fieldCount(); ++k) {
		const cv::Vec4f first = grid.field(k, r.x0, r.y0);
		for (int j = 0; j <= r.h; ++j)
			for (int i = 0; i <= r.w; ++i) {
				const cv::Vec4f v = grid.field(k, r.x0 + i, r.y0 + j);
				if (v[0] != first[0] || v[1] != first[1])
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
			BlockLevel &here = levels_.back();
			cv::parallel_for_(cv::Range(0, r), [&](const cv::Range &range) {
				for (int by = range.start; by < range.end; ++by)
					for (int bx = 0; bx < c; ++bx) {
						bool children = true;
						if (level > 0) {
							const BlockLevel &below =
							        levels_[level - 1];
							for (int k = 0; k < 4 && children; ++k)
								children =
								        below.fan(2 * bx + k % 2,
								                  2 * by + k / 2);
						}
						const Rect block { 1 + bx * size, 1 + by * size,
							           size, size };
						here.fans[std::size_t(by) * c + bx] =
						        children &&
						        blockIsAffine(grid, block, tolerance);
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
	struct BlockLevel {
		int size, cols, rows;
		std::vector<uint8_t> fans;
		bool fan(int bx, int by) const
		{
			return bx < cols && by < rows && fans[std::size_t(by) * cols + bx];
		}
	};

	std::vector<BlockLevel> levels_;
};

/// Collects the cells of the simplified mesh (per-pixel quads and fans),
/// marks their corners, then writes their triangles: a fan's side takes
/// every marked vertex on it, the corners of the cells beyond it, so
/// neighbouring cells share every edge.
class MeshBuilder
{
public:
	MeshBuilder(const VertexGrid &grid, std::vector<uint32_t> &out)
	    : grid_(grid), out_(out), corner_(std::size_t(grid.cols()) * grid.rows(), 0)
	{}

	void quads(const Rect &r)
	{
		if (r.w <= 0 || r.h <= 0)
			return;
		cells_.push_back({ Cell::Quads, r });
		for (int y = r.y0; y <= r.y0 + r.h; ++y)
			for (int x = r.x0; x <= r.x0 + r.w; ++x)
				mark(x, y);
	}
	void fan(const Rect &r)
	{
		cells_.push_back({ Cell::Fan, r });
		markCorners(r.x0, r.y0, r.w, r.h);
	}
	/// A strip one quad wide or high (see stripIsAffine()).
	void strip(const Rect &r)
	{
		cells_.push_back({ Cell::Strip, r });
		markCorners(r.x0, r.y0, r.w, r.h);
	}
	bool marked(int vx, int vy) const { return corner_[grid_.index(vx, vy)] != 0; }

	/// Writes the cells sorted by their top-left quad, row-major: close to
	/// the order in which the CPU reference draws its quads, which decides
	/// between equally fast fragments (the first drawn wins).
	void write()
	{
		std::stable_sort(cells_.begin(), cells_.end(), [](const Cell &a, const Cell &b) {
			return a.rect.y0 != b.rect.y0 ? a.rect.y0 < b.rect.y0
			                              : a.rect.x0 < b.rect.x0;
		});
		for (const Cell &cell : cells_) {
			switch (cell.kind) {
			case Cell::Quads:
				writeQuads(cell.rect);
				break;
			case Cell::Fan:
				writeFan(cell.rect);
				break;
			case Cell::Strip:
				writeStrip(cell.rect);
				break;
			}
		}
	}

private:
	struct Cell {
		enum Kind { Quads, Fan, Strip } kind;
		Rect rect;
	};

	void mark(int vx, int vy) { corner_[grid_.index(vx, vy)] = 1; }
	void markCorners(int x0, int y0, int w, int h)
	{
		mark(x0, y0);
		mark(x0 + w, y0);
		mark(x0, y0 + h);
		mark(x0 + w, y0 + h);
	}
	void push(uint32_t a, uint32_t b, uint32_t c) { out_.insert(out_.end(), { a, b, c }); }

	void writeQuads(const Rect &r)
	{
		for (int qy = r.y0; qy < r.y0 + r.h; ++qy)
			for (int qx = r.x0; qx < r.x0 + r.w; ++qx) {
				const uint32_t v00 = grid_.index(qx, qy), v10 = v00 + 1;
				const uint32_t v01 = grid_.index(qx, qy + 1), v11 = v01 + 1;
				push(v00, v10, v11);
				push(v00, v11, v01);
			}
	}

	void writeFan(const Rect &r)
	{
		// Boundary loop: top left to right, right top to bottom, bottom
		// right to left, left bottom to top.
		boundary_.clear();
		auto take = [&](int vx, int vy) {
			if (marked(vx, vy))
				boundary_.push_back(grid_.index(vx, vy));
		};
		for (int i = 0; i < r.w; ++i)
			take(r.x0 + i, r.y0);
		for (int j = 0; j < r.h; ++j)
			take(r.x0 + r.w, r.y0 + j);
		for (int i = r.w; i > 0; --i)
			take(r.x0 + i, r.y0 + r.h);
		for (int j = r.h; j > 0; --j)
			take(r.x0, r.y0 + j);
		const uint32_t centre = grid_.index(r.x0 + r.w / 2, r.y0 + r.h / 2);
		for (std::size_t k = 0; k < boundary_.size(); ++k)
			push(centre, boundary_[k], boundary_[(k + 1) % boundary_.size()]);
	}

	void writeStrip(const Rect &r)
	{
		// The marked vertices of each long side, in order; then a zipper
		// between them. On a tie the far side advances first, so a single
		// quad gets the reference's diagonal (v00, v11).
		const bool vertical = r.w == 1;
		const int length = vertical ? r.h : r.w;
		auto vertex = [&](int side, int i) {
			return vertical ? std::pair(r.x0 + side, r.y0 + i)
			                : std::pair(r.x0 + i, r.y0 + side);
		};
		std::vector<int> steps[2];
		for (int side = 0; side < 2; ++side)
			for (int i = 0; i <= length; ++i) {
				const auto [vx, vy] = vertex(side, i);
				if (i == 0 || i == length || marked(vx, vy))
					steps[side].push_back(i);
			}
		auto index = [&](int side, int i) {
			const auto [vx, vy] = vertex(side, i);
			return grid_.index(vx, vy);
		};
		std::size_t a = 0, b = 0;
		while (a + 1 < steps[0].size() || b + 1 < steps[1].size()) {
			const bool advanceB =
			        b + 1 < steps[1].size() &&
			        (a + 1 == steps[0].size() || steps[1][b + 1] <= steps[0][a + 1]);
			const uint32_t va = index(0, steps[0][a]), vb = index(1, steps[1][b]);
			if (advanceB) {
				push(va, vb, index(1, steps[1][b + 1]));
				++b;
			} else {
				push(va, vb, index(0, steps[0][a + 1]));
				++a;
			}
		}
	}

	const VertexGrid &grid_;
	std::vector<uint32_t> &out_;
	std::vector<uint8_t> corner_;
	std::vector<Cell> cells_;
	std::vector<uint32_t> boundary_;
};

} // namespace

std::vector<uint32_t> meshIndices(int width, int height, std::span<const cv::Mat> fields,
                                  const cv::Vec4f &tolerance, int blockSize, int maxBlockSize)
{
	std::vector<uint32_t> out;
	meshIndices(width, height, fields, tolerance, blockSize, maxBlockSize, out);
	return out;
}

void meshIndices(int width, int height, std::span<const cv::Mat> fields, const cv::Vec4f &tolerance,
                 int blockSize, int maxBlockSize, std::vector<uint32_t> &out)
{
	const VertexGrid grid(width, height, fields);
	const int quadCols = grid.cols() - 1;
	const int quadRows = grid.rows() - 1;
	out.clear();
	MeshBuilder mesh(grid, out);
	if (!(tolerance[0] > 0.0f) || blockSize < 2 || blockSize % 2 != 0) {
		out.reserve(std::size_t(quadCols) * quadRows * 6);
		mesh.quads({ 0, 0, quadCols, quadRows });
		mesh.write();
		return;
	}
	const int b = blockSize;
	maxBlockSize = std::max(maxBlockSize, b);

	// Inside the ring: blocks from pixel (0, 0) on, in a quadtree; the
	// margin left over right and below as blocks of its even width or
	// height, and a last odd column and row.
	const int innerCols = quadCols - 2, innerRows = quadRows - 2;
	const int blockCols = std::max(innerCols / b, 0);
	const int blockRows = std::max(innerRows / b, 0);
	const BlockTree tree(grid, blockCols, blockRows, b, maxBlockSize, tolerance);
	const int marginX = 1 + blockCols * b, marginY = 1 + blockRows * b;
	const int marginW = (innerCols - blockCols * b) & ~1;
	const int marginH = (innerRows - blockRows * b) & ~1;
	const int oddX = marginX + marginW, oddY = marginY + marginH;
	// A strip one quad wide or high where it is affine, else its quads.
	auto stripOrQuads = [&](const Rect &r) {
		if (r.w <= 0 || r.h <= 0)
			return;
		if (stripIsAffine(grid, r, tolerance))
			mesh.strip(r);
		else
			mesh.quads(r);
	};
	// A block that is no fan (a motion discontinuity or a curve crosses
	// it): its columns or its rows as strips, whichever has more affine
	// ones; a strip across a straight discontinuity that tears is affine
	// where the jump stays constant along it. Per pixel where neither has
	// any.
	auto notFan = [&](const Rect &r) {
		int columns = 0, rows = 0;
		for (int i = 0; i < r.w; ++i)
			columns += stripIsAffine(grid, { r.x0 + i, r.y0, 1, r.h }, tolerance);
		for (int j = 0; j < r.h; ++j)
			rows += stripIsAffine(grid, { r.x0, r.y0 + j, r.w, 1 }, tolerance);
		if (columns == 0 && rows == 0)
			mesh.quads(r);
		else if (columns >= rows)
			for (int i = 0; i < r.w; ++i)
				stripOrQuads({ r.x0 + i, r.y0, 1, r.h });
		else
			for (int j = 0; j < r.h; ++j)
				stripOrQuads({ r.x0, r.y0 + j, r.w, 1 });
	};
	auto block = [&](const Rect &r) {
		if (r.w < 2 || r.h < 2)
			mesh.quads(r);
		else if (blockIsAffine(grid, r, tolerance))
			mesh.fan(r);
		else
			notFan(r);
	};
	for (int by = 0; by <= blockRows; ++by) {
		const int y0 = 1 + by * b;
		const int h = by < blockRows ? b : marginH;
		if (h == 0)
			break;
		for (int bx = 0; bx < blockCols; ++bx) {
			const int x0 = 1 + bx * b;
			if (by == blockRows) {
				block({ x0, y0, b, h });
			} else if (tree.fine(bx, by)) {
				notFan({ x0, y0, b, b });
			} else if (const int size = tree.fanAt(bx, by)) {
				mesh.fan({ x0, y0, size, size });
			}
		}
		if (marginW > 0)
			block({ marginX, y0, marginW, h });
		stripOrQuads({ oddX, y0, quadCols - 1 - oddX, h });
	}

	// Last the lines one quad wide along the inside's cells, cut where
	// those cells have corners on them (so they add few vertices to the
	// cells' sides) into the longest affine strips: the odd row, and the
	// ring around the image (below), whose outer vertices repeat the
	// border pixels.
	auto line = [&](const Rect &r, bool ring) {
		const bool vertical = r.w == 1;
		const int length = vertical ? r.h : r.w;
		if (r.w <= 0 || r.h <= 0)
			return;
		auto piece = [&](int from, int to) {
			return vertical ? Rect { r.x0, r.y0 + from, 1, to - from }
			                : Rect { r.x0 + from, r.y0, to - from, 1 };
		};
		auto cornerAt = [&](int i) {
			if (i == length)
				return true;
			return vertical ? mesh.marked(r.x0, r.y0 + i) ||
			                          mesh.marked(r.x0 + 1, r.y0 + i)
			                : mesh.marked(r.x0 + i, r.y0) ||
			                          mesh.marked(r.x0 + i, r.y0 + 1);
		};
		constexpr int kLongest = 256;
		for (int from = 0; from < length;) {
			int end = 0; // the longest affine strip from `from` found so far
			int first = 0; // the first corner after `from`
			for (int to = from + 1; to <= std::min(length, from + kLongest); ++to) {
				if (!cornerAt(to))
					continue;
				if (first == 0)
					first = to;
				if (!stripIsAffine(grid, piece(from, to), tolerance) ||
				    (ring && !motionIsConstant(grid, piece(from, to))))
					break;
				end = to;
			}
			if (end > 0) {
				mesh.strip(piece(from, end));
				from = end;
			} else {
				const int to =
				        first > 0 ? first : std::min(length, from + kLongest);
				mesh.quads(piece(from, to));
				from = to;
			}
		}
	};
	line({ 1, oddY, innerCols, quadRows - 1 - oddY }, false);
	// The ring's outer side is the mesh's border: where it moves, pixel
	// centres near it change from covered to not (another layer's colour or
	// none). The renderer snaps each vertex to 1/256 pixel, which a long
	// edge does not follow unless the motion is the same all along it (a
	// still border, or no field at all).
	mesh.quads({ 0, 0, 1, 1 });
	mesh.quads({ quadCols - 1, 0, 1, 1 });
	mesh.quads({ 0, quadRows - 1, 1, 1 });
	mesh.quads({ quadCols - 1, quadRows - 1, 1, 1 });
	line({ 1, 0, quadCols - 2, 1 }, true);
	line({ 1, quadRows - 1, quadCols - 2, 1 }, true);
	line({ 0, 1, 1, quadRows - 2 }, true);
	line({ quadCols - 1, 1, 1, quadRows - 2 }, true);
	mesh.write();
}

} // namespace timeslice::effects
