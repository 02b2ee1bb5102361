//! The cascade I&I law (41)-(46) on the ideal cascade plant dy_c/dt = -lambda y_c +
//! lambda y_c0 + K_p v_r ((34) with s = 0, seen through (1)), and the bias columns.

mod control_support;

use control_support::*;
use iivs::control::*;
use iivs::vision::Camera;
use nalgebra::Vector2;

fn camera(yc0: Vector2<f64>) -> Camera {
    Camera::from_rotation_and_discrepancy(0.5, 0.5)
        .unwrap()
        .with_bias(yc0)
        .unwrap()
}

fn cascade_loop(gamma_scale: f64, bias_columns: bool, yc0: Vector2<f64>) -> Loop<PaperReference> {
    let mut o = IiOptions::paper_section_v();
    o.gamma *= gamma_scale;
    o.bias_columns = bias_columns;
    Loop {
        servo: IiServo::new(o).unwrap(),
        traj: paper_traj(),
        kp: camera(yc0).kp(),
        plant: Plant::Cascade { lambda: 1.0, yc0 },
    }
}

fn start(lp: &Loop<PaperReference>, offset: Vector2<f64>) -> X {
    let ys0 = lp.traj.initial_state(0.0);
    let yc0 = ys0 + offset;
    join(&yc0, &ys0, &lp.servo.initial_state(&yc0, &ys0))
}

/// Central differences of `g` along an RK4 trajectory of `lp`, compared with `exact`, at several
/// times; returns the largest error relative to the scale of `exact`.
fn max_fd_error(
    lp: &Loop<PaperReference>,
    g: impl Fn(f64, &X) -> Vector2<f64>,
    exact: impl Fn(f64, &X) -> Vector2<f64>,
) -> f64 {
    let mut x = start(lp, Vector2::new(0.01, -0.01));
    let (h, d) = (1e-2, 3e-6);
    let mut t = 0.0;
    let mut worst: f64 = 0.0;
    for k in 0..2_000 {
        if k % 97 == 0 {
            let xp = lp.step(t, &x, d);
            let xm = lp.step(t, &x, -d);
            let fd = (g(t + d, &xp) - g(t - d, &xm)) / (2.0 * d);
            let ex = exact(t, &x);
            worst = worst.max((fd - ex).norm() / (1e-9 + ex.norm()));
        }
        x = lp.step(t, &x, h);
        t += h;
    }
    worst
}

/// Design brief: with Psi-bar_f computed algebraically by (41), d/dt of v_rf of (45) equals
/// -lambda_f v_rf + v_r with v_r of (46), i.e. (46) is exactly the unfiltered (45).
#[test]
fn v_rf_of_45_is_the_filtered_v_r_of_46() {
    for bias in [false, true] {
        let lp = cascade_loop(1e-2, bias, Vector2::new(0.03, -0.02));
        let vrf = |t: f64, x: &X| {
            let p = split(x);
            lp.servo.filtered_output(&p.ctrl, &lp.measurement(t, x))
        };
        let rhs = |t: f64, x: &X| {
            let p = split(x);
            let m = lp.measurement(t, x);
            lp.servo.output(&p.ctrl, &m)
                - lp.servo.filtered_output(&p.ctrl, &m) * lp.servo.lambda_f()
        };
        let err = max_fd_error(&lp, vrf, rhs);
        assert!(err < 1e-7, "bias = {bias}: relative error {err}");
    }
}

/// dv_r/dt from [`IiServo::output_rate`] against a central difference of v_r along the closed
/// loop, for the cascade (with and without bias columns) and the kinematic form.
#[test]
fn output_rate_matches_finite_difference() {
    for (form, bias) in [
        (Form::Cascade { lambda: 1.0 }, false),
        (Form::Cascade { lambda: 1.0 }, true),
        (Form::Kinematic, false),
    ] {
        let mut lp = cascade_loop(1e-2, bias, Vector2::new(0.03, -0.02));
        if form == Form::Kinematic {
            let mut o = IiOptions::paper_section_v();
            o.gamma *= 1e-2;
            o.form = form;
            lp.servo = IiServo::new(o).unwrap();
            lp.plant = Plant::Velocity;
        }
        let vr = |t: f64, x: &X| {
            let p = split(x);
            lp.servo.output(&p.ctrl, &lp.measurement(t, x))
        };
        let rate = |t: f64, x: &X| {
            let p = split(x);
            lp.servo
                .output_rate(&p.ctrl, &lp.measurement(t, x), &lp.rates(t, x))
        };
        let err = max_fd_error(&lp, vr, rate);
        assert!(err < 1e-7, "{form:?}, bias = {bias}: relative error {err}");
    }
}

/// Cascade law on the ideal cascade plant (y_c0 = 0): e_c -> 0 and, with the larger
/// Gamma^{-1}, theta-hat -> theta^*; with the paper's Gamma the error shrinks but slowly.
#[test]
fn cascade_law_tracks_on_ideal_cascade_plant() {
    let cam = camera(Vector2::zeros());
    let ts = iivs::control::ideal_parameters(&cam.kp(), &cam.yc0(), 1.0, 1.0).unwrap();
    let lp = cascade_loop(1e-3, false, Vector2::zeros());
    let mut x = start(&lp, Vector2::new(0.01, -0.01));
    let h = 1e-2;
    let mut t = 0.0;
    for _ in 0..15_000 {
        x = lp.step(t, &x, h);
        t += h;
    }
    let p = split(&x);
    assert!(
        (p.y_c - p.ystar_c).norm() < 1e-10,
        "e_c = {}",
        p.y_c - p.ystar_c
    );
    assert!((p.ctrl.theta_hat - ts).norm() < 1e-8);

    let lp = cascade_loop(1.0, false, Vector2::zeros());
    let mut x = start(&lp, Vector2::new(0.01, -0.01));
    let e0 = (Vector2::new(0.01, -0.01) as Vector2<f64>).norm();
    let mut t = 0.0;
    for _ in 0..20_000 {
        x = lp.step(t, &x, h);
        t += h;
    }
    let p = split(&x);
    let e = (p.y_c - p.ystar_c).norm();
    assert!(e < e0 / 5.0, "|e_c| {e0} -> {e}");
}

/// RMS of e_c over the last `window` seconds of a run of `t_end` seconds.
fn tail_rms(lp: &Loop<PaperReference>, t_end: f64, window: f64) -> (f64, X) {
    let mut x = start(lp, Vector2::zeros());
    let h = 1e-2;
    let n = (t_end / h).round() as usize;
    let n0 = ((t_end - window) / h).round() as usize;
    let (mut t, mut acc, mut cnt) = (0.0, 0.0, 0usize);
    for k in 0..n {
        x = lp.step(t, &x, h);
        t += h;
        if k >= n0 {
            let p = split(&x);
            acc += (p.y_c - p.ystar_c).norm_squared();
            cnt += 1;
        }
    }
    ((acc / cnt as f64).sqrt(), x)
}

/// y_c0 != 0: the four-parameter law leaves a steady error, the six-parameter law removes it,
/// and its bias estimate converges to b^* = -lambda K_p^{-1} y_c0.
#[test]
fn bias_columns_remove_the_steady_error() {
    let yc0 = Vector2::new(0.05, -0.03);
    let period = 8.0 * std::f64::consts::PI; // common period of w_r = 0.5 and 1.5 w_r
                                             // kappa of the order of lambda_f |w_f| for this trajectory (see the ii_servo docs).
    let kappa = 0.03;
    let (rms4, _) = tail_rms(&cascade_loop(3e-3, false, yc0), 300.0, period);
    let mut six = cascade_loop(3e-3, true, yc0);
    let mut o = IiOptions::paper_section_v();
    o.gamma *= 3e-3;
    o.bias_columns = true;
    o.bias_scale = kappa;
    six.servo = IiServo::new(o).unwrap();
    let (rms6, x6) = tail_rms(&six, 300.0, period);
    assert!(rms4 > 1e-3, "four parameters: rms {rms4}");
    assert!(rms6 < 1e-8, "six parameters: rms {rms6}");
    let ideal = {
        let c = camera(yc0);
        iivs::control::ideal_parameters(&c.kp(), &c.yc0(), 1.0, kappa)
    }
    .unwrap();
    let th = split(&x6).ctrl.theta_hat;
    assert!((th - ideal).norm() < 1e-6, "theta-hat {th} vs {ideal}");
}

/// With theta-hat(0) the ideal six-vector and a consistent start, the biased plant is tracked
/// exactly from t = 0.
#[test]
fn ideal_six_parameters_track_biased_plant_exactly() {
    let yc0 = Vector2::new(0.05, -0.03);
    let ideal = {
        let c = camera(yc0);
        iivs::control::ideal_parameters(&c.kp(), &c.yc0(), 1.0, 1.0)
    }
    .unwrap();
    let mut o = IiOptions::paper_section_v();
    o.bias_columns = true;
    o.theta_hat0 = ideal.fixed_rows::<4>(0).into_owned();
    o.bias_hat0 = ideal.fixed_rows::<2>(4).into_owned();
    let lp = Loop {
        servo: IiServo::new(o).unwrap(),
        traj: paper_traj(),
        kp: camera(yc0).kp(),
        plant: Plant::Cascade { lambda: 1.0, yc0 },
    };
    let mut x = start(&lp, Vector2::zeros());
    let mut t = 0.0;
    for _ in 0..5_000 {
        let p = split(&x);
        assert!((p.y_c - p.ystar_c).norm() < 1e-12, "t = {t}");
        x = lp.step(t, &x, 1e-2);
        t += 1e-2;
    }
    assert!((split(&x).ctrl.theta_hat - ideal).norm() < 1e-12);
}
