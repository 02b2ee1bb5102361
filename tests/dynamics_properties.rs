//! Properties every rigid-body model must have, on every robot in robots/, checked by finite
//! differences and identities (independent of Pinocchio), and against the `k` crate's kinematics.

mod common;

use common::*;
use iivs::algorithms::{self, ReferenceFrame};
use iivs::{Data, Model};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

const ROBOTS: [&str; 5] = [
    "two_link_planar",
    "ur5",
    "panda",
    "double_pendulum",
    "zebra_zero",
];

fn states(model: &Model, seed: u64, count: usize) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut rng = Lcg(seed);
    let n = model.nv();
    (0..count)
        .map(|_| {
            let q = model
                .joints
                .iter()
                .map(|j| {
                    let (lo, hi) = (j.limits.lower.max(-3.0), j.limits.upper.min(3.0));
                    rng.uniform(lo, hi)
                })
                .collect();
            (q, rng.vec(n, -2.0, 2.0), rng.vec(n, -2.0, 2.0))
        })
        .collect()
}

fn axpy(x: &[f64], h: f64, d: &[f64]) -> Vec<f64> {
    x.iter().zip(d).map(|(a, b)| a + h * b).collect()
}

fn load(name: &str) -> (Model, Data) {
    let model = Model::from_urdf_file(robot_path(name)).unwrap();
    let data = Data::new(&model);
    (model, data)
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for name in ROBOTS {
        let (model, mut data) = load(name);
        for (q, _, _) in states(&model, 1, 10) {
            let m = algorithms::crba(&model, &mut data, &q).unwrap().clone();
            assert!(
                (&m - m.transpose()).amax() < 1e-14,
                "{name}: M not symmetric"
            );
            let eig = m.symmetric_eigenvalues();
            assert!(
                eig.min() > 0.0,
                "{name}: M not positive definite, eigenvalues {eig}"
            );
        }
    }
}

#[test]
fn mass_matrix_derivative_is_c_plus_c_transpose() {
    for name in ROBOTS {
        let (model, mut data) = load(name);
        for (q, v, _) in states(&model, 2, 5) {
            let h = 1e-6;
            let mp = algorithms::crba(&model, &mut data, &axpy(&q, h, &v))
                .unwrap()
                .clone();
            let mm = algorithms::crba(&model, &mut data, &axpy(&q, -h, &v))
                .unwrap()
                .clone();
            let mdot = (mp - mm) / (2.0 * h);
            let c = algorithms::coriolis_matrix(&model, &mut data, &q, &v)
                .unwrap()
                .clone();
            let err = (&mdot - (&c + c.transpose())).amax();
            assert!(
                err < 1e-7 * mdot.amax().max(1.0),
                "{name}: |dM/dt - (C + C^T)| = {err:e}"
            );
        }
    }
}

#[test]
fn rnea_is_mass_times_acceleration_plus_coriolis_plus_gravity() {
    for name in ROBOTS {
        let (model, mut data) = load(name);
        for (q, v, a) in states(&model, 3, 10) {
            let tau = algorithms::rnea(&model, &mut data, &q, &v, &a)
                .unwrap()
                .clone();
            let m = algorithms::crba(&model, &mut data, &q).unwrap().clone();
            let c = algorithms::coriolis_matrix(&model, &mut data, &q, &v)
                .unwrap()
                .clone();
            let g = algorithms::generalized_gravity(&model, &mut data, &q)
                .unwrap()
                .clone();
            let nle = algorithms::nonlinear_effects(&model, &mut data, &q, &v)
                .unwrap()
                .clone();
            let (av, vv) = (
                DVector::from_column_slice(&a),
                DVector::from_column_slice(&v),
            );
            let rebuilt = &m * av + &c * &vv + &g;
            assert!(
                (&tau - rebuilt).amax() < 1e-10 * tau.amax().max(1.0),
                "{name}: rnea != M a + C v + g"
            );
            assert!(
                (&nle - (&c * vv + g)).amax() < 1e-10 * nle.amax().max(1.0),
                "{name}: nle"
            );
        }
    }
}

#[test]
fn aba_inverts_rnea() {
    for name in ROBOTS {
        let (model, mut data) = load(name);
        for (q, v, a) in states(&model, 4, 10) {
            let tau = algorithms::rnea(&model, &mut data, &q, &v, &a)
                .unwrap()
                .clone();
            let ddq = algorithms::aba(&model, &mut data, &q, &v, tau.as_slice()).unwrap();
            let err = (ddq - DVector::from_column_slice(&a)).amax();
            assert!(err < 1e-9, "{name}: aba(rnea(a)) - a = {err:e}");
        }
    }
}

/// The rotation vector of a small rotation R = I + [theta]x + O(theta^2): vee((R - R^T) / 2),
/// exact to O(theta^3) (acos-based logarithms lose half the digits at small angles).
fn log3(r: &Matrix3<f64>) -> Vector3<f64> {
    let a = (r - r.transpose()) * 0.5;
    Vector3::new(a[(2, 1)], a[(0, 2)], a[(1, 0)])
}

#[test]
fn jacobian_matches_finite_differences_of_the_placement() {
    for name in ROBOTS {
        let (model, mut data) = load(name);
        for frame in 0..model.frames.len() {
            for (q, v, _) in states(&model, 5 + frame as u64, 2) {
                let h = 1e-6;
                algorithms::forward_kinematics(&model, &mut data, &axpy(&q, h, &v)).unwrap();
                let p1 = algorithms::frame_placement(&model, &data, frame).unwrap();
                algorithms::forward_kinematics(&model, &mut data, &axpy(&q, -h, &v)).unwrap();
                let p0 = algorithms::frame_placement(&model, &data, frame).unwrap();
                let lin = (p1.trans - p0.trans) / (2.0 * h);
                // World angular velocity: log(R1 R0^T) / 2h.
                let ang = log3(&(p1.rot * p0.rot.transpose())) / (2.0 * h);
                let j = algorithms::frame_jacobian(
                    &model,
                    &mut data,
                    &q,
                    frame,
                    ReferenceFrame::LocalWorldAligned,
                )
                .unwrap();
                let jv = j * DVector::from_column_slice(&v);
                let err = (jv.fixed_rows::<3>(0) - lin)
                    .amax()
                    .max((jv.fixed_rows::<3>(3) - ang).amax());
                assert!(
                    err < 1e-7,
                    "{name} frame {}: J v vs finite differences: {err:e}",
                    model.frames[frame].name
                );
            }
        }
    }
}

#[test]
fn jacobian_derivative_matches_finite_differences_of_the_jacobian() {
    for name in ROBOTS {
        let (model, mut data) = load(name);
        let frame = model.default_end_frame();
        for rf in [
            ReferenceFrame::LocalWorldAligned,
            ReferenceFrame::Local,
            ReferenceFrame::World,
        ] {
            for (q, v, _) in states(&model, 9, 4) {
                let h = 1e-6;
                let jp = algorithms::frame_jacobian(&model, &mut data, &axpy(&q, h, &v), frame, rf)
                    .unwrap()
                    .clone();
                let jm =
                    algorithms::frame_jacobian(&model, &mut data, &axpy(&q, -h, &v), frame, rf)
                        .unwrap()
                        .clone();
                let fd = (jp - jm) / (2.0 * h);
                let jd =
                    algorithms::frame_jacobian_time_variation(&model, &mut data, &q, &v, frame, rf)
                        .unwrap();
                let err = (jd - fd).amax();
                assert!(
                    err < 1e-6,
                    "{name} {rf:?}: dJ/dt vs finite differences: {err:e}"
                );
            }
        }
    }
}

/// Our forward kinematics and Jacobian against the `k` crate on the same URDF (an independent
/// implementation: k builds its chain from urdf-rs itself).
#[test]
fn kinematics_agree_with_k() {
    for name in ROBOTS {
        let (model, mut data) = load(name);
        let chain = k::Chain::<f64>::from_urdf_file(robot_path(name)).unwrap();
        let movable: Vec<String> = chain
            .iter_joints()
            .filter(|j| j.is_movable())
            .map(|j| j.name.clone())
            .collect();
        assert_eq!(
            movable.len(),
            model.nv(),
            "{name}: k sees {} joints",
            movable.len()
        );
        for (q, _, _) in states(&model, 11, 5) {
            let kq: Vec<f64> = movable
                .iter()
                .map(|n| q[model.joint_id(n).unwrap()])
                .collect();
            chain.set_joint_positions_clamped(&kq);
            chain.update_transforms();
            algorithms::forward_kinematics(&model, &mut data, &q).unwrap();
            algorithms::update_frame_placements(&model, &mut data);
            let end = &model.frames[model.default_end_frame()].name;
            // k names a node after its joint; compare each moving joint's world placement.
            for node in chain.iter() {
                // Copy the name out: k's node guards are locks, held while borrowed.
                let joint_name = node.joint().name.clone();
                let Some(id) = model.joint_id(&joint_name) else {
                    continue;
                };
                let (tk, rk) = common::k_oracle::pose(&node.world_transform().unwrap());
                let ours = &data.o_m_i[id];
                let dp = (tk - ours.trans).amax();
                let dr = (rk - ours.rot).amax();
                assert!(
                    dp < 1e-12 && dr < 1e-12,
                    "{name} joint {joint_name}: k differs by {dp:e}, {dr:e}"
                );
            }
            // The Jacobian of the end link's carrier joint chain against k's.
            let end_node = chain
                .iter()
                .filter(|n| {
                    let name = n.joint().name.clone();
                    model.joint_id(&name).is_some()
                })
                .last()
                .unwrap();
            let serial = k::SerialChain::from_end(end_node);
            let jk = k::jacobian(&serial);
            let end_name = end_node.joint().name.clone();
            let jid = model.joint_id(&end_name).unwrap();
            let fid = model
                .frames
                .iter()
                .position(|f| {
                    f.parent_joint == Some(jid) && f.placement == iivs::spatial::Se3::identity()
                })
                .unwrap();
            let j = algorithms::frame_jacobian(
                &model,
                &mut data,
                &q,
                fid,
                ReferenceFrame::LocalWorldAligned,
            )
            .unwrap()
            .clone();
            let names: Vec<String> = serial.iter_joints().map(|j| j.name.clone()).collect();
            let ours = DMatrix::from_fn(6, names.len(), |r, c| {
                j[(r, model.joint_id(&names[c]).unwrap())]
            });
            let err = (ours - DMatrix::from_column_slice(6, names.len(), jk.as_slice())).amax();
            assert!(
                err < 1e-10,
                "{name} (end {end}): Jacobian differs from k by {err:e}"
            );
        }
    }
}
