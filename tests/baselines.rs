//! The baseline controllers of `servo.form` (issue 14) on Section V's plant, camera and
//! trajectory: each tracks where theory says it must, and a baseline that cannot run on a
//! scenario is refused with a reason.

use iivs::sim::{simulate, RunControl, Scenario, Status, Summary, Verdict, DEFAULT_SCENARIO};

fn run(sets: &[&str]) -> Result<Summary, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let s = Scenario::parse(DEFAULT_SCENARIO, "test", &sets).map_err(|e| e.to_string())?;
    simulate(&s, &RunControl::default())
        .map(|o| o.summary)
        .map_err(|e| e.to_string())
}

fn form(name: &str, extra: &[&str]) -> Summary {
    let f = format!("servo.form=\"{name}\"");
    let mut sets = vec![f.as_str(), "sim.duration=40"];
    sets.extend_from_slice(extra);
    let s = run(&sets).unwrap();
    assert_eq!(s.status, Status::Completed, "{name}: {:?}", s.message);
    s
}

/// With theta = theta^* the certainty-equivalent law makes the closed image loop exact
/// (dy_c/dt = K_p v_r = the reference model's): on the ideal plant the residual is the
/// integrator's, orders of magnitude below the adaptive cascade's.
#[test]
fn the_calibrated_cascade_tracks_exactly_and_holds_theta_star() {
    let cal = form("calibrated", &[]);
    let ada = form("cascade", &[]);
    assert!(
        cal.max_ec_norm_last_quarter < 1e-5,
        "{}",
        cal.max_ec_norm_last_quarter
    );
    assert!(cal.max_ec_norm_last_quarter < 1e-2 * ada.max_ec_norm_last_quarter);
    assert!(cal.theta_error < 1e-12, "{}", cal.theta_error);
    // Sampled at 1 ms with the implicit law: the same, to the sampling's error.
    let cal = form(
        "calibrated",
        &[
            "sim.mode=\"sampled\"",
            "robust.smoothing=\"implicit\"",
            "sim.control_period=0.001",
        ],
    );
    assert!(cal.max_ec_norm_last_quarter < 1e-5);
}

/// The non-adaptive baselines keep theta-hat(0) bit for bit (its derivative is exactly zero,
/// and RODAS4's LU pivots such rows on themselves), while the adaptive laws' moves; all of them
/// track Section V's slow curve (K_p Theta-hat(0) is close enough to -I that the fixed loops
/// are stable).
#[test]
fn fixed_kinematic_pd_and_ibvs_track_the_paper_curve() {
    let theta0 = [-1.5, 0.001, -0.008, -2.5];
    for name in ["fixed", "ibvs"] {
        let s = form(name, &[]);
        assert_eq!(s.verdict, Verdict::Tracked, "{name}: {s:?}");
        assert_eq!(s.theta_final[..4], theta0, "{name}");
    }
    for name in ["kinematic_pd", "cascade"] {
        let s = form(name, &[]);
        assert_eq!(s.verdict, Verdict::Tracked, "{name}: {s:?}");
        let moved: f64 = s
            .theta_final
            .iter()
            .zip(theta0)
            .map(|(a, b)| (a - b).abs())
            .sum();
        assert!(moved > 1e-6, "{name}: theta-hat did not adapt");
    }
    // kinematic_pd drives the torque plant: torques, not the ideal velocity robot's none.
    assert!(form("kinematic_pd", &[]).peak_tau > 1.0);
    assert_eq!(form("kinematic", &[]).peak_tau, 0.0);
}

/// IBVS's Jacobian is the start's: far from the start configuration it is wrong, and on a curve
/// that sweeps the arm through a large part of its workspace it tracks worse than the law
/// that re-evaluates J(q) (kinematic_pd, same loop, same gains).
#[test]
fn a_constant_image_jacobian_costs_accuracy_on_a_wide_curve() {
    // Five times the paper curve's size (measured: 2.65e-3 against 1.92e-3).
    let wide = ["reference={kind=\"ellipse\", centre=[0.0,0.0], radii=[0.1,0.08], omega=0.3}"];
    let ibvs = form("ibvs", &wide);
    let pd = form("kinematic_pd", &wide);
    assert!(
        ibvs.max_ec_norm_last_quarter > 1.2 * pd.max_ec_norm_last_quarter,
        "ibvs {} vs kinematic_pd {}",
        ibvs.max_ec_norm_last_quarter,
        pd.max_ec_norm_last_quarter
    );
}

#[test]
fn a_baseline_that_cannot_run_is_refused_with_a_reason() {
    let e = run(&["servo.form=\"kinematic_pd\"", "servo.velocity_bandwidth=0"]).unwrap_err();
    assert!(e.contains("velocity_bandwidth"), "{e}");
    let e = run(&["servo.form=\"simplex\""]).unwrap_err();
    assert!(e.contains("calibrated") && e.contains("ibvs"), "{e}");
    let section6 = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/zebra_zero_section6.toml"
    );
    for f in ["calibrated", "fixed", "kinematic_pd", "cascade"] {
        let sets = vec![format!("servo.form=\"{f}\"")];
        let e = Scenario::from_file(std::path::Path::new(section6), &sets)
            .map_err(|e| e.to_string())
            .and_then(|s| simulate(&s, &RunControl::default()).map_err(|e| e.to_string()))
            .err()
            .unwrap_or_default();
        assert!(
            e.contains("servo.form") && e.contains("velocity-controlled"),
            "{f}: {e}"
        );
    }
}

/// The approach phase (issue 14): the Zebra Zero cascade started 0.06 image units off its curve
/// runs into the straight-arm singularity within a second; starting the desired trajectory at
/// the measured point (servo.desired_start = "measured") lets (66) bring it onto the curve.
#[test]
fn starting_the_desired_trajectory_at_the_measurement_survives_a_far_start() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/zebra_zero_cascade.toml"
    );
    let run = |start: &str| {
        let sets = vec![
            "robot.start_point=[0.40,0.50]".to_string(),
            "sim.duration=30".into(),
            format!("servo.desired_start=\"{start}\""),
        ];
        let s = Scenario::from_file(std::path::Path::new(path), &sets).unwrap();
        simulate(&s, &RunControl::default()).unwrap().summary
    };
    let plain = run("reference");
    assert_eq!(plain.status, Status::Singular, "{plain:?}");
    assert!(plain.t_end < 1.0);
    let remedied = run("measured");
    assert_eq!(remedied.verdict, Verdict::Tracked, "{remedied:?}");
    assert!(remedied.max_ec_norm_last_quarter < 2e-3);
}
