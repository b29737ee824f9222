// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Coverage for libFuzzer from GCC's -fsanitize-coverage=trace-pc: each call
// site of __sanitizer_cov_trace_pc (one per basic block) bumps an 8-bit
// counter chosen by a hash of its address, and the counters are handed to
// libFuzzer as one module of inline 8-bit counters. Built without coverage
// itself (cmake/TimesliceFuzz.cmake). In an instrumented program that does
// not link libFuzzer the counters go to the sanitizer runtime's no-op.
#include <cstddef>
#include <cstdint>

extern "C" void __sanitizer_cov_8bit_counters_init(std::uint8_t *start, std::uint8_t *stop);
extern "C" void __sanitizer_cov_trace_pc();
extern "C" void __sanitizer_cov_trace_cmpf(float a, float b);
extern "C" void __sanitizer_cov_trace_cmpd(double a, double b);

namespace {

constexpr std::size_t kCounterBits = 18; // 256 Ki counters: few collisions for our code size
alignas(64) std::uint8_t counters[std::size_t { 1 } << kCounterBits];

[[gnu::constructor]] void registerCounters()
{
	__sanitizer_cov_8bit_counters_init(counters, counters + sizeof counters);
}

} // namespace

extern "C" [[gnu::no_sanitize_address, gnu::no_sanitize_undefined]] void __sanitizer_cov_trace_pc()
{
	std::uint64_t pc = reinterpret_cast<std::uintptr_t>(__builtin_return_address(0));
	pc *= 0x9E3779B97F4A7C15ull;
	++counters[pc >> (64 - kCounterBits)];
}

// GCC also reports float and double comparisons, which libFuzzer does not
// take: they are ignored (the integer ones go to libFuzzer's own hooks).
extern "C" void __sanitizer_cov_trace_cmpf(float, float)
{}
extern "C" void __sanitizer_cov_trace_cmpd(double, double)
{}
