// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: a constraints YAML file (core::readConstraints).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "timeslice/core/constraints.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	const auto path = timeslice::fuzz::scratchDir() / "constraints.yaml";
	timeslice::fuzz::writeBytes(path, data, size);
	(void)timeslice::core::readConstraints(path);
	return 0;
}
