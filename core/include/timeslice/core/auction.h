// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <cstdint>
#include <vector>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief A sparse minimum-cost assignment problem in which every row may
/// instead take a private "unassigned" partner (the virtual, occluded edglet
/// of seed paper ch. 4.5) at its own cost.
///
/// Candidates of row i are entries rowStart[i] .. rowStart[i+1]-1 of
/// columns / costs. Columns are used at most once; rows exactly once
/// (a real column or their unassigned partner).
struct AssignmentProblem {
	int rows = 0;
	int cols = 0;
	std::vector<int> rowStart; ///< Size rows + 1.
	std::vector<int> columns; ///< Candidate column of each entry.
	std::vector<double> costs; ///< Cost of each entry, >= 0.
	std::vector<double> unassignedCost; ///< Size rows, >= 0.

	/// \retval ErrorCode::InvalidArgument Inconsistent sizes, negative or
	///         non-finite costs, column out of range, duplicate candidate.
	Result<void> check() const;
};

/// \brief Options of Bertsekas' auction algorithm with epsilon scaling.
struct AuctionOptions {
	/// Costs are scaled to integers with this resolution; the result is
	/// optimal for the rounded costs (exact when costs are multiples of it).
	double costResolution = 1e-4;
	/// Epsilon is divided by this factor at each scaling phase.
	double epsilonFactor = 5.0;
	/// Safety bound on bids over all phases (0 = no bound).
	std::int64_t maxBids = 0;

	Validation validate() const;
};

/// \brief The solution.
struct Assignment {
	std::vector<int> columnOfRow; ///< Column of each row, or -1 for its unassigned partner.
	double totalCost = 0.0; ///< Sum of the chosen costs (in input units).
	std::int64_t bids = 0; ///< Work done, for benchmarks.
};

/// \brief Solves the problem to optimality (for the rounded costs) by the
/// forward auction with epsilon scaling (Bertsekas 1992).
/// \context Deterministic; single-threaded.
Result<Assignment> solveAuction(const AssignmentProblem &problem,
                                const AuctionOptions &options = {});

} // namespace timeslice::core
