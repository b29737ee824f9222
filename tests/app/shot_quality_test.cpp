// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Shots rendered through a recorded virtual take, scored against the
// virtual scene's exact images: recorded nodes come back unchanged,
// in-between views and instants beat cross-fading the neighbours, a time
// blur of a still scene is the scene, a long exposure beats the strobed
// average of the recorded frames, and every preset renders. Motion
// compensation keeps its region in place; restoration fills a mask from the
// neighbouring frames.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "test_support.h"
#include "timeslice/capture/virtual_scene.h"
#include "timeslice/core/alignment.h"
#include "timeslice/core/field_cache.h"
#include "timeslice/core/lattice.h"
#include "timeslice/core/lattice_fields.h"
#include "timeslice/core/take.h"
#include "timeslice/effects/interpolator.h"
#include "timeslice/effects/lattice_view.h"
#include "timeslice/effects/presets.h"
#include "timeslice/effects/shot_render.h"

namespace fs = std::filesystem;
using namespace timeslice;

namespace {

constexpr int kWidth = 192, kHeight = 108;
constexpr int kSeed = 11;
constexpr double kStepDeg = 4;

/// A virtual rig of \p cameras unsynchronized 25 fps cameras (start offsets
/// 0-40 ms) on a 4-degree arc, with \p objects moving panels.
std::string rigText(int cameras, int objects)
{
	static const double offsets[] = { 0.0, 27.3, 8.9, 35.6, 14.2, 39.1, 3.7, 21.5 };
	std::string text = "version: 1\nname: shot-quality\nrecording: { min_free_mb: 16 }\n"
	                   "defaults: { backend: virtual, format: bgr8, size: [" +
	                   std::to_string(kWidth) + ", " + std::to_string(kHeight) +
	                   "], rate: 25, options: { seed: " + std::to_string(kSeed) +
	                   ", objects: " + std::to_string(objects) +
	                   ", step_deg: 4, paced: false } }\ncameras:\n";
	for (int c = 0; c < cameras; ++c)
		text += "  - { id: cam" + std::to_string(c) + ", position: " + std::to_string(c) +
		        ", options: { start_offset_ms: " + std::to_string(offsets[c % 8]) +
		        " } }\n";
	return text;
}

/// The take, its lattice and fields, and a CPU interpolator.
struct Opened {
	std::optional<core::TakeReader> take;
	std::optional<core::Lattice> lattice;
	std::optional<core::LatticeFields> fields;
	std::unique_ptr<effects::Interpolator> interpolator;
	std::optional<effects::ShotContext> context;
};

std::unique_ptr<Opened> openTake(const fs::path &dir, core::Preset preset)
{
	auto o = std::make_unique<Opened>();
	auto take = core::TakeReader::open(dir);
	if (!take) {
		ADD_FAILURE() << take.error().message;
		return nullptr;
	}
	o->take.emplace(std::move(*take));
	auto alignment = core::loadAlignment(*o->take, dir);
	if (!alignment) {
		ADD_FAILURE() << alignment.error().message;
		return nullptr;
	}
	auto lattice = core::Lattice::build(*o->take, *alignment);
	if (!lattice) {
		ADD_FAILURE() << lattice.error().message;
		return nullptr;
	}
	o->lattice.emplace(std::move(*lattice));
	auto cache = core::FieldCache::open(core::fieldCachePath(dir));
	if (!cache) {
		ADD_FAILURE() << cache.error().message;
		return nullptr;
	}
	auto fields = core::LatticeFields::create(*o->take, *o->lattice, std::move(*cache),
	                                          core::SolverOptions::forPreset(preset));
	if (!fields) {
		ADD_FAILURE() << fields.error().message;
		return nullptr;
	}
	o->fields.emplace(std::move(*fields));
	auto interpolator = effects::Interpolator::create(effects::RendererKind::Cpu);
	if (!interpolator) {
		ADD_FAILURE() << interpolator.error().message;
		return nullptr;
	}
	o->interpolator = std::move(*interpolator);
	auto context = effects::shotContext(*o->take, *o->lattice);
	if (!context) {
		ADD_FAILURE() << context.error().message;
		return nullptr;
	}
	o->context = *context;
	return o;
}

/// The scene's exact image at rig place \p s and scene time \p t. The
/// take's common clock starts at camera 0's first frame, which the virtual
/// backend exposes at scene time 0, so common time is scene time.
cv::Mat exact(const capture::VirtualScene &scene, double s, double t)
{
	capture::VirtualView view;
	view.layout = capture::RigLayout::Arc;
	view.position = s;
	view.stepDeg = kStepDeg;
	view.size = cv::Size(kWidth, kHeight);
	return scene.renderBgr(view, t);
}

capture::VirtualScene sceneOf(int objects)
{
	capture::VirtualSceneOptions options;
	options.seed = kSeed;
	options.objects = objects;
	return capture::VirtualScene(options);
}

/// PSNR of \p a against \p b (8-bit BGR), over the pixels \p mask marks
/// (all without one); 99 dB for identical images.
double psnr(const cv::Mat &a, const cv::Mat &b, const cv::Mat &mask = {})
{
	cv::Mat d;
	cv::absdiff(a, b, d);
	d.convertTo(d, CV_64FC3);
	d = d.mul(d);
	const cv::Scalar sum = cv::sum(mask.empty() ? d : [&] {
		cv::Mat m;
		d.copyTo(m, mask);
		return m;
	}());
	const double n = 3.0 * (mask.empty() ? a.total() : cv::countNonZero(mask));
	const double mse = (sum[0] + sum[1] + sum[2]) / n;
	return mse <= 1e-10 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

class ShotQuality : public ::testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		dir_ = fs::temp_directory_path() /
		       ("timeslice_shot_quality_" + std::to_string(::getpid()));
		fs::remove_all(dir_);
		fs::create_directories(dir_);
		take_ = record("moving", 4, 4, 14);
		still_ = record("still", 2, 0, 8);
		single_ = record("single", 2, 1, 12);
	}

	static void TearDownTestSuite()
	{
		if (!::testing::Test::HasFailure())
			fs::remove_all(dir_);
	}

	static fs::path record(const std::string &name, int cameras, int objects, int frames)
	{
		const fs::path rig = dir_ / (name + ".yaml");
		std::ofstream(rig) << rigText(cameras, objects);
		const auto r =
		        test::runShell(test::builtProgram().string() + " record " + rig.string() +
		                       " --duration 30 --max-frames " + std::to_string(frames) +
		                       " --out " + dir_.string() + " --take " + name);
		EXPECT_EQ(r.exitCode, 0) << r.output;
		return dir_ / name;
	}

	/// Renders frame \p f of \p shot (8-bit).
	static cv::Mat render(effects::ShotRenderer &renderer, const effects::Shot &shot, int f)
	{
		auto frame = renderer.renderFrame(shot, f);
		if (!frame) {
			ADD_FAILURE() << "frame " << f << ": " << frame.error().message;
			return {};
		}
		return effects::toBgr8(*frame);
	}

	/// The cross-fade of the nodes the plain frame \p f of \p shot blends.
	static cv::Mat blend(const Opened &o, const effects::Shot &shot, int f)
	{
		auto samples = effects::frameLatticeSamples(*o.lattice, shot, f);
		if (!samples || samples->size() != 1) {
			ADD_FAILURE() << "frame " << f << " is not a plain frame";
			return {};
		}
		auto b = effects::blendSample(*o.fields, samples->front().first);
		if (!b) {
			ADD_FAILURE() << b.error().message;
			return {};
		}
		return *b;
	}

	static fs::path dir_, take_, still_, single_;
};

fs::path ShotQuality::dir_, ShotQuality::take_, ShotQuality::still_, ShotQuality::single_;

// Frame-rate conversion at twice the recording's rate: the even frames are
// cam1's recorded frames, the odd ones instants halfway between them.
TEST_F(ShotQuality, NodesComeBackAndInBetweenInstantsBeatCrossFading)
{
	auto o = openTake(take_, core::Preset::Hybrid);
	ASSERT_TRUE(o);
	effects::FrameRateConversionOptions options;
	options.camera = "cam1";
	options.fps = 50;
	auto shot = effects::frameRateConversion(*o->context, options);
	ASSERT_TRUE(shot) << shot.error().message;
	const capture::VirtualScene scene = sceneOf(4);
	effects::ShotRenderer renderer(*o->interpolator, *o->lattice, *o->fields, true);
	const auto &cam = o->lattice->cameras()[o->lattice->cameraIndex("cam1")];
	double lattice = 0, cross = 0, nodeWorst = 99;
	int between = 0;
	for (int f = 0; f < shot->frames; ++f) {
		const double t = shot->time.valueAt(f / shot->fps);
		const cv::Mat out = render(renderer, *shot, f);
		ASSERT_FALSE(out.empty());
		if (f % 2 == 0) {
			// The recorded frame, which is the scene's exact image there
			// (the shot starts at cam1's first frame inside the common span).
			const auto k = static_cast<std::size_t>(
			        std::find(cam.times.begin(), cam.times.end(), t) -
			        cam.times.begin());
			ASSERT_LT(k, cam.times.size())
			        << "frame " << f << " at " << t << " s is no node";
			auto recorded = o->fields->image(o->lattice->nodeId(1, k));
			ASSERT_TRUE(recorded);
			EXPECT_EQ(psnr(*recorded, exact(scene, 1, t)), 99.0) << "frame " << f;
			nodeWorst = std::min(nodeWorst, psnr(out, *recorded));
		} else {
			const cv::Mat truth = exact(scene, 1, t);
			lattice += psnr(out, truth);
			cross += psnr(blend(*o, *shot, f), truth);
			++between;
		}
	}
	ASSERT_GE(between, 5);
	lattice /= between;
	cross /= between;
	std::printf("[          ] nodes: worst %.2f dB; between instants: lattice %.2f dB, "
	            "cross-fade %.2f dB (%d frames)\n",
	            nodeWorst, lattice, cross, between);
	EXPECT_GE(nodeWorst, 40.0);
	EXPECT_GE(lattice, cross + 3.0);
}

// A frozen moment sweeping cam0 -> cam3: every view between cameras, at one
// instant that falls between the unsynchronized cameras' frames.
TEST_F(ShotQuality, InBetweenViewsBeatCrossFading)
{
	auto o = openTake(take_, core::Preset::Hybrid);
	ASSERT_TRUE(o);
	effects::FrozenMomentOptions options;
	options.duration = 0.6;
	options.time = 0.25;
	auto shot = effects::frozenMoment(*o->context, options);
	ASSERT_TRUE(shot) << shot.error().message;
	const capture::VirtualScene scene = sceneOf(4);
	effects::ShotRenderer renderer(*o->interpolator, *o->lattice, *o->fields, true);
	double lattice = 0, cross = 0;
	int between = 0;
	for (int f = 0; f < shot->frames; ++f) {
		const double s = shot->camera.valueAt(f / shot->fps);
		if (std::abs(s - std::round(s)) < 0.1)
			continue; // At (nearly) a camera: nothing to tell apart.
		const cv::Mat truth = exact(scene, s, 0.25);
		lattice += psnr(render(renderer, *shot, f), truth);
		cross += psnr(blend(*o, *shot, f), truth);
		++between;
	}
	ASSERT_GE(between, 6);
	lattice /= between;
	cross /= between;
	std::printf("[          ] between views: lattice %.2f dB, cross-fade %.2f dB (%d frames)\n",
	            lattice, cross, between);
	EXPECT_GE(lattice, cross + 3.0);
}

TEST_F(ShotQuality, TimeBlurOfAStillSceneIsTheScene)
{
	auto o = openTake(still_, core::Preset::Hybrid);
	ASSERT_TRUE(o);
	effects::TimeBlurOptions options;
	options.camera = "cam1";
	options.shutter = 2;
	options.samples = 12;
	auto shot = effects::timeBlur(*o->context, options);
	ASSERT_TRUE(shot) << shot.error().message;
	ASSERT_GE(shot->frames, 2);
	const capture::VirtualScene scene = sceneOf(0);
	const cv::Mat truth = exact(scene, 1, 0.1);
	effects::ShotRenderer renderer(*o->interpolator, *o->lattice, *o->fields, true);
	for (int f = 0; f < shot->frames; ++f) {
		ASSERT_GE(shot->frameSamples(f).size(), 12u);
		const cv::Mat out = render(renderer, *shot, f);
		ASSERT_FALSE(out.empty());
		EXPECT_GE(psnr(out, truth), 45.0) << "frame " << f;
	}
}

// Each frame integrates 0.2 s of scene time (five recorded frames). The
// truth averages the scene's exact images every millisecond of the window;
// the strobed peer averages the recorded frames inside it.
TEST_F(ShotQuality, LongExposureBeatsTheStrobedAverage)
{
	auto o = openTake(take_, core::Preset::Hybrid);
	ASSERT_TRUE(o);
	effects::LongExposureOptions options;
	options.camera = "cam2";
	options.window = 0.2;
	options.samples = 40;
	options.duration = 0.12;
	auto shot = effects::longExposure(*o->context, options);
	ASSERT_TRUE(shot) << shot.error().message;
	ASSERT_GE(shot->frames, 2);
	const capture::VirtualScene scene = sceneOf(4);
	const auto &cam = o->lattice->cameras()[2];
	effects::ShotRenderer renderer(*o->interpolator, *o->lattice, *o->fields, true);
	double lattice = 0, strobed = 0;
	for (int f = 0; f < shot->frames; ++f) {
		const auto samples = shot->frameSamples(f);
		double t0 = 1e9, t1 = -1e9;
		for (const auto &s : samples) {
			t0 = std::min(t0, s.t);
			t1 = std::max(t1, s.t);
		}
		ASSERT_NEAR(t1 - t0, 0.2, 0.02);
		// The samples stand for equal slices of the window: the truth
		// integrates the same interval, widened by half a sample each side.
		const double half = (t1 - t0) / (samples.size() - 1) / 2;
		cv::Mat truth(kHeight, kWidth, CV_64FC3, cv::Scalar::all(0));
		const int dense = 200;
		for (int i = 0; i < dense; ++i) {
			const double t = t0 - half + (t1 - t0 + 2 * half) * (i + 0.5) / dense;
			cv::Mat img;
			exact(scene, 2, t).convertTo(img, CV_64FC3);
			truth += img / dense;
		}
		cv::Mat strobe(kHeight, kWidth, CV_64FC3, cv::Scalar::all(0));
		int n = 0;
		for (std::size_t k = 0; k < cam.times.size(); ++k)
			if (cam.times[k] >= t0 - half && cam.times[k] <= t1 + half) {
				auto img = o->fields->image(o->lattice->nodeId(2, k));
				ASSERT_TRUE(img);
				cv::Mat d;
				img->convertTo(d, CV_64FC3);
				strobe += d;
				++n;
			}
		ASSERT_GE(n, 4);
		strobe /= n;
		cv::Mat truth8, strobe8;
		truth.convertTo(truth8, CV_8UC3);
		strobe.convertTo(strobe8, CV_8UC3);
		lattice += psnr(render(renderer, *shot, f), truth8);
		strobed += psnr(strobe8, truth8);
	}
	lattice /= shot->frames;
	strobed /= shot->frames;
	std::printf("[          ] long exposure: lattice %.2f dB, strobed %.2f dB\n", lattice,
	            strobed);
	EXPECT_GE(lattice, strobed + 3.0);
}

// One panel moving across a still background, followed from the anchor
// frame: in the compensated clip it stays where it was, while without the
// compensation it travels across the image.
TEST_F(ShotQuality, MotionCompensationKeepsTheRegionInPlace)
{
	auto o = openTake(single_, core::Preset::Flow);
	ASSERT_TRUE(o);
	const capture::VirtualScene scene = sceneOf(1);
	// Where the panel's centre is seen from cam0.
	capture::VirtualView view;
	view.layout = capture::RigLayout::Arc;
	view.stepDeg = kStepDeg;
	view.size = cv::Size(kWidth, kHeight);
	cv::Matx33d camFromWorld;
	cv::Vec3d eye;
	view.pose(camFromWorld, eye);
	auto project = [&](double t) {
		const cv::Vec3d p = camFromWorld * (scene.objectCentre(0, t) - eye);
		return cv::Point2d(kWidth * p[0] / p[2] + kWidth / 2.0,
		                   kWidth * p[1] / p[2] + kHeight / 2.0);
	};
	// The first start at which it stays well inside the image for the shot.
	const double duration = 0.3;
	auto inside = [&](double t) {
		const cv::Point2d c = project(t);
		return c.x >= 20 && c.y >= 14 && c.x <= kWidth - 20 && c.y <= kHeight - 14;
	};
	std::optional<double> start;
	for (double t = o->context->tMin; !start && t + duration <= o->context->tMax; t += 0.01) {
		bool all = true;
		for (double u = 0; u <= duration && all; u += 0.01)
			all = inside(t + u);
		if (all)
			start = t;
	}
	ASSERT_TRUE(start) << "the panel never stays in view for " << duration << " s: at "
	                   << o->context->tMin << " s it is at " << project(o->context->tMin)
	                   << ", at " << o->context->tMax << " s at " << project(o->context->tMax);
	const cv::Point2d c0 = project(*start);
	effects::MotionCompensationOptions options;
	options.camera = "cam0";
	options.start = *start;
	options.region = effects::MotionRegion { static_cast<int>(c0.x) - 8,
		                                 static_cast<int>(c0.y) - 8, 16, 16, 0 };
	options.duration = duration;
	auto shot = effects::motionCompensation(*o->context, options);
	ASSERT_TRUE(shot) << shot.error().message;
	effects::Shot plain = *shot;
	plain.motionCompensation.reset();
	effects::ShotRenderer renderer(*o->interpolator, *o->lattice, *o->fields, true);
	// A renderer keeps its interpolator's input: each has its own.
	auto second = effects::Interpolator::create(effects::RendererKind::Cpu);
	ASSERT_TRUE(second);
	effects::ShotRenderer plainRenderer(**second, *o->lattice, *o->fields, true);

	// Where the anchor's 24 px patch around the region is found in frame f.
	auto found = [&](const cv::Mat &anchor, const cv::Mat &frame) {
		const cv::Rect patch(static_cast<int>(c0.x) - 12, static_cast<int>(c0.y) - 12, 24,
		                     24);
		cv::Mat score;
		cv::matchTemplate(frame, anchor(patch), score, cv::TM_SQDIFF);
		cv::Point best;
		cv::minMaxLoc(score, nullptr, nullptr, &best);
		return cv::Point2d(best.x - patch.x, best.y - patch.y);
	};
	const cv::Mat anchor = render(renderer, *shot, 0);
	const cv::Mat plainAnchor = render(plainRenderer, plain, 0);
	ASSERT_FALSE(anchor.empty());
	double travelled = 0, worst = 0;
	for (int f = 1; f < shot->frames; ++f) {
		const double t = shot->time.valueAt(f / shot->fps);
		const cv::Point2d truth = project(t) - c0;
		const cv::Point2d seen = found(plainAnchor, render(plainRenderer, plain, f));
		// The plain clip shows the panel where the scene has it.
		EXPECT_LE(cv::norm(seen - truth), 1.5) << "frame " << f;
		travelled = std::max(travelled, cv::norm(truth));
		worst = std::max(worst, cv::norm(found(anchor, render(renderer, *shot, f))));
	}
	std::printf("[          ] the panel travels up to %.1f px; compensated, it moves at most "
	            "%.1f px\n",
	            travelled, worst);
	EXPECT_GE(travelled, 8.0) << "the panel hardly moves: the test would prove nothing";
	EXPECT_LE(worst, 1.0);
}

// A mask over a moving panel in cam1's frame 6: inside it the frame is
// rebuilt from frames 5 and 7 (never read from frame 6), outside it is the
// recorded frame.
TEST_F(ShotQuality, RestorationFillsTheMaskFromTheNeighbours)
{
	auto o = openTake(take_, core::Preset::Hybrid);
	ASSERT_TRUE(o);
	const std::size_t cam = 1, frame = 6;
	auto recorded = o->fields->image(o->lattice->nodeId(cam, frame));
	ASSERT_TRUE(recorded);
	auto before = o->fields->image(o->lattice->nodeId(cam, frame - 1));
	auto after = o->fields->image(o->lattice->nodeId(cam, frame + 1));
	ASSERT_TRUE(before && after);
	// Damage where the frame changes most from its neighbours: a moving edge.
	cv::Mat change;
	cv::absdiff(*before, *after, change);
	cv::cvtColor(change, change, cv::COLOR_BGR2GRAY);
	cv::blur(change, change, cv::Size(31, 31));
	cv::Point most;
	cv::minMaxLoc(change, nullptr, nullptr, nullptr, &most);
	cv::Mat mask(kHeight, kWidth, CV_8U, cv::Scalar(0));
	cv::rectangle(mask,
	              cv::Rect(std::clamp(most.x - 20, 0, kWidth - 40),
	                       std::clamp(most.y - 15, 0, kHeight - 30), 40, 30),
	              cv::Scalar(255), cv::FILLED);
	const fs::path maskFile = dir_ / "restoration" / "mask.png";
	fs::create_directories(maskFile.parent_path());
	ASSERT_TRUE(cv::imwrite(maskFile.string(), mask));

	effects::RestorationOptions options;
	options.camera = "cam1";
	options.frame = static_cast<int>(frame);
	options.mask = "mask.png";
	auto shot = effects::restoration(*o->context, options);
	ASSERT_TRUE(shot) << shot.error().message;
	effects::ShotRenderer renderer(*o->interpolator, *o->lattice, *o->fields, true, {},
	                               maskFile.parent_path());
	const cv::Mat out = render(renderer, *shot, 0);
	ASSERT_FALSE(out.empty());
	cv::Mat outside;
	cv::bitwise_not(mask, outside);
	EXPECT_EQ(psnr(out, *recorded, outside), 99.0);
	cv::Mat average;
	cv::addWeighted(*before, 0.5, *after, 0.5, 0, average);
	const double filled = psnr(out, *recorded, mask),
	             crossFade = psnr(average, *recorded, mask);
	std::printf("[          ] restored region: %.2f dB, cross-fade of the neighbours %.2f dB\n",
	            filled, crossFade);
	EXPECT_GE(filled, crossFade + 3.0);

	// A mask of another size, and a frame without a next one, are refused.
	ASSERT_TRUE(cv::imwrite(maskFile.string(), cv::Mat(10, 10, CV_8U, cv::Scalar(255))));
	effects::ShotRenderer again(*o->interpolator, *o->lattice, *o->fields, true, {},
	                            maskFile.parent_path());
	auto wrong = again.renderFrame(*shot, 0);
	ASSERT_FALSE(wrong);
	EXPECT_NE(wrong.error().message.find("mask.png"), std::string::npos);
	EXPECT_NE(wrong.error().message.find("10x10"), std::string::npos);
	effects::Shot last = *shot;
	last.restoration->frame = static_cast<int>(o->lattice->cameras()[cam].frames.size() - 1);
	auto edge = again.renderFrame(last, 0);
	ASSERT_FALSE(edge);
	EXPECT_NE(edge.error().message.find("next frame"), std::string::npos);
}

// Every preset's shot renders (its first, middle and last frames), with the
// fast flow solver: the presets' own tests check their paths.
TEST_F(ShotQuality, EveryPresetRenders)
{
	auto o = openTake(take_, core::Preset::Flow);
	ASSERT_TRUE(o);
	const effects::ShotContext &c = *o->context;
	const fs::path maskFile = dir_ / "every" / "mask.png";
	fs::create_directories(maskFile.parent_path());
	cv::Mat mask(kHeight, kWidth, CV_8U, cv::Scalar(0));
	cv::rectangle(mask, cv::Rect(60, 30, 30, 20), cv::Scalar(255), cv::FILLED);
	ASSERT_TRUE(cv::imwrite(maskFile.string(), mask));

	std::vector<std::pair<std::string, core::Result<effects::Shot>>> shots;
	shots.emplace_back("frozen_moment", effects::frozenMoment(c, { .duration = 0.4 }));
	shots.emplace_back("live_action",
	                   effects::liveAction(c, { .duration = 0.4, .speed = 0.25 }));
	shots.emplace_back(
	        "stop_start",
	        effects::stopStart(c, { .runBefore = 0.08, .move = 0.2, .runAfter = 0.08 }));
	shots.emplace_back("slow_motion", effects::slowMotion(c, { .factor = 3, .duration = 0.3 }));
	shots.emplace_back(
	        "time_ramp",
	        effects::timeRamp(c, { .speed = { { 0, 100 }, { 0.1, 20 }, { 0.3, 100 } },
	                               .duration = 0.3 }));
	shots.emplace_back(
	        "space_ramp",
	        effects::spaceRamp(c, { .speed = { { 0, 100 }, { 0.2, 10 }, { 0.4, 100 } },
	                                .duration = 0.4 }));
	shots.emplace_back("time_blur", effects::timeBlur(c, { .samples = 6, .duration = 0.2 }));
	shots.emplace_back("space_blur", effects::spaceBlur(c, { .duration = 0.3, .samples = 6 }));
	shots.emplace_back(
	        "long_exposure",
	        effects::longExposure(c, { .window = 0.12, .samples = 12, .duration = 0.1 }));
	shots.emplace_back(
	        "multiple_exposure",
	        effects::multipleExposure(c, { .count = 3, .spacing = 0.06, .duration = 0.12 }));
	shots.emplace_back("motion_compensation",
	                   effects::motionCompensation(
	                           c, { .region = { 70, 30, 40, 30, 0 }, .duration = 0.2 }));
	shots.emplace_back("restoration",
	                   effects::restoration(c, { .frame = 5, .mask = "mask.png" }));
	shots.emplace_back("frame_rate_conversion", effects::frameRateConversion(c, { .fps = 40 }));
	ASSERT_EQ(shots.size(), 13u);
	for (const auto &[name, shot] : shots) {
		ASSERT_TRUE(shot) << name << ": " << shot.error().message;
		effects::ShotRenderer renderer(*o->interpolator, *o->lattice, *o->fields, true, {},
		                               maskFile.parent_path());
		for (const int f : { 0, shot->frames / 2, shot->frames - 1 }) {
			auto frame = renderer.renderFrame(*shot, f);
			ASSERT_TRUE(frame)
			        << name << " frame " << f << ": " << frame.error().message;
			ASSERT_EQ(frame->size(), cv::Size(kWidth, kHeight)) << name;
			ASSERT_EQ(frame->type(), CV_32FC3) << name;
			EXPECT_TRUE(cv::checkRange(*frame, true, nullptr, 0, 255.5)) << name;
			// A plain frame shows the scene at its (s, t): the flow solver's
			// views between cameras score about 16 dB here, the scene at
			// another place or time 10-12 dB. (Motion compensation moves
			// the frame on purpose; its own test checks it.)
			const auto samples = shot->frameSamples(f);
			const effects::Sample s = samples.front();
			if (samples.size() == 1 && name != "motion_compensation") {
				EXPECT_GE(
				        psnr(effects::toBgr8(*frame), exact(sceneOf(4), s.s, s.t)),
				        14.0)
				        << name << " frame " << f;
			}
		}
	}
}

} // namespace
