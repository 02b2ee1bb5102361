//! The paper's Lyapunov claims checked along the real closed loop of Section IV: the
//! [`iivs::control::CascadeController`] object driving the two-link arm's forward dynamics
//! through the true camera (see `theory_support` for the loop and why its robust law is the
//! moderately stiff one), with the sliding variable away from zero at the start.
//!
//! - `lyapunov_53_holds_along_the_cascade`: V of (50) from the states, its derivative by central
//!   differences along the trajectory, against -eta^T B eta of (53) with B of (55) from the
//!   certificate of `iivs check`, plus the sliding-mode terms the paper bounds ((30), (32),
//!   (33) with the boundary layer of (69)).
//! - `error_equations_48_49_and_the_vanishing_term_of_38`: de_cf/dt and dz/dt along the loop
//!   against (48) and (49); epsilon_t of (38) decays as exp(-lambda_f t).
//! - `theorem1_properties_from_theory`: Theorem 1's three properties with bounds derived from
//!   V(0), (32)-(33) and epsilon, not from a previous run.
//! - `wrong_laws_fail_the_checks`: the same checks on perturbed laws; the table of which check
//!   catches which perturbation is asserted (and printed with --nocapture).

// Checks are written `!(x <= tol)` on purpose: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod theory_support;

use iivs::control::{
    b_matrix, BWeights, Certificate, CrossTerm, ImageVelocity, PaperReference, RobustLaw,
};
use iivs::task::Rho;
use nalgebra::{SMatrix, SVector, Vector2};
use theory_support::*;

/// Relative tolerance of the sample-by-sample checks: the central differences (steps of 1e-5 s
/// over RK4) are accurate to about 1e-7 here.
const TOL: f64 = 1e-6;
/// Central-difference step.
const FD: f64 = 1e-5;

/// Every check at one sample, as a relative residual (a check passes when it is <= TOL, or
/// <= 0 for the margin of (32)).
#[derive(Clone, Copy, Debug, Default)]
struct Sample {
    /// (53) with the sharp sliding term: dV/dt <= -eta^T B eta + gamma r_s,
    /// r_s = |s| |Delta| - rho s^T sigma(s) (the step of (33) before (32) is used).
    c53_sharp: f64,
    /// (53) with the term the paper bounds: r_p = rho eps |s| / (|s| + eps) - k_r |s|
    /// ((32) with the boundary layer (69)).
    c53_paper: f64,
    /// (53) with a B whose cross term B_23 is dropped (sharp form).
    c53_no_cross: f64,
    /// (53) with the printed B_23 = (alpha/2) M of (55) (sharp form).
    c53_paper55: f64,
    /// (30): dV_r/dt = s^T (F - H ydd_r - D yd_r - W), an equality.
    c30: f64,
    /// (32): (|Delta| + k_r - rho) / rho, <= 0.
    c32: f64,
    /// (33) with the boundary layer, sharp: dV_r/dt <= -s^T K_D s + r_s.
    c33_sharp: f64,
    /// (33) as the paper bounds it: dV_r/dt <= -s^T K_D s + r_p.
    c33_paper: f64,
    /// (48), an equality.
    c48: f64,
    /// (49), an equality.
    c49: f64,
    /// (49) without the cross term -Psi_f^T Gamma^-1 K_p s_f.
    c49_no_cross: f64,
}

impl Sample {
    const NAMES: [&'static str; 11] = [
        "(53) sharp",
        "(53) paper's residual",
        "(53), B_23 dropped",
        "(53), B_23 = (alpha/2) M",
        "(30)",
        "(32)",
        "(33) sharp",
        "(33) paper's residual",
        "(48)",
        "(49)",
        "(49) without cross term",
    ];

    fn values(&self) -> [f64; 11] {
        [
            self.c53_sharp,
            self.c53_paper,
            self.c53_no_cross,
            self.c53_paper55,
            self.c30,
            self.c32,
            self.c33_sharp,
            self.c33_paper,
            self.c48,
            self.c49,
            self.c49_no_cross,
        ]
    }

    fn fails(&self) -> [bool; 11] {
        let v = self.values();
        let mut f = [false; 11];
        for i in 0..11 {
            f[i] = !(v[i] <= if i == 5 { 0.0 } else { TOL });
        }
        f
    }
}

/// The B matrices a sample is checked against: the certificate's (derived cross term), with
/// B_23 dropped, and with the printed B_23.
struct Bs {
    cert: Certificate,
    no_cross: SMatrix<f64, 8, 8>,
    paper55: SMatrix<f64, 8, 8>,
}

impl Bs {
    fn new(rig: &Rig) -> Self {
        let cert = rig.certificate();
        let mut no_cross = cert.b;
        for i in 2..4 {
            for j in 4..6 {
                no_cross[(i, j)] = 0.0;
                no_cross[(j, i)] = 0.0;
            }
        }
        let paper55 = b_matrix(
            &rig.kp(),
            &rig.config.options.servo.gamma,
            rig.lambda_f(),
            &rig.k_d(),
            BWeights {
                alpha: cert.alpha,
                delta: cert.delta,
                gamma: cert.gamma,
            },
            CrossTerm::Paper55,
        )
        .unwrap();
        Self {
            cert,
            no_cross,
            paper55,
        }
    }
}

/// The sliding residuals of (33): r_s (sharp) and r_p (the paper's, from (32)).
fn sliding_residuals(rig: &Rig, p: &Point) -> (f64, f64) {
    let sn = p.s.norm();
    let eps = rig.epsilon();
    let r_s = sn * p.uncertainty - p.rho * p.s.dot(&rig.switching(&p.s));
    let r_p = p.rho * eps * sn / (sn + eps) - rig.config.k_r() * sn;
    (r_s, r_p)
}

fn sample(rig: &mut Rig, t: f64, x: &X, bs: &Bs) -> Result<Sample, Failure> {
    let cert = bs.cert;
    let p = rig.point(t, x)?;
    // V, V_r, e_cf, z (first four entries) along the loop, differentiated numerically.
    let d = rig.rate_of::<8>(t, x, FD, |r, p| {
        let z = r.z(p);
        let e = p.e_cf();
        SVector::<f64, 8>::from([r.v50(p, &cert), r.v_r(p), e.x, e.y, z[0], z[1], z[2], z[3]])
    })?;
    let (v_dot, vr_dot) = (d[0], d[1]);
    let e_cf_dot = Vector2::new(d[2], d[3]);
    let z_dot = d.fixed_rows::<4>(4).into_owned();
    let eta = rig.eta(&p);
    let (r_s, r_p) = sliding_residuals(rig, &p);
    let g = cert.gamma;
    let rel53 = |b: &SMatrix<f64, 8, 8>, r: f64| {
        let q = quad(b, &eta);
        (v_dot - (-q + g * r)) / (v_dot.abs() + q.abs() + g * r.abs() + 1e-300)
    };
    // (30) and (33).
    let true_part = p.h * p.yr_ddot + p.d * p.yr_dot + p.w;
    let rhs30 = p.s.dot(&(p.force - true_part));
    let c30 = (vr_dot - rhs30).abs()
        / (vr_dot.abs() + p.s.norm() * (p.force.norm() + true_part.norm()) + 1e-300);
    let sks = p.s.dot(&rig.k_d().component_mul(&p.s));
    let rel33 = |r: f64| (vr_dot - (-sks + r)) / (vr_dot.abs() + sks + r.abs() + 1e-300);
    // (48), (49).
    let (kp, gi, lf) = (rig.kp(), rig.gamma_inv(), rig.lambda_f());
    let psi = rig.psi_f(&p).fixed_columns::<4>(0).into_owned();
    let z = rig.z(&p).fixed_rows::<4>(0).into_owned();
    let rhs48 = -p.e_cf() * lf + kp * (psi * z) + kp * p.s_f;
    let main49 = -psi.transpose() * (gi * (kp * (psi * z)));
    let cross49 = -psi.transpose() * (gi * (kp * p.s_f));
    let scale49 = main49.norm() + cross49.norm() + 1e-300;
    Ok(Sample {
        c53_sharp: rel53(&cert.b, r_s),
        c53_paper: rel53(&cert.b, r_p),
        c53_no_cross: rel53(&bs.no_cross, r_s),
        c53_paper55: rel53(&bs.paper55, r_s),
        c30,
        c32: (p.uncertainty + rig.config.k_r() - p.rho) / p.rho,
        c33_sharp: rel33(r_s),
        c33_paper: rel33(r_p),
        c48: (e_cf_dot - rhs48).norm() / (p.e_cf().norm() * lf + p.e_c().norm() + 1e-300),
        c49: (z_dot - (main49 + cross49)).norm() / scale49,
        c49_no_cross: (z_dot - main49).norm() / scale49,
    })
}

/// The worst value of each check over a run and where it first failed.
#[derive(Debug)]
struct Report {
    worst: [f64; 11],
    first_failure: [Option<f64>; 11],
    /// Why the run stopped early, if it did.
    failure: Option<Failure>,
    samples: usize,
}

impl Report {
    fn caught(&self, i: usize) -> bool {
        self.first_failure[i].is_some()
    }
}

/// The Lyapunov configuration ([`Config::paper`]) run for `t_end` seconds with the checks every
/// 10 ms.
fn check_run(perturbation: Perturbation, t_end: f64) -> Report {
    let mut rig = Rig::new(Config::paper(), perturbation);
    let bs = Bs::new(&rig);
    let x0 = rig.initial_state();
    let mut worst = [f64::NEG_INFINITY; 11];
    let mut first_failure = [None; 11];
    let mut failure = None;
    let mut samples = 0;
    let end = rig.run(&x0, t_end, 2e-4, 0.01, |r, t, x| {
        match sample(r, t, x, &bs) {
            Ok(s) => {
                samples += 1;
                let (v, f) = (s.values(), s.fails());
                for i in 0..11 {
                    worst[i] = worst[i].max(v[i]);
                    if f[i] && first_failure[i].is_none() {
                        first_failure[i] = Some(t);
                    }
                }
                true
            }
            Err(e) => {
                failure = Some(e);
                false
            }
        }
    });
    if let Err(e) = end {
        failure = Some(e);
    }
    Report {
        worst,
        first_failure,
        failure,
        samples,
    }
}

/// The sharp form of (53) holds at every sample along the unperturbed cascade, and so does the
/// paper's form (with the residual of order epsilon that the boundary layer (69) leaves); (30)
/// holds as an equality, rho satisfies (32), and (33) holds with the same residuals. The printed
/// cross term of (55) and a B without it do not: the derivative of (50) has the cross term
/// -alpha z_psi^T Gamma^-1 K_p s_f, and along this loop it matters.
#[test]
fn lyapunov_53_holds_along_the_cascade() {
    let r = check_run(Perturbation::None, 5.0);
    assert!(r.failure.is_none(), "{:?}", r.failure);
    assert_eq!(r.samples, 501);
    for (i, name) in Sample::NAMES.iter().enumerate() {
        println!("{name:28} worst {:+.3e}", r.worst[i]);
        let expect_fail = matches!(i, 2 | 3 | 10);
        assert_eq!(
            r.caught(i),
            expect_fail,
            "{name}: worst {:e}, first failure at {:?}",
            r.worst[i],
            r.first_failure[i]
        );
    }
    // The copy of the composition the perturbation tests use is the controller object's law.
    let mut rig = Rig::new(Config::paper(), Perturbation::None);
    let x0 = rig.initial_state();
    let mut worst: f64 = 0.0;
    rig.run(&x0, 2.0, 2e-4, 0.05, |r, t, x| {
        worst = worst.max(r.copy_matches_controller(t, x));
        true
    })
    .unwrap();
    assert!(worst < 1e-12, "copy against controller object: {worst:e}");
}

/// With s_f(0) = 0 instead of the value that makes epsilon_t of (38) vanish, epsilon_t is not
/// zero, and it decays as exp(-lambda_f t) (the paper's "vanishing term"): it obeys
/// d epsilon_t/dt = -lambda_f epsilon_t exactly when (46) is the unfiltered (45) along (43).
/// (48) then holds with epsilon_t added, and (49) with Psi_f^T Gamma^-1 epsilon_t subtracted.
#[test]
fn error_equations_48_49_and_the_vanishing_term_of_38() {
    let mut rig = Rig::new(Config::paper(), Perturbation::None);
    let mut x0 = rig.initial_state();
    x0.fixed_rows_mut::<2>(SF).fill(0.0);
    let p0 = rig.point(0.0, &x0).unwrap();
    let eps0 = rig.vanishing_term(&p0);
    // Not a small term at the start: of the size of the filtered plant velocity it corrects.
    let y_cf_dot0 = p0.y_c - p0.ctrl.ii.y_cf * rig.lambda_f();
    assert!(
        eps0.norm() > 0.1 * (y_cf_dot0 + p0.ctrl.ii.y_cf * rig.lambda()).norm(),
        "epsilon_t(0) = {eps0}"
    );
    let (kp, gi, lf) = (rig.kp(), rig.gamma_inv(), rig.lambda_f());
    let (mut worst_decay, mut worst48, mut worst49): (f64, f64, f64) = (0.0, 0.0, 0.0);
    rig.run(&x0, 1.0, 2e-4, 0.01, |r, t, x| {
        let p = r.point(t, x).unwrap();
        let eps = r.vanishing_term(&p);
        worst_decay = worst_decay.max((eps - eps0 * (-lf * t).exp()).norm() / eps0.norm());
        let d = r
            .rate_of::<6>(t, x, FD, |r, p| {
                let z = r.z(p);
                let e = p.e_cf();
                SVector::<f64, 6>::from([e.x, e.y, z[0], z[1], z[2], z[3]])
            })
            .unwrap();
        let psi = r.psi_f(&p).fixed_columns::<4>(0).into_owned();
        let z = r.z(&p).fixed_rows::<4>(0).into_owned();
        let rhs48 = -p.e_cf() * lf + kp * (psi * z) + kp * p.s_f + eps;
        let e_dot = Vector2::new(d[0], d[1]);
        worst48 = worst48
            .max((e_dot - rhs48).norm() / (p.e_cf().norm() * lf + p.e_c().norm() + eps.norm()));
        let terms = [
            -psi.transpose() * (gi * (kp * (psi * z))),
            -psi.transpose() * (gi * (kp * p.s_f)),
            -psi.transpose() * (gi * eps),
        ];
        let rhs49 = terms[0] + terms[1] + terms[2];
        let scale = terms.iter().map(|v| v.norm()).sum::<f64>();
        worst49 = worst49.max((d.fixed_rows::<4>(2) - rhs49).norm() / scale);
        true
    })
    .unwrap();
    assert!(
        worst_decay < 1e-8,
        "epsilon_t against exp(-lambda_f t): {worst_decay:e}"
    );
    assert!(worst48 < TOL, "(48) with epsilon_t: {worst48:e}");
    assert!(worst49 < TOL, "(49) with epsilon_t: {worst49:e}");
}

/// The configuration of the Theorem 1 test: a persistently exciting reference ((67)-(68) with
/// a = b = 0.3, d = 0, w_r = 4: a circle of radius 0.07 in the image, up to 0.15 m in the
/// task plane) and Gamma^-1 ten times the paper's, so that theta-hat converges within the
/// run; started on the trajectory but with s(0) = (0.05, -0.04).
fn theorem1_config() -> Config {
    let mut c = Config::paper();
    c.options.servo.gamma *= 0.1;
    c.reference = PaperReference::new(0.3, 0.3, 0.0, 0.0, 4.0, 1.6).unwrap();
    c.on_trajectory = true;
    c
}

/// What the Theorem 1 checks record at each sample.
#[derive(Clone, Copy, Debug)]
struct T1Sample {
    t: f64,
    v: f64,
    /// The residual r_p of (33) that the paper bounds, and the sharp r_s.
    r_p: f64,
    r_s: f64,
    s: f64,
    /// |s|_H = sqrt(2 V_r).
    u: f64,
    h_min: f64,
    h_max: f64,
    rho: f64,
    /// rho - |Delta| - k_r of (32).
    rho_margin: f64,
    e_c: f64,
    e_cf: f64,
    theta_error: f64,
    z: f64,
    psi_f: f64,
    /// |s_f| of (37).
    s_f: f64,
    ystar: f64,
}

struct T1Run {
    samples: Vec<T1Sample>,
    failure: Option<Failure>,
    cert: Certificate,
    rig: Rig,
    /// k_r of (32) the bounds use: the configured one, or for rho of (70) (which has none) the
    /// margin the run measured, min over the samples of rho - |Delta| ((32) holds with it).
    k_r: f64,
}

fn theorem1_run(perturbation: Perturbation, t_end: f64) -> T1Run {
    theorem1_run_with(theorem1_config(), perturbation, t_end)
}

fn theorem1_run_with(config: Config, perturbation: Perturbation, t_end: f64) -> T1Run {
    let mut rig = Rig::new(config, perturbation);
    let cert = rig.certificate();
    let x0 = rig.initial_state();
    let mut samples = Vec::new();
    let mut failure = None;
    let end = rig.run(&x0, t_end, 1e-3, 0.01, |r, t, x| match r.point(t, x) {
        Ok(p) => {
            let ev = p.h.symmetric_eigenvalues();
            let (r_s, r_p) = sliding_residuals(r, &p);
            samples.push(T1Sample {
                t,
                v: r.v50(&p, &cert),
                r_p,
                r_s,
                s: p.s.norm(),
                u: (2.0 * r.v_r(&p)).sqrt(),
                h_min: ev.min(),
                h_max: ev.max(),
                rho: p.rho,
                rho_margin: p.rho - p.uncertainty - r.config.k_r(),
                e_c: p.e_c().norm(),
                e_cf: p.e_cf().norm(),
                theta_error: (p.ctrl.ii.theta_hat - r.theta_star).norm(),
                z: r.z(&p).norm(),
                psi_f: r.psi_f(&p).norm(),
                s_f: p.s_f.norm(),
                ystar: p.input.ystar_c.norm(),
            });
            true
        }
        Err(e) => {
            failure = Some(e);
            false
        }
    });
    if let Err(e) = end {
        failure = Some(e);
    }
    let k_r = match rig.config.options.rho {
        Rho::Paper70 { .. } => samples
            .iter()
            .map(|x| x.rho_margin)
            .fold(f64::INFINITY, f64::min),
        _ => rig.config.k_r(),
    };
    T1Run {
        samples,
        failure,
        cert,
        rig,
        k_r,
    }
}

/// V-bar(t) = V(0) + gamma int_0^t max(r, 0) by the trapezoid rule on the samples, and the
/// quadrature's error measured by halving: the same integral on every second sample, the
/// difference carried forward as the largest so far (the tolerance of (1), not a constant).
fn v_bar_and_error(
    s: &[T1Sample],
    gamma: f64,
    r: impl Fn(&T1Sample) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut fine = vec![s[0].v];
    for k in 1..s.len() {
        let dt = s[k].t - s[k - 1].t;
        fine.push(fine[k - 1] + gamma * 0.5 * (r(&s[k]).max(0.0) + r(&s[k - 1]).max(0.0)) * dt);
    }
    let (mut coarse, mut err, mut worst) = (s[0].v, vec![0.0], 0.0f64);
    for k in 1..s.len() {
        if k % 2 == 0 {
            let dt = s[k].t - s[k - 2].t;
            coarse += gamma * 0.5 * (r(&s[k]).max(0.0) + r(&s[k - 2]).max(0.0)) * dt;
            worst = worst.max((coarse - fine[k]).abs());
        }
        // Rounding of V itself: a few ulps of the largest of V(0) and V-bar.
        err.push(worst + 1e-12 * fine[k].max(s[0].v));
    }
    (fine, err)
}

/// sqrt(int |f|^2) over the samples by the trapezoid rule, enlarged by the quadrature's error
/// measured by halving (the same integral on every second sample), so that it is not below
/// the exact integral by more than that error.
fn measured_window_integral(s: &[T1Sample], f: impl Fn(&T1Sample) -> f64) -> f64 {
    let trapezoid = |stride: usize| {
        let mut sum = 0.0;
        let mut k = stride;
        while k < s.len() {
            let (a, b) = (f(&s[k - stride]), f(&s[k]));
            sum += 0.5 * (a * a + b * b) * (s[k].t - s[k - stride].t);
            k += stride;
        }
        // The tail the coarse sum misses when the count is even.
        let last = s.len() - 1 - (s.len() - 1) % stride;
        for k in last + 1..s.len() {
            let (a, b) = (f(&s[k - 1]), f(&s[k]));
            sum += 0.5 * (a * a + b * b) * (s[k].t - s[k - 1].t);
        }
        sum
    };
    let (fine, coarse) = (trapezoid(1), trapezoid(2));
    (fine + (fine - coarse).abs()).sqrt()
}

/// The verdict on Theorem 1's properties for a run, each with its bound derived from theory.
#[derive(Debug)]
struct T1Verdict {
    /// (1): V(t) <= V(0) + gamma int r_p+ and the bounds on |e_cf|, |s|, |theta-hat - theta^*|
    /// that follow, at every sample (and the run did not stop on a singular Jacobian or a
    /// non-finite state).
    bounded: bool,
    /// (1) with the sharp residual r_s: V(t) <= V(0) + gamma int r_s+.
    bounded_sharp: bool,
    /// (2): |s|_H <= sqrt(h-bar) L_2 from the reaching time of (33) on, and
    /// |s|_H <= sqrt(h-bar) L_1 after the exponential phase (s in a layer of order epsilon).
    reaching: bool,
    /// (3): RMS of e_c over the second half below the tolerance from (48), (49), the layer
    /// of (2) and the state at the half.
    tracking: bool,
    /// (3) with the run's own |s_f| on the window: the same inequality with S^2 = int_W
    /// |s_f|^2 measured instead of bounded by the layer, so the tolerance is what (48)-(49)
    /// allow this run, not what they allow any run in the layer.
    tracking_sharp: bool,
    ec_tolerance_sharp: f64,
    t_reach_bound: f64,
    t_reach: Option<f64>,
    layer_bound: f64,
    layer_measured: f64,
    ec_tolerance: f64,
    ec_tolerance_epsilon_part: f64,
    ec_rms: f64,
    ec_rms_first_half: f64,
}

fn theorem1_verdict(run: &T1Run) -> T1Verdict {
    let rig = &run.rig;
    let cert = &run.cert;
    let s = &run.samples;
    let (k_r, eps, k_min) = (run.k_r, rig.epsilon(), rig.k_d().min());
    let gi = rig.gamma_inv();
    let gi_norm = gi.norm(); // Frobenius >= spectral: a safe bound
    let t_end = s.last().unwrap().t;
    // (1) V(t) <= V-bar(t) = V(0) + gamma int_0^t max(r_p, 0) (trapezoid, within its error
    // measured by halving), then the bounds.
    let (v_bar, v_err) = v_bar_and_error(s, cert.gamma, |x| x.r_p);
    let (v_sharp, v_sharp_err) = v_bar_and_error(s, cert.gamma, |x| x.r_s);
    let mut bounded = run.failure.is_none();
    let mut bounded_sharp = run.failure.is_none();
    for k in 1..s.len() {
        bounded_sharp &= s[k].v <= v_sharp[k] + v_sharp_err[k];
    }
    for (k, x) in s.iter().enumerate() {
        let vb = v_bar[k] + v_err[k];
        let z_bound = (2.0 * vb / cert.alpha).sqrt();
        let e_bound = (2.0 * vb).sqrt();
        bounded &= x.v <= vb
            && x.e_cf <= e_bound
            && x.s <= (2.0 * vb / (cert.gamma * x.h_min)).sqrt()
            && x.theta_error <= z_bound + x.psi_f * gi_norm * e_bound;
    }
    // (2) The layers of (69) under (32), for rho-bar, h-bar, h the extremes along the run.
    let rho_bar = s.iter().map(|x| x.rho).fold(0.0, f64::max);
    let h_bar = s.iter().map(|x| x.h_max).fold(0.0, f64::max);
    let h_low = s.iter().map(|x| x.h_min).fold(f64::INFINITY, f64::min);
    // Outside |s| >= L_1, dV_r/dt <= -s^T K_D s; outside L_2, also <= -(k_r/2)|s|.
    let l1 = eps * (rho_bar / k_r - 1.0);
    let l2 = eps * (2.0 * rho_bar / k_r - 1.0);
    let (a, b) = (k_r / (2.0 * h_bar.sqrt()), k_min / h_bar);
    let (u2, u1) = (h_bar.sqrt() * l2, h_bar.sqrt() * l1);
    let u0 = s[0].u;
    // du/dt <= -a - b u outside U_2 = {u <= u2}; then du/dt <= -b u down to U_1.
    let t_reach_bound = if u0 <= u2 {
        0.0
    } else {
        ((u0 + a / b) / (u2 + a / b)).ln() / b
    };
    let t_layer_bound = t_reach_bound + (l2 / l1).ln() / b;
    let t_reach = s.iter().find(|x| x.u <= u2).map(|x| x.t);
    let tol = 1.0 + 1e-6;
    let reaching = run.failure.is_none()
        && s.iter().all(|x| {
            (x.t < t_reach_bound || x.u <= u2 * tol) && (x.t < t_layer_bound || x.u <= u1 * tol)
        });
    let layer_bound = (h_bar / h_low).sqrt() * l1;
    let layer_measured = s
        .iter()
        .filter(|x| x.t >= t_layer_bound)
        .map(|x| x.s)
        .fold(0.0, f64::max);
    // (3) On W = [T/2, T]: by (48) with epsilon_t = 0, e_c = K_p (z_psi + s_f) exactly; by (49),
    // d|z|^2/2 dt <= -mu |z_psi|^2 + g |z_psi| |s_f| (mu = lambda_min M of (21),
    // g = |Gamma^-1 K_p|), so with X^2 = int_W |z_psi|^2, S^2 = int_W |s_f|^2:
    // mu X^2 <= |z(T/2)|^2 / 2 + g X S. |z(T/2)| is bounded by (1); |s_f| on W by the layer
    // after t_layer_bound and by (1) before it.
    let t_half = 0.5 * t_end;
    let k_half = s.iter().position(|x| x.t >= t_half).unwrap();
    let m = iivs::control::m_matrix(&rig.kp(), &gi);
    let mu = m.symmetric_eigenvalues().min();
    let g = (gi * rig.kp()).norm();
    let kp_norm = rig.kp().norm();
    let width = t_end - t_half;
    // The window's initial condition: |z(T/2)| as the state gives it (the bound of (1) would
    // do too, but Theorem 1 gives no rate, so a bound from V(0) alone cannot shrink in time).
    let z_half = s[k_half].z;
    // |s_f| <= sqrt(2 V-bar / delta) always; after t_layer_bound, the filter (37) of an s in
    // the layer forgets its start at rate lambda_f.
    let s_f_any = (2.0 * v_bar[s.len() - 1] / cert.delta).sqrt();
    let s_f_bar = if t_layer_bound < t_half {
        let decay = (-rig.lambda_f() * (t_half - t_layer_bound)).exp();
        s_f_any.min(decay * s_f_any + layer_bound / rig.lambda_f())
    } else {
        s_f_any
    };
    let s_int = width.sqrt() * s_f_bar;
    let window_tolerance = |s_int: f64| {
        let x_int =
            (g * s_int + (g * g * s_int * s_int + 2.0 * mu * z_half * z_half).sqrt()) / (2.0 * mu);
        kp_norm * (x_int + s_int) / width.sqrt()
    };
    let ec_tolerance = window_tolerance(s_int);
    let ec_tolerance_sharp = window_tolerance(measured_window_integral(&s[k_half..], |x| x.s_f));
    let ec_tolerance_epsilon_part = kp_norm * (g / mu + 1.0) * s_f_bar;
    let rms = |from: f64, to: f64| {
        let v: Vec<f64> = s
            .iter()
            .filter(|x| x.t >= from && x.t <= to)
            .map(|x| x.e_c * x.e_c)
            .collect();
        (v.iter().sum::<f64>() / v.len() as f64).sqrt()
    };
    let ec_rms = rms(t_half, t_end);
    let tracking = run.failure.is_none() && ec_rms <= ec_tolerance;
    let tracking_sharp = run.failure.is_none() && ec_rms <= ec_tolerance_sharp;
    T1Verdict {
        bounded,
        bounded_sharp,
        reaching,
        tracking,
        tracking_sharp,
        ec_tolerance_sharp,
        t_reach_bound,
        t_reach,
        layer_bound,
        layer_measured,
        ec_tolerance,
        ec_tolerance_epsilon_part,
        ec_rms,
        ec_rms_first_half: rms(0.0, t_half),
    }
}

#[test]
fn theorem1_properties_from_theory() {
    let run = theorem1_run(Perturbation::None, 30.0);
    assert!(run.failure.is_none(), "{:?}", run.failure);
    let v = theorem1_verdict(&run);
    println!("{v:#?}");
    let s = &run.samples;
    println!(
        "V(0) {:.3e} V(T) {:.3e}; |theta-hat - theta^*| {:.3e} -> {:.3e}",
        s[0].v,
        s.last().unwrap().v,
        s[0].theta_error,
        s.last().unwrap().theta_error
    );
    // The bounds below rest on (32): rho covers the true uncertainty with the margin k_r.
    assert!(s.iter().all(|x| x.rho_margin >= 0.0));
    assert!(v.bounded && v.bounded_sharp, "(1): {v:#?}");
    assert!(v.reaching, "(2): {v:#?}");
    assert!(v.tracking && v.tracking_sharp, "(3): {v:#?}");
    // The statements have content: s starts outside the layer that (33) brings it into, the
    // reaching time bound is finite and met, and the tolerance on e_c is well below the
    // trajectory's size; e_c decreased to it.
    assert!(s[0].u > 2.0 * v.layer_bound * s[0].h_min.sqrt());
    assert!(v.t_reach.unwrap() <= v.t_reach_bound && v.t_reach_bound < 1.0);
    assert!(v.layer_measured <= v.layer_bound);
    let size = s.iter().map(|x| x.ystar).sum::<f64>() / s.len() as f64;
    assert!(
        v.ec_tolerance < 0.2 * size,
        "{} against |y*_c| {size}",
        v.ec_tolerance
    );
    assert!(v.ec_rms < 0.25 * v.ec_rms_first_half);
    // The part of the tolerance that no window length removes is linear in epsilon.
    assert!(v.ec_tolerance_epsilon_part <= v.ec_tolerance);
}

/// Theorem 1 with the paper's own robust law: rho of (70) (M-bar = 20, k = 0, as Section V),
/// epsilon = 1e-2, and the image velocity from the perfect sensor and from the controller's
/// estimate K-hat_p J qdot (what the robot scenarios use), on the Theorem 1 trajectory. (70)
/// bounds no inertia, so (32) is not known in advance: the run measures its margin k_r =
/// min(rho - |Delta|), which must be positive, and the bounds of (1)-(3) are built with it
/// (the reaching time, the layers and the e_c tolerance all depend on it).
#[test]
fn theorem1_with_rho_of_70_epsilon_1e_2_and_the_model_image_velocity() {
    let mut results = Vec::new();
    for image_velocity in [ImageVelocity::Sensor, ImageVelocity::Model] {
        let mut config = Config::paper();
        config.on_trajectory = true;
        config.options.rho = Rho::Paper70 {
            m_bar: 20.0,
            k: 0.0,
        };
        config.options.law = RobustLaw::paper_section_v();
        config.options.image_velocity = image_velocity;
        // s(0) half the layer's width: (70)'s rho grows with |d^2y_r/dt^2|, which an s(0) of
        // 0.05 makes so large that the layer's rate rho / epsilon needs RK4 steps below 1e-7 s
        // (the simulator integrates that loop in sliding coordinates; this rig cannot).
        config.s0 = Vector2::new(5e-3, -4e-3);
        let run = theorem1_run_with(config, Perturbation::None, 10.0);
        assert!(
            run.failure.is_none(),
            "{image_velocity:?}: {:?}, first sample {:?}",
            run.failure,
            run.samples.first()
        );
        let v = theorem1_verdict(&run);
        println!("{image_velocity:?}: k_r measured {:.3e}; {v:#?}", run.k_r);
        assert!(
            run.k_r > 0.0,
            "{image_velocity:?}: (32) fails, margin {}",
            run.k_r
        );
        assert!(
            v.bounded && v.bounded_sharp,
            "{image_velocity:?} (1): {v:#?}"
        );
        assert!(v.reaching, "{image_velocity:?} (2): {v:#?}");
        assert!(v.tracking, "{image_velocity:?} (3): {v:#?}");
        assert!(v.layer_measured <= v.layer_bound);
        // e_c decreases, but the bounds (70) gives are loose: rho exceeds |Delta| by hundreds
        // (the measured k_r), so the layer of (2) is eps (rho-bar / k_r - 1), far wider than the
        // measured one (printed), and (3)'s tolerance is of the curve's size.
        assert!(v.ec_rms < v.ec_rms_first_half);
        let direct = run.rig.kp().norm() * v.layer_measured;
        results.push((image_velocity, v.ec_rms, direct));
    }
    // With F-hat = 0, dy_c/dt enters the law only through rho (via d^2y_r/dt^2): the estimate
    // K-hat_p J qdot and the sensor change rho, and so s inside its layer, and e_c through
    // K_p s_f of (48) only. The two RMS may differ by at most |K_p| times the larger measured
    // layer (measured: 3.5e-9 apart, against 4.8e-6).
    println!("(source, e_c RMS over the second half, |K_p| times the layer): {results:?}");
    let (sensor, model) = (results[0].1, results[1].1);
    let tol = results[0].2.max(results[1].2);
    assert!((sensor - model).abs() <= tol, "{results:?}");
}

/// Which check catches which wrong law: each perturbed law runs the Lyapunov configuration
/// (5 s) and the Theorem 1 configuration (30 s). The expected table is asserted, so the one in
/// the README and the closing note is this test's. (30) and (32) are facts about the
/// plant and rho, not the laws: no perturbation breaks them.
///
/// | perturbation | (53) sharp | (53) paper | (33) sharp | (48) | (49) | T1 (1) | T1 (1) sharp | T1 (2) | T1 (3) | T1 (3) sharp |
/// |---|---|---|---|---|---|---|---|---|---|---|
/// | (43) sign flipped | x | x | | x | x | x | x | x | x | x |
/// | (43) with lambda_f for 2 lambda_f | x | x | | x | x | | x | | | |
/// | (41)/(46) without lambda y_c | x | x | | x | x | | | | | |
/// | (69) with +K_D s | x | | x | | | | | | | |
///
/// T1 (3) sharp is (3) with the run's own |s_f| on the window (measured: the correct law's
/// RMS 4.9e-4 against a tolerance of 1.8e-3, where the layer-bound tolerance is 8.7e-3). The
/// two wrong servo laws still pass it because they still track (e_c RMS 1.3e-2 and 1.8e-3,
/// within their own runs' tolerances 1.7e-2 and 7.6e-3): (3) is a statement about tracking,
/// which a wrong but stable law can satisfy; what they break, (48) and (49), the pointwise
/// columns catch.
///
/// The analysis perturbations are caught on the unperturbed loop (see
/// `lyapunov_53_holds_along_the_cascade`): (49) without its cross term, and (53) with a B
/// whose B_23 is dropped or is the printed (alpha/2) M.
#[test]
fn wrong_laws_fail_the_checks() {
    // Columns: (53) sharp, (53) paper, (33) sharp, (48), (49), T1 (1), T1 (1) sharp, T1 (2),
    // T1 (3), T1 (3) sharp.
    let expected: [(Perturbation, [bool; 10]); 4] = [
        (
            Perturbation::FlipSign43,
            [true, true, false, true, true, true, true, true, true, true],
        ),
        (
            Perturbation::Factor43(1.0),
            [
                true, true, false, true, true, false, true, false, false, false,
            ],
        ),
        (
            Perturbation::DropLambdaYc41,
            [
                true, true, false, true, true, false, false, false, false, false,
            ],
        ),
        (
            Perturbation::FlipKd,
            [
                true, false, true, false, false, false, false, false, false, false,
            ],
        ),
    ];
    let mut table = Vec::new();
    for (p, expect) in expected {
        let r = check_run(p, 5.0);
        assert!(r.failure.is_none(), "{p:?}: {:?}", r.failure);
        // (30) and (32) hold whatever the law.
        assert!(!r.caught(4) && !r.caught(5), "{p:?}: {:?}", r.worst);
        let run = theorem1_run(p, 30.0);
        let v = theorem1_verdict(&run);
        let caught = [
            r.caught(0),
            r.caught(1),
            r.caught(6),
            r.caught(8),
            r.caught(9),
            !v.bounded,
            !v.bounded_sharp,
            !v.reaching,
            !v.tracking,
            !v.tracking_sharp,
        ];
        println!(
            "{p:?}: first failures {:?}; Theorem 1 run stopped: {:?}; e_c RMS {:.2e} (tolerance {:.2e}, sharp {:.2e})",
            r.first_failure, run.failure, v.ec_rms, v.ec_tolerance, v.ec_tolerance_sharp
        );
        table.push((p, caught, expect));
    }
    println!("| perturbation | (53) sharp | (53) paper | (33) sharp | (48) | (49) | T1 (1) | T1 (1) sharp | T1 (2) | T1 (3) | T1 (3) sharp |");
    for (p, caught, _) in &table {
        let cells: Vec<&str> = caught.iter().map(|c| if *c { "x" } else { "" }).collect();
        println!("| {p:?} | {} |", cells.join(" | "));
    }
    for (p, caught, expect) in &table {
        assert_eq!(caught, expect, "{p:?}");
    }
}
