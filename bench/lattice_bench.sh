#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# The lattice of a take, end to end, through the timeslice command line,
# printing a table (markdown) to stdout:
#
#   bench/lattice_bench.sh [BUILD_DIR]        (default: build)
#
#  1. records rigs/virtual-8cam-flash.yaml (8 unsynchronized cameras at
#     25 fps, start offsets 0-40 ms, a flash at 400 ms) for 1 s, aligns it by
#     the flash (--method visual) and compares the offsets with the ones the
#     virtual cameras were given (their timestamps);
#  2. records FRAMES frames per camera (default 12) of the same rig;
#  3. estimates the solve (--dry-run, a rate measured on one pair), then
#     solves the whole lattice with --jobs 1 and, on a copy, --jobs 2:
#     pairs per second, and the estimate against the real time;
#  4. holds out every interior camera (lattice eval, HELD frames each):
#     the lattice's view against blending the same images and the nearest
#     recorded frame;
#  5. with the temple ring (TIMESLICE_DATA, default ../shared/data): imports
#     its 47 views as stills placed by their angles and holds out each
#     interior view of its 31 views at latitude -82 degrees (one instant: a
#     1-D lattice along the longitude).
# Environment: FRAMES, HELD, PRESET (default hybrid), TIMESLICE_DATA,
# SKIP_RING=1 to leave out step 5.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
ts="$build/app/timeslice"
frames=${FRAMES:-12}
held=${HELD:-3}
preset=${PRESET:-hybrid}
data=${TIMESLICE_DATA:-$root/../shared/data}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

json() { python3 -c "import json,sys; d=json.load(open('$1')); print($2)"; }
now() { date +%s.%N; }

# One second (the flash is at 400 ms) for the alignment, FRAMES frames for
# the lattice.
"$ts" record "$root/rigs/virtual-8cam-flash.yaml" --duration 60 --max-frames 25 \
	--out "$work" --take flash >/dev/null 2>&1
"$ts" lattice info "$work/flash" --json >"$work/info.json"
"$ts" align "$work/flash" --method visual --json >"$work/align.json" 2>/dev/null
"$ts" record "$root/rigs/virtual-8cam-flash.yaml" --duration 60 --max-frames "$frames" \
	--out "$work" --take t1 >/dev/null 2>&1
take="$work/t1"
pairs=$("$ts" lattice info "$take" --json | python3 -c "import json,sys; print(json.load(sys.stdin)['pairs'])")

echo "## Lattice of rigs/virtual-8cam-flash.yaml ($frames frames per camera, $pairs pairs, preset $preset)"
echo
echo "| camera | true offset ms (timestamps) | visual offset ms | error ms | confidence |"
echo "|---|---|---|---|---|"
python3 - "$work/info.json" "$work/align.json" <<'PY'
import json, sys
info = json.load(open(sys.argv[1])); align = json.load(open(sys.argv[2]))
truth = {c['id']: c['offset_ms'] for c in info['cameras']}
worst = 0
for c in align['cameras']:
    err = c['offset_ms'] - truth[c['id']]
    worst = max(worst, abs(err))
    print(f"| {c['id']} | {truth[c['id']]:.2f} | {c['offset_ms']:.2f} | {err:+.2f} | {c['confidence']:.2f} |")
print(f"\nLargest error: {worst:.2f} ms (a frame is 40 ms).\n")
PY
# The lattice below keeps the timestamps (the truth), so the solve times and
# the quality do not depend on the alignment's error.

cp -r "$take" "$work/t2"
"$ts" solve "$take" --preset "$preset" --dry-run --jobs 1 >"$work/dry1.txt"
"$ts" solve "$take" --preset "$preset" --dry-run --jobs 2 >"$work/dry2.txt"
est1=$(sed -n 's/^estimated: .* = \(.*\) with --jobs 1.*/\1/p' "$work/dry1.txt")
est2=$(sed -n 's/^estimated: .* = \(.*\) with --jobs 2.*/\1/p' "$work/dry2.txt")
t0=$(now)
"$ts" solve "$take" --preset "$preset" --jobs 1 -q --json >"$work/solve1.json"
t1=$(now)
"$ts" solve "$work/t2" --preset "$preset" --jobs 2 -q --json >"$work/solve2.json"
t2=$(now)
echo "| solve | pairs | wall s | pairs/s | dry-run estimate |"
echo "|---|---|---|---|---|"
python3 - "$t0" "$t1" "$t2" "$pairs" "$est1" "$est2" <<'PY'
import sys
t0, t1, t2, n = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
print(f"| --jobs 1 | {n} | {t1 - t0:.1f} | {n / (t1 - t0):.2f} | {sys.argv[5]} |")
print(f"| --jobs 2 | {n} | {t2 - t1:.1f} | {n / (t2 - t1):.2f} | {sys.argv[6]} |")
print(f"\n--jobs 2 against --jobs 1: {(t1 - t0) / (t2 - t1):.2f}x the pairs per second.\n")
PY

"$ts" lattice eval "$take" --preset "$preset" --frames "$held" --jobs 2 --json -q >"$work/eval.json"
echo "| held-out views | views | lattice dB | blend dB | nearest frame dB |"
echo "|---|---|---|---|---|"
echo "| virtual 8-camera take | $(json "$work/eval.json" "len(d['views'])") | $(json "$work/eval.json" "'%.2f' % d['mean_lattice_db']") | $(json "$work/eval.json" "'%.2f' % d['mean_blend_db']") | $(json "$work/eval.json" "'%.2f' % d['mean_nearest_db']") |"

if [[ -z "${SKIP_RING:-}" && -f "$data/templering/templeR_ang.txt" ]]; then
	"$ts" import --stills "$data/templering/templeR%04d.png" --angles "$data/templering/templeR_ang.txt" \
		--out "$work/ring" >/dev/null 2>&1
	# The ring's views from the other hemisphere (latitude +82 degrees)
	# share longitudes with the others: a second ring, left out here.
	exclude=$(awk '$1 > 0 { sub(".png", "", $3); printf "--exclude %s ", $3 }' \
		"$data/templering/templeR_ang.txt")
	# shellcheck disable=SC2086
	"$ts" lattice eval "$work/ring" $exclude --preset "$preset" --frames 1 --jobs 2 --json -q \
		>"$work/ring.json"
	echo "| temple ring, import --stills, each interior view | $(json "$work/ring.json" "len(d['views'])") | $(json "$work/ring.json" "'%.2f' % d['mean_lattice_db']") | $(json "$work/ring.json" "'%.2f' % d['mean_blend_db']") | $(json "$work/ring.json" "'%.2f' % d['mean_nearest_db']") |"
fi
