//! The cascade of Section IV as one controller object: the I&I visual servo (41)-(46) gives
//! v_r, the reference model (26) and the sliding variable (28) turn it into a motion to follow,
//! and the robust law (31) (smoothed by (69), tanh or sign, or discretised implicitly) gives the
//! joint torques tau = J^T F through the nominal model.
//!
//! # Quick start
//!
//! ```
//! use iivs::control::{CascadeController, CascadeOptions, Controller, Desired, Measurement,
//!     DesiredTrajectory, PaperReference, Command};
//! use iivs::task::PlanarTaskSpec;
//! use nalgebra::Vector2;
//!
//! let model = iivs::Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"),
//!     "/robots/two_link_planar.urdf")).unwrap();
//! let spec = PlanarTaskSpec::new("ee", ["joint1", "joint2"]);
//! let desired: Desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
//! let options = CascadeOptions { period: Some(1e-3), ..CascadeOptions::paper_section_v() };
//! let mut ctrl = CascadeController::new(&model, &spec, desired, options).unwrap();
//! // First reading: encoders and the first frame.
//! let (q, qd) = (Vector2::new(0.19, 1.67), Vector2::zeros());
//! ctrl.reset(&Measurement::joints(0.0, q, qd).with_frame(Vector2::new(0.0, 0.0), 0.0)).unwrap();
//! // Every millisecond: read the encoders (and a frame when one arrived), send the torques.
//! let cmd = ctrl.update(&Measurement::joints(1e-3, q, qd)).unwrap();
//! assert!(matches!(cmd, Command::Torque(_)));
//! ```

use nalgebra::Vector2;

use super::controller::{
    check_reading, check_signal_count, check_state_length, Controller, ControllerError, Desired,
    Diagnostics, SignalInfo, SlidingCoordinates, VisualCore, VisualState,
};
use super::error::{positive, ControlError};
use super::ii_servo::{Form, IiOptions, IiServo, ServoInputRates};
use super::image_velocity::{camera_estimate, ImageVelocity};
use super::inner_law::{InnerForce, InnerLaw, SlidingModeLaw};
use super::measurement::{clip, Command, Measurement};
use super::signals::{diagnostic_count, diagnostic_signals, diagnostic_values};
use super::sliding_mode::{ReferenceModel, RobustLaw, SlidingVariables, Smoothing};
use super::watchdog::{hold_torque, FrameEvent, FrameGuard, FrameOptions};
use crate::task::{FrictionBound, NominalLaw, PlanarTask, PlanarTaskSpec, Rho, TaskWorkspace};
use crate::Model;

/// The parameters of a [`CascadeController`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeOptions {
    /// The I&I servo; its form must be [`Form::Cascade`], whose lambda is also that of (26).
    pub servo: IiOptions,
    /// K_D, epsilon and the smoothing of (31)/(69); [`Smoothing::Implicit`] for the discrete
    /// implicit law.
    pub law: RobustLaw,
    /// The bound rho of (32)/(70).
    pub rho: Rho,
    /// F-hat of (31): zero (the paper's Section V) or the nominal model's.
    pub nominal: NominalLaw,
    /// Where dy_c/dt comes from (see [`ImageVelocity`]).
    pub image_velocity: ImageVelocity,
    /// Torque limits of the two active joints (the command is clipped, and while it is,
    /// theta-hat, y_m and the inner law's own estimates stand still: anti-windup); infinite for
    /// none.
    pub torque_limit: Vector2<f64>,
    /// The sampling period of the discrete form (s). Required by [`Smoothing::Implicit`];
    /// otherwise only used when given.
    pub period: Option<f64>,
}

impl CascadeOptions {
    /// Section V: the servo of [`IiOptions::paper_section_v`], K_D = diag(2, 2), epsilon =
    /// 1e-2 with the boundary layer (69), rho of (70) with M-bar = 20, k = 0, F-hat = 0; the
    /// image velocity from the camera estimate ([`ImageVelocity::Model`]); no torque limits.
    pub fn paper_section_v() -> Self {
        Self {
            servo: IiOptions::paper_section_v(),
            law: RobustLaw::paper_section_v(),
            rho: Rho::Paper70 {
                m_bar: 20.0,
                k: 0.0,
            },
            nominal: NominalLaw::Zero,
            image_velocity: ImageVelocity::Model,
            torque_limit: Vector2::repeat(f64::INFINITY),
            period: None,
        }
    }
}

/// The cascade controller of Section IV (see the module docs). Sees only [`Measurement`]s.
#[derive(Debug)]
pub struct CascadeController {
    task: PlanarTask,
    ws: TaskWorkspace,
    /// (q, qd) at which `ws.state` is current.
    at: Option<[f64; 4]>,
    core: VisualCore,
    reference_model: ReferenceModel,
    /// The inner law of the cascade (the sliding-mode law of (31) by default).
    inner: Box<dyn InnerLaw>,
    /// Scratch for the inner law's discrete update (its states' derivatives).
    inner_scratch: Vec<f64>,
    /// The number of the inner law's signals (fixed from construction).
    n_inner_signals: usize,
    torque_limit: Vector2<f64>,
    period: Option<f64>,
    /// The joint angles the watchdog's hold keeps (those of its engagement).
    hold_at: Option<Vector2<f64>>,
    /// The last continuous-time law's inputs and whether its command was clipped.
    clipped_at: ClippedAt,
}

/// Whether the continuous-time law at (x, m, y_c) clipped its command, kept from its last
/// evaluation: a loop asks for the output and then the derivatives at the same point, and the
/// derivatives' anti-windup needs only the flag, not the law a second time. `x` is sized once
/// (no allocation after the first evaluation).
#[derive(Debug, Default)]
struct ClippedAt {
    x: Vec<f64>,
    m: Option<Measurement>,
    y_c: Vector2<f64>,
    saturated: bool,
}

impl ClippedAt {
    fn matches(&self, x: &[f64], m: &Measurement, y_c: &Vector2<f64>) -> Option<bool> {
        (self.m.as_ref() == Some(m) && self.x.as_slice() == x && self.y_c == *y_c)
            .then_some(self.saturated)
    }

    fn store(&mut self, x: &[f64], m: &Measurement, y_c: &Vector2<f64>, saturated: bool) {
        self.x.clear();
        self.x.extend_from_slice(x);
        (self.m, self.y_c, self.saturated) = (Some(*m), *y_c, saturated);
    }
}

/// What the cascade's outer loop asks of the inner law at one evaluation: the motion of (28)
/// and the signals it was formed from.
#[derive(Default)]
struct Motion {
    sl: SlidingVariables,
    /// v_r of (46).
    v_r: Vector2<f64>,
    /// The image velocity the law used.
    y_c_dot: Vector2<f64>,
    /// y^*_c.
    ystar_c: Vector2<f64>,
}

impl CascadeController {
    /// Builds the nominal planar task from `model` and `spec`, then the controller.
    pub fn new(
        model: &Model,
        spec: &PlanarTaskSpec,
        desired: Desired,
        options: CascadeOptions,
    ) -> Result<Self, ControllerError> {
        let task = PlanarTask::new(model, spec)?;
        Self::from_task(task, desired, options)
    }

    /// The controller on an existing nominal task, with the sliding-mode law of `o` (K_D,
    /// epsilon, smoothing, rho, F-hat) as its inner law.
    pub fn from_task(
        task: PlanarTask,
        desired: Desired,
        o: CascadeOptions,
    ) -> Result<Self, ControllerError> {
        let implicit = o.law.smoothing() == Smoothing::Implicit;
        if implicit && o.period.is_none() {
            return Err(ControlError::ImplicitNeedsPeriod.into());
        }
        let inner = SlidingModeLaw {
            law: o.law,
            rho: o.rho,
            nominal: o.nominal,
            friction: FrictionBound::default(),
        };
        Self::with_inner_law(task, desired, o, Box::new(inner))
    }

    /// The controller on an existing nominal task with any inner law: the servo, image
    /// velocity, torque limits and period of `o` are used, its `law`, `rho` and `nominal`
    /// (the sliding-mode law's) are not.
    pub fn with_inner_law(
        task: PlanarTask,
        desired: Desired,
        o: CascadeOptions,
        inner: Box<dyn InnerLaw>,
    ) -> Result<Self, ControllerError> {
        let lambda = match o.servo.form {
            Form::Cascade { lambda } => lambda,
            Form::Kinematic => return Err(ControlError::WrongForm.into()),
        };
        let servo = IiServo::new(o.servo)?;
        let reference_model = ReferenceModel::new(lambda)?;
        for i in 0..2 {
            if !(o.torque_limit[i] > 0.0) {
                return Err(ControlError::NotPositive {
                    name: "torque_limit",
                    value: o.torque_limit[i],
                }
                .into());
            }
        }
        if let Some(t) = o.period {
            positive("period", t)?;
        }
        if let ImageVelocity::Frames { cutoff } = o.image_velocity {
            positive("image_velocity cutoff", cutoff)?;
        }
        let mut ws = task.workspace();
        let terms = inner.task_terms();
        ws.per_body_terms = terms.per_body;
        ws.dynamics_terms = terms.dynamics;
        let n_inner = inner.n_states();
        let n_inner_signals = inner.signals().len();
        Ok(Self {
            task,
            ws,
            at: None,
            core: VisualCore::new(servo, desired, o.image_velocity, n_inner),
            reference_model,
            inner,
            inner_scratch: vec![0.0; n_inner],
            n_inner_signals,
            torque_limit: o.torque_limit,
            period: o.period,
            hold_at: None,
            clipped_at: ClippedAt::default(),
        })
    }

    /// Whether any joint's torque is limited (the law clips, and anti-windup applies).
    fn limited(&self) -> bool {
        self.torque_limit.iter().any(|l| l.is_finite())
    }

    /// The nominal planar task the controller computes with.
    pub fn task(&self) -> &PlanarTask {
        &self.task
    }

    /// Takes at least `n` RK4 steps (n >= 1) over each discrete update for the controller's own
    /// states (by default the count follows from its rates: steps of at most 0.25 / the
    /// fastest of lambda_f, lambda, the desired trajectory's rate and the filter's cutoff).
    pub fn set_update_substeps(&mut self, n: usize) {
        self.core.min_substeps = n.max(1);
    }

    /// Starts the desired trajectory at the first frame's image point, y^*_c(0) = y_c(0),
    /// instead of r(0): e_c(0) = 0, and (66) brings y^*_c onto the curve at its rate. A remedy
    /// for a large initial image error, which the laws otherwise meet at full gain (true from
    /// the next `reset`).
    pub fn start_desired_at_measurement(&mut self, on: bool) {
        self.core.start_at_measurement = on;
    }

    /// The I&I servo.
    pub fn servo(&self) -> &IiServo {
        &self.core.servo
    }

    /// The robust law (K_D, epsilon, smoothing) of the inner law, if it is the sliding-mode
    /// law.
    pub fn law(&self) -> Option<&RobustLaw> {
        self.inner.robust_law()
    }

    /// lambda of (26).
    pub fn lambda(&self) -> f64 {
        self.reference_model.lambda()
    }

    /// The image-velocity source.
    pub fn image_velocity(&self) -> ImageVelocity {
        self.core.image_velocity
    }

    /// The sampling period of the discrete form, if set.
    pub fn period(&self) -> Option<f64> {
        self.period
    }

    /// The nominal task state at (q, qd), evaluated once per distinct (q, qd).
    fn evaluate(&mut self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Result<(), ControllerError> {
        let key = [q.x, q.y, qd.x, qd.y];
        if self.at != Some(key) {
            self.at = None;
            self.task.evaluate(&mut self.ws, q, qd)?;
            self.at = Some(key);
        }
        Ok(())
    }

    /// y, J and J^-1 at q (the kinematics only, unless the state is current at q already).
    fn evaluate_q(&mut self, q: &Vector2<f64>) -> Result<(), ControllerError> {
        if !matches!(self.at, Some(k) if k[0] == q.x && k[1] == q.y) {
            self.at = None;
            self.task
                .evaluate_kinematics(&mut self.ws, q, &Vector2::zeros())?;
        }
        Ok(())
    }

    /// The image velocity the law uses.
    fn y_c_dot(
        &self,
        x: &VisualState,
        m: &Measurement,
        y_c: &Vector2<f64>,
        discrete: bool,
    ) -> Result<Vector2<f64>, ControllerError> {
        match self.core.image_velocity {
            ImageVelocity::Sensor => m.image_velocity.ok_or(ControllerError::NoImageVelocity),
            ImageVelocity::Model => Ok(camera_estimate(&x.ii.theta_hat) * self.ws.state.yd),
            ImageVelocity::Frames { cutoff } if !discrete => Ok((y_c - x.y_c_filter) * cutoff),
            ImageVelocity::Frames { .. } => Ok(self.core.frames.estimate()),
        }
    }

    /// The outer loop at state `x`, reading `m` and image point `y_c`: (46), (26), (28), with
    /// the nominal task state evaluated at the reading (`self.ws.state`), written to `out` (a
    /// returned `Result<Motion>` was copied twice on its way out, at every evaluation).
    fn motion(
        &mut self,
        x: &VisualState,
        m: &Measurement,
        y_c: &Vector2<f64>,
        discrete: bool,
        out: &mut Motion,
    ) -> Result<(), ControllerError> {
        self.evaluate(&m.q, &m.qd)?;
        let (input, d) = self.core.servo_input(m.t, x, y_c);
        let servo = &self.core.servo;
        let v_r = servo.output(&x.ii, &input);
        let y_c_dot = self.y_c_dot(x, m, y_c, discrete)?;
        let rates = ServoInputRates {
            y_c_dot,
            ystar_c_ddot: d.y_ddot,
        };
        let v_r_dot = servo.output_rate(&x.ii, &input, &rates);
        let st = &self.ws.state;
        let sl = self
            .reference_model
            .sliding(&st.y, &st.yd, &x.y_m, &v_r, &v_r_dot);
        *out = Motion {
            sl,
            v_r,
            y_c_dot,
            ystar_c: d.y,
        };
        Ok(())
    }

    /// The laws at state `x` (the whole state vector), reading `m` and image point `y_c`:
    /// (46), (26), (28), then the inner law's F ((31) with the configured smoothing); in the
    /// `discrete` form, the implicit law over the sampling period (which the constructor
    /// requires with it).
    fn law_at(
        &mut self,
        x: &[f64],
        m: &Measurement,
        y_c: &Vector2<f64>,
        discrete: bool,
    ) -> Result<Command, ControllerError> {
        let v = VisualState::from_slice(x);
        let mut mo = Motion::default();
        self.motion(&v, m, y_c, discrete, &mut mo)?;
        let period = self.period.filter(|_| discrete);
        let st = &self.ws.state;
        let inner_x = &x[VisualState::DIM..];
        let InnerForce { force, rho } = self.inner.force(inner_x, st, &mo.sl, period)?;
        let (tau, saturated) = clip(&st.force_to_torque(&force), &self.torque_limit);
        // Field by field: the law runs several times a step, and a whole new struct is a copy.
        let d = &mut self.core.diag;
        (d.t, d.y, d.y_c, d.ystar_c, d.e_c) = (m.t, st.y, *y_c, mo.ystar_c, y_c - mo.ystar_c);
        (d.v, d.y_c_dot, d.s, d.rho, d.force) = (mo.v_r, mo.y_c_dot, mo.sl.s, rho, force);
        (d.command, d.theta_hat, d.det_j, d.saturated) = (tau, v.ii.theta_hat, st.det_j, saturated);
        (d.watchdog, d.frame_age, d.outliers) = (false, 0.0, 0);
        Ok(Command::Torque(tau))
    }

    /// The discrete law at the reading `m` after the core advanced to it: the inner law's own
    /// states over the gap `dt` ([`InnerLaw::update`]), then the command.
    fn discrete_law(
        &mut self,
        x: &mut [f64],
        m: &Measurement,
        y_c: &Vector2<f64>,
        dt: f64,
    ) -> Result<Command, ControllerError> {
        // Anti-windup: a law's own estimates are held over a period whose command was clipped.
        if !self.inner_scratch.is_empty() && dt > 0.0 && !self.core.saturated_last {
            let v = VisualState::from_slice(x);
            let mut mo = Motion::default();
            self.motion(&v, m, y_c, true, &mut mo)?;
            let inner_x = &mut x[VisualState::DIM..];
            let scratch = &mut self.inner_scratch;
            self.inner
                .update(inner_x, &self.ws.state, &mo.sl, dt, scratch)?;
        }
        self.law_at(x, m, y_c, true)
    }

    /// The watchdog's safe hold at reading `m`: the nominal gravity with a critically damped
    /// joint stiffness about the angles q_h of the engagement, tau = G-hat(q) + diag(M-hat(q))
    /// (w^2 (q_h - q) - 2 w qdot) at w = [`FrameOptions::hold_bandwidth`], clipped at the
    /// torque limits. The diagnostics keep the servo's last values but for the time, the
    /// measured image point and error, the command and the flags.
    fn hold(&mut self, m: &Measurement, y_c: &Vector2<f64>) -> Result<Command, ControllerError> {
        let kinematic_only = !self.ws.dynamics_terms;
        self.ws.dynamics_terms = true;
        self.at = None;
        let w = self.core.guard.options.hold_bandwidth;
        let q_h = self.hold_at.unwrap_or(m.q);
        let r = self.task.evaluate(&mut self.ws, &m.q, &m.qd).map(|st| {
            Vector2::from_fn(|i, _| hold_torque(st.g[i], st.m[(i, i)], q_h[i], m.q[i], m.qd[i], w))
        });
        self.ws.dynamics_terms = !kinematic_only;
        self.at = None;
        let (tau, saturated) = clip(&r?, &self.torque_limit);
        let d = &mut self.core.diag;
        d.t = m.t;
        d.y_c = *y_c;
        d.e_c = y_c - d.ystar_c;
        d.command = tau;
        d.saturated = saturated;
        self.core.saturated_last = false;
        super::controller::finite_command(Command::Torque(tau))
    }

    /// The frame options of the discrete update (latency compensation, gate, watchdog; see
    /// [`super::watchdog`]), from the next `reset`.
    pub fn set_frame_options(&mut self, o: FrameOptions) -> Result<(), ControllerError> {
        o.check()?;
        self.core.guard = FrameGuard::new(o);
        Ok(())
    }

    /// The frame options (see [`CascadeController::set_frame_options`]).
    pub fn frame_options(&self) -> FrameOptions {
        self.core.guard.options
    }

    /// v_r of (46) at state `x`, time `t` and image point `y_c`.
    fn v_r(&self, x: &VisualState, t: f64, y_c: &Vector2<f64>) -> Vector2<f64> {
        let (input, _) = self.core.servo_input(t, x, y_c);
        self.core.servo.output(&x.ii, &input)
    }

    /// The sliding variable s = J qd + lambda y - v_r of (28) at state `x` and reading `m`
    /// (y_m cancels from s). For simulators that integrate in sliding coordinates.
    pub fn sliding_variable(
        &mut self,
        x: &[f64],
        m: &Measurement,
    ) -> Result<Vector2<f64>, ControllerError> {
        let x = &VisualState::from_slice(x);
        let y_c = self.core.take_frame(m)?;
        self.evaluate_q(&m.q)?;
        let v_r = self.v_r(x, m.t, &y_c);
        let st = &self.ws.state;
        Ok(st.j * m.qd + st.y * self.lambda() - v_r)
    }

    /// The joint velocities for which the sliding variable is `s` at state `x`, time `t`,
    /// joint angles `q` and image point `y_c`: qd = J^-1 (s - lambda y + v_r) (the inverse of
    /// [`CascadeController::sliding_variable`]).
    pub fn joint_velocity_for(
        &mut self,
        x: &[f64],
        t: f64,
        q: &Vector2<f64>,
        y_c: &Vector2<f64>,
        s: &Vector2<f64>,
    ) -> Result<Vector2<f64>, ControllerError> {
        let x = &VisualState::from_slice(x);
        self.evaluate_q(q)?;
        let v_r = self.v_r(x, t, y_c);
        let st = &self.ws.state;
        Ok(st.j_inv * (s - st.y * self.lambda() + v_r))
    }

    /// ds/dt = J qdd + dJ/dt qd + lambda J qd - dv_r/dt along a motion with joint accelerations
    /// `qdd` and image velocity `y_c_dot` (the true one, for a simulator's exact change of
    /// coordinates), at state `x` and reading `m`.
    pub fn sliding_rate(
        &mut self,
        x: &[f64],
        m: &Measurement,
        qdd: &Vector2<f64>,
        y_c_dot: &Vector2<f64>,
    ) -> Result<Vector2<f64>, ControllerError> {
        let x = &VisualState::from_slice(x);
        let y_c = self.core.take_frame(m)?;
        self.evaluate(&m.q, &m.qd)?;
        let (input, d) = self.core.servo_input(m.t, x, &y_c);
        let rates = ServoInputRates {
            y_c_dot: *y_c_dot,
            ystar_c_ddot: d.y_ddot,
        };
        let v_r_dot = self.core.servo.output_rate(&x.ii, &input, &rates);
        let st = &self.ws.state;
        Ok(st.j * qdd + st.jdot * m.qd + st.yd * self.lambda() - v_r_dot)
    }
}

impl Controller for CascadeController {
    fn reset(&mut self, m: &Measurement) -> Result<(), ControllerError> {
        let y = self.task.position(&mut self.ws, &m.q)?;
        self.at = None;
        self.clipped_at.m = None;
        self.core.reset(m, &y)?;
        self.inner
            .initial_state(&mut self.core.x[VisualState::DIM..]);
        Ok(())
    }

    fn update(&mut self, m: &Measurement) -> Result<Command, ControllerError> {
        // A discrete update may change what the law reads besides (x, m) (the held frame, the
        // image-velocity estimate): the kept flag is stale after it.
        self.clipped_at.m = None;
        check_gap(self, m)?;
        check_reading(m)?;
        let previous = self.core.previous.map(|p| p.t);
        self.evaluate(&m.q, &m.qd)?;
        let y = self.ws.state.y;
        let a = self.core.advance(m, Some(self.lambda()), &y)?;
        if a.event == FrameEvent::Engaged {
            self.hold_at = Some(m.q);
        }
        if self.core.guard.engaged {
            let c = self.hold(m, &a.y_c);
            self.core.guard_diagnostics(m.t);
            return c;
        }
        // After a resumption the inner law's states start from the re-initialised servo (no
        // gap: the hold is not integrated).
        let dt = match a.event {
            FrameEvent::Resumed => 0.0,
            _ => previous.map_or(0.0, |p| m.t - p),
        };
        // The state leaves the core for the law's borrow and comes back (no allocation).
        let mut x = std::mem::take(&mut self.core.x);
        let c = self.discrete_law(&mut x, m, &a.y_c, dt);
        self.core.x = x;
        self.core.saturated_last = self.core.diag.saturated;
        self.core.guard_diagnostics(m.t);
        super::controller::finite_command(c?)
    }

    fn n_states(&self) -> usize {
        self.core.x.len()
    }

    fn state_names(&self) -> Vec<String> {
        self.core.state_names(self.inner.state_names())
    }

    fn state(&self) -> &[f64] {
        &self.core.x
    }

    fn set_state(&mut self, x: &[f64]) -> Result<(), ControllerError> {
        self.core.set_state(x)
    }

    fn derivatives(
        &mut self,
        x: &[f64],
        m: &Measurement,
        dx: &mut [f64],
    ) -> Result<(), ControllerError> {
        check_state_length("state", self.n_states(), x.len())?;
        check_state_length("derivative", self.n_states(), dx.len())?;
        let y_c = self.core.take_frame(m)?;
        let v = VisualState::from_slice(x);
        let d = self.core.derivatives(m.t, &v, &y_c, Some(self.lambda()));
        dx[..VisualState::DIM].copy_from_slice(&d.to_array());
        if x.len() > VisualState::DIM {
            let mut mo = Motion::default();
            self.motion(&v, m, &y_c, false, &mut mo)?;
            let (xi, dxi) = (&x[VisualState::DIM..], &mut dx[VisualState::DIM..]);
            self.inner.derivatives(xi, &self.ws.state, &mo.sl, dxi)?;
        }
        // Anti-windup: where the command at (x, m) is clipped, theta-hat, y_m and the law's own
        // estimates stand still.
        if self.limited() {
            let saturated = match self.clipped_at.matches(x, m, &y_c) {
                Some(saturated) => saturated,
                None => {
                    self.law_at(x, m, &y_c, false)?;
                    self.core.diag.saturated
                }
            };
            if saturated {
                dx[VisualState::THETA..VisualState::FILTER].fill(0.0);
                dx[VisualState::DIM..].fill(0.0);
            }
        }
        Ok(())
    }

    fn output(&mut self, x: &[f64], m: &Measurement) -> Result<Command, ControllerError> {
        check_state_length("state", self.n_states(), x.len())?;
        let y_c = self.core.take_frame(m)?;
        let command = self.law_at(x, m, &y_c, false)?;
        if self.limited() {
            let saturated = self.core.diag.saturated;
            self.clipped_at.store(x, m, &y_c, saturated);
        }
        Ok(command)
    }

    fn diagnostics(&self) -> &Diagnostics {
        &self.core.diag
    }

    fn signals(&self) -> Vec<SignalInfo> {
        let mut list = diagnostic_signals(true, self.n_params());
        list.extend(self.inner.signals());
        list
    }

    fn signal_values(&self, out: &mut [f64]) -> Result<(), ControllerError> {
        let own = diagnostic_count(true, self.n_params());
        check_signal_count(own + self.n_inner_signals, out.len())?;
        diagnostic_values(&self.core.diag, true, self.n_params(), out);
        self.inner.signal_values(&mut out[own..]);
        Ok(())
    }

    fn own_signals(&self) -> usize {
        self.n_inner_signals
    }

    fn own_signal_truth(&self, plant: &crate::multibody::Model) -> Option<Vec<f64>> {
        self.inner.signal_truth(plant)
    }

    fn n_params(&self) -> usize {
        self.core.servo.n_params()
    }

    fn task(&self) -> &PlanarTask {
        &self.task
    }

    fn unused_states(&self) -> Vec<bool> {
        let mut unused = self.core.unused_states(Some(self.lambda())).to_vec();
        unused.extend(self.inner.unused_states());
        unused
    }

    fn visual_servo(&self) -> Option<&IiServo> {
        Some(&self.core.servo)
    }

    fn sliding_coordinates(&mut self) -> Option<&mut dyn SlidingCoordinates> {
        Some(self)
    }

    fn set_update_substeps(&mut self, n: usize) {
        CascadeController::set_update_substeps(self, n)
    }

    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any + Send> {
        self
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// The cascade's sliding coordinates: s of (28) (see the inherent methods of the same names).
impl SlidingCoordinates for CascadeController {
    fn sliding_variable(
        &mut self,
        x: &[f64],
        m: &Measurement,
    ) -> Result<Vector2<f64>, ControllerError> {
        CascadeController::sliding_variable(self, x, m)
    }

    fn joint_velocity_for(
        &mut self,
        x: &[f64],
        t: f64,
        q: &Vector2<f64>,
        y_c: &Vector2<f64>,
        s: &Vector2<f64>,
    ) -> Result<Vector2<f64>, ControllerError> {
        CascadeController::joint_velocity_for(self, x, t, q, y_c, s)
    }

    fn sliding_rate(
        &mut self,
        x: &[f64],
        m: &Measurement,
        qdd: &Vector2<f64>,
        y_c_dot: &Vector2<f64>,
    ) -> Result<Vector2<f64>, ControllerError> {
        CascadeController::sliding_rate(self, x, m, qdd, y_c_dot)
    }
}

/// The implicit law steps over its declared period: a gap to the previous reading outside
/// [T / 2, 2 T] is refused ([`ControllerError::PeriodMismatch`]; a gap of 0 recomputes).
fn check_gap(c: &CascadeController, m: &Measurement) -> Result<(), ControllerError> {
    let implicit = c
        .law()
        .is_some_and(|l| l.smoothing() == Smoothing::Implicit);
    let (Some(period), true, Some(prev)) = (c.period, implicit, c.core.previous) else {
        return Ok(());
    };
    let gap = m.t - prev.t;
    if gap > 0.0 && !(0.5 * period..=2.0 * period).contains(&gap) {
        return Err(ControllerError::PeriodMismatch {
            t: m.t,
            gap,
            period,
        });
    }
    Ok(())
}
