#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# Builds the libFuzzer targets (-DTS_FUZZ=ON, into ./build-fuzz or
# $TS_FUZZ_BUILD_DIR) if needed and runs them, one after the other, each for
# SECONDS (default 600) on one core at low priority.
# Usage: scripts/fuzz.sh [TARGET|all] [SECONDS]
#   TARGET: rig manifest journal ffv1 flo exr constraints image shot
#           field_cache alignment (see tests/fuzz/README.md)
# New inputs go to <build>/fuzz-corpus/TARGET (the seeds in
# tests/fuzz/corpus/TARGET are read, never written); a crash is saved in
# <build>/fuzz-artifacts/TARGET/ and stops the run with libFuzzer's report.
# Extra libFuzzer flags: TS_FUZZ_FLAGS="-max_len=8192 ...". Leak detection
# (per input and at exit) is off unless TS_FUZZ_DETECT_LEAKS=1: the image
# readers leak a little on some error paths (tests/fuzz/README.md).
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
build=${TS_FUZZ_BUILD_DIR:-$root/build-fuzz}
all=(rig manifest journal ffv1 flo exr constraints image shot field_cache alignment)
which=${1:-all}
seconds=${2:-600}

if [[ "$which" == "all" ]]; then
	targets=("${all[@]}")
elif [[ " ${all[*]} " == *" $which "* ]]; then
	targets=("$which")
else
	echo "fuzz: unknown target '$which' (known: ${all[*]}, all)" >&2
	exit 2
fi
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || ((seconds < 1)); then
	echo "fuzz: SECONDS must be a positive whole number, not '$seconds'" >&2
	exit 2
fi

if [[ ! -f "$build/build.ninja" ]]; then
	cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
		"-DCMAKE_CXX_FLAGS_RELEASE=-O1 -g1" -DTS_FUZZ=ON -DTS_BUILD_BENCH=OFF
fi
cmake --build "$build" --target "${targets[@]/#/fuzz_}"

status=0
for t in "${targets[@]}"; do
	work="$build/fuzz-corpus/$t"
	artifacts="$build/fuzz-artifacts/$t/"
	mkdir -p "$work" "$artifacts"
	echo "fuzz: $t for ${seconds}s (corpus $work, seeds tests/fuzz/corpus/$t)" >&2
	# shellcheck disable=SC2086 # TS_FUZZ_FLAGS is a list of flags
	if ! ASAN_OPTIONS="abort_on_error=1:detect_leaks=${TS_FUZZ_DETECT_LEAKS:-0}:${ASAN_OPTIONS:-}" nice -n 10 \
		"$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -print_final_stats=1 \
		-timeout=20 -rss_limit_mb=2560 -detect_leaks="${TS_FUZZ_DETECT_LEAKS:-0}" \
		-artifact_prefix="$artifacts" ${TS_FUZZ_FLAGS:-} \
		"$work" "$root/tests/fuzz/corpus/$t"; then
		echo "fuzz: $t found a crash; see $artifacts" >&2
		status=1
	fi
done
exit $status
