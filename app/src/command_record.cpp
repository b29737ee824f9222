// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice record RIG --duration S --out DIR [--take NAME]: records every
// camera of a rig into a new take, with a live status line on stderr.
#include <csignal>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>

#include <unistd.h>

#include "cli_common.h"
#include "commands.h"
#include "timeslice/capture/recorder.h"

namespace timeslice::app {

namespace {

volatile std::sig_atomic_t gInterrupted = 0;

void onInterrupt(int)
{
	gInterrupted = 1;
}

struct RecordArgs {
	std::string rig;
	double duration = 0;
	std::string out;
	std::string take;
	std::uint64_t maxFrames = 0;
	bool quiet = false;
};

std::string defaultTakeName(const capture::Rig &rig)
{
	const std::time_t now = std::time(nullptr);
	std::tm tm {};
	::gmtime_r(&now, &tm);
	char stamp[32];
	std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
	return (rig.name.empty() ? std::string("take") : rig.name) + "-" + stamp;
}

void printStatus(const capture::RecorderStatus &s, bool tty)
{
	std::string line;
	char part[160];
	std::snprintf(part, sizeof(part), "%6.1f s", s.elapsedS);
	line += part;
	for (const auto &c : s.cameras) {
		if (c.lost)
			std::snprintf(part, sizeof(part), " | %s LOST", c.id.c_str());
		else
			std::snprintf(part, sizeof(part), " | %s %5.1f fps %llu drop q%zu",
			              c.id.c_str(), c.fps,
			              static_cast<unsigned long long>(c.dropped), c.queueDepth);
		line += part;
	}
	std::snprintf(part, sizeof(part), " | %.1f MB/s | %.0f MB free", s.diskMBps,
	              static_cast<double>(s.freeBytes) / 1e6);
	line += part;
	if (tty)
		std::fprintf(stderr, "\r%s\033[K", line.c_str());
	else
		std::fprintf(stderr, "%s\n", line.c_str());
}

int runRecord(const RecordArgs &args)
{
	auto rig = capture::loadRig(args.rig);
	if (!rig)
		return fail(rig.error());
	const std::filesystem::path takeDir =
	        std::filesystem::path(args.out) /
	        (args.take.empty() ? defaultTakeName(*rig) : args.take);
	capture::RecorderOptions options;
	options.durationS = args.duration;
	options.maxFramesPerCamera = args.maxFrames;
	options.takeName = takeDir.filename().string();
	const bool tty = ::isatty(STDERR_FILENO) != 0;
	if (!args.quiet)
		options.onStatus = [tty](const capture::RecorderStatus &s) { printStatus(s, tty); };
	options.stopRequested = [] { return gInterrupted != 0; };
	gInterrupted = 0;
	std::signal(SIGINT, onInterrupt);
	std::signal(SIGTERM, onInterrupt);
	auto summary = capture::record(*rig, takeDir, options);
	std::signal(SIGINT, SIG_DFL);
	std::signal(SIGTERM, SIG_DFL);
	if (!args.quiet && tty)
		std::fprintf(stderr, "\n");
	if (!summary)
		return fail(summary.error());
	const auto &m = summary->manifest;
	std::printf("take %s: %s\n", summary->dir.c_str(), m.stopReason.c_str());
	for (const auto &c : m.cameras) {
		std::printf("  %-12s %8llu frames %6llu dropped %6llu skipped by the device%s\n",
		            c.id.c_str(), static_cast<unsigned long long>(c.frames),
		            static_cast<unsigned long long>(c.dropped),
		            static_cast<unsigned long long>(c.sequenceGaps),
		            c.lost ? "  LOST" : "");
		for (const auto &g : c.gaps)
			if (g.reason.starts_with("lost"))
				std::fprintf(
				        stderr,
				        "timeslice: warning: camera %s %s (after frame %llu)\n",
				        c.id.c_str(), g.reason.c_str(),
				        static_cast<unsigned long long>(g.afterSequence));
	}
	// Every write error surfaces, also one after which the take went on
	// (a camera's "lost" record, its sound, a failed free-space check).
	for (const auto &e : m.errors)
		std::fprintf(stderr, "timeslice: error: %s\n", e.c_str());
	// A take cut short by the disk is kept, but the run did not do what was asked.
	if (m.stopReason.starts_with("free space") || m.stopReason.starts_with("write failed")) {
		std::fprintf(stderr, "timeslice: error: recording stopped early: %s\n",
		             m.stopReason.c_str());
		return 2;
	}
	return m.errors.empty() ? 0 : 2;
}

} // namespace

Command addRecordCommand(CLI::App &app)
{
	auto args = std::make_shared<RecordArgs>();
	CLI::App *cmd = app.add_subcommand(
	        "record", "Record every camera of a rig into a new take folder (Ctrl-C stops "
	                  "cleanly); an existing take is never overwritten");
	cmd->add_option("rig", args->rig, "Rig file (rigs/*.yaml)")->required();
	cmd->add_option("--duration", args->duration, "Seconds to record (0: until Ctrl-C)")
	        ->check(CLI::Range(0.0, 1e7))
	        ->required();
	cmd->add_option("--out", args->out, "Folder that receives the take folder")->required();
	cmd->add_option("--take", args->take, "Take folder name (default: <rig name>-<UTC time>)");
	cmd->add_option("--max-frames", args->maxFrames, "Stop each camera after this many frames");
	cmd->add_flag("--quiet", args->quiet, "No status line");
	return { cmd, [args] { return runRecord(*args); } };
}

} // namespace timeslice::app
