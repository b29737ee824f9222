// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/solver.h"

#include <string>

#include "solver_internal.h"
#include "timeslice/core/image_io.h"

namespace timeslice::core {

std::string_view presetName(Preset preset)
{
	switch (preset) {
	case Preset::Perceptual:
		return "perceptual";
	case Preset::Hybrid:
		return "hybrid";
	case Preset::Flow:
		return "flow";
	}
	return "unknown";
}

Result<Preset> parsePreset(std::string_view name)
{
	for (Preset p : { Preset::Perceptual, Preset::Hybrid, Preset::Flow })
		if (presetName(p) == name)
			return p;
	return makeError(ErrorCode::InvalidArgument,
	                 "unknown preset '" + std::string(name) +
	                         "' (choose perceptual, hybrid or flow)");
}

SolverOptions SolverOptions::forPreset(Preset preset)
{
	SolverOptions options;
	options.preset = preset;
	return options;
}

namespace {

void merge(Validation &into, Validation part, const char *what)
{
	if (part.validity == Validity::Valid)
		return;
	if (part.validity == Validity::Invalid || into.validity == Validity::Valid)
		into.validity = part.validity;
	into.message += std::string(what) + ": " + part.message + " ";
}

} // namespace

Validation SolverOptions::validate() const
{
	Validation v;
	merge(v, edglets.validate(), "edglets");
	merge(v, segmentation.validate(), "segmentation");
	merge(v, shapeContext.validate(), "shapeContext");
	merge(v, flanks.validate(), "flanks");
	merge(v, matching.validate(), "matching");
	merge(v, translets.validate(), "translets");
	merge(v, diffusion.validate(), "diffusion");
	Validation own;
	if (pyramidLevels < 1 || pyramidLevels > 6 || pyramidMinSize < 16 || coarseIterations < 1 ||
	    coarseIterations > 10 || !(pyramidSearchRadius > 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "pyramidLevels must be in [1, 6], pyramidMinSize >= 16, "
		               "coarseIterations in [1, 10], pyramidSearchRadius > 0; ";
	}
	if (outerIterations < 1 || outerIterations > 10) {
		own.validity = Validity::Invalid;
		own.message += "outerIterations must be in [1, 10]; ";
	}
	if (photometricStride < 1 || photometricStride > 16 || !(photometricTruncation > 0.0f) ||
	    !(photometricMargin >= 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "photometricStride must be in [1, 16], photometricTruncation > 0, "
		               "photometricMargin >= 0; ";
	}
	if (!(photometricAdopt >= 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "photometricAdopt must be >= 0; ";
	}
	if (photometricRefinement < 0 || photometricRefinement > 100 ||
	    !(photometricHuber > 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "photometricRefinement must be in [0, 100], photometricHuber > 0; ";
	}
	if (fusionRadius < 0 || fusionRadius > 32 || !std::isfinite(fusionMargin) ||
	    !(fusionConsistencyWeight >= 0.0f) || !(fusionConsistencyCap > 0.0f) ||
	    fusionBorder < 0 || fusionBorder > 256 ||
	    !(fusionMinConsistentFraction >= 0.0f && fusionMinConsistentFraction <= 1.0f)) {
		own.validity = Validity::Invalid;
		own.message += "fusionRadius must be in [0, 32], fusionMargin finite, "
		               "fusionConsistencyWeight >= 0, fusionConsistencyCap > 0, "
		               "fusionBorder in [0, 256], fusionMinConsistentFraction in [0, 1]; ";
	}
	if (!(consistencyTolerance > 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "consistencyTolerance must be > 0; ";
	}
	if (refinementIterations < 0 || !(refinementAlpha >= 0.0f) || !(refinementDelta >= 0.0f) ||
	    !(refinementGamma >= 0.0f)) {
		own.validity = Validity::Invalid;
		own.message += "refinement parameters must be >= 0; ";
	}
	merge(v, own, "solver");
	return v;
}

Result<std::unique_ptr<CorrespondenceSolver>>
CorrespondenceSolver::create(const SolverOptions &options)
{
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument,
		                 "invalid solver options: " + v.message);
	return std::unique_ptr<CorrespondenceSolver>(new CorrespondenceSolver(options));
}

using namespace solver_detail;

namespace {

/// The hybrid's steps after the perceptual fields in \p out: fusion with
/// DIS per pixel where dense flow is consistent enough to be trusted, then
/// the variational refinement of both fields. False when \p progress
/// cancelled.
bool fuseAndRefine(const cv::Mat &a, const cv::Mat &b, const cv::Mat &greyA, const cv::Mat &greyB,
                   const SolverOptions &options, const ProgressCallback &progress, FieldPair &out)
{
	if (!report(progress, "fusion with dense flow", 0.85))
		return false;
	cv::Mat denseAB, denseBA;
	both([&] { denseAB = disFlow(greyA, greyB); }, [&] { denseBA = disFlow(greyB, greyA); });
	// Where dense flow is consistent almost nowhere (wide baselines), its
	// per-pixel wins are coincidences of colour: it is not used at all.
	const cv::Mat denseErrorAB = consistencyError(denseAB, denseBA);
	const double denseConsistent =
	        cv::countNonZero(denseErrorAB < options.consistencyTolerance) /
	        static_cast<double>(a.total());
	if (denseConsistent >= options.fusionMinConsistentFraction) {
		const cv::Mat denseErrorBA = consistencyError(denseBA, denseAB);
		const cv::Mat perceptualErrorAB = consistencyError(out.flowAToB, out.flowBToA);
		const cv::Mat perceptualErrorBA = consistencyError(out.flowBToA, out.flowAToB);
		cv::Mat fusedAB, fusedBA;
		both(
		        [&] {
			        fusedAB = fuse(a, b, out.flowAToB, perceptualErrorAB, denseAB,
			                       denseErrorAB, options);
		        },
		        [&] {
			        fusedBA = fuse(b, a, out.flowBToA, perceptualErrorBA, denseBA,
			                       denseErrorBA, options);
		        });
		out.flowAToB = std::move(fusedAB);
		out.flowBToA = std::move(fusedBA);
	}
	if (!report(progress, "variational refinement", 0.9))
		return false;
	both([&] { refine(greyA, greyB, out.flowAToB, options); },
	     [&] { refine(greyB, greyA, out.flowBToA, options); });
	return true;
}

} // namespace

Result<FieldPair> CorrespondenceSolver::solve(const cv::Mat &a, const cv::Mat &b,
                                              const Constraints &constraints,
                                              const ProgressCallback &progress,
                                              SolveStats *stats) const
{
	if (auto ok = checkPair(a, b, "image A", "image B"); !ok)
		return std::unexpected(ok.error());
	if (a.type() != CV_8UC3 || b.type() != CV_8UC3)
		return makeError(ErrorCode::InvalidArgument,
		                 "solver needs 8-bit BGR images (CV_8UC3)");

	SolveStats local;
	SolveStats &st = stats ? *stats : local;
	st = {};
	FieldPair out;

	try {
		if (cv::norm(a, b, cv::NORM_INF) == 0) {
			// Identical images: the exact answer is the zero field.
			out.flowAToB = cv::Mat::zeros(a.size(), CV_32FC2);
			out.flowBToA = cv::Mat::zeros(a.size(), CV_32FC2);
			out.validA = cv::Mat(a.size(), CV_8U, cv::Scalar(255));
			out.validB = out.validA.clone();
			report(progress, "done", 1.0);
			return out;
		}
		const cv::Mat greyA = grey(a), greyB = grey(b);

		if (options_.preset == Preset::Flow) {
			if (!report(progress, "dense flow", 0.0))
				return cancelled();
			out.flowAToB = disFlow(greyA, greyB);
			if (!report(progress, "dense flow", 0.5))
				return cancelled();
			out.flowBToA = disFlow(greyB, greyA);
		} else {
			SuperpixelCache superpixelsA, superpixelsB;
			auto fields =
			        solvePerceptual(a, b, constraints, options_, options_.pyramidLevels,
			                        progress, st, superpixelsA, superpixelsB);
			if (!fields)
				return std::unexpected(fields.error());
			out.flowAToB = std::move(fields->first);
			out.flowBToA = std::move(fields->second);
			if (options_.preset == Preset::Hybrid)
				if (!fuseAndRefine(a, b, greyA, greyB, options_, progress, out))
					return cancelled();
		}
		out.validA = consistency(out.flowAToB, out.flowBToA, options_.consistencyTolerance);
		out.validB = consistency(out.flowBToA, out.flowAToB, options_.consistencyTolerance);
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidData, std::string("solver failed: ") + e.what());
	}
	report(progress, "done", 1.0);
	return out;
}

} // namespace timeslice::core
