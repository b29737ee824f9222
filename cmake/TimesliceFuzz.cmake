# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# TS_FUZZ=ON builds the libFuzzer targets of tests/fuzz with AddressSanitizer
# and UndefinedBehaviorSanitizer, every library instrumented for coverage.
#
# With clang (one whose standard library offers std::expected) the libraries
# get -fsanitize=fuzzer-no-link and the targets -fsanitize=fuzzer. With GCC,
# which cannot emit libFuzzer's 8-bit counters, the code is built with
# -fsanitize-coverage=trace-pc,trace-cmp: tests/fuzz/gcc_coverage.cpp turns
# each trace-pc call into a hashed 8-bit counter that libFuzzer reads, and
# the comparisons go to libFuzzer's own trace-cmp hooks. libFuzzer itself is
# clang's runtime archive (libclang_rt.fuzzer), found through clang, with its
# placeholder __sanitizer_cov_trace_pc made weak so that ours is the one used.
#
# Without TS_FUZZ the same targets are built as replay programs (see
# tests/fuzz/CMakeLists.txt).

if(NOT TS_FUZZ)
  return()
endif()

set(TS_ASAN ON CACHE BOOL "Build with AddressSanitizer and UndefinedBehaviorSanitizer" FORCE)

if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(TS_FUZZ_MODE clang)
  set(TS_FUZZ_COMPILE_FLAGS -fsanitize=fuzzer-no-link)
  set(TS_FUZZ_LINK_FLAGS -fsanitize=fuzzer)
elseif(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(TS_FUZZ_MODE gcc)
  set(TS_FUZZ_COMPILE_FLAGS -fsanitize-coverage=trace-pc,trace-cmp)
  find_program(TS_CLANG NAMES clang clang-14 clang-15 clang-16 REQUIRED
    DOC "clang, whose libclang_rt.fuzzer runs the fuzz targets")
  execute_process(COMMAND ${TS_CLANG} -print-file-name=libclang_rt.fuzzer-x86_64.a
    OUTPUT_VARIABLE TS_FUZZ_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT EXISTS "${TS_FUZZ_RUNTIME}")
    message(FATAL_ERROR "TS_FUZZ=ON: ${TS_CLANG} has no libclang_rt.fuzzer-x86_64.a")
  endif()
  find_program(TS_OBJCOPY NAMES objcopy REQUIRED)
  set(TS_FUZZ_ARCHIVE ${CMAKE_BINARY_DIR}/libtimeslice_fuzzer.a)
  add_custom_command(OUTPUT ${TS_FUZZ_ARCHIVE}
    COMMAND ${TS_OBJCOPY} --weaken-symbol=__sanitizer_cov_trace_pc ${TS_FUZZ_RUNTIME}
            ${TS_FUZZ_ARCHIVE}
    DEPENDS ${TS_FUZZ_RUNTIME}
    COMMENT "libFuzzer runtime with a weak __sanitizer_cov_trace_pc")
  add_custom_target(timeslice_fuzzer_archive DEPENDS ${TS_FUZZ_ARCHIVE})
  # Compiled without coverage (it is the coverage hook); every instrumented
  # executable links it, fuzz target or not.
  add_library(timeslice_fuzz_coverage STATIC ${PROJECT_SOURCE_DIR}/tests/fuzz/gcc_coverage.cpp)
  target_compile_options(timeslice_fuzz_coverage PRIVATE -O2 -fsanitize=address,undefined)
  set(TS_FUZZ_LINK_FLAGS "")
else()
  message(FATAL_ERROR "TS_FUZZ=ON needs clang or GCC, not ${CMAKE_CXX_COMPILER_ID}")
endif()
message(STATUS "Fuzz targets (TS_FUZZ): libFuzzer, ${TS_FUZZ_MODE} instrumentation")
