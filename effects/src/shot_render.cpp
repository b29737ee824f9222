// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/shot_render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "timeslice/core/bilinear.h"
#include "timeslice/effects/lattice_view.h"

namespace timeslice::effects {

namespace {

std::string number(double v)
{
	std::ostringstream s;
	s.precision(6);
	s << v;
	return s.str();
}

core::Result<core::LatticeSample> locateSample(const core::Lattice &lattice, const Sample &s)
{
	if (lattice.dimensions() != 1)
		return core::makeError(core::ErrorCode::Unsupported,
		                       "shots of 2-D camera arrays are not supported yet (the "
		                       "shot's path is along s only)");
	return lattice.locate(s.s, s.t);
}

/// The camera whose s the shot's camera path holds throughout, or kNoNode.
std::size_t heldCamera(const core::Lattice &lattice, const Shot &shot)
{
	const auto [lo, hi] = shot.camera.range();
	if (!(lo == hi))
		return core::Lattice::kNoNode;
	for (std::size_t c = 0; c < lattice.cameras().size(); ++c)
		if (std::abs(lattice.cameras()[c].s - lo) < 1e-9)
			return c;
	return core::Lattice::kNoNode;
}

/// The frames of camera \p c whose intervals cover [t0, t1]: the last
/// frame at or before t0 to the first at or after t1 (clamped).
std::pair<std::size_t, std::size_t> framesCovering(const core::LatticeCamera &c, double t0,
                                                   double t1)
{
	const auto &times = c.times;
	const auto first = std::upper_bound(times.begin(), times.end(), t0);
	const auto last = std::lower_bound(times.begin(), times.end(), t1);
	const std::size_t a =
	        first == times.begin() ? 0 : static_cast<std::size_t>(first - times.begin()) - 1;
	const std::size_t b =
	        std::min(static_cast<std::size_t>(last - times.begin()), times.size() - 1);
	return { a, std::max(a, b) };
}

/// The camera and frame a restoration names, with both neighbours.
core::Result<std::pair<std::size_t, std::size_t>> restoredNode(const core::Lattice &lattice,
                                                               const Restoration &r)
{
	const std::size_t c = lattice.cameraIndex(r.camera);
	if (c == core::Lattice::kNoNode)
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "restoration: camera '" + r.camera +
		                               "' is not in the lattice");
	const auto &frames = lattice.cameras()[c].frames;
	if (r.frame < 1 || static_cast<std::size_t>(r.frame) + 1 >= frames.size())
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "restoration: frame " + std::to_string(r.frame) +
		                               " of camera '" + r.camera +
		                               "' needs a previous and a next frame to be "
		                               "filled from (the camera has frames 0 to " +
		                               std::to_string(frames.size() - 1) + ")");
	return std::pair { c, static_cast<std::size_t>(r.frame) };
}

/// Bilinear sample of the CV_32FC2 \p flow at \p p (the border replicated).
cv::Point2f flowAt(const cv::Mat &flow, cv::Point2f p)
{
	const cv::Vec2f v = core::sampleBilinear<cv::Vec2f>(flow, p.x, p.y);
	return { v[0], v[1] };
}

constexpr float kLost = std::numeric_limits<float>::quiet_NaN();

/// \p p moved through \p flow where \p valid says the field is
/// consistent there and the result stays inside; else lost.
cv::Point2f follow(cv::Point2f p, const cv::Mat &flow, const cv::Mat &valid)
{
	if (std::isnan(p.x))
		return p;
	const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
	if (x < 0 || y < 0 || x >= flow.cols || y >= flow.rows ||
	    (!valid.empty() && valid.at<std::uint8_t>(y, x) == 0))
		return { kLost, kLost };
	const cv::Point2f q = p + flowAt(flow, p);
	if (q.x < 0 || q.y < 0 || q.x > static_cast<float>(flow.cols - 1) ||
	    q.y > static_cast<float>(flow.rows - 1))
		return { kLost, kLost };
	return q;
}

} // namespace

core::Result<void> checkShotAgainst(const Shot &shot, const core::TakeManifest &take,
                                    const core::Lattice &lattice)
{
	if (shot.take.name != take.name || shot.take.startTimeUtc != take.startTimeUtc)
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "the shot was made for take '" + shot.take.name + "' (" +
		                               shot.take.startTimeUtc + "), not for '" + take.name +
		                               "' (" + take.startTimeUtc + ")");
	const auto [s0, s1] = lattice.sRange();
	const auto [t0, t1] = lattice.commonTimeRange();
	const double eps = 1e-9;
	if (shot.limits.sMin < s0 - eps || shot.limits.sMax > s1 + eps ||
	    shot.limits.tMin < t0 - eps || shot.limits.tMax > t1 + eps)
		return core::makeError(
		        core::ErrorCode::InvalidArgument,
		        "the shot's samples span s " + number(shot.limits.sMin) + " to " +
		                number(shot.limits.sMax) + " and t " + number(shot.limits.tMin) +
		                " to " + number(shot.limits.tMax) + " s, outside the lattice (s " +
		                number(s0) + " to " + number(s1) + ", t " + number(t0) + " to " +
		                number(t1) + " s)");
	return {};
}

core::Result<std::vector<std::pair<core::LatticeSample, double>>>
frameLatticeSamples(const core::Lattice &lattice, const Shot &shot, int frame)
{
	std::vector<std::pair<core::LatticeSample, double>> out;
	for (const Sample &s : shot.frameSamples(frame)) {
		auto located = locateSample(lattice, s);
		if (!located)
			return core::makeError(located.error().code,
			                       "frame " + std::to_string(frame) + ": " +
			                               located.error().message);
		out.emplace_back(std::move(*located), s.weight);
	}
	return out;
}

core::Result<std::vector<core::NodePair>> shotPairs(const core::Lattice &lattice, const Shot &shot)
{
	std::set<core::NodePair> pairs;
	if (shot.restoration) {
		auto node = restoredNode(lattice, *shot.restoration);
		if (!node)
			return std::unexpected(node.error());
		const auto [c, k] = *node;
		pairs.insert({ lattice.nodeId(c, k - 1), lattice.nodeId(c, k + 1) });
	}
	if (shot.motionCompensation) {
		// Every frame-to-frame field the region is followed through.
		const std::size_t c = heldCamera(lattice, shot);
		if (c != core::Lattice::kNoNode) {
			const auto [a, b] = framesCovering(lattice.cameras()[c], shot.limits.tMin,
			                                   shot.limits.tMax);
			for (std::size_t k = a; k < b; ++k)
				pairs.insert({ lattice.nodeId(c, k), lattice.nodeId(c, k + 1) });
		}
	}
	for (int f = 0; f < shot.frames; ++f) {
		auto samples = frameLatticeSamples(lattice, shot, f);
		if (!samples)
			return std::unexpected(samples.error());
		for (const auto &[sample, weight] : *samples)
			for (std::size_t i = 0; i < sample.nodes.size(); ++i)
				for (std::size_t j = i + 1; j < sample.nodes.size(); ++j)
					pairs.insert(
					        { std::min(sample.nodes[i], sample.nodes[j]),
					          std::max(sample.nodes[i], sample.nodes[j]) });
	}
	return std::vector<core::NodePair>(pairs.begin(), pairs.end());
}

ShotRenderer::ShotRenderer(Interpolator &interpolator, const core::Lattice &lattice,
                           const core::LatticeFields &fields, bool solveMissing,
                           const RenderOptions &options, std::filesystem::path shotFolder)
    : interpolator_(interpolator), lattice_(lattice), fields_(fields), solveMissing_(solveMissing),
      options_(options), shotFolder_(std::move(shotFolder))
{}

core::Result<cv::Mat> ShotRenderer::renderSample(const core::LatticeSample &sample)
{
	++samples_;
	if (sample.nodes.size() == 1)
		return fields_.image(sample.nodes[0]);
	if (sample.nodes != inputNodes_) {
		auto input = sampleInput(fields_, sample, solveMissing_, options_);
		if (!input)
			return std::unexpected(input.error());
		if (auto ok = interpolator_.setInput(*input); !ok)
			return std::unexpected(ok.error());
		inputNodes_ = sample.nodes;
	}
	return interpolator_.render(sample.weights, options_);
}

core::Result<void> ShotRenderer::trackRegion(const Shot &shot)
{
	const MotionRegion &g = *shot.motionCompensation;
	const std::size_t c = heldCamera(lattice_, shot);
	if (c == core::Lattice::kNoNode)
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "motion compensation follows the region through one "
		                       "camera's frames: the shot's camera path must stay at "
		                       "one camera");
	const std::string key = std::to_string(c) + "/" + std::to_string(g.x) + "," +
	                        std::to_string(g.y) + "," + std::to_string(g.width) + "," +
	                        std::to_string(g.height) + "@" + std::to_string(g.anchorAt) + "/" +
	                        std::to_string(shot.width) + "x" + std::to_string(shot.height) +
	                        "/" + std::to_string(shot.limits.tMin) + "-" +
	                        std::to_string(shot.limits.tMax);
	if (track_ && track_->key == key)
		return {};
	const core::LatticeCamera &cam = lattice_.cameras()[c];
	const double anchorT = shot.time.valueAt(g.anchorAt);
	const auto [a, b] = framesCovering(cam, std::min(shot.limits.tMin, anchorT),
	                                   std::max(shot.limits.tMax, anchorT));
	auto image = fields_.image(lattice_.nodeId(c, a));
	if (!image)
		return std::unexpected(image.error());
	// The region in the take's pixels, a grid of points over it.
	const double sx = static_cast<double>(image->cols) / shot.width;
	const double sy = static_cast<double>(image->rows) / shot.height;
	const double x0 = g.x * sx, y0 = g.y * sy, w = g.width * sx, h = g.height * sy;
	const int n = 16;
	std::vector<cv::Point2f> grid;
	for (int j = 0; j < n; ++j)
		for (int i = 0; i < n; ++i)
			grid.emplace_back(static_cast<float>(x0 + (i + 0.5) * w / n),
			                  static_cast<float>(y0 + (j + 0.5) * h / n));

	// Start at the frame nearest the anchor and follow the points both ways.
	std::size_t start = a;
	for (std::size_t k = a; k <= b; ++k)
		if (std::abs(cam.times[k] - anchorT) < std::abs(cam.times[start] - anchorT))
			start = k;
	RegionTrack track;
	track.key = key;
	track.camera = c;
	track.firstFrame = a;
	track.points.assign(b - a + 1, {});
	track.points[start - a] = grid;
	for (std::size_t k = start; k < b; ++k) {
		auto f = fields_.fields(lattice_.nodeId(c, k), lattice_.nodeId(c, k + 1),
		                        solveMissing_);
		if (!f)
			return std::unexpected(f.error());
		for (const cv::Point2f &p : track.points[k - a])
			track.points[k + 1 - a].push_back(follow(p, f->flowAToB, f->validA));
	}
	for (std::size_t k = start; k > a; --k) {
		auto f = fields_.fields(lattice_.nodeId(c, k - 1), lattice_.nodeId(c, k),
		                        solveMissing_);
		if (!f)
			return std::unexpected(f.error());
		for (const cv::Point2f &p : track.points[k - a])
			track.points[k - 1 - a].push_back(follow(p, f->flowBToA, f->validB));
	}
	track_ = std::move(track);
	return {};
}

std::vector<cv::Point2f> ShotRenderer::regionPointsAt(double t) const
{
	const auto &times = lattice_.cameras()[track_->camera].times;
	const std::size_t a = track_->firstFrame, b = a + track_->points.size() - 1;
	std::size_t k = a;
	while (k + 1 < b && times[k + 1] <= t)
		++k;
	if (a == b)
		return track_->points.front();
	const double u = std::clamp((t - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0);
	const auto &p = track_->points[k - a], &q = track_->points[k + 1 - a];
	std::vector<cv::Point2f> out(p.size());
	for (std::size_t i = 0; i < p.size(); ++i)
		out[i] = p[i] * static_cast<float>(1 - u) + q[i] * static_cast<float>(u);
	return out;
}

core::Result<cv::Matx23d> ShotRenderer::regionMotion(const Shot &shot, double t) const
{
	const double anchorT = shot.time.valueAt(shot.motionCompensation->anchorAt);
	const std::vector<cv::Point2f> from = regionPointsAt(anchorT), to = regionPointsAt(t);
	std::vector<cv::Point2f> p, q;
	for (std::size_t i = 0; i < from.size(); ++i)
		if (!std::isnan(from[i].x) && !std::isnan(to[i].x)) {
			p.push_back(from[i]);
			q.push_back(to[i]);
		}
	const std::size_t needed = from.size() / 8;
	cv::Mat m;
	if (p.size() >= std::max<std::size_t>(needed, 3))
		m = cv::estimateAffinePartial2D(p, q, cv::noArray(), cv::RANSAC, 1.0);
	if (m.empty())
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "motion compensation: the region is lost at t = " +
		                               number(t) + " s (" + std::to_string(p.size()) +
		                               " of its " + std::to_string(from.size()) +
		                               " points followed there; it must stay in view "
		                               "and visible)");
	return cv::Matx23d(m);
}

core::Result<cv::Mat> ShotRenderer::restoreFrame(const Shot &shot)
{
	const Restoration &r = *shot.restoration;
	auto node = restoredNode(lattice_, r);
	if (!node)
		return std::unexpected(node.error());
	const auto [c, k] = *node;
	const std::size_t id = lattice_.nodeId(c, k);
	auto recorded = fields_.image(id);
	if (!recorded)
		return std::unexpected(recorded.error());
	const std::filesystem::path maskPath =
	        std::filesystem::path(r.mask).is_absolute() || shotFolder_.empty()
	                ? std::filesystem::path(r.mask)
	                : shotFolder_ / r.mask;
	const cv::Mat mask = cv::imread(maskPath.string(), cv::IMREAD_GRAYSCALE);
	if (mask.empty())
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       maskPath.string() + ": cannot read the restoration mask");
	if (mask.size() != recorded->size())
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       maskPath.string() + ": the mask is " +
		                               std::to_string(mask.cols) + "x" +
		                               std::to_string(mask.rows) + ", the frame " +
		                               std::to_string(recorded->cols) + "x" +
		                               std::to_string(recorded->rows));
	const std::size_t before = lattice_.nodeId(c, k - 1), after = lattice_.nodeId(c, k + 1);
	const double t0 = lattice_.nodeTime(before), t1 = lattice_.nodeTime(after);
	const float u = static_cast<float>((lattice_.nodeTime(id) - t0) / (t1 - t0));
	core::LatticeSample between;
	between.nodes = { before, after };
	between.weights = { 1 - u, u };
	auto filled = renderSample(between);
	if (!filled)
		return std::unexpected(filled.error());
	cv::Mat out;
	recorded->convertTo(out, CV_32FC3);
	cv::Mat fill;
	filled->convertTo(fill, CV_32FC3);
	fill.copyTo(out, mask);
	return out;
}

core::Result<cv::Mat> ShotRenderer::renderFrame(const Shot &shot, int frame)
{
	cv::Mat sum;
	if (shot.restoration) {
		auto restored = restoreFrame(shot);
		if (!restored)
			return std::unexpected(restored.error());
		sum = *restored;
	} else {
		auto samples = frameLatticeSamples(lattice_, shot, frame);
		if (!samples)
			return std::unexpected(samples.error());
		if (shot.motionCompensation)
			if (auto ok = trackRegion(shot); !ok)
				return std::unexpected(ok.error());
		const auto plain = shot.frameSamples(frame);
		for (std::size_t i = 0; i < samples->size(); ++i) {
			const auto &[sample, weight] = (*samples)[i];
			auto view = renderSample(sample);
			if (!view)
				return std::unexpected(view.error());
			if (sum.empty())
				sum = cv::Mat(view->size(), CV_32FC3, cv::Scalar::all(0));
			cv::Mat f;
			view->convertTo(f, CV_32FC3);
			if (shot.motionCompensation) {
				auto m = regionMotion(shot, plain[i].t);
				if (!m)
					return std::unexpected(m.error());
				cv::Mat moved;
				cv::warpAffine(f, moved, cv::Mat(*m), f.size(),
				               cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
				               cv::BORDER_REPLICATE);
				f = moved;
			}
			cv::scaleAdd(f, weight, sum, sum);
		}
	}
	if (sum.cols != shot.width || sum.rows != shot.height) {
		cv::Mat resized;
		cv::resize(sum, resized, cv::Size(shot.width, shot.height), 0, 0,
		           sum.cols > shot.width ? cv::INTER_AREA : cv::INTER_LINEAR);
		sum = resized;
	}
	return sum;
}

cv::Mat toBgr8(const cv::Mat &frame)
{
	cv::Mat out;
	frame.convertTo(out, CV_8UC3);
	return out;
}

} // namespace timeslice::effects
