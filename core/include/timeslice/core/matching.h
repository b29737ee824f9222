// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/auction.h"
#include "timeslice/core/constraints.h"
#include "timeslice/core/edglets.h"
#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief Options of edglet matching (seed paper eq. 4.1-4.2).
///
/// Cost of matching e_i to e'_j in outer iteration k:
///   C = D(|H_{k-1} e_i - e'_j|) * |S_i - S'_j|,  D(x) = a / (1 + exp(-b x)),
/// where |S - S'| may add an orientation and a flank-colour term (below).
/// Each e_i also has a virtual occluded partner of cost
///   occlusionCost * occlusionDecay^k.
struct MatchingOptions {
	double a = 1.0; ///< Upper bound of the distance term D.
	double b = 0.15; ///< Slope of D, per pixel.
	/// Candidates e'_j lie within this radius (pixels) of the predicted
	/// position H_{k-1} e_i; the radius shrinks by radiusDecay per iteration.
	float searchRadius = 40.0f;
	float radiusDecay = 0.6f;
	float minSearchRadius = 6.0f;
	/// |S - S'| as the chi-square distance of the histograms (Belongie et
	/// al.'s own), 1/2 sum (s - t)^2 / (s + t), instead of the Euclidean one:
	/// a difference in a sparse bin counts for more than the same difference
	/// in a full one. On the temple ring at k+-2 the true partner was the
	/// best descriptor of 19% of the edglets against 14%.
	bool chiSquare = true;
	/// At most this many candidates per edglet (the cheapest ones).
	int maxCandidates = 12;
	double occlusionCost = 0.6;
	double occlusionDecay = 0.8;
	/// Weight of the orientation difference added to the descriptor distance
	/// (0 disables): |S - S'| + w * (1 - |cos(theta - theta')|).
	double orientationWeight = 0.3;
	/// Weight of the flank colours' difference (flankDistance(), the mean
	/// Lab distance of the facing flanks / 100) added to the descriptor
	/// distance, where the input has flank colours; 0 disables. A departure
	/// from eq. 4.1: the shape context cannot tell the two edges of a column
	/// apart, the side that is bright can.
	double colourWeight = 4.0;
	AuctionOptions auction;

	Validation validate() const;
};

/// \brief Inputs of one matching round, A's edglets to B's.
struct MatchingInput {
	const std::vector<Edglet> *edgletsA = nullptr;
	const cv::Mat *descriptorsA = nullptr; ///< Rows = edgletsA, CV_32F.
	const std::vector<Edglet> *edgletsB = nullptr;
	const cv::Mat *descriptorsB = nullptr;
	/// Flank colours (computeFlankColours()) of A's and B's edglets, both or
	/// neither; null leaves the colour term out.
	const cv::Mat *flanksA = nullptr;
	const cv::Mat *flanksB = nullptr;
	/// Predicted position of each A edglet in B (H_{k-1} e_i); empty means
	/// identity. A non-finite entry gives that edglet no candidates: it takes
	/// its occlusion partner.
	std::vector<cv::Point2f> predictedInB;
	int iteration = 0; ///< k, 0-based.
	const Constraints *constraints = nullptr; ///< May be null.
};

/// \brief Result of one matching round.
struct EdgletMatches {
	std::vector<int> targetOfSource; ///< Index into edgletsB, or -1 for occluded.
	double totalCost = 0.0;
	int matched = 0;
};

/// \brief Builds the sparse assignment problem and solves it by auction.
/// \context Deterministic, whatever the thread count.
Result<EdgletMatches> matchEdglets(const MatchingInput &input, const MatchingOptions &options);

/// \brief The sparse problem matchEdglets() solves, for tests and benchmarks.
Result<AssignmentProblem> buildMatchingProblem(const MatchingInput &input,
                                               const MatchingOptions &options);

} // namespace timeslice::core
