//! The Lyapunov functions of the analysis: V of (19) (kinematic) and the filter part of (50)
//! (cascade), with M of (21).

use nalgebra::{Matrix2, Vector2};

use super::ii_servo::Params;

/// M = (Gamma^{-1} K_p + K_p^T Gamma^{-T}) / 2 of (21), the symmetric part of Gamma^{-1} K_p.
///
/// M > 0 is equivalent to condition (15) (they are congruent through Gamma).
pub fn m_matrix(kp: &Matrix2<f64>, gamma_inv: &Matrix2<f64>) -> Matrix2<f64> {
    let n = gamma_inv * kp;
    (n + n.transpose()) * 0.5
}

/// V of (19): 2V = |e_cf|^2 + alpha |z|^2.
pub fn v19(e_cf: &Vector2<f64>, z: &Params, alpha: f64) -> f64 {
    0.5 * (e_cf.norm_squared() + alpha * z.norm_squared())
}

/// dV/dt of (20) along the error equations (17)-(18):
/// -lambda_f |e_cf|^2 + e_cf^T K_p z_psi - alpha z_psi^T M z_psi, with z_psi = Psi_f z (22).
pub fn v19_rate(
    e_cf: &Vector2<f64>,
    z_psi: &Vector2<f64>,
    kp: &Matrix2<f64>,
    m: &Matrix2<f64>,
    lambda_f: f64,
    alpha: f64,
) -> f64 {
    -lambda_f * e_cf.norm_squared() + e_cf.dot(&(kp * z_psi)) - alpha * z_psi.dot(&(m * z_psi))
}

/// The first part of V of (50): (|e_cf|^2 + alpha |z|^2 + delta |s_f|^2) / 2.
///
/// The full (50) adds gamma V_r / 2 with V_r = s^T H s / 2 of (29), which needs the robot's H.
pub fn v50_filter_part(
    e_cf: &Vector2<f64>,
    z: &Params,
    s_f: &Vector2<f64>,
    alpha: f64,
    delta: f64,
) -> f64 {
    0.5 * (e_cf.norm_squared() + alpha * z.norm_squared() + delta * s_f.norm_squared())
}
