//! The two-link arm of the paper's Section V (delta_e = 0: a horizontal arm, no gravity) from
//! its printed closed forms, for tests that check the library against them.

use nalgebra::{Matrix2, Vector2};

pub const M1: f64 = 9.5;
pub const L1: f64 = 0.25;
pub const ME: f64 = 5.0;
pub const I1: f64 = 4.3e-3;
pub const IE: f64 = 6.1e-3;
pub const LC1: f64 = 0.2;
pub const LCE: f64 = 0.14;
pub const L2: f64 = 0.16;
/// The base's position in the plane.
pub const O: [f64; 2] = [-0.2, -0.2];

/// M(q) (of a1..a3) and C(q, qd) qd.
pub fn m_and_cqd(q: &Vector2<f64>, qd: &Vector2<f64>) -> (Matrix2<f64>, Vector2<f64>) {
    let a1 = I1 + M1 * LC1 * LC1 + IE + ME * LCE * LCE + ME * L1 * L1;
    let a2 = IE + ME * LCE * LCE;
    let a3 = ME * L1 * LCE;
    let (c2, s2) = (q[1].cos(), q[1].sin());
    let m12 = a2 + a3 * c2;
    let m = Matrix2::new(a1 + 2.0 * a3 * c2, m12, m12, a2);
    let h = a3 * s2;
    let c = Matrix2::new(-h * qd[1], -h * (qd[0] + qd[1]), h * qd[0], 0.0);
    (m, c * qd)
}
