//! Condition (15) and the stability certificate of Section IV-B, (55)-(62).

use iivs::control::*;
use iivs::vision::Camera;
use nalgebra::{Matrix2, Matrix4, SMatrix, SVector, Vector2};
use proptest::prelude::*;

fn paper_gamma() -> Matrix2<f64> {
    Matrix2::new(8e-3, 0.0, 0.0, 1e-2)
}

fn paper_kp() -> Matrix2<f64> {
    Camera::from_rotation_and_discrepancy(0.5, 0.5)
        .unwrap()
        .kp()
}

/// Closed form of the smallest eigenvalue of K_p Gamma^T + Gamma K_p^T for K_p of (71) and a
/// diagonal Gamma = diag(g1, g2): [2 g1 cos phi, (g2 - h g1) sin phi; ., 2 g2 h cos phi].
fn c15_closed_form(phi: f64, h: f64, g1: f64, g2: f64) -> f64 {
    let (a, b, c) = (
        2.0 * g1 * phi.cos(),
        (g2 - h * g1) * phi.sin(),
        2.0 * g2 * h * phi.cos(),
    );
    0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt()
}

#[test]
fn condition_15_holds_for_paper_gamma_and_fails_for_sign_flip() {
    let kp = paper_kp();
    let ok = condition15_min_eig(&kp, &paper_gamma());
    assert!(ok > 0.0);
    assert!((ok - c15_closed_form(0.5, 0.5, 8e-3, 1e-2)).abs() < 1e-15);
    let flipped = Matrix2::new(-8e-3, 0.0, 0.0, 1e-2);
    let bad = condition15_min_eig(&kp, &flipped);
    assert!(bad < 0.0);
    assert!((bad - c15_closed_form(0.5, 0.5, -8e-3, 1e-2)).abs() < 1e-15);
    // (15) <=> M of (21) > 0 (congruence through Gamma).
    for g in [
        paper_gamma(),
        flipped,
        Matrix2::new(1e-2, 5e-3, -2e-3, 4e-3),
    ] {
        let m = m_matrix(&kp, &g.try_inverse().unwrap());
        let m_min = m.symmetric_eigenvalues().min();
        assert_eq!(m_min > 0.0, condition15_min_eig(&kp, &g) > 0.0);
    }
}

#[test]
fn condition_15_worst_case_over_grid() {
    let g = paper_gamma();
    let w = condition15_worst_over_grid(&g, (0.0, 0.8), (0.3, 1.5), 21, 15).unwrap();
    let mut brute = f64::INFINITY;
    for i in 0..21 {
        for j in 0..15 {
            let phi = 0.8 * i as f64 / 20.0;
            let h = 0.3 + 1.2 * j as f64 / 14.0;
            brute = brute.min(c15_closed_form(phi, h, 8e-3, 1e-2));
        }
    }
    assert!((w.min_eig - brute).abs() < 1e-15);
    assert!(w.min_eig > 0.0, "(15) holds on this range: {w:?}");
    assert!((c15_closed_form(w.phi, w.h, 8e-3, 1e-2) - w.min_eig).abs() < 1e-15);
    // Towards a quarter turn the diagonal of K_p Gamma^T + Gamma K_p^T vanishes: (15) fails.
    let far = condition15_worst_over_grid(&g, (0.0, 1.5), (0.25, 2.0), 31, 15).unwrap();
    assert!(far.min_eig < 0.0 && far.phi > 1.0, "{far:?}");
    assert!(condition15_worst_over_grid(&g, (0.0, 1.0), (-1.0, 1.0), 3, 3).is_err());
    assert!(condition15_worst_over_grid(&g, (0.0, 1.0), (0.5, 1.0), 0, 3).is_err());
}

#[test]
fn certificate_for_paper_parameters() {
    let kp = paper_kp();
    let k_d = Vector2::new(2.0, 2.0);
    for cross in [CrossTerm::Derived, CrossTerm::Paper55] {
        let opts = CertificateOptions {
            margin: 2.0,
            cross_term: cross,
        };
        let c = stability_certificate(&kp, &paper_gamma(), 10.0, &k_d, opts).unwrap();
        assert!(c.alpha > 0.0 && c.delta > 0.0 && c.gamma > 0.0, "{c:?}");
        assert!(c.min_eig_b > 0.0);
        assert!((c.b - c.b.transpose()).norm() == 0.0);
        // Independent check of positive definiteness.
        assert!(c.b.cholesky().is_some());
        // (59) as the paper states it.
        let m = m_matrix(&kp, &paper_gamma().try_inverse().unwrap());
        let bound = (kp * m.try_inverse().unwrap() * kp.transpose())
            .symmetric_eigenvalues()
            .max();
        assert!(c.alpha * 10.0 > bound);
    }
    // Below the Schur bounds B is not positive definite: a tiny alpha breaks (57).
    let b = b_matrix(
        &kp,
        &paper_gamma(),
        10.0,
        &k_d,
        BWeights {
            alpha: 1e-9,
            delta: 1.0,
            gamma: 1.0,
        },
        CrossTerm::Derived,
    )
    .unwrap();
    assert!(b.cholesky().is_none());
}

#[test]
fn certificate_reports_which_condition_failed() {
    let kp = paper_kp();
    let k_d = Vector2::new(2.0, 2.0);
    let flipped = Matrix2::new(-8e-3, 0.0, 0.0, 1e-2);
    let r = stability_certificate(&kp, &flipped, 10.0, &k_d, CertificateOptions::default());
    assert!(matches!(r, Err(CertificateError::Condition15 { min_eig }) if min_eig < 0.0));
    let r = stability_certificate(
        &kp,
        &paper_gamma(),
        0.0,
        &k_d,
        CertificateOptions::default(),
    );
    assert!(matches!(
        r,
        Err(CertificateError::Invalid(ControlError::NotPositive { .. }))
    ));
    let r = stability_certificate(
        &kp,
        &paper_gamma(),
        10.0,
        &Vector2::new(2.0, -1.0),
        CertificateOptions::default(),
    );
    assert!(matches!(r, Err(CertificateError::Invalid(_))));
    let opts = CertificateOptions {
        margin: 1.0,
        cross_term: CrossTerm::Derived,
    };
    assert!(stability_certificate(&kp, &paper_gamma(), 10.0, &k_d, opts).is_err());
}

/// dV/dt of (50) along the servo's own closed loop equals -eta^T B eta (53) for B of (55)
/// with the derived cross term, the V_r part replaced by its (52) bound -gamma s^T K_D s: the
/// I&I law of (41)-(46) ([`IiServo::output`], [`IiServo::derivatives`]) on the plant
/// dy_c/dt = -lambda y_c + K_p (v_r + s) ((34) through (1)) with a prescribed s(t), its
/// filter s_f of (37), and de_cf/dt, dz/dt by central differences along the trajectory (not
/// (48), (49) written out). The printed B_23 = (alpha/2) M does not reproduce it, because
/// Gamma^{-1} K_p is not symmetric here.
#[test]
fn b_of_55_reproduces_the_lyapunov_derivative() {
    let kp = paper_kp();
    let gamma = paper_gamma() * 0.1;
    let (lf, lambda, alpha, delta, gv) = (10.0, 1.0, 0.7, 1.3, 2.1);
    let k_d = Vector2::new(2.0, 3.0);
    let b_d = b_matrix(
        &kp,
        &gamma,
        lf,
        &k_d,
        BWeights {
            alpha,
            delta,
            gamma: gv,
        },
        CrossTerm::Derived,
    )
    .unwrap();
    let b_p = b_matrix(
        &kp,
        &gamma,
        lf,
        &k_d,
        BWeights {
            alpha,
            delta,
            gamma: gv,
        },
        CrossTerm::Paper55,
    )
    .unwrap();
    let mut o = IiOptions::paper_section_v();
    o.gamma = gamma;
    let servo = IiServo::new(o).unwrap();
    let traj = DesiredTrajectory::new(PaperReference::paper_section_v());
    let theta_star = servo.ideal_parameters(&kp, &Vector2::zeros()).unwrap();
    let s_of = |t: f64| Vector2::new(0.02 * (3.0 * t).sin(), 0.015 * (2.0 * t).cos());
    // State: y_c, y*_c, the servo's state (10), s_f.
    type X = SVector<f64, 16>;
    let unpack = |x: &X| {
        let ii = IiState::from_vector(&x.fixed_rows::<10>(4).into_owned());
        let (y_c, ystar) = (
            x.fixed_rows::<2>(0).into_owned(),
            x.fixed_rows::<2>(2).into_owned(),
        );
        (y_c, ystar, ii, x.fixed_rows::<2>(14).into_owned())
    };
    let input = |t: f64, x: &X| {
        let (y_c, ystar, _, _) = unpack(x);
        ServoInput {
            y_c,
            ystar_c: ystar,
            ystar_c_dot: traj.derivative(t, &ystar),
        }
    };
    let f = |t: f64, x: &X| -> X {
        let (y_c, _, ii, s_f) = unpack(x);
        let m = input(t, x);
        let v_r = servo.output(&ii, &m);
        let d = servo.derivatives(&ii, &m);
        let mut dx = X::zeros();
        dx.fixed_rows_mut::<2>(0)
            .copy_from(&(-y_c * lambda + kp * (v_r + s_of(t))));
        dx.fixed_rows_mut::<2>(2).copy_from(&m.ystar_c_dot);
        dx.fixed_rows_mut::<10>(4).copy_from(&d.to_vector());
        dx.fixed_rows_mut::<2>(14).copy_from(&(s_of(t) - s_f * lf));
        dx
    };
    let rk4 = |t: f64, x: &X, h: f64| {
        let k1 = f(t, x);
        let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)));
        let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)));
        let k4 = f(t + h, &(x + k3 * h));
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    };
    // The filter part of (50) and eta of (54).
    let v = |t: f64, x: &X| {
        let (_, _, ii, s_f) = unpack(x);
        let z = servo.z(&ii, &input(t, x), &theta_star);
        v50_filter_part(&ii.e_cf(), &z, &s_f, alpha, delta)
    };
    let eta_at = |t: f64, x: &X| {
        let (_, _, ii, s_f) = unpack(x);
        let m = input(t, x);
        let z_psi = servo.psi_f(&ii, &m) * servo.z(&ii, &m, &theta_star);
        eta(&ii.e_cf(), &z_psi, &s_f, &s_of(t))
    };
    // Start 0.01 off the trajectory, with s_f(0) such that (39) holds (epsilon_t = 0).
    let ystar0 = traj.initial_state(0.0);
    let y_c0 = ystar0 + Vector2::new(0.01, -0.01);
    let ii0 = servo.initial_state(&y_c0, &ystar0);
    let m0 = ServoInput {
        y_c: y_c0,
        ystar_c: ystar0,
        ystar_c_dot: traj.derivative(0.0, &ystar0),
    };
    let y_cf_dot0 = y_c0 - ii0.y_cf * lf;
    let s_f0 = kp.try_inverse().unwrap() * (y_cf_dot0 + ii0.y_cf * lambda)
        - servo.filtered_output(&ii0, &m0);
    let mut x = X::zeros();
    x.fixed_rows_mut::<2>(0).copy_from(&y_c0);
    x.fixed_rows_mut::<2>(2).copy_from(&ystar0);
    x.fixed_rows_mut::<10>(4).copy_from(&ii0.to_vector());
    x.fixed_rows_mut::<2>(14).copy_from(&s_f0);
    let (h, d) = (1e-3, 1e-5);
    let mut t = 0.0;
    let (mut worst_derived, mut worst_paper): (f64, f64) = (0.0, 0.0);
    for k in 0..5000 {
        if k % 50 == 0 {
            let v_dot = (v(t + d, &rk4(t, &x, d)) - v(t - d, &rk4(t, &x, -d))) / (2.0 * d);
            let e = eta_at(t, &x);
            let s = s_of(t);
            // The V_r part of B, gamma s^T K_D s, added back: this V has no V_r.
            let back = gv * s.dot(&k_d.component_mul(&s));
            let q_d = -(e.transpose() * b_d * e)[0] + back;
            let q_p = -(e.transpose() * b_p * e)[0] + back;
            let scale = v_dot.abs() + back + (e.transpose() * b_d * e)[0].abs();
            worst_derived = worst_derived.max((v_dot - q_d).abs() / scale);
            worst_paper = worst_paper.max((v_dot - q_p).abs() / scale);
        }
        x = rk4(t, &x, h);
        t += h;
    }
    println!("derived B_23 {worst_derived:e}, printed {worst_paper:e}");
    assert!(worst_derived < 1e-6, "derived B_23: {worst_derived:e}");
    assert!(
        worst_paper > 1e-2,
        "the printed cross term should differ: {worst_paper:e}"
    );
}

fn sym_min(a: &Matrix2<f64>) -> f64 {
    ((a + a.transpose()) * 0.5).symmetric_eigenvalues().min()
}

/// The blocks of (55)/(60) read back from [`b_matrix`]: A of (59) (4x4), C (the third block row
/// left of the diagonal, 2x4), B_11 of (60) (6x6), D = [0 0 -delta/2 I] (2x6).
#[allow(clippy::type_complexity)]
fn blocks(
    b: &SMatrix<f64, 8, 8>,
) -> (
    Matrix4<f64>,
    SMatrix<f64, 2, 4>,
    SMatrix<f64, 6, 6>,
    SMatrix<f64, 2, 6>,
) {
    (
        b.fixed_view::<4, 4>(0, 0).into_owned(),
        b.fixed_view::<2, 4>(4, 0).into_owned(),
        b.fixed_view::<6, 6>(0, 0).into_owned(),
        b.fixed_view::<2, 6>(6, 0).into_owned(),
    )
}

/// The right-hand factor of (61) is the transpose of its left-hand factor, the third block row
/// of (60) left of the diagonal, whose first block is B_31 = -K_p^T / 2: so it holds -K_p / 2,
/// not the printed -K_p^T / 2. With the paper's own B (B_23 = (alpha/2) M) and K_p of (71)
/// (not symmetric), the printed factor gives a smaller bound than the Schur complement: a
/// delta between the two satisfies the printed (61) (in the lambda_f delta form of the module
/// docs), yet B_11 of (60) is not positive definite; above the Schur bound it is.
#[test]
fn the_right_hand_factor_of_61_holds_minus_kp_over_2() {
    let kp = paper_kp();
    let k_d = Vector2::new(2.0, 2.0);
    let (lf, alpha) = (10.0, 0.02);
    let b = b_matrix(
        &kp,
        &paper_gamma(),
        lf,
        &k_d,
        BWeights {
            alpha,
            delta: 0.0,
            gamma: 0.0,
        },
        CrossTerm::Paper55,
    )
    .unwrap();
    let (a, c, _, _) = blocks(&b);
    assert!(a.cholesky().is_some(), "A of (59) positive definite");
    assert_eq!(b.fixed_view::<2, 2>(0, 4).into_owned(), -kp * 0.5);
    assert_eq!(
        c.fixed_view::<2, 2>(0, 0).into_owned(),
        -kp.transpose() * 0.5
    );
    let a_inv = a.try_inverse().unwrap();
    let schur = (c * a_inv * c.transpose()).symmetric_eigenvalues().max();
    let mut printed_right = c.transpose();
    printed_right
        .fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&(-kp.transpose() * 0.5));
    let printed = (c * a_inv * printed_right)
        .complex_eigenvalues()
        .map(|z| z.re)
        .max();
    println!("lambda_max with -K_p/2: {schur:.6}, with the printed -K_p^T/2: {printed:.6}");
    assert!(printed < schur * (1.0 - 1e-3), "{printed} vs {schur}");
    let b11_pd = |delta: f64| {
        let b = b_matrix(
            &kp,
            &paper_gamma(),
            lf,
            &k_d,
            BWeights {
                alpha,
                delta,
                gamma: 0.0,
            },
            CrossTerm::Paper55,
        )
        .unwrap();
        blocks(&b).2.cholesky().is_some()
    };
    assert!(!b11_pd(0.5 * (printed + schur) / lf));
    assert!(b11_pd(schur * (1.0 + 1e-6) / lf));
    assert!(!b11_pd(schur * (1.0 - 1e-6) / lf));
}

/// A Gamma for which (15) holds with K_p: Gamma^-1 K_p = P + w J with P > 0 (M of (21) = P)
/// and J the quarter turn, so Gamma = K_p (P + w J)^-1.
fn gamma_satisfying_15(kp: &Matrix2<f64>, l: [f64; 3], w: f64, scale: f64) -> Matrix2<f64> {
    let low = Matrix2::new(l[0], 0.0, l[1], l[2]);
    let p = low * low.transpose() + Matrix2::identity() * 1e-2;
    let j = Matrix2::new(0.0, -1.0, 1.0, 0.0);
    kp * (p + j * w).try_inverse().unwrap() * scale
}

fn kp_strategy() -> impl Strategy<Value = Matrix2<f64>> {
    prop::array::uniform4(-2.0..2.0f64)
        .prop_map(|a| Matrix2::new(a[0], a[1], a[2], a[3]))
        .prop_filter("well conditioned", |m| {
            m.determinant().abs() > 0.05 * m.norm_squared()
        })
}

fn gamma_strategy() -> impl Strategy<Value = Matrix2<f64>> {
    // Scale of the paper's Gamma (1e-2), any orientation.
    (prop::array::uniform4(-1.0..1.0f64), -3.0..0.0f64)
        .prop_map(|(a, e)| Matrix2::new(a[0], a[1], a[2], a[3]) * 10f64.powf(e))
        .prop_filter("well conditioned", |m| {
            m.determinant().abs() > 0.05 * m.norm_squared()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// (15): condition15_min_eig is the smallest eigenvalue of K_p Gamma^T + Gamma K_p^T (closed
    /// form of a symmetric 2x2), and (15) holds exactly when M of (21) is positive definite
    /// (they are congruent through Gamma).
    #[test]
    fn condition_15_is_m_of_21_positive_definite(kp in kp_strategy(), g in gamma_strategy()) {
        let s = kp * g.transpose() + g * kp.transpose();
        let (a, b, c) = (s[(0, 0)], s[(0, 1)], s[(1, 1)]);
        let closed = 0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt();
        let got = condition15_min_eig(&kp, &g);
        prop_assert!((got - closed).abs() <= 1e-12 * s.norm());
        let m_min = sym_min(&m_matrix(&kp, &g.try_inverse().unwrap()));
        prop_assume!(got.abs() > 1e-9 * s.norm());
        prop_assert_eq!(m_min > 0.0, got > 0.0);
    }

    /// The certificate exists exactly when (15) holds; then B of (55) is positive definite
    /// (Cholesky), its smallest eigenvalue is the reported one, B is b_matrix at the reported
    /// weights, and alpha, delta, gamma satisfy (59), (61), (62) as stated (each by the margin).
    #[test]
    fn certificate_exists_exactly_when_15_holds(
        kp in kp_strategy(),
        random in gamma_strategy(),
        (l, w, gamma_scale) in (prop::array::uniform3(-1.0..1.0f64), -2.0..2.0f64, -3.0..0.0f64),
        constructed in any::<bool>(),
        lf in 1.0..30.0f64,
        k_d in prop::array::uniform2(0.5..5.0f64),
        paper in any::<bool>(),
    ) {
        // Half the cases with a Gamma built to satisfy (15), half with any Gamma (mostly not).
        let g = if constructed {
            gamma_satisfying_15(&kp, l, w, 10f64.powf(gamma_scale))
        } else {
            random
        };
        let k_d = Vector2::from(k_d);
        let cross = if paper { CrossTerm::Paper55 } else { CrossTerm::Derived };
        let c15 = condition15_min_eig(&kp, &g);
        prop_assume!(c15.abs() > 1e-6 * (kp * g.transpose()).norm());
        let opts = CertificateOptions { margin: 2.0, cross_term: cross };
        let r = stability_certificate(&kp, &g, lf, &k_d, opts);
        prop_assert_eq!(r.is_ok(), c15 > 0.0, "{:?}", r);
        let Ok(cert) = r else { return Ok(()); };
        let b = b_matrix(&kp, &g, lf, &k_d, BWeights { alpha: cert.alpha, delta: cert.delta, gamma: cert.gamma }, cross).unwrap();
        prop_assert_eq!(b, cert.b);
        prop_assert!(b.cholesky().is_some());
        let eig = b.symmetric_eigenvalues().min();
        prop_assert!((eig - cert.min_eig_b).abs() <= 1e-9 * b.norm());
        let m = m_matrix(&kp, &g.try_inverse().unwrap());
        let p59 = (kp * m.try_inverse().unwrap() * kp.transpose()).symmetric_eigenvalues().max();
        prop_assert!((cert.alpha * lf - 2.0 * p59).abs() <= 1e-9 * p59);
        let (a, c, b11, d) = blocks(&b);
        let p61 = (c * a.try_inverse().unwrap() * c.transpose()).symmetric_eigenvalues().max();
        prop_assert!((lf * cert.delta - 2.0 * p61).abs() <= 1e-9 * p61);
        let p62 = (d * b11.try_inverse().unwrap() * d.transpose()).symmetric_eigenvalues().max();
        prop_assert!((cert.gamma * k_d.min() - 2.0 * p62).abs() <= 1e-9 * p62);
    }

    /// For any weights, B of (55) is positive definite exactly when the Schur conditions
    /// (57)-(58) hold along the certificate's partition: A of (59) > 0, i.e.
    /// alpha M > K_p^T K_p / (4 lambda_f); then lambda_f delta > lambda_max{C A^-1 C^T} (61);
    /// then gamma K_D > D B_11^-1 D^T (62). The forms the certificate uses ((59) without the
    /// 1/4, (62) with lambda_min(K_D)) are sufficient: whenever they hold, B > 0.
    #[test]
    fn b_is_positive_definite_exactly_when_the_schur_conditions_hold(
        kp in kp_strategy(),
        l in prop::array::uniform3(-1.0..1.0f64),
        w in -2.0..2.0f64,
        gamma_scale in -3.0..0.0f64,
        lf in 1.0..30.0f64,
        k_d in prop::array::uniform2(0.5..5.0f64),
        scales in prop::array::uniform3(-1.5..1.5f64),
        paper in any::<bool>(),
    ) {
        let g = gamma_satisfying_15(&kp, l, w, 10f64.powf(gamma_scale));
        prop_assert!(condition15_min_eig(&kp, &g) > 0.0);
        let k_d = Vector2::from(k_d);
        let cross = if paper { CrossTerm::Paper55 } else { CrossTerm::Derived };
        let m = m_matrix(&kp, &g.try_inverse().unwrap());
        // Weights around the Schur bounds: alpha first, then delta, then gamma.
        let p59 = (kp * m.try_inverse().unwrap() * kp.transpose()).symmetric_eigenvalues().max();
        let alpha = 10f64.powf(scales[0]) * p59 / (4.0 * lf);
        let b0 = b_matrix(&kp, &g, lf, &k_d, BWeights { alpha, delta: 0.0, gamma: 0.0 }, cross).unwrap();
        let (a, c, _, _) = blocks(&b0);
        let a_schur = m * alpha - kp.transpose() * kp / (4.0 * lf);
        let a_ok = sym_min(&a_schur);
        prop_assume!(a_ok.abs() > 1e-9 * (m * alpha).norm());
        prop_assert_eq!(a.cholesky().is_some(), a_ok > 0.0);
        // alpha lambda_f > lambda_max{K_p M^-1 K_p^T} as stated in (59) implies A > 0.
        if alpha * lf > p59 {
            prop_assert!(a_ok > 0.0);
        }
        if a_ok <= 0.0 {
            // B > 0 needs its leading block A > 0.
            let b = b_matrix(&kp, &g, lf, &k_d, BWeights { alpha, delta: 1.0, gamma: 1.0 }, cross).unwrap();
            prop_assert!(b.cholesky().is_none());
            return Ok(());
        }
        let p61 = (c * a.try_inverse().unwrap() * c.transpose()).symmetric_eigenvalues().max();
        let delta = 10f64.powf(scales[1]) * p61 / lf;
        let b1 = b_matrix(&kp, &g, lf, &k_d, BWeights { alpha, delta, gamma: 0.0 }, cross).unwrap();
        let (_, _, b11, d) = blocks(&b1);
        let b11_ok = lf * delta - p61;
        prop_assume!(b11_ok.abs() > 1e-9 * p61);
        prop_assert_eq!(b11.cholesky().is_some(), b11_ok > 0.0);
        if b11_ok <= 0.0 {
            let b = b_matrix(&kp, &g, lf, &k_d, BWeights { alpha, delta, gamma: 1e6 }, cross).unwrap();
            prop_assert!(b.cholesky().is_none());
            return Ok(());
        }
        let dbd = d * b11.try_inverse().unwrap() * d.transpose();
        let p62 = dbd.symmetric_eigenvalues().max();
        let gamma_v = 10f64.powf(scales[2]) * p62 / k_d.min();
        let b = b_matrix(&kp, &g, lf, &k_d, BWeights { alpha, delta, gamma: gamma_v }, cross).unwrap();
        let last_ok = sym_min(&(Matrix2::from_diagonal(&k_d) * gamma_v - dbd));
        prop_assume!(last_ok.abs() > 1e-9 * p62);
        prop_assert_eq!(b.cholesky().is_some(), last_ok > 0.0);
        // (62) as stated, gamma lambda_min(K_D) > lambda_max{D B_11^-1 D^T}, implies B > 0.
        if gamma_v * k_d.min() > p62 {
            prop_assert!(b.cholesky().is_some());
        }
    }
}

/// Inputs that are finite but whose certificate overflows or underflows double precision
/// (lambda_f = 1e308 makes alpha subnormal and B's eigenvalues NaN; a Gamma of 1e300 with a
/// K_p of 1e10 overflows (15)) must not produce a certificate: `NaN <= 0` is false, and
/// `iivs check` printed "B of (55) positive definite, smallest eigenvalue NaN" with exit code 0.
/// Whatever is returned as a certificate must be one: every number finite, and B's smallest
/// eigenvalue, computed here independently, positive.
#[test]
fn a_certificate_is_never_made_of_nan() {
    let kd = Vector2::new(5.0, 5.0);
    let cases = [
        (paper_kp(), paper_gamma(), 1e308),
        (paper_kp(), paper_gamma(), 1e-300),
        (paper_kp() * 1e10, paper_gamma() * 1e300, 1.0),
        (paper_kp(), paper_gamma(), 1.0),
    ];
    for (kp, gamma, lambda_f) in cases {
        match stability_certificate(&kp, &gamma, lambda_f, &kd, CertificateOptions::default()) {
            Ok(c) => {
                let eig = c.b.symmetric_eigenvalues().min();
                assert!(
                    [c.alpha, c.delta, c.gamma, c.min_eig_m, c.min_eig_b]
                        .iter()
                        .all(|x| x.is_finite())
                        && eig > 0.0
                        && (eig - c.min_eig_b).abs() <= 1e-9 * eig,
                    "lambda_f {lambda_f}: {c:?}"
                );
            }
            // Refusing is safe; only lambda_f = 1e308 used to pass as a certificate of NaN,
            // and it must now say why.
            Err(e) => assert!(
                lambda_f != 1e308 || e.to_string().contains("not finite"),
                "lambda_f {lambda_f}, |Gamma| {}: {e}",
                gamma.amax()
            ),
        }
    }
    // The paper's parameters still give one.
    assert!(stability_certificate(
        &paper_kp(),
        &paper_gamma(),
        1.0,
        &kd,
        CertificateOptions::default()
    )
    .is_ok());
    // And the grid worst case of (15) does not drop NaN points: a Gamma of 1e300 overflows.
    let e = condition15_worst_over_grid(&(paper_gamma() * 1e300), (0.0, 1.0), (1e10, 1e11), 3, 3);
    assert!(
        e.as_ref()
            .is_err_and(|e| e.to_string().contains("not finite")),
        "{e:?}"
    );
    // A range whose points overflow when formed as lo + (hi - lo) * i / (n - 1).
    let w = condition15_worst_over_grid(&paper_gamma(), (0.0, 1e308), (0.5, 0.5), 3, 1).unwrap();
    assert!(w.phi.is_finite() && w.min_eig.is_finite(), "{w:?}");
}
