use nalgebra::{Vector3, Vector6};
use wide::f64x2;

use super::Motion;

/// A spatial force (wrench or momentum) `[linear; angular]`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Force {
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

impl Force {
    #[inline]
    pub fn new(linear: Vector3<f64>, angular: Vector3<f64>) -> Self {
        Self { linear, angular }
    }

    /// The wrench about the origin that holds a body (or a subtree) of mass `mass` and first
    /// moment `moment` (`sum m_k c_k`) against gravity, given as the base's upward acceleration
    /// `a_g = -g`: `(mass a_g, moment x a_g)`, what generalized gravity pairs with each subspace.
    #[inline]
    pub fn holding_up(mass: f64, moment: &Vector3<f64>, a_g: &Vector3<f64>) -> Self {
        Self {
            linear: a_g * mass,
            angular: moment.cross(a_g),
        }
    }

    #[inline]
    pub fn zero() -> Self {
        Self {
            linear: Vector3::zeros(),
            angular: Vector3::zeros(),
        }
    }

    #[inline]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

    #[inline]
    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Self {
            linear: Vector3::new(v[0], v[1], v[2]),
            angular: Vector3::new(v[3], v[4], v[5]),
        }
    }

    #[inline]
    pub fn scale(&self, s: f64) -> Force {
        Force {
            linear: self.linear * s,
            angular: self.angular * s,
        }
    }
}

/// Two forces, one per SIMD lane: each component holds both (from
/// [`super::OriginInertia::mul_motions`]), for pairing both with one motion at once.
#[derive(Clone, Copy, Debug)]
pub struct ForcePair {
    pub linear: [f64x2; 3],
    pub angular: [f64x2; 3],
}

impl ForcePair {
    /// `[s . f_0, s . f_1]`, each summed in the order of [`Motion::dot`] (so bit for bit its
    /// result).
    #[inline(always)]
    pub fn dot_with(&self, s: &Motion) -> [f64; 2] {
        let (l, a) = (&self.linear, &self.angular);
        let (sl, sa) = (&s.linear, &s.angular);
        let splat = f64x2::splat;
        let even = splat(sl.x) * l[0] + splat(sl.z) * l[2] + splat(sa.y) * a[1];
        let odd = splat(sl.y) * l[1] + splat(sa.x) * a[0] + splat(sa.z) * a[2];
        (even + odd).to_array()
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}

impl std::ops::Sub for Force {
    type Output = Force;
    #[inline]
    fn sub(self, o: Force) -> Force {
        Force {
            linear: self.linear - o.linear,
            angular: self.angular - o.angular,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}
