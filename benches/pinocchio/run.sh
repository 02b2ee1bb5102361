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

# The cmeel prefix holds the headers of pin, cmeel-eigen and cmeel-boost.
prefix="$("$PYTHON" -c 'import cmeel, os; print(os.path.join(os.path.dirname(os.path.dirname(cmeel.__file__)), "cmeel.prefix"))' 2>/dev/null || true)"
if [[ -z "$prefix" || ! -d "$prefix/include/pinocchio" ]]; then
  prefix="$("$PYTHON" -c 'import sysconfig, os; print(os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix"))')"
fi
for d in pinocchio eigen3/Eigen boost; do
  [[ -e "$prefix/include/$d" ]] || { echo "run.sh: $prefix/include/$d not found (pip install pin cmeel-eigen)" >&2; exit 1; }
done

# 1. model + states
cd "$repo"
"$PYTHON" "$here/export_model.py" "$urdf" "${link_args[@]}" \
  --model-out "$build/model_$robot.txt" --states-out "$here/states_$robot.csv"

# 2. compile (header-only; the defines are those Pinocchio's CMake config exports)
exe="$build/bench"
if [[ ! -x "$exe" || "$here/bench.cpp" -nt "$exe" ]]; then
  echo "run.sh: compiling bench.cpp" >&2
  "$CXX" -std=c++17 -O3 -march=native -DNDEBUG \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
    -isystem "$prefix/include" -isystem "$prefix/include/eigen3" \
    "$here/bench.cpp" -o "$exe.tmp"
  mv "$exe.tmp" "$exe"
fi

# 3. run (states path relative to the repository, as the Rust side names it)
"$exe" "$build/model_$robot.txt" "benches/pinocchio/states_$robot.csv" "${bench_args[@]}" \
  | tee "$build/result_$robot.json"
