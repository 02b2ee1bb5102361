//! The cascade's inner law as a trait of its own: given the nominal task state and the motion
//! the reference model (26) and the sliding variable (28) ask for, the Cartesian force F that
//! tau = J^T F applies. The cascade ([`super::CascadeController`]) runs the I&I servo (41)-(46),
//! (26) and (28) and hands the rest to its [`InnerLaw`]; a new inner law (an adaptive one, say)
//! is one file implementing it. Today's law is [`SlidingModeLaw`]: the robust law (31) with rho
//! of (32)/(70), smoothed by (69) (tanh, sign) or discretised implicitly in the discrete update.

use nalgebra::Vector2;

use super::controller::ControllerError;
use super::implicit::{implicit_force, ImplicitFailure};
use super::signals::SignalInfo;
use super::sliding_mode::{RobustLaw, SlidingVariables, Smoothing};
use crate::task::{FrictionBound, NominalLaw, Rho, RhoInputs, TaskState};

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
///
/// A law may have continuous states of its own (an adaptive law's parameter estimates): it
/// declares how many ([`InnerLaw::n_states`]), their names, their value at `reset`, their
/// derivatives (the continuous form) and their discrete update over a period. The cascade
/// stacks them after its own states ([`super::VisualState`]) in its state vector, so the
/// loop integrates them with the rest. The sliding-mode law has none.
pub trait InnerLaw: Send + std::fmt::Debug {
    /// The terms of the task state the law reads.
    fn task_terms(&self) -> TaskTerms;
    /// F at the law's state `x` ([`InnerLaw::n_states`] numbers), nominal task state `st`,
    /// for the motion `sl` of (28); `period` is the sampling period in the discrete update
    /// (`None` in the continuous form).
    fn force(
        &mut self,
        x: &[f64],
        st: &TaskState,
        sl: &SlidingVariables,
        period: Option<f64>,
    ) -> Result<InnerForce, ControllerError>;
    /// The number of continuous states of the law's own (0 by default).
    fn n_states(&self) -> usize {
        0
    }
    /// Their names, in order ([`InnerLaw::n_states`] of them).
    fn state_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Their value at the cascade's `reset`, into `x`.
    fn initial_state(&self, _x: &mut [f64]) {}
    /// Their derivatives at state `x`, task state `st` and motion `sl`, into `dx`.
    fn derivatives(
        &mut self,
        _x: &[f64],
        _st: &TaskState,
        _sl: &SlidingVariables,
        _dx: &mut [f64],
    ) -> Result<(), ControllerError> {
        Ok(())
    }
    /// The discrete update over a gap `dt` to a reading whose task state is `st` and motion
    /// `sl`, before the force of that reading is computed: by default one explicit Euler step
    /// with the derivatives at the old state and the new reading, x += dt dx/dt (`dx` is
    /// scratch of the same length).
    fn update(
        &mut self,
        x: &mut [f64],
        st: &TaskState,
        sl: &SlidingVariables,
        dt: f64,
        dx: &mut [f64],
    ) -> Result<(), ControllerError> {
        self.derivatives(x, st, sl, dx)?;
        for (xi, di) in x.iter_mut().zip(dx.iter()) {
            *xi += dt * di;
        }
        Ok(())
    }
    /// Which of its states the law neither moves nor reads (by default none).
    fn unused_states(&self) -> Vec<bool> {
        vec![false; self.n_states()]
    }
    /// Signals of the law's own (an adaptive law's estimates, say), listed after the
    /// cascade's in [`super::Controller::signals`] (by default none).
    fn signals(&self) -> Vec<SignalInfo> {
        Vec::new()
    }
    /// Their values at the last `force`, into `out` (one number per signal of
    /// [`InnerLaw::signals`]; allocation-free).
    fn signal_values(&self, _out: &mut [f64]) {}
    /// The plant's true values of what its signals estimate, if they estimate something of
    /// the plant (see [`super::Controller::own_signal_truth`]; by default none).
    fn signal_truth(&self, _plant: &crate::multibody::Model) -> Option<Vec<f64>> {
        None
    }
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
    /// The joint friction's part of rho (none by default).
    pub friction: FrictionBound,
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
        &mut self,
        _x: &[f64],
        st: &TaskState,
        sl: &SlidingVariables,
        period: Option<f64>,
    ) -> Result<InnerForce, ControllerError> {
        let rho = self.rho.evaluate(&RhoInputs {
            state: st,
            yd_r: sl.yr_dot,
            ydd_r: sl.yr_ddot,
        }) + self.friction.evaluate(st);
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
        let indefinite = || ControllerError::IndefiniteInertia {
            q: [st.q.x, st.q.y],
        };
        implicit_law_force(&self.law, &st.h, f_hat, s, rho, period, indefinite)
    }
}

/// `F = F-hat + alpha H-hat (s_next - s) / T` of the implicit inclusion for the law `law` on the
/// task inertia `h_hat` (H-hat of (25), or Lambda-hat of a redundant task), with the law's
/// errors: non-finite inputs as the law's overflow, an indefinite `h_hat + T K_D` as
/// `indefinite()`.
pub(crate) fn implicit_law_force(
    law: &RobustLaw,
    h_hat: &nalgebra::Matrix2<f64>,
    f_hat: &Vector2<f64>,
    s: &Vector2<f64>,
    rho: f64,
    period: f64,
    indefinite: impl FnOnce() -> ControllerError,
) -> Result<Vector2<f64>, ControllerError> {
    // Non-finite inputs are the law's overflow, not an indefinite H: said as such.
    if !rho.is_finite() {
        return Err(ControllerError::NonFiniteLaw("rho"));
    }
    if !f_hat.iter().all(|v| v.is_finite()) {
        return Err(ControllerError::NonFiniteLaw("nominal force F-hat"));
    }
    let alpha = law.implicit_alpha();
    match implicit_force(h_hat, &law.k_d(), s, rho, period, alpha) {
        Ok(step) => Ok(f_hat + step.force),
        Err(ImplicitFailure::NonFiniteSigma) => {
            Err(ControllerError::NonFiniteLaw("sliding variable s"))
        }
        Err(ImplicitFailure::IndefiniteMetric) => Err(indefinite()),
    }
}
