#!/usr/bin/env bash
# The mutants issue 32 names, and each term of (46) and (69) dropped or doubled, applied one at
# a time by hand (cargo-mutants does not generate most of them): each is applied, the test
# targets are run, the file is restored. Prints one markdown table row per mutant: the mutant,
# the tests that fail (none: it survived), the minutes it took.
#   scripts/mutants_listed.sh                 # every mutant, TESTS below
#   MUTANTS_TESTS="--test law_terms" scripts/mutants_listed.sh
#   MUTANTS_ONLY="(46)" scripts/mutants_listed.sh   # the mutants whose name contains it
set -uo pipefail
cd "$(dirname "$0")/.."
# It edits the law files in place and restores each with git checkout: run it on a copy
# (git worktree add), with no uncommitted change to them.
# The law tests that run in seconds (the unit tests, the control targets, the term-by-term
# ones); theory_closed_loop and section5 take minutes each and are left out.
TESTS=${MUTANTS_TESTS:-"--lib --test law_terms --test control_implicit --test control_cascade --test controller_objects --test control_certificate"}
ONLY=${MUTANTS_ONLY:-}
if ! git diff --quiet -- src; then
  echo "src/ has uncommitted changes: run on a clean copy" >&2
  exit 2
fi
echo "| mutant | file | failing tests ($TESTS) | minutes |"
echo "|---|---|---|---|"
run() { # NAME FILE OLD NEW
  [[ -n "$ONLY" && "$1" != *"$ONLY"* ]] && return
  python3 - "$2" "$3" "$4" <<'PY' || { echo "| $1 | $2 | NOT APPLIED (text not found) | |"; return; }
import sys
p,old,new=sys.argv[1:]
t=open(p).read()
if old not in t:
    sys.exit(1)
open(p,'w').write(t.replace(old,new,1))
PY
  local start=$SECONDS
  # shellcheck disable=SC2086
  out=$(cargo test $TESTS --no-fail-fast 2>&1)
  local built=$?
  fails=$(echo "$out" | grep -E "^test .* FAILED" | grep -v "^test result" | sed 's/^test //; s/ \.\.\. FAILED//' | sort -u | tr '\n' ' ')
  if echo "$out" | grep -q "^error\[E[0-9]*\]\|^error: could not compile"; then
    fails="UNVIABLE (does not build)"
  elif [[ -z "$fails" && $built -eq 0 ]]; then
    fails="**none: survived**"
  elif [[ -z "$fails" ]]; then
    fails="cargo test exited $built: $(echo "$out" | grep -m1 '^error')"
  fi
  printf '| %s | %s | %s | %.1f |\n' "$1" "${2#src/}" "$fails" "$(echo "($SECONDS - $start) / 60" | bc -l)"
  git checkout -q "$2"
}
# The mutants of issue 32, point 3.
run "(59) with K_p^T" src/control/certificate.rs \
  "let alpha = margin * max_eig2(&(kp * m_inv * kp.transpose())) / lambda_f;" \
  "let alpha = margin * max_eig2(&(kp.transpose() * m_inv * kp)) / lambda_f;"
run "the outer solve in a scalar metric" src/control/implicit.rs \
  "    let eig = SymmetricEigen::new(sym);" \
  "    let eig = SymmetricEigen::new(Matrix2::identity() * (sym.trace() / 2.0));"
run "K-hat_p negated in the estimate (cascade)" src/control/cascade.rs \
  "ImageVelocity::Model => Ok(camera_estimate(&x.ii.theta_hat) * self.ws.state.yd)," \
  "ImageVelocity::Model => Ok(-camera_estimate(&x.ii.theta_hat) * self.ws.state.yd),"
run "K-hat_p negated in the estimate (camera_estimate)" src/control/image_velocity.rs \
  "        return -inv;" "        return inv;"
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
II=src/control/ii_servo.rs
OUT_A="let a = x.theta_hat - t.psi_f.tr_mul(&(self.gamma_inv * t.e_cf));"
OUT_V="t.psi.mul(&a) - t.psi_f.mul(&t.psi_f.tr_mul(&(self.gamma_inv * t.e_c)))"
W="(m.y_c - m.ystar_c) * self.lambda_f - m.ystar_c_dot - m.y_c * self.lambda"
WF="x.e_cf() * self.lambda_f - self.ystar_cf_dot(x, m) - x.y_cf * self.lambda"
# (46): v_r = Psi (theta-hat - Psi_f^T G e_cf) - Psi_f Psi_f^T G e_c, w = lambda_f e_c - dy*_c/dt - lambda y_c.
run "(46) without Psi theta-hat" $II "$OUT_A" "let a = -t.psi_f.tr_mul(&(self.gamma_inv * t.e_cf));"
run "(46) with 2 Psi theta-hat" $II "$OUT_A" "let a = x.theta_hat * 2.0 - t.psi_f.tr_mul(&(self.gamma_inv * t.e_cf));"
run "(46) without -Psi Psi_f^T G e_cf" $II "$OUT_A" "let a = x.theta_hat;"
run "(46) with 2 Psi Psi_f^T G e_cf" $II "$OUT_A" "let a = x.theta_hat - t.psi_f.tr_mul(&(self.gamma_inv * t.e_cf)) * 2.0;"
run "(46) without -Psi_f Psi_f^T G e_c" $II "$OUT_V" "t.psi.mul(&a)"
run "(46) with 2 Psi_f Psi_f^T G e_c" $II "$OUT_V" "t.psi.mul(&a) - t.psi_f.mul(&t.psi_f.tr_mul(&(self.gamma_inv * t.e_c))) * 2.0"
run "(46) w without lambda_f e_c" $II "$W" "-m.ystar_c_dot - m.y_c * self.lambda"
run "(46) w with 2 lambda_f e_c" $II "$W" "(m.y_c - m.ystar_c) * (2.0 * self.lambda_f) - m.ystar_c_dot - m.y_c * self.lambda"
run "(46) w without -dy*_c/dt" $II "$W" "(m.y_c - m.ystar_c) * self.lambda_f - m.y_c * self.lambda"
run "(46) w with -2 dy*_c/dt" $II "$W" "(m.y_c - m.ystar_c) * self.lambda_f - m.ystar_c_dot * 2.0 - m.y_c * self.lambda"
run "(46) w without -lambda y_c" $II "$W" "(m.y_c - m.ystar_c) * self.lambda_f - m.ystar_c_dot"
run "(46) w with -2 lambda y_c" $II "$W" "(m.y_c - m.ystar_c) * self.lambda_f - m.ystar_c_dot - m.y_c * (2.0 * self.lambda)"
run "(41) w_f without -lambda y_cf" $II "$WF" "x.e_cf() * self.lambda_f - self.ystar_cf_dot(x, m)"
SM=src/control/sliding_mode.rs
F69="f_hat - self.switching(s) * rho - self.k_d.component_mul(s)"
run "(69) without F-hat" $SM "$F69" "-self.switching(s) * rho - self.k_d.component_mul(s) + f_hat * 0.0"
run "(69) with 2 F-hat" $SM "$F69" "f_hat * 2.0 - self.switching(s) * rho - self.k_d.component_mul(s)"
run "(69) without -rho sigma(s)" $SM "$F69" "f_hat - self.switching(s) * (0.0 * rho) - self.k_d.component_mul(s)"
run "(69) with -2 rho sigma(s)" $SM "$F69" "f_hat - self.switching(s) * (2.0 * rho) - self.k_d.component_mul(s)"
run "(69) without -K_D s" $SM "$F69" "f_hat - self.switching(s) * rho - self.k_d.component_mul(s) * 0.0"
run "(69) with -2 K_D s" $SM "$F69" "f_hat - self.switching(s) * rho - self.k_d.component_mul(s) * 2.0"
run "(69) layer without epsilon" $SM "Smoothing::BoundaryLayer => s / (s.norm() + self.epsilon)," "Smoothing::BoundaryLayer => s / (s.norm() + 0.0 * self.epsilon),"
run "(69) layer with 2 epsilon" $SM "Smoothing::BoundaryLayer => s / (s.norm() + self.epsilon)," "Smoothing::BoundaryLayer => s / (s.norm() + 2.0 * self.epsilon),"
