#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# Installs every Debian 12 package that building, testing and the demo need,
# then configures and builds Timeslice into ./build (or $TS_BUILD_DIR).
# Usage: scripts/setup.sh [--no-build]
set -euo pipefail

packages=(
	cmake ninja-build pkg-config g++ clang-format clang
	libgtest-dev libgmock-dev libbenchmark-dev
	libopencv-dev libopencv-contrib-dev opencv-doc
	libopenimageio-dev openimageio-tools
	libcli11-dev libyaml-cpp-dev nlohmann-json3-dev libxxhash-dev
	sound-theme-freedesktop
	ffmpeg
	libegl-dev libgl-dev libgl1-mesa-dri
	libglfw3-dev xvfb xauth
	qt6-base-dev libqt6opengl6-dev
	libavcodec-dev libavfilter-dev libavformat-dev libavutil-dev libswscale-dev libswresample-dev
	libaravis-dev libusb-1.0-0-dev aravis-tools aravis-tools-cli libcamera-dev libv4l-dev
)

missing=()
for p in "${packages[@]}"; do
	dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
	echo "setup: installing ${missing[*]}" >&2
	sudo=""
	[[ $(id -u) -ne 0 ]] && sudo="sudo"
	$sudo apt-get update -qq
	DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

[[ "${1:-}" == "--no-build" ]] && exit 0

root=$(cd "$(dirname "$0")/.." && pwd)
build=${TS_BUILD_DIR:-$root/build}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build"
