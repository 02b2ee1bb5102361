//! The kinematic law on a redundant velocity-controlled arm (issue 37, item 3):
//! qd = J^+_d v + (I - J^+ J) qd_0. The null-space motion leaves the end link's velocity alone,
//! the damped pseudo-inverse is the pseudo-inverse at d = 0 and J^-1 for two joints, and the
//! law tracks on the three-joint tasks of an ideal velocity-controlled arm (qd = the command)
//! with the joints inside their limits.

mod common;

use common::*;
use iivs::control::{
    damped_motion, DesiredTrajectory, Ellipse, Form, IiOptions, PostureLaw, RedundantKinematic,
    VisualState,
};
use iivs::task::{RedundantTask, RedundantTaskSpec};
use iivs::vision::Camera;
use iivs::Model;
use nalgebra::{DVector, Matrix2, Vector2};

const K: usize = 3;
const N: usize = K + VisualState::DIM;
const RADII: [f64; 2] = [0.05, 0.03];

const CASES: [(&str, &str, [&str; K], [f64; K]); 3] = [
    (
        "ur5",
        "tool0",
        ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
        [-1.0, 1.5, -0.5],
    ),
    (
        "panda",
        "panda_hand_tcp",
        ["panda_joint2", "panda_joint4", "panda_joint6"],
        [0.3, -1.8, 1.5],
    ),
    ("zebra_zero", "tool", ["j2", "j3", "j5"], [0.8, -0.9, 0.3]),
];

fn task(robot: &str, end: &str, active: &[&str]) -> RedundantTask {
    let model = Model::from_urdf_file(robot_path(robot)).unwrap();
    let spec = RedundantTaskSpec::new(end, active).with_valid_locks(&model);
    RedundantTask::new(&model, &spec).unwrap()
}

#[test]
fn null_space_motion_leaves_the_task_velocity_alone() {
    let mut rng = Lcg(0x00d15);
    for (robot, end, active, _) in CASES {
        let task = task(robot, end, &active);
        let mut ws = task.workspace();
        for _ in 0..50 {
            let q = DVector::from_fn(K, |i, _| {
                let (lo, hi) = task.limits(i);
                rng.uniform(lo.max(-3.0), hi.min(3.0))
            });
            let Ok(st) = task.evaluate(&mut ws, &q, &DVector::zeros(K)) else {
                continue;
            };
            let v = Vector2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
            let qd0 = DVector::from_vec(rng.vec(K, -2.0, 2.0));
            let (motion, null) = damped_motion(&st.j, 0.0, &v, &qd0).unwrap();
            let scale = st.sigma_max / st.sigma_min;
            // J (I - J^+ J) qd_0 = 0 and J J^+ v = v.
            assert!(
                (&st.j * &null).norm() <= 1e-12 * scale * qd0.norm(),
                "{robot}"
            );
            assert!(
                (&st.j * &motion - v).norm() <= 1e-12 * scale * v.norm(),
                "{robot}"
            );
            assert!(
                null.norm() > 1e-6,
                "{robot}: no null-space motion: the check tests nothing"
            );
            // The pseudo-inverse is the least-norm solution: J^+ v is orthogonal to the null space.
            assert!(motion.dot(&null).abs() <= 1e-10 * motion.norm() * null.norm().max(1.0));
            // Damping shortens the motion and leaves a residual of d^2 (J J^T + d^2)^-1 v.
            let d = 0.1;
            let (damped, _) = damped_motion(&st.j, d, &v, &qd0).unwrap();
            assert!(damped.norm() <= motion.norm() * (1.0 + 1e-12));
            let jjt: Matrix2<f64> = &st.j * st.j.transpose();
            let residual = (jjt + Matrix2::identity() * d * d).try_inverse().unwrap() * v * d * d;
            assert!((v - &st.j * &damped - residual).norm() <= 1e-12 * v.norm().max(1.0));
        }
    }
    // Two joints, d = 0: J^-1 v, and no null space.
    let two = task("ur5", "tool0", &["shoulder_lift_joint", "elbow_joint"]);
    let q = DVector::from_vec(vec![-1.0, 1.5]);
    let st = two
        .evaluate(&mut two.workspace(), &q, &DVector::zeros(2))
        .unwrap()
        .clone();
    let v = Vector2::new(0.3, -0.2);
    let (motion, null) =
        damped_motion(&st.j, 0.0, &v, &DVector::from_vec(vec![1.0, -1.0])).unwrap();
    let j2 = Matrix2::from_fn(|r, c| st.j[(r, c)]);
    let expect = j2.try_inverse().unwrap() * v;
    assert!((motion[0] - expect.x).abs() + (motion[1] - expect.y).abs() <= 1e-12);
    assert!(null.norm() <= 1e-12);
}

/// An ideal velocity-controlled arm (qd = the command) under the law: tracks, inside the limits.
#[test]
fn three_joint_kinematic_law_tracks_on_a_velocity_controlled_arm() {
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    for (robot, end, active, q0) in CASES {
        let task = task(robot, end, &active);
        let q0v = DVector::from_row_slice(&q0);
        let mut ws = task.workspace();
        let y0 = task.position(&mut ws, &q0v).unwrap();
        let centre = camera.project(&y0) - Vector2::new(RADII[0], 0.0);
        let ellipse = Ellipse::new(centre, Vector2::from(RADII), 0.5, 0.0).unwrap();
        let desired = DesiredTrajectory::with_rate(ellipse, 1.0).unwrap().boxed();
        let servo = IiOptions {
            gamma: Matrix2::identity() * 8e-3,
            lambda_f: 10.0,
            form: Form::Kinematic,
            theta_hat0: camera.theta_star() * 0.8,
            ..IiOptions::paper_section_v()
        };
        let limits: Vec<(f64, f64)> = (0..K).map(|i| task.limits(i)).collect();
        let posture = PostureLaw::new(q0v.clone(), 1.0, 1.0)
            .unwrap()
            .with_limits(limits.clone(), 0.2, 5.0)
            .unwrap();
        let mut law = RedundantKinematic::new(task.clone(), desired, servo, 0.01, posture).unwrap();
        let x0 = law.initial_state(0.0, &camera.project(&y0));
        let mut state = [0.0; N];
        state[..K].copy_from_slice(&q0);
        state[K..].copy_from_slice(&x0.to_array());
        let mut pws = task.workspace();
        let mut f = |t: f64, s: &[f64], ds: &mut [f64]| -> Result<(), String> {
            let q = DVector::from_row_slice(&s[..K]);
            let x = VisualState::from_slice(&s[K..]);
            let y_c = camera.project(&task.position(&mut pws, &q).map_err(|e| e.to_string())?);
            let qd = law
                .joint_velocity(t, &x, &q, &y_c)
                .map_err(|e| e.to_string())?;
            ds[..K].copy_from_slice(qd.as_slice());
            ds[K..].copy_from_slice(&law.derivatives(t, &x, &y_c).to_array());
            Ok(())
        };
        let (h, duration) = (1e-3, 30.0);
        let (mut last_quarter, mut margin) = (0.0f64, f64::INFINITY);
        let mut qws = task.workspace();
        for n in 0..(duration / h) as usize {
            let t = n as f64 * h;
            iivs::ode::rk4_step(t, &mut state, h, &mut f).unwrap();
            let q = DVector::from_row_slice(&state[..K]);
            for (i, &(lo, hi)) in limits.iter().enumerate() {
                margin = margin.min(q[i] - lo).min(hi - q[i]);
            }
            if t + h >= 0.75 * duration {
                let x = VisualState::from_slice(&state[K..]);
                let y_c = camera.project(&task.position(&mut qws, &q).unwrap());
                last_quarter = last_quarter.max((y_c - x.ystar_c).norm());
            }
        }
        println!(
            "{robot}: last-quarter |e_c| {last_quarter:.3e}, smallest limit distance {margin:.3}"
        );
        assert!(last_quarter < 0.1 * RADII[1], "{robot}: {last_quarter:.3e}");
        assert!(margin > 0.0, "{robot}: a joint left its limits");
    }
}
