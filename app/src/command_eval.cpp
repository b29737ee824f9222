// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice eval DATA [--sets ...] [--methods ...]: the evaluation protocol.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "evaluation.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/metrics.h"

namespace timeslice::app {

namespace {

struct EvalArgs {
	std::filesystem::path data;
	std::vector<std::string> sets;
	std::vector<std::string> methods;
	std::vector<std::string> set;
	std::filesystem::path csv;
	int limit = 0;
	int threads = 0;
	bool quiet = false;
	bool unevenViews = false;
};

struct Score {
	double psnr = 0.0, ssim = 0.0, seconds = 0.0;
	int images = 0, pairs = 0;
};

int runEval(const EvalArgs &args)
{
	applyThreads(args.threads);
	if (!std::filesystem::is_directory(args.data))
		return fail(args.data.string() +
		            ": no such data folder (set TIMESLICE_DATA or pass "
		            "the folder)");
	auto discovered = discoverSets(args.data, args.unevenViews);
	if (!discovered)
		return fail(discovered.error());
	std::vector<EvalSet> sets = std::move(*discovered);
	if (!args.sets.empty()) {
		std::vector<EvalSet> chosen;
		for (const std::string &name : args.sets) {
			auto it = std::find_if(sets.begin(), sets.end(),
			                       [&](const EvalSet &s) { return s.name == name; });
			if (it == sets.end())
				return fail("set '" + name + "' not found under " +
				            args.data.string());
			chosen.push_back(*it);
		}
		sets = std::move(chosen);
	}
	if (sets.empty())
		return fail(args.data.string() + ": no evaluation set found");

	std::vector<std::unique_ptr<Method>> methods;
	for (const std::string &name : args.methods) {
		auto m = makeMethod(name, args.set);
		if (!m)
			return fail(m.error());
		methods.push_back(std::move(*m));
	}

	std::ofstream csv;
	if (!args.csv.empty()) {
		csv.open(args.csv);
		if (!csv)
			return fail(args.csv.string() + ": cannot write");
		csv << "set,case,t,method,psnr,ssim,seconds\n";
	}

	// scores[set][method]
	std::map<std::string, std::map<std::string, Score>> scores;
	for (const EvalSet &set : sets) {
		const size_t n = args.limit > 0 ? std::min<size_t>(args.limit, set.cases.size())
		                                : set.cases.size();
		for (size_t ci = 0; ci < n; ++ci) {
			const EvalCase &c = set.cases[ci];
			auto pair = readPair(c.a, c.b);
			if (!pair)
				return fail(pair.error());
			std::vector<cv::Mat> truths;
			for (const HeldOut &h : c.heldOut) {
				auto truth = core::readImage(h.truth);
				if (!truth)
					return fail(truth.error());
				if (truth->size() != pair->first.size())
					return fail(h.truth.string() + ": size differs from " +
					            c.a.string());
				truths.push_back(std::move(*truth));
			}
			for (auto &method : methods) {
				// Seconds per pair: solving it and rendering its held-out
				// frames, so peers that do their work at render time (blend,
				// minterpolate) are timed like the solvers.
				const auto start = std::chrono::steady_clock::now();
				if (auto ok = method->prepare(pair->first, pair->second); !ok)
					return fail(c.a.string() + ": " + method->name() + ": " +
					            ok.error().message);
				std::vector<cv::Mat> outs;
				for (const HeldOut &h : c.heldOut) {
					auto out = method->render(h.t);
					if (!out)
						return fail(c.a.string() + ": " + method->name() +
						            ": " + out.error().message);
					outs.push_back(std::move(*out));
				}
				const double seconds =
				        std::chrono::duration<double>(
				                std::chrono::steady_clock::now() - start)
				                .count();
				Score &s = scores[set.name][method->name()];
				s.seconds += seconds;
				s.pairs++;
				for (size_t h = 0; h < c.heldOut.size(); ++h) {
					const double p =
					        std::min(core::psnr(outs[h], truths[h]), 100.0);
					const double q = core::ssim(outs[h], truths[h]);
					s.psnr += p;
					s.ssim += q;
					s.images++;
					if (csv)
						csv << set.name << ',' << c.name << ','
						    << c.heldOut[h].t << ',' << method->name()
						    << ',' << p << ',' << q << ',' << seconds
						    << '\n';
				}
			}
			if (!args.quiet)
				std::fprintf(stderr, "eval: %s %zu/%zu (%s)\n", set.name.c_str(),
				             ci + 1, n, c.name.c_str());
		}
	}

	std::printf("%-20s %6s  %-12s %9s %7s %9s\n", "set", "images", "method", "PSNR dB", "SSIM",
	            "s/pair");
	for (const EvalSet &set : sets)
		for (const auto &method : methods) {
			const Score &s = scores[set.name][method->name()];
			if (!s.images)
				continue;
			std::printf("%-20s %6d  %-12s %9.2f %7.4f %9.3f\n", set.name.c_str(),
			            s.images, method->name().c_str(), s.psnr / s.images,
			            s.ssim / s.images, s.seconds / s.pairs);
		}
	for (const EvalSet &set : sets)
		for (const std::string &note : set.notes)
			std::printf("note: %s: %s\n", set.name.c_str(), note.c_str());
	return 0;
}

} // namespace

Command addEvalCommand(CLI::App &app)
{
	auto args = std::make_shared<EvalArgs>();
	const char *env = std::getenv("TIMESLICE_DATA");
	args->data = env && *env ? env : "../shared/data";
	args->methods = knownMethodNames();
	CLI::App *cmd = app.add_subcommand(
	        "eval", "Run the evaluation protocol: rebuild held-out frames and views of the "
	                "data sets, print mean PSNR (RGB) and SSIM (luma, Gaussian 11, sigma 1.5) "
	                "per set and method, peers (blend; DIS, Farneback, DeepFlow and TV-L1 "
	                "flows both ways, combined as Super SloMo's linear approximation; FFmpeg "
	                "minterpolate where built) from the same run.\n"
	                "Each flow peer also runs with its own flow per side only as "
	                "NAME-oneway (dis-oneway, ...).\n"
	                "Sets: " +
	                        join(knownSetNames()));
	cmd->add_option("DATA", args->data,
	                "Data folder (default $TIMESLICE_DATA or ../shared/data)")
	        ->capture_default_str();
	cmd->add_option("--sets", args->sets, "Comma-separated sets (default: all found)")
	        ->delimiter(',');
	cmd->add_option("--methods", args->methods,
	                "Comma-separated methods: " + join(knownMethodNames()))
	        ->delimiter(',')
	        ->capture_default_str();
	cmd->add_option("--limit", args->limit, "At most this many pairs per set (0 = all)")
	        ->check(CLI::NonNegativeNumber);
	cmd->add_option(
	        "--opt", args->set,
	        "Override one solver option of the solver presets, name=value (repeatable)");
	cmd->add_option("--csv", args->csv, "Also write every score to this CSV file");
	cmd->add_option("--threads", args->threads, "Worker threads (0 = all cores)");
	cmd->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
	cmd->add_flag("--uneven-views", args->unevenViews,
	              "Keep every ring view k between k-d and k+d, also where the ring's angles "
	              "file shows it is not halfway between them (capture gaps)");
	return { cmd, [args] { return runEval(*args); } };
}

} // namespace timeslice::app
