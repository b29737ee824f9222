// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The libcamera backend where libcamera finds no camera (CI, containers):
// enumeration succeeds with an empty list, opening a camera is a clean
// NotFound that names it, and the shared CameraManager can be set up again.
#include <algorithm>

#include <gtest/gtest.h>

#include "timeslice/capture/source.h"

using namespace timeslice::capture;

namespace {

bool hasLibcamera()
{
	const auto names = backendNames();
	return std::find(names.begin(), names.end(), "libcamera") != names.end();
}

} // namespace

TEST(Libcamera, EnumeratesAndFailsCleanlyWithoutCameras)
{
	if (!hasLibcamera())
		GTEST_SKIP() << "this build has no libcamera backend";
	auto backend = createBackend("libcamera");
	ASSERT_TRUE(backend);
	auto devices = (*backend)->enumerate();
	ASSERT_TRUE(devices) << devices.error().message;
	CameraConfig c;
	c.id = "csi";
	c.backend = "libcamera";
	c.device = "/base/soc/i2c0mux/i2c@1/imx999@10";
	c.format = PixelFormat::Mono8;
	for (int round = 0; round < 2; ++round) { // the manager is made anew each time
		auto source = openSource(c);
		ASSERT_FALSE(source);
		EXPECT_EQ(source.error().code, timeslice::core::ErrorCode::NotFound);
		EXPECT_NE(source.error().message.find("camera 'csi'"), std::string::npos);
		const std::string &message = source.error().message;
		EXPECT_NE(message.find("libcamera has no camera"), std::string::npos) << message;
		EXPECT_NE(message.find(c.device), std::string::npos) << message;
		if (devices->empty()) {
			EXPECT_NE(message.find("it found none"), std::string::npos) << message;
		}
	}
	CameraConfig bad = c;
	bad.options.emplace("exposure", "3");
	auto unknown = openSource(bad);
	ASSERT_FALSE(unknown);
	EXPECT_NE(unknown.error().message.find("unknown libcamera option 'exposure'"),
	          std::string::npos);
}
