use nalgebra::{Matrix3, Matrix6, Rotation3, Unit, Vector3};

use wide::f64x2;

use super::{pair, skew, Force, Motion};

/// A rigid transform `aMb` (rotation `rot`, translation `trans`): `p_a = rot * p_b + trans`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    pub rot: Matrix3<f64>,
    pub trans: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    #[inline]
    pub fn new(rot: Matrix3<f64>, trans: Vector3<f64>) -> Self {
        Self { rot, trans }
    }

    #[inline]
    pub fn identity() -> Self {
        Self {
            rot: Matrix3::identity(),
            trans: Vector3::zeros(),
        }
    }

    /// URDF `<origin xyz rpy>`: the rotation is `Rz(yaw) Ry(pitch) Rx(roll)` (fixed axes X, Y, Z).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        Self {
            rot: *r.matrix(),
            trans: Vector3::from(xyz),
        }
    }

    /// A rotation by `angle` about the unit `axis`, no translation.
    #[inline]
    pub fn rotation(axis: &Unit<Vector3<f64>>, angle: f64) -> Self {
        Self {
            rot: *Rotation3::from_axis_angle(axis, angle).matrix(),
            trans: Vector3::zeros(),
        }
    }

    /// A translation, no rotation.
    #[inline]
    pub fn translation(t: Vector3<f64>) -> Self {
        Self {
            rot: Matrix3::identity(),
            trans: t,
        }
    }

    /// Composition `aMc = aMb * bMc`.
    // Written out in two-lane SIMD: rows 0 and 1 of each result column in one lane pair, row 2
    // apart. The general matrix product was vectorised by the compiler across columns with a
    // shuffle for nearly every product (forward kinematics on Panda: 2052 -> 1945 instructions per call).
    #[inline]
    pub fn compose(&self, other: &Se3) -> Se3 {
        let a = self.rot.as_slice();
        let (a0, a1, a2) = (pair(a, 0), pair(a, 3), pair(a, 6));
        // R v, for v = (x, y, z): the rows 0 and 1, then row 2.
        let turn = |x: f64, y: f64, z: f64| {
            let xy = a0 * f64x2::splat(x) + a1 * f64x2::splat(y) + a2 * f64x2::splat(z);
            (xy.to_array(), a[2] * x + a[5] * y + a[8] * z)
        };
        let b = other.rot.as_slice();
        let ([r00, r10], r20) = turn(b[0], b[1], b[2]);
        let ([r01, r11], r21) = turn(b[3], b[4], b[5]);
        let ([r02, r12], r22) = turn(b[6], b[7], b[8]);
        let t = &other.trans;
        let ([t0, t1], t2) = turn(t.x, t.y, t.z);
        Se3 {
            rot: Matrix3::new(r00, r01, r02, r10, r11, r12, r20, r21, r22),
            trans: Vector3::new(t0, t1, t2) + self.trans,
        }
    }

    /// The inverse `bMa`.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rot.transpose();
        Se3 {
            rot: rt,
            trans: -(rt * self.trans),
        }
    }

    /// A point of frame `b` in frame `a`.
    #[inline]
    pub fn act_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.trans
    }

    /// A motion expressed in `b`, re-expressed in `a`.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = self.rot * m.angular;
        Motion {
            linear: self.rot * m.linear + self.trans.cross(&w),
            angular: w,
        }
    }

    /// A motion expressed in `a`, re-expressed in `b`.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let rt = self.rot.transpose();
        Motion {
            linear: rt * (m.linear - self.trans.cross(&m.angular)),
            angular: rt * m.angular,
        }
    }

    /// A force expressed in `b`, re-expressed in `a`.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = self.rot * f.linear;
        Force {
            linear: lin,
            angular: self.rot * f.angular + self.trans.cross(&lin),
        }
    }

    /// A force expressed in `a`, re-expressed in `b`.
    #[inline]
    pub fn act_inv_force(&self, f: &Force) -> Force {
        let rt = self.rot.transpose();
        Force {
            linear: rt * f.linear,
            angular: rt * (f.angular - self.trans.cross(&f.linear)),
        }
    }

    /// The 6x6 matrix of `act_motion`: `[[R, [t]x R], [0, R]]`.
    pub fn motion_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(skew(&self.trans) * self.rot));
        x
    }

    /// The 6x6 matrix of `act_force`: `[[R, 0], [[t]x R, R]]` (the inverse transpose of the motion one).
    pub fn force_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(skew(&self.trans) * self.rot));
        x
    }
}
