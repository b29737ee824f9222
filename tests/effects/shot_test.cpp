// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The shot format: easing curves at known points, paths, every exposure's
// samples (midpoints, weights, windows cut at the limits and the shot's
// ends), an exact JSON round trip through an atomic save, and errors that
// name the file and the field for malformed, incomplete, mistyped and
// newer files.
#include "timeslice/effects/shot.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <gtest/gtest.h>

#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::effects;
using timeslice::core::ErrorCode;

namespace {

/// A valid shot using every field: awkward doubles (0.1, 1/3, 1e-300)
/// that print exactly only with enough digits, every optional part.
Shot fullShot()
{
	Shot shot;
	shot.name = "ring \"final\"";
	shot.preset = "time_ramp";
	shot.take = TakeRef { "takes/ring", "ring", "2026-12-12T16:00:00Z" };
	shot.width = 1920;
	shot.height = 1080;
	shot.fps = 30000.0 / 1001.0;
	shot.frames = 97;
	shot.limits = ShotLimits { -35, 35.000000000000007, 0.1, 1.0 / 3 + 4 };
	shot.camera.keys = { { 0, -35, Easing::EaseInOut, 1 },
		             { 0.1, 1e-300, Easing::Hold, 1 },
		             { 1.0 / 3, 35.000000000000007, Easing::Quadratic,
		               0.123456789012345678 },
		             { 2.5, 0.30000000000000004, Easing::EaseOut, 1 } };
	shot.time.keys = { { 0, 0.1, Easing::Quadratic, 1.9999999999999998 },
		           { 1.5, 2.2, Easing::EaseIn, 1 },
		           { 3, 1.0 / 3 + 4, Easing::Linear, 1 } };
	shot.exposure.kind = ExposureKind::MultipleExposure;
	shot.exposure.samples = 17;
	shot.exposure.shutter = 0.7;
	shot.exposure.span = 0.25;
	shot.exposure.window = 0.125;
	shot.exposure.align = WindowAlign::After;
	shot.exposure.instants = { { -0.2, 0.1 }, { 0, 1.0 / 7 }, { 0.05, 3 } };
	shot.motionCompensation = MotionRegion { 100, 200, 640, 360, 0.7 };
	shot.restoration = Restoration { "cam-03", 41, "masks/scratch 41.png" };
	shot.notes = { { "author", "ö" }, { "why", "line\nbreak" } };
	return shot;
}

/// A plain shot over limits s in [0, 4], t in [10, 20] at 10 fps, frames 0..20:
/// s = 1 + u, t = 10 + 2u (u = output seconds).
Shot linearShot()
{
	Shot shot;
	shot.width = 64;
	shot.height = 48;
	shot.fps = 10;
	shot.frames = 21;
	shot.limits = ShotLimits { 0, 4, 10, 20 };
	shot.camera.keys = { { 0, 1, Easing::Linear, 1 }, { 2, 3, Easing::Linear, 1 } };
	shot.time.keys = { { 0, 10, Easing::Linear, 1 }, { 2, 14, Easing::Linear, 1 } };
	return shot;
}

double weightSum(const std::vector<Sample> &samples)
{
	return std::accumulate(samples.begin(), samples.end(), 0.0,
	                       [](double a, const Sample &s) { return a + s.weight; });
}

/// Replaces the first occurrence of \p from in \p text.
std::string replaced(std::string text, const std::string &from, const std::string &to)
{
	const auto at = text.find(from);
	EXPECT_NE(at, std::string::npos) << from;
	if (at != std::string::npos)
		text.replace(at, from.size(), to);
	return text;
}

class ShotFile : public timeslice::test::ScratchDirTest
{
};

} // namespace

TEST(Easing, CurvesAtKnownPoints)
{
	// Smoothstep: 3u^2 - 2u^3.
	EXPECT_EQ(ease(Easing::EaseInOut, 0.25), 0.15625);
	EXPECT_EQ(ease(Easing::EaseInOut, 0.5), 0.5);
	EXPECT_EQ(ease(Easing::EaseInOut, 0.75), 0.84375);
	EXPECT_EQ(ease(Easing::EaseIn, 0.5), 0.25);
	EXPECT_EQ(ease(Easing::EaseIn, 0.25), 0.0625);
	EXPECT_EQ(ease(Easing::EaseOut, 0.5), 0.75);
	EXPECT_EQ(ease(Easing::EaseOut, 0.25), 0.4375);
	EXPECT_EQ(ease(Easing::Linear, 0.3), 0.3);
	EXPECT_EQ(ease(Easing::Hold, 0.999), 0.0);
	EXPECT_EQ(ease(Easing::Hold, 1.0), 1.0);
	// Quadratic spans EaseIn (slope 0), Linear (1) and EaseOut (2).
	for (const double u : { 0.125, 0.5, 0.875 }) {
		EXPECT_EQ(ease(Easing::Quadratic, u, 0), ease(Easing::EaseIn, u));
		EXPECT_EQ(ease(Easing::Quadratic, u, 1), u);
		EXPECT_EQ(ease(Easing::Quadratic, u, 2), ease(Easing::EaseOut, u));
	}
	EXPECT_EQ(ease(Easing::Quadratic, 0.5, 0.5), 0.5 * 0.5 + 0.5 * 0.25);
	// Every curve runs from 0 to 1, monotone, and clamps u.
	for (const Easing e : { Easing::Linear, Easing::EaseInOut, Easing::EaseIn, Easing::EaseOut,
	                        Easing::Hold, Easing::Quadratic }) {
		EXPECT_EQ(ease(e, 0, 1.5), 0.0) << easingName(e);
		EXPECT_EQ(ease(e, 1, 1.5), 1.0) << easingName(e);
		EXPECT_EQ(ease(e, -3, 1.5), 0.0) << easingName(e);
		EXPECT_EQ(ease(e, 7, 1.5), 1.0) << easingName(e);
		double previous = 0;
		for (int i = 1; i <= 64; ++i) {
			const double v = ease(e, i / 64.0, 1.5);
			EXPECT_GE(v, previous) << easingName(e) << " at " << i;
			previous = v;
		}
	}
}

TEST(Easing, NamesParseBack)
{
	for (const Easing e : { Easing::Linear, Easing::EaseInOut, Easing::EaseIn, Easing::EaseOut,
	                        Easing::Hold, Easing::Quadratic })
		EXPECT_EQ(parseEasing(easingName(e)).value(), e);
	auto bad = parseEasing("bounce");
	ASSERT_FALSE(bad);
	EXPECT_NE(bad.error().message.find("ease_in_out"), std::string::npos)
	        << bad.error().message;
}

TEST(Path, ValuesBetweenAndOutsideKeys)
{
	Path p;
	p.keys = { { 1, 10, Easing::EaseInOut, 1 },
		   { 3, 20, Easing::Hold, 1 },
		   { 5, 8, Easing::Linear, 1 } };
	EXPECT_EQ(p.valueAt(-100), 10); // before the first key: its value
	EXPECT_EQ(p.valueAt(1), 10);
	EXPECT_EQ(p.valueAt(1.5), 10 + 0.15625 * 10); // u = 0.25 of the smoothstep
	EXPECT_EQ(p.valueAt(2), 15);
	EXPECT_EQ(p.valueAt(3), 20); // exactly the key's value
	EXPECT_EQ(p.valueAt(4.999), 20); // held until the next key
	EXPECT_EQ(p.valueAt(5), 8);
	EXPECT_EQ(p.valueAt(1e9), 8); // after the last: its value
	EXPECT_TRUE(std::isnan(p.valueAt(std::nan(""))));
	EXPECT_TRUE(std::isnan(Path {}.valueAt(0)));
	EXPECT_EQ(p.range(), std::make_pair(8.0, 20.0));
	EXPECT_EQ(Path::constant(2.5).valueAt(-1), 2.5);
	EXPECT_EQ(Path::constant(2.5).valueAt(99), 2.5);
}

TEST(Path, ValidateNamesTheKey)
{
	Path p;
	EXPECT_NE(p.validate("camera").error().message.find("camera has no keyframes"),
	          std::string::npos);
	p.keys = { { 0, 1, Easing::Linear, 1 }, { 0, 2, Easing::Linear, 1 } };
	auto unsorted = p.validate("camera");
	ASSERT_FALSE(unsorted);
	EXPECT_EQ(unsorted.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(unsorted.error().message.find("camera[1].at"), std::string::npos)
	        << unsorted.error().message;
	p.keys = { { 0, 1, Easing::Linear, 1 }, { 1, std::nan(""), Easing::Linear, 1 } };
	EXPECT_NE(p.validate("time").error().message.find("time[1].value"), std::string::npos);
	p.keys = { { 0, 1, Easing::Quadratic, 2.5 }, { 1, 2, Easing::Linear, 1 } };
	EXPECT_NE(p.validate("time").error().message.find("time[0].slope"), std::string::npos);
	p.keys[0].slope = 2;
	EXPECT_TRUE(p.validate("time"));
}

TEST(ShotSamples, PlainIsThePathsPoint)
{
	const Shot shot = linearShot();
	ASSERT_TRUE(shot.validate()) << shot.validate().error().message;
	EXPECT_EQ(shot.outputTime(5), 0.5);
	EXPECT_EQ(shot.sAt(5), 1.5);
	EXPECT_EQ(shot.tAt(5), 11);
	EXPECT_EQ(shot.frameSamples(5), (std::vector<Sample> { { 1.5, 11, 1 } }));
}

TEST(ShotSamples, TimeBlurSamplesTheShutterThroughTheTimePath)
{
	Shot shot = linearShot();
	shot.exposure.kind = ExposureKind::TimeBlur;
	shot.exposure.shutter = 1;
	shot.exposure.samples = 4;
	// Frame 5 (u = 0.5): shutter [0.45, 0.55], midpoints 0.4625 + k 0.025;
	// t = 10 + 2u, s stays at the frame's 1.5.
	const auto samples = shot.frameSamples(5);
	ASSERT_EQ(samples.size(), 4u);
	for (int k = 0; k < 4; ++k) {
		EXPECT_NEAR(samples[k].t, 10 + 2 * (0.4625 + 0.025 * k), 1e-12) << k;
		EXPECT_EQ(samples[k].s, 1.5);
		EXPECT_EQ(samples[k].weight, 0.25);
	}
	// A half shutter after the frame: [0.5, 0.55].
	shot.exposure.shutter = 0.5;
	shot.exposure.align = WindowAlign::After;
	EXPECT_NEAR(shot.frameSamples(5)[0].t, 10 + 2 * (0.5 + 0.05 / 8), 1e-12);
	// The first frame's centred window is cut at the shot's start:
	// [0, 0.05] instead of [-0.05, 0.05], so no sample stacks on t = 10.
	shot.exposure.shutter = 1;
	shot.exposure.align = WindowAlign::Centred;
	const auto first = shot.frameSamples(0);
	EXPECT_NEAR(first[0].t, 10 + 2 * 0.00625, 1e-12);
	EXPECT_NEAR(first[3].t, 10 + 2 * 0.04375, 1e-12);
	// And the last frame's at its end (frame 20, u = 2).
	const auto last = shot.frameSamples(20);
	EXPECT_NEAR(last[3].t, 10 + 2 * (2 - 0.00625), 1e-12);
}

TEST(ShotSamples, SpaceTimeBlurMovesBothPaths)
{
	Shot shot = linearShot();
	shot.exposure.kind = ExposureKind::SpaceTimeBlur;
	shot.exposure.samples = 2;
	const auto samples = shot.frameSamples(10); // u = 1, window [0.95, 1.05]
	ASSERT_EQ(samples.size(), 2u);
	EXPECT_NEAR(samples[0].s, 1 + 0.975, 1e-12);
	EXPECT_NEAR(samples[1].s, 1 + 1.025, 1e-12);
	EXPECT_NEAR(samples[0].t, 10 + 2 * 0.975, 1e-12);
}

TEST(ShotSamples, SpaceBlurSpanIsCutAtTheLastCamera)
{
	Shot shot = linearShot();
	shot.exposure.kind = ExposureKind::SpaceBlur;
	shot.exposure.span = 1;
	shot.exposure.samples = 4;
	// Frame 10: s = 2, window [1.5, 2.5], t stays 12.
	auto samples = shot.frameSamples(10);
	ASSERT_EQ(samples.size(), 4u);
	EXPECT_DOUBLE_EQ(samples[0].s, 1.625);
	EXPECT_DOUBLE_EQ(samples[3].s, 2.375);
	EXPECT_EQ(samples[0].t, 12);
	// With the last camera at s = 2.2, the last frame (s = 2.2) has the
	// window [1.7, 2.7] cut to [1.7, 2.2].
	shot.limits.sMax = 2.2;
	shot.camera.keys[1].value = 2.2;
	ASSERT_TRUE(shot.validate());
	samples = shot.frameSamples(20);
	EXPECT_NEAR(samples[0].s, 1.7 + 0.0625, 1e-12);
	EXPECT_NEAR(samples[3].s, 1.7 + 0.4375, 1e-12);
	// Span 0: the shutter along the camera path.
	shot = linearShot();
	shot.exposure.kind = ExposureKind::SpaceBlur;
	shot.exposure.span = 0;
	shot.exposure.samples = 2;
	samples = shot.frameSamples(10);
	EXPECT_NEAR(samples[0].s, 1.975, 1e-12);
	EXPECT_EQ(samples[0].t, 12);
}

TEST(ShotSamples, LongExposureWindowIsCutAtTheSpan)
{
	Shot shot = linearShot();
	shot.exposure.kind = ExposureKind::LongExposure;
	shot.exposure.window = 0.8;
	shot.exposure.samples = 200;
	shot.exposure.align = WindowAlign::Before;
	// Frame 10: t = 12, window [11.2, 12].
	auto samples = shot.frameSamples(10);
	ASSERT_EQ(samples.size(), 200u);
	EXPECT_NEAR(samples.front().t, 11.2 + 0.002, 1e-12);
	EXPECT_NEAR(samples.back().t, 12 - 0.002, 1e-12);
	EXPECT_NEAR(weightSum(samples), 1, 1e-12);
	// Frame 2: t = 10.4, window [9.6, 10.4] cut to [10, 10.4].
	samples = shot.frameSamples(2);
	EXPECT_NEAR(samples.front().t, 10 + 0.001, 1e-12);
	for (const auto &s : samples) {
		EXPECT_GE(s.t, 10);
		EXPECT_DOUBLE_EQ(s.s, 1.2);
	}
}

TEST(ShotSamples, MultipleExposureSamplesTheInstants)
{
	Shot shot = linearShot();
	shot.exposure.kind = ExposureKind::MultipleExposure;
	shot.exposure.instants = { { 0, 2 }, { -0.5, 1 }, { -1.25, 1 } };
	const auto samples = shot.frameSamples(10); // t = 12
	ASSERT_EQ(samples.size(), 3u);
	EXPECT_EQ(samples[0].t, 12);
	EXPECT_EQ(samples[1].t, 11.5);
	EXPECT_EQ(samples[2].t, 10.75);
	EXPECT_EQ(samples[0].weight, 0.5);
	EXPECT_EQ(samples[1].weight, 0.25);
	// Absolute instants: the same for every frame.
	shot.exposure.instantsAbsolute = true;
	shot.exposure.instants = { { 13.1, 1 }, { 19.9, 3 } };
	for (const int frame : { 0, 7, 20 }) {
		const auto abs = shot.frameSamples(frame);
		EXPECT_EQ(abs[0].t, 13.1);
		EXPECT_EQ(abs[1].t, 19.9);
		EXPECT_EQ(abs[1].weight, 0.75);
		EXPECT_EQ(abs[0].s, shot.sAt(frame));
	}
	// An instant before the span is clamped into it.
	shot.exposure.instantsAbsolute = false;
	shot.exposure.instants = { { -3, 1 } };
	EXPECT_EQ(shot.frameSamples(1)[0].t, 10);
}

TEST(ShotValidate, NamesTheField)
{
	const auto message = [](const Shot &shot) {
		auto ok = shot.validate();
		return ok ? std::string() : ok.error().message;
	};
	Shot shot = linearShot();
	shot.fps = 0;
	EXPECT_NE(message(shot).find("fps"), std::string::npos);
	shot = linearShot();
	shot.frames = 0;
	EXPECT_NE(message(shot).find("frames"), std::string::npos);
	shot = linearShot();
	shot.width = -1;
	EXPECT_NE(message(shot).find("width"), std::string::npos);
	shot = linearShot();
	shot.time.keys[1].value = 20.5;
	EXPECT_NE(message(shot).find("time[1].value 20.5 is outside the limits [10, 20]"),
	          std::string::npos)
	        << message(shot);
	shot = linearShot();
	shot.exposure.kind = ExposureKind::LongExposure;
	shot.exposure.samples = 300;
	EXPECT_NE(message(shot).find("exposure.window"), std::string::npos);
	shot.exposure.window = 1;
	shot.exposure.samples = 5000;
	EXPECT_NE(message(shot).find("exposure.samples"), std::string::npos);
	shot = linearShot();
	shot.exposure.kind = ExposureKind::MultipleExposure;
	EXPECT_NE(message(shot).find("exposure.instants"), std::string::npos);
	shot.exposure.instants = { { 0, 0 } };
	EXPECT_NE(message(shot).find("exposure.instants[0].weight"), std::string::npos);
	shot = linearShot();
	shot.motionCompensation = MotionRegion { 10, 10, 60, 10, 0 };
	EXPECT_NE(message(shot).find("motion_compensation"), std::string::npos);
	shot = linearShot();
	shot.restoration = Restoration { "a", 0, "" };
	EXPECT_NE(message(shot).find("restoration.mask"), std::string::npos);
	EXPECT_EQ(message(fullShot()), "");
}

TEST(ShotJson, RoundTripIsExact)
{
	const Shot shot = fullShot();
	const std::string text = shotToJson(shot);
	auto back = shotFromJson(text, "a.shot.json");
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_EQ(*back, shot);
	EXPECT_EQ(back->limits.sMax, 35.000000000000007);
	EXPECT_EQ(back->camera.keys[2].slope, 0.123456789012345678);
	EXPECT_EQ(back->camera.keys[1].value, 1e-300);
	EXPECT_EQ(shotToJson(*back), text);
	// The optional parts stay absent when absent.
	Shot bare = linearShot();
	auto bareBack = shotFromJson(shotToJson(bare), "b.json");
	ASSERT_TRUE(bareBack) << bareBack.error().message;
	EXPECT_EQ(*bareBack, bare);
	EXPECT_FALSE(bareBack->motionCompensation);
	EXPECT_FALSE(bareBack->restoration);
}

TEST(ShotJson, MalformedInputNamesTheFileAndTheField)
{
	const std::string good = shotToJson(linearShot());
	const auto error = [](const std::string &text) {
		auto shot = shotFromJson(text, "takes/x/shot.json");
		EXPECT_FALSE(shot);
		if (shot)
			return std::string();
		EXPECT_EQ(shot.error().code, ErrorCode::InvalidData) << shot.error().message;
		EXPECT_EQ(shot.error().message.rfind("takes/x/shot.json: ", 0), 0u)
		        << shot.error().message;
		return shot.error().message;
	};
	EXPECT_NE(error(good.substr(0, good.size() / 2)).find("not valid JSON"), std::string::npos);
	EXPECT_NE(error("[1, 2]").find("not a Timeslice shot"), std::string::npos);
	EXPECT_NE(error(replaced(good, "\"timeslice-shot\"", "\"timeslice-take\""))
	                  .find("not a Timeslice shot"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"fps\":", "\"fps_\":")).find("field \"fps\" is missing"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"frames\": 21", "\"frames\": \"21\""))
	                  .find("field \"frames\" must be an integer, not a string"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"frames\": 21", "\"frames\": 21.5"))
	                  .find("field \"frames\" must be an integer, not a number"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"t_max\": 20.0", "\"t_max\": null"))
	                  .find("field \"limits.t_max\" must be a number, not null"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"value\": 14.0", "\"value\": \"14\""))
	                  .find("field \"time[1].value\" must be a number"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"kind\": \"plain\"", "\"kind\": \"smear\""))
	                  .find("field \"exposure.kind\" unknown exposure kind 'smear'"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"easing\": \"linear\"", "\"easing\": 3"))
	                  .find("field \"camera[0].easing\" must be a string"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"fps\": 10.0", "\"fps\": -10.0")).find("fps must be"),
	          std::string::npos);
	EXPECT_NE(error(replaced(good, "\"camera\": [", "\"camera\": 5, \"unused\": ["))
	                  .find("field \"camera\" must be an array, not an integer"),
	          std::string::npos);
}

TEST(ShotJson, NewerVersionIsToldClearly)
{
	const std::string text =
	        replaced(shotToJson(linearShot()), "\"version\": 1", "\"version\": 2");
	auto shot = shotFromJson(text, "future.json");
	ASSERT_FALSE(shot);
	EXPECT_EQ(shot.error().code, ErrorCode::InvalidData);
	EXPECT_NE(shot.error().message.find("future.json: written by a newer Timeslice (version 2; "
	                                    "this build reads 1)"),
	          std::string::npos)
	        << shot.error().message;
	// Even when the newer file's other fields are unrecognisable.
	auto odd = shotFromJson(R"({"format": "timeslice-shot", "version": 7, "paths": []})",
	                        "f.json");
	ASSERT_FALSE(odd);
	EXPECT_NE(odd.error().message.find("(version 7; this build reads 1)"), std::string::npos)
	        << odd.error().message;
	auto zero = shotFromJson(
	        replaced(shotToJson(linearShot()), "\"version\": 1", "\"version\": 0"), "z.json");
	ASSERT_FALSE(zero);
	EXPECT_NE(zero.error().message.find("field \"version\""), std::string::npos);
}

TEST_F(ShotFile, SaveAndLoadAtomically)
{
	const fs::path path = dir_ / "ring.shot.json";
	ASSERT_TRUE(saveShot(path, fullShot()));
	auto loaded = loadShot(path);
	ASSERT_TRUE(loaded) << loaded.error().message;
	EXPECT_EQ(*loaded, fullShot());
	// Overwriting replaces the file and leaves no temporary behind.
	ASSERT_TRUE(saveShot(path, linearShot()));
	EXPECT_EQ(loadShot(path).value(), linearShot());
	EXPECT_EQ(listing(), std::vector<std::string> { "ring.shot.json" });
	// An invalid shot is refused and the file stays as it was.
	Shot bad = linearShot();
	bad.fps = std::nan("");
	auto refused = saveShot(path, bad);
	ASSERT_FALSE(refused);
	EXPECT_EQ(refused.error().code, ErrorCode::InvalidArgument);
	EXPECT_EQ(loadShot(path).value(), linearShot());
	// A missing folder is an I/O error naming the file.
	auto nowhere = saveShot(dir_ / "no" / "such.json", linearShot());
	ASSERT_FALSE(nowhere);
	EXPECT_EQ(nowhere.error().code, ErrorCode::IoError);
	EXPECT_NE(nowhere.error().message.find("such.json"), std::string::npos);
	EXPECT_EQ(listing(), std::vector<std::string> { "ring.shot.json" });
}

TEST_F(ShotFile, LoadErrorsNameTheFile)
{
	auto missing = loadShot(dir_ / "none.json");
	ASSERT_FALSE(missing);
	EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
	const fs::path path = dir_ / "broken.json";
	std::ofstream(path) << "{\"format\": \"timeslice-shot\", \"version\": 1}";
	auto broken = loadShot(path);
	ASSERT_FALSE(broken);
	EXPECT_EQ(broken.error().code, ErrorCode::InvalidData);
	EXPECT_NE(broken.error().message.find(path.string() + ": field \"width\" is missing"),
	          std::string::npos)
	        << broken.error().message;
}
