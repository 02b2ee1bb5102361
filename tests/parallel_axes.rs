//! The closed forms of a planar task with parallel joint axes (`iivs::task::ParallelAxes`)
//! against the spatial algorithms, and the models that must not get them.

use iivs::task::{PlanarTask, PlanarTaskSpec};
use iivs::Model;
use nalgebra::Vector2;

fn task(urdf: &str, end: &str, active: [&str; 2], locked: &[(&str, f64)]) -> PlanarTask {
    let model = Model::from_urdf_str(urdf).unwrap();
    let spec = locked
        .iter()
        .fold(PlanarTaskSpec::new(end, active), |s, (j, a)| s.lock(j, *a));
    PlanarTask::new(&model, &spec).unwrap()
}

fn two_link() -> PlanarTask {
    let urdf = include_str!("../robots/two_link_planar.urdf");
    task(urdf, "ee", ["joint1", "joint2"], &[])
}

/// The Zebra Zero's shoulder and elbow (axes +y and -y: sigma = -1), the wrist bent.
fn zebra() -> PlanarTask {
    let urdf = include_str!("../robots/zebra_zero.urdf");
    let locked = [("j1", 0.4), ("j4", -0.3), ("j5", 0.7)];
    task(urdf, "link6", ["j2", "j3"], &locked)
}

/// The closed forms against the spatial algorithms at points none of the fit's, every
/// field of the task state (the per-link terms force the spatial path).
fn assert_matches(task: &PlanarTask) {
    let closed = task.closed_form().expect("the axes are parallel");
    let (mut spatial_ws, mut closed_ws) = (task.workspace(), task.workspace());
    closed_ws.per_body_terms = false;
    for (q, qd) in [((0.3, -1.1), (2.0, -0.7)), ((-2.5, 2.9), (-5.0, 9.0))] {
        let (q, qd) = (Vector2::new(q.0, q.1), Vector2::new(qd.0, qd.1));
        let s = task.evaluate(&mut spatial_ws, &q, &qd).unwrap();
        let c = task.evaluate(&mut closed_ws, &q, &qd).unwrap();
        let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale;
        let pairs = [
            (s.m.as_slice(), c.m.as_slice()),
            (s.c.as_slice(), c.c.as_slice()),
            (s.g.as_slice(), c.g.as_slice()),
            (s.h.as_slice(), c.h.as_slice()),
            (s.d.as_slice(), c.d.as_slice()),
            (s.w.as_slice(), c.w.as_slice()),
            (s.j.as_slice(), c.j.as_slice()),
            (s.jdot.as_slice(), c.jdot.as_slice()),
            (s.j_inv.as_slice(), c.j_inv.as_slice()),
            (s.y.as_slice(), c.y.as_slice()),
            (s.yd.as_slice(), c.yd.as_slice()),
            (s.position.as_slice(), c.position.as_slice()),
            (s.o_s.as_slice(), c.o_s.as_slice()),
            (s.o_sdot.as_slice(), c.o_sdot.as_slice()),
            (s.a_gravity.as_slice(), c.a_gravity.as_slice()),
        ];
        for (k, (a, b)) in pairs.iter().enumerate() {
            let scale = a.iter().fold(1e-3f64, |m, x| m.max(x.abs()));
            let ok = a.iter().zip(b.iter()).all(|(x, y)| close(*x, *y, scale));
            assert!(ok, "term {k} at q {q:?}: {a:?} vs {b:?}");
        }
        assert!(close(s.det_j, c.det_j, s.det_j.abs()));
        assert!(close(s.sigma_min, c.sigma_min, s.sigma_max));
        // The light entry points agree with the state.
        let (y, yd) = closed.position_velocity(&q, &qd);
        assert_eq!((closed.position(&q), y, yd), (c.y, c.y, c.yd));
        let (m, h) = closed.dynamics(&q, &qd);
        assert_eq!(m, c.m);
        assert!((h - (c.c * qd + c.g)).amax() <= 1e-13 * h.amax().max(1.0));
        assert_eq!(closed.gravity(&q), c.g);
        let k = closed.kinematics(&q, &qd);
        assert_eq!((k.position, k.y, k.yd), (c.position, c.y, c.yd));
        assert_eq!((k.j, k.jdot), (c.j, c.jdot));
        // The kinematics-only evaluation: the same kinematic terms as the full one.
        let mut kin_ws = task.workspace();
        kin_ws.per_body_terms = false;
        let kin = task.evaluate_kinematics(&mut kin_ws, &q, &qd).unwrap();
        assert_eq!((kin.y, kin.yd, kin.j, kin.jdot), (c.y, c.yd, c.j, c.jdot));
        assert_eq!(
            (kin.j_inv, kin.det_j, kin.sigma_min),
            (c.j_inv, c.det_j, c.sigma_min)
        );
        // The plant's forward dynamics from them, against ABA on the same model.
        let tau = Vector2::new(0.7, -0.4) * c.m.amax();
        let qdd = task
            .forward_dynamics(&mut closed_ws, &q, &qd, &tau)
            .unwrap();
        let mut data = iivs::Data::new(task.model());
        let aba = iivs::algorithms::aba(
            task.model(),
            &mut data,
            q.as_slice(),
            qd.as_slice(),
            tau.as_slice(),
        )
        .unwrap();
        assert!(
            (qdd - Vector2::new(aba[0], aba[1])).amax() <= 1e-11 * qdd.amax(),
            "{qdd} {aba}"
        );
    }
}

#[test]
fn the_closed_forms_match_the_spatial_algorithms_off_the_fit_points() {
    assert_matches(&two_link());
    assert_matches(&zebra());
}

/// A two-joint arm: joint `turn` about z, then joint `second` of `kind` along `axis`.
fn arm(kind: &str, axis: &str) -> PlanarTask {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
            <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
        )
    };
    let urdf = format!(
        r#"<robot name="rp"><link name="base"/>{}{}
        <joint name="turn" type="revolute"><parent link="base"/><child link="arm"/>
          <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
        <joint name="second" type="{kind}"><parent link="arm"/><child link="slider"/>
          <origin xyz="0.3 0 0"/><axis xyz="{axis}"/>
          <limit lower="-0.2" upper="0.2" effort="10" velocity="1"/></joint>
        <link name="tip"/><joint name="tip_joint" type="fixed"><parent link="slider"/>
          <child link="tip"/><origin xyz="0.2 0.05 0"/></joint></robot>"#,
        link("arm"),
        link("slider")
    );
    task(&urdf, "tip", ["turn", "second"], &[])
}

#[test]
fn a_prismatic_joint_gets_no_closed_form() {
    assert_eq!(arm("prismatic", "1 0 0").closed_form(), None);
}

#[test]
fn axes_a_microradian_apart_get_no_closed_form() {
    // Parallel within the task's tolerance (1e-4 rad), not to round-off.
    assert!(arm("revolute", "0 0 1").closed_form().is_some());
    assert_eq!(arm("revolute", "0 1e-6 1").closed_form(), None);
    assert!(arm("continuous", "0 0 -1").closed_form().is_some());
    assert!(arm("revolute", "0 0 -1").closed_form().is_some());
}

/// The example's setting: the plane's origin moved to a point of the arm, links 1.2 times
/// heavier, gravity in the plane (UR5's shoulder and elbow).
#[test]
fn the_closed_forms_hold_with_a_moved_plane_and_scaled_links() {
    for (file, end, active) in [
        ("two_link_planar.urdf", "ee", ["joint1", "joint2"]),
        ("ur5.urdf", "tool0", ["shoulder_lift_joint", "elbow_joint"]),
    ] {
        let urdf = std::fs::read_to_string(format!("{}/robots/{file}", env!("CARGO_MANIFEST_DIR")));
        let model = Model::from_urdf_str(&urdf.unwrap()).unwrap();
        let spec = PlanarTaskSpec::new(end, active);
        let task = PlanarTask::new(&model, &spec).unwrap();
        let mut plane = *task.plane();
        let q0 = Vector2::new(0.4, 1.1);
        plane.origin = task.lift(&task.position(&mut task.workspace(), &q0).unwrap());
        let heavier = model.with_scaled_links(|_| 1.2).unwrap();
        assert_matches(&PlanarTask::new(&heavier, &spec.with_plane(plane)).unwrap());
    }
}
