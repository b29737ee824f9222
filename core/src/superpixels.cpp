// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/superpixels.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <map>
#include <numeric>
#include <set>
#include <string>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/segmentation.hpp>

namespace timeslice::core {

Validation SegmentationOptions::validate() const
{
	std::string message;
	auto fail = [&message](const std::string &what) {
		if (!message.empty())
			message += "; ";
		message += what;
	};
	if (!(sigma >= 0.0) || !std::isfinite(sigma))
		fail("sigma must be finite and >= 0 (got " + std::to_string(sigma) + ")");
	if (!(k > 0.0f) || !std::isfinite(k))
		fail("k must be finite and > 0 (got " + std::to_string(k) + ")");
	if (minSize < 1)
		fail("minSize must be >= 1 (got " + std::to_string(minSize) + ")");
	if (maxWorkingSize != 0 && maxWorkingSize < 32)
		fail("maxWorkingSize must be 0 or >= 32 (got " + std::to_string(maxWorkingSize) +
		     ")");
	if (minEdgletsPerSegment < 1)
		fail("minEdgletsPerSegment must be >= 1 (got " +
		     std::to_string(minEdgletsPerSegment) + ")");
	if (message.empty())
		return {};
	return { Validity::Invalid, "SegmentationOptions: " + message };
}

namespace {

/// Renumbers \p labels in place to 0 .. n-1 in order of first appearance in a
/// row-major scan; \p maxLabel bounds the input values. Returns n.
int compactLabels(cv::Mat &labels, int maxLabel)
{
	std::vector<int> remap(static_cast<size_t>(maxLabel) + 1, -1);
	int next = 0;
	for (int y = 0; y < labels.rows; ++y) {
		int *row = labels.ptr<int>(y);
		for (int x = 0; x < labels.cols; ++x) {
			int &r = remap[row[x]];
			if (r < 0)
				r = next++;
			row[x] = r;
		}
	}
	return next;
}

/// Length (in 4-connected pixel pairs) of the border between every pair of
/// touching segments, keyed by (smaller label, larger label).
std::vector<std::pair<std::uint64_t, int>> borderLengths(const cv::Mat &labels)
{
	std::vector<std::uint64_t> keys;
	auto push = [&keys](int a, int b) {
		if (a > b)
			std::swap(a, b);
		keys.push_back((static_cast<std::uint64_t>(a) << 32) |
		               static_cast<std::uint32_t>(b));
	};
	for (int y = 0; y < labels.rows; ++y) {
		const int *row = labels.ptr<int>(y);
		const int *below = y + 1 < labels.rows ? labels.ptr<int>(y + 1) : nullptr;
		for (int x = 0; x < labels.cols; ++x) {
			if (x + 1 < labels.cols && row[x] != row[x + 1])
				push(row[x], row[x + 1]);
			if (below && row[x] != below[x])
				push(row[x], below[x]);
		}
	}
	std::sort(keys.begin(), keys.end());
	std::vector<std::pair<std::uint64_t, int>> runs;
	for (size_t i = 0; i < keys.size();) {
		size_t j = i;
		while (j < keys.size() && keys[j] == keys[i])
			++j;
		runs.emplace_back(keys[i], static_cast<int>(j - i));
		i = j;
	}
	return runs;
}

/// FH labels at full resolution, compacted to 0 .. n-1 in scan order.
int superpixelLabels(const cv::Mat &bgr, const SegmentationOptions &options, SuperpixelCache *cache,
                     cv::Mat &labels)
{
	cv::Mat working = bgr;
	const int longer = std::max(bgr.cols, bgr.rows);
	if (options.maxWorkingSize > 0 && longer > options.maxWorkingSize) {
		const double scale = static_cast<double>(options.maxWorkingSize) / longer;
		const cv::Size size(std::max(1, static_cast<int>(std::lround(bgr.cols * scale))),
		                    std::max(1, static_cast<int>(std::lround(bgr.rows * scale))));
		cv::resize(bgr, working, size, 0, 0, cv::INTER_AREA);
	}
	cv::Mat small;
	if (const cv::Mat *known = cache ? cache->find(working, options) : nullptr) {
		small = known->clone();
	} else {
		auto fh = cv::ximgproc::segmentation::createGraphSegmentation(
		        options.sigma, options.k, options.minSize);
		fh->processImage(working, small);
		CV_Assert(small.type() == CV_32S && small.size() == working.size());
		if (cache)
			cache->store(working, options, small);
	}
	if (working.size() != bgr.size())
		cv::resize(small, labels, bgr.size(), 0, 0, cv::INTER_NEAREST);
	else
		labels = small;
	double maxValue = 0.0;
	cv::minMaxLoc(labels, nullptr, &maxValue);
	return compactLabels(labels, static_cast<int>(maxValue));
}

/// Merges segments with too few edglets into their longest-border neighbour.
/// Returns, for every input label, the label of the segment it ended up in.
std::vector<int> mergeSparseSegments(int count, const std::vector<int> &edgletCount,
                                     const std::vector<std::pair<std::uint64_t, int>> &borders,
                                     int minEdglets)
{
	// The surviving segment keeps the label of the neighbour it was merged
	// into, so every live segment is named by one of the original labels.
	std::vector<int> parent(count);
	std::iota(parent.begin(), parent.end(), 0);
	std::vector<int> edglets = edgletCount;
	std::vector<std::map<int, int>> adjacency(count);
	for (const auto &[key, length] : borders) {
		const int a = static_cast<int>(key >> 32);
		const int b = static_cast<int>(key & 0xffffffffu);
		adjacency[a][b] += length;
		adjacency[b][a] += length;
	}

	// Sparse segments, processed fewest edglets first, then smallest label.
	std::set<std::pair<int, int>> pending;
	for (int s = 0; s < count; ++s)
		if (edglets[s] < minEdglets)
			pending.emplace(edglets[s], s);

	int alive = count;
	while (!pending.empty() && alive > 1) {
		const int s = pending.begin()->second;
		pending.erase(pending.begin());
		// A live segment other than the whole image always has a neighbour.
		CV_Assert(!adjacency[s].empty());
		int target = -1, best = -1;
		for (const auto &[n, length] : adjacency[s])
			if (length >
			    best) // std::map iterates by ascending label: ties keep the smaller.
				best = length, target = n;

		if (edglets[target] < minEdglets)
			pending.erase({ edglets[target], target });
		edglets[target] += edglets[s];
		if (edglets[target] < minEdglets)
			pending.emplace(edglets[target], target);

		for (const auto &[n, length] : adjacency[s]) {
			adjacency[n].erase(s);
			if (n != target) {
				adjacency[n][target] += length;
				adjacency[target][n] += length;
			}
		}
		adjacency[s].clear();
		parent[s] = target;
		--alive;
	}

	std::vector<int> root(count);
	for (int s = 0; s < count; ++s) {
		int r = s;
		while (parent[r] != r) {
			parent[r] = parent[parent[r]]; // Path halving.
			r = parent[r];
		}
		root[s] = r;
	}
	return root;
}

} // namespace

const cv::Mat *SuperpixelCache::find(const cv::Mat &working,
                                     const SegmentationOptions &options) const
{
	if (labels_.empty() || working.size() != working_.size() ||
	    working.type() != working_.type() || options.sigma != sigma_ || options.k != k_ ||
	    options.minSize != minSize_ || cv::norm(working, working_, cv::NORM_INF) != 0.0)
		return nullptr;
	++hits_;
	return &labels_;
}

void SuperpixelCache::store(const cv::Mat &working, const SegmentationOptions &options,
                            const cv::Mat &labels)
{
	working_ = working.clone();
	labels_ = labels.clone();
	sigma_ = options.sigma;
	k_ = options.k;
	minSize_ = options.minSize;
}

Result<Segmentation> segmentImage(const cv::Mat &bgr, const std::vector<Edglet> &edglets,
                                  const SegmentationOptions &options, SuperpixelCache *cache)
{
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, "segmentImage: " + v.message);
	if (bgr.empty() || bgr.type() != CV_8UC3)
		return makeError(ErrorCode::InvalidArgument,
		                 "segmentImage: the image must be a non-empty CV_8UC3 image");

	std::vector<cv::Point> pixelOf(edglets.size());
	for (size_t i = 0; i < edglets.size(); ++i) {
		const cv::Point2f p = edglets[i].position;
		const double x = std::round(p.x), y = std::round(p.y);
		if (!(x >= 0.0 && x < bgr.cols && y >= 0.0 && y < bgr.rows))
			return makeError(ErrorCode::InvalidArgument,
			                 "segmentImage: edglet " + std::to_string(i) + " at (" +
			                         std::to_string(p.x) + ", " + std::to_string(p.y) +
			                         ") lies outside the " + std::to_string(bgr.cols) +
			                         "x" + std::to_string(bgr.rows) + " image");
		pixelOf[i] = cv::Point(static_cast<int>(x), static_cast<int>(y));
	}

	try {
		Segmentation result;
		if (edglets.size() < static_cast<size_t>(options.minEdgletsPerSegment)) {
			// No segment could ever reach the minimum: the whole image is one.
			result.labels = cv::Mat::zeros(bgr.size(), CV_32S);
			result.count = 1;
			result.edgletsOfSegment.assign(1, {});
			result.edgletsOfSegment[0].resize(edglets.size());
			std::iota(result.edgletsOfSegment[0].begin(),
			          result.edgletsOfSegment[0].end(), 0);
			result.neighbours.assign(1, {});
			return result;
		}

		cv::Mat labels;
		const int count = superpixelLabels(bgr, options, cache, labels);

		std::vector<int> edgletCount(count, 0);
		for (const cv::Point &p : pixelOf)
			++edgletCount[labels.at<int>(p)];
		const auto borders = borderLengths(labels);
		const std::vector<int> root = mergeSparseSegments(count, edgletCount, borders,
		                                                  options.minEdgletsPerSegment);

		for (int y = 0; y < labels.rows; ++y) {
			int *row = labels.ptr<int>(y);
			for (int x = 0; x < labels.cols; ++x)
				row[x] = root[row[x]];
		}
		result.count = compactLabels(labels, count - 1);
		result.labels = labels;

		result.edgletsOfSegment.assign(result.count, {});
		for (size_t i = 0; i < pixelOf.size(); ++i)
			result.edgletsOfSegment[labels.at<int>(pixelOf[i])].push_back(
			        static_cast<int>(i));

		result.neighbours.assign(result.count, {});
		for (const auto &[key, length] : borderLengths(labels)) {
			const int a = static_cast<int>(key >> 32);
			const int b = static_cast<int>(key & 0xffffffffu);
			result.neighbours[a].push_back(b);
			result.neighbours[b].push_back(a);
		}
		for (auto &n : result.neighbours)
			std::sort(n.begin(), n.end());
		return result;
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidArgument,
		                 std::string("segmentImage: OpenCV failed: ") + e.what());
	} catch (const std::bad_alloc &) {
		return makeError(ErrorCode::InvalidArgument, "segmentImage: out of memory");
	}
}

} // namespace timeslice::core
