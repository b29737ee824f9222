// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Pieces shared by the timeslice subcommands.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include "timeslice/core/result.h"
#include "timeslice/core/solver.h"

namespace timeslice::app {

/// Options every solving subcommand accepts.
struct SolveArgs {
	std::string preset { core::presetName(core::kDefaultPreset) };
	std::filesystem::path constraints;
	std::vector<std::string> set; ///< name=value solver options.
	int threads = 0;
	bool quiet = false;
};

/// Solver options of \p preset with each name=value of \p set applied.
core::Result<core::SolverOptions> solverOptions(std::string_view preset,
                                                const std::vector<std::string> &set);

/// Adds --preset, --constraints, --threads, --quiet to \p cmd.
void addSolveOptions(CLI::App &cmd, SolveArgs &args);

/// Applies --threads (0 = all cores) to OpenCV's pool.
void applyThreads(int threads);

/// Solver for the chosen preset, constraints read from --constraints.
struct SolverSetup {
	std::unique_ptr<core::CorrespondenceSolver> solver;
	core::Constraints constraints;
};
core::Result<SolverSetup> makeSolver(const SolveArgs &args);

/// Reads two images and checks they can be paired (errors name the files).
core::Result<std::pair<cv::Mat, cv::Mat>> readPair(const std::filesystem::path &a,
                                                   const std::filesystem::path &b);

/// Two images read and checked, and the fields solved between them.
struct SolvedPair {
	cv::Mat a, b;
	core::FieldPair fields;
	core::SolveStats stats;
};

/// Applies --threads, builds the solver, reads \p a and \p b and solves
/// them, with progress on stderr prefixed by \p progressPrefix.
core::Result<SolvedPair> solvePair(const std::filesystem::path &a, const std::filesystem::path &b,
                                   const SolveArgs &args, const std::string &progressPrefix = {});

/// A progress callback printing "stage ... NN%" on stderr (nothing when quiet).
core::ProgressCallback stderrProgress(bool quiet, std::string prefix = {});

/// The items separated by ", " (for help texts and error messages).
std::string join(const std::vector<std::string> &items);

/// Prints "timeslice: error: message" on stderr and returns exit code 1.
int fail(const core::Error &error);
int fail(const std::string &message);

} // namespace timeslice::app
