// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

// The parts of CorrespondenceSolver::solve() (solver.cpp), one file each:
// the paper's iteration (solver_perceptual.cpp), the photometric
// verification and refinement of its translets (solver_photometric.cpp) and
// the hybrid's dense flow and fusion (solver_dense_flow.cpp).

#include <future>
#include <string_view>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/homography.h"
#include "timeslice/core/solver.h"

namespace timeslice::core::solver_detail {

/// Per-image preprocessing shared by both directions (ch. 4.3-4.5).
struct Prepared {
	cv::Mat image;
	cv::Mat greyF; ///< CV_32F grey, lightly blurred: the photometric check's input.
	cv::Mat gradX, gradY; ///< CV_32F derivatives of greyF, grey levels per pixel.
	EdgletSet edglets;
	Segmentation segmentation;
	cv::Mat descriptors;
	cv::Mat flanks; ///< Flank colours; empty when the matching has no colour term.
	std::vector<cv::Point2f> points;
	/// Sample pixels of each segment (a regular sub-grid) for the photometric check.
	std::vector<std::vector<cv::Point>> samples;
};

/// H p in single precision (applyHomography()): (NaN, NaN) where p has no
/// finite image.
inline cv::Point2f apply(const cv::Matx33d &h, cv::Point2f p)
{
	return cv::Point2f(applyHomography(h, cv::Point2d(p.x, p.y)));
}

/// Whether \p q lies in [0, cols - 1] x [0, rows - 1] of an image of \p size
/// (false for a non-finite q).
inline bool insideFrame(cv::Size size, cv::Point2f q)
{
	return q.x >= 0.0f && q.y >= 0.0f && q.x <= static_cast<float>(size.width - 1) &&
	       q.y <= static_cast<float>(size.height - 1);
}

/// Reports progress; false where the callback asks to cancel.
inline bool report(const ProgressCallback &progress, std::string_view stage, double fraction)
{
	return !progress || progress(stage, fraction);
}

/// The error of a cancelled solve.
inline std::unexpected<Error> cancelled()
{
	return makeError(ErrorCode::Cancelled, "solve cancelled");
}

/// Runs \p first and \p second, at the same time when OpenCV may use more
/// than one thread. Both only write their own results, and every stage is
/// deterministic, so the output is the same either way; the A and B halves
/// of the solver are largely serial inside (graph segmentation, auction), so
/// running them side by side is what uses a second core.
template <typename F, typename G> void both(F &&first, G &&second)
{
	if (cv::getNumThreads() <= 1) {
		first();
		second();
		return;
	}
	auto other = std::async(std::launch::async, std::forward<G>(second));
	first();
	other.get();
}

/// Photometric verification of the translets, segment by segment
/// (solver_photometric.cpp).
void verifySegments(TransletSet &translets, const Prepared &from, const Prepared &to,
                    const SolverOptions &options);

/// Photometric refinement of each segment's affine transform after the
/// verification (solver_photometric.cpp).
void refineSegments(TransletSet &translets, const Prepared &from, const Prepared &to,
                    std::vector<cv::Point2f> &pointsB, const SolverOptions &options);

/// The perceptual fields A -> B and B -> A, coarse to fine
/// (solver_perceptual.cpp).
Result<std::pair<cv::Mat, cv::Mat>>
solvePerceptual(const cv::Mat &a, const cv::Mat &b, const Constraints &constraints,
                const SolverOptions &options, int levels, const ProgressCallback &progress,
                SolveStats &st, SuperpixelCache &superpixelsA, SuperpixelCache &superpixelsB);

/// Forward-backward error |d_ab(p) + d_ba(p + d_ab(p))|, pixels (CV_32F);
/// +infinity where p + d_ab(p) leaves the image (solver_dense_flow.cpp).
cv::Mat consistencyError(const cv::Mat &flowAB, const cv::Mat &flowBA);

/// valid(p) = |d_ab(p) + d_ba(p + d_ab(p))| < tolerance, as a CV_8U mask.
cv::Mat consistency(const cv::Mat &flowAB, const cv::Mat &flowBA, float tolerance);

/// CV_8U grey of a BGR image.
cv::Mat grey(const cv::Mat &bgr);

/// OpenCV DIS optical flow (PRESET_MEDIUM) from \p greyA to \p greyB.
cv::Mat disFlow(const cv::Mat &greyA, const cv::Mat &greyB);

/// Hybrid fusion of the perceptual field with the dense flow, per pixel
/// (solver_dense_flow.cpp).
cv::Mat fuse(const cv::Mat &a, const cv::Mat &b, const cv::Mat &perceptualAB,
             const cv::Mat &perceptualError, const cv::Mat &denseAB, const cv::Mat &denseError,
             const SolverOptions &options);

/// Hybrid: the fused field refined by OpenCV's variational refinement.
void refine(const cv::Mat &greyA, const cv::Mat &greyB, cv::Mat &flow,
            const SolverOptions &options);

} // namespace timeslice::core::solver_detail
