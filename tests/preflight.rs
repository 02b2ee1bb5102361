//! Curves anchored at the start (`reference.anchor = "start"`) and the pre-flight checks of a
//! scenario (locks within limits, gravity within the effort limits, a reachable curve, the
//! start's distance from the curve, the default divergence limit), against references that
//! share no code with the checks: the camera matrix of (71) written out, the task's forward
//! kinematics, the URDF's limits read by hand.

use std::path::Path;

use iivs::nalgebra::{Matrix2, Vector2};
use iivs::sim::scenario::{Anchor, ReferenceSection};
use iivs::sim::{RunControl, Scenario, Status};
use iivs::task::{PlanarTask, PlanarTaskSpec, TaskError};

mod common;

/// scenarios/ur5_planar.toml with `--set` overrides.
fn ur5_with(sets: &[&str]) -> Result<Scenario, iivs::sim::ScenarioError> {
    let sets: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Scenario::from_file(&common::repo_path("scenarios/ur5_planar.toml"), &sets)
}

fn ur5(sets: &[&str]) -> Scenario {
    ur5_with(sets).unwrap()
}

/// The loop built, started and pre-flight checked, as `simulate` does before the run.
fn preflight(s: &Scenario) -> Result<Vec<String>, iivs::sim::ScenarioError> {
    let plan = iivs::sim::Plan::new(s)?;
    let mut lp = plan.closed_loop()?;
    lp.initial_state(&plan)?;
    lp.preflight(&plan);
    Ok(lp.warnings)
}

fn refusal(s: &Scenario) -> String {
    preflight(s).unwrap_err().to_string()
}

fn warnings(s: &Scenario) -> Vec<String> {
    preflight(s).unwrap()
}

/// K_p of (71), written out: [cos phi, sin phi; -h sin phi, h cos phi].
fn kp71(phi: f64, h: f64) -> Matrix2<f64> {
    Matrix2::new(phi.cos(), phi.sin(), -h * phi.sin(), h * phi.cos())
}

/// The UR5's tool in the plane at q0, from the task's forward kinematics.
fn ur5_y(q0: [f64; 2]) -> Vector2<f64> {
    let model = iivs::Model::from_urdf_file(common::robot_path("ur5")).unwrap();
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let task = PlanarTask::new(&model, &spec).unwrap();
    task.position(&mut task.workspace(), &Vector2::from(q0))
        .unwrap()
}

#[test]
fn an_anchored_ellipse_starts_at_the_first_image_point_for_any_camera() {
    let base = [
        "reference.anchor=\"start\"",
        "reference.phase=0.7",
        "sim.duration=0.05",
    ];
    let s = ur5(&base);
    let ReferenceSection::Ellipse { centre, anchor, .. } = &s.reference else {
        panic!("an ellipse")
    };
    assert_eq!((*centre, *anchor), (Some([0.52, -0.05]), Anchor::Start));
    for (phi, h, q0) in [
        (0.5, 0.5, [-1.0, 1.5]),
        (-0.6, 2.0, [-1.2, 1.2]),
        (0.3, 1.0, [-0.8, 1.9]),
    ] {
        let (phi_s, h_s, q_s) = (
            format!("camera.phi={phi}"),
            format!("camera.h={h}"),
            format!("robot.q0=[{}, {}]", q0[0], q0[1]),
        );
        let mut sets = base.to_vec();
        sets.extend(["reference.centre=[0.0, 0.0]", &phi_s, &h_s, &q_s]);
        let s = ur5(&sets);
        // The point at t = 0 of centre + [r_x cos(omega t + phase), r_y sin(omega t + phase)]
        // is y_c(0) = K_p y(q0): the centre is y_c(0) - (r_x cos 0.7, r_y sin 0.7).
        let yc0 = kp71(phi, h) * ur5_y(q0);
        let resolved = iivs::sim::anchor::anchored(&s).unwrap();
        let ReferenceSection::Ellipse { centre, radii, .. } = &resolved.reference else {
            panic!("an ellipse")
        };
        let expected = yc0 - Vector2::new(radii[0] * 0.7f64.cos(), radii[1] * 0.7f64.sin());
        let c = Vector2::from(centre.unwrap());
        assert!((c - expected).norm() < 1e-12, "{c} vs {expected}");
        // The run's first row: y*_c(0) = r(0) = y_c(0), so e_c(0) = 0.
        let out = iivs::sim::simulate(&s, &RunControl::default()).unwrap();
        let ec = |k: &str| out.records.column(k).unwrap()[0];
        assert!(ec("ec1").hypot(ec("ec2")) < 1e-12, "phi {phi}, h {h}");
        assert!((ec("yc1") - yc0.x).abs() < 1e-12 && (ec("yc2") - yc0.y).abs() < 1e-12);
    }
}

#[test]
fn an_offset_moves_the_anchored_curve_and_the_paper_curve_cannot_be_anchored() {
    let s = ur5(&[
        "reference.anchor=\"start\"",
        "reference.centre=[0.01, -0.02]",
    ]);
    let yc0 = kp71(0.5, 0.5) * ur5_y([-1.0, 1.5]);
    let r = iivs::sim::anchor::anchored(&s).unwrap();
    let ReferenceSection::Ellipse { centre, radii, .. } = &r.reference else {
        panic!()
    };
    let r0 = Vector2::from(centre.unwrap()) + Vector2::new(radii[0], 0.0);
    assert!((r0 - yc0 - Vector2::new(0.01, -0.02)).norm() < 1e-12);

    let e = Scenario::load(None, &["reference.anchor=\"start\"".into()]).unwrap_err();
    assert!(e.to_string().contains("reference.anchor"), "{e}");
    // Without an anchor the centre is required.
    let text = std::fs::read_to_string(common::repo_path("scenarios/ur5_planar.toml")).unwrap();
    let e = Scenario::parse(&text.replace("centre = [0.52, -0.05]", ""), "t", &[]).unwrap_err();
    assert!(e.to_string().contains("reference.centre: missing"), "{e}");
}

#[test]
fn an_implicit_lock_outside_the_limits_is_refused_naming_the_joint_and_its_limits() {
    // Panda's joint4 has limits [-3.0718, -0.0698]: locking it at 0 folds the arm through
    // itself. joint2 and joint6 turn about parallel axes (both world y at the zero pose).
    let panda = [
        "robot.urdf=\"../robots/panda.urdf\"",
        "robot.link=\"panda_link7\"",
        "robot.active_joints=[\"panda_joint2\", \"panda_joint6\"]",
        "robot.locked={}",
        "robot.q0=[0.3, 1.5]",
    ];
    let e = refusal(&ur5(&panda));
    assert!(
        e.starts_with("robot.locked: joint 'panda_joint4' is not listed"),
        "{e}"
    );
    assert!(e.contains("[-3.0718, -0.0698]"), "{e}");
    // A listed lock outside: the task refuses it, naming it; inside: accepted.
    let model = iivs::Model::from_urdf_file(common::robot_path("panda")).unwrap();
    let spec = PlanarTaskSpec::new("panda_link7", ["panda_joint2", "panda_joint6"]);
    let e = PlanarTask::new(&model, &spec.clone().lock("panda_joint4", 0.5)).unwrap_err();
    match &e {
        TaskError::LockedOutsideLimits {
            joint,
            angle,
            lower,
            upper,
            listed,
        } => {
            assert_eq!(
                (joint.as_str(), *angle, *listed),
                ("panda_joint4", 0.5, true)
            );
            assert_eq!((*lower, *upper), (-3.0718, -0.0698));
        }
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("[-3.0718, -0.0698]"), "{e}");
    // Not listed, so at 0: the task refuses it too, as the scenario does (issue 33), saying why.
    match PlanarTask::new(&model, &spec).unwrap_err() {
        TaskError::LockedOutsideLimits {
            joint,
            angle,
            listed,
            ..
        } => assert_eq!(
            (joint.as_str(), angle, listed),
            ("panda_joint4", 0.0, false)
        ),
        other => panic!("{other}"),
    }
    let e = PlanarTask::new(&model, &spec).unwrap_err().to_string();
    assert!(
        e.contains("not listed: every joint neither active nor locked is locked at 0"),
        "{e}"
    );
    PlanarTask::new(&model, &spec.clone().lock("panda_joint4", -1.5)).unwrap();
    // with_valid_locks puts it at the middle of its limits.
    let t = PlanarTask::new(&model, &spec.with_valid_locks(&model)).unwrap();
    let j4 = t
        .locked_joints()
        .iter()
        .find(|(n, _)| n == "panda_joint4")
        .unwrap()
        .1;
    assert!((j4 - 0.5 * (-3.0718 - 0.0698)).abs() < 1e-15);
}

#[test]
fn a_start_beyond_the_effort_limits_is_refused_with_the_gravity_torque() {
    // UR5's shoulder_lift_joint has an effort limit of 150 N m; 5 times the masses need more.
    let e = refusal(&ur5(&["robot.plant_mass_scale=5.0"]));
    assert!(e.starts_with("robot.q0:"), "{e}");
    assert!(
        e.contains("gravity torque") && e.contains("effort limit 150"),
        "{e}"
    );
    // Without torque limits nothing saturates, so nothing is refused.
    let w = warnings(&ur5(&[
        "robot.plant_mass_scale=5.0",
        "robot.torque_limits=false",
    ]));
    assert!(!w.iter().any(|w| w.contains("gravity")), "{w:?}");
}

#[test]
fn a_curve_that_leaves_the_workspace_is_refused_with_where() {
    // UR5's arm reaches about 0.82 m in this plane; the curve's centre 3 image units away.
    let e = refusal(&ur5(&["reference.centre=[3.0, 0.0]"]));
    assert!(e.starts_with("reference:"), "{e}");
    assert!(e.contains("leaves the arm's workspace at t = "), "{e}");
}

/// A curve that grazes a joint limit (missed within it by less than half its size) runs, and
/// says so: the Section VI scenario's earlier, larger curve passes the elbow's estimated limit
/// (the animation test's run); `reference.allow_unreachable` says it is meant, and the shipped
/// curve is inside the limits.
#[test]
fn a_curve_that_grazes_a_joint_limit_is_warned_about() {
    let s6 = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
        let path = common::repo_path("scenarios/zebra_zero_section6.toml");
        Scenario::from_file(&path, &sets).unwrap()
    };
    let larger = [
        "camera.pinhole.axis_point=[0.35,0.50]",
        "reference.radii=[60,45]",
        "robot.start_point=[0.428,0.533]",
        "robot.position_limits=\"ignore\"",
    ];
    let grazes = |w: &[String]| {
        w.iter().any(|w| {
            w.starts_with("reference: the desired curve passes outside the joint limits at t = ")
        })
    };
    let w = warnings(&s6(&larger));
    assert!(grazes(&w), "{w:?}");
    let mut meant = larger.to_vec();
    meant.push("reference.allow_unreachable=true");
    assert!(!grazes(&warnings(&s6(&meant))));
    assert!(!grazes(&warnings(&s6(&[]))));
}

#[test]
fn a_start_far_from_the_curve_is_warned_about_and_an_anchored_one_is_not() {
    // The curve 0.1 across, its centre moved 0.5 away: |e_c(0)| is about five times its size.
    let w = warnings(&ur5(&["reference.centre=[0.3, 0.4]"]));
    let far: Vec<_> = w.iter().filter(|w| w.contains("|e_c(0)|")).collect();
    assert_eq!(far.len(), 1, "{w:?}");
    assert!(
        far[0].contains("times the desired curve's extent 1.000e-1"),
        "{far:?}"
    );
    let w = warnings(&ur5(&[
        "reference.anchor=\"start\"",
        "reference.centre=[0, 0]",
    ]));
    assert!(!w.iter().any(|w| w.contains("|e_c(0)|")), "{w:?}");
}

#[test]
fn the_default_divergence_limit_does_not_depend_on_the_image_origin() {
    // The image origin at the start point (y_c(0) = 0 through camera.yc0) and a curve 0.03
    // across: the limit used to be 1000 |y_c(0)|-ish, so |e_c| = 5e-4 "diverged" at once.
    let y0 = kp71(0.5, 0.5) * ur5_y([-1.0, 1.5]);
    let yc0 = format!("camera.yc0=[{}, {}]", -y0.x, -y0.y);
    let s = ur5(&[
        &yc0,
        "reference.anchor=\"start\"",
        "reference.centre=[0, 0]",
        "reference.radii=[0.015, 0.01]",
        "sim.duration=0.5",
    ]);
    let out = iivs::sim::simulate(&s, &RunControl::default()).unwrap();
    assert_eq!(
        out.summary.status,
        Status::Completed,
        "{:?}",
        out.summary.message
    );
}

#[test]
fn check_scenario_reports_the_preflight_refusal_before_any_file() {
    let dir = common::scratch_dir("preflight", "check");
    let scenario = dir.join("far.toml");
    let text = std::fs::read_to_string(common::repo_path("scenarios/ur5_planar.toml"))
        .unwrap()
        .replace(
            "../robots/ur5.urdf",
            common::robot_path("ur5").to_str().unwrap(),
        )
        .replace("centre = [0.52, -0.05]", "centre = [3.0, 0.0]");
    std::fs::write(&scenario, text).unwrap();
    for cmd in [vec!["check"], vec!["simulate", "--no-figures", "--out"]] {
        let mut c = common::iivs();
        c.args(&cmd);
        if cmd.len() > 1 {
            c.arg(dir.join("run"));
        }
        let o = c.arg(&scenario).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{cmd:?}: {err}");
        assert!(err.contains("leaves the arm's workspace"), "{cmd:?}: {err}");
    }
    assert!(!Path::new(&dir.join("run").join("trajectory.csv")).exists());
}
