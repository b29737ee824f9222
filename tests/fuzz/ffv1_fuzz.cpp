// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: the FFV1 frame store's packet decoder
// (core::internal::ffv1Decode). The first two bytes pick the pixel format
// and the frame size (1..32 x 1..16 pixels); the rest is the packet.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ffv1_codec.h"
#include "timeslice/core/take.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	using namespace timeslice::core;
	if (size < 2)
		return 0;
	const PixelFormat formats[] = { PixelFormat::Mono8, PixelFormat::Bgr8,
		                        PixelFormat::BayerRggb8 };
	const PixelFormat format = formats[(data[0] & 0x3) % 3];
	// Bayer frames need even sizes; other sizes are refused, which is fine too.
	const int width = 1 + ((data[0] >> 2) & 0x1f);
	const int height = 1 + (data[1] & 0x0f);
	std::vector<std::uint8_t> out(frameBytes(format, width, height));
	(void)internal::ffv1Decode(format, width, height, data + 2, size - 2, out.data());
	return 0;
}
