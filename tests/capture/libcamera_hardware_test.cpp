// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Hardware (ctest label "hardware"): the first camera libcamera finds
// streams frames with increasing timestamps and sequence numbers. Skips,
// saying so, where libcamera finds none.
#include <algorithm>

#include <gtest/gtest.h>

#include "timeslice/capture/source.h"

using namespace timeslice::capture;

TEST(LibcameraHardware, StreamsFromTheFirstCamera)
{
	const auto names = backendNames();
	if (std::find(names.begin(), names.end(), "libcamera") == names.end())
		GTEST_SKIP() << "this build has no libcamera backend";
	auto backend = createBackend("libcamera");
	ASSERT_TRUE(backend);
	auto devices = (*backend)->enumerate();
	ASSERT_TRUE(devices) << devices.error().message;
	if (devices->empty())
		GTEST_SKIP() << "libcamera finds no camera on this machine";
	const DeviceInfo &d = devices->front();
	ASSERT_FALSE(d.capabilities.formats.empty()) << d.device << " offers none of our formats";
	CameraConfig c;
	c.id = "hw";
	c.backend = "libcamera";
	c.device = d.device;
	c.format = d.capabilities.formats.front();
	c.width = std::min(640, d.capabilities.maxSize.width);
	c.height = std::min(480, d.capabilities.maxSize.height);
	c.rate = 30;
	auto source = (*backend)->open(c);
	ASSERT_TRUE(source) << source.error().message;
	ASSERT_TRUE((*source)->start());
	std::int64_t lastNs = 0;
	std::uint64_t lastSeq = 0;
	for (int i = 0; i < 10; ++i) {
		auto frame = (*source)->next();
		ASSERT_TRUE(frame) << frame.error().message;
		ASSERT_TRUE(*frame);
		EXPECT_GT((*frame)->deviceNs, lastNs);
		if (i > 0) {
			EXPECT_GT((*frame)->sequence, lastSeq);
		}
		lastNs = (*frame)->deviceNs;
		lastSeq = (*frame)->sequence;
	}
}
