//! Inverse kinematics of k-joint planar tasks (issue 37, `RedundantTask::inverse_kinematics`):
//! on the UR5, Panda and Zebra Zero three-joint tasks, a reachable target is reached to 1e-9 m
//! within the joint limits at the solution nearest the seed (no farther from it than the
//! configuration the target was made from, and with no null-space part left in `q - seed`),
//! from a far seed too; with two joints it is the two-joint solver's solution; a target out
//! of reach and bad input are refused.

mod common;

use common::*;
use iivs::task::{PlanarTask, PlanarTaskSpec, RedundantTask, RedundantTaskSpec, TaskError};
use iivs::Model;
use nalgebra::{DVector, Matrix2xX, Vector2};

fn three_joint_tasks() -> Vec<(&'static str, RedundantTask)> {
    [
        (
            "ur5",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint2", "panda_joint4", "panda_joint6"],
        ),
        ("zebra_zero", "tool", ["j2", "j3", "j5"]),
    ]
    .into_iter()
    .map(|(robot, end, active)| {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let spec = RedundantTaskSpec::new(end, &active).with_valid_locks(&model);
        (robot, RedundantTask::new(&model, &spec).unwrap())
    })
    .collect()
}

/// A configuration inside the limits (cut to one turn), a tenth of each range from its ends.
fn inner_configuration(task: &RedundantTask, rng: &mut Lcg) -> DVector<f64> {
    DVector::from_fn(task.k(), |i, _| {
        let (lo, hi) = task.limits(i);
        let (lo, hi) = (lo.max(-3.0), hi.min(3.0));
        let margin = 0.1 * (hi - lo);
        rng.uniform(lo + margin, hi - margin)
    })
}

fn position(task: &RedundantTask, q: &DVector<f64>) -> Vector2<f64> {
    task.position(&mut task.workspace(), q).unwrap()
}

fn within_limits(task: &RedundantTask, q: &DVector<f64>) -> bool {
    (0..task.k()).all(|i| {
        let (lo, hi) = task.limits(i);
        lo <= q[i] && q[i] <= hi
    })
}

/// The Jacobian at q, if J is not singular there.
fn jacobian(task: &RedundantTask, q: &DVector<f64>) -> Option<Matrix2xX<f64>> {
    let zero = DVector::zeros(task.k());
    let mut ws = task.workspace();
    task.evaluate(&mut ws, q, &zero).ok().map(|st| st.j.clone())
}

/// `|(I - J^+ J) v| / |v|`.
fn null_fraction(j: &Matrix2xX<f64>, v: &DVector<f64>) -> f64 {
    let inv = (j * j.transpose()).try_inverse().unwrap();
    let part = v - j.transpose() * (inv * (j * v));
    part.norm() / v.norm().max(1e-300)
}

#[test]
fn a_reachable_target_is_reached_at_the_solution_nearest_the_seed() {
    let mut rng = Lcg(0x1c_5eed);
    for (robot, task) in three_joint_tasks() {
        let mut checked_null = 0;
        for trial in 0..25 {
            let q_true = inner_configuration(&task, &mut rng);
            let target = position(&task, &q_true);
            let seed = &q_true + DVector::from_vec(rng.vec(task.k(), -0.05, 0.05));
            let q = task.inverse_kinematics(&target, &seed).unwrap();
            let residual = (position(&task, &q) - target).norm();
            assert!(residual <= 1e-9, "{robot} #{trial}: residual {residual:e}");
            assert!(
                within_limits(&task, &q),
                "{robot} #{trial}: {q:?} outside the limits"
            );
            let (got, known) = ((&q - &seed).norm(), (&q_true - &seed).norm());
            assert!(
                got <= known + 1e-9,
                "{robot} #{trial}: {got} from the seed, a solution at {known}"
            );
            // The first-order condition of the nearest solution: no null-space part left.
            let Some(j) = jacobian(&task, &q) else {
                continue;
            };
            let fraction = null_fraction(&j, &(&q - &seed));
            assert!(
                fraction <= 1e-6,
                "{robot} #{trial}: null-space part {fraction:e}"
            );
            checked_null += 1;
        }
        assert!(
            checked_null >= 20,
            "{robot}: {checked_null} null-space checks"
        );
    }
}

#[test]
fn a_seed_far_from_the_target_still_reaches_it() {
    let mut rng = Lcg(0xfa2_5eed);
    for (robot, task) in three_joint_tasks() {
        // The middle of every joint's range (cut to one turn).
        let seed = DVector::from_fn(task.k(), |i, _| {
            let (lo, hi) = task.limits(i);
            0.5 * (lo.max(-3.0) + hi.min(3.0))
        });
        for trial in 0..15 {
            let target = position(&task, &inner_configuration(&task, &mut rng));
            let q = task.inverse_kinematics(&target, &seed).unwrap();
            let residual = (position(&task, &q) - target).norm();
            assert!(residual <= 1e-9, "{robot} #{trial}: residual {residual:e}");
            assert!(within_limits(&task, &q), "{robot} #{trial}");
        }
    }
}

#[test]
fn with_two_joints_it_is_the_two_joint_solution() {
    let model = Model::from_urdf_file(robot_path("two_link_planar")).unwrap();
    let pair = ["joint1", "joint2"];
    let planar = PlanarTask::new(&model, &PlanarTaskSpec::new("ee", pair)).unwrap();
    let task = RedundantTask::new(&model, &RedundantTaskSpec::new("ee", &pair)).unwrap();
    let mut rng = Lcg(0x2_5eed);
    for trial in 0..20 {
        // Elbow bent one way, away from the stretched (singular) arm.
        let q_true = DVector::from_vec(vec![rng.uniform(-2.5, 2.5), rng.uniform(0.3, 2.5)]);
        let target = position(&task, &q_true);
        let seed = &q_true + DVector::from_vec(rng.vec(2, -0.2, 0.2));
        let q = task.inverse_kinematics(&target, &seed).unwrap();
        let q2 = planar
            .inverse_kinematics(&target, &Vector2::new(seed[0], seed[1]))
            .unwrap();
        let gap = (Vector2::new(q[0], q[1]) - q2).amax();
        assert!(gap <= 1e-8, "#{trial}: {q:?} against {q2:?}");
        assert!((&q - &q_true).amax() <= 1e-8, "#{trial}: the seed's branch");
    }
}

#[test]
fn a_target_out_of_reach_and_bad_input_are_refused() {
    let (_, task) = three_joint_tasks().remove(0);
    let seed = DVector::from_vec(vec![-1.2, 1.6, -1.9]);
    match task.inverse_kinematics(&Vector2::new(10.0, 10.0), &seed) {
        Err(TaskError::IkFailed {
            residual, reason, ..
        }) => {
            assert!(residual > 5.0, "{residual}");
            assert!(reason.contains("out of reach"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let target = position(&task, &seed);
    let short = DVector::from_vec(vec![0.1, 0.2]);
    assert!(matches!(
        task.inverse_kinematics(&target, &short),
        Err(TaskError::WrongLength {
            what: "seed",
            expected: 3,
            got: 2
        })
    ));
    let nan = Vector2::new(f64::NAN, 0.0);
    assert!(matches!(
        task.inverse_kinematics(&nan, &seed),
        Err(TaskError::NonFinite("target"))
    ));
    let bad_seed = DVector::from_vec(vec![0.1, f64::INFINITY, 0.0]);
    assert!(matches!(
        task.inverse_kinematics(&target, &bad_seed),
        Err(TaskError::NonFinite("seed"))
    ));
    // A seed outside the limits is clamped into them, and the solution lies within them.
    let (lo, _) = task.limits(0);
    let outside = DVector::from_vec(vec![lo - 1.0, 1.6, -1.9]);
    let q = task.inverse_kinematics(&target, &outside).unwrap();
    assert!(within_limits(&task, &q) && (position(&task, &q) - target).norm() <= 1e-9);
}
