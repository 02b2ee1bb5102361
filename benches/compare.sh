#!/usr/bin/env bash
# iivs beside Pinocchio: times every dynamics operation with both, on the same states, and
# prints both tables and the ratio iivs / Pinocchio per operation.
#
#   benches/compare.sh [--rounds R] [--native] [ROBOT ...]     (default: ur5 panda zebra_zero)
#
# ROBOT names robots/ROBOT.urdf. Each round runs Pinocchio's timing program and then
# `iivs bench` on the same states file (benches/pinocchio/states_ROBOT.csv); the tables give the
# median over the rounds of each side's median ns per call, so both sides see the same machine
# load (other builds on a shared machine make single runs noisy).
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
robots=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --native) native=1; shift ;;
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

results="$(mktemp -d /tmp/iivs-compare.XXXXXX)"
for robot in "${robots[@]}"; do
  urdf="robots/$robot.urdf"
  link="$(link_of "$robot")"
  link_args=()
  [[ -n "$link" ]] && link_args=(--link "$link")
  # Exports the model and states and compiles the C++ program (once); its own run is a warm-up.
  "$here/pinocchio/run.sh" "$urdf" "${link_args[@]}" --reps 3 --min-ms 5 >/dev/null
  for ((r = 1; r <= rounds; r++)); do
    "$here/pinocchio/build/bench" "$here/pinocchio/build/model_$robot.txt" \
      "benches/pinocchio/states_$robot.csv" >"$results/pin_${robot}_$r.json"
    "$iivs" bench "$urdf" "${link_args[@]}" --states "benches/pinocchio/states_$robot.csv" \
      >"$results/iivs_${robot}_$r.json" 2>>"$results/iivs_stderr.txt"
  done
done

python3 - "$results" "$rounds" "${robots[@]}" <<'PY'
import json, os, statistics, sys
results, rounds, robots = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
ops = ["fk", "rnea", "crba", "nle", "gravity", "coriolis", "aba", "frame_jacobian", "jacobian_dot"]
def median(side, robot):
    runs = [json.load(open(os.path.join(results, f"{side}_{robot}_{r}.json")))["ns_per_call"]
            for r in range(1, rounds + 1)]
    return {op: statistics.median(run[op] for run in runs) for op in ops}
cpu = json.load(open(os.path.join(results, f"iivs_{robots[0]}_1.json"))).get("cpu", {})
print(f"CPU: {cpu.get('model', 'unknown')}; SIMD flags: {' '.join(cpu.get('simd', []))}; "
      f"iivs built for: {' '.join(cpu.get('compiled_for', []))}")
print(f"ns per call, median of {rounds} rounds (each the median of its repetitions)\n")
print("| robot | side | " + " | ".join(ops) + " |")
print("|---|---|" + "---:|" * len(ops))
for robot in robots:
    ours, pin = median("iivs", robot), median("pin", robot)
    print(f"| {robot} | iivs | " + " | ".join(f"{ours[o]:.0f}" for o in ops) + " |")
    print(f"| {robot} | Pinocchio | " + " | ".join(f"{pin[o]:.0f}" for o in ops) + " |")
    print(f"| {robot} | ratio | " + " | ".join(f"**{ours[o] / pin[o]:.2f}**" for o in ops) + " |")
PY
rm -rf "$results"
