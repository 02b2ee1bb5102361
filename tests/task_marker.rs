//! The marker point of a planar task (issue 33, `robot.marker`, `PlanarTaskSpec::marker`): y,
//! J, dJ/dt and the task model (25) are those of a point fixed in the end link's frame,
//! checked against the full model's own forward kinematics of that point (the link's
//! placement applied to the marker), finite differences of y and J, and H = J^-T M J^-1,
//! W = J^-T G of (25) with the joint-space M and G (which do not depend on the point).

use iivs::algorithms::{forward_kinematics, frame_placement};
use iivs::multibody::Data;
use iivs::nalgebra::{Matrix2, Vector2, Vector3};
use iivs::task::{PlanarTask, PlanarTaskSpec, TaskError};
use iivs::Model;

mod common;

/// The marker's in-plane coordinates from the full model: the link's world placement applied
/// to the marker, projected on the task's plane.
fn reference_y(
    model: &Model,
    task: &PlanarTask,
    q: &Vector2<f64>,
    marker: &Vector3<f64>,
) -> Vector2<f64> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &task.full_configuration(q)).unwrap();
    let frame = model.frame_id(task.end_link()).unwrap();
    let p = frame_placement(model, &data, frame)
        .unwrap()
        .act_point(marker);
    task.project(&p)
}

fn jacobian_by_differences(task: &PlanarTask, q: &Vector2<f64>) -> Matrix2<f64> {
    let mut ws = task.workspace();
    let h = 1e-6;
    let mut j = Matrix2::zeros();
    for k in 0..2 {
        let mut dq = Vector2::zeros();
        dq[k] = h;
        let (p, m) = (
            task.position(&mut ws, &(q + dq)).unwrap(),
            task.position(&mut ws, &(q - dq)).unwrap(),
        );
        j.set_column(k, &((p - m) / (2.0 * h)));
    }
    j
}

fn close(a: &Matrix2<f64>, b: &Matrix2<f64>, tol: f64, what: &str) {
    assert!(
        (a - b).norm() <= tol * (1.0 + b.norm()),
        "{what}: {a} against {b}"
    );
}

/// Both evaluation paths (the spatial algorithms with per-link terms, and the closed forms of
/// parallel axes) at a few states of UR5's shoulder-elbow plane and the two-link arm.
#[test]
fn a_marker_is_a_point_fixed_in_the_end_link() {
    let cases = [
        (
            "ur5",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint"],
            [0.03, -0.12, 0.08],
        ),
        (
            "two_link_planar",
            "ee",
            ["joint1", "joint2"],
            [0.05, 0.02, 0.0],
        ),
    ];
    for (robot, link, active, marker) in cases {
        let model = Model::from_urdf_file(common::robot_path(robot)).unwrap();
        let plain = PlanarTask::new(&model, &PlanarTaskSpec::new(link, active)).unwrap();
        let spec = PlanarTaskSpec::new(link, active).with_marker(marker);
        let task = PlanarTask::new(&model, &spec).unwrap();
        assert_eq!(task.marker(), marker);
        let m = Vector3::from(marker);
        for (q, qd) in [([0.3, 1.1], [0.7, -0.4]), ([-0.8, 0.5], [-1.2, 0.9])] {
            let (q, qd) = (Vector2::from(q), Vector2::from(qd));
            for per_body in [true, false] {
                let (mut ws, mut wp) = (task.workspace(), plain.workspace());
                (ws.per_body_terms, wp.per_body_terms) = (per_body, per_body);
                let st = task.evaluate(&mut ws, &q, &qd).unwrap().clone();
                let origin = plain.evaluate(&mut wp, &q, &qd).unwrap().clone();
                let y = reference_y(&model, &task, &q, &m);
                assert!((st.y - y).norm() < 1e-12, "{robot}: y {} against {y}", st.y);
                assert!(
                    (st.y - origin.y).norm() > 1e-3,
                    "{robot}: the marker moved y"
                );
                let j = jacobian_by_differences(&task, &q);
                close(&st.j, &j, 1e-7, "J");
                assert!((st.yd - j * qd).norm() < 1e-6 * (1.0 + qd.norm()));
                // dJ/dt = d/dh J(q + h qd) at h = 0.
                let h = 1e-5;
                let jd = (jacobian_by_differences(&task, &(q + qd * h))
                    - jacobian_by_differences(&task, &(q - qd * h)))
                    / (2.0 * h);
                close(&st.jdot, &jd, 1e-4, "dJ/dt");
                // (25): the joint-space terms are the link's whatever point is controlled.
                close(&st.m, &origin.m, 1e-12, "M");
                let inv = st.j.try_inverse().unwrap();
                close(&st.h, &(inv.transpose() * origin.m * inv), 1e-9, "H");
                let w = inv.transpose() * origin.g;
                assert!((st.w - w).norm() <= 1e-9 * (1.0 + w.norm()), "W");
                let d = inv.transpose() * (origin.c - origin.m * inv * st.jdot) * inv;
                close(&st.d, &d, 1e-9, "D");
            }
        }
    }
}

/// The double pendulum's link2 has its origin on joint2's axis: that task is refused with the
/// joint named; a marker at link2's centre of mass makes it regular. A marker that is not
/// finite is refused.
#[test]
fn a_marker_off_the_axis_makes_the_double_pendulum_a_task() {
    let model = Model::from_urdf_file(common::robot_path("double_pendulum")).unwrap();
    let spec = PlanarTaskSpec::new("link2", ["joint1", "joint2"]);
    match PlanarTask::new(&model, &spec) {
        Err(TaskError::DegenerateJacobian { still, .. }) => {
            assert_eq!(still.as_deref(), Some("joint2"))
        }
        other => panic!("{other:?}"),
    }
    let task = PlanarTask::new(
        &model,
        &spec.clone().with_marker([-0.0050107, 0.0, 0.10088]),
    )
    .unwrap();
    let mut ws = task.workspace();
    let st = task
        .evaluate(&mut ws, &Vector2::new(0.4, 0.6), &Vector2::zeros())
        .unwrap();
    // joint2's column: the marker's distance from its axis (x), 0.10088 m.
    assert!((st.j.column(1).norm() - 0.10088).abs() < 1e-9, "{}", st.j);
    for bad in [[f64::NAN, 0.0, 0.0], [0.0, f64::INFINITY, 0.0]] {
        let e = PlanarTask::new(&model, &spec.clone().with_marker(bad)).unwrap_err();
        assert!(e.to_string().contains("marker"), "{e}");
    }
}
