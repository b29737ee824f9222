// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/auction.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace timeslice::core {

Result<void> AssignmentProblem::check() const
{
	auto fail = [](std::string what) {
		return makeError(ErrorCode::InvalidArgument,
		                 "AssignmentProblem: " + std::move(what));
	};
	if (rows < 0 || cols < 0)
		return fail("rows and cols must be >= 0");
	// A default-constructed problem (empty rowStart) is the valid empty problem.
	const bool emptyStart = rows == 0 && rowStart.empty();
	if (!emptyStart && rowStart.size() != static_cast<std::size_t>(rows) + 1)
		return fail("rowStart must have rows + 1 entries");
	if (columns.size() != costs.size())
		return fail("columns and costs differ in size");
	if (unassignedCost.size() != static_cast<std::size_t>(rows))
		return fail("unassignedCost must have rows entries");
	if (emptyStart) {
		if (!columns.empty())
			return fail("candidates given for zero rows");
		return {};
	}
	if (rowStart.front() != 0 || rowStart.back() != static_cast<int>(columns.size()))
		return fail("rowStart must start at 0 and end at the number of candidates");
	std::vector<int> seenInRow(static_cast<std::size_t>(cols), -1);
	for (int i = 0; i < rows; ++i) {
		if (rowStart[i + 1] < rowStart[i])
			return fail("rowStart decreases at row " + std::to_string(i));
		if (!(std::isfinite(unassignedCost[i]) && unassignedCost[i] >= 0.0))
			return fail("unassignedCost of row " + std::to_string(i) +
			            " is negative or not finite");
		for (int e = rowStart[i]; e < rowStart[i + 1]; ++e) {
			const int j = columns[e];
			if (j < 0 || j >= cols)
				return fail("column " + std::to_string(j) + " of row " +
				            std::to_string(i) + " is out of range");
			if (!(std::isfinite(costs[e]) && costs[e] >= 0.0))
				return fail("cost of row " + std::to_string(i) + ", column " +
				            std::to_string(j) + " is negative or not finite");
			if (seenInRow[j] == i)
				return fail("column " + std::to_string(j) +
				            " appears twice in row " + std::to_string(i));
			seenInRow[j] = i;
		}
	}
	return {};
}

Validation AuctionOptions::validate() const
{
	Validation v;
	if (!(std::isfinite(costResolution) && costResolution > 0.0)) {
		v.validity = Validity::Invalid;
		v.message += "costResolution must be finite and > 0; ";
	}
	if (!(std::isfinite(epsilonFactor) && epsilonFactor > 1.0)) {
		v.validity = Validity::Invalid;
		v.message += "epsilonFactor must be finite and > 1; ";
	}
	if (maxBids < 0) {
		v.validity = Validity::Invalid;
		v.message += "maxBids must be >= 0; ";
	}
	return v;
}

namespace {

/// One arc: an object a row may take and the integer benefit of taking it.
struct Arc {
	int object;
	std::int64_t benefit;
};

/// The problem as an asymmetric assignment problem with integer benefits.
///
/// Objects are the real columns 0..C-1 followed by the private unassigned
/// partner of each row (C + i); row i's arcs are its candidates, then its
/// partner. This is the square problem of the auction literature with its
/// virtual persons (one per column, taking the column when it is unused or
/// the partner of the row that took it) eliminated: their zero-benefit
/// network made the forward auction spend almost all its bids on price
/// wars among them. They are always in equilibrium when partners and
/// unused columns are priced 0, which the auction below maintains instead.
struct SparseBenefits {
	int rows = 0;
	int cols = 0;
	std::vector<int> rowStart;
	std::vector<Arc> arcs;
	/// The transpose of the real-column arcs, for the reverse auction:
	/// the rows naming column j and their benefits, in row order.
	std::vector<int> colStart;
	std::vector<Arc> colArcs; ///< object = the row.
	std::int64_t maxAbsBenefit = 0;
};

/// Largest benefit magnitude we accept: prices stay below about the benefit
/// range plus rows * epsilon, which must stay far from int64 limits.
constexpr double kMaxBenefit = 1e15;

Result<SparseBenefits> toBenefits(const AssignmentProblem &p, double resolution)
{
	SparseBenefits sb;
	sb.rows = p.rows;
	sb.cols = p.cols;
	// Scaling the integer costs by (rows + 1) makes epsilon = 1 in the final
	// phase optimal: the auction ends within rows * epsilon of the optimum,
	// which is less than one unit of the rounded costs.
	const double scale = static_cast<double>(p.rows) + 1.0;
	double maxCost = 0.0;
	for (double c : p.costs)
		maxCost = std::max(maxCost, c);
	for (double c : p.unassignedCost)
		maxCost = std::max(maxCost, c);
	if (std::round(maxCost / resolution) * scale > kMaxBenefit)
		return makeError(ErrorCode::InvalidArgument,
		                 "solveAuction: costs up to " + std::to_string(maxCost) +
		                         " are too large for costResolution " +
		                         std::to_string(resolution));
	const auto multiplier = static_cast<std::int64_t>(p.rows) + 1;
	auto benefit = [&](double cost) {
		return -static_cast<std::int64_t>(std::llround(cost / resolution)) * multiplier;
	};
	sb.rowStart.resize(static_cast<std::size_t>(p.rows) + 1, 0);
	sb.arcs.reserve(p.columns.size() + static_cast<std::size_t>(p.rows));
	for (int i = 0; i < p.rows; ++i) {
		for (int e = p.rowStart[i]; e < p.rowStart[i + 1]; ++e)
			sb.arcs.push_back({ p.columns[e], benefit(p.costs[e]) });
		sb.arcs.push_back({ p.cols + i, benefit(p.unassignedCost[i]) });
		sb.rowStart[i + 1] = static_cast<int>(sb.arcs.size());
	}
	for (const Arc &a : sb.arcs)
		sb.maxAbsBenefit = std::max(sb.maxAbsBenefit, -a.benefit);

	sb.colStart.assign(static_cast<std::size_t>(p.cols) + 1, 0);
	for (int j : p.columns)
		++sb.colStart[j + 1];
	for (int j = 0; j < p.cols; ++j)
		sb.colStart[j + 1] += sb.colStart[j];
	sb.colArcs.resize(p.columns.size());
	std::vector<int> fill(sb.colStart.begin(), sb.colStart.end() - 1);
	for (int i = 0; i < p.rows; ++i)
		for (int e = sb.rowStart[i]; e < sb.rowStart[i + 1] - 1; ++e)
			sb.colArcs[fill[sb.arcs[e].object]++] = { i, sb.arcs[e].benefit };
	return sb;
}

/// Forward auction with epsilon scaling (Bertsekas 1992), Gauss-Seidel: one
/// bidder at a time from a FIFO queue filled in row order.
///
/// Invariants at the end of each phase: every row holds an object and is
/// within epsilon of its best value (epsilon-complementary slackness), and
/// every object nobody holds, partners included, has price 0. Together they
/// bound the total benefit to within rows * epsilon of the optimum (the
/// dual sum of row profits plus prices exceeds it by at most that).
class Auction
{
public:
	Auction(const SparseBenefits &sb, const AuctionOptions &options)
	    : sb_(sb), options_(options),
	      price_(static_cast<std::size_t>(sb.cols) + static_cast<std::size_t>(sb.rows), 0),
	      objectOfRow_(static_cast<std::size_t>(sb.rows), -1),
	      rowOfColumn_(static_cast<std::size_t>(sb.cols), -1)
	{}

	Result<void> run()
	{
		if (sb_.rows == 0)
			return {};
		// Starting epsilon: a fraction of the benefit range, so that the
		// first phase settles coarse prices with few bids.
		std::int64_t eps = std::max<std::int64_t>(
		        1, static_cast<std::int64_t>(static_cast<double>(sb_.maxAbsBenefit) /
		                                     options_.epsilonFactor));
		queue_.reserve(static_cast<std::size_t>(sb_.rows));
		for (;;) {
			startPhase(eps);
			if (auto r = runPhase(eps); !r)
				return r;
			if (auto r = reversePass(eps); !r)
				return r;
			if (eps == 1)
				break;
			eps = std::max<std::int64_t>(
			        1, static_cast<std::int64_t>(static_cast<double>(eps) /
			                                     options_.epsilonFactor));
		}
		return {};
	}

	const std::vector<int> &objectOfRow() const { return objectOfRow_; }
	std::int64_t bids() const { return bids_; }

private:
	/// Prices are kept across phases; rows that violate epsilon-complementary
	/// slackness for the new epsilon are released and queued (in index order).
	void startPhase(std::int64_t eps)
	{
		queue_.clear();
		head_ = 0;
		for (int i = 0; i < sb_.rows; ++i) {
			const int held = objectOfRow_[i];
			if (held >= 0) {
				if (profit(i) >= bestValue(i) - eps)
					continue;
				if (held < sb_.cols)
					rowOfColumn_[held] = -1;
				objectOfRow_[i] = -1;
			}
			queue_.push_back(i);
		}
	}

	/// Value of the object row i holds (its profit).
	std::int64_t profit(int i) const
	{
		const int held = objectOfRow_[i];
		for (int e = sb_.rowStart[i]; e < sb_.rowStart[i + 1]; ++e)
			if (sb_.arcs[e].object == held)
				return sb_.arcs[e].benefit - price_[held];
		return std::numeric_limits<std::int64_t>::min();
	}

	std::int64_t bestValue(int i) const
	{
		std::int64_t best = std::numeric_limits<std::int64_t>::min();
		for (int e = sb_.rowStart[i]; e < sb_.rowStart[i + 1]; ++e)
			best = std::max(best, sb_.arcs[e].benefit - price_[sb_.arcs[e].object]);
		return best;
	}

	/// Reverse auction for the columns that are unused but still priced
	/// above 0 (left so by released rows). Column j offers itself to the
	/// row i that gains most, beta1 = a_ij - profit_i; if even that is within
	/// epsilon it drops to price 0, otherwise it takes row i at price
	/// max(0, beta2 - epsilon), which raises row i's profit by at least
	/// epsilon and keeps every other row within epsilon. Prices only fall,
	/// so no forward bid is needed afterwards.
	Result<void> reversePass(std::int64_t eps)
	{
		constexpr std::int64_t kNone = std::numeric_limits<std::int64_t>::min();
		queue_.clear();
		head_ = 0;
		for (int j = 0; j < sb_.cols; ++j)
			if (rowOfColumn_[j] < 0 && price_[j] > 0)
				queue_.push_back(j);
		while (head_ < queue_.size()) {
			const int j = queue_[head_++];
			std::int64_t b1 = kNone, b2 = kNone;
			int bestRow = -1;
			for (int e = sb_.colStart[j]; e < sb_.colStart[j + 1]; ++e) {
				const Arc &a = sb_.colArcs[e];
				const std::int64_t b = a.benefit - profit(a.object);
				if (b > b1) {
					b2 = b1;
					b1 = b;
					bestRow = a.object;
				} else if (b > b2) {
					b2 = b;
				}
			}
			++bids_;
			if (options_.maxBids > 0 && bids_ > options_.maxBids)
				return std::unexpected(tooManyBids());
			if (b1 <= eps) {
				price_[j] = 0;
				continue;
			}
			price_[j] = b2 == kNone ? 0 : std::max<std::int64_t>(0, b2 - eps);
			const int previous = objectOfRow_[bestRow];
			objectOfRow_[bestRow] = j;
			rowOfColumn_[j] = bestRow;
			if (previous < sb_.cols) {
				rowOfColumn_[previous] = -1;
				if (price_[previous] > 0)
					queue_.push_back(previous);
			}
		}
		return {};
	}

	Error tooManyBids() const
	{
		return Error { ErrorCode::InvalidArgument,
			       "solveAuction: more than maxBids = " +
			               std::to_string(options_.maxBids) + " bids" };
	}

	Result<void> runPhase(std::int64_t eps)
	{
		constexpr std::int64_t kNone = std::numeric_limits<std::int64_t>::min();
		while (head_ < queue_.size()) {
			const int i = queue_[head_++];
			if (head_ > queue_.size() / 2 && head_ > 4096) {
				queue_.erase(queue_.begin(),
				             queue_.begin() + static_cast<long>(head_));
				head_ = 0;
			}
			std::int64_t v1 = kNone, v2 = kNone;
			int best = -1;
			for (int e = sb_.rowStart[i]; e < sb_.rowStart[i + 1]; ++e) {
				const Arc &a = sb_.arcs[e];
				const std::int64_t v = a.benefit - price_[a.object];
				// Strict comparisons keep the first arc on ties.
				if (v > v1) {
					v2 = v1;
					v1 = v;
					best = a.object;
				} else if (v > v2) {
					v2 = v;
				}
			}
			++bids_;
			if (options_.maxBids > 0 && bids_ > options_.maxBids)
				return std::unexpected(tooManyBids());
			objectOfRow_[i] = best;
			// The partner can only be taken by its own row: taking it needs
			// no raise, and its price stays 0 as the invariant requires.
			if (best >= sb_.cols)
				continue;
			price_[best] += (v2 == kNone ? 0 : v1 - v2) + eps;
			const int previous = rowOfColumn_[best];
			if (previous >= 0) {
				objectOfRow_[previous] = -1;
				queue_.push_back(previous);
			}
			rowOfColumn_[best] = i;
		}
		return {};
	}

	const SparseBenefits &sb_;
	const AuctionOptions &options_;
	std::vector<std::int64_t> price_;
	std::vector<int> objectOfRow_;
	std::vector<int> rowOfColumn_;
	std::vector<int> queue_;
	std::size_t head_ = 0;
	std::int64_t bids_ = 0;
};

} // namespace

Result<Assignment> solveAuction(const AssignmentProblem &problem, const AuctionOptions &options)
{
	const AuctionOptions &opts = options;
	if (const Validation v = opts.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, "AuctionOptions: " + v.message);
	if (auto r = problem.check(); !r)
		return std::unexpected(r.error());

	auto sb = toBenefits(problem, opts.costResolution);
	if (!sb)
		return std::unexpected(sb.error());
	Auction auction(*sb, opts);
	if (auto r = auction.run(); !r)
		return std::unexpected(r.error());

	Assignment out;
	out.bids = auction.bids();
	out.columnOfRow.assign(static_cast<std::size_t>(problem.rows), -1);
	const std::vector<int> &objectOf = auction.objectOfRow();
	for (int i = 0; i < problem.rows; ++i) {
		const int j = objectOf[i];
		if (j < problem.cols) {
			out.columnOfRow[i] = j;
			for (int e = problem.rowStart[i]; e < problem.rowStart[i + 1]; ++e)
				if (problem.columns[e] == j) {
					out.totalCost += problem.costs[e];
					break;
				}
		} else {
			out.totalCost += problem.unassignedCost[i];
		}
	}
	return out;
}

} // namespace timeslice::core
