//! The kinematic I&I law of Section II-A, (4)-(24), on the ideal velocity plant dy_c/dt = K_p v.

mod control_support;

use control_support::*;
use iivs::control::*;
use iivs::vision::Camera;
use nalgebra::{Matrix2, Vector2};

fn paper_camera() -> Camera {
    Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap()
}

fn kinematic_loop(gamma_scale: f64) -> Loop<PaperReference> {
    let mut o = IiOptions::paper_section_v();
    o.form = Form::Kinematic;
    o.gamma *= gamma_scale;
    Loop {
        servo: IiServo::new(o).unwrap(),
        traj: paper_traj(),
        kp: paper_camera().kp(),
        plant: Plant::Velocity,
    }
}

/// Initial state with epsilon_t of (3) equal to zero: y_cf(0) and y*_cf(0) chosen freely, then
/// y_c(0) = lambda_f y_cf(0) + K_p v_f(0), so dy_cf/dt = K_p v_f holds at t = 0 and hence always.
fn consistent_start(lp: &Loop<PaperReference>, e_cf0: Vector2<f64>) -> X {
    let ys0 = lp.traj.initial_state(0.0);
    let lf = lp.servo.lambda_f();
    let mut c = lp.servo.initial_state(&ys0, &ys0);
    c.y_cf += e_cf0;
    // v_f depends on y_c only through the measurement's y_c, which (7) does not use.
    let m = ServoInput {
        y_c: ys0,
        ystar_c: ys0,
        ystar_c_dot: lp.traj.derivative(0.0, &ys0),
    };
    let v_f = lp.servo.filtered_output(&c, &m);
    let y_c0 = c.y_cf * lf + lp.kp * v_f;
    join(&y_c0, &ys0, &c)
}

fn theta_star6() -> Params {
    ideal_parameters(&paper_camera().kp(), &Vector2::zeros(), 0.0, 1.0).unwrap()
}

/// e_c -> 0 for the paper's parameters, and V of (19) with z of (16) and alpha satisfying (23)
/// never increases; its rate matches (20), i.e. the error equations (17)-(18) hold.
#[test]
fn kinematic_law_paper_parameters_lyapunov_decreases() {
    let lp = kinematic_loop(1.0);
    let kp = lp.kp;
    let m_mat = m_matrix(&kp, &lp.servo.gamma_inv());
    let lf = lp.servo.lambda_f();
    // (23) holds for alpha lambda_f > lambda_max{K_p M^-1 K_p^T} (the Schur complement of (59)).
    let km = kp * m_mat.try_inverse().unwrap() * kp.transpose();
    let alpha = 2.0 * km.symmetric_eigenvalues().max() / lf;
    let ts = theta_star6();
    let v_of = |t: f64, x: &X| {
        let p = split(x);
        let m = lp.measurement(t, x);
        v19(&p.ctrl.e_cf(), &lp.servo.z(&p.ctrl, &m, &ts), alpha)
    };
    let mut x = consistent_start(&lp, Vector2::new(1e-3, -1e-3));
    let e0 = {
        let p = split(&x);
        (p.y_c - p.ystar_c).norm()
    };
    assert!(e0 > 5e-3, "the start must have a visible error, got {e0}");
    let h = 2e-3;
    let mut t = 0.0;
    let mut v_prev = v_of(t, &x);
    let mut max_rate_err: f64 = 0.0;
    for k in 0..50_000 {
        if k % 499 == 0 {
            // (20) against a central difference of V along the trajectory.
            let d = 1e-4;
            let xp = lp.step(t, &x, d);
            let xm = lp.step(t, &x, -d);
            let fd = (v_of(t + d, &xp) - v_of(t - d, &xm)) / (2.0 * d);
            let p = split(&x);
            let m = lp.measurement(t, &x);
            let z_psi = lp.servo.psi_f(&p.ctrl, &m) * lp.servo.z(&p.ctrl, &m, &ts);
            let rate = v19_rate(&p.ctrl.e_cf(), &z_psi, &kp, &m_mat, lf, alpha);
            max_rate_err = max_rate_err.max((fd - rate).abs() / (1e-12 + rate.abs()));
            assert!(rate <= 0.0, "(23) violated at t = {t}: dV/dt = {rate}");
        }
        x = lp.step(t, &x, h);
        t += h;
        let v = v_of(t, &x);
        assert!(
            v <= v_prev * (1.0 + 1e-9) + 1e-18,
            "V rose at t = {t}: {v_prev} -> {v}"
        );
        v_prev = v;
    }
    assert!(
        max_rate_err < 1e-5,
        "(20) vs finite difference: {max_rate_err}"
    );
    let p = split(&x);
    let e_end = (p.y_c - p.ystar_c).norm();
    // The paper's small trajectory adapts slowly: a residual of order 1e-3 (design brief).
    assert!(e_end < e0 / 5.0, "|e_c| {e0} -> {e_end}");
}

/// With larger Gamma^{-1} the same law reaches e_c = 0 and theta-hat = theta^* (Corollary 1).
#[test]
fn kinematic_law_converges_to_theta_star_with_larger_gain() {
    let lp = kinematic_loop(1e-3);
    let ys0 = lp.traj.initial_state(0.0);
    let yc0 = ys0 + Vector2::new(0.01, -0.01);
    let mut x = join(&yc0, &ys0, &lp.servo.initial_state(&yc0, &ys0));
    let h = 1e-2;
    let mut t = 0.0;
    for _ in 0..30_000 {
        x = lp.step(t, &x, h);
        t += h;
    }
    let p = split(&x);
    assert!(
        (p.y_c - p.ystar_c).norm() < 1e-9,
        "e_c = {}",
        p.y_c - p.ystar_c
    );
    let err = (p.ctrl.theta_hat - theta_star6()).norm();
    assert!(err < 1e-6, "|theta-hat - theta*| = {err}");
}

/// theta-hat(0) = theta^*, y_c(0) = y*_c(0), filters at steady state (e_cf(0) = 0): exact
/// tracking, theta-hat stays at theta^*, and v equals the ideal K_p^{-1} dy*_c/dt.
#[test]
fn ideal_parameters_give_exact_tracking() {
    let cam = paper_camera();
    let mut o = IiOptions::paper_section_v();
    o.form = Form::Kinematic;
    o.theta_hat0 = cam.theta_star();
    let lp = Loop {
        servo: IiServo::new(o).unwrap(),
        traj: paper_traj(),
        kp: cam.kp(),
        plant: Plant::Velocity,
    };
    let ys0 = lp.traj.initial_state(0.0);
    let mut x = join(&ys0, &ys0, &lp.servo.initial_state(&ys0, &ys0));
    let h = 1e-2;
    let mut t = 0.0;
    for _ in 0..5_000 {
        let p = split(&x);
        let m = lp.measurement(t, &x);
        assert!((p.y_c - p.ystar_c).norm() < 1e-12);
        let v = lp.servo.output(&p.ctrl, &m);
        assert!((v - cam.kp_inverse() * m.ystar_c_dot).norm() < 1e-12);
        x = lp.step(t, &x, h);
        t += h;
    }
    let p = split(&x);
    assert!((p.ctrl.theta_hat - theta_star6()).norm() < 1e-12);
}

#[test]
fn invalid_options_are_typed_errors() {
    let base = IiOptions::paper_section_v();
    let mut o = base;
    o.lambda_f = 0.0;
    assert!(matches!(
        IiServo::new(o),
        Err(ControlError::NotPositive {
            name: "lambda_f",
            ..
        })
    ));
    let mut o = base;
    o.gamma = Matrix2::new(1.0, 2.0, 2.0, 4.0);
    assert!(matches!(
        IiServo::new(o),
        Err(ControlError::SingularGamma { .. })
    ));
    let mut o = base;
    o.theta_hat0[2] = f64::INFINITY;
    assert!(matches!(
        IiServo::new(o),
        Err(ControlError::NonFinite { .. })
    ));
    let mut o = base;
    o.form = Form::Cascade { lambda: -1.0 };
    assert!(matches!(
        IiServo::new(o),
        Err(ControlError::NotPositive { name: "lambda", .. })
    ));
    let mut o = base;
    o.bias_hat0 = Vector2::new(1.0, 0.0);
    assert!(matches!(
        IiServo::new(o),
        Err(ControlError::BiasWithoutColumns)
    ));
    assert!(matches!(
        ideal_parameters(&Matrix2::zeros(), &Vector2::zeros(), 1.0, 1.0),
        Err(ControlError::SingularKp { .. })
    ));
}
