//! The paper's Section VI experiment in simulation: a velocity-controlled arm under the kinematic
//! I&I law of Section II-A, as the Zebra Zero was run.
//!
//! Three rates, each a zero-order hold of the one above it:
//! - the camera grabs a frame every `1 / frame_rate` s; the centroid of the marker (the white
//!   disc) in that frame, with optional Gaussian noise and quantized to `quantization` px,
//!   reaches the controller `latency_frames` frames later (frames whose centroid falls outside
//!   the image are lost);
//! - the visual law (24) with the adaptation (13) runs every `visual_period` s on the newest
//!   frame it has; its Cartesian command v goes through the nominal model's inverse Jacobian
//!   (at the encoder angles) to joint velocity commands, clipped at the URDF velocity limits;
//!   between ticks the controller's own states ((66), (4), (11), (13)) are integrated with the
//!   measurement held (RK4, `controller_substeps` steps per tick);
//! - a proportional joint-velocity loop, every `servo_period` s (the HCTL-1100's mode),
//!   tau = K_v (qd_cmd - qd) (+ the nominal model's gravity if `gravity_compensation`),
//!   clipped at the URDF effort limits, drives the plant (the plant URDF's dynamics with a
//!   reflected rotor inertia on each active joint), integrated by RK4 with `plant_substeps`
//!   steps per servo period.
//!
//! Backlash is a dead band of width `backlash` (rad) between the motor side (what the velocity
//! loop and the encoders see, and where the dynamics are evaluated) and the link side (what the
//! camera sees): the link angle is the play operator of the motor angle, so at every reversal of
//! a joint's motion the link stands still until the motor has crossed the band.

use std::sync::atomic::Ordering;
use std::time::Instant;

use nalgebra::{Matrix2, Vector2};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::closed_loop::ClosedLoop;
use super::integrate::Stats;
use super::run::{columns, summarize, RunControl, SimOutcome, SingularAt, Status};
use super::scenario::{invalid, non_negative, positive, Scenario, ScenarioError, ServoForm};
use crate::control::{IiState, Measurement};
use crate::records::Records;
use crate::task::TaskError;

/// A pinhole camera whose image plane is parallel to the task plane (`[camera.pinhole]`), an
/// alternative to giving K_p directly. With d the distance from the optical centre to the task
/// plane, f the focal length, (p_u, p_v) the pixel pitch and phi the camera's rotation about its
/// optical axis, K_p = diag(f/(d p_u), f/(d p_v)) [cos phi, sin phi; -sin phi, cos phi] and
/// y_c0 = c - K_p y_a, with c the principal point (px) and y_a the point of the task plane on the
/// optical axis. Image rows are counted upwards (v = height - 1 - row), so that K_p is a rotation
/// and scaling (det > 0); with rows counted downwards K_p holds a reflection and condition (15)
/// fails for every positive diagonal Gamma.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinholeSection {
    /// f (m).
    pub focal_length: f64,
    /// (p_u, p_v) (m per pixel).
    pub pixel_pitch: [f64; 2],
    /// d (m), optical centre to task plane.
    pub distance: f64,
    /// phi (rad) about the optical axis.
    #[serde(default)]
    pub rotation: f64,
    /// c (px).
    pub principal_point: [f64; 2],
    /// y_a (m, task-plane coordinates).
    #[serde(default)]
    pub axis_point: [f64; 2],
    /// Image size (px); frames whose centroid falls outside are lost.
    #[serde(default = "default_resolution")]
    pub resolution: [f64; 2],
}

fn default_resolution() -> [f64; 2] {
    [640.0, 480.0]
}

impl PinholeSection {
    /// K_p and y_c0 of this camera.
    pub fn kp_and_bias(&self) -> (Matrix2<f64>, Vector2<f64>) {
        let (s, c) = self.rotation.sin_cos();
        let ku = self.focal_length / (self.distance * self.pixel_pitch[0]);
        let kv = self.focal_length / (self.distance * self.pixel_pitch[1]);
        let kp = Matrix2::new(ku * c, ku * s, -kv * s, kv * c);
        let yc0 = Vector2::from(self.principal_point) - kp * Vector2::from(self.axis_point);
        (kp, yc0)
    }

    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        for (key, x) in [
            ("camera.pinhole.focal_length", self.focal_length),
            ("camera.pinhole.pixel_pitch[0]", self.pixel_pitch[0]),
            ("camera.pinhole.pixel_pitch[1]", self.pixel_pitch[1]),
            ("camera.pinhole.distance", self.distance),
            ("camera.pinhole.resolution[0]", self.resolution[0]),
            ("camera.pinhole.resolution[1]", self.resolution[1]),
        ] {
            positive(key, x)?;
        }
        for (key, xs) in [
            ("camera.pinhole.rotation", &[self.rotation][..]),
            ("camera.pinhole.principal_point", &self.principal_point[..]),
            ("camera.pinhole.axis_point", &self.axis_point[..]),
        ] {
            if !xs.iter().all(|x| x.is_finite()) {
                return Err(invalid(key, "must be finite"));
            }
        }
        Ok(())
    }
}

/// The Section VI set-up (`[experiment]`): a velocity-controlled robot under the kinematic law,
/// with a camera of finite frame rate, latency and resolution. See the module docs.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSection {
    /// Period of the visual law (s); the paper's 35 ms.
    #[serde(default = "default_visual_period")]
    pub visual_period: f64,
    /// RK4 steps per visual period for the controller's own states.
    #[serde(default = "default_controller_substeps")]
    pub controller_substeps: usize,
    /// Period of the joint-velocity loop (s); the paper's 0.52 ms.
    #[serde(default = "default_servo_period")]
    pub servo_period: f64,
    /// RK4 steps of the plant per servo period.
    #[serde(default = "one_usize")]
    pub plant_substeps: usize,
    /// K_v of the proportional velocity loop, per active joint (N m s/rad).
    pub velocity_gain: [f64; 2],
    /// Motor inertia reflected to each active joint (kg m^2), added to the plant's M.
    #[serde(default)]
    pub rotor_inertia: [f64; 2],
    /// Add the nominal model's gravity torque to the velocity loop's output.
    #[serde(default)]
    pub gravity_compensation: bool,
    /// Backlash dead band of each active joint (rad, full width).
    #[serde(default)]
    pub backlash: [f64; 2],
    /// Camera frames per second.
    #[serde(default = "default_frame_rate")]
    pub frame_rate: f64,
    /// Frames between capture and delivery to the controller.
    #[serde(default = "one_usize")]
    pub latency_frames: usize,
    /// Resolution of the centroid (px); 0 = exact.
    #[serde(default = "default_quantization")]
    pub quantization: f64,
    /// Standard deviation of Gaussian noise on the centroid (px), before quantization.
    #[serde(default)]
    pub noise_std: f64,
    /// Seed of the noise.
    #[serde(default)]
    pub seed: u64,
    /// The controller's Cartesian length unit in metres (1e-3: v in mm/s, theta in mm/px).
    /// The gains Gamma act on v in this unit, so it sets the weight of the adaptation terms.
    #[serde(default = "default_cartesian_unit")]
    pub cartesian_unit: f64,
}

fn default_cartesian_unit() -> f64 {
    1e-3
}

fn default_visual_period() -> f64 {
    0.035
}
fn default_controller_substeps() -> usize {
    5
}
fn default_servo_period() -> f64 {
    0.52e-3
}
fn one_usize() -> usize {
    1
}
fn default_frame_rate() -> f64 {
    30.0
}
fn default_quantization() -> f64 {
    1.0
}

impl ExperimentSection {
    /// Range checks, each naming its key; the servo must be the kinematic law.
    pub(crate) fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        positive("experiment.visual_period", self.visual_period)?;
        positive("experiment.servo_period", self.servo_period)?;
        positive("experiment.frame_rate", self.frame_rate)?;
        if self.servo_period > self.visual_period {
            return Err(invalid(
                "experiment.servo_period",
                format!(
                    "{} s is longer than experiment.visual_period = {} s",
                    self.servo_period, self.visual_period
                ),
            ));
        }
        if self.controller_substeps == 0 {
            return Err(invalid("experiment.controller_substeps", "must be >= 1"));
        }
        if self.plant_substeps == 0 {
            return Err(invalid("experiment.plant_substeps", "must be >= 1"));
        }
        for i in 0..2 {
            positive(
                &format!("experiment.velocity_gain[{i}]"),
                self.velocity_gain[i],
            )?;
            non_negative(
                &format!("experiment.rotor_inertia[{i}]"),
                self.rotor_inertia[i],
            )?;
            non_negative(&format!("experiment.backlash[{i}]"), self.backlash[i])?;
        }
        non_negative("experiment.quantization", self.quantization)?;
        non_negative("experiment.noise_std", self.noise_std)?;
        positive("experiment.cartesian_unit", self.cartesian_unit)?;
        if s.servo.form != ServoForm::Kinematic {
            return Err(invalid(
                "servo.form",
                "an [experiment] runs the velocity-controlled robot of Section VI: set servo.form = \"kinematic\"",
            ));
        }
        Ok(())
    }
}

/// The columns of `simulate`'s records followed by the experiment's own: the joint velocity
/// commands, the motor-side angles and the measurement the controller last received.
pub fn experiment_columns(n_params: usize) -> Vec<String> {
    let mut c = columns(n_params);
    for extra in ["qdcmd1", "qdcmd2", "qm1", "qm2", "ycm1", "ycm2"] {
        c.push(extra.to_string());
    }
    c
}

/// One captured frame on its way to the controller.
#[derive(Clone, Copy)]
struct Frame {
    available_at: f64,
    y_c: Vector2<f64>,
}

/// The play operator: the link angle moves only when the motor angle leaves the band around it.
fn play(link: f64, motor: f64, width: f64) -> f64 {
    link.clamp(motor - 0.5 * width, motor + 0.5 * width)
}

fn gaussian(rng: &mut rand::rngs::SmallRng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The controller's state between ticks: y^*_c of (66) and the I&I state.
#[derive(Clone, Copy)]
struct Controller {
    ystar: Vector2<f64>,
    ii: IiState,
}

impl Controller {
    fn to_array(self) -> [f64; 12] {
        let mut x = [0.0; 12];
        x[0] = self.ystar.x;
        x[1] = self.ystar.y;
        x[2..12].copy_from_slice(self.ii.to_vector().as_slice());
        x
    }
    fn from_array(x: &[f64; 12]) -> Self {
        Self {
            ystar: Vector2::new(x[0], x[1]),
            ii: IiState::from_vector(&nalgebra::SVector::<f64, 10>::from_column_slice(&x[2..])),
        }
    }
}

fn controller_rate(lp: &ClosedLoop, t: f64, x: &[f64; 12], y_c: &Vector2<f64>) -> [f64; 12] {
    let c = Controller::from_array(x);
    let desired = lp.desired.eval(t, &c.ystar);
    let m = Measurement {
        y_c: *y_c,
        ystar_c: desired.y,
        ystar_c_dot: desired.y_dot,
    };
    let d = lp.servo.derivatives(&c.ii, &m);
    let ystar_dot = lp.desired.derivative(t, &c.ystar);
    Controller {
        ystar: ystar_dot,
        ii: d,
    }
    .to_array()
}

fn rk4<const N: usize>(
    x: &mut [f64; N],
    t: f64,
    h: f64,
    mut f: impl FnMut(f64, &[f64; N]) -> Result<[f64; N], TaskError>,
) -> Result<(), TaskError> {
    let add = |x: &[f64; N], k: &[f64; N], a: f64| {
        let mut y = *x;
        for i in 0..N {
            y[i] += a * k[i];
        }
        y
    };
    let k1 = f(t, x)?;
    let k2 = f(t + 0.5 * h, &add(x, &k1, 0.5 * h))?;
    let k3 = f(t + 0.5 * h, &add(x, &k2, 0.5 * h))?;
    let k4 = f(t + h, &add(x, &k3, h))?;
    for i in 0..N {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Ok(())
}

/// Runs a scenario with an `[experiment]` section (see the module docs). Same records, summary
/// and statuses as [`super::simulate`].
pub fn run_experiment(s: &Scenario, control: &RunControl) -> Result<SimOutcome, ScenarioError> {
    let wall = Instant::now();
    let e = s
        .experiment
        .as_ref()
        .ok_or_else(|| invalid("experiment", "missing"))?;
    e.validate(s)?;
    let mut lp = ClosedLoop::new(s)?;
    let x0 = lp.initial_state(s)?;
    let np = lp.n_params();
    let mut records = Records::new(experiment_columns(np));
    let mut nominal_ws = lp.nominal.workspace();
    let mut plant_ws = lp.plant.workspace();
    let resolution = s
        .camera
        .pinhole
        .as_ref()
        .map(|p| p.resolution)
        .unwrap_or([f64::INFINITY, f64::INFINITY]);

    // Plant state (motor side), link angles, controller state.
    let mut q_m = Vector2::new(x0[0], x0[1]);
    let mut qd_m = Vector2::new(x0[2], x0[3]);
    let mut q_link = q_m;
    let mut ctrl = Controller {
        ystar: Vector2::new(x0[4], x0[5]),
        ii: IiState {
            y_cf: Vector2::new(x0[6], x0[7]),
            ystar_cf: Vector2::new(x0[8], x0[9]),
            theta_hat: nalgebra::SVector::<f64, 6>::from_column_slice(&x0[10..16]),
        },
    };
    let rotor = Matrix2::from_diagonal(&Vector2::from(e.rotor_inertia));
    let kv = Vector2::from(e.velocity_gain);
    let backlash = Vector2::from(e.backlash);
    let mut rng = rand::rngs::SmallRng::seed_from_u64(e.seed);

    let frame_period = 1.0 / e.frame_rate;
    let latency = e.latency_frames as f64 * frame_period;
    let mut queue: std::collections::VecDeque<Frame> = Default::default();
    let mut next_frame = 0usize;
    let true_image = |lp: &mut ClosedLoop,
                      ws: &mut crate::task::TaskWorkspace,
                      q: &Vector2<f64>|
     -> Result<(Vector2<f64>, Vector2<f64>), TaskError> {
        let y = lp.nominal.position(ws, q)?;
        Ok((y, lp.camera.project(&y)))
    };
    // Before the first frame arrives the controller uses the view at t = 0.
    let mut y_meas = true_image(&mut lp, &mut nominal_ws, &q_link)
        .map(|(_, yc)| yc)
        .map_err(|err| invalid("robot", err.to_string()))?;

    let mut status = Status::Completed;
    let mut message = None;
    let mut singular = None;
    let mut saturated = 0usize;
    let mut dropped = 0usize;
    let mut servo_ticks = 0u64;
    let mut evaluations = 0u64;
    let mut last_progress = Instant::now();
    let n_visual = (s.sim.duration / e.visual_period).ceil() as usize;
    let n_servo = ((e.visual_period / e.servo_period).round() as usize).max(1);
    let h_servo = e.visual_period / n_servo as f64;
    let dt_out = 1.0 / s.sim.output_rate;
    let mut next_out = 0.0;

    let mut tau = Vector2::zeros();
    let mut t = 0.0;

    'outer: for k in 0..=n_visual {
        t = k as f64 * e.visual_period;
        // --- the visual law: newest delivered frame, command, through J^-1 of the nominal model.
        while let Some(f) = queue.front() {
            if f.available_at <= t + 1e-12 {
                y_meas = f.y_c;
                queue.pop_front();
            } else {
                break;
            }
        }
        let desired = lp.desired.eval(t, &ctrl.ystar);
        let m = Measurement {
            y_c: y_meas,
            ystar_c: desired.y,
            ystar_c_dot: desired.y_dot,
        };
        let v = lp.servo.output(&ctrl.ii, &m);
        let st = match lp.nominal.evaluate(&mut nominal_ws, &q_m, &qd_m) {
            Ok(st) => st,
            Err(err) => {
                fail(&err, t, &mut status, &mut message, &mut singular);
                break 'outer;
            }
        };
        let mut qd_cmd = st.j_inv * (v * e.cartesian_unit);
        let mut sat_now = false;
        for i in 0..2 {
            let l = lp.velocity_limit[i];
            if qd_cmd[i].abs() > l {
                qd_cmd[i] = qd_cmd[i].clamp(-l, l);
                sat_now = true;
            }
        }
        // --- the controller's own states over the tick, measurement held.
        let mut xc = ctrl.to_array();
        let hc = e.visual_period / e.controller_substeps as f64;
        for j in 0..e.controller_substeps {
            let tj = t + j as f64 * hc;
            let _ = rk4(&mut xc, tj, hc, |tt, xx| {
                Ok(controller_rate(&lp, tt, xx, &y_meas))
            });
        }
        let ctrl_next = Controller::from_array(&xc);
        if k == n_visual {
            // Only the last row remains to be written.
            record(
                &mut lp,
                &mut nominal_ws,
                &mut records,
                t,
                &ctrl,
                &q_link,
                &q_m,
                &qd_m,
                &tau,
                &v,
                &qd_cmd,
                &y_meas,
                sat_now,
                np,
            );
            break;
        }
        // --- the velocity loop and the plant over the tick.
        for js in 0..n_servo {
            let ts = t + js as f64 * h_servo;
            // Output rows at the servo rate's resolution.
            if ts >= next_out - 1e-12 {
                let row_ok = record(
                    &mut lp,
                    &mut nominal_ws,
                    &mut records,
                    ts,
                    &ctrl,
                    &q_link,
                    &q_m,
                    &qd_m,
                    &tau,
                    &v,
                    &qd_cmd,
                    &y_meas,
                    sat_now,
                    np,
                );
                next_out += dt_out;
                match row_ok {
                    Some(err_norm) => {
                        if !err_norm.is_finite() || err_norm > s.sim.divergence_limit {
                            status = Status::Diverged;
                            message = Some(format!(
                                "t = {ts:.4} s: |e_c| = {err_norm:.3e} exceeds sim.divergence_limit = {}",
                                s.sim.divergence_limit
                            ));
                            break 'outer;
                        }
                    }
                    None => {
                        status = Status::Diverged;
                        message = Some(format!("t = {ts:.4} s: the marker left the model"));
                        break 'outer;
                    }
                }
            }
            // Camera frames captured in this servo period.
            while (next_frame as f64) * frame_period <= ts + 1e-12 {
                let tc = next_frame as f64 * frame_period;
                next_frame += 1;
                let yc = match true_image(&mut lp, &mut nominal_ws, &q_link) {
                    Ok((_, yc)) => yc,
                    Err(err) => {
                        fail(&err, ts, &mut status, &mut message, &mut singular);
                        break 'outer;
                    }
                };
                let mut yc = yc;
                if e.noise_std > 0.0 {
                    yc.x += e.noise_std * gaussian(&mut rng);
                    yc.y += e.noise_std * gaussian(&mut rng);
                }
                if e.quantization > 0.0 {
                    yc = yc.map(|u| (u / e.quantization).round() * e.quantization);
                }
                let inside = yc.x >= 0.0
                    && yc.x <= resolution[0] - 1.0
                    && yc.y >= 0.0
                    && yc.y <= resolution[1] - 1.0;
                if inside && yc.iter().all(|u| u.is_finite()) {
                    queue.push_back(Frame {
                        available_at: tc + latency,
                        y_c: yc,
                    });
                } else {
                    dropped += 1;
                }
            }
            // The proportional velocity loop (on the encoders, i.e. the motor side).
            tau = kv.component_mul(&(qd_cmd - qd_m));
            if e.gravity_compensation {
                match lp.nominal.evaluate(&mut nominal_ws, &q_m, &qd_m) {
                    Ok(st) => tau += st.g,
                    Err(err) => {
                        fail(&err, ts, &mut status, &mut message, &mut singular);
                        break 'outer;
                    }
                }
            }
            for i in 0..2 {
                let l = lp.effort[i];
                if tau[i].abs() > l {
                    tau[i] = tau[i].clamp(-l, l);
                    sat_now = true;
                }
            }
            // The plant over one servo period: (M + rotor) qdd = tau - C qd - G.
            let mut xp = [q_m.x, q_m.y, qd_m.x, qd_m.y];
            let hp = h_servo / e.plant_substeps as f64;
            for j in 0..e.plant_substeps {
                let r = rk4(&mut xp, ts + j as f64 * hp, hp, |_, xx| {
                    let q = Vector2::new(xx[0], xx[1]);
                    let qd = Vector2::new(xx[2], xx[3]);
                    evaluations += 1;
                    let qdd = if e.rotor_inertia == [0.0, 0.0] {
                        lp.plant.forward_dynamics(&mut plant_ws, &q, &qd, &tau)?
                    } else {
                        let st = lp.plant.evaluate(&mut plant_ws, &q, &qd)?;
                        let rhs = tau - st.c * qd - st.g;
                        (st.m + rotor)
                            .lu()
                            .solve(&rhs)
                            .ok_or(TaskError::NonFinite("qdd"))?
                    };
                    Ok([qd.x, qd.y, qdd.x, qdd.y])
                });
                if let Err(err) = r {
                    fail(&err, ts, &mut status, &mut message, &mut singular);
                    break 'outer;
                }
            }
            q_m = Vector2::new(xp[0], xp[1]);
            qd_m = Vector2::new(xp[2], xp[3]);
            for i in 0..2 {
                q_link[i] = play(q_link[i], q_m[i], backlash[i]);
            }
            if !xp.iter().all(|u| u.is_finite()) {
                status = Status::Diverged;
                message = Some(format!("t = {ts:.4} s: non-finite plant state"));
                break 'outer;
            }
            servo_ticks += 1;
        }
        saturated += sat_now as usize;
        ctrl = ctrl_next;
        if control.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            status = Status::Interrupted;
            message = Some(format!("interrupted at t = {t:.3} s"));
            break;
        }
        if let Some(p) = control.progress {
            if last_progress.elapsed().as_millis() >= 100 {
                p(t / s.sim.duration);
                last_progress = Instant::now();
            }
        }
    }
    let unit = s.experiment.as_ref().map_or(1.0, |e| e.cartesian_unit);
    let stats = Stats {
        accepted: servo_ticks,
        rejected: 0,
        evaluations,
        min_step: h_servo,
        max_step: h_servo,
    };
    let summary = summarize(
        s,
        &lp,
        &records,
        unit,
        status,
        message,
        singular,
        saturated,
        dropped,
        &stats,
        t,
        wall.elapsed().as_secs_f64(),
    );
    Ok(SimOutcome { records, summary })
}

fn fail(
    err: &TaskError,
    t: f64,
    status: &mut Status,
    message: &mut Option<String>,
    singular: &mut Option<SingularAt>,
) {
    match err {
        TaskError::Singular { q, value, .. } => {
            *status = Status::Singular;
            *singular = Some(SingularAt {
                t,
                q: *q,
                value: *value,
            });
        }
        _ => *status = Status::Diverged,
    }
    *message = Some(format!("t = {t:.4} s: {err}"));
}

/// Appends one row; returns |e_c| (None if the link's position cannot be evaluated).
#[allow(clippy::too_many_arguments)]
fn record(
    lp: &mut ClosedLoop,
    ws: &mut crate::task::TaskWorkspace,
    records: &mut Records,
    t: f64,
    ctrl: &Controller,
    q_link: &Vector2<f64>,
    q_m: &Vector2<f64>,
    qd_m: &Vector2<f64>,
    tau: &Vector2<f64>,
    v: &Vector2<f64>,
    qd_cmd: &Vector2<f64>,
    y_meas: &Vector2<f64>,
    saturated: bool,
    np: usize,
) -> Option<f64> {
    let st = lp.nominal.evaluate(ws, q_link, qd_m).ok()?;
    let (y, det_j) = (st.y, st.det_j);
    let force = st.torque_to_force(tau);
    let y_c = lp.camera.project(&y);
    let ystar = ctrl.ystar;
    let e_c = y_c - ystar;
    let mut r = vec![
        t, y.x, y.y, y_c.x, y_c.y, ystar.x, ystar.y, e_c.x, e_c.y, 0.0, 0.0, 0.0,
    ];
    r.extend_from_slice(&ctrl.ii.theta_hat.as_slice()[..np]);
    r.extend_from_slice(&[
        tau.x,
        tau.y,
        q_link.x,
        q_link.y,
        qd_m.x,
        qd_m.y,
        force.x,
        force.y,
        v.x,
        v.y,
        det_j,
        saturated as u8 as f64,
        qd_cmd.x,
        qd_cmd.y,
        q_m.x,
        q_m.y,
        y_meas.x,
        y_meas.y,
    ]);
    records.rows.push(r);
    Some(e_c.norm())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn play_operator_holds_inside_the_band() {
        assert_eq!(play(0.0, 0.004, 0.01), 0.0);
        assert!((play(0.0, 0.008, 0.01) - 0.003).abs() < 1e-15);
        assert!((play(0.003, -0.01, 0.01) + 0.005).abs() < 1e-15);
        assert_eq!(play(0.2, 0.7, 0.0), 0.7);
    }

    #[test]
    fn pinhole_gives_rotation_and_scale() {
        let p = PinholeSection {
            focal_length: 6e-3,
            pixel_pitch: [1e-5, 1e-5],
            distance: 1.0,
            rotation: 0.0,
            principal_point: [320.0, 240.0],
            axis_point: [0.3, 0.5],
            resolution: [640.0, 480.0],
        };
        let (kp, yc0) = p.kp_and_bias();
        assert!((kp[(0, 0)] - 600.0).abs() < 1e-9 && kp[(0, 1)] == 0.0);
        let y = Vector2::new(0.3, 0.5);
        assert!((kp * y + yc0 - Vector2::new(320.0, 240.0)).norm() < 1e-9);
    }
}
