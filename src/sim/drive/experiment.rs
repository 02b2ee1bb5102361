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
//!   between ticks the controller object integrates its own states ((66), (4), (11), (13))
//!   with the measurement held (its discrete update, at least `controller_substeps` RK4 steps
//!   per tick);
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

use std::time::Instant;

use nalgebra::{Matrix2, Vector2};
use rand::{Rng, SeedableRng};

use super::super::closed_loop::{ClosedLoop, LoopError, Signals};
use super::super::log::{columns, row, summarize, Rows, RunControl, RunLog, SimOutcome};
use super::super::scenario::{invalid, ExperimentSection, Scenario, ScenarioError};
use crate::control::{clip, Measurement};
use crate::ode::{rk4_step, Stats};
use crate::task::TaskError;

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
    captured_at: f64,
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

/// Runs a scenario with an `[experiment]` section (see the module docs). Same records, summary
/// and statuses as [`super::simulate`]; the visual law is the [`crate::control::KinematicController`]
/// object's discrete update, fed the encoder readings and the frames as they are delivered.
pub fn run_experiment(
    s: &Scenario,
    control: &RunControl,
    rows: Rows,
) -> Result<SimOutcome, ScenarioError> {
    let wall = Instant::now();
    let e = s
        .experiment
        .as_ref()
        .ok_or_else(|| invalid("experiment", "missing"))?;
    e.validate(s)?;
    let mut lp = ClosedLoop::new(s)?;
    let x0 = lp.initial_state(s)?;
    let np = lp.n_params();
    let mut log = RunLog::new(experiment_columns(np), np, s, wall, rows)?;
    lp.controller.set_update_substeps(e.controller_substeps);
    check_start_in_view(&mut lp, s, &x0)?;
    lp.preflight(s)?;
    let mut world = World::new(&lp, e, s, &x0)?;
    let n_visual = (s.sim.duration / e.visual_period).ceil() as usize;
    let mut clock = Clock::new(e, s.sim.output_rate);
    let (mut t, end) = (0.0, s.sim.duration);
    for k in 0..=n_visual {
        t = k as f64 * e.visual_period;
        // The visual law on the encoders and the newest delivered frame.
        let m = world.reading(t);
        let qd_cmd = match lp.controller.update(&m) {
            Ok(c) => c.value(),
            Err(err) => {
                log.fail(&err.into(), t);
                break;
            }
        };
        if !clock.visual_period(&mut lp, &mut world, &mut log, t, &qd_cmd, end) || k == n_visual {
            break;
        }
        log.poll(control, t, s.sim.duration);
        if !log.running() {
            break;
        }
    }
    // The run reached its last row (at sim.duration: the servo tick before it shortened).
    log.t_end = log.tally.last_t().unwrap_or(t);
    log.stats = Stats {
        accepted: clock.ticks,
        rejected: 0,
        evaluations: world.evaluations,
        min_step: clock.h_servo,
        max_step: clock.h_servo,
    };
    log.end_rows();
    let summary = summarize(s, &lp, &log, e.cartesian_unit);
    Ok(SimOutcome {
        records: log.records,
        summary,
    })
}

/// Refuses a start whose end effector the camera cannot see: the controller is reset on the
/// frame at t = 0, which such a camera has none of, and the run would go blind from the start.
fn check_start_in_view(lp: &mut ClosedLoop, s: &Scenario, x0: &[f64]) -> Result<(), ScenarioError> {
    let Some(resolution) = s.camera.pinhole.as_ref().map(|p| p.resolution) else {
        return Ok(());
    };
    let y_c0 = lp
        .measure(0.0, x0)
        .ok()
        .and_then(|m| m.frame)
        .map(|f| f.y_c);
    if let Some(yc) = y_c0 {
        let inside = yc.x >= 0.0
            && yc.x <= resolution[0] - 1.0
            && yc.y >= 0.0
            && yc.y <= resolution[1] - 1.0;
        if !inside {
            return Err(invalid(
                "camera.pinhole",
                format!(
                    "the end effector starts at y_c = ({:.1}, {:.1}) px at t = 0, outside the \
                     {} x {} px image (camera.pinhole.resolution): the camera cannot see it, and \
                     the controller has no first frame; move the camera (principal_point, \
                     axis_point) or the start (robot.q0, robot.start_point)",
                    yc.x, yc.y, resolution[0], resolution[1]
                ),
            ));
        }
    }
    Ok(())
}

/// The servo ticks within a visual period and the output schedule.
struct Clock {
    n_servo: usize,
    h_servo: f64,
    dt_out: f64,
    next_out: f64,
    ticks: u64,
}

impl Clock {
    fn new(e: &ExperimentSection, output_rate: f64) -> Self {
        let n_servo = ((e.visual_period / e.servo_period).round() as usize).max(1);
        Self {
            n_servo,
            h_servo: e.visual_period / n_servo as f64,
            dt_out: 1.0 / output_rate,
            next_out: 0.0,
            ticks: 0,
        }
    }

    /// The velocity loop and the plant over one visual period from `t` under `qd_cmd`, rows at
    /// the output rate, up to `end` (the run's duration: the servo step that would pass it is
    /// shortened to reach it, and the run's last row is written there). Returns whether the
    /// run goes on.
    fn visual_period(
        &mut self,
        lp: &mut ClosedLoop,
        world: &mut World,
        log: &mut RunLog,
        t: f64,
        qd_cmd: &Vector2<f64>,
        end: f64,
    ) -> bool {
        let mut saturated = lp.controller.diagnostics().saturated;
        let mut ts = t;
        for js in 0..self.n_servo {
            let last = ts >= end - 1e-9 * self.h_servo;
            if ts >= self.next_out - 1e-12 || last {
                self.next_out += self.dt_out;
                match world.row(lp, ts, qd_cmd, saturated) {
                    Ok((r, sig)) => {
                        // Motor side (the encoders) or link side (behind the backlash).
                        let limit = lp
                            .plant
                            .position_violation(&world.q_m)
                            .or_else(|| lp.plant.position_violation(&world.q_link));
                        log.push_checked(r, ts, &sig, limit)
                    }
                    Err(err) => log.fail(&err, ts),
                }
                if !log.running() || last {
                    return false;
                }
            }
            let next = (t + (js + 1) as f64 * self.h_servo).min(end);
            let step = world
                .capture_frames(lp, ts, log)
                .and_then(|()| world.servo_period(lp, ts, next - ts, qd_cmd));
            match step {
                Ok(sat) => saturated |= sat,
                Err(err) => {
                    log.fail(&err, ts);
                    return false;
                }
            }
            self.ticks += 1;
            ts = next;
        }
        log.saturated += saturated as usize;
        true
    }
}

/// The simulated robot and camera of the experiment around the controller: motor and link
/// angles (backlash between them), the velocity loop, and the frames on their way.
struct World<'e> {
    e: &'e ExperimentSection,
    q_m: Vector2<f64>,
    qd_m: Vector2<f64>,
    q_link: Vector2<f64>,
    tau: Vector2<f64>,
    rotor: Matrix2<f64>,
    plant_ws: crate::task::TaskWorkspace,
    nominal_ws: crate::task::TaskWorkspace,
    queue: std::collections::VecDeque<Frame>,
    next_frame: usize,
    /// The newest frame delivered to the controller: (image point, capture time, delivered).
    latest: Option<(Vector2<f64>, f64)>,
    rng: rand::rngs::SmallRng,
    resolution: [f64; 2],
    evaluations: u64,
}

impl<'e> World<'e> {
    fn new(
        lp: &ClosedLoop,
        e: &'e ExperimentSection,
        s: &Scenario,
        x0: &[f64],
    ) -> Result<Self, ScenarioError> {
        let q = Vector2::new(x0[0], x0[1]);
        let resolution = s
            .camera
            .pinhole
            .as_ref()
            .map(|p| p.resolution)
            .unwrap_or([f64::INFINITY, f64::INFINITY]);
        let mut nominal_ws = lp.nominal_task().workspace();
        nominal_ws.per_body_terms = false;
        let mut plant_ws = lp.plant.task.workspace();
        plant_ws.per_body_terms = false;
        Ok(Self {
            e,
            q_m: q,
            qd_m: Vector2::new(x0[2], x0[3]),
            q_link: q,
            tau: Vector2::zeros(),
            rotor: Matrix2::from_diagonal(&Vector2::from(e.rotor_inertia)),
            plant_ws,
            nominal_ws,
            queue: Default::default(),
            next_frame: 0,
            latest: None,
            rng: rand::rngs::SmallRng::seed_from_u64(e.seed),
            resolution,
            evaluations: 0,
        })
    }

    /// The controller's reading at a visual tick: the encoders (motor side) and the newest
    /// frame delivered since the last tick, if any.
    fn reading(&mut self, t: f64) -> Measurement {
        let mut newest = None;
        while let Some(f) = self.queue.front() {
            if f.available_at <= t + 1e-12 {
                newest = Some(*f);
                self.queue.pop_front();
            } else {
                break;
            }
        }
        let mut m = Measurement::joints(t, self.q_m, self.qd_m);
        if let Some(f) = newest {
            m = m.with_frame(f.y_c, f.captured_at);
            self.latest = Some((f.y_c, f.captured_at));
        }
        m
    }

    /// The true image of the plant's link side.
    fn true_image(
        &mut self,
        lp: &mut ClosedLoop,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        let y = lp.plant.task.position(&mut self.plant_ws, &self.q_link)?;
        Ok((y, lp.sensor.camera.project(&y)))
    }

    /// Frames captured up to `ts`: noise, quantization, the image bounds, then the queue.
    fn capture_frames(
        &mut self,
        lp: &mut ClosedLoop,
        ts: f64,
        log: &mut RunLog,
    ) -> Result<(), LoopError> {
        let frame_period = 1.0 / self.e.frame_rate;
        let latency = self.e.latency_frames as f64 * frame_period;
        while (self.next_frame as f64) * frame_period <= ts + 1e-12 {
            let tc = self.next_frame as f64 * frame_period;
            self.next_frame += 1;
            let (_, mut yc) = self.true_image(lp)?;
            if self.e.noise_std > 0.0 {
                yc.x += self.e.noise_std * gaussian(&mut self.rng);
                yc.y += self.e.noise_std * gaussian(&mut self.rng);
            }
            let qz = self.e.quantization;
            if qz > 0.0 {
                yc = yc.map(|u| (u / qz).round() * qz);
            }
            let r = self.resolution;
            let inside = yc.x >= 0.0 && yc.x <= r[0] - 1.0 && yc.y >= 0.0 && yc.y <= r[1] - 1.0;
            if inside && yc.iter().all(|u| u.is_finite()) {
                self.queue.push_back(Frame {
                    available_at: tc + latency,
                    captured_at: tc,
                    y_c: yc,
                });
            } else {
                log.dropped += 1;
            }
        }
        Ok(())
    }

    /// One period of the proportional velocity loop and the plant under it; returns whether
    /// the torque saturated.
    fn servo_period(
        &mut self,
        lp: &mut ClosedLoop,
        ts: f64,
        h_servo: f64,
        qd_cmd: &Vector2<f64>,
    ) -> Result<bool, LoopError> {
        let e = self.e;
        // On the encoders, i.e. the motor side.
        self.tau = Vector2::from(e.velocity_gain).component_mul(&(qd_cmd - self.qd_m));
        if e.gravity_compensation {
            self.tau += lp.nominal_task().gravity(&mut self.nominal_ws, &self.q_m)?;
        }
        let (tau, saturated) = clip(&self.tau, &lp.plant.effort);
        self.tau = tau;
        // (M + rotor) qdd = tau - C qd - G over one servo period.
        let mut xp = [self.q_m.x, self.q_m.y, self.qd_m.x, self.qd_m.y];
        let hp = h_servo / e.plant_substeps as f64;
        let (tau_motor, rotor, stop) = (self.tau, self.rotor, lp.plant.end_stop);
        let (task, ws) = (&lp.plant.task, &mut self.plant_ws);
        let mut evaluations = 0;
        let mut f = |_: f64, xx: &[f64], dx: &mut [f64]| -> Result<(), TaskError> {
            let q = Vector2::new(xx[0], xx[1]);
            let qd = Vector2::new(xx[2], xx[3]);
            let tau = tau_motor;
            evaluations += 1;
            let qdd = if let Some(stop) = stop.filter(|e| e.at_a_stop(&q)) {
                let st = task.evaluate(ws, &q, &qd)?;
                let (m, r) = (st.m + rotor, tau - st.c * qd - st.g);
                let free = m.lu().solve(&r).ok_or(TaskError::NonFinite("qdd"))?;
                stop.acceleration(&m, &r, &q, &qd, free)
            } else {
                task.forward_dynamics_with_rotor(ws, &q, &qd, &tau, &rotor)?
            };
            dx.copy_from_slice(&[qd.x, qd.y, qdd.x, qdd.y]);
            Ok(())
        };
        for j in 0..e.plant_substeps {
            rk4_step(ts + j as f64 * hp, &mut xp, hp, &mut f)?;
        }
        self.evaluations += evaluations;
        if !xp.iter().all(|u| u.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        self.q_m = Vector2::new(xp[0], xp[1]);
        self.qd_m = Vector2::new(xp[2], xp[3]);
        let backlash = Vector2::from(e.backlash);
        for i in 0..2 {
            self.q_link[i] = play(self.q_link[i], self.q_m[i], backlash[i]);
        }
        Ok(saturated)
    }

    /// One row: the truth (link-side image) beside the controller's diagnostics, then the
    /// experiment's own columns. Returns it with its signals.
    fn row(
        &mut self,
        lp: &mut ClosedLoop,
        t: f64,
        qd_cmd: &Vector2<f64>,
        saturated: bool,
    ) -> Result<(Vec<f64>, Signals), LoopError> {
        let (y, y_c) = self.true_image(lp)?;
        let d = *lp.controller.diagnostics();
        let st = lp
            .plant
            .task
            .evaluate_kinematics(&mut self.plant_ws, &self.q_link, &self.qd_m)?;
        let sig = Signals {
            y,
            y_c,
            ystar_c: d.ystar_c,
            e_c: y_c - d.ystar_c,
            e_c_measured: d.e_c,
            force: st.torque_to_force(&self.tau),
            tau: self.tau,
            v: d.v,
            theta: d.theta_hat,
            q: self.q_link,
            qd: self.qd_m,
            det_j: st.det_j,
            saturated,
            ..Signals::default()
        };
        let y_meas = self.latest.map_or(d.y_c, |(y, _)| y);
        let mut r = row(t, &sig, lp.n_params());
        r.extend_from_slice(&[
            qd_cmd.x, qd_cmd.y, self.q_m.x, self.q_m.y, y_meas.x, y_meas.y,
        ]);
        Ok((r, sig))
    }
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
}
