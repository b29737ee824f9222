// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "cli_common.h"

#include <cstdio>

#include "timeslice/core/image_io.h"

namespace timeslice::app {

void addSolveOptions(CLI::App &cmd, SolveArgs &args)
{
	cmd.add_option("--preset", args.preset,
	               "Correspondence solver: 'perceptual' (the paper's chapter 4, with the "
	               "departures README lists), 'hybrid' (perceptual fused per pixel with "
	               "DIS and refined by a dense variational step) or 'flow' (OpenCV DIS "
	               "optical flow, the baseline)")
	        ->check(CLI::IsMember({ "perceptual", "hybrid", "flow" }))
	        ->capture_default_str();
	cmd.add_option("--constraints", args.constraints,
	               "YAML file of user corrections: corresponding regions of A and B that "
	               "restrict the edglet matches")
	        ->check(CLI::ExistingFile);
	cmd.add_option("--opt", args.set,
	               "Override one solver option, name=value (repeatable), e.g. --opt "
	               "matching.occlusionCost=0.4; `timeslice options` lists every option and its "
	               "default");
	cmd.add_option("--threads", args.threads,
	               "Worker threads (0 = all cores); output is the "
	               "same for any count")
	        ->check(CLI::Range(0, 256))
	        ->capture_default_str();
	cmd.add_flag("-q,--quiet", args.quiet, "No progress on stderr");
}

void applyThreads(int threads)
{
	cv::setNumThreads(threads > 0 ? threads : -1);
}

core::Result<core::SolverOptions> solverOptions(std::string_view preset,
                                                const std::vector<std::string> &set)
{
	auto p = core::parsePreset(preset);
	if (!p)
		return std::unexpected(p.error());
	core::SolverOptions options = core::SolverOptions::forPreset(*p);
	for (const std::string &assignment : set) {
		if (assignment == "help")
			return core::makeError(core::ErrorCode::InvalidArgument,
			                       "solver options of preset " + std::string(preset) +
			                               ":\n" +
			                               core::describeSolverOptions(options));
		if (auto ok = core::setSolverOption(options, assignment); !ok)
			return std::unexpected(ok.error());
	}
	return options;
}

core::Result<SolverSetup> makeSolver(const SolveArgs &args)
{
	auto options = solverOptions(args.preset, args.set);
	if (!options)
		return std::unexpected(options.error());
	SolverSetup setup;
	auto solver = core::CorrespondenceSolver::create(*options);
	if (!solver)
		return std::unexpected(solver.error());
	setup.solver = std::move(*solver);
	if (!args.constraints.empty()) {
		auto constraints = core::readConstraints(args.constraints);
		if (!constraints)
			return std::unexpected(constraints.error());
		setup.constraints = std::move(*constraints);
	}
	return setup;
}

core::Result<std::pair<cv::Mat, cv::Mat>> readPair(const std::filesystem::path &a,
                                                   const std::filesystem::path &b)
{
	auto imageA = core::readImage(a);
	if (!imageA)
		return std::unexpected(imageA.error());
	auto imageB = core::readImage(b);
	if (!imageB)
		return std::unexpected(imageB.error());
	if (auto ok = core::checkPair(*imageA, *imageB, a.string(), b.string()); !ok)
		return std::unexpected(ok.error());
	return std::make_pair(std::move(*imageA), std::move(*imageB));
}

core::Result<SolvedPair> solvePair(const std::filesystem::path &a, const std::filesystem::path &b,
                                   const SolveArgs &args, const std::string &progressPrefix)
{
	applyThreads(args.threads);
	auto setup = makeSolver(args);
	if (!setup)
		return std::unexpected(setup.error());
	auto images = readPair(a, b);
	if (!images)
		return std::unexpected(images.error());
	SolvedPair out;
	out.a = std::move(images->first);
	out.b = std::move(images->second);
	auto fields = setup->solver->solve(out.a, out.b, setup->constraints,
	                                   stderrProgress(args.quiet, progressPrefix), &out.stats);
	if (!fields)
		return std::unexpected(fields.error());
	out.fields = std::move(*fields);
	return out;
}

core::ProgressCallback stderrProgress(bool quiet, std::string prefix)
{
	if (quiet)
		return {};
	return [prefix](std::string_view stage, double fraction) {
		std::fprintf(stderr, "%s%-34.*s %3d%%\n", prefix.c_str(),
		             static_cast<int>(stage.size()), stage.data(),
		             static_cast<int>(fraction * 100.0 + 0.5));
		return true;
	};
}

int fail(const core::Error &error)
{
	return fail(error.message);
}

int fail(const std::string &message)
{
	std::fprintf(stderr, "timeslice: error: %s\n", message.c_str());
	return 1;
}

std::string join(const std::vector<std::string> &items)
{
	std::string out;
	for (const std::string &item : items)
		out += (out.empty() ? "" : ", ") + item;
	return out;
}

} // namespace timeslice::app
