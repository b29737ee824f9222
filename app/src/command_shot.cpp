// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice shot new PRESET TAKE -o SHOT.json, timeslice shot preview,
// timeslice render SHOT.json -o CLIP, and timeslice demo: from a take to
// finished clips.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "commands.h"
#include "take_lattice.h"
#include "timeslice/capture/recorder.h"
#include "timeslice/capture/rig.h"
#include "timeslice/capture/virtual_scene.h"
#include "timeslice/core/image_io.h"
#include "timeslice/effects/clip_writer.h"
#include "timeslice/effects/presets.h"
#include "timeslice/effects/shot_audio.h"
#include "timeslice/effects/shot_render.h"

namespace timeslice::app {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// \p text in single quotes for the shell.
std::string quoted(const std::string &text)
{
	std::string out = "'";
	for (char c : text)
		out += c == '\'' ? std::string("'\\''") : std::string(1, c);
	return out + "'";
}

/// Options shared by the presets' subcommands (each uses those it has).
struct PresetArgs {
	LatticeArgs lattice;
	fs::path output;
	std::string from, to, camera;
	std::optional<double> time, start, duration;
	double fps = 0;
	double speed = -1;
	double factor = 4;
	double window = 0.5;
	int samples = 0;
	double shutter = -1;
	int count = 4;
	double spacing = 0.1;
	std::vector<std::string> ramp; ///< "AT:PERCENT" speed keys.
	double timeSpeed = 0; ///< space_ramp: scene seconds per output second.
	std::string region; ///< motion_compensation: "X,Y,W,H" in output pixels.
	double anchor = 0; ///< motion_compensation: output seconds.
	int frame = -1; ///< restoration: the camera's frame index.
	std::string mask; ///< restoration: mask image.
	std::string name;
};

core::Result<effects::MotionRegion> parseRegion(const std::string &text, double anchor)
{
	effects::MotionRegion r;
	char rest = 0;
	if (std::sscanf(text.c_str(), "%d,%d,%d,%d%c", &r.x, &r.y, &r.width, &r.height, &rest) != 4)
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "--region " + text +
		                               ": give X,Y,WIDTH,HEIGHT in output pixels, e.g. "
		                               "--region 100,40,64,64");
	r.anchorAt = anchor;
	return r;
}

core::Result<std::vector<effects::SpeedKey>> parseRamp(const std::vector<std::string> &keys)
{
	std::vector<effects::SpeedKey> out;
	for (const auto &k : keys) {
		effects::SpeedKey key;
		char colon = 0, rest = 0;
		if (std::sscanf(k.c_str(), "%lf%c%lf%c", &key.at, &colon, &key.percent, &rest) !=
		            3 ||
		    colon != ':')
			return core::makeError(
			        core::ErrorCode::InvalidArgument,
			        "--ramp " + k +
			                ": give OUTPUT_SECONDS:PERCENT, e.g. --ramp 0:100 "
			                "--ramp 1:10 --ramp 2:100");
		out.push_back(key);
	}
	return out;
}

core::Result<effects::Shot> makeShot(const std::string &preset, const PresetArgs &a,
                                     const effects::ShotContext &context)
{
	using namespace effects;
	// --ramp's speed keys (time_ramp, space_ramp); none: the preset's.
	const auto ramp = parseRamp(a.ramp);
	if (!ramp)
		return std::unexpected(ramp.error());
	if (preset == "frozen_moment") {
		FrozenMomentOptions o;
		o.time = a.time, o.from = a.from, o.to = a.to, o.fps = a.fps, o.name = a.name;
		if (a.duration)
			o.duration = *a.duration;
		return frozenMoment(context, o);
	}
	if (preset == "live_action") {
		LiveActionOptions o;
		o.from = a.from, o.to = a.to, o.start = a.start, o.fps = a.fps, o.name = a.name;
		if (a.duration)
			o.duration = *a.duration;
		if (a.speed >= 0)
			o.speed = a.speed;
		return liveAction(context, o);
	}
	if (preset == "stop_start") {
		StopStartOptions o;
		o.from = a.from, o.to = a.to, o.stopAt = a.time, o.fps = a.fps, o.name = a.name;
		if (a.speed >= 0)
			o.speed = a.speed;
		return stopStart(context, o);
	}
	if (preset == "slow_motion") {
		SlowMotionOptions o;
		o.factor = a.factor, o.camera = a.camera, o.to = a.to, o.start = a.start;
		o.duration = a.duration, o.fps = a.fps, o.name = a.name;
		return slowMotion(context, o);
	}
	if (preset == "time_ramp") {
		TimeRampOptions o;
		if (!ramp->empty())
			o.speed = *ramp;
		o.duration = a.duration, o.camera = a.camera, o.start = a.start, o.fps = a.fps;
		o.name = a.name;
		if (a.shutter >= 0)
			o.shutter = a.shutter;
		if (a.samples > 0)
			o.samples = a.samples;
		return timeRamp(context, o);
	}
	if (preset == "long_exposure") {
		LongExposureOptions o;
		o.camera = a.camera, o.to = a.to, o.window = a.window, o.start = a.start;
		o.duration = a.duration, o.fps = a.fps, o.name = a.name;
		if (a.samples > 0)
			o.samples = a.samples;
		if (a.speed >= 0)
			o.speed = a.speed;
		return longExposure(context, o);
	}
	if (preset == "multiple_exposure") {
		MultipleExposureOptions o;
		o.camera = a.camera, o.to = a.to, o.count = a.count, o.spacing = a.spacing;
		o.start = a.start, o.duration = a.duration, o.fps = a.fps, o.name = a.name;
		if (a.speed >= 0)
			o.speed = a.speed;
		return multipleExposure(context, o);
	}
	if (preset == "time_blur") {
		TimeBlurOptions o;
		o.camera = a.camera, o.start = a.start, o.duration = a.duration, o.fps = a.fps;
		o.name = a.name;
		if (a.shutter > 0)
			o.shutter = a.shutter;
		if (a.samples > 0)
			o.samples = a.samples;
		return timeBlur(context, o);
	}
	if (preset == "space_ramp") {
		SpaceRampOptions o;
		if (!ramp->empty())
			o.speed = *ramp;
		o.from = a.from, o.to = a.to, o.duration = a.duration, o.time = a.time;
		o.fps = a.fps, o.name = a.name;
		if (a.timeSpeed > 0)
			o.timeSpeed = a.timeSpeed;
		return spaceRamp(context, o);
	}
	if (preset == "motion_compensation") {
		MotionCompensationOptions o;
		auto region = parseRegion(a.region, a.anchor);
		if (!region)
			return std::unexpected(region.error());
		o.region = *region;
		o.camera = a.camera, o.start = a.start, o.duration = a.duration, o.fps = a.fps;
		o.name = a.name;
		if (a.speed >= 0)
			o.speed = a.speed;
		return motionCompensation(context, o);
	}
	if (preset == "restoration") {
		RestorationOptions o;
		o.camera = a.camera, o.frame = a.frame, o.mask = a.mask, o.fps = a.fps;
		o.name = a.name;
		return restoration(context, o);
	}
	if (preset == "space_blur") {
		SpaceBlurOptions o;
		o.from = a.from, o.to = a.to, o.time = a.time, o.fps = a.fps, o.name = a.name;
		if (a.duration)
			o.duration = *a.duration;
		if (a.samples > 0)
			o.samples = a.samples;
		return spaceBlur(context, o);
	}
	FrameRateConversionOptions o;
	o.camera = a.camera, o.name = a.name;
	if (a.fps > 0)
		o.fps = a.fps;
	return frameRateConversion(context, o);
}

int runShotNew(const std::string &preset, const PresetArgs &args)
{
	if (fs::exists(args.output))
		return fail(args.output.string() + ": exists already; choose another -o");
	auto tl = openTakeLattice(args.lattice);
	if (!tl)
		return fail(tl.error());
	auto context = effects::shotContext(*(*tl)->take, *(*tl)->lattice);
	if (!context)
		return fail(context.error());
	PresetArgs a = args;
	if (!a.mask.empty()) {
		// The renderer finds the mask from the shot file's folder.
		std::error_code ec;
		if (!fs::is_regular_file(a.mask, ec))
			return fail("--mask " + a.mask + ": no such image file");
		const fs::path folder = fs::absolute(args.output).parent_path();
		a.mask =
		        fs::absolute(a.mask).lexically_normal().lexically_relative(folder).string();
	}
	auto shot = makeShot(preset, a, *context);
	if (!shot)
		return fail(shot.error());
	if (auto ok = effects::saveShot(args.output, *shot); !ok)
		return fail(ok.error());
	std::printf("%s: %s, %d frames at %g fps (%.2f s), %dx%d, exposure %s\n",
	            args.output.c_str(), preset.c_str(), shot->frames, shot->fps,
	            shot->frames / shot->fps, shot->width, shot->height,
	            std::string(effects::exposureKindName(shot->exposure.kind)).c_str());
	return 0;
}

struct RenderArgs {
	fs::path shot;
	fs::path output;
	std::string renderer = "gl";
	bool noSolve = false;
	int jobs = 1;
	int crf = 18;
	std::string x264 = "medium";
	bool quiet = false;
	bool overwrite = false;
	std::string preset { core::presetName(core::kDefaultPreset) };
	std::vector<std::string> opt;
	std::string audio; ///< The camera whose sound the clip gets (empty: chosen).
	bool noAudio = false;
};

/// Creates the interpolator of \p name, falling back to the CPU.
core::Result<std::unique_ptr<effects::Interpolator>> interpolatorFor(const std::string &name,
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

/// The take's sound for \p shot as \p args ask (nothing for an image
/// sequence or --no-audio), said on stderr unless quiet.
core::Result<std::optional<effects::ShotAudio>> renderSound(const effects::Shot &shot,
                                                            const TakeLattice &tl,
                                                            const RenderArgs &args,
                                                            effects::ClipFormat format)
{
	const bool video = format == effects::ClipFormat::Mp4H264 ||
	                   format == effects::ClipFormat::MovProRes ||
	                   format == effects::ClipFormat::MkvFfv1;
	if (!video) {
		if (!args.audio.empty())
			return core::makeError(core::ErrorCode::InvalidArgument,
			                       "--audio " + args.audio + ": " +
			                               args.output.string() +
			                               " is an image sequence, which carries no "
			                               "sound (render an .mp4, .mov or .mkv)");
		return std::optional<effects::ShotAudio> {};
	}
	if (args.noAudio)
		return std::optional<effects::ShotAudio> {};
	auto sound = effects::shotAudio(*tl.take, *tl.lattice, shot, args.audio);
	if (!sound)
		return core::makeError(sound.error().code,
		                       (args.audio.empty() ? std::string("the take's sound: ")
		                                           : "--audio " + args.audio + ": ") +
		                               sound.error().message +
		                               " (--no-audio renders without)");
	if (!args.quiet) {
		if (!*sound) {
			std::fprintf(stderr, "render: no sound (no camera of the take has any)\n");
		} else {
			const effects::ShotAudio &a = **sound;
			std::string where =
			        "in the " + std::to_string(a.realTimeFrames) + " of " +
			        std::to_string(shot.frames) +
			        " frames that run at real-time speed, silence in the others";
			if (a.realTimeFrames == shot.frames)
				where = "in all " + std::to_string(shot.frames) +
				        " frames (they run at real-time speed)";
			else if (a.realTimeFrames == 0)
				where = "nowhere: no frame runs at real-time speed, the track is "
				        "silent";
			std::fprintf(stderr,
			             "render: sound from camera '%s' (%d Hz, %d channel%s) %s\n",
			             a.camera.c_str(), a.audio.sampleRate, a.audio.channels,
			             a.audio.channels == 1 ? "" : "s", where.c_str());
		}
	}
	return sound;
}

/// Renders \p shot (made for the take of \p tl) into \p args.output.
int renderShot(const effects::Shot &shot, TakeLattice &tl, const RenderArgs &args)
{
	const core::Lattice &lattice = *tl.lattice;
	if (auto ok = effects::checkShotAgainst(shot, tl.take->manifest(), lattice); !ok)
		return fail(args.shot.string() + ": " + ok.error().message);
	auto pairs = effects::shotPairs(lattice, shot);
	if (!pairs)
		return fail(args.shot.string() + ": " + pairs.error().message);
	const auto format = effects::clipFormatOf(args.output);
	if (!format)
		return fail(format.error());
	catchInterrupts();
	if (args.noSolve) {
		auto status = tl.fields->status(*pairs);
		if (!status)
			return fail(status.error());
		for (const auto &s : *status)
			if (s.state != core::EntryState::Done)
				return fail("--no-solve: the field of " +
				            tl.fields->describe(s.pair) + " (key " + s.key.hex +
				            ") is not in the cache");
	}
	auto sound = renderSound(shot, tl, args, *format);
	if (!sound)
		return fail(sound.error());
	auto interpolator = interpolatorFor(args.renderer, args.quiet);
	if (!interpolator)
		return fail(interpolator.error());

	effects::ClipSpec spec;
	spec.size = cv::Size(shot.width, shot.height);
	spec.fps = effects::FrameRate(shot.fps);
	spec.frames = shot.frames;
	spec.crf = args.crf;
	spec.preset = args.x264;
	spec.overwrite = args.overwrite;
	spec.metadata["timeslice:shot"] = effects::shotToJson(shot);
	spec.metadata["timeslice:take"] = shot.take.name;
	json audio = nullptr;
	if (*sound)
		audio = json { { "camera", (*sound)->camera },
			       { "sample_rate", (*sound)->audio.sampleRate },
			       { "channels", (*sound)->audio.channels },
			       { "real_time_frames", (*sound)->realTimeFrames } };
	const json sidecar {
		{ "format", "timeslice-clip" },
		{ "version", 1 },
		{ "timeslice", "0.1.0" },
		{ "clip", args.output.string() },
		{ "take", tl.take->dir().string() },
		{ "solver_preset", std::string(core::presetName(tl.fields->options().preset)) },
		{ "solver_options", core::describeSolverOptions(tl.fields->options()) },
		{ "renderer", (*interpolator)->description() },
		{ "audio", audio },
		{ "shot", json::parse(effects::shotToJson(shot)) }
	};
	// The writer puts the sidecar in place with the clip, never one without
	// the other; the output's name is checked before anything is solved.
	spec.sidecar = sidecar.dump(2) + "\n";
	auto writer =
	        effects::openClipWriter(args.output, spec, *sound ? &(*sound)->audio : nullptr);
	if (!writer)
		return fail(writer.error());
	if (!args.noSolve) {
		SolveProgressLine line(args.quiet, "render: solve");
		auto solved = tl.fields->solve(
		        *pairs, args.jobs, [&](const core::SolveProgress &p) { return line(p); });
		line.finish();
		if (!solved)
			return solved.error().code == core::ErrorCode::Cancelled
			               ? (std::fprintf(stderr,
			                               "timeslice: interrupted; %s not written\n",
			                               args.output.c_str()),
			                  130)
			               : fail(solved.error());
	}
	effects::ShotRenderer renderer(**interpolator, lattice, *tl.fields, !args.noSolve, {},
	                               args.shot.parent_path());
	// EXR, DPX and TIFF keep the accumulated samples' precision.
	const bool floatOut = *format == effects::ClipFormat::ExrSequence ||
	                      *format == effects::ClipFormat::DpxSequence ||
	                      *format == effects::ClipFormat::TiffSequence;
	const auto start = Clock::now();
	const bool tty = ::isatty(STDERR_FILENO);
	double last = -1;
	for (int f = 0; f < shot.frames; ++f) {
		if (interrupted()) {
			std::fprintf(stderr, "\ntimeslice: interrupted; %s not written\n",
			             args.output.c_str());
			return 130; // The writer removes its temporary file.
		}
		auto frame = renderer.renderFrame(shot, f);
		if (!frame)
			return fail(frame.error());
		cv::Mat out;
		if (floatOut)
			frame->convertTo(out, CV_32FC3, 1.0 / 255.0);
		else
			out = effects::toBgr8(*frame);
		if (auto ok = (*writer)->write(out); !ok)
			return fail(ok.error());
		const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
		if (!args.quiet && (f + 1 == shot.frames || elapsed - last > 0.25)) {
			last = elapsed;
			const double fps = (f + 1) / std::max(elapsed, 1e-9);
			std::fprintf(stderr, "%srender: frame %d/%d, %.2f fps, ETA %s%s",
			             tty ? "\r" : "", f + 1, shot.frames, fps,
			             formatDuration((shot.frames - f - 1) / fps).c_str(),
			             tty ? "   " : "\n");
		}
	}
	if (!args.quiet && tty)
		std::fputc('\n', stderr);
	if (interrupted()) {
		std::fprintf(stderr, "timeslice: interrupted; %s not written\n",
		             args.output.c_str());
		return 130;
	}
	if (auto ok = (*writer)->finish(); !ok)
		return fail(ok.error());
	if (!args.quiet)
		std::fprintf(stderr, "render: wrote %s and %s (%d frames, %zu views rendered)\n",
		             args.output.c_str(), effects::sidecarPath(args.output).c_str(),
		             shot.frames, renderer.samplesRendered());
	return 0;
}

int runRender(const RenderArgs &args)
{
	auto shot = effects::loadShot(args.shot);
	if (!shot)
		return fail(shot.error());
	LatticeArgs lattice;
	lattice.take = shot->take.path;
	lattice.preset = args.preset;
	lattice.opt = args.opt;
	if (lattice.take.is_relative() && !fs::exists(lattice.take))
		lattice.take = args.shot.parent_path() / lattice.take;
	auto tl = openTakeLattice(lattice);
	if (!tl)
		return fail(args.shot.string() + ": " + tl.error().message);
	return renderShot(*shot, **tl, args);
}

/// A contact sheet: every \p step-th frame, and the shot's path over the
/// lattice's nodes (s across, t down).
int runPreview(const fs::path &shotPath, const fs::path &output, int columns,
               const std::string &preset, bool quiet)
{
	auto shot = effects::loadShot(shotPath);
	if (!shot)
		return fail(shot.error());
	LatticeArgs la;
	la.take = shot->take.path;
	la.preset = preset;
	auto tl = openTakeLattice(la);
	if (!tl)
		return fail(shotPath.string() + ": " + tl.error().message);
	const core::Lattice &lattice = *(*tl)->lattice;
	if (auto ok = effects::checkShotAgainst(*shot, (*tl)->take->manifest(), lattice); !ok)
		return fail(shotPath.string() + ": " + ok.error().message);
	auto interpolator = interpolatorFor("gl", true);
	if (!interpolator)
		return fail(interpolator.error());
	effects::ShotRenderer renderer(**interpolator, lattice, *(*tl)->fields, true, {},
	                               shotPath.parent_path());
	const int tiles = std::min(shot->frames, columns * 3);
	const int thumbW = 240, thumbH = std::max(1, thumbW * shot->height / shot->width);
	const int rows = (tiles + columns - 1) / columns;
	const int plotH = 240;
	cv::Mat sheet(rows * (thumbH + 20) + plotH + 30, columns * thumbW, CV_8UC3,
	              cv::Scalar(32, 32, 32));
	for (int i = 0; i < tiles; ++i) {
		const int f = tiles == 1 ? 0 : i * (shot->frames - 1) / (tiles - 1);
		auto frame = renderer.renderFrame(*shot, f);
		if (!frame)
			return fail(frame.error());
		cv::Mat thumb;
		cv::resize(effects::toBgr8(*frame), thumb, cv::Size(thumbW, thumbH), 0, 0,
		           cv::INTER_AREA);
		const int x = (i % columns) * thumbW, y = (i / columns) * (thumbH + 20);
		thumb.copyTo(sheet(cv::Rect(x, y, thumbW, thumbH)));
		char label[64];
		std::snprintf(label, sizeof(label), "#%d s=%.2f t=%.3f", f, shot->sAt(f),
		              shot->tAt(f));
		cv::putText(sheet, label, cv::Point(x + 4, y + thumbH + 15),
		            cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(230, 230, 230), 1,
		            cv::LINE_AA);
		if (!quiet)
			std::fprintf(stderr, "preview: frame %d\n", f);
	}
	// The lattice: nodes as dots (s across, t down), the path in orange.
	const int top = rows * (thumbH + 20) + 10, w = sheet.cols - 40;
	const auto [s0, s1] = lattice.sRange();
	double t0 = 1e300, t1 = -1e300;
	for (std::size_t id = 0; id < lattice.nodeCount(); ++id) {
		t0 = std::min(t0, lattice.nodeTime(id));
		t1 = std::max(t1, lattice.nodeTime(id));
	}
	auto at = [&](double s, double t) {
		return cv::Point(
		        20 + static_cast<int>((s - s0) / std::max(s1 - s0, 1e-9) * w),
		        top + static_cast<int>((t - t0) / std::max(t1 - t0, 1e-9) * (plotH - 10)));
	};
	for (std::size_t id = 0; id < lattice.nodeCount(); ++id)
		cv::circle(sheet,
		           at(lattice.cameras()[lattice.node(id).camera].s, lattice.nodeTime(id)),
		           2, cv::Scalar(160, 160, 160), cv::FILLED);
	for (int f = 1; f < shot->frames; ++f)
		cv::line(sheet, at(shot->sAt(f - 1), shot->tAt(f - 1)),
		         at(shot->sAt(f), shot->tAt(f)), cv::Scalar(0, 140, 255), 2, cv::LINE_AA);
	if (auto ok = core::writeImage(output, sheet); !ok)
		return fail(ok.error());
	std::printf("%s: %d frames of %s over the lattice (s across, t down)\n", output.c_str(),
	            tiles, shotPath.c_str());
	return 0;
}

void addPresetOptions(CLI::App &cmd, PresetArgs &a, const std::string &preset)
{
	addLatticeOptions(cmd, a.lattice);
	cmd.add_option("-o,--output", a.output, "Shot file to write (.json; must not exist)")
	        ->required();
	cmd.add_option("--name", a.name, "Shot name");
	cmd.add_option("--fps", a.fps, "Output frames per second (default: the recording's)");
	if (preset != "restoration" && preset != "frame_rate_conversion")
		cmd.add_option("--duration", a.duration, "Output seconds");
	const bool sweeps = preset == "frozen_moment" || preset == "live_action" ||
	                    preset == "stop_start" || preset == "space_blur" ||
	                    preset == "space_ramp";
	if (sweeps) {
		cmd.add_option("--from", a.from, "Camera the view starts at (default: the first)");
		cmd.add_option("--to", a.to, "Camera the view ends at (default: the last)");
	} else {
		cmd.add_option("--camera", a.camera,
		               "Camera it is seen from (default: the middle one)");
		if (preset != "frame_rate_conversion" && preset != "time_blur" &&
		    preset != "time_ramp" && preset != "motion_compensation" &&
		    preset != "restoration")
			cmd.add_option("--to", a.to,
			               "Camera the view moves to (default: it stays)");
	}
	if (preset == "frozen_moment" || preset == "stop_start" || preset == "space_blur")
		cmd.add_option("--time", a.time,
		               "Scene time it freezes at, seconds (default: the middle)");
	if (preset == "space_ramp") {
		cmd.add_option("--time", a.time,
		               "Scene time of the first frame, seconds (default: the middle)");
		cmd.add_option("--time-speed", a.timeSpeed,
		               "Scene seconds per output second while the view sweeps (default "
		               "0: time frozen)");
	}
	if (preset != "frozen_moment" && preset != "stop_start" && preset != "space_blur" &&
	    preset != "frame_rate_conversion" && preset != "space_ramp" && preset != "restoration")
		cmd.add_option("--start", a.start, "Scene time of the first frame, seconds");
	if (preset == "live_action" || preset == "stop_start" || preset == "long_exposure" ||
	    preset == "multiple_exposure" || preset == "motion_compensation")
		cmd.add_option("--speed", a.speed, "Scene seconds per output second");
	if (preset == "slow_motion")
		cmd.add_option("--factor", a.factor, "How many times slower than real time")
		        ->capture_default_str();
	if (preset == "time_ramp")
		cmd.add_option(
		        "--ramp", a.ramp,
		        "Speed key OUTPUT_SECONDS:PERCENT (repeatable; default 0:100 1:10 2:100)");
	if (preset == "space_ramp")
		cmd.add_option("--ramp", a.ramp,
		               "Speed key of the view OUTPUT_SECONDS:PERCENT (repeatable; only the "
		               "ratios matter; default 0:100 1.5:10 3:100)");
	if (preset == "motion_compensation") {
		cmd.add_option("--region", a.region,
		               "X,Y,WIDTH,HEIGHT of the region that stays put, output pixels")
		        ->required();
		cmd.add_option("--anchor", a.anchor,
		               "Output second at which the region is where --region says")
		        ->capture_default_str();
	}
	if (preset == "restoration") {
		cmd.add_option("--frame", a.frame,
		               "The damaged frame: index in the camera's frames")
		        ->required();
		cmd.add_option("--mask", a.mask,
		               "Image of the damaged pixels (non-zero), the frame's size; stored "
		               "relative to the shot file's folder")
		        ->required();
	}
	if (preset == "long_exposure")
		cmd.add_option("--window", a.window, "Scene seconds each frame integrates")
		        ->capture_default_str();
	if (preset == "long_exposure" || preset == "time_blur" || preset == "time_ramp" ||
	    preset == "space_blur")
		cmd.add_option("--samples", a.samples, "Samples per frame");
	if (preset == "time_blur" || preset == "time_ramp")
		cmd.add_option("--shutter", a.shutter,
		               "Shutter in output frame intervals (time blur)");
	if (preset == "multiple_exposure") {
		cmd.add_option("--count", a.count, "Instants per frame")->capture_default_str();
		cmd.add_option("--spacing", a.spacing, "Scene seconds between instants")
		        ->capture_default_str();
	}
}

} // namespace

Command addShotCommand(CLI::App &app)
{
	CLI::App *cmd =
	        app.add_subcommand("shot", "Make shots (frozen moment, time ramp, ...) of a "
	                                   "take, and look at them before rendering");
	cmd->require_subcommand(1);
	CLI::App *make = cmd->add_subcommand("new", "Write a shot file from a preset");
	make->require_subcommand(1);
	static const std::vector<std::pair<std::string, std::string>> presets = {
		{ "frozen_moment",
		  "Bullet time: time stands still while the view sweeps between two "
		  "cameras (ease in and out)" },
		{ "live_action", "The view sweeps while time runs slowly" },
		{ "stop_start", "Time runs, stops while the view moves, then runs on" },
		{ "slow_motion", "Time runs FACTOR times slower, at a camera or moving" },
		{ "time_ramp", "The speed of time follows keys, e.g. 100 % -> 10 % -> 100 %" },
		{ "time_blur", "Motion blur over a shutter window of time" },
		{ "space_blur", "Blur along the camera path at frozen time" },
		{ "long_exposure", "Each frame integrates a window of scene time" },
		{ "multiple_exposure", "Each frame composites a few earlier instants" },
		{ "space_ramp", "The view's speed follows keys while time stands still or runs" },
		{ "motion_compensation",
		  "A region's own motion removed: it stays put while the rest moves" },
		{ "restoration", "A damaged region of one frame filled from its neighbours" },
		{ "frame_rate_conversion", "One camera at another frame rate (e.g. 25 -> 50 fps)" },
	};
	std::vector<std::pair<CLI::App *, std::string>> presetCmds;
	auto args = std::make_shared<PresetArgs>();
	for (const auto &[name, what] : presets) {
		CLI::App *p = make->add_subcommand(name, what);
		const std::string extra = name == "motion_compensation" ? " --region 120,40,64,64"
		                          : name == "restoration" ? " --frame 12 --mask scratch.png"
		                                                  : "";
		p->footer("Example:\n  timeslice shot new " + name + " takes/t1" + extra + " -o " +
		          name + ".json\n  timeslice shot preview " + name +
		          ".json -o sheet.png\n  timeslice render " + name + ".json -o " + name +
		          ".mp4");
		addPresetOptions(*p, *args, name);
		presetCmds.emplace_back(p, name);
	}
	auto previewShot = std::make_shared<fs::path>();
	auto previewOut = std::make_shared<fs::path>();
	auto previewColumns = std::make_shared<int>(4);
	CLI::App *preview = cmd->add_subcommand(
	        "preview", "A contact sheet of the shot's frames with its path drawn over the "
	                   "lattice, to look at before rendering");
	preview->add_option("shot", *previewShot, "Shot file")
	        ->required()
	        ->check(CLI::ExistingFile);
	preview->add_option("-o,--output", *previewOut, "Image to write (.png)")->required();
	preview->add_option("--columns", *previewColumns, "Frames per row (3 rows)")
	        ->check(CLI::Range(1, 16))
	        ->capture_default_str();
	auto previewPreset = std::make_shared<std::string>(core::presetName(core::kDefaultPreset));
	preview->add_option("--preset", *previewPreset,
	                    "Correspondence solver preset of the fields (as for render)")
	        ->check(CLI::IsMember({ "perceptual", "hybrid", "flow" }))
	        ->capture_default_str();
	return { cmd, [=] {
		        if (preview->parsed())
			        return runPreview(*previewShot, *previewOut, *previewColumns,
			                          *previewPreset, false);
		        for (const auto &[p, name] : presetCmds)
			        if (p->parsed())
				        return runShotNew(name, *args);
		        return 1;
		} };
}

Command addRenderCommand(CLI::App &app)
{
	auto args = std::make_shared<RenderArgs>();
	CLI::App *cmd = app.add_subcommand(
	        "render",
	        "Render a shot through its take's lattice into a clip: MP4 (H.264), MOV "
	        "(ProRes 422 HQ), MKV (FFV1), or an image sequence DIR/%04d.exr|dpx|tif|png");
	cmd->footer("Fields the shot needs and the cache lacks are solved first (only those: a "
	            "frozen moment needs one row of pairs). A sidecar CLIP.json records the shot, "
	            "the take, the solver, the renderer and the sound. Nothing is left under the "
	            "clip's or the sidecar's name if rendering fails or is interrupted.\n\n"
	            "Sound (MP4: AAC, MOV: PCM, MKV: FLAC; image sequences carry none): a "
	            "camera's recorded sound (<take>/<camera>/audio.wav, a file camera's or an "
	            "imported clip's), in sync where the shot's time runs at real-time speed "
	            "(within 2 %), silence where it does not (slow motion, a frozen moment, the "
	            "stop of a stop-start), with 5 ms fades where it starts and stops. A take "
	            "without sound gives a clip without it.\n\nExamples:\n"
	            "  timeslice render frozen.json -o frozen.mp4\n"
	            "  timeslice render stop_start.json -o stop_start.mov --audio cam3\n"
	            "  timeslice render ramp.json -o ramp/%04d.exr --renderer cpu");
	cmd->add_option("shot", args->shot, "Shot file (timeslice shot new)")->required();
	cmd->add_option("-o,--output", args->output, "Clip to write")->required();
	cmd->add_option("--renderer", args->renderer, "gl (CPU fallback) or cpu")
	        ->check(CLI::IsMember({ "gl", "cpu" }))
	        ->capture_default_str();
	cmd->add_flag("--no-solve", args->noSolve,
	              "Fail, naming the pair, when a field is not in the cache");
	cmd->add_option("-j,--jobs", args->jobs, "Pairs solved at once")
	        ->check(CLI::Range(1, 256))
	        ->capture_default_str();
	cmd->add_option("--crf", args->crf, "H.264 quality, 0 (lossless) to 51")
	        ->check(CLI::Range(0, 51))
	        ->capture_default_str();
	cmd->add_option("--x264-preset", args->x264, "H.264 speed preset")->capture_default_str();
	cmd->add_flag("--overwrite", args->overwrite, "Replace an existing clip");
	cmd->add_option("--preset", args->preset, "Correspondence solver preset of the fields")
	        ->check(CLI::IsMember({ "perceptual", "hybrid", "flow" }))
	        ->capture_default_str();
	cmd->add_option("--opt", args->opt, "Override one solver option, name=value (repeatable)");
	CLI::Option *audio =
	        cmd->add_option("--audio", args->audio,
	                        "Camera whose sound the clip gets (default: of the cameras with "
	                        "sound, the one nearest the shot's first view)");
	cmd->add_flag("--no-audio", args->noAudio, "A clip without sound")->excludes(audio);
	cmd->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
	return { cmd, [args] { return runRender(*args); } };
}

Command addDemoCommand(CLI::App &app)
{
	auto out = std::make_shared<fs::path>("timeslice-demo");
	auto frames = std::make_shared<int>(25);
	auto width = std::make_shared<int>(320);
	auto preset = std::make_shared<std::string>(core::presetName(core::kDefaultPreset));
	CLI::App *cmd = app.add_subcommand(
	        "demo", "Record a built-in virtual rig (8 unsynchronized cameras, a flash, real "
	                "photographs on its panels), align "
	                "it, and render a frozen moment, a time ramp and a long exposure");
	cmd->add_option("--out", *out,
	                "Folder for the take, the shots and the clips (must not "
	                "exist)")
	        ->capture_default_str();
	cmd->add_option("--frames", *frames,
	                "Frames per camera (25 fps; at least 20, so that the flash the take is "
	                "aligned by stands out of the moving scene)")
	        ->check(CLI::Range(20, 1000))
	        ->capture_default_str();
	cmd->add_option("--width", *width, "Frame width (16:9)")
	        ->check(CLI::Range(64, 1920))
	        ->capture_default_str();
	cmd->add_option("--preset", *preset, "Correspondence solver preset")
	        ->check(CLI::IsMember({ "perceptual", "hybrid", "flow" }))
	        ->capture_default_str();
	return { cmd, [=] {
		        if (fs::exists(*out))
			        return fail(out->string() +
			                    ": exists already; choose another --out");
		        const int w = *width / 2 * 2, h = (*width * 9 / 16) / 2 * 2;
		        // Real photographs on the panels and the background (Debian's
		        // opencv-doc), so that the clips look like footage.
		        const bool photos = std::ranges::all_of(
		                capture::openCvDocTextures(),
		                [](const std::string &f) { return fs::is_regular_file(f); });
		        if (!photos)
			        std::fprintf(stderr, "demo: opencv-doc's photographs are not "
			                             "installed; the scene keeps its procedural "
			                             "textures\n");
		        // The flash in the middle of the take (25 fps), so that every
		        // camera sees it rise and fall whatever --frames is.
		        std::string rigText =
		                "version: 1\nname: timeslice-demo\nrecording: { min_free_mb: 64 }\n"
		                "defaults: { backend: virtual, format: bgr8, size: [" +
		                std::to_string(w) + ", " + std::to_string(h) +
		                "], rate: 25, options: { seed: 11, objects: 4, step_deg: 4, paced: "
		                "false, flash: \"" +
		                std::to_string(*frames * 20 - 30) + "\", flash_ms: 60" +
		                std::string(photos ? ", textures: opencv-doc" : "") +
		                " } }\ncameras:\n";
		        const double offsets[] = { 0.0, 27.3, 8.9, 35.6, 14.2, 39.1, 3.7, 21.5 };
		        for (int c = 0; c < 8; ++c)
			        rigText += "  - { id: cam" + std::to_string(c) +
			                   ", position: " + std::to_string(c) +
			                   ", options: { start_offset_ms: " +
			                   std::to_string(offsets[c]) + " } }\n";
		        auto rig = capture::parseRig(rigText, "built-in demo rig");
		        if (!rig)
			        return fail(rig.error());
		        std::fprintf(stderr, "demo: recording 8 virtual cameras, %d frames each\n",
		                     *frames);
		        capture::RecorderOptions ro;
		        ro.maxFramesPerCamera = static_cast<std::uint64_t>(*frames);
		        ro.durationS = 60;
		        const fs::path take = *out / "take";
		        auto recorded = capture::record(*rig, take, ro);
		        if (!recorded)
			        return fail(recorded.error());
		        // Align by the flash, as a crew would with a flash or a clap.
		        {
			        auto reader = core::TakeReader::open(take);
			        if (!reader)
				        return fail(reader.error());
		        }
		        // The demo runs the commands a user would, from this binary.
		        const std::string self =
		                quoted(fs::read_symlink("/proc/self/exe").string());
		        std::fprintf(stderr, "demo: aligning by the flash\n");
		        if (std::system((self + " align " + quoted(take.string()) +
		                         " --method visual > /dev/null")
		                                .c_str()) != 0)
			        return fail("demo: alignment failed");
		        struct Clip {
			        std::string preset, extra;
		        };
		        const Clip clips[] = { { "frozen_moment", "--duration 2" },
			                       { "time_ramp",
			                         "--ramp 0:100 --ramp 0.4:20 --ramp 1.2:100" },
			                       { "long_exposure", "--window 0.3 --samples 24" } };
		        std::vector<std::string> written;
		        for (const auto &clip : clips) {
			        const fs::path shot = *out / (clip.preset + ".json");
			        const fs::path mp4 = *out / (clip.preset + ".mp4");
			        const std::string newCmd = self + " shot new " + clip.preset + " " +
			                                   quoted(take.string()) + " " +
			                                   clip.extra + " -o " +
			                                   quoted(shot.string()) + " > /dev/null";
			        if (std::system(newCmd.c_str()) != 0)
				        return fail("demo: shot " + clip.preset + " failed");
			        std::fprintf(stderr, "demo: rendering %s\n", mp4.c_str());
			        if (std::system((self + " render " + quoted(shot.string()) +
			                         " -o " + quoted(mp4.string()) +
			                         " --jobs 2 --preset " + *preset)
			                                .c_str()) != 0)
				        return fail("demo: rendering " + clip.preset + " failed");
			        written.push_back(mp4.string());
		        }
		        const fs::path sheet = *out / "frozen_moment_sheet.png";
		        if (std::system((self + " shot preview " +
		                         quoted((*out / "frozen_moment.json").string()) + " -o " +
		                         quoted(sheet.string()) + " --preset " + *preset +
		                         " > /dev/null 2>&1")
		                                .c_str()) != 0)
			        return fail("demo: contact sheet failed");
		        std::printf("demo: take %s\n", take.c_str());
		        for (const auto &w2 : written)
			        std::printf("demo: clip %s\n", w2.c_str());
		        std::printf("demo: contact sheet %s\n", sheet.c_str());
		        return 0;
		} };
}

} // namespace timeslice::app
