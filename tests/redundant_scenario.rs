//! Scenarios of three or more active joints (issue 37, the simulator's path): the shipped
//! scenarios/ur5_three_joint.toml tracks with the plant 20 % heavier, its joints inside the URDF
//! limits and its posture bounded; the rows are a hand integration of `RedundantCascade` with the
//! library's parts (as examples/robot_loop.rs writes it) to 1e-9; the same file with two of the
//! joints runs the two-joint path; everything the k-joint path does not run is refused naming
//! its key; and `iivs simulate` writes the k-joint columns and summary.

mod common;

use std::path::{Path, PathBuf};

use iivs::control::{
    DesiredTrajectory, Ellipse, Form, IiOptions, PostureLaw, RedundantCascade, RedundantOptions,
    RhoTerms, RobustLaw, Smoothing, VisualState,
};
use iivs::ode::{Integrator, Rodas4, StepUnderflow, Tolerances};
use iivs::sim::scenario::{AnyScenario, RedundantScenario};
use iivs::sim::Records;
use iivs::sim::{simulate, simulate_redundant, RedundantPlan, Rows, RunControl, Status, Verdict};
use iivs::task::{NominalLaw, RedundantTask, RedundantTaskSpec};
use iivs::vision::Camera;
use iivs::Model;
use nalgebra::{DVector, Matrix2, Vector2, Vector4};

const FILE: &str = "scenarios/ur5_three_joint.toml";
const JOINTS: [&str; 3] = ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"];

fn path() -> PathBuf {
    common::repo_path(FILE)
}

fn scenario(sets: &[&str]) -> RedundantScenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    RedundantScenario::from_file(&path(), &sets).unwrap()
}

fn run(sets: &[&str]) -> iivs::sim::RedundantOutcome {
    let plan = RedundantPlan::new(&scenario(sets)).unwrap();
    simulate_redundant(&plan, &RunControl::default(), Rows::in_memory()).unwrap()
}

fn column(r: &Records, name: &str) -> Vec<f64> {
    r.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// The URDF's position limits of the three joints, read from the full model.
fn urdf_limits() -> Vec<(f64, f64)> {
    let model = Model::from_urdf_file(common::robot_path("ur5")).unwrap();
    JOINTS
        .iter()
        .map(|n| {
            let l = model.joints[model.joint_id(n).unwrap()].limits;
            (l.lower, l.upper)
        })
        .collect()
}

#[test]
fn the_three_joint_ur5_tracks_with_a_heavier_plant_inside_its_limits() {
    let s = scenario(&[]);
    assert_eq!(
        s.common.robot.plant_mass_scale, 1.2,
        "the plant is 20 % heavier"
    );
    assert_eq!(s.active_joints, JOINTS);
    let out = run(&[]);
    let sum = &out.summary;
    assert_eq!(sum.status, Status::Completed, "{:?}", sum.message);
    assert_eq!(sum.verdict, Verdict::Tracked);
    let r = &out.records;
    let t = column(r, "t");
    assert!((t.last().unwrap() - 30.0).abs() < 1e-12 && r.len() == 3001);
    // |e_c| from the rows, against a tenth of the smaller radius (0.03).
    let (e1, e2) = (column(r, "ec1"), column(r, "ec2"));
    let e: Vec<f64> = e1.iter().zip(&e2).map(|(a, b)| a.hypot(*b)).collect();
    let last = (t.iter().zip(&e))
        .filter(|(t, _)| **t >= 0.75 * 30.0)
        .map(|(_, e)| *e)
        .fold(0.0, f64::max);
    assert!(last < 0.1 * 0.03, "last-quarter max |e_c| {last:.3e}");
    assert!((sum.max_ec_norm_last_quarter - last).abs() <= 1e-15);
    // Every joint inside its URDF limits on every row, with the summary's margin.
    let mut margin = f64::INFINITY;
    for (i, (lo, hi)) in urdf_limits().into_iter().enumerate() {
        for q in column(r, &format!("q{}", i + 1)) {
            assert!(lo < q && q < hi, "joint {i}: {q} outside [{lo}, {hi}]");
            margin = margin.min(q - lo).min(hi - q);
        }
    }
    assert!((sum.min_limit_margin - margin).abs() <= 1e-12);
    // The posture error: recomputed from the joint columns (rest = q0), bounded.
    let q0 = [-1.0, 1.5, -0.5];
    let posture = column(r, "posture_error");
    for (n, p) in posture.iter().enumerate() {
        let d: f64 = (0..3)
            .map(|i| (r.rows[n][r.index_of(&format!("q{}", i + 1)).unwrap()] - q0[i]).powi(2))
            .sum();
        assert!(
            (d.sqrt() - p).abs() <= 1e-12,
            "row {n}: {p} vs {}",
            d.sqrt()
        );
        assert!(*p < 1.0, "posture error {p} at row {n}");
    }
    // The rows are what their headers say: e_c = y_c - y*_c, and the summary's peak torque.
    for (n, row) in r.rows.iter().enumerate() {
        assert_eq!(row.len(), r.columns.len());
        let at = |c: &str| row[r.index_of(c).unwrap()];
        assert!(
            (at("ec1") - (at("yc1") - at("ycd1"))).abs() <= 1e-15,
            "row {n}"
        );
        assert!(
            (at("ec2") - (at("yc2") - at("ycd2"))).abs() <= 1e-15,
            "row {n}"
        );
    }
    let peak = (1..=3)
        .flat_map(|i| column(r, &format!("tau{i}")))
        .fold(0.0, |a: f64, b| a.max(b.abs()));
    assert_eq!(sum.peak_tau, Some(peak));
    assert!(sum.min_sigma_j > 0.1 && sum.min_sigma_j.is_finite());
    println!(
        "ur5_three_joint: last-quarter max |e_c| {last:.3e}, final {:.3e}, limit margin {margin:.3} rad, max posture error {:.3} rad, min sigma(J) {:.3}, peak |tau| {peak:.1} N m",
        sum.final_ec_norm, sum.max_posture_error, sum.min_sigma_j
    );
}

/// A failure of the hand-written loop.
struct Failure(String);

impl From<StepUnderflow> for Failure {
    fn from(u: StepUnderflow) -> Self {
        Failure(format!("underflow at {}", u.t))
    }
}

/// The controller of scenarios/ur5_three_joint.toml written with the library's parts (not the
/// simulator's): its numbers copied from the file.
fn hand_controller(nominal: RedundantTask, centre: Vector2<f64>) -> RedundantCascade {
    let ellipse = Ellipse::new(centre, Vector2::new(0.05, 0.03), 0.5, 0.0).unwrap();
    let desired = DesiredTrajectory::with_rate(ellipse, 1.0).unwrap().boxed();
    let servo = IiOptions {
        gamma: Matrix2::new(8e-3, 0.0, 0.0, 1e-2),
        lambda_f: 10.0,
        form: Form::Cascade { lambda: 1.0 },
        theta_hat0: Vector4::new(-1.0, 0.8, -0.4, -2.0),
        bias_columns: false,
        bias_hat0: Vector2::zeros(),
        bias_scale: 1.0,
        adaptation: true,
    };
    let options = RedundantOptions {
        servo,
        law: RobustLaw::new(Vector2::new(5.0, 5.0), 1e-2, Smoothing::BoundaryLayer).unwrap(),
        nominal: NominalLaw::Model,
        fraction: 0.25,
        k_r: 0.1,
        terms: RhoTerms::Runtime,
        period: None,
    };
    let q0 = DVector::from_row_slice(&[-1.0, 1.5, -0.5]);
    let limits = (0..3).map(|i| nominal.limits(i)).collect();
    let posture = PostureLaw::new(q0, 10.0, 2.0)
        .unwrap()
        .with_limits(limits, 0.2, 50.0)
        .unwrap();
    RedundantCascade::new(nominal, desired, options, posture).unwrap()
}

/// |e_c| at t = 0, 0.01, ..., `seconds` of a hand integration of the scenario's loop (RODAS4,
/// rtol 1e-5, atol 1e-8, steps up to 50 ms, first step 1e-5), the torques unclipped.
fn hand_integration(seconds: f64) -> Vec<f64> {
    let model = Model::from_urdf_file(common::robot_path("ur5")).unwrap();
    let mut spec = RedundantTaskSpec::new("tool0", &JOINTS);
    spec.singularity_threshold = 1e-3;
    let nominal = RedundantTask::new(&model, &spec).unwrap();
    let heavier = model.with_scaled_links(|_| 1.2).unwrap();
    let plant = RedundantTask::new(&heavier, &spec).unwrap();
    let camera = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let q0 = DVector::from_row_slice(&[-1.0, 1.5, -0.5]);
    let mut pws = plant.workspace();
    let y0 = plant.position(&mut pws, &q0).unwrap();
    let y_c0 = camera.project(&y0);
    let mut ctrl = hand_controller(nominal, y_c0 - Vector2::new(0.05, 0.0));
    let x0 = ctrl.initial_state(0.0, &y_c0, &y0);
    let mut state = [0.0; 22];
    state[..3].copy_from_slice(q0.as_slice());
    state[6..].copy_from_slice(&x0.to_array());
    let mut rhs = |t: f64, s: &[f64], ds: &mut [f64]| -> Result<(), Failure> {
        let (q, qd) = (
            DVector::from_row_slice(&s[..3]),
            DVector::from_row_slice(&s[3..6]),
        );
        let y_c = camera.project(&plant.position(&mut pws, &q).unwrap());
        let x = VisualState::from_slice(&s[6..]);
        let tau = ctrl.torque(t, &x, &q, &qd, &y_c).unwrap().clone();
        let qdd = plant.forward_dynamics(&mut pws, &q, &qd, &tau).unwrap();
        ds[..3].copy_from_slice(qd.as_slice());
        ds[3..6].copy_from_slice(qdd.as_slice());
        ds[6..].copy_from_slice(&ctrl.derivatives(t, &x, &y_c).to_array());
        Ok(())
    };
    let tol = Tolerances {
        rtol: 1e-5,
        atol: 1e-8,
        max_step: 0.05,
    };
    let mut integrator = Rodas4::new(0.0, state, tol, 1e-5);
    let n = (seconds * 100.0).round() as usize;
    let mut errors = Vec::new();
    let mut ds = [0.0; 22];
    for i in 0..=n {
        let t = if i == n { seconds } else { i as f64 / 100.0 };
        if i > 0 {
            (integrator.advance_to(t, &mut state, &mut rhs))
                .unwrap_or_else(|e: Failure| panic!("{}", e.0));
        }
        let _ = rhs(t, &state, &mut ds);
        // e_c = y_c - y*_c, y*_c the desired trajectory's state.
        let y = plant
            .position(
                &mut plant.workspace(),
                &DVector::from_row_slice(&state[..3]),
            )
            .unwrap();
        let ystar = Vector2::new(state[6], state[7]);
        errors.push((camera.project(&y) - ystar).norm());
    }
    errors
}

/// The simulator's rows against the loop written by hand from the library's parts: the plan
/// resolves the file's keys into the same task, camera, curve, law and posture, and the driver
/// integrates the same ODE (the same method, tolerances and output times).
#[test]
fn the_rows_are_a_hand_integration_of_the_redundant_cascade() {
    let out = run(&["sim.duration=10", "robot.torque_limits=false"]);
    assert_eq!(out.summary.status, Status::Completed);
    let r = &out.records;
    let (e1, e2) = (column(r, "ec1"), column(r, "ec2"));
    let hand = hand_integration(10.0);
    assert_eq!(hand.len(), r.len());
    let mut worst: f64 = 0.0;
    for (n, h) in hand.iter().enumerate() {
        worst = worst.max((e1[n].hypot(e2[n]) - h).abs());
    }
    println!("rows against the hand integration: largest |e_c| difference {worst:.3e}");
    assert!(worst <= 1e-9, "largest difference {worst:.3e}");
    // The check can fail: a heavier plant than the file's moves the error.
    let other = run(&[
        "sim.duration=10",
        "robot.torque_limits=false",
        "robot.plant_mass_scale=1.1",
    ]);
    let (o1, o2) = (column(&other.records, "ec1"), column(&other.records, "ec2"));
    let moved = (hand.iter().enumerate())
        .map(|(n, h)| (o1[n].hypot(o2[n]) - h).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-6,
        "plant_mass_scale changed nothing ({moved:.3e})"
    );
}

/// The file without its `[posture]` table, for two joints.
fn two_joint_text() -> String {
    let text = std::fs::read_to_string(path()).unwrap();
    let at = text.find("\n[posture]\n").unwrap();
    let end = text[at..].find("\n[sim]\n").unwrap() + at;
    format!("{}{}", &text[..at], &text[end..])
}

#[test]
fn the_same_scenario_with_two_joints_runs_the_two_joint_path() {
    let sets: Vec<String> = [
        r#"robot.active_joints=["shoulder_lift_joint", "elbow_joint"]"#,
        "robot.q0=[-1.0, 1.5]",
        "robot.locked.wrist_1_joint=-0.5",
        "sim.duration=10",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let origin = path().display().to_string();
    let any = AnyScenario::parse(&two_joint_text(), &origin, &sets).unwrap();
    let AnyScenario::Planar(mut s) = any else {
        panic!("two joints went to the k-joint path")
    };
    s.origin = Some(path());
    let out = simulate(&s, &RunControl::default()).unwrap();
    assert_eq!(
        out.summary.status,
        Status::Completed,
        "{:?}",
        out.summary.message
    );
    println!(
        "two joints (10 s): last-quarter max |e_c| {:.3e}, verdict {}",
        out.summary.max_ec_norm_last_quarter, out.summary.verdict
    );
    // The two-joint table: det_j and ecm1 are its columns, q3 is not.
    assert!(out.records.has("det_j") && out.records.has("ecm1") && !out.records.has("q3"));
    // `[posture]` belongs to three or more joints: refused by key for two.
    let e = AnyScenario::parse(&std::fs::read_to_string(path()).unwrap(), &origin, &sets)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("posture: "), "{e}");
}

#[test]
fn what_the_k_joint_path_does_not_run_is_refused_by_key() {
    let runs = "three or more robot.active_joints run the cascade";
    let experiment = "experiment={velocity_gain=[10.0, 10.0], frame_rate=30.0}";
    let cases: &[(&str, &str, bool)] = &[
        (experiment, "experiment: ", true),
        ("sensor.frame_rate=30.0", "sensor: ", true),
        ("plant.viscous=[0.1, 0.1]", "plant: ", true),
        ("faults.drop_probability=0.1", "faults: ", true),
        ("servo.form=\"kinematic_pd\"", "servo.form: ", true),
        ("robust.law=\"adaptive\"", "robust.law: ", true),
        (
            "robust.rho={form=\"paper70\", m_bar=20.0}",
            "robust.rho.form: ",
            true,
        ),
        ("robust.rho.viscous=0.1", "robust.rho.viscous: ", true),
        (
            "servo.image_velocity=\"sensor\"",
            "servo.image_velocity: ",
            true,
        ),
        (
            "servo.desired_start=\"measured\"",
            "servo.desired_start: ",
            true,
        ),
        ("robust.implicit_alpha=0.5", "robust.implicit_alpha: ", true),
        ("robot.marker=[0.01, 0.0, 0.0]", "robot.marker: ", true),
        (
            "robot.position_limits=\"end_stop\"",
            "robot.position_limits: ",
            true,
        ),
        ("sim.coordinates=\"sliding\"", "sim.coordinates: ", true),
        (
            "robot.start_point=[0.5, 0.1]",
            "robot: give q0 or start_point, not both",
            false,
        ),
        (
            "robot.ik_seed=[-1.0, 1.5, -0.5]",
            "robot.ik_seed: seeds the inverse kinematics",
            false,
        ),
        (
            "robot.q0=[-1.0, 1.5]",
            "robot.q0: 2 values for the 3",
            false,
        ),
        ("robot.qd0=[0.0]", "robot.qd0: 1 values for the 3", false),
        ("posture.damping=0.0", "posture.damping: ", false),
        ("posture.rest=[0.0, 0.0]", "posture.rest: 2 values", false),
        ("posture.spring=1.0", "unknown field `spring`", false),
        ("servo.lambda_f=0", "servo.lambda_f: ", false),
    ];
    for (set, key, names_runs) in cases {
        let e = RedundantScenario::from_file(&path(), &[set.to_string()])
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{set}: {e}");
        assert!(
            e.starts_with(key) || key.starts_with("unknown"),
            "{set}: {e}"
        );
        assert_eq!(e.contains(runs), *names_runs, "{set}: {e}");
    }
    // The joints against the URDF and each other, when the plan is resolved.
    let seven = r#"robot.active_joints=["a", "b", "c", "d", "e", "f", "g"]"#;
    let plan_cases: &[(&str, &str, &str)] = &[
        (
            r#"robot.active_joints=["shoulder_lift_joint", "elbow_joint", "wrist_9_joint"]"#,
            "",
            "robot.active_joints: no joint named 'wrist_9_joint'",
        ),
        (
            r#"robot.active_joints=["elbow_joint", "shoulder_lift_joint", "wrist_1_joint"]"#,
            "",
            "robot: the active joints must be listed root first",
        ),
        (
            r#"robot.active_joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]"#,
            "",
            "robot",
        ),
        (
            "robot.q0=[-1.0, 1.5, 9.0]",
            "",
            "robot.q0: joint 3 ('wrist_1_joint') starts at 9",
        ),
        (
            "servo.gamma=[-8e-3, -1e-2]",
            "",
            "servo.gamma: fails condition (15)",
        ),
        (seven, "", "robot.active_joints: 7 joints"),
        (
            "robust.rho={form=\"norm_bounds\", m_max=5.0, c_max=1.0, g_max=10.0}",
            "",
            "robust.rho.m_min: is needed for k joints",
        ),
        (
            "robust.rho={form=\"norm_bounds\", m_max=5.0, m_min=6.0, c_max=1.0, g_max=10.0}",
            "",
            "robust.rho: ",
        ),
        (
            "robust.rho={form=\"derived\", grid=200}",
            "",
            "robust.rho.grid: 200 per joint over 3 joints",
        ),
    ];
    for (set, _, key) in plan_cases {
        let e = RedundantScenario::from_file(&path(), &[set.to_string()])
            .and_then(|r| RedundantPlan::new(&r).map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(key), "{set}: {e}");
    }
}

/// The file with `robot.start_point` (and `extra` lines) in place of `robot.q0`, read as if it
/// were the shipped file.
fn with_start_point(
    point: Vector2<f64>,
    extra: &str,
    sets: &[&str],
) -> Result<RedundantScenario, String> {
    let text = std::fs::read_to_string(path()).unwrap();
    let q0 = "q0 = [-1.0, 1.5, -0.5]";
    assert!(text.contains(q0), "the shipped file's start");
    let start = format!("start_point = [{:?}, {:?}]\n{extra}", point.x, point.y);
    let origin = path().display().to_string();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let mut r = RedundantScenario::parse(&text.replace(q0, &start), &origin, &sets)
        .map_err(|e| e.to_string())?;
    r.common.origin = Some(path());
    Ok(r)
}

/// `robot.start_point` with three joints: the nominal model's inverse kinematics puts the link
/// at the point (the plant's first row there: the plant is heavier, not longer), within the
/// limits, at the solution nearest `robot.ik_seed` (no null-space part of q0 - seed left),
/// by default nearest `posture.rest`; the run tracks as the file's own start does. A point out
/// of reach, a seed of the wrong length and no start at all are refused by key.
#[test]
fn a_start_point_is_solved_nearest_the_seed_and_runs() {
    let shipped = RedundantPlan::new(&scenario(&[])).unwrap();
    let nominal = &shipped.nominal;
    let point = nominal
        .position(&mut nominal.workspace(), &shipped.q0)
        .unwrap()
        + Vector2::new(0.03, -0.02);
    let seed = DVector::from_vec(vec![-0.9, 1.4, -0.3]);
    let r = with_start_point(point, "ik_seed = [-0.9, 1.4, -0.3]", &[]).unwrap();
    let plan = RedundantPlan::new(&r).unwrap();
    let q0 = &plan.q0;
    let y0 = nominal.position(&mut nominal.workspace(), q0).unwrap();
    assert!((y0 - point).norm() <= 1e-9, "{y0} against {point}");
    for (i, (lo, hi)) in urdf_limits().into_iter().enumerate() {
        assert!(lo <= q0[i] && q0[i] <= hi, "joint {i}: {}", q0[i]);
    }
    let j = nominal
        .evaluate(&mut nominal.workspace(), q0, &DVector::zeros(3))
        .unwrap()
        .j
        .clone();
    let away = q0 - &seed;
    let null = &away - j.transpose() * ((&j * j.transpose()).try_inverse().unwrap() * (&j * &away));
    assert!(
        null.norm() <= 1e-6 * away.norm(),
        "null-space part {:e}",
        null.norm()
    );
    // The rest posture defaults to the solved start.
    assert_eq!(plan.posture.rest(), q0);
    let out = simulate_redundant(&plan, &RunControl::default(), Rows::in_memory()).unwrap();
    assert_eq!(
        out.summary.status,
        Status::Completed,
        "{:?}",
        out.summary.message
    );
    assert_eq!(out.summary.verdict, Verdict::Tracked);
    let first = [column(&out.records, "y1")[0], column(&out.records, "y2")[0]];
    assert!((Vector2::from(first) - point).norm() <= 1e-9, "{first:?}");

    // Without a seed: posture.rest's (the same solution as from the same ik_seed), else the
    // middle of the limits.
    let r = with_start_point(point, "", &["posture.rest=[-0.9, 1.4, -0.3]"]).unwrap();
    assert_eq!(&RedundantPlan::new(&r).unwrap().q0, q0);
    let by_default = RedundantPlan::new(&with_start_point(point, "", &[]).unwrap())
        .unwrap()
        .q0;
    let y = nominal
        .position(&mut nominal.workspace(), &by_default)
        .unwrap();
    assert!((y - point).norm() <= 1e-9);

    let refused = |extra: &str, p: Vector2<f64>| {
        with_start_point(p, extra, &[])
            .and_then(|r| {
                RedundantPlan::new(&r)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            })
            .unwrap_err()
    };
    let e = refused("", Vector2::new(5.0, 5.0));
    assert!(e.starts_with("robot.start_point: "), "{e}");
    let e = refused("ik_seed = [0.1, 0.2]", point);
    assert!(e.starts_with("robot.ik_seed: 2 values for the 3"), "{e}");
    let e = refused("ik_seed = [0.1, nan, 0.2]", point);
    assert!(e.starts_with("robot.ik_seed: "), "{e}");
    let text = std::fs::read_to_string(path()).unwrap();
    let origin = path().display().to_string();
    let none = RedundantScenario::parse(&text.replace("q0 = [-1.0, 1.5, -0.5]", ""), &origin, &[]);
    let e = none.map(|_| ()).unwrap_err().to_string();
    assert!(e.starts_with("robot.q0: a start is needed"), "{e}");
}

/// The pre-flight checks of a k-joint plan (as the two-joint ones): the plant's gravity at the
/// start above an effort limit is refused naming the start (not for the velocity-controlled
/// kinematic form), above 80 % a warning; a curve that leaves the workspace is refused naming
/// `reference` (a warning with `reference.allow_unreachable`); a start far from the curve is a
/// warning; the shipped file passes them without a warning.
#[test]
fn a_k_joint_plan_is_checked_before_the_run() {
    let plan = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        RedundantScenario::from_file(&path(), &sets)
            .and_then(|r| RedundantPlan::new(&r))
            .map_err(|e| e.to_string())
    };
    assert_eq!(plan(&[]).unwrap().warnings, Vec::<String>::new());
    let e = plan(&["robot.plant_mass_scale=5"]).unwrap_err();
    assert!(
        e.starts_with("robot.q0: the plant's gravity torque at the start")
            && e.contains("on shoulder_lift_joint")
            && e.contains("effort limit 150"),
        "{e}"
    );
    let kinematic = [
        "robot.plant_mass_scale=5",
        "servo.form=\"kinematic\"",
        "servo.gamma=8e-3",
    ];
    assert!(
        plan(&kinematic).is_ok(),
        "a velocity-controlled arm holds itself"
    );
    let w = plan(&["robot.plant_mass_scale=3.5"]).unwrap().warnings;
    assert!(
        w.iter()
            .any(|w| w.starts_with("robot.q0: the plant's gravity torque")
                && w.contains("little torque is left")),
        "{w:?}"
    );
    let e = plan(&["reference.radii=[2.0, 2.0]"]).unwrap_err();
    assert!(
        e.starts_with("reference: the desired curve leaves the arm's workspace at t = "),
        "{e}"
    );
    let w = plan(&[
        "reference.radii=[2.0, 2.0]",
        "reference.allow_unreachable=true",
    ])
    .unwrap()
    .warnings;
    assert!(
        w.iter()
            .any(|w| w.ends_with("(run anyway: reference.allow_unreachable)")),
        "{w:?}"
    );
    let w = plan(&["initial.ystar_c=[0.9, 0.9]"]).unwrap().warnings;
    assert!(
        w.iter().any(|w| w.starts_with("reference: |e_c(0)| = ")),
        "{w:?}"
    );
}

/// The kinematic form (`servo.form = "kinematic"`): `RedundantKinematic` on an ideal
/// velocity-controlled arm. It tracks inside the limits, and every row's commanded joint
/// velocity moves the link at the damped pseudo-inverse's task velocity
/// `J J^T (J J^T + d^2 I)^-1 v` (the null-space motion adds nothing to it), J from a task built
/// here.
#[test]
fn the_kinematic_form_runs_redundant_kinematic_on_a_velocity_controlled_arm() {
    let sets = [
        "servo.form=\"kinematic\"",
        "servo.gamma=8e-3",
        "posture.stiffness=1.0",
        "posture.limit_gain=5.0",
        "posture.pinv_damping=0.01",
    ];
    let out = run(&sets);
    let sum = &out.summary;
    assert_eq!(sum.status, Status::Completed, "{:?}", sum.message);
    assert_eq!((sum.form.as_str(), sum.peak_tau), ("kinematic", None));
    assert!(
        sum.max_ec_norm_last_quarter < 0.1 * 0.03,
        "{:.3e}",
        sum.max_ec_norm_last_quarter
    );
    let r = &out.records;
    assert_eq!(
        r.columns,
        iivs::sim::columns::redundant_kinematic_names(3, 4)
    );
    for (i, (lo, hi)) in urdf_limits().into_iter().enumerate() {
        assert!(column(r, &format!("q{}", i + 1))
            .iter()
            .all(|q| lo < *q && *q < hi));
    }
    let model = Model::from_urdf_file(common::robot_path("ur5")).unwrap();
    let task = RedundantTask::new(&model, &RedundantTaskSpec::new("tool0", &JOINTS)).unwrap();
    let mut ws = task.workspace();
    let mut worst: f64 = 0.0;
    for row in r.rows.iter().step_by(10) {
        let at = |c: &str| row[r.index_of(c).unwrap()];
        let q = DVector::from_fn(3, |i, _| at(&format!("q{}", i + 1)));
        let qd = DVector::from_fn(3, |i, _| at(&format!("qd{}", i + 1)));
        let v = Vector2::new(at("v1"), at("v2"));
        let st = task.evaluate(&mut ws, &q, &DVector::zeros(3)).unwrap();
        let jjt = &st.j * st.j.transpose();
        let expected = jjt * (jjt + Matrix2::identity() * 1e-4).try_inverse().unwrap() * v;
        worst = worst.max((&st.j * &qd - expected).norm() / v.norm().max(1e-12));
        assert!((at("sigma_min_j") - st.sigma_min).abs() <= 1e-12);
    }
    println!(
        "kinematic: last-quarter max |e_c| {:.3e}, J qd against J J+_d v: largest relative difference {worst:.3e}",
        sum.max_ec_norm_last_quarter
    );
    assert!(worst <= 1e-9, "{worst:.3e}");
    // Keys of one form refused with the other.
    let e = RedundantScenario::from_file(&path(), &["posture.pinv_damping=0.01".into()])
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("posture.pinv_damping: "), "{e}");
    let mut kin: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    kin.push("robot.qd0=[0.1, 0.0, 0.0]".into());
    let e = RedundantScenario::from_file(&path(), &kin)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("robot.qd0: "), "{e}");
    kin.pop();
    kin.push("servo.form=\"ibvs\"".into());
    let e = RedundantScenario::from_file(&path(), &kin)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("servo.form: "), "{e}");
}

/// Width and height from a PNG file's header.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn iivs(args: &[&str], out: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_iivs"))
        .args(args)
        .arg("--out")
        .arg(out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

#[test]
fn iivs_simulate_writes_the_k_joint_columns_and_summary() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("redundant_scenario_cli");
    let _ = std::fs::remove_dir_all(&out);
    let o = iivs(&["simulate", FILE, "--set", "sim.duration=2"], &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The figures: Fig. 1 with the three torques, Fig. 2, joints.png (three angles, the
    // posture error and sigma_min(J): three rows of two panels), named by the summary.
    for (name, size) in [
        ("fig1.png", (1000, 700)),
        ("fig2.png", (1000, 700)),
        ("joints.png", (1000, 850)),
    ] {
        assert!(
            stdout.contains(&format!("wrote {}", out.join(name).display())),
            "{stdout}"
        );
        assert_eq!(png_size(&out.join(name)), size, "{name}");
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let r = Records::from_csv(&csv).unwrap();
    assert_eq!(r.columns, iivs::sim::columns::redundant_names(3, 4));
    for c in [
        "q3",
        "qd3",
        "tau3",
        "sigma_min_j",
        "posture_error",
        "null_torque",
    ] {
        assert!(r.has(c), "{c}");
    }
    assert_eq!(r.len(), 201);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["active_joints"].as_array().unwrap().len(), 3);
    assert_eq!(summary["rows"], 201);
    assert_eq!(summary["figures"], "fig1.png, fig2.png, joints.png");
    let last = r.rows.last().unwrap();
    let e = last[r.index_of("ec1").unwrap()].hypot(last[r.index_of("ec2").unwrap()]);
    assert_eq!(summary["final_ec_norm"].as_f64().unwrap(), e);
    // scenario.toml reads back as the same k-joint scenario, URDF resolved.
    let back = RedundantScenario::from_file(&out.join("scenario.toml"), &[]).unwrap();
    assert_eq!(back.active_joints, JOINTS);
    assert!(Path::new(&back.common.robot.urdf).is_absolute());
    // --no-figures: none, and the summary says why.
    let bare = Path::new(env!("CARGO_TARGET_TMPDIR")).join("redundant_scenario_no_figures");
    let _ = std::fs::remove_dir_all(&bare);
    let o = iivs(
        &["simulate", FILE, "--set", "sim.duration=1", "--no-figures"],
        &bare,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!bare.join("fig1.png").exists() && !bare.join("joints.png").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(bare.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["figures"], "not drawn (--no-figures)");
    // A refusal writes nothing.
    let refused = Path::new(env!("CARGO_TARGET_TMPDIR")).join("redundant_scenario_refused");
    let _ = std::fs::remove_dir_all(&refused);
    let o = iivs(
        &["simulate", FILE, "--set", "plant.viscous=[0.1, 0.1]"],
        &refused,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("plant: "));
    assert!(!refused.exists());
    // --animate with a refused scenario: refused before the run, nothing written either.
    let o = iivs(
        &[
            "simulate",
            FILE,
            "--set",
            "plant.viscous=[0.1, 0.1]",
            "--animate",
        ],
        &refused,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(!refused.exists());
}

/// How a k-joint run ends, as the two-joint runs do: its status, with a message, its rows kept.
#[test]
fn a_k_joint_run_ends_singular_diverged_stalled_or_interrupted_with_its_rows() {
    // J's smallest singular value is 0.2938 at the start (0.302 at most over the joints'
    // range, so the task is built): a threshold of 0.295 stops the run there.
    let out = run(&["robot.singularity_threshold=0.295"]);
    assert_eq!(
        out.summary.status,
        Status::Singular,
        "{:?}",
        out.summary.message
    );
    let at = out.summary.singular.as_ref().unwrap();
    assert!(
        at.value < 0.5 && at.value > 0.28 && at.q.len() == 3,
        "{at:?}"
    );
    assert_eq!(out.summary.verdict, Verdict::Failed);
    // |e_c| passes 1e-3 in the first second (its peak is 4.5e-3).
    let out = run(&["sim.divergence_limit=1e-3"]);
    assert_eq!(
        out.summary.status,
        Status::Diverged,
        "{:?}",
        out.summary.message
    );
    let e = column(&out.records, "ec1")
        .iter()
        .zip(column(&out.records, "ec2"))
        .map(|(a, b)| a.hypot(b))
        .collect::<Vec<f64>>();
    assert!(*e.last().unwrap() > 1e-3 && e[..e.len() - 1].iter().all(|x| *x <= 1e-3));
    // The budget ends the run within the step that spends it (RODAS4's finite-difference
    // Jacobian, one evaluation per state, finishes its columns).
    let out = run(&["sim.max_evaluations=200"]);
    assert_eq!(
        out.summary.status,
        Status::Stalled,
        "{:?}",
        out.summary.message
    );
    let n = out.summary.evaluations;
    assert!(
        n > 200 && n <= 200 + 23 && out.summary.t_end < 30.0,
        "{n} evaluations"
    );
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let control = RunControl {
        progress: None,
        cancel: Some(&cancel),
    };
    let plan = RedundantPlan::new(&scenario(&[])).unwrap();
    let out = simulate_redundant(&plan, &control, Rows::in_memory()).unwrap();
    assert_eq!(out.summary.status, Status::Interrupted);
    assert_eq!((out.records.len(), out.summary.rows), (1, 1));
}

/// rho for k joints from norm bounds: `robust.rho.form = "derived"` derives them over the
/// active joints' range (a grid of `robust.rho.grid` points per joint) and `"norm_bounds"`
/// takes them given (`m_min` required); both run the shipped file to completion, tracking,
/// with a larger rho than the per-link runtime form (the bounds hold over the whole range,
/// the runtime terms at the state) at the first row (the same state in every run), and the
/// given form (whose c_max, g_max bound the per-link sums) no smaller than the derived one.
#[test]
fn a_k_joint_run_takes_rho_from_derived_or_given_norm_bounds() {
    let base = "sim.duration=10";
    let per_body = run(&[base]);
    let derived_set = "robust.rho={form=\"derived\", fraction=0.25, k_r=0.1, grid=15}";
    let derived = run(&[base, derived_set]);
    let task = iivs::sim::redundant::redundant_nominal_task(&scenario(&[])).unwrap();
    let options = iivs::task::DerivedBoundsOptions {
        sampling: iivs::task::BoundsSampling::Grid { per_joint: 15 },
        margin: 0.1,
        range: None,
    };
    let b = iivs::task::derive_redundant_bounds(&task, &options).unwrap();
    // The given form reads c_max and g_max as bounds on the per-link sums: give those.
    let given_set = format!(
        "robust.rho={{form=\"norm_bounds\", fraction=0.25, k_r=0.1, m_max={:e}, m_min={:e}, c_max={:e}, g_max={:e}}}",
        b.m_max, b.m_min, b.c_sum_max, b.g_sum_max
    );
    let given = run(&[base, &given_set]);
    for (name, out) in [
        ("per_body", &per_body),
        ("derived", &derived),
        ("norm_bounds", &given),
    ] {
        let sum = &out.summary;
        assert_eq!(sum.status, Status::Completed, "{name}: {:?}", sum.message);
        assert_eq!(sum.verdict, Verdict::Tracked, "{name}");
        println!(
            "{name}: last-quarter max |e_c| {:.3e}, peak rho {:.3e}, peak |tau| {:.1} N m",
            sum.max_ec_norm_last_quarter,
            sum.peak_rho,
            sum.peak_tau.unwrap_or(f64::NAN)
        );
    }
    let rho = |out: &iivs::sim::RedundantOutcome| column(&out.records, "rho");
    let first = |out| rho(out)[0];
    assert!(first(&per_body) > 0.0);
    assert!(
        first(&derived) > first(&per_body),
        "{} vs {}",
        first(&derived),
        first(&per_body)
    );
    assert!(first(&given) >= first(&derived));
    assert!(derived.summary.peak_rho > per_body.summary.peak_rho);
}

/// `iivs bounds` of a k-joint scenario and of a URDF with three `--active` joints: the bounds
/// `derive_redundant_bounds` gives on the same grid, in the two-joint output's keys (the
/// active joints and each argmax k long); a grid over k joints beyond 4e6 points is refused
/// naming the flag.
#[test]
fn iivs_bounds_derives_k_joint_bounds() {
    let bin = env!("CARGO_BIN_EXE_iivs");
    let root = env!("CARGO_MANIFEST_DIR");
    let task = iivs::sim::redundant::redundant_nominal_task(&scenario(&[])).unwrap();
    let options = iivs::task::DerivedBoundsOptions {
        sampling: iivs::task::BoundsSampling::Grid { per_joint: 9 },
        margin: 0.1,
        range: None,
    };
    let want = serde_json::to_value(iivs::task::derive_redundant_bounds(&task, &options).unwrap())
        .unwrap();
    let ur5 = format!("{root}/robots/ur5.urdf");
    let from_urdf = [
        "bounds", &ur5, "--link", "tool0", "--active", JOINTS[0], JOINTS[1], JOINTS[2], "--grid",
        "9",
    ];
    let file = path().display().to_string();
    for args in [vec!["bounds", &file, "--grid", "9"], from_urdf.to_vec()] {
        let o = std::process::Command::new(bin)
            .args(&args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(got["samples"], 729, "{args:?}");
        assert_eq!(got["argmax_m"].as_array().unwrap().len(), 3);
        for key in [
            "active",
            "range",
            "m_max",
            "m_min",
            "c_max",
            "g_max",
            "c_sum_max",
            "g_sum_max",
        ] {
            assert_eq!(got[key], want[key], "{args:?}: {key}");
        }
    }
    let o = std::process::Command::new(bin)
        .args([&from_urdf[..8], &["--grid", "200"]].concat())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--grid 200 over 3 joints") && err.contains("4e6"),
        "{err}"
    );
}

/// `sim.mode = "sampled"` for k joints: the redundant cascade's sampled form at
/// `sim.control_period` (1 ms), frames every `sim.camera_period` (33 ms), the implicit law on
/// Lambda-hat (alpha = 0.9375) or the boundary layer sampled, the plant integrated between
/// ticks under the held torques. Tracks inside the limits; its rows are a hand-written loop of
/// the library's parts (`RedundantCascade::reset` / `update`, RK4 one step a tick, the effort
/// clip) to 1e-12; the kinematic form, a camera period that is not a whole number of ticks and
/// `robust.implicit_alpha` in the continuous mode are refused by key.
#[test]
fn a_k_joint_run_samples_the_cascade() {
    let sets = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "robust.implicit_alpha=0.9375",
        "sim.camera_period=0.033",
    ];
    let out = run(&sets);
    let sum = &out.summary;
    assert_eq!(sum.status, Status::Completed, "{:?}", sum.message);
    assert_eq!(sum.verdict, Verdict::Tracked);
    assert!(
        sum.max_ec_norm_last_quarter < 0.1 * 0.03,
        "{}",
        sum.max_ec_norm_last_quarter
    );
    assert!(sum.min_limit_margin > 0.0);
    println!(
        "sampled, implicit, 30 Hz frames: last-quarter max |e_c| {:.3e}, peak |tau| {:.1} N m",
        sum.max_ec_norm_last_quarter,
        sum.peak_tau.unwrap_or(f64::NAN)
    );
    // The same loop by hand over the first 2 s.
    let plan = RedundantPlan::new(&scenario(&sets)).unwrap();
    let iivs::sim::redundant::RedundantController::Cascade(mut c) = plan.controller().unwrap()
    else {
        panic!("the cascade")
    };
    let (k, period) = (3, 1e-3);
    let (mut q, mut qd) = (plan.q0.clone(), plan.qd0.clone());
    let mut pws = plan.plant.workspace();
    let (t_rows, e1) = (column(&out.records, "t"), column(&out.records, "ec1"));
    let mut compared = 0;
    for n in 0..=2000 {
        let t = n as f64 * period;
        let y_c = plan
            .camera
            .project(&plan.plant.position(&mut pws, &q).unwrap());
        if n == 0 {
            c.reset(0.0, &q, &y_c).unwrap();
        }
        let frame = (n % 33 == 0).then_some(&y_c);
        let tau = c.update(t, &q, &qd, frame).unwrap().clone();
        let tau = DVector::from_fn(k, |i, _| {
            tau[i].clamp(-plan.torque_limit[i], plan.torque_limit[i])
        });
        if let Some(row) = t_rows.iter().position(|&tr| (tr - t).abs() < 1e-12) {
            let e = y_c.x - c.sampled_state().ystar_c.x;
            assert!((e - e1[row]).abs() <= 1e-12, "t = {t}: {e} vs {}", e1[row]);
            compared += 1;
        }
        // RK4, one step of the period.
        let mut acc = |q: &DVector<f64>, v: &DVector<f64>| {
            plan.plant.forward_dynamics(&mut pws, q, v, &tau).unwrap()
        };
        let (q0, v0) = (q.clone(), qd.clone());
        let a1 = acc(&q0, &v0);
        let v2 = &v0 + &a1 * (period / 2.0);
        let a2 = acc(&(&q0 + &v0 * (period / 2.0)), &v2);
        let v3 = &v0 + &a2 * (period / 2.0);
        let a3 = acc(&(&q0 + &v2 * (period / 2.0)), &v3);
        let v4 = &v0 + &a3 * period;
        let a4 = acc(&(&q0 + &v3 * period), &v4);
        q += (&v0 + &v2 * 2.0 + &v3 * 2.0 + &v4) * (period / 6.0);
        qd += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (period / 6.0);
    }
    assert!(compared >= 200, "{compared} rows compared");
    // The boundary layer sampled runs too (the UR5's heavy links take it at 1 ms).
    let layer = run(&["sim.mode=\"sampled\"", "sim.duration=10"]);
    assert_eq!(
        layer.summary.status,
        Status::Completed,
        "{:?}",
        layer.summary.message
    );
    // ... with the warning that its number T (rho/epsilon + k_d) / lambda_min(Lambda-hat) is
    // 7.9 at t = 0, above the 2 of the linearised layer; the implicit run has none.
    let says = |w: &[String]| {
        w.iter()
            .any(|w| w.contains("lambda_min(Lambda-hat) = 7.874"))
    };
    assert!(
        says(&layer.summary.warnings),
        "{:?}",
        layer.summary.warnings
    );
    assert!(!says(&out.summary.warnings), "{:?}", out.summary.warnings);
    // Refusals.
    for (extra, key) in [
        (
            vec![
                "sim.mode=\"sampled\"",
                "servo.form=\"kinematic\"",
                "servo.gamma=8e-3",
            ],
            "sim.mode: ",
        ),
        (vec!["robust.implicit_alpha=0.9"], "robust.implicit_alpha: "),
    ] {
        let e = RedundantScenario::from_file(
            &path(),
            &extra.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        )
        .map(|_| ())
        .unwrap_err()
        .to_string();
        assert!(e.starts_with(key), "{extra:?}: {e}");
    }
    // The implicit law's stability, alpha lambda_max(Lambda^-1 Lambda-hat) < 2: from the
    // stated fraction (1 / (1 - f)), and from the simulated plant at the start.
    for (extra, key) in [
        ("robust.rho.fraction=0.6", "robust.implicit_alpha: "),
        ("robot.plant_mass_scale=0.4", "robot.plant_mass_scale: "),
    ] {
        let sets: Vec<String> = [
            "sim.mode=\"sampled\"",
            "robust.smoothing=\"implicit\"",
            extra,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let e = RedundantScenario::from_file(&path(), &sets)
            .and_then(|r| RedundantPlan::new(&r).map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(key) && e.contains("below 0.8000"),
            "{extra}: {e}"
        );
    }
    // Within the bound (alpha 0.75 for a plant 0.4 of the model, fraction 0.6) it runs.
    let light = run(&[
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "robot.plant_mass_scale=0.4",
        "robust.rho.fraction=0.6",
        "robust.implicit_alpha=0.75",
        "sim.duration=10",
    ]);
    assert_eq!(
        light.summary.status,
        Status::Completed,
        "{:?}",
        light.summary.message
    );
    let e = RedundantScenario::from_file(
        &path(),
        &[
            "sim.mode=\"sampled\"".into(),
            "sim.camera_period=0.0333".into(),
        ],
    )
    .and_then(|r| {
        RedundantPlan::new(&r).and_then(|p| {
            simulate_redundant(&p, &RunControl::default(), Rows::in_memory()).map(|_| ())
        })
    })
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("sim.camera_period: "), "{e}");
}

/// A k-joint sampled run takes `[sensor]` and `[faults]` as a two-joint one (the camera's chain
/// of `sim::sensor`): a 2 s blackout drops every frame in it (the camera at every 1 ms tick),
/// the watchdog engages once the newest frame is 0.1 s old (the sampled default) and a frame
/// resumes the servo at the blackout's end, after which the run tracks; 50 ms of latency at
/// 30 Hz costs tracking that `servo.latency_compensation` wins back; `sensor.backlash` (a
/// two-joint stage) is refused, and the stages outside the sampled mode.
#[test]
fn a_k_joint_sampled_run_takes_the_camera_stages_and_faults() {
    let sampled = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "robust.implicit_alpha=0.9375",
        "sim.duration=15",
    ];
    let with = |more: &[&str]| {
        let sets: Vec<&str> = sampled.iter().chain(more).copied().collect();
        run(&sets).summary
    };
    let plain = with(&[]);
    assert_eq!((plain.dropped_frames, plain.watchdog.len()), (0, 0));
    let dark = with(&["faults.blackouts=[[5.0, 7.0]]"]);
    assert_eq!(dark.status, Status::Completed, "{:?}", dark.message);
    assert!(
        (1999..=2001).contains(&dark.dropped_frames),
        "{}",
        dark.dropped_frames
    );
    let w = &dark.watchdog;
    assert!(
        w.len() == 1 && (w[0].engaged - 5.099).abs() < 1.5e-3,
        "{w:?}"
    );
    assert!(
        w[0].resumed.is_some_and(|r| (r - 7.0).abs() < 1.5e-3),
        "{w:?}"
    );
    assert!(
        dark.max_ec_norm_last_quarter < 2.0 * plain.max_ec_norm_last_quarter,
        "{} against {}",
        dark.max_ec_norm_last_quarter,
        plain.max_ec_norm_last_quarter
    );
    let late = ["sensor.frame_rate=30.0", "sensor.latency=0.05"];
    let (raw, compensated) = (
        with(&late),
        with(&[late[0], late[1], "servo.latency_compensation=true"]),
    );
    println!(
        "50 ms latency at 30 Hz: last-quarter max |e_c| {:.3e}, compensated {:.3e} (no stage {:.3e})",
        raw.max_ec_norm_last_quarter,
        compensated.max_ec_norm_last_quarter,
        plain.max_ec_norm_last_quarter
    );
    assert!(raw.max_ec_norm_last_quarter > plain.max_ec_norm_last_quarter * 1.5);
    assert!(compensated.max_ec_norm_last_quarter < 0.75 * raw.max_ec_norm_last_quarter);
    let refused = |more: &[&str]| {
        let sets: Vec<String> = more.iter().map(|s| s.to_string()).collect();
        RedundantScenario::from_file(&path(), &sets)
            .and_then(|r| RedundantPlan::new(&r).map(|_| ()))
            .unwrap_err()
            .to_string()
    };
    let e = refused(&[sampled[0], sampled[1], "sensor.backlash=[0.01, 0.01]"]);
    assert!(e.starts_with("sensor.backlash: "), "{e}");
    let e = refused(&["sensor.frame_rate=30.0"]);
    assert!(e.starts_with("sensor: ") && e.contains("sampled"), "{e}");
}
