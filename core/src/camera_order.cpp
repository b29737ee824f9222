// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/camera_order.h"

#include <algorithm>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace timeslice::core {

namespace {

constexpr int kThumbWidth = 64;
constexpr std::size_t kExactLimit = 16;

cv::Mat thumbnail(const cv::Mat &image)
{
	cv::Mat grey;
	if (image.channels() == 3)
		cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
	else
		grey = image;
	const int height = std::max(1, grey.rows * kThumbWidth / std::max(1, grey.cols));
	cv::Mat small;
	cv::resize(grey, small, cv::Size(kThumbWidth, height), 0, 0, cv::INTER_AREA);
	cv::GaussianBlur(small, small, cv::Size(5, 5), 1.5);
	small.convertTo(small, CV_32F);
	return small;
}

double pathCost(const std::vector<std::size_t> &path, const cv::Mat &d)
{
	double cost = 0;
	for (std::size_t i = 1; i < path.size(); ++i)
		cost += d.at<double>(static_cast<int>(path[i - 1]), static_cast<int>(path[i]));
	return cost;
}

std::vector<std::size_t> exactPath(const cv::Mat &d)
{
	const std::size_t n = static_cast<std::size_t>(d.rows);
	const std::size_t full = (std::size_t { 1 } << n) - 1;
	const double inf = std::numeric_limits<double>::infinity();
	// best[mask][last]: cheapest path through mask ending at last.
	std::vector<double> best((full + 1) * n, inf);
	std::vector<std::int8_t> from((full + 1) * n, -1);
	for (std::size_t i = 0; i < n; ++i)
		best[(std::size_t { 1 } << i) * n + i] = 0;
	for (std::size_t mask = 1; mask <= full; ++mask)
		for (std::size_t last = 0; last < n; ++last) {
			const double c = best[mask * n + last];
			if (!(mask >> last & 1) || c == inf)
				continue;
			for (std::size_t next = 0; next < n; ++next) {
				if (mask >> next & 1)
					continue;
				const std::size_t m2 = mask | (std::size_t { 1 } << next);
				const double c2 = c + d.at<double>(static_cast<int>(last),
				                                   static_cast<int>(next));
				if (c2 < best[m2 * n + next]) {
					best[m2 * n + next] = c2;
					from[m2 * n + next] = static_cast<std::int8_t>(last);
				}
			}
		}
	std::size_t last = 0;
	for (std::size_t i = 1; i < n; ++i)
		if (best[full * n + i] < best[full * n + last])
			last = i;
	std::vector<std::size_t> path;
	for (std::size_t mask = full;;) {
		path.push_back(last);
		const int prev = from[mask * n + last];
		mask &= ~(std::size_t { 1 } << last);
		if (prev < 0)
			break;
		last = static_cast<std::size_t>(prev);
	}
	return path;
}

std::vector<std::size_t> heuristicPath(const cv::Mat &d)
{
	const std::size_t n = static_cast<std::size_t>(d.rows);
	std::vector<std::size_t> best;
	double bestCost = std::numeric_limits<double>::infinity();
	for (std::size_t start = 0; start < n; ++start) {
		std::vector<std::size_t> path { start };
		std::vector<bool> used(n, false);
		used[start] = true;
		while (path.size() < n) {
			std::size_t pick = n;
			for (std::size_t j = 0; j < n; ++j)
				if (!used[j] && (pick == n ||
				                 d.at<double>(static_cast<int>(path.back()),
				                              static_cast<int>(j)) <
				                         d.at<double>(static_cast<int>(path.back()),
				                                      static_cast<int>(pick))))
					pick = j;
			used[pick] = true;
			path.push_back(pick);
		}
		for (bool improved = true; improved;) {
			improved = false;
			for (std::size_t i = 0; i + 1 < n; ++i)
				for (std::size_t j = i + 1; j < n; ++j) {
					std::vector<std::size_t> trial = path;
					std::reverse(trial.begin() + static_cast<std::ptrdiff_t>(i),
					             trial.begin() +
					                     static_cast<std::ptrdiff_t>(j) + 1);
					if (pathCost(trial, d) < pathCost(path, d) - 1e-12) {
						path = trial;
						improved = true;
					}
				}
		}
		if (pathCost(path, d) < bestCost) {
			bestCost = pathCost(path, d);
			best = path;
		}
	}
	return best;
}

} // namespace

Result<double> viewDissimilarity(const cv::Mat &a, const cv::Mat &b)
{
	if (a.empty() || b.empty() || a.size() != b.size())
		return makeError(ErrorCode::InvalidArgument,
		                 "view dissimilarity needs two non-empty images of one size");
	return cv::norm(thumbnail(a), thumbnail(b), cv::NORM_L1) /
	       static_cast<double>(thumbnail(a).total());
}

Result<std::vector<std::size_t>> estimateCameraOrder(const std::vector<cv::Mat> &images)
{
	const std::size_t n = images.size();
	if (n < 2)
		return makeError(ErrorCode::InvalidArgument,
		                 "ordering cameras needs at least two images");
	std::vector<cv::Mat> thumbs;
	for (const auto &img : images) {
		if (img.empty() || img.size() != images[0].size())
			return makeError(
			        ErrorCode::InvalidArgument,
			        "ordering cameras needs one non-empty image per camera, all of "
			        "one size");
		thumbs.push_back(thumbnail(img));
	}
	cv::Mat d(static_cast<int>(n), static_cast<int>(n), CV_64F, cv::Scalar(0));
	for (std::size_t i = 0; i < n; ++i)
		for (std::size_t j = i + 1; j < n; ++j) {
			const double v = cv::norm(thumbs[i], thumbs[j], cv::NORM_L1) /
			                 static_cast<double>(thumbs[i].total());
			d.at<double>(static_cast<int>(i), static_cast<int>(j)) = v;
			d.at<double>(static_cast<int>(j), static_cast<int>(i)) = v;
		}
	std::vector<std::size_t> path = n <= kExactLimit ? exactPath(d) : heuristicPath(d);
	if (path.back() < path.front())
		std::reverse(path.begin(), path.end());
	return path;
}

} // namespace timeslice::core
