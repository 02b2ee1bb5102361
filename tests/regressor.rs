//! The joint-torque regressor (issue 34): against Pinocchio's computeJointTorqueRegressor
//! (tests/data/regressor, made by scripts/pinocchio_regressor_reference.py), against our own
//! RNEA and M, C, g at random states, and the parameter vector's round trip.

mod common;

use common::*;
use iivs::algorithms::{
    coriolis_matrix, crba, dynamic_parameters, generalized_gravity, joint_torque_regressor, rnea,
    slotine_li_regressor, Regressor, PARAMS_PER_BODY,
};
use iivs::{Data, Model};
use nalgebra::{DMatrix, DVector};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

const ROBOTS: [&str; 6] = [
    "two_link_planar",
    "ur5",
    "panda",
    "double_pendulum",
    "zebra_zero",
    "mixed_joints",
];

fn names(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect()
}

fn load(name: &str) -> serde_json::Value {
    let path = repo_path(&format!("tests/data/regressor/{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn regressor_equals_pinocchio_on_every_reference_robot() {
    for robot in ROBOTS {
        let reference = load(robot);
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let (mut data, mut reg) = (Data::new(&model), Regressor::new(&model));
        // perm[k]: our index of the reference's joint (and body) k.
        let perm: Vec<usize> = names(&reference["joints"])
            .iter()
            .map(|n| {
                model
                    .joint_id(n)
                    .unwrap_or_else(|| panic!("{robot}: joint {n}"))
            })
            .collect();
        let n = model.nv();
        let ours_of = |x: &[f64]| {
            let mut out = vec![0.0; n];
            for (k, &i) in perm.iter().enumerate() {
                out[i] = x[k];
            }
            out
        };
        // The parameter layout itself: Pinocchio's toDynamicParameters, body by body.
        let pi_ref = vector(&reference["parameters"]);
        let pi = dynamic_parameters(&model);
        for (k, &i) in perm.iter().enumerate() {
            for c in 0..PARAMS_PER_BODY {
                let (a, b) = (pi[PARAMS_PER_BODY * i + c], pi_ref[PARAMS_PER_BODY * k + c]);
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{robot}: pi");
            }
        }
        for s in reference["samples"].as_array().unwrap() {
            let (q, v, a) = (
                ours_of(&vector(&s["q"])),
                ours_of(&vector(&s["v"])),
                ours_of(&vector(&s["a"])),
            );
            let y = joint_torque_regressor(&model, &mut data, &mut reg, &q, &v, &a).unwrap();
            let y_ref = matrix(&s["Y"]);
            let ours = DMatrix::from_fn(n, PARAMS_PER_BODY * n, |r, col| {
                let (body, c) = (col / PARAMS_PER_BODY, col % PARAMS_PER_BODY);
                y[(perm[r], PARAMS_PER_BODY * perm[body] + c)]
            });
            let dev = deviation(&ours, &y_ref);
            assert!(
                dev <= 1e-9,
                "{robot}: Y deviates from Pinocchio's by {dev:.2e}"
            );
        }
    }
}

fn random_state(model: &Model, rng: &mut SmallRng) -> Vec<f64> {
    (0..model.nv()).map(|_| rng.gen_range(-2.0..2.0)).collect()
}

fn close(a: &DVector<f64>, b: &DVector<f64>, tol: f64, what: &str) {
    let scale = b.amax().max(1.0);
    let dev = (a - b).amax();
    assert!(
        dev <= tol * scale,
        "{what}: {dev:.2e} > {tol:.0e} x {scale:.3}"
    );
}

#[test]
fn y_pi_is_rnea_and_the_slotine_li_form_is_m_ar_plus_c_vr_plus_g() {
    let mut rng = SmallRng::seed_from_u64(34);
    for robot in ROBOTS {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let (mut data, mut reg) = (Data::new(&model), Regressor::new(&model));
        let pi = dynamic_parameters(&model);
        for _ in 0..20 {
            let [q, v, vr, ar] = std::array::from_fn(|_| random_state(&model, &mut rng));
            let tau = joint_torque_regressor(&model, &mut data, &mut reg, &q, &v, &ar)
                .unwrap()
                .clone()
                * &pi;
            let expect = rnea(&model, &mut data, &q, &v, &ar).unwrap().clone();
            close(&tau, &expect, 1e-12, &format!("{robot}: Y pi = rnea"));

            let y = slotine_li_regressor(&model, &mut data, &mut reg, &q, &v, &vr, &ar)
                .unwrap()
                .clone();
            let m = crba(&model, &mut data, &q).unwrap().clone();
            let c = coriolis_matrix(&model, &mut data, &q, &v).unwrap().clone();
            let g = generalized_gravity(&model, &mut data, &q).unwrap().clone();
            let (ar, vr) = (DVector::from_vec(ar), DVector::from_vec(vr));
            let expect = &m * ar + &c * vr + g;
            close(
                &(y * &pi),
                &expect,
                1e-12,
                &format!("{robot}: Y(q, v, v_r, a_r) pi = M a_r + C v_r + g"),
            );
        }
    }
}

/// The regressor does not depend on the model's inertias: the same Y times another physical
/// parameter vector is the RNEA of the model rebuilt from it.
#[test]
fn the_regressor_is_linear_in_the_parameters_of_a_rebuilt_model() {
    let mut rng = SmallRng::seed_from_u64(5);
    for robot in ROBOTS {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let same = model
            .with_dynamic_parameters(dynamic_parameters(&model).as_slice())
            .unwrap();
        let scales: Vec<f64> = (0..model.nv()).map(|_| rng.gen_range(0.3..3.0)).collect();
        let heavier = model.clone().with_scaled_inertias(|i| scales[i]);
        let pi2 = dynamic_parameters(&heavier);
        let rebuilt = model.with_dynamic_parameters(pi2.as_slice()).unwrap();
        let (mut data, mut reg) = (Data::new(&model), Regressor::new(&model));
        for _ in 0..5 {
            let [q, v, a] = std::array::from_fn(|_| random_state(&model, &mut rng));
            let y = joint_torque_regressor(&model, &mut data, &mut reg, &q, &v, &a)
                .unwrap()
                .clone();
            let mut d2 = Data::new(&rebuilt);
            let expect = rnea(&rebuilt, &mut d2, &q, &v, &a).unwrap().clone();
            close(&(&y * &pi2), &expect, 1e-12, &format!("{robot}: rebuilt"));
            let expect = rnea(&heavier, &mut d2, &q, &v, &a).unwrap().clone();
            close(&(&y * &pi2), &expect, 1e-12, &format!("{robot}: scaled"));
            let mut d3 = Data::new(&same);
            let a1 = rnea(&same, &mut d3, &q, &v, &a).unwrap().clone();
            let a0 = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
            close(&a1, &a0, 1e-12, &format!("{robot}: round trip"));
        }
    }
}

#[test]
fn unphysical_parameters_and_wrong_lengths_are_refused() {
    let model = Model::from_urdf_file(robot_path("ur5")).unwrap();
    let pi = dynamic_parameters(&model);
    let short = model
        .with_dynamic_parameters(&pi.as_slice()[1..])
        .unwrap_err();
    assert!(
        short
            .to_string()
            .contains("59 numbers for a model of 6 bodies"),
        "{short}"
    );
    let bad = |k: usize, x: f64| {
        let mut p = pi.clone();
        p[k] = x;
        model
            .with_dynamic_parameters(p.as_slice())
            .expect_err(&format!("pi[{k}] = {x}"))
            .to_string()
    };
    assert!(bad(10, -1.0).contains("negative"), "{}", bad(10, -1.0));
    assert!(bad(14, f64::NAN).contains("not finite"));
    // I_xx about the origin far below what the body's mass and centre of mass need.
    assert!(bad(14, -5.0).contains("eigenvalue"), "{}", bad(14, -5.0));
    let (mut data, mut reg) = (Data::new(&model), Regressor::new(&model));
    let short = [0.0; 5];
    assert!(joint_torque_regressor(&model, &mut data, &mut reg, &short, &short, &short).is_err());
    let two = Model::from_urdf_file(robot_path("two_link_planar")).unwrap();
    let mut other = Regressor::new(&two);
    let z = [0.0; 6];
    assert!(joint_torque_regressor(&model, &mut data, &mut other, &z, &z, &z).is_err());
}

/// Random states of the task whose active joints are `active` (the others locked at `locked`,
/// not moving).
fn task_states(
    model: &Model,
    active: &[usize],
    n: usize,
    rng: &mut SmallRng,
) -> Vec<[Vec<f64>; 3]> {
    let locked: Vec<f64> = (0..model.nv()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    (0..n)
        .map(|_| {
            let mut s = [locked.clone(), vec![0.0; model.nv()], vec![0.0; model.nv()]];
            for &j in active {
                for x in s.iter_mut() {
                    x[j] = rng.gen_range(-2.0..2.0);
                }
            }
            s
        })
        .collect()
}

#[test]
fn base_parameters_reproduce_the_torques_of_the_task_for_any_parameters() {
    let mut rng = SmallRng::seed_from_u64(11);
    for (robot, active) in [
        ("two_link_planar", vec!["joint1", "joint2"]),
        ("ur5", vec!["shoulder_lift_joint", "elbow_joint"]),
        ("zebra_zero", vec!["j2", "j3"]),
        (
            "ur5",
            vec![
                "shoulder_pan_joint",
                "shoulder_lift_joint",
                "elbow_joint",
                "wrist_1_joint",
                "wrist_2_joint",
                "wrist_3_joint",
            ],
        ),
    ] {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let act: Vec<usize> = active.iter().map(|n| model.joint_id(n).unwrap()).collect();
        let (mut data, mut reg) = (Data::new(&model), Regressor::new(&model));
        let states: Vec<_> = task_states(&model, &act, 60, &mut rng)
            .into_iter()
            .map(|[q, v, a]| (q, v, a))
            .collect();
        let base =
            iivs::algorithms::base_parameters(&model, &mut data, &mut reg, &states, &act).unwrap();
        // The rank against an SVD of the same stack, computed here.
        let mut stacked = DMatrix::zeros(act.len() * states.len(), PARAMS_PER_BODY * model.nv());
        for (s, (q, v, a)) in states.iter().enumerate() {
            let y = joint_torque_regressor(&model, &mut data, &mut reg, q, v, a).unwrap();
            for (k, &r) in act.iter().enumerate() {
                stacked.row_mut(s * act.len() + k).copy_from(&y.row(r));
            }
        }
        let sv = stacked.singular_values();
        let rank = sv.iter().filter(|&&x| x > 1e-9 * sv.max()).count();
        assert_eq!(base.independent.len(), rank, "{robot} {active:?}: rank");
        assert!(
            rank < PARAMS_PER_BODY * model.nv(),
            "{robot}: some parameters are invisible"
        );
        // New states (the same lock), the nominal and a heavier model's parameters.
        let heavier = model.clone().with_scaled_inertias(|i| 1.0 + 0.3 * i as f64);
        let locked = &states[0].0;
        for _ in 0..10 {
            let (mut q, mut v, mut a) =
                (locked.clone(), vec![0.0; model.nv()], vec![0.0; model.nv()]);
            for &j in &act {
                q[j] = rng.gen_range(-2.0..2.0);
                v[j] = rng.gen_range(-2.0..2.0);
                a[j] = rng.gen_range(-2.0..2.0);
            }
            let y = joint_torque_regressor(&model, &mut data, &mut reg, &q, &v, &a)
                .unwrap()
                .clone();
            let yb = base.columns(&y);
            for pi in [dynamic_parameters(&model), dynamic_parameters(&heavier)] {
                let full = DVector::from_iterator(act.len(), act.iter().map(|&r| (&y * &pi)[r]));
                let reduced = DVector::from_iterator(
                    act.len(),
                    act.iter().map(|&r| (&yb * base.reduce(&pi))[r]),
                );
                close(
                    &reduced,
                    &full,
                    1e-9,
                    &format!("{robot} {active:?}: Y_base pi_base = Y pi"),
                );
            }
        }
        println!(
            "{robot} {active:?}: {rank} base parameters of {}",
            PARAMS_PER_BODY * model.nv()
        );
    }
}
