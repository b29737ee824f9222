// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/matching.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <opencv2/core/hal/hal.hpp>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "timeslice/core/flanks.h"
#include "timeslice/core/spatial_grid.h"

namespace timeslice::core {

Validation MatchingOptions::validate() const
{
	Validation v;
	auto bad = [&](const char *what) {
		v.validity = Validity::Invalid;
		v.message += what;
		v.message += "; ";
	};
	if (!(std::isfinite(a) && a > 0.0))
		bad("a must be finite and > 0");
	if (!(std::isfinite(b) && b > 0.0))
		bad("b must be finite and > 0");
	if (!(std::isfinite(searchRadius) && searchRadius > 0.0f))
		bad("searchRadius must be finite and > 0");
	if (!(std::isfinite(minSearchRadius) && minSearchRadius > 0.0f))
		bad("minSearchRadius must be finite and > 0");
	if (!(radiusDecay > 0.0f && radiusDecay <= 1.0f))
		bad("radiusDecay must be in (0, 1]");
	if (maxCandidates < 1)
		bad("maxCandidates must be >= 1");
	if (!(std::isfinite(occlusionCost) && occlusionCost >= 0.0))
		bad("occlusionCost must be finite and >= 0");
	if (!(occlusionDecay > 0.0 && occlusionDecay <= 1.0))
		bad("occlusionDecay must be in (0, 1]");
	if (!(std::isfinite(orientationWeight) && orientationWeight >= 0.0))
		bad("orientationWeight must be finite and >= 0");
	if (!(std::isfinite(colourWeight) && colourWeight >= 0.0))
		bad("colourWeight must be finite and >= 0");
	const Validation av = auction.validate();
	if (!av.ok()) {
		v.validity = Validity::Invalid;
		v.message += "auction: " + av.message;
	}
	return v;
}

namespace {

std::unexpected<Error> invalidArgument(const std::string &what)
{
	return makeError(ErrorCode::InvalidArgument, "matchEdglets: " + what);
}

Result<void> checkInput(const MatchingInput &in)
{
	if (!in.edgletsA || !in.edgletsB || !in.descriptorsA || !in.descriptorsB)
		return invalidArgument("edglets and descriptors of A and B must be given");
	const cv::Mat &da = *in.descriptorsA;
	const cv::Mat &db = *in.descriptorsB;
	const std::size_t na = in.edgletsA->size(), nb = in.edgletsB->size();
	if (static_cast<std::size_t>(da.rows) != na)
		return invalidArgument("descriptorsA has " + std::to_string(da.rows) +
		                       " rows for " + std::to_string(na) + " edglets");
	if (static_cast<std::size_t>(db.rows) != nb)
		return invalidArgument("descriptorsB has " + std::to_string(db.rows) +
		                       " rows for " + std::to_string(nb) + " edglets");
	for (const cv::Mat *d : { &da, &db })
		if (d->rows > 0 && d->type() != CV_32FC1)
			return invalidArgument("descriptors must be CV_32FC1");
	if (na > 0 && nb > 0 && da.cols != db.cols)
		return invalidArgument("descriptor widths differ (" + std::to_string(da.cols) +
		                       " vs " + std::to_string(db.cols) + ")");
	if (!in.flanksA != !in.flanksB)
		return invalidArgument("flank colours must be given for both images or neither");
	if (in.flanksA)
		for (const auto &[f, n, name] : { std::tuple { in.flanksA, na, "flanksA" },
		                                  std::tuple { in.flanksB, nb, "flanksB" } })
			if (static_cast<std::size_t>(f->rows) != n ||
			    (n > 0 && (f->type() != CV_32FC1 || f->cols != kFlankColumns)))
				return invalidArgument(std::string(name) + " must be CV_32F with " +
				                       std::to_string(kFlankColumns) +
				                       " columns and one row per edglet");
	if (!in.predictedInB.empty() && in.predictedInB.size() != na)
		return invalidArgument("predictedInB must be empty or have one entry per A edglet");
	if (in.iteration < 0)
		return invalidArgument("iteration must be >= 0");
	if (in.constraints)
		for (std::size_t k = 0; k < in.constraints->regions.size(); ++k) {
			const RegionCorrespondence &r = in.constraints->regions[k];
			if (r.regionInA.size() < 3 || r.regionInB.size() < 3)
				return invalidArgument("constraint region " + std::to_string(k) +
				                       " needs polygons of at least 3 points");
		}
	return {};
}

bool finite(cv::Point2f p)
{
	return std::isfinite(p.x) && std::isfinite(p.y);
}

/// Bit k of an edglet's signature is set when it lies inside region k of
/// its image; A edglet i and B edglet j are compatible when the signatures
/// are equal (inside regionInA exactly when the other is inside regionInB).
class RegionSignatures
{
public:
	RegionSignatures(const std::vector<Edglet> &edglets, const Constraints *constraints,
	                 bool sideA)
	{
		const std::size_t regions = constraints ? constraints->regions.size() : 0;
		words_ = (regions + 63) / 64;
		bits_.assign(edglets.size() * words_, 0);
		for (std::size_t k = 0; k < regions; ++k) {
			const RegionCorrespondence &r = constraints->regions[k];
			const std::vector<cv::Point2f> &poly = sideA ? r.regionInA : r.regionInB;
			cv::Point2f lo = poly[0], hi = poly[0];
			for (const cv::Point2f &q : poly) {
				lo = { std::min(lo.x, q.x), std::min(lo.y, q.y) };
				hi = { std::max(hi.x, q.x), std::max(hi.y, q.y) };
			}
			for (std::size_t i = 0; i < edglets.size(); ++i) {
				const cv::Point2f p = edglets[i].position;
				// The bounding box test is only a shortcut; points on the
				// boundary count as inside (pointPolygonTest >= 0).
				if (!(p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y))
					continue;
				if (cv::pointPolygonTest(poly, p, false) >= 0)
					bits_[i * words_ + k / 64] |= std::uint64_t(1) << (k % 64);
			}
		}
	}

	const std::uint64_t *of(std::size_t i) const { return bits_.data() + i * words_; }
	std::size_t words() const { return words_; }

private:
	std::size_t words_ = 0;
	std::vector<std::uint64_t> bits_;
};

/// |S - S'|_2 with OpenCV's vectorised kernel (one call, one thread, so
/// the same value whatever the thread count).
double descriptorDistance(const float *s, const float *t, int n)
{
	return n > 0 ? std::sqrt(static_cast<double>(cv::hal::normL2Sqr_(s, t, n))) : 0.0;
}

/// Belongie's chi-square distance of two histograms,
/// 1/2 sum (s_k - t_k)^2 / (s_k + t_k), bins empty in both adding nothing
/// (|s_k| + |t_k| below, the same for histograms, so that any other vector
/// still gets a finite distance >= 0).
/// Four bins at a time in a fixed order, so the value does not depend on
/// the thread count.
double chiSquareDistance(const float *s, const float *t, int n)
{
	int k = 0;
	float sum = 0.0f;
#if CV_SIMD128
	// Adding a tiny amount to s + t leaves every non-zero total as it is
	// and turns 0 / 0 into 0 / tiny = 0.
	const cv::v_float32x4 tiny = cv::v_setall_f32(1e-30f);
	cv::v_float32x4 acc = cv::v_setzero_f32();
	for (; k + 4 <= n; k += 4) {
		const cv::v_float32x4 a = cv::v_load(s + k), b = cv::v_load(t + k);
		const cv::v_float32x4 d = a - b;
		acc += d * d / (cv::v_abs(a) + cv::v_abs(b) + tiny);
	}
	sum = cv::v_reduce_sum(acc);
#endif
	for (; k < n; ++k) {
		const float total = std::abs(s[k]) + std::abs(t[k]);
		if (total > 0.0f) {
			const float d = s[k] - t[k];
			sum += d * d / total;
		}
	}
	return 0.5 * static_cast<double>(sum);
}

/// The cheapest \p capacity (cost, column) pairs offered, ties broken by
/// the lower column, whatever the order they come in: a max-heap.
class Cheapest
{
public:
	explicit Cheapest(std::size_t capacity) : capacity_(capacity) {}

	void clear() { heap_.clear(); }
	/// True when a candidate that costs at least \p cost would not be kept.
	bool rejects(double cost, int column) const
	{
		return heap_.size() == capacity_ && std::pair(cost, column) > heap_.front();
	}
	void offer(double cost, int column)
	{
		if (rejects(cost, column))
			return;
		if (heap_.size() == capacity_)
			std::pop_heap(heap_.begin(), heap_.end());
		else
			heap_.emplace_back();
		heap_.back() = { cost, column };
		std::push_heap(heap_.begin(), heap_.end());
	}
	/// The kept pairs, by column; this ends the heap, clear() before the
	/// next offer.
	const std::vector<std::pair<double, int>> &byColumn()
	{
		std::sort(heap_.begin(), heap_.end(),
		          [](const auto &l, const auto &r) { return l.second < r.second; });
		return heap_;
	}

private:
	std::size_t capacity_;
	std::vector<std::pair<double, int>> heap_;
};

/// The terms of eq. 4.1's |S - S'| (descriptor distance, orientation and
/// flank colours) one by one, so that the cheaper ones can bound the cost
/// from below before the dearer ones are computed.
struct PairCost {
	const MatchingInput &input;
	const MatchingOptions &options;
	std::vector<cv::Point2d> directionsB; ///< (cos, sin) of each B edglet's orientation.
	bool colour = false;

	PairCost(const MatchingInput &in, const MatchingOptions &o) : input(in), options(o)
	{
		directionsB.reserve(in.edgletsB->size());
		for (const Edglet &e : *in.edgletsB)
			directionsB.emplace_back(std::cos(static_cast<double>(e.orientation)),
			                         std::sin(static_cast<double>(e.orientation)));
		colour = in.flanksA && o.colourWeight > 0.0;
	}

	/// cos(theta_i - theta_j) from A's (cos, sin) and B edglet j's.
	double cosine(cv::Point2d dirA, int j) const { return dirA.dot(directionsB[j]); }

	double turn(double cosine) const
	{
		if (!(options.orientationWeight > 0.0))
			return 0.0;
		return options.orientationWeight * std::max(0.0, 1.0 - std::abs(cosine));
	}

	double flank(int i, int j, double cosine) const
	{
		if (!colour)
			return 0.0;
		return options.colourWeight * flankDistance(input.flanksA->ptr<float>(i),
		                                            input.flanksB->ptr<float>(j),
		                                            cosine < 0.0);
	}

	double descriptor(int i, int j) const
	{
		const float *s = input.descriptorsA->ptr<float>(i);
		const float *t = input.descriptorsB->ptr<float>(j);
		const int n = input.descriptorsA->cols;
		return options.chiSquare ? chiSquareDistance(s, t, n) : descriptorDistance(s, t, n);
	}
};

/// Rows handled per parallel task: a fixed split, so the work each task
/// does (and the result) does not depend on the thread count.
constexpr int kRowsPerStripe = 256;

Result<AssignmentProblem> buildProblem(const MatchingInput &input, const MatchingOptions &options)
{
	const MatchingOptions &opts = options;
	if (const Validation v = opts.validate(); !v.ok())
		return invalidArgument("invalid MatchingOptions: " + v.message);
	if (auto r = checkInput(input); !r)
		return std::unexpected(r.error());

	const std::vector<Edglet> &ea = *input.edgletsA;
	const std::vector<Edglet> &eb = *input.edgletsB;
	const int na = static_cast<int>(ea.size());
	const int nb = static_cast<int>(eb.size());
	const int k = input.iteration;

	AssignmentProblem problem;
	problem.rows = na;
	problem.cols = nb;
	problem.rowStart.assign(static_cast<std::size_t>(na) + 1, 0);
	problem.unassignedCost.assign(static_cast<std::size_t>(na),
	                              opts.occlusionCost * std::pow(opts.occlusionDecay, k));
	if (na == 0 || nb == 0)
		return problem;

	const float radius =
	        std::max(opts.minSearchRadius,
	                 static_cast<float>(opts.searchRadius * std::pow(opts.radiusDecay, k)));
	const float radius2 = radius * radius;
	std::vector<cv::Point2f> positionsB(eb.size());
	std::transform(eb.begin(), eb.end(), positionsB.begin(),
	               [](const Edglet &e) { return e.position; });
	const SpatialGrid grid(positionsB, radius);
	const RegionSignatures sigA(ea, input.constraints, true);
	const RegionSignatures sigB(eb, input.constraints, false);
	const std::size_t words = sigA.words();
	const int maxC = opts.maxCandidates;
	const PairCost pairCost(input, opts);

	// Each row's candidates go to a fixed slot range; compacted afterwards.
	std::vector<int> count(static_cast<std::size_t>(na), 0);
	std::vector<int> slotColumn(static_cast<std::size_t>(na) * maxC);
	std::vector<double> slotCost(static_cast<std::size_t>(na) * maxC);

	const int stripes = (na + kRowsPerStripe - 1) / kRowsPerStripe;
	cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range &range) {
		Cheapest kept(static_cast<std::size_t>(maxC));
		for (int s = range.start; s < range.end; ++s) {
			const int end = std::min(na, (s + 1) * kRowsPerStripe);
			for (int i = s * kRowsPerStripe; i < end; ++i) {
				const cv::Point2f p = input.predictedInB.empty()
				                              ? ea[i].position
				                              : input.predictedInB[i];
				if (!finite(p))
					continue;
				const std::uint64_t *sig = sigA.of(i);
				const cv::Point2d dirA(
				        std::cos(static_cast<double>(ea[i].orientation)),
				        std::sin(static_cast<double>(ea[i].orientation)));
				kept.clear();
				grid.visit(p, radius, [&](int j) {
					const cv::Point2f d = eb[j].position - p;
					const float dist2 = d.x * d.x + d.y * d.y;
					if (dist2 > radius2)
						return;
					if (words && !std::equal(sig, sig + words, sigB.of(j)))
						return;
					const double dist = std::sqrt(static_cast<double>(dist2));
					const double dterm =
					        opts.a / (1.0 + std::exp(-opts.b * dist));
					// Every term is >= 0: a candidate that loses on the
					// cheaper ones alone is dropped before the dearer ones.
					const double cosine = pairCost.cosine(dirA, j);
					double terms = pairCost.turn(cosine);
					if (kept.rejects(dterm * terms, j))
						return;
					terms += pairCost.flank(i, j, cosine);
					if (kept.rejects(dterm * terms, j))
						return;
					const double cost =
					        dterm * (pairCost.descriptor(i, j) + terms);
					// A non-finite descriptor makes no candidate (and would
					// break the ordering).
					if (std::isfinite(cost))
						kept.offer(cost, j);
				});
				const auto &found = kept.byColumn();
				const std::size_t base = static_cast<std::size_t>(i) * maxC;
				for (std::size_t c = 0; c < found.size(); ++c) {
					slotColumn[base + c] = found[c].second;
					slotCost[base + c] = found[c].first;
				}
				count[i] = static_cast<int>(found.size());
			}
		}
	});

	for (int i = 0; i < na; ++i)
		problem.rowStart[i + 1] = problem.rowStart[i] + count[i];
	problem.columns.resize(problem.rowStart[na]);
	problem.costs.resize(problem.rowStart[na]);
	for (int i = 0; i < na; ++i) {
		const std::size_t base = static_cast<std::size_t>(i) * maxC;
		std::copy_n(slotColumn.begin() + base, count[i],
		            problem.columns.begin() + problem.rowStart[i]);
		std::copy_n(slotCost.begin() + base, count[i],
		            problem.costs.begin() + problem.rowStart[i]);
	}
	return problem;
}

} // namespace

Result<AssignmentProblem> buildMatchingProblem(const MatchingInput &input,
                                               const MatchingOptions &options)
{
	try {
		return buildProblem(input, options);
	} catch (const cv::Exception &e) {
		return invalidArgument(e.what());
	}
}

Result<EdgletMatches> matchEdglets(const MatchingInput &input, const MatchingOptions &options)
{
	auto problem = buildMatchingProblem(input, options);
	if (!problem)
		return std::unexpected(problem.error());
	auto assignment = solveAuction(*problem, options.auction);
	if (!assignment)
		return makeError(assignment.error().code,
		                 "matchEdglets: " + assignment.error().message);
	EdgletMatches out;
	out.targetOfSource = std::move(assignment->columnOfRow);
	out.totalCost = assignment->totalCost;
	out.matched =
	        static_cast<int>(std::count_if(out.targetOfSource.begin(), out.targetOfSource.end(),
	                                       [](int j) { return j >= 0; }));
	return out;
}

} // namespace timeslice::core
