//! The typed errors of the controller constructors.

use thiserror::Error;

/// A controller parameter that the paper's assumptions rule out.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ControlError {
    /// A value was NaN or infinite.
    #[error("`{name}` is not finite")]
    NonFinite {
        /// Which parameter.
        name: &'static str,
    },
    /// A gain that must be strictly positive was not (lambda_f of (4), lambda of (26), epsilon of
    /// (69), a rate of (66), ...).
    #[error("`{name}` must be > 0, got {value}")]
    NotPositive {
        /// Which parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A quantity that must be nonnegative (a norm, M-bar or k of (70), ...) was negative.
    #[error("`{name}` must be >= 0, got {value}")]
    Negative {
        /// Which parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A fraction that must be at most 1 (alpha of the implicit law) was larger.
    #[error("`{name}` must be <= 1, got {value}")]
    AboveOne {
        /// Which parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// Gamma of (13)-(15) must be nonsingular: the laws use Gamma^{-1}.
    #[error("Gamma is singular (det = {det:e}); the adaptive laws (13), (43) need Gamma^-1")]
    SingularGamma {
        /// The determinant found (near) zero.
        det: f64,
    },
    /// K_p must be nonsingular for theta^* = vec(-K_p^{-1}) of (6).
    #[error("K_p is singular (det = {det:e}, within 1e-12 |K_p|_F^2 of zero)")]
    SingularKp {
        /// The determinant found (near) zero.
        det: f64,
    },
    /// Initial bias estimates were given but the bias columns are disabled.
    #[error("bias_hat0 is nonzero but bias_columns is false")]
    BiasWithoutColumns,
    /// The servo's form does not match the controller (the cascade controller needs
    /// `Form::Cascade`, the kinematic one `Form::Kinematic`).
    #[error("the servo's form does not match the controller (cascade vs kinematic)")]
    WrongForm,
    /// The implicit sliding-mode law is a discrete-time law: it needs the sampling period.
    #[error("the implicit sliding-mode law needs the sampling period (options.period)")]
    ImplicitNeedsPeriod,
    /// The implicit law is a sampled one: a continuous form's torque has no period to step.
    #[error("the implicit sliding-mode law runs in the sampled form (update), not the continuous form's torque")]
    ImplicitIsSampled,
    /// A grid was requested with fewer than one point in a direction.
    #[error("grid `{name}` needs at least one point")]
    EmptyGrid {
        /// Which grid axis.
        name: &'static str,
    },
}

pub(crate) fn finite(name: &'static str, x: f64) -> Result<f64, ControlError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ControlError::NonFinite { name })
    }
}

pub(crate) fn positive(name: &'static str, x: f64) -> Result<f64, ControlError> {
    finite(name, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(ControlError::NotPositive { name, value: x })
    }
}

pub(crate) fn all_finite<'a>(
    name: &'static str,
    xs: impl IntoIterator<Item = &'a f64>,
) -> Result<(), ControlError> {
    if xs.into_iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite { name })
    }
}
