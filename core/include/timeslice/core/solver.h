// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "timeslice/core/constraints.h"
#include "timeslice/core/diffusion.h"
#include "timeslice/core/edglets.h"
#include "timeslice/core/flanks.h"
#include "timeslice/core/matching.h"
#include "timeslice/core/result.h"
#include "timeslice/core/shape_context.h"
#include "timeslice/core/superpixels.h"
#include "timeslice/core/translets.h"

namespace timeslice::core {

/// \brief Solver presets.
enum class Preset {
	/// The seed paper's chapter 4 (edglets, superpixels, shape contexts,
	/// auction matching, RANSAC translets, merging, diffusion), with the
	/// departures README lists under "Where perceptual goes beyond the
	/// paper": coarse to fine, flank colours, photometric verification and
	/// refinement, motion that leaves the frame, diffusion once.
	Perceptual,
	Hybrid, ///< Perceptual fused with dense flow, then variational refinement.
	Flow, ///< OpenCV DIS optical flow: baseline and fallback.
};

/// The preset used when none is named.
inline constexpr Preset kDefaultPreset = Preset::Hybrid;

std::string_view presetName(Preset preset);
Result<Preset> parsePreset(std::string_view name);

/// \brief Everything the correspondence solver can be told.
struct SolverOptions {
	Preset preset = kDefaultPreset;
	EdgletOptions edglets;
	SegmentationOptions segmentation;
	ShapeContextOptions shapeContext;
	FlankOptions flanks; ///< Read only where matching.colourWeight > 0.
	MatchingOptions matching;
	TransletOptions translets;
	DiffusionOptions diffusion;
	/// Outer iterations of match -> translets -> merge -> field (ch. 4.2),
	/// at the full size.
	int outerIterations = 2;
	/// Coarse to fine: the pair is first solved on this many pyramid levels
	/// (each half the size of the next, none smaller than 2 * pyramidMinSize
	/// on its shorter side is split again), coarseIterations rounds each;
	/// each level's field seeds the next level's first matching round.
	int pyramidLevels = 4;
	int pyramidMinSize = 48;
	int coarseIterations = 2;
	/// Matching search radius (pixels) on a level seeded by a coarser one.
	float pyramidSearchRadius = 16.0f;
	/// From the second round on, each edglet is looked for around where its
	/// segment's translet takes it. Under an invalid translet it is looked
	/// for around its own position (false), or around where the round
	/// before predicted it (true: the coarser level's field or the user's
	/// correction in the first round, which the shrinking search radius
	/// would otherwise no longer reach).
	bool invalidTransletKeepsPrediction = false;
	/// Photometric verification: each segment takes whichever of its own,
	/// its neighbours' and the identity transform best explains its pixels
	/// (mean grey difference, truncated at photometricTruncation grey levels,
	/// sampled every photometricStride pixels, over the samples the
	/// transform keeps inside the other image); another transform must be
	/// better by photometricMargin to replace the segment's own.
	bool photometricCheck = true;
	int photometricStride = 2;
	float photometricTruncation = 30.0f;
	float photometricMargin = 0.5f;
	/// A segment with no valid transform of its own adopts a neighbour's
	/// only below this mean grey difference (else diffusion fills it).
	float photometricAdopt = 6.0f;
	/// Photometric refinement, at the full size: after the verification each
	/// segment's affine transform is refined by up to this many
	/// Gauss-Newton steps on its own pixels (grey difference, Huber weights
	/// beyond photometricHuber grey levels), kept where it lowers the
	/// verification's cost; 0 = off.
	int photometricRefinement = 5;
	float photometricHuber = 10.0f;
	/// Forward-backward consistency tolerance for the validity mask, pixels.
	float consistencyTolerance = 1.5f;
	/// Hybrid: per-pixel fusion of the perceptual field with OpenCV DIS by
	/// photometric cost (colour difference after warping, box window of
	/// radius fusionRadius); DIS must be better by fusionMargin to win.
	/// The cost adds fusionConsistencyWeight times the forward-backward
	/// error (pixels, capped at fusionConsistencyCap).
	int fusionRadius = 3;
	float fusionMargin = 0.0f;
	float fusionConsistencyWeight = 4.0f;
	float fusionConsistencyCap = 10.0f;
	/// Within this many pixels of the image border the fused field is the
	/// dense flow's, whatever the costs say. There both costs are cut by
	/// the border: the way back of motion toward it leaves the image (the
	/// consistency term is capped for both fields) and the photometric
	/// window sees replicated border pixels. On the three Vimeo-90K views
	/// where hybrid lost most against DIS through the same renderer
	/// (camera motion of 15-20 pixels, 44-56 dB), all of the loss lay
	/// within 8 pixels of the border; on one of them the costs chose the
	/// perceptual field at 61% of the pixels within 16 of the border
	/// against 21% inside. 12 scored best of 8, 12, 16, 24 and 32.
	int fusionBorder = 12;
	/// Dense flow takes part only if at least this fraction of its pixels
	/// is consistent both ways (0 = always). Off by default: the per-pixel
	/// cost already charges inconsistent dense flow. The gate at 0.1 left
	/// DIS out on some temple-ring views at k+-2, which then measured
	/// 20.52 dB against 20.84 with fusion; no other set changed.
	float fusionMinConsistentFraction = 0.0f;
	/// Hybrid: variational refinement (OpenCV VariationalRefinement).
	int refinementIterations = 5;
	float refinementAlpha = 20.0f;
	float refinementDelta = 5.0f;
	float refinementGamma = 10.0f;

	/// Options of a preset with documented defaults.
	static SolverOptions forPreset(Preset preset);
	/// \brief Checks every stage's options and the solver's own without
	/// changing any: the worst of their validities, the message naming each
	/// stage and field that is wrong (or adjusted).
	Validation validate() const;
};

/// \brief Sets one option by its dotted name, as in
/// "matching.occlusionCost=0.4" or "translets.model=similarity".
/// \retval ErrorCode::InvalidArgument Unknown name or unparsable value; the
///         message lists what was expected.
Result<void> setSolverOption(SolverOptions &options, std::string_view assignment);

/// \brief Every settable option as "name = value" lines, for --help and logs.
std::string describeSolverOptions(const SolverOptions &options);

/// \brief Dense correspondence in both directions.
struct FieldPair {
	cv::Mat flowAToB; ///< CV_32FC2 on A's grid: A(p) ~ B(p + d(p)).
	cv::Mat flowBToA; ///< CV_32FC2 on B's grid.
	cv::Mat validA; ///< CV_8U on A's grid: 255 where consistent, 0 occluded / unsure.
	cv::Mat validB; ///< CV_8U on B's grid.
};

/// \brief Statistics of one solve, for logs and benchmarks.
struct SolveStats {
	int edgletsA = 0, edgletsB = 0;
	int segmentsA = 0, segmentsB = 0;
	int matchedAToB = 0, matchedBToA = 0;
	int transletsAToB = 0, transletsBToA = 0;
};

/// \brief Progress callback: stage name and fraction done in [0, 1].
/// Returning false cancels the solve (ErrorCode::Cancelled).
using ProgressCallback = std::function<bool(std::string_view stage, double fraction)>;

/// \brief The perceptual correspondence solver (seed paper ch. 4).
class CorrespondenceSolver
{
public:
	/// \retval ErrorCode::InvalidArgument The options do not validate.
	static Result<std::unique_ptr<CorrespondenceSolver>> create(const SolverOptions &options);

	/// \brief Solves the fields between \p a and \p b (CV_8UC3, same size).
	/// Uniform or identical images give a zero field.
	/// \context Deterministic for given inputs and options, whatever the thread count.
	Result<FieldPair> solve(const cv::Mat &a, const cv::Mat &b,
	                        const Constraints &constraints = {},
	                        const ProgressCallback &progress = {},
	                        SolveStats *stats = nullptr) const;

	const SolverOptions &options() const { return options_; }

private:
	explicit CorrespondenceSolver(const SolverOptions &options) : options_(options) {}
	SolverOptions options_;
};

} // namespace timeslice::core
