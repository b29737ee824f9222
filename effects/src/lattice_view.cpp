// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/lattice_view.h"

#include <utility>

#include "timeslice/effects/confidence.h"

namespace timeslice::effects {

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
			RenderableField ab = renderableField(pair->flowAToB, pair->validA,
			                                     options.invalidConfidence);
			RenderableField ba = renderableField(pair->flowBToA, pair->validB,
			                                     options.invalidConfidence);
			input.fields[i][j] = std::move(ab.field);
			input.fields[j][i] = std::move(ba.field);
			// An image's confidence is the least any of its fields gives it.
			for (auto [node, confidence] :
			     { std::pair { i, &ab.confidence }, std::pair { j, &ba.confidence } }) {
				cv::Mat &target = input.confidence[node];
				if (target.empty())
					target = *confidence;
				else
					cv::min(target, *confidence, target);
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
