// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// capture_bench: records 4 and 8 paced cameras at 1080p30, 8-bit Bayer,
// written raw or as FFV1 (--codec), from the virtual backend and from Aravis' in-process fake
// camera (Fake_1, one instance per camera; the GigE fake on loopback can run
// only once per host), and reports per camera the frames written against
// the frames due, the drops, the CPU time per camera, and the writer's MB/s
// next to a plain sequential write measured in the same run on the same disk.
// With --codec ffv1 it also reports the bytes stored against the raw bytes
// (the compression ratio) and the MB/s reaching the disk.
//
//   capture_bench [--duration S] [--cameras 4,8] [--backends virtual,aravis]
//                 [--out DIR] [--rate R] [--size WxH] [--codec raw|ffv1]
//
// The default duration is short (3 s) so the program can run in CI; the
// 60-second figures are taken by hand: capture_bench --duration 60.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include "timeslice/capture/recorder.h"

namespace fs = std::filesystem;
using namespace timeslice;

namespace {

struct Args {
	double duration = 3;
	std::vector<int> cameras { 4, 8 };
	std::vector<std::string> backends { "virtual", "aravis" };
	fs::path out;
	double rate = 30;
	int width = 1920, height = 1080;
	std::string codec = "raw";
	std::vector<int> syncMs { 200 }; ///< recording.sync_interval_ms settings to compare.
};

double cpuSeconds()
{
	rusage u {};
	::getrusage(RUSAGE_SELF, &u);
	return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
	       static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

std::vector<std::string> splitList(const std::string &list)
{
	std::vector<std::string> out;
	for (std::size_t pos = 0; pos <= list.size();) {
		const std::size_t comma = std::min(list.find(',', pos), list.size());
		out.push_back(list.substr(pos, comma - pos));
		pos = comma + 1;
	}
	return out;
}

/// Writes 8 MB blocks to a file in \p dir for \p seconds (buffered, as the
/// recorder writes), then fsyncs; returns {buffered MB/s, MB/s including the fsync}.
std::pair<double, double> sequentialWrite(const fs::path &dir, double seconds)
{
	const fs::path file = dir / "sequential.bin";
	const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0)
		return { 0, 0 };
	std::vector<char> block(8 << 20);
	for (std::size_t i = 0; i < block.size(); ++i)
		block[i] = static_cast<char>(i * 31);
	const auto t0 = std::chrono::steady_clock::now();
	double elapsed = 0;
	std::uint64_t bytes = 0;
	while (elapsed < seconds) {
		const ssize_t n = ::write(fd, block.data(), block.size());
		if (n <= 0)
			break;
		bytes += static_cast<std::uint64_t>(n);
		elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
		                  .count();
	}
	::fsync(fd);
	const double withSync =
	        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
	::close(fd);
	fs::remove(file);
	return { static_cast<double>(bytes) / 1e6 / elapsed,
		 static_cast<double>(bytes) / 1e6 / withSync };
}

capture::Rig benchRig(const std::string &backend, int cameras, int syncMs, const Args &args)
{
	capture::Rig rig;
	rig.name = "bench-" + backend + "-" + std::to_string(cameras) + "cam-sync" +
	           std::to_string(syncMs);
	rig.recording.syncIntervalMs = syncMs;
	rig.recording.queueDepth = 32;
	rig.recording.minFreeMb = 2048;
	rig.recording.codec = args.codec;
	for (int i = 0; i < cameras; ++i) {
		capture::CameraConfig c;
		c.id = "cam" + std::to_string(i);
		c.backend = backend;
		c.format = core::PixelFormat::BayerRggb8;
		c.width = args.width;
		c.height = args.height;
		c.rate = args.rate;
		c.position = i;
		if (backend == "virtual")
			c.options = { { "seed", "11" },
				      { "layout", "line" },
				      { "jitter_us", "200" },
				      { "start_offset_ms", std::to_string(3.7 * i) } };
		else
			c.device = "Fake_1";
		rig.cameras.push_back(c);
	}
	rig.text = "# built by capture_bench\n";
	return rig;
}

bool parse(int argc, char **argv, Args &args)
{
	for (int i = 1; i < argc; ++i) {
		const std::string a = argv[i];
		const bool more = i + 1 < argc;
		if (a == "--duration" && more)
			args.duration = std::atof(argv[++i]);
		else if (a == "--rate" && more)
			args.rate = std::atof(argv[++i]);
		else if (a == "--out" && more)
			args.out = argv[++i];
		else if (a == "--size" && more) {
			if (std::sscanf(argv[++i], "%dx%d", &args.width, &args.height) != 2)
				return false;
		} else if (a == "--cameras" && more) {
			args.cameras.clear();
			for (const auto &n : splitList(argv[++i]))
				args.cameras.push_back(std::atoi(n.c_str()));
		} else if (a == "--backends" && more) {
			args.backends = splitList(argv[++i]);
		} else if (a == "--codec" && more) {
			args.codec = argv[++i];
		} else if (a == "--sync-ms" && more) {
			args.syncMs.clear();
			for (const auto &n : splitList(argv[++i]))
				args.syncMs.push_back(std::atoi(n.c_str()));
		} else
			return false;
	}
	return args.duration > 0 && args.rate > 0 && !args.cameras.empty() &&
	       (args.codec == "raw" || args.codec == "ffv1");
}

} // namespace

int main(int argc, char **argv)
{
	Args args;
	if (!parse(argc, argv, args)) {
		std::fprintf(stderr,
		             "usage: capture_bench [--duration S] [--cameras 4,8] "
		             "[--backends virtual,aravis] [--out DIR] [--rate R] [--size WxH] "
		             "[--codec raw|ffv1] [--sync-ms 0,200,1000]\n");
		return 2;
	}
	const bool ownOut = args.out.empty();
	if (ownOut)
		args.out =
		        fs::temp_directory_path() / ("capture_bench_" + std::to_string(::getpid()));
	std::error_code ec;
	fs::create_directories(args.out, ec);
	if (ec) {
		std::fprintf(stderr, "capture_bench: %s: %s\n", args.out.c_str(),
		             ec.message().c_str());
		return 1;
	}
	std::printf("capture_bench: %g s per run, %dx%d bayer_rggb8 %s at %g fps, takes in %s, "
	            "%u hardware threads\n",
	            args.duration, args.width, args.height, args.codec.c_str(), args.rate,
	            args.out.c_str(), std::thread::hardware_concurrency());
	const double seqSeconds = std::min(args.duration, 10.0);
	const auto [seqBuffered, seqSynced] = sequentialWrite(args.out, seqSeconds);
	std::printf("sequential write (%.0f s, 8 MB blocks): %.0f MB/s buffered, %.0f MB/s "
	            "including fsync\n",
	            seqSeconds, seqBuffered, seqSynced);

	int status = 0;
	const auto built = capture::backendNames();
	for (const auto &backend : args.backends)
		for (int cameras : args.cameras)
			for (int syncMs : args.syncMs) {
				if (std::find(built.begin(), built.end(), backend) == built.end()) {
					std::printf("%s: not in this build, skipped\n",
					            backend.c_str());
					break;
				}
				const capture::Rig rig = benchRig(backend, cameras, syncMs, args);
				const fs::path take = args.out / rig.name;
				fs::remove_all(take, ec);
				capture::RecorderOptions options;
				options.durationS = args.duration;
				const double cpu0 = cpuSeconds();
				const auto t0 = std::chrono::steady_clock::now();
				auto summary = capture::record(rig, take, options);
				const double wall = std::chrono::duration<double>(
				                            std::chrono::steady_clock::now() - t0)
				                            .count();
				const double cpu = cpuSeconds() - cpu0;
				if (!summary) {
					std::printf("%s, %d cameras: %s\n", backend.c_str(),
					            cameras, summary.error().message.c_str());
					status = 1;
					continue;
				}
				const double due = args.duration * args.rate;
				std::uint64_t bytes = 0, stored = 0, dropped = 0;
				std::printf("%s, %d cameras, sync_interval_ms %d (%s):\n",
				            backend.c_str(), cameras, syncMs,
				            summary->manifest.stopReason.c_str());
				for (const auto &c : summary->manifest.cameras) {
					bytes += c.frames *
					         core::frameBytes(c.format, c.width, c.height);
					dropped += c.dropped;
					stored += fs::file_size(
					        core::framesPath(take, c.id, args.codec), ec);
					std::printf(
					        "  %-6s %6llu frames (due %.0f)  %4llu dropped  "
					        "%llu "
					        "skipped\n",
					        c.id.c_str(),
					        static_cast<unsigned long long>(c.frames), due,
					        static_cast<unsigned long long>(c.dropped),
					        static_cast<unsigned long long>(c.sequenceGaps));
				}
				std::printf(
				        "  total %llu dropped; CPU %.2f s in %.2f s = %.0f%% of "
				        "one core, "
				        "%.0f%% "
				        "per camera; writer %.0f MB/s (%.0f%% of the buffered "
				        "sequential "
				        "write, %.0f%% with fsync)\n",
				        static_cast<unsigned long long>(dropped), cpu, wall,
				        100 * cpu / wall, 100 * cpu / wall / cameras,
				        static_cast<double>(bytes) / 1e6 / wall,
				        100 * static_cast<double>(bytes) / 1e6 / wall / seqBuffered,
				        100 * static_cast<double>(bytes) / 1e6 / wall / seqSynced);
				if (args.codec != "raw")
					std::printf("  %s: %.0f MB stored for %.0f MB of frames, "
					            "ratio %.2f; "
					            "%.0f MB/s to disk\n",
					            args.codec.c_str(),
					            static_cast<double>(stored) / 1e6,
					            static_cast<double>(bytes) / 1e6,
					            stored > 0 ? static_cast<double>(bytes) /
					                                 static_cast<double>(stored)
					                       : 0.0,
					            static_cast<double>(stored) / 1e6 / wall);
				std::fflush(stdout);
				fs::remove_all(take, ec);
			}
	if (ownOut)
		fs::remove_all(args.out, ec);
	return status;
}
