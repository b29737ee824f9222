// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/interpolation.h"

#include <cmath>
#include <cstddef>
#include <new>
#include <string>
#include <utility>

#include "timeslice/effects/confidence.h"

namespace timeslice::effects {
namespace {

std::unexpected<core::Error> invalid(std::string message)
{
	return core::makeError(core::ErrorCode::InvalidArgument, std::move(message));
}

std::string describe(const cv::Mat &m)
{
	return std::to_string(m.cols) + "x" + std::to_string(m.rows) + " " +
	       cv::typeToString(m.type());
}

std::string fieldName(std::size_t i, std::size_t j)
{
	return "field " + std::to_string(i) + "->" + std::to_string(j);
}

} // namespace

core::Result<void> BlendInput::check() const
{
	const std::size_t n = images.size();
	if (n < 2 || n > 4)
		return invalid("blend: 2 to 4 images are needed, got " + std::to_string(n));
	const cv::Mat &first = images.front();
	if (first.empty() || first.type() != CV_8UC3)
		return invalid("blend: image 0 must be a non-empty CV_8UC3, got " +
		               describe(first));
	for (std::size_t i = 1; i < n; ++i)
		if (images[i].type() != CV_8UC3 || images[i].size() != first.size())
			return invalid("blend: image " + std::to_string(i) +
			               " must be CV_8UC3 of " + describe(first) + "'s size, got " +
			               describe(images[i]));
	if (fields.size() != n)
		return invalid("blend: fields must be " + std::to_string(n) + " x " +
		               std::to_string(n) + ", got " + std::to_string(fields.size()) +
		               " rows");
	for (std::size_t i = 0; i < n; ++i) {
		if (fields[i].size() != n)
			return invalid("blend: fields row " + std::to_string(i) + " must have " +
			               std::to_string(n) + " entries, got " +
			               std::to_string(fields[i].size()));
		for (std::size_t j = 0; j < n; ++j) {
			const cv::Mat &f = fields[i][j];
			if (i == j || f.empty())
				continue;
			if (f.type() != CV_32FC2 || f.size() != first.size())
				return invalid("blend: " + fieldName(i, j) +
				               " must be CV_32FC2 of the image size (" +
				               describe(first) + "), got " + describe(f));
			cv::Point at;
			if (!cv::checkRange(f, true, &at))
				return invalid("blend: " + fieldName(i, j) +
				               " has a non-finite (NaN or inf) entry at (" +
				               std::to_string(at.x) + ", " + std::to_string(at.y) +
				               ")");
		}
	}
	if (!confidence.empty() && confidence.size() != n)
		return invalid("blend: confidence must be empty or one per image, got " +
		               std::to_string(confidence.size()));
	for (std::size_t i = 0; i < confidence.size(); ++i) {
		const cv::Mat &c = confidence[i];
		if (c.empty())
			continue;
		if (c.type() != CV_32FC1 || c.size() != first.size() ||
		    !cv::checkRange(c, true, nullptr, 0.0, 1.0 + 1e-6))
			return invalid("blend: confidence " + std::to_string(i) +
			               " must be CV_32FC1 of the image size with values in [0, 1], "
			               "got " +
			               describe(c));
	}
	return {};
}

core::Result<void> checkWeights(std::span<const float> weights, std::size_t imageCount)
{
	auto list = [&] {
		std::string s;
		for (float w : weights)
			s += (s.empty() ? "" : ", ") + std::to_string(w);
		return "(" + s + ")";
	};
	if (weights.size() != imageCount)
		return invalid("blend: " + std::to_string(imageCount) +
		               " weights are needed, got " + std::to_string(weights.size()) + " " +
		               list());
	double sum = 0.0;
	for (float w : weights) {
		if (!std::isfinite(w) || w < 0.0f)
			return invalid("blend: weights must be finite and >= 0, got " + list());
		sum += w;
	}
	if (std::abs(sum - 1.0) > 1e-4)
		return invalid("blend: weights must sum to 1 (within 1e-4), got " + list() +
		               " summing to " + std::to_string(sum));
	return {};
}

core::Result<std::vector<WarpLayer>> warpLayers(const BlendInput &input,
                                                std::span<const float> weights)
{
	try {
		if (auto ok = input.check(); !ok)
			return std::unexpected(ok.error());
		if (auto ok = checkWeights(weights, input.images.size()); !ok)
			return std::unexpected(ok.error());
		const std::size_t n = input.images.size();
		std::vector<WarpLayer> layers(n);
		for (std::size_t i = 0; i < n; ++i) {
			WarpLayer &layer = layers[i];
			layer.image = input.images[i];
			layer.weight = weights[i];
			if (!input.confidence.empty())
				layer.confidence = input.confidence[i];
			layer.displacement = cv::Mat::zeros(input.images[i].size(), CV_32FC2);
			if (!(weights[i] > 0.0f))
				continue;
			// D_i = sum_j w_j d_ij, accumulated in image order (the GL
			// renderer's preparation pass adds the terms in the same order).
			for (std::size_t j = 0; j < n; ++j) {
				if (j == i || !(weights[j] > 0.0f))
					continue;
				const cv::Mat &f = input.fields[i][j];
				if (f.empty())
					return invalid(
					        "blend: " + fieldName(i, j) +
					        " is needed (both weights are positive) but empty");
				cv::scaleAdd(f, weights[j], layer.displacement, layer.displacement);
			}
		}
		return layers;
	} catch (const cv::Exception &e) {
		return invalid(std::string("blend: OpenCV error: ") + e.what());
	} catch (const std::bad_alloc &) {
		return invalid("blend: out of memory");
	}
}

core::Result<cv::Mat> interpolateImages(const BlendInput &input, std::span<const float> weights,
                                        const RenderOptions &options)
{
	auto layers = warpLayers(input, weights);
	if (!layers)
		return std::unexpected(layers.error());
	return renderLayers(*layers, options);
}

core::Result<BlendInput> pairInput(const cv::Mat &a, const cv::Mat &b, const cv::Mat &flowAToB,
                                   const cv::Mat &flowBToA, const cv::Mat &validA,
                                   const cv::Mat &validB, const RenderOptions &options)
{
	try {
		if (a.empty() || a.type() != CV_8UC3 || b.type() != CV_8UC3 || b.size() != a.size())
			return invalid("pair: images must be CV_8UC3 of one size, got " +
			               describe(a) + " and " + describe(b));
		BlendInput input;
		input.images = { a, b };
		input.fields.assign(2, std::vector<cv::Mat>(2));
		input.confidence.resize(2);
		const cv::Mat *flows[] = { &flowAToB, &flowBToA };
		const cv::Mat *masks[] = { &validA, &validB };
		for (int i = 0; i < 2; ++i) {
			const cv::Mat &flow = *flows[i];
			const cv::Mat &mask = *masks[i];
			if (flow.type() != CV_32FC2 || flow.size() != a.size())
				return invalid("pair: " + fieldName(i, 1 - i) +
				               " must be CV_32FC2 of the image size, got " +
				               describe(flow));
			if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != a.size()))
				return invalid("pair: validity mask " + std::to_string(i) +
				               " must be CV_8UC1 of the image size, got " +
				               describe(mask));
			RenderableField r = renderableField(flow, mask, options.invalidConfidence);
			input.fields[i][1 - i] = std::move(r.field);
			input.confidence[i] = std::move(r.confidence);
		}
		return input;
	} catch (const cv::Exception &e) {
		return invalid(std::string("pair: OpenCV error: ") + e.what());
	} catch (const std::bad_alloc &) {
		return invalid("pair: out of memory");
	}
}

} // namespace timeslice::effects
