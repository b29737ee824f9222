// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: an image file read through the project's wrapper
// (core::readImage). The first byte picks the file's extension, since
// some readers go by it; the rest is the file.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "image_header.h"
#include "timeslice/core/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	if (size < 1)
		return 0;
	static const bool fast = timeslice::fuzz::onlyTheReaderOfTheExtension();
	(void)fast;
	const char *extensions[] = {
		".png", ".jpg", ".tif", ".exr", ".ppm", ".bmp", ".hdr", ".tga"
	};
	const auto path =
	        timeslice::fuzz::scratchDir() / (std::string("image") + extensions[data[0] & 7]);
	timeslice::fuzz::writeBytes(path, data + 1, size - 1);
	if (timeslice::fuzz::claimsMoreThan(path, std::int64_t { 1 } << 22))
		return 0;
	auto image = timeslice::core::readImage(path);
	if (image && (image->type() != CV_8UC3 || image->cols < 2 || image->rows < 2))
		__builtin_trap(); // readImage promises 8-bit BGR of at least 2x2
	return 0;
}
