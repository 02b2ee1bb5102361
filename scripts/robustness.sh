#!/usr/bin/env bash
# Reproduces docs/robustness.md: the sweeps of issue 14, each into docs/robustness/<name>/
# (sweep.csv, sweep.json, sweep.png), then the tables (scripts/robustness_tables.py).
# Usage: scripts/robustness.sh [IIVS_BINARY]   (default: builds target/release/iivs)
set -euo pipefail
cd "$(dirname "$0")/.."
IIVS=${1:-}
if [[ -z "$IIVS" ]]; then
    cargo build --release --quiet
    IIVS=${CARGO_TARGET_DIR:-target}/release/iivs
fi
OUT=docs/robustness
mkdir -p "$OUT"
sweep() { local name=$1; shift; "$IIVS" sweep "$@" --out "$OUT/$name" | sed "s|^|[$name] |"; }

# 1. Camera rotation and scale, each controller (condition (15) not enforced on the cascade, so
#    it runs where the theory gives no guarantee).
for form in cascade calibrated fixed kinematic_pd ibvs; do
    sweep "camera_$form" --vary camera.phi=-1.5:1.5:13 --vary 'camera.h=[0.2,0.5,1.0,2.0]' \
        --set sim.duration=40 --set "servo.form=\"$form\"" --set servo.allow_condition15_failure=true
done

# 2. Trajectory speed: the paper's w_r of (67)-(68), cascade against the kinematic-only law on
#    the torque-driven two-link arm; the same with the Zebra Zero cascade's ellipse rate.
sweep speed_two_link --vary 'reference.w_r=[0.1,0.2,0.5,1.0,2.0,5.0]' \
    --vary 'servo.form=["cascade","kinematic_pd"]' --set sim.duration=40
sweep speed_zebra_zero scenarios/zebra_zero_cascade.toml --vary 'reference.omega=[0.1,0.2,0.5,1.0,2.0,5.0]' \
    --vary 'servo.form=["cascade","kinematic_pd"]' --set sim.duration=30

# 3. Plant mass error against the M-bar of rho (70), on the calibrated cascade (theta = theta^*:
#    what is left of the error is the robust loop's, not the adaptation's).
sweep mass --vary 'robot.plant_mass_scale=[0.25,1.0,4.0,16.0,64.0]' \
    --vary 'robust.rho.m_bar=[0.1,1.0,20.0,100.0]' --set sim.duration=40 --set 'servo.form="calibrated"' 

# 4. What adaptation buys, 200 s: adaptive, fixed at theta-hat(0), calibrated, at three Gammas.
sweep adaptation --vary 'servo.form=["cascade","fixed","calibrated"]' \
    --vary 'servo.gamma=[[8e-4,1e-3],[8e-3,1e-2],[8e-2,1e-1]]'

# 5. The approach phase on the Zebra Zero: the start moved off the curve by d (image units,
#    towards the arm's base), with and without servo.desired_start = "measured".
starts=$(python3 -c "print('[' + ','.join('[%.4f,%.4f]' % (0.4458 - d * 0.7071, 0.5398 - d * 0.7071) for d in [0.0, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.16]) + ']')")
sweep approach scenarios/zebra_zero_cascade.toml --vary "robot.start_point=$starts" \
    --vary 'servo.desired_start=["reference","measured"]' --vary 'servo.form=["cascade","kinematic_pd"]' \
    --set sim.duration=30

python3 scripts/robustness_tables.py "$OUT" > "$OUT/tables.md"
echo "wrote $OUT/tables.md"
