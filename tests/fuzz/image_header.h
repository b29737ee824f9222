// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A look at an image file's header (OpenImageIO) for the fuzz targets of
// the image and field readers.
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>

#include <OpenImageIO/imageio.h>

namespace timeslice::fuzz {

/// \brief Whether the image file at \p path claims more than \p maxSamples
/// samples (width x height x channels) in its header. The readers accept
/// up to 64 Mi pixels, which a header of a few bytes can claim; decoding
/// that much at every run would slow the fuzzer to a crawl without
/// exercising more of our code, so such inputs are skipped.
inline bool claimsMoreThan(const std::filesystem::path &path, std::int64_t maxSamples)
{
	auto in = OIIO::ImageInput::open(path.string());
	if (!in)
		return false;
	const OIIO::ImageSpec &spec = in->spec();
	const std::int64_t samples =
	        std::int64_t(spec.width) * spec.height * std::max(1, spec.depth) * spec.nchannels;
	in->close();
	return samples > maxSamples;
}

/// \brief Makes OpenImageIO open a file with the reader of its extension
/// only. By default a file that reader refuses is offered to every other
/// reader (FFmpeg's probing among them): the fuzzer is after our readers'
/// handling of the refusal, not the other readers. Call once, before the
/// first read.
inline bool onlyTheReaderOfTheExtension()
{
	return OIIO::attribute("try_all_readers", 0);
}

} // namespace timeslice::fuzz
