// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Visual alignment on synthesised brightness series: each frame's level is
// its exposure window's share of a box pulse (the model the estimator
// fits), over baselines that drift, with and without noise.
#include "timeslice/core/visual_sync.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace timeslice::core {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// A box pulse [onset, onset + duration] of \p amplitude (duration
/// +infinity: a step).
struct Pulse {
	double onset = 0;
	double duration = kInf;
	double amplitude = 40;
};

/// Share of the window of length e centred on t that [a, b] covers,
/// written independently of the estimator.
double covered(double t, double e, double a, double b)
{
	const double lo = std::max(t - e / 2, a), hi = std::min(t + e / 2, b);
	return hi > lo ? (hi - lo) / e : 0.0;
}

/// \p frames frames at \p rate from \p start, exposed for \p exposure, of
/// baseline(t) plus \p pulses, plus Gaussian noise of \p noise (seeded).
BrightnessSeries series(double rate, double exposure, int frames, const std::vector<Pulse> &pulses,
                        const std::function<double(double)> &baseline, double start = 0,
                        double noise = 0, unsigned seed = 1)
{
	std::mt19937 rng(seed);
	std::normal_distribution<double> gauss(0.0, noise);
	BrightnessSeries s;
	s.exposureS = exposure;
	for (int n = 0; n < frames; ++n) {
		const double t = start + n / rate;
		double level = baseline(t);
		for (const Pulse &p : pulses)
			level += p.amplitude * covered(t, exposure, p.onset, p.onset + p.duration);
		if (noise > 0)
			level += gauss(rng);
		s.timesS.push_back(t);
		s.level.push_back(level);
	}
	return s;
}

double flat(double)
{
	return 100.0;
}

TEST(VisualSync, MeanBrightnessIsTheGreyMean)
{
	cv::Mat bgr(48, 64, CV_8UC3);
	cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(256));
	cv::Mat grey;
	cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
	auto m = meanBrightness(bgr);
	ASSERT_TRUE(m) << m.error().message;
	// cvtColor rounds each pixel: the means agree to within half a level.
	EXPECT_NEAR(*m, cv::mean(grey)[0], 0.5);
	auto g = meanBrightness(grey);
	ASSERT_TRUE(g);
	EXPECT_DOUBLE_EQ(*g, cv::mean(grey)[0]);
	EXPECT_EQ(meanBrightness(cv::Mat()).error().code, ErrorCode::InvalidArgument);
	EXPECT_EQ(meanBrightness(cv::Mat(4, 4, CV_32FC1)).error().code, ErrorCode::InvalidArgument);
}

TEST(VisualSync, BrightnessSeriesLeavesOutPixelsThatClip)
{
	// Left half at 100, right half at 200, lit by 1 + 0.5 f: in the full
	// flash the right half clips at 255, so the whole frame's mean rises by
	// less than half; the left half alone rises by exactly half.
	std::vector<cv::Mat> frames;
	const std::vector<double> f = { 0, 0, 0.5, 1, 1, 0 };
	std::vector<double> times;
	for (std::size_t n = 0; n < f.size(); ++n) {
		cv::Mat m(8, 8, CV_8UC3);
		m.colRange(0, 4).setTo(cv::Scalar::all(std::lround(100 * (1 + 0.5 * f[n]))));
		m.colRange(4, 8).setTo(
		        cv::Scalar::all(std::min(255L, std::lround(200 * (1 + 0.5 * f[n])))));
		frames.push_back(m);
		times.push_back(0.04 * static_cast<double>(n));
	}
	auto s = brightnessSeries(frames, times, 0.04);
	ASSERT_TRUE(s) << s.error().message;
	EXPECT_EQ(s->timesS, times);
	EXPECT_EQ(s->exposureS, 0.04);
	for (std::size_t n = 0; n < f.size(); ++n)
		EXPECT_NEAR(s->level[n], 100 * (1 + 0.5 * f[n]), 1e-9) << "frame " << n;
	auto whole = meanBrightness(frames[3]);
	ASSERT_TRUE(whole);
	EXPECT_NEAR(*whole, (150 + 255) / 2.0, 1e-9);
	cv::Mat left(8, 8, CV_8UC1, cv::Scalar(0));
	left.colRange(0, 4).setTo(255);
	EXPECT_NEAR(*meanBrightness(frames[3], left), 150, 1e-9);

	// When every pixel clips somewhere, the whole frame is averaged.
	std::vector<cv::Mat> bright;
	for (const cv::Mat &m : frames)
		bright.push_back(m + cv::Scalar::all(120));
	auto b = brightnessSeries(bright, times, 0.04);
	ASSERT_TRUE(b) << b.error().message;
	EXPECT_NEAR(b->level[0], *meanBrightness(bright[0]), 1e-9);

	EXPECT_FALSE(brightnessSeries(frames, { 0.0 }, 0.04));
	std::vector<cv::Mat> mixed = frames;
	mixed[2] = cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(1));
	auto bad = brightnessSeries(mixed, times, 0.04);
	ASSERT_FALSE(bad);
	EXPECT_EQ(bad.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(bad.error().message.find("frame 2"), std::string::npos);
	EXPECT_FALSE(meanBrightness(frames[0], cv::Mat(8, 8, CV_8UC1, cv::Scalar(0))));
	EXPECT_FALSE(meanBrightness(frames[0], cv::Mat(4, 4, CV_8UC1, cv::Scalar(1))));
}

TEST(VisualSync, RecoversANoiseFreePulseExactly)
{
	// 30 frames/s, open shutter: both edges cut a frame; a sloping baseline.
	const double rate = 30, e = 1 / rate;
	const Pulse flash { 0.4123, 0.0517, 37.5 };
	const auto s = series(rate, e, 30, { flash }, [](double t) { return 80.0 + 6.0 * t; });
	auto events = findBrightnessEvents(s);
	ASSERT_TRUE(events) << events.error().message;
	ASSERT_EQ(events->size(), 1u);
	const VisualEvent &v = events->front();
	EXPECT_NEAR(v.onsetS, flash.onset, 1e-6);
	EXPECT_NEAR(v.durationS, flash.duration, 1e-6);
	EXPECT_NEAR(v.endS, flash.onset + flash.duration, 1e-6);
	EXPECT_NEAR(v.amplitude, flash.amplitude, 1e-3);
	// Even exact data leave the edges the model error's play: about 1% of
	// the exposure either way.
	EXPECT_GT(v.confidence, 0.95);
	EXPECT_LE(v.onsetMinS, v.onsetS);
	EXPECT_GE(v.onsetMaxS, v.onsetS);
	EXPECT_LT(v.onsetMaxS - v.onsetMinS, 0.025 * e);
	EXPECT_LT(v.endMaxS - v.endMinS, 0.025 * e);

	// A darkening and a light switched on for good are events too.
	const auto dark = series(rate, e, 30, { { 0.3001, 0.2, -25 } }, flat);
	auto darkEvents = findBrightnessEvents(dark);
	ASSERT_TRUE(darkEvents && darkEvents->size() == 1u);
	EXPECT_NEAR(darkEvents->front().onsetS, 0.3001, 1e-6);
	EXPECT_NEAR(darkEvents->front().durationS, 0.2, 1e-6);
	EXPECT_NEAR(darkEvents->front().amplitude, -25, 1e-3);
	const auto on = series(rate, e, 30, { { 0.5555, kInf, 30 } }, flat);
	auto onEvents = findBrightnessEvents(on);
	ASSERT_TRUE(onEvents && onEvents->size() == 1u);
	EXPECT_NEAR(onEvents->front().onsetS, 0.5555, 1e-6);
	EXPECT_TRUE(std::isinf(onEvents->front().durationS));
	EXPECT_TRUE(std::isinf(onEvents->front().endS));
}

TEST(VisualSync, AnEdgeBetweenExposuresIsReportedAsUnpinned)
{
	// 25 frames/s exposed for 20 ms: frame n sees [40n - 10, 40n + 10] ms.
	// The onset at 415 ms lies in the gap 410..430 ms; the end at 475 ms
	// lies inside frame 12's exposure 470..490 ms.
	const double rate = 25, e = 0.020;
	const auto s = series(rate, e, 25, { { 0.415, 0.060, 40 } }, flat);
	auto events = findBrightnessEvents(s);
	ASSERT_TRUE(events) << events.error().message;
	ASSERT_EQ(events->size(), 1u);
	const VisualEvent &v = events->front();
	EXPECT_NEAR(v.onsetMinS, 0.410, 0.0005);
	EXPECT_NEAR(v.onsetMaxS, 0.430, 0.0005);
	EXPECT_NEAR(v.onsetS, 0.420, 1e-6); // the middle of what fits
	EXPECT_LT(v.confidence, 0.1);
	EXPECT_NEAR(v.endS, 0.475, 1e-6);
	EXPECT_LT(v.endMaxS - v.endMinS, 0.001);
	EXPECT_NEAR(v.amplitude, 40, 1e-3);

	// Pinned at the onset instead: confident.
	const auto t = series(rate, e, 25, { { 0.405, 0.060, 40 } }, flat);
	auto pinned = findBrightnessEvents(t);
	ASSERT_TRUE(pinned && pinned->size() == 1u);
	EXPECT_NEAR(pinned->front().onsetS, 0.405, 1e-6);
	EXPECT_GT(pinned->front().confidence, 0.95);
}

TEST(VisualSync, ASeriesWithoutAnEventHasNoneAndCannotBeAligned)
{
	const double rate = 30;
	// Noise and a slow drift, but nothing global.
	const auto quiet = series(
	        rate, 1 / rate, 60, {}, [](double t) { return 90 + 3 * std::sin(2 * t); }, 0, 0.3,
	        5);
	auto events = findBrightnessEvents(quiet);
	ASSERT_TRUE(events) << events.error().message;
	EXPECT_TRUE(events->empty());
	const auto flashed = series(rate, 1 / rate, 60, { { 0.7, 0.05, 40 } }, flat);
	auto offsets = visualOffsets({ flashed, quiet });
	ASSERT_FALSE(offsets);
	EXPECT_EQ(offsets.error().code, ErrorCode::InvalidData);
	EXPECT_NE(offsets.error().message.find("camera 1 shows no brightness event"),
	          std::string::npos)
	        << offsets.error().message;
	auto reference = visualOffsets({ quiet, flashed });
	ASSERT_FALSE(reference);
	EXPECT_NE(reference.error().message.find("camera 0 (the reference) shows no"),
	          std::string::npos)
	        << reference.error().message;
}

TEST(VisualSync, ASlowDriftAndNoiseMoveTheOnsetLittle)
{
	// A baseline that rises by 30 levels over the second and wobbles, plus
	// noise of 0.3 levels, under an 80 ms flash of 40 (so that a frame lies
	// wholly inside it, between two that straddle its edges).
	const double rate = 30;
	const Pulse flash { 0.5171, 0.08, 40 };
	for (unsigned seed = 1; seed <= 5; ++seed) {
		const auto s = series(
		        rate, 1 / rate, 30, { flash },
		        [](double t) { return 70 + 30 * t + 2 * std::sin(9 * t); }, 0, 0.3, seed);
		auto events = findBrightnessEvents(s);
		ASSERT_TRUE(events) << events.error().message;
		ASSERT_EQ(events->size(), 1u) << "seed " << seed;
		EXPECT_NEAR(events->front().onsetS, flash.onset, 0.0005) << "seed " << seed;
		EXPECT_NEAR(events->front().durationS, flash.duration, 0.001) << "seed " << seed;
		EXPECT_GT(events->front().confidence, 0.5) << "seed " << seed;
	}
}

TEST(VisualSync, ASceneDarkeningOverSeveralFramesIsNotAnEvent)
{
	// The scene brightens a little, a panel moving into view darkens it by
	// 2.7 levels a frame for six frames up to a 60 ms flash, and it
	// brightens again after (as on the demo rig's cameras): the darkening
	// is as large as the flash's edges but spread over more frames than a
	// light's edge spans, so the flash is the one event.
	const double rate = 25;
	const Pulse flash { 0.4619, 0.06, 30 };
	auto scene = [](double t) {
		if (t < 0.16)
			return 99 + 17.5 * t;
		if (t < 0.40)
			return 101.8 - 67.5 * (t - 0.16);
		return 85.6 + 36 * (t - 0.40);
	};
	for (unsigned seed = 1; seed <= 5; ++seed) {
		const auto s = series(rate, 1 / rate, 25, { flash }, scene, 0, 0.3, seed);
		auto events = findBrightnessEvents(s);
		ASSERT_TRUE(events) << events.error().message;
		ASSERT_EQ(events->size(), 1u) << "seed " << seed;
		EXPECT_GT(events->front().amplitude, 0) << "seed " << seed;
		EXPECT_TRUE(std::isfinite(events->front().durationS)) << "seed " << seed;
		EXPECT_LE(events->front().onsetMinS, flash.onset + 0.001) << "seed " << seed;
		EXPECT_GE(events->front().onsetMaxS, flash.onset - 0.001) << "seed " << seed;
	}
}

TEST(VisualSync, OffsetsFromSeveralEventsSomeMissing)
{
	// Four cameras at 30 frames/s whose clocks are their start times: the
	// offset to add to camera c's clock is start_c - start_0. Two flashes;
	// camera 2 missed the second (its recording ended).
	const double rate = 30;
	const double starts[] = { 0.0, 0.0123, -0.0071, 0.0301 };
	const std::vector<Pulse> flashes { { 0.61, 0.07, 40 }, { 1.43, 0.05, 30 } };
	std::vector<BrightnessSeries> cameras;
	for (int c = 0; c < 4; ++c) {
		std::vector<Pulse> local;
		for (const Pulse &p : flashes)
			local.push_back({ p.onset - starts[c], p.duration, p.amplitude });
		cameras.push_back(series(rate, 1 / rate, c == 2 ? 36 : 60, local,
		                         [c](double t) { return 90 + 10 * c + 4 * t; }));
	}
	auto offsets = visualOffsets(cameras);
	ASSERT_TRUE(offsets) << offsets.error().message;
	ASSERT_EQ(offsets->size(), 4u);
	EXPECT_EQ((*offsets)[0].offsetS, 0.0);
	EXPECT_EQ((*offsets)[0].events, 2);
	for (int c = 1; c < 4; ++c) {
		const CameraOffset &o = (*offsets)[static_cast<std::size_t>(c)];
		// The first flash is exact: a frame lies wholly inside it, between
		// two that straddle its edges. The second, shorter than two frame
		// intervals, is lit in two frames only, which cannot tell its
		// amplitude from its length: its least-light fit is some
		// microseconds off, within the uncertainty.
		const double error = std::abs(o.offsetS - (starts[c] - starts[0]));
		EXPECT_LT(error, c == 2 ? 1e-6 : 5e-5) << "camera " << c;
		EXPECT_LE(error, o.uncertaintyS) << "camera " << c;
		EXPECT_GT(o.confidence, 0.8) << "camera " << c;
		EXPECT_EQ(o.events, c == 2 ? 1 : 2) << "camera " << c;
	}
	// The first flash alone is recovered exactly.
	for (auto &camera : cameras) {
		const std::size_t keep = std::min<std::size_t>(camera.timesS.size(), 33);
		camera.timesS.resize(keep);
		camera.level.resize(keep);
	}
	auto first = visualOffsets(cameras);
	ASSERT_TRUE(first) << first.error().message;
	for (std::size_t c = 1; c < 4; ++c)
		EXPECT_NEAR((*first)[c].offsetS, starts[c] - starts[0], 1e-6) << "camera " << c;
}

TEST(VisualSync, TheSharedDurationPinsAnOnsetBetweenExposures)
{
	// 25 frames/s, 20 ms exposures: on each camera's clock frame n sees
	// [40n - 10, 40n + 10] ms, and the gaps are 10..30 ms past each 40.
	// A 60 ms flash at 415 ms scene time. Each camera sees one edge inside
	// an exposure and the other in a gap, which leaves it a 20 ms range of
	// durations:
	//   camera 0 (clock = scene): 415..475, onset in a gap: 45..65 ms
	//   camera 1 (starts 12 ms later): 403..463, end in a gap: 47..67 ms
	//   camera 2 (27 ms later): 388..448, onset in a gap: 58..78 ms
	//   camera 3 (8 ms later): 407..467, end in a gap: 43..63 ms
	// Together only 58..63 ms fit: the middle, 60.5 ms, is 0.5 ms off, and
	// so are the offsets between a camera that pinned its onset and one
	// that pinned its end (those that pinned the same edge agree exactly).
	const double rate = 25, e = 0.020;
	const double starts[] = { 0.0, 0.012, 0.027, 0.008 };
	const double errors[] = { 0.0, 0.0005, 0.0, 0.0005 };
	std::vector<BrightnessSeries> cameras;
	for (double start : starts)
		cameras.push_back(series(rate, e, 25, { { 0.415 - start, 0.060, 40 } }, flat));
	auto events0 = findBrightnessEvents(cameras[0]);
	ASSERT_TRUE(events0 && events0->size() == 1u);
	EXPECT_LT(events0->front().confidence, 0.1); // camera 0 alone cannot pin it
	auto offsets = visualOffsets(cameras);
	ASSERT_TRUE(offsets) << offsets.error().message;
	for (std::size_t c = 1; c < 4; ++c) {
		const CameraOffset &o = (*offsets)[c];
		EXPECT_NEAR(std::abs(o.offsetS - (starts[c] - starts[0])), errors[c], 2e-5)
		        << "camera " << c;
		EXPECT_EQ(o.events, 1);
		// The uncertainty covers the error: the intersection's 2.5 ms where
		// the duration matters, the model error's fraction of a
		// millisecond where it does not.
		EXPECT_GE(o.uncertaintyS, errors[c]) << "camera " << c;
		EXPECT_LT(o.uncertaintyS, errors[c] > 0 ? 0.004 : 0.001) << "camera " << c;
	}

	// Cameras 0 and 1 alone allow 47..65 ms: the offset is known to 9 ms
	// only (it is 4 ms off), and the confidence says so.
	auto loose = visualOffsets({ cameras[0], cameras[1] });
	ASSERT_TRUE(loose) << loose.error().message;
	EXPECT_NEAR((*loose)[1].offsetS, 0.016, 2e-5);
	EXPECT_GT((*loose)[1].uncertaintyS, 0.008);
	EXPECT_LT((*loose)[1].confidence, 0.1);
}

TEST(VisualSync, InconsistentEventsAreReported)
{
	// Camera 1's two flashes are 30 ms further apart than camera 0's.
	const double rate = 30;
	const auto a = series(rate, 1 / rate, 60, { { 0.5, 0.05, 40 }, { 1.3, 0.05, 40 } }, flat);
	const auto b = series(rate, 1 / rate, 60, { { 0.5, 0.05, 40 }, { 1.33, 0.05, 40 } }, flat);
	auto offsets = visualOffsets({ a, b });
	ASSERT_FALSE(offsets);
	EXPECT_EQ(offsets.error().code, ErrorCode::InvalidData);
	EXPECT_NE(offsets.error().message.find("inconsistent"), std::string::npos)
	        << offsets.error().message;
	// A flash of another length is not the same flash either.
	const auto c = series(rate, 1 / rate, 60, { { 0.5, 0.09, 40 } }, flat);
	const auto d = series(rate, 1 / rate, 60, { { 0.5, 0.05, 40 } }, flat);
	auto durations = visualOffsets({ d, c });
	ASSERT_FALSE(durations);
	EXPECT_EQ(durations.error().code, ErrorCode::InvalidData);
	EXPECT_NE(durations.error().message.find("lasts"), std::string::npos)
	        << durations.error().message;
}

TEST(VisualSync, MalformedSeriesAndOptionsAreRefused)
{
	auto s = series(30, 1 / 30.0, 20, { { 0.3, 0.05, 40 } }, flat);
	BrightnessSeries shortLevels = s;
	shortLevels.level.pop_back();
	BrightnessSeries backwards = s;
	std::swap(backwards.timesS[3], backwards.timesS[4]);
	BrightnessSeries noExposure = s;
	noExposure.exposureS = 0;
	BrightnessSeries nan = s;
	nan.level[2] = std::numeric_limits<double>::quiet_NaN();
	for (const auto *bad : { &shortLevels, &backwards, &noExposure, &nan }) {
		auto events = findBrightnessEvents(*bad);
		ASSERT_FALSE(events);
		EXPECT_EQ(events.error().code, ErrorCode::InvalidArgument);
	}
	auto named = visualOffsets({ s, backwards });
	ASSERT_FALSE(named);
	EXPECT_NE(named.error().message.find("camera 1"), std::string::npos);
	EXPECT_NE(named.error().message.find("increase"), std::string::npos);
	VisualEventOptions o;
	o.contextFrames = 0;
	EXPECT_FALSE(o.validate().ok());
	EXPECT_FALSE(findBrightnessEvents(s, o));
	VisualSyncOptions so;
	so.matchToleranceS = -1;
	EXPECT_FALSE(visualOffsets({ s, s }, so));
	EXPECT_FALSE(visualOffsets({}));
}

} // namespace
} // namespace timeslice::core
