// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Named access to every solver option, so the command line (--set) and
// configuration files can reach each one without a flag per field.
#include "timeslice/core/solver.h"

#include <charconv>
#include <cstdio>
#include <string>
#include <variant>
#include <vector>

namespace timeslice::core {

namespace {

using Field = std::variant<int *, unsigned *, float *, double *, bool *, TransformModel *>;

struct Named {
	const char *name;
	Field field;
};

std::vector<Named> fieldsOf(SolverOptions &o)
{
	return {
		{ "outerIterations", &o.outerIterations },
		{ "pyramidLevels", &o.pyramidLevels },
		{ "pyramidMinSize", &o.pyramidMinSize },
		{ "coarseIterations", &o.coarseIterations },
		{ "pyramidSearchRadius", &o.pyramidSearchRadius },
		{ "invalidTransletKeepsPrediction", &o.invalidTransletKeepsPrediction },
		{ "consistencyTolerance", &o.consistencyTolerance },
		{ "photometricCheck", &o.photometricCheck },
		{ "photometricStride", &o.photometricStride },
		{ "photometricTruncation", &o.photometricTruncation },
		{ "photometricMargin", &o.photometricMargin },
		{ "photometricAdopt", &o.photometricAdopt },
		{ "photometricRefinement", &o.photometricRefinement },
		{ "photometricHuber", &o.photometricHuber },
		{ "fusionRadius", &o.fusionRadius },
		{ "fusionMargin", &o.fusionMargin },
		{ "fusionConsistencyWeight", &o.fusionConsistencyWeight },
		{ "fusionConsistencyCap", &o.fusionConsistencyCap },
		{ "fusionBorder", &o.fusionBorder },
		{ "fusionMinConsistentFraction", &o.fusionMinConsistentFraction },
		{ "refinementIterations", &o.refinementIterations },
		{ "refinementAlpha", &o.refinementAlpha },
		{ "refinementDelta", &o.refinementDelta },
		{ "refinementGamma", &o.refinementGamma },
		{ "edglets.sigma", &o.edglets.sigma },
		{ "edglets.orientations", &o.edglets.orientations },
		{ "edglets.paletteSize", &o.edglets.paletteSize },
		{ "edglets.groundDistanceScale", &o.edglets.groundDistanceScale },
		{ "edglets.minEdglets", &o.edglets.minEdglets },
		{ "edglets.maxEdglets", &o.edglets.maxEdglets },
		{ "edglets.targetEdglets", &o.edglets.targetEdglets },
		{ "edglets.minStrength", &o.edglets.minStrength },
		{ "edglets.candidateGradient", &o.edglets.candidateGradient },
		{ "edglets.seed", &o.edglets.seed },
		{ "segmentation.sigma", &o.segmentation.sigma },
		{ "segmentation.k", &o.segmentation.k },
		{ "segmentation.minSize", &o.segmentation.minSize },
		{ "segmentation.maxWorkingSize", &o.segmentation.maxWorkingSize },
		{ "segmentation.minEdgletsPerSegment", &o.segmentation.minEdgletsPerSegment },
		{ "shapeContext.radialBins", &o.shapeContext.radialBins },
		{ "shapeContext.angularBins", &o.shapeContext.angularBins },
		{ "shapeContext.innerRadius", &o.shapeContext.innerRadius },
		{ "shapeContext.outerRadius", &o.shapeContext.outerRadius },
		{ "shapeContext.oriented", &o.shapeContext.oriented },
		{ "shapeContext.weightByStrength", &o.shapeContext.weightByStrength },
		{ "flanks.offset", &o.flanks.offset },
		{ "flanks.sigma", &o.flanks.sigma },
		{ "matching.a", &o.matching.a },
		{ "matching.b", &o.matching.b },
		{ "matching.searchRadius", &o.matching.searchRadius },
		{ "matching.radiusDecay", &o.matching.radiusDecay },
		{ "matching.minSearchRadius", &o.matching.minSearchRadius },
		{ "matching.maxCandidates", &o.matching.maxCandidates },
		{ "matching.occlusionCost", &o.matching.occlusionCost },
		{ "matching.occlusionDecay", &o.matching.occlusionDecay },
		{ "matching.chiSquare", &o.matching.chiSquare },
		{ "matching.orientationWeight", &o.matching.orientationWeight },
		{ "matching.colourWeight", &o.matching.colourWeight },
		{ "translets.model", &o.translets.model },
		{ "translets.ransacThreshold", &o.translets.ransacThreshold },
		{ "translets.ransacIterations", &o.translets.ransacIterations },
		{ "translets.seed", &o.translets.seed },
		{ "translets.minInliers", &o.translets.minInliers },
		{ "translets.minInlierRatio", &o.translets.minInlierRatio },
		{ "translets.maxScaleChange", &o.translets.maxScaleChange },
		{ "translets.minInlierSpread", &o.translets.minInlierSpread },
		{ "translets.mergeThreshold", &o.translets.mergeThreshold },
		{ "translets.mergeThresholdDecay", &o.translets.mergeThresholdDecay },
		{ "translets.mergeThresholdMin", &o.translets.mergeThresholdMin },
		{ "translets.mergeMinInlierRatio", &o.translets.mergeMinInlierRatio },
		{ "diffusion.iterations", &o.diffusion.iterations },
		{ "diffusion.timeStep", &o.diffusion.timeStep },
		{ "diffusion.kappaField", &o.diffusion.kappaField },
		{ "diffusion.kappaImage", &o.diffusion.kappaImage },
		{ "diffusion.levels", &o.diffusion.levels },
	};
}

const char *modelName(TransformModel m)
{
	switch (m) {
	case TransformModel::Similarity:
		return "similarity";
	case TransformModel::Affine:
		return "affine";
	case TransformModel::Perspective:
		return "perspective";
	}
	return "?";
}

template <typename T> bool parseNumber(std::string_view text, T &out)
{
	const char *end = text.data() + text.size();
	auto [ptr, ec] = std::from_chars(text.data(), end, out);
	return ec == std::errc() && ptr == end;
}

bool parse(std::string_view text, Field field)
{
	return std::visit(
	        [&](auto *p) -> bool {
		        using T = std::remove_pointer_t<decltype(p)>;
		        if constexpr (std::is_same_v<T, bool>) {
			        if (text == "true" || text == "1" || text == "on")
				        *p = true;
			        else if (text == "false" || text == "0" || text == "off")
				        *p = false;
			        else
				        return false;
			        return true;
		        } else if constexpr (std::is_same_v<T, TransformModel>) {
			        for (TransformModel m :
			             { TransformModel::Similarity, TransformModel::Affine,
			               TransformModel::Perspective })
				        if (text == modelName(m)) {
					        *p = m;
					        return true;
				        }
			        return false;
		        } else {
			        return parseNumber(text, *p);
		        }
	        },
	        field);
}

std::string format(Field field)
{
	return std::visit(
	        [](auto *p) -> std::string {
		        using T = std::remove_pointer_t<decltype(p)>;
		        if constexpr (std::is_same_v<T, bool>)
			        return *p ? "true" : "false";
		        else if constexpr (std::is_same_v<T, TransformModel>)
			        return modelName(*p);
		        else if constexpr (std::is_floating_point_v<T>) {
			        char buf[32];
			        std::snprintf(buf, sizeof(buf), "%g", static_cast<double>(*p));
			        return buf;
		        } else
			        return std::to_string(*p);
	        },
	        field);
}

} // namespace

Result<void> setSolverOption(SolverOptions &options, std::string_view assignment)
{
	const size_t eq = assignment.find('=');
	if (eq == std::string_view::npos)
		return makeError(ErrorCode::InvalidArgument,
		                 "option '" + std::string(assignment) +
		                         "' is not of the form name=value");
	const std::string_view name = assignment.substr(0, eq);
	const std::string_view value = assignment.substr(eq + 1);
	for (const Named &n : fieldsOf(options))
		if (name == n.name) {
			if (!parse(value, n.field))
				return makeError(ErrorCode::InvalidArgument,
				                 "option " + std::string(name) + ": cannot use '" +
				                         std::string(value) + "' (current value " +
				                         format(n.field) + ")");
			return {};
		}
	return makeError(ErrorCode::InvalidArgument, "unknown solver option '" + std::string(name) +
	                                                     "'; the options are:\n" +
	                                                     describeSolverOptions(options));
}

std::string describeSolverOptions(const SolverOptions &options)
{
	SolverOptions copy = options;
	std::string out;
	for (const Named &n : fieldsOf(copy))
		out += std::string("  ") + n.name + " = " + format(n.field) + "\n";
	return out;
}

} // namespace timeslice::core
