#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# Checks that two builds of timeslice give the same bytes: for a fixed set
# of pairs, each preset's fields both ways and validity mask (timeslice
# field), and the middle image rendered from them by the CPU and the GL
# renderer (timeslice interpolate). A refactor that claims to change
# nothing runs this with the build before and the build after.
#
# Usage: scripts/compare_builds.sh OLD_TIMESLICE NEW_TIMESLICE [DATA]
#   DATA: the evaluation footage (default $TIMESLICE_DATA or ../shared/data);
#         without it only opencv-doc's RubberWhale pair is compared.
# Exit status: 0 when every output is byte-identical, 1 when one differs
# (each difference is listed), 2 on bad usage or a failed command.
set -euo pipefail

if (($# < 2)); then
	sed -n '5,15p' "$0" >&2
	exit 2
fi
old=$1
new=$2
root=$(cd "$(dirname "$0")/.." && pwd)
data=${3:-${TIMESLICE_DATA:-$root/../shared/data}}
for bin in "$old" "$new"; do
	if [[ ! -x "$bin" ]]; then
		echo "compare_builds: $bin is not an executable" >&2
		exit 2
	fi
done

pairs=()
doc=/usr/share/doc/opencv-doc/examples/data
if [[ -f $doc/rubberwhale1.png ]]; then
	pairs+=("$doc/rubberwhale1.png $doc/rubberwhale2.png")
fi
# One pair per kind of footage: small and large motion, low resolution, a
# wide baseline.
for p in middlebury-other/Urban2/frame10.png:frame11.png \
	davis-triplets/bike-trial/frame10.png:frame11.png \
	ucf101-triplets/1/frame0.png:frame2.png \
	middlebury2006-7views/view2.png:view4.png; do
	a=$data/${p%%:*}
	b=$(dirname "$a")/${p##*:}
	if [[ -f $a && -f $b ]]; then
		pairs+=("$a $b")
	fi
done
if ((${#pairs[@]} == 0)); then
	echo "compare_builds: no pair found (install opencv-doc, or give DATA)" >&2
	exit 2
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
status=0
n=0
for pair in "${pairs[@]}"; do
	read -r a b <<<"$pair"
	n=$((n + 1))
	for preset in perceptual hybrid flow; do
		for side in old new; do
			bin=$old
			[[ $side == new ]] && bin=$new
			out=$work/$side/$n-$preset
			mkdir -p "$out"
			if ! "$bin" field "$a" "$b" -o "$out/ab.flo" --backward "$out/ba.flo" \
				--mask "$out/valid.png" --preset "$preset" -q; then
				echo "compare_builds: $bin field failed on $a $b ($preset)" >&2
				exit 2
			fi
			for renderer in cpu gl; do
				if ! "$bin" interpolate "$a" "$b" --t 0.5 -o "$out/mid-$renderer.png" \
					--preset "$preset" --renderer "$renderer" >/dev/null 2>&1; then
					echo "compare_builds: $bin interpolate failed on $a $b ($preset, $renderer)" >&2
					exit 2
				fi
			done
		done
		for f in ab.flo ba.flo valid.png mid-cpu.png mid-gl.png; do
			if ! cmp -s "$work/old/$n-$preset/$f" "$work/new/$n-$preset/$f"; then
				echo "differs: $preset $f for $a $b"
				status=1
			fi
		done
	done
	echo "compare_builds: pair $n of ${#pairs[@]} ($(basename "$(dirname "$a")")/$(basename "$a")) compared" >&2
done
if ((status == 0)); then
	echo "compare_builds: all ${#pairs[@]} pairs x 3 presets identical (fields both ways, masks, CPU and GL renders)"
fi
exit $status
