#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# Builds render_bench and measures the GL renderer on this machine's GPU in
# one command, writing the table to a file:
#
#   bench/gpu_bench.sh [OUTPUT.md]        (default: bench/gpu_results.md)
#
# On a Debian 12 machine with an NVIDIA driver (EGL through GLVND). It
# installs what is missing (scripts/setup.sh --no-build), builds into
# build-gpu/, checks that EGL reaches the GPU rather than Mesa's software
# renderer, then runs 2-, 3- and 4-image blends at 960x540, 1920x1080 and
# 3840x2160 (the CPU reference only up to 1080p: it is the peer, not the
# subject), and opencv-doc's RubberWhale pair solved with the default preset
# at the two smaller sizes. The issue's targets: >= 240 fps at 1920x1080, >= 60 fps for a
# 4-image blend at 3840x2160.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
output=${1:-$root/bench/gpu_results.md}
build=${TS_BUILD_DIR:-$root/build-gpu}

if [[ -z "${SKIP_SETUP:-}" ]]; then
	"$root/scripts/setup.sh" --no-build
fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTS_BUILD_TESTS=OFF >/dev/null
cmake --build "$build" --target render_bench

# Where the driver's EGL vendor file is not registered (containers), point
# GLVND at it.
if [[ -z "${__EGL_VENDOR_LIBRARY_FILENAMES:-}" ]]; then
	for f in /usr/share/glvnd/egl_vendor.d/10_nvidia.json \
		/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json; do
		if [[ -f $f ]]; then
			export __EGL_VENDOR_LIBRARY_FILENAMES=$f
			break
		fi
	done
fi

bench=$build/bench/render_bench
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# A real pair too where opencv-doc is installed (scripts/setup.sh installs it).
pair=()
samples=/usr/share/doc/opencv-doc/examples/data
if [[ -f $samples/rubberwhale1.png && -f $samples/rubberwhale2.png ]]; then
	pair=(--pair "$samples/rubberwhale1.png" "$samples/rubberwhale2.png")
fi
"$bench" --sizes 960x540,1920x1080 --images 2,3,4 --seconds 2 "${pair[@]}" \
	--output "$tmp/small.md" 2>"$tmp/log"
cat "$tmp/log" >&2
if grep -q "llvmpipe\|softpipe\|no GL" "$tmp/log"; then
	echo "gpu_bench: EGL did not reach a GPU (see the GL line above); the numbers are" \
		"software GL" >&2
fi
"$bench" --sizes 3840x2160 --images 2,3,4 --seconds 2 --no-cpu --output "$tmp/large.md" \
	2>>"$tmp/log"
{
	echo "# render_bench on $(hostname), $(date -u +%Y-%m-%dT%H:%MZ)"
	echo
	nvidia-smi --query-gpu=name,driver_version --format=csv,noheader 2>/dev/null |
		sed 's/^/GPU: /' || true
	echo
	cat "$tmp/small.md"
	tail -n +5 "$tmp/large.md"
} >"$output"
cat "$output"
echo "gpu_bench: table written to $output" >&2
