#!/usr/bin/env bash
# Instructions per call of each `iivs bench` operation, counted by callgrind: repeatable on a
# shared, noisy machine, where timings are not. Used to judge each optimisation.
#
#   benches/callgrind.sh ROBOT_URDF [--link NAME]
#
# Needs valgrind; runs the release binary in $CARGO_TARGET_DIR (default target/). Only the
# timing loop (iivs::bench::time_op) is counted; with --reps 1 it makes 2 x iters calls
# (warm-up and one repetition).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
exe="${CARGO_TARGET_DIR:-$repo/target}/release/iivs"
urdf="$1"; shift
iters=200
out="$(mktemp /tmp/iivs-callgrind.XXXXXX)"
line=""
for op in fk rnea crba nle gravity coriolis aba frame_jacobian jacobian_dot; do
  valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect='*bench::time_op' \
    "$exe" bench "$urdf" --iters "$iters" --reps 1 --only "$op" "$@" >/dev/null 2>&1
  ir="$(callgrind_annotate "$out" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}')"
  line="$line $op=$((ir / (2 * iters)))"
done
rm -f "$out"
echo "${line# }"
