//! The paper's claims on the Section V simulation, through the whole stack (URDF -> task model ->
//! camera -> I&I cascade -> sliding mode -> plant): Theorem 1, Corollary 1, the bias columns and
//! the kinematic law of Section II-A. Bounds below were measured (README, "Section V") with the
//! step-size convergence check behind them.

use iivs::records::Records;
use iivs::sim::{simulate, RunControl, Scenario, Status, DEFAULT_SCENARIO};

fn run(text: &str, sets: &[&str]) -> (Records, iivs::sim::Summary) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scenario = Scenario::parse(text, "test scenario", &sets).expect("valid scenario");
    let out = simulate(&scenario, &RunControl::default()).expect("runs");
    (out.records, out.summary)
}

fn norms(r: &Records, a: &str, b: &str) -> Vec<f64> {
    let (x, y) = (r.column(a).unwrap(), r.column(b).unwrap());
    x.iter().zip(&y).map(|(p, q)| p.hypot(*q)).collect()
}

/// Section V started on the desired trajectory (y(0) = K_p^-1 r(0)) instead of 0.04 away.
fn on_trajectory(start: &str) -> String {
    DEFAULT_SCENARIO.replace(
        "q0 = [0.19, 1.67]",
        &format!("start_point = {start}\nik_seed = [0.5, 1.4]"),
    )
}

#[test]
fn theorem1_holds_on_section_v() {
    let (r, s) = run(DEFAULT_SCENARIO, &[]);
    assert_eq!(s.status, Status::Completed, "{:?}", s.message);
    assert_eq!(r.len(), 20_001);
    // (1) Every signal bounded (and finite) over the 200 s.
    for row in &r.rows {
        assert!(row.iter().all(|v| v.is_finite()));
    }
    let t = r.column("t").unwrap();
    for name in ["theta1", "theta2", "theta3", "theta4"] {
        assert!(
            r.column(name).unwrap().iter().all(|v| v.abs() < 10.0),
            "{name} unbounded"
        );
    }
    assert!(s.peak_tau < 500.0, "peak torque {}", s.peak_tau);
    // (2) |s| enters a boundary layer of order epsilon in finite time and stays there.
    let eps = 1e-2;
    let sn = norms(&r, "s1", "s2");
    let entry = s
        .boundary_layer_entry
        .expect("s reaches the boundary layer");
    assert!(entry < 1.0, "entered at {entry} s");
    assert!(t
        .iter()
        .zip(&sn)
        .filter(|(t, _)| **t >= entry)
        .all(|(_, s)| *s <= eps));
    // (3) e_c small: the residual over the last quarter (measured 3.07e-3; the paper's "very
    // small residual error", from the slow adaptation of design.md) is well below |e_c(0)| = 0.04.
    assert!(
        s.max_ec_norm_last_quarter < 4e-3,
        "residual {}",
        s.max_ec_norm_last_quarter
    );
    assert!(s.max_ec_norm_last_quarter < 0.1 * s.peak_ec_norm);
    // Torques continuous, no chattering: after the initial transient a bounded change per
    // output sample (10 ms); measured 0.053 N m.
    let (t1, t2) = (r.column("tau1").unwrap(), r.column("tau2").unwrap());
    for k in 1..r.len() {
        if t[k] > 1.0 {
            let d = (t1[k] - t1[k - 1]).abs().max((t2[k] - t2[k - 1]).abs());
            assert!(d < 0.1, "torque jumps by {d} N m at t = {}", t[k]);
        }
    }
}

#[test]
fn corollary1_persistent_excitation_drives_theta_hat_to_theta_star() {
    // A richer reference (w_r = 1 rad/s) and Gamma^-1 a thousand times larger.
    let text = on_trajectory("[-0.03836, 0.07016]");
    let (_, s) = run(
        &text,
        &[
            "servo.gamma=[8e-6,1e-5]",
            "reference.w_r=1.0",
            "sim.duration=80",
        ],
    );
    assert_eq!(s.status, Status::Completed, "{:?}", s.message);
    let star_norm = s.theta_star.iter().map(|x| x * x).sum::<f64>().sqrt();
    for (i, (a, b)) in s.theta_final.iter().zip(&s.theta_star).enumerate() {
        assert!(
            (a - b).abs() < 0.01 * star_norm,
            "theta{}: {a} vs theta* {b}",
            i + 1
        );
    }
    assert!(s.final_ec_norm < 1e-5, "e_c = {}", s.final_ec_norm);
}

#[test]
fn bias_columns_remove_the_steady_error_of_a_biased_camera() {
    // y_c0 != 0, started with y_c(0) = y*_c(0): the four-parameter law misses the constant
    // lambda y_c0 term of the cascade plant; the six-parameter law adapts it.
    let text = on_trajectory("[-0.0655, 0.0782]");
    let common = [
        "servo.gamma=[8e-6,1e-5]",
        "reference.w_r=1.0",
        "sim.duration=60",
        "camera.yc0=[0.02,-0.01]",
        "servo.bias_scale=0.03",
    ];
    let mut four = common.to_vec();
    four.push("servo.bias_columns=false");
    let mut six = common.to_vec();
    six.push("servo.bias_columns=true");
    let (_, s4) = run(&text, &four);
    let (_, s6) = run(&text, &six);
    assert_eq!(
        (s4.status, s6.status),
        (Status::Completed, Status::Completed)
    );
    // Measured: 3.2e-3 (four) against 1.2e-5 (six) over the last quarter.
    assert!(
        s4.max_ec_norm_last_quarter > 1e-3,
        "four-parameter residual {}",
        s4.max_ec_norm_last_quarter
    );
    assert!(
        s6.max_ec_norm_last_quarter < 1e-4,
        "six-parameter residual {}",
        s6.max_ec_norm_last_quarter
    );
    assert_eq!(s6.theta_final.len(), 6);
    assert!(
        s6.theta_error < 0.01,
        "six-parameter estimate off by {}",
        s6.theta_error
    );
}

#[test]
fn kinematic_law_on_a_velocity_controlled_arm_drives_the_error_down() {
    // Section II-A: dy/dt = v, dy_c/dt = K_p v, with the paper's Section V camera and Gamma.
    let (r, s) = run(
        DEFAULT_SCENARIO,
        &["servo.form=\"kinematic\"", "sim.duration=60"],
    );
    assert_eq!(s.status, Status::Completed, "{:?}", s.message);
    let e = norms(&r, "ec1", "ec2");
    assert!(e[0] > 0.03);
    assert!(
        s.max_ec_norm_last_quarter < 0.1 * e[0],
        "residual {}",
        s.max_ec_norm_last_quarter
    );
}

#[test]
fn reported_figures_converge_under_tighter_tolerances() {
    // The README's check, shortened: rtol 1e-5 (the scenario's) against 1e-7.
    let (ra, a) = run(DEFAULT_SCENARIO, &["sim.duration=20"]);
    let (rb, b) = run(
        DEFAULT_SCENARIO,
        &["sim.duration=20", "sim.rtol=1e-7", "sim.atol=1e-10"],
    );
    // The torque curve too, sample by sample, after the first 0.1 s (the samples before are
    // the descent onto the boundary layer, where the torque is rho / epsilon ~ 1e8 times s): the
    // torque vector within 1 % of the curve's size in each window.
    let t = rb.column("t").unwrap();
    let tau = |r: &Records| -> Vec<[f64; 2]> {
        let (a, b) = (r.column("tau1").unwrap(), r.column("tau2").unwrap());
        a.iter().zip(&b).map(|(x, y)| [*x, *y]).collect()
    };
    let (ta, tb) = (tau(&ra), tau(&rb));
    for (lo, hi) in [(0.1, 1.0), (1.0, 20.0)] {
        let idx: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= lo && t[i] <= hi).collect();
        let peak = idx
            .iter()
            .map(|&i| tb[i][0].hypot(tb[i][1]))
            .fold(0.0, f64::max);
        let worst = idx
            .iter()
            .map(|&i| (ta[i][0] - tb[i][0]).hypot(ta[i][1] - tb[i][1]))
            .fold(0.0, f64::max);
        assert!(
            worst <= 0.01 * peak,
            "torque over [{lo}, {hi}] s: off by {worst:.3e}, peak {peak:.3e}"
        );
    }
    for (x, y, what) in [
        (a.final_ec_norm, b.final_ec_norm, "final |e_c|"),
        (
            a.max_ec_norm_last_quarter,
            b.max_ec_norm_last_quarter,
            "last-quarter |e_c|",
        ),
        (a.rms_ec, b.rms_ec, "RMS e_c"),
        (a.peak_tau, b.peak_tau, "peak torque"),
    ] {
        assert!((x - y).abs() <= 0.01 * y.abs(), "{what}: {x} vs {y}");
    }
}

#[test]
fn sampled_data_cascade_matches_the_continuous_loop() {
    // The same controller code at a 1 ms period with zero-order hold. rho from the URDF-derived
    // bounds: with (70)'s M-bar = 20 (rho/epsilon up to 1e8) a 1 ms hold is unstable.
    let rho = "robust.rho={form=\"derived\",fraction=0.2}";
    let (_, c) = run(DEFAULT_SCENARIO, &[rho, "sim.duration=10"]);
    let (r, s) = run(
        DEFAULT_SCENARIO,
        &[
            rho,
            "sim.duration=10",
            "sim.mode=\"sampled\"",
            "sim.control_period=1e-3",
            "sim.step=1e-4",
        ],
    );
    assert_eq!(
        (c.status, s.status),
        (Status::Completed, Status::Completed),
        "{:?}",
        s.message
    );
    assert_eq!(r.len(), 1001);
    // Measured: 2.2e-3 both ways at 20 s.
    let (a, b) = (s.max_ec_norm_last_quarter, c.max_ec_norm_last_quarter);
    assert!((a - b).abs() < 0.05 * b, "sampled {a} vs continuous {b}");
    assert!(a < 0.1 * s.peak_ec_norm);
}

/// The largest change of either torque between consecutive rows after `t0`.
fn torque_step_after(r: &Records, t0: f64) -> f64 {
    let t = r.column("t").unwrap();
    let (a, b) = (r.column("tau1").unwrap(), r.column("tau2").unwrap());
    (1..t.len())
        .filter(|&i| t[i - 1] >= t0)
        .map(|i| (a[i] - a[i - 1]).abs().max((b[i] - b[i - 1]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn implicit_law_runs_the_papers_rho_digitally() {
    // rho of (70) (M-bar = 20: rho/epsilon up to 1e8): the explicit boundary layer (69) is
    // refused at 1 ms, with the number that says why; the implicit law runs at 1 ms and 10 ms,
    // chattering-free, and tracks as well as the continuous loop.
    let short = "sim.duration=20";
    let scenario = Scenario::parse(
        DEFAULT_SCENARIO,
        "test",
        &[
            short.into(),
            "sim.mode=\"sampled\"".into(),
            "sim.control_period=1e-3".into(),
        ],
    )
    .unwrap();
    let err = simulate(&scenario, &RunControl::default())
        .err()
        .expect("refused");
    let msg = err.to_string();
    assert!(
        msg.contains("unstable") && msg.contains("implicit"),
        "{msg}"
    );
    let (rc, c) = run(DEFAULT_SCENARIO, &[short]);
    for (period, rate) in [("1e-3", "1000"), ("1e-2", "100")] {
        let (r, s) = run(
            DEFAULT_SCENARIO,
            &[
                short,
                "sim.mode=\"sampled\"",
                "robust.smoothing=\"implicit\"",
                &format!("sim.control_period={period}"),
                &format!("sim.output_rate={rate}"),
            ],
        );
        assert_eq!(s.status, Status::Completed, "{period}: {:?}", s.message);
        assert_eq!(s.image_velocity, "model");
        let (a, b) = (s.max_ec_norm_last_quarter, c.max_ec_norm_last_quarter);
        assert!(
            a < 1.5 * b,
            "T = {period}: last quarter {a} vs continuous {b}"
        );
        // After 1 s the torque changes by less than 0.1 N m per sample (measured: 8e-5 at
        // 1 ms, 6e-4 at 10 ms), and follows the continuous loop's curve (about 0.07 N m).
        let step = torque_step_after(&r, 1.0);
        assert!(step < 0.1, "T = {period}: torque step {step}");
        let peak = |r: &Records| {
            let t = r.column("t").unwrap();
            let a = r.column("tau1").unwrap();
            t.iter()
                .zip(&a)
                .filter(|(t, _)| **t >= 1.0)
                .map(|(_, a)| a.abs())
                .fold(0.0, f64::max)
        };
        let (pa, pb) = (peak(&r), peak(&rc));
        assert!(
            (pa - pb).abs() < 0.05 * pb,
            "T = {period}: |tau1| after 1 s {pa} vs {pb}"
        );
    }
}
