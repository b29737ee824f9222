// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: a take's alignment.json (core::loadAlignment), next to a
// fixed, valid take of two cameras with two frames each.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>

#include "fuzz_support.h"
#include "timeslice/core/alignment.h"
#include "timeslice/core/take.h"

namespace {

const timeslice::core::TakeReader &take()
{
	using namespace timeslice::core;
	static const std::optional<TakeReader> reader = []() -> std::optional<TakeReader> {
		const auto dir = timeslice::fuzz::scratchDir() / "take";
		TakeManifest m;
		m.name = "fuzz";
		for (const char *id : { "left", "right" }) {
			TakeCamera c;
			c.id = id;
			c.backend = "virtual";
			c.format = PixelFormat::Mono8;
			c.width = 4;
			c.height = 4;
			c.rate = 25;
			m.cameras.push_back(c);
		}
		auto writer = TakeWriter::create(dir, m);
		if (!writer)
			std::abort();
		std::uint8_t frame[16] = {};
		for (std::size_t cam = 0; cam < 2; ++cam)
			for (std::uint64_t i = 0; i < 2; ++i)
				if (!(*writer)->camera(cam).writeFrame(
				            i,
				            std::int64_t(i) * 40000000 + std::int64_t(cam) * 1000,
				            std::int64_t(i) * 40000000, frame, sizeof frame))
					std::abort();
		writer->reset();
		auto r = TakeReader::open(dir);
		if (!r)
			std::abort();
		return std::move(*r);
	}();
	return *reader;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	using namespace timeslice::core;
	const TakeReader &reader = take();
	timeslice::fuzz::writeBytes(alignmentPath(reader.dir()), data, size);
	(void)loadAlignment(reader, reader.dir());
	return 0;
}
