// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "take_lattice.h"

#include <atomic>
#include <cmath>
#include <csignal>

#include <unistd.h>

namespace timeslice::app {

namespace {

std::atomic<bool> gInterrupted { false };

void onSignal(int)
{
	gInterrupted.store(true);
}

} // namespace

void catchInterrupts()
{
	std::signal(SIGINT, onSignal);
	std::signal(SIGTERM, onSignal);
}

bool interrupted()
{
	return gInterrupted.load();
}

std::string formatDuration(double seconds)
{
	char text[32];
	if (!std::isfinite(seconds) || seconds < 0)
		return "?";
	if (seconds < 60)
		std::snprintf(text, sizeof(text), "%.1fs", seconds);
	else if (seconds < 3600)
		std::snprintf(text, sizeof(text), "%dm%02ds", static_cast<int>(seconds) / 60,
		              static_cast<int>(seconds) % 60);
	else
		std::snprintf(text, sizeof(text), "%dh%02dm", static_cast<int>(seconds) / 3600,
		              static_cast<int>(seconds) / 60 % 60);
	return text;
}

void addLatticeOptions(CLI::App &cmd, LatticeArgs &args, bool solver)
{
	cmd.add_option("take", args.take, "Take folder (recorded, or made by timeslice import)")
	        ->required();
	cmd.add_option("--exclude", args.exclude,
	               "Leave camera CAM out of the lattice (repeatable), e.g. a camera that "
	               "failed or was badly placed");
	cmd.add_option("--time-scale", args.timeScale,
	               "Rig units per second in the triangulation (0: one frame interval spans "
	               "one camera step)")
	        ->check(CLI::NonNegativeNumber)
	        ->capture_default_str();
	if (!solver)
		return;
	cmd.add_option("--preset", args.preset,
	               "Correspondence solver preset: perceptual, hybrid or flow (fields are "
	               "cached per preset and options)")
	        ->check(CLI::IsMember({ "perceptual", "hybrid", "flow" }))
	        ->capture_default_str();
	cmd.add_option("--opt", args.opt,
	               "Override one solver option, name=value (repeatable); `timeslice "
	               "options` lists them");
}

core::Result<std::unique_ptr<TakeLattice>>
relattice(const TakeLattice &base, const LatticeArgs &args, const std::vector<std::string> &exclude)
{
	auto out = std::make_unique<TakeLattice>();
	core::LatticeOptions options;
	options.exclude = args.exclude;
	options.exclude.insert(options.exclude.end(), exclude.begin(), exclude.end());
	options.timeScale = args.timeScale;
	auto lattice = core::Lattice::build(*base.take, base.alignment, options);
	if (!lattice)
		return std::unexpected(lattice.error());
	out->alignment = base.alignment;
	out->lattice = std::make_unique<core::Lattice>(std::move(*lattice));
	auto solverOpts = solverOptions(args.preset, args.opt);
	if (!solverOpts)
		return std::unexpected(solverOpts.error());
	auto fields = core::LatticeFields::create(*base.take, *out->lattice, base.fields->cache(),
	                                          *solverOpts);
	if (!fields)
		return std::unexpected(fields.error());
	out->fields = std::make_unique<core::LatticeFields>(std::move(*fields));
	return out;
}

core::Result<std::unique_ptr<TakeLattice>>
openTakeLattice(const LatticeArgs &args, const std::vector<std::string> &extraExclude)
{
	auto out = std::make_unique<TakeLattice>();
	auto take = core::TakeReader::open(args.take);
	if (!take)
		return std::unexpected(take.error());
	out->take = std::make_unique<core::TakeReader>(std::move(*take));
	auto alignment = core::loadAlignment(*out->take, args.take);
	if (!alignment)
		return std::unexpected(alignment.error());
	out->alignment = std::move(*alignment);
	core::LatticeOptions options;
	options.exclude = args.exclude;
	options.exclude.insert(options.exclude.end(), extraExclude.begin(), extraExclude.end());
	options.timeScale = args.timeScale;
	auto lattice = core::Lattice::build(*out->take, out->alignment, options);
	if (!lattice)
		return std::unexpected(lattice.error());
	out->lattice = std::make_unique<core::Lattice>(std::move(*lattice));
	auto solverOpts = solverOptions(args.preset, args.opt);
	if (!solverOpts)
		return std::unexpected(solverOpts.error());
	auto cache = core::FieldCache::open(core::fieldCachePath(args.take));
	if (!cache)
		return std::unexpected(cache.error());
	auto fields = core::LatticeFields::create(*out->take, *out->lattice, std::move(*cache),
	                                          *solverOpts);
	if (!fields)
		return std::unexpected(fields.error());
	out->fields = std::make_unique<core::LatticeFields>(std::move(*fields));
	return out;
}

bool SolveProgressLine::operator()(const core::SolveProgress &p)
{
	if (interrupted())
		return false;
	if (quiet_)
		return true;
	const bool last = p.done == p.total;
	if (!last && p.elapsedS - lastPrint_ < 0.25)
		return true;
	lastPrint_ = p.elapsedS;
	const double rate = p.elapsedS > 0 ? p.solved / p.elapsedS : 0;
	const double eta = rate > 0 ? (p.total - p.done) / rate : -1;
	const bool tty = ::isatty(STDERR_FILENO);
	std::fprintf(
	        stderr, "%s%s: %zu/%zu pairs (%.0f%%), %zu solved here, %.2f pairs/s, ETA %s%s",
	        tty ? "\r" : "", prefix_.c_str(), p.done, p.total,
	        p.total ? 100.0 * p.done / p.total : 100.0, p.solved, rate,
	        eta < 0 ? (last ? "0s" : "?") : formatDuration(eta).c_str(), tty ? "   " : "\n");
	std::fflush(stderr);
	printed_ = tty;
	return true;
}

void SolveProgressLine::finish()
{
	if (printed_)
		std::fputc('\n', stderr);
	printed_ = false;
}

} // namespace timeslice::app
