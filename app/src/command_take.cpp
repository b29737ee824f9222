// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice take info DIR [--json] [--quick], timeslice take repair DIR,
// timeslice take frames DIR --camera C -o DIR2 and timeslice take export
// DIR --camera C -o out.mkv: what a take holds (and which frames are
// damaged), the repair of a take its recorder left open, its frames as
// images, and an FFV1 camera as a Matroska file.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "commands.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/take.h"

#ifdef TS_HAVE_FFMPEG
#include "timeslice/core/internal/libav.h"
#endif

namespace timeslice::app {

namespace {

namespace fs = std::filesystem;

/// Frame-interval statistics of one clock, in milliseconds.
struct IntervalStats {
	double mean = 0, stddev = 0, min = 0, max = 0;
	bool monotonic = true;
};

IntervalStats intervals(const std::vector<core::JournalRecord> &frames, bool device)
{
	IntervalStats s;
	if (frames.size() < 2)
		return s;
	std::vector<double> d;
	for (std::size_t i = 1; i < frames.size(); ++i) {
		const auto a = device ? frames[i - 1].deviceNs : frames[i - 1].hostNs;
		const auto b = device ? frames[i].deviceNs : frames[i].hostNs;
		s.monotonic = s.monotonic && b > a;
		d.push_back(static_cast<double>(b - a) / 1e6);
	}
	double sum = 0, sq = 0;
	for (double v : d)
		sum += v;
	s.mean = sum / static_cast<double>(d.size());
	for (double v : d)
		sq += (v - s.mean) * (v - s.mean);
	s.stddev = std::sqrt(sq / static_cast<double>(d.size()));
	s.min = *std::min_element(d.begin(), d.end());
	s.max = *std::max_element(d.begin(), d.end());
	return s;
}

nlohmann::json statsJson(const IntervalStats &s)
{
	return { { "mean_ms", s.mean },
		 { "stddev_ms", s.stddev },
		 { "min_ms", s.min },
		 { "max_ms", s.max },
		 { "monotonic", s.monotonic } };
}

int runInfo(const std::string &dir, bool json, bool verify)
{
	auto take = core::TakeReader::open(dir);
	if (!take)
		return fail(take.error());
	const auto &m = take->manifest();
	if (take->recording())
		std::fprintf(stderr,
		             "timeslice: note: %s is still being recorded (%s); this is what is "
		             "journalled so far\n",
		             dir.c_str(), take->recorder().c_str());
	if (!take->repairNote().empty())
		std::fprintf(stderr,
		             "timeslice: note: %s: %s (read in memory only; `timeslice take repair "
		             "%s` writes it)\n",
		             dir.c_str(), take->repairNote().c_str(), dir.c_str());
	std::size_t damagedTotal = 0;
	nlohmann::json out = { { "take", dir },
		               { "recording", take->recording() },
		               { "errors", m.errors },
		               { "name", m.name },
		               { "version", m.version },
		               { "start_time_utc", m.startTimeUtc },
		               { "complete", m.complete },
		               { "repaired", m.repaired },
		               { "stop_reason", m.stopReason },
		               { "storage", m.storage },
		               { "cameras", nlohmann::json::array() } };
	if (m.storage == "ffv1")
		out["codec"] = { { "name", "ffv1" },
			         { "version", m.ffv1.version },
			         { "context_model", m.ffv1.contextModel },
			         { "coder", m.ffv1.coder } };
	if (take->recording())
		out["recorder"] = take->recorder();
	if (!json) {
		std::printf("take %s (%s, %s), started %s, %s%s: %s\n", dir.c_str(), m.name.c_str(),
		            m.storage.c_str(), m.startTimeUtc.c_str(),
		            take->recording() ? "recording"
		            : m.complete      ? "complete"
		                              : "incomplete",
		            m.repaired ? ", repaired" : "",
		            take->recording() ? "still recording" : m.stopReason.c_str());
		for (const auto &e : m.errors)
			std::printf("  write error while recording: %s\n", e.c_str());
	}
	for (std::size_t i = 0; i < m.cameras.size(); ++i) {
		const auto &c = m.cameras[i];
		const auto frames = take->frames(i);
		const double duration = static_cast<double>(c.lastDeviceNs - c.firstDeviceNs) / 1e9;
		const IntervalStats dev = intervals(frames, true), host = intervals(frames, false);
		double offsetMs = 0; // mean host minus device time of arrival
		for (const auto &f : frames)
			offsetMs += static_cast<double>(f.hostNs - f.deviceNs) / 1e6;
		if (!frames.empty())
			offsetMs /= static_cast<double>(frames.size());
		nlohmann::json damaged = nlohmann::json::array();
		if (verify) {
			auto bad = take->damagedFrames(i);
			if (!bad)
				return fail(bad.error());
			for (const auto &r : *bad)
				damaged.push_back(r.sequence);
			damagedTotal += bad->size();
		}
		nlohmann::json gaps = nlohmann::json::array();
		for (const auto &g : c.gaps)
			gaps.push_back({ { "after_sequence", g.afterSequence },
			                 { "missing", g.missing },
			                 { "reason", g.reason } });
		out["cameras"].push_back(
		        { { "id", c.id },
		          { "backend", c.backend },
		          { "format", std::string(core::pixelFormatName(c.format)) },
		          { "width", c.width },
		          { "height", c.height },
		          { "rate", c.rate },
		          { "position", c.position },
		          { "frames", c.frames },
		          { "dropped", c.dropped },
		          { "sequence_gaps", c.sequenceGaps },
		          { "lost", c.lost },
		          { "first_sequence", c.firstSequence },
		          { "last_sequence", c.lastSequence },
		          { "duration_s", duration },
		          { "device_interval", statsJson(dev) },
		          { "host_interval", statsJson(host) },
		          { "host_minus_device_ms", offsetMs },
		          { "checksums", take->hasChecksums(i) },
		          { "damaged", damaged },
		          { "gaps", gaps } });
		if (!json) {
			std::printf("  %-10s %s %dx%d %s @ %g fps: %llu frames, %llu dropped, %llu "
			            "skipped by the device%s, %.3f s\n",
			            c.id.c_str(), c.backend.c_str(), c.width, c.height,
			            std::string(core::pixelFormatName(c.format)).c_str(), c.rate,
			            static_cast<unsigned long long>(c.frames),
			            static_cast<unsigned long long>(c.dropped),
			            static_cast<unsigned long long>(c.sequenceGaps),
			            c.lost ? ", LOST" : "", duration);
			std::printf("             device interval %.3f ms (sd %.3f, %.3f..%.3f)%s; "
			            "host "
			            "interval %.3f ms (sd %.3f)\n",
			            dev.mean, dev.stddev, dev.min, dev.max,
			            dev.monotonic ? "" : " NOT MONOTONIC", host.mean, host.stddev);
			for (const auto &g : c.gaps)
				std::printf(
				        "             gap after frame %llu: %llu missing (%s)\n",
				        static_cast<unsigned long long>(g.afterSequence),
				        static_cast<unsigned long long>(g.missing),
				        g.reason.c_str());
			if (!take->hasChecksums(i))
				std::printf(
				        "             no data checksums (take format %d): damage "
				        "cannot be told\n",
				        m.version);
			else if (!damaged.empty())
				std::printf("             DAMAGED frames (bytes do not match their "
				            "checksum): %s\n",
				            damaged.dump().c_str());
		}
	}
	if (json)
		std::printf("%s\n", out.dump(2).c_str());
	if (damagedTotal > 0) {
		std::fprintf(stderr,
		             "timeslice: error: %s holds %zu damaged frame(s); they are "
		             "never read as good\n",
		             dir.c_str(), damagedTotal);
		return 1;
	}
	return 0;
}

int runRepair(const std::string &dir)
{
	auto changes = core::repairTake(dir);
	if (!changes)
		return fail(changes.error());
	if (changes->empty())
		std::printf("%s: nothing to repair (its files agree with its manifest)\n",
		            dir.c_str());
	for (const auto &c : *changes)
		std::printf("repaired: %s\n", c.c_str());
	return 0;
}

struct ExportArgs {
	std::string dir;
	std::string camera;
	std::string out;
};

#ifdef TS_HAVE_FFMPEG

using core::internal::av::errorText;
using core::internal::av::OutputPtr;
using core::internal::av::PacketPtr;

/// Muxes one camera's FFV1 packets into Matroska, stream-copied: every
/// packet a key frame, timestamps from the device clock (relative to the
/// first frame).
int runExport(const ExportArgs &args)
{
	auto take = core::TakeReader::open(args.dir);
	if (!take)
		return fail(take.error());
	auto index = take->cameraIndex(args.camera);
	if (!index)
		return fail(index.error());
	if (take->manifest().storage != "ffv1")
		return fail(args.dir + ": stored " + take->manifest().storage +
		            "; export copies FFV1 packets (record with codec: ffv1, or use take "
		            "frames)");
	std::error_code ec;
	if (fs::exists(args.out, ec))
		return fail(args.out + ": exists already; export never overwrites");
	const auto &cam = take->manifest().cameras[*index];
	AVFormatContext *raw = nullptr;
	if (const int e =
	            avformat_alloc_output_context2(&raw, nullptr, "matroska", args.out.c_str());
	    e < 0)
		return fail(args.out + ": no Matroska muxer (" + errorText(e) + ")");
	OutputPtr out(raw);
	AVStream *stream = avformat_new_stream(out.get(), nullptr);
	PacketPtr packet(av_packet_alloc());
	if (!stream || !packet)
		return fail("out of memory");
	stream->codecpar->codec_type = AVMEDIA_TYPE_VIDEO;
	stream->codecpar->codec_id = AV_CODEC_ID_FFV1;
	stream->codecpar->width = cam.width;
	stream->codecpar->height = cam.height;
	stream->codecpar->format =
	        cam.format == core::PixelFormat::Bgr8 ? AV_PIX_FMT_0RGB32 : AV_PIX_FMT_GRAY8;
	stream->time_base = AVRational { 1, 1000 };
	if (const int e = avio_open(&out->pb, args.out.c_str(), AVIO_FLAG_WRITE); e < 0)
		return fail(args.out + ": cannot create (" + errorText(e) + ")");
	if (const int e = avformat_write_header(out.get(), nullptr); e < 0)
		return fail(args.out + ": cannot write the header (" + errorText(e) + ")");
	const auto frames = take->frames(*index);
	const std::int64_t firstNs = frames.empty() ? 0 : frames.front().deviceNs;
	std::int64_t lastPts = -1;
	for (const auto &r : frames) {
		// Checked against the journal: a damaged packet is never copied.
		auto stored = take->readStored(*index, r);
		if (!stored)
			return fail(stored.error());
		if (const int e = av_new_packet(packet.get(), static_cast<int>(r.size)); e < 0)
			return fail("out of memory (" + errorText(e) + ")");
		std::copy(stored->begin(), stored->end(), packet->data);
		// Matroska keeps milliseconds: two frames in the same millisecond
		// would share a timestamp, so a later one moves up by one.
		std::int64_t pts = av_rescale_q(r.deviceNs - firstNs,
		                                AVRational { 1, 1'000'000'000 }, stream->time_base);
		pts = std::max(pts, lastPts + 1);
		lastPts = pts;
		packet->pts = packet->dts = pts;
		packet->stream_index = stream->index;
		packet->flags |= AV_PKT_FLAG_KEY;
		if (const int e = av_interleaved_write_frame(out.get(), packet.get()); e < 0)
			return fail(args.out + ": cannot write frame " +
			            std::to_string(r.sequence) + " (" + errorText(e) + ")");
	}
	if (const int e = av_write_trailer(out.get()); e < 0)
		return fail(args.out + ": cannot finish (" + errorText(e) + ")");
	std::printf("exported %zu frames of camera %s to %s (FFV1 in Matroska, stream copy%s)\n",
	            frames.size(), args.camera.c_str(), args.out.c_str(),
	            cam.format == core::PixelFormat::BayerRggb8
	                    ? "; Bayer as its four colour planes, as stored"
	                    : "");
	return 0;
}

#else

int runExport(const ExportArgs &)
{
	return fail("take export needs FFmpeg's libavformat, which this build does not have");
}

#endif

struct FramesArgs {
	std::string dir;
	std::string camera;
	std::string out;
	std::string format = "png";
	std::uint64_t first = 0;
	std::uint64_t count = 0;
};

int runFrames(const FramesArgs &args)
{
	auto take = core::TakeReader::open(args.dir);
	if (!take)
		return fail(take.error());
	auto index = take->cameraIndex(args.camera);
	if (!index)
		return fail(index.error());
	const auto &cam = take->manifest().cameras[*index];
	std::vector<core::JournalRecord> frames = take->frames(*index);
	if (args.first >= frames.size() && !frames.empty())
		return fail("--first " + std::to_string(args.first) + ": camera " + args.camera +
		            " has " + std::to_string(frames.size()) + " frames");
	const std::size_t begin = std::min<std::size_t>(args.first, frames.size());
	const std::size_t end = args.count
	                                ? std::min<std::size_t>(begin + args.count, frames.size())
	                                : frames.size();
	auto name = [&](const core::JournalRecord &r) {
		char text[64];
		std::snprintf(text, sizeof(text), "frame_%08llu.%s",
		              static_cast<unsigned long long>(r.sequence), args.format.c_str());
		return fs::path(args.out) / text;
	};
	// Nothing is overwritten: refuse before writing the first file.
	for (std::size_t i = begin; i < end; ++i)
		if (fs::exists(name(frames[i])))
			return fail(name(frames[i]).string() +
			            ": exists already; choose another -o folder");
	std::error_code ec;
	fs::create_directories(args.out, ec);
	if (ec)
		return fail(args.out + ": cannot create (" + ec.message() + ")");
	for (std::size_t i = begin; i < end; ++i) {
		auto raw = take->readFrameMat(*index, frames[i]);
		if (!raw)
			return fail(raw.error());
		if (auto ok = core::writeImage(name(frames[i]), core::frameToBgr(cam.format, *raw));
		    !ok)
			return fail(ok.error());
	}
	std::printf("wrote %zu frames of camera %s to %s\n", end - begin, args.camera.c_str(),
	            args.out.c_str());
	return 0;
}

} // namespace

Command addTakeCommand(CLI::App &app)
{
	CLI::App *cmd = app.add_subcommand(
	        "take",
	        "Inspect a recorded take, repair one a recorder left open, export its frames");
	cmd->require_subcommand(1);
	auto infoDir = std::make_shared<std::string>();
	auto infoJson = std::make_shared<bool>(false);
	auto infoQuick = std::make_shared<bool>(false);
	CLI::App *info = cmd->add_subcommand(
	        "info",
	        "Per-camera frames, drops, gaps, duration, timestamp statistics and damaged "
	        "frames (every frame checked against its journal checksum). Never writes: a "
	        "take still being recorded is shown as far as it is journalled. Exit status "
	        "1 when a frame is damaged");
	info->add_option("dir", *infoDir, "Take folder")->required();
	info->add_flag("--json", *infoJson, "Machine-readable output");
	info->add_flag("--quick", *infoQuick,
	               "Do not read the frames to check their checksums (statistics only)");
	auto repairDir = std::make_shared<std::string>();
	CLI::App *repair = cmd->add_subcommand(
	        "repair",
	        "After a recorder that was killed or lost power: trim journal records without "
	        "their frame and torn bytes, and rewrite the manifest from the journals; keeps "
	        "every whole frame and says what it changed. Refused while the take is being "
	        "recorded");
	repair->add_option("dir", *repairDir, "Take folder")->required();
	auto framesArgs = std::make_shared<FramesArgs>();
	CLI::App *frames = cmd->add_subcommand("frames", "Write one camera's frames as images");
	frames->add_option("dir", framesArgs->dir, "Take folder")->required();
	frames->add_option("--camera", framesArgs->camera, "Camera id")->required();
	frames->add_option("-o,--out", framesArgs->out, "Output folder (created if missing)")
	        ->required();
	frames->add_option("--format", framesArgs->format, "Image format")
	        ->check(CLI::IsMember({ "png", "exr", "tif" }))
	        ->capture_default_str();
	frames->add_option("--first", framesArgs->first, "Index of the first frame to write");
	frames->add_option("--count", framesArgs->count, "Frames to write (0: all)");
	auto exportArgs = std::make_shared<ExportArgs>();
	CLI::App *exportCmd = cmd->add_subcommand(
	        "export", "Mux one camera of an ffv1 take into Matroska (packets copied)");
	exportCmd->add_option("dir", exportArgs->dir, "Take folder")->required();
	exportCmd->add_option("--camera", exportArgs->camera, "Camera id")->required();
	exportCmd->add_option("-o,--out", exportArgs->out, "Output .mkv (must not exist)")
	        ->required();
	return { cmd, [info, infoDir, infoJson, infoQuick, repair, repairDir, framesArgs, exportCmd,
		       exportArgs] {
		        if (info->parsed())
			        return runInfo(*infoDir, *infoJson, !*infoQuick);
		        if (repair->parsed())
			        return runRepair(*repairDir);
		        if (exportCmd->parsed())
			        return runExport(*exportArgs);
		        return runFrames(*framesArgs);
		} };
}

} // namespace timeslice::app
