use nalgebra::{Matrix3, Matrix6, Vector3};

use wide::f64x2;

use super::{array2, array3, array9, pair, skew, Force, ForcePair, Inertia, Motion, Se3};

/// A spatial inertia in ten parameters about the origin of the frame it is expressed in: the mass
/// `m`, the first moment `h = m c` and the rotational inertia `rot = I_c - m [c]x^2` about the
/// origin. In this form the inertias of bodies expressed in one frame add parameter by parameter
/// (no parallel-axis shift, no division by the mass), which is what the world-frame algorithms
/// (CRBA, Coriolis, ABA) accumulate over subtrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OriginInertia {
    pub mass: f64,
    pub h: Vector3<f64>,
    pub rot: Matrix3<f64>,
}

impl Default for OriginInertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl OriginInertia {
    #[inline]
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            h: Vector3::zeros(),
            rot: Matrix3::zeros(),
        }
    }

    /// The same inertia about the origin: `I_o = I_c + m (|c|^2 1 - c c^T)`.
    #[inline]
    pub fn from_inertia(i: &Inertia) -> Self {
        let c = i.com;
        let mut rot = i.inertia - c * c.transpose() * i.mass;
        let d = i.mass * c.norm_squared();
        for k in 0..3 {
            rot[(k, k)] += d;
        }
        Self {
            mass: i.mass,
            h: c * i.mass,
            rot,
        }
    }

    /// The inertia `i` of a body (expressed in `b`) about the origin of the parent frame `a` of
    /// `aMb`: `R I_c R^T + m (|c'|^2 1 - c' c'^T)` with `c' = R c + t`, in one step (what
    /// `from_inertia(i).transformed(m)` gives, for fewer operations).
    // Always inlined: called out of line, CRBA waited on its 13-number result through the stack
    // (measured: crba 712 -> 632 ns on UR5).
    #[inline(always)]
    pub fn from_inertia_in(i: &Inertia, m: &Se3) -> Self {
        let c = m.act_point(&i.com);
        let mc = c * i.mass;
        let d = mc.dot(&c);
        let ri = rotated_columns(&m.rot, &i.inertia);
        // The six entries (a, b) = sum_k (R I)[a, k] R[b, k] - mc[a] c[b] of the symmetric
        // result in three lane pairs, (00, 11), (01, 02) and (12, 22), each a product of
        // neighbouring entries of the k-th columns of R I and R.
        let (u, r) = (ri.as_slice(), m.rot.as_slice());
        let (mut d0, mut d1, mut d2) = (f64x2::ZERO, f64x2::ZERO, f64x2::ZERO);
        for k in 0..3 {
            let j = 3 * k;
            d0 += pair(u, j) * pair(r, j);
            d1 += f64x2::splat(u[j]) * pair(r, j + 1);
            d2 += pair(u, j + 1) * f64x2::splat(r[j + 2]);
        }
        let (h, cs) = (mc.as_slice(), c.as_slice());
        let [r00, r11] = (d0 - pair(h, 0) * pair(cs, 0)).to_array();
        let [r01, r02] = (d1 - f64x2::splat(h[0]) * pair(cs, 1)).to_array();
        let [r12, r22] = (d2 - pair(h, 1) * f64x2::splat(cs[2])).to_array();
        #[rustfmt::skip]
        let rot = Matrix3::new(
            r00 + d, r01,     r02,
            r01,     r11 + d, r12,
            r02,     r12,     r22 + d,
        );
        Self {
            mass: i.mass,
            h: mc,
            rot,
        }
    }

    /// [`OriginInertia::from_inertia_in`] of two bodies at once, one per SIMD lane: every
    /// operation of the scalar formula is one two-lane operation, with no shuffles inside it
    /// (the one-body form pairs entries of one matrix and shuffles to line them up).
    #[inline(always)]
    pub fn from_inertias_in(i: [&Inertia; 2], m: [&Se3; 2]) -> [Self; 2] {
        let lanes = |a: f64, b: f64| f64x2::new([a, b]);
        let (r0, r1) = (m[0].rot.as_slice(), m[1].rot.as_slice());
        // Column-major: r[a + 3 k] is R[a, k].
        let r: [f64x2; 9] = array9(|k| lanes(r0[k], r1[k]));
        let t: [f64x2; 3] = array3(|a| lanes(m[0].trans[a], m[1].trans[a]));
        let com: [f64x2; 3] = array3(|a| lanes(i[0].com[a], i[1].com[a]));
        let mass = lanes(i[0].mass, i[1].mass);
        let c: [f64x2; 3] =
            array3(|a| r[a] * com[0] + r[a + 3] * com[1] + r[a + 6] * com[2] + t[a]);
        let mc = c.map(|x| x * mass);
        let d = mc[0] * c[0] + mc[1] * c[1] + mc[2] * c[2];
        // (R I)[a, k], I symmetric: R's columns scaled when both are diagonal.
        let inertia = |k: usize, l: usize| lanes(i[0].inertia[(k, l)], i[1].inertia[(k, l)]);
        let ri: [f64x2; 9] = if is_diagonal(&i[0].inertia) && is_diagonal(&i[1].inertia) {
            array9(|n| r[n] * inertia(n / 3, n / 3))
        } else {
            array9(|n| {
                let (a, k) = (n % 3, n / 3);
                r[a] * inertia(0, k) + r[a + 3] * inertia(1, k) + r[a + 6] * inertia(2, k)
            })
        };
        let entry = |a: usize, b: usize| {
            ri[a] * r[b] + ri[a + 3] * r[b + 3] + ri[a + 6] * r[b + 6] - mc[a] * c[b]
        };
        let (r00, r11, r22) = (entry(0, 0) + d, entry(1, 1) + d, entry(2, 2) + d);
        let (r01, r02, r12) = (entry(0, 1), entry(0, 2), entry(1, 2));
        let pick = |x: f64x2, j: usize| x.to_array()[j];
        array2(|j| {
            let [e00, e11, e22] = [r00, r11, r22].map(|x| pick(x, j));
            let [e01, e02, e12] = [r01, r02, r12].map(|x| pick(x, j));
            #[rustfmt::skip]
            let rot = Matrix3::new(
                e00, e01, e02,
                e01, e11, e12,
                e02, e12, e22,
            );
            Self {
                mass: i[j].mass,
                h: Vector3::from(mc.map(|x| pick(x, j))),
                rot,
            }
        })
    }

    /// The same inertia expressed in the parent frame `a` of `aMb` (`self` is in `b`).
    ///
    /// With `h_r = R h` and `u = h_r + m t / 2`, the rotational inertia about the new origin is
    /// `R I_o R^T - (t u^T + u t^T) + 2 (u . t) 1` (the parallel-axis theorem, written in `h`).
    #[inline]
    pub fn transformed(&self, m: &Se3) -> Self {
        let t = m.trans;
        let h_r = m.rot * self.h;
        let u = h_r + t * (0.5 * self.mass);
        let d = 2.0 * u.dot(&t);
        // R I_o R^T is symmetric: form R I_o, then only the upper triangle of (R I_o) R^T.
        let ri = m.rot * self.rot;
        let mut rot = Matrix3::zeros();
        for a in 0..3 {
            for b in a..3 {
                let x = ri.row(a).dot(&m.rot.row(b)) - t[a] * u[b] - u[a] * t[b];
                rot[(a, b)] = x;
                rot[(b, a)] = x;
            }
            rot[(a, a)] += d;
        }
        Self {
            mass: self.mass,
            h: h_r + t * self.mass,
            rot,
        }
    }

    /// The momentum `(m v - h x w, I_o w + h x v)` of a body moving with twist `(v, w)`.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            linear: m.linear * self.mass - self.h.cross(&m.angular),
            angular: self.rot * m.angular + self.h.cross(&m.linear),
        }
    }

    /// [`OriginInertia::mul_motion`] of two inertias and two motions at once, one per lane,
    /// in the same order of operations (so each lane is bit for bit the one-body result).
    #[inline(always)]
    pub fn mul_motions(y: [&Self; 2], s: [&Motion; 2]) -> ForcePair {
        let lanes = |a: f64, b: f64| f64x2::new([a, b]);
        let lin: [f64x2; 3] = array3(|a| lanes(s[0].linear[a], s[1].linear[a]));
        let ang: [f64x2; 3] = array3(|a| lanes(s[0].angular[a], s[1].angular[a]));
        let h: [f64x2; 3] = array3(|a| lanes(y[0].h[a], y[1].h[a]));
        let mass = lanes(y[0].mass, y[1].mass);
        let rot = |a: usize, b: usize| lanes(y[0].rot[(a, b)], y[1].rot[(a, b)]);
        // h x u, as nalgebra's cross orders it.
        let cross = |u: &[f64x2; 3]| {
            [
                h[1] * u[2] - h[2] * u[1],
                h[2] * u[0] - h[0] * u[2],
                h[0] * u[1] - h[1] * u[0],
            ]
        };
        let (hw, hv) = (cross(&ang), cross(&lin));
        ForcePair {
            linear: array3(|a| lin[a] * mass - hw[a]),
            angular: array3(|a| {
                rot(a, 0) * ang[0] + rot(a, 1) * ang[1] + rot(a, 2) * ang[2] + hv[a]
            }),
        }
    }

    /// The 6x6 matrix `[[m 1, -[h]x], [[h]x, I_o]]`.
    // Inlined: called out of line, ABA copies the 288-byte result through memcpy.
    #[inline]
    pub fn matrix(&self) -> Matrix6<f64> {
        let hx = skew(&self.h);
        let mut m = Matrix6::zeros();
        for k in 0..3 {
            m[(k, k)] = self.mass;
        }
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-hx));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        m
    }
}

/// `R I` for a symmetric `I`: with `I` diagonal (most URDF inertias: their off-diagonal terms
/// are zero), `R` with its columns scaled, 9 products instead of 27.
#[inline(always)]
fn rotated_columns(r: &Matrix3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
    if is_diagonal(i) {
        let mut ri = *r;
        for k in 0..3 {
            ri.column_mut(k).scale_mut(i[(k, k)]);
        }
        ri
    } else {
        r * i
    }
}

/// Whether a symmetric matrix's off-diagonal entries are zero.
#[inline(always)]
fn is_diagonal(i: &Matrix3<f64>) -> bool {
    i[(0, 1)] == 0.0 && i[(0, 2)] == 0.0 && i[(1, 2)] == 0.0
}

impl std::ops::AddAssign for OriginInertia {
    #[inline]
    fn add_assign(&mut self, o: OriginInertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.rot += o.rot;
    }
}

impl std::ops::Add for OriginInertia {
    type Output = OriginInertia;
    #[inline]
    fn add(mut self, o: OriginInertia) -> OriginInertia {
        self += o;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    fn body() -> Inertia {
        let i = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25);
        Inertia::new(2.5, Vector3::new(0.1, -0.2, 0.3), i)
    }

    fn placement() -> Se3 {
        Se3::from_xyz_rpy([0.4, -0.1, 0.7], [0.3, -0.5, 1.1])
    }

    #[test]
    fn matches_the_com_form() {
        let i = body();
        let o = OriginInertia::from_inertia(&i);
        assert!((o.matrix() - i.matrix()).abs().max() < 1e-14);
        let x = placement();
        let moved = o.transformed(&x).matrix();
        assert!((moved - i.transformed(&x).matrix()).abs().max() < 1e-13);
        let direct = OriginInertia::from_inertia_in(&i, &x).matrix();
        assert!((direct - moved).abs().max() < 1e-13);
        let v = Motion::from_vector(&Vector6::new(0.1, -0.4, 0.2, 0.7, -0.3, 0.5));
        let f = o.mul_motion(&v).to_vector() - i.mul_motion(&v).to_vector();
        assert!(f.abs().max() < 1e-14);
    }

    #[test]
    fn a_diagonal_inertia_takes_the_short_path_to_the_same_result() {
        let i = Inertia::new(
            1.7,
            Vector3::new(-0.2, 0.05, 0.4),
            Matrix3::from_diagonal(&Vector3::new(0.3, 0.2, 0.1)),
        );
        let x = placement();
        let direct = OriginInertia::from_inertia_in(&i, &x).matrix();
        let moved = OriginInertia::from_inertia(&i).transformed(&x).matrix();
        assert!((direct - moved).abs().max() < 1e-14);
        assert!((direct - i.transformed(&x).matrix()).abs().max() < 1e-14);
    }

    #[test]
    fn two_bodies_in_two_lanes_are_each_bodys_one_lane_result_to_the_bit() {
        let general = body();
        let diagonal = Inertia::new(
            0.9,
            Vector3::new(0.02, 0.3, -0.1),
            Matrix3::from_diagonal(&Vector3::new(0.05, 0.07, 0.02)),
        );
        let (x, y) = (
            placement(),
            Se3::from_xyz_rpy([-0.2, 0.5, 0.1], [1.2, 0.4, -2.0]),
        );
        // Both diagonal (the short path), both general, and one of each (the general path).
        for (a, b) in [
            (diagonal, diagonal),
            (general, general),
            (diagonal, general),
            (general, diagonal),
        ] {
            let [ya, yb] = OriginInertia::from_inertias_in([&a, &b], [&x, &y]);
            assert_eq!(ya, OriginInertia::from_inertia_in(&a, &x));
            assert_eq!(yb, OriginInertia::from_inertia_in(&b, &y));
        }
    }

    #[test]
    fn two_momenta_in_two_lanes_are_each_ones_to_the_bit() {
        let (a, b) = (body(), body().transformed(&placement()));
        let (ya, yb) = (
            OriginInertia::from_inertia(&a),
            OriginInertia::from_inertia(&b),
        );
        let u = Motion::from_vector(&Vector6::new(0.1, -0.4, 0.2, 0.7, -0.3, 0.5));
        let w = Motion::from_vector(&Vector6::new(-1.3, 0.2, 0.9, -0.1, 0.6, 2.2));
        let two = OriginInertia::mul_motions([&ya, &yb], [&u, &w]);
        let (fu, fw) = (ya.mul_motion(&u), yb.mul_motion(&w));
        for (k, s) in [
            u,
            w,
            Motion::from_vector(&Vector6::new(3.0, -2.0, 1.0, 0.5, 0.25, -4.0)),
        ]
        .iter()
        .enumerate()
        {
            assert_eq!(two.dot_with(s), [s.dot(&fu), s.dot(&fw)], "motion {k}");
        }
    }

    #[test]
    fn sums_are_combined_bodies() {
        let a = body();
        let b = a.transformed(&placement());
        let sum = OriginInertia::from_inertia(&a) + OriginInertia::from_inertia(&b);
        let combined = a.combined(&b).matrix();
        assert!((sum.matrix() - combined).abs().max() < 1e-13);
    }
}
