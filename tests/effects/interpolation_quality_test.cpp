// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Interpolation quality on real footage with ground truth (Middlebury's
// held-out middle frames), solver and CPU renderer together. Needs the
// evaluation data ($TIMESLICE_DATA); skips, saying so, without it.
#include <filesystem>
#include <utility>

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

/// Reads the triplet in \p dir into \p t; a frame that cannot be read fails
/// the test.
void load(const std::filesystem::path &dir, Triplet &t)
{
	const std::pair<const char *, cv::Mat *> frames[] = { { "frame10.png", &t.a },
		                                              { "frame11.png", &t.b },
		                                              { "frame10i11.png", &t.truth } };
	for (const auto &[name, image] : frames) {
		auto read = core::readImage(dir / name);
		ASSERT_TRUE(read.has_value()) << read.error().message;
		*image = std::move(*read);
	}
}

/// The PSNR against the ground truth of the middle frame that \p preset's
/// fields and the CPU renderer give, into \p psnr; a solve or render that
/// fails fails the test.
void psnrOf(core::Preset preset, const Triplet &t, double &psnr)
{
	auto solver = core::CorrespondenceSolver::create(core::SolverOptions::forPreset(preset));
	ASSERT_TRUE(solver.has_value()) << solver.error().message;
	auto fields = (*solver)->solve(t.a, t.b);
	ASSERT_TRUE(fields.has_value()) << fields.error().message;
	auto frame = effects::interpolatePair(t.a, t.b, fields->flowAToB, fields->flowBToA,
	                                      fields->validA, fields->validB, 0.5f);
	ASSERT_TRUE(frame.has_value()) << frame.error().message;
	psnr = core::psnr(*frame, t.truth);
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
	Triplet t;
	ASSERT_NO_FATAL_FAILURE(load(dir, t));
	cv::Mat blend;
	cv::addWeighted(t.a, 0.5, t.b, 0.5, 0.0, blend);
	const double blendPsnr = core::psnr(blend, t.truth);
	double perceptual = 0.0, hybrid = 0.0, flow = 0.0;
	ASSERT_NO_FATAL_FAILURE(psnrOf(core::Preset::Perceptual, t, perceptual));
	ASSERT_NO_FATAL_FAILURE(psnrOf(core::Preset::Hybrid, t, hybrid));
	ASSERT_NO_FATAL_FAILURE(psnrOf(core::Preset::Flow, t, flow));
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
