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
//!   reflected rotor inertia on each active joint): both are the loop's plant, a
//!   [`VelocityServo`] (its [`crate::sim::plant::Plant::update`] is the servo's tick), integrated
//!   through the [`Integrator`] interface by RK4 with `plant_substeps` steps per servo period.
//!
//! Backlash is a dead band of width `backlash` (rad) between the motor side (what the velocity
//! loop and the encoders see, and where the dynamics are evaluated) and the link side (what the
//! camera sees): the link angle is the play operator of the motor angle, so at every reversal of
//! a joint's motion the link stands still until the motor has crossed the band.

use std::time::Instant;

use nalgebra::Vector2;

use super::super::closed_loop::{ClosedLoop, LoopError, Signals};
use super::super::columns::{ExperimentSignals, Layout};
use super::super::log::{summarize, Rows, RunControl, RunLog, SimOutcome};
use super::super::plan::Plan;
use super::super::plant::{VelocityServo, PLANT_DIM};
use super::super::scenario::{invalid, ExperimentSection, ScenarioError};
use crate::control::{Command, Measurement};
use crate::ode::{Integrator, Rk4, Stats};

/// Runs a plan with an `[experiment]` section (see the module docs) whose run started at
/// `wall`. Same records, summary and statuses as [`super::simulate`]; the visual law is the
/// [`crate::control::KinematicController`] object's discrete update, fed the encoder readings
/// and the frames as they are delivered.
pub fn run_experiment(
    plan: &Plan,
    control: &RunControl,
    rows: Rows,
    wall: Instant,
) -> Result<SimOutcome, ScenarioError> {
    let e = plan
        .experiment
        .as_ref()
        .ok_or_else(|| invalid("experiment", "missing"))?;
    let mut lp = plan.closed_loop()?;
    let x0 = lp.initial_state(plan)?;
    // The columns of `simulate`'s records followed by the experiment's own.
    let mut log = RunLog::new(Layout::new(lp.controller.as_ref(), true), plan, wall, rows)?;
    lp.controller.set_update_substeps(e.controller_substeps);
    lp.preflight(plan);
    let mut world = World::new(&lp, e, &x0)?;
    let run = &plan.run;
    let n_visual = (run.duration / e.visual_period).ceil() as usize;
    let mut clock = Clock::new(e, run.output_rate);
    let (mut t, end) = (0.0, run.duration);
    for k in 0..=n_visual {
        t = k as f64 * e.visual_period;
        // The visual law on the encoders and the newest delivered frame.
        let m = world.reading(&mut lp, t);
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
        log.poll(control, t, run.duration);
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
    let summary = summarize(plan, &lp, &log);
    Ok(SimOutcome {
        records: log.records,
        summary,
    })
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
                match world.row(lp, qd_cmd, saturated) {
                    Ok((sig, extra)) => {
                        let r = log.row(ts, &sig, Some(&extra), lp.controller.as_ref());
                        // Motor side (the encoders) or link side (behind the backlash).
                        let q_link = lp.sensor.seen_joints(&world.q_m());
                        let limit = lp
                            .plant
                            .position_violation(&world.q_m())
                            .or_else(|| lp.plant.position_violation(&q_link));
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
                .and_then(|()| world.servo_period(lp, ts, next, qd_cmd));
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

/// The simulated robot of the experiment around the controller: the plant's state, the motor
/// side x = [q_m; qd_m] of the loop's [`VelocityServo`] (its velocity loop and rotor dynamics;
/// the link side, behind the backlash, is the sensor's backlash stage). The camera is the
/// loop's sensor (frame rate, noise, quantisation, the image bounds, latency: see
/// `SensorPlan::resolve`).
struct World<'e> {
    e: &'e ExperimentSection,
    x: [f64; PLANT_DIM],
    /// For the link side's kinematics in the rows (the Jacobian's determinant, J^-T tau).
    kinematics_ws: crate::task::TaskWorkspace,
    evaluations: u64,
}

impl<'e> World<'e> {
    fn new(lp: &ClosedLoop, e: &'e ExperimentSection, x0: &[f64]) -> Result<Self, ScenarioError> {
        let mut kinematics_ws = servo(lp)
            .map_err(|e| invalid("robot", e.to_string()))?
            .plant
            .task
            .workspace();
        kinematics_ws.per_body_terms = false;
        Ok(Self {
            e,
            x: [x0[0], x0[1], x0[2], x0[3]],
            kinematics_ws,
            evaluations: 0,
        })
    }

    /// The encoders: the motor side's angles and velocities.
    fn q_m(&self) -> Vector2<f64> {
        Vector2::new(self.x[0], self.x[1])
    }

    fn qd_m(&self) -> Vector2<f64> {
        Vector2::new(self.x[2], self.x[3])
    }

    /// The controller's reading at a visual tick: the encoders (motor side) and the newest
    /// frame delivered since the last tick, if any.
    fn reading(&mut self, lp: &mut ClosedLoop, t: f64) -> Measurement {
        lp.sensor.deliver(t);
        let m = Measurement::joints(t, self.q_m(), self.qd_m());
        Measurement {
            frame: lp.sensor.take_frame(),
            ..m
        }
    }

    /// Frames captured up to `ts`, through the sensor's stages (noise, quantization, the image
    /// bounds, latency); the lost ones are counted.
    fn capture_frames(
        &mut self,
        lp: &mut ClosedLoop,
        ts: f64,
        log: &mut RunLog,
    ) -> Result<(), LoopError> {
        let (sensor, plant) = (&mut lp.sensor, &mut lp.plant);
        let (q_link, camera) = (sensor.seen_joints(&self.q_m()), sensor.camera);
        let image = || Ok(camera.project(&plant.end_effector_position(&q_link)?));
        log.dropped += sensor.capture(ts, image)?;
        Ok(())
    }

    /// One period of the velocity loop from `ts` to `next` (its tick, then the plant under the
    /// held torque, by RK4 in `plant_substeps` steps through the [`Integrator`] interface);
    /// returns whether the torque saturated.
    fn servo_period(
        &mut self,
        lp: &mut ClosedLoop,
        ts: f64,
        next: f64,
        qd_cmd: &Vector2<f64>,
    ) -> Result<bool, LoopError> {
        let command = Command::JointVelocity(*qd_cmd);
        let saturated = lp.plant.update(&self.x, &command)?;
        let mut rk4 = Rk4::new(ts, (next - ts) / self.e.plant_substeps as f64);
        let plant = &mut lp.plant;
        let mut f = |_: f64, x: &[f64], dx: &mut [f64]| -> Result<(), LoopError> {
            plant.derivatives(x, &command, dx).map(|_| ())
        };
        rk4.advance_to(next, &mut self.x, &mut f)?;
        self.evaluations += rk4.stats().evaluations;
        if !self.x.iter().all(|u| u.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        lp.sensor.observe(&self.q_m());
        Ok(saturated)
    }

    /// One row's signals: the truth (link-side image) beside the controller's diagnostics, and
    /// the experiment's own.
    fn row(
        &mut self,
        lp: &mut ClosedLoop,
        qd_cmd: &Vector2<f64>,
        saturated: bool,
    ) -> Result<(Signals, ExperimentSignals), LoopError> {
        let (q_m, qd_m) = (self.q_m(), self.qd_m());
        let (y, y_c) = lp.sensor.true_image(lp.plant.as_mut(), &q_m)?;
        let d = *lp.controller.diagnostics();
        let q_link = lp.sensor.seen_joints(&q_m);
        let servo = servo(lp)?;
        let st = (servo.plant.task).evaluate_kinematics(&mut self.kinematics_ws, &q_link, &qd_m)?;
        let tau = servo.torque();
        let sig = Signals {
            y,
            y_c,
            ystar_c: d.ystar_c,
            e_c: y_c - d.ystar_c,
            e_c_measured: d.e_c,
            force: st.torque_to_force(&tau),
            tau,
            v: d.v,
            theta: d.theta_hat,
            q: q_link,
            qd: qd_m,
            det_j: st.det_j,
            saturated,
            ..Signals::default()
        };
        let y_meas = lp.sensor.held().map_or(d.y_c, |f| f.y_c);
        let extra = ExperimentSignals {
            qd_cmd: *qd_cmd,
            q_m,
            y_c_held: y_meas,
        };
        Ok((sig, extra))
    }
}

/// The experiment's plant: the scenario's URDF plant behind its velocity loop, as `build`
/// assembles it for an `[experiment]` scenario.
fn servo(lp: &ClosedLoop) -> Result<&VelocityServo, LoopError> {
    (lp.plant.as_any().downcast_ref::<VelocityServo>()).ok_or(LoopError::NotUrdfPlant)
}
