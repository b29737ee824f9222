// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/lattice_view.h"

#include <cmath>

#include "timeslice/effects/confidence.h"

namespace timeslice::effects {

namespace {

/// A field with NaN entries zeroed and its validity as confidence.
void cleanField(const cv::Mat &flow, const cv::Mat &valid, const RenderOptions &options,
                cv::Mat &field, cv::Mat &confidence)
{
	// Every pixel gets a confidence of its own here: a NaN's is zeroed below.
	confidence = valid.empty() ? cv::Mat(flow.size(), CV_32F, cv::Scalar(1.0))
	                           : confidenceFromValidity(valid, options.invalidConfidence);
	field = flow.clone();
	for (int y = 0; y < field.rows; ++y) {
		auto *f = field.ptr<cv::Vec2f>(y);
		float *c = confidence.ptr<float>(y);
		for (int x = 0; x < field.cols; ++x)
			if (!std::isfinite(f[x][0]) || !std::isfinite(f[x][1])) {
				f[x] = cv::Vec2f(0.0f, 0.0f);
				c[x] = 0.0f;
			}
	}
}

} // namespace

core::Result<BlendInput> sampleInput(const core::LatticeFields &fields,
                                     const core::LatticeSample &sample, bool solveMissing,
                                     const RenderOptions &options)
{
	const std::size_t n = sample.nodes.size();
	BlendInput input;
	input.fields.assign(n, std::vector<cv::Mat>(n));
	input.confidence.resize(n);
	for (std::size_t i = 0; i < n; ++i) {
		auto image = fields.image(sample.nodes[i]);
		if (!image)
			return std::unexpected(image.error());
		input.images.push_back(*image);
	}
	for (std::size_t i = 0; i < n; ++i)
		for (std::size_t j = i + 1; j < n; ++j) {
			auto pair = fields.fields(sample.nodes[i], sample.nodes[j], solveMissing);
			if (!pair)
				return std::unexpected(pair.error());
			cv::Mat confidence[2];
			cleanField(pair->flowAToB, pair->validA, options, input.fields[i][j],
			           confidence[0]);
			cleanField(pair->flowBToA, pair->validB, options, input.fields[j][i],
			           confidence[1]);
			for (int k = 0; k < 2; ++k) {
				cv::Mat &target = input.confidence[k == 0 ? i : j];
				if (target.empty())
					target = confidence[k];
				else
					cv::min(target, confidence[k], target);
			}
		}
	return input;
}

core::Result<cv::Mat> renderSample(Interpolator &interpolator, const core::LatticeFields &fields,
                                   const core::LatticeSample &sample, bool solveMissing,
                                   const RenderOptions &options)
{
	if (sample.nodes.size() == 1)
		return fields.image(sample.nodes[0]);
	auto input = sampleInput(fields, sample, solveMissing, options);
	if (!input)
		return std::unexpected(input.error());
	if (auto ok = interpolator.setInput(*input); !ok)
		return std::unexpected(ok.error());
	return interpolator.render(sample.weights, options);
}

core::Result<cv::Mat> blendSample(const core::LatticeFields &fields,
                                  const core::LatticeSample &sample)
{
	cv::Mat sum;
	for (std::size_t i = 0; i < sample.nodes.size(); ++i) {
		auto image = fields.image(sample.nodes[i]);
		if (!image)
			return std::unexpected(image.error());
		cv::Mat f;
		image->convertTo(f, CV_32FC3, sample.weights[i]);
		if (sum.empty())
			sum = f;
		else
			sum += f;
	}
	cv::Mat out;
	sum.convertTo(out, CV_8UC3);
	return out;
}

} // namespace timeslice::effects
