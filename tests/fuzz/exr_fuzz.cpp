// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: a .exr field file read by core::readField.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "image_header.h"
#include "timeslice/core/field_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	const auto path = timeslice::fuzz::scratchDir() / "field.exr";
	static const bool fast = timeslice::fuzz::onlyTheReaderOfTheExtension();
	(void)fast;
	timeslice::fuzz::writeBytes(path, data, size);
	if (timeslice::fuzz::claimsMoreThan(path, std::int64_t { 1 } << 22))
		return 0;
	auto field = timeslice::core::readField(path);
	if (field && (field->type() != CV_32FC2 || field->empty()))
		__builtin_trap(); // readField promises a non-empty CV_32FC2 field
	return 0;
}
