//! The controller contract (`iivs::control::Controller`): each kind declares what it has, and
//! the loop, which holds any kind behind the contract, reads the declaration instead of knowing
//! kinds.
//! - `unused_states`: a state declared unused has a zero derivative and changes no derivative
//!   when it changes, at every state tried, and every state not declared unused moves or is
//!   read somewhere (the declaration checked against the loop's own derivatives, at states
//!   moved off the start);
//! - `sliding_coordinates`: offered by the cascade forms only; a loop asked to integrate in
//!   them around another kind gets an error naming the cause, not a panic.

mod common;

use iivs::control::ControllerState;
use iivs::sim::closed_loop::{LoopError, CONTROLLER, STATE_DIM};
use iivs::sim::{ClosedLoop, Scenario};

/// Each `servo.form` of the scenario file, with the cascade's image-velocity choices.
const FORMS: [(&str, &[&str]); 8] = [
    ("cascade", &[]),
    ("cascade", &["servo.image_velocity=\"frames\""]),
    ("cascade", &["servo.bias_columns=true"]),
    ("calibrated", &[]),
    ("fixed", &[]),
    ("kinematic", &[]),
    ("kinematic_pd", &[]),
    ("ibvs", &[]),
];

fn lp_of(form: &str, extra: &[&str]) -> (ClosedLoop, Scenario) {
    let mut sets = vec![format!("servo.form=\"{form}\"")];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let s = Scenario::load(None, &sets).unwrap_or_else(|e| panic!("{form} {extra:?}: {e}"));
    (ClosedLoop::new(&s).unwrap(), s)
}

/// The start moved off its values (joint angles and velocities, every controller state), in a
/// fixed pseudo-random walk.
fn moved_states(lp: &mut ClosedLoop, s: &Scenario) -> Vec<[f64; STATE_DIM]> {
    let x0 = lp.initial_state(s).unwrap();
    let mut next = common::centred_noise(0x9e37_79b9_7f4a_7c15u64);
    (0..4)
        .map(|_| {
            let mut x = x0;
            for (i, v) in x.iter_mut().enumerate() {
                *v += if i < 4 { 0.05 } else { 0.02 } * (v.abs().max(0.1)) * next();
            }
            x
        })
        .collect()
}

#[test]
fn declared_unused_states_are_exactly_those_nothing_moves_or_reads() {
    for (form, extra) in FORMS {
        let (mut lp, s) = lp_of(form, extra);
        let declared = lp.controller.unused_states();
        assert_eq!(lp.frozen_states()[CONTROLLER..], declared[..]);
        // Whether state i moves (its own derivative) or is read (another's derivative changes
        // when it alone changes by a lot) somewhere.
        let mut used = [false; ControllerState::DIM];
        for (k, x) in moved_states(&mut lp, &s).iter().enumerate() {
            let t = 0.3 + 0.1 * k as f64;
            let mut dx = [0.0; STATE_DIM];
            lp.derivatives(t, x, &mut dx).unwrap();
            for i in 0..ControllerState::DIM {
                let mut xi = *x;
                xi[CONTROLLER + i] += 0.1 * (1.0 + xi[CONTROLLER + i].abs());
                let mut dxi = [0.0; STATE_DIM];
                lp.derivatives(t, &xi, &mut dxi).unwrap();
                let moves = dx[CONTROLLER + i] != 0.0;
                let read = dx != dxi;
                if declared[i] {
                    assert!(
                        !moves && !read,
                        "{form} {extra:?}: state {i} declared unused is used"
                    );
                }
                used[i] |= moves || read;
            }
        }
        for i in 0..ControllerState::DIM {
            assert!(
                declared[i] || used[i],
                "{form} {extra:?}: state {i} is never used but not declared unused"
            );
        }
    }
}

#[test]
fn sliding_coordinates_are_a_capability_of_the_cascade_only() {
    for (form, extra) in FORMS {
        let (mut lp, s) = lp_of(form, extra);
        let cascade = matches!(form, "cascade" | "calibrated" | "fixed");
        assert_eq!(lp.uses_sliding_coordinates(), cascade, "{form}");
        assert_eq!(lp.is_cascade(), cascade, "{form}");
        let x = lp.initial_state(&s).unwrap();
        match lp.to_sliding(0.0, &x) {
            Ok(z) => {
                assert!(cascade, "{form}");
                // The change of coordinates inverts (to rounding).
                let back = lp.from_sliding(0.0, &z).unwrap();
                for i in 0..STATE_DIM {
                    assert!(
                        (back[i] - x[i]).abs() <= 1e-12 * (1.0 + x[i].abs()),
                        "{form} {i}"
                    );
                }
            }
            Err(e) => {
                assert!(!cascade, "{form}: {e}");
                assert!(matches!(e, LoopError::NoSlidingCoordinates), "{form}: {e}");
                assert!(e.to_string().contains("sim.coordinates"), "{e}");
            }
        }
    }
}
