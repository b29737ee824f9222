// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice align TAKE: puts the take's cameras on one clock, from their
// sound, from brightness events they all saw, or from their timestamps, and
// stores the offsets in the take (alignment.json).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.h"
#include "take_lattice.h"
#include "timeslice/core/alignment.h"
#include "timeslice/core/audio_sync.h"
#include "timeslice/core/camera_order.h"
#include "timeslice/core/visual_sync.h"

namespace timeslice::app {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

/// Frames are measured at this width at most (brightness is a mean: a
/// subsampled frame gives the same events and bounds the memory).
constexpr int kMeasureWidth = 320;

struct AlignArgs {
	fs::path take;
	std::string method = "auto";
	std::string reference;
	std::vector<std::string> set;
	std::vector<std::string> exclude;
	bool json = false;
	bool dryRun = false;
	double maxLagS = 10;
	std::string order; ///< "", "auto", or camera ids in rig order.
};

/// The cameras' order along the rig: given (--order CAM,CAM,...) or, for
/// "auto", estimated from each camera's first frame. Sets each camera's
/// position in \p alignment to its index in the order; returns the order.
core::Result<std::vector<std::string>>
placeCameras(const core::TakeReader &take, const std::string &order, core::TakeAlignment &alignment)
{
	std::vector<std::string> ids;
	if (order == "auto") {
		std::vector<cv::Mat> firsts;
		for (const auto &c : alignment.cameras) {
			auto index = take.cameraIndex(c.camera);
			if (!index)
				return std::unexpected(index.error());
			const auto frames = take.frames(*index);
			auto raw = take.readFrameMat(*index, frames.front());
			if (!raw)
				return std::unexpected(raw.error());
			firsts.push_back(
			        core::frameToBgr(take.manifest().cameras[*index].format, *raw));
			ids.push_back(c.camera);
		}
		auto path = core::estimateCameraOrder(firsts);
		if (!path)
			return std::unexpected(path.error());
		std::vector<std::string> ordered;
		for (std::size_t i : *path)
			ordered.push_back(ids[i]);
		ids = ordered;
	} else {
		for (std::size_t at = 0; at <= order.size();) {
			const std::size_t comma = std::min(order.find(',', at), order.size());
			ids.push_back(order.substr(at, comma - at));
			at = comma + 1;
		}
		for (const auto &c : alignment.cameras)
			if (std::find(ids.begin(), ids.end(), c.camera) == ids.end())
				return core::makeError(
				        core::ErrorCode::InvalidArgument,
				        "--order " + order + ": camera '" + c.camera +
				                "' is missing (name every camera with "
				                "frames once)");
		if (ids.size() != alignment.cameras.size())
			return core::makeError(
			        core::ErrorCode::InvalidArgument,
			        "--order " + order +
			                ": name every camera with frames exactly once");
	}
	for (std::size_t i = 0; i < ids.size(); ++i) {
		core::CameraAlignment *entry = alignment.find(ids[i]);
		if (!entry)
			return core::makeError(core::ErrorCode::InvalidArgument,
			                       "--order: no camera '" + ids[i] +
			                               "' with frames in " + take.dir().string());
		entry->position = static_cast<double>(i);
	}
	return ids;
}

/// The cameras of the take that hold frames and are not excluded, the
/// reference first.
core::Result<std::vector<std::size_t>> alignedCameras(const core::TakeReader &take,
                                                      const AlignArgs &args)
{
	const auto &cams = take.manifest().cameras;
	for (const auto &id : args.exclude)
		if (!take.cameraIndex(id))
			return std::unexpected(take.cameraIndex(id).error());
	std::vector<std::size_t> out;
	for (std::size_t c = 0; c < cams.size(); ++c)
		if (!take.frames(c).empty() && std::find(args.exclude.begin(), args.exclude.end(),
		                                         cams[c].id) == args.exclude.end())
			out.push_back(c);
	if (!args.reference.empty()) {
		auto ref = take.cameraIndex(args.reference);
		if (!ref)
			return core::makeError(core::ErrorCode::InvalidArgument,
			                       "--reference: " + ref.error().message);
		auto it = std::find(out.begin(), out.end(), *ref);
		if (it == out.end())
			return core::makeError(
			        core::ErrorCode::InvalidArgument,
			        "--reference " + args.reference +
			                ": the camera holds no frames or is excluded");
		std::rotate(out.begin(), it, it + 1);
	}
	if (out.size() < 2)
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       take.dir().string() +
		                               ": aligning needs at least two cameras with frames");
	return out;
}

/// One camera's offset found by a method, on the reference's clock.
struct Found {
	double offsetS = 0;
	double confidence = 0;
};

/// Offsets from the cameras' sound (<id>/audio.wav), reference first.
core::Result<std::vector<Found>> audioOffsets(const core::TakeReader &take,
                                              const std::vector<std::size_t> &cams, double maxLagS)
{
	std::vector<core::AudioTrack> tracks;
	for (std::size_t c : cams) {
		const auto &tc = take.manifest().cameras[c];
		const fs::path wav = take.dir() / tc.id / "audio.wav";
		std::error_code ec;
		if (!fs::exists(wav, ec))
			return core::makeError(core::ErrorCode::InvalidData,
			                       "no usable audio: camera '" + tc.id +
			                               "' has no sound (" + wav.string() +
			                               " does not exist)");
		auto track = core::decodeAudio(wav);
		if (!track)
			return std::unexpected(track.error());
		// The sound's first sample on the camera's local clock (device time
		// from its first frame).
		track->startS =
		        static_cast<double>(tc.audioStartNs - take.frames(c).front().deviceNs) *
		        1e-9;
		tracks.push_back(std::move(*track));
	}
	std::vector<Found> found { Found { 0, 1 } };
	for (std::size_t i = 1; i < tracks.size(); ++i) {
		auto offset = core::estimateAudioOffset(tracks[0], tracks[i], maxLagS);
		if (!offset)
			return core::makeError(offset.error().code,
			                       "camera '" + take.manifest().cameras[cams[i]].id +
			                               "': " + offset.error().message);
		// A sound at reference time r is at r + offsetS on this camera's
		// clock: this camera's local time plus -offsetS is the reference's.
		found.push_back(Found { -offset->offsetS, offset->confidence });
	}
	return found;
}

/// Offsets from brightness events (a flash, a light switched on).
core::Result<std::vector<Found>> visualOffsets(const core::TakeReader &take,
                                               const std::vector<std::size_t> &cams, bool quiet)
{
	std::vector<core::BrightnessSeries> series;
	for (std::size_t c : cams) {
		const auto &tc = take.manifest().cameras[c];
		const auto frames = take.frames(c);
		std::vector<cv::Mat> grey;
		std::vector<double> times;
		for (const auto &r : frames) {
			auto raw = take.readFrameMat(c, r);
			if (!raw)
				return std::unexpected(raw.error());
			// Subsampled, not averaged, so that every pixel kept is one the
			// sensor saw: pixels that clip in the flash stay recognisable
			// and are left out of the brightness.
			cv::Mat g = core::frameToBgr(tc.format, *raw);
			if (g.cols > kMeasureWidth)
				cv::resize(g, g,
				           cv::Size(kMeasureWidth,
				                    std::max(1, g.rows * kMeasureWidth / g.cols)),
				           0, 0, cv::INTER_NEAREST);
			grey.push_back(g);
			times.push_back(static_cast<double>(r.deviceNs - frames.front().deviceNs) *
			                1e-9);
		}
		// An unset exposure: the shutter open for the whole frame interval.
		double exposure = tc.exposureUs > 0 ? tc.exposureUs * 1e-6 : 0;
		if (exposure <= 0) {
			std::vector<double> dt;
			for (std::size_t k = 1; k < times.size(); ++k)
				dt.push_back(times[k] - times[k - 1]);
			std::sort(dt.begin(), dt.end());
			exposure =
			        dt.empty() ? (tc.rate > 0 ? 1.0 / tc.rate : 0) : dt[dt.size() / 2];
		}
		auto s = core::brightnessSeries(grey, times, exposure);
		if (!s)
			return core::makeError(s.error().code,
			                       "camera '" + tc.id + "': " + s.error().message);
		series.push_back(std::move(*s));
		if (!quiet)
			std::fprintf(stderr, "align: measured %zu frames of %s\n", frames.size(),
			             tc.id.c_str());
	}
	auto offsets = core::visualOffsets(series);
	if (!offsets) {
		// The estimator numbers the cameras; say which ids they are.
		std::string message = offsets.error().message, names;
		for (std::size_t i = 0; i < cams.size(); ++i)
			if (message.find("camera " + std::to_string(i)) != std::string::npos)
				names += (names.empty() ? "" : ", ") + std::string("camera ") +
				         std::to_string(i) + " is '" +
				         take.manifest().cameras[cams[i]].id + "'";
		if (!names.empty())
			message += " (" + names + ")";
		return core::makeError(offsets.error().code, message);
	}
	std::vector<Found> found;
	for (const auto &o : *offsets)
		found.push_back(Found { o.offsetS, o.confidence });
	return found;
}

int runAlign(const AlignArgs &args)
{
	auto take = core::TakeReader::open(args.take);
	if (!take)
		return fail(take.error());
	// Its frames still grow: an alignment of part of them would be stale.
	if (take->recording())
		return fail(args.take.string() + ": is being recorded (" + take->recorder() +
		            "); align it once the recording has stopped");
	auto current = core::loadAlignment(*take, args.take);
	if (!current)
		return fail(current.error());
	core::TakeAlignment alignment = *current;
	const bool onlySet = (!args.set.empty() || !args.order.empty()) && args.method == "auto";

	// Cameras the rig file did not place are ordered by their images.
	std::string order = args.order;
	const auto &manifestCams = take->manifest().cameras;
	if (order.empty() &&
	    std::none_of(manifestCams.begin(), manifestCams.end(),
	                 [](const core::TakeCamera &c) { return c.positionGiven; }))
		order = "auto";
	std::vector<std::string> placed;
	if (!order.empty()) {
		auto ids = placeCameras(*take, order, alignment);
		if (!ids)
			return fail(ids.error());
		placed = *ids;
	}

	std::string used;
	std::vector<std::string> notes;
	if (!onlySet) {
		auto cams = alignedCameras(*take, args);
		if (!cams)
			return fail(cams.error());
		core::TakeAlignment stamps = core::timestampAlignment(*take);
		std::vector<Found> found;
		core::AlignmentMethod method = core::AlignmentMethod::Timestamps;
		auto tryMethod = [&](const std::string &name) -> core::Result<void> {
			core::Result<std::vector<Found>> r =
			        name == "audio" ? audioOffsets(*take, *cams, args.maxLagS)
			                        : visualOffsets(*take, *cams, args.json);
			if (!r)
				return std::unexpected(r.error());
			found = std::move(*r);
			method = name == "audio" ? core::AlignmentMethod::Audio
			                         : core::AlignmentMethod::Visual;
			return {};
		};
		if (args.method == "audio" || args.method == "visual") {
			if (auto ok = tryMethod(args.method); !ok)
				return fail(ok.error());
		} else if (args.method == "auto") {
			// Sound first (sub-millisecond where every camera has it), then
			// brightness events, then the recorded timestamps.
			for (const char *name : { "audio", "visual" }) {
				auto ok = tryMethod(name);
				if (ok)
					break;
				notes.push_back(std::string(name) + ": " + ok.error().message);
			}
		}
		if (found.empty()) {
			for (std::size_t c : *cams) {
				const auto *s = stamps.find(take->manifest().cameras[c].id);
				found.push_back(Found { s ? s->offsetS : 0, 1 });
			}
		}
		// The earliest camera starts the common clock.
		double earliest = std::numeric_limits<double>::max();
		for (const auto &f : found)
			earliest = std::min(earliest, f.offsetS);
		for (std::size_t i = 0; i < cams->size(); ++i) {
			const std::string &id = take->manifest().cameras[(*cams)[i]].id;
			core::CameraAlignment *entry = alignment.find(id);
			if (!entry)
				continue;
			entry->offsetS = found[i].offsetS - earliest;
			entry->method = method;
			entry->confidence = std::clamp(found[i].confidence, 0.0, 1.0);
		}
		used = std::string(core::alignmentMethodName(method));
	}
	for (const std::string &assignment : args.set) {
		const auto eq = assignment.find('=');
		char *end = nullptr;
		const std::string id = assignment.substr(0, eq);
		const double ms = eq == std::string::npos
		                          ? std::nan("")
		                          : std::strtod(assignment.c_str() + eq + 1, &end);
		if (eq == std::string::npos || !end || *end != '\0' || !std::isfinite(ms))
			return fail("--set " + assignment + ": give CAM=MS, e.g. --set cam3=12.5");
		core::CameraAlignment *entry = alignment.find(id);
		if (!entry) {
			auto index = take->cameraIndex(id);
			return fail("--set " + assignment + ": " +
			            (index ? "camera '" + id + "' holds no frames"
			                   : index.error().message));
		}
		entry->offsetS = ms * 1e-3;
		entry->method = core::AlignmentMethod::Manual;
		entry->confidence = 1;
	}
	if (!args.dryRun)
		if (auto ok = core::saveAlignment(args.take, alignment); !ok)
			return fail(ok.error());

	if (args.json) {
		json cameras = json::array();
		for (const auto &c : alignment.cameras)
			cameras.push_back(json {
			        { "id", c.camera },
			        { "offset_ms", c.offsetS * 1e3 },
			        { "method", std::string(core::alignmentMethodName(c.method)) },
			        { "confidence", c.confidence } });
		std::printf("%s\n", json { { "take", args.take.string() },
		                           { "method", used.empty() ? "manual" : used },
		                           { "order", placed },
		                           { "notes", notes },
		                           { "saved", !args.dryRun },
		                           { "cameras", cameras } }
		                            .dump(2)
		                            .c_str());
		return 0;
	}
	for (const auto &n : notes)
		std::fprintf(stderr, "align: %s\n", n.c_str());
	if (!placed.empty())
		std::printf("camera order %s: %s (override with --order CAM,CAM,...)\n",
		            args.order.empty() || args.order == "auto"
		                    ? "estimated from image similarity (the rig gives no positions)"
		                    : "as given",
		            join(placed).c_str());
	std::printf("%s: %s\n", args.take.c_str(),
	            args.dryRun ? "alignment (not saved: --dry-run)"
	                        : ("alignment saved to " + core::alignmentPath(args.take).string())
	                                  .c_str());
	std::printf("  %-12s %12s  %-10s %s\n", "camera", "offset ms", "method", "confidence");
	for (const auto &c : alignment.cameras)
		std::printf("  %-12s %12.3f  %-10s %.2f\n", c.camera.c_str(), c.offsetS * 1e3,
		            std::string(core::alignmentMethodName(c.method)).c_str(), c.confidence);
	return 0;
}

} // namespace

Command addAlignCommand(CLI::App &app)
{
	auto args = std::make_shared<AlignArgs>();
	CLI::App *cmd = app.add_subcommand(
	        "align", "Put a take's cameras on one clock: estimate each camera's time offset "
	                 "and store it in the take (alignment.json; the recorded timestamps are "
	                 "never changed)");
	cmd->footer(
	        "Methods:\n"
	        "  audio       cross-correlation (GCC-PHAT) of the cameras' sound, "
	        "<cam>/audio.wav;\n"
	        "              sub-millisecond where every camera heard the same scene\n"
	        "  visual      global brightness events every camera saw (a flash, a "
	        "clapperboard,\n"
	        "              a light switched on), placed within each frame by how much of the\n"
	        "              event its exposure holds\n"
	        "  timestamps  the recorded timestamps (device clock where the cameras share one,\n"
	        "              the host's arrival times otherwise): what a take has by default\n"
	        "  auto        audio, else visual, else timestamps (the notes say why)\n\n"
	        "Examples:\n"
	        "  timeslice align takes/t1 --method visual\n"
	        "  timeslice align takes/t1 --set cam3=12.5      # one camera by hand, in ms\n"
	        "  timeslice lattice info takes/t1                 # the offsets in use");
	cmd->add_option("take", args->take, "Take folder")->required();
	cmd->add_option("--method", args->method, "auto, audio, visual or timestamps")
	        ->check(CLI::IsMember({ "auto", "audio", "visual", "timestamps" }))
	        ->capture_default_str();
	cmd->add_option("--set", args->set,
	                "Set camera CAM's offset by hand, CAM=MS (repeatable; alone, it keeps the "
	                "other cameras' offsets)");
	cmd->add_option("--order", args->order,
	                "The cameras' order along the rig, CAM,CAM,... or 'auto' (estimated from "
	                "image similarity; the default when the rig file places no camera)");
	cmd->add_option("--reference", args->reference,
	                "Camera the others are measured against (default: the first)");
	cmd->add_option("--exclude", args->exclude, "Leave camera CAM out (repeatable)");
	cmd->add_option("--max-lag", args->maxLagS, "Audio: largest offset searched, seconds")
	        ->check(CLI::PositiveNumber)
	        ->capture_default_str();
	cmd->add_flag("--dry-run", args->dryRun, "Estimate and report; store nothing");
	cmd->add_flag("--json", args->json, "Machine-readable output");
	return { cmd, [args] { return runAlign(*args); } };
}

} // namespace timeslice::app
