// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The capture commands run as a user would: timeslice cameras, record,
// take info and take frames; failures name the culprit and leave nothing.
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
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
		if (!ec && size > 16 + 5 * 56)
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

namespace {

/// Starts `timeslice record RIG --duration 0 --out DIR --take NAME --quiet`.
pid_t startRecording(const std::string &rig, const std::string &out, const std::string &take)
{
	const pid_t child = ::fork();
	if (child == 0) {
		const std::string bin = exe().string();
		::freopen("/dev/null", "w", stdout);
		::freopen("/dev/null", "w", stderr);
		::execl(bin.c_str(), bin.c_str(), "record", rig.c_str(), "--duration", "0", "--out",
		        out.c_str(), "--take", take.c_str(), "--quiet",
		        static_cast<char *>(nullptr));
		::_exit(127);
	}
	return child;
}

/// Waits until camera \p camera of \p take has journalled \p records.
bool waitForRecords(const fs::path &take, const std::string &camera, std::uintmax_t records)
{
	for (int i = 0; i < 2000; ++i) {
		std::error_code ec;
		const auto size = fs::file_size(timeslice::core::journalPath(take, camera), ec);
		if (!ec && size >= 16 + records * 56)
			return true;
		std::this_thread::sleep_for(std::chrono::milliseconds(10));
	}
	return false;
}

/// Whether \p output says "trimmed N<what>" for some number N.
bool saysTrimmed(const std::string &output, const std::string &what)
{
	const std::string word = "trimmed ";
	for (auto at = output.find(word); at != std::string::npos; at = output.find(word, at + 1)) {
		std::size_t end = at + word.size();
		while (end < output.size() && std::isdigit(static_cast<unsigned char>(output[end])))
			++end;
		if (end > at + word.size() && output.compare(end, what.size(), what) == 0)
			return true;
	}
	return false;
}

/// Every file under \p dir with its bytes.
std::map<std::string, std::string> filesOf(const fs::path &dir)
{
	std::map<std::string, std::string> files;
	for (const auto &e : fs::recursive_directory_iterator(dir))
		if (e.is_regular_file()) {
			std::ifstream in(e.path(), std::ios::binary);
			files[fs::relative(e.path(), dir).string()] =
			        std::string(std::istreambuf_iterator<char>(in),
			                    std::istreambuf_iterator<char>());
		}
	return files;
}

} // namespace

TEST_F(CaptureCli, TakeInfoOnALiveTakeChangesNothingAndASecondRecorderIsRefused)
{
	std::string text = timeslice::test::smallVirtualRig(2);
	text.replace(text.find("paced: false"), 12, "paced: true");
	const std::string rig = rigFile(text);
	const fs::path take = takes() + "/live";
	const pid_t child = startRecording(rig, takes(), "live");
	ASSERT_GT(child, 0);
	ASSERT_TRUE(waitForRecords(take, "c1", 3));
	for (int i = 0; i < 8; ++i) {
		const auto before = filesOf(take);
		const CliRun info = run("take info " + take.string());
		EXPECT_EQ(info.exitCode, 0) << info.output;
		EXPECT_NE(info.output.find("still being recorded (pid " + std::to_string(child)),
		          std::string::npos)
		        << info.output;
		// The recorder only appends: every byte seen before is still there.
		const auto after = filesOf(take);
		for (const auto &[name, bytes] : before) {
			ASSERT_TRUE(after.count(name)) << name << " vanished";
			ASSERT_EQ(after.at(name).substr(0, bytes.size()), bytes)
			        << name << " changed under take info";
		}
	}
	const CliRun second =
	        run("record " + rig + " --duration 1 --out " + takes() + " --take live --quiet");
	EXPECT_NE(second.exitCode, 0);
	EXPECT_NE(second.output.find("another recorder is writing this take (pid " +
	                             std::to_string(child)),
	          std::string::npos)
	        << second.output;
	const CliRun repair = run("take repair " + take.string());
	EXPECT_NE(repair.exitCode, 0);
	EXPECT_NE(repair.output.find("is being recorded"), std::string::npos) << repair.output;
	::kill(child, SIGINT);
	int status = 0;
	ASSERT_EQ(::waitpid(child, &status, 0), child);
	ASSERT_TRUE(WIFEXITED(status));
	EXPECT_EQ(WEXITSTATUS(status), 0);
	const CliRun done = run("take info " + take.string() + " --json", true);
	ASSERT_EQ(done.exitCode, 0) << done.output;
	const auto json = nlohmann::json::parse(done.out);
	EXPECT_FALSE(json["recording"].get<bool>());
	EXPECT_TRUE(json["complete"].get<bool>());
	EXPECT_TRUE(json["cameras"][0]["checksums"].get<bool>());
	EXPECT_TRUE(json["cameras"][0]["damaged"].empty());
}

TEST_F(CaptureCli, TakeRepairOfAKilledRecordingKeepsEveryWholeFrame)
{
	std::string text = timeslice::test::smallVirtualRig(2);
	text.replace(text.find("paced: false"), 12, "paced: true");
	const std::string rig = rigFile(text);
	const fs::path take = takes() + "/killed";
	const pid_t child = startRecording(rig, takes(), "killed");
	ASSERT_GT(child, 0);
	ASSERT_TRUE(waitForRecords(take, "c1", 5));
	::kill(child, SIGKILL);
	int status = 0;
	ASSERT_EQ(::waitpid(child, &status, 0), child);
	// Half a frame and a torn record, as a kill mid-write leaves them.
	std::ofstream(timeslice::core::framesPath(take, "c1"), std::ios::binary | std::ios::app)
	        << std::string(100, 'x');
	std::ofstream(timeslice::core::journalPath(take, "c1"), std::ios::binary | std::ios::app)
	        << "torn";
	auto reader = timeslice::core::TakeReader::open(take);
	ASSERT_TRUE(reader) << reader.error().message;
	const auto frames = reader->frames(1);
	ASSERT_GE(frames.size(), 5u);
	const CliRun repair = run("take repair " + take.string());
	ASSERT_EQ(repair.exitCode, 0) << repair.output;
	// (A kill that landed mid-write leaves more than what was added here.)
	EXPECT_TRUE(saysTrimmed(repair.output, " torn bytes")) << repair.output;
	EXPECT_TRUE(saysTrimmed(repair.output, " bytes after the last acknowledged frame"))
	        << repair.output;
	const CliRun info = run("take info " + take.string() + " --json", true);
	ASSERT_EQ(info.exitCode, 0) << info.output;
	const auto json = nlohmann::json::parse(info.out);
	EXPECT_EQ(json["cameras"][1]["frames"].get<std::size_t>(), frames.size());
	EXPECT_TRUE(json["repaired"].get<bool>());
	auto after = timeslice::core::TakeReader::open(take);
	ASSERT_TRUE(after);
	EXPECT_TRUE(after->repairNote().empty()) << after->repairNote();
	ASSERT_EQ(after->frames(1).size(), frames.size());
	for (std::size_t i = 0; i < frames.size(); ++i) {
		auto before = reader->readFrame(1, frames[i]);
		auto now = after->readFrame(1, after->frames(1)[i]);
		ASSERT_TRUE(before && now);
		EXPECT_EQ(*before, *now);
	}
	const CliRun nothing = run("take repair " + take.string());
	EXPECT_EQ(nothing.exitCode, 0);
	EXPECT_NE(nothing.output.find("nothing to repair"), std::string::npos) << nothing.output;
}

TEST_F(CaptureCli, AWriteErrorAfterTheFramesSurfacesInTheExitCodeAndTheManifest)
{
	if (!timeslice::test::hasBackend("file"))
		GTEST_SKIP() << "this build has no file backend (FFmpeg's libraries not found)";
	// A camcorder clip whose sound (10 s of 48 kHz stereo: a 3.8 MB WAV) is
	// larger than a file size limit of 1 MB, while its 3 frames are not: the
	// frames are written, the sound fails with EFBIG as on a full disk.
	const fs::path clip = dir_ / "clip.mkv";
	if (std::system(("ffmpeg -loglevel error -y -f lavfi -i testsrc=size=160x120:rate=25:"
	                 "duration=10 -f lavfi -i sine=frequency=440:sample_rate=48000:"
	                 "duration=10 -ac 2 -c:v ffv1 -pix_fmt bgr0 -c:a pcm_s16le " +
	                 clip.string())
	                        .c_str()) != 0)
		GTEST_SKIP() << "the ffmpeg command-line tool is not installed";
	const std::string rig = rigFile(
	        "version: 1\ncameras:\n  - { id: cam, backend: file, device: " + clip.string() +
	        ", format: bgr8, size: [160, 120], rate: 25, options: { paced: false } }\n");
	const auto r = timeslice::test::runShell(
	        "trap '' XFSZ; ulimit -f 1000; exec " + exe().string() + " record " + rig +
	        " --duration 10 --max-frames 3 --out " + takes() + " --take t --quiet");
	EXPECT_EQ(r.exitCode, 2) << r.output;
	EXPECT_NE(r.output.find("audio.wav: cannot write audio"), std::string::npos) << r.output;
	const fs::path take = takes() + "/t";
	EXPECT_FALSE(fs::exists(take / "cam" / "audio.wav")) << "never left half-written";
	auto reader = timeslice::core::TakeReader::open(take);
	ASSERT_TRUE(reader) << reader.error().message;
	ASSERT_EQ(reader->manifest().errors.size(), 1u);
	EXPECT_NE(reader->manifest().errors[0].find("audio.wav"), std::string::npos);
	EXPECT_EQ(reader->manifest().cameras[0].frames, 3u) << "the frames were kept";
	const CliRun info = run("take info " + take.string());
	EXPECT_NE(info.output.find("write error while recording"), std::string::npos)
	        << info.output;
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
