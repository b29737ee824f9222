// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// `timeslice render` under bad input, run as a user would: a malformed shot
// file, one from a future version, samples outside the lattice, a shot for
// another take, missing fields with --no-solve, an unwritable output, a full
// disk (a file size limit), a sidecar in the way or appearing meanwhile,
// Ctrl-C while solving and while rendering. Each ends with a clear error and
// a non-zero exit, and leaves nothing that looks finished: no clip, no
// sidecar, no temporary.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using timeslice::test::ShellRun;

std::string binary()
{
	return timeslice::test::builtProgram().string();
}

std::string quoted(const fs::path &p)
{
	// Built up in steps: GCC 12 warns falsely (-Wrestrict) on "'" + s + "'".
	std::string q(1, '\'');
	q.append(p.string());
	q.push_back('\'');
	return q;
}

ShellRun run(const std::string &args)
{
	return timeslice::test::runShell(binary() + " " + args);
}

json readJson(const fs::path &file)
{
	std::ifstream in(file);
	return json::parse(in);
}

void writeJson(const fs::path &file, const json &j)
{
	std::ofstream(file) << j.dump(2);
}

std::string readText(const fs::path &file)
{
	std::ifstream in(file);
	return { std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>() };
}

/// Everything under \p dir, hidden files included (relative names, folders
/// with a trailing '/').
std::set<std::string> filesUnder(const fs::path &dir)
{
	std::set<std::string> out;
	for (const auto &e : fs::recursive_directory_iterator(dir))
		out.insert(fs::relative(e.path(), dir).string() + (e.is_directory() ? "/" : ""));
	return out;
}

/// Fields in the take's cache (finished entries).
std::size_t cachedFields(const fs::path &take)
{
	std::size_t n = 0;
	if (fs::exists(take / "fields"))
		for (const auto &e : fs::recursive_directory_iterator(take / "fields"))
			n += e.path().extension() == ".exr";
	return n;
}

/// A render running in the background: its own process (no shell between),
/// stdout and stderr into a log.
class Background
{
public:
	Background(const std::vector<std::string> &args, const fs::path &log) : log_(log)
	{
		std::vector<std::string> all = { binary() };
		all.insert(all.end(), args.begin(), args.end());
		std::vector<char *> argv;
		for (auto &a : all)
			argv.push_back(a.data());
		argv.push_back(nullptr);
		const std::string logName = log.string();
		pid_ = ::fork();
		if (pid_ == 0) {
			const int fd = ::open(logName.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
			::dup2(fd, 1);
			::dup2(fd, 2);
			::execv(argv[0], argv.data());
			::_exit(127);
		}
	}
	~Background()
	{
		if (pid_ > 0 && !done_) {
			::kill(pid_, SIGKILL);
			wait();
		}
	}

	/// Whether it has exited (then exitCode() is set).
	bool poll()
	{
		if (done_)
			return true;
		int status = 0;
		if (::waitpid(pid_, &status, WNOHANG) == pid_)
			finish(status);
		return done_;
	}
	int wait()
	{
		int status = 0;
		if (!done_ && ::waitpid(pid_, &status, 0) == pid_)
			finish(status);
		return code_;
	}
	void signal(int sig) { ::kill(pid_, sig); }
	std::string output() const { return readText(log_); }

private:
	void finish(int status)
	{
		done_ = true;
		code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
	}

	fs::path log_;
	pid_t pid_ = -1;
	bool done_ = false;
	int code_ = -1;
};

class Render : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		take_ = record("t", 12);
		out_ = dir_ / "out";
		fs::create_directories(out_);
	}

	/// Records \p frames frames of a 3-camera virtual rig (160x96, 25 fps,
	/// unsynchronised) into take \p name under \p parent (default dir_).
	fs::path record(const std::string &name, int frames, fs::path parent = {})
	{
		if (parent.empty())
			parent = dir_;
		fs::create_directories(parent);
		const fs::path rig = parent / (name + ".yaml");
		std::ofstream(rig)
		        << "version: 1\nname: render-test\nrecording: { min_free_mb: 16 }\n"
		           "defaults: { backend: virtual, format: bgr8, size: [160, 96], rate: 25, "
		           "options: { seed: 11, objects: 4, step_deg: 4, paced: false } }\n"
		           "cameras:\n"
		           "  - { id: cam0, position: 0 }\n"
		           "  - { id: cam1, position: 1, options: { start_offset_ms: 27.3 } }\n"
		           "  - { id: cam2, position: 2, options: { start_offset_ms: 8.9 } }\n";
		const ShellRun r = run("record " + quoted(rig) + " --duration 30 --max-frames " +
		                       std::to_string(frames) + " --out " + quoted(parent) +
		                       " --take " + name);
		EXPECT_EQ(r.exitCode, 0) << r.output;
		return parent / name;
	}

	/// Writes shot \p name of \p take with `timeslice shot new PRESET ...`.
	fs::path shot(const std::string &name, const std::string &preset, const std::string &args,
	              const fs::path &take = {})
	{
		const fs::path file = dir_ / (name + ".json");
		const ShellRun r =
		        run("shot new " + preset + " " + quoted(take.empty() ? take_ : take) + " " +
		            args + " -o " + quoted(file));
		EXPECT_EQ(r.exitCode, 0) << r.output;
		return file;
	}

	/// A slow motion at cam1, 32 times slow: 11 pairs, 140 frames.
	fs::path slowShot() { return shot("slow", "slow_motion", "--factor 32 --camera cam1"); }

	/// `timeslice render SHOT -o OUT/CLIP --preset flow ARGS`.
	ShellRun render(const fs::path &shotFile, const std::string &clip,
	                const std::string &args = {})
	{
		return run("render " + quoted(shotFile) + " -o " + quoted(out_ / clip) +
		           " --preset flow " + args);
	}

	/// Expects a failed render: exit \p code (1: an error), every text of
	/// \p messages in its output, and the output folder as \p before.
	void expectRefused(const ShellRun &r, const std::vector<std::string> &messages,
	                   const std::set<std::string> &before = {}, int code = 1)
	{
		EXPECT_EQ(r.exitCode, code) << r.output;
		for (const auto &m : messages)
			EXPECT_NE(r.output.find(m), std::string::npos) << "'" << m << "' not in:\n"
			                                               << r.output;
		EXPECT_EQ(filesUnder(out_), before) << "the output folder changed";
	}

	/// Waits until a hidden temporary of \p clip in the output folder holds
	/// bytes, or \p job exits; true when the temporary was seen.
	bool awaitTemporary(Background &job, const std::string &clip, bool withBytes)
	{
		// The writers' temporaries: ".<stem>.tmp-<pid>-<n><extension>".
		std::string prefix(1, '.');
		prefix.append(fs::path(clip).stem().string());
		prefix.append(".tmp-");
		while (!job.poll()) {
			for (const auto &e : fs::directory_iterator(out_)) {
				std::error_code ec;
				if (e.path().filename().string().rfind(prefix, 0) == 0 &&
				    (!withBytes || fs::file_size(e.path(), ec) > 0))
					return true;
			}
			std::this_thread::sleep_for(std::chrono::milliseconds(2));
		}
		return false;
	}

	fs::path take_;
	fs::path out_;
};

} // namespace

TEST_F(Render, MalformedShotFiles)
{
	const json good = readJson(slowShot());
	const std::string text = good.dump(2);
	std::ofstream(dir_ / "cut.json") << text.substr(0, text.size() / 2);
	expectRefused(run("render " + quoted(dir_ / "cut.json") + " -o " + quoted(out_ / "a.mp4")),
	              { "cut.json", "not valid JSON" });
	std::ofstream(dir_ / "empty.json");
	expectRefused(
	        run("render " + quoted(dir_ / "empty.json") + " -o " + quoted(out_ / "a.mp4")),
	        { "empty.json" });
	writeJson(dir_ / "other.json", json { { "format", "timeslice-clip" }, { "version", 1 } });
	expectRefused(
	        run("render " + quoted(dir_ / "other.json") + " -o " + quoted(out_ / "a.mp4")),
	        { "other.json" });
	json missing = good;
	missing.erase("time");
	writeJson(dir_ / "missing.json", missing);
	expectRefused(
	        run("render " + quoted(dir_ / "missing.json") + " -o " + quoted(out_ / "a.mp4")),
	        { "missing.json", "\"time\"" });
	json wrongType = good;
	wrongType["frames"] = "many";
	writeJson(dir_ / "type.json", wrongType);
	expectRefused(run("render " + quoted(dir_ / "type.json") + " -o " + quoted(out_ / "a.mp4")),
	              { "type.json", "frames" });
	expectRefused(
	        run("render " + quoted(dir_ / "absent.json") + " -o " + quoted(out_ / "a.mp4")),
	        { "absent.json" });
	EXPECT_EQ(cachedFields(take_), 0u) << "nothing was solved";
}

TEST_F(Render, ShotFromAFutureVersion)
{
	json future = readJson(slowShot());
	future["version"] = 2;
	writeJson(dir_ / "future.json", future);
	expectRefused(
	        run("render " + quoted(dir_ / "future.json") + " -o " + quoted(out_ / "a.mp4")),
	        { "future.json", "newer Timeslice", "version 2" });
}

TEST_F(Render, SamplesOutsideTheLattice)
{
	const json good = readJson(slowShot());
	// Consistent in itself (its keys inside its own limits), but the limits
	// reach past the lattice: in time, and in s.
	json late = good;
	late["limits"]["t_max"] = 100.0;
	late["time"].back()["value"] = 100.0;
	writeJson(dir_ / "late.json", late);
	expectRefused(render(dir_ / "late.json", "a.mp4"), { "late.json", "outside the lattice" });
	json wide = good;
	wide["limits"]["s_max"] = 10.0;
	wide["camera"] =
	        json::array({ { { "at", 0.0 }, { "value", 9.0 }, { "easing", "linear" } } });
	writeJson(dir_ / "wide.json", wide);
	expectRefused(render(dir_ / "wide.json", "a.mp4"), { "wide.json", "outside the lattice" });
	// And a key outside the shot's own limits.
	json loose = good;
	loose["time"].back()["value"] = good["limits"]["t_max"].get<double>() + 1;
	writeJson(dir_ / "loose.json", loose);
	expectRefused(render(dir_ / "loose.json", "a.mp4"), { "loose.json", "outside the limits" });
	EXPECT_EQ(cachedFields(take_), 0u);
}

TEST_F(Render, ShotForAnotherTake)
{
	const fs::path slow = slowShot();
	const fs::path other = record("u", 12);
	json elsewhere = readJson(slow);
	elsewhere["take"]["path"] = other.string();
	writeJson(dir_ / "elsewhere.json", elsewhere);
	expectRefused(render(dir_ / "elsewhere.json", "a.mp4"),
	              { "elsewhere.json", "made for take 't'" });
	// A take of the same name recorded at another time.
	const fs::path twin = record("t", 12, dir_ / "again");
	json same = readJson(slow);
	same["take"]["path"] = twin.string();
	same["take"]["start_time_utc"] = "2001-01-01T00:00:00Z";
	writeJson(dir_ / "twin.json", same);
	expectRefused(render(dir_ / "twin.json", "a.mp4"), { "twin.json", "2001-01-01" });
	// A take that is not there.
	json gone = readJson(slow);
	gone["take"]["path"] = (dir_ / "nowhere").string();
	writeJson(dir_ / "gone.json", gone);
	expectRefused(render(dir_ / "gone.json", "a.mp4"), { "gone.json", "nowhere" });
	EXPECT_EQ(cachedFields(other), 0u);
	EXPECT_EQ(cachedFields(twin), 0u);
}

TEST_F(Render, MissingFieldsWithNoSolve)
{
	const fs::path slow = slowShot();
	expectRefused(render(slow, "a.mp4", "--no-solve"),
	              { "--no-solve: the field of", "is not in the cache" });
	EXPECT_EQ(cachedFields(take_), 0u);
	// Solved, the same render succeeds without solving.
	{
		const ShellRun done = render(slow, "b.mkv", "-q");
		ASSERT_EQ(done.exitCode, 0) << done.output;
	}
	const ShellRun again = render(slow, "c.mkv", "--no-solve -q");
	EXPECT_EQ(again.exitCode, 0) << again.output;
	EXPECT_TRUE(fs::exists(out_ / "c.mkv"));
}

TEST_F(Render, UnwritableOutput)
{
	const fs::path slow = slowShot();
	// Checked before anything is solved.
	expectRefused(render(slow, "missing/a.mp4"), { "missing/a.mp4", "does not exist" });
	expectRefused(run("render " + quoted(slow) + " -o /proc/timeslice-render-test.mp4"),
	              { "/proc/timeslice-render-test.mp4", "cannot create a file" });
	fs::create_directories(out_ / "folder.mkv");
	expectRefused(render(slow, "folder.mkv"), { "folder.mkv" }, { "folder.mkv/" });
	expectRefused(render(slow, "a.avi"), { "a.avi", "unknown clip format" }, { "folder.mkv/" });
	fs::remove(out_ / "folder.mkv");
	EXPECT_EQ(cachedFields(take_), 0u) << "the output is checked before any solve";
	if (::geteuid() == 0) {
		std::printf("running as root: the read-only folder case is left out (root writes "
		            "there anyway)\n");
	} else {
		// A folder without write permission.
		fs::create_directories(out_ / "ro");
		fs::permissions(out_ / "ro", fs::perms::owner_read | fs::perms::owner_exec);
		expectRefused(render(slow, "ro/a.mp4"), { "ro/a.mp4" }, { "ro/" });
		fs::permissions(out_ / "ro", fs::perms::owner_all);
	}
}

TEST_F(Render, FullDisk)
{
	// The fields first; then a file size limit of 100 to 200 KB (512- or
	// 1024-byte blocks, as the shell counts) stops the clip halfway with
	// EFBIG, as a full disk would with ENOSPC: the write fails, the signal
	// that would kill the process is ignored.
	const fs::path slow = slowShot();
	{
		const ShellRun done = render(slow, "whole.mkv", "-q");
		ASSERT_EQ(done.exitCode, 0) << done.output;
	}
	ASSERT_GT(fs::file_size(out_ / "whole.mkv"), 1'000'000u);
	const auto before = filesUnder(out_);
	// (MKV and MOV: megabytes; each image of a sequence, or this MP4, stays
	// below the limit.)
	for (const char *clip : { "full.mkv", "full.mov" }) {
		const ShellRun r = timeslice::test::runShell("trap '' XFSZ; ulimit -f 200; exec " +
		                                             binary() + " render " + quoted(slow) +
		                                             " -o " + quoted(out_ / clip) +
		                                             " --preset flow --no-solve -q");
		expectRefused(r, { "File too large" }, before);
	}
	EXPECT_EQ(readJson(out_ / "whole.mkv.json")["shot"]["frames"], readJson(slow)["frames"]);
}

TEST_F(Render, SidecarInTheWay)
{
	const fs::path slow = slowShot();
	// There before: refused before anything is rendered, and left as it was.
	std::ofstream(out_ / "a.mp4.json") << "someone else's";
	expectRefused(render(slow, "a.mp4"), { "a.mp4.json", "exists" }, { "a.mp4.json" });
	EXPECT_EQ(readText(out_ / "a.mp4.json"), "someone else's");
	std::ofstream(out_ / "seq.png.json") << "someone else's";
	expectRefused(render(slow, "seq_%04d.png"), { "seq.png.json", "exists" },
	              { "a.mp4.json", "seq.png.json" });
	fs::remove(out_ / "a.mp4.json");
	fs::remove(out_ / "seq.png.json");
	EXPECT_EQ(cachedFields(take_), 0u) << "refused before any solve";

	// Appearing while the clip is rendered: the clip is not put in place.
	{
		const ShellRun done = render(slow, "solved.mkv", "-q");
		ASSERT_EQ(done.exitCode, 0) << done.output;
	}
	const std::set<std::string> before = filesUnder(out_);
	Background job({ "render", slow.string(), "-o", (out_ / "b.mkv").string(), "--preset",
	                 "flow", "--no-solve" },
	               dir_ / "b.log");
	ASSERT_TRUE(awaitTemporary(job, "b.mkv", true)) << job.output();
	std::ofstream(out_ / "b.mkv.json") << "someone else's";
	EXPECT_EQ(job.wait(), 1) << job.output();
	EXPECT_NE(job.output().find("b.mkv.json: appeared while the clip was written"),
	          std::string::npos)
	        << job.output();
	std::set<std::string> expected = before;
	expected.insert("b.mkv.json");
	EXPECT_EQ(filesUnder(out_), expected) << "no clip, no temporary";
	EXPECT_EQ(readText(out_ / "b.mkv.json"), "someone else's");
}

TEST_F(Render, CtrlCWhileRendering)
{
	const fs::path slow = slowShot();
	{
		const ShellRun done = render(slow, "solved.mkv", "-q");
		ASSERT_EQ(done.exitCode, 0) << done.output;
	}
	const std::set<std::string> before = filesUnder(out_);
	for (const std::string clip : { "c.mkv", "c.mp4", "c_%04d.exr" }) {
		Background job({ "render", slow.string(), "-o", (out_ / clip).string(), "--preset",
		                 "flow", "--no-solve" },
		               dir_ / "c.log");
		// Halfway: frames are in the temporary (the first image of a sequence).
		const std::string first = clip.find('%') == std::string::npos ? clip : "c_0001.exr";
		ASSERT_TRUE(awaitTemporary(job, first, true)) << job.output();
		job.signal(SIGINT);
		EXPECT_EQ(job.wait(), 130) << job.output();
		EXPECT_NE(job.output().find("interrupted"), std::string::npos) << job.output();
		EXPECT_EQ(filesUnder(out_), before) << clip << ": nothing left";
	}
}

TEST_F(Render, CtrlCWhileSolving)
{
	// The default preset's solve is the slow part here; the clip's
	// temporary exists from before it starts.
	const fs::path slow = slowShot();
	Background job({ "render", slow.string(), "-o", (out_ / "s.mp4").string() },
	               dir_ / "s.log");
	ASSERT_TRUE(awaitTemporary(job, "s.mp4", false)) << job.output();
	job.signal(SIGINT);
	EXPECT_EQ(job.wait(), 130) << job.output();
	EXPECT_NE(job.output().find("interrupted"), std::string::npos) << job.output();
	EXPECT_TRUE(filesUnder(out_).empty()) << "nothing left";
	// The cache holds finished fields only.
	if (!fs::exists(take_ / "fields"))
		return;
	for (const auto &e : fs::recursive_directory_iterator(take_ / "fields")) {
		if (e.is_regular_file()) {
			EXPECT_TRUE(e.path().extension() == ".exr" ||
			            e.path().filename() == "rates.json")
			        << e.path();
		}
	}
}

// The presets whose options are the command line's own: a space ramp, a
// motion-compensated region, and a restoration whose mask is found from the
// shot file's folder wherever the render runs.
TEST_F(Render, SpaceRampMotionCompensationAndRestorationFromTheCommandLine)
{
	const fs::path ramp =
	        shot("ramp", "space_ramp", "--ramp 0:100 --ramp 0.2:10 --ramp 0.4:100");
	EXPECT_EQ(readJson(ramp)["preset"], "space_ramp");
	const fs::path steady = shot("steady", "motion_compensation",
	                             "--camera cam1 --region 40,20,48,32 --duration 0.2");
	EXPECT_EQ(readJson(steady)["motion_compensation"]["width"], 48);
	const ShellRun noRegion = run("shot new motion_compensation " + quoted(take_) + " -o " +
	                              quoted(dir_ / "none.json"));
	EXPECT_NE(noRegion.exitCode, 0);
	EXPECT_NE(noRegion.output.find("--region"), std::string::npos) << noRegion.output;
	EXPECT_FALSE(fs::exists(dir_ / "none.json"));

	// The mask sits beside the take; the shot file goes into another folder.
	const fs::path mask = dir_ / "scratch.png";
	{
		std::ofstream pgm(dir_ / "scratch.pgm", std::ios::binary);
		pgm << "P5 160 96 255\n";
		for (int y = 0; y < 96; ++y)
			for (int x = 0; x < 160; ++x)
				pgm.put(x >= 60 && x < 90 && y >= 30 && y < 50 ? char(255)
				                                               : char(0));
	}
	ASSERT_EQ(timeslice::test::runShell("ffmpeg -nostdin -v error -y -i " +
	                                    quoted(dir_ / "scratch.pgm") + " " + quoted(mask))
	                  .exitCode,
	          0);
	fs::create_directories(dir_ / "shots");
	const ShellRun restore =
	        run("shot new restoration " + quoted(take_) + " --camera cam1 --frame 4 --mask " +
	            quoted(mask) + " -o " + quoted(dir_ / "shots" / "fix.json"));
	ASSERT_EQ(restore.exitCode, 0) << restore.output;
	EXPECT_EQ(readJson(dir_ / "shots" / "fix.json")["restoration"]["mask"], "../scratch.png");
	const ShellRun missing = run("shot new restoration " + quoted(take_) +
	                             " --frame 4 --mask nowhere.png -o " + quoted(dir_ / "x.json"));
	EXPECT_NE(missing.exitCode, 0);
	EXPECT_NE(missing.output.find("nowhere.png"), std::string::npos) << missing.output;

	for (const auto &[file, clip] :
	     { std::pair { ramp, "ramp.mkv" }, std::pair { steady, "steady.mkv" },
	       std::pair { dir_ / "shots" / "fix.json", "fix/%04d.png" } }) {
		if (std::string(clip).find('/') != std::string::npos)
			fs::create_directories(out_ / "fix");
		const ShellRun r = run("render " + quoted(file) + " -o " + quoted(out_ / clip) +
		                       " --preset flow --renderer cpu -q");
		ASSERT_EQ(r.exitCode, 0) << clip << "\n" << r.output;
	}
	EXPECT_TRUE(fs::exists(out_ / "ramp.mkv"));
	EXPECT_TRUE(fs::exists(out_ / "steady.mkv"));
	// One frame, the restored one, beside the sidecar.
	const auto fixed = filesUnder(out_ / "fix");
	EXPECT_EQ(std::count_if(fixed.begin(), fixed.end(),
	                        [](const std::string &f) { return f.ends_with(".png"); }),
	          1);
}
