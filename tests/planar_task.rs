//! The planar task space of (25) built from URDF: checks against the paper's closed form, the
//! joint-space model, k, and the uncertainty bound rho of (32).

mod common;

use common::{k_oracle, robot_path, Lcg};
use iivs::algorithms::{coriolis_matrix, crba, generalized_gravity};
use iivs::task::uncertainty::{model_uncertainty, rho_paper70};
use iivs::task::{
    derive_bounds, DerivedBoundsOptions, NominalLaw, NormBounds, PlanarTask, PlanarTaskSpec, Rho,
    RhoInputs, SingularityMeasure, TaskError, TaskPlane,
};
use iivs::{Data, Model};
use nalgebra::{Matrix2, Vector2, Vector3};

/// Every URDF in robots/, sorted.
fn robot_urdfs() -> Vec<std::path::PathBuf> {
    let mut robots: Vec<_> = std::fs::read_dir(common::repo_path("robots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    robots.sort();
    robots
}

fn model(name: &str) -> Model {
    Model::from_urdf_file(robot_path(name)).unwrap()
}

fn task(name: &str, end: &str, active: [&str; 2]) -> (Model, PlanarTask) {
    let m = model(name);
    let t = PlanarTask::new(&m, &PlanarTaskSpec::new(end, active)).unwrap();
    (m, t)
}

/// (robot, end link, active pair, a regular configuration) used by several tests.
fn cases() -> Vec<(&'static str, &'static str, [&'static str; 2], [f64; 2])> {
    vec![
        ("two_link_planar", "ee", ["joint1", "joint2"], [0.3, 1.2]),
        (
            "ur5",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint"],
            [-1.0, 1.5],
        ),
        ("zebra_zero", "marker", ["j2", "j3"], [0.5, -0.8]),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint2", "panda_joint4"],
            [0.3, -1.8],
        ),
    ]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

fn mat_dev(a: &Matrix2<f64>, b: &Matrix2<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

// ---------------------------------------------------------------------------------------------
// The paper's two-link arm (Section V)

const M1: f64 = 9.5;
const L1: f64 = 0.25;
const ME: f64 = 5.0;
const LCE: f64 = 0.14;
const I1: f64 = 4.3e-3;
const IE: f64 = 6.1e-3;
const LC1: f64 = 0.2;
const L2: f64 = 0.16;
const O: [f64; 2] = [-0.2, -0.2];

fn paper_m_c(q: &Vector2<f64>, qd: &Vector2<f64>) -> (Matrix2<f64>, Matrix2<f64>) {
    let a1 = I1 + M1 * LC1 * LC1 + IE + ME * LCE * LCE + ME * L1 * L1;
    let a2 = IE + ME * LCE * LCE;
    let a3 = ME * L1 * LCE; // delta_e = 0
    let a4 = 0.0;
    let (c2, s2) = (q[1].cos(), q[1].sin());
    let m11 = a1 + 2.0 * a3 * c2 + 2.0 * a4 * s2;
    let m12 = a2 + a3 * c2 + a4 * s2;
    let h2 = a3 * s2 - a4 * c2;
    let m = Matrix2::new(m11, m12, m12, a2);
    let c = Matrix2::new(-h2 * qd[1], -h2 * (qd[0] + qd[1]), h2 * qd[0], 0.0);
    (m, c)
}

fn paper_y_j_jdot(
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
) -> (Vector2<f64>, Matrix2<f64>, Matrix2<f64>) {
    let (q1, q12) = (q[0], q[0] + q[1]);
    let y = Vector2::new(
        L1 * q1.cos() + L2 * q12.cos() + O[0],
        L1 * q1.sin() + L2 * q12.sin() + O[1],
    );
    let j = Matrix2::new(
        -L1 * q1.sin() - L2 * q12.sin(),
        -L2 * q12.sin(),
        L1 * q1.cos() + L2 * q12.cos(),
        L2 * q12.cos(),
    );
    let (w1, w12) = (qd[0], qd[0] + qd[1]);
    let jdot = Matrix2::new(
        -L1 * q1.cos() * w1 - L2 * q12.cos() * w12,
        -L2 * q12.cos() * w12,
        -L1 * q1.sin() * w1 - L2 * q12.sin() * w12,
        -L2 * q12.sin() * w12,
    );
    (y, j, jdot)
}

#[test]
fn two_link_matches_the_paper_closed_form() {
    let (_, t) = task("two_link_planar", "ee", ["joint1", "joint2"]);
    // Default plane of a horizontal arm: world X, Y; normal +Z; y = world (x, y).
    assert!((t.plane().e1 - Vector3::x()).norm() < 1e-15);
    assert!((t.plane().e2 - Vector3::y()).norm() < 1e-15);
    assert!((t.normal() - Vector3::z()).norm() < 1e-15);
    let mut ws = t.workspace();
    let mut rng = Lcg(3);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let q = Vector2::new(
            rng.uniform(-3.0, 3.0),
            rng.uniform(0.2, 2.9) * [1.0, -1.0][rng.uniform(0.0, 2.0) as usize],
        );
        let qd = Vector2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
        let st = t.evaluate(&mut ws, &q, &qd).unwrap().clone();
        let (y, j, jdot) = paper_y_j_jdot(&q, &qd);
        let (m, c) = paper_m_c(&q, &qd);
        let inv = j.try_inverse().unwrap();
        let h = inv.transpose() * m * inv;
        let d = inv.transpose() * (c - m * inv * jdot) * inv;
        worst = worst
            .max((st.y - y).norm())
            .max(mat_dev(&st.j, &j))
            .max(mat_dev(&st.jdot, &jdot))
            .max(mat_dev(&st.m, &m))
            // C may differ from the paper's by a matrix that annihilates qd: compare C qd.
            .max((st.c * qd - c * qd).norm() / (c * qd).norm().max(1.0))
            .max(mat_dev(&st.h, &h))
            // ... and so D by one that annihilates yd: compare D yd.
            .max((st.d * st.yd - d * st.yd).norm() / (d * st.yd).norm().max(1.0))
            .max(st.w.norm())
            .max(rel(st.det_j, j.determinant()));
        assert!((st.yd - j * qd).norm() < 1e-12);
    }
    println!("two-link vs paper closed form: worst deviation {worst:.2e}");
    assert!(worst < 1e-12, "{worst:e}");
}

// ---------------------------------------------------------------------------------------------
// Properties of H and D

#[test]
fn h_is_symmetric_positive_definite() {
    let mut rng = Lcg(5);
    for (name, end, pair, q0) in cases() {
        let (_, t) = task(name, end, pair);
        let mut ws = t.workspace();
        let mut n = 0;
        for _ in 0..40 {
            let q = Vector2::new(
                q0[0] + rng.uniform(-0.5, 0.5),
                q0[1] + rng.uniform(-0.5, 0.5),
            );
            let Ok(st) = t.evaluate(&mut ws, &q, &Vector2::zeros()) else {
                continue;
            };
            assert!((st.h - st.h.transpose()).norm() <= 1e-12 * st.h.norm());
            let eig = st.h.symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "{name}: H eigenvalues {eig:?} at {q:?}");
            n += 1;
        }
        assert!(n >= 30, "{name}: too many singular samples");
    }
}

#[test]
fn hdot_minus_2d_is_skew_symmetric_along_a_trajectory() {
    for (name, end, pair, q0) in cases() {
        let (_, t) = task(name, end, pair);
        let mut ws = t.workspace();
        let traj = |s: f64| {
            let q = Vector2::new(q0[0] + 0.4 * (1.3 * s).sin(), q0[1] + 0.3 * (0.7 * s).cos());
            let qd = Vector2::new(0.4 * 1.3 * (1.3 * s).cos(), -0.3 * 0.7 * (0.7 * s).sin());
            (q, qd)
        };
        let mut worst: f64 = 0.0;
        for k in 0..20 {
            let s = 0.25 * k as f64;
            let h = 1e-5;
            let (qp, _) = traj(s + h);
            let (qm, _) = traj(s - h);
            let hp = t.evaluate(&mut ws, &qp, &Vector2::zeros()).unwrap().h;
            let hm = t.evaluate(&mut ws, &qm, &Vector2::zeros()).unwrap().h;
            let hdot = (hp - hm) / (2.0 * h);
            let (q, qd) = traj(s);
            let d = t.evaluate(&mut ws, &q, &qd).unwrap().d;
            let n = hdot - 2.0 * d;
            let dev = (n + n.transpose()).norm() / (hdot.norm() + d.norm()).max(1e-9);
            worst = worst.max(dev);
        }
        println!("{name}: |N + N^T| / (|Hdot| + |D|) <= {worst:.2e} (N = Hdot - 2D, central differences)");
        assert!(worst < 1e-6, "{name}: {worst:e}");
    }
}

#[test]
fn task_model_reproduces_the_joint_space_motion() {
    // H ydd + D yd + W = F with tau = J^T F gives the same motion as the reduced model's ABA and
    // as the full model's joint-space equations with the locked joints held.
    let mut rng = Lcg(9);
    for (name, end, pair, q0) in cases() {
        let (full, t) = task(name, end, pair);
        let mut ws = t.workspace();
        let mut df = Data::new(&full);
        let idx = t.active_indices();
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let q = Vector2::new(
                q0[0] + rng.uniform(-0.4, 0.4),
                q0[1] + rng.uniform(-0.4, 0.4),
            );
            let qd = Vector2::new(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5));
            let f = Vector2::new(rng.uniform(-50.0, 50.0), rng.uniform(-50.0, 50.0));
            let st = t.evaluate(&mut ws, &q, &qd).unwrap().clone();
            let tau = st.force_to_torque(&f);
            assert!((st.torque_to_force(&tau) - f).norm() < 1e-9 * f.norm());
            let ydd_task = st.cartesian_acceleration(&f).unwrap();
            let qdd = t.forward_dynamics(&mut ws, &q, &qd, &tau).unwrap();
            let ydd_aba = st.j * qdd + st.jdot * qd;
            // Full model: M_aa qdd = tau - (C qd)_a - G_a.
            let qf = t.full_configuration(&q);
            let mut vf = vec![0.0; full.nv()];
            vf[idx[0]] = qd[0];
            vf[idx[1]] = qd[1];
            let m = crba(&full, &mut df, &qf).unwrap().clone();
            let c = coriolis_matrix(&full, &mut df, &qf, &vf).unwrap().clone();
            let g = generalized_gravity(&full, &mut df, &qf).unwrap().clone();
            let cv = &c * nalgebra::DVector::from_column_slice(&vf);
            let maa = Matrix2::new(
                m[(idx[0], idx[0])],
                m[(idx[0], idx[1])],
                m[(idx[1], idx[0])],
                m[(idx[1], idx[1])],
            );
            let rhs = Vector2::new(
                tau[0] - cv[idx[0]] - g[idx[0]],
                tau[1] - cv[idx[1]] - g[idx[1]],
            );
            let qdd_full = maa.lu().solve(&rhs).unwrap();
            let ydd_full = st.j * qdd_full + st.jdot * qd;
            let scale = ydd_aba.norm().max(1.0);
            worst = worst
                .max((ydd_task - ydd_aba).norm() / scale)
                .max((ydd_full - ydd_aba).norm() / scale)
                .max((qdd - qdd_full).norm() / qdd.norm().max(1.0));
        }
        println!("{name}: task model vs ABA vs full joint space: worst {worst:.2e}");
        assert!(worst < 1e-9, "{name}: {worst:e}");
    }
    // Two-link: no locked joint, so the full model's own ABA.
    let (full, t) = task("two_link_planar", "ee", ["joint1", "joint2"]);
    let mut ws = t.workspace();
    let mut df = Data::new(&full);
    let (q, qd, f) = (
        Vector2::new(0.4, 1.1),
        Vector2::new(0.7, -0.3),
        Vector2::new(3.0, -2.0),
    );
    let st = t.evaluate(&mut ws, &q, &qd).unwrap().clone();
    let tau = st.force_to_torque(&f);
    let qdd =
        iivs::algorithms::aba(&full, &mut df, q.as_slice(), qd.as_slice(), tau.as_slice()).unwrap();
    let ydd = st.j * Vector2::new(qdd[0], qdd[1]) + st.jdot * qd;
    assert!((ydd - st.cartesian_acceleration(&f).unwrap()).norm() < 1e-10);
}

// ---------------------------------------------------------------------------------------------
// UR5

#[test]
fn ur5_shoulder_lift_and_elbow_is_a_vertical_plane_with_gravity() {
    let (full, t) = task("ur5", "tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let n = t.normal();
    println!(
        "UR5 lift+elbow: e1 {:?}, e2 {:?}, n {:?}, offset {}",
        t.plane().e1,
        t.plane().e2,
        n,
        t.plane().origin
    );
    assert!(n.z.abs() < 1e-9, "normal {n:?} must be horizontal");
    assert!((t.plane().e2 - Vector3::z()).norm() < 1e-9, "e2 is world Z");
    assert_eq!(t.locked_joints().len(), 4);
    let mut ws = t.workspace();
    let q = Vector2::new(-1.0, 1.5);
    let st = t.evaluate(&mut ws, &q, &Vector2::zeros()).unwrap().clone();
    // Gravity is in W, as J^-T of the full model's G restricted to the two joints.
    let mut df = Data::new(&full);
    let g = generalized_gravity(&full, &mut df, &t.full_configuration(&q))
        .unwrap()
        .clone();
    let idx = t.active_indices();
    let g2 = Vector2::new(g[idx[0]], g[idx[1]]);
    assert!(g2.norm() > 10.0);
    assert!((st.w - st.j_inv.transpose() * g2).norm() < 1e-9 * g2.norm());
    // A static end effector needs F = W: its vertical component carries the arm's weight.
    println!("UR5 lift+elbow at q = {q:?}: G = {g2:?}, W = {:?}", st.w);
    assert!(st.w.norm() > 10.0);
}

#[test]
fn ur5_shoulder_pan_and_wrist_2_is_refused() {
    let m = model("ur5");
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_pan_joint", "wrist_2_joint"])
        .lock("shoulder_lift_joint", -std::f64::consts::FRAC_PI_4);
    match PlanarTask::new(&m, &spec) {
        Err(TaskError::AxesNotParallel {
            angle,
            first,
            second,
            ..
        }) => {
            println!("UR5 pan+wrist_2 (shoulder_lift locked at -pi/4): refused, {first} and {second} are {angle} rad apart");
            assert!((angle - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
        }
        other => panic!("expected AxesNotParallel, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Singularities, planes, errors

#[test]
fn singular_jacobian_is_a_typed_error_never_nan() {
    let (_, t) = task("two_link_planar", "ee", ["joint1", "joint2"]);
    let mut ws = t.workspace();
    for q2 in [0.0, 1e-9, -1e-7, std::f64::consts::PI] {
        match t.evaluate(&mut ws, &Vector2::new(0.3, q2), &Vector2::new(1.0, 1.0)) {
            Err(TaskError::Singular {
                q,
                measure,
                value,
                threshold,
            }) => {
                assert_eq!(q, [0.3, q2]);
                assert_eq!(measure, SingularityMeasure::SmallestSingularValue);
                assert!(value.is_finite() && value < threshold);
            }
            other => panic!("q2 = {q2}: expected Singular, got {other:?}"),
        }
    }
    let m = model("two_link_planar");
    let spec = PlanarTaskSpec::new("ee", ["joint1", "joint2"])
        .with_singularity(SingularityMeasure::Determinant, 1e-3);
    let t = PlanarTask::new(&m, &spec).unwrap();
    let mut ws = t.workspace();
    // det J = L1 L2 sin q2 = 0.04 sin q2: below 1e-3 when |sin q2| < 0.025.
    assert!(matches!(
        t.evaluate(&mut ws, &Vector2::new(0.0, 0.02), &Vector2::zeros()),
        Err(TaskError::Singular { .. })
    ));
    let st = t
        .evaluate(&mut ws, &Vector2::new(0.0, 0.03), &Vector2::zeros())
        .unwrap();
    assert!(st.h.iter().chain(st.d.iter()).all(|x| x.is_finite()));
    assert!(matches!(
        t.evaluate(&mut ws, &Vector2::new(f64::NAN, 0.3), &Vector2::zeros()),
        Err(TaskError::NonFinite("q"))
    ));
    assert!(matches!(
        t.forward_dynamics(
            &mut ws,
            &Vector2::new(0.1, 0.3),
            &Vector2::zeros(),
            &Vector2::new(f64::INFINITY, 0.0)
        ),
        Err(TaskError::NonFinite("tau"))
    ));
}

#[test]
fn given_planes_and_bad_specs() {
    let m = model("two_link_planar");
    // A plane with swapped axes (normal -Z) and an origin at the base, 0.1 m below the arm.
    let plane = TaskPlane {
        origin: Vector3::new(-0.2, -0.2, -0.1),
        e1: Vector3::y(),
        e2: Vector3::x(),
    };
    let t = PlanarTask::new(
        &m,
        &PlanarTaskSpec::new("ee", ["joint1", "joint2"]).with_plane(plane),
    )
    .unwrap();
    // Normal e1 x e2 = -Z; the arm is 0.1 m above the origin, so at -0.1 along the normal.
    assert!((t.plane_offset() + 0.1).abs() < 1e-12);
    let mut ws = t.workspace();
    let q = Vector2::new(0.3, 1.0);
    let y = t.evaluate(&mut ws, &q, &Vector2::zeros()).unwrap().y;
    let (yp, _, _) = paper_y_j_jdot(&q, &Vector2::zeros());
    assert!((y - Vector2::new(yp[1] + 0.2, yp[0] + 0.2)).norm() < 1e-12);
    // Tilted plane: refused with the angle.
    let tilt = 0.01f64;
    let bad = TaskPlane {
        origin: Vector3::zeros(),
        e1: Vector3::x(),
        e2: Vector3::new(0.0, tilt.cos(), tilt.sin()),
    };
    match PlanarTask::new(
        &m,
        &PlanarTaskSpec::new("ee", ["joint1", "joint2"]).with_plane(bad),
    ) {
        Err(TaskError::PlaneNotNormalToAxes { angle, .. }) => assert!((angle - tilt).abs() < 1e-12),
        other => panic!("{other:?}"),
    }
    let skew = TaskPlane {
        origin: Vector3::zeros(),
        e1: Vector3::x(),
        e2: Vector3::new(0.1, 1.0, 0.0),
    };
    assert!(matches!(
        PlanarTask::new(
            &m,
            &PlanarTaskSpec::new("ee", ["joint1", "joint2"]).with_plane(skew)
        ),
        Err(TaskError::InvalidPlane { .. })
    ));
    let err = |spec: PlanarTaskSpec| PlanarTask::new(&m, &spec).unwrap_err();
    assert_eq!(
        err(PlanarTaskSpec::new("nope", ["joint1", "joint2"])),
        TaskError::UnknownLink("nope".into())
    );
    assert_eq!(
        err(PlanarTaskSpec::new("ee", ["joint1", "j9"])),
        TaskError::UnknownJoint("j9".into())
    );
    assert_eq!(
        err(PlanarTaskSpec::new("ee", ["joint1", "joint1"])),
        TaskError::SameJoint("joint1".into())
    );
    assert_eq!(
        err(PlanarTaskSpec::new("ee", ["joint1", "joint2"]).lock("joint2", 0.1)),
        TaskError::LockedActive("joint2".into())
    );
    assert!(matches!(
        err(PlanarTaskSpec::new("link1", ["joint1", "joint2"])),
        TaskError::NotMovedBy { .. }
    ));
}

// ---------------------------------------------------------------------------------------------
// Inverse kinematics and k as an independent check

#[test]
fn inverse_kinematics_round_trip() {
    let mut rng = Lcg(21);
    for (name, end, pair, q0) in cases() {
        let (_, t) = task(name, end, pair);
        let mut ws = t.workspace();
        let mut worst: f64 = 0.0;
        for _ in 0..10 {
            let q_true = Vector2::new(
                q0[0] + rng.uniform(-0.3, 0.3),
                q0[1] + rng.uniform(-0.3, 0.3),
            );
            let target = t.position(&mut ws, &q_true).unwrap();
            let seed = q_true + Vector2::new(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2));
            let q = t.inverse_kinematics(&target, &seed).unwrap();
            let y = t.position(&mut ws, &q).unwrap();
            worst = worst.max((y - target).norm());
        }
        println!("{name}: IK then FK reproduces the target to {worst:.2e} m");
        assert!(worst < 1e-9);
    }
    let (_, t) = task("two_link_planar", "ee", ["joint1", "joint2"]);
    assert!(matches!(
        t.inverse_kinematics(&Vector2::new(5.0, 5.0), &Vector2::new(0.3, 1.0)),
        Err(TaskError::IkFailed { .. })
    ));
}

/// IK on every planar pair of every robot in robots/ (the pairs `PlanarTask::new` accepts, for
/// the deepest frame and the tool frames the other tests use): targets are the positions of
/// random in-limit configurations away from singularities; seeds are random in-limit
/// configurations unrelated to them or, every other case, the true configuration disturbed.
#[test]
fn inverse_kinematics_on_every_planar_pair_of_every_robot() {
    let mut rng = Lcg(18);
    let robots = robot_urdfs();
    let mut solved = 0;
    for path in robots {
        let m = Model::from_urdf_file(&path).unwrap();
        let mut ends = vec![m.frames[m.default_end_frame()].name.clone()];
        for tool in ["tool0", "panda_hand_tcp", "marker", "tool"] {
            if m.frame_id(tool).is_some() && !ends.iter().any(|e| e == tool) {
                ends.push(tool.to_string());
            }
        }
        let mut pairs = vec![];
        for end in &ends {
            for a in 0..m.nv() {
                for b in a + 1..m.nv() {
                    let pair = [m.joints[a].name.as_str(), m.joints[b].name.as_str()];
                    let spec = PlanarTaskSpec::new(end, pair).with_valid_locks(&m);
                    if let Ok(t) = PlanarTask::new(&m, &spec) {
                        solved += ik_on_random_targets(&t, &mut rng, 12);
                        pairs.push(format!("{end}: {} + {}", pair[0], pair[1]));
                    }
                }
            }
        }
        println!("{}: {} planar pairs {pairs:?}", m.name, pairs.len());
        if ["ur5", "panda", "zebra_zero"].contains(&m.name.as_str()) {
            assert!(pairs.len() >= 3, "{}: only {pairs:?}", m.name);
        }
    }
    assert!(solved >= 200, "{solved} targets solved");
}

/// Solves `n` reachable, regular targets of `t` and checks each solution; returns `n`.
fn ik_on_random_targets(t: &PlanarTask, rng: &mut Lcg, n: usize) -> usize {
    let what = format!(
        "{} {} {:?}",
        t.robot_name(),
        t.end_link(),
        t.active_joints()
    );
    let (lo, hi): (Vec<f64>, Vec<f64>) = (0..2)
        .map(|i| t.joint_range(i).unwrap_or((-1.0, 1.0)))
        .unzip();
    let random_q =
        |rng: &mut Lcg| Vector2::new(rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]));
    let mut ws = t.workspace();
    let (mut cases, mut worst) = (0, 0.0f64);
    for _ in 0..50 * n {
        let q_true = random_q(rng);
        let Ok(st) = t.evaluate_kinematics(&mut ws, &q_true, &Vector2::zeros()) else {
            continue;
        };
        // Away from singularities: J's condition number below 100.
        if st.sigma_min < 0.01 * st.sigma_max {
            continue;
        }
        let target = st.y;
        let seed = if cases % 2 == 0 {
            random_q(rng)
        } else {
            q_true + Vector2::new(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2))
        };
        let q = t
            .inverse_kinematics(&target, &seed)
            .unwrap_or_else(|e| panic!("{what}: target {target:?} from seed {seed:?}: {e}"));
        for i in 0..2 {
            let l = t.model().joints[i].limits;
            assert!(
                l.lower <= q[i] && q[i] <= l.upper,
                "{what}: q = {q:?} outside the limits of joint {i}"
            );
        }
        let err = (t.position(&mut ws, &q).unwrap() - target).norm();
        assert!(err <= 1e-9, "{what}: residual {err:e} at q = {q:?}");
        worst = worst.max(err);
        cases += 1;
        if cases == n {
            println!("{what}: {n} targets, worst residual {worst:.1e} m");
            return n;
        }
    }
    panic!(
        "{what}: only {cases} regular configurations in {} draws",
        50 * n
    );
}

#[test]
fn k_agrees_with_our_kinematics_on_the_same_urdf() {
    use iivs::algorithms::{frame_jacobian, ReferenceFrame};
    let mut rng = Lcg(33);
    for (name, end) in [
        ("two_link_planar", "ee"),
        ("ur5", "tool0"),
        ("zebra_zero", "marker"),
        ("panda", "panda_hand_tcp"),
    ] {
        let full = model(name);
        let chain = k::Chain::<f64>::from_urdf_file(robot_path(name)).unwrap();
        let serial = k::SerialChain::from_end(chain.find_link(end).unwrap());
        let names: Vec<String> = serial.iter_joints().map(|j| j.name.clone()).collect();
        let mut data = Data::new(&full);
        let fid = full.frame_id(end).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..10 {
            let q: Vec<f64> = (0..full.nv())
                .map(|j| {
                    let l = full.joints[j].limits;
                    rng.uniform(l.lower.max(-2.0), l.upper.min(2.0))
                })
                .collect();
            let qk: Vec<f64> = names.iter().map(|n| q[full.joint_id(n).unwrap()]).collect();
            serial.set_joint_positions(&qk).unwrap();
            let pk = k_oracle::vector3(&serial.end_transform().translation.vector);
            let jk = k::jacobian(&serial);
            let jo = frame_jacobian(&full, &mut data, &q, fid, ReferenceFrame::LocalWorldAligned)
                .unwrap()
                .clone();
            let po = data.o_m_f[fid].trans;
            worst = worst.max((pk - po).norm());
            for (c, n) in names.iter().enumerate() {
                let j = full.joint_id(n).unwrap();
                for r in 0..6 {
                    worst = worst.max((jk[(r, c)] - jo[(r, j)]).abs());
                }
            }
        }
        println!("{name}: k vs iivs end position and Jacobian: worst {worst:.2e}");
        assert!(worst < 1e-9, "{name}: {worst:e}");
    }
}

// ---------------------------------------------------------------------------------------------
// rho

/// Simulates a plant whose links are the nominal ones scaled by factors within `fraction`,
/// tracking a circle with the nominal model's law (computed torque plus damping), and checks
/// every rho form against the true uncertainty of (32) at every sample. Returns the smallest
/// margins per form.
fn rho_margins(
    name: &str,
    end: &str,
    pair: [&str; 2],
    q0: [f64; 2],
    fraction: f64,
    seed: u64,
    bounds: &iivs::task::DerivedBounds,
) -> Vec<(String, f64, f64)> {
    let nominal_full = model(name);
    let mut rng = Lcg(seed);
    let factors: Vec<(String, f64)> = nominal_full
        .body_parts
        .iter()
        .flatten()
        .map(|p| (p.link.clone(), 1.0 + fraction * rng.uniform(-1.0, 1.0)))
        .collect();
    let plant_full = nominal_full
        .clone()
        .with_scaled_links(|l| {
            factors
                .iter()
                .find(|(n, _)| n == l)
                .map_or(1.0, |(_, k)| *k)
        })
        .unwrap();
    let spec = PlanarTaskSpec::new(end, pair);
    let nominal = PlanarTask::new(&nominal_full, &spec).unwrap();
    let plant = PlanarTask::new(&plant_full, &spec).unwrap();
    let k_r = 0.1;
    let mut forms: Vec<(String, Option<NominalLaw>, Rho)> = vec![];
    for law in [NominalLaw::Zero, NominalLaw::Model] {
        forms.push((
            format!("per-body {law:?}"),
            Some(law),
            Rho::PerBody { law, fraction, k_r },
        ));
        forms.push((
            format!("derived {law:?}"),
            Some(law),
            Rho::derived(bounds, law, fraction, k_r),
        ));
    }
    if name == "two_link_planar" {
        // Form 2 with hand-derived bounds from the paper's closed form: |M| <= trace M <=
        // a1 + a2 + 2 a3; |C(q, qd)|_F <= |h2| sqrt(qd2^2 + (qd1 + qd2)^2 + qd1^2) <= sqrt(3) a3 |qd|;
        // no gravity. Per-link sums for (1 + f): the same bounds per link add up to these.
        let a1 = I1 + M1 * LC1 * LC1 + IE + ME * LCE * LCE + ME * L1 * L1;
        let a2 = IE + ME * LCE * LCE;
        let a3 = ME * L1 * LCE;
        let hand = NormBounds {
            m_max: a1 + a2 + 2.0 * a3,
            c_max: 3f64.sqrt() * a3,
            g_max: 0.0,
        };
        forms.push((
            "norm-bounds Zero (closed form)".into(),
            Some(NominalLaw::Zero),
            Rho::NormBounds {
                bounds: hand,
                law: NominalLaw::Zero,
                fraction,
                k_r,
            },
        ));
        forms.push((
            "paper (70), M-bar = 20 (not asserted)".into(),
            None,
            Rho::Paper70 {
                m_bar: 20.0,
                k: 0.0,
            },
        ));
    }
    let mut wn = nominal.workspace();
    let mut wp = plant.workspace();
    let mut q = Vector2::new(q0[0], q0[1]);
    let mut qd = Vector2::zeros();
    let y0 = nominal.position(&mut wn, &q).unwrap();
    let (lambda, kd, dt, steps) = (4.0, 20.0, 2e-3, 750);
    let (amp, om) = (0.05, 2.0);
    let mut smallest: Vec<(f64, f64)> = vec![(f64::INFINITY, f64::INFINITY); forms.len()];
    for step in 0..steps {
        let t = step as f64 * dt;
        let yd_des = y0 + amp * Vector2::new((om * t).cos() - 1.0, (1.5 * om * t).sin());
        let v_des = amp * Vector2::new(-om * (om * t).sin(), 1.5 * om * (1.5 * om * t).cos());
        let a_des = amp
            * Vector2::new(
                -om * om * (om * t).cos(),
                -2.25 * om * om * (1.5 * om * t).sin(),
            );
        let ns = nominal.evaluate(&mut wn, &q, &qd).unwrap().clone();
        let ps = plant.evaluate(&mut wp, &q, &qd).unwrap().clone();
        let yd_r = v_des - lambda * (ns.y - yd_des);
        let ydd_r = a_des - lambda * (ns.yd - v_des);
        let inputs = RhoInputs {
            state: &ns,
            yd_r,
            ydd_r,
        };
        for (i, (_, law, rho)) in forms.iter().enumerate() {
            let truth = match law {
                Some(NominalLaw::Zero) | None => model_uncertainty(None, &ps, &yd_r, &ydd_r),
                Some(NominalLaw::Model) => model_uncertainty(Some(&ns), &ps, &yd_r, &ydd_r),
            };
            let r = rho.evaluate(&inputs);
            let margin = r - (truth + k_r);
            smallest[i].0 = smallest[i].0.min(margin);
            smallest[i].1 = smallest[i].1.min(margin / (truth + k_r));
        }
        // Motion: nominal law minus damping on s (the plant differs, so it does not track exactly).
        let s = ns.yd - yd_r;
        let f = ns.h * ydd_r + ns.d * yd_r + ns.w - kd * s;
        let tau = ns.force_to_torque(&f);
        let qdd = plant.forward_dynamics(&mut wp, &q, &qd, &tau).unwrap();
        qd += qdd * dt;
        q += qd * dt;
    }
    forms
        .iter()
        .zip(smallest)
        .map(|((label, law, _), (abs, relm))| {
            if law.is_some() {
                assert!(
                    abs >= 0.0,
                    "{name}: {label}: rho below the true uncertainty + k_r by {abs:e}"
                );
            }
            (label.clone(), abs, relm)
        })
        .collect()
}

#[test]
fn rho_bounds_the_true_uncertainty_along_simulated_motions() {
    let fraction = 0.3;
    println!(
        "smallest margin rho - (|uncertainty| + k_r), k_r = 0.1, links scaled within +-{fraction}:"
    );
    for (name, end, pair, q0) in cases().into_iter().take(3) {
        let (_, nominal) = task(name, end, pair);
        let options = DerivedBoundsOptions {
            sampling: iivs::task::BoundsSampling::Grid { per_joint: 41 },
            ..Default::default()
        };
        let bounds = derive_bounds(&nominal, &options).unwrap();
        for seed in [1u64, 2] {
            for (label, abs, relm) in rho_margins(name, end, pair, q0, fraction, seed, &bounds) {
                println!(
                    "  {name:16} plant {seed}  {label:40} {abs:12.4e}  (relative {relm:9.3e})"
                );
            }
        }
    }
}

#[test]
fn rho_forms_are_consistent() {
    let (_, t) = task("two_link_planar", "ee", ["joint1", "joint2"]);
    let mut ws = t.workspace();
    let st = t
        .evaluate(&mut ws, &Vector2::new(0.2, 1.0), &Vector2::new(0.5, -0.3))
        .unwrap()
        .clone();
    let inputs = RhoInputs {
        state: &st,
        yd_r: Vector2::new(0.01, 0.02),
        ydd_r: Vector2::new(-0.03, 0.01),
    };
    let r = Rho::Paper70 {
        m_bar: 20.0,
        k: 0.0,
    }
    .evaluate(&inputs);
    let by_hand = rho_paper70(
        20.0,
        0.0,
        st.det_j,
        inputs.ydd_r.norm(),
        st.qd.norm(),
        inputs.yd_r.norm(),
    );
    assert_eq!(r, by_hand);
    // With f = 0 and F^ nominal, only k_r remains.
    assert_eq!(
        Rho::PerBody {
            law: NominalLaw::Model,
            fraction: 0.0,
            k_r: 0.5
        }
        .evaluate(&inputs),
        0.5
    );
    // Per-link terms sum to M, C, G; the matrix-free per-link torque is their product.
    let (mut m, mut c, mut g) = (Matrix2::zeros(), Matrix2::zeros(), Vector2::zeros());
    let (a, w) = (Vector2::new(0.3, -1.1), Vector2::new(-0.4, 0.9));
    for b in &st.bodies {
        let (mb, cb, gb) = st.body_matrices(b);
        let direct = st.body_torque(b, &a, &w);
        assert!((direct - (mb * a + cb * w + gb)).norm() < 1e-12 * (1.0 + direct.norm()));
        m += mb;
        c += cb;
        g += gb;
    }
    assert!(mat_dev(&m, &st.m) < 1e-12 && mat_dev(&c, &st.c) < 1e-12 && (g - st.g).norm() < 1e-12);
    let (_, t) = task("ur5", "tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let mut ws = t.workspace();
    let st = t
        .evaluate(&mut ws, &Vector2::new(-0.7, 1.2), &Vector2::new(0.5, -0.8))
        .unwrap()
        .clone();
    let (mut m, mut c, mut g) = (Matrix2::zeros(), Matrix2::zeros(), Vector2::zeros());
    for b in &st.bodies {
        let (mb, cb, gb) = st.body_matrices(b);
        let direct = st.body_torque(b, &a, &w);
        assert!((direct - (mb * a + cb * w + gb)).norm() < 1e-12 * (1.0 + direct.norm()));
        m += mb;
        c += cb;
        g += gb;
    }
    assert!(
        mat_dev(&m, &st.m) < 1e-12
            && mat_dev(&c, &st.c) < 1e-12
            && (g - st.g).norm() < 1e-10 * st.g.norm()
    );
}

#[test]
fn derived_bounds_for_the_two_link_arm_and_ur5() {
    for (name, end, pair) in [
        ("two_link_planar", "ee", ["joint1", "joint2"]),
        ("ur5", "tool0", ["shoulder_lift_joint", "elbow_joint"]),
    ] {
        let (_, t) = task(name, end, pair);
        let b = derive_bounds(&t, &DerivedBoundsOptions::default()).unwrap();
        println!("{}", serde_json::to_string(&b).unwrap());
        assert!(
            b.m_max >= b.m_min
                && b.m_min > 0.0
                && b.c_sum_max >= b.c_max * 0.999
                && b.g_sum_max >= b.g_max * 0.999
        );
        if name == "two_link_planar" {
            // Closed form: max eigenvalue of M at q2 = 0, no gravity.
            let (m, _) = paper_m_c(&Vector2::new(0.0, 0.0), &Vector2::zeros());
            assert!(rel(b.m_max, 1.1 * m.symmetric_eigenvalues().max()) < 1e-9);
            assert!(b.g_max < 1e-9);
        } else {
            assert!(b.g_max > 1.0);
        }
        let random = derive_bounds(
            &t,
            &DerivedBoundsOptions {
                sampling: iivs::task::BoundsSampling::Random {
                    samples: 500,
                    seed: 1,
                },
                ..Default::default()
            },
        )
        .unwrap();
        assert!(random.m_max <= b.m_max * 1.01 && random.c_max <= b.c_max * 1.05);
    }
}

// ---------------------------------------------------------------------------------------------
// Planar-projectability verdicts for every robot in robots/

#[test]
fn planar_projectability_verdicts() {
    type Case = (
        &'static str,
        &'static str,
        [&'static str; 2],
        Vec<(&'static str, f64)>,
        &'static str,
    );
    let cases: Vec<Case> = vec![
        ("two_link_planar", "ee", ["joint1", "joint2"], vec![], "ok"),
        (
            "double_pendulum",
            "link2",
            ["joint1", "joint2"],
            vec![],
            "DegenerateJacobian",
        ),
        (
            "ur5",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint"],
            vec![],
            "ok",
        ),
        (
            "ur5",
            "tool0",
            ["elbow_joint", "wrist_1_joint"],
            vec![],
            "ok",
        ),
        (
            "ur5",
            "tool0",
            ["shoulder_pan_joint", "wrist_2_joint"],
            vec![],
            "ok",
        ),
        (
            "ur5",
            "tool0",
            ["shoulder_pan_joint", "wrist_2_joint"],
            vec![("shoulder_lift_joint", -std::f64::consts::FRAC_PI_4)],
            "AxesNotParallel",
        ),
        (
            "ur5",
            "tool0",
            ["shoulder_pan_joint", "shoulder_lift_joint"],
            vec![],
            "AxesNotParallel",
        ),
        (
            "ur5",
            "tool0",
            ["wrist_1_joint", "wrist_2_joint"],
            vec![],
            "AxesNotParallel",
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint2", "panda_joint4"],
            vec![],
            "ok",
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint1", "panda_joint2"],
            vec![("panda_joint4", -1.5)],
            "AxesNotParallel",
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint4", "panda_joint6"],
            vec![],
            "ok",
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint1", "panda_joint3"],
            vec![("panda_joint4", -1.5)],
            "DegenerateJacobian",
        ),
        (
            "panda",
            "panda_leftfinger",
            ["panda_joint7", "panda_finger_joint1"],
            vec![("panda_joint4", -1.5)],
            "ok",
        ),
        (
            "panda",
            "panda_leftfinger",
            ["panda_joint6", "panda_finger_joint1"],
            vec![("panda_joint4", -1.5)],
            "PrismaticNotInPlane",
        ),
        // Not listed, panda_joint4 would be locked at 0, outside its limits [-3.07, -0.07].
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint1", "panda_joint3"],
            vec![],
            "LockedOutsideLimits",
        ),
        ("zebra_zero", "marker", ["j2", "j3"], vec![], "ok"),
        ("zebra_zero", "tool", ["j2", "j3"], vec![], "ok"),
        ("zebra_zero", "marker", ["j3", "j5"], vec![], "NotMovedBy"),
        ("zebra_zero", "tool", ["j3", "j5"], vec![], "ok"),
        (
            "zebra_zero",
            "marker",
            ["j1", "j2"],
            vec![],
            "AxesNotParallel",
        ),
        (
            "zebra_zero",
            "marker",
            ["j2", "j4"],
            vec![],
            "AxesNotParallel",
        ),
        (
            "zebra_zero",
            "marker",
            ["j2", "j3"],
            vec![("j1", 0.7), ("j4", 0.5), ("j5", 0.4)],
            "ok",
        ),
        ("zebra_zero", "link1", ["j2", "j3"], vec![], "NotMovedBy"),
    ];
    println!("| robot | end link | active pair | locked (others 0) | verdict |");
    println!("|---|---|---|---|---|");
    let mut mismatches = vec![];
    for (name, end, pair, locks, expected) in cases {
        let m = model(name);
        let mut spec = PlanarTaskSpec::new(end, pair);
        for (j, a) in &locks {
            spec = spec.lock(j, *a);
        }
        let (verdict, detail) = match PlanarTask::new(&m, &spec) {
            Ok(t) => {
                let n = t.normal();
                (
                    "ok".to_string(),
                    format!(
                        "plane normal ({:.3}, {:.3}, {:.3}), e1 ({:.3}, {:.3}, {:.3})",
                        n.x,
                        n.y,
                        n.z,
                        t.plane().e1.x,
                        t.plane().e1.y,
                        t.plane().e1.z
                    ),
                )
            }
            Err(e) => {
                let kind = format!("{e:?}");
                (
                    kind.split([' ', '{', '(']).next().unwrap().to_string(),
                    e.to_string(),
                )
            }
        };
        println!(
            "| {name} | {end} | {} + {} | {locks:?} | {verdict}: {detail} |",
            pair[0], pair[1]
        );
        if verdict != expected {
            mismatches.push(format!(
                "{name} {pair:?} {locks:?}: expected {expected}, got {verdict}"
            ));
        }
    }
    assert!(mismatches.is_empty(), "{mismatches:#?}");
}

#[test]
fn kinematics_kept_per_q_match_a_full_evaluation() {
    // With the dynamics off, evaluate keeps the terms of q and forms dJ/dt from the two partials
    // dJ/dq_k: at every (q, qd) it must equal a fresh full evaluation, also after calls at
    // other configurations through the same workspace.
    // The elbow's axis tilted by 1e-7 rad: planar within the task's tolerance, yet without
    // the closed forms (which would take over from the kept terms).
    let urdf =
        std::fs::read_to_string(format!("{}/robots/ur5.urdf", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let elbow =
        "<origin rpy=\"0.0 0.0 0.0\" xyz=\"0.0 -0.1197 0.425\"/>\n    <axis xyz=\"0 1 0\"/>";
    assert!(urdf.contains(elbow));
    let tilted = urdf.replace(elbow, &elbow.replace("0 1 0", "0 1 1e-7"));
    let m = Model::from_urdf_str(&tilted).unwrap();
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let t = PlanarTask::new(&m, &spec).unwrap();
    assert!(t.closed_form().is_none());
    let mut fast = t.workspace();
    fast.dynamics_terms = false;
    let mut full = t.workspace();
    let mut rng = Lcg(7);
    let mut q = Vector2::new(-0.7, 1.2);
    for k in 0..40 {
        if k % 4 == 0 {
            q = Vector2::new(rng.uniform(-1.5, 0.0), rng.uniform(0.3, 2.5));
        }
        if k % 7 == 3 {
            // Something else through the workspace at another q.
            t.force_to_torque(&mut fast, &Vector2::new(0.1, 0.2), &Vector2::new(1.0, 0.0))
                .unwrap();
        }
        let qd = Vector2::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
        let a = t.evaluate(&mut fast, &q, &qd).unwrap().clone();
        let b = t.evaluate(&mut full, &q, &qd).unwrap();
        assert_eq!(a.q, q);
        assert_eq!(a.qd, qd);
        assert!((a.y - b.y).norm() < 1e-15 && (a.yd - b.yd).norm() < 1e-14);
        assert!(mat_dev(&a.j, &b.j) < 1e-15 && mat_dev(&a.j_inv, &b.j_inv) < 1e-12);
        assert!(
            mat_dev(&a.jdot, &b.jdot) < 1e-13,
            "{k}: {} vs {}",
            a.jdot,
            b.jdot
        );
        assert_eq!((a.det_j, a.sigma_min), (b.det_j, b.sigma_min));
    }
}

/// `planar_pair_candidates` is exactly the axis and chain part of `PlanarTask::new`: on every
/// robot in robots/ and several end links, a pair it leaves out is refused by the task for
/// its axes or its place in the chain, and a pair it keeps is never refused for those reasons
/// (only, if at all, for the motion over the ranges or the Jacobian's rank).
#[test]
fn pair_candidates_are_the_task_axis_conditions() {
    let robots = robot_urdfs();
    let (mut kept, mut left_out) = (0, 0);
    for path in robots {
        let m = Model::from_urdf_file(&path).unwrap();
        for frame in 0..m.frames.len() {
            let end = m.frames[frame].name.clone();
            let candidates = iivs::task::planar_pair_candidates(&m, frame, 1e-4);
            for a in 0..m.nv() {
                for b in a + 1..m.nv() {
                    let pair = [m.joints[a].name.as_str(), m.joints[b].name.as_str()];
                    // The candidates are those at the other joints' 0, as this task's locks.
                    let r = PlanarTask::new(&m, &PlanarTaskSpec::new(&end, pair));
                    if matches!(r, Err(TaskError::LockedOutsideLimits { listed: false, .. })) {
                        continue; // a 0 outside a joint's limits: refused before any axis check
                    }
                    let axis_or_chain = matches!(
                        r,
                        Err(TaskError::AxesNotParallel { .. }
                            | TaskError::PrismaticNotInPlane { .. }
                            | TaskError::PrismaticAxesParallel { .. }
                            | TaskError::NotMovedBy { .. })
                    );
                    let listed = candidates.contains(&[a, b]);
                    assert_eq!(listed, !axis_or_chain, "{}: {end}: {pair:?}: {r:?}", m.name);
                    if listed {
                        kept += 1;
                    } else {
                        left_out += 1;
                    }
                }
            }
        }
    }
    // Both sides are exercised (128 kept and 718 left out when written).
    assert!(
        kept > 50 && left_out > 4 * kept,
        "{kept} kept, {left_out} left out"
    );
}

// ---------------------------------------------------------------------------------------------
// Derived bounds on ranges and models past double precision

/// A revolute-prismatic arm: joint 1 about z, joint 2 along the first link (x), link 2's mass at
/// the slider. `M_11 = 0.03 + (0.2 + d)^2` (izz of both links 0.01, link 1's 1 kg at 0.1 m),
/// `M_22 = 1`: the largest eigenvalue over d in [0, 1] is at d = 1, 1.47.
fn slider(upper: &str) -> Model {
    let text = format!(
        r#"<robot name="rp">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="{upper}" effort="1" velocity="1"/></joint>
  <joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.1 0 0"/></joint>
</robot>"#
    );
    Model::from_urdf_str(&text).unwrap()
}

/// A sampled value that is not finite (here: a body of f64::MAX kg, which only a model built in
/// code can hold) must fail the derivation, not drop out of the maxima: `NaN > m_max` is false,
/// and the bounds came out as those of the finite samples, or 0. So must a margin of inf and a
/// range whose width overflows (which made the grid NaN and random draws panic).
#[test]
fn derived_bounds_refuse_what_they_cannot_bound() {
    let spec = PlanarTaskSpec::new("tip", ["j1", "j2"]);
    let t = PlanarTask::new(&slider("1"), &spec).unwrap();
    let b = derive_bounds(&t, &DerivedBoundsOptions::default()).unwrap();
    assert!(rel(b.m_max, 1.1 * 1.47) < 1e-12, "{}", b.m_max);

    let mut heavy = slider("1");
    heavy.inertias[1].mass = f64::MAX;
    let t = PlanarTask::new(&heavy, &spec).unwrap();
    let e = derive_bounds(&t, &DerivedBoundsOptions::default()).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");

    let e = derive_bounds(
        &t,
        &DerivedBoundsOptions {
            margin: f64::INFINITY,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("margin"), "{e}");

    let t = PlanarTask::new(&slider("1"), &spec).unwrap();
    for sampling in [
        iivs::task::BoundsSampling::Grid { per_joint: 5 },
        iivs::task::BoundsSampling::Random {
            samples: 5,
            seed: 1,
        },
    ] {
        let options = DerivedBoundsOptions {
            sampling,
            range: Some(vec![[-1.0, 1.0], [-1e308, 1e308]]),
            ..Default::default()
        };
        let e = std::panic::catch_unwind(|| derive_bounds(&t, &options))
            .expect("no panic")
            .unwrap_err();
        assert!(e.to_string().contains("range"), "{sampling:?}: {e}");
    }
}
