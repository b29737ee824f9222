// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The virtual backend: a reproducible scene with occlusions, cameras that
// see it from their own place on the rig, with their own timing, in every
// pixel format, and delivered frames equal to the ground-truth renderer.
#include "timeslice/capture/virtual_scene.h"

#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "capture_test_support.h"
#include "timeslice/capture/rig.h"

using namespace timeslice::capture;
using timeslice::core::ErrorCode;

namespace {

CameraConfig camera(PixelFormat format, const std::map<std::string, std::string> &options = {})
{
	CameraConfig c;
	c.id = "v";
	c.backend = "virtual";
	c.format = format;
	c.width = 160;
	c.height = 120;
	c.rate = 25;
	c.options = options;
	c.options.emplace("paced", "false");
	return c;
}

} // namespace

TEST(VirtualScene, RendersTheSameImageForTheSameViewAndTime)
{
	const VirtualScene a(VirtualSceneOptions { 3, 4 });
	const VirtualScene b(VirtualSceneOptions { 3, 4 });
	VirtualView view;
	view.size = cv::Size(160, 120);
	const cv::Mat x = a.renderBgr(view, 1.25);
	const cv::Mat y = b.renderBgr(view, 1.25);
	EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0);
	// Textured: far from a flat image.
	cv::Scalar mean, dev;
	cv::meanStdDev(x, mean, dev);
	EXPECT_GT(dev[0] + dev[1] + dev[2], 60.0);
	// Another seed is another scene.
	const VirtualScene other(VirtualSceneOptions { 4, 4 });
	EXPECT_GT(cv::norm(x, other.renderBgr(view, 1.25), cv::NORM_L1), 0.0);
}

TEST(VirtualScene, ObjectsMoveAndChangeDepthOrder)
{
	const VirtualScene scene(VirtualSceneOptions { 7, 4 });
	ASSERT_EQ(scene.objectCount(), 4);
	// Over ten seconds some pair of panels swaps which is nearer while they
	// overlap sideways: an occlusion that changes.
	bool swapped = false;
	for (int i = 0; i < scene.objectCount() && !swapped; ++i)
		for (int k = i + 1; k < scene.objectCount() && !swapped; ++k) {
			int lastOrder = 0;
			for (double t = 0; t < 10; t += 0.05) {
				const cv::Vec3d a = scene.objectCentre(i, t),
				                b = scene.objectCentre(k, t);
				if (std::abs(a[0] - b[0]) > 0.6)
					continue;
				const int order = a[2] < b[2] ? 1 : -1;
				if (lastOrder != 0 && order != lastOrder)
					swapped = true;
				lastOrder = order;
			}
		}
	EXPECT_TRUE(swapped);
	VirtualView view;
	view.size = cv::Size(160, 120);
	EXPECT_GT(cv::norm(scene.renderBgr(view, 0.0), scene.renderBgr(view, 0.5), cv::NORM_L1),
	          0.0);
}

TEST(VirtualScene, NeighbouringCamerasSeeShiftedViews)
{
	const VirtualScene scene(VirtualSceneOptions { 7, 4 });
	for (RigLayout layout : { RigLayout::Arc, RigLayout::Line }) {
		VirtualView a, b;
		a.layout = b.layout = layout;
		a.size = b.size = cv::Size(160, 120);
		b.position = 1;
		const cv::Mat ia = scene.renderBgr(a, 0.3), ib = scene.renderBgr(b, 0.3);
		EXPECT_GT(cv::norm(ia, ib, cv::NORM_L1) / ia.total(), 1.0);
		// Half a step lies between them: the renderer takes any position.
		VirtualView mid = a;
		mid.position = 0.5;
		const cv::Mat im = scene.renderBgr(mid, 0.3);
		EXPECT_GT(cv::norm(im, ia, cv::NORM_L1), 0.0);
		EXPECT_GT(cv::norm(im, ib, cv::NORM_L1), 0.0);
	}
}

TEST(VirtualScene, PixelFormatsSampleTheSameImage)
{
	const VirtualScene scene(VirtualSceneOptions { 2, 3 });
	VirtualView view;
	view.size = cv::Size(64, 48);
	const cv::Mat bgr = scene.renderBgr(view, 0.7);
	VirtualRenderCache cache;
	std::vector<std::uint8_t> bayer(64 * 48), mono(64 * 48);
	scene.render(view, 0.7, PixelFormat::BayerRggb8, bayer.data(), cache);
	scene.render(view, 0.7, PixelFormat::Mono8, mono.data(), cache);
	for (int y = 0; y < 48; ++y)
		for (int x = 0; x < 64; ++x) {
			const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
			const int channel =
			        (y % 2 == 0) ? (x % 2 == 0 ? 2 : 1) : (x % 2 == 0 ? 1 : 0);
			ASSERT_EQ(bayer[static_cast<std::size_t>(y * 64 + x)], p[channel])
			        << x << "," << y;
		}
	cv::Mat grey;
	cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
	EXPECT_EQ(cv::norm(grey, cv::Mat(48, 64, CV_8UC1, mono.data()), cv::NORM_INF), 0.0);
	// Twice the exposure is twice as bright (where nothing saturates).
	VirtualView bright = view;
	bright.brightness = 2;
	const cv::Mat b2 = scene.renderBgr(bright, 0.7);
	const cv::Vec3b p = bgr.at<cv::Vec3b>(10, 10), q = b2.at<cv::Vec3b>(10, 10);
	for (int c = 0; c < 3; ++c)
		EXPECT_EQ(q[c], std::min(255, 2 * p[c]));
}

TEST(VirtualTiming, OffsetRateAndBoundedJitter)
{
	VirtualTiming t { 0.010, 25, 0.0005, 42 };
	bool jittered = false;
	for (std::uint64_t n = 0; n < 200; ++n) {
		const double nominal = 0.010 + static_cast<double>(n) / 25;
		EXPECT_LE(std::abs(t.timeOf(n) - nominal), 0.0005 + 1e-12);
		jittered = jittered || std::abs(t.timeOf(n) - nominal) > 1e-6;
		EXPECT_EQ(t.timeOf(n), t.timeOf(n)); // random access, reproducible
		if (n > 0) {
			EXPECT_GT(t.deviceNsOf(n), t.deviceNsOf(n - 1));
		}
	}
	EXPECT_TRUE(jittered);
}

TEST(VirtualBackend, DeliversTheGroundTruthFrames)
{
	for (PixelFormat f : { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 }) {
		CameraConfig c = camera(f, { { "start_offset_ms", "7" }, { "jitter_us", "900" } });
		auto source = openSource(c);
		ASSERT_TRUE(source) << source.error().message;
		ASSERT_TRUE((*source)->start());
		for (std::uint64_t n = 0; n < 4; ++n) {
			auto frame = (*source)->next();
			ASSERT_TRUE(frame) << frame.error().message;
			ASSERT_TRUE(*frame);
			EXPECT_EQ((*frame)->sequence, n);
			EXPECT_EQ((*frame)->format, f);
			auto settings = virtualSettings(c);
			ASSERT_TRUE(settings);
			EXPECT_EQ((*frame)->deviceNs, settings->timing.deviceNsOf(n));
			auto truth = virtualFrameBytes(c, n);
			ASSERT_TRUE(truth);
			EXPECT_EQ((*frame)->data, *truth);
		}
		(*source)->stop();
		auto after = (*source)->next();
		ASSERT_FALSE(after);
		EXPECT_EQ(after.error().code, ErrorCode::Cancelled);
	}
}

TEST(VirtualBackend, SimulatedLossAndSequenceSkips)
{
	auto source = openSource(
	        camera(PixelFormat::Mono8, { { "fail_after", "3" }, { "skip_every", "2" } }));
	ASSERT_TRUE(source);
	ASSERT_TRUE((*source)->start());
	std::vector<std::uint64_t> seqs;
	for (int i = 0; i < 3; ++i) {
		auto frame = (*source)->next();
		ASSERT_TRUE(frame);
		seqs.push_back((*frame)->sequence);
	}
	EXPECT_EQ(seqs, (std::vector<std::uint64_t> { 0, 1, 3 }));
	auto lost = (*source)->next();
	ASSERT_FALSE(lost);
	EXPECT_EQ(lost.error().code, ErrorCode::IoError);
	EXPECT_NE(lost.error().message.find("device lost"), std::string::npos);
}

TEST(VirtualBackend, PacedFramesWaitAndStopWakesThem)
{
	CameraConfig c = camera(PixelFormat::Mono8);
	c.options["paced"] = "true";
	c.rate = 0.01; // one frame per 100 s: the second frame would take long
	auto source = openSource(c);
	ASSERT_TRUE(source);
	ASSERT_TRUE((*source)->start());
	auto first = (*source)->next(); // due at once
	ASSERT_TRUE(first);
	std::thread stopper([&] {
		std::this_thread::sleep_for(std::chrono::milliseconds(50));
		(*source)->stop();
	});
	auto second = (*source)->next();
	stopper.join();
	ASSERT_FALSE(second);
	EXPECT_EQ(second.error().code, ErrorCode::Cancelled);
}

TEST(VirtualBackend, BadOptionsAndDevicesAreNamed)
{
	auto unknown = openSource(camera(PixelFormat::Bgr8, { { "colour", "red" } }));
	ASSERT_FALSE(unknown);
	EXPECT_NE(unknown.error().message.find("unknown virtual option 'colour'"),
	          std::string::npos);
	auto jitter = openSource(camera(PixelFormat::Bgr8, { { "jitter_us", "30000" } }));
	ASSERT_FALSE(jitter);
	EXPECT_NE(jitter.error().message.find("reorder"), std::string::npos);
	CameraConfig missing = camera(PixelFormat::Bgr8);
	missing.device = "/dev/video7";
	auto dev = openSource(missing);
	ASSERT_FALSE(dev);
	EXPECT_EQ(dev.error().code, ErrorCode::NotFound);
	EXPECT_NE(dev.error().message.find("/dev/video7"), std::string::npos);
	auto backend = createBackend("virtual");
	ASSERT_TRUE(backend);
	EXPECT_TRUE((*backend)->supports("ground-truth"));
	EXPECT_FALSE((*backend)->supports("audio"));
	auto devices = (*backend)->enumerate();
	ASSERT_TRUE(devices);
	EXPECT_EQ(devices->size(), 1u);
	EXPECT_FALSE(createBackend("nope"));
}

TEST(VirtualScene, AWarmCacheRendersExactlyWhatAColdOneDoes)
{
	const VirtualScene scene(VirtualSceneOptions { 9, 4 });
	for (PixelFormat f : { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 }) {
		VirtualView view;
		view.size = cv::Size(96, 64);
		view.position = 2;
		view.brightness = 1.3;
		VirtualRenderCache warm;
		const std::size_t bytes = timeslice::core::frameBytes(f, 96, 64);
		for (double t = 0; t < 3; t += 0.37) {
			std::vector<std::uint8_t> a(bytes), b(bytes);
			scene.render(view, t, f, a.data(), warm);
			VirtualRenderCache cold;
			scene.render(view, t, f, b.data(), cold);
			ASSERT_EQ(a, b) << "t=" << t;
		}
	}
}

TEST(VirtualBackend, APacedCameraHoldsFramesForALateHostThenSkips)
{
	// 5 frames/s, so frames are due every 200 ms after start().
	for (const char *buffers : { "4", "1" }) {
		CameraConfig c = camera(PixelFormat::Mono8, { { "buffers", buffers } });
		c.options["paced"] = "true";
		c.rate = 5;
		auto source = openSource(c);
		ASSERT_TRUE(source);
		ASSERT_TRUE((*source)->start());
		auto first = (*source)->next();
		ASSERT_TRUE(first && *first);
		EXPECT_EQ((*first)->sequence, 0u);
		std::this_thread::sleep_for(
		        std::chrono::milliseconds(std::string(buffers) == "4" ? 250 : 700));
		auto second = (*source)->next();
		ASSERT_TRUE(second && *second);
		if (std::string(buffers) == "4") {
			// 250 ms late is well within four buffers: frame 1 was kept for the host.
			EXPECT_EQ((*second)->sequence, 1u);
		} else {
			// With one buffer, frames 1 and 2 were overwritten before they were taken.
			EXPECT_GE((*second)->sequence, 3u);
		}
		EXPECT_EQ((*second)->deviceNs,
		          virtualSettings(c)->timing.deviceNsOf((*second)->sequence));
	}
}

namespace {

/// Frame \p sequence of \p config, as the camera delivers it.
std::vector<std::uint8_t> frameOf(const CameraConfig &config, std::uint64_t sequence)
{
	auto bytes = virtualFrameBytes(config, sequence);
	EXPECT_TRUE(bytes) << bytes.error().message;
	return bytes ? *bytes : std::vector<std::uint8_t> {};
}

} // namespace

TEST(VirtualFlash, AFrameInsideTheFlashIsOnePlusGainBrighter)
{
	// 25 frames/s, open shutter: frame 10 is exposed over [380, 420] ms,
	// well inside a flash from 370 to 470 ms.
	for (PixelFormat f : { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 }) {
		const CameraConfig dark = camera(f);
		const CameraConfig lit = camera(
		        f, { { "flash", "370" }, { "flash_ms", "100" }, { "flash_gain", "0.5" } });
		const auto settings = virtualSettings(lit);
		ASSERT_TRUE(settings) << settings.error().message;
		EXPECT_DOUBLE_EQ(settings->view.exposureS, 0.040);
		EXPECT_EQ(settings->scene.flash.litFraction(settings->timing.timeOf(10), 0.040),
		          1.0);
		const auto a = frameOf(dark, 10), b = frameOf(lit, 10);
		ASSERT_EQ(a.size(), b.size());
		int unclamped = 0;
		for (std::size_t i = 0; i < a.size(); ++i) {
			const long expected = std::min(255L, std::lround(a[i] * 1.5));
			ASSERT_EQ(b[i], expected) << "byte " << i;
			unclamped += expected < 255;
		}
		EXPECT_GT(unclamped, static_cast<int>(a.size()) / 2);
		// Frames whose exposure misses the flash are today's bytes exactly.
		for (std::uint64_t n : { 0, 8, 13, 20 })
			EXPECT_EQ(frameOf(dark, n), frameOf(lit, n)) << "frame " << n;
	}
}

TEST(VirtualFlash, AFrameStraddlingTheEdgeGetsItsShareOfTheLight)
{
	// Frame 10 is exposed over [380, 420] ms; the flash starts at 390 ms and
	// so lights 30 ms of its 40: f = 0.75. With exposure_us = 10000 the
	// window shrinks to [395, 405] and lies inside the flash.
	const std::map<std::string, std::string> options { { "flash", "390, 2000" },
		                                           { "flash_gain", "0.8" } };
	const CameraConfig dark = camera(PixelFormat::Mono8),
	                   lit = camera(PixelFormat::Mono8, options);
	const auto settings = virtualSettings(lit);
	ASSERT_TRUE(settings) << settings.error().message;
	ASSERT_EQ(settings->scene.flash.onsetsS.size(), 2u);
	EXPECT_DOUBLE_EQ(settings->scene.flash.durationS, 0.060);
	const double t = settings->timing.timeOf(10);
	const double f = settings->scene.flash.litFraction(t, settings->view.exposureS);
	EXPECT_NEAR(f, 0.75, 1e-12);
	// The trailing edge at 450 ms cuts frame 11's window [420, 460] at 3/4 too.
	EXPECT_NEAR(settings->scene.flash.litFraction(settings->timing.timeOf(11), 0.040), 0.75,
	            1e-12);
	const auto a = frameOf(dark, 10), b = frameOf(lit, 10);
	ASSERT_EQ(a.size(), b.size());
	const double factor = 1 + 0.8 * 0.75;
	for (std::size_t i = 0; i < a.size(); ++i) {
		const double expected = a[i] * factor;
		if (expected < 254.5)
			ASSERT_LE(std::abs(b[i] - expected), 0.5 + 1e-9) << "byte " << i;
		else
			ASSERT_EQ(b[i], 255) << "byte " << i;
	}
	// The mean follows the fraction: (1 + 0.8 f) times the unlit mean.
	const cv::Mat ma(120, 160, CV_8UC1, const_cast<std::uint8_t *>(a.data()));
	const cv::Mat mb(120, 160, CV_8UC1, const_cast<std::uint8_t *>(b.data()));
	cv::Mat clampedExpected;
	ma.convertTo(clampedExpected, CV_8U, factor);
	EXPECT_NEAR(cv::mean(mb)[0], cv::mean(clampedExpected)[0], 0.01);

	CameraConfig shortExposure = lit;
	shortExposure.exposureUs = 10000; // brightness 1: the nominal exposure
	const auto shortSettings = virtualSettings(shortExposure);
	ASSERT_TRUE(shortSettings);
	EXPECT_DOUBLE_EQ(shortSettings->view.exposureS, 0.010);
	EXPECT_EQ(shortSettings->scene.flash.litFraction(t, 0.010), 1.0);
	const auto c = frameOf(shortExposure, 10);
	for (std::size_t i = 0; i < a.size(); ++i)
		ASSERT_EQ(c[i], std::min(255L, std::lround(a[i] * 1.8))) << "byte " << i;
}

TEST(VirtualFlash, LitFractionIntegratesTheBoxOverTheWindow)
{
	VirtualFlash flash;
	flash.onsetsS = { 1.0 };
	flash.durationS = 0.1;
	EXPECT_EQ(flash.litFraction(0.5, 0.04), 0.0);
	EXPECT_NEAR(flash.litFraction(1.0, 0.04), 0.5, 1e-12); // centred on the onset
	EXPECT_NEAR(flash.litFraction(0.99, 0.04), 0.25, 1e-12);
	EXPECT_EQ(flash.litFraction(1.05, 0.04), 1.0);
	EXPECT_NEAR(flash.litFraction(1.1, 0.04), 0.5, 1e-12); // centred on the end
	EXPECT_NEAR(flash.litFraction(1.05, 0.2), 0.5, 1e-12); // the pulse inside the window
	EXPECT_EQ(flash.litFraction(1.05, 0.0), 1.0); // an instant inside
	EXPECT_EQ(flash.litFraction(1.1, 0.0), 0.0); // the end is outside
	flash.onsetsS.push_back(1.05); // overlapping pulses add their light
	EXPECT_NEAR(flash.litFraction(1.07, 0.02), 2.0, 1e-12);
}

TEST(VirtualFlash, ResultsAreTheSameWithAWarmCacheAndAfterTheFlash)
{
	// Frames before, during, across and after the flash, in every format,
	// rendered with one warm cache against a cold one each: equal. The
	// frames after it equal the unlit scene's.
	VirtualSceneOptions options { 9, 4, {} };
	options.flash.onsetsS = { 0.30 };
	options.flash.durationS = 0.15;
	options.flash.gain = 0.7;
	const VirtualScene lit(options), dark(VirtualSceneOptions { 9, 4, {} });
	for (PixelFormat f : { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 }) {
		VirtualView view;
		view.size = cv::Size(96, 64);
		view.position = 1;
		view.brightness = 1.2;
		view.exposureS = 0.03;
		VirtualRenderCache warm, warmDark;
		const std::size_t bytes = timeslice::core::frameBytes(f, 96, 64);
		int litFrames = 0;
		for (double t = 0.2; t < 0.6; t += 0.02) {
			std::vector<std::uint8_t> a(bytes), b(bytes), c(bytes);
			lit.render(view, t, f, a.data(), warm);
			VirtualRenderCache cold;
			lit.render(view, t, f, b.data(), cold);
			ASSERT_EQ(a, b) << "t=" << t;
			dark.render(view, t, f, c.data(), warmDark);
			const bool flashed = options.flash.litFraction(t, view.exposureS) > 0;
			litFrames += flashed;
			if (flashed)
				EXPECT_NE(a, c) << "t=" << t;
			else
				EXPECT_EQ(a, c) << "t=" << t;
		}
		EXPECT_GE(litFrames, 8);
	}
	// The exact scene stays unlit unless asked.
	VirtualView view;
	view.size = cv::Size(64, 48);
	view.exposureS = 0.03;
	EXPECT_EQ(cv::norm(lit.renderBgr(view, 0.4), dark.renderBgr(view, 0.4), cv::NORM_INF), 0.0);
	EXPECT_GT(cv::norm(lit.renderBgr(view, 0.4, true), dark.renderBgr(view, 0.4), cv::NORM_INF),
	          0.0);
}

TEST(VirtualFlash, BadValuesAreNamed)
{
	const std::pair<std::map<std::string, std::string>, const char *> cases[] = {
		{ { { "flash", "500" }, { "flash_ms", "-5" } }, "flash_ms" },
		{ { { "flash", "500" }, { "flash_ms", "0" } }, "flash_ms" },
		{ { { "flash", "500" }, { "flash_ms", "long" } }, "flash_ms" },
		{ { { "flash", "500" }, { "flash_gain", "bright" } }, "flash_gain" },
		{ { { "flash", "500" }, { "flash_gain", "-2" } }, "flash_gain" },
		{ { { "flash", "soon" } }, "flash" },
		{ { { "flash", "500, later" } }, "flash" },
		{ { { "flash", "500," } }, "flash" },
		{ { { "flash", "" } }, "flash" },
		{ { { "flash", "nan" } }, "flash" },
	};
	for (const auto &[options, name] : cases) {
		auto settings = virtualSettings(camera(PixelFormat::Bgr8, options));
		ASSERT_FALSE(settings) << name;
		EXPECT_EQ(settings.error().code, ErrorCode::InvalidArgument);
		EXPECT_NE(settings.error().message.find(std::string("option ") + name + " ="),
		          std::string::npos)
		        << settings.error().message;
	}
	// A list with brackets reads as one without.
	auto listed = virtualSettings(camera(PixelFormat::Bgr8, { { "flash", "[500, 1520.5]" } }));
	ASSERT_TRUE(listed) << listed.error().message;
	EXPECT_EQ(listed->scene.flash.onsetsS, (std::vector<double> { 0.5, 1.5205 }));
}

TEST(VirtualFlash, ARigFileTakesTheOnsetsAsACommaSeparatedString)
{
	auto rig =
	        parseRig("version: 1\n"
	                 "cameras:\n"
	                 "  - id: a\n"
	                 "    backend: virtual\n"
	                 "    options: { flash: \"500, 1520.5\", flash_ms: 40, flash_gain: 1 }\n",
	                 "flash.yaml");
	ASSERT_TRUE(rig) << rig.error().message;
	ASSERT_EQ(rig->cameras.size(), 1u);
	auto settings = virtualSettings(rig->cameras[0]);
	ASSERT_TRUE(settings) << settings.error().message;
	EXPECT_EQ(settings->scene.flash.onsetsS, (std::vector<double> { 0.5, 1.5205 }));
	EXPECT_DOUBLE_EQ(settings->scene.flash.durationS, 0.040);
	EXPECT_DOUBLE_EQ(settings->scene.flash.gain, 1.0);
}
