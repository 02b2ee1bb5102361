//! Joint friction and rotor armature in the plant (`[plant]`): the plant's accelerations
//! against the paper's printed two-link closed forms with the friction torque
//! b qd + c tanh(qd / v_c) and the armature added, and the energy they dissipate along a free
//! motion: dE/dt = -qd' tau_f, E = 1/2 qd' (M + A) qd (C is the Christoffel form, so
//! qd' (dM/dt / 2 - C) qd = 0).

use iivs::control::Command;
use iivs::nalgebra::{Matrix2, Vector2};
use iivs::sim::{ClosedLoop, Plan, Scenario, DEFAULT_SCENARIO};

mod common;
use common::paper_two_link::m_and_cqd as paper;

const B: [f64; 2] = [0.3, 0.1];
const C: [f64; 2] = [0.5, 0.2];
const V: f64 = 0.02;
const A: [f64; 2] = [0.05, 0.02];

fn plant_loop() -> ClosedLoop {
    let sets: Vec<String> = [
        "plant.viscous=[0.3, 0.1]",
        "plant.coulomb=[0.5, 0.2]",
        "plant.coulomb_velocity=0.02",
        "plant.armature=[0.05, 0.02]",
        "robot.torque_limits=false",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let s = Scenario::parse(DEFAULT_SCENARIO, "friction", &sets).unwrap();
    Plan::new(&s).unwrap().closed_loop().unwrap()
}

fn friction(qd: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(
        B[0] * qd[0] + C[0] * (qd[0] / V).tanh(),
        B[1] * qd[1] + C[1] * (qd[1] / V).tanh(),
    )
}

/// (M + A) qdd = tau - C qd - (b qd + c tanh(qd / v_c)) at random states, to 1e-9.
#[test]
fn the_plants_acceleration_has_the_friction_and_armature_of_their_formulas() {
    let mut lp = plant_loop();
    let mut seed = 12345u64;
    let mut uniform = |lo: f64, hi: f64| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    for _ in 0..200 {
        let q = Vector2::new(uniform(-1.0, 1.0), uniform(0.3, 2.5));
        let qd = Vector2::new(uniform(-0.1, 0.1), uniform(-2.0, 2.0));
        let tau = Vector2::new(uniform(-3.0, 3.0), uniform(-1.0, 1.0));
        let mut dx = [0.0; 4];
        let x = [q.x, q.y, qd.x, qd.y];
        lp.plant
            .derivatives(&x, &Command::Torque(tau), &mut dx)
            .unwrap();
        let qdd = Vector2::new(dx[2], dx[3]);
        let (m, cqd) = paper(&q, &qd);
        let lhs = (m + Matrix2::from_diagonal(&Vector2::from(A))) * qdd;
        let rhs = tau - cqd - friction(&qd);
        assert!(
            (lhs - rhs).norm() < 1e-9 * (1.0 + rhs.norm()),
            "{lhs} vs {rhs}"
        );
        assert_eq!((dx[0], dx[1]), (qd.x, qd.y));
    }
    let terms = lp.plant.urdf().unwrap().joints;
    let qd = Vector2::new(0.01, -3.0);
    assert!((terms.friction(&qd) - friction(&qd)).norm() < 1e-15);
}

/// A free motion (no torque) loses exactly the work of the friction, and only loses energy.
#[test]
fn friction_dissipates_the_energy_it_does_work_with() {
    let mut lp = plant_loop();
    let energy = |x: &[f64; 4]| {
        let (q, qd) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
        let m = paper(&q, &qd).0 + Matrix2::from_diagonal(&Vector2::from(A));
        0.5 * qd.dot(&(m * qd))
    };
    let power = |x: &[f64; 4]| {
        let qd = Vector2::new(x[2], x[3]);
        qd.dot(&friction(&qd))
    };
    let zero = Command::Torque(Vector2::zeros());
    let mut f = |x: &[f64; 4]| {
        let mut dx = [0.0; 4];
        lp.plant.derivatives(x, &zero, &mut dx).unwrap();
        dx
    };
    let mut x = [0.2, 1.2, 1.5, -2.0];
    let (e0, h) = (energy(&x), 1e-4);
    let mut work = 0.0;
    let mut last = e0;
    for _ in 0..20_000 {
        let p0 = power(&x);
        let k1 = f(&x);
        let k2 = f(&std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]));
        let k3 = f(&std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]));
        let k4 = f(&std::array::from_fn(|i| x[i] + h * k3[i]));
        x = std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        work += 0.5 * h * (p0 + power(&x));
        let e = energy(&x);
        assert!(e <= last + 1e-15, "energy grew: {last} -> {e}");
        last = e;
    }
    let e = energy(&x);
    assert!(e < 0.2 * e0, "{e} of {e0}: the friction took most of it");
    assert!(
        (e0 - e - work).abs() < 1e-6 * e0,
        "lost {} against the friction's work {work}",
        e0 - e
    );
}

/// Each key is checked naming it; the experiment, with a plant of its own, refuses them.
#[test]
fn plant_keys_are_checked_naming_them() {
    for (set, key) in [
        ("plant.viscous=[-1, 0]", "plant.viscous[0]"),
        ("plant.coulomb=[0, nan]", "plant.coulomb[1]"),
        ("plant.armature=[inf, 0]", "plant.armature[0]"),
        ("plant.coulomb_velocity=0", "plant.coulomb_velocity"),
        ("plant.stiction=1", "stiction"),
    ] {
        let e = Scenario::parse(DEFAULT_SCENARIO, "t", &[set.to_string()]).unwrap_err();
        assert!(e.to_string().contains(key), "{set}: {e}");
    }
}

/// The friction terms of rho: with `robust.rho.viscous = b` and `coulomb = c` the cascade's rho
/// grows by |J^-1| (b |qd| + sqrt(2) c) at any state, and that bounds |J^-T tau_f| of a plant
/// whose joints have at most b and c (checked at random states, tanh at its worst).
#[test]
fn rho_covers_the_joint_friction_with_its_terms() {
    let sets = |more: &[&str]| -> Scenario {
        let mut v: Vec<String> = vec!["robot.torque_limits=false".into()];
        v.extend(more.iter().map(|s| s.to_string()));
        Scenario::parse(DEFAULT_SCENARIO, "rho", &v).unwrap()
    };
    let plain = Plan::new(&sets(&[])).unwrap();
    let covered = Plan::new(&sets(&["robust.rho.viscous=0.3", "robust.rho.coulomb=0.5"])).unwrap();
    let (mut a, mut b) = (plain.closed_loop().unwrap(), covered.closed_loop().unwrap());
    let (xa, xb) = (
        a.initial_state(&plain).unwrap(),
        b.initial_state(&covered).unwrap(),
    );
    assert_eq!(xa, xb);
    let mut ws = a.nominal_task().workspace();
    for (k, qd) in [[0.0, 0.0], [0.4, -1.1], [-2.0, 0.3]].iter().enumerate() {
        let mut x = xa.clone();
        x[2] = qd[0];
        x[3] = qd[1];
        let (ra, rb) = (
            a.signals(0.0, &x).unwrap().rho,
            b.signals(0.0, &x).unwrap().rho,
        );
        let q = Vector2::new(x[0], x[1]);
        let qd = Vector2::from(*qd);
        let st = a
            .nominal_task()
            .evaluate_kinematics(&mut ws, &q, &qd)
            .unwrap();
        let term = (0.3 * qd.norm() + std::f64::consts::SQRT_2 * 0.5) / st.sigma_min;
        assert!(
            (rb - ra - term).abs() < 1e-9 * rb,
            "state {k}: {rb} - {ra} vs {term}"
        );
        // It bounds the task-space friction of joints with b_i <= 0.3, c_i <= 0.5.
        for (bi, ci) in [([0.3, 0.3], [0.5, 0.5]), ([0.1, 0.3], [0.5, 0.0])] {
            let tau_f = Vector2::new(
                bi[0] * qd[0] + ci[0] * qd[0].signum(),
                bi[1] * qd[1] + ci[1] * qd[1].signum(),
            );
            let force = st.j.transpose().try_inverse().unwrap() * tau_f;
            assert!(
                force.norm() <= term * (1.0 + 1e-12),
                "{} > {term}",
                force.norm()
            );
        }
    }
    for (set, key) in [
        ("robust.rho.viscous=-1", "robust.rho.viscous"),
        ("robust.rho.coulomb=nan", "robust.rho.coulomb"),
    ] {
        let e = Scenario::parse(DEFAULT_SCENARIO, "t", &[set.to_string()]).unwrap_err();
        assert!(e.to_string().contains(key), "{set}: {e}");
    }
}

/// The Zebra Zero cascade (scenarios/zebra_zero_cascade.toml, 20 s) with `sets`.
fn zebra_cascade(sets: &[&str]) -> iivs::sim::Summary {
    let mut all = vec!["sim.duration=20".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let file = common::repo_path("scenarios/zebra_zero_cascade.toml");
    let s = Scenario::load(Some(&file), &all).unwrap();
    iivs::sim::simulate(&s, &iivs::sim::RunControl::default())
        .unwrap()
        .summary
}

/// Issue 35's done-criterion on friction (the camera study's friction maps, docs/robustness.md
/// section 8): with Coulomb friction of 3 N m per joint and its bound in rho, the Zebra Zero
/// cascade tracks; without the bound the boundary-layer law (the scenario's own, continuous)
/// pays for it in residual (8.2e-3 against 1.3e-3 in the study), and at 4 N m it no longer
/// tracks, where the bound restores it. The implicit law of the sampled mode answers s within
/// a period whatever rho is as long as rho covers the force needed: at 3 N m the bound changes
/// nothing, at 4 N m it is what keeps it tracking.
#[test]
fn the_friction_bound_in_rho_keeps_the_zebra_zero_cascade_tracking() {
    let (tracked, not) = (iivs::sim::Verdict::Tracked, iivs::sim::Verdict::NotTracking);
    let bounded = zebra_cascade(&["plant.coulomb=[3.0, 3.0]", "robust.rho.coulomb=3.0"]);
    assert_eq!(bounded.verdict, tracked, "{:?}", bounded.message);
    let unbounded = zebra_cascade(&["plant.coulomb=[3.0, 3.0]"]);
    assert!(
        unbounded.max_ec_norm_last_quarter > 4.0 * bounded.max_ec_norm_last_quarter,
        "{} vs {}",
        unbounded.max_ec_norm_last_quarter,
        bounded.max_ec_norm_last_quarter
    );
    let four = ["plant.coulomb=[4.0, 4.0]", "robust.rho.coulomb=4.0"];
    assert_eq!(zebra_cascade(&four[..1]).verdict, not);
    assert_eq!(zebra_cascade(&four).verdict, tracked);
    let sampled = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sensor.frame_rate=30",
    ];
    let run = |more: &[&str]| zebra_cascade(&[&sampled[..], more].concat());
    let (with, without) = (
        run(&["plant.coulomb=[3.0, 3.0]", "robust.rho.coulomb=3.0"]),
        run(&["plant.coulomb=[3.0, 3.0]"]),
    );
    assert_eq!(with.verdict, tracked);
    assert_eq!(without.verdict, tracked);
    assert!(
        (with.max_ec_norm_last_quarter / without.max_ec_norm_last_quarter - 1.0).abs() < 0.01,
        "{} vs {}",
        with.max_ec_norm_last_quarter,
        without.max_ec_norm_last_quarter
    );
    assert_eq!(run(&four[..1]).verdict, not);
    assert_eq!(run(&four).verdict, tracked);
}
