// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: rig YAML (capture::parseRig), the text a user writes.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "timeslice/capture/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	auto rig = timeslice::capture::parseRig(timeslice::fuzz::asText(data, size), "fuzz.yaml");
	if (rig && rig->cameras.empty())
		__builtin_trap(); // parseRig promises at least one camera
	return 0;
}
