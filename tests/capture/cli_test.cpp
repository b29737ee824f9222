// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The capture commands run as a user would: timeslice cameras, record,
// take info and take frames; failures name the culprit and leave nothing.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "capture_test_support.h"
#include "test_support.h"
#include "timeslice/capture/source.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/take.h"

namespace fs = std::filesystem;

namespace {

/// A timeslice run: exit code, and stdout with stderr (or stdout alone).
struct CliRun {
	int exitCode = -1;
	std::string output; ///< stdout and stderr together (stdout alone when asked for).
	std::string out; ///< stdout alone (when asked for).
};

fs::path exe()
{
	return timeslice::test::builtProgram();
}

CliRun run(const std::string &args, bool stdoutOnly = false)
{
	const auto shell = timeslice::test::runShell(exe().string() + " " + args, stdoutOnly);
	CliRun r { shell.exitCode, shell.output, {} };
	if (stdoutOnly)
		r.out = r.output;
	return r;
}

class CaptureCli : public timeslice::test::ScratchDirTest
{
protected:
	std::string rigFile(const std::string &text)
	{
		return timeslice::test::writeFile(dir_ / "rig.yaml", text).string();
	}
	std::string takes() const { return (dir_ / "takes").string(); }
};

} // namespace

TEST_F(CaptureCli, CamerasListsTheVirtualBackend)
{
	const CliRun all = run("cameras");
	EXPECT_EQ(all.exitCode, 0) << all.output;
	EXPECT_NE(all.output.find("virtual"), std::string::npos);
	EXPECT_NE(all.output.find("bayer_rggb8"), std::string::npos);
	const CliRun bad = run("cameras --backend nosuch");
	EXPECT_NE(bad.exitCode, 0);
	EXPECT_NE(bad.output.find("unknown camera backend 'nosuch'"), std::string::npos)
	        << bad.output;
}

TEST_F(CaptureCli, RecordInfoAndFrames)
{
	const std::string rig = rigFile(timeslice::test::smallVirtualRig(2, "bayer_rggb8"));
	const CliRun rec = run("record " + rig + " --duration 10 --max-frames 6 --out " + takes() +
	                       " --take t1");
	ASSERT_EQ(rec.exitCode, 0) << rec.output;
	EXPECT_NE(rec.output.find("6 frames"), std::string::npos) << rec.output;
	const std::string take = takes() + "/t1";

	const CliRun info = run("take info " + take + " --json", true);
	ASSERT_EQ(info.exitCode, 0) << info.output;
	const auto json = nlohmann::json::parse(info.out);
	ASSERT_EQ(json["cameras"].size(), 2u);
	EXPECT_EQ(json["cameras"][1]["frames"], 6);
	EXPECT_EQ(json["cameras"][1]["dropped"], 0);
	EXPECT_TRUE(json["cameras"][1]["device_interval"]["monotonic"].get<bool>());
	EXPECT_NEAR(json["cameras"][1]["device_interval"]["mean_ms"].get<double>(), 1000.0 / 30,
	            0.5);
	EXPECT_TRUE(json["complete"].get<bool>());

	const CliRun text = run("take info " + take);
	EXPECT_EQ(text.exitCode, 0);
	EXPECT_NE(text.output.find("c1"), std::string::npos);

	const fs::path frames = dir_ / "frames";
	const CliRun exp = run("take frames " + take + " --camera c1 -o " + frames.string());
	ASSERT_EQ(exp.exitCode, 0) << exp.output;
	int count = 0;
	for (const auto &e : fs::directory_iterator(frames)) {
		auto image = timeslice::core::readImage(e.path());
		ASSERT_TRUE(image) << image.error().message;
		EXPECT_EQ(image->cols, 64);
		EXPECT_EQ(image->rows, 48);
		++count;
	}
	EXPECT_EQ(count, 6);
	// A second export into the same folder would overwrite: refused.
	const CliRun again = run("take frames " + take + " --camera c1 -o " + frames.string());
	EXPECT_NE(again.exitCode, 0);
	EXPECT_NE(again.output.find("exists already"), std::string::npos);
	const CliRun noCam =
	        run("take frames " + take + " --camera c9 -o " + (dir_ / "x").string());
	EXPECT_NE(noCam.exitCode, 0);
	EXPECT_NE(noCam.output.find("no camera 'c9' (cameras: c0, c1)"), std::string::npos)
	        << noCam.output;
	EXPECT_FALSE(fs::exists(dir_ / "x"));
}

TEST_F(CaptureCli, RecordNeverOverwritesATake)
{
	const std::string rig = rigFile(timeslice::test::smallVirtualRig(1));
	ASSERT_EQ(
	        run("record " + rig + " --duration 1 --max-frames 3 --out " + takes() + " --take t")
	                .exitCode,
	        0);
	const auto before = fs::file_size(takes() + "/t/c0/frames.raw");
	const CliRun second = run("record " + rig + " --duration 1 --max-frames 9 --out " +
	                          takes() + " --take t");
	EXPECT_NE(second.exitCode, 0);
	EXPECT_NE(second.output.find("never overwritten"), std::string::npos) << second.output;
	EXPECT_EQ(fs::file_size(takes() + "/t/c0/frames.raw"), before);
}

TEST_F(CaptureCli, BadRigsStartNothing)
{
	struct Case {
		std::string text, culprit;
	};
	const Case cases[] = {
		{ "version: 1\ncameras:\n  - id: a\n    size: [1, 2\n", "rig.yaml:5:" },
		{ "version: 1\ncameras:\n  - id: a\n    backend: gopro\n",
		  "rig.yaml:4:14: camera 'a': unknown backend 'gopro'" },
		{ "version: 1\ndefaults: { backend: virtual }\ncameras:\n  - id: a\n  - id: a\n",
		  "rig.yaml:5:9: camera 'a': duplicate camera id" },
		{ "version: 1\ndefaults: { backend: virtual }\ncameras:\n  - id: a\n    rate: -3\n",
		  "rig.yaml:5:11: camera 'a': rate" },
		{ "version: 1\ndefaults: { backend: virtual }\ncameras:\n  - id: a\n    device: "
		  "cam9\n",
		  "rig.yaml:5:13: camera 'a': virtual device 'cam9' does not exist" },
	};
	for (const auto &c : cases) {
		const std::string rig = rigFile(c.text);
		const CliRun r =
		        run("record " + rig + " --duration 1 --out " + takes() + " --take t");
		EXPECT_NE(r.exitCode, 0) << c.text;
		EXPECT_NE(r.output.find(c.culprit), std::string::npos) << r.output;
		EXPECT_FALSE(fs::exists(takes() + "/t")) << c.text;
	}
	const CliRun missing =
	        run("record " + (dir_ / "none.yaml").string() + " --duration 1 --out " + takes());
	EXPECT_NE(missing.exitCode, 0);
	EXPECT_NE(missing.output.find("none.yaml: no such rig file"), std::string::npos);
}

TEST_F(CaptureCli, UnreadableTakesAreNamed)
{
	const CliRun none = run("take info " + (dir_ / "nothing").string());
	EXPECT_NE(none.exitCode, 0);
	EXPECT_NE(none.output.find("nothing: no such take folder"), std::string::npos)
	        << none.output;
	fs::create_directories(dir_ / "fake");
	timeslice::test::writeFile(dir_ / "fake" / "manifest.json", "[1, 2");
	const CliRun bad = run("take info " + (dir_ / "fake").string());
	EXPECT_NE(bad.exitCode, 0);
	EXPECT_NE(bad.output.find("fake/manifest.json: corrupt take manifest"), std::string::npos)
	        << bad.output;
}

TEST_F(CaptureCli, SigintStopsARecordingCleanly)
{
	std::string text = timeslice::test::smallVirtualRig(2);
	text.replace(text.find("paced: false"), 12, "paced: true");
	const std::string rig = rigFile(text);
	const std::string take = takes() + "/t";
	const pid_t child = ::fork();
	ASSERT_GE(child, 0);
	if (child == 0) {
		const std::string bin = exe().string();
		::freopen("/dev/null", "w", stdout);
		::execl(bin.c_str(), bin.c_str(), "record", rig.c_str(), "--duration", "0", "--out",
		        takes().c_str(), "--take", "t", "--quiet", static_cast<char *>(nullptr));
		::_exit(127);
	}
	// Wait for frames on disk, then Ctrl-C.
	for (int i = 0; i < 1000; ++i) {
		std::error_code ec;
		const auto size = fs::file_size(timeslice::core::journalPath(take, "c1"), ec);
		if (!ec && size > 16 + 5 * 48)
			break;
		std::this_thread::sleep_for(std::chrono::milliseconds(10));
	}
	::kill(child, SIGINT);
	int status = 0;
	ASSERT_EQ(::waitpid(child, &status, 0), child);
	ASSERT_TRUE(WIFEXITED(status));
	EXPECT_EQ(WEXITSTATUS(status), 0);
	auto reader = timeslice::core::TakeReader::open(take);
	ASSERT_TRUE(reader) << reader.error().message;
	EXPECT_TRUE(reader->manifest().complete);
	EXPECT_EQ(reader->manifest().stopReason, "interrupted");
	EXPECT_TRUE(reader->repairNote().empty());
	EXPECT_GE(reader->manifest().cameras[1].frames, 5u);
}

TEST_F(CaptureCli, Ffv1TakeExportsToMatroskaThatDecodesToTheSameFrames)
{
	std::string text = timeslice::test::smallVirtualRig(1, "mono8");
	text.replace(text.find("recording: {"), 12, "recording: { codec: ffv1,");
	const std::string rig = rigFile(text);
	const CliRun rec = run("record " + rig + " --duration 10 --max-frames 8 --out " + takes() +
	                       " --take f");
	if (!timeslice::core::ffv1StorageAvailable()) {
		EXPECT_NE(rec.exitCode, 0);
		EXPECT_NE(rec.output.find("ffv1"), std::string::npos) << rec.output;
		return;
	}
	ASSERT_EQ(rec.exitCode, 0) << rec.output;
	const std::string take = takes() + "/f";
	const CliRun info = run("take info " + take + " --json", true);
	ASSERT_EQ(info.exitCode, 0) << info.output;
	const auto json = nlohmann::json::parse(info.out);
	EXPECT_EQ(json["storage"], "ffv1");
	EXPECT_EQ(json["codec"]["version"], 1);

	const fs::path mkv = dir_ / "c0.mkv";
	const CliRun exp = run("take export " + take + " --camera c0 -o " + mkv.string());
	ASSERT_EQ(exp.exitCode, 0) << exp.output;
	EXPECT_NE(exp.output.find("exported 8 frames"), std::string::npos) << exp.output;
	const CliRun again = run("take export " + take + " --camera c0 -o " + mkv.string());
	EXPECT_NE(again.exitCode, 0);
	EXPECT_NE(again.output.find("never overwrites"), std::string::npos) << again.output;

	// The Matroska file, read back through the file backend, holds the
	// take's frames bit-exact.
	auto reader = timeslice::core::TakeReader::open(take);
	ASSERT_TRUE(reader) << reader.error().message;
	const auto frames = reader->frames(0);
	ASSERT_EQ(frames.size(), 8u);
	timeslice::capture::CameraConfig c;
	c.id = "mkv";
	c.backend = "file";
	c.device = mkv.string();
	c.format = timeslice::core::PixelFormat::Mono8;
	c.width = 64;
	c.height = 48;
	c.rate = 30;
	c.options["paced"] = "false";
	auto source = timeslice::capture::openSource(c);
	ASSERT_TRUE(source) << source.error().message;
	ASSERT_TRUE((*source)->start());
	std::size_t n = 0;
	for (;;) {
		auto frame = (*source)->next();
		ASSERT_TRUE(frame) << frame.error().message;
		if (!*frame)
			break;
		ASSERT_LT(n, frames.size());
		auto stored = reader->readFrame(0, frames[n]);
		ASSERT_TRUE(stored);
		EXPECT_EQ((*frame)->data, *stored) << "frame " << n;
		++n;
	}
	(*source)->stop();
	EXPECT_EQ(n, frames.size());

	// A raw take has no packets to copy: refused, saying why.
	const std::string rawRig = rigFile(timeslice::test::smallVirtualRig(1, "mono8"));
	ASSERT_EQ(run("record " + rawRig + " --duration 10 --max-frames 2 --out " + takes() +
	              " --take r")
	                  .exitCode,
	          0);
	const CliRun raw =
	        run("take export " + takes() + "/r --camera c0 -o " + (dir_ / "r.mkv").string());
	EXPECT_NE(raw.exitCode, 0);
	EXPECT_NE(raw.output.find("stored raw"), std::string::npos) << raw.output;
	EXPECT_FALSE(fs::exists(dir_ / "r.mkv"));
}
