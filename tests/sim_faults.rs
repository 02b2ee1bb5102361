//! Bad scenarios are rejected before simulating, naming the key; faults during a run end it
//! with a status and keep what was computed; camera faults are survived; limits saturate.

use std::path::PathBuf;

use iivs::sim::{output, simulate, RunControl, Scenario, SimOutcome, Status, DEFAULT_SCENARIO};

fn parse(sets: &[&str]) -> Result<Scenario, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::parse(DEFAULT_SCENARIO, "test scenario", &sets).map_err(|e| e.to_string())
}

fn rejected(sets: &[&str], must_contain: &[&str]) {
    let e = match parse(sets) {
        Ok(s) => match simulate(&s, &RunControl::default()) {
            Ok(_) => panic!("accepted {sets:?}"),
            Err(e) => e.to_string(),
        },
        Err(e) => e,
    };
    for m in must_contain {
        assert!(e.contains(m), "{sets:?}: '{e}' does not mention '{m}'");
    }
}

fn run(sets: &[&str]) -> SimOutcome {
    let s = parse(sets).unwrap();
    simulate(&s, &RunControl::default()).unwrap()
}

/// The velocity-controlled arm sampled at 40 ms (about the paper's 35 ms, on a grid that
/// divides the runs' durations): fast and well-behaved. A row every tick.
const SAMPLED: [&str; 5] = [
    "servo.form=\"kinematic\"",
    "sim.mode=\"sampled\"",
    "sim.control_period=0.04",
    "sim.output_rate=25",
    "sim.step=0.005",
];

fn with(base: &[&str], more: &[&str]) -> Vec<String> {
    base.iter().chain(more).map(|s| s.to_string()).collect()
}

fn run_owned(sets: &[String]) -> SimOutcome {
    let refs: Vec<&str> = sets.iter().map(String::as_str).collect();
    run(&refs)
}

fn ec_norm(o: &SimOutcome) -> Vec<(f64, f64)> {
    let t = o.records.column("t").unwrap();
    let e1 = o.records.column("ec1").unwrap();
    let e2 = o.records.column("ec2").unwrap();
    (0..t.len()).map(|i| (t[i], e1[i].hypot(e2[i]))).collect()
}

fn max_over(e: &[(f64, f64)], from: f64, to: f64) -> f64 {
    e.iter()
        .filter(|(t, _)| *t >= from && *t <= to)
        .map(|(_, e)| *e)
        .fold(0.0, f64::max)
}

#[test]
fn bad_scenarios_are_rejected_naming_the_key_and_reason() {
    rejected(&["servo.gama=1"], &["unknown field `gama`", "servo"]);
    rejected(
        &["servo.lambda_f=\"ten\""],
        &["invalid type", "servo.lambda_f"],
    );
    rejected(&["servo.lambda_f=0"], &["servo.lambda_f", "> 0"]);
    rejected(&["servo.lambda_f=-3"], &["servo.lambda_f", "> 0"]);
    rejected(&["robust.epsilon=0"], &["robust.epsilon", "> 0"]);
    // The unsmoothed law with an error-controlled integrator would crawl, not run.
    rejected(
        &["robust.smoothing=\"sign\""],
        &["robust.smoothing", "chatter", "rk4", "sampled"],
    );
    rejected(&["robust.epsilon=-1e-2"], &["robust.epsilon"]);
    rejected(&["servo.gamma=[0.0, 1e-2]"], &["servo.gamma", "singular"]);
    rejected(
        &["servo.gamma=[[1.0, 2.0], [2.0, 4.0]]"],
        &["servo.gamma", "singular"],
    );
    rejected(&["sim.duration=-5"], &["sim.duration", "> 0"]);
    rejected(&["sim.duration=nan"], &["sim.duration"]);
    rejected(
        &["robot.active_joints=[\"joint1\", \"elbow\"]"],
        &["robot.active_joints", "elbow", "joint2"],
    );
    rejected(
        &["robot.locked.joint9=0.1"],
        &["robot.locked.joint9", "no such joint"],
    );
    rejected(
        &["robot.q0=[0.19, 4.0]"],
        &["robot.q0", "outside the joint's limits"],
    );
    rejected(&["sim.integrator=\"euler\""], &["sim.integrator", "euler"]);
}

#[test]
fn non_finite_initial_overrides_and_rho_k_are_refused_at_validation() {
    // Before: accepted, and the run "diverged" at t = 0 with no row.
    for key in ["ystar_c", "y_cf", "ystar_cf", "y_m"] {
        for v in ["[nan, 0.0]", "[0.0, inf]"] {
            let set = format!("initial.{key}={v}");
            let e = parse(&[&set]).expect_err(&set);
            assert!(
                e.contains(&format!("initial.{key}")) && e.contains("finite"),
                "{set}: {e}"
            );
        }
    }
    assert!(parse(&["initial.ystar_c=[0.0, 0.04]"]).is_ok());
    // The same for rho's k of (70), which was only required to be >= 0.
    let e = parse(&["robust.rho.k=inf"]).expect_err("k = inf");
    assert!(e.contains("robust.rho.k") && e.contains("finite"), "{e}");
}

/// Settings only the sampled driver reads are refused where they would be ignored.
#[test]
fn sampled_mode_settings_are_refused_where_they_would_be_ignored() {
    // The continuous mode: a camera period there changed nothing (the same run bit for bit).
    let e = parse(&["sim.camera_period=0.5"]).expect_err("continuous");
    assert!(
        e.contains("sim.camera_period") && e.contains("continuous"),
        "{e}"
    );
    let sampled = ["sim.mode=\"sampled\"", "robust.smoothing=\"implicit\""];
    assert!(parse(&[sampled[0], sampled[1], "sim.camera_period=0.01"]).is_ok());
    // The experiment has its own periods.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/zebra_zero_section6.toml"
    ))
    .unwrap();
    let experiment = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scenario::parse(&text, "section6", &sets).map_err(|e| e.to_string())
    };
    assert!(experiment(&[]).is_ok());
    for (set, key) in [
        ("sim.mode=\"sampled\"", "sim.mode"),
        ("sim.camera_period=0.01", "sim.camera_period"),
    ] {
        let e = experiment(&[set]).expect_err(set);
        assert!(e.contains(key) && e.contains("[experiment]"), "{set}: {e}");
    }
}

/// Finite readings whose law overflows (theta-hat(0) or y_c0 near f64's limit) end the run
/// "diverged" with the quantity that overflowed; it was reported as "the nominal task inertia
/// H is not positive definite", a model fault that was not there.
#[test]
fn a_law_that_overflows_is_not_blamed_on_the_nominal_inertia() {
    let sampled = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.duration=1",
    ];
    // Both overflow rho of (32) at the start, so the scenario is refused before the run (the
    // controller-level NonFiniteLaw is tested in controller_objects); the reason names the
    // overflow and the inputs it may come from, not the nominal inertia or the bounds alone.
    for (set, key) in [
        ("servo.theta0=[1e300,0,0,1e300]", "servo.theta0"),
        ("camera.yc0=[1e100,0]", "camera.yc0"),
    ] {
        rejected(
            &[sampled[0], sampled[1], sampled[2], set],
            &["rho of (32) at t = 0 is not finite", key],
        );
        let s = parse(&[sampled[0], sampled[1], sampled[2], set]).unwrap();
        let e = simulate(&s, &RunControl::default())
            .err()
            .unwrap()
            .to_string();
        assert!(!e.contains("inertia"), "{set}: {e}");
    }
}

/// A start at a singular configuration (smallest singular value of J below
/// robot.singularity_threshold) is refused before the run, naming robot.q0, as the README's
/// failure table says; it ran, wrote its files and ended "singular" at t = 0 with no row.
#[test]
fn a_singular_start_is_refused_before_the_run() {
    for q0 in ["[0.19,0]", "[0.19,1e-4]", "[-1.0,-1e-5]"] {
        let set = format!("robot.q0={q0}");
        rejected(
            &[&set],
            &["robot.q0", "singular", "robot.singularity_threshold"],
        );
        let sampled = ["sim.mode=\"sampled\"", "robust.smoothing=\"implicit\""];
        rejected(&[sampled[0], sampled[1], &set], &["robot.q0", "singular"]);
    }
    // Near but above the threshold: run, with the warning (tests/reliability.rs).
    assert!(parse(&["robot.q0=[0.19,0.05]"]).is_ok());
}

fn section6(sets: &[&str]) -> Result<Scenario, String> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/zebra_zero_section6.toml"
    ))
    .unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::parse(&text, "section6", &sets).map_err(|e| e.to_string())
}

/// The controller integrates its own states over each period in RK4 sub-steps of at most a
/// quarter of 1 / its fastest rate (lambda_f, lambda, reference.rate, the frames' cutoff): a
/// rate far above 1 / period made each tick take billions of sub-steps (the run hung inside one
/// tick, where Ctrl-C is not looked at). Refused before the run, naming the rate's key, the
/// period's and the count; in the experiment too.
#[test]
fn controller_substeps_without_bound_are_refused_before_the_run() {
    let sampled = ["sim.mode=\"sampled\"", "robust.smoothing=\"implicit\""];
    for (set, key) in [
        ("servo.lambda_f=1e12", "servo.lambda_f"),
        ("reference.rate=1e12", "reference.rate"),
        ("robust.lambda=1e12", "robust.lambda"),
    ] {
        let started = std::time::Instant::now();
        rejected(
            &[sampled[0], sampled[1], set],
            &[key, "sim.control_period", "sub-steps"],
        );
        assert!(started.elapsed().as_secs_f64() < 5.0, "{set}");
    }
    // Moderately fast rates still run (a few sub-steps a tick).
    assert!(parse(&[sampled[0], sampled[1], "servo.lambda_f=1e4"]).is_ok());
    let e = section6(&["servo.lambda_f=1e12"]).expect_err("experiment");
    assert!(
        e.contains("servo.lambda_f") && e.contains("experiment.visual_period"),
        "{e}"
    );
    assert!(section6(&[]).is_ok());
}

/// The Section VI camera loses every frame whose centroid leaves its image, but the frame the
/// controller was reset with at t = 0 was taken whatever the camera could see: an end effector
/// starting outside the image ran blind on a frame no camera gives (and ended "singular" or
/// "completed"). Refused before the run, naming the image size and the start.
#[test]
fn an_experiment_whose_start_is_outside_the_image_is_refused() {
    for set in [
        "camera.pinhole.resolution=[1,1]",
        "camera.pinhole.principal_point=[2000,240]",
    ] {
        let s = section6(&["sim.duration=4", "sim.divergence_limit=1e6", set]).unwrap();
        let e = match simulate(&s, &RunControl::default()) {
            Ok(o) => panic!("{set}: ran, {}", o.summary.status),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains("camera.pinhole") && e.contains("outside") && e.contains("t = 0"),
            "{set}: {e}"
        );
    }
    let s = section6(&["sim.duration=0.5"]).unwrap();
    assert_eq!(
        simulate(&s, &RunControl::default()).unwrap().summary.status,
        Status::Completed
    );
}

/// A period of 0 is a range error of its own key (it was reported as a cost of another:
/// `experiment.controller_substeps: controller steps = inf`), and a visual period of
/// `sim.duration` or more leaves the servo one command for the whole run.
#[test]
fn experiment_periods_are_checked_before_their_costs() {
    for key in ["experiment.visual_period", "experiment.servo_period"] {
        let e = section6(&[&format!("{key}=0")]).expect_err(key);
        assert!(e.contains(key) && e.contains("> 0"), "{key}: {e}");
    }
    // Rows are written at servo ticks: a faster output rate gave fewer rows than asked for,
    // silently (3830 for 2 s at 5000 rows/s), as the sampled mode refuses.
    let e = section6(&["sim.output_rate=5000"]).expect_err("rows above the servo rate");
    assert!(
        e.contains("sim.output_rate") && e.contains("experiment.servo_period"),
        "{e}"
    );
    assert!(section6(&["sim.output_rate=1000"]).is_ok());
    let e = section6(&["sim.duration=4", "experiment.visual_period=100"]).expect_err("blind");
    assert!(
        e.contains("experiment.visual_period") && e.contains("sim.duration"),
        "{e}"
    );
}

/// A torque-driven plant with a massless moving body has no forward dynamics: refused before
/// the run, naming the URDF key (it ended "diverged: step size ... no step meets the
/// tolerances" at t = 0). The velocity-controlled arm does not need the masses.
#[test]
fn a_massless_plant_body_is_refused_for_torque_control() {
    let urdf = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/two_link_planar.urdf"
    ))
    .unwrap();
    let (start, end) = (urdf.find("<link name=\"link2\">").unwrap(), urdf.len());
    let link2 = &urdf[start..end];
    let (a, b) = (
        link2.find("<inertial>").unwrap(),
        link2.find("</inertial>").unwrap(),
    );
    let massless = format!(
        "{}{}{}",
        &urdf[..start],
        &link2[..a],
        &link2[b + "</inertial>".len()..]
    );
    let dir = std::env::temp_dir().join(format!("iivs_massless_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("massless.urdf");
    std::fs::write(&path, massless).unwrap();
    let set = format!("robot.plant_urdf=\"{}\"", path.display());
    rejected(
        &[&set, "sim.duration=1"],
        &["robot.plant_urdf", "singular", "no mass"],
    );
    let kinematic = run(&[&set, "sim.duration=1", "servo.form=\"kinematic\""]);
    assert_eq!(kinematic.summary.status, Status::Completed);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_locked_joint_outside_its_limits_is_rejected() {
    // The Zebra Zero (built in): J2/J3 active, J1 locked beyond its +-3.14 limit.
    rejected(
        &[
            "robot.urdf=\"zebra_zero.urdf\"",
            "robot.link=\"marker\"",
            "robot.active_joints=[\"j2\", \"j3\"]",
            "robot.locked.j1=4.0",
            "robot.q0=[0.5, -0.5]",
        ],
        &["robot.locked.j1", "4", "outside the joint's limits"],
    );
}

#[test]
fn missing_required_fields_are_named() {
    let text = DEFAULT_SCENARIO.replace("lambda_f = 10.0", "");
    let e = Scenario::parse(&text, "no_lambda.toml", &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("missing field `lambda_f`") && e.contains("no_lambda.toml"),
        "{e}"
    );
    let text = DEFAULT_SCENARIO.replace("[camera]", "[kamera]");
    let e = Scenario::parse(&text, "s.toml", &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("kamera"), "{e}");
}

#[test]
fn bad_set_arguments_are_named() {
    rejected(&["servo.lambda_f"], &["--set servo.lambda_f", "KEY=VALUE"]);
    rejected(&["=3"], &["KEY=VALUE"]);
    rejected(&["servo..x=3"], &["KEY=VALUE"]);
    rejected(&["name.x=3"], &["--set name.x", "'name' is not a table"]);
    rejected(&["sim.duration=abc"], &["sim.duration", "invalid type"]);
    rejected(&["sim.nope=1"], &["unknown field `nope`", "sim"]);
}

#[test]
fn gamma_failing_condition_15_needs_the_explicit_flag() {
    // K_p of (71) with phi = 0.5: a Gamma of mixed signs fails (15).
    let bad = "servo.gamma=[[1e-2, 0.0], [0.0, -1e-2]]";
    rejected(
        &[bad, "sim.duration=0.05"],
        &["servo.gamma", "condition (15)", "allow_condition15_failure"],
    );
    let o = run(&[
        bad,
        "sim.duration=0.05",
        "servo.allow_condition15_failure=true",
    ]);
    assert!(o.summary.rows > 1);
}

#[test]
fn a_singular_jacobian_stops_the_run_and_keeps_the_rows() {
    // A reference offset outside the arm's reach (0.41 m) stretches it out to q2 = 0.
    let o = run(&[
        "reference.c=0.5",
        "reference.allow_unreachable=true",
        "sim.duration=20",
    ]);
    let s = &o.summary;
    assert_eq!(s.status, Status::Singular, "{:?}", s.message);
    let at = s.singular.as_ref().expect("summary.singular is set");
    assert!(at.value < 1e-3 && at.value >= 0.0, "{}", at.value);
    assert!(at.q[1].abs() < 0.1, "stretched out: {:?}", at.q);
    assert_eq!(s.rows, o.records.len());
    assert!(s.rows > 1, "the rows before the singularity are kept");
    let t = o.records.column("t").unwrap();
    assert!(t.iter().all(|&ti| ti <= at.t));
    // The singular q was met by the integrator after the last row (at 100 rows/s): its time is
    // reported with it, not the last row's, where the arm was elsewhere.
    let q2 = o.records.column("q2").unwrap();
    let last = *q2.last().unwrap();
    assert!((last - at.q[1]).abs() > 1e-3, "row {last} vs {:?}", at.q);
    assert!(
        at.t > s.t_end && at.t < s.t_end + 0.01,
        "singular at {} s, last row at {} s",
        at.t,
        s.t_end
    );
    let msg = s.message.as_deref().unwrap();
    assert!(msg.contains("singular Jacobian"), "{msg}");
    assert!(msg.starts_with(&format!("t = {:.4} s: ", at.t)), "{msg}");
}

#[test]
fn divergence_beyond_the_limit_stops_the_run() {
    // |e_c(0)| = 0.04 > the limit.
    let o = run(&["sim.divergence_limit=1e-3", "sim.duration=5"]);
    assert_eq!(o.summary.status, Status::Diverged);
    assert!(o
        .summary
        .message
        .as_deref()
        .unwrap()
        .contains("sim.divergence_limit"));
    assert!(o.summary.t_end < 0.1);
    assert_eq!(o.summary.rows, o.records.len());
}

#[test]
fn a_fixed_rk4_step_past_the_explicit_laws_bound_ends_the_run_as_diverged() {
    // rho grows from 9e2 to 2e6 within the first 0.1 ms, so the check at t = 0 alone passes;
    // at 1e-6 s the loop's numbers then stay bounded but far from the true loop's (torques of
    // 2e5 N m against RODAS4's 19).
    let o = run(&[
        "sim.integrator=\"rk4\"",
        "sim.step=1e-6",
        "sim.duration=0.2",
    ]);
    let message = o.summary.message.as_deref().unwrap_or_default();
    assert_eq!(o.summary.status, Status::Diverged, "{message}");
    for part in ["unstable integrated by RK4", "sim.step", "rodas4"] {
        assert!(message.contains(part), "{part}: {message}");
    }
    assert!(o.summary.t_end <= 0.02, "{:?}", o.summary);
    // The default integrator on the same loop completes.
    let rodas = run(&["sim.duration=0.2"]);
    assert_eq!(rodas.summary.status, Status::Completed);
}

#[test]
fn a_sampled_explicit_law_past_its_bound_after_t0_is_named_when_the_run_diverges() {
    // At 50 us the boundary layer passes the first tick's check (rho = 9e2), then rho grows and
    // the zero-order hold goes unstable: the run names that beside the non-finite state.
    let o = run(&[
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"boundary_layer\"",
        "sim.control_period=5e-5",
        "sim.duration=0.05",
        "sim.output_rate=1000",
    ]);
    let message = o.summary.message.as_deref().unwrap_or_default();
    assert_eq!(o.summary.status, Status::Diverged, "{message}");
    for part in ["unstable sampled", "sim.control_period", "implicit"] {
        assert!(message.contains(part), "{part}: {message}");
    }
    assert!(
        o.summary.t_end > 0.0 && o.summary.t_end < 0.01,
        "{:?}",
        o.summary
    );
}

#[test]
fn tracking_recovers_after_a_half_second_camera_blackout() {
    let base = run_owned(&with(&SAMPLED, &["sim.duration=8"]));
    let dark = run_owned(&with(
        &SAMPLED,
        &["sim.duration=8", "faults.blackouts=[[3.0, 3.5]]"],
    ));
    assert_eq!(dark.summary.status, Status::Completed);
    let frames = (0.5f64 / 0.04).round() as usize;
    let dropped = dark.summary.dropped_frames;
    assert!(
        (frames..=frames + 1).contains(&dropped),
        "{dropped} frames lost"
    );
    let (eb, ed) = (ec_norm(&base), ec_norm(&dark));
    // The blackout hurts ...
    let during_base = max_over(&eb, 3.0, 3.6);
    let during_dark = max_over(&ed, 3.0, 3.6);
    assert!(
        during_dark > 1.5 * during_base,
        "{during_dark} vs {during_base}"
    );
    // ... and 2.5 s later the error is back to the fault-free run's.
    let after_base = max_over(&eb, 6.0, 8.0);
    let after_dark = max_over(&ed, 6.0, 8.0);
    assert!(
        after_dark < 1.2 * after_base + 1e-4,
        "{after_dark} vs {after_base}"
    );
    for row in &dark.records.rows {
        assert!(
            row.iter().all(|v| v.is_finite()),
            "filters stay finite: {row:?}"
        );
    }
}

#[test]
fn dropped_and_non_finite_frames_are_held_over() {
    let o = run_owned(&with(
        &SAMPLED,
        &[
            "sim.duration=6",
            "faults.drop_probability=0.3",
            "faults.seed=7",
            "faults.nan_frames_at=[1.0, 1.05, 2.0]",
        ],
    ));
    let s = &o.summary;
    assert_eq!(s.status, Status::Completed, "{:?}", s.message);
    let ticks = (6.0f64 / 0.035) as usize;
    assert!(
        s.dropped_frames > ticks / 5 && s.dropped_frames < ticks / 2,
        "{}",
        s.dropped_frames
    );
    for row in &o.records.rows {
        assert!(row.iter().all(|v| v.is_finite()), "{row:?}");
    }
    assert!(s.final_ec_norm < 5e-3, "{}", s.final_ec_norm);
}

fn low_limit_urdf(effort: f64, velocity: f64) -> String {
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/two_link_planar.urdf"),
    )
    .unwrap()
    .replace(
        "effort=\"100\" velocity=\"10\"",
        &format!("effort=\"{effort}\" velocity=\"{velocity}\""),
    );
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sim_faults");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("two_link_e{effort}_v{velocity}.urdf"));
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn torques_saturate_at_the_urdf_effort_limit_and_are_counted() {
    let urdf = low_limit_urdf(5.0, 10.0);
    let o = run(&[
        &format!("robot.urdf=\"{urdf}\""),
        "robot.torque_limits=true",
        "sim.duration=1",
    ]);
    let r = &o.records;
    let sat = r.column("saturated").unwrap();
    let count = sat.iter().filter(|&&x| x == 1.0).count();
    assert!(count > 0);
    assert_eq!(o.summary.saturated_samples, count);
    for c in ["tau1", "tau2"] {
        assert!(r.column(c).unwrap().iter().all(|t| t.abs() <= 5.0 + 1e-12));
    }
    assert!(o.summary.peak_tau <= 5.0 + 1e-12);
}

#[test]
fn joint_velocities_saturate_at_the_urdf_limit() {
    let urdf = low_limit_urdf(100.0, 0.02);
    for form in ["cascade", "kinematic"] {
        let o = run(&[
            &format!("robot.urdf=\"{urdf}\""),
            &format!("servo.form=\"{form}\""),
            "sim.duration=2",
        ]);
        let r = &o.records;
        for c in ["qd1", "qd2"] {
            let peak = r
                .column(c)
                .unwrap()
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(peak <= 0.02 * 1.01, "{form}: |{c}| reached {peak}");
        }
        assert!(o.summary.saturated_samples > 0, "{form}");
    }
}

#[test]
fn a_failed_write_leaves_no_file_and_keeps_the_old_one() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("atomic_write");
    let _ = std::fs::remove_dir_all(&dir);
    let failing = |w: &mut dyn std::io::Write| {
        writeln!(w, "t,y1")?;
        writeln!(w, "0,1")?;
        Err(std::io::Error::other("disk full"))
    };
    assert!(output::write_atomic(&dir, "trajectory.csv", failing).is_err());
    assert!(!dir.join("trajectory.csv").exists(), "no truncated file");
    output::write_atomic(&dir, "trajectory.csv", |w| writeln!(w, "t,y1\n0,1\n1,2")).unwrap();
    assert!(output::write_atomic(&dir, "trajectory.csv", failing).is_err());
    assert_eq!(
        std::fs::read_to_string(dir.join("trajectory.csv")).unwrap(),
        "t,y1\n0,1\n1,2\n",
        "the complete earlier file is untouched"
    );
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["trajectory.csv"], "no temporary left behind");
}

/// Each `faults.nan_frames_at` time NaNs the first frame due at or after it, and the count is
/// of the frames NaN'd; t = 0 (the controller's reset view) and times after the last frame are
/// refused. The frame at t = 0 is never lost, so a blackout over it does not count it.
#[test]
fn nan_frame_times_hit_the_frame_at_or_after_them_and_count_what_they_hit() {
    let nan = |times: &str| {
        with(
            &SAMPLED,
            &["sim.duration=2", &format!("faults.nan_frames_at={times}")],
        )
    };
    // Frames every 0.04 s: 0.02 and 0.04 hit the frame at 0.04, 1.0 the one at 1.0 and 1.019
    // the one at 1.04: three frames.
    let o = run_owned(&nan("[0.02, 0.04, 1.0, 1.019]"));
    assert_eq!(
        o.summary.status,
        Status::Completed,
        "{:?}",
        o.summary.message
    );
    assert_eq!(o.summary.dropped_frames, 3);
    // The last frame due within 2 s is at 2.0 s.
    assert_eq!(run_owned(&nan("[2.0]")).summary.dropped_frames, 1);
    for (times, says) in [
        ("[0.0]", "t = 0"),
        ("[-0.5]", "t = 0"),
        ("[2.01]", "last frame"),
    ] {
        let sets = nan(times);
        let refs: Vec<&str> = sets.iter().map(String::as_str).collect();
        rejected(&refs, &["faults.nan_frames_at", says]);
    }
    // A blackout from t = 0: the frames at 0.04 and 0.08 are lost, the one at 0 is used.
    let dark = run_owned(&with(
        &SAMPLED,
        &["sim.duration=1", "faults.blackouts=[[0.0, 0.1]]"],
    ));
    assert_eq!(dark.summary.dropped_frames, 2);
}

/// A saturation that makes a run leave sliding coordinates is counted (even when it fell
/// between two output samples), and a sampled run counts the plant's saturation (a joint at its
/// velocity limit) as a continuous one does; the `saturated` column agrees with the count.
#[test]
fn a_saturation_given_as_a_reason_or_met_by_the_plant_is_counted() {
    let counted = |o: &SimOutcome| {
        let sat = o.records.column("saturated").unwrap();
        let rows = sat.iter().filter(|&&x| x == 1.0).count();
        assert_eq!(o.summary.saturated_samples, rows);
        rows
    };
    // Effort 1000 N m: only the first milliseconds' torque reaches it, between samples.
    let urdf = low_limit_urdf(1000.0, 1000.0);
    let o = run(&[
        &format!("robot.urdf=\"{urdf}\""),
        "robot.torque_limits=true",
        "sim.duration=1",
    ]);
    let sw = o
        .summary
        .coordinate_switch
        .as_ref()
        .expect("left sliding coordinates");
    assert!(sw.reason.contains("saturated"), "{}", sw.reason);
    assert!(counted(&o) > 0);
    // Sampled torque control with a 0.05 rad/s velocity limit the arm exceeds.
    let urdf = low_limit_urdf(100.0, 0.05);
    let o = run(&[
        &format!("robot.urdf=\"{urdf}\""),
        "robot.torque_limits=true",
        "sim.duration=1",
        "sim.mode=\"sampled\"",
        "sim.control_period=0.04",
        "sim.output_rate=25",
        "sim.step=0.005",
        "robust.smoothing=\"implicit\"",
    ]);
    assert!(counted(&o) > 0);
}

#[test]
fn camera_faults_outside_the_sampled_mode_are_refused_not_ignored() {
    // Only the sampled driver loses frames: the continuous mode would run as if fault-free.
    for fault in [
        "faults.drop_probability=0.2",
        "faults.blackouts=[[1.0, 1.5]]",
        "faults.nan_frames_at=[0.5]",
    ] {
        rejected(
            &[fault],
            &["faults", "sampled mode only", "continuous mode"],
        );
        let sampled = [
            "sim.mode=\"sampled\"",
            "robust.smoothing=\"implicit\"",
            fault,
        ];
        assert!(parse(&sampled).is_ok(), "{fault}");
    }
}

/// A `robot.plant_urdf`'s own load warnings reach the run's warnings, named by its key (only
/// robot.urdf's did).
#[test]
fn a_plant_urdf_s_warnings_are_reported_under_its_key() {
    let urdf = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/two_link_planar.urdf"
    ))
    .unwrap();
    let limit = "<limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\" effort=\"100\" velocity=\"10\"/>";
    let at = urdf.rfind(limit).unwrap();
    let unlimited = format!("{}{}", &urdf[..at], &urdf[at + limit.len()..]);
    let dir = std::env::temp_dir().join(format!("iivs_plant_warn_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("no_limit.urdf");
    std::fs::write(&path, unlimited).unwrap();
    let set = format!("robot.plant_urdf=\"{}\"", path.display());
    let o = run(&[&set, "sim.duration=0.1"]);
    assert_eq!(o.summary.status, Status::Completed);
    let w = &o.summary.warnings;
    assert!(
        w.iter().any(|w| w.starts_with("robot.plant_urdf:")
            && w.contains("'joint2'")
            && w.contains("no <limit>")),
        "{w:?}"
    );
    assert!(!w.iter().any(|w| w.starts_with("robot.urdf:")), "{w:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A `robot.plant_link_scale` on a link that neither active joint moves changes nothing, and
/// the run says so; a scale on a moving link changes the run and is not warned about.
#[test]
fn a_link_scale_that_changes_nothing_is_warned_about() {
    let short = "sim.duration=0.5";
    let plain = run(&[short]);
    let inert = run(&[short, "robot.plant_link_scale.base_link=3"]);
    let w = &inert.summary.warnings;
    assert!(
        w.iter()
            .any(|w| w.starts_with("robot.plant_link_scale.base_link:")
                && w.contains("changes nothing")),
        "{w:?}"
    );
    assert_eq!(
        inert.records.column("ec1").unwrap(),
        plain.records.column("ec1").unwrap()
    );
    let moving = run(&[short, "robot.plant_link_scale.link2=1.5"]);
    let w = &moving.summary.warnings;
    assert!(!w.iter().any(|w| w.contains("plant_link_scale")), "{w:?}");
    assert_ne!(
        moving.records.column("ec1").unwrap(),
        plain.records.column("ec1").unwrap()
    );
}

/// Finite `[robust.rho]` numbers that make rho of (32) or the command overflow at the start
/// (bounds of 1e308, a derived margin of 1e308) are refused before the run, naming
/// `robust.rho` and the value; they passed validation and the run ended "diverged" at t = 0
/// with one row. The same scenario with sensible bounds runs.
#[test]
fn a_rho_that_overflows_at_the_start_is_refused_naming_the_key() {
    let base = ["sim.duration=0.1"];
    for rho in [
        "robust.rho={form=\"norm_bounds\",m_max=1e308,c_max=1,g_max=1,fraction=1}",
        "robust.rho={form=\"derived\",fraction=0.2,margin=1e308}",
    ] {
        rejected(&[base[0], rho], &["robust.rho", "t = 0", "not finite"]);
    }
    let ok = run(&[
        base[0],
        "robust.rho={form=\"norm_bounds\",m_max=2,c_max=1,g_max=1,fraction=1}",
    ]);
    assert_eq!(ok.summary.status, Status::Completed);
}

/// `sim.max_evaluations = 0` is refused naming the key: it was accepted and the run ended
/// "stalled" at t = 0 with no step taken. One evaluation is a budget, and is honoured.
#[test]
fn a_zero_evaluation_budget_is_refused() {
    rejected(&["sim.max_evaluations=0"], &["sim.max_evaluations", ">= 1"]);
    let o = run(&["sim.max_evaluations=1", "sim.duration=1"]);
    assert_eq!(o.summary.status, Status::Stalled);
}

/// A sampled run's `sim.step` longer than `sim.control_period` is clamped to the period (the
/// held command changes every tick): the run says so in its warnings, and runs as with the
/// period for its step; a step within the period is taken silently.
#[test]
fn a_sampled_step_longer_than_the_period_is_warned_about() {
    let base = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.duration=0.5",
        "sim.control_period=0.01",
    ];
    let with = |step: &str| {
        let mut sets = base.to_vec();
        sets.push(step);
        run(&sets)
    };
    let long = with("sim.step=0.05");
    let period = with("sim.step=0.01");
    let short = with("sim.step=0.005");
    let said = |o: &SimOutcome| {
        o.summary
            .warnings
            .iter()
            .any(|w| w.starts_with("sim.step:"))
    };
    assert!(said(&long), "{:?}", long.summary.warnings);
    assert!(!said(&period) && !said(&short));
    assert_eq!(long.summary.final_ec_norm, period.summary.final_ec_norm);
    assert_ne!(short.summary.final_ec_norm, period.summary.final_ec_norm);
}

/// Settings of the cascade's law are refused where no cascade runs (issue 31, class 10): a
/// kinematic form or the [experiment] set-up has no sliding-mode law and reads no dy_c/dt, so
/// `servo.image_velocity` (but "auto") and a `robust.smoothing` other than the default would be
/// ignored; they were accepted without a word.
#[test]
fn cascade_settings_are_refused_where_no_cascade_runs() {
    for form in ["kinematic", "kinematic_pd", "ibvs"] {
        let f = format!("servo.form=\"{form}\"");
        assert!(
            parse(&[&f]).is_ok(),
            "{form}: the embedded \"auto\" is fine"
        );
        for (set, key) in [
            ("servo.image_velocity=\"frames\"", "servo.image_velocity"),
            ("servo.image_velocity=\"model\"", "servo.image_velocity"),
            ("robust.smoothing=\"tanh\"", "robust.smoothing"),
        ] {
            let e = parse(&[&f, set]).expect_err(set);
            assert!(
                e.starts_with(key) && e.contains("would ignore it") && e.contains(form),
                "{e}"
            );
        }
    }
    // The cascade forms read both.
    for form in ["cascade", "calibrated", "fixed"] {
        let f = format!("servo.form=\"{form}\"");
        assert!(parse(&[
            &f,
            "servo.image_velocity=\"frames\"",
            "robust.smoothing=\"tanh\""
        ])
        .is_ok());
    }
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/zebra_zero_section6.toml"
    ))
    .unwrap();
    let experiment = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scenario::parse(&text, "section6", &sets).map_err(|e| e.to_string())
    };
    assert!(experiment(&["servo.image_velocity=\"auto\""]).is_ok());
    for (set, key) in [
        ("servo.image_velocity=\"sensor\"", "servo.image_velocity"),
        ("robust.smoothing=\"sign\"", "robust.smoothing"),
    ] {
        let e = experiment(&[set]).expect_err(set);
        assert!(e.starts_with(key) && e.contains("[experiment]"), "{e}");
    }
}
