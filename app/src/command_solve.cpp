// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice solve TAKE: solves every field the take's lattice needs into
// the take's field cache, resumably and shareably.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "take_lattice.h"
#include "timeslice/core/solver.h"

namespace timeslice::app {

namespace {

using json = nlohmann::json;

struct SolveCommandArgs {
	LatticeArgs lattice;
	int jobs = 1;
	bool dryRun = false;
	bool status = false;
	bool json = false;
	bool quiet = false;
	std::string shard;
};

/// "I/N" (1-based) as (index, count).
core::Result<std::pair<std::size_t, std::size_t>> parseShard(const std::string &text)
{
	std::size_t i = 0, n = 0;
	char slash = 0;
	char rest = 0;
	if (std::sscanf(text.c_str(), "%zu%c%zu%c", &i, &slash, &n, &rest) != 3 || slash != '/' ||
	    n == 0 || i == 0 || i > n)
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "--shard " + text +
		                               ": give I/N with 1 <= I <= N, e.g. --shard 2/4");
	return std::pair { i - 1, n };
}

/// Seconds per megapixel: from the cache's record, or measured now on one
/// pair (not stored: a dry run changes nothing).
core::Result<std::pair<double, std::string>> solveRate(const TakeLattice &tl,
                                                       const std::vector<core::NodePair> &pairs,
                                                       const std::string &preset)
{
	const auto cacheDir = tl.fields->cache().dir();
	if (auto rate = core::loadSolveRate(cacheDir, preset))
		return std::pair { rate->secondsPerMegapixel,
			           "measured on " + std::to_string(rate->pairs) +
			                   " pairs of this take's earlier solves" };
	if (pairs.empty())
		return std::pair { 0.0, std::string("nothing to measure") };
	auto a = tl.fields->image(pairs.front().first);
	if (!a)
		return std::unexpected(a.error());
	auto b = tl.fields->image(pairs.front().second);
	if (!b)
		return std::unexpected(b.error());
	auto solver = core::CorrespondenceSolver::create(tl.fields->options());
	if (!solver)
		return std::unexpected(solver.error());
	const auto start = std::chrono::steady_clock::now();
	auto solved = (*solver)->solve(*a, *b);
	if (!solved)
		return std::unexpected(solved.error());
	const double seconds =
	        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
	return std::pair { seconds / (a->total() * 1e-6),
		           std::string("measured now on one pair (" +
		                       tl.fields->describe(pairs.front()) + ")") };
}

int runSolve(const SolveCommandArgs &args)
{
	std::optional<std::pair<std::size_t, std::size_t>> shard;
	if (!args.shard.empty()) {
		auto parsed = parseShard(args.shard);
		if (!parsed)
			return fail(parsed.error());
		shard = *parsed;
	}
	auto tl = openTakeLattice(args.lattice);
	if (!tl)
		return fail(tl.error());
	const core::Lattice &lattice = *(*tl)->lattice;
	std::vector<core::NodePair> pairs = lattice.edges();
	const auto &cam0 = (*tl)->take->manifest().cameras[lattice.cameras()[0].takeIndex];
	const double megapixels = cam0.width * static_cast<double>(cam0.height) * 1e-6;
	std::string shardNote;
	if (shard) {
		// Every pair costs its pixels; the share is deterministic.
		const std::vector<double> costs(pairs.size(), megapixels);
		auto share = core::shardPairs(pairs, costs, shard->first, shard->second);
		if (!share)
			return fail(share.error());
		shardNote = " (shard " + args.shard + " of " + std::to_string(pairs.size()) + ")";
		pairs = std::move(*share);
	}

	if (args.status || args.dryRun) {
		auto status = (*tl)->fields->status(pairs);
		if (!status)
			return fail(status.error());
		std::size_t counts[3] = { 0, 0, 0 };
		for (const auto &s : *status)
			++counts[static_cast<int>(s.state)];
		const char *names[] = { "done", "running", "missing" };
		std::vector<core::NodePair> missing;
		for (const auto &s : *status)
			if (s.state != core::EntryState::Done)
				missing.push_back(s.pair);
		double rate = 0;
		std::string rateNote;
		if (args.dryRun) {
			auto r = solveRate(**tl, missing.empty() ? pairs : missing,
			                   args.lattice.preset);
			if (!r)
				return fail(r.error());
			rate = r->first;
			rateNote = r->second;
		}
		const double estimate = rate * megapixels * static_cast<double>(missing.size()) /
		                        std::max(1, args.jobs);
		if (args.json) {
			json list = json::array();
			for (const auto &s : *status)
				list.push_back(
				        json { { "a", s.pair.first },
				               { "b", s.pair.second },
				               { "name", (*tl)->fields->describe(s.pair) },
				               { "key", s.key.hex },
				               { "state", names[static_cast<int>(s.state)] } });
			json out { { "take", args.lattice.take.string() },
				   { "preset", args.lattice.preset },
				   { "pairs", pairs.size() },
				   { "done", counts[0] },
				   { "running", counts[1] },
				   { "missing", counts[2] },
				   { "list", list } };
			if (args.dryRun) {
				out["seconds_per_megapixel"] = rate;
				out["estimated_seconds"] = estimate;
				out["jobs"] = args.jobs;
			}
			std::printf("%s\n", out.dump(2).c_str());
			return 0;
		}
		if (args.dryRun)
			for (const auto &s : *status)
				std::printf("%-8s %s  %s\n", names[static_cast<int>(s.state)],
				            s.key.hex.c_str(),
				            (*tl)->fields->describe(s.pair).c_str());
		std::printf("%s: %zu pairs%s: %zu done, %zu running, %zu missing\n",
		            args.lattice.take.c_str(), pairs.size(), shardNote.c_str(), counts[0],
		            counts[1], counts[2]);
		if (args.dryRun)
			std::printf(
			        "estimated: %zu pairs x %.3f s = %s with --jobs %d, at %.3f s per "
			        "megapixel (%s)\n",
			        missing.size(), rate * megapixels, formatDuration(estimate).c_str(),
			        args.jobs, rate, rateNote.c_str());
		return 0;
	}

	catchInterrupts();
	SolveProgressLine line(args.quiet);
	auto summary = (*tl)->fields->solve(pairs, args.jobs,
	                                    [&](const core::SolveProgress &p) { return line(p); });
	line.finish();
	if (!summary) {
		if (summary.error().code == core::ErrorCode::Cancelled) {
			std::fprintf(stderr, "timeslice: interrupted: %s\n",
			             summary.error().message.c_str());
			return 130;
		}
		return fail(summary.error());
	}
	if (args.json) {
		std::printf("%s\n",
		            json { { "take", args.lattice.take.string() },
		                   { "pairs", summary->pairs },
		                   { "cached", summary->cached },
		                   { "solved", summary->solved },
		                   { "elsewhere", summary->elsewhere },
		                   { "corrupt", summary->corrupt },
		                   { "seconds", summary->seconds },
		                   { "seconds_per_megapixel", summary->secondsPerMegapixel } }
		                    .dump(2)
		                    .c_str());
		return 0;
	}
	std::printf("%s: %zu pairs%s: %zu solved in %s (%.2f pairs/s), %zu were cached, %zu "
	            "solved by another process",
	            args.lattice.take.c_str(), summary->pairs, shardNote.c_str(), summary->solved,
	            formatDuration(summary->seconds).c_str(),
	            summary->seconds > 0 ? summary->solved / summary->seconds : 0.0,
	            summary->cached, summary->elsewhere);
	if (summary->corrupt)
		std::printf(", %zu corrupt entries solved again", summary->corrupt);
	std::printf("\n");
	return 0;
}

} // namespace

Command addSolveCommand(CLI::App &app)
{
	auto args = std::make_shared<SolveCommandArgs>();
	CLI::App *cmd = app.add_subcommand(
	        "solve",
	        "Solve every correspondence field a take's lattice needs into the take's field "
	        "cache (<take>/fields)");
	cmd->footer(
	        "The pairs are the edges of the camera/time lattice (neighbouring cameras, "
	        "consecutive frames), both directions from one solve. Fields are content-addressed "
	        "by both images and every solver option, written atomically, each under a lease: "
	        "a killed solve resumes where it stopped, and several processes or machines may "
	        "solve one take at once.\n\nExamples:\n"
	        "  timeslice solve takes/t1 --jobs 2\n"
	        "  timeslice solve takes/t1 --dry-run            # the pairs and an estimated "
	        "time\n"
	        "  timeslice solve takes/t1 --shard 1/4 &  ...  timeslice solve takes/t1 --shard "
	        "4/4\n"
	        "  timeslice solve takes/t1 --status             # done / running / missing");
	addLatticeOptions(*cmd, args->lattice);
	cmd->add_option("-j,--jobs", args->jobs,
	                "Pairs solved at once (the fields do not depend on it)")
	        ->check(CLI::Range(1, 256))
	        ->capture_default_str();
	cmd->add_flag("--dry-run", args->dryRun,
	              "List the pairs and estimate the time from a measured rate; solve nothing");
	cmd->add_option("--shard", args->shard,
	                "Solve only share I of N (1-based), balanced by cost, deterministic: N "
	                "processes with 1/N .. N/N cover every pair once");
	cmd->add_flag("--status", args->status,
	              "Report done / running / missing pairs from the cache alone");
	cmd->add_flag("--json", args->json, "Machine-readable output");
	cmd->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
	return { cmd, [args] { return runSolve(*args); } };
}

} // namespace timeslice::app
