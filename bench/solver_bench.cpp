// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Speed of every solver stage and of whole pairs at 960x540, on real footage
// (Debian opencv-doc's RubberWhale pair, resized). After the runs it prints
// the ratio of each solver preset to OpenCV DIS measured in the same run.
//
//   build/bench/solver_bench [--benchmark_filter=...]
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "timeslice/core/solver.h"
#include "timeslice/effects/cpu_renderer.h"

using namespace timeslice;

namespace {

const cv::Size kSize(960, 540);

struct Pair {
	cv::Mat a, b;
};

const Pair &pair()
{
	static const Pair p = [] {
		const std::filesystem::path dir = "/usr/share/doc/opencv-doc/examples/data";
		Pair out;
		cv::Mat a = cv::imread((dir / "rubberwhale1.png").string());
		cv::Mat b = cv::imread((dir / "rubberwhale2.png").string());
		if (a.empty() || b.empty()) {
			std::fprintf(stderr, "solver_bench: needs Debian's opencv-doc (%s)\n",
			             dir.c_str());
			std::exit(2);
		}
		cv::resize(a, out.a, kSize, 0, 0, cv::INTER_CUBIC);
		cv::resize(b, out.b, kSize, 0, 0, cv::INTER_CUBIC);
		return out;
	}();
	return p;
}

template <typename T> T check(core::Result<T> r)
{
	if (!r) {
		std::fprintf(stderr, "solver_bench: %s\n", r.error().message.c_str());
		std::exit(1);
	}
	return std::move(*r);
}

const core::SolverOptions kOptions = core::SolverOptions::forPreset(core::Preset::Perceptual);

void BM_Edglets(benchmark::State &state)
{
	for (auto _ : state)
		benchmark::DoNotOptimize(check(core::detectEdglets(pair().a, kOptions.edglets)));
}

void BM_Superpixels(benchmark::State &state)
{
	const auto e = check(core::detectEdglets(pair().a, kOptions.edglets));
	for (auto _ : state)
		benchmark::DoNotOptimize(
		        check(core::segmentImage(pair().a, e.edglets, kOptions.segmentation)));
}

void BM_ShapeContexts(benchmark::State &state)
{
	const auto e = check(core::detectEdglets(pair().a, kOptions.edglets));
	for (auto _ : state)
		benchmark::DoNotOptimize(
		        check(core::computeShapeContexts(e.edglets, kOptions.shapeContext)));
	state.counters["edglets"] = static_cast<double>(e.edglets.size());
}

struct MatchSetup {
	core::EdgletSet ea, eb;
	cv::Mat da, db;
	core::MatchingInput input;
};

MatchSetup &matchSetup()
{
	static MatchSetup m = [] {
		MatchSetup s;
		s.ea = check(core::detectEdglets(pair().a, kOptions.edglets));
		s.eb = check(core::detectEdglets(pair().b, kOptions.edglets));
		s.da = check(core::computeShapeContexts(s.ea.edglets, kOptions.shapeContext));
		s.db = check(core::computeShapeContexts(s.eb.edglets, kOptions.shapeContext));
		return s;
	}();
	m.input.edgletsA = &m.ea.edglets;
	m.input.edgletsB = &m.eb.edglets;
	m.input.descriptorsA = &m.da;
	m.input.descriptorsB = &m.db;
	return m;
}

void BM_Matching(benchmark::State &state)
{
	MatchSetup &m = matchSetup();
	for (auto _ : state)
		benchmark::DoNotOptimize(check(core::matchEdglets(m.input, kOptions.matching)));
}

void BM_TransletsAndMerge(benchmark::State &state)
{
	MatchSetup &m = matchSetup();
	const auto seg = check(core::segmentImage(pair().a, m.ea.edglets, kOptions.segmentation));
	const auto matches = check(core::matchEdglets(m.input, kOptions.matching));
	std::vector<cv::Point2f> pa, pb;
	std::vector<bool> matched;
	for (size_t i = 0; i < m.ea.edglets.size(); ++i) {
		const int j = matches.targetOfSource[i];
		pa.push_back(m.ea.edglets[i].position);
		pb.push_back(j >= 0 ? m.eb.edglets[j].position : m.ea.edglets[i].position);
		matched.push_back(j >= 0);
	}
	for (auto _ : state) {
		auto t = check(core::estimateTranslets(seg, pa, pb, matched, kOptions.translets));
		benchmark::DoNotOptimize(check(core::mergeTranslets(
		        t, seg, pa, pb, kOptions.translets.mergeThreshold, kOptions.translets)));
		benchmark::DoNotOptimize(core::denseFieldFromTranslets(t, seg));
	}
}

void BM_Diffusion(benchmark::State &state)
{
	cv::Mat flow(kSize, CV_32FC2);
	cv::randu(flow, cv::Scalar::all(-3), cv::Scalar::all(3));
	cv::Mat known(kSize, CV_8U);
	cv::randu(known, 0, 2);
	known *= 255;
	for (auto _ : state)
		benchmark::DoNotOptimize(
		        check(core::diffuseField(flow, pair().a, {}, known, kOptions.diffusion)));
}

void solve(benchmark::State &state, const core::SolverOptions &options)
{
	auto solver = check(core::CorrespondenceSolver::create(options));
	for (auto _ : state)
		benchmark::DoNotOptimize(check(solver->solve(pair().a, pair().b)));
}

void solvePreset(benchmark::State &state, core::Preset preset)
{
	solve(state, core::SolverOptions::forPreset(preset));
}

void BM_PairPerceptual(benchmark::State &state)
{
	solvePreset(state, core::Preset::Perceptual);
}
/// The perceptual preset without its photometric refinement: what the
/// refinement costs.
void BM_PairPerceptualUnrefined(benchmark::State &state)
{
	core::SolverOptions options = core::SolverOptions::forPreset(core::Preset::Perceptual);
	options.photometricRefinement = 0;
	solve(state, options);
}
/// The perceptual preset without the flank colours in its matching: what
/// the colour term costs.
void BM_PairPerceptualNoColour(benchmark::State &state)
{
	core::SolverOptions options = core::SolverOptions::forPreset(core::Preset::Perceptual);
	options.matching.colourWeight = 0.0;
	solve(state, options);
}
void BM_PairHybrid(benchmark::State &state)
{
	solvePreset(state, core::Preset::Hybrid);
}

/// The peer: OpenCV DIS (PRESET_MEDIUM), both directions.
void BM_PairDis(benchmark::State &state)
{
	cv::Mat ga, gb;
	cv::cvtColor(pair().a, ga, cv::COLOR_BGR2GRAY);
	cv::cvtColor(pair().b, gb, cv::COLOR_BGR2GRAY);
	auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
	for (auto _ : state) {
		cv::Mat f, b;
		dis->calc(ga, gb, f);
		dis->calc(gb, ga, b);
		benchmark::DoNotOptimize(f);
		benchmark::DoNotOptimize(b);
	}
}

void BM_RenderPair(benchmark::State &state)
{
	static const auto fields = [] {
		auto solver = check(core::CorrespondenceSolver::create(
		        core::SolverOptions::forPreset(core::Preset::Perceptual)));
		return check(solver->solve(pair().a, pair().b));
	}();
	for (auto _ : state)
		benchmark::DoNotOptimize(check(effects::interpolatePair(
		        pair().a, pair().b, fields.flowAToB, fields.flowBToA, 0.5f)));
}

BENCHMARK(BM_Edglets)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Superpixels)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ShapeContexts)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Matching)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TransletsAndMerge)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Diffusion)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PairPerceptual)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PairPerceptualUnrefined)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PairPerceptualNoColour)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PairHybrid)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PairDis)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RenderPair)->Unit(benchmark::kMillisecond)->UseRealTime();

/// Console output plus a record of each run's real time per iteration.
class RatioReporter : public benchmark::ConsoleReporter
{
public:
	void ReportRuns(const std::vector<Run> &runs) override
	{
		ConsoleReporter::ReportRuns(runs);
		for (const Run &r : runs)
			if (r.run_type == Run::RT_Iteration)
				realMs_[r.benchmark_name()] = r.GetAdjustedRealTime();
	}
	void printRatios() const
	{
		const auto dis = realMs_.find("BM_PairDis/real_time");
		if (dis == realMs_.end())
			return;
		std::printf("\nRatio to OpenCV DIS (both directions, same run, %.1f ms):\n",
		            dis->second);
		for (const char *name :
		     { "BM_PairPerceptual/real_time", "BM_PairPerceptualUnrefined/real_time",
		       "BM_PairPerceptualNoColour/real_time", "BM_PairHybrid/real_time" }) {
			const auto it = realMs_.find(name);
			if (it != realMs_.end())
				std::printf("  %-38s %8.1f ms  %6.2fx DIS\n", name, it->second,
				            it->second / dis->second);
		}
	}

private:
	std::map<std::string, double> realMs_;
};

} // namespace

int main(int argc, char **argv)
{
	benchmark::Initialize(&argc, argv);
	if (benchmark::ReportUnrecognizedArguments(argc, argv))
		return 1;
	RatioReporter reporter;
	benchmark::RunSpecifiedBenchmarks(&reporter);
	reporter.printRatios();
	benchmark::Shutdown();
	return 0;
}
