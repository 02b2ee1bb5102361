//! The cascade's inner law as a trait of its own: given the nominal task state and the motion
//! the reference model (26) and the sliding variable (28) ask for, the Cartesian force F that
//! tau = J^T F applies. The cascade ([`super::CascadeController`]) runs the I&I servo (41)-(46),
//! (26) and (28) and hands the rest to its [`InnerLaw`]; a new inner law (an adaptive one, say)
//! is one file implementing it. Today's law is [`SlidingModeLaw`]: the robust law (31) with rho
//! of (32)/(70), smoothed by (69) (tanh, sign) or discretised implicitly in the discrete update.

use nalgebra::Vector2;

use super::controller::ControllerError;
use super::implicit::{implicit_force, ImplicitFailure};
use super::sliding_mode::{RobustLaw, SlidingVariables, Smoothing};
use crate::task::{NominalLaw, Rho, RhoInputs, TaskState};

/// What an inner law computed at one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerForce {
    /// The Cartesian force F (before the joint torques are clipped).
    pub force: Vector2<f64>,
    /// The uncertainty bound the law used (rho of (32)/(70)); 0 for a law without one.
    pub rho: f64,
}

/// Which terms of the nominal task state an inner law reads (the cascade evaluates only
/// those).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TaskTerms {
    /// H, D, W of (25).
    pub dynamics: bool,
    /// The per-body terms of rho's per-body bound.
    pub per_body: bool,
}

/// The inner law of the cascade (see the module docs).
pub trait InnerLaw: Send + std::fmt::Debug {
    /// The terms of the task state the law reads.
    fn task_terms(&self) -> TaskTerms;
    /// F at nominal task state `st` for the motion `sl` of (28); `period` is the sampling
    /// period in the discrete update (`None` in the continuous form).
    fn force(
        &self,
        st: &TaskState,
        sl: &SlidingVariables,
        period: Option<f64>,
    ) -> Result<InnerForce, ControllerError>;
    /// The gain K_D of the law's linear part, and its boundary-layer width epsilon, if it has
    /// them (for the stability checks of a sampled loop).
    fn robust_law(&self) -> Option<&RobustLaw> {
        None
    }
}

/// The robust sliding-mode law (31) of Section IV: F = F-hat - K_D s - rho sat(s / epsilon)
/// (the smoothing of (69), tanh or sign), or, in the discrete update with
/// [`Smoothing::Implicit`], F = F-hat + alpha H-hat (s_next - s) / T with s_next of the
/// implicit inclusion (see [`super::implicit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingModeLaw {
    /// K_D, epsilon and the smoothing.
    pub law: RobustLaw,
    /// The bound rho of (32)/(70).
    pub rho: Rho,
    /// F-hat of (31).
    pub nominal: NominalLaw,
}

impl InnerLaw for SlidingModeLaw {
    fn task_terms(&self) -> TaskTerms {
        let per_body = matches!(self.rho, Rho::PerBody { .. });
        // rho of (70) and of the norm bounds read only kinematic terms, F-hat = 0 reads none;
        // the implicit law needs H-hat.
        let implicit = self.law.smoothing() == Smoothing::Implicit;
        TaskTerms {
            dynamics: per_body || self.nominal == NominalLaw::Model || implicit,
            per_body,
        }
    }

    fn force(
        &self,
        st: &TaskState,
        sl: &SlidingVariables,
        period: Option<f64>,
    ) -> Result<InnerForce, ControllerError> {
        let rho = self.rho.evaluate(&RhoInputs {
            state: st,
            yd_r: sl.yr_dot,
            ydd_r: sl.yr_ddot,
        });
        let f_hat = match self.nominal {
            NominalLaw::Zero => Vector2::zeros(),
            NominalLaw::Model => st.h * sl.yr_ddot + st.d * sl.yr_dot + st.w,
        };
        let force = match (self.law.smoothing(), period) {
            (Smoothing::Implicit, Some(t)) => self.implicit_force(st, &f_hat, &sl.s, rho, t)?,
            _ => self.law.force(&f_hat, &sl.s, rho),
        };
        Ok(InnerForce { force, rho })
    }

    fn robust_law(&self) -> Option<&RobustLaw> {
        Some(&self.law)
    }
}

impl SlidingModeLaw {
    /// F = F-hat + alpha H-hat (s_next - s) / T with s_next of the implicit inclusion
    /// (see [`super::implicit`]; alpha = 1 unless the law says otherwise).
    fn implicit_force(
        &self,
        st: &TaskState,
        f_hat: &Vector2<f64>,
        s: &Vector2<f64>,
        rho: f64,
        period: f64,
    ) -> Result<Vector2<f64>, ControllerError> {
        // Non-finite inputs are the law's overflow, not an indefinite H: said as such.
        if !rho.is_finite() {
            return Err(ControllerError::NonFiniteLaw("rho"));
        }
        if !f_hat.iter().all(|v| v.is_finite()) {
            return Err(ControllerError::NonFiniteLaw("nominal force F-hat"));
        }
        let alpha = self.law.implicit_alpha();
        match implicit_force(&st.h, &self.law.k_d(), s, rho, period, alpha) {
            Ok(step) => Ok(f_hat + step.force),
            Err(ImplicitFailure::NonFiniteSigma) => {
                Err(ControllerError::NonFiniteLaw("sliding variable s"))
            }
            Err(ImplicitFailure::IndefiniteMetric) => Err(ControllerError::IndefiniteInertia {
                q: [st.q.x, st.q.y],
            }),
        }
    }
}
