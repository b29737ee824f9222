// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: a take's manifest.json (core::manifestFromJson); what parses
// must write back and parse again to the same text.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "timeslice/core/take.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	using namespace timeslice::core;
	auto manifest = manifestFromJson(timeslice::fuzz::asText(data, size), "manifest.json");
	if (!manifest)
		return 0;
	const std::string text = manifestToJson(*manifest);
	auto again = manifestFromJson(text, "manifest.json");
	if (!again || manifestToJson(*again) != text)
		__builtin_trap();
	return 0;
}
