// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A recorded take through `timeslice solve` and `timeslice lattice`: a solve
// killed halfway resumes with only the missing pairs and ends with the same
// cache as an uninterrupted one, two solves at once share the work, the
// lattice's held-out views beat blending and the nearest frame, and bad
// takes, bad samples and corrupt fields give clear errors.
#include <chrono>
#include <csignal>
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "test_support.h"
#include "timeslice/core/metrics.h"
#include "timeslice/core/take.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using timeslice::test::ShellRun;

std::string binary()
{
	return timeslice::test::builtProgram().string();
}

ShellRun run(const std::string &args, bool stdoutOnly = false)
{
	return timeslice::test::runShell(binary() + " " + args, stdoutOnly);
}

/// A virtual rig of \p cameras unsynchronized cameras at 25 fps (start
/// offsets 0-40 ms), moving and occluding panels, unpaced.
std::string rigText(int cameras, int width, int height)
{
	static const double offsets[] = { 0.0, 27.3, 8.9, 35.6, 14.2, 39.1, 3.7, 21.5 };
	std::string text = "version: 1\nname: lattice-test\nrecording: { min_free_mb: 16 }\n"
	                   "defaults: { backend: virtual, format: bgr8, size: [" +
	                   std::to_string(width) + ", " + std::to_string(height) +
	                   "], rate: 25, options: { seed: 11, objects: 4, step_deg: 4, paced: "
	                   "false } }\ncameras:\n";
	for (int c = 0; c < cameras; ++c)
		text += "  - { id: cam" + std::to_string(c) + ", position: " + std::to_string(c) +
		        ", options: { start_offset_ms: " + std::to_string(offsets[c % 8]) +
		        " } }\n";
	return text;
}

/// Every file of the cache under \p dir (relative name -> bytes).
std::map<std::string, std::string> cacheFiles(const fs::path &dir)
{
	std::map<std::string, std::string> files;
	if (!fs::exists(dir))
		return files;
	for (const auto &e : fs::recursive_directory_iterator(dir))
		if (e.is_regular_file() && e.path().extension() == ".exr") {
			std::ifstream in(e.path(), std::ios::binary);
			files[fs::relative(e.path(), dir).string()] =
			        std::string(std::istreambuf_iterator<char>(in), {});
		}
	return files;
}

/// Files that are not finished entries (temporaries, leases).
std::vector<std::string> leftovers(const fs::path &dir)
{
	std::vector<std::string> out;
	for (const auto &e : fs::recursive_directory_iterator(dir))
		if (e.is_regular_file() && e.path().extension() != ".exr" &&
		    e.path().filename() != "rates.json")
			out.push_back(e.path().string());
	return out;
}

json parse(const ShellRun &r)
{
	try {
		return json::parse(r.output);
	} catch (const std::exception &e) {
		ADD_FAILURE() << "not JSON: " << e.what() << "\n" << r.output;
		return json::object();
	}
}

class LatticeCli : public timeslice::test::ScratchDirTest
{
protected:
	/// Records a take of \p cameras cameras and \p frames frames each.
	fs::path record(const std::string &name, int cameras, int frames, int width = 160,
	                int height = 96)
	{
		const fs::path rig = dir_ / (name + ".yaml");
		std::ofstream(rig) << rigText(cameras, width, height);
		const ShellRun r =
		        run("record " + rig.string() + " --duration 30 --max-frames " +
		            std::to_string(frames) + " --out " + dir_.string() + " --take " + name);
		EXPECT_EQ(r.exitCode, 0) << r.output;
		return dir_ / name;
	}

	static void copyTake(const fs::path &from, const fs::path &to)
	{
		fs::copy(from, to, fs::copy_options::recursive);
		fs::remove_all(to / "fields");
	}
};

} // namespace

TEST_F(LatticeCli, InfoDescribesTheLattice)
{
	const fs::path take = record("t", 4, 5);
	const ShellRun r = run("lattice info " + take.string() + " --json", true);
	ASSERT_EQ(r.exitCode, 0) << r.output;
	const json j = parse(r);
	ASSERT_EQ(j["cameras"].size(), 4u);
	EXPECT_EQ(j["cameras"][1]["id"], "cam1");
	EXPECT_NEAR(j["cameras"][1]["offset_ms"].get<double>(), 27.3, 1e-3);
	EXPECT_EQ(j["cameras"][1]["method"], "timestamps");
	EXPECT_EQ(j["nodes"], 20);
	EXPECT_EQ(j["pairs_solved"], 0);
	// 4 cameras x 4 temporal pairs + 3 strips x (5 + 5 - 1) diagonals and rungs.
	EXPECT_EQ(j["pairs"], 4 * 4 + 3 * 9);

	const ShellRun text = run("lattice info " + take.string() + " --exclude cam1");
	ASSERT_EQ(text.exitCode, 0) << text.output;
	EXPECT_EQ(text.output.find("cam1 "), std::string::npos) << text.output;
	const ShellRun bad = run("lattice info " + take.string() + " --exclude cam9");
	EXPECT_NE(bad.exitCode, 0);
	EXPECT_NE(bad.output.find("cam9"), std::string::npos) << bad.output;
}

TEST_F(LatticeCli, KilledSolveResumesWithTheMissingPairsOnly)
{
	// The flow preset keeps the test quick; the cache does not care which
	// solver filled it.
	const fs::path take = record("t", 4, 12);
	const fs::path reference = dir_ / "reference";
	copyTake(take, reference);
	const ShellRun full = run("solve " + reference.string() + " --preset flow --json -q", true);
	ASSERT_EQ(full.exitCode, 0) << full.output;
	const std::size_t pairs = parse(full)["pairs"];
	ASSERT_EQ(parse(full)["solved"], pairs);

	// Start a solve, kill it with SIGKILL once some fields are in the cache.
	const pid_t child = fork();
	ASSERT_GE(child, 0);
	if (child == 0) {
		execl(binary().c_str(), binary().c_str(), "solve", take.c_str(), "--preset", "flow",
		      "-q", static_cast<char *>(nullptr));
		_exit(127);
	}
	const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
	std::size_t seen = 0;
	while (std::chrono::steady_clock::now() < deadline) {
		seen = cacheFiles(take / "fields").size();
		if (seen >= pairs / 2)
			break;
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	::kill(child, SIGKILL);
	int status = 0;
	::waitpid(child, &status, 0);
	const std::size_t before = cacheFiles(take / "fields").size();
	ASSERT_GE(before, 1u);
	ASSERT_LT(before, pairs) << "the solve finished before it could be killed";

	const ShellRun resumed = run("solve " + take.string() + " --preset flow --json -q", true);
	ASSERT_EQ(resumed.exitCode, 0) << resumed.output;
	const json j = parse(resumed);
	EXPECT_EQ(j["cached"], before);
	EXPECT_EQ(j["solved"], pairs - before);
	EXPECT_EQ(j["corrupt"], 0);
	// The same cache, byte for byte, as the uninterrupted solve.
	EXPECT_EQ(cacheFiles(take / "fields"), cacheFiles(reference / "fields"));
	EXPECT_EQ(leftovers(take / "fields"), std::vector<std::string> {});
	const ShellRun status2 = run("solve " + take.string() + " --preset flow --status");
	EXPECT_NE(status2.output.find(std::to_string(pairs) + " done, 0 running, 0 missing"),
	          std::string::npos)
	        << status2.output;
}

TEST_F(LatticeCli, TwoSolvesAtOnceShareTheWork)
{
	const fs::path take = record("t", 4, 12);
	const fs::path out[2] = { dir_ / "a.json", dir_ / "b.json" };
	pid_t children[2];
	for (int i = 0; i < 2; ++i) {
		children[i] = fork();
		ASSERT_GE(children[i], 0);
		if (children[i] == 0) {
			const std::string cmd = binary() + " solve " + take.string() +
			                        " --preset flow --json -q > " + out[i].string();
			execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char *>(nullptr));
			_exit(127);
		}
	}
	for (pid_t c : children) {
		int status = 0;
		::waitpid(c, &status, 0);
		EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
	}
	json results[2];
	for (int i = 0; i < 2; ++i) {
		std::ifstream in(out[i]);
		results[i] = json::parse(in);
	}
	const std::size_t pairs = results[0]["pairs"];
	// Each pair was solved by exactly one of them.
	EXPECT_EQ(results[0]["solved"].get<std::size_t>() + results[1]["solved"].get<std::size_t>(),
	          pairs);
	EXPECT_EQ(cacheFiles(take / "fields").size(), pairs);
	EXPECT_EQ(leftovers(take / "fields"), std::vector<std::string> {});
	// Every entry is whole: a render of every node pair loads with --no-solve.
	const ShellRun again = run("solve " + take.string() + " --preset flow --json -q", true);
	EXPECT_EQ(parse(again)["cached"], pairs);
	EXPECT_EQ(parse(again)["corrupt"], 0);
}

TEST_F(LatticeCli, HeldOutCamerasBeatBlendingAndTheNearestFrame)
{
	// Eight unsynchronized cameras (offsets 0-40 ms), moving and occluding
	// panels.
	// Two of its interior cameras held out here (the benchmark holds out
	// all six, several frames each).
	const fs::path take = record("t", 8, 6, 192, 108);
	const ShellRun r = run("lattice eval " + take.string() +
	                               " --hold-out cam2 --hold-out cam5 --frames 2 --jobs 2 "
	                               "--json -q --renderer cpu",
	                       true);
	ASSERT_EQ(r.exitCode, 0) << r.output;
	const json j = parse(r);
	ASSERT_EQ(j["views"].size(), 4u);
	const double lattice = j["mean_lattice_db"], blend = j["mean_blend_db"],
	             nearest = j["mean_nearest_db"];
	std::printf("held out: lattice %.2f dB, blend %.2f, nearest %.2f\n", lattice, blend,
	            nearest);
	// The benchmark records the full margins; here a loose check.
	EXPECT_GT(lattice, blend + 1.5);
	EXPECT_GT(lattice, nearest);
}

TEST_F(LatticeCli, RenderReproducesNodesAndRefusesSamplesOutside)
{
	const fs::path take = record("t", 3, 4);
	const fs::path out = dir_ / "node.png";
	// cam1's frame 2 is at 0.0273 + 0.08 s on the common clock.
	const ShellRun node = run("lattice render " + take.string() +
	                          " --s 1 --t 0.1073 --preset flow -q -o " + out.string());
	ASSERT_EQ(node.exitCode, 0) << node.output;
	auto reader = timeslice::core::TakeReader::open(take);
	ASSERT_TRUE(reader);
	auto raw = reader->readFrameMat(1, reader->frames(1)[2]);
	ASSERT_TRUE(raw);
	const cv::Mat rendered = cv::imread(out.string());
	EXPECT_EQ(cv::norm(rendered, *raw, cv::NORM_INF), 0.0);

	const fs::path mid = dir_ / "mid.png";
	const ShellRun between =
	        run("lattice render " + take.string() +
	            " --s 0.5 --t 0.07 --preset flow -q --renderer cpu -o " + mid.string());
	ASSERT_EQ(between.exitCode, 0) << between.output;
	EXPECT_TRUE(fs::exists(mid));

	for (const char *bad : { "--s 2.5 --t 0.07", "--s 1 --t 9", "--s -1 --t 0.07" }) {
		const fs::path none = dir_ / "none.png";
		const ShellRun r = run("lattice render " + take.string() + " " + bad +
		                       " --preset flow -q -o " + none.string());
		EXPECT_NE(r.exitCode, 0) << bad;
		EXPECT_NE(r.output.find("outside the lattice"), std::string::npos) << r.output;
		EXPECT_FALSE(fs::exists(none));
	}
}

TEST_F(LatticeCli, CorruptFieldsAndMissingFieldsAreNamed)
{
	const fs::path take = record("t", 2, 3);
	{
		const ShellRun done = run("solve " + take.string() + " --preset flow -q");
		ASSERT_EQ(done.exitCode, 0) << done.output;
	}
	const fs::path out = dir_ / "v.png";
	const std::string args =
	        "lattice render " + take.string() + " --s 0.5 --t 0.05 --preset flow -q -o ";
	{
		const ShellRun done = run(args + out.string() + " --no-solve");
		ASSERT_EQ(done.exitCode, 0) << done.output;
	}
	// Corrupt every cached field: flip bytes in the middle of each file.
	for (const auto &e : fs::recursive_directory_iterator(take / "fields"))
		if (e.path().extension() == ".exr") {
			std::fstream f(e.path(), std::ios::in | std::ios::out | std::ios::binary);
			f.seekp(static_cast<std::streamoff>(fs::file_size(e.path()) / 2));
			f.write("\x55\xAA\x55\xAA\x55\xAA\x55\xAA", 8);
		}
	fs::remove(out);
	const ShellRun corrupt = run(args + out.string() + " --no-solve");
	EXPECT_NE(corrupt.exitCode, 0);
	EXPECT_NE(corrupt.output.find(".exr"), std::string::npos) << corrupt.output;
	EXPECT_FALSE(fs::exists(out));
	// Solving repairs them.
	const ShellRun repaired = run("solve " + take.string() + " --preset flow --json -q", true);
	ASSERT_EQ(repaired.exitCode, 0) << repaired.output;
	EXPECT_EQ(parse(repaired)["corrupt"], parse(repaired)["pairs"]);
	EXPECT_EQ(run(args + out.string() + " --no-solve").exitCode, 0);

	// Another preset's fields are not cached: --no-solve names the pair.
	const ShellRun missing = run("lattice render " + take.string() +
	                             " --s 0.5 --t 0.05 --preset hybrid --no-solve -q -o " +
	                             (dir_ / "w.png").string());
	EXPECT_NE(missing.exitCode, 0);
	EXPECT_NE(missing.output.find("cam0#"), std::string::npos) << missing.output;
	EXPECT_NE(missing.output.find("not in the cache"), std::string::npos) << missing.output;
}

TEST_F(LatticeCli, TakesThatCannotFormALatticeAreRefused)
{
	const fs::path one = record("one", 1, 3);
	ShellRun r = run("solve " + one.string());
	EXPECT_NE(r.exitCode, 0);
	EXPECT_NE(r.output.find("at least two cameras"), std::string::npos) << r.output;
	EXPECT_FALSE(fs::exists(one / "fields" / "rates.json"));

	// A truncated frame store: the take reader drops the torn frames, and
	// a store cut to nothing leaves a camera with no frames.
	const fs::path cut = record("cut", 3, 3);
	fs::resize_file(cut / "cam1" / "frames.raw", 0);
	r = run("solve " + cut.string() + " --preset flow -q");
	EXPECT_NE(r.exitCode, 0);
	EXPECT_NE(r.output.find("cam1"), std::string::npos) << r.output;

	r = run("solve " + dir_.string() + "/nothing");
	EXPECT_NE(r.exitCode, 0);
	EXPECT_NE(r.output.find("nothing"), std::string::npos) << r.output;
	r = run("solve " + cut.string() + " --shard 3/2");
	EXPECT_NE(r.exitCode, 0);
	EXPECT_NE(r.output.find("--shard"), std::string::npos) << r.output;
}

TEST_F(LatticeCli, ShardsCoverEveryPairOnce)
{
	const fs::path take = record("t", 3, 4);
	std::size_t solved = 0, pairs = 0;
	for (int i = 1; i <= 3; ++i) {
		const ShellRun r =
		        run("solve " + take.string() + " --preset flow --json -q --shard " +
		                    std::to_string(i) + "/3",
		            true);
		ASSERT_EQ(r.exitCode, 0) << r.output;
		const json j = parse(r);
		EXPECT_EQ(j["cached"], 0); // No shard saw another's pairs.
		solved += j["solved"].get<std::size_t>();
	}
	const ShellRun all = run("solve " + take.string() + " --preset flow --json -q", true);
	pairs = parse(all)["pairs"];
	EXPECT_EQ(solved, pairs);
	EXPECT_EQ(parse(all)["cached"], pairs);
	const ShellRun dry = run("solve " + take.string() + " --preset flow --dry-run");
	ASSERT_EQ(dry.exitCode, 0) << dry.output;
	EXPECT_NE(dry.output.find("estimated: 0 pairs"), std::string::npos) << dry.output;
}
