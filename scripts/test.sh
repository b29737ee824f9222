#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# Installs what is missing, checks formatting, then builds and runs every
# test twice: a Release build, and a build under AddressSanitizer and
# UndefinedBehaviorSanitizer; the recorder's and the capture backends' tests
# run a third time under ThreadSanitizer. Real footage is used when
# TIMESLICE_DATA (or ../shared/data) exists; tests that need it skip
# visibly otherwise.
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
# The recorder runs a capture and a writer thread per camera, and the
# backends their own: their tests, and the take writer's, run once more
# under ThreadSanitizer (capture/cli drives the whole program and stays with
# the two builds above).
echo "== ThreadSanitizer build and the capture and take writer tests" >&2
tsan="$root/build-tsan"
cmake -S "$root" -B "$tsan" -G Ninja -DTS_WERROR=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	-DTS_TSAN=ON -DTS_BUILD_BENCH=OFF
mapfile -t tsan_targets < <(cd "$root/tests/capture" && ls ./*_test.cpp |
	sed 's|^\./|test_capture_|; s|_test\.cpp$||' | grep -v '^test_capture_cli$')
cmake --build "$tsan" -j "$jobs" --target "${tsan_targets[@]}" test_core_take_writer
# die_after_fork=0: capture/kill records in a forked child (its threads are
# the recorder's own); tests/tsan.supp holds reports from third-party code.
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 die_after_fork=0 suppressions=$root/tests/tsan.supp" \
	ctest --test-dir "$tsan" --output-on-failure -j "$jobs" --timeout 900 \
	-R '^(capture/.*|core/take_writer)$' -E '^capture/cli$'
echo "== all tests passed" >&2
