//! The kinematic law of Section II-A as a controller object for a velocity-controlled robot
//! (the paper's Section VI): v of (24) with the adaptation (13), sent as joint velocity
//! set-points J^-1(q) v through the nominal kinematics, clipped at the velocity limits.

use nalgebra::Vector2;

use super::controller::{
    check_signal_count, check_state_length, Controller, ControllerError, Desired, Diagnostics,
    SignalInfo, VisualCore, VisualState,
};
use super::error::{positive, ControlError};
use super::ii_servo::{Form, IiOptions, IiServo};
use super::image_velocity::ImageVelocity;
use super::measurement::{clip, Command, Measurement};
use super::signals::{diagnostic_count, diagnostic_signals, diagnostic_values};
use super::watchdog::{FrameGuard, FrameOptions};
use crate::task::{PlanarTask, PlanarTaskSpec, TaskWorkspace};
use crate::Model;

/// The parameters of a [`KinematicController`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicOptions {
    /// The I&I servo; its form must be [`Form::Kinematic`].
    pub servo: IiOptions,
    /// Joint velocity limits (rad/s or m/s; the set-points are clipped); infinite for none.
    pub velocity_limit: Vector2<f64>,
    /// The law's Cartesian length unit in metres: v of (24) is in this unit per second (1e-3:
    /// mm/s, so theta-hat is in mm per image unit). It sets the weight of the adaptation.
    pub cartesian_unit: f64,
    /// Map v to joint velocities through J^-1 at the configuration of `reset` instead of the
    /// current one (the constant image Jacobian of classical IBVS).
    pub constant_jacobian: bool,
}

impl KinematicOptions {
    /// Section VI's law: lambda_f = 20, Gamma^{-1} = diag(5e-4, 5e-4), v in mm/s, theta-hat(0)
    /// as given; no velocity limits.
    pub fn paper_section_vi(theta_hat0: nalgebra::Vector4<f64>) -> Self {
        Self {
            servo: IiOptions {
                gamma: nalgebra::Matrix2::new(2e3, 0.0, 0.0, 2e3),
                lambda_f: 20.0,
                form: Form::Kinematic,
                theta_hat0,
                ..IiOptions::paper_section_v()
            },
            velocity_limit: Vector2::repeat(f64::INFINITY),
            cartesian_unit: 1e-3,
            constant_jacobian: false,
        }
    }
}

/// The kinematic I&I controller (see the module docs). Sees only [`Measurement`]s.
#[derive(Debug)]
pub struct KinematicController {
    task: PlanarTask,
    ws: TaskWorkspace,
    core: VisualCore,
    velocity_limit: Vector2<f64>,
    unit: f64,
    constant_jacobian: bool,
    /// J^-1 at the reset configuration (with `constant_jacobian`).
    j_inv_at_reset: Option<nalgebra::Matrix2<f64>>,
}

impl KinematicController {
    /// Builds the nominal planar task from `model` and `spec`, then the controller.
    pub fn new(
        model: &Model,
        spec: &PlanarTaskSpec,
        desired: Desired,
        options: KinematicOptions,
    ) -> Result<Self, ControllerError> {
        Self::from_task(PlanarTask::new(model, spec)?, desired, options)
    }

    /// The controller on an existing nominal task.
    pub fn from_task(
        task: PlanarTask,
        desired: Desired,
        o: KinematicOptions,
    ) -> Result<Self, ControllerError> {
        if o.servo.form != Form::Kinematic {
            return Err(ControlError::WrongForm.into());
        }
        let servo = IiServo::new(o.servo)?;
        for i in 0..2 {
            if !(o.velocity_limit[i] > 0.0) {
                return Err(ControlError::NotPositive {
                    name: "velocity_limit",
                    value: o.velocity_limit[i],
                }
                .into());
            }
        }
        let unit = positive("cartesian_unit", o.cartesian_unit)?;
        let mut ws = task.workspace();
        ws.per_body_terms = false;
        ws.dynamics_terms = false;
        Ok(Self {
            task,
            ws,
            core: VisualCore::new(servo, desired, ImageVelocity::Model, 0),
            velocity_limit: o.velocity_limit,
            unit,
            constant_jacobian: o.constant_jacobian,
            j_inv_at_reset: None,
        })
    }

    /// The nominal planar task.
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

    /// The frame options of the discrete update (latency compensation, gate, watchdog; see
    /// [`super::watchdog`]; the watchdog's hold is zero joint velocity), from the next `reset`.
    pub fn set_frame_options(&mut self, o: FrameOptions) -> Result<(), ControllerError> {
        o.check()?;
        self.core.guard = FrameGuard::new(o);
        Ok(())
    }

    /// The frame options (see [`KinematicController::set_frame_options`]).
    pub fn frame_options(&self) -> FrameOptions {
        self.core.guard.options
    }

    /// The Cartesian unit of v (m).
    pub fn cartesian_unit(&self) -> f64 {
        self.unit
    }

    fn law_at(
        &mut self,
        x: &[f64],
        m: &Measurement,
        y_c: &Vector2<f64>,
    ) -> Result<Command, ControllerError> {
        let x = &VisualState::from_slice(x);
        let (input, d) = self.core.servo_input(m.t, x, y_c);
        let v = self.core.servo.output(&x.ii, &input);
        let st = self.task.evaluate_kinematics(&mut self.ws, &m.q, &m.qd)?;
        let j_inv = self.j_inv_at_reset.unwrap_or(st.j_inv);
        let (qd_cmd, saturated) = clip(&(j_inv * (v * self.unit)), &self.velocity_limit);
        self.core.diag = Diagnostics {
            t: m.t,
            y: st.y,
            y_c: *y_c,
            ystar_c: d.y,
            e_c: y_c - d.y,
            v,
            command: qd_cmd,
            theta_hat: x.ii.theta_hat,
            det_j: st.det_j,
            saturated,
            ..Diagnostics::default()
        };
        Ok(Command::JointVelocity(qd_cmd))
    }
}

impl Controller for KinematicController {
    fn reset(&mut self, m: &Measurement) -> Result<(), ControllerError> {
        let y = self.task.position(&mut self.ws, &m.q)?;
        self.j_inv_at_reset = if self.constant_jacobian {
            Some(
                self.task
                    .evaluate_kinematics(&mut self.ws, &m.q, &m.qd)?
                    .j_inv,
            )
        } else {
            None
        };
        self.core.reset(m, &y)
    }

    fn update(&mut self, m: &Measurement) -> Result<Command, ControllerError> {
        super::controller::check_reading(m)?;
        let y = self.task.position(&mut self.ws, &m.q)?;
        let a = self.core.advance(m, None, &y)?;
        if self.core.guard.engaged {
            // The watchdog's hold of a velocity-controlled robot: zero joint velocity.
            let d = &mut self.core.diag;
            (d.t, d.y_c, d.e_c) = (m.t, a.y_c, a.y_c - d.ystar_c);
            (d.command, d.saturated) = (Vector2::zeros(), false);
            self.core.guard_diagnostics(m.t);
            return Ok(Command::JointVelocity(Vector2::zeros()));
        }
        let x = std::mem::take(&mut self.core.x);
        let c = self.law_at(&x, m, &a.y_c);
        self.core.x = x;
        self.core.guard_diagnostics(m.t);
        super::controller::finite_command(c?)
    }

    fn n_states(&self) -> usize {
        VisualState::DIM
    }

    fn state_names(&self) -> Vec<String> {
        self.core.state_names(Vec::new())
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
        check_state_length("state", VisualState::DIM, x.len())?;
        check_state_length("derivative", VisualState::DIM, dx.len())?;
        let y_c = self.core.take_frame(m)?;
        let d = self
            .core
            .derivatives(m.t, &VisualState::from_slice(x), &y_c, None);
        dx.copy_from_slice(&d.to_array());
        Ok(())
    }

    fn output(&mut self, x: &[f64], m: &Measurement) -> Result<Command, ControllerError> {
        check_state_length("state", VisualState::DIM, x.len())?;
        let y_c = self.core.take_frame(m)?;
        self.law_at(x, m, &y_c)
    }

    fn diagnostics(&self) -> &Diagnostics {
        &self.core.diag
    }

    fn signals(&self) -> Vec<SignalInfo> {
        diagnostic_signals(false, self.n_params())
    }

    fn signal_values(&self, out: &mut [f64]) -> Result<(), ControllerError> {
        check_signal_count(diagnostic_count(false, self.n_params()), out.len())?;
        diagnostic_values(&self.core.diag, false, self.n_params(), out);
        Ok(())
    }

    fn n_params(&self) -> usize {
        self.core.servo.n_params()
    }

    fn task(&self) -> &PlanarTask {
        &self.task
    }

    fn unused_states(&self) -> Vec<bool> {
        self.core.unused_states(None).to_vec()
    }

    fn visual_servo(&self) -> Option<&IiServo> {
        Some(&self.core.servo)
    }

    fn set_update_substeps(&mut self, n: usize) {
        KinematicController::set_update_substeps(self, n)
    }

    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any + Send> {
        self
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
