#!/usr/bin/env bash
# Mutation testing of the law files (issue 32) with cargo-mutants (`cargo install cargo-mutants`).
# Each mutant rebuilds the crate and runs the control and theory tests only (the unit tests of
# the library, tests/control_*.rs, controller_objects, controller_frames, theory_closed_loop,
# section5, law_terms, the adaptive law's adaptive_law and adaptive_scenario, and the task
# model's planar_task and redundant_task for the bounds' derivation), not the
# whole suite. It is CPU-heavy (15-80 s per mutant on 2 cores, most of it the rebuild): run it
# on a copy (it mutates the tree it runs in with --in-place) and give it the files you want:
#
#   scripts/mutants.sh                              # every law file (hours)
#   scripts/mutants.sh src/control/implicit.rs      # one file
#   MUTANTS_ARGS='--re implicit_force' scripts/mutants.sh src/control/implicit.rs
#
# Results: mutants.out/{caught,missed,unviable,timeout}.txt and outcomes.json; the table of
# docs/mutation.md is from them. Return-value mutants that build a Vector2 or Matrix2 with
# the wrong arity (`Vector2::new()`, `from_iter([0.0])`, ...) never compile; they are excluded
# so that the run spends its time on the mutants that can; so are those of the bounds'
# `names` (the robot's and joints' labels, 168 string mutants).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$#" -eq 0 ]; then
    set -- src/control/sliding_mode.rs src/control/implicit.rs src/control/image_velocity.rs \
        src/control/cascade.rs src/control/ii_servo.rs src/control/reference.rs \
        src/task/uncertainty.rs src/task/derived_bounds.rs
fi
files=()
for f in "$@"; do files+=(--file "$f"); done
# The test targets go to every cargo call (-C), the build's too: after `--` they reached only
# `cargo test`, and each mutant's `cargo test --no-run` rebuilt all ~50 test binaries.
targets=()
for t in --lib --test=control_implicit --test=control_cascade --test=control_certificate \
    --test=control_kinematic --test=controller_objects --test=theory_closed_loop \
    --test=section5 --test=law_terms --test=adaptive_law --test=adaptive_scenario \
    --test=controller_frames --test=planar_task --test=redundant_task; do
    targets+=(-C "$t")
done
# shellcheck disable=SC2086
exec cargo mutants --in-place --no-shuffle --baseline=skip --timeout "${MUTANTS_TIMEOUT:-600}" \
    --exclude-re 'Vector2::new\(\)|Vector2::from_iter|Vector2::new\(0\.0\)|Vector2::new\(1\.0\)|Vector2::new\(-1\.0\)|Vector2::from\(|Matrix2::new\(\)|Matrix2::from_iter|Matrix2::from\(|Vector4::new\(\)|Vector4::from|Params::from|with Default::default\(\)|>::names ' \
    "${files[@]}" "${targets[@]}" ${MUTANTS_ARGS:-}
