//! The paper's claims on the Section V simulation, through the whole stack (URDF -> task model ->
//! camera -> I&I cascade -> sliding mode -> plant): Theorem 1, Corollary 1, the bias columns and
//! the kinematic law of Section II-A. Theorem 1 and Corollary 1 are asserted from theory on
//! the records ((48) with the rebuilt filters, V of (19), the rates of (18)); the other bounds
//! were measured (README, "Section V") with the step-size convergence check behind them.

use iivs::control::{stability_certificate, CertificateOptions};
use iivs::records::Records;
use iivs::sim::{simulate, RunControl, Scenario, Status, DEFAULT_SCENARIO};
use iivs::vision::Camera;
use nalgebra::{Matrix2, Vector2};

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

/// Theorem 1 on the paper's own Section V run (rho of (70), epsilon = 1e-2, Gamma =
/// diag(8e-3, 1e-2): the stiff loop the simulator integrates in sliding coordinates). The
/// properties are asserted from theory on what the records give, rebuilt into the I&I error
/// system (see [`error_system`]); tests/theory_closed_loop.rs checks (53) sample by sample and
/// Theorem 1's bounds on a non-stiff configuration of the same controller object.
/// (1) Bounded from V(0): after the reaching phase s = 0 to the layer's 1e-6, (48)-(49) are
/// (17)-(18) with Psi-bar_f, and V_19 = (|e_cf|^2 + alpha |z|^2)/2 of (19) does not increase
/// ((20) with (23), alpha from the certificate); the reaching phase (10 ms) adds terms of
/// s_f's size (measured 0.2 %). So V_19(t) <= V_19(0) (1 + 1e-2) bounds |z|, |e_cf| and
/// theta-hat.
/// (2) s reaches the boundary layer in finite time (the paper's Fig. 1: at once) and stays.
/// (3) The residual error is what (48) says it is, e_c = K_p Psi-bar_f z, with z decaying at
/// the rates (18) predicts for the paper's trajectory (3e-4 and 9e-5 /s): the "very small
/// residual error" is z's slow decay, not a threshold from a previous run.
#[test]
fn theorem1_holds_on_section_v() {
    let (r, s) = run(DEFAULT_SCENARIO, &[]);
    assert_eq!(s.status, Status::Completed, "{:?}", s.message);
    assert_eq!(r.len(), 20_001);
    for row in &r.rows {
        assert!(row.iter().all(|v| v.is_finite()));
    }
    let t = r.column("t").unwrap();
    let e = error_system(&r);
    let kp = paper_camera().kp();
    let cert = stability_certificate(
        &kp,
        &Matrix2::new(8e-3, 0.0, 0.0, 1e-2),
        10.0,
        &Vector2::new(2.0, 2.0),
        CertificateOptions::default(),
    )
    .unwrap();
    let e_cf = &e.e_cf;
    let v19: Vec<f64> = (0..t.len())
        .map(|k| 0.5 * (e_cf[k].norm_squared() + cert.alpha * e.z[k].norm_squared()))
        .collect();
    // (1) V_19 does not increase after the reaching phase, and the reaching phase (|s_f| up to
    // |s(0)| t_s, here about 1e-2 s, decaying at lambda_f) adds well under 1 %.
    let k1 = t.iter().position(|t| *t >= 1.0).unwrap();
    assert!(
        v19[k1] <= v19[0] * (1.0 + 1e-2),
        "{} -> {}",
        v19[0],
        v19[k1]
    );
    let mut worst_step = f64::NEG_INFINITY;
    for k in (k1 + 100..t.len()).step_by(100) {
        worst_step = worst_step.max(v19[k] - v19[k - 100]);
    }
    assert!(
        worst_step <= 0.0,
        "V_19 grew by {worst_step:e} over a second"
    );
    let v_bar = v19[0] * (1.0 + 1e-2);
    let gi_norm = paper_gamma_inv().norm();
    for k in 0..t.len() {
        let theta_error = e.z[k] + (paper_gamma_inv() * e_cf[k]) * e.w_f[k].transpose();
        let bound = (2.0 * v_bar / cert.alpha).sqrt() + gi_norm * e.w_f[k].norm() * e_cf[k].norm();
        assert!(
            theta_error.norm() <= bound,
            "t = {}: |theta-hat - theta^*| {}",
            t[k],
            theta_error.norm()
        );
        assert!(e_cf[k].norm() <= (2.0 * v_bar).sqrt());
    }
    // (2) |s| enters the boundary layer in finite time and stays there.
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
    // (3) e_c = K_p Z w_f (48) along the run, and z decays at the rates (18) predicts by
    // averaging over the run's Psi-bar_f: the residual error of about 3e-3 is z's slow decay.
    let ec = residual_of_48(&e);
    let (rates, mu) = rates_of_18(&e, 50.0, 200.0);
    println!(
        "mu {mu:?}; (predicted, fitted) rates of (18) {rates:?}; e_c RMS over the last 25 s {:.3e}",
        ec.last().unwrap().1
    );
    for (predicted, fitted) in rates {
        assert!(
            (fitted - predicted).abs() < 0.05 * predicted,
            "fitted {fitted}, (18) predicts {predicted}"
        );
    }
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

/// Section V's scenario on the reference (67)-(68) with amplitudes `a = b`, phase `sigma`,
/// d = 0 and w_r = 4, started on the desired trajectory: y*_c(0) on the periodic solution of
/// (66) (so y*_c is periodic from t = 0), y(0) = K_p^-1 y*_c(0), the filters at the steady
/// state of their inputs. Everything else is the paper's, Gamma included.
fn excited_run(amplitude: f64, sigma: f64, duration: f64) -> (Records, iivs::sim::Summary) {
    let w = 4.0f64;
    let tone = |phase: f64| amplitude / (1.0 + w * w).sqrt() * (phase - w.atan()).sin();
    let ystar0 = Vector2::new(tone(0.0), tone(sigma));
    let y0 = paper_camera().unproject(&ystar0);
    let text = DEFAULT_SCENARIO.replace(
        "q0 = [0.19, 1.67]",
        &format!("start_point = [{}, {}]\nik_seed = [0.5, 1.4]", y0.x, y0.y),
    );
    let sets = [
        format!("reference.a={amplitude}"),
        format!("reference.b={amplitude}"),
        "reference.d=0.0".into(),
        format!("reference.w_r={w}"),
        format!("reference.sigma={sigma}"),
        format!("initial.ystar_c=[{},{}]", ystar0.x, ystar0.y),
        format!("initial.ystar_cf=[{},{}]", ystar0.x / 10.0, ystar0.y / 10.0),
        format!("sim.duration={duration}"),
    ];
    let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    let (r, s) = run(&text, &sets);
    assert_eq!(s.status, Status::Completed, "{:?}", s.message);
    (r, s)
}

fn paper_camera() -> Camera {
    Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap()
}

/// The paper's Gamma^-1 = diag(8e-3, 1e-2)^-1.
fn paper_gamma_inv() -> Matrix2<f64> {
    Matrix2::new(1.0 / 8e-3, 0.0, 0.0, 1.0 / 1e-2)
}

/// What the records give of the I&I error system: the simulator records y_c, y*_c, e_c and
/// theta-hat, not the controller's filters, so those are rebuilt here from the records by
/// (4), (11) and (12) (Heun's rule on the 100 Hz samples, from the design notes' initial
/// values: each filter at the steady state of its input at t = 0; accurate to about
/// (h lambda_f)^2 / 12 ~ 1e-3 of the filtered signals).
struct ErrorSystem {
    t: Vec<f64>,
    /// w_f of (41), Psi-bar_f = [w_f^T 0; 0 w_f^T].
    w_f: Vec<Vector2<f64>>,
    /// z of (44) as a matrix: theta-hat - theta^* + beta_1 = vec(Z), row-major.
    z: Vec<Matrix2<f64>>,
    e_c: Vec<Vector2<f64>>,
    /// e_cf of (12) (rebuilt as the filter of the recorded e_c).
    e_cf: Vec<Vector2<f64>>,
}

fn error_system(r: &Records) -> ErrorSystem {
    let (lf, lambda) = (10.0, 1.0);
    let gi = paper_gamma_inv();
    let ts = paper_camera().theta_star();
    let theta_star = Matrix2::new(ts[0], ts[1], ts[2], ts[3]);
    let col = |n: &str| r.column(n).unwrap();
    let pair = |a: &str, b: &str| -> Vec<Vector2<f64>> {
        col(a)
            .iter()
            .zip(col(b))
            .map(|(x, y)| Vector2::new(*x, y))
            .collect()
    };
    let (t, y_c, ystar, e_c) = (
        col("t"),
        pair("yc1", "yc2"),
        pair("ycd1", "ycd2"),
        pair("ec1", "ec2"),
    );
    let th: Vec<Vec<f64>> = (1..=4).map(|i| col(&format!("theta{i}"))).collect();
    let filter = |u: &[Vector2<f64>]| -> Vec<Vector2<f64>> {
        let mut x = u[0] / lf;
        let mut out = vec![x];
        for k in 1..u.len() {
            let h = t[k] - t[k - 1];
            let f = |x: Vector2<f64>, u: Vector2<f64>| u - x * lf;
            let p = x + f(x, u[k - 1]) * h;
            x += (f(x, u[k - 1]) + f(p, u[k])) * (h / 2.0);
            out.push(x);
        }
        out
    };
    let (y_cf, ystar_cf, e_cf) = (filter(&y_c), filter(&ystar), filter(&e_c));
    let mut w_f = Vec::new();
    let mut z = Vec::new();
    for k in 0..t.len() {
        let w = e_cf[k] * lf - (ystar[k] - ystar_cf[k] * lf) - y_cf[k] * lambda;
        let theta = Matrix2::new(th[0][k], th[1][k], th[2][k], th[3][k]);
        // beta_1 = -Psi_f^T Gamma^-1 e_cf of (42) is -vec((Gamma^-1 e_cf) w_f^T).
        z.push(theta - theta_star - (gi * e_cf[k]) * w.transpose());
        w_f.push(w);
    }
    ErrorSystem {
        t,
        w_f,
        z,
        e_c,
        e_cf,
    }
}

/// The prediction of (18) by averaging: with z = vec(Z), (18) reads dZ/dt = -A Z w_f w_f^T,
/// A = Gamma^-1 K_p, and over a window it is dZ/dt = -A Z W, W = <w_f w_f^T>. With
/// W = Q diag(mu) Q^T and A's eigenvalues a +- ib (a complex pair here, A = S (a I + b J) S^-1
/// with J the quarter turn), the columns of S^-1 Z Q decay exactly as exp(-a mu_j t): two
/// predicted rates. Returns (predicted, fitted) for each column over the samples with
/// t in [from, to], and the eigenvalues mu of W.
fn rates_of_18(e: &ErrorSystem, from: f64, to: f64) -> ([(f64, f64); 2], Vector2<f64>) {
    let a_mat = paper_gamma_inv() * paper_camera().kp();
    let ev = a_mat.complex_eigenvalues();
    let (a, b) = (ev[0].re, ev[0].im.abs());
    assert!(b > 0.0, "a complex pair: {ev:?}");
    // Real and imaginary parts of the eigenvector of a + ib: A [p q] = [p q] [a b; -b a].
    let s = Matrix2::new(a_mat[(0, 1)], 0.0, a - a_mat[(0, 0)], b);
    let s_inv = s.try_inverse().unwrap();
    assert!((s_inv * a_mat * s - Matrix2::new(a, b, -b, a)).norm() < 1e-9 * a);
    let idx: Vec<usize> = (0..e.t.len())
        .filter(|&k| e.t[k] >= from && e.t[k] <= to)
        .collect();
    let mut w = Matrix2::zeros();
    for &k in &idx {
        w += e.w_f[k] * e.w_f[k].transpose();
    }
    w /= idx.len() as f64;
    let eig = w.symmetric_eigen();
    let mut out = [(0.0, 0.0); 2];
    for (j, rate) in out.iter_mut().enumerate() {
        let q = eig.eigenvectors.column(j).into_owned();
        let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
        for &k in &idx {
            let (x, y) = (e.t[k], (s_inv * e.z[k] * q).norm().ln());
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
        let n = idx.len() as f64;
        let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
        *rate = (a * eig.eigenvalues[j], -slope);
    }
    (out, eig.eigenvalues)
}

fn rms(v: &[Vector2<f64>]) -> f64 {
    (v.iter().map(|x| x.norm_squared()).sum::<f64>() / v.len() as f64).sqrt()
}

/// Corollary 1 at the paper's Gamma: on a persistently exciting reference (a circle of radius
/// 0.07 in the image at 4 rad/s, up to 0.15 m in the task plane; the paper's own reference
/// excites (18) at about 3e-4 /s) the I&I error system converges exponentially, at the two rates
/// that (18) predicts by averaging over the trajectory's Psi-bar_f. Fitted over the samples after
/// |z| fell below a tenth of |z(0)| (before, e_c is not small against the trajectory and w_f is
/// not yet the reference's); the integration (rtol 1e-5) limits |z| to about 1e-6.
#[test]
fn corollary1_exponential_rate_of_18_at_the_papers_gamma() {
    let (r, s) = excited_run(0.3, 1.6, 350.0);
    let e = error_system(&r);
    let z0 = e.z[0].norm();
    let from = e.t[e.z.iter().position(|z| z.norm() < 0.1 * z0).unwrap()];
    assert!(
        from < 200.0,
        "|z| fell to a tenth of |z(0)| only at {from} s"
    );
    let (rates, mu) = rates_of_18(&e, from, 350.0);
    println!("fit from {from} s; mu {mu:?}");
    for (j, (predicted, fitted)) in rates.iter().enumerate() {
        println!("column {j}: predicted rate {predicted:.5} /s, fitted {fitted:.5} /s");
        assert!(
            (fitted - predicted).abs() < 0.05 * predicted,
            "column {j}: fitted {fitted} against {predicted} predicted by (18)"
        );
    }
    // Both directions excited: persistent excitation, and theta-hat -> theta^*.
    assert!(mu.min() > 0.5 * mu.max(), "{mu:?}");
    let star_norm = s.theta_star.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(
        s.theta_error < 1e-3 * star_norm,
        "theta-hat off by {}",
        s.theta_error
    );
    // The full error: by (48) (epsilon_t and s_f negligible here), e_c = K_p Psi-bar_f z =
    // K_p Z w_f, so e_c goes to zero with z, at the slower of the two rates.
    let ec = residual_of_48(&e);
    let windows: Vec<(f64, f64)> = ec
        .iter()
        .filter(|w| w.0 >= 250.0)
        .map(|w| (w.0, w.1))
        .collect();
    let n = windows.len() as f64;
    let (sx, sy) = windows
        .iter()
        .fold((0.0, 0.0), |a, w| (a.0 + w.0, a.1 + w.1.ln()));
    let (sxx, sxy) = windows
        .iter()
        .fold((0.0, 0.0), |a, w| (a.0 + w.0 * w.0, a.1 + w.0 * w.1.ln()));
    let ec_rate = -(n * sxy - sx * sy) / (n * sxx - sx * sx);
    let slowest = rates[0].0.min(rates[1].0);
    println!("e_c decays at {ec_rate:.5} /s from 250 s (slowest predicted {slowest:.5} /s)");
    assert!((ec_rate - slowest).abs() < 0.1 * slowest);
}

/// RMS of e_c and of e_c - K_p Z w_f (the residual of (48) with s_f and epsilon_t dropped)
/// over consecutive 25 s windows: (start, RMS e_c, RMS residual). The residual is asserted
/// to be at the level of the rebuilding's accuracy after the first 2 s (until then the
/// reaching phase's s_f and epsilon_t, both decaying as exp(-lambda_f t), are not negligible).
fn residual_of_48(e: &ErrorSystem) -> Vec<(f64, f64, f64)> {
    let kp = paper_camera().kp();
    let t_end = *e.t.last().unwrap();
    let mut out = Vec::new();
    let mut a = 0.0;
    while a + 25.0 <= t_end + 1e-9 {
        let idx: Vec<usize> = (0..e.t.len())
            .filter(|&k| e.t[k] >= a.max(2.0) && e.t[k] < a + 25.0)
            .collect();
        let ec: Vec<Vector2<f64>> = idx.iter().map(|&k| e.e_c[k]).collect();
        let res: Vec<Vector2<f64>> = idx
            .iter()
            .map(|&k| e.e_c[k] - kp * e.z[k] * e.w_f[k])
            .collect();
        let (r_ec, r_res) = (rms(&ec), rms(&res));
        assert!(
            r_res <= 0.02 * r_ec + 1e-6,
            "(48) over [{a}, {}]: e_c RMS {r_ec:.3e}, e_c - K_p Z w_f RMS {r_res:.3e}",
            a + 25.0
        );
        out.push((a, r_ec, r_res));
        a += 25.0;
    }
    out
}

/// The control case of Corollary 1: a collinear regressor (a = b, sigma = 0: r_1 = r_2, so
/// y*_c and w_f stay on the diagonal) excites one direction of w_f only; W = <w_f w_f^T> has
/// rank one. Then (18) leaves the columns of Z along the unexcited direction unchanged:
/// theta-hat converges, but not to theta^*, while e_c = K_p (Z w_f + s_f) still goes to zero.
/// (The excited column's rate is printed, not asserted: the tracking error, and with it a small
/// off-diagonal part of w_f, carries the unidentified Z q into it, so it decays at 0.019 /s
/// against the 0.026 /s of the averaged prediction.)
#[test]
fn corollary1_needs_persistent_excitation_a_collinear_regressor_does_not_identify() {
    let (r, s) = excited_run(0.2, 0.0, 350.0);
    let e = error_system(&r);
    let (rates, mu) = rates_of_18(&e, 100.0, 350.0);
    println!("mu {mu:?}; (predicted, fitted) rates {rates:?}");
    assert!(mu.min() < 1e-4 * mu.max(), "not collinear: {mu:?}");
    // The unexcited direction q (W q ~ 0): Z q is conserved once the start-up transient
    // (which moves e_c, hence w_f, off the diagonal for a while) is over.
    let q = {
        let w = e.w_f[e.t.len() / 2..]
            .iter()
            .fold(Matrix2::zeros(), |m, w| m + w * w.transpose());
        let eig = w.symmetric_eigen();
        eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned()
    };
    let k_half = e.t.iter().position(|t| *t >= 175.0).unwrap();
    let (zq_half, zq_end) = (e.z[k_half] * q, e.z.last().unwrap() * q);
    println!(
        "Z q: {:?} at 175 s, {:?} at 350 s; |Z(0) q| {:.3e}",
        zq_half.as_slice(),
        zq_end.as_slice(),
        (e.z[0] * q).norm()
    );
    assert!((zq_end - zq_half).norm() < 1e-3 * zq_half.norm());
    // The excited column decays: theta-hat converges to theta^* + vec(Z q q^T) ...
    let excited = Vector2::new(-q.y, q.x);
    let (zx0, zx_end) = (
        (e.z[0] * excited).norm(),
        (e.z.last().unwrap() * excited).norm(),
    );
    assert!(
        zx_end < 1e-2 * zx0,
        "excited column {zx0:.3e} -> {zx_end:.3e}"
    );
    // ... not to theta^*,
    assert!(
        s.theta_error > 0.3 * (e.z[0].norm()),
        "theta-hat off by {} only (|z(0)| = {})",
        s.theta_error,
        e.z[0].norm()
    );
    // but e_c goes to zero (e_c = K_p Z w_f by (48), and Z w_f = (Z q') (q'^T w_f) with q' the
    // excited direction): by more than two decades from the first 25 s to the last.
    let ec = residual_of_48(&e);
    let (early, late) = (ec[0].1, ec.last().unwrap().1);
    println!("RMS e_c {early:.3e} -> {late:.3e}");
    assert!(late < 1e-2 * early, "e_c RMS {early} -> {late}");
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
    // The same controller code at a 1 ms period with zero-order hold. rho from the
    // URDF-derived bounds: with (70)'s M-bar = 20 (rho/epsilon up to 1e8) a 1 ms hold is
    // unstable; with these bounds and epsilon = 1e-2, T (rho/epsilon + k_d) / lambda_min(H-hat)
    // reaches 2.045 at t = 0.052 s (the run stops there, diverged); epsilon = 0.1 keeps it below.
    let rho = "robust.rho={form=\"derived\",fraction=0.2}";
    let eps = "robust.epsilon=0.1";
    let (_, c) = run(DEFAULT_SCENARIO, &[rho, eps, "sim.duration=10"]);
    let (r, s) = run(
        DEFAULT_SCENARIO,
        &[
            rho,
            eps,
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
