// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "palette.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <opencv2/core/utility.hpp>

namespace timeslice::core::edglet_detail {

namespace {

// Pixels used to fit the palette (stride grid).
constexpr int kPaletteSamples = 6000;
constexpr int kKMeansIterations = 20;

} // namespace

/// Deterministic k-means++ seeding plus Lloyd iterations on a stride grid of
/// pixels; fewer centres when the image has fewer distinct colours.
std::vector<cv::Vec3f> buildPalette(const cv::Mat &lab, int k, unsigned seed)
{
	const int total = lab.rows * lab.cols;
	const int stride =
	        std::max(1, static_cast<int>(std::sqrt(total / double(kPaletteSamples))));
	std::vector<cv::Vec3d> samples;
	for (int y = stride / 2; y < lab.rows; y += stride) {
		const cv::Vec3f *row = lab.ptr<cv::Vec3f>(y);
		for (int x = stride / 2; x < lab.cols; x += stride)
			samples.emplace_back(row[x]);
	}
	const size_t n = samples.size();
	auto dist2 = [](const cv::Vec3d &a, const cv::Vec3d &b) {
		const cv::Vec3d d = a - b;
		return d.dot(d);
	};
	cv::RNG rng(seed);
	std::vector<cv::Vec3d> centres;
	centres.push_back(samples[static_cast<size_t>(rng.uniform(0, static_cast<int>(n)))]);
	std::vector<double> nearest(n);
	for (size_t i = 0; i < n; ++i)
		nearest[i] = dist2(samples[i], centres[0]);
	while (static_cast<int>(centres.size()) < k) {
		double sum = 0.0;
		for (double v : nearest)
			sum += v;
		if (sum <= 0.0)
			break;
		const double pick = rng.uniform(0.0, sum);
		double cumulative = 0.0;
		size_t chosen = n - 1;
		for (size_t i = 0; i < n; ++i) {
			cumulative += nearest[i];
			if (cumulative > pick && nearest[i] > 0.0) {
				chosen = i;
				break;
			}
		}
		if (nearest[chosen] <= 0.0)
			break;
		centres.push_back(samples[chosen]);
		for (size_t i = 0; i < n; ++i)
			nearest[i] = std::min(nearest[i], dist2(samples[i], centres.back()));
	}
	const size_t m = centres.size();
	std::vector<int> assignment(n, -1);
	for (int iter = 0; iter < kKMeansIterations; ++iter) {
		bool changed = false;
		std::vector<cv::Vec3d> sums(m, cv::Vec3d::all(0.0));
		std::vector<int> counts(m, 0);
		for (size_t i = 0; i < n; ++i) {
			int best = 0;
			double bestD = dist2(samples[i], centres[0]);
			for (size_t c = 1; c < m; ++c) {
				const double dc = dist2(samples[i], centres[c]);
				if (dc < bestD) {
					bestD = dc;
					best = static_cast<int>(c);
				}
			}
			changed |= assignment[i] != best;
			assignment[i] = best;
			sums[best] += samples[i];
			++counts[best];
		}
		for (size_t c = 0; c < m; ++c)
			if (counts[c] > 0)
				centres[c] = sums[c] * (1.0 / counts[c]);
		if (!changed)
			break;
	}
	std::vector<cv::Vec3f> palette(m);
	for (size_t c = 0; c < m; ++c)
		palette[c] = cv::Vec3f(centres[c]);
	return palette;
}

/// Palette index of every pixel (nearest centre, ties to the lower index).
cv::Mat assignLabels(const cv::Mat &lab, const std::vector<cv::Vec3f> &palette)
{
	cv::Mat labels(lab.size(), CV_8U);
	const int m = static_cast<int>(palette.size());
	const int stripes = (lab.rows + kStripeRows - 1) / kStripeRows;
	cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range &range) {
		for (int y = range.start * kStripeRows;
		     y < std::min(lab.rows, range.end * kStripeRows); ++y) {
			const cv::Vec3f *src = lab.ptr<cv::Vec3f>(y);
			uint8_t *dst = labels.ptr<uint8_t>(y);
			for (int x = 0; x < lab.cols; ++x) {
				const cv::Vec3f p = src[x];
				int best = 0;
				float bestD = std::numeric_limits<float>::max();
				for (int c = 0; c < m; ++c) {
					const float d0 = p[0] - palette[c][0],
					            d1 = p[1] - palette[c][1],
					            d2 = p[2] - palette[c][2];
					const float dc = d0 * d0 + d1 * d1 + d2 * d2;
					if (dc < bestD) {
						bestD = dc;
						best = c;
					}
				}
				dst[x] = static_cast<uint8_t>(best);
			}
		}
	});
	return labels;
}

} // namespace timeslice::core::edglet_detail
