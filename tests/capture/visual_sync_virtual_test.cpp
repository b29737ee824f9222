// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Visual alignment of a virtual rig: eight cameras around moving, occluding
// panels, started at random sub-frame offsets, see a flash; the estimator,
// given each camera's frames on the camera's own clock only, finds the
// offsets between them to a tenth of a frame.
#include "timeslice/core/visual_sync.h"

#include <algorithm>
#include <cstdint>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "timeslice/capture/virtual_scene.h"

using namespace timeslice;
using capture::CameraConfig;

namespace {

/// A virtual rig's frames as the estimator gets them: the mean brightness
/// of each frame over the pixels that never clip (brightnessSeries()), and
/// over the whole frame (meanBrightness()).
struct Rig {
	std::vector<double> startsS; ///< Each camera's start offset (unknown to the estimator).
	std::vector<core::BrightnessSeries> unclipped;
	std::vector<core::BrightnessSeries> whole;
};

/// Eight 160x120 cameras at 25 frames/s on an arc, four moving panels,
/// start offsets uniform in 0..40 ms from a fixed seed, \p frames frames
/// each, the flashes \p flash ("onset, onset" in ms on the scene clock).
Rig renderRig(const std::string &flash, double exposureUs, int frames, std::uint32_t seed)
{
	std::mt19937 rng(seed); // specified by the standard: the same offsets everywhere
	Rig rig;
	for (int c = 0; c < 8; ++c) {
		const double startMs = 40.0 * rng() / 4294967296.0;
		CameraConfig config;
		config.id = "cam" + std::to_string(c);
		config.backend = "virtual";
		config.format = core::PixelFormat::Bgr8;
		config.width = 160;
		config.height = 120;
		config.rate = 25;
		config.position = c;
		config.exposureUs = exposureUs;
		config.options = { { "objects", "4" },
			           { "start_offset_ms", std::to_string(startMs) },
			           { "flash", flash } };
		auto settings = capture::virtualSettings(config);
		EXPECT_TRUE(settings) << settings.error().message;
		if (!settings)
			return rig;
		rig.startsS.push_back(settings->timing.startOffsetS);
		const capture::VirtualScene scene(settings->scene);
		capture::VirtualRenderCache cache;
		std::vector<cv::Mat> images;
		std::vector<double> times;
		core::BrightnessSeries whole;
		whole.exposureS = settings->view.exposureS;
		const double t0 = settings->timing.timeOf(0);
		for (int n = 0; n < frames; ++n) {
			const double t = settings->timing.timeOf(static_cast<std::uint64_t>(n));
			cv::Mat frame(120, 160, CV_8UC3);
			scene.render(settings->view, t, config.format, frame.data, cache);
			// The camera's own clock: its first frame is at 0.
			times.push_back(t - t0);
			auto level = core::meanBrightness(frame);
			EXPECT_TRUE(level);
			whole.timesS.push_back(t - t0);
			whole.level.push_back(level ? *level : 0.0);
			images.push_back(frame);
		}
		auto unclipped = core::brightnessSeries(images, times, settings->view.exposureS);
		EXPECT_TRUE(unclipped) << unclipped.error().message;
		if (!unclipped)
			return rig;
		rig.unclipped.push_back(std::move(*unclipped));
		rig.whole.push_back(std::move(whole));
	}
	return rig;
}

/// Checks every offset recovered from \p series against the true one
/// within \p bound (and, when \p honest, within its reported uncertainty)
/// and prints the errors.
void expectOffsets(const Rig &rig, const std::vector<core::BrightnessSeries> &series,
                   const std::string &what, double bound, bool honest, int events = 1)
{
	ASSERT_EQ(series.size(), 8u) << what;
	auto offsets = core::visualOffsets(series);
	ASSERT_TRUE(offsets) << what << ": " << offsets.error().message;
	ASSERT_EQ(offsets->size(), series.size());
	double worst = 0, sum = 0;
	for (std::size_t c = 1; c < offsets->size(); ++c) {
		const core::CameraOffset &o = (*offsets)[c];
		const double truth = rig.startsS[c] - rig.startsS[0];
		const double error = std::abs(o.offsetS - truth);
		EXPECT_LE(error, bound) << what << ", camera " << c << ": " << o.offsetS
		                        << " s against " << truth << " s";
		if (honest) {
			EXPECT_LE(error, o.uncertaintyS) << what << ", camera " << c;
		}
		EXPECT_EQ(o.events, events) << what << ", camera " << c;
		worst = std::max(worst, error);
		sum += error;
	}
	std::cout << what << ": offset error max " << worst * 1e3 << " ms, mean "
	          << sum / static_cast<double>(offsets->size() - 1) * 1e3 << " ms\n";
}

} // namespace

// A tenth of a frame interval at 25 frames/s, which each case must reach,
// and a fortieth, which the unclipped pixels reach here. Over the whole
// frame, clipping skews the partly lit frames: its errors are larger and
// not always within the uncertainty the estimator reports.
constexpr double kTenthOfAFrame = 0.004;
constexpr double kFortiethOfAFrame = 0.001;

TEST(VisualSyncVirtual, OneFlashOpenShutter)
{
	const Rig rig = renderRig("400", 0, 26, 2026);
	ASSERT_EQ(rig.unclipped.size(), 8u);
	// Every camera sees the flash by itself, and the duration it is known
	// within includes the true 60 ms; the start offsets differ by a
	// sizeable part of a frame.
	for (const auto &s : rig.unclipped) {
		auto events = core::findBrightnessEvents(s);
		ASSERT_TRUE(events) << events.error().message;
		ASSERT_EQ(events->size(), 1u);
		EXPECT_LE(events->front().durationMinS, 0.0605);
		EXPECT_GE(events->front().durationMaxS, 0.0595);
	}
	const auto [lo, hi] = std::minmax_element(rig.startsS.begin(), rig.startsS.end());
	EXPECT_GT(*hi - *lo, 0.020);
	expectOffsets(rig, rig.unclipped, "one flash, open shutter, unclipped pixels",
	              kFortiethOfAFrame, true);
	expectOffsets(rig, rig.whole, "one flash, open shutter, whole frame", kTenthOfAFrame,
	              false);
}

TEST(VisualSyncVirtual, TwoFlashesOpenShutter)
{
	const Rig rig = renderRig("300, 760", 0, 30, 7);
	expectOffsets(rig, rig.unclipped, "two flashes, open shutter, unclipped pixels",
	              kFortiethOfAFrame, true, 2);
	expectOffsets(rig, rig.whole, "two flashes, open shutter, whole frame", kTenthOfAFrame,
	              false, 2);
}

TEST(VisualSyncVirtual, OneFlashHalfIntervalExposure)
{
	// 20 ms exposures at 25 frames/s: each camera's frames see only half
	// the time, so one edge of the flash falls between exposures and the
	// shared duration has to pin it. (The exposure also doubles the
	// brightness: most of the frame clips in the flash.)
	const Rig rig = renderRig("400", 20000, 26, 2026);
	expectOffsets(rig, rig.unclipped, "one flash, 20 ms exposure, unclipped pixels",
	              kFortiethOfAFrame, true);
	expectOffsets(rig, rig.whole, "one flash, 20 ms exposure, whole frame", kTenthOfAFrame,
	              false);
}
