// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice lattice info|render|eval TAKE: what a take's lattice holds,
// one virtual view of it, and how well its views stand in for a camera
// that is held out.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "take_lattice.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/metrics.h"
#include "timeslice/effects/lattice_view.h"

namespace timeslice::app {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

/// Creates the interpolator of \p name, falling back to the CPU where GL
/// cannot be had (said once on stderr).
core::Result<std::unique_ptr<effects::Interpolator>> makeInterpolator(const std::string &name,
                                                                      bool quiet)
{
	auto kind = effects::parseRendererKind(name);
	if (!kind)
		return core::makeError(kind.error().code, "--renderer: " + kind.error().message);
	auto interpolator = effects::Interpolator::create(*kind);
	if (!interpolator && *kind == effects::RendererKind::Gl) {
		std::fprintf(stderr, "render: GL unavailable (%s); using the CPU renderer\n",
		             interpolator.error().message.c_str());
		interpolator = effects::Interpolator::create(effects::RendererKind::Cpu);
	}
	if (interpolator && !quiet)
		std::fprintf(stderr, "render: %s\n", (*interpolator)->description().c_str());
	return interpolator;
}

int runInfo(const LatticeArgs &args, bool asJson)
{
	auto tl = openTakeLattice(args);
	if (!tl)
		return fail(tl.error());
	const core::Lattice &lattice = *(*tl)->lattice;
	auto status = (*tl)->fields->status(lattice.edges());
	if (!status)
		return fail(status.error());
	std::size_t solved = 0;
	for (const auto &s : *status)
		solved += s.state == core::EntryState::Done;
	std::size_t triangles = 0, tetrahedra = 0, segments = 0;
	for (const auto &s : lattice.simplices())
		(s[3] != core::Lattice::kNoNode   ? tetrahedra
		 : s[2] != core::Lattice::kNoNode ? triangles
		                                  : segments)++;
	const auto [t0, t1] = lattice.commonTimeRange();
	if (asJson) {
		json cameras = json::array();
		for (const auto &c : lattice.cameras()) {
			json cam { { "id", c.id },
				   { "s", c.s },
				   { "offset_ms", c.alignment.offsetS * 1e3 },
				   { "method",
				     std::string(core::alignmentMethodName(c.alignment.method)) },
				   { "confidence", c.alignment.confidence },
				   { "frames", c.frames.size() },
				   { "times_s", c.times } };
			if (c.y)
				cam["y"] = *c.y;
			cameras.push_back(cam);
		}
		std::printf("%s\n", json { { "take", args.take.string() },
		                           { "dimensions", lattice.dimensions() },
		                           { "time_scale", lattice.timeScale() },
		                           { "common_time_s", { t0, t1 } },
		                           { "cameras", cameras },
		                           { "nodes", lattice.nodeCount() },
		                           { "triangles", triangles },
		                           { "tetrahedra", tetrahedra },
		                           { "segments", segments },
		                           { "pairs", lattice.edges().size() },
		                           { "pairs_solved", solved },
		                           { "preset", args.preset } }
		                            .dump(2)
		                            .c_str());
		return 0;
	}
	std::printf("take %s: %zu cameras (%s), %zu nodes\n", args.take.c_str(),
	            lattice.cameras().size(),
	            lattice.dimensions() == 1 ? "line or arc" : "2-D array", lattice.nodeCount());
	std::printf("  %-12s %10s %12s %-10s %6s %7s  %s\n", "camera", "s", "offset ms", "method",
	            "conf", "frames", "t first .. last (s)");
	for (const auto &c : lattice.cameras()) {
		char s[64];
		if (c.y)
			std::snprintf(s, sizeof(s), "%.3g,%.3g", c.s, *c.y);
		else
			std::snprintf(s, sizeof(s), "%.4g", c.s);
		std::printf("  %-12s %10s %12.3f %-10s %6.2f %7zu  %.4f .. %.4f\n", c.id.c_str(), s,
		            c.alignment.offsetS * 1e3,
		            std::string(core::alignmentMethodName(c.alignment.method)).c_str(),
		            c.alignment.confidence, c.frames.size(), c.times.front(),
		            c.times.back());
	}
	std::printf(
	        "  every camera has frames from t = %.4f to %.4f s; time scale %.4g rig units/s\n",
	        t0, t1, lattice.timeScale());
	std::printf("  %zu triangles, %zu tetrahedra, %zu segments; %zu pairs, %zu solved "
	            "(preset %s)\n",
	            triangles, tetrahedra, segments, lattice.edges().size(), solved,
	            args.preset.c_str());
	return 0;
}

struct RenderArgs {
	LatticeArgs lattice;
	double s = 0;
	double t = 0;
	std::optional<double> y;
	fs::path output;
	std::string renderer = "gl";
	bool noSolve = false;
	bool quiet = false;
};

core::Result<core::LatticeSample> locate(const core::Lattice &lattice, double s,
                                         std::optional<double> y, double t)
{
	if (lattice.dimensions() == 2) {
		if (!y)
			return core::makeError(
			        core::ErrorCode::InvalidArgument,
			        "the take's cameras form a 2-D array: give --s (x), --y "
			        "and --t");
		return lattice.locate(s, *y, t);
	}
	return lattice.locate(s, t);
}

int runRender(const RenderArgs &args)
{
	if (args.output.extension().empty())
		return fail(args.output.string() +
		            ": output needs an image extension (.png, .tif, .exr, .jpg)");
	auto tl = openTakeLattice(args.lattice);
	if (!tl)
		return fail(tl.error());
	auto sample = locate(*(*tl)->lattice, args.s, args.y, args.t);
	if (!sample)
		return fail(sample.error());
	auto interpolator = makeInterpolator(args.renderer, args.quiet);
	if (!interpolator)
		return fail(interpolator.error());
	if (!args.quiet) {
		std::fprintf(stderr, "render: s = %g, t = %g s blends", args.s, args.t);
		for (std::size_t i = 0; i < sample->nodes.size(); ++i) {
			const auto &lattice = *(*tl)->lattice;
			const auto id = sample->nodes[i];
			std::fprintf(
			        stderr, " %s#%llu (%.3f)",
			        lattice.cameras()[lattice.node(id).camera].id.c_str(),
			        static_cast<unsigned long long>(lattice.nodeFrame(id).sequence),
			        sample->weights[i]);
		}
		std::fprintf(stderr, "\n");
	}
	auto image = effects::renderSample(**interpolator, *(*tl)->fields, *sample, !args.noSolve);
	if (!image)
		return fail(image.error());
	if (auto ok = core::writeImage(args.output, *image); !ok)
		return fail(ok.error());
	if (!args.quiet)
		std::fprintf(stderr, "render: wrote %s\n", args.output.c_str());
	return 0;
}

struct EvalArgs {
	LatticeArgs lattice;
	int frames = 4;
	int jobs = 1;
	std::vector<std::string> holdOut; ///< Cameras to hold out (empty: every interior one).
	std::string renderer = "gl";
	bool noSolve = false;
	bool json = false;
	bool quiet = false;
};

/// One held-out view: the recorded frame and what stands in for it.
struct HeldOut {
	std::string camera;
	std::uint64_t sequence = 0;
	double s = 0, t = 0;
	double lattice = 0, blend = 0, nearest = 0; ///< PSNR, dB.
};

int runEval(const EvalArgs &args)
{
	auto tl = openTakeLattice(args.lattice);
	if (!tl)
		return fail(tl.error());
	const core::Lattice &full = *(*tl)->lattice;
	if (full.dimensions() != 1)
		return fail(
		        "lattice eval holds out cameras of line and arc rigs; this take is a 2-D "
		        "array");
	if (full.cameras().size() < 3)
		return fail(args.lattice.take.string() +
		            ": holding a camera out needs at least three cameras");
	auto interpolator = makeInterpolator(args.renderer, args.quiet || args.json);
	if (!interpolator)
		return fail(interpolator.error());
	catchInterrupts();

	for (const auto &id : args.holdOut) {
		const std::size_t h = full.cameraIndex(id);
		if (h == core::Lattice::kNoNode)
			return fail("--hold-out " + id + ": no such camera in the lattice");
		if (h == 0 || h + 1 == full.cameras().size())
			return fail("--hold-out " + id +
			            ": an end camera of the rig cannot be held out (nothing lies "
			            "beyond it to interpolate from)");
	}
	std::vector<HeldOut> results;
	for (std::size_t h = 1; h + 1 < full.cameras().size(); ++h) {
		const core::LatticeCamera &held = full.cameras()[h];
		if (!args.holdOut.empty() && std::find(args.holdOut.begin(), args.holdOut.end(),
		                                       held.id) == args.holdOut.end())
			continue;
		auto without = relattice(**tl, args.lattice, { held.id });
		if (!without)
			return fail(without.error());
		const core::Lattice &lattice = *(*without)->lattice;
		// The held-out camera's frames inside the lattice without it,
		// args.frames of them evenly spread.
		std::vector<std::size_t> inside;
		std::vector<core::LatticeSample> samples;
		for (std::size_t k = 0; k < held.frames.size(); ++k)
			if (auto sample = lattice.locate(held.s, held.times[k])) {
				inside.push_back(k);
				samples.push_back(*sample);
			}
		if (inside.empty())
			continue;
		std::vector<std::size_t> pick;
		const std::size_t n = std::min<std::size_t>(args.frames, inside.size());
		for (std::size_t i = 0; i < n; ++i)
			pick.push_back(n == 1 ? inside.size() / 2
			                      : i * (inside.size() - 1) / (n - 1));
		std::set<core::NodePair> needed;
		for (std::size_t p : pick) {
			const auto &nodes = samples[p].nodes;
			for (std::size_t i = 0; i < nodes.size(); ++i)
				for (std::size_t j = i + 1; j < nodes.size(); ++j)
					needed.insert({ std::min(nodes[i], nodes[j]),
					                std::max(nodes[i], nodes[j]) });
		}
		if (!args.noSolve) {
			SolveProgressLine line(args.quiet || args.json,
			                       "eval: solve without " + held.id);
			auto solved = (*without)->fields->solve(
			        { needed.begin(), needed.end() }, args.jobs,
			        [&](const auto &p) { return line(p); });
			line.finish();
			if (!solved)
				return fail(solved.error());
		}
		const auto &takeCam = (*tl)->take->manifest().cameras[held.takeIndex];
		for (std::size_t p : pick) {
			const std::size_t k = inside[p];
			auto raw = (*tl)->take->readFrameMat(held.takeIndex, held.frames[k]);
			if (!raw)
				return fail(raw.error());
			const cv::Mat truth = core::frameToBgr(takeCam.format, *raw);
			auto rendered = effects::renderSample(**interpolator, *(*without)->fields,
			                                      samples[p], !args.noSolve);
			if (!rendered)
				return fail(rendered.error());
			auto blended = effects::blendSample(*(*without)->fields, samples[p]);
			if (!blended)
				return fail(blended.error());
			auto nearest = (*without)->fields->image(
			        lattice.nearestNode(held.s, held.times[k]));
			if (!nearest)
				return fail(nearest.error());
			results.push_back(HeldOut { held.id, held.frames[k].sequence, held.s,
			                            held.times[k], core::psnr(*rendered, truth),
			                            core::psnr(*blended, truth),
			                            core::psnr(*nearest, truth) });
			if (!args.quiet && !args.json)
				std::fprintf(
				        stderr,
				        "eval: %s#%llu at t = %.4f s: lattice %.2f dB, blend %.2f, "
				        "nearest %.2f\n",
				        held.id.c_str(),
				        static_cast<unsigned long long>(held.frames[k].sequence),
				        held.times[k], results.back().lattice, results.back().blend,
				        results.back().nearest);
		}
		if (interrupted())
			return fail("interrupted");
	}
	if (results.empty())
		return fail(args.lattice.take.string() +
		            ": no held-out frame lies inside the lattice of the other cameras");
	double mean[3] = { 0, 0, 0 };
	for (const auto &r : results) {
		// Identical images (infinite PSNR) count as 100 dB in the means.
		mean[0] += std::min(r.lattice, 100.0);
		mean[1] += std::min(r.blend, 100.0);
		mean[2] += std::min(r.nearest, 100.0);
	}
	for (double &m : mean)
		m /= static_cast<double>(results.size());
	if (args.json) {
		json views = json::array();
		for (const auto &r : results)
			views.push_back(json { { "camera", r.camera },
			                       { "sequence", r.sequence },
			                       { "s", r.s },
			                       { "t", r.t },
			                       { "lattice_db", r.lattice },
			                       { "blend_db", r.blend },
			                       { "nearest_db", r.nearest } });
		std::printf("%s\n", json { { "take", args.lattice.take.string() },
		                           { "preset", args.lattice.preset },
		                           { "views", views },
		                           { "mean_lattice_db", mean[0] },
		                           { "mean_blend_db", mean[1] },
		                           { "mean_nearest_db", mean[2] } }
		                            .dump(2)
		                            .c_str());
		return 0;
	}
	std::printf("held-out views of %s (%zu, preset %s), mean PSNR:\n",
	            args.lattice.take.c_str(), results.size(), args.lattice.preset.c_str());
	std::printf("  lattice (warped and blended)  %.2f dB\n", mean[0]);
	std::printf("  blend of the same images      %.2f dB\n", mean[1]);
	std::printf("  nearest recorded frame        %.2f dB\n", mean[2]);
	return 0;
}

} // namespace

Command addLatticeCommand(CLI::App &app)
{
	CLI::App *cmd = app.add_subcommand(
	        "lattice", "A take's camera/time lattice: its cameras on one clock, virtual views");
	cmd->require_subcommand(1);

	auto infoArgs = std::make_shared<LatticeArgs>();
	auto infoJson = std::make_shared<bool>(false);
	CLI::App *info = cmd->add_subcommand(
	        "info",
	        "Cameras with their place s, offset, alignment method and confidence, frame "
	        "times on the common clock, the triangulation and how many pairs are solved");
	addLatticeOptions(*info, *infoArgs);
	info->add_flag("--json", *infoJson, "Machine-readable output");

	auto renderArgs = std::make_shared<RenderArgs>();
	CLI::App *render = cmd->add_subcommand(
	        "render", "Render the virtual view at rig place s and time t (solving missing "
	                  "fields unless --no-solve)");
	render->footer(
	        "s is in the rig's units (the position or angle_deg of its cameras, see "
	        "`timeslice lattice info`), t in seconds on the take's common clock.\n\n"
	        "Example:\n  timeslice lattice render takes/t1 --s 2.5 --t 0.52 -o view.png");
	addLatticeOptions(*render, renderArgs->lattice);
	render->add_option("--s", renderArgs->s, "Place along the rig (x in a 2-D array)")
	        ->required();
	render->add_option("--y", renderArgs->y, "Second coordinate in a 2-D array");
	render->add_option("--t", renderArgs->t, "Time on the take's common clock, seconds")
	        ->required();
	render->add_option("-o,--output", renderArgs->output, "Output image")->required();
	render->add_option("--renderer", renderArgs->renderer,
	                   "gl (headless EGL: GPU or llvmpipe; CPU fallback) or cpu")
	        ->check(CLI::IsMember({ "gl", "cpu" }))
	        ->capture_default_str();
	render->add_flag("--no-solve", renderArgs->noSolve,
	                 "Fail, naming the pair, where a field is not in the cache");
	render->add_flag("-q,--quiet", renderArgs->quiet, "No progress on stderr");

	auto evalArgs = std::make_shared<EvalArgs>();
	CLI::App *eval = cmd->add_subcommand(
	        "eval", "Hold out each interior camera in turn and score the lattice's view at its "
	                "frame times against its recorded frames, beside blending the same images "
	                "and the nearest recorded frame");
	addLatticeOptions(*eval, evalArgs->lattice);
	eval->add_option("--frames", evalArgs->frames, "Held-out frames per camera, evenly spread")
	        ->check(CLI::Range(1, 100000))
	        ->capture_default_str();
	eval->add_option("--hold-out", evalArgs->holdOut,
	                 "Hold out only camera CAM (repeatable; default: every interior camera)");
	eval->add_option("-j,--jobs", evalArgs->jobs, "Pairs solved at once")
	        ->check(CLI::Range(1, 256))
	        ->capture_default_str();
	eval->add_option("--renderer", evalArgs->renderer, "gl or cpu")
	        ->check(CLI::IsMember({ "gl", "cpu" }))
	        ->capture_default_str();
	eval->add_flag("--no-solve", evalArgs->noSolve, "Use cached fields only");
	eval->add_flag("--json", evalArgs->json, "Machine-readable output");
	eval->add_flag("-q,--quiet", evalArgs->quiet, "No progress on stderr");

	return { cmd, [=] {
		        if (info->parsed())
			        return runInfo(*infoArgs, *infoJson);
		        if (render->parsed())
			        return runRender(*renderArgs);
		        return runEval(*evalArgs);
		} };
}

} // namespace timeslice::app
