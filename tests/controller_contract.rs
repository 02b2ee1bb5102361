//! The controller contract (`iivs::control::Controller`): each kind declares what it has, and
//! the loop, which holds any kind behind the contract, reads the declaration instead of knowing
//! kinds.
//! - `unused_states`: a state declared unused has a zero derivative and changes no derivative
//!   when it changes, at every state tried, and every state not declared unused moves or is
//!   read somewhere (the declaration checked against the loop's own derivatives, at states
//!   moved off the start);
//! - the state vector: `n_states` is the length of `state`, `state_names` (distinct names) and
//!   `unused_states`, the loop's state is q, qd and those states, and a vector of another
//!   length is refused by `set_state`, `derivatives` and `output`, naming both lengths;
//! - the signals: each kind lists them once (distinct names, units), fills their values into a
//!   slice of that length (another length refused), and the values agree with independent
//!   quantities: e_c = y_c - y*_c, theta-hat = its states, s = the sliding coordinate, the
//!   command = the output;
//! - `sliding_coordinates`: offered by the cascade forms only; a loop asked to integrate in
//!   them around another kind gets an error naming the cause, not a panic.

mod common;

use iivs::control::ControllerError;
use iivs::sim::closed_loop::{LoopError, CONTROLLER};
use iivs::sim::{ClosedLoop, Plan, Scenario};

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

fn lp_of(form: &str, extra: &[&str]) -> (ClosedLoop, Plan) {
    let mut sets = vec![format!("servo.form=\"{form}\"")];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let s = Scenario::load(None, &sets).unwrap_or_else(|e| panic!("{form} {extra:?}: {e}"));
    let plan = Plan::new(&s).unwrap();
    (plan.closed_loop().unwrap(), plan)
}

/// The start moved off its values (joint angles and velocities, every controller state), in a
/// fixed pseudo-random walk.
fn moved_states(lp: &mut ClosedLoop, s: &Plan) -> Vec<Vec<f64>> {
    let x0 = lp.initial_state(s).unwrap();
    let mut next = common::centred_noise(0x9e37_79b9_7f4a_7c15u64);
    (0..4)
        .map(|_| {
            let mut x = x0.clone();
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
        let n = lp.controller.n_states();
        let mut used = vec![false; n];
        for (k, x) in moved_states(&mut lp, &s).iter().enumerate() {
            let t = 0.3 + 0.1 * k as f64;
            let mut dx = vec![0.0; lp.dim()];
            lp.derivatives(t, x, &mut dx).unwrap();
            for i in 0..n {
                let mut xi = x.clone();
                xi[CONTROLLER + i] += 0.1 * (1.0 + xi[CONTROLLER + i].abs());
                let mut dxi = vec![0.0; lp.dim()];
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
        for i in 0..n {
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
        let mut z = vec![0.0; x.len()];
        match lp.to_sliding(0.0, &x, &mut z) {
            Ok(()) => {
                assert!(cascade, "{form}");
                // The change of coordinates inverts (to rounding).
                let mut back = vec![0.0; x.len()];
                lp.from_sliding(0.0, &z, &mut back).unwrap();
                for i in 0..x.len() {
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

/// Whether `r` is the refusal of a vector of `got` numbers where `expected` are declared.
fn refused(r: Result<impl std::fmt::Debug, ControllerError>, expected: usize, got: usize) -> bool {
    match r {
        Err(e @ ControllerError::StateLength { .. }) => {
            let text = e.to_string();
            text.contains(&format!("has {got} numbers"))
                && text.contains(&format!("declares {expected}"))
        }
        _ => false,
    }
}

#[test]
fn each_kind_declares_its_state_vector_and_refuses_another_length() {
    for (form, extra) in FORMS {
        let (mut lp, s) = lp_of(form, extra);
        let x0 = lp.initial_state(&s).unwrap();
        let m = lp.measure(0.1, &x0).unwrap();
        let c = &mut lp.controller;
        let n = c.n_states();
        // The I&I controllers: the visual core's 16 states; the sliding-mode law adds none.
        assert_eq!(n, 16, "{form} {extra:?}");
        assert_eq!(c.state().len(), n);
        assert_eq!(c.unused_states().len(), n);
        let names = c.state_names();
        assert_eq!(names.len(), n);
        let distinct: std::collections::HashSet<_> = names.iter().collect();
        assert_eq!(distinct.len(), n, "{names:?}");
        assert_eq!(
            &x0[CONTROLLER..],
            c.state(),
            "{form}: the loop starts at the reset state"
        );
        assert_eq!(x0.len(), CONTROLLER + n);
        // Another length is refused and changes nothing.
        let before = c.state().to_vec();
        assert!(refused(c.set_state(&vec![1.0; n + 1]), n, n + 1), "{form}");
        assert!(refused(c.set_state(&vec![1.0; n - 1]), n, n - 1), "{form}");
        assert_eq!(c.state(), &before[..]);
        let mut dx = vec![0.0; n + 2];
        assert!(
            refused(c.derivatives(&before, &m, &mut dx), n, n + 2),
            "{form}"
        );
        assert!(refused(
            c.derivatives(&before[1..], &m, &mut dx[..n]),
            n,
            n - 1
        ));
        assert!(refused(c.output(&before[..n - 2], &m), n, n - 2), "{form}");
        // The right length is taken as it is.
        let mut moved = before.clone();
        moved[0] += 0.25;
        c.set_state(&moved).unwrap();
        assert_eq!(c.state(), &moved[..]);
    }
}

#[test]
fn each_kind_lists_its_signals_and_fills_them_by_name() {
    for (form, extra) in FORMS {
        let (mut lp, s) = lp_of(form, extra);
        let cascade = matches!(form, "cascade" | "calibrated" | "fixed");
        for (k, x) in moved_states(&mut lp, &s).iter().enumerate() {
            let t = 0.3 + 0.1 * k as f64;
            let m = lp.measure(t, x).unwrap();
            let command = lp.controller.output(&x[CONTROLLER..], &m).unwrap().value();
            let list = lp.controller.signals();
            let mut values = vec![f64::NAN; list.len()];
            lp.controller.signal_values(&mut values).unwrap();
            let mut longer = vec![0.0; list.len() + 1];
            match lp.controller.signal_values(&mut longer) {
                Err(e @ ControllerError::SignalCount { .. }) => {
                    assert!(
                        e.to_string().contains(&format!("lists {}", list.len())),
                        "{e}"
                    )
                }
                other => panic!("{form}: {other:?}"),
            }
            let at = |name: &str| {
                let i = list.iter().position(|s| s.name == name);
                values[i.unwrap_or_else(|| panic!("{form}: no signal {name}"))]
            };
            let names: std::collections::HashSet<_> = list.iter().map(|s| &s.name).collect();
            assert_eq!(names.len(), list.len(), "{form}: names repeat");
            assert!(list
                .iter()
                .all(|s| !s.unit.is_empty() && !s.description.is_empty()));
            assert!(values.iter().all(|v| v.is_finite()), "{form}: {values:?}");
            for axis in ["x", "y"] {
                let e = at(&format!("y_c_{axis}")) - at(&format!("ystar_c_{axis}"));
                assert_eq!(at(&format!("e_c_{axis}")), e, "{form}");
            }
            // theta-hat as the state holds it (the core's states 6..).
            let names = lp.controller.state_names();
            for i in 1..=lp.n_params() {
                let name = format!("theta_hat_{i}");
                let j = names.iter().position(|n| *n == name).unwrap();
                assert_eq!(at(&name), x[CONTROLLER + j], "{form} {name}");
            }
            assert_eq!([at("command_1"), at("command_2")], [command.x, command.y]);
            assert_eq!(list.iter().any(|s| s.name == "s_x"), cascade, "{form}");
            if cascade {
                // s as the sliding coordinate computes it, independently of the law.
                let mut z = vec![0.0; x.len()];
                lp.to_sliding(t, x, &mut z).unwrap();
                for (i, axis) in ["x", "y"].iter().enumerate() {
                    let v = at(&format!("s_{axis}"));
                    assert!(
                        (v - z[2 + i]).abs() <= 1e-12 * (1.0 + v.abs()),
                        "{form}: {v} {z:?}"
                    );
                }
                assert!(at("rho") > 0.0);
            }
        }
    }
}
