use nalgebra::{Matrix3, Matrix6, Vector3};

use super::{skew, Force, Motion, OriginInertia};

/// The Coriolis factor `B = 1/2 [ (v x*) I - I (v x) + (I v) x-bar ]` of a body of inertia `I`
/// moving with twist `v` (both about one origin, here the world's), with `(h x-bar) m = m x* h`:
/// `B + B^T = dI/dt` and `B v = v x* I v`, so that `C = sum_k J_k^T (I_k dJ_k/dt + B_k J_k)` is a
/// Coriolis matrix with `dM/dt - 2C` skew (see [`crate::algorithms::coriolis_matrix`]).
///
/// `B` is held in its two nonzero blocks. With `I = [[m 1, -[h]x], [[h]x, I_o]]`, `v = (v, w)`
/// and the momentum `(k_l, k_a) = I v`, the identity `[a]x [b]x = b a^T - (a . b) 1` and
/// `k_l = m v + w x h` make the lower left block vanish and the upper right one `-[k_l]x`:
///
/// `B = [[0, -[k_l]x], [0, B_aa]]`, `B_aa = (Q + Q^T)/2 + (v . h) 1 - [k_a]x / 2`,
/// `Q = [w]x I_o - h v^T`.
///
/// Sums of such factors (subtree composites) keep the form, so they add block by block.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BodyCoriolis {
    /// `k_l`, the linear momentum: the upper right block is `-[k_l]x`.
    pub momentum: Vector3<f64>,
    /// The lower right (angular-angular) block `B_aa`.
    pub aa: Matrix3<f64>,
}

impl BodyCoriolis {
    #[inline]
    pub fn zero() -> Self {
        Self {
            momentum: Vector3::zeros(),
            aa: Matrix3::zeros(),
        }
    }

    /// `B` of a body of inertia `inertia` moving with twist `v`.
    #[inline]
    pub fn new(v: &Motion, inertia: &OriginInertia) -> Self {
        let (w, vl, h) = (&v.angular, &v.linear, &inertia.h);
        let k = inertia.mul_motion(v);
        // Q = [w]x I_o - h v^T, by columns.
        let q = Matrix3::from_fn(|r, c| {
            let i = &inertia.rot;
            let cross = match r {
                0 => w.y * i[(2, c)] - w.z * i[(1, c)],
                1 => w.z * i[(0, c)] - w.x * i[(2, c)],
                _ => w.x * i[(1, c)] - w.y * i[(0, c)],
            };
            cross - h[r] * vl[c]
        });
        let vh = vl.dot(h);
        let ka = k.angular * 0.5;
        let s01 = 0.5 * (q[(0, 1)] + q[(1, 0)]);
        let s02 = 0.5 * (q[(0, 2)] + q[(2, 0)]);
        let s12 = 0.5 * (q[(1, 2)] + q[(2, 1)]);
        // The symmetric part plus -[k_a / 2]x.
        #[rustfmt::skip]
        let aa = Matrix3::new(
            q[(0, 0)] + vh, s01 + ka.z,     s02 - ka.y,
            s01 - ka.z,     q[(1, 1)] + vh, s12 + ka.x,
            s02 + ka.y,     s12 - ka.x,     q[(2, 2)] + vh,
        );
        Self {
            momentum: k.linear,
            aa,
        }
    }

    /// `B s`: `(s_a x k_l, B_aa s_a)`.
    #[inline]
    pub fn mul_motion(&self, s: &Motion) -> Force {
        Force::new(s.angular.cross(&self.momentum), self.aa * s.angular)
    }

    /// The angular half of `B^T s`, `k_l x s_l + B_aa^T s_a` (its linear half is zero).
    #[inline]
    pub fn tr_mul_angular(&self, s: &Motion) -> Vector3<f64> {
        self.momentum.cross(&s.linear) + self.aa.tr_mul(&s.angular)
    }

    /// The full 6 x 6 matrix `[[0, -[k_l]x], [0, B_aa]]`.
    pub fn matrix(&self) -> Matrix6<f64> {
        let mut b = Matrix6::zeros();
        b.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-skew(&self.momentum)));
        b.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.aa);
        b
    }
}

impl std::ops::AddAssign for BodyCoriolis {
    #[inline]
    fn add_assign(&mut self, o: BodyCoriolis) {
        self.momentum += o.momentum;
        self.aa += o.aa;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::{Inertia, Se3};
    use nalgebra::Vector6;

    fn body() -> (Motion, OriginInertia) {
        let i = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25);
        let inertia = Inertia::new(2.5, Vector3::new(0.1, -0.2, 0.3), i);
        let x = Se3::from_xyz_rpy([0.4, -0.1, 0.7], [0.3, -0.5, 1.1]);
        let v = Motion::from_vector(&Vector6::new(0.1, -0.4, 0.2, 0.7, -0.3, 0.5));
        (v, OriginInertia::from_inertia_in(&inertia, &x))
    }

    /// `B` straight from its definition, by 6 x 6 matrices and columns.
    fn by_definition(v: &Motion, inertia: &OriginInertia) -> Matrix6<f64> {
        let i = inertia.matrix();
        let vx = v.cross_matrix();
        let vx_star = -vx.transpose();
        let k = Force::from_vector(&(i * v.to_vector()));
        let bar = Matrix6::from_fn(|r, c| {
            let e = Motion::from_vector(&Vector6::from_fn(|j, _| f64::from(j == c)));
            e.cross_force(&k).to_vector()[r]
        });
        (vx_star * i - i * vx + bar) * 0.5
    }

    #[test]
    fn equals_its_definition() {
        let (v, inertia) = body();
        let b = BodyCoriolis::new(&v, &inertia);
        let reference = by_definition(&v, &inertia);
        assert!((b.matrix() - reference).abs().max() < 1e-14);
        // The lower left block of the definition really is zero.
        assert!(reference.fixed_view::<3, 3>(3, 0).abs().max() < 1e-15);
        let s = Motion::from_vector(&Vector6::new(-0.3, 0.2, 0.9, 0.4, 0.1, -0.6));
        let bs = b.mul_motion(&s).to_vector() - reference * s.to_vector();
        assert!(bs.abs().max() < 1e-14);
        let bts = reference.tr_mul(&s.to_vector());
        assert!(bts.fixed_rows::<3>(0).abs().max() < 1e-14);
        let ang = b.tr_mul_angular(&s) - bts.fixed_rows::<3>(3);
        assert!(ang.abs().max() < 1e-14);
    }

    #[test]
    fn its_symmetric_part_is_the_inertia_derivative_and_it_maps_v_to_the_bias_force() {
        let (v, inertia) = body();
        let b = BodyCoriolis::new(&v, &inertia).matrix();
        // dI/dt = (v x*) I - I (v x) for a body moving with v.
        let vx = v.cross_matrix();
        let i = inertia.matrix();
        let idot = -vx.transpose() * i - i * vx;
        assert!((b + b.transpose() - idot).abs().max() < 1e-14);
        let bias = v.cross_force(&Force::from_vector(&(i * v.to_vector())));
        assert!((b * v.to_vector() - bias.to_vector()).abs().max() < 1e-14);
    }
}
