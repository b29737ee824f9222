// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Rendering and encoding a shot, as `timeslice render` does: a 5-second
// 1920x1080 frozen moment at 25 fps sweeping across 8 unsynchronized virtual
// cameras, its fields solved beforehand (solving is timed apart, and is not
// the subject). Each renderer (GL through headless EGL: llvmpipe without a
// GPU, the GPU's driver with one; and the CPU reference) renders every output
// frame through the lattice and encodes it to H.264; the table gives output
// frames per second and where the time goes: render (the fields read from
// the cache and uploaded where a frame blends other nodes than the one
// before, the draw, the accumulation), readback (GL), conversion to 8 bits,
// encode.
//
//   build/bench/shot_bench [--size 1920x1080] [--seconds 5] [--cpu-frames N]
//                          [--renderers gl,cpu] [--preset flow] [--keep DIR]
//                          [--output table.md]
//
// Both renderers render every frame unless --cpu-frames cuts the CPU
// reference short (the first frames of a frozen moment ease in, so they
// change their nodes less often than the rest: compare whole runs).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <unistd.h>

#include "timeslice/capture/recorder.h"
#include "timeslice/capture/rig.h"
#include "timeslice/core/alignment.h"
#include "timeslice/core/field_cache.h"
#include "timeslice/core/lattice.h"
#include "timeslice/core/lattice_fields.h"
#include "timeslice/core/take.h"
#include "timeslice/effects/clip_writer.h"
#include "timeslice/effects/interpolator.h"
#include "timeslice/effects/presets.h"
#include "timeslice/effects/shot_render.h"

using namespace timeslice;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double msSince(Clock::time_point start)
{
	return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

[[noreturn]] void die(const std::string &message)
{
	std::fprintf(stderr, "shot_bench: %s\n", message.c_str());
	std::exit(1);
}

template <typename T> T need(core::Result<T> r, const char *what)
{
	if (!r)
		die(std::string(what) + ": " + r.error().message);
	return std::move(*r);
}

void need(core::Result<void> r, const char *what)
{
	if (!r)
		die(std::string(what) + ": " + r.error().message);
}

std::string rigText(cv::Size size)
{
	static const double offsets[] = { 0.0, 27.3, 8.9, 35.6, 14.2, 39.1, 3.7, 21.5 };
	std::string text = "version: 1\nname: shot-bench\nrecording: { min_free_mb: 64 }\n"
	                   "defaults: { backend: virtual, format: bgr8, size: [" +
	                   std::to_string(size.width) + ", " + std::to_string(size.height) +
	                   "], rate: 25, options: { seed: 11, objects: 4, step_deg: 4, paced: "
	                   "false } }\ncameras:\n";
	for (int c = 0; c < 8; ++c)
		text += "  - { id: cam" + std::to_string(c) + ", position: " + std::to_string(c) +
		        ", options: { start_offset_ms: " + std::to_string(offsets[c]) + " } }\n";
	return text;
}

struct Row {
	std::string renderer;
	int frames = 0;
	double drawMs = 0, readbackMs = 0, convertMs = 0, encodeMs = 0;
	double totalMs = 0;
};

} // namespace

int main(int argc, char **argv)
{
	CLI::App app { "Shot rendering and encoding speed: a 1080p frozen moment from 8 cameras" };
	std::string sizeText = "1920x1080", renderers = "gl,cpu", preset = "flow";
	double seconds = 5;
	int cpuFrames = 0;
	fs::path keep, output;
	app.add_option("--size", sizeText, "Camera and output size WxH")->capture_default_str();
	app.add_option("--seconds", seconds, "Length of the frozen moment")->capture_default_str();
	app.add_option("--cpu-frames", cpuFrames,
	               "Frames the CPU reference renders (0: all; the first N otherwise)")
	        ->capture_default_str();
	app.add_option("--renderers", renderers, "gl, cpu or both")->capture_default_str();
	app.add_option("--preset", preset, "Solver preset of the fields (solved first)")
	        ->check(CLI::IsMember({ "perceptual", "hybrid", "flow" }))
	        ->capture_default_str();
	app.add_option("--keep", keep, "Record the take here and keep it (default: a temporary)");
	app.add_option("--output", output, "Also write the table to this file");
	CLI11_PARSE(app, argc, argv);
	cv::Size size;
	char x = 0;
	if (std::sscanf(sizeText.c_str(), "%d%c%d", &size.width, &x, &size.height) != 3 ||
	    x != 'x' || size.width < 64 || size.height < 36)
		die("--size " + sizeText + ": give WIDTHxHEIGHT, e.g. 1920x1080");

	const fs::path dir = keep.empty() ? fs::temp_directory_path() / ("timeslice_shot_bench_" +
	                                                                 std::to_string(::getpid()))
	                                  : keep;
	const fs::path takeDir = dir / "take";
	if (!fs::exists(takeDir)) {
		fs::create_directories(dir);
		auto rig = need(capture::parseRig(rigText(size), "shot_bench rig"), "rig");
		capture::RecorderOptions ro;
		ro.maxFramesPerCamera = 4;
		ro.durationS = 120;
		std::fprintf(stderr, "shot_bench: recording 8 virtual cameras at %dx%d\n",
		             size.width, size.height);
		need(capture::record(rig, takeDir, ro), "record");
	}
	auto take = need(core::TakeReader::open(takeDir), "take");
	auto alignment = need(core::loadAlignment(take, takeDir), "alignment");
	auto lattice = need(core::Lattice::build(take, alignment), "lattice");
	auto presetValue = need(core::parsePreset(preset), "--preset");
	auto fields =
	        need(core::LatticeFields::create(
	                     take, lattice,
	                     need(core::FieldCache::open(core::fieldCachePath(takeDir)), "cache"),
	                     core::SolverOptions::forPreset(presetValue)),
	             "fields");
	auto context = need(effects::shotContext(take, lattice), "context");
	effects::FrozenMomentOptions fm;
	fm.duration = seconds;
	fm.fps = 25;
	auto shot = need(effects::frozenMoment(context, fm), "frozen moment");
	auto pairs = need(effects::shotPairs(lattice, shot), "pairs");
	const auto solveStart = Clock::now();
	auto solved = need(fields.solve(pairs, 2), "solve");
	std::fprintf(stderr, "shot_bench: %zu pairs (%zu solved now, %.1f s with 2 jobs)\n",
	             pairs.size(), solved.solved, msSince(solveStart) / 1000);

	std::vector<Row> rows;
	std::stringstream list(renderers);
	for (std::string name; std::getline(list, name, ',');) {
		auto kind = need(effects::parseRendererKind(name), "--renderers");
		auto interpolator = effects::Interpolator::create(kind);
		if (!interpolator) {
			std::fprintf(stderr, "shot_bench: %s unavailable: %s\n", name.c_str(),
			             interpolator.error().message.c_str());
			continue;
		}
		Row row;
		row.renderer = (*interpolator)->description();
		row.frames = kind == effects::RendererKind::Cpu && cpuFrames > 0
		                     ? std::min(cpuFrames, shot.frames)
		                     : shot.frames;
		effects::ClipSpec spec;
		spec.size = size;
		spec.fps = effects::FrameRate(25);
		spec.frames = row.frames;
		spec.overwrite = true;
		const fs::path clip = dir / ("frozen_" + name + ".mp4");
		auto writer = need(effects::openClipWriter(clip, spec), "clip");
		effects::ShotRenderer renderer(**interpolator, lattice, fields, false);
		const auto start = Clock::now();
		for (int f = 0; f < row.frames; ++f) {
			// renderFrame(): the samples' inputs (fields loaded and uploaded
			// where a frame blends other nodes than the one before), the
			// draws, readback (GL) and accumulation; then the conversion to
			// 8 bits and the encoder.
			const auto t0 = Clock::now();
			auto frame = need(renderer.renderFrame(shot, f), "render");
			const double frameMs = msSince(t0);
			const effects::GlTimings *gl = (*interpolator)->glTimings();
			const double readback = gl ? gl->readbackMs : 0;
			const auto t1 = Clock::now();
			const cv::Mat out = effects::toBgr8(frame);
			row.convertMs += msSince(t1);
			const auto t2 = Clock::now();
			need(writer->write(out), "encode");
			row.encodeMs += msSince(t2);
			row.readbackMs += readback;
			row.drawMs += frameMs - readback;
		}
		const auto t3 = Clock::now();
		need(writer->finish(), "finish");
		row.encodeMs += msSince(t3);
		row.totalMs = msSince(start);
		fs::remove(clip);
		rows.push_back(row);
		std::fprintf(stderr, "shot_bench: %s: %d frames, %.2f fps\n", row.renderer.c_str(),
		             row.frames, row.frames * 1000.0 / row.totalMs);
	}

	std::ostringstream table;
	table << "Frozen moment, " << size.width << "x" << size.height << ", 25 fps, "
	      << shot.frames << " frames from 8 cameras, fields of the " << preset
	      << " preset in the cache; H.264 (libx264 medium, CRF 18)\n\n"
	      << "| renderer | frames | fps | x real time | render ms | readback ms | convert ms "
	         "| encode ms |\n|---|---|---|---|---|---|---|---|\n";
	for (const Row &r : rows) {
		char line[512];
		const double n = r.frames;
		std::snprintf(line, sizeof line,
		              "| %s | %d | %.2f | %.2f | %.1f | %.1f | %.1f | %.1f |\n",
		              r.renderer.c_str(), r.frames, n * 1000 / r.totalMs,
		              n * 1000 / r.totalMs / 25, r.drawMs / n, r.readbackMs / n,
		              r.convertMs / n, r.encodeMs / n);
		table << line;
	}
	if (rows.size() == 2)
		table << "\nGL / CPU frame rate: "
		      << (rows[0].frames / rows[0].totalMs) / (rows[1].frames / rows[1].totalMs)
		      << "\n";
	std::printf("%s", table.str().c_str());
	if (!output.empty())
		std::ofstream(output) << table.str();
	if (keep.empty())
		fs::remove_all(dir);
	return 0;
}
