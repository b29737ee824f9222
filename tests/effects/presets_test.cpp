// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Shot presets: over several synthetic lattices (line and arc rigs,
// unsynchronised cameras with jittered timestamps, 16 to 30 fps) every
// preset's shot is valid, round-trips through JSON exactly, and every
// sample of every frame lies inside the lattice with weights summing to 1,
// the exposure windows whole; the time ramp integrates its speeds exactly
// and is cut at the span's end; frame-rate conversion hits every recorded
// frame exactly; options outside the lattice are refused by name; the
// context of a real take's lattice.
#include "timeslice/effects/presets.h"

#include <cmath>
#include <functional>
#include <numeric>

#include <gtest/gtest.h>

#include "test_support.h"
#include "timeslice/core/alignment.h"

namespace fs = std::filesystem;
using namespace timeslice::effects;
using timeslice::core::ErrorCode;

namespace {

/// A lattice's context: cameras at \p s, each recording at \p fps from its
/// own offset (unsynchronised) with deterministic timestamp jitter of up
/// to \p jitter seconds, for about \p seconds.
ShotContext context(const std::vector<double> &s, double fps, double seconds, double jitter)
{
	ShotContext c;
	c.take = TakeRef { "takes/synthetic", "synthetic", "2026-12-19T12:00:00Z" };
	c.width = 320;
	c.height = 180;
	c.tMin = -1e300;
	c.tMax = 1e300;
	for (std::size_t i = 0; i < s.size(); ++i) {
		ContextCamera cam { "cam" + std::to_string(i), s[i], fps, {} };
		const double offset = 0.37 * static_cast<double>(i) / fps + 0.013;
		const int n = static_cast<int>(seconds * fps);
		for (int k = 0; k < n; ++k)
			cam.times.push_back(offset + k / fps +
			                    jitter * std::sin(1.7 * k + static_cast<double>(i)));
		c.tMin = std::max(c.tMin, cam.times.front());
		c.tMax = std::min(c.tMax, cam.times.back());
		c.cameras.push_back(std::move(cam));
	}
	c.frameInterval = 1 / fps;
	return c;
}

std::vector<ShotContext> contexts()
{
	return {
		context({ 0, 1, 2 }, 25, 4, 0.001), // line, positions by index
		context({ -35, -25, -15, -5, 5, 15, 25, 35 }, 30, 3, 0.0005), // arc in degrees
		context({ 10, 12.5, 20, 31, 40 }, 16, 6, 0.002), // uneven spacing, 16 fps
		context({ 3, 2, 1, 0 }, 24, 2.5, 0), // rig order descending in s
	};
}

/// Every preset with its default options (and a region and mask where
/// they are required).
std::vector<std::pair<std::string, timeslice::core::Result<Shot>>> allPresets(const ShotContext &c)
{
	MotionCompensationOptions motion;
	motion.region = MotionRegion { 40, 30, 100, 60, 0.5 };
	RestorationOptions restore;
	restore.mask = "masks/damage.png";
	restore.frame = static_cast<int>(c.cameras[(c.cameras.size() - 1) / 2].times.size() / 2);
	TimeRampOptions rampBlur;
	rampBlur.shutter = 1;
	rampBlur.samples = 8;
	SpaceBlurOptions spanBlur;
	spanBlur.span = 0.6 * (c.limits().sMax - c.limits().sMin);
	spanBlur.samples = 9;
	TimeBlurOptions moving;
	moving.to = c.cameras.back().id;
	moving.blurCamera = true;
	moving.align = WindowAlign::After;
	LongExposureOptions centred;
	centred.align = WindowAlign::Centred;
	centred.to = c.cameras.front().id;
	centred.window = 0.25;
	centred.samples = 64;
	MultipleExposureOptions decaying;
	decaying.decay = 0.5;
	decaying.count = 5;
	SlowMotionOptions slowMoving;
	slowMoving.to = c.cameras.front().id;
	slowMoving.easing = Easing::EaseInOut;
	return {
		{ "frozen_moment", frozenMoment(c) },
		{ "live_action", liveAction(c) },
		{ "stop_start",
		  stopStart(c, StopStartOptions { .runBefore = 0.5, .runAfter = 0.5 }) },
		{ "slow_motion", slowMotion(c) },
		{ "slow_motion", slowMotion(c, slowMoving) },
		{ "time_ramp", timeRamp(c) },
		{ "time_ramp", timeRamp(c, rampBlur) },
		{ "space_ramp", spaceRamp(c) },
		{ "space_ramp", spaceRamp(c, SpaceRampOptions { .timeSpeed = 0.1 }) },
		{ "time_blur", timeBlur(c) },
		{ "time_blur", timeBlur(c, moving) },
		{ "space_blur", spaceBlur(c) },
		{ "space_blur", spaceBlur(c, spanBlur) },
		{ "long_exposure", longExposure(c) },
		{ "long_exposure", longExposure(c, centred) },
		{ "multiple_exposure", multipleExposure(c) },
		{ "multiple_exposure", multipleExposure(c, decaying) },
		{ "motion_compensation", motionCompensation(c, motion) },
		{ "restoration", restoration(c, restore) },
		{ "frame_rate_conversion", frameRateConversion(c) },
		{ "frame_rate_conversion", frameRateConversion(c, { .fps = 24, .sourceFps = 16 }) },
	};
}

std::string errorOf(const timeslice::core::Result<Shot> &shot)
{
	return shot ? std::string("(no error)") : shot.error().message;
}

void expectRefused(const timeslice::core::Result<Shot> &shot, const std::string &part)
{
	ASSERT_FALSE(shot) << "expected an error containing " << part;
	EXPECT_EQ(shot.error().code, ErrorCode::InvalidArgument) << shot.error().message;
	EXPECT_NE(shot.error().message.find(part), std::string::npos) << shot.error().message;
}

} // namespace

TEST(Presets, EverySampleOfEveryPresetStaysInsideTheLattice)
{
	int shots = 0;
	long samples = 0;
	for (const ShotContext &c : contexts()) {
		ASSERT_TRUE(c.check()) << c.check().error().message;
		const ShotLimits l = c.limits();
		for (const auto &[preset, result] : allPresets(c)) {
			SCOPED_TRACE(preset + " over s " + std::to_string(l.sMin) + ".." +
			             std::to_string(l.sMax));
			ASSERT_TRUE(result) << result.error().message;
			const Shot &shot = *result;
			++shots;
			EXPECT_EQ(shot.preset, preset);
			EXPECT_EQ(shot.limits, l);
			EXPECT_EQ(shot.take, c.take);
			EXPECT_EQ(shot.width, c.width);
			EXPECT_TRUE(shot.validate()) << shot.validate().error().message;
			EXPECT_GT(shot.frames, 0);
			const Exposure &e = shot.exposure;
			for (int f = 0; f < shot.frames; ++f) {
				const auto frame = shot.frameSamples(f);
				ASSERT_FALSE(frame.empty());
				double sum = 0;
				for (const Sample &s : frame) {
					ASSERT_GE(s.s, l.sMin) << "frame " << f;
					ASSERT_LE(s.s, l.sMax) << "frame " << f;
					ASSERT_GE(s.t, l.tMin) << "frame " << f;
					ASSERT_LE(s.t, l.tMax) << "frame " << f;
					ASSERT_GT(s.weight, 0);
					sum += s.weight;
				}
				ASSERT_NEAR(sum, 1, 1e-12) << "frame " << f;
				samples += static_cast<long>(frame.size());
				// The presets keep exposure windows whole: a long
				// exposure's samples are window / N apart at every frame,
				// a multiple exposure's instants are never clamped.
				if (e.kind == ExposureKind::LongExposure) {
					ASSERT_EQ(frame.size(),
					          static_cast<std::size_t>(e.samples));
					ASSERT_NEAR(frame.back().t - frame.front().t,
					            e.window * (e.samples - 1) / e.samples, 1e-9)
					        << "frame " << f;
				}
				if (e.kind == ExposureKind::MultipleExposure) {
					ASSERT_EQ(frame.size(), e.instants.size());
					for (std::size_t i = 0; i < frame.size(); ++i)
						ASSERT_EQ(frame[i].t, shot.tAt(f) + e.instants[i].t)
						        << "frame " << f << " instant " << i;
				}
			}
		}
	}
	EXPECT_EQ(shots, 4 * 21);
	RecordProperty("samples", static_cast<int>(samples));
}

TEST(Presets, EveryPresetRoundTripsThroughJsonExactly)
{
	for (const ShotContext &c : contexts())
		for (const auto &[preset, result] : allPresets(c)) {
			ASSERT_TRUE(result) << preset << ": " << result.error().message;
			auto back = shotFromJson(shotToJson(*result), preset + ".json");
			ASSERT_TRUE(back) << back.error().message;
			EXPECT_EQ(*back, *result) << preset;
			for (int f = 0; f < result->frames; f += 7)
				EXPECT_EQ(back->frameSamples(f), result->frameSamples(f)) << preset;
		}
}

TEST(Presets, FrozenMomentSweepsFirstToLastAtTheMiddle)
{
	const ShotContext c = contexts()[1];
	auto shot = frozenMoment(c, FrozenMomentOptions { .duration = 2, .fps = 50 });
	ASSERT_TRUE(shot) << shot.error().message;
	EXPECT_EQ(shot->frames, 101); // frames 0..100 at 50 fps over 2 s
	EXPECT_EQ(shot->sAt(0), -35);
	EXPECT_EQ(shot->sAt(100), 35);
	EXPECT_DOUBLE_EQ(shot->sAt(25), -35 + 70 * 0.15625); // smoothstep at a quarter
	for (int f = 0; f < shot->frames; ++f)
		EXPECT_EQ(shot->tAt(f), 0.5 * (c.tMin + c.tMax));
	// Named cameras, a chosen instant.
	auto named = frozenMoment(c, { .time = c.tMin, .from = "cam6", .to = "cam2" });
	ASSERT_TRUE(named) << named.error().message;
	EXPECT_EQ(named->sAt(0), 25);
	EXPECT_EQ(named->sAt(named->frames - 1), -15);
	EXPECT_DOUBLE_EQ(named->fps, 30);
	EXPECT_EQ(named->name, "frozen_moment");
}

TEST(Presets, TimeRampIntegratesItsSpeeds)
{
	// 100 % -> 10 % -> 100 % over 3 s: the scene time covered is the
	// trapezoids' area, 1.5 (1 + 0.1) / 2 * 2 = 1.65 s.
	const ShotContext c = context({ 0, 1, 2 }, 25, 5, 0.001);
	TimeRampOptions o;
	o.speed = { { 0, 100 }, { 1.5, 10 }, { 3, 100 } };
	auto shot = timeRamp(c, o);
	ASSERT_TRUE(shot) << shot.error().message;
	EXPECT_EQ(shot->frames, 76);
	EXPECT_EQ(shot->tAt(0), c.tMin);
	EXPECT_NEAR(shot->tAt(75) - shot->tAt(0), 1.65, 1e-12);
	EXPECT_NEAR(shot->tAt(shot->frames - 1), shot->time.keys.back().value, 0);
	// Monotone, and the speed between frames follows the keys: 1 at the
	// ends, 0.1 in the middle, linear in between.
	for (int f = 1; f < shot->frames; ++f)
		EXPECT_GT(shot->tAt(f), shot->tAt(f - 1)) << f;
	const auto speed = [&](double u) {
		const double h = 1e-4;
		return (shot->time.valueAt(u + h) - shot->time.valueAt(u - h)) / (2 * h);
	};
	EXPECT_NEAR(speed(0.5), 1 - 0.6 * 0.5, 1e-9);
	EXPECT_NEAR(speed(1.5), 0.1, 1e-4); // the kink: the average of both sides
	EXPECT_NEAR(speed(2.25), 0.1 + 0.6 * 0.75, 1e-9);
	// The closed form at a frame: u = 1 s gives 1 - 0.3 = 0.7 s.
	EXPECT_NEAR(shot->tAt(25) - c.tMin, 0.7, 1e-12);
}

TEST(Presets, TimeRampIsCutAtTheSpansEnd)
{
	// Only 1 s of common time after the start: the ramp of the previous
	// test covers 0.825 s in its first 1.5 s, then 0.1 u + 0.3 u^2 more,
	// which reaches 1 s at u = (-0.1 + sqrt(0.22)) / 0.6 after the kink.
	const ShotContext c = context({ 0, 1, 2 }, 25, 5, 0.001);
	TimeRampOptions o;
	o.speed = { { 0, 100 }, { 1.5, 10 }, { 3, 100 } };
	o.start = c.tMax - 1;
	auto shot = timeRamp(c, o);
	ASSERT_TRUE(shot) << shot.error().message;
	const double cut = 1.5 + (-0.1 + std::sqrt(0.22)) / 0.6;
	EXPECT_NEAR(shot->time.keys.back().at, cut, 1e-12);
	EXPECT_EQ(shot->time.keys.back().value, c.tMax);
	EXPECT_EQ(shot->frames, static_cast<int>(std::floor(cut * 25)) + 1);
	EXPECT_LE(shot->tAt(shot->frames - 1), c.tMax);
	// The cut segment still integrates the speed: at u = 2 (inside it)
	// 0.825 + 0.1 * 0.5 + 0.3 * 0.25.
	EXPECT_NEAR(shot->time.valueAt(2) - *o.start, 0.825 + 0.05 + 0.075, 1e-12);
	// Speed 0 everywhere: time stands still.
	o.speed = { { 0, 0 } };
	o.duration = 1;
	auto still = timeRamp(c, o);
	ASSERT_TRUE(still) << still.error().message;
	EXPECT_EQ(still->tAt(still->frames - 1), *o.start);
}

TEST(Presets, SpaceRampEndsAtTheCameraWithVaryingSpeed)
{
	const ShotContext c = contexts()[0];
	auto shot = spaceRamp(
	        c, SpaceRampOptions { .speed = { { 0, 100 }, { 1, 0 }, { 2, 100 } }, .fps = 50 });
	ASSERT_TRUE(shot) << shot.error().message;
	EXPECT_EQ(shot->sAt(0), 0);
	EXPECT_EQ(shot->sAt(shot->frames - 1), 2);
	// Symmetric speeds: halfway in output time is halfway along the rig,
	// and the view is at rest there.
	EXPECT_NEAR(shot->sAt(50), 1, 1e-12);
	EXPECT_NEAR(shot->sAt(51) - shot->sAt(50), 0, 1e-3);
	EXPECT_GT(shot->sAt(1) - shot->sAt(0), 0.03);
	for (int f = 1; f < shot->frames; ++f)
		EXPECT_GE(shot->sAt(f), shot->sAt(f - 1));
}

TEST(Presets, FrameRateConversionHitsEveryRecordedFrame)
{
	// 25 fps with 1 ms of timestamp jitter, to 50 fps.
	const ShotContext c = context({ 0, 1, 2 }, 25, 3, 0.001);
	auto shot = frameRateConversion(c, { .camera = "cam1", .fps = 50 });
	ASSERT_TRUE(shot) << shot.error().message;
	std::vector<double> recorded;
	for (const double t : c.cameras[1].times)
		if (t >= c.tMin && t <= c.tMax)
			recorded.push_back(t);
	ASSERT_GT(recorded.size(), 60u);
	EXPECT_EQ(shot->frames, static_cast<int>(2 * recorded.size() - 1));
	for (std::size_t k = 0; k < recorded.size(); ++k) {
		const int f = static_cast<int>(2 * k);
		EXPECT_EQ(shot->tAt(f), recorded[k]) << "recorded frame " << k;
		EXPECT_EQ(shot->sAt(f), 1);
		if (k + 1 < recorded.size()) {
			EXPECT_NEAR(shot->tAt(f + 1), 0.5 * (recorded[k] + recorded[k + 1]), 1e-12)
			        << "midway after " << k;
		}
	}
	// 16 -> 24 fps: every second recorded frame is an output frame, and
	// the ones between fall a third and two thirds of the way.
	const ShotContext film = context({ 0, 1 }, 16, 4, 0.002);
	auto film24 = frameRateConversion(film, { .camera = "cam0", .fps = 24 });
	ASSERT_TRUE(film24) << film24.error().message;
	std::vector<double> frames16;
	for (const double t : film.cameras[0].times)
		if (t >= film.tMin && t <= film.tMax)
			frames16.push_back(t);
	for (std::size_t k = 0; k + 2 < frames16.size(); k += 2) {
		const int f = static_cast<int>(3 * k / 2);
		EXPECT_EQ(film24->tAt(f), frames16[k]);
		EXPECT_NEAR(film24->tAt(f + 1),
		            frames16[k] + (frames16[k + 1] - frames16[k]) * 2 / 3, 1e-12);
	}
}

TEST(Presets, FrameRateConversionMeasuresAnUnknownRate)
{
	// No nominal rate: 1 / the median interval, rounded to 0.001 fps, is
	// 25 exactly, so output frame 2k is recorded frame k again.
	ShotContext c = context({ 0, 1 }, 25, 2, 0);
	for (auto &cam : c.cameras)
		cam.rate = 0;
	auto shot = frameRateConversion(c, { .camera = "cam0", .fps = 50 });
	ASSERT_TRUE(shot) << shot.error().message;
	EXPECT_EQ(shot->time.keys[1].at, 1.0 / 25);
	std::vector<double> recorded;
	for (const double t : c.cameras[0].times)
		if (t >= c.tMin && t <= c.tMax)
			recorded.push_back(t);
	for (std::size_t k = 0; k < recorded.size(); ++k)
		EXPECT_EQ(shot->tAt(static_cast<int>(2 * k)), recorded[k]) << k;
}

TEST(Presets, MultipleExposureSamplesExactlyTheInstants)
{
	const ShotContext c = contexts()[0];
	MultipleExposureOptions o;
	o.count = 3;
	o.spacing = 0.2;
	o.decay = 0.5;
	auto shot = multipleExposure(c, o);
	ASSERT_TRUE(shot) << shot.error().message;
	EXPECT_NEAR(shot->tAt(0), c.tMin + 0.4, 1e-12); // the earliest instant at tMin
	EXPECT_GE(shot->frameSamples(0)[2].t, c.tMin);
	for (int f = 0; f < shot->frames; f += 5) {
		const auto samples = shot->frameSamples(f);
		ASSERT_EQ(samples.size(), 3u);
		for (int j = 0; j < 3; ++j) {
			EXPECT_EQ(samples[j].t, shot->tAt(f) + -j * 0.2);
			EXPECT_EQ(samples[j].s, shot->sAt(f));
		}
		EXPECT_NEAR(samples[0].weight, 4.0 / 7, 1e-15);
		EXPECT_NEAR(samples[1].weight, 2.0 / 7, 1e-15);
		EXPECT_NEAR(samples[2].weight, 1.0 / 7, 1e-15);
	}
	EXPECT_LE(shot->tAt(shot->frames - 1), c.tMax);
}

TEST(Presets, StopStartRunsStopsAndRunsOn)
{
	const ShotContext c = contexts()[0];
	const double mid = 0.5 * (c.tMin + c.tMax);
	auto shot = stopStart(
	        c, StopStartOptions { .runBefore = 1, .move = 2, .runAfter = 1, .fps = 10 });
	ASSERT_TRUE(shot) << shot.error().message;
	EXPECT_EQ(shot->frames, 41);
	EXPECT_NEAR(shot->tAt(0), mid - 1, 1e-12);
	EXPECT_EQ(shot->tAt(10), mid);
	EXPECT_EQ(shot->tAt(20), mid);
	EXPECT_EQ(shot->tAt(30), mid);
	EXPECT_NEAR(shot->tAt(40), mid + 1, 1e-12);
	EXPECT_EQ(shot->sAt(5), 0);
	EXPECT_EQ(shot->sAt(10), 0);
	EXPECT_EQ(shot->sAt(20), 1);
	EXPECT_EQ(shot->sAt(30), 2);
	EXPECT_EQ(shot->sAt(40), 2);
}

TEST(Presets, SlowMotionRunsAtAQuarter)
{
	const ShotContext c = contexts()[0];
	auto shot = slowMotion(c, SlowMotionOptions { .duration = 2, .fps = 25 });
	ASSERT_TRUE(shot) << shot.error().message;
	EXPECT_EQ(shot->tAt(0), c.tMin);
	EXPECT_NEAR(shot->tAt(50) - shot->tAt(0), 0.5, 1e-12);
	EXPECT_EQ(shot->sAt(7), 1); // the middle camera
	// Default duration: until the span's end.
	auto all = slowMotion(c);
	ASSERT_TRUE(all) << all.error().message;
	EXPECT_EQ(all->time.keys.back().value, c.tMax);
	EXPECT_NEAR(all->time.keys.back().at, 4 * (c.tMax - c.tMin), 1e-9);
}

TEST(Presets, OptionsOutsideTheLatticeAreRefusedByName)
{
	const ShotContext c = contexts()[0];
	expectRefused(frozenMoment(c, { .time = c.tMax + 1 }), "time = ");
	expectRefused(frozenMoment(c, { .time = c.tMax + 1 }),
	              "outside the take's common time span [");
	expectRefused(frozenMoment(c, { .from = "nope" }), "from = 'nope' is not a camera");
	expectRefused(frozenMoment(c, { .from = "nope" }), "cam0, cam1, cam2");
	expectRefused(frozenMoment(c, { .duration = 0 }), "duration = 0 must be > 0");
	expectRefused(frozenMoment(c, { .fps = -5 }), "fps = -5");
	expectRefused(liveAction(c, { .duration = 100 }), "covers 25 s of scene time, longer than");
	expectRefused(liveAction(c, { .duration = 2, .start = c.tMax - 0.4 }), "past the span");
	expectRefused(stopStart(c, { .stopAt = c.tMin + 0.1 }), "outside the span");
	expectRefused(slowMotion(c, { .start = c.tMin, .duration = 1000 }),
	              "past the take's common");
	expectRefused(timeRamp(c, { .speed = { { 0, 100 }, { 1, -10 } } }), "speed[1].percent");
	expectRefused(timeRamp(c, { .speed = { { 1, 100 }, { 1, 10 } } }), "speed[1].at");
	expectRefused(spaceRamp(c, { .speed = { { 0, 0 }, { 1, 0 } } }), "never moves");
	expectRefused(timeBlur(c, { .samples = 0 }), "samples = 0");
	expectRefused(longExposure(c, { .window = 100 }), "window = 100 s is longer than the span");
	expectRefused(longExposure(c, { .start = c.tMin }),
	              "outside the span less the exposure window");
	expectRefused(multipleExposure(c, { .count = 3, .spacing = 0.2, .start = c.tMin + 0.3 }),
	              "start = ");
	expectRefused(motionCompensation(c, { .region = { 300, 0, 40, 10, 0 } }), "region 40 x 10");
	expectRefused(restoration(c, { .mask = "" }), "mask is empty");
	expectRefused(restoration(c, { .frame = 100000, .mask = "m.png" }), "frame = 100000");
	expectRefused(frameRateConversion(c, { .camera = "cam9" }), "camera = 'cam9'");
	// A lattice of stills has no recording rate: fps must be given.
	ShotContext stills = c;
	stills.frameInterval = 0;
	for (auto &cam : stills.cameras)
		cam.rate = 0;
	expectRefused(frozenMoment(stills), "give fps");
	// Without nominal rates the measured interval is rounded to 0.001 fps.
	ShotContext measured = stills;
	measured.frameInterval = 0.0400003;
	EXPECT_EQ(frozenMoment(measured).value().fps, 25);
	EXPECT_EQ(frozenMoment(c).value().fps, 25); // the nominal rate
	EXPECT_TRUE(frozenMoment(stills, { .fps = 25 }))
	        << errorOf(frozenMoment(stills, { .fps = 25 }));
	// A broken context is refused before any preset reads it.
	ShotContext twice = c;
	twice.cameras[1].id = "cam0";
	ASSERT_FALSE(frozenMoment(twice));
	EXPECT_NE(errorOf(frozenMoment(twice)).find("two cameras are called 'cam0'"),
	          std::string::npos);
}

class ShotContextTest : public timeslice::test::ScratchDirTest
{
};

TEST_F(ShotContextTest, FromALatticeOfARealTake)
{
	// Three cameras at 25 fps, placed 0, 1, 2, started 8 and 16 ms apart.
	using namespace timeslice::core;
	TakeManifest m;
	m.name = "ring";
	m.startTimeUtc = "2026-12-19T12:00:00Z";
	for (int i = 0; i < 3; ++i) {
		TakeCamera cam;
		cam.id = "c" + std::to_string(i);
		cam.backend = "virtual";
		cam.format = PixelFormat::Mono8;
		cam.width = 16;
		cam.height = 12;
		cam.rate = 25;
		cam.position = 2 - i; // given out of rig order
		m.cameras.push_back(cam);
	}
	const fs::path dir = dir_ / "take";
	{
		auto writer = TakeWriter::create(dir, m);
		ASSERT_TRUE(writer) << writer.error().message;
		std::vector<std::uint8_t> frame(16 * 12, 128);
		for (std::size_t i = 0; i < 3; ++i)
			for (std::uint64_t k = 0; k < 20; ++k) {
				const std::int64_t ns = static_cast<std::int64_t>(i) * 8'000'000 +
				                        static_cast<std::int64_t>(k) * 40'000'000;
				ASSERT_TRUE((*writer)->camera(i).writeFrame(k, ns, ns, frame.data(),
				                                            frame.size()));
			}
	}
	auto take = TakeReader::open(dir);
	ASSERT_TRUE(take) << take.error().message;
	auto lattice = Lattice::build(*take, timestampAlignment(*take));
	ASSERT_TRUE(lattice) << lattice.error().message;
	auto c = shotContext(*take, *lattice);
	ASSERT_TRUE(c) << c.error().message;
	EXPECT_TRUE(c->check());
	EXPECT_EQ(c->take.path, dir.string());
	EXPECT_EQ(c->take.name, "ring");
	EXPECT_EQ(c->take.startTimeUtc, "2026-12-19T12:00:00Z");
	EXPECT_EQ(c->width, 16);
	EXPECT_EQ(c->height, 12);
	ASSERT_EQ(c->cameras.size(), 3u);
	for (std::size_t i = 0; i < 3; ++i) {
		const auto &cam = lattice->cameras()[i];
		EXPECT_EQ(c->cameras[i].id, cam.id);
		EXPECT_EQ(c->cameras[i].s, cam.s);
		EXPECT_EQ(c->cameras[i].times, cam.times);
	}
	EXPECT_EQ(c->cameras.front().id, "c2"); // s = 0 first
	EXPECT_EQ(std::make_pair(c->tMin, c->tMax), lattice->commonTimeRange());
	EXPECT_NEAR(c->frameInterval, 0.04, 1e-9);
	// A shot made from it samples only where the lattice can render.
	auto shot = liveAction(*c, { .duration = 2, .speed = 0.2 });
	ASSERT_TRUE(shot) << shot.error().message;
	for (int f = 0; f < shot->frames; ++f)
		for (const Sample &s : shot->frameSamples(f))
			EXPECT_TRUE(lattice->locate(s.s, s.t))
			        << "frame " << f << " at (" << s.s << ", " << s.t << ")";
}
