#!/usr/bin/env bash
# Time Pinocchio's C++ dynamics on a URDF.
#
#   benches/pinocchio/run.sh ROBOT_URDF [--link NAME] [--reps N] [--min-ms T]
#
# 1. export_model.py (Python Pinocchio) writes the model description to
#    benches/pinocchio/build/model_<robot>.txt and the 1000 states to
#    benches/pinocchio/states_<robot>.csv (seed 7; the Rust benchmarks read the
#    same file);
# 2. bench.cpp is compiled (once, cached in build/) with g++ -O3 -march=native
#    -DNDEBUG against the headers of the pin, cmeel-eigen and cmeel-boost wheels,
#    header-only: no Pinocchio library is linked;
# 3. the program checks the rebuilt model against Python Pinocchio, times the
#    algorithms and prints one line of JSON, also saved to
#    build/result_<robot>.json.
#
# Environment: PYTHON (default python3), CXX (default g++).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
PYTHON="${PYTHON:-python3}"
CXX="${CXX:-g++}"

if [[ $# -lt 1 ]]; then
  sed -n '2,4p' "$0" >&2
  exit 2
fi
urdf="$1"
shift
link_args=()
bench_args=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --link) link_args=(--link "$2"); shift 2 ;;
    --reps|--min-ms) bench_args+=("$1" "$2"); shift 2 ;;
    *) echo "run.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done

robot="$(basename "$urdf" .urdf)"
build="$here/build"
mkdir -p "$build"

# 1. model + states
cd "$repo"
"$PYTHON" "$here/export_model.py" "$urdf" "${link_args[@]}" \
  --model-out "$build/model_$robot.txt" --states-out "$here/states_$robot.csv"

# 2. compile (once; see compile.sh)
exe="$build/bench"
PYTHON="$PYTHON" CXX="$CXX" "$here/compile.sh" native "$exe"

# 3. run (states path relative to the repository, as the Rust side names it)
"$exe" "$build/model_$robot.txt" "benches/pinocchio/states_$robot.csv" "${bench_args[@]}" \
  | tee "$build/result_$robot.json"
