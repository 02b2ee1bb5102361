//! The uncertainty bound rho of (31)-(32):
//! `rho >= |(H^ - H) ydd_r + (D^ - D) yd_r + (W^ - W)| + k_r`.
//!
//! # Where the bound comes from
//!
//! Let `w = J^-1 yd_r` and `a = J^-1 (ydd_r - dJ/dt w)` (the joint-space reference velocity and
//! acceleration). Substituting `H`, `D`, `W` of (25),
//!
//! ```text
//! H ydd_r + D yd_r + W = J^-T [ M a + C(q, qd) w + G ] =: J^-T tau(a, w),
//! ```
//!
//! so every form below bounds a joint-space quantity and multiplies by `|J^-T| = |J^-1| =
//! 1 / sigma_min(J)` (spectral norms throughout). The kinematics (`J`, `dJ/dt`) are known
//! exactly; only the inertial parameters are uncertain.
//!
//! `tau(a, w)` is linear in the inertial parameters of each URDF link `b` (mass, first moment,
//! rotational inertia): `tau = sum_b tau_b` with `tau_b = M_b a + C_b w + G_b`
//! ([`super::TaskState::body_matrices`]). The plant's links are taken to be the nominal URDF's with
//! every link's ten parameters scaled by one factor `k_b`, `|k_b - 1| <= f` (masses and
//! inertias uncertain by the fraction `f`, geometry and centres of mass known). Then
//!
//! - nominal law `F^ = 0` (the paper's choice): the uncertainty is
//!   `|J^-T sum_b k_b tau_b| <= |J^-T tau^| + f sum_b |J^-T tau^_b|`;
//! - nominal law `F^ = H^ ydd_r + D^ yd_r + W^` of the URDF model: the uncertainty is
//!   `|J^-T sum_b (1 - k_b) tau^_b| <= f sum_b |J^-T tau^_b|`.
//!
//! These are [`Rho::PerBody`], evaluated at run time from the nominal model's per-link terms:
//! the tightest of the rigorous forms here.
//!
//! With norm bounds instead ([`Rho::NormBounds`]): `M^_b` are positive semi-definite, so
//! `-f M^ <= sum_b (1 - k_b) M^_b <= f M^` and `sum_b k_b M^_b <= (1 + f) M^` in the Loewner
//! order, whence `|sum_b (1 - k_b) M^_b| <= f |M^|` and `|sum_b k_b M^_b| <= (1 + f) |M^|`. `C`
//! and `G` have no sign structure: their per-link sums are what can be bounded,
//! `sum_b |C^_b(q, qd)| <= c |qd|`, `sum_b |G^_b| <= g`. With `|M^| <= m`:
//!
//! ```text
//! rho = s |J^-1| ( m |a| + c |qd| |w| + g ) + k_r,     s = 1 + f  (F^ = 0),  s = f  (F^ nominal).
//! ```
//!
//! With `f = 0` and `F^ = 0` this is (32) for an exactly known plant, and `m`, `c`, `g` are the
//! plain bounds `|M| <= m`, `|C(q, qd)| <= c |qd|`, `|G| <= g`. Using `|a|` and `|w|` rather than
//! `|J^-1|^2 |ydd_r|` and `|J^-1| (|J^-1| |dJ/dt| |yd_r|)` keeps the bound rigorous and tighter
//! (`|a| <= |J^-1| (|ydd_r| + |dJ/dt| |J^-1| |yd_r|)`, `|w| <= |J^-1| |yd_r|`).
//!
//! [`super::derive_bounds`] computes `m`, `c`, `g` (and the per-link sums) from the URDF model by
//! sampling the active joints' range, with a stated safety margin: form 3 ([`Rho::derived`]).
//!
//! The paper's own (70) ([`Rho::Paper70`]) is a heuristic with a constant `M-bar` chosen large
//! enough; it is provided as written.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use super::derived_bounds::DerivedBounds;
use super::planar::TaskState;

/// What rho needs at one instant: the nominal task state at `(q, qd)` (it carries `qd`, `J`,
/// `dJ/dt` and the nominal model's per-link terms) and the reference `yd_r`, `ydd_r` of (28).
#[derive(Clone, Copy, Debug)]
pub struct RhoInputs<'a> {
    pub state: &'a TaskState,
    pub yd_r: Vector2<f64>,
    pub ydd_r: Vector2<f64>,
}

impl RhoInputs<'_> {
    /// `(a, w)`: `w = J^-1 yd_r`, `a = J^-1 (ydd_r - dJ/dt w)`.
    pub fn joint_reference(&self) -> (Vector2<f64>, Vector2<f64>) {
        let s = self.state;
        let w = s.j_inv * self.yd_r;
        let a = s.j_inv * (self.ydd_r - s.jdot * w);
        (a, w)
    }
}

/// The nominal law `F^` of (31).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NominalLaw {
    /// `F^ = 0`, as in the paper's simulation.
    Zero,
    /// `F^ = H^ ydd_r + D^ yd_r + W^` of the nominal (URDF) model.
    Model,
}

/// Norm bounds of the nominal model over the working range (see the module docs):
/// `|M^(q)| <= m_max`, `sum_b |C^_b(q, qd)| <= c_max |qd|`, `sum_b |G^_b(q)| <= g_max`
/// (for `F^ = 0` and an exactly known plant, the plain `|C|` and `|G|` suffice).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NormBounds {
    pub m_max: f64,
    pub c_max: f64,
    pub g_max: f64,
}

/// The bound rho in one of its forms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rho {
    /// The paper's (70): `M-bar / |det J|^2 [ |ydd_r| + (1 + |det J|^-1) |qd| |yd_r| + k ]`.
    Paper70 { m_bar: f64, k: f64 },
    /// Form 2: `s |J^-1| (m |a| + c |qd| |w| + g) + k_r` with `s = 1 + fraction` (`F^ = 0`) or
    /// `s = fraction` (`F^` nominal). Form 3 is this with derived bounds ([`Rho::derived`]).
    NormBounds {
        bounds: NormBounds,
        law: NominalLaw,
        fraction: f64,
        k_r: f64,
    },
    /// Form 2 with per-link runtime terms (the tightest): `|J^-T tau^| + f sum_b |J^-T tau^_b|`
    /// (`F^ = 0`) or `f sum_b |J^-T tau^_b|` (`F^` nominal), plus `k_r`.
    PerBody {
        law: NominalLaw,
        fraction: f64,
        k_r: f64,
    },
}

impl DerivedBounds {
    /// The plain bounds `|M| <= m_max`, `|C| <= c_max |qd|`, `|G| <= g_max`.
    pub fn norm_bounds(&self) -> NormBounds {
        NormBounds {
            m_max: self.m_max,
            c_max: self.c_max,
            g_max: self.g_max,
        }
    }
}

/// The paper's (70) as a plain function.
pub fn rho_paper70(m_bar: f64, k: f64, det_j: f64, ydd_r: f64, qd: f64, yd_r: f64) -> f64 {
    let det = det_j.abs();
    m_bar / (det * det) * (ydd_r + (1.0 + 1.0 / det) * qd * yd_r + k)
}

impl Rho {
    /// Form 3: [`Rho::NormBounds`] with bounds derived from the URDF model, chosen for the law:
    /// for `F^ = 0`, `(1 + f) |M^|`, `|C^| + f sum_b |C^_b|` and `|G^| + f sum_b |G^_b|` bound the
    /// plant's `|M|`, `|C|`, `|G|`; for `F^` nominal the per-link sums are used.
    pub fn derived(bounds: &DerivedBounds, law: NominalLaw, fraction: f64, k_r: f64) -> Rho {
        let nb = match law {
            NominalLaw::Zero => NormBounds {
                m_max: bounds.m_max,
                c_max: (bounds.c_max + fraction * bounds.c_sum_max) / (1.0 + fraction),
                g_max: (bounds.g_max + fraction * bounds.g_sum_max) / (1.0 + fraction),
            },
            NominalLaw::Model => NormBounds {
                m_max: bounds.m_max,
                c_max: bounds.c_sum_max,
                g_max: bounds.g_sum_max,
            },
        };
        Rho::NormBounds {
            bounds: nb,
            law,
            fraction,
            k_r,
        }
    }

    /// rho at one instant (`inputs.state` must come from the nominal task).
    pub fn evaluate(&self, inputs: &RhoInputs) -> f64 {
        let s = inputs.state;
        match *self {
            Rho::Paper70 { m_bar, k } => rho_paper70(
                m_bar,
                k,
                s.det_j,
                inputs.ydd_r.norm(),
                s.qd.norm(),
                inputs.yd_r.norm(),
            ),
            Rho::NormBounds {
                bounds,
                law,
                fraction,
                k_r,
            } => {
                let (a, w) = inputs.joint_reference();
                let scale = match law {
                    NominalLaw::Zero => 1.0 + fraction,
                    NominalLaw::Model => fraction,
                };
                let inner =
                    bounds.m_max * a.norm() + bounds.c_max * s.qd.norm() * w.norm() + bounds.g_max;
                scale * s.j_inv_norm() * inner + k_r
            }
            Rho::PerBody { law, fraction, k_r } => {
                let (a, w) = inputs.joint_reference();
                let mut sum = 0.0;
                for body in &s.bodies {
                    sum += s.j_inv.tr_mul(&s.body_torque(body, &a, &w)).norm();
                }
                let base = match law {
                    NominalLaw::Zero => s.j_inv.tr_mul(&(s.m * a + s.c * w + s.g)).norm(),
                    NominalLaw::Model => 0.0,
                };
                base + fraction * sum + k_r
            }
        }
    }
}

/// The part of rho that covers the plant's joint friction (`[robust.rho]`'s `viscous` and
/// `coulomb`), which the rigid-body terms of (32) do not: with |tau_f,i| <= b |qd_i| + c per
/// active joint, the task-space force it takes is J^-T tau_f, and
/// |J^-T tau_f| <= |J^-1| |tau_f| <= |J^-1| (b |qd| + sqrt(2) c) (the triangle inequality on
/// b |qd_i| + c over the two joints). Added to rho in every form.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrictionBound {
    /// b (N m s/rad): |viscous torque_i| <= b |qd_i|.
    pub viscous: f64,
    /// c (N m): |Coulomb torque_i| <= c.
    pub coulomb: f64,
}

impl FrictionBound {
    /// |J^-1| (b |qd| + sqrt(2) c) at the task state `st` (0 without friction).
    pub fn evaluate(&self, st: &TaskState) -> f64 {
        if self.viscous == 0.0 && self.coulomb == 0.0 {
            return 0.0;
        }
        st.j_inv_norm() * (self.viscous * st.qd.norm() + std::f64::consts::SQRT_2 * self.coulomb)
    }
}

/// An upper bound on lambda_max(H^-1 H-hat) = lambda_max(M^-1 M-hat) (the plant's inertia M,
/// the nominal M-hat: the quantity the sampled implicit law's stability depends on, see
/// [`crate::control::implicit`]) from the uncertainty model of the module docs, `None` when
/// that model bounds nothing:
///
/// - links scaled by `k_b` with `|k_b - 1| <= fraction`: `M = sum_b k_b M-hat_b >= (1 - f) M-hat`
///   in the Loewner order (each `M-hat_b` positive semi-definite), so `M^-1/2 M-hat M^-1/2 <=
///   I / (1 - f)` and the bound is `1 / (1 - f)` for `f < 1` (none for `f >= 1`: a link may
///   weigh nothing);
/// - `m_min I <= M` and `M-hat <= m_hat_max I` (given): `m_hat_max / m_min`.
///
/// The smaller of the two applies when both are given.
pub fn inertia_ratio_bound(fraction: f64, spectral: Option<(f64, f64)>) -> Option<f64> {
    let scaled = (0.0..1.0)
        .contains(&fraction)
        .then(|| 1.0 / (1.0 - fraction));
    let spectral = spectral
        .filter(|&(m_hat_max, m_min)| m_min > 0.0 && m_hat_max.is_finite())
        .map(|(m_hat_max, m_min)| m_hat_max / m_min);
    match (scaled, spectral) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// lambda_max(M^-1 M-hat) for symmetric positive definite `m` (the plant's) and `m_hat`: the
/// largest generalised eigenvalue, from `L^-1 M-hat L^-T` with `M = L L^T`. `None` if `m` is not
/// positive definite.
pub fn inertia_ratio(m: &Matrix2<f64>, m_hat: &Matrix2<f64>) -> Option<f64> {
    let l_inv = m.cholesky()?.l().try_inverse()?;
    let w = l_inv * m_hat * l_inv.transpose();
    let w = (w + w.transpose()) * 0.5;
    Some(w.symmetric_eigenvalues().max())
}

/// The true model uncertainty of (32), `|(H^ - H) ydd_r + (D^ - D) yd_r + (W^ - W)|`, from the
/// nominal state (`None`: `F^ = 0`) and the plant's state at the same `(q, qd)`.
pub fn model_uncertainty(
    nominal: Option<&TaskState>,
    plant: &TaskState,
    yd_r: &Vector2<f64>,
    ydd_r: &Vector2<f64>,
) -> f64 {
    let true_part = plant.h * ydd_r + plant.d * yd_r + plant.w;
    match nominal {
        Some(n) => (n.h * ydd_r + n.d * yd_r + n.w - true_part).norm(),
        None => true_part.norm(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::derived_bounds::SplitMix64;
    use super::*;
    use approx::assert_relative_eq;

    fn random_psd(rng: &mut SplitMix64) -> Matrix2<f64> {
        let v = Vector2::new(rng.uniform([-1.0, 1.0]), rng.uniform([-1.0, 1.0]));
        let w = Vector2::new(rng.uniform([-1.0, 1.0]), rng.uniform([-1.0, 1.0]));
        v * v.transpose() + w * w.transpose() * rng.uniform([0.0, 1.0])
    }

    /// (70) written out: M-bar / det(J)^2 [ |ydd_r| + (1 + 1 / |det J|) |qd| |yd_r| + k ], at
    /// numbers whose value is exact in binary (det J = -0.5: 80 (2 + 3 * 12 + 0.5) = 3080): a
    /// rho halved or doubled, |det J| for det J^2, or a sign-sensitive det J is caught.
    #[test]
    fn rho_70_is_the_printed_formula() {
        assert_eq!(rho_paper70(20.0, 0.5, -0.5, 2.0, 3.0, 4.0), 3080.0);
        assert_eq!(rho_paper70(20.0, 0.5, 0.5, 2.0, 3.0, 4.0), 3080.0);
        // det J = 2: 5 (1 + 1.5 * 1 + 0) = 12.5.
        assert_eq!(rho_paper70(20.0, 0.0, 2.0, 1.0, 1.0, 1.0), 12.5);
    }

    /// Links scaled by k_b within 1 +- f: lambda_max(M^-1 M-hat) <= 1 / (1 - f), reached when
    /// every link is at 1 - f; inertia_ratio against the roots of det(M-hat - r M) = 0.
    #[test]
    fn inertia_ratio_is_bounded_by_the_scaled_link_model() {
        let mut rng = SplitMix64(5);
        for _ in 0..5000 {
            let f = rng.uniform([0.0, 0.95]);
            let parts: Vec<Matrix2<f64>> = (0..3).map(|_| random_psd(&mut rng)).collect();
            let m_hat: Matrix2<f64> = parts.iter().sum();
            let m: Matrix2<f64> = parts
                .iter()
                .map(|p| p * rng.uniform([1.0 - f, 1.0 + f]))
                .sum();
            let r = inertia_ratio(&m, &m_hat).unwrap();
            let (a2, a0) = (m.determinant(), m_hat.determinant());
            let a1 = m_hat[(0, 0)] * m[(1, 1)] + m[(0, 0)] * m_hat[(1, 1)]
                - 2.0 * m_hat[(0, 1)] * m[(0, 1)];
            let root = (a1 + (a1 * a1 - 4.0 * a2 * a0).max(0.0).sqrt()) / (2.0 * a2);
            assert_relative_eq!(r, root, max_relative = 1e-7);
            let bound = inertia_ratio_bound(f, None).unwrap();
            assert!(r <= bound * (1.0 + 1e-12), "f {f}: {r} > {bound}");
            let lightest: Matrix2<f64> = parts.iter().map(|p| p * (1.0 - f)).sum();
            assert_relative_eq!(
                inertia_ratio(&lightest, &m_hat).unwrap(),
                bound,
                max_relative = 1e-9
            );
            // The spectral form: lambda_max(M-hat) / lambda_min(M) bounds it too.
            let (hat_max, m_min) = (
                m_hat.symmetric_eigenvalues().max(),
                m.symmetric_eigenvalues().min(),
            );
            let spectral = inertia_ratio_bound(1.0, Some((hat_max, m_min))).unwrap();
            assert!(r <= spectral * (1.0 + 1e-9));
        }
        assert_eq!(inertia_ratio_bound(1.0, None), None);
        assert_eq!(inertia_ratio_bound(0.5, Some((3.0, 1.0))), Some(2.0));
        assert_eq!(inertia_ratio_bound(0.0, Some((3.0, 1.0))), Some(1.0));
        assert_eq!(inertia_ratio_bound(1.0, Some((3.0, 2.0))), Some(1.5));
    }

    /// A spectral form that bounds nothing (m_min not positive, M-hat's bound not finite) is
    /// ignored, not taken as an infinite or negative ratio; a fraction outside [0, 1) gives
    /// none.
    #[test]
    fn inertia_ratio_bound_ignores_the_forms_that_bound_nothing() {
        for spectral in [
            (3.0, 0.0),
            (3.0, -1.0),
            (f64::INFINITY, 2.0),
            (3.0, f64::NAN),
        ] {
            assert_eq!(
                inertia_ratio_bound(1.0, Some(spectral)),
                None,
                "{spectral:?}"
            );
            assert_eq!(
                inertia_ratio_bound(0.5, Some(spectral)),
                Some(2.0),
                "{spectral:?}"
            );
        }
        for fraction in [1.0, 1.5, -0.1, f64::NAN] {
            assert_eq!(inertia_ratio_bound(fraction, None), None, "{fraction}");
        }
        assert!(inertia_ratio(&Matrix2::new(1.0, 0.0, 0.0, -1.0), &Matrix2::identity()).is_none());
    }
}
