//! Why a closed-loop evaluation failed ([`LoopError`]): shared by the plant, the sensor, the
//! loop and the drivers.

use super::seconds::Seconds;
use crate::control::ControllerError;
use crate::task::TaskError;

/// Why a derivative could not be evaluated.
#[derive(Debug, Clone, thiserror::Error)]
pub enum LoopError {
    #[error("singular Jacobian at q = {q:?}: {} (robot.singularity_threshold)", crate::task::below(*value, *threshold))]
    Singular {
        q: [f64; 2],
        value: f64,
        threshold: f64,
        /// The time of the evaluation that met it, when the driver knows it (see
        /// [`LoopError::at`]): the time of `q`, which may lie after the last output row.
        t: Option<f64>,
    },
    #[error("non-finite state")]
    NonFinite,
    #[error(transparent)]
    Task(TaskError),
    #[error("controller: {0}")]
    Controller(ControllerError),
    #[error(transparent)]
    StepUnderflow(#[from] crate::ode::StepUnderflow),
    /// An active joint left the URDF's position range (`robot.position_limits = "stop"`).
    #[error("joint '{joint}' at {q:.4} is outside its limits [{lower}, {upper}]")]
    JointLimit {
        joint: String,
        q: f64,
        lower: f64,
        upper: f64,
    },
    /// Ctrl-C (the run's cancellation flag) during an integration.
    #[error("interrupted at t = {} s", Seconds(*t))]
    Interrupted { t: f64 },
    /// The evaluation budget ran out before the run's end: the integrator's steps became too
    /// small to progress (a tiny sim.max_step, a stiff layer far beyond what the tolerances
    /// resolve).
    #[error("stalled at t = {} s: {evaluations} closed-loop evaluations (sim.max_evaluations) were spent before the end", Seconds(*t))]
    Stalled { t: f64, evaluations: u64 },
    /// The command saturated while the loop was integrated in sliding coordinates with
    /// `leave_on_saturation` (a signal to continue in joint coordinates, not a fault).
    #[error("the command saturated at a torque or velocity limit")]
    SaturatedInSlidingCoordinates,
    /// Sliding coordinates were asked of a controller that offers none
    /// ([`crate::control::Controller::sliding_coordinates`]).
    #[error("the controller offers no sliding coordinates (only the cascade does): integrate in joint coordinates (sim.coordinates = \"joint\")")]
    NoSlidingCoordinates,
    /// The Section VI experiment's driver was given a plant other than the scenario's URDF
    /// plant behind its velocity loop ([`super::plant::VelocityServo`], which `build` makes of
    /// an `[experiment]` scenario).
    #[error("this driver needs the scenario's URDF plant behind its velocity loop (an [experiment] scenario's plant), not a plant of another kind")]
    NotUrdfPlant,
    /// The controller declares more states than the continuous loop's largest capacity holds
    /// (`drive::continuous::CAPACITIES`).
    #[error("the loop has {n} states (q, qd and the controller's declared states), more than the {max} the continuous driver integrates: use sim.mode = \"sampled\"")]
    TooManyStates { n: usize, max: usize },
    /// A fixed step past the explicit law's stability bound: the numbers no longer follow the
    /// loop's solution, even where they stay bounded (see `drive::stiffness`).
    #[error("{0}")]
    UnstableStep(String),
}

impl From<TaskError> for LoopError {
    fn from(e: TaskError) -> Self {
        match e {
            TaskError::Singular {
                q,
                value,
                threshold,
                ..
            } => LoopError::Singular {
                q,
                value,
                threshold,
                t: None,
            },
            TaskError::NonFinite(_) => LoopError::NonFinite,
            other => LoopError::Task(other),
        }
    }
}

impl LoopError {
    /// The error as met by an evaluation at time `t`: a singular configuration keeps the time
    /// of its `q` (an integrator's evaluation between two output rows), other errors are
    /// unchanged.
    pub fn at(self, t: f64) -> Self {
        match self {
            LoopError::Singular {
                q,
                value,
                threshold,
                t: None,
            } => LoopError::Singular {
                q,
                value,
                threshold,
                t: Some(t),
            },
            other => other,
        }
    }
}

impl From<ControllerError> for LoopError {
    fn from(e: ControllerError) -> Self {
        match e {
            ControllerError::Task(t) => t.into(),
            ControllerError::NonFinite(_) => LoopError::NonFinite,
            other => LoopError::Controller(other),
        }
    }
}
