use nalgebra::{Matrix3, Matrix6, Vector3};

use super::{skew, Force, Motion, Se3};

/// A rigid body's spatial inertia: mass, centre of mass `com`, and rotational inertia `inertia`
/// about the centre of mass, all in the frame the inertia is expressed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    pub fn new(mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Self {
        Self { mass, com, inertia }
    }

    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// The momentum `I v` of a body moving with twist `v`.
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let lin = (v.linear - self.com.cross(&v.angular)) * self.mass;
        Force {
            linear: lin,
            angular: self.inertia * v.angular + self.com.cross(&lin),
        }
    }

    /// The same inertia expressed in the parent frame `a` of `aMb` (`self` is in `b`).
    pub fn transformed(&self, m: &Se3) -> Inertia {
        Inertia {
            mass: self.mass,
            com: m.act_point(&self.com),
            inertia: m.rot * self.inertia * m.rot.transpose(),
        }
    }

    /// The inertia of two bodies rigidly joined (both expressed in the same frame).
    pub fn combined(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia: self.inertia + o.inertia,
            };
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        // Parallel-axis theorem: I_about_c = I_com - m [d]x^2, d = com_i - c.
        let shift = |i: &Inertia| {
            let d = skew(&(i.com - com));
            i.inertia - d * d * i.mass
        };
        Inertia {
            mass,
            com,
            inertia: shift(self) + shift(o),
        }
    }

    /// The 6x6 matrix `[[m I, -m [c]x], [m [c]x, I_c - m [c]x^2]]`.
    pub fn matrix(&self) -> Matrix6<f64> {
        let c = skew(&self.com);
        let mc = c * self.mass;
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mc));
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&mc);
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(self.inertia - c * mc));
        m
    }
}
