#!/usr/bin/env bash
# Compile bench.cpp header-only against the pin / cmeel-eigen wheels' headers.
#
#   benches/pinocchio/compile.sh MARCH OUT
#
# MARCH is g++'s -march (run.sh: native; callgrind.sh --pinocchio: x86-64-v3, AVX2 and FMA,
# since valgrind does not run AVX-512 code). Recompiles only when OUT is missing or older than
# bench.cpp. The defines are those Pinocchio's CMake config exports. Environment: PYTHON, CXX.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PYTHON="${PYTHON:-python3}"
CXX="${CXX:-g++}"
march="$1"
exe="$2"
if [[ -x "$exe" && ! "$here/bench.cpp" -nt "$exe" ]]; then
  exit 0
fi
# The cmeel prefix holds the headers of pin, cmeel-eigen and cmeel-boost.
prefix="$("$PYTHON" -c 'import cmeel, os; print(os.path.join(os.path.dirname(os.path.dirname(cmeel.__file__)), "cmeel.prefix"))' 2>/dev/null || true)"
if [[ -z "$prefix" || ! -d "$prefix/include/pinocchio" ]]; then
  prefix="$("$PYTHON" -c 'import sysconfig, os; print(os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix"))')"
fi
for d in pinocchio eigen3/Eigen boost; do
  [[ -e "$prefix/include/$d" ]] || { echo "compile.sh: $prefix/include/$d not found (pip install pin cmeel-eigen)" >&2; exit 1; }
done
echo "compile.sh: compiling bench.cpp with -march=$march (about four minutes)" >&2
mkdir -p "$(dirname "$exe")"
"$CXX" -std=c++17 -O3 -march="$march" -DNDEBUG \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  -isystem "$prefix/include" -isystem "$prefix/include/eigen3" \
  "$here/bench.cpp" -o "$exe.tmp"
mv "$exe.tmp" "$exe"
