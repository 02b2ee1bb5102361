//! Condition (15) and the stability certificate of Section IV-B, (55)-(62).
//!
//! # Notes on the paper's B of (55)
//!
//! Differentiating (50) along (37), (48), (49) gives the cross term
//! -alpha z_psi^T Gamma^{-1} K_p s_f, a bilinear form in two different vectors, so it cannot be
//! replaced by the symmetric part M of (21) as (51) does. The block B_23 is therefore
//! (alpha/2) Gamma^{-1} K_p ([`CrossTerm::Derived`]), not (alpha/2) M ([`CrossTerm::Paper55`]);
//! the two agree only when Gamma^{-1} K_p is symmetric. The Schur bounds (59), (61), (62) are used
//! in the forms that follow from (57)-(58) exactly:
//!
//! - (59): alpha lambda_f > lambda_max{K_p M^{-1} K_p^T} (the paper's; sufficient, since the
//!   exact Schur condition has a factor 1/4 on the right);
//! - (61): lambda_f delta > lambda_max{C A^{-1} C^T}; the paper's (61) omits lambda_f, which
//!   is sufficient only for lambda_f >= 1;
//! - (62): gamma lambda_min(K_D) > lambda_max{D B_11^{-1} D^T}; the paper's (62) omits
//!   lambda_min(K_D), which is sufficient only when lambda_min(K_D) >= 1.
//!
//! B_44 = gamma K_D follows (51), which writes gamma dV_r/dt although (50) has 2V = ... +
//! gamma V_r; that factor 2 only rescales gamma.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use thiserror::Error;

use super::error::{all_finite, finite, positive, ControlError};
use super::lyapunov::m_matrix;
use crate::vision::Camera;

/// Extreme eigenvalues of the symmetric part of a square matrix of a fixed size.
macro_rules! sym_eig {
    ($min:ident, $max:ident, $n:literal) => {
        fn $min(a: &SMatrix<f64, $n, $n>) -> f64 {
            ((a + a.transpose()) * 0.5).symmetric_eigenvalues().min()
        }
        #[allow(dead_code)]
        fn $max(a: &SMatrix<f64, $n, $n>) -> f64 {
            ((a + a.transpose()) * 0.5).symmetric_eigenvalues().max()
        }
    };
}
sym_eig!(min_eig2, max_eig2, 2);
sym_eig!(min_eig4, max_eig4, 4);
sym_eig!(min_eig6, max_eig6, 6);
sym_eig!(min_eig8, max_eig8, 8);

/// Smallest eigenvalue of K_p Gamma^T + Gamma K_p^T; condition (15) holds iff it is > 0.
pub fn condition15_min_eig(kp: &Matrix2<f64>, gamma: &Matrix2<f64>) -> f64 {
    min_eig2(&(kp * gamma.transpose() + gamma * kp.transpose()))
}

/// The worst case of condition (15) over a grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridWorst {
    /// The smallest eigenvalue of K_p Gamma^T + Gamma K_p^T over the grid.
    pub min_eig: f64,
    /// phi at which it occurs.
    pub phi: f64,
    /// h at which it occurs.
    pub h: f64,
}

/// The worst case of condition (15) for a fixed Gamma over the (phi, h) grid with K_p from (71):
/// `n_phi` x `n_h` evenly spaced points covering the closed ranges (one point: the lower end).
///
/// Grid points with h = 0 (singular K_p) are rejected with an error.
pub fn condition15_worst_over_grid(
    gamma: &Matrix2<f64>,
    phi_range: (f64, f64),
    h_range: (f64, f64),
    n_phi: usize,
    n_h: usize,
) -> Result<GridWorst, ControlError> {
    all_finite("gamma", gamma.iter())?;
    if n_phi == 0 {
        return Err(ControlError::EmptyGrid { name: "phi" });
    }
    if n_h == 0 {
        return Err(ControlError::EmptyGrid { name: "h" });
    }
    let at = |(lo, hi): (f64, f64), i: usize, n: usize| {
        if n == 1 {
            return lo;
        }
        // (hi - lo) * i first (the points as they always were), unless that overflows.
        let step = (hi - lo) * i as f64;
        if step.is_finite() {
            lo + step / (n - 1) as f64
        } else {
            lo + (hi - lo) * (i as f64 / (n - 1) as f64)
        }
    };
    let mut worst = GridWorst {
        min_eig: f64::INFINITY,
        phi: f64::NAN,
        h: f64::NAN,
    };
    for i in 0..n_phi {
        let phi = at(phi_range, i, n_phi);
        for j in 0..n_h {
            let h = at(h_range, j, n_h);
            let cam = Camera::from_rotation_and_discrepancy(phi, h).map_err(|e| match e {
                crate::vision::VisionError::SingularKp { det } => ControlError::SingularKp { det },
                crate::vision::VisionError::NonFinite { name } => ControlError::NonFinite { name },
            })?;
            let m = condition15_min_eig(&cam.kp(), gamma);
            // A NaN would fail the comparison and drop out of the worst case.
            if !m.is_finite() {
                return Err(ControlError::NonFinite {
                    name: "K_p Gamma^T + Gamma K_p^T (its scale overflows double precision)",
                });
            }
            if m < worst.min_eig {
                worst = GridWorst { min_eig: m, phi, h };
            }
        }
    }
    Ok(worst)
}

/// Which cross term B_23 of (55) to use (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrossTerm {
    /// B_23 = (alpha/2) Gamma^{-1} K_p, as the derivative of (50) gives.
    Derived,
    /// B_23 = (alpha/2) M, as printed in (51) and (55).
    Paper55,
}

/// Options of [`stability_certificate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertificateOptions {
    /// Each of alpha, delta, gamma is this factor (> 1) above its Schur bound.
    pub margin: f64,
    /// The cross term of B.
    pub cross_term: CrossTerm,
}

impl Default for CertificateOptions {
    fn default() -> Self {
        Self {
            margin: 2.0,
            cross_term: CrossTerm::Derived,
        }
    }
}

/// A stability certificate of Section IV-B: weights of (50) for which B of (55) is positive
/// definite, so dV/dt <= -eta^T B eta (53).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate {
    /// alpha of (50), chosen by (59).
    pub alpha: f64,
    /// delta of (50), chosen by (61).
    pub delta: f64,
    /// gamma of (50), chosen by (62).
    pub gamma: f64,
    /// The smallest eigenvalue of M of (21).
    pub min_eig_m: f64,
    /// The smallest eigenvalue of B of (55), > 0.
    pub min_eig_b: f64,
    /// B of (55).
    pub b: SMatrix<f64, 8, 8>,
}

/// Why no certificate was found.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum CertificateError {
    /// Condition (15) fails: M of (21) is not positive definite, so no alpha satisfies (59).
    #[error(
        "condition (15) fails: smallest eigenvalue of K_p Gamma^T + Gamma K_p^T is {min_eig:e}"
    )]
    Condition15 {
        /// Smallest eigenvalue of K_p Gamma^T + Gamma K_p^T.
        min_eig: f64,
    },
    /// A Schur step did not give a positive definite block (numerically).
    #[error("{stage} is not positive definite (smallest eigenvalue {min_eig:e})")]
    NotPositiveDefinite {
        /// Which block: "A of (59)", "B_11 of (60)" or "B of (55)".
        stage: &'static str,
        /// Its smallest eigenvalue.
        min_eig: f64,
    },
    /// A number of the construction is NaN or infinite although the inputs are finite: their
    /// scales overflow or underflow double precision.
    #[error("{stage} is not finite: the inputs' scales overflow or underflow double precision")]
    NotFinite {
        /// Which quantity.
        stage: &'static str,
    },
    /// A block could not be inverted.
    #[error("{stage} is singular")]
    Singular {
        /// Which block.
        stage: &'static str,
    },
    /// Invalid inputs.
    #[error(transparent)]
    Invalid(#[from] ControlError),
}

fn put<const R: usize, const C: usize, const N: usize>(
    b: &mut SMatrix<f64, N, N>,
    i: usize,
    j: usize,
    blk: &SMatrix<f64, R, C>,
) {
    b.fixed_view_mut::<R, C>(2 * i, 2 * j).copy_from(blk);
}

/// B_23 of (55) for the chosen cross term.
fn cross_block(
    kp: &Matrix2<f64>,
    gamma_inv: &Matrix2<f64>,
    alpha: f64,
    c: CrossTerm,
) -> Matrix2<f64> {
    match c {
        CrossTerm::Derived => gamma_inv * kp * (0.5 * alpha),
        CrossTerm::Paper55 => m_matrix(kp, gamma_inv) * (0.5 * alpha),
    }
}

/// The weights alpha, delta, gamma of V in (50).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BWeights {
    /// alpha of (50), on |z|^2.
    pub alpha: f64,
    /// delta of (50), on |s_f|^2.
    pub delta: f64,
    /// gamma of (50), on V_r of (29).
    pub gamma: f64,
}

/// The 8x8 B of (55) acting on eta = [e_cf; z_psi; s_f; s] (54), symmetric, with the given
/// weights of (50). `gamma` is the adaptation Gamma.
///
/// Returns an error if Gamma is singular.
pub fn b_matrix(
    kp: &Matrix2<f64>,
    gamma: &Matrix2<f64>,
    lambda_f: f64,
    k_d: &Vector2<f64>,
    weights: BWeights,
    cross: CrossTerm,
) -> Result<SMatrix<f64, 8, 8>, ControlError> {
    let BWeights {
        alpha,
        delta,
        gamma: gamma_v,
    } = weights;
    let gi = gamma.try_inverse().ok_or(ControlError::SingularGamma {
        det: gamma.determinant(),
    })?;
    let m = m_matrix(kp, &gi);
    let i2 = Matrix2::<f64>::identity();
    let half_kp = kp * -0.5;
    let b23 = cross_block(kp, &gi, alpha, cross);
    let mut b = SMatrix::<f64, 8, 8>::zeros();
    put(&mut b, 0, 0, &(i2 * lambda_f));
    put(&mut b, 0, 1, &half_kp);
    put(&mut b, 0, 2, &half_kp);
    put(&mut b, 1, 0, &half_kp.transpose());
    put(&mut b, 1, 1, &(m * alpha));
    put(&mut b, 1, 2, &b23);
    put(&mut b, 2, 0, &half_kp.transpose());
    put(&mut b, 2, 1, &b23.transpose());
    put(&mut b, 2, 2, &(i2 * (lambda_f * delta)));
    put(&mut b, 2, 3, &(i2 * (-0.5 * delta)));
    put(&mut b, 3, 2, &(i2 * (-0.5 * delta)));
    put(&mut b, 3, 3, &(Matrix2::from_diagonal(k_d) * gamma_v));
    Ok(b)
}

/// Builds the certificate of Section IV-B for the cascade loop: checks (15), chooses alpha by
/// (59), delta by (61), gamma by (62) (each `margin` times its bound, in the exact Schur forms
/// of the module docs), builds B of (55) and returns its smallest eigenvalue.
pub fn stability_certificate(
    kp: &Matrix2<f64>,
    gamma: &Matrix2<f64>,
    lambda_f: f64,
    k_d: &Vector2<f64>,
    opts: CertificateOptions,
) -> Result<Certificate, CertificateError> {
    let margin = check_certificate_inputs(kp, gamma, lambda_f, k_d, &opts)?;
    let c15 = condition15_min_eig(kp, gamma);
    finite_stage("the smallest eigenvalue of K_p Gamma^T + Gamma K_p^T", c15)?;
    if c15 <= 0.0 {
        return Err(CertificateError::Condition15 { min_eig: c15 });
    }
    let gi = gamma
        .try_inverse()
        .ok_or(CertificateError::Singular { stage: "Gamma" })?;
    let m = m_matrix(kp, &gi);
    let min_eig_m = min_eig2(&m);
    let m_inv = m
        .try_inverse()
        .ok_or(CertificateError::Singular { stage: "M of (21)" })?;
    // (59): alpha lambda_f > lambda_max{K_p M^{-1} K_p^T}.
    let alpha = margin * max_eig2(&(kp * m_inv * kp.transpose())) / lambda_f;
    finite_stage("alpha of (59)", alpha)?;
    let b_at = |delta: f64, gamma_v: f64| {
        b_matrix(
            kp,
            gamma,
            lambda_f,
            k_d,
            BWeights {
                alpha,
                delta,
                gamma: gamma_v,
            },
            opts.cross_term,
        )
    };
    let delta = choose_delta(&b_at(0.0, 0.0)?, lambda_f, margin)?;
    finite_stage("delta of (61)", delta)?;
    let gamma_v = choose_gamma(&b_at(delta, 0.0)?, k_d, margin)?;
    finite_stage("gamma of (62)", gamma_v)?;
    let b = b_at(delta, gamma_v)?;
    let min_eig_b = min_eig8(&b);
    finite_stage("the smallest eigenvalue of B of (55)", min_eig_b)?;
    if min_eig_b <= 0.0 {
        return Err(CertificateError::NotPositiveDefinite {
            stage: "B of (55)",
            min_eig: min_eig_b,
        });
    }
    Ok(Certificate {
        alpha,
        delta,
        gamma: gamma_v,
        min_eig_m,
        min_eig_b,
        b,
    })
}

/// `x` finite, or [`CertificateError::NotFinite`] naming `stage`: a NaN would pass every `<= 0`
/// test of the construction.
fn finite_stage(stage: &'static str, x: f64) -> Result<(), CertificateError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(CertificateError::NotFinite { stage })
    }
}

/// The inputs of [`stability_certificate`] checked; returns the margin (> 1).
fn check_certificate_inputs(
    kp: &Matrix2<f64>,
    gamma: &Matrix2<f64>,
    lambda_f: f64,
    k_d: &Vector2<f64>,
    opts: &CertificateOptions,
) -> Result<f64, CertificateError> {
    all_finite("kp", kp.iter())?;
    all_finite("gamma", gamma.iter())?;
    positive("lambda_f", lambda_f)?;
    positive("k_d[0]", k_d.x)?;
    positive("k_d[1]", k_d.y)?;
    let margin = finite("margin", opts.margin)?;
    if margin <= 1.0 {
        return Err(ControlError::NotPositive {
            name: "margin - 1",
            value: margin - 1.0,
        }
        .into());
    }
    Ok(margin)
}

/// delta of (61) from B of (55) built with delta = gamma = 0: lambda_f delta >
/// lambda_max{C A^{-1} C^T}, C the third block row left of the diagonal, times the margin.
fn choose_delta(
    b0: &SMatrix<f64, 8, 8>,
    lambda_f: f64,
    margin: f64,
) -> Result<f64, CertificateError> {
    let a: SMatrix<f64, 4, 4> = b0.fixed_view::<4, 4>(0, 0).into_owned();
    let ea = min_eig4(&a);
    finite_stage("the smallest eigenvalue of A of (59)", ea)?;
    if ea <= 0.0 {
        return Err(CertificateError::NotPositiveDefinite {
            stage: "A of (59)",
            min_eig: ea,
        });
    }
    let a_inv = a
        .try_inverse()
        .ok_or(CertificateError::Singular { stage: "A of (59)" })?;
    // (61): lambda_f delta > lambda_max{C A^{-1} C^T}, C the third block row left of the diagonal.
    let c: SMatrix<f64, 2, 4> = b0.fixed_view::<2, 4>(4, 0).into_owned();
    Ok(margin * max_eig2(&(c * a_inv * c.transpose())) / lambda_f)
}

/// gamma of (62) from B of (55) built with the chosen delta and gamma = 0: gamma
/// lambda_min(K_D) > lambda_max{D B_11^{-1} D^T}, D = [0 0 -delta/2 I], times the margin.
fn choose_gamma(
    b1: &SMatrix<f64, 8, 8>,
    k_d: &Vector2<f64>,
    margin: f64,
) -> Result<f64, CertificateError> {
    let b11: SMatrix<f64, 6, 6> = b1.fixed_view::<6, 6>(0, 0).into_owned();
    let e11 = min_eig6(&b11);
    finite_stage("the smallest eigenvalue of B_11 of (60)", e11)?;
    if e11 <= 0.0 {
        return Err(CertificateError::NotPositiveDefinite {
            stage: "B_11 of (60)",
            min_eig: e11,
        });
    }
    let b11_inv = b11.try_inverse().ok_or(CertificateError::Singular {
        stage: "B_11 of (60)",
    })?;
    // (62): gamma lambda_min(K_D) > lambda_max{D B_11^{-1} D^T}, D = [0 0 -delta/2 I].
    let d: SMatrix<f64, 2, 6> = b1.fixed_view::<2, 6>(6, 0).into_owned();
    Ok(margin * max_eig2(&(d * b11_inv * d.transpose())) / k_d.min())
}

/// eta of (54) assembled from its blocks, for checking (53) in tests and diagnostics.
pub fn eta(
    e_cf: &Vector2<f64>,
    z_psi: &Vector2<f64>,
    s_f: &Vector2<f64>,
    s: &Vector2<f64>,
) -> SVector<f64, 8> {
    SVector::<f64, 8>::from([e_cf.x, e_cf.y, z_psi.x, z_psi.y, s_f.x, s_f.y, s.x, s.y])
}
