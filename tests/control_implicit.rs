//! The sampled implicit law (control::implicit) through the controller object and the
//! scenario: its first-tick force against an independent solve of the inclusion, and its
//! stability condition alpha lambda_max(H^-1 H-hat) < 2 on Section V sampled at 1 ms with a
//! plant lighter than the model (the refusal before the run, and alpha holding the plant).

use iivs::control::{
    CascadeController, CascadeOptions, Controller, Desired, DesiredTrajectory, Measurement,
    PaperReference, RobustLaw, Smoothing,
};
use iivs::sim::{simulate, RunControl, Scenario, Status, Summary, DEFAULT_SCENARIO};
use iivs::task::PlanarTaskSpec;
use nalgebra::{Matrix2, Vector2};

/// The inclusion A s' + u = A sigma, u = rho s'/|s'| (outside the ball), solved without the
/// library's solver: u = rho (cos phi, sin phi) and s' = sigma - A^-1 u must point along u,
/// so phi is a root of the cross product c(phi) = s' x u with s' . u > 0, found by a scan of
/// 20 000 angles and bisection. Inside the ball (|A sigma| <= rho): s' = 0, u = A sigma.
fn independent_inclusion(
    a: &Matrix2<f64>,
    sigma: &Vector2<f64>,
    rho: f64,
) -> (Vector2<f64>, Vector2<f64>) {
    let b = a * sigma;
    if b.norm() <= rho {
        return (Vector2::zeros(), b);
    }
    let a_inv = a.try_inverse().unwrap();
    let at = |phi: f64| {
        let u = Vector2::new(phi.cos(), phi.sin()) * rho;
        let s = sigma - a_inv * u;
        (s.x * u.y - s.y * u.x, s.dot(&u), s, u)
    };
    let n = 20_000;
    let step = std::f64::consts::TAU / n as f64;
    let mut found = None;
    for k in 0..n {
        let (lo, hi) = (k as f64 * step, (k + 1) as f64 * step);
        let (c0, d0, ..) = at(lo);
        let (c1, ..) = at(hi);
        if c0 * c1 <= 0.0 && d0 > 0.0 {
            let (mut lo, mut hi, c_lo) = (lo, hi, c0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if (at(mid).0 > 0.0) == (c_lo > 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            assert!(found.is_none(), "two roots: the inclusion has one solution");
            found = Some(0.5 * (lo + hi));
        }
    }
    let (.., s, u) = at(found.expect("a root"));
    (s, u)
}

fn section_v_controller(alpha: f64) -> (CascadeController, Measurement) {
    let model = iivs::Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/two_link_planar.urdf"
    ))
    .unwrap();
    let spec = PlanarTaskSpec::new("ee", ["joint1", "joint2"]);
    let desired: Desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let law = RobustLaw::new(Vector2::new(2.0, 2.0), 1e-2, Smoothing::Implicit)
        .unwrap()
        .with_implicit_alpha(alpha)
        .unwrap();
    let options = CascadeOptions {
        period: Some(1e-3),
        law,
        ..CascadeOptions::paper_section_v()
    };
    let ctrl = CascadeController::new(&model, &spec, desired, options).unwrap();
    // Section V's start: q0 = (0.19, 1.67) at rest, y = y_c = 0 (K_p of (71), y_c0 = 0).
    let m = Measurement::joints(0.0, Vector2::new(0.19, 1.67), Vector2::zeros())
        .with_frame(Vector2::zeros(), 0.0);
    (ctrl, m)
}

/// Section V's first tick (rho of (70) = 902 at t = 0, outside the ball): the force the
/// controller applies is -K_D s' - u of the inclusion in the metric A = (alpha H-hat + T K_D)/T,
/// solved independently, for the dead-beat law and alpha = 0.4 (to 1e-8: a scalar metric, A in
/// place of H-hat / T or another alpha are far outside that).
#[test]
fn first_tick_force_matches_an_independent_solve() {
    for alpha in [1.0, 0.4] {
        let (mut ctrl, m) = section_v_controller(alpha);
        ctrl.reset(&m).unwrap();
        ctrl.update(&m).unwrap();
        let d = *ctrl.diagnostics();
        let task = ctrl.task().clone();
        let mut ws = task.workspace();
        let h = task.evaluate(&mut ws, &m.q, &m.qd).unwrap().h;
        let (t, k_d) = (1e-3, Matrix2::from_diagonal(&Vector2::new(2.0, 2.0)));
        let h_e = h * alpha;
        let a = (h_e + k_d * t) / t;
        let sigma = a.try_inverse().unwrap() * h_e * d.s / t;
        assert!(
            (a * sigma).norm() > d.rho,
            "the first tick is outside the ball"
        );
        let (s_next, u) = independent_inclusion(&a, &sigma, d.rho);
        let expect = -k_d * s_next - u;
        assert!(
            (d.force - expect).norm() <= 1e-8 * expect.norm(),
            "alpha {alpha}: force {} vs independent {}",
            d.force,
            expect
        );
        // The same force is H_e (s' - s) / T: the backward-Euler step of the nominal model.
        assert!((d.force - h_e * (s_next - d.s) / t).norm() <= 1e-8 * expect.norm());
    }
}

fn run(sets: &[&str]) -> Result<Summary, String> {
    let mut all = vec![
        "sim.mode=\"sampled\"".to_string(),
        "robust.smoothing=\"implicit\"".to_string(),
        "sim.control_period=1e-3".to_string(),
        "sim.duration=20".to_string(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    let scenario = Scenario::parse(DEFAULT_SCENARIO, "test", &all).map_err(|e| e.to_string())?;
    simulate(&scenario, &RunControl::default())
        .map(|o| o.summary)
        .map_err(|e| e.to_string())
}

/// Section V sampled at 1 ms with the plant's links at 0.25 of the model (lambda_max(H^-1
/// H-hat) = 4 everywhere): the dead-beat law (alpha = 1, 4 > 2) is refused before the run,
/// naming the plant and the largest alpha that holds it (0.5); alpha = 0.4 (1 - alpha r =
/// -0.6) and 0.25 (dead-beat on this plant) complete and track as the exact model does. A
/// plant at 0.55 (ratio 1.82 < 2) runs with alpha = 1.
#[test]
fn alpha_holds_a_plant_a_quarter_of_the_model() {
    let nominal = run(&[]).unwrap();
    assert_eq!(nominal.status, Status::Completed);
    let err = run(&["robot.plant_mass_scale=0.25"]).unwrap_err();
    assert!(
        err.contains("robot.plant_mass_scale")
            && err.contains("= 4.0000")
            && err.contains("below 0.5000"),
        "{err}"
    );
    for (scale, alpha) in [("0.25", "0.4"), ("0.25", "0.25"), ("0.55", "1")] {
        let s = run(&[
            &format!("robot.plant_mass_scale={scale}"),
            &format!("robust.implicit_alpha={alpha}"),
        ])
        .unwrap();
        assert_eq!(
            s.status,
            Status::Completed,
            "{scale} {alpha}: {:?}",
            s.message
        );
        let (a, b) = (s.max_ec_norm_last_quarter, nominal.max_ec_norm_last_quarter);
        // Measured over 200 s: 3.0724e-3 (0.25, alpha 0.4) against 3.0722e-3 (exact model).
        assert!((a - b).abs() < 0.01 * b, "{scale} {alpha}: {a} vs {b}");
        // The law is unchecked for the true robot under rho of (70): said.
        assert!(s.warnings.iter().any(|w| w.contains("states no bound")));
    }
}

/// The bounds of [robust.rho] decide before the run: links uncertain by the fraction f allow
/// lambda_max(H^-1 H-hat) up to 1 / (1 - f) (4 for f = 0.75), so alpha = 1 is refused naming
/// robust.implicit_alpha, and alpha = 1 - f^2 (the smallest contraction over the model's
/// range) is accepted; m_min of norm_bounds bounds it by m_max / m_min.
#[test]
fn stated_bounds_refuse_an_alpha_they_cannot_guarantee() {
    let derived = "robust.rho={form=\"per_body\",fraction=0.75}";
    let err = run(&[derived, "sim.duration=0.01"]).unwrap_err();
    assert!(
        err.contains("robust.implicit_alpha") && err.contains("up to 4.0000"),
        "{err}"
    );
    let s = run(&[derived, "sim.duration=0.01", "robust.implicit_alpha=0.4375"]).unwrap();
    assert_eq!(s.status, Status::Completed, "{:?}", s.message);
    assert!(!s.warnings.iter().any(|w| w.contains("states no bound")));
    // fraction 0.9 allows 10, m_max / m_min = 3: the smaller applies.
    let norm =
        "robust.rho={form=\"norm_bounds\",m_max=3.0,m_min=1.0,c_max=1.0,g_max=0.0,fraction=0.9}";
    let err = run(&[norm, "sim.duration=0.01"]).unwrap_err();
    assert!(
        err.contains("m_max / m_min = 3 / 1") && err.contains("up to 3.0000"),
        "{err}"
    );
    for bad in ["0", "1.5", "-1"] {
        let err = run(&[&format!("robust.implicit_alpha={bad}")]).unwrap_err();
        assert!(err.contains("robust.implicit_alpha"), "{err}");
    }
}

/// The explicit law's number T (rho/epsilon + k_d) / lambda_min(H-hat) is checked at every
/// tick on the controller's nominal H-hat: with rho of derived bounds (fraction 0.2) and
/// epsilon = 0.05 it passes at t = 0 at 1 ms and is crossed at t = 0.079 s (2.044: rho grows
/// until the sampled layer sits at its stability limit), where the run stops as diverged with
/// the number; with epsilon = 0.1 it completes.
#[test]
fn the_explicit_law_stops_where_its_number_is_crossed() {
    let sets = |epsilon: &str| {
        vec![
            "robust.rho={form=\"derived\",fraction=0.2}".to_string(),
            "sim.duration=1".into(),
            "sim.mode=\"sampled\"".into(),
            "sim.control_period=1e-3".into(),
            format!("robust.epsilon={epsilon}"),
        ]
    };
    let s = Scenario::parse(DEFAULT_SCENARIO, "test", &sets("0.05")).unwrap();
    let out = simulate(&s, &RunControl::default()).unwrap().summary;
    assert_eq!(out.status, Status::Diverged);
    let msg = out.message.unwrap_or_default();
    assert!(
        msg.starts_with("t = 0.0790 s") && msg.contains("lambda_min(H-hat) = 2.044e0"),
        "{msg}"
    );
    assert!((out.t_end - 0.079).abs() < 1e-9, "{}", out.t_end);
    let s = Scenario::parse(DEFAULT_SCENARIO, "test", &sets("0.1")).unwrap();
    let out = simulate(&s, &RunControl::default()).unwrap().summary;
    assert_eq!(out.status, Status::Completed, "{:?}", out.message);
}

/// The image velocity the robot scenarios use (`ImageVelocity::Model`): K-hat_p J(q) qdot with
/// K-hat_p = -Theta-hat^-1. Started at theta-hat = theta^* of Section V's camera (71), it is
/// the true camera's K_p J qdot, to first order in theta-hat's one-tick drift: a zero, negated
/// or transposed estimate is far outside (K_p of (71) is not symmetric).
#[test]
fn the_model_image_velocity_is_the_camera_estimate() {
    let camera = iivs::vision::Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
    let kp = camera.kp();
    let (mut ctrl, m0) = section_v_controller(1.0);
    let star = ctrl
        .servo()
        .ideal_parameters(&kp, &Vector2::zeros())
        .unwrap();
    let mut servo = iivs::control::IiOptions::paper_section_v();
    servo.theta_hat0 = nalgebra::Vector4::new(star[0], star[1], star[2], star[3]);
    let model = ctrl.task().clone();
    let desired: Desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let options = CascadeOptions {
        servo,
        period: Some(1e-3),
        law: *ctrl.law().expect("the sliding-mode law"),
        ..CascadeOptions::paper_section_v()
    };
    ctrl = CascadeController::from_task(model, desired, options).unwrap();
    ctrl.reset(&m0).unwrap();
    ctrl.update(&m0).unwrap();
    let qd = Vector2::new(0.3, -0.2);
    let m1 = Measurement::joints(1e-3, m0.q, qd);
    ctrl.update(&m1).unwrap();
    let d = *ctrl.diagnostics();
    let task = ctrl.task().clone();
    let mut ws = task.workspace();
    let j = task.evaluate(&mut ws, &m1.q, &qd).unwrap().j;
    let truth = kp * j * qd;
    let drift = (d.theta_hat.fixed_rows::<4>(0) - servo.theta_hat0).norm();
    let tol = 10.0 * drift * kp.norm().powi(2) * (j * qd).norm() + 1e-12;
    assert!(
        (d.y_c_dot - truth).norm() <= tol,
        "{} vs K_p J qd = {} (tolerance {tol:e})",
        d.y_c_dot,
        truth
    );
    // Tight enough that a zero, negated or transposed K-hat_p cannot pass.
    assert!(
        tol < 0.05 * truth.norm(),
        "the drift bound is tight: {tol:e}, drift {drift:e}, {truth}"
    );
    let transposed = kp.transpose() * j * qd;
    assert!((transposed - truth).norm() > 4.0 * tol);
}
