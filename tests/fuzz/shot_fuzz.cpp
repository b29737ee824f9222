// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: a shot file (effects::shotFromJson); what parses must
// validate or say why, and survive a save and load.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "timeslice/effects/shot.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	using namespace timeslice;
	auto shot = effects::shotFromJson(fuzz::asText(data, size), "fuzz.shot.json");
	if (!shot)
		return 0;
	(void)shot->validate();
	const auto path = fuzz::scratchDir() / "again.shot.json";
	if (effects::saveShot(path, *shot))
		(void)effects::loadShot(path);
	return 0;
}
