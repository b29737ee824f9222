// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/lattice.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>

namespace timeslice::core {

namespace {

/// Width of a strip (and size of the camera plane) in the coordinates given
/// to Subdiv2D, which works in float: large enough that its float rounding
/// stays far below a node's spacing, small enough for its int bounding rect.
constexpr double kNormalSpan = 1000.0;
/// Barycentric tolerance: a sample this far outside a simplex still counts
/// as inside (points on shared edges and columns).
constexpr double kInside = 1e-9;
/// Weights below this are dropped from a sample.
constexpr double kWeightFloor = 1e-7;

double median(std::vector<double> values)
{
	if (values.empty())
		return 0;
	std::sort(values.begin(), values.end());
	const std::size_t n = values.size();
	return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

std::string number(double value)
{
	std::ostringstream s;
	s.precision(6);
	s << value;
	return s.str();
}

/// Barycentric coordinates of p in triangle (a, b, c); false if degenerate.
bool barycentric2(const cv::Point2d &a, const cv::Point2d &b, const cv::Point2d &c,
                  const cv::Point2d &p, std::array<double, 3> &w)
{
	const double det = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
	if (std::abs(det) < 1e-300)
		return false;
	w[0] = ((b.y - c.y) * (p.x - c.x) + (c.x - b.x) * (p.y - c.y)) / det;
	w[1] = ((c.y - a.y) * (p.x - c.x) + (a.x - c.x) * (p.y - c.y)) / det;
	w[2] = 1.0 - w[0] - w[1];
	return true;
}

/// Barycentric coordinates of p in tetrahedron v; false if degenerate.
bool barycentric3(const std::array<cv::Vec3d, 4> &v, const cv::Vec3d &p, std::array<double, 4> &w)
{
	const cv::Matx33d m(v[0][0] - v[3][0], v[1][0] - v[3][0], v[2][0] - v[3][0],
	                    v[0][1] - v[3][1], v[1][1] - v[3][1], v[2][1] - v[3][1],
	                    v[0][2] - v[3][2], v[1][2] - v[3][2], v[2][2] - v[3][2]);
	const double det = cv::determinant(m);
	if (std::abs(det) < 1e-300)
		return false;
	const cv::Vec3d x = m.inv() * (p - v[3]);
	w = { x[0], x[1], x[2], 1.0 - x[0] - x[1] - x[2] };
	return true;
}

/// The sample of simplex nodes with weights \p w, small weights dropped.
LatticeSample sampleOf(const std::size_t *nodes, const double *w, std::size_t n)
{
	LatticeSample sample;
	double sum = 0;
	for (std::size_t i = 0; i < n; ++i)
		if (w[i] > kWeightFloor)
			sum += w[i];
	for (std::size_t i = 0; i < n; ++i)
		if (w[i] > kWeightFloor) {
			sample.nodes.push_back(nodes[i]);
			sample.weights.push_back(static_cast<float>(w[i] / sum));
		}
	// Weights summing to 1 in float, as the renderers check.
	float total = 0;
	for (std::size_t i = 0; i + 1 < sample.weights.size(); ++i)
		total += sample.weights[i];
	sample.weights.back() = std::max(0.0f, 1.0f - total);
	return sample;
}

/// Delaunay triangulation of two columns of points at x = 0 and x = span
/// (ys sorted ascending in each), by Subdiv2D. Returns triangles as
/// (column, index) triples; empty if Subdiv2D's result does not cover the
/// strip's hull (then the caller stitches the strip itself).
std::vector<std::array<std::pair<int, std::size_t>, 3>>
delaunayStrip(const std::vector<float> &left, const std::vector<float> &right, float span)
{
	const float top = std::max(left.back(), right.back());
	cv::Subdiv2D subdiv(cv::Rect(-16, -16, static_cast<int>(span) + 32,
	                             static_cast<int>(std::ceil(top)) + 32));
	for (float y : left)
		subdiv.insert(cv::Point2f(0.0f, y));
	for (float y : right)
		subdiv.insert(cv::Point2f(span, y));
	std::vector<cv::Vec6f> list;
	subdiv.getTriangleList(list);

	auto find = [&](float x, float y, std::pair<int, std::size_t> &out) {
		const std::vector<float> *column = nullptr;
		if (x == 0.0f)
			column = &left, out.first = 0;
		else if (x == span)
			column = &right, out.first = 1;
		else
			return false;
		const auto it = std::lower_bound(column->begin(), column->end(), y);
		if (it == column->end() || *it != y)
			return false;
		out.second = static_cast<std::size_t>(it - column->begin());
		return true;
	};
	std::vector<std::array<std::pair<int, std::size_t>, 3>> triangles;
	double area = 0;
	for (const auto &t : list) {
		std::array<std::pair<int, std::size_t>, 3> tri;
		bool ok = true;
		for (int k = 0; k < 3 && ok; ++k)
			ok = find(t[2 * k], t[2 * k + 1], tri[k]);
		if (!ok)
			continue; // A vertex of Subdiv2D's enclosing triangle.
		const int onLeft = (tri[0].first == 0) + (tri[1].first == 0) + (tri[2].first == 0);
		if (onLeft == 0 || onLeft == 3)
			continue;
		area += 0.5 * std::abs((double(t[2]) - t[0]) * (double(t[5]) - t[1]) -
		                       (double(t[4]) - t[0]) * (double(t[3]) - t[1]));
		triangles.push_back(tri);
	}
	const double hull =
	        0.5 * span *
	        ((double(left.back()) - left.front()) + (double(right.back()) - right.front()));
	if (std::abs(area - hull) > 1e-4 * std::max(1.0, hull))
		triangles.clear();
	return triangles;
}

/// The strip's Delaunay triangulation by the merge step of divide and
/// conquer Delaunay (both sides are chains of collinear points): from the
/// bottom edge, advance on the side whose next point keeps the circle
/// through the triangle empty of the other side's next point.
std::vector<std::array<std::pair<int, std::size_t>, 3>>
stitchStrip(const std::vector<float> &left, const std::vector<float> &right, float span)
{
	std::vector<std::array<std::pair<int, std::size_t>, 3>> triangles;
	std::size_t i = 0, j = 0;
	auto inCircle = [](cv::Point2d a, cv::Point2d b, cv::Point2d c, cv::Point2d d) {
		const double ax = a.x - d.x, ay = a.y - d.y, bx = b.x - d.x, by = b.y - d.y,
		             cx = c.x - d.x, cy = c.y - d.y;
		const double det = (ax * ax + ay * ay) * (bx * cy - cx * by) -
		                   (bx * bx + by * by) * (ax * cy - cx * ay) +
		                   (cx * cx + cy * cy) * (ax * by - bx * ay);
		return det > 0;
	};
	while (i + 1 < left.size() || j + 1 < right.size()) {
		bool advanceLeft;
		if (i + 1 >= left.size())
			advanceLeft = false;
		else if (j + 1 >= right.size())
			advanceLeft = true;
		else {
			const cv::Point2d l(0, left[i]), r(span, right[j]), ln(0, left[i + 1]),
			        rn(span, right[j + 1]);
			// Counter-clockwise (r, ln, l): advancing left is Delaunay unless
			// the right side's next point lies inside its circle.
			advanceLeft = !inCircle(r, ln, l, rn);
		}
		if (advanceLeft) {
			triangles.push_back({ { { 0, i }, { 1, j }, { 0, i + 1 } } });
			++i;
		} else {
			triangles.push_back({ { { 0, i }, { 1, j }, { 1, j + 1 } } });
			++j;
		}
	}
	return triangles;
}

} // namespace

std::size_t Lattice::cameraIndex(std::string_view id) const
{
	for (std::size_t i = 0; i < cameras_.size(); ++i)
		if (cameras_[i].id == id)
			return i;
	return kNoNode;
}

double Lattice::nodeTime(std::size_t id) const
{
	const LatticeNode &n = nodes_[id];
	return cameras_[n.camera].times[n.frame];
}

const JournalRecord &Lattice::nodeFrame(std::size_t id) const
{
	const LatticeNode &n = nodes_[id];
	return cameras_[n.camera].frames[n.frame];
}

std::pair<double, double> Lattice::sRange() const
{
	double lo = std::numeric_limits<double>::max(), hi = -lo;
	for (const auto &c : cameras_) {
		lo = std::min(lo, c.s);
		hi = std::max(hi, c.s);
	}
	return { lo, hi };
}

std::pair<double, double> Lattice::commonTimeRange() const
{
	double lo = -std::numeric_limits<double>::max(), hi = -lo;
	for (const auto &c : cameras_) {
		lo = std::max(lo, c.times.front());
		hi = std::min(hi, c.times.back());
	}
	return { lo, hi };
}

Result<Lattice> Lattice::build(const TakeReader &take, const TakeAlignment &alignment,
                               const LatticeOptions &options)
{
	const TakeManifest &manifest = take.manifest();
	const std::string takeName = take.dir().string();
	if (!(options.timeScale >= 0) || !std::isfinite(options.timeScale))
		return makeError(ErrorCode::InvalidArgument,
		                 "time scale " + number(options.timeScale) + " must be >= 0");
	std::vector<std::string> ids;
	for (const auto &c : manifest.cameras)
		ids.push_back(c.id);
	std::set<std::string> excluded;
	for (const auto &id : options.exclude) {
		if (std::find(ids.begin(), ids.end(), id) == ids.end()) {
			std::string list;
			for (const auto &known : ids)
				list += (list.empty() ? "" : ", ") + known;
			return makeError(ErrorCode::InvalidArgument,
			                 "--exclude " + id + ": no such camera in " + takeName +
			                         " (cameras: " + list + ")");
		}
		excluded.insert(id);
	}

	Lattice lattice;
	std::size_t total = 0;
	for (std::size_t c = 0; c < manifest.cameras.size(); ++c)
		total += take.frames(c).size();
	if (total == 0)
		return makeError(ErrorCode::InvalidData,
		                 takeName + ": the take holds no frames (nothing was recorded)");

	const TakeCamera *sizeOf = nullptr;
	for (std::size_t c = 0; c < manifest.cameras.size(); ++c) {
		const TakeCamera &tc = manifest.cameras[c];
		if (excluded.count(tc.id))
			continue;
		LatticeCamera cam;
		cam.id = tc.id;
		cam.takeIndex = c;
		cam.s = tc.position;
		cam.y = tc.positionY;
		cam.frames = take.frames(c);
		if (cam.frames.empty())
			return makeError(ErrorCode::InvalidData,
			                 takeName + ": camera '" + tc.id +
			                         "' holds no frames; leave it out with --exclude " +
			                         tc.id);
		if (sizeOf && (sizeOf->width != tc.width || sizeOf->height != tc.height))
			return makeError(ErrorCode::InvalidData,
			                 takeName + ": cameras differ in size: '" + sizeOf->id +
			                         "' is " + std::to_string(sizeOf->width) + "x" +
			                         std::to_string(sizeOf->height) + ", '" + tc.id +
			                         "' is " + std::to_string(tc.width) + "x" +
			                         std::to_string(tc.height) +
			                         " (a lattice blends images of one size)");
		sizeOf = &tc;
		const CameraAlignment *a = alignment.find(tc.id);
		if (!a)
			return makeError(ErrorCode::InvalidArgument,
			                 takeName + ": the alignment has no offset for camera '" +
			                         tc.id + "'");
		cam.alignment = *a;
		if (a->position && !cam.y)
			cam.s = *a->position;
		const std::int64_t first = cam.frames.front().deviceNs;
		for (std::size_t k = 0; k < cam.frames.size(); ++k) {
			const double t =
			        static_cast<double>(cam.frames[k].deviceNs - first) * 1e-9 +
			        a->offsetS;
			if (k > 0 && !(t > cam.times.back()))
				return makeError(
				        ErrorCode::InvalidData,
				        journalPath(take.dir(), tc.id).string() +
				                ": timestamps do not increase at frame " +
				                std::to_string(cam.frames[k].sequence) +
				                " (device time " +
				                std::to_string(cam.frames[k].deviceNs) +
				                " ns after " +
				                std::to_string(cam.frames[k - 1].deviceNs) +
				                " ns)");
			cam.times.push_back(t);
		}
		lattice.cameras_.push_back(std::move(cam));
	}
	if (lattice.cameras_.size() < 2)
		return makeError(
		        ErrorCode::InvalidArgument,
		        takeName + ": a lattice needs at least two cameras, " +
		                std::to_string(lattice.cameras_.size()) +
		                (excluded.empty() ? " in the take" : " remain after --exclude"));

	const std::size_t planar = static_cast<std::size_t>(
	        std::count_if(lattice.cameras_.begin(), lattice.cameras_.end(),
	                      [](const LatticeCamera &c) { return c.y.has_value(); }));
	if (planar != 0 && planar != lattice.cameras_.size())
		return makeError(ErrorCode::InvalidData,
		                 takeName + ": some cameras are placed at [x, y] and others on a "
		                            "line; place all of them one way");
	lattice.dimensions_ = planar ? 2 : 1;
	std::stable_sort(lattice.cameras_.begin(), lattice.cameras_.end(),
	                 [](const LatticeCamera &a, const LatticeCamera &b) {
		                 return a.s != b.s ? a.s < b.s : a.y.value_or(0) < b.y.value_or(0);
	                 });
	for (std::size_t i = 1; i < lattice.cameras_.size(); ++i) {
		const LatticeCamera &a = lattice.cameras_[i - 1], &b = lattice.cameras_[i];
		if (a.s == b.s && a.y == b.y)
			return makeError(
			        ErrorCode::InvalidData,
			        takeName + ": cameras '" + a.id + "' and '" + b.id +
			                "' share the position " + number(a.s) +
			                "; the lattice needs each camera at its own place");
	}

	for (std::size_t c = 0; c < lattice.cameras_.size(); ++c) {
		lattice.firstNode_.push_back(lattice.nodes_.size());
		for (std::size_t k = 0; k < lattice.cameras_[c].frames.size(); ++k)
			lattice.nodes_.push_back(LatticeNode { c, k });
	}

	// The default scale: one frame interval spans one camera step.
	std::vector<double> steps, intervals;
	for (std::size_t i = 0; i < lattice.cameras_.size(); ++i) {
		const LatticeCamera &c = lattice.cameras_[i];
		if (lattice.dimensions_ == 1 && i > 0)
			steps.push_back(c.s - lattice.cameras_[i - 1].s);
		if (lattice.dimensions_ == 2) {
			double nearest = std::numeric_limits<double>::max();
			for (const auto &o : lattice.cameras_)
				if (&o != &c)
					nearest = std::min(nearest,
					                   std::hypot(o.s - c.s, *o.y - *c.y));
			steps.push_back(nearest);
		}
		std::vector<double> dt;
		for (std::size_t k = 1; k < c.times.size(); ++k)
			dt.push_back(c.times[k] - c.times[k - 1]);
		if (!dt.empty())
			intervals.push_back(median(dt));
	}
	const double step = median(steps), interval = median(intervals);
	lattice.timeScale_ = options.timeScale > 0 ? options.timeScale
	                     : interval > 0        ? step / interval
	                                           : 1.0;

	auto done =
	        lattice.dimensions_ == 1 ? lattice.triangulateLine() : lattice.triangulatePlane();
	if (!done)
		return makeError(done.error().code, takeName + ": " + done.error().message);
	lattice.collectEdges();
	return lattice;
}

Result<void> Lattice::triangulateLine()
{
	for (std::size_t i = 0; i + 1 < cameras_.size(); ++i) {
		stripBegin_.push_back(simplices_.size());
		const LatticeCamera &a = cameras_[i], &b = cameras_[i + 1];
		if (a.frames.size() == 1 && b.frames.size() == 1) {
			simplices_.push_back({ nodeId(i, 0), nodeId(i + 1, 0), kNoNode, kNoNode });
			continue;
		}
		// Normalised strip coordinates: x 0 or kNormalSpan, t in the same
		// units (scaled by timeScale against the strip's width).
		const double width = b.s - a.s;
		const double t0 = std::min(a.times.front(), b.times.front());
		auto column = [&](const LatticeCamera &c) {
			std::vector<float> ys;
			for (double t : c.times)
				ys.push_back(static_cast<float>((t - t0) * timeScale_ / width *
				                                kNormalSpan));
			return ys;
		};
		const std::vector<float> left = column(a), right = column(b);
		// Float rounding could merge two frames of one camera; the stitch
		// needs increasing columns.
		for (const auto *ys : { &left, &right })
			for (std::size_t k = 1; k < ys->size(); ++k)
				if (!((*ys)[k] > (*ys)[k - 1]))
					return makeError(
					        ErrorCode::InvalidData,
					        "frames of camera '" + (ys == &left ? a.id : b.id) +
					                "' are too close in time to triangulate");
		const float span = static_cast<float>(kNormalSpan);
		auto triangles = delaunayStrip(left, right, span);
		if (triangles.empty())
			triangles = stitchStrip(left, right, span);
		// Deterministic order: by the triangle's earliest node.
		std::vector<std::array<std::size_t, 4>> strip;
		for (const auto &tri : triangles) {
			std::array<std::size_t, 4> s { kNoNode, kNoNode, kNoNode, kNoNode };
			for (int k = 0; k < 3; ++k)
				s[k] = nodeId(tri[k].first == 0 ? i : i + 1, tri[k].second);
			std::sort(s.begin(), s.begin() + 3);
			strip.push_back(s);
		}
		std::sort(strip.begin(), strip.end());
		simplices_.insert(simplices_.end(), strip.begin(), strip.end());
	}
	stripBegin_.push_back(simplices_.size());
	return {};
}

Result<void> Lattice::triangulatePlane()
{
	double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
	for (const auto &c : cameras_) {
		x0 = std::min(x0, c.s), x1 = std::max(x1, c.s);
		y0 = std::min(y0, *c.y), y1 = std::max(y1, *c.y);
	}
	const double extent = std::max(x1 - x0, y1 - y0);
	std::vector<cv::Point2f> points;
	cv::Subdiv2D subdiv(cv::Rect(-16, -16, static_cast<int>(kNormalSpan) + 32,
	                             static_cast<int>(kNormalSpan) + 32));
	for (const auto &c : cameras_) {
		points.emplace_back(static_cast<float>((c.s - x0) / extent * kNormalSpan),
		                    static_cast<float>((*c.y - y0) / extent * kNormalSpan));
		subdiv.insert(points.back());
	}
	std::vector<cv::Vec6f> list;
	subdiv.getTriangleList(list);
	for (const auto &t : list) {
		std::array<std::size_t, 3> tri {};
		bool ok = true;
		for (int k = 0; k < 3 && ok; ++k) {
			const auto it = std::find(points.begin(), points.end(),
			                          cv::Point2f(t[2 * k], t[2 * k + 1]));
			ok = it != points.end();
			if (ok)
				tri[k] = static_cast<std::size_t>(it - points.begin());
		}
		const double area = (double(t[2]) - t[0]) * (double(t[5]) - t[1]) -
		                    (double(t[4]) - t[0]) * (double(t[3]) - t[1]);
		if (ok && std::abs(area) > 1e-6) {
			std::sort(tri.begin(), tri.end());
			spatialTriangles_.push_back(tri);
		}
	}
	if (spatialTriangles_.empty())
		return makeError(ErrorCode::InvalidData,
		                 "the cameras' [x, y] positions lie on one line; give them "
		                 "scalar positions for a line rig");
	std::sort(spatialTriangles_.begin(), spatialTriangles_.end());

	for (const auto &tri : spatialTriangles_) {
		prismBegin_.push_back(simplices_.size());
		std::array<std::size_t, 3> at { 0, 0, 0 };
		for (;;) {
			// The earliest next frame of the three columns (ties: the
			// lower camera index, the same in every prism).
			int next = -1;
			double best = std::numeric_limits<double>::max();
			for (int k = 0; k < 3; ++k) {
				const LatticeCamera &c = cameras_[tri[k]];
				if (at[k] + 1 < c.times.size() && c.times[at[k] + 1] < best) {
					best = c.times[at[k] + 1];
					next = k;
				}
			}
			if (next < 0)
				break;
			std::array<std::size_t, 4> tet { nodeId(tri[0], at[0]),
				                         nodeId(tri[1], at[1]),
				                         nodeId(tri[2], at[2]),
				                         nodeId(tri[next], at[next] + 1) };
			simplices_.push_back(tet);
			++at[next];
		}
		// A prism whose cameras hold one frame each: the bottom triangle.
		if (prismBegin_.back() == simplices_.size())
			simplices_.push_back({ nodeId(tri[0], 0), nodeId(tri[1], 0),
			                       nodeId(tri[2], 0), kNoNode });
	}
	prismBegin_.push_back(simplices_.size());
	return {};
}

void Lattice::collectEdges()
{
	std::set<std::pair<std::size_t, std::size_t>> edges;
	for (const auto &s : simplices_)
		for (int i = 0; i < 4; ++i)
			for (int j = i + 1; j < 4; ++j)
				if (s[i] != kNoNode && s[j] != kNoNode)
					edges.insert(
					        { std::min(s[i], s[j]), std::max(s[i], s[j]) });
	edges_.assign(edges.begin(), edges.end());
}

Result<LatticeSample> Lattice::locateInStrip(std::size_t strip, double s, double t) const
{
	const LatticeCamera &a = cameras_[strip], &b = cameras_[strip + 1];
	const double width = b.s - a.s;
	const double lambda = std::clamp((s - a.s) / width, 0.0, 1.0);
	const auto first = simplices_.begin() + static_cast<std::ptrdiff_t>(stripBegin_[strip]);
	const auto last = simplices_.begin() + static_cast<std::ptrdiff_t>(stripBegin_[strip + 1]);
	auto outside = [&]() {
		const double lo = std::min(a.times.front(), b.times.front());
		const double hi = std::max(a.times.back(), b.times.back());
		return makeError(ErrorCode::InvalidArgument,
		                 "t = " + number(t) +
		                         " s is outside the lattice at s = " + number(s) +
		                         " (between cameras '" + a.id + "' and '" + b.id +
		                         "' it spans t from " + number(lo) + " to " + number(hi) +
		                         " s, narrower between their first and "
		                         "last frames)");
	};
	if (last - first == 1 && (*first)[2] == kNoNode) {
		const double ta = a.times.front(), tb = b.times.front();
		if (t < std::min(ta, tb) - 1e-9 || t > std::max(ta, tb) + 1e-9)
			return outside();
		const double w[2] = { 1.0 - lambda, lambda };
		return sampleOf(first->data(), w, 2);
	}
	const double t0 = std::min(a.times.front(), b.times.front());
	auto point = [&](std::size_t id) {
		const LatticeNode &n = nodes_[id];
		return cv::Point2d(n.camera == strip ? 0.0 : 1.0,
		                   (nodeTime(id) - t0) * timeScale_ / width);
	};
	const cv::Point2d p(lambda, (t - t0) * timeScale_ / width);
	for (auto it = first; it != last; ++it) {
		std::array<double, 3> w {};
		if (!barycentric2(point((*it)[0]), point((*it)[1]), point((*it)[2]), p, w))
			continue;
		if (w[0] >= -kInside && w[1] >= -kInside && w[2] >= -kInside)
			return sampleOf(it->data(), w.data(), 3);
	}
	return outside();
}

Result<LatticeSample> Lattice::locate(double s, double t) const
{
	if (dimensions_ != 1)
		return makeError(ErrorCode::InvalidArgument,
		                 "the lattice is 2-D: give x, y and t, not s and t");
	const auto [lo, hi] = sRange();
	if (!std::isfinite(s) || !std::isfinite(t) || s < lo || s > hi)
		return makeError(ErrorCode::InvalidArgument,
		                 "s = " + number(s) +
		                         " is outside the lattice (the cameras span s from " +
		                         number(lo) + " to " + number(hi) + ")");
	std::size_t strip = 0;
	while (strip + 2 < cameras_.size() && s > cameras_[strip + 1].s)
		++strip;
	auto sample = locateInStrip(strip, s, t);
	// On a camera's column, the strip on its other side may hold the time.
	if (!sample && strip + 2 < cameras_.size() && s == cameras_[strip + 1].s)
		if (auto other = locateInStrip(strip + 1, s, t))
			return other;
	return sample;
}

Result<LatticeSample> Lattice::locate(double x, double y, double t) const
{
	if (dimensions_ != 2)
		return makeError(ErrorCode::InvalidArgument,
		                 "the lattice is 1-D: give s and t, not x, y and t");
	if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(t))
		return makeError(ErrorCode::InvalidArgument, "x, y and t must be finite");
	bool inPlane = false;
	for (std::size_t i = 0; i < spatialTriangles_.size(); ++i) {
		const auto &tri = spatialTriangles_[i];
		std::array<double, 3> w {};
		auto p2 = [&](std::size_t c) { return cv::Point2d(cameras_[c].s, *cameras_[c].y); };
		if (!barycentric2(p2(tri[0]), p2(tri[1]), p2(tri[2]), cv::Point2d(x, y), w) ||
		    w[0] < -kInside || w[1] < -kInside || w[2] < -kInside)
			continue;
		inPlane = true;
		const cv::Vec3d p(x, y, t * timeScale_);
		auto p3 = [&](std::size_t id) {
			const LatticeCamera &c = cameras_[nodes_[id].camera];
			return cv::Vec3d(c.s, *c.y, nodeTime(id) * timeScale_);
		};
		for (std::size_t k = prismBegin_[i]; k < prismBegin_[i + 1]; ++k) {
			const auto &tet = simplices_[k];
			if (tet[3] == kNoNode) {
				// One instant: the prism is its bottom triangle.
				if (std::abs(nodeTime(tet[0]) - t) < 1e-9)
					return sampleOf(tet.data(), w.data(), 3);
				continue;
			}
			std::array<double, 4> b {};
			if (barycentric3({ p3(tet[0]), p3(tet[1]), p3(tet[2]), p3(tet[3]) }, p,
			                 b) &&
			    b[0] >= -kInside && b[1] >= -kInside && b[2] >= -kInside &&
			    b[3] >= -kInside)
				return sampleOf(tet.data(), b.data(), 4);
		}
	}
	if (!inPlane)
		return makeError(ErrorCode::InvalidArgument,
		                 "(x, y) = (" + number(x) + ", " + number(y) +
		                         ") is outside the cameras' hull");
	const auto [lo, hi] = commonTimeRange();
	return makeError(ErrorCode::InvalidArgument,
	                 "t = " + number(t) + " s is outside the lattice at (" + number(x) + ", " +
	                         number(y) + ") (every camera has frames from " + number(lo) +
	                         " to " + number(hi) + " s)");
}

std::size_t Lattice::nearestNode(double s, double t, std::optional<double> y) const
{
	std::size_t best = kNoNode;
	double bestD = std::numeric_limits<double>::max();
	for (std::size_t id = 0; id < nodes_.size(); ++id) {
		const LatticeCamera &c = cameras_[nodes_[id].camera];
		const double ds = c.s - s, dy = y && c.y ? *c.y - *y : 0.0,
		             dt = (nodeTime(id) - t) * timeScale_;
		const double d = ds * ds + dy * dy + dt * dt;
		if (d < bestD) {
			bestD = d;
			best = id;
		}
	}
	return best;
}

} // namespace timeslice::core
