//! The cascade's integration coordinates (s of (28) in place of qd): an exact change of
//! variables whose derivative is the time derivative of s along the closed loop, checked
//! against the loop's own signals and finite differences, on the paper's arm and on the
//! Zebra Zero (gravity, nominal compensation, derived rho).

mod common;

use std::path::Path;

use iivs::sim::Coordinates;
use iivs::sim::{simulate, ClosedLoop, Plan, RunControl, Scenario};

fn scenario(file: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    Scenario::from_file(&path, &[]).unwrap()
}

/// States near the start of each scenario with every state moved off its initial value (a
/// fixed pseudo-random walk: the check must not depend on a special point), and s set inside
/// the boundary layer, where the loop runs (there ds/dt is small enough for every one of its
/// terms to show in the comparison below).
fn states(lp: &mut ClosedLoop, s: &Plan, t: f64) -> Vec<Vec<f64>> {
    let x0 = lp.initial_state(s).unwrap();
    let mut next = common::centred_noise(0x2545_f491_4f6c_dd1du64);
    (0..5)
        .map(|_| {
            let mut z = x0.clone();
            for (i, v) in z.iter_mut().enumerate() {
                // Joint angles by up to 0.05 rad, s within 1e-6, the rest by 1 %.
                *v += match i {
                    0 | 1 => 0.1 * next(),
                    2 | 3 => 2e-6 * next() - *v,
                    _ => 0.02 * v.abs().max(0.01) * next(),
                };
            }
            let mut x = vec![0.0; z.len()];
            lp.from_sliding(t, &z, &mut x).unwrap();
            x
        })
        .collect()
}

fn to_sliding(lp: &mut ClosedLoop, t: f64, x: &[f64]) -> Vec<f64> {
    let mut z = vec![0.0; x.len()];
    lp.to_sliding(t, x, &mut z).unwrap();
    z
}

fn check(file: &str) {
    let s = Plan::new(&scenario(file)).unwrap();
    let mut lp = s.closed_loop().unwrap();
    assert!(lp.uses_sliding_coordinates());
    let t = 0.7;
    for x in &states(&mut lp, &s, t) {
        let n = x.len();
        let z = to_sliding(&mut lp, t, x);
        // The coordinate is the law's sliding variable, and the change of variables inverts.
        let sig = lp.signals(t, x).unwrap();
        for i in 0..2 {
            assert!(
                (z[2 + i] - sig.s[i]).abs() <= 1e-12 * (1.0 + sig.s[i].abs()),
                "{file}: s = {:?} vs z = {:?}",
                sig.s,
                &z[2..4]
            );
        }
        let mut back = vec![0.0; n];
        lp.from_sliding(t, &z, &mut back).unwrap();
        for i in 0..n {
            assert!(
                (back[i] - x[i]).abs() <= 1e-12 * (1.0 + x[i].abs()),
                "{file}: [{i}]"
            );
        }
        assert!(z
            .iter()
            .zip(x)
            .enumerate()
            .all(|(i, (a, b))| (2..4).contains(&i) || a == b));
        // dz/dt: the loop's dx/dt outside the s slots, and d/dt s(t, x(t)) in them
        // (central differences along the flow).
        let mut dz = vec![0.0; n];
        lp.sliding_derivatives(t, &z, &mut dz, false).unwrap();
        let mut dx = vec![0.0; n];
        lp.derivatives(t, x, &mut dx).unwrap();
        for i in (0..n).filter(|i| !(2..4).contains(i)) {
            assert!(
                (dz[i] - dx[i]).abs() <= 1e-12 * (1.0 + dx[i].abs()),
                "{file}: [{i}]"
            );
        }
        let h = 1e-6;
        let along = |lp: &mut ClosedLoop, sign: f64| {
            let mut xs = x.clone();
            for i in 0..n {
                xs[i] += sign * h * dx[i];
            }
            to_sliding(lp, t + sign * h, &xs)
        };
        let (zp, zm) = (along(&mut lp, 1.0), along(&mut lp, -1.0));
        for i in 2..4 {
            let fd = (zp[i] - zm[i]) / (2.0 * h);
            assert!(
                (dz[i] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "{file}: ds/dt[{}] = {} vs {fd} by differences",
                i - 2,
                dz[i]
            );
        }
    }
}

#[test]
fn sliding_coordinates_are_an_exact_change_of_variables_on_section_v() {
    check("paper_section5.toml");
}

#[test]
fn sliding_coordinates_are_an_exact_change_of_variables_on_the_zebra_zero() {
    check("zebra_zero_cascade.toml");
}

#[test]
fn a_saturating_command_moves_the_run_to_joint_coordinates() {
    // Section V stays in sliding coordinates; with torque limits of 5 N m the first
    // milliseconds saturate and the run continues, completed, in joint coordinates.
    let mut quick = Scenario::default_scenario();
    quick.sim.duration = 2.0;
    let sum = simulate(&quick, &RunControl::default()).unwrap().summary;
    assert_eq!(sum.coordinates, Some(Coordinates::Sliding));
    assert!(sum.coordinate_switch.is_none());

    let text = iivs::sim::DEFAULT_SCENARIO.replace("torque_limits = false", "torque_limits = true");
    let urdf = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/two_link_planar.urdf"),
    )
    .unwrap()
    .replace("effort=\"100\"", "effort=\"5\"");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("sliding_coordinates");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("two_link_e5.urdf");
    std::fs::write(&p, urdf).unwrap();
    let text = text.replace(
        "urdf = \"../robots/two_link_planar.urdf\"",
        &format!("urdf = \"{}\"", p.display()),
    );
    let s = Scenario::parse(&text, "saturating", &["sim.duration=2".into()]).unwrap();
    let sum = simulate(&s, &RunControl::default()).unwrap().summary;
    assert_eq!(
        sum.status,
        iivs::sim::Status::Completed,
        "{:?}",
        sum.message
    );
    assert!(sum.saturated_samples > 0);
    assert_eq!(sum.coordinates, Some(Coordinates::Joint));
    let sw = sum.coordinate_switch.expect("a switch is reported");
    assert_eq!(sw.t, 0.0);
    assert!(sw.reason.contains("saturated"), "{}", sw.reason);
    // Forced sliding coordinates never switch.
    let mut forced = s.clone();
    forced.sim.coordinates = iivs::sim::scenario::CoordinatesChoice::Sliding;
    forced.sim.duration = 0.05;
    let sum = simulate(&forced, &RunControl::default()).unwrap().summary;
    assert_eq!(sum.coordinates, Some(Coordinates::Sliding));
    assert!(sum.coordinate_switch.is_none());
}
