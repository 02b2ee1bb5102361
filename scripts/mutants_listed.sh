#!/usr/bin/env bash
# The mutants issue 32 names, applied one at a time by hand (cargo-mutants does not generate
# them): each is applied, tests/control_implicit.rs is run, the file is restored.
#   scripts/mutants_listed.sh
set -uo pipefail
cd "$(dirname "$0")/.."
# It edits the law files in place and restores each with git checkout: run it on a copy
# (git worktree add), with no uncommitted change to them.
run() { # NAME FILE PYTHON-OLD PYTHON-NEW
  python3 - "$2" "$3" "$4" <<'PY'
import sys
p,old,new=sys.argv[1:]
t=open(p).read()
assert old in t, (p, old)
open(p,'w').write(t.replace(old,new,1))
PY
  out=$(cargo test --test control_implicit 2>&1)
  res=$(echo "$out" | grep -E "^test result" | tail -1)
  fails=$(echo "$out" | grep -E "^test .* FAILED" | sed 's/test //; s/ ... FAILED//' | tr '\n' ' ')
  echo "$1: $res; failing: $fails"
  git checkout -q "$2"
}
run "zero model image velocity" src/control/cascade.rs \
  "ImageVelocity::Model => Ok(camera_estimate(&x.ii.theta_hat) * self.ws.state.yd)," \
  "ImageVelocity::Model => Ok(Vector2::zeros() * self.ws.state.yd.x),"
run "transposed K-hat_p" src/control/cascade.rs \
  "ImageVelocity::Model => Ok(camera_estimate(&x.ii.theta_hat) * self.ws.state.yd)," \
  "ImageVelocity::Model => Ok(camera_estimate(&x.ii.theta_hat).transpose() * self.ws.state.yd),"
run "scalar implicit metric" src/control/implicit.rs \
  "    let a = (h_e + Matrix2::from_diagonal(k_d) * period) / period;" \
  "    let a = Matrix2::identity() * ((h_e + Matrix2::from_diagonal(k_d) * period) / period).trace() / 2.0;"
run "force with A for H-hat/T" src/control/implicit.rs \
  "        force: h_e * (s_next - s) / period," \
  "        force: a * (s_next - s),"
run "rho doubled in the implicit solve" src/control/implicit.rs \
  "implicit_switching(&a, &sigma, rho).ok_or(ImplicitFailure::IndefiniteMetric)?;" \
  "implicit_switching(&a, &sigma, 2.0 * rho).ok_or(ImplicitFailure::IndefiniteMetric)?;"
