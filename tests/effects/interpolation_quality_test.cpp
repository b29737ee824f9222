// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Interpolation quality on real footage with ground truth (Middlebury's
// held-out middle frames), solver and CPU renderer together. Needs the
// evaluation data ($TIMESLICE_DATA); skips, saying so, without it.
#include <gtest/gtest.h>

#include "test_support.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/metrics.h"
#include "timeslice/core/solver.h"
#include "timeslice/effects/cpu_renderer.h"

using namespace timeslice;

namespace {

struct Triplet {
	cv::Mat a, b, truth;
};

Triplet load(const std::filesystem::path &dir)
{
	Triplet t;
	t.a = core::readImage(dir / "frame10.png").value();
	t.b = core::readImage(dir / "frame11.png").value();
	t.truth = core::readImage(dir / "frame10i11.png").value();
	return t;
}

double psnrOf(core::Preset preset, const Triplet &t)
{
	auto solver = core::CorrespondenceSolver::create(core::SolverOptions::forPreset(preset));
	auto fields = (*solver)->solve(t.a, t.b);
	EXPECT_TRUE(fields.has_value());
	auto frame = effects::interpolatePair(t.a, t.b, fields->flowAToB, fields->flowBToA,
	                                      fields->validA, fields->validB, 0.5f);
	EXPECT_TRUE(frame.has_value());
	return core::psnr(*frame, t.truth);
}

class MiddleburyQuality : public ::testing::TestWithParam<const char *>
{
};

} // namespace

TEST_P(MiddleburyQuality, SolversBeatBlendingAndHybridMatchesDenseFlow)
{
	const auto data = test::dataDir();
	const auto dir = data / "middlebury-other" / GetParam();
	if (data.empty() || !std::filesystem::exists(dir / "frame10i11.png"))
		GTEST_SKIP() << "evaluation data not found (set TIMESLICE_DATA): " << dir;
	const Triplet t = load(dir);
	cv::Mat blend;
	cv::addWeighted(t.a, 0.5, t.b, 0.5, 0.0, blend);
	const double blendPsnr = core::psnr(blend, t.truth);
	const double perceptual = psnrOf(core::Preset::Perceptual, t);
	const double hybrid = psnrOf(core::Preset::Hybrid, t);
	const double flow = psnrOf(core::Preset::Flow, t);
	RecordProperty("blend", std::to_string(blendPsnr));
	RecordProperty("perceptual", std::to_string(perceptual));
	RecordProperty("hybrid", std::to_string(hybrid));
	RecordProperty("flow", std::to_string(flow));
	EXPECT_GT(perceptual, blendPsnr + 3.0);
	EXPECT_GT(hybrid, blendPsnr + 3.0);
	EXPECT_GT(hybrid, flow - 0.5);
}

INSTANTIATE_TEST_SUITE_P(Sequences, MiddleburyQuality,
                         ::testing::Values("Urban2", "Grove2", "Dimetrodon"));
