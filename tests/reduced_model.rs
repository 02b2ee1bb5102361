//! `Model::locked`: the reduced model equals the full model restricted to the moving joints, with
//! the locked joints at their angles and zero velocity and acceleration.

mod common;

use common::{robot_path, Lcg};
use iivs::algorithms::{
    coriolis_matrix, crba, forward_kinematics, frame_jacobian, frame_jacobian_time_variation,
    generalized_gravity, rnea, update_frame_placements, ReferenceFrame,
};
use iivs::{Data, DynamicsError, Model};

fn check_robot(name: &str, locked_names: &[&str], rng: &mut Lcg) {
    let full = Model::from_urdf_file(robot_path(name)).unwrap();
    let locked_idx: Vec<usize> = locked_names
        .iter()
        .map(|n| full.joint_id(n).unwrap())
        .collect();
    let active: Vec<usize> = (0..full.nv()).filter(|j| !locked_idx.contains(j)).collect();
    let mut worst: f64 = 0.0;
    for _ in 0..10 {
        let q_full = rng.vec(full.nv(), -1.5, 1.5);
        let locks: Vec<(usize, f64)> = locked_idx.iter().map(|&j| (j, q_full[j])).collect();
        let reduced = full.locked(&locks).unwrap();
        assert_eq!(reduced.nv(), active.len());
        for (r, &j) in active.iter().enumerate() {
            assert_eq!(reduced.joints[r].name, full.joints[j].name);
            if let Some(p) = reduced.joints[r].parent {
                assert!(p < r, "parent < child");
            }
        }
        let q: Vec<f64> = active.iter().map(|&j| q_full[j]).collect();
        let v: Vec<f64> = rng.vec(active.len(), -2.0, 2.0);
        let a: Vec<f64> = rng.vec(active.len(), -3.0, 3.0);
        let mut v_full = vec![0.0; full.nv()];
        let mut a_full = vec![0.0; full.nv()];
        for (r, &j) in active.iter().enumerate() {
            v_full[j] = v[r];
            a_full[j] = a[r];
        }
        let (mut df, mut dr) = (Data::new(&full), Data::new(&reduced));
        let mut cmp = |x: f64, y: f64| worst = worst.max((x - y).abs() / y.abs().max(1.0));
        let mf = crba(&full, &mut df, &q_full).unwrap().clone();
        let mr = crba(&reduced, &mut dr, &q).unwrap().clone();
        let cf = coriolis_matrix(&full, &mut df, &q_full, &v_full)
            .unwrap()
            .clone();
        let cr = coriolis_matrix(&reduced, &mut dr, &q, &v).unwrap().clone();
        let gf = generalized_gravity(&full, &mut df, &q_full)
            .unwrap()
            .clone();
        let gr = generalized_gravity(&reduced, &mut dr, &q).unwrap().clone();
        let tf = rnea(&full, &mut df, &q_full, &v_full, &a_full)
            .unwrap()
            .clone();
        let tr = rnea(&reduced, &mut dr, &q, &v, &a).unwrap().clone();
        for (r, &i) in active.iter().enumerate() {
            cmp(gr[r], gf[i]);
            cmp(tr[r], tf[i]);
            for (s, &j) in active.iter().enumerate() {
                cmp(mr[(r, s)], mf[(i, j)]);
                cmp(cr[(r, s)], cf[(i, j)]);
            }
        }
        forward_kinematics(&full, &mut df, &q_full).unwrap();
        forward_kinematics(&reduced, &mut dr, &q).unwrap();
        update_frame_placements(&full, &mut df);
        update_frame_placements(&reduced, &mut dr);
        assert_eq!(full.frames.len(), reduced.frames.len());
        for f in 0..full.frames.len() {
            assert_eq!(full.frames[f].name, reduced.frames[f].name);
            let (pf, pr) = (df.o_m_f[f], dr.o_m_f[f]);
            for k in 0..3 {
                cmp(pr.trans[k], pf.trans[k]);
                for l in 0..3 {
                    cmp(pr.rot[(k, l)], pf.rot[(k, l)]);
                }
            }
        }
        let end = full.default_end_frame();
        for rf in [
            ReferenceFrame::LocalWorldAligned,
            ReferenceFrame::Local,
            ReferenceFrame::World,
        ] {
            let jf = frame_jacobian(&full, &mut df, &q_full, end, rf)
                .unwrap()
                .clone();
            let jr = frame_jacobian(&reduced, &mut dr, &q, end, rf)
                .unwrap()
                .clone();
            frame_jacobian_time_variation(&full, &mut df, &q_full, &v_full, end, rf).unwrap();
            frame_jacobian_time_variation(&reduced, &mut dr, &q, &v, end, rf).unwrap();
            for (r, &i) in active.iter().enumerate() {
                for k in 0..6 {
                    cmp(jr[(k, r)], jf[(k, i)]);
                    cmp(dr.jdot[(k, r)], df.jdot[(k, i)]);
                }
            }
        }
        // The merged parts recombine to each reduced body, and keep all moving mass.
        for (b, parts) in reduced.body_parts.iter().enumerate() {
            let total = parts.iter().fold(iivs::spatial::Inertia::zero(), |acc, p| {
                acc.combined(&p.inertia)
            });
            let m1 = total.matrix();
            let m2 = reduced.inertias[b].matrix();
            assert!(
                (m1 - m2).norm() <= 1e-12 * m2.norm().max(1.0),
                "{name}: parts of body {b}"
            );
        }
        let moving: f64 = reduced.moving_mass() + reduced.base_mass;
        assert!((moving - full.moving_mass() - full.base_mass).abs() < 1e-9);
    }
    println!("{name}: locked {locked_names:?}: worst relative deviation {worst:.2e}");
    assert!(worst < 1e-11, "{name}: deviation {worst:e}");
}

#[test]
fn reduced_models_match_full_models() {
    let mut rng = Lcg(11);
    check_robot(
        "ur5",
        &[
            "shoulder_pan_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint",
        ],
        &mut rng,
    );
    check_robot("ur5", &["elbow_joint"], &mut rng);
    check_robot(
        "panda",
        &[
            "panda_joint1",
            "panda_joint3",
            "panda_joint5",
            "panda_finger_joint1",
        ],
        &mut rng,
    );
    check_robot("zebra_zero", &["j1", "j4", "j5", "j6"], &mut rng);
    check_robot("zebra_zero", &["j2"], &mut rng);
    check_robot("double_pendulum", &["joint1"], &mut rng);
    check_robot("two_link_planar", &[], &mut rng);
}

#[test]
fn locking_every_joint_leaves_a_rigid_base() {
    let full = Model::from_urdf_file(robot_path("ur5")).unwrap();
    let all: Vec<(usize, f64)> = (0..full.nv()).map(|j| (j, 0.3)).collect();
    let reduced = full.locked(&all).unwrap();
    assert_eq!(reduced.nv(), 0);
    assert!((reduced.base_mass - full.moving_mass() - full.base_mass).abs() < 1e-9);
    assert!(reduced.frames.iter().all(|f| f.parent_joint.is_none()));
}

#[test]
fn bad_lock_lists_are_typed_errors() {
    let full = Model::from_urdf_file(robot_path("ur5")).unwrap();
    assert_eq!(
        full.locked(&[(17, 0.0)]).unwrap_err(),
        DynamicsError::JointIndex(17)
    );
    assert_eq!(
        full.locked(&[(1, 0.0), (1, 0.5)]).unwrap_err(),
        DynamicsError::DuplicateJoint("shoulder_lift_joint".into())
    );
    assert!(matches!(
        full.locked(&[(1, f64::NAN)]),
        Err(DynamicsError::NonFinite(_))
    ));
}

#[test]
fn scaling_links_by_one_changes_nothing() {
    let full = Model::from_urdf_file(robot_path("zebra_zero")).unwrap();
    let same = full.clone().with_scaled_links(|_| 1.0).unwrap();
    for (a, b) in full.inertias.iter().zip(&same.inertias) {
        assert!((a.matrix() - b.matrix()).norm() < 1e-12);
    }
    let doubled = full.clone().with_scaled_links(|_| 2.0).unwrap();
    assert!((doubled.moving_mass() - 2.0 * full.moving_mass()).abs() < 1e-9);
}
