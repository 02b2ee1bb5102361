//! The closed loop of a scenario as a composition of three parts, each behind its interface:
//! the plant ([`super::plant::Plant`]: the plant URDF's forward dynamics on the two active
//! joints, a velocity-controlled robot, or a user's own), the camera sensor
//! ([`super::sensor::CameraSensor`]: the true camera (1) looking at the plant's end effector and
//! its chain of stages, and optionally a perfect image-velocity sensor) and a controller object
//! of [`crate::control`] that sees only [`Measurement`]s.
//!
//! State layout ([`ClosedLoop::dim`] numbers): `q` (2), `qd` (2), then the controller's
//! state vector of the length it declares ([`crate::control::Controller::n_states`]). An
//! integrator may hold the state in a longer array (a fixed capacity): the numbers after
//! [`ClosedLoop::dim`] are padding, never read, with zero derivatives.

use nalgebra::Vector2;

pub use super::loop_error::LoopError;
use super::plant::BoxedPlant;
pub use super::plant::{EndStop, UrdfPlant};
pub use super::sensor::CameraSensor;
use crate::control::{
    BoxedController, CascadeController, Command, Ellipse, Measurement, PaperReference,
    ReferenceSignal, SlidingCoordinates,
};
use crate::task::PlanarTask;

const Q: usize = 0;
const QD: usize = 2;
/// Where the controller's state starts in the loop's state.
pub const CONTROLLER: usize = 4;

/// The plant's part of the loop's state with names: the joint angles and velocities (the
/// sliding variable s in place of qd in sliding coordinates). The controller's part follows
/// at [`CONTROLLER`]; only this module knows the layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopState {
    pub q: Vector2<f64>,
    pub qd: Vector2<f64>,
}

impl LoopState {
    /// The plant's part of the loop state `x`.
    pub fn from_slice(x: &[f64]) -> Self {
        Self {
            q: get(x, Q),
            qd: get(x, QD),
        }
    }

    /// Writes q and qd into the loop state `x` (the controller's part is left as it is).
    pub fn write_to(&self, x: &mut [f64]) {
        put(x, Q, &self.q);
        put(x, QD, &self.qd);
    }
}

/// The reference signal r(t) of a scenario.
#[derive(Clone, Debug)]
pub enum Reference {
    Paper(PaperReference),
    Ellipse(Ellipse),
}

impl ReferenceSignal for Reference {
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        match self {
            Reference::Paper(r) => r.eval(t),
            Reference::Ellipse(r) => r.eval(t),
        }
    }
}

type ReferenceSample = (Vector2<f64>, Vector2<f64>, Vector2<f64>);

/// A [`Reference`] that keeps its last evaluation: the integrator's Jacobian evaluates the loop
/// about 20 times at one `t`, and r(t) of (67)-(68) is four sines and cosines each time.
#[derive(Clone, Debug)]
pub struct CachedReference {
    pub reference: Reference,
    last: std::cell::Cell<Option<(f64, ReferenceSample)>>,
}

impl CachedReference {
    pub fn new(reference: Reference) -> Self {
        Self {
            reference,
            last: std::cell::Cell::new(None),
        }
    }
}

impl ReferenceSignal for CachedReference {
    fn eval(&self, t: f64) -> ReferenceSample {
        if let Some((tc, v)) = self.last.get() {
            if tc == t {
                return v;
            }
        }
        let v = self.reference.eval(t);
        self.last.set(Some((t, v)));
        v
    }
}

/// Every signal at one instant (what the records and the summary are made of): the truth of
/// the simulated world beside what the controller measured and computed.
#[derive(Clone, Copy, Debug, Default)]
pub struct Signals {
    /// The plant's end effector in the task plane.
    pub y: Vector2<f64>,
    /// Its true image.
    pub y_c: Vector2<f64>,
    pub ystar_c: Vector2<f64>,
    /// The true image error y_c - y*_c.
    pub e_c: Vector2<f64>,
    /// The image error the controller measured (its last frame against y*_c).
    pub e_c_measured: Vector2<f64>,
    pub s: Vector2<f64>,
    pub rho: f64,
    /// Cartesian force F (cascade) applied through tau = J^T F.
    pub force: Vector2<f64>,
    /// Joint torques actually applied (after saturation).
    pub tau: Vector2<f64>,
    /// v_r (cascade) or v (kinematic).
    pub v: Vector2<f64>,
    pub theta: nalgebra::SVector<f64, 6>,
    pub q: Vector2<f64>,
    pub qd: Vector2<f64>,
    pub det_j: f64,
    /// Whether the command was clipped at a limit.
    pub saturated: bool,
}

/// Which URDF files the models came from (absolute paths, or `built-in:NAME`) and their
/// FNV-1a 64 fingerprints: the run's record of what it simulated.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ModelFiles {
    pub urdf: String,
    pub urdf_fnv1a64: String,
    pub plant_urdf: Option<String>,
    pub plant_urdf_fnv1a64: Option<String>,
}

/// The assembled closed loop of a scenario.
pub struct ClosedLoop {
    /// The plant, any behind its trait (the scenario's [`UrdfPlant`], or a user's).
    pub plant: BoxedPlant,
    pub sensor: CameraSensor,
    /// The controller, any kind behind its contract (made by `build`'s one factory).
    pub controller: BoxedController,
    /// Where the models came from.
    pub files: ModelFiles,
    /// What the build noticed and a user should know (the URDFs' warnings, a start near a
    /// singularity).
    pub warnings: Vec<String>,
    /// The last measurement handed to the controller.
    last_measurement: Option<Measurement>,
    /// Whether the last command was clipped at a limit.
    last_saturated: bool,
    /// Whether any command since [`ClosedLoop::take_saturated_since`] was last called was:
    /// the test that leaves sliding coordinates sees every evaluation, so the count must too.
    saturated_since: bool,
    /// The joint-coordinate state of an evaluation in sliding coordinates (sized once).
    scratch: Vec<f64>,
}

impl ClosedLoop {
    /// The loop of a plant (any [`super::plant::Plant`]), a camera sensor and a controller.
    pub fn from_parts(
        plant: impl super::plant::Plant + 'static,
        sensor: CameraSensor,
        controller: BoxedController,
    ) -> Self {
        ClosedLoop {
            plant: Box::new(plant),
            sensor,
            controller,
            files: ModelFiles::default(),
            warnings: Vec::new(),
            last_measurement: None,
            last_saturated: false,
            saturated_since: false,
            scratch: Vec::new(),
        }
    }

    /// The number of states of the loop: q, qd and the controller's declared states.
    pub fn dim(&self) -> usize {
        CONTROLLER + self.controller.n_states()
    }

    /// The controller's part of the loop state `x` (padding after it excluded).
    fn controller_part<'a>(&self, x: &'a [f64]) -> &'a [f64] {
        &x[CONTROLLER..self.dim()]
    }

    /// Whether a command evaluated since the last call saturated (and clears it).
    pub fn take_saturated_since(&mut self) -> bool {
        std::mem::take(&mut self.saturated_since)
    }

    /// Whether the controller is the cascade (torques) rather than the kinematic law (for the
    /// summary's cascade-only figures).
    pub fn is_cascade(&self) -> bool {
        self.controller.as_any().is::<CascadeController>()
    }

    /// The sensors' reading at (t, x) in continuous time: encoders, and a frame of the true
    /// camera on the plant's end effector captured now (a perfect camera) or the newest frame
    /// the sensor's chain has delivered (with a frame clock: held between the driver's stops at
    /// its events), and the perfect image-velocity sensor if the scenario uses it.
    pub fn measure(&mut self, t: f64, x: &[f64]) -> Result<Measurement, LoopError> {
        let m = self.live_measure(t, x)?;
        if self.sensor.is_live() {
            return Ok(m);
        }
        Ok(Measurement {
            frame: self.sensor.held(),
            ..m
        })
    }

    /// The reading at (t, x) with a frame of the true image captured now, whatever the sensor's
    /// stages (the first reading, on which the controller is reset).
    pub fn live_measure(&mut self, t: f64, x: &[f64]) -> Result<Measurement, LoopError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        let (q, qd) = (get(x, Q), get(x, QD));
        self.sensor.live(self.plant.as_mut(), t, &q, &qd)
    }

    /// A driver's stop at (t, x): the frames due by `t` are captured and sent down the sensor's
    /// chain, those available by `t` delivered; returns the reading (with the frame delivered
    /// since the last stop, if any) and how many frames were lost on the way.
    pub fn sample(&mut self, t: f64, x: &[f64]) -> Result<(Measurement, usize), LoopError> {
        let live = self.live_measure(t, x)?;
        let y_c = live.frame.map(|f| f.y_c).unwrap_or_default();
        let lost = self.sensor.capture(t, || Ok(y_c))?;
        self.sensor.deliver(t);
        let frame = self.sensor.take_frame();
        Ok((Measurement { frame, ..live }, lost))
    }

    /// The true image point at `x`.
    pub fn true_image(&mut self, x: &[f64]) -> Result<Vector2<f64>, LoopError> {
        Ok(self.sensor.true_image(self.plant.as_mut(), &get(x, Q))?.1)
    }

    /// dx/dt at `(t, x)` in continuous time: the controller sees the live measurement.
    /// `x` and `dx` hold at least [`ClosedLoop::dim`] numbers; the padding after them gets
    /// zero derivatives.
    pub fn derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), LoopError> {
        let m = self.measure(t, x)?;
        let n = self.dim();
        let c = &x[CONTROLLER..n];
        let ctrl = &mut self.controller;
        let command = ctrl.output(c, &m)?;
        ctrl.derivatives(c, &m, &mut dx[CONTROLLER..n])?;
        let saturated = ctrl.diagnostics().saturated;
        self.last_saturated = self.plant.derivatives(x, &command, dx)? || saturated;
        self.saturated_since |= self.last_saturated;
        dx[n..].fill(0.0);
        self.last_measurement = Some(m);
        Ok(())
    }

    /// Whether continuous runs can integrate in sliding coordinates (the controller offers
    /// them, as the cascade does; see [`ClosedLoop::to_sliding`]).
    pub fn uses_sliding_coordinates(&mut self) -> bool {
        self.controller.sliding_coordinates().is_some()
    }

    /// The controller's sliding coordinates; an error (not a panic) for a controller without.
    fn sliding(&mut self) -> Result<&mut dyn SlidingCoordinates, LoopError> {
        self.controller
            .sliding_coordinates()
            .ok_or(LoopError::NoSlidingCoordinates)
    }

    /// The cascade's integration coordinates: the state with the joint velocities replaced by
    /// the controller's sliding variable s = J qd + lambda y - v_r of (28).
    ///
    /// Why: inside the boundary layer the law (69) makes s an almost algebraic variable, about
    /// epsilon F / rho (1e-7 here against joint velocities of order 1), and the torque is rho /
    /// epsilon times it. A tolerance on qd cannot see an error in s that is the whole torque; a
    /// tolerance on s can, and the error of the slow motion stays measured by q and the filters.
    /// `z` (as long as `x`) receives the state in sliding coordinates.
    pub fn to_sliding(&mut self, t: f64, x: &[f64], z: &mut [f64]) -> Result<(), LoopError> {
        let m = self.measure(t, x)?;
        let n = self.dim();
        let s = self.sliding()?.sliding_variable(&x[CONTROLLER..n], &m)?;
        z.copy_from_slice(x);
        put(z, QD, &s);
        Ok(())
    }

    /// The state from sliding coordinates: qd = J^-1 (s - lambda y + v_r), into `x` (as long
    /// as `z`).
    pub fn from_sliding(&mut self, t: f64, z: &[f64], x: &mut [f64]) -> Result<(), LoopError> {
        if !z.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        let q = get(z, Q);
        let y_c = self.true_image(z)?;
        let n = self.dim();
        let qd = self
            .sliding()?
            .joint_velocity_for(&z[CONTROLLER..n], t, &q, &y_c, &get(z, QD))?;
        x.copy_from_slice(z);
        put(x, QD, &qd);
        Ok(())
    }

    /// dz/dt in sliding coordinates: that of the state, with ds/dt = J qdd + dJ/dt qd +
    /// lambda dy/dt - dv_r/dt (dv_r/dt along the true image motion) in place of qdd. With
    /// `leave_on_saturation`, a command clipped at a limit fails with
    /// [`LoopError::SaturatedInSlidingCoordinates`].
    pub fn sliding_derivatives(
        &mut self,
        t: f64,
        z: &[f64],
        dz: &mut [f64],
        leave_on_saturation: bool,
    ) -> Result<(), LoopError> {
        // The scratch leaves the loop for the borrow and comes back (sized at the first call).
        let mut x = std::mem::take(&mut self.scratch);
        x.resize(z.len(), 0.0);
        let r = self.sliding_derivatives_at(t, z, &mut x, dz, leave_on_saturation);
        self.scratch = x;
        r
    }

    /// [`ClosedLoop::sliding_derivatives`] with `x` the joint-coordinate state's room.
    fn sliding_derivatives_at(
        &mut self,
        t: f64,
        z: &[f64],
        x: &mut [f64],
        dz: &mut [f64],
        leave_on_saturation: bool,
    ) -> Result<(), LoopError> {
        self.from_sliding(t, z, x)?;
        self.derivatives(t, x, dz)?;
        if leave_on_saturation && self.last_saturated {
            return Err(LoopError::SaturatedInSlidingCoordinates);
        }
        let m = self.last_measurement.ok_or(LoopError::NonFinite)?;
        let (_, yd) = self.plant.end_effector(&m.q, &m.qd)?;
        let y_c_dot = self.sensor.camera.project_velocity(&yd);
        let n = self.dim();
        let qdd = get(dz, QD);
        let s_dot = self
            .sliding()?
            .sliding_rate(&x[CONTROLLER..n], &m, &qdd, &y_c_dot)?;
        put(dz, QD, &s_dot);
        Ok(())
    }

    /// Signals at `(t, x)` in continuous time (live measurement; evaluates the controller's
    /// output there).
    pub fn signals(&mut self, t: f64, x: &[f64]) -> Result<Signals, LoopError> {
        let m = self.measure(t, x)?;
        let c = self.controller_part(x);
        let command = self.controller.output(c, &m)?;
        let (_, saturated) = self.plant.applied(&command, &m.qd);
        self.record_signals(x, &command, saturated)
    }

    /// Signals at `x` after the controller's last output or update produced `command`: the
    /// truth of the plant beside the controller's diagnostics.
    pub fn record_signals(
        &mut self,
        x: &[f64],
        command: &Command,
        plant_saturated: bool,
    ) -> Result<Signals, LoopError> {
        let (q, qd) = (get(x, Q), get(x, QD));
        let (y, _) = self.plant.end_effector(&self.sensor.seen_joints(&q), &qd)?;
        let y_c = self.sensor.camera.project(&y);
        let d = *self.controller.diagnostics();
        let (tau, qd_shown) = match self.plant.applied(command, &qd).0 {
            Command::Torque(t) => (t, qd),
            Command::JointVelocity(v) => (Vector2::zeros(), v),
        };
        Ok(Signals {
            y,
            y_c,
            ystar_c: d.ystar_c,
            e_c: y_c - d.ystar_c,
            e_c_measured: d.e_c,
            s: d.s,
            rho: d.rho,
            force: d.force,
            tau,
            v: d.v,
            theta: d.theta_hat,
            q,
            qd: qd_shown,
            det_j: d.det_j,
            saturated: d.saturated || plant_saturated,
        })
    }

    /// The number of adapted parameters (4, or 6 with bias columns).
    pub fn n_params(&self) -> usize {
        self.controller.n_params()
    }

    /// The controller's nominal planar task.
    pub fn nominal_task(&self) -> &PlanarTask {
        self.controller.task()
    }

    /// theta^* for this camera (vec(-K_p^-1), extended by the bias ideal with bias columns):
    /// the truth, for the summary (the controller never sees it).
    pub fn theta_star(&self) -> Vec<f64> {
        let cam = &self.sensor.camera;
        let p = self
            .controller
            .visual_servo()
            .map(|servo| servo.ideal_parameters(&cam.kp(), &cam.yc0()));
        match p {
            Some(Ok(p)) => p.as_slice()[..self.n_params()].to_vec(),
            _ => cam.theta_star().as_slice().to_vec(),
        }
    }
}

#[inline]
fn get(x: &[f64], i: usize) -> Vector2<f64> {
    Vector2::new(x[i], x[i + 1])
}

#[inline]
fn put(x: &mut [f64], i: usize, v: &Vector2<f64>) {
    x[i] = v.x;
    x[i + 1] = v.y;
}
