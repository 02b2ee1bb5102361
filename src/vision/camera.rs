//! The camera/workspace transformation y_c = K_p y + y_c0 of (1).

use nalgebra::{Matrix2, Vector2, Vector4};
use thiserror::Error;

/// Errors of the camera model.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum VisionError {
    /// K_p of (1) must be invertible: the ideal parameters theta^* = vec(-K_p^{-1}) of (6) need it.
    #[error("camera matrix K_p is singular (det = {det:e}, within 1e-12 |K_p|_F^2 of zero); (6) needs K_p^-1")]
    SingularKp {
        /// The determinant that was found (near) zero.
        det: f64,
    },
    /// A camera quantity was NaN or infinite.
    #[error("camera parameter `{name}` is not finite")]
    NonFinite {
        /// Which parameter.
        name: &'static str,
    },
}

/// The camera of (1): y_c = K_p y + y_c0, with K_p nonsingular.
///
/// The fields are private so that every `Camera` has an invertible K_p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    kp: Matrix2<f64>,
    yc0: Vector2<f64>,
}

/// Relative threshold under which det K_p counts as zero.
const SINGULAR_REL: f64 = 1e-12;

/// Whether |det K_p| <= 1e-12 ||K_p||_F^2 (or det K_p = 0). The ratio is taken of K_p / max|k|
/// (the same ratio): ||K_p||_F^2 of a large K_p must not overflow and make a regular K_p look
/// singular.
pub(crate) fn singular_for_its_scale(kp: &Matrix2<f64>) -> bool {
    if kp.determinant() == 0.0 {
        return true;
    }
    let unit = kp / kp.amax();
    unit.determinant().abs() <= SINGULAR_REL * unit.norm_squared()
}

impl Camera {
    /// A camera with the given K_p and bias y_c0 of (1).
    ///
    /// Fails with [`VisionError::SingularKp`] if |det K_p| <= 1e-12 ||K_p||_F^2, and with
    /// [`VisionError::NonFinite`] for NaN or infinite entries.
    pub fn from_matrix(kp: Matrix2<f64>, yc0: Vector2<f64>) -> Result<Self, VisionError> {
        if !kp.iter().all(|x| x.is_finite()) {
            return Err(VisionError::NonFinite { name: "kp" });
        }
        if !yc0.iter().all(|x| x.is_finite()) {
            return Err(VisionError::NonFinite { name: "yc0" });
        }
        let det = kp.determinant();
        if singular_for_its_scale(&kp) {
            return Err(VisionError::SingularKp { det });
        }
        if !det.is_finite() {
            return Err(VisionError::NonFinite { name: "det(kp)" });
        }
        Ok(Self { kp, yc0 })
    }

    /// The paper's K_p of (71), a rotation by `phi` followed by a scaling `h` of the second image
    /// axis (the "discrepancy"): K_p = [cos phi, sin phi; -h sin phi, h cos phi], with y_c0 = 0.
    ///
    /// det K_p = h, so `h = 0` fails with [`VisionError::SingularKp`].
    pub fn from_rotation_and_discrepancy(phi: f64, h: f64) -> Result<Self, VisionError> {
        if !phi.is_finite() {
            return Err(VisionError::NonFinite { name: "phi" });
        }
        if !h.is_finite() {
            return Err(VisionError::NonFinite { name: "h" });
        }
        let (s, c) = phi.sin_cos();
        Self::from_matrix(Matrix2::new(c, s, -h * s, h * c), Vector2::zeros())
    }

    /// The same camera with bias y_c0 of (1) replaced.
    pub fn with_bias(self, yc0: Vector2<f64>) -> Result<Self, VisionError> {
        Self::from_matrix(self.kp, yc0)
    }

    /// K_p of (1).
    pub fn kp(&self) -> Matrix2<f64> {
        self.kp
    }

    /// The bias y_c0 of (1).
    pub fn yc0(&self) -> Vector2<f64> {
        self.yc0
    }

    /// K_p^{-1}; exists by construction.
    pub fn kp_inverse(&self) -> Matrix2<f64> {
        let k = &self.kp;
        let det = k.determinant();
        Matrix2::new(k[(1, 1)], -k[(0, 1)], -k[(1, 0)], k[(0, 0)]) / det
    }

    /// Image position of a workspace point, (1): y_c = K_p y + y_c0.
    pub fn project(&self, y: &Vector2<f64>) -> Vector2<f64> {
        self.kp * y + self.yc0
    }

    /// Image velocity of a workspace velocity, (2): dy_c/dt = K_p dy/dt.
    pub fn project_velocity(&self, v: &Vector2<f64>) -> Vector2<f64> {
        self.kp * v
    }

    /// The workspace point seen at image position `y_c`: y = K_p^{-1} (y_c - y_c0), inverting (1).
    pub fn unproject(&self, y_c: &Vector2<f64>) -> Vector2<f64> {
        self.kp_inverse() * (y_c - self.yc0)
    }

    /// The ideal parameters theta^* of (6): the row-major vec of Theta^* = -K_p^{-1}, so that
    /// v^* = Theta^* w = Psi theta^* with Psi of (9).
    pub fn theta_star(&self) -> Vector4<f64> {
        let t = -self.kp_inverse();
        Vector4::new(t[(0, 0)], t[(0, 1)], t[(1, 0)], t[(1, 1)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_71_and_theta_star() {
        // (71) with phi = h = 0.5, and the design brief's theta^*.
        let cam = Camera::from_rotation_and_discrepancy(0.5, 0.5).unwrap();
        let kp = cam.kp();
        assert_relative_eq!(kp[(0, 0)], 0.5f64.cos(), epsilon = 1e-15);
        assert_relative_eq!(kp[(0, 1)], 0.5f64.sin(), epsilon = 1e-15);
        assert_relative_eq!(kp[(1, 0)], -0.5 * 0.5f64.sin(), epsilon = 1e-15);
        assert_relative_eq!(kp[(1, 1)], 0.5 * 0.5f64.cos(), epsilon = 1e-15);
        assert_relative_eq!(kp.determinant(), 0.5, epsilon = 1e-15);
        let t = cam.theta_star();
        let expect = [-0.8776, 0.9589, -0.4794, -1.7552];
        for i in 0..4 {
            assert!((t[i] - expect[i]).abs() < 5e-5, "theta*[{i}] = {}", t[i]);
        }
        // Theta^* K_p = -I.
        let th = Matrix2::new(t[0], t[1], t[2], t[3]);
        assert_relative_eq!(th * kp, -Matrix2::identity(), epsilon = 1e-14);
    }

    #[test]
    fn singular_and_non_finite_are_rejected() {
        assert!(matches!(
            Camera::from_rotation_and_discrepancy(0.3, 0.0),
            Err(VisionError::SingularKp { .. })
        ));
        assert!(matches!(
            Camera::from_matrix(Matrix2::new(1.0, 2.0, 2.0, 4.0), Vector2::zeros()),
            Err(VisionError::SingularKp { .. })
        ));
        assert!(matches!(
            Camera::from_matrix(Matrix2::identity(), Vector2::new(f64::NAN, 0.0)),
            Err(VisionError::NonFinite { name: "yc0" })
        ));
        // det = 1.44e308 is finite but |K_p|_F^2 = 2.88e308 overflows: K_p is still regular.
        let big = Matrix2::identity() * 1.2e154;
        assert!(Camera::from_matrix(big, Vector2::zeros()).is_ok());
        // det = 1e400 overflows: refused as not finite, not as singular.
        assert!(matches!(
            Camera::from_matrix(Matrix2::identity() * 1e200, Vector2::zeros()),
            Err(VisionError::NonFinite { name: "det(kp)" })
        ));
    }

    #[test]
    fn project_unproject_round_trip() {
        let cam = Camera::from_rotation_and_discrepancy(0.5, 0.5)
            .unwrap()
            .with_bias(Vector2::new(320.0, 240.0))
            .unwrap();
        let y = Vector2::new(0.1, -0.2);
        let yc = cam.project(&y);
        assert_relative_eq!(cam.unproject(&yc), y, epsilon = 1e-12);
        assert_relative_eq!(
            cam.project_velocity(&y),
            cam.project(&y) - cam.yc0(),
            epsilon = 1e-12
        );
    }
}
