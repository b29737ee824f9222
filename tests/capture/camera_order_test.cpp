// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The order of a rig's cameras from their images: views of the virtual
// scene from a shuffled arc, and real multi-view stills, come back in rig
// order.
#include "timeslice/core/camera_order.h"

#include <algorithm>
#include <numeric>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_support.h"
#include "timeslice/capture/virtual_scene.h"

using namespace timeslice;

namespace {

/// \p order (or its reverse) is 0, 1, 2, ... after mapping through \p perm.
void expectRigOrder(const std::vector<std::size_t> &order, const std::vector<std::size_t> &perm)
{
	std::vector<std::size_t> rig;
	for (std::size_t i : order)
		rig.push_back(perm[i]);
	std::vector<std::size_t> forward(rig.size());
	std::iota(forward.begin(), forward.end(), 0);
	std::vector<std::size_t> backward(forward.rbegin(), forward.rend());
	EXPECT_TRUE(rig == forward || rig == backward) << ::testing::PrintToString(rig);
}

} // namespace

TEST(CameraOrder, ShuffledVirtualArcComesBackInOrder)
{
	const capture::VirtualScene scene(capture::VirtualSceneOptions { 11, 4 });
	for (unsigned seed : { 1u, 2u, 3u }) {
		std::vector<std::size_t> perm(9);
		std::iota(perm.begin(), perm.end(), 0);
		std::shuffle(perm.begin(), perm.end(), std::mt19937(seed));
		std::vector<cv::Mat> images;
		for (std::size_t i : perm) {
			capture::VirtualView view;
			view.position = static_cast<double>(i);
			view.stepDeg = 4;
			view.size = cv::Size(160, 96);
			images.push_back(scene.renderBgr(view, 0.2));
		}
		auto order = core::estimateCameraOrder(images);
		ASSERT_TRUE(order) << order.error().message;
		ASSERT_EQ(order->size(), 9u);
		expectRigOrder(*order, perm);
	}
}

TEST(CameraOrder, RealStillsOfALineComeBackInOrder)
{
	const auto data = timeslice::test::dataDir();
	if (data.empty())
		GTEST_SKIP() << "TIMESLICE_DATA not set: Middlebury 2006 views not available";
	std::vector<std::size_t> perm { 4, 0, 6, 2, 5, 1, 3 };
	std::vector<cv::Mat> images;
	for (std::size_t i : perm) {
		images.push_back(cv::imread(
		        (data / "middlebury2006-7views" / ("view" + std::to_string(i) + ".png"))
		                .string()));
		ASSERT_FALSE(images.back().empty());
	}
	auto order = core::estimateCameraOrder(images);
	ASSERT_TRUE(order) << order.error().message;
	expectRigOrder(*order, perm);
}

TEST(CameraOrder, BadInputIsRefused)
{
	EXPECT_FALSE(core::estimateCameraOrder({ cv::Mat(8, 8, CV_8UC3) }));
	EXPECT_FALSE(core::estimateCameraOrder({ cv::Mat(8, 8, CV_8UC3), cv::Mat(9, 8, CV_8UC3) }));
	EXPECT_FALSE(core::viewDissimilarity(cv::Mat(), cv::Mat(8, 8, CV_8UC3)));
}
