// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: a field cache entry (core::FieldCache::load and
// attributes()): the input is written as the entry file of a fixed key,
// the key of the seed entry (solved from a tiny virtual take).
#include <cstddef>
#include <cstdint>
#include <filesystem>

#include "fuzz_support.h"
#include "image_header.h"
#include "timeslice/core/field_cache.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	using namespace timeslice::core;
	static const bool fast = timeslice::fuzz::onlyTheReaderOfTheExtension();
	(void)fast;
	static const auto cache = [] {
		FieldCacheOptions options;
		options.sweepOnOpen = false;
		auto c = FieldCache::open(timeslice::fuzz::scratchDir() / "cache", options);
		if (!c)
			std::abort();
		return *c;
	}();
	static const FieldKey key = *parseFieldKey("8cec2f68ef03bd1e40b47dfdbc2bf810");
	const auto path = cache.entryPath(key);
	std::filesystem::create_directories(path.parent_path());
	timeslice::fuzz::writeBytes(path, data, size);
	(void)cache.attributes(key);
	auto pair = cache.load(key);
	(void)pair;
	return 0;
}
