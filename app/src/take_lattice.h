// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// What the lattice commands share: a take opened with its alignment, its
// lattice, its field cache and the solver bound to them.
#pragma once

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli_common.h"
#include "timeslice/core/field_cache.h"
#include "timeslice/core/lattice.h"
#include "timeslice/core/lattice_fields.h"
#include "timeslice/core/take.h"

namespace timeslice::app {

/// Options of every command that works on a take's lattice.
struct LatticeArgs {
	std::filesystem::path take;
	std::vector<std::string> exclude;
	double timeScale = 0;
	std::string preset { core::presetName(core::kDefaultPreset) };
	std::vector<std::string> opt; ///< name=value solver options.
};

/// Adds the take argument, --exclude, --time-scale, and (when \p solver)
/// --preset and --opt to \p cmd.
void addLatticeOptions(CLI::App &cmd, LatticeArgs &args, bool solver = true);

/// A take with its lattice and fields. Held by pointer: the lattice refers
/// to the reader and the fields to both.
struct TakeLattice {
	std::unique_ptr<core::TakeReader> take;
	core::TakeAlignment alignment;
	std::unique_ptr<core::Lattice> lattice;
	std::unique_ptr<core::LatticeFields> fields;
};

/// Opens \p args.take, loads its alignment, builds its lattice (leaving out
/// \p extraExclude too), and binds its field cache and solver.
core::Result<std::unique_ptr<TakeLattice>>
openTakeLattice(const LatticeArgs &args, const std::vector<std::string> &extraExclude = {});

/// Builds another lattice of the same take (e.g. with one more camera left
/// out) sharing the take, its alignment and its cache.
core::Result<std::unique_ptr<TakeLattice>> relattice(const TakeLattice &base,
                                                     const LatticeArgs &args,
                                                     const std::vector<std::string> &exclude);

/// A progress line on stderr for a solve: pairs done, pairs/s, ETA.
class SolveProgressLine
{
public:
	explicit SolveProgressLine(bool quiet, std::string prefix = "solve")
	    : quiet_(quiet), prefix_(std::move(prefix))
	{}
	/// Prints (rewriting the line on a terminal) and returns true, or false
	/// once interrupted (SIGINT seen).
	bool operator()(const core::SolveProgress &progress);
	/// Ends the line.
	void finish();

private:
	bool quiet_;
	std::string prefix_;
	bool printed_ = false;
	double lastPrint_ = -1;
};

/// Installs a SIGINT/SIGTERM handler that only sets a flag (interrupted()),
/// so long work stops cleanly after what is in flight.
void catchInterrupts();
bool interrupted();

/// "1m07s", "3.2s".
std::string formatDuration(double seconds);

} // namespace timeslice::app
