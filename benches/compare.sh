#!/usr/bin/env bash
# iivs beside Pinocchio: times every dynamics operation with both, on the same states, and
# prints both tables and the ratio iivs / Pinocchio per operation.
#
#   benches/compare.sh [--rounds R] [--native] [--ops OP,OP,...] [ROBOT ...]
#                                                     (default: ur5 panda zebra_zero, all nine ops)
#
# ROBOT names robots/ROBOT.urdf. Each round times every operation of every robot with
# Pinocchio's timing program and then with `iivs bench`, operation by operation (`--only OP`), on
# the same states file (benches/pinocchio/states_ROBOT.csv): the two timings of a pair are
# seconds apart and see the same machine load. The table gives each side's median over the
# rounds and the median (and range) of the paired ratios iivs / Pinocchio.
#
# iivs is built with the plain release profile (in $CARGO_TARGET_DIR, default target/): what
# `cargo build --release` gives every user (see benches/README.md for why not target-cpu=native;
# Pinocchio keeps its -march=native). --native builds with RUSTFLAGS="-C target-cpu=native"
# instead, in its own target directory ($IIVS_NATIVE_TARGET_DIR, default target/native) so that
# the flag does not rebuild anybody's usual target.
#
# Needs what benches/pinocchio/run.sh needs (python3 with pin and cmeel-eigen, g++).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"
rounds=5
native=0
ops_arg="fk,rnea,crba,nle,gravity,coriolis,aba,frame_jacobian,jacobian_dot"
robots=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --native) native=1; shift ;;
    --ops) ops_arg="$2"; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) robots+=("$1"); shift ;;
  esac
done
[[ ${#robots[@]} -gt 0 ]] || robots=(ur5 panda zebra_zero)

link_of() {
  case "$1" in
    ur5) echo tool0 ;;
    panda) echo panda_hand ;;
    zebra_zero) echo tool ;;
    two_link_planar) echo ee ;;
    double_pendulum) echo link2 ;;
    *) echo "" ;;
  esac
}

cd "$repo"
if [[ $native == 1 ]]; then
  target="${IIVS_NATIVE_TARGET_DIR:-$repo/target/native}"
  RUSTFLAGS="-C target-cpu=native" CARGO_TARGET_DIR="$target" cargo build --release --quiet
else
  target="${CARGO_TARGET_DIR:-$repo/target}"
  cargo build --release --quiet
fi
iivs="$target/release/iivs"

ops="${ops_arg//,/ }"
results="$(mktemp -d /tmp/iivs-compare.XXXXXX)"
for robot in "${robots[@]}"; do
  urdf="robots/$robot.urdf"
  link="$(link_of "$robot")"
  link_args=()
  [[ -n "$link" ]] && link_args=(--link "$link")
  # Exports the model and states and compiles the C++ program (once); its own run is a warm-up.
  "$here/pinocchio/run.sh" "$urdf" "${link_args[@]}" --reps 3 --min-ms 5 >/dev/null
done
# Round by round, robot by robot, operation by operation: Pinocchio, then iivs, on the same op,
# seconds apart, so that the pair sees the same machine (on a shared VM the speed drifts by tens
# of per cent from minute to minute).
for ((r = 1; r <= rounds; r++)); do
  for robot in "${robots[@]}"; do
    urdf="robots/$robot.urdf"
    link="$(link_of "$robot")"
    link_args=()
    [[ -n "$link" ]] && link_args=(--link "$link")
    for op in $ops; do
      "$here/pinocchio/build/bench" "$here/pinocchio/build/model_$robot.txt" \
        "benches/pinocchio/states_$robot.csv" --only "$op" >"$results/pin_${robot}_${r}_$op.json"
      "$iivs" bench "$urdf" "${link_args[@]}" --states "benches/pinocchio/states_$robot.csv" \
        --only "$op" >"$results/iivs_${robot}_${r}_$op.json" 2>>"$results/iivs_stderr.txt"
    done
  done
done

python3 - "$results" "$rounds" "$ops_arg" "${robots[@]}" <<'PY'
import json, os, statistics, sys
results, rounds, ops, robots = sys.argv[1], int(sys.argv[2]), sys.argv[3].split(","), sys.argv[4:]
def ns(side, robot, r, op, key):
    return json.load(open(os.path.join(results, f"{side}_{robot}_{r}_{op}.json")))[key][op]
def table(robot):
    rows = {}
    for op in ops:
        rs = range(1, rounds + 1)
        ours = [ns("iivs", robot, r, op, "ns_per_call") for r in rs]
        pin = [ns("pin", robot, r, op, "ns_per_call") for r in rs]
        ratios = [a / b for a, b in zip(ours, pin)]
        best_ours = min(ns("iivs", robot, r, op, "ns_per_call_min") for r in rs)
        best_pin = min(ns("pin", robot, r, op, "ns_per_call_min") for r in rs)
        rows[op] = (statistics.median(ours), statistics.median(pin), statistics.median(ratios),
                    min(ratios), max(ratios), best_ours, best_pin)
    return rows
cpu = json.load(open(os.path.join(results, f"iivs_{robots[0]}_1_{ops[0]}.json"))).get("cpu", {})
print(f"CPU: {cpu.get('model', 'unknown')}; SIMD flags: {' '.join(cpu.get('simd', []))}; "
      f"iivs built for: {' '.join(cpu.get('compiled_for', []))}")
print(f"ns per call, median of {rounds} rounds (each the median of its repetitions); ratio = the "
      f"median of the {rounds} paired ratios iivs / Pinocchio (the two sides timed back to back), "
      f"range = their smallest and largest; fastest = each side's fastest repetition over all "
      f"rounds, and their ratio (interference only slows a repetition down)\n")
print("| robot | side | " + " | ".join(ops) + " |")
print("|---|---|" + "---:|" * len(ops))
for robot in robots:
    t = table(robot)
    print(f"| {robot} | iivs | " + " | ".join(f"{t[o][0]:.0f}" for o in ops) + " |")
    print(f"| {robot} | Pinocchio | " + " | ".join(f"{t[o][1]:.0f}" for o in ops) + " |")
    print(f"| {robot} | ratio | " + " | ".join(f"**{t[o][2]:.2f}**" for o in ops) + " |")
    print(f"| {robot} | range | " + " | ".join(f"{t[o][3]:.2f}-{t[o][4]:.2f}" for o in ops) + " |")
    print(f"| {robot} | fastest iivs | " + " | ".join(f"{t[o][5]:.0f}" for o in ops) + " |")
    print(f"| {robot} | fastest Pinocchio | " + " | ".join(f"{t[o][6]:.0f}" for o in ops) + " |")
    print(f"| {robot} | fastest ratio | " + " | ".join(f"**{t[o][5] / t[o][6]:.2f}**" for o in ops) + " |")
PY
rm -rf "$results"
