#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# Installs what is missing, checks formatting, then builds and runs every
# test twice: a Release build, and a build under AddressSanitizer and
# UndefinedBehaviorSanitizer. Real footage is used when TIMESLICE_DATA (or
# ../shared/data) exists; tests that need it skip visibly otherwise.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh" --no-build
jobs=$(nproc)

echo "== clang-format check" >&2
mapfile -t sources < <(cd "$root" && git ls-files '*.h' '*.cpp')
(cd "$root" && clang-format --dry-run --Werror "${sources[@]}")

run_suite() {
	local build=$1
	shift
	cmake -S "$root" -B "$build" -G Ninja -DTS_WERROR=ON "$@"
	cmake --build "$build" -j "$jobs"
	ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 900
}

echo "== Release build and tests" >&2
run_suite "$root/build-test" -DCMAKE_BUILD_TYPE=Release

echo "== AddressSanitizer + UndefinedBehaviorSanitizer build and tests" >&2
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	run_suite "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTS_ASAN=ON -DTS_BUILD_BENCH=OFF
echo "== all tests passed" >&2
