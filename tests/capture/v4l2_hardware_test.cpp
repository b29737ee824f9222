// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Hardware (ctest label "hardware"): a real V4L2 camera, /dev/video0 or
// $TIMESLICE_V4L2_DEVICE, streams frames with increasing timestamps. Skips,
// saying so, where there is none.
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "timeslice/capture/source.h"

using namespace timeslice::capture;

TEST(V4l2Hardware, StreamsFramesWithIncreasingTimestamps)
{
#if TS_CAPTURE_HAVE_V4L2
	const char *env = std::getenv("TIMESLICE_V4L2_DEVICE");
	const std::string device = env && *env ? env : "/dev/video0";
	if (!std::filesystem::exists(device))
		GTEST_SKIP() << "no V4L2 camera at " << device << " (set TIMESLICE_V4L2_DEVICE)";
	CameraConfig c;
	c.id = "hw";
	c.backend = "v4l2";
	c.device = device;
	c.format = PixelFormat::Bgr8;
	c.width = 640;
	c.height = 480;
	c.rate = 30;
	auto source = openSource(c);
	ASSERT_TRUE(source) << source.error().message;
	ASSERT_TRUE((*source)->start());
	std::int64_t last = 0;
	for (int i = 0; i < 10; ++i) {
		auto frame = (*source)->next();
		ASSERT_TRUE(frame) << frame.error().message;
		ASSERT_TRUE(*frame);
		EXPECT_GT((*frame)->deviceNs, last);
		last = (*frame)->deviceNs;
	}
#else
	GTEST_SKIP() << "this build has no v4l2 backend";
#endif
}
