#!/usr/bin/env bash
# Two iivs binaries on the same runs, alternating (A B A B ...), wall time of each whole process
# from outside: the "no slower" comparison of a redesign (issue 30). Per case: the median wall
# time of each side and the median of the pair-by-pair ratios A/B (pairing keeps the ratio
# meaningful while a shared machine's speed drifts). With --callgrind, each case's instruction
# count instead (one run per side; needs valgrind; repeatable where timings are not).
#
#   benches/runs.sh [--rounds N] [--callgrind] [--cases "s5 s5s s6 sweep"] NEW_IIVS OLD_IIVS
#
# Cases (run from the repository root, no figures; the run folders in a temporary folder under
# $RUNS_TMP, default /dev/shm where it exists: on a disk the outputs' fsync, whose time follows
# what else the machine writes, moved a 0.07 s run by up to 0.09 s):
#   s5     Section V, 200 s, continuous (the embedded default scenario)
#   s5s    Section V sampled at 1 ms with the implicit law
#   s6     Section VI (scenarios/zebra_zero_section6.toml)
#   zc     the Zebra Zero cascade (scenarios/zebra_zero_cascade.toml)
#   sweep  a 100-run sweep of the camera angle and height, 20 s each, all cores
set -euo pipefail
rounds=7 callgrind=0 cases="s5 s5s s6 sweep"
while [[ $# -gt 2 ]]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --callgrind) callgrind=1; shift ;;
    --cases) cases="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
[[ $# -eq 2 ]] || { sed -n 2,16p "$0"; exit 2; }
new="$(realpath "$1")" old="$(realpath "$2")"
cd "$(dirname "${BASH_SOURCE[0]}")/.."
base="${RUNS_TMP:-$([[ -d /dev/shm ]] && echo /dev/shm || echo /tmp)}"
tmp="$(mktemp -d "$base/iivs-runs.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT

args() {
  case "$1" in
    s5) echo "simulate --no-figures" ;;
    s5s) echo "simulate --set sim.mode=\"sampled\" --set robust.smoothing=\"implicit\" --set sim.control_period=1e-3 --no-figures" ;;
    s6) echo "simulate scenarios/zebra_zero_section6.toml --no-figures" ;;
    zc) echo "simulate scenarios/zebra_zero_cascade.toml --no-figures" ;;
    sweep) echo "sweep --vary camera.phi=uniform(-1.5,1.5) --vary camera.h=uniform(0.2,2.0) --samples 100 --seed 3 --set sim.duration=20 --no-figure" ;;
    sweep1) echo "sweep --vary camera.phi=uniform(-1.5,1.5) --vary camera.h=uniform(0.2,2.0) --samples 100 --seed 3 --set sim.duration=20 --no-figure --threads 1" ;;
    *) echo "unknown case $1" >&2; exit 2 ;;
  esac
}

# One run of BIN on CASE; prints its wall seconds (or instructions with --callgrind).
run() {
  local bin="$1" case="$2" out="$tmp/out" t0 t1
  rm -rf "$out"
  read -r -a a <<<"$(args "$case")"
  if [[ $callgrind -eq 1 ]]; then
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$bin" "${a[@]}" --out "$out" >/dev/null 2>&1
    callgrind_annotate "$tmp/cg" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}'
    return
  fi
  t0=$(date +%s.%N)
  "$bin" "${a[@]}" --out "$out" >/dev/null 2>&1 || { echo "$bin $case failed" >&2; exit 1; }
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc -l
}

median() { sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2}'; }

printf '%-6s %12s %12s %8s   %s\n' case new old new/old "$([[ $callgrind -eq 1 ]] && echo instructions || echo "wall s, medians of $rounds pairs; ratio range")"
for c in $cases; do
  if [[ $callgrind -eq 1 ]]; then
    a=$(run "$new" "$c") b=$(run "$old" "$c")
    printf '%-6s %12s %12s %8.4f\n' "$c" "$a" "$b" "$(echo "$a / $b" | bc -l)"
    continue
  fi
  run "$new" "$c" >/dev/null; run "$old" "$c" >/dev/null   # warm-up (page cache)
  : >"$tmp/a"; : >"$tmp/b"; : >"$tmp/r"
  for _ in $(seq "$rounds"); do
    a=$(run "$new" "$c") b=$(run "$old" "$c")
    echo "$a" >>"$tmp/a"; echo "$b" >>"$tmp/b"; echo "$a / $b" | bc -l >>"$tmp/r"
  done
  printf '%-6s %12.4f %12.4f %8.3f   %.3f..%.3f\n' "$c" "$(median <"$tmp/a")" "$(median <"$tmp/b")" \
    "$(median <"$tmp/r")" "$(sort -g "$tmp/r" | head -1)" "$(sort -g "$tmp/r" | tail -1)"
done
