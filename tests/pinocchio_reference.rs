//! Every dynamics quantity against Pinocchio 4.1 (tests/data, made by scripts/pinocchio_reference.py).
//! Agreement is required to 1e-9, absolute, or relative where the value exceeds 1.

mod common;

use common::*;
use iivs::algorithms::{self, ReferenceFrame};
use iivs::{Data, Model};
use nalgebra::{DMatrix, DVector};

const TOL: f64 = 1e-9;

/// Our index of each of the reference's joints, by name.
fn permutation(model: &Model, names: &[String]) -> Vec<usize> {
    assert_eq!(names.len(), model.nv(), "joint count");
    names
        .iter()
        .map(|n| model.joint_id(n).unwrap_or_else(|| panic!("joint {n}")))
        .collect()
}

fn to_ours(perm: &[usize], x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    for (k, &i) in perm.iter().enumerate() {
        out[i] = x[k];
    }
    out
}

/// Reorders our columns (and rows for square matrices) into the reference's joint order.
fn cols_to_ref(perm: &[usize], m: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), perm.len(), |r, k| m[(r, perm[k])])
}
fn square_to_ref(perm: &[usize], m: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(perm.len(), perm.len(), |a, b| m[(perm[a], perm[b])])
}
fn vec_to_ref(perm: &[usize], v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(perm.len(), 1, |k, _| v[perm[k]])
}

fn check_robot(name: &str) {
    let reference = load_reference(name);
    let model = Model::from_urdf_file(robot_path(name)).expect("URDF loads");
    let mut data = Data::new(&model);
    let names: Vec<String> = reference["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let perm = permutation(&model, &names);
    let frame_name = reference["frame"].as_str().unwrap();
    let frame = model.frame_id(frame_name).expect("frame exists");
    let mut worst: Vec<(&str, f64)> = Vec::new();
    let mut record = |what: &'static str, dev: f64| match worst.iter_mut().find(|(w, _)| *w == what)
    {
        Some(e) => e.1 = e.1.max(dev),
        None => worst.push((what, dev)),
    };
    for s in reference["samples"].as_array().unwrap() {
        let q = to_ours(&perm, &vector(&s["q"]));
        let v = to_ours(&perm, &vector(&s["v"]));
        let a = to_ours(&perm, &vector(&s["a"]));
        let tau_aba = to_ours(&perm, &vector(&s["tau_aba"]));

        // Deviations from the sample's entry `key`, in Pinocchio's joint order.
        let vec_dev = |x: &DVector<f64>, key: &str| {
            deviation(&vec_to_ref(&perm, x.as_slice()), &dvec(&vector(&s[key])))
        };
        let square_dev =
            |m: &DMatrix<f64>, key: &str| deviation(&square_to_ref(&perm, m), &matrix(&s[key]));

        let tau = algorithms::rnea(&model, &mut data, &q, &v, &a).unwrap();
        record("tau", vec_dev(tau, "tau"));
        let m = algorithms::crba(&model, &mut data, &q).unwrap();
        record("M", square_dev(m, "M"));
        let c = algorithms::coriolis_matrix(&model, &mut data, &q, &v).unwrap();
        record("C", square_dev(c, "C"));
        let g = algorithms::generalized_gravity(&model, &mut data, &q).unwrap();
        record("g", vec_dev(g, "g"));
        let nle = algorithms::nonlinear_effects(&model, &mut data, &q, &v).unwrap();
        record("nle", vec_dev(nle, "nle"));
        // The fused pair, from a workspace another state left behind.
        algorithms::rnea(&model, &mut data, &v, &a, &q).unwrap();
        let (m2, nle2) = algorithms::crba_and_nonlinear_effects(&model, &mut data, &q, &v).unwrap();
        record("M (fused)", square_dev(m2, "M"));
        record("nle (fused)", vec_dev(nle2, "nle"));
        algorithms::rnea(&model, &mut data, &v, &a, &q).unwrap();
        let t = algorithms::mass_coriolis_gravity(&model, &mut data, &q, &v).unwrap();
        record("M (with C)", square_dev(t.m, "M"));
        record("C (with M)", square_dev(t.c, "C"));
        record("g (with M)", vec_dev(t.g, "g"));
        let ddq = algorithms::aba(&model, &mut data, &q, &v, &tau_aba).unwrap();
        record("ddq", vec_dev(ddq, "ddq"));

        for (key, dkey, rf) in [
            ("J", "Jdot", ReferenceFrame::LocalWorldAligned),
            ("J_local", "Jdot_local", ReferenceFrame::Local),
            ("J_world", "Jdot_world", ReferenceFrame::World),
        ] {
            let j = algorithms::frame_jacobian(&model, &mut data, &q, frame, rf).unwrap();
            let j = DMatrix::from_column_slice(6, model.nv(), j.as_slice());
            record(
                key_name(key),
                deviation(&cols_to_ref(&perm, &j), &matrix(&s[key])),
            );
            let jd =
                algorithms::frame_jacobian_time_variation(&model, &mut data, &q, &v, frame, rf)
                    .unwrap();
            let jd = DMatrix::from_column_slice(6, model.nv(), jd.as_slice());
            record(
                key_name(dkey),
                deviation(&cols_to_ref(&perm, &jd), &matrix(&s[dkey])),
            );
        }
        algorithms::forward_kinematics(&model, &mut data, &q).unwrap();
        let placement = algorithms::frame_placement(&model, &data, frame).unwrap();
        record(
            "position",
            deviation(
                &dvec(placement.trans.as_slice()),
                &dvec(&vector(&s["position"])),
            ),
        );
        let rot = DMatrix::from_column_slice(3, 3, placement.rot.as_slice());
        record("rotation", deviation(&rot, &matrix(&s["rotation"])));
    }
    // Every frame's placement at the first sample.
    let q0 = to_ours(&perm, &vector(&reference["samples"][0]["q"]));
    algorithms::forward_kinematics(&model, &mut data, &q0).unwrap();
    algorithms::update_frame_placements(&model, &mut data);
    for (fname, f) in reference["frames"].as_object().unwrap() {
        let id = model
            .frame_id(fname)
            .unwrap_or_else(|| panic!("frame {fname} exists"));
        let p = &data.o_m_f[id];
        let dev_p = deviation(&dvec(p.trans.as_slice()), &dvec(&vector(&f["position"])));
        let dev_r = deviation(
            &DMatrix::from_column_slice(3, 3, p.rot.as_slice()),
            &matrix(&f["rotation"]),
        );
        record("frames", dev_p.max(dev_r));
    }
    println!("{name}: largest deviation from Pinocchio per quantity:");
    for (what, dev) in &worst {
        println!("  {what:>10}: {dev:.2e}");
    }
    for (what, dev) in &worst {
        assert!(
            *dev <= TOL,
            "{name}: {what} deviates from Pinocchio by {dev:e}"
        );
    }
}

fn key_name(k: &str) -> &'static str {
    match k {
        "J" => "J_lwa",
        "Jdot" => "Jdot_lwa",
        "J_local" => "J_local",
        "Jdot_local" => "Jdot_local",
        "J_world" => "J_world",
        _ => "Jdot_world",
    }
}

#[test]
fn two_link_planar_matches_pinocchio() {
    check_robot("two_link_planar");
}

#[test]
fn ur5_matches_pinocchio() {
    check_robot("ur5");
}

#[test]
fn panda_matches_pinocchio() {
    check_robot("panda");
}

#[test]
fn double_pendulum_matches_pinocchio() {
    check_robot("double_pendulum");
}

#[test]
fn zebra_zero_matches_pinocchio() {
    check_robot("zebra_zero");
}

#[test]
fn every_joint_kind_matches_pinocchio() {
    // robots/mixed_joints.urdf: continuous joints (one angle here, (cos, sin) in Pinocchio),
    // revolute and prismatic joints about tilted axes, a fixed joint and a branch, whose joint
    // order differs from Pinocchio's.
    check_robot("mixed_joints");
}
