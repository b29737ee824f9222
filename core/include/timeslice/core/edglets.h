// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief One edge pixel ("edglet", seed paper ch. 4.3).
struct Edglet {
	cv::Point2f position; ///< Pixel centre in image coordinates (x right, y down).
	float strength = 0.0f; ///< Compass strength: EMD between half-discs, in [0, 1].
	float orientation = 0.0f; ///< Edge normal angle in radians, [0, pi): the
	                          ///< direction across which the colour changes.
};

/// \brief Options of the Compass operator (Ruzon & Tomasi 1999) and of the
/// strength threshold tau.
struct EdgletOptions {
	/// Gaussian sigma of the disc weights, pixels. The disc radius is 3 sigma.
	double sigma = 1.5;
	/// Number of half-disc orientations over [0, pi).
	int orientations = 8;
	/// Colours in the palette the image is quantised to (CIE Lab k-means).
	int paletteSize = 12;
	/// Ground-distance scale gamma of d(i,j) = 1 - exp(-|ci - cj| / gamma), Lab units.
	double groundDistanceScale = 14.0;
	/// tau keeps the strongest targetEdglets of the pixels that survive
	/// non-maximum suppression at or above minStrength (equal strengths by
	/// pixel index), or all of them where fewer survive: the count is at most
	/// targetEdglets and has no lower bound. minEdglets and maxEdglets only
	/// bound targetEdglets (validate() wants minEdglets <= targetEdglets <=
	/// maxEdglets); the solver's coarser pyramid levels ask for half of
	/// targetEdglets, and no fewer than half of minEdglets.
	int minEdglets = 2000;
	int maxEdglets = 20000;
	int targetEdglets = 8000;
	/// Absolute floor on tau: weaker responses are never edglets, so uniform
	/// images give none.
	double minStrength = 0.05;
	/// Seed of the palette's k-means initialisation.
	unsigned seed = 1;
	/// Candidate floor: the Compass operator runs only where the Lab gradient
	/// magnitude (Sobel, normalised to Lab units per pixel) is at least this;
	/// elsewhere the strength is 0. Must be >= 0; 0 evaluates every pixel whose
	/// disc sees more than one palette colour.
	double candidateGradient = 1.0;
	/// Skip the exact EMD of orientations whose upper bound cannot reach the
	/// best value found. The response is the same either way (false solves
	/// every orientation, as a reference); true is faster.
	bool pruneOrientations = true;

	Validation validate() const;
};

/// \brief Dense Compass response (before non-maximum suppression).
struct CompassResponse {
	cv::Mat strength; ///< CV_32F, max over orientations of the EMD, [0, 1].
	cv::Mat orientation; ///< CV_32F, normal angle of the maximum, radians [0, pi).
	/// CV_32FC3, the image in CIE Lab (L in [0, 100]) as the operator saw it:
	/// the 8-bit BGR scaled to [0, 1], then OpenCV's COLOR_BGR2Lab.
	cv::Mat lab;
};

/// \brief Edglets of one image and the threshold that produced them.
struct EdgletSet {
	std::vector<Edglet> edglets; ///< Row-major order of their pixels.
	CompassResponse response; ///< The dense response they were taken from.
	/// The tau that was applied (minStrength where all survivors were kept).
	float threshold = 0.0f;
};

/// \brief Earth mover's distance between two histograms of equal mass.
///
/// The ground distance must be a metric (zero diagonal, symmetric, triangle
/// inequality), as the Compass operator's d(i,j) = 1 - exp(-|ci - cj| / gamma)
/// is: the mass min(a_i, b_i) then stays in place at zero cost and only the
/// residual is transported, solved exactly by successive shortest paths.
/// \param[in] a,b Non-negative bin masses, same length n (at most 64, the
/// largest palette), equal totals.
/// \param[in] groundDistance n x n CV_32F cost matrix.
/// \return Minimal transport cost divided by the mass (as cv::EMD reports it);
/// 0 when both histograms are empty.
/// \retval ErrorCode::InvalidArgument Sizes disagree or exceed 64, a mass is negative, or
/// the totals differ by more than 1e-4 relative.
Result<double> earthMoversDistance(std::span<const float> a, std::span<const float> b,
                                   const cv::Mat &groundDistance);

/// \brief Runs the Compass operator on a colour image.
/// \param[in] bgr CV_8UC3 image.
/// \retval ErrorCode::InvalidArgument Empty or not CV_8UC3, or invalid options.
Result<CompassResponse> compassOperator(const cv::Mat &bgr, const EdgletOptions &options);

/// \brief Compass operator, non-maximum suppression along the normal, and tau
/// (the strongest EdgletOptions::targetEdglets survivors at or above minStrength).
/// \context Deterministic for a given image and options, whatever the thread count.
Result<EdgletSet> detectEdglets(const cv::Mat &bgr, const EdgletOptions &options);

} // namespace timeslice::core
