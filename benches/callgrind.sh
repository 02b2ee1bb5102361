#!/usr/bin/env bash
# Instructions per call of each `iivs bench` operation, counted by callgrind: repeatable on a
# shared, noisy machine, where timings are not. Used to judge each optimisation.
#
#   benches/callgrind.sh ROBOT_URDF [--link NAME]
#   benches/callgrind.sh --pinocchio ROBOT_URDF [--link NAME]
#
# Needs valgrind; runs the release binary in $CARGO_TARGET_DIR (default target/). Only the
# timing loop (the CLI's timing::time_op) is counted; with --reps 1 it makes 2 x iters calls
# (warm-up and one repetition).
#
# --pinocchio counts Pinocchio's operations instead, on the same states: bench.cpp compiled with
# -march=x86-64-v3 (AVX2 and FMA; valgrind does not run AVX-512 code) by
# benches/pinocchio/compile.sh, each operation called 400 times in `counted_calls`, the only
# function counted. Needs what benches/pinocchio/run.sh needs (PYTHON with pin, cmeel-eigen; g++).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ops="fk rnea crba nle gravity coriolis aba frame_jacobian jacobian_dot"
out="$(mktemp /tmp/iivs-callgrind.XXXXXX)"
trap 'rm -f "$out"' EXIT
total() { callgrind_annotate "$out" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}'; }
line=""
if [[ "${1:-}" == "--pinocchio" ]]; then
  shift
  urdf="$1"; shift
  robot="$(basename "$urdf" .urdf)"
  build="$repo/benches/pinocchio/build"
  exe="$build/bench-x86-64-v3"
  calls=400
  mkdir -p "$build"
  (cd "$repo" && "${PYTHON:-python3}" benches/pinocchio/export_model.py "$urdf" "$@" \
    --model-out "$build/model_$robot.txt" --states-out "benches/pinocchio/states_$robot.csv" >/dev/null)
  "$repo/benches/pinocchio/compile.sh" x86-64-v3 "$exe"
  for op in $ops; do
    valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect='*counted_calls*' \
      "$exe" "$build/model_$robot.txt" "$repo/benches/pinocchio/states_$robot.csv" \
      --count "$op" --calls "$calls" >/dev/null 2>&1
    line="$line $op=$(($(total) / calls))"
  done
  echo "${line# }"
  exit 0
fi
exe="${CARGO_TARGET_DIR:-$repo/target}/release/iivs"
urdf="$1"; shift
iters=200
for op in $ops; do
  valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect='*timing::time_op' \
    "$exe" bench "$urdf" --iters "$iters" --reps 1 --only "$op" "$@" >/dev/null 2>&1
  line="$line $op=$(($(total) / (2 * iters)))"
done
echo "${line# }"
