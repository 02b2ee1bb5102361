//! A joint-velocity law on a torque-driven robot: the set-points of a [`KinematicController`]
//! tracked by a PD velocity loop with the nominal gravity, tau = K_v (qdot_cmd - qdot) +
//! G-hat(q), K_v = bandwidth * diag(M-hat(q(0))). It ignores the rest of the dynamics (inertia
//! coupling, Coriolis): the kinematic-only and IBVS baselines a cascade is measured against.
//! With [`VelocityLoop::with_torque_limit`] the loop clips its torques at the limits (reported
//! as saturation), so that no command beyond them reaches the plant (issue 35, item 5); the
//! inner law's adaptation is not frozen by this clip (it is by its own velocity limit).

use nalgebra::{Matrix2, Vector2};

use super::controller::{check_signal_count, Controller, ControllerError, Diagnostics, SignalInfo};
use super::error::{positive, ControlError};
use super::kinematic::KinematicController;
use super::measurement::{clip, Command, Measurement};
use super::signals::{diagnostic_count, diagnostic_signals, diagnostic_values};
use super::watchdog::FrameOptions;
use crate::task::TaskWorkspace;

/// A [`KinematicController`] behind a PD joint-velocity loop (see the module docs).
#[derive(Debug)]
pub struct VelocityLoop {
    inner: KinematicController,
    ws: TaskWorkspace,
    bandwidth: f64,
    /// K_v, set by `reset` from M-hat at the first reading.
    kv: Option<Matrix2<f64>>,
    /// |tau_i| at most this (infinite: no limit).
    torque_limit: Vector2<f64>,
    diag: Diagnostics,
}

impl VelocityLoop {
    /// The loop around `inner` with the given bandwidth (rad/s, > 0).
    pub fn new(inner: KinematicController, bandwidth: f64) -> Result<Self, ControlError> {
        let bandwidth = positive("velocity_bandwidth", bandwidth)?;
        let mut ws = inner.task().workspace();
        ws.per_body_terms = false;
        Ok(Self {
            inner,
            ws,
            bandwidth,
            kv: None,
            torque_limit: Vector2::repeat(f64::INFINITY),
            diag: Diagnostics::default(),
        })
    }

    /// The loop with its torques clipped at `limit` (N m per joint, each > 0; infinite for
    /// none), as the cascade clips its own.
    pub fn with_torque_limit(mut self, limit: Vector2<f64>) -> Result<Self, ControlError> {
        if let Some(&value) = limit.iter().find(|l| !(**l > 0.0)) {
            return Err(ControlError::NotPositive {
                name: "torque_limit",
                value,
            });
        }
        self.torque_limit = limit;
        Ok(self)
    }

    /// The torque limits of [`VelocityLoop::with_torque_limit`].
    pub fn torque_limit(&self) -> Vector2<f64> {
        self.torque_limit
    }

    /// The velocity law inside the loop.
    pub fn inner(&self) -> &KinematicController {
        &self.inner
    }

    /// The nominal planar task both the inner law and the loop's G-hat and M-hat come from.
    pub fn task(&self) -> &crate::task::PlanarTask {
        self.inner.task()
    }

    /// The bandwidth of the loop (rad/s).
    pub fn bandwidth(&self) -> f64 {
        self.bandwidth
    }

    /// See [`KinematicController::set_update_substeps`].
    pub fn set_update_substeps(&mut self, n: usize) {
        self.inner.set_update_substeps(n);
    }

    /// The inner law's frame options ([`KinematicController::set_frame_options`]): the
    /// watchdog's hold is its zero joint velocity, which the loop tracks.
    pub fn set_frame_options(&mut self, o: FrameOptions) -> Result<(), ControllerError> {
        self.inner.set_frame_options(o)
    }

    /// The inner law's frame options.
    pub fn frame_options(&self) -> FrameOptions {
        self.inner.frame_options()
    }

    /// The torques that track the inner law's joint-velocity command at reading `m`.
    fn torques(&mut self, command: Command, m: &Measurement) -> Result<Command, ControllerError> {
        let kv = self.kv.ok_or(ControllerError::NotReset)?;
        let qd_cmd = command.value();
        let st = self.inner.task().evaluate(&mut self.ws, &m.q, &m.qd)?;
        let (tau, clipped) = clip(&(kv * (qd_cmd - m.qd) + st.g), &self.torque_limit);
        let inner = self.inner.diagnostics();
        self.diag = Diagnostics {
            command: tau,
            saturated: inner.saturated || clipped,
            ..*inner
        };
        Ok(Command::Torque(tau))
    }
}

impl Controller for VelocityLoop {
    fn reset(&mut self, m: &Measurement) -> Result<(), ControllerError> {
        self.inner.reset(m)?;
        let st = self
            .inner
            .task()
            .evaluate(&mut self.ws, &m.q, &Vector2::zeros())?;
        let d = Vector2::new(st.m[(0, 0)], st.m[(1, 1)]) * self.bandwidth;
        self.kv = Some(Matrix2::from_diagonal(&d));
        Ok(())
    }

    fn update(&mut self, m: &Measurement) -> Result<Command, ControllerError> {
        let c = self.inner.update(m)?;
        super::controller::finite_command(self.torques(c, m)?)
    }

    fn n_states(&self) -> usize {
        self.inner.n_states()
    }

    fn state_names(&self) -> Vec<String> {
        self.inner.state_names()
    }

    fn state(&self) -> &[f64] {
        self.inner.state()
    }

    fn set_state(&mut self, x: &[f64]) -> Result<(), ControllerError> {
        self.inner.set_state(x)
    }

    fn derivatives(
        &mut self,
        x: &[f64],
        m: &Measurement,
        dx: &mut [f64],
    ) -> Result<(), ControllerError> {
        self.inner.derivatives(x, m, dx)
    }

    fn output(&mut self, x: &[f64], m: &Measurement) -> Result<Command, ControllerError> {
        let c = self.inner.output(x, m)?;
        self.torques(c, m)
    }

    fn diagnostics(&self) -> &Diagnostics {
        &self.diag
    }

    /// The kinematic law's signals, with the loop's torques as the command.
    fn signals(&self) -> Vec<SignalInfo> {
        diagnostic_signals(false, self.n_params())
    }

    fn signal_values(&self, out: &mut [f64]) -> Result<(), ControllerError> {
        check_signal_count(diagnostic_count(false, self.n_params()), out.len())?;
        diagnostic_values(&self.diag, false, self.n_params(), out);
        Ok(())
    }

    fn n_params(&self) -> usize {
        self.inner.n_params()
    }

    fn task(&self) -> &crate::task::PlanarTask {
        self.inner.task()
    }

    fn unused_states(&self) -> Vec<bool> {
        self.inner.unused_states()
    }

    fn visual_servo(&self) -> Option<&super::IiServo> {
        self.inner.visual_servo()
    }

    fn set_update_substeps(&mut self, n: usize) {
        self.inner.set_update_substeps(n)
    }

    fn into_any(self: Box<Self>) -> Box<dyn std::any::Any + Send> {
        self
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
