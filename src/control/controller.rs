//! The controller as a system of its own (Drake's sense): a state, a discrete update for a loop
//! at a sampling period, and the continuous-time form (state derivative and output) for a
//! continuous simulator, from one implementation of the laws.
//!
//! A controller sees only [`Measurement`]s (joint angles and velocities, the image point when a
//! frame arrives, time) and returns a [`Command`]. Its constructors take the nominal URDF model,
//! the planar task and gains; none takes a camera, a K_p or a plant, so nothing a real robot
//! would not give can reach the laws.

use nalgebra::Vector2;
use thiserror::Error;

use super::error::ControlError;
use super::ii_servo::{IiServo, IiState, Params, ServoInput};
use super::image_velocity::{camera_estimate, ImageVelocity};
use super::measurement::{Command, Measurement};
use super::reference::{DesiredSample, DesiredTrajectory, ReferenceAt, ReferenceSignal};
pub use super::signals::{Diagnostics, SignalInfo};
use super::watchdog::{FrameEvent, FrameGuard, FrameOptions};
use crate::ode::rk4_step;
use crate::task::{PlanarTask, TaskError};
use std::any::Any;

/// The desired trajectory a controller owns: (66) driven by any reference signal.
pub type Desired = DesiredTrajectory<Box<dyn ReferenceSignal + Send>>;

/// The continuous state of the I&I visual core both controllers share, the first
/// [`VisualState::DIM`] numbers of their state vector: y^*_c of (66), the I&I state (y_cf of
/// (4), y^*_cf of (11), theta-hat of (13)/(43)), y_m of (26) (cascade only) and the
/// image-velocity filter of [`ImageVelocity::Frames`] (constant otherwise). A controller's
/// state is a vector of the length it declares ([`Controller::n_states`]); this is the typed
/// view of its first part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisualState {
    /// y^*_c of (66).
    pub ystar_c: Vector2<f64>,
    /// The I&I filters and theta-hat.
    pub ii: IiState,
    /// y_m of (26); constant in the kinematic controller.
    pub y_m: Vector2<f64>,
    /// The state of the filtered derivative of y_c ([`ImageVelocity::Frames`]).
    pub y_c_filter: Vector2<f64>,
}

impl VisualState {
    /// Number of scalar states.
    pub const DIM: usize = 16;

    /// The names of the states in [`VisualState::to_array`]'s order (for logs and bindings).
    pub const NAMES: [&'static str; Self::DIM] = [
        "ystar_c_x",
        "ystar_c_y",
        "y_cf_x",
        "y_cf_y",
        "ystar_cf_x",
        "ystar_cf_y",
        "theta_hat_1",
        "theta_hat_2",
        "theta_hat_3",
        "theta_hat_4",
        "theta_hat_5",
        "theta_hat_6",
        "y_m_x",
        "y_m_y",
        "filter_x",
        "filter_y",
    ];

    /// [y^*_c; y_cf; y^*_cf; theta-hat (6); y_m; filter], for integrators.
    pub fn to_array(&self) -> [f64; Self::DIM] {
        let mut x = [0.0; Self::DIM];
        x[0..2].copy_from_slice(self.ystar_c.as_slice());
        x[2..12].copy_from_slice(self.ii.to_vector().as_slice());
        x[12..14].copy_from_slice(self.y_m.as_slice());
        x[14..16].copy_from_slice(self.y_c_filter.as_slice());
        x
    }

    /// Inverse of [`VisualState::to_array`]; `x` holds at least [`VisualState::DIM`]
    /// numbers (the rest, a law's own states, are not read).
    pub fn from_slice(x: &[f64]) -> Self {
        // One length check up front; the fixed-size view needs no further bounds checks.
        let x: &[f64; Self::DIM] = x[..Self::DIM].try_into().expect("a slice of DIM numbers");
        let v2 = |i: usize| Vector2::new(x[i], x[i + 1]);
        Self {
            ystar_c: v2(0),
            ii: IiState {
                y_cf: v2(2),
                ystar_cf: v2(4),
                theta_hat: Params::new(x[6], x[7], x[8], x[9], x[10], x[11]),
            },
            y_m: v2(12),
            y_c_filter: v2(14),
        }
    }

    /// Index of theta-hat's first bias parameter in [`VisualState::to_array`].
    pub const THETA_BIAS: usize = 2 + 4 + 4;
    /// Index of theta-hat's first parameter in [`VisualState::to_array`].
    pub const THETA: usize = 2 + 4;
    /// Index of y_m in [`VisualState::to_array`].
    pub const Y_M: usize = 12;
    /// Index of the image-velocity filter in [`VisualState::to_array`].
    pub const FILTER: usize = 14;
}

/// Refuses a slice for signal values whose length is not the signal list's
/// ([`ControllerError::SignalCount`]).
pub fn check_signal_count(expected: usize, got: usize) -> Result<(), ControllerError> {
    if expected == got {
        Ok(())
    } else {
        Err(ControllerError::SignalCount { expected, got })
    }
}

/// Refuses a state vector whose length is not the declared one
/// ([`ControllerError::StateLength`]).
pub fn check_state_length(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), ControllerError> {
    if expected == got {
        Ok(())
    } else {
        Err(ControllerError::StateLength {
            what,
            expected,
            got,
        })
    }
}

/// Why a controller could not produce a command.
#[derive(Debug, Clone, Error)]
pub enum ControllerError {
    /// A parameter ruled out by the paper's assumptions.
    #[error(transparent)]
    Config(#[from] ControlError),
    /// The nominal kinematics or dynamics failed (a singular Jacobian, ...).
    #[error(transparent)]
    Task(#[from] TaskError),
    /// `update` or `output` before `reset`.
    #[error("the controller has not been reset: call reset() with a first measurement")]
    NotReset,
    /// `reset` needs the first image.
    #[error("reset() needs a measurement with a camera frame")]
    NoFrame,
    /// [`ImageVelocity::Sensor`] was chosen but the measurement carries no image velocity.
    #[error("image_velocity = sensor, but the measurement has no image velocity (only a simulator's perfect sensor gives one)")]
    NoImageVelocity,
    /// Measurements must come in time order.
    #[error("measurement at t = {t} is earlier than the previous one at t = {previous}")]
    TimeReversed {
        /// The new measurement's time.
        t: f64,
        /// The previous one's.
        previous: f64,
    },
    /// A measurement held NaN or infinity.
    #[error("non-finite measurement: {0}")]
    NonFinite(&'static str),
    /// A frame stamped after the reading that carries it (beyond [`STAMP_TOLERANCE`]): a
    /// camera clock ahead of the loop's, or a stamp in other units. Used, it froze the `frames`
    /// image-velocity estimate at zero for the rest of the run.
    #[error("a frame stamped at t = {stamp} reached the controller in the reading of t = {t}: a frame cannot be captured after it is read (a camera clock ahead of the loop's, or a stamp in other units?)")]
    FrameFromFuture {
        /// The frame's capture time.
        stamp: f64,
        /// The reading's time.
        t: f64,
    },
    /// The implicit law of a cascade steps over its declared period (Section IV-C, the
    /// implicit form of (31)): updates whose gap is outside [period / 2, 2 period] (a gap of 0
    /// recomputes and is allowed) are refused. Called every 10 ms with a period of 1 ms it
    /// diverged, and the error blamed a gain beyond the range of f64.
    #[error("the update at t = {t} comes {gap} s after the previous one, but the controller's implicit law is declared with period = {period} s (gaps from period / 2 to 2 periods are taken): declare the period the loop runs at")]
    PeriodMismatch {
        /// The new reading's time.
        t: f64,
        /// Its gap to the previous reading.
        gap: f64,
        /// The declared period.
        period: f64,
    },
    /// The discrete update from the previous reading to this one would take more than
    /// [`MAX_UPDATE_SUBSTEPS`] RK4 steps of the controller's states (a gap far longer than the
    /// loop's period, or a rate of the controller's own far above 1 / period). Nothing changes:
    /// the next reading is integrated from the previous one.
    #[error(
        "the update from t = {previous} to t = {t} needs {substeps:.3e} RK4 sub-steps of the \
         controller's states (steps of 0.25 / its fastest rate {rate} /s), more than the {} an \
         update may take: reset() after a pause, or lower the rate",
        MAX_UPDATE_SUBSTEPS
    )]
    TooManySubsteps {
        /// The new reading's time.
        t: f64,
        /// The previous reading's.
        previous: f64,
        /// The sub-steps it would take.
        substeps: f64,
        /// The fastest of the controller's rates (1/s).
        rate: f64,
    },
    /// A quantity of the law came out NaN or infinite from finite readings (a gain, estimate
    /// or image scale beyond the range of f64): not a fault of the nominal model.
    #[error("the law's {0} is not a finite number (a gain, estimate or image scale beyond the range of f64)")]
    NonFiniteLaw(&'static str),
    /// A state vector (or its derivative) of another length than the controller declares
    /// ([`Controller::n_states`]).
    #[error("the controller's {what} has {got} numbers, but it declares {expected} states (see state_names())")]
    StateLength {
        /// Which vector (state, derivative, ...).
        what: &'static str,
        /// The declared number of states.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A slice for the signal values of another length than the controller's signal list
    /// ([`Controller::signals`]).
    #[error("the slice for the controller's signal values has {got} numbers, but it lists {expected} signals (see signals())")]
    SignalCount {
        /// The number of signals listed.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The nominal H is not positive definite (the implicit law needs its metric).
    #[error("the nominal task inertia H is not positive definite at q = {q:?}")]
    IndefiniteInertia {
        /// Where.
        q: [f64; 2],
    },
}

/// The most RK4 sub-steps one discrete update takes for the controller's own states (about a
/// tenth of a second of work): an update that would need more returns
/// [`ControllerError::TooManySubsteps`] at once.
pub const MAX_UPDATE_SUBSTEPS: usize = 1_000_000;

/// The RK4 sub-steps a discrete update over `dt` takes for a controller whose fastest rate is
/// `rate` (steps of at most 0.25 / rate), at least `min`; a float, so that any gap can be
/// compared with [`MAX_UPDATE_SUBSTEPS`] without overflow.
pub fn update_substeps(dt: f64, rate: f64, min: usize) -> f64 {
    (dt * rate / 0.25).ceil().max(min as f64)
}

/// A discrete update's command, refused when it is not finite: what a loop sends to its
/// drives is never NaN or infinite (the continuous form's `output` returns such a command as
/// it is, for an integrator to reject its step).
pub(crate) fn finite_command(c: Command) -> Result<Command, ControllerError> {
    if c.value().iter().all(|v| v.is_finite()) {
        Ok(c)
    } else {
        Err(ControllerError::NonFiniteLaw("command"))
    }
}

/// The interface every controller object offers.
///
/// Discrete use (a real loop at a fixed period): [`Controller::reset`] once with the first
/// reading (it must carry a frame), then [`Controller::update`] at every tick. The controller
/// integrates its own states over the period itself, with the previous reading held.
///
/// Continuous use (a simulator integrating plant and controller together):
/// [`Controller::derivatives`] and [`Controller::output`] at any state the integrator asks for.
pub trait Controller {
    /// Sets the state to its default initial value for this first reading (design notes: y^*_c
    /// = r(t), filters at the steady state of their inputs, y_m = y(q), theta-hat(0)).
    fn reset(&mut self, m: &Measurement) -> Result<(), ControllerError>;
    /// One tick: advance the state from the previous reading to `m.t`, fold in the new frame,
    /// return the command to hold until the next tick (always finite: a command that came
    /// out NaN or infinite is [`ControllerError::NonFiniteLaw`]).
    fn update(&mut self, m: &Measurement) -> Result<Command, ControllerError>;
    /// The number of continuous states the controller declares: the length of
    /// [`Controller::state`], of the `x` and `dx` of [`Controller::derivatives`] and of the
    /// loop's controller part. Fixed from construction.
    fn n_states(&self) -> usize;
    /// The names of the states, in order ([`Controller::n_states`] of them), for logs and
    /// bindings.
    fn state_names(&self) -> Vec<String>;
    /// The current state ([`Controller::n_states`] numbers).
    fn state(&self) -> &[f64];
    /// Replaces the state (initial conditions other than the defaults); a vector of another
    /// length is [`ControllerError::StateLength`] and changes nothing.
    fn set_state(&mut self, x: &[f64]) -> Result<(), ControllerError>;
    /// dx/dt of the continuous form at state `x` and reading `m`, into `dx` (both of
    /// [`Controller::n_states`] numbers; otherwise [`ControllerError::StateLength`]).
    fn derivatives(
        &mut self,
        x: &[f64],
        m: &Measurement,
        dx: &mut [f64],
    ) -> Result<(), ControllerError>;
    /// The command of the continuous form at state `x` and reading `m`.
    fn output(&mut self, x: &[f64], m: &Measurement) -> Result<Command, ControllerError>;
    /// What the last `output` or `update` computed, typed (the I&I controllers' view; the
    /// named signals below are the contract's general form).
    fn diagnostics(&self) -> &Diagnostics;
    /// The signals the controller computes at each `output` or `update`, listed once (name,
    /// unit, description), in the order of [`Controller::signal_values`]: for logs and
    /// bindings, which read them by name. A cascade's inner law contributes its own after the
    /// cascade's.
    fn signals(&self) -> Vec<SignalInfo>;
    /// The values of [`Controller::signals`] after the last `output` or `update`, into `out`
    /// (one number per signal, otherwise [`ControllerError::SignalCount`]). Allocation-free.
    fn signal_values(&self, out: &mut [f64]) -> Result<(), ControllerError>;
    /// How many of the last signals of [`Controller::signals`] are the law's own, beyond the
    /// I&I [`Diagnostics`] that every run logs in its fixed columns (a cascade's inner-law
    /// signals: an adaptive law's estimates); a run's table gets a column for each. By
    /// default none.
    fn own_signals(&self) -> usize {
        0
    }
    /// The plant's true values of what those own signals estimate, if they estimate something
    /// of the plant (an adaptive law's base parameters of `plant`, the plant's reduced task
    /// model, through the law's base-parameter map), in their order. By default none.
    fn own_signal_truth(&self, _plant: &crate::multibody::Model) -> Option<Vec<f64>> {
        None
    }
    /// The number of adapted parameters (4, or 6 with bias columns).
    fn n_params(&self) -> usize;
    /// The nominal planar task the laws are computed on (the model a real robot's controller
    /// has, never the plant).
    fn task(&self) -> &PlanarTask;
    /// Which of the states this controller neither moves nor reads ([`Controller::n_states`]
    /// flags: their derivatives are zero, and no derivative or output depends on them: the
    /// bias parameters without bias columns, say). An integrator's Jacobian skips their
    /// columns. Each controller declares its own; the loop knows no kind.
    fn unused_states(&self) -> Vec<bool>;
    /// The I&I visual servo of the law, if it has one (for theta^* of a camera in a summary).
    fn visual_servo(&self) -> Option<&IiServo> {
        None
    }
    /// The sliding coordinates the law offers, if any (the cascade's s of (28)): a capability
    /// a simulator may use to integrate in them, not a branch of the loop.
    fn sliding_coordinates(&mut self) -> Option<&mut dyn SlidingCoordinates> {
        None
    }
    /// At least `n` RK4 sub-steps per discrete update for the controller's own states (n >=
    /// 1; by default the count follows from its rates). Controllers without own states ignore it.
    fn set_update_substeps(&mut self, _n: usize) {}
    /// The controller as [`Any`], for callers that need its concrete type (bindings that wrap
    /// each kind in a class of its own).
    fn into_any(self: Box<Self>) -> Box<dyn Any + Send>;
    /// The controller as [`Any`], borrowed.
    fn as_any(&self) -> &dyn Any;
}

/// A controller from a factory (the simulator's build): any kind behind the contract.
pub type BoxedController = Box<dyn Controller + Send>;

/// Coordinates in which the joint velocities are replaced by a sliding variable s (the cascade's
/// s = J qd + lambda y - v_r of (28)): the change of coordinates both ways and ds/dt, for a
/// simulator that integrates in them (see `sim::closed_loop::ClosedLoop::to_sliding`).
pub trait SlidingCoordinates {
    /// s at controller state `x` and reading `m`.
    fn sliding_variable(
        &mut self,
        x: &[f64],
        m: &Measurement,
    ) -> Result<Vector2<f64>, ControllerError>;
    /// The joint velocities for which the sliding variable is `s` at state `x`, time `t`,
    /// joint angles `q` and image point `y_c` (the inverse of
    /// [`SlidingCoordinates::sliding_variable`]).
    fn joint_velocity_for(
        &mut self,
        x: &[f64],
        t: f64,
        q: &Vector2<f64>,
        y_c: &Vector2<f64>,
        s: &Vector2<f64>,
    ) -> Result<Vector2<f64>, ControllerError>;
    /// ds/dt along a motion with joint accelerations `qdd` and image velocity `y_c_dot`, at
    /// state `x` and reading `m`.
    fn sliding_rate(
        &mut self,
        x: &[f64],
        m: &Measurement,
        qdd: &Vector2<f64>,
        y_c_dot: &Vector2<f64>,
    ) -> Result<Vector2<f64>, ControllerError>;
}

/// The part both controllers share: the desired trajectory (66), the I&I servo, the image the
/// law last received and the discrete-time bookkeeping.
pub(crate) struct VisualCore {
    pub servo: IiServo,
    pub desired: Desired,
    pub image_velocity: ImageVelocity,
    /// The controller's whole state: the core's [`VisualState`] first, then `extra` numbers of
    /// the controller's own (the cascade's inner law's), which the core leaves alone.
    pub x: Vec<f64>,
    /// The last frame's image point (held between frames).
    pub y_c: Option<Vector2<f64>>,
    /// The previous reading of the discrete form (its input over the period that follows).
    pub previous: Option<Measurement>,
    pub frames: super::image_velocity::FrameDifferences,
    pub diag: Diagnostics,
    /// At least this many RK4 steps per discrete update.
    pub min_substeps: usize,
    /// y^*_c(0) = the first frame's y_c instead of r(0) (see `start_desired_at_measurement`).
    pub start_at_measurement: bool,
    /// The reference at the end of the last discrete update's integration (the next one starts
    /// there, usually at the same time to the bit).
    last_reference: Option<ReferenceAt>,
    /// The frames' stamps, latency compensation, gate and watchdog of the discrete update.
    pub guard: FrameGuard,
    /// Whether the last discrete command was clipped at a limit: the integration over the
    /// period that follows holds theta-hat and y_m (anti-windup).
    pub saturated_last: bool,
}

/// What the discrete update's first half gives the law: the image point and the frame's event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Advanced {
    /// The image point the law uses (the held frame, predicted to now with compensation).
    pub y_c: Vector2<f64>,
    /// What the reading's frame did.
    pub event: FrameEvent,
}

impl VisualCore {
    /// The core, with `extra` states of the controller's own after its [`VisualState`].
    pub fn new(
        servo: IiServo,
        desired: Desired,
        image_velocity: ImageVelocity,
        extra: usize,
    ) -> Self {
        let v = VisualState {
            ystar_c: Vector2::zeros(),
            ii: servo.initial_state(&Vector2::zeros(), &Vector2::zeros()),
            y_m: Vector2::zeros(),
            y_c_filter: Vector2::zeros(),
        };
        let mut x = vec![0.0; VisualState::DIM + extra];
        x[..VisualState::DIM].copy_from_slice(&v.to_array());
        Self {
            servo,
            desired,
            image_velocity,
            x,
            y_c: None,
            previous: None,
            frames: Default::default(),
            diag: Diagnostics::default(),
            min_substeps: 1,
            start_at_measurement: false,
            last_reference: None,
            guard: FrameGuard::new(FrameOptions::default()),
            saturated_last: false,
        }
    }

    /// The names of the core's states and then `extra`, for [`Controller::state_names`].
    pub fn state_names(&self, extra: Vec<String>) -> Vec<String> {
        let mut names: Vec<String> = VisualState::NAMES.iter().map(|n| n.to_string()).collect();
        names.extend(extra);
        names
    }

    /// Replaces the whole state (see [`Controller::set_state`]).
    pub fn set_state(&mut self, x: &[f64]) -> Result<(), ControllerError> {
        check_state_length("state", self.x.len(), x.len())?;
        self.x.copy_from_slice(x);
        Ok(())
    }

    /// Checks a reading and folds its frame into the held image point; returns the image
    /// point the law uses.
    pub fn take_frame(&mut self, m: &Measurement) -> Result<Vector2<f64>, ControllerError> {
        check_finite(m)?;
        if let Some(f) = m.frame {
            self.y_c = Some(f.y_c);
        }
        self.y_c.ok_or(ControllerError::NoFrame)
    }

    /// The default initial state for a first reading at image point `y_c`, with y_m(0) = `y`.
    pub fn reset(&mut self, m: &Measurement, y: &Vector2<f64>) -> Result<(), ControllerError> {
        check_finite(m)?;
        let f = m.frame.ok_or(ControllerError::NoFrame)?;
        let ystar = if self.start_at_measurement {
            f.y_c
        } else {
            self.desired.initial_state(m.t)
        };
        let v = VisualState {
            ystar_c: ystar,
            ii: self.servo.initial_state(&f.y_c, &ystar),
            y_m: *y,
            y_c_filter: f.y_c,
        };
        self.x[..VisualState::DIM].copy_from_slice(&v.to_array());
        self.y_c = Some(f.y_c);
        self.previous = Some(*m);
        self.last_reference = None;
        self.frames = Default::default();
        if let ImageVelocity::Frames { cutoff } = self.image_velocity {
            self.frames.push(&f.y_c, f.stamp, cutoff);
        }
        self.guard.reset(m.t, y, &f);
        self.saturated_last = false;
        Ok(())
    }

    /// The watchdog's resumption at reading `m` (time `t`, y(q) = `y`) with image point `y_c`:
    /// y^*_c = y_c, the I&I filters at the steady state of y_c (theta-hat kept), y_m = y, the
    /// image-velocity filter at y_c (see `watchdog`).
    fn resume(&mut self, m: &Measurement, y: &Vector2<f64>, y_c: &Vector2<f64>) {
        let old = VisualState::from_slice(&self.x);
        let mut ii = self.servo.initial_state(y_c, y_c);
        ii.theta_hat = old.ii.theta_hat;
        let v = VisualState {
            ystar_c: *y_c,
            ii,
            y_m: *y,
            y_c_filter: *y_c,
        };
        self.x[..VisualState::DIM].copy_from_slice(&v.to_array());
        self.last_reference = None;
        self.frames = Default::default();
        if let (Some(f), ImageVelocity::Frames { cutoff }) = (m.frame, self.image_velocity) {
            self.frames.push(&f.y_c, f.stamp, cutoff);
        }
        self.saturated_last = false;
    }

    /// The servo's inputs at time `t`, state `x` and image point `y_c`.
    pub fn servo_input(
        &self,
        t: f64,
        x: &VisualState,
        y_c: &Vector2<f64>,
    ) -> (ServoInput, DesiredSample) {
        self.servo_input_at(&self.desired.reference_at(t), x, y_c)
    }

    /// [`VisualCore::servo_input`] with the reference already evaluated at its time.
    fn servo_input_at(
        &self,
        reference: &ReferenceAt,
        x: &VisualState,
        y_c: &Vector2<f64>,
    ) -> (ServoInput, DesiredSample) {
        let d = self.desired.sample(reference, &x.ystar_c);
        (
            ServoInput {
                y_c: *y_c,
                ystar_c: d.y,
                ystar_c_dot: d.y_dot,
            },
            d,
        )
    }

    /// dx/dt: (66), (4), (11), (13)/(43), the filter of [`ImageVelocity::Frames`], and (26)
    /// when `lambda` (of the reference model) is given.
    pub fn derivatives(
        &self,
        t: f64,
        x: &VisualState,
        y_c: &Vector2<f64>,
        lambda: Option<f64>,
    ) -> VisualState {
        self.derivatives_at(&self.desired.reference_at(t), x, y_c, lambda)
    }

    /// [`VisualCore::derivatives`] with the reference already evaluated at its time.
    fn derivatives_at(
        &self,
        reference: &ReferenceAt,
        x: &VisualState,
        y_c: &Vector2<f64>,
        lambda: Option<f64>,
    ) -> VisualState {
        let (input, d) = self.servo_input_at(reference, x, y_c);
        let ii = self.servo.derivatives(&x.ii, &input);
        let y_m = match lambda {
            Some(l) => self.servo.output(&x.ii, &input) - x.y_m * l,
            None => Vector2::zeros(),
        };
        let y_c_filter = match self.image_velocity {
            ImageVelocity::Frames { cutoff } => (y_c - x.y_c_filter) * cutoff,
            _ => Vector2::zeros(),
        };
        VisualState {
            ystar_c: d.y_dot,
            ii,
            y_m,
            y_c_filter,
        }
    }

    /// The states this core neither moves nor reads: theta-hat's bias parameters without bias
    /// columns, y_m without a reference model (`lambda` None), the image-velocity filter
    /// unless [`ImageVelocity::Frames`] feeds it (see [`VisualCore::derivatives`]).
    pub fn unused_states(&self, lambda: Option<f64>) -> [bool; VisualState::DIM] {
        let mut unused = [false; VisualState::DIM];
        if self.servo.n_params() == 4 {
            unused[VisualState::THETA_BIAS] = true;
            unused[VisualState::THETA_BIAS + 1] = true;
        }
        if lambda.is_none() {
            unused[VisualState::Y_M] = true;
            unused[VisualState::Y_M + 1] = true;
        }
        if !matches!(self.image_velocity, ImageVelocity::Frames { .. }) {
            unused[VisualState::FILTER] = true;
            unused[VisualState::FILTER + 1] = true;
        }
        unused
    }

    /// The fastest rate among the controller's own linear dynamics (for the substeps of the
    /// discrete update).
    fn fastest_rate(&self, lambda: Option<f64>) -> f64 {
        let mut r = self.servo.lambda_f().max(self.desired.rate());
        if let Some(l) = lambda {
            r = r.max(l);
        }
        if let ImageVelocity::Frames { cutoff } = self.image_velocity {
            r = r.max(cutoff);
        }
        r
    }

    /// The discrete update's first half: integrates the state from the previous reading to
    /// `m.t` with that reading's image point held (RK4, steps of at most 0.25 / the fastest
    /// rate; theta-hat and y_m held after a clipped command; nothing moves while the watchdog
    /// holds), then folds in `m`'s frame through the guard, y(q) = `y` being the nominal
    /// position at `m.q` (see `watchdog`). Returns the image point for the law and the event.
    /// `m` has passed [`check_reading`]: the laws check it before they evaluate their task at
    /// it, and a second check here was a cost at every tick.
    pub fn advance(
        &mut self,
        m: &Measurement,
        lambda: Option<f64>,
        y: &Vector2<f64>,
    ) -> Result<Advanced, ControllerError> {
        let prev = self.previous.ok_or(ControllerError::NotReset)?;
        let dt = m.t - prev.t;
        if !(dt >= 0.0) {
            return Err(ControllerError::TimeReversed {
                t: m.t,
                previous: prev.t,
            });
        }
        let y_held = self.y_c.ok_or(ControllerError::NotReset)?;
        // Anti-windup: theta-hat and y_m held over a period whose command was clipped.
        let freeze = self.saturated_last;
        // The watchdog holds every state until a valid frame returns.
        if dt > 0.0 && !self.guard.engaged {
            let rate = self.fastest_rate(lambda);
            let substeps = update_substeps(dt, rate, self.min_substeps);
            if !(substeps <= MAX_UPDATE_SUBSTEPS as f64) {
                return Err(ControllerError::TooManySubsteps {
                    t: m.t,
                    previous: prev.t,
                    substeps,
                    rate,
                });
            }
            let n = substeps as usize;
            let h = dt / n as f64;
            let mut x = [0.0; VisualState::DIM];
            x.copy_from_slice(&self.x[..VisualState::DIM]);
            // The reference once per distinct time: a step's midpoint serves two stages, its
            // end the next step's start (and the next tick's, through `last_reference`) when
            // the two times are equal to the bit, as they are unless rounding splits them.
            let mut cached = match self.last_reference {
                Some(r) if r.t == prev.t => r,
                _ => self.desired.reference_at(prev.t),
            };
            let mut f = |t: f64, x: &[f64], dx: &mut [f64]| -> Result<(), ControllerError> {
                if cached.t != t {
                    cached = self.desired.reference_at(t);
                }
                let x = VisualState::from_slice(x);
                let d = self.derivatives_at(&cached, &x, &y_held, lambda);
                dx.copy_from_slice(&d.to_array());
                if freeze {
                    dx[VisualState::THETA..VisualState::FILTER].fill(0.0);
                }
                Ok(())
            };
            for k in 0..n {
                rk4_step(prev.t + k as f64 * h, &mut x, h, &mut f)?;
            }
            self.x[..VisualState::DIM].copy_from_slice(&x);
            self.last_reference = Some(cached);
        }
        self.previous = Some(*m);
        self.take_guarded(m, y)
    }

    /// The second half of [`VisualCore::advance`]: `m`'s frame through the guard (y(q) = `y`),
    /// the image-velocity filter fed with the frames taken, the watchdog's resumption.
    fn take_guarded(
        &mut self,
        m: &Measurement,
        y: &Vector2<f64>,
    ) -> Result<Advanced, ControllerError> {
        // K-hat of theta-hat only where the guard reads it (zeros stand in, unread, otherwise).
        let k_hat = if self.guard.needs_camera_estimate() {
            camera_estimate(&VisualState::from_slice(&self.x).ii.theta_hat)
        } else {
            nalgebra::Matrix2::zeros()
        };
        let event = self.guard.observe(m.t, y, m.frame, &k_hat);
        let y_c = self
            .guard
            .image_point(y, &k_hat)
            .ok_or(ControllerError::NotReset)?;
        match event {
            FrameEvent::Resumed => self.resume(m, y, &y_c),
            FrameEvent::Taken => {
                if let (Some(f), ImageVelocity::Frames { cutoff }) = (m.frame, self.image_velocity)
                {
                    self.frames.push(&f.y_c, f.stamp, cutoff);
                }
            }
            _ => {}
        }
        self.y_c = Some(y_c);
        Ok(Advanced { y_c, event })
    }

    /// The guard's part of the diagnostics after a discrete update at `t`.
    pub fn guard_diagnostics(&mut self, t: f64) {
        self.diag.watchdog = self.guard.engaged;
        self.diag.frame_age = self.guard.frame_age(t);
        self.diag.outliers = self.guard.outliers;
    }
}

/// How far (s, relative to |t| above 1 s) a frame's stamp may lie after its reading's time and
/// still be taken as that time (rounding in a loop's clocks).
pub const STAMP_TOLERANCE: f64 = 1e-9;

/// Checks a reading: finite numbers, and no frame stamped after it
/// ([`ControllerError::FrameFromFuture`]).
pub(crate) fn check_reading(m: &Measurement) -> Result<(), ControllerError> {
    check_finite(m)
}

/// See [`check_reading`].
fn check_finite(m: &Measurement) -> Result<(), ControllerError> {
    check_numbers(m)?;
    match m.frame {
        Some(f) if f.stamp > m.t + STAMP_TOLERANCE * m.t.abs().max(1.0) => {
            Err(ControllerError::FrameFromFuture {
                stamp: f.stamp,
                t: m.t,
            })
        }
        _ => Ok(()),
    }
}

fn check_numbers(m: &Measurement) -> Result<(), ControllerError> {
    // Fast path (the controller checks each reading several times a step): x * 0 is zero for
    // every finite x and NaN for an infinity or a NaN, so the sum is zero iff all are finite.
    let (f, v) = (m.frame, m.image_velocity.unwrap_or_default());
    let (y_c, stamp) = f.map_or((Vector2::zeros(), 0.0), |f| (f.y_c, f.stamp));
    let all = [
        m.t, m.q.x, m.q.y, m.qd.x, m.qd.y, y_c.x, y_c.y, stamp, v.x, v.y,
    ];
    if all.iter().fold(0.0, |acc, x| acc + x * 0.0) == 0.0 {
        return Ok(());
    }
    if !m.t.is_finite() {
        return Err(ControllerError::NonFinite("t"));
    }
    if !m.q.iter().chain(m.qd.iter()).all(|v| v.is_finite()) {
        return Err(ControllerError::NonFinite("q or qd"));
    }
    if let Some(f) = m.frame {
        if !f.y_c.iter().all(|v| v.is_finite()) || !f.stamp.is_finite() {
            return Err(ControllerError::NonFinite("frame"));
        }
    }
    if let Some(v) = m.image_velocity {
        if !v.iter().all(|v| v.is_finite()) {
            return Err(ControllerError::NonFinite("image_velocity"));
        }
    }
    Ok(())
}

impl std::fmt::Debug for VisualCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VisualCore")
            .field("servo", &self.servo)
            .field("image_velocity", &self.image_velocity)
            .field("x", &self.x)
            .finish_non_exhaustive()
    }
}

/// Controllers move between threads (one per run of a parallel sweep).
#[allow(unused)]
fn assert_send() {
    fn is_send<T: Send>() {}
    is_send::<VisualCore>();
}
