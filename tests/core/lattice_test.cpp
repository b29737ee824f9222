// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The camera/time lattice: triangulation invariants (no edge skips a
// camera, every sample's weights reproduce its position, the strips are
// Delaunay), stills and 2-D arrays, the take's alignment file, and the
// errors for takes a lattice cannot be built from.
#include "timeslice/core/lattice.h"

#include <cmath>
#include <fstream>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "test_support.h"
#include "timeslice/core/alignment.h"
#include "timeslice/core/lattice_fields.h"

namespace fs = std::filesystem;
using namespace timeslice::core;

namespace {

/// A camera of a synthetic take: its place and its frames' device times.
struct FakeCamera {
	std::string id;
	double position = 0;
	std::optional<double> positionY;
	std::vector<double> timesS;
	int width = 8, height = 6;
};

class LatticeTest : public timeslice::test::ScratchDirTest
{
protected:
	/// Writes a take of mono8 frames with the given device timestamps
	/// (backend "virtual": the device clock is shared).
	fs::path writeTake(const std::vector<FakeCamera> &cameras, const std::string &name = "take")
	{
		TakeManifest m;
		m.name = name;
		m.startTimeUtc = "2026-12-19T12:00:00Z";
		for (const auto &c : cameras) {
			TakeCamera t;
			t.id = c.id;
			t.backend = "virtual";
			t.format = PixelFormat::Mono8;
			t.width = c.width;
			t.height = c.height;
			t.rate = 25;
			t.position = c.position;
			t.positionY = c.positionY;
			m.cameras.push_back(t);
		}
		const fs::path dir = dir_ / name;
		auto writer = TakeWriter::create(dir, m);
		EXPECT_TRUE(writer) << writer.error().message;
		for (std::size_t i = 0; i < cameras.size(); ++i) {
			const auto &c = cameras[i];
			std::vector<std::uint8_t> frame(static_cast<std::size_t>(c.width) *
			                                        static_cast<std::size_t>(c.height),
			                                static_cast<std::uint8_t>(10 * i));
			for (std::size_t k = 0; k < c.timesS.size(); ++k) {
				const auto ns =
				        static_cast<std::int64_t>(std::llround(c.timesS[k] * 1e9));
				EXPECT_TRUE((*writer)->camera(i).writeFrame(
				        k, ns, ns + 1000, frame.data(), frame.size()));
			}
		}
		writer->reset();
		return dir;
	}

	Result<Lattice> build(const fs::path &dir, const LatticeOptions &options = {})
	{
		auto take = TakeReader::open(dir);
		if (!take)
			return std::unexpected(take.error());
		return Lattice::build(*take, timestampAlignment(*take), options);
	}
};

std::vector<double> frames(double start, double interval, int count)
{
	std::vector<double> t;
	for (int k = 0; k < count; ++k)
		t.push_back(start + interval * k);
	return t;
}

/// Checks that \p sample's weights are a convex combination of its nodes
/// that lands on (s, t) (and y in 2-D).
void expectReproduces(const Lattice &lattice, const LatticeSample &sample, double s, double t,
                      std::optional<double> y = std::nullopt)
{
	ASSERT_FALSE(sample.nodes.empty());
	ASSERT_EQ(sample.nodes.size(), sample.weights.size());
	double sw = 0, ss = 0, st = 0, sy = 0;
	for (std::size_t i = 0; i < sample.nodes.size(); ++i) {
		const auto &cam = lattice.cameras()[lattice.node(sample.nodes[i]).camera];
		EXPECT_GT(sample.weights[i], 0.0f);
		sw += sample.weights[i];
		ss += sample.weights[i] * cam.s;
		sy += sample.weights[i] * cam.y.value_or(0);
		st += sample.weights[i] * lattice.nodeTime(sample.nodes[i]);
	}
	EXPECT_NEAR(sw, 1.0, 1e-6);
	EXPECT_NEAR(ss, s, 1e-5);
	EXPECT_NEAR(st, t, 1e-6);
	if (y) {
		EXPECT_NEAR(sy, *y, 1e-5);
	}
}

} // namespace

TEST_F(LatticeTest, LineRigTrianglesJoinNeighbouringCamerasOnly)
{
	// Three unsynchronized cameras at 25 fps, given out of order.
	const fs::path dir = writeTake({ { "c", 2, {}, frames(0.031, 0.04, 9) },
	                                 { "a", 0, {}, frames(0.000, 0.04, 10) },
	                                 { "b", 1, {}, frames(0.013, 0.04, 10) } });
	auto lattice = build(dir);
	ASSERT_TRUE(lattice) << lattice.error().message;
	ASSERT_EQ(lattice->cameras().size(), 3u);
	EXPECT_EQ(lattice->cameras()[0].id, "a");
	EXPECT_EQ(lattice->cameras()[2].id, "c");
	EXPECT_EQ(lattice->dimensions(), 1);
	// Default scale: one frame interval (0.04 s) spans one camera step (1).
	EXPECT_NEAR(lattice->timeScale(), 25.0, 1e-6);
	// Times from the shared device clock: offsets are the first frames' times.
	EXPECT_NEAR(lattice->cameras()[1].alignment.offsetS, 0.013, 1e-9);
	EXPECT_NEAR(lattice->cameras()[1].times[3], 0.013 + 0.12, 1e-9);

	std::set<std::pair<std::size_t, std::size_t>> edges(lattice->edges().begin(),
	                                                    lattice->edges().end());
	for (const auto &[a, b] : lattice->edges()) {
		const auto ca = lattice->node(a).camera, cb = lattice->node(b).camera;
		EXPECT_LE(std::max(ca, cb) - std::min(ca, cb), 1u) << "edge skips a camera";
		EXPECT_LT(a, b);
	}
	// Consecutive frames of every camera are joined.
	for (std::size_t c = 0; c < 3; ++c)
		for (std::size_t k = 1; k < lattice->cameras()[c].frames.size(); ++k)
			EXPECT_TRUE(
			        edges.count({ lattice->nodeId(c, k - 1), lattice->nodeId(c, k) }))
			        << "camera " << c << " frame " << k;
	// Every simplex is a triangle with nodes on both cameras of its strip.
	for (const auto &s : lattice->simplices()) {
		ASSERT_NE(s[2], Lattice::kNoNode);
		EXPECT_EQ(s[3], Lattice::kNoNode);
		std::set<std::size_t> cams { lattice->node(s[0]).camera, lattice->node(s[1]).camera,
			                     lattice->node(s[2]).camera };
		EXPECT_EQ(cams.size(), 2u);
	}
}

TEST_F(LatticeTest, SamplesReproduceTheirPositionAndNodesThemselves)
{
	const fs::path dir = writeTake({ { "a", 0, {}, frames(0.000, 0.04, 12) },
	                                 { "b", 1, {}, frames(0.017, 0.04, 12) },
	                                 { "c", 2.5, {}, frames(0.009, 0.04, 12) },
	                                 { "d", 3, {}, frames(0.035, 0.04, 11) } });
	auto lattice = build(dir);
	ASSERT_TRUE(lattice) << lattice.error().message;
	// Every node reproduces itself with weight 1.
	for (std::size_t id = 0; id < lattice->nodeCount(); ++id) {
		const auto &cam = lattice->cameras()[lattice->node(id).camera];
		auto sample = lattice->locate(cam.s, lattice->nodeTime(id));
		ASSERT_TRUE(sample) << sample.error().message;
		ASSERT_EQ(sample->nodes.size(), 1u) << "node " << id;
		EXPECT_EQ(sample->nodes[0], id);
		EXPECT_FLOAT_EQ(sample->weights[0], 1.0f);
	}
	// Random samples inside the common time span.
	std::mt19937 rng(5);
	const auto [t0, t1] = lattice->commonTimeRange();
	std::uniform_real_distribution<double> s(0, 3), t(t0, t1);
	for (int i = 0; i < 500; ++i) {
		const double si = s(rng), ti = t(rng);
		auto sample = lattice->locate(si, ti);
		ASSERT_TRUE(sample) << sample.error().message;
		EXPECT_LE(sample->nodes.size(), 3u);
		expectReproduces(*lattice, *sample, si, ti);
		for (std::size_t n : sample->nodes) // Only the strip's two cameras.
			EXPECT_LE(std::abs(lattice->cameras()[lattice->node(n).camera].s - si),
			          1.5);
	}
	// A sample on a camera's column between two of its frames blends those two.
	auto onColumn = lattice->locate(1.0, 0.017 + 0.04 * 4.25);
	ASSERT_TRUE(onColumn);
	ASSERT_EQ(onColumn->nodes.size(), 2u);
	EXPECT_EQ(onColumn->nodes[0], lattice->nodeId(1, 4));
	EXPECT_EQ(onColumn->nodes[1], lattice->nodeId(1, 5));
	EXPECT_NEAR(onColumn->weights[1], 0.25, 1e-5);
}

TEST_F(LatticeTest, StripsAreDelaunay)
{
	// Uneven frame times so that the diagonals are not all alike.
	std::mt19937 rng(11);
	std::uniform_real_distribution<double> jitter(-0.012, 0.012);
	std::vector<double> ta, tb;
	for (int k = 0; k < 20; ++k) {
		ta.push_back(0.04 * k + jitter(rng));
		tb.push_back(0.021 + 0.04 * k + jitter(rng));
	}
	const fs::path dir = writeTake({ { "a", 0, {}, ta }, { "b", 1, {}, tb } });
	auto lattice = build(dir);
	ASSERT_TRUE(lattice) << lattice.error().message;
	auto point = [&](std::size_t id) {
		return cv::Point2d(lattice->cameras()[lattice->node(id).camera].s,
		                   lattice->nodeTime(id) * lattice->timeScale());
	};
	// Triangles cover the strip: their areas sum to its hull's.
	double area = 0;
	for (const auto &s : lattice->simplices()) {
		const cv::Point2d a = point(s[0]), b = point(s[1]), c = point(s[2]);
		const double signedArea =
		        0.5 * ((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y));
		area += std::abs(signedArea);
		// Empty circumcircle: no other node strictly inside.
		const cv::Point2d &p = signedArea > 0 ? b : c, &q = signedArea > 0 ? c : b;
		for (std::size_t id = 0; id < lattice->nodeCount(); ++id) {
			if (id == s[0] || id == s[1] || id == s[2])
				continue;
			const cv::Point2d d = point(id);
			const double ax = a.x - d.x, ay = a.y - d.y, bx = p.x - d.x, by = p.y - d.y,
			             cx = q.x - d.x, cy = q.y - d.y;
			const double det = (ax * ax + ay * ay) * (bx * cy - cx * by) -
			                   (bx * bx + by * by) * (ax * cy - cx * ay) +
			                   (cx * cx + cy * cy) * (ax * by - bx * ay);
			EXPECT_LE(det, 1e-6) << "node " << id << " inside a triangle's circle";
		}
	}
	const double scale = lattice->timeScale();
	const double hull = 0.5 * ((ta.back() - ta.front()) + (tb.back() - tb.front())) * scale;
	EXPECT_NEAR(area, hull, 1e-6 * hull);
	EXPECT_EQ(lattice->simplices().size(), ta.size() + tb.size() - 2);
}

TEST_F(LatticeTest, StillsOfOneInstantFormSegments)
{
	const fs::path dir = writeTake({ { "v0", -180.0, {}, { 0.0 } },
	                                 { "v1", -172.34, {}, { 0.0 } },
	                                 { "v2", -157.02, {}, { 0.0 } } });
	auto lattice = build(dir);
	ASSERT_TRUE(lattice) << lattice.error().message;
	EXPECT_EQ(lattice->edges().size(), 2u);
	auto sample = lattice->locate(-164.68, 0.0);
	ASSERT_TRUE(sample) << sample.error().message;
	ASSERT_EQ(sample->nodes.size(), 2u);
	EXPECT_EQ(sample->nodes[0], lattice->nodeId(1, 0));
	EXPECT_NEAR(sample->weights[1], (-164.68 + 172.34) / (-157.02 + 172.34), 1e-5);
	EXPECT_FALSE(lattice->locate(-164.68, 0.5));
}

TEST_F(LatticeTest, PlanarArrayTetrahedraReproduceSamples)
{
	// A 3 x 2 array of unsynchronized cameras.
	std::vector<FakeCamera> cams;
	for (int i = 0; i < 6; ++i)
		cams.push_back({ "c" + std::to_string(i), double(i % 3), double(i / 3),
		                 frames(0.007 * i, 0.04, 8) });
	const fs::path dir = writeTake(cams);
	auto lattice = build(dir);
	ASSERT_TRUE(lattice) << lattice.error().message;
	EXPECT_EQ(lattice->dimensions(), 2);
	for (const auto &s : lattice->simplices())
		EXPECT_NE(s[3], Lattice::kNoNode);
	// Every edge joins cameras at most one step apart in x and y.
	for (const auto &[a, b] : lattice->edges()) {
		const auto &ca = lattice->cameras()[lattice->node(a).camera];
		const auto &cb = lattice->cameras()[lattice->node(b).camera];
		EXPECT_LE(std::abs(ca.s - cb.s), 1.0);
		EXPECT_LE(std::abs(*ca.y - *cb.y), 1.0);
	}
	std::mt19937 rng(3);
	const auto [t0, t1] = lattice->commonTimeRange();
	std::uniform_real_distribution<double> x(0, 2), y(0, 1), t(t0, t1);
	for (int i = 0; i < 300; ++i) {
		const double xi = x(rng), yi = y(rng), ti = t(rng);
		auto sample = lattice->locate(xi, yi, ti);
		ASSERT_TRUE(sample)
		        << sample.error().message << " at " << xi << "," << yi << "," << ti;
		expectReproduces(*lattice, *sample, xi, ti, yi);
	}
	EXPECT_FALSE(lattice->locate(0.5, 0.5));
	EXPECT_FALSE(lattice->locate(2.5, 0.5, t0));
}

TEST_F(LatticeTest, ExcludedCamerasAreLeftOut)
{
	const fs::path dir = writeTake({ { "a", 0, {}, frames(0, 0.04, 4) },
	                                 { "b", 1, {}, frames(0.01, 0.04, 4) },
	                                 { "c", 2, {}, frames(0.02, 0.04, 4) } });
	LatticeOptions options;
	options.exclude = { "b" };
	auto lattice = build(dir, options);
	ASSERT_TRUE(lattice) << lattice.error().message;
	ASSERT_EQ(lattice->cameras().size(), 2u);
	EXPECT_EQ(lattice->cameraIndex("b"), Lattice::kNoNode);
	// The strip now joins a and c directly.
	auto sample = lattice->locate(1.0, 0.05);
	ASSERT_TRUE(sample);
	expectReproduces(*lattice, *sample, 1.0, 0.05);

	options.exclude = { "nope" };
	auto unknown = build(dir, options);
	ASSERT_FALSE(unknown);
	EXPECT_NE(unknown.error().message.find("nope"), std::string::npos);
	EXPECT_NE(unknown.error().message.find("a, b, c"), std::string::npos);
}

TEST_F(LatticeTest, OutsideTheLatticeIsAClearError)
{
	const fs::path dir = writeTake(
	        { { "a", 0, {}, frames(0, 0.04, 4) }, { "b", 1, {}, frames(0.01, 0.04, 4) } });
	auto lattice = build(dir);
	ASSERT_TRUE(lattice);
	auto farS = lattice->locate(1.5, 0.05);
	ASSERT_FALSE(farS);
	EXPECT_NE(farS.error().message.find("s = 1.5"), std::string::npos);
	auto farT = lattice->locate(0.5, 3.0);
	ASSERT_FALSE(farT);
	EXPECT_NE(farT.error().message.find("t = 3"), std::string::npos);
	EXPECT_FALSE(lattice->locate(0.5, std::nan("")));
}

TEST_F(LatticeTest, TakesALatticeCannotBeBuiltFromAreRefused)
{
	auto expectError = [&](const fs::path &dir, const std::string &needle) {
		auto lattice = build(dir);
		ASSERT_FALSE(lattice) << needle;
		EXPECT_NE(lattice.error().message.find(needle), std::string::npos)
		        << lattice.error().message;
	};
	expectError(writeTake({ { "a", 0, {}, {} }, { "b", 1, {}, {} } }, "empty"), "no frames");
	expectError(writeTake({ { "a", 0, {}, frames(0, 0.04, 3) } }, "one"), "at least two");
	FakeCamera wide { "b", 1, {}, frames(0, 0.04, 3) };
	wide.width = 10;
	expectError(writeTake({ { "a", 0, {}, frames(0, 0.04, 3) }, wide }, "sizes"),
	            "differ in size");
	expectError(writeTake({ { "a", 0, {}, { 0.0, 0.04, 0.03 } },
	                        { "b", 1, {}, frames(0, 0.04, 3) } },
	                      "backwards"),
	            "journal.tsj: timestamps do not increase");
	expectError(writeTake({ { "a", 0, {}, frames(0, 0.04, 3) },
	                        { "b", 0, {}, frames(0, 0.04, 3) } },
	                      "shared"),
	            "share the position");
	expectError(writeTake({ { "a", 0, {}, frames(0, 0.04, 3) },
	                        { "b", 1, {}, frames(0, 0.04, 3) },
	                        { "c", 2, {}, {} } },
	                      "silent"),
	            "--exclude c");
}

TEST_F(LatticeTest, AlignmentFileRoundTripsAndOverridesTimestamps)
{
	const fs::path dir = writeTake(
	        { { "a", 0, {}, frames(0.002, 0.04, 4) }, { "b", 1, {}, frames(0.030, 0.04, 4) } });
	auto take = TakeReader::open(dir);
	ASSERT_TRUE(take);
	TakeAlignment alignment = timestampAlignment(*take);
	ASSERT_EQ(alignment.cameras.size(), 2u);
	EXPECT_NEAR(alignment.find("b")->offsetS, 0.028, 1e-9);
	alignment.find("b")->offsetS = 0.0125;
	alignment.find("b")->method = AlignmentMethod::Visual;
	alignment.find("b")->confidence = 0.75;
	ASSERT_TRUE(saveAlignment(dir, alignment));
	auto loaded = loadAlignment(*take, dir);
	ASSERT_TRUE(loaded) << loaded.error().message;
	EXPECT_NEAR(loaded->find("b")->offsetS, 0.0125, 1e-12);
	EXPECT_EQ(loaded->find("b")->method, AlignmentMethod::Visual);
	EXPECT_DOUBLE_EQ(loaded->find("b")->confidence, 0.75);
	auto lattice = Lattice::build(*take, *loaded);
	ASSERT_TRUE(lattice);
	EXPECT_NEAR(lattice->cameras()[1].times[2], 0.0125 + 0.08, 1e-9);
	// The recorded timestamps are untouched.
	auto again = TakeReader::open(dir);
	ASSERT_TRUE(again);
	EXPECT_EQ(again->frames(1)[0].deviceNs, 30'000'000);

	std::ofstream(alignmentPath(dir)) << "{ \"version\": 1, \"cameras\": [ { \"id\": \"zz\", "
	                                     "\"offset_ms\": 1, \"method\": \"audio\" } ] }";
	auto bad = loadAlignment(*take, dir);
	ASSERT_FALSE(bad);
	EXPECT_NE(bad.error().message.find("alignment.json"), std::string::npos);
	EXPECT_NE(bad.error().message.find("zz"), std::string::npos);
	std::ofstream(alignmentPath(dir)) << "{ not json";
	EXPECT_FALSE(loadAlignment(*take, dir));
}

TEST_F(LatticeTest, Regression_17_ThePresetIsPartOfTheFieldKey)
{
	// describeSolverOptions() does not name the preset, and the flow and
	// hybrid presets share every listed option: their fields once shared
	// keys, so a hybrid render took DIS fields from the cache.
	const fs::path dir = writeTake(
	        { { "a", 0, {}, frames(0, 0.04, 2) }, { "b", 1, {}, frames(0.01, 0.04, 2) } });
	auto take = TakeReader::open(dir);
	ASSERT_TRUE(take);
	auto lattice = Lattice::build(*take, timestampAlignment(*take));
	ASSERT_TRUE(lattice);
	auto cache = FieldCache::open(dir / "fields");
	ASSERT_TRUE(cache) << cache.error().message;
	auto flow = LatticeFields::create(*take, *lattice, *cache,
	                                  SolverOptions::forPreset(Preset::Flow));
	auto hybrid = LatticeFields::create(*take, *lattice, *cache,
	                                    SolverOptions::forPreset(Preset::Hybrid));
	ASSERT_TRUE(flow && hybrid);
	auto kf = flow->key(0, 2), kh = hybrid->key(0, 2);
	ASSERT_TRUE(kf && kh);
	EXPECT_NE(kf->hex, kh->hex);
	// The key is of the pair, whichever way it is asked.
	EXPECT_EQ(flow->key(2, 0)->hex, kf->hex);
}

TEST(LatticeShards, EveryPairInExactlyOneBalancedShard)
{
	std::vector<NodePair> pairs;
	std::vector<double> costs;
	for (std::size_t i = 0; i < 50; ++i) {
		pairs.push_back({ i, i + 1 });
		costs.push_back(1.0 + static_cast<double>(i % 7));
	}
	std::set<NodePair> seen;
	double lightest = 1e9, heaviest = 0;
	for (std::size_t shard = 0; shard < 4; ++shard) {
		auto share = shardPairs(pairs, costs, shard, 4);
		ASSERT_TRUE(share);
		EXPECT_EQ(*share, *shardPairs(pairs, costs, shard, 4)); // Deterministic.
		double load = 0;
		for (const auto &p : *share) {
			EXPECT_TRUE(seen.insert(p).second) << "pair in two shards";
			load += costs[p.first];
		}
		lightest = std::min(lightest, load);
		heaviest = std::max(heaviest, load);
	}
	EXPECT_EQ(seen.size(), pairs.size());
	EXPECT_LE(heaviest - lightest, 7.0); // Within the largest single cost.
	EXPECT_FALSE(shardPairs(pairs, costs, 4, 4));
	EXPECT_FALSE(shardPairs(pairs, costs, 0, 0));
}
