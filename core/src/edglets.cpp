// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/edglets.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "palette.h"
#include "residual_emd.h"

namespace timeslice::core {

using namespace edglet_detail;

namespace {

constexpr int kMaxWedges = 32;
// Subsamples per pixel side when integrating the disc's Gaussian over wedges.
// Even, so that no subsample lies on the axes or at the centre.
constexpr int kSubsamples = 8;

/// One (wedge, weight) share of a disc pixel: its offset in the padded label
/// image, the wedge, and the part of the pixel's Gaussian weight in it.
struct DiscShare {
	int offset;
	int wedge;
	float weight;
};

/// Gaussian disc split into 2K wedges, weights normalised so that every
/// half-disc (K consecutive wedges) has mass 1.
struct Disc {
	int radius = 0;
	int wedges = 0;
	/// Every pixel's shares, round robin over the wedges: consecutive shares
	/// lie in different wedges wherever the wedges still have shares, so an
	/// addition seldom goes into the cell the previous one just wrote (which
	/// would serialise the additions on the store).
	std::vector<DiscShare> shares;
	std::vector<int> offsets; ///< Offset of every disc pixel, once each.
	std::vector<float> wedgeMass; ///< Summed weight of each wedge.
};

int wedgeOf(double x, double y, int orientations)
{
	// Wedge j spans angles [pi/2 + j pi/K, pi/2 + (j+1) pi/K), so the half
	// made of wedges k..k+K-1 lies behind the normal theta_k = k pi/K.
	const double t =
	        (std::atan2(y, x) - std::numbers::pi / 2.0) / (std::numbers::pi / orientations);
	const int wedges = 2 * orientations;
	int j = static_cast<int>(std::floor(t)) % wedges;
	if (j < 0)
		j += wedges;
	return j;
}

Disc buildDisc(double sigma, int orientations, int paddedStride)
{
	Disc disc;
	disc.radius = static_cast<int>(std::ceil(3.0 * sigma));
	disc.wedges = 2 * orientations;
	const int r = disc.radius;
	const int side = 2 * r + 1;
	const double r2max = static_cast<double>(r) * r;
	std::vector<double> acc(static_cast<size_t>(side) * side * disc.wedges, 0.0);
	auto cell = [&](int dx, int dy, int wedge) -> double & {
		return acc[(static_cast<size_t>(dy + r) * side + (dx + r)) * disc.wedges + wedge];
	};
	// Integrate over the upper half (sy > 0) and give each subsample's point
	// mirror (-sx, -sy) the opposite wedge: the disc is then exactly point
	// symmetric, so both halves of every orientation carry the same mass.
	for (int dy = -r; dy <= r; ++dy)
		for (int dx = -r; dx <= r; ++dx)
			for (int sj = 0; sj < kSubsamples; ++sj)
				for (int si = 0; si < kSubsamples; ++si) {
					const double sx = dx + (si + 0.5) / kSubsamples - 0.5;
					const double sy = dy + (sj + 0.5) / kSubsamples - 0.5;
					const double d2 = sx * sx + sy * sy;
					if (sy <= 0.0 || d2 > r2max)
						continue;
					const double w = std::exp(-d2 / (2.0 * sigma * sigma));
					const int j = wedgeOf(sx, sy, orientations);
					cell(dx, dy, j) += w;
					cell(-dx, -dy, (j + orientations) % disc.wedges) += w;
				}
	double total = 0.0;
	for (double v : acc)
		total += v;
	const double halfMass = total / 2.0;
	std::vector<std::vector<DiscShare>> byWedge(disc.wedges);
	for (int dy = -r; dy <= r; ++dy)
		for (int dx = -r; dx <= r; ++dx) {
			bool inside = false;
			for (int j = 0; j < disc.wedges; ++j) {
				const double w = cell(dx, dy, j);
				if (w > 0.0) {
					byWedge[j].push_back({ dy * paddedStride + dx, j,
					                       static_cast<float>(w / halfMass) });
					inside = true;
				}
			}
			if (inside)
				disc.offsets.push_back(dy * paddedStride + dx);
		}
	size_t longest = 0;
	for (const auto &w : byWedge)
		longest = std::max(longest, w.size());
	for (size_t k = 0; k < longest; ++k)
		for (const auto &w : byWedge)
			if (k < w.size())
				disc.shares.push_back(w[k]);
	disc.wedgeMass.assign(disc.wedges, 0.0f);
	for (int j = 0; j < disc.wedges; ++j) {
		double mass = 0.0;
		for (int dy = -r; dy <= r; ++dy)
			for (int dx = -r; dx <= r; ++dx)
				mass += cell(dx, dy, j);
		disc.wedgeMass[j] = static_cast<float>(mass / halfMass);
	}
	return disc;
}

/// Candidate pixels: Lab gradient at least the floor and a disc that sees more
/// than one palette colour (otherwise the strength is exactly 0).
cv::Mat candidateMask(const cv::Mat &lab, const cv::Mat &labels, int radius, double floor)
{
	const cv::Mat window =
	        cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius + 1, 2 * radius + 1));
	cv::Mat lo, hi;
	cv::erode(labels, lo, window, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
	cv::dilate(labels, hi, window, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
	cv::Mat mask(lab.size(), CV_8U);
	const float floor2 = static_cast<float>(floor * floor);
	const int rows = lab.rows, cols = lab.cols;
	const int stripes = (rows + kStripeRows - 1) / kStripeRows;
	cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range &range) {
		for (int y = range.start * kStripeRows; y < std::min(rows, range.end * kStripeRows);
		     ++y) {
			// 3x3 Sobel, replicated border, scaled by 1/8 to Lab units per pixel.
			const float *up = lab.ptr<float>(std::max(y - 1, 0));
			const float *mid = lab.ptr<float>(y);
			const float *down = lab.ptr<float>(std::min(y + 1, rows - 1));
			const uint8_t *l = lo.ptr<uint8_t>(y), *h = hi.ptr<uint8_t>(y);
			uint8_t *m = mask.ptr<uint8_t>(y);
			for (int x = 0; x < cols; ++x) {
				if (l[x] == h[x]) {
					m[x] = 0;
					continue;
				}
				const int xl = 3 * std::max(x - 1, 0), xc = 3 * x,
				          xr = 3 * std::min(x + 1, cols - 1);
				float g2 = 0.0f;
				for (int c = 0; c < 3; ++c) {
					const float gx = (up[xr + c] - up[xl + c]) +
					                 2.0f * (mid[xr + c] - mid[xl + c]) +
					                 (down[xr + c] - down[xl + c]);
					const float gy = (down[xl + c] - up[xl + c]) +
					                 2.0f * (down[xc + c] - up[xc + c]) +
					                 (down[xr + c] - up[xr + c]);
					g2 += (gx * gx + gy * gy) * (1.0f / 64.0f);
				}
				m[x] = g2 >= floor2 ? 1 : 0;
			}
		}
	});
	return mask;
}

/// Per-thread working memory of the Compass kernel.
struct CompassScratch {
	/// Wedge masses per present label; one more row takes the reference
	/// label's shares, which are not used.
	float rows[(kMaxPalette + 1) * kMaxWedges];
	int present[kMaxPalette];
	int rowOf[kMaxPalette]; ///< Offset of each present label's row in rows.
	double residual[kMaxWedges / 2][kMaxPalette];
	ResidualEmd emd;
};

/// Compass at one pixel of the padded label image: max EMD over orientations
/// and the (parabola-refined) normal angle.
std::pair<float, float> compassAt(const uint8_t *centre, const Disc &disc, const float *dist,
                                  int paletteSize, bool prune, CompassScratch &scratch)
{
	const int wedges = disc.wedges;
	const int orientations = wedges / 2;
	// The centre's label is the reference and is not accumulated: its wedge
	// masses are the disc's minus the other labels', which halves the work
	// next to an edge. Present labels get rows 1.. in increasing label order.
	const int reference = centre[0];
	static_assert(kMaxPalette <= 64, "labels are collected in a 64-bit set");
	uint64_t seen = 0;
	for (const int offset : disc.offsets)
		seen |= uint64_t { 1 } << centre[offset];
	seen &= ~(uint64_t { 1 } << reference);
	scratch.present[0] = reference;
	scratch.rowOf[reference] = kMaxPalette * wedges; // the unused row
	int count = 1;
	for (uint64_t rest = seen; rest != 0; rest &= rest - 1) {
		const int label = std::countr_zero(rest);
		scratch.present[count] = label;
		scratch.rowOf[label] = count * wedges;
		++count;
	}
	std::fill_n(scratch.rows, count * wedges, 0.0f);
	std::fill_n(scratch.rows + kMaxPalette * wedges, wedges, 0.0f);
	for (const DiscShare &share : disc.shares)
		scratch.rows[scratch.rowOf[centre[share.offset]] + share.wedge] += share.weight;
	for (int j = 0; j < wedges; ++j) {
		float others = 0.0f;
		for (int q = 1; q < count; ++q)
			others += scratch.rows[q * wedges + j];
		scratch.rows[j] = std::max(disc.wedgeMass[j] - others, 0.0f);
	}
	if (count < 2)
		return { 0.0f, 0.0f };
	// Half A of orientation k is wedges k..k+K-1, half B the rest; residual
	// A - B = 2A - total, slid one wedge per orientation.
	for (int q = 0; q < count; ++q) {
		const float *row = scratch.rows + q * wedges;
		double half = 0.0, total = 0.0;
		for (int j = 0; j < orientations; ++j)
			half += row[j];
		total = half;
		for (int j = orientations; j < wedges; ++j)
			total += row[j];
		for (int k = 0; k < orientations; ++k) {
			scratch.residual[k][q] = 2.0 * half - total;
			half += row[k + orientations] - row[k];
		}
	}
	// Exact EMD per orientation where it is closed-form. Elsewhere bounds
	// first (cheap, then the greedy flow's cost), and the exact value only
	// where the upper bound still reaches the best value known, or for the
	// best orientation's neighbours (the angle refinement needs them). The
	// result equals solving every orientation exactly.
	enum class Known { Cheap, Greedy, Exact }; // how an orientation's EMD is known
	double strengths[kMaxWedges / 2] = {}; // exact value, or a lower bound
	double upper[kMaxWedges / 2] = {};
	Known known[kMaxWedges / 2] = {};
	double floorMax = 0.0;
	int splitOf = -1; // orientation whose residual the solver holds
	const int *bins = scratch.present;
	ResidualEmd &emd = scratch.emd;
	auto load = [&](int k) {
		if (splitOf != k)
			emd.split(scratch.residual[k], bins, count, dist, paletteSize);
		splitOf = k;
	};
	for (int k = 0; k < orientations; ++k) {
		if (count == 2) {
			strengths[k] = std::abs(scratch.residual[k][0]) *
			               dist[scratch.present[0] * paletteSize + scratch.present[1]];
			known[k] = Known::Exact;
		} else {
			const bool closed =
			        emd.split(scratch.residual[k], bins, count, dist, paletteSize);
			splitOf = k;
			if (closed) {
				strengths[k] = emd.exact();
				known[k] = Known::Exact;
			} else {
				std::tie(strengths[k], upper[k]) = emd.cheapBounds();
				known[k] = Known::Cheap;
			}
		}
		if (known[k] == Known::Exact)
			upper[k] = strengths[k];
		floorMax = std::max(floorMax, strengths[k]);
	}
	auto refine = [&](int k) {
		load(k);
		if (known[k] == Known::Cheap) {
			upper[k] = std::min(upper[k], emd.greedyUpper());
			known[k] = Known::Greedy;
		} else {
			strengths[k] = emd.exact();
			upper[k] = strengths[k];
			known[k] = Known::Exact;
			floorMax = std::max(floorMax, strengths[k]);
		}
	};
	for (;;) {
		int next = -1;
		for (int k = 0; k < orientations; ++k)
			if (known[k] != Known::Exact && (!prune || upper[k] >= floorMax) &&
			    (next < 0 || upper[k] > upper[next]))
				next = k;
		if (next < 0)
			break;
		refine(next);
	}
	int best = -1;
	for (int k = 0; k < orientations; ++k)
		if (known[k] == Known::Exact && (best < 0 || strengths[k] > strengths[best]))
			best = k;
	if (best < 0) {
		// Rounding can leave every upper bound just below the floor (a lower
		// bound), so that no orientation was solved: solve the one with the
		// largest lower bound.
		best = 0;
		for (int k = 1; k < orientations; ++k)
			if (strengths[k] > strengths[best])
				best = k;
		while (known[best] != Known::Exact)
			refine(best);
	}
	for (int k : { (best + orientations - 1) % orientations, (best + 1) % orientations })
		while (known[k] != Known::Exact)
			refine(k);
	const double s0 = strengths[best];
	const double sm = strengths[(best + orientations - 1) % orientations];
	const double sp = strengths[(best + 1) % orientations];
	double offset = 0.0;
	const double curvature = sm - 2.0 * s0 + sp;
	if (curvature < 0.0)
		offset = std::clamp(0.5 * (sm - sp) / curvature, -0.5, 0.5);
	double angle = (best + offset) * std::numbers::pi / orientations;
	if (angle < 0.0)
		angle += std::numbers::pi;
	float orientation = static_cast<float>(angle);
	if (orientation >= std::numbers::pi_v<float>)
		orientation -= std::numbers::pi_v<float>;
	return { static_cast<float>(std::clamp(s0, 0.0, 1.0)), std::max(orientation, 0.0f) };
}

Result<void> checkInput(const cv::Mat &bgr, EdgletOptions options)
{
	if (bgr.empty())
		return makeError(ErrorCode::InvalidArgument, "edglets: input image is empty");
	if (bgr.type() != CV_8UC3)
		return makeError(ErrorCode::InvalidArgument,
		                 "edglets: input image must be CV_8UC3 (BGR), got type " +
		                         std::to_string(bgr.type()));
	const Validation v = options.validate();
	if (!v.ok())
		return makeError(ErrorCode::InvalidArgument, "edglets: " + v.message);
	return {};
}

CompassResponse runCompass(const cv::Mat &bgr, const EdgletOptions &options)
{
	// Float CIE Lab (L in [0, 100]), converted stripe by stripe so that no
	// full-size float BGR copy is needed. OpenCV builds its Lab tables lazily
	// and without a lock; building them once here, on the calling thread,
	// keeps the stripes from racing to build (and leak) them.
	[[maybe_unused]] static const bool labTablesReady = [] {
		cv::Mat pixel(1, 1, CV_32FC3, cv::Scalar::all(0.5)), out;
		cv::cvtColor(pixel, out, cv::COLOR_BGR2Lab);
		return true;
	}();
	cv::Mat lab(bgr.size(), CV_32FC3);
	const int stripes = (bgr.rows + kStripeRows - 1) / kStripeRows;
	cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range &range) {
		const cv::Range rows(range.start * kStripeRows,
		                     std::min(bgr.rows, range.end * kStripeRows));
		cv::Mat scaled;
		bgr.rowRange(rows).convertTo(scaled, CV_32F, 1.0 / 255.0);
		cv::Mat out = lab.rowRange(rows);
		cv::cvtColor(scaled, out, cv::COLOR_BGR2Lab);
	});

	const std::vector<cv::Vec3f> palette = buildPalette(lab, options.paletteSize, options.seed);
	const int m = static_cast<int>(palette.size());
	std::vector<float> dist(static_cast<size_t>(m) * m);
	for (int i = 0; i < m; ++i)
		for (int j = 0; j < m; ++j)
			dist[i * m + j] = static_cast<float>(
			        1.0 -
			        std::exp(-cv::norm(cv::Vec3d(palette[i]) - cv::Vec3d(palette[j])) /
			                 options.groundDistanceScale));
	const cv::Mat labels = assignLabels(lab, palette);

	const int radius = static_cast<int>(std::ceil(3.0 * options.sigma));
	cv::Mat padded;
	cv::copyMakeBorder(labels, padded, radius, radius, radius, radius, cv::BORDER_REPLICATE);
	const Disc disc =
	        buildDisc(options.sigma, options.orientations, static_cast<int>(padded.step[0]));
	const cv::Mat mask = candidateMask(lab, labels, radius, options.candidateGradient);

	CompassResponse response;
	response.strength = cv::Mat::zeros(bgr.size(), CV_32F);
	response.orientation = cv::Mat::zeros(bgr.size(), CV_32F);
	response.lab = lab;
	cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range &range) {
		auto scratch = std::make_unique<CompassScratch>();
		for (int y = range.start * kStripeRows;
		     y < std::min(bgr.rows, range.end * kStripeRows); ++y) {
			const uint8_t *maskRow = mask.ptr<uint8_t>(y);
			const uint8_t *labelRow = padded.ptr<uint8_t>(y + radius) + radius;
			float *strength = response.strength.ptr<float>(y);
			float *orientation = response.orientation.ptr<float>(y);
			for (int x = 0; x < bgr.cols; ++x) {
				if (!maskRow[x])
					continue;
				const auto [s, theta] =
				        compassAt(labelRow + x, disc, dist.data(), m,
				                  options.pruneOrientations, *scratch);
				strength[x] = s;
				orientation[x] = theta;
			}
		}
	});
	return response;
}

} // namespace

Validation EdgletOptions::validate() const
{
	std::string message;
	auto fail = [&](const std::string &text) {
		if (!message.empty())
			message += "; ";
		message += text;
	};
	if (!(sigma > 0.5 && sigma <= 5.0))
		fail("sigma must be in (0.5, 5], got " + std::to_string(sigma));
	if (orientations < 2 || orientations > kMaxWedges / 2)
		fail("orientations must be in [2, 16], got " + std::to_string(orientations));
	if (paletteSize < 2 || paletteSize > kMaxPalette)
		fail("paletteSize must be in [2, 64], got " + std::to_string(paletteSize));
	if (!(groundDistanceScale > 0.0 && std::isfinite(groundDistanceScale)))
		fail("groundDistanceScale must be > 0, got " + std::to_string(groundDistanceScale));
	if (!(minEdglets > 0 && minEdglets <= targetEdglets && targetEdglets <= maxEdglets))
		fail("minEdglets, targetEdglets, maxEdglets must satisfy 0 < minEdglets <= "
		     "targetEdglets <= maxEdglets, got " +
		     std::to_string(minEdglets) + ", " + std::to_string(targetEdglets) + ", " +
		     std::to_string(maxEdglets));
	if (!(minStrength >= 0.0 && minStrength < 1.0))
		fail("minStrength must be in [0, 1), got " + std::to_string(minStrength));
	if (!(candidateGradient >= 0.0 && std::isfinite(candidateGradient)))
		fail("candidateGradient must be >= 0, got " + std::to_string(candidateGradient));
	if (message.empty())
		return {};
	return { Validity::Invalid, message };
}

Result<double> earthMoversDistance(std::span<const float> a, std::span<const float> b,
                                   const cv::Mat &groundDistance)
{
	const int n = static_cast<int>(a.size());
	if (b.size() != a.size() || groundDistance.type() != CV_32F || groundDistance.rows != n ||
	    groundDistance.cols != n)
		return makeError(ErrorCode::InvalidArgument,
		                 "earthMoversDistance: histograms must have the same length n and "
		                 "groundDistance must be an n x n CV_32F matrix");
	// The exact solver keeps its state in fixed arrays sized for the palette.
	if (n > kMaxPalette)
		return makeError(ErrorCode::InvalidArgument,
		                 "earthMoversDistance: " + std::to_string(n) + " bins, at most " +
		                         std::to_string(kMaxPalette));
	double massA = 0.0, massB = 0.0;
	for (int i = 0; i < n; ++i) {
		if (!(a[i] >= 0.0f) || !(b[i] >= 0.0f))
			return makeError(ErrorCode::InvalidArgument,
			                 "earthMoversDistance: bin masses must be non-negative");
		massA += a[i];
		massB += b[i];
	}
	if (std::abs(massA - massB) > 1e-4 * std::max(massA, massB))
		return makeError(ErrorCode::InvalidArgument,
		                 "earthMoversDistance: histograms must have equal mass, got " +
		                         std::to_string(massA) + " and " + std::to_string(massB));
	if (massA <= 0.0)
		return 0.0;
	const cv::Mat dist =
	        groundDistance.isContinuous() ? groundDistance : groundDistance.clone();
	std::vector<double> residual(n);
	std::vector<int> bins(n);
	for (int i = 0; i < n; ++i) {
		// Normalised to mass 1 so that kMassEpsilon has its usual meaning.
		residual[i] = a[i] / massA - b[i] / massB;
		bins[i] = i;
	}
	ResidualEmd emd;
	return emd(residual.data(), bins.data(), n, dist.ptr<float>(), n);
}

Result<CompassResponse> compassOperator(const cv::Mat &bgr, const EdgletOptions &options)
{
	if (auto ok = checkInput(bgr, options); !ok)
		return std::unexpected(ok.error());
	try {
		return runCompass(bgr, options);
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidArgument,
		                 std::string("compassOperator: OpenCV error: ") + e.what());
	}
}

Result<EdgletSet> detectEdglets(const cv::Mat &bgr, const EdgletOptions &options)
{
	if (auto ok = checkInput(bgr, options); !ok)
		return std::unexpected(ok.error());
	try {
		EdgletSet set;
		set.response = runCompass(bgr, options);
		const cv::Mat &strength = set.response.strength;
		const cv::Mat &orientation = set.response.orientation;
		const int rows = strength.rows, cols = strength.cols;
		const float floor = static_cast<float>(options.minStrength);
		auto at = [&](int x, int y) {
			return (x < 0 || y < 0 || x >= cols || y >= rows)
			               ? 0.0f
			               : strength.at<float>(y, x);
		};
		// Non-maximum suppression along the normal quantised to the 8
		// neighbours. On equal strengths a pixel beats a neighbour that
		// precedes it in row-major order, so a plateau keeps exactly one
		// pixel whatever the sign of its normal.
		std::vector<std::pair<float, int>> survivors;
		for (int y = 0; y < rows; ++y) {
			const float *s = strength.ptr<float>(y);
			const float *o = orientation.ptr<float>(y);
			for (int x = 0; x < cols; ++x) {
				if (s[x] <= 0.0f || s[x] < floor)
					continue;
				const int sector = static_cast<int>(std::lround(
				                           o[x] / (std::numbers::pi / 4.0))) %
				                   4;
				static constexpr int kDx[4] = { 1, 1, 0, -1 };
				static constexpr int kDy[4] = { 0, 1, 1, 1 };
				const int dx = kDx[sector], dy = kDy[sector];
				// (x+dx, y+dy) follows (x, y) in row-major order, (x-dx, y-dy)
				// precedes it.
				const float after = at(x + dx, y + dy), before = at(x - dx, y - dy);
				if (s[x] > after && s[x] >= before)
					survivors.emplace_back(s[x], y * cols + x);
			}
		}
		const size_t target = static_cast<size_t>(options.targetEdglets);
		set.threshold = floor;
		if (survivors.size() > target) {
			// Strongest first; equal strengths by pixel index, so the cut is
			// deterministic.
			std::nth_element(survivors.begin(), survivors.begin() + (target - 1),
			                 survivors.end(), [](const auto &p, const auto &q) {
				                 return p.first > q.first ||
				                        (p.first == q.first && p.second < q.second);
			                 });
			survivors.resize(target);
			float tau = survivors.front().first;
			for (const auto &p : survivors)
				tau = std::min(tau, p.first);
			set.threshold = tau;
		}
		std::sort(survivors.begin(), survivors.end(),
		          [](const auto &p, const auto &q) { return p.second < q.second; });
		set.edglets.reserve(survivors.size());
		for (const auto &[s, index] : survivors) {
			const int y = index / cols, x = index % cols;
			set.edglets.push_back(
			        { cv::Point2f(static_cast<float>(x), static_cast<float>(y)), s,
			          orientation.at<float>(y, x) });
		}
		return set;
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidArgument,
		                 std::string("detectEdglets: OpenCV error: ") + e.what());
	}
}

} // namespace timeslice::core
