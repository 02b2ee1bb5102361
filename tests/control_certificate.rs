//! Condition (15) and the stability certificate of Section IV-B, (55)-(62).

use iivs::control::*;
use iivs::vision::Camera;
use nalgebra::{Matrix2, SMatrix, Vector2, Vector4};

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

/// Tiny deterministic generator for sample vectors.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn v2(&mut self) -> Vector2<f64> {
        Vector2::new(self.next(), self.next())
    }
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
        1e-9,
        1.0,
        1.0,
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

/// dV/dt of (50) along (37), (48), (49), with gamma dV_r/dt = -gamma s^T K_D s as in (51)-(52),
/// equals -eta^T B eta (53) exactly for B of (55) with the derived cross term; the printed
/// B_23 = (alpha/2) M does not, because Gamma^{-1} K_p is not symmetric here.
#[test]
fn b_of_55_reproduces_the_lyapunov_derivative() {
    let kp = paper_kp();
    let gamma = paper_gamma();
    let gi = gamma.try_inverse().unwrap();
    let (lf, alpha, delta, gv) = (10.0, 0.7, 1.3, 2.1);
    let k_d = Vector2::new(2.0, 3.0);
    let b_d = b_matrix(&kp, &gamma, lf, &k_d, alpha, delta, gv, CrossTerm::Derived).unwrap();
    let b_p = b_matrix(&kp, &gamma, lf, &k_d, alpha, delta, gv, CrossTerm::Paper55).unwrap();
    let mut rng = Lcg(7);
    let mut worst_paper: f64 = 0.0;
    for _ in 0..50 {
        let (e, s_f, s, w) = (rng.v2(), rng.v2(), rng.v2(), rng.v2());
        let z = Vector4::new(rng.next(), rng.next(), rng.next(), rng.next());
        let psi = SMatrix::<f64, 2, 4>::new(w.x, w.y, 0.0, 0.0, 0.0, 0.0, w.x, w.y);
        let z_psi = psi * z;
        let e_dot = -e * lf + kp * z_psi + kp * s_f; // (48)
        let z_dot = -psi.transpose() * gi * kp * z_psi - psi.transpose() * gi * kp * s_f; // (49)
        let s_f_dot = -s_f * lf + s; // (37)
        let v_dot = e.dot(&e_dot) + alpha * z.dot(&z_dot) + delta * s_f.dot(&s_f_dot)
            - gv * s.dot(&k_d.component_mul(&s));
        let eta = eta(&e, &z_psi, &s_f, &s);
        let q_d = -(eta.transpose() * b_d * eta)[0];
        let q_p = -(eta.transpose() * b_p * eta)[0];
        assert!(
            (v_dot - q_d).abs() < 1e-12 * (1.0 + v_dot.abs()),
            "{v_dot} vs {q_d}"
        );
        worst_paper = worst_paper.max((v_dot - q_p).abs());
    }
    assert!(
        worst_paper > 1e-3,
        "the printed cross term should differ: {worst_paper}"
    );
}
