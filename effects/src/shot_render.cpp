// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/shot_render.h"

#include <algorithm>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>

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
                           const RenderOptions &options)
    : interpolator_(interpolator), lattice_(lattice), fields_(fields), solveMissing_(solveMissing),
      options_(options)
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

core::Result<cv::Mat> ShotRenderer::renderFrame(const Shot &shot, int frame)
{
	auto samples = frameLatticeSamples(lattice_, shot, frame);
	if (!samples)
		return std::unexpected(samples.error());
	cv::Mat sum;
	for (const auto &[sample, weight] : *samples) {
		auto view = renderSample(sample);
		if (!view)
			return std::unexpected(view.error());
		if (sum.empty())
			sum = cv::Mat(view->size(), CV_32FC3, cv::Scalar::all(0));
		cv::Mat f;
		view->convertTo(f, CV_32FC3);
		cv::scaleAdd(f, weight, sum, sum);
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
