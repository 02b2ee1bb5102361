//! The robust motion controller of Sections III-IV: the reference model (26), the sliding
//! variable (28), and the robust law (31) with its smoothings (69); the bound rho of (32)/(70)
//! is [`crate::task::Rho`].

use nalgebra::Vector2;

use super::error::{positive, ControlError};

/// The end-effector reference model (26): dy_m/dt = -lambda y_m + v_r.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceModel {
    lambda: f64,
}

/// The quantities of (28) at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlidingVariables {
    /// e = y - y_m.
    pub e: Vector2<f64>,
    /// de/dt = dy/dt - dy_m/dt.
    pub e_dot: Vector2<f64>,
    /// dy_m/dt = -lambda y_m + v_r (26).
    pub ym_dot: Vector2<f64>,
    /// d^2y_m/dt^2 = -lambda dy_m/dt + dv_r/dt.
    pub ym_ddot: Vector2<f64>,
    /// dy_r/dt = dy_m/dt - lambda e (28).
    pub yr_dot: Vector2<f64>,
    /// d^2y_r/dt^2 = d^2y_m/dt^2 - lambda de/dt.
    pub yr_ddot: Vector2<f64>,
    /// s = de/dt + lambda e = dy/dt - dy_r/dt (28).
    pub s: Vector2<f64>,
}

impl ReferenceModel {
    /// The model (26) with lambda > 0.
    pub fn new(lambda: f64) -> Result<Self, ControlError> {
        Ok(Self {
            lambda: positive("lambda", lambda)?,
        })
    }

    /// lambda of (26).
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// dy_m/dt of (26).
    pub fn derivative(&self, y_m: &Vector2<f64>, v_r: &Vector2<f64>) -> Vector2<f64> {
        v_r - y_m * self.lambda
    }

    /// e, s, dy_r/dt and d^2y_r/dt^2 of (28) from the end-effector motion (y, dy/dt), the model
    /// state y_m, and v_r, dv_r/dt.
    pub fn sliding(
        &self,
        y: &Vector2<f64>,
        y_dot: &Vector2<f64>,
        y_m: &Vector2<f64>,
        v_r: &Vector2<f64>,
        v_r_dot: &Vector2<f64>,
    ) -> SlidingVariables {
        let l = self.lambda;
        let e = y - y_m;
        let ym_dot = self.derivative(y_m, v_r);
        let e_dot = y_dot - ym_dot;
        let ym_ddot = v_r_dot - ym_dot * l;
        let yr_dot = ym_dot - e * l;
        SlidingVariables {
            e,
            e_dot,
            ym_dot,
            ym_ddot,
            yr_dot,
            yr_ddot: ym_ddot - e_dot * l,
            s: y_dot - yr_dot,
        }
    }
}

/// How the discontinuous term s/|s| of (31) is smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Smoothing {
    /// The boundary layer of (69): s / (|s| + epsilon).
    BoundaryLayer,
    /// The alternative named after (69): tanh(s_i / epsilon), componentwise.
    Tanh,
    /// The unsmoothed unit vector s/|s| of (31) (0 at s = 0).
    Sign,
    /// The implicit (backward-Euler) discretisation of the set-valued sign of (31) (see
    /// [`super::implicit`]): a discrete-time law, used by a controller's `update` at its
    /// sampling period. Its continuous-time form is [`Smoothing::Sign`].
    Implicit,
}

/// The robust law (31)/(69): F = F-hat - rho sigma(s) - K_D s, K_D = diag(k_d1, k_d2) > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustLaw {
    k_d: Vector2<f64>,
    epsilon: f64,
    smoothing: Smoothing,
    /// alpha of the implicit law: the fraction of the dead-beat step taken inside the ball.
    implicit_alpha: f64,
}

impl RobustLaw {
    /// K_D = diag(`k_d`) with positive entries, epsilon > 0 (unused by [`Smoothing::Sign`]).
    pub fn new(
        k_d: Vector2<f64>,
        epsilon: f64,
        smoothing: Smoothing,
    ) -> Result<Self, ControlError> {
        positive("k_d[0]", k_d.x)?;
        positive("k_d[1]", k_d.y)?;
        Ok(Self {
            k_d,
            epsilon: positive("epsilon", epsilon)?,
            smoothing,
            implicit_alpha: 1.0,
        })
    }

    /// The same law with the implicit law's fraction alpha in (0, 1] of the dead-beat step (see
    /// [`super::implicit`], "Stability"): the implicit law plans with the inertia alpha H-hat,
    /// so inside the ball the nominal model's s_next is (1 - alpha) s, and the sampled loop is
    /// stable for alpha lambda_max(H^-1 H-hat) < 2 instead of lambda_max(H^-1 H-hat) < 2.
    /// 1 (the default) is the dead-beat law. The explicit smoothings do not read it.
    pub fn with_implicit_alpha(mut self, alpha: f64) -> Result<Self, ControlError> {
        positive("implicit_alpha", alpha)?;
        if alpha > 1.0 {
            return Err(ControlError::AboveOne {
                name: "implicit_alpha",
                value: alpha,
            });
        }
        self.implicit_alpha = alpha;
        Ok(self)
    }

    /// alpha of the implicit law (1: dead-beat).
    pub fn implicit_alpha(&self) -> f64 {
        self.implicit_alpha
    }

    /// Section V's law: K_D = diag(2, 2), epsilon = 1e-2, boundary layer (69).
    pub fn paper_section_v() -> Self {
        Self {
            k_d: Vector2::new(2.0, 2.0),
            epsilon: 1e-2,
            smoothing: Smoothing::BoundaryLayer,
            implicit_alpha: 1.0,
        }
    }

    /// The diagonal of K_D.
    pub fn k_d(&self) -> Vector2<f64> {
        self.k_d
    }

    /// epsilon of (69).
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// The smoothing in use.
    pub fn smoothing(&self) -> Smoothing {
        self.smoothing
    }

    /// The smoothed unit vector sigma(s) that replaces s/|s| of (31).
    pub fn switching(&self, s: &Vector2<f64>) -> Vector2<f64> {
        match self.smoothing {
            Smoothing::BoundaryLayer => s / (s.norm() + self.epsilon),
            Smoothing::Tanh => s.map(|si| (si / self.epsilon).tanh()),
            Smoothing::Sign | Smoothing::Implicit => {
                let n = s.norm();
                if n > 0.0 {
                    s / n
                } else {
                    Vector2::zeros()
                }
            }
        }
    }

    /// F = F-hat - rho sigma(s) - K_D s of (31)/(69); the paper's Section V uses F-hat = 0.
    pub fn force(&self, f_hat: &Vector2<f64>, s: &Vector2<f64>, rho: f64) -> Vector2<f64> {
        f_hat - self.switching(s) * rho - self.k_d.component_mul(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn sliding_variables_satisfy_28_and_34() {
        let rm = ReferenceModel::new(1.5).unwrap();
        let (y, yd, ym) = (
            Vector2::new(0.1, 0.2),
            Vector2::new(-0.3, 0.05),
            Vector2::new(0.12, 0.18),
        );
        let (vr, vrd) = (Vector2::new(0.4, -0.1), Vector2::new(0.02, 0.3));
        let sv = rm.sliding(&y, &yd, &ym, &vr, &vrd);
        assert_relative_eq!(sv.s, sv.e_dot + sv.e * 1.5, epsilon = 1e-15);
        // (34): dy/dt = -lambda y + v_r + s.
        assert_relative_eq!(yd, -y * 1.5 + vr + sv.s, epsilon = 1e-15);
        // d/dt of dy_r/dt along (26) and the given motion, by the chain rule written out.
        let h = 1e-6;
        let yr_dot_at = |dt: f64| {
            let y2 = y + yd * dt;
            let ym2 = ym + sv.ym_dot * dt;
            let vr2 = vr + vrd * dt;
            rm.sliding(&y2, &yd, &ym2, &vr2, &vrd).yr_dot
        };
        assert_relative_eq!(
            (yr_dot_at(h) - yr_dot_at(-h)) / (2.0 * h),
            sv.yr_ddot,
            epsilon = 1e-8
        );
        assert!(ReferenceModel::new(0.0).is_err());
    }

    #[test]
    fn robust_law_69_and_smoothings() {
        let law = RobustLaw::paper_section_v();
        let s = Vector2::new(3e-3, -4e-3);
        let f = law.force(&Vector2::zeros(), &s, 10.0);
        let expect = -s * (10.0 / (5e-3 + 1e-2)) - s * 2.0;
        assert_relative_eq!(f, expect, epsilon = 1e-14);
        let tanh = RobustLaw::new(Vector2::new(2.0, 2.0), 1e-2, Smoothing::Tanh).unwrap();
        assert_relative_eq!(tanh.switching(&s).x, 0.3f64.tanh(), epsilon = 1e-15);
        let sign = RobustLaw::new(Vector2::new(2.0, 2.0), 1e-2, Smoothing::Sign).unwrap();
        assert_relative_eq!(sign.switching(&s).norm(), 1.0, epsilon = 1e-15);
        assert_eq!(sign.switching(&Vector2::zeros()), Vector2::zeros());
        assert!(RobustLaw::new(Vector2::new(2.0, 0.0), 1e-2, Smoothing::Tanh).is_err());
        assert!(RobustLaw::new(Vector2::new(2.0, 1.0), -1.0, Smoothing::Tanh).is_err());
    }
}
