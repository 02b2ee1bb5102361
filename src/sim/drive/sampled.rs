//! The sampled driver: the controller's discrete update at `sim.control_period`, the plant
//! integrated between ticks with the command held, camera frames at `sim.camera_period` subject
//! to the scenario's faults.

use nalgebra::Vector2;

use super::super::closed_loop::{ClosedLoop, LoopError, LoopState, CONTROLLER};
use super::super::log::{RunControl, RunLog};
use super::super::plan::Plan;
use super::super::scenario::ScenarioError;
use super::stiffness::{check_explicit_step, unstable_step, FixedStep};
use crate::control::{Command, Measurement};
use crate::ode::{rk4_advance, Stats};

/// The sampled driver: at every tick of `sim.control_period` the sensors are read (a camera
/// frame when one is due, subject to the scenario's faults), the controller's discrete update
/// returns a command, and the plant alone is integrated over the period with the command held
/// (RK4, steps of `sim.step`, by default one per tick). Rows at the first tick at or after each
/// output sample.
pub(super) fn run(
    plan: &Plan,
    lp: &mut ClosedLoop,
    mut x: Vec<f64>,
    log: &mut RunLog,
    control: &RunControl,
) -> Result<(), ScenarioError> {
    let run = &plan.run;
    let (period, mut step) = (run.control_period, run.hold_step);
    if let Some(max) = lp.plant.max_rk4_step().filter(|_| run.step.is_none()) {
        // RK4 is stable on the stops' contact (rate 2 lambda) for steps under 2.78 / (2 lambda).
        step = step.min(max);
    }
    // Whole numbers (checked by the scenario): rows fall on the output grid, ticks on theirs.
    let per_row = (1.0 / (run.output_rate * period)).round().max(1.0) as usize;
    let n_ticks = (run.duration / period).round() as usize;
    let mut stats = Stats {
        min_step: f64::INFINITY,
        ..Stats::default()
    };
    let mut t = 0.0;
    let explicit = FixedStep {
        key: "sim.control_period",
        value: run.control_period,
        limit: 2.0,
        what: "sampled",
        nominal: true,
    };
    for k in 0..=n_ticks {
        t = k as f64 * period;
        let m = match sampled_measurement(lp, &x, t) {
            Ok((m, lost)) => {
                log.dropped += lost as usize;
                m
            }
            Err(e) => {
                log.fail(&e, t);
                break;
            }
        };
        let command = match lp.controller.update(&m) {
            Ok(c) => c,
            Err(e) => {
                log.fail(&e.into(), t);
                break;
            }
        };
        // The explicit laws against the period with this tick's rho and the nominal H-hat:
        // refused at the first tick; at a later tick (rho grows with the error, a thousandfold
        // within milliseconds) the run stops there as diverged, with the number.
        if k == 0 {
            check_explicit_step(&plan.law, lp, &m.q, &explicit)?;
        } else if let Some(why) = unstable_step(&plan.law, lp, &m.q, &explicit) {
            log.fail(&LoopError::UnstableStep(why), t);
            break;
        }
        record_tick(lp, log, &mut x, t, &command, k % per_row == 0);
        log.poll(control, t, run.duration);
        if k == n_ticks || !log.running() {
            break;
        }
        if let Err(e) = hold(lp, &mut x, t, period, step, &command, &mut stats) {
            log.fail(&e, t);
            break;
        }
    }
    log.stats = stats;
    log.t_end = t;
    Ok(())
}

/// After a tick's update: the saturation count, the controller's state into the loop's `x`,
/// and the row at `t` when `row_due`.
fn record_tick(
    lp: &mut ClosedLoop,
    log: &mut RunLog,
    x: &mut [f64],
    t: f64,
    command: &Command,
    row_due: bool,
) {
    // Saturated as a continuous row is: the controller's clip, or the plant's (a torque at
    // its effort limit, a joint at its velocity limit).
    let qd = LoopState::from_slice(x).qd;
    let (applied, plant_saturated) = lp.plant.applied(command, &qd);
    if let Command::Torque(tau) = applied {
        log.chatter.push(&tau);
    }
    log.saturated += (lp.controller.diagnostics().saturated || plant_saturated) as usize;
    log.watch(t, lp.controller.diagnostics());
    x[CONTROLLER..].copy_from_slice(lp.controller.state());
    if row_due {
        match lp.record_signals(x, command, plant_saturated) {
            Ok(sig) => {
                let limit = lp.plant.position_violation(&sig.q);
                let row = log.row(t, &sig, None, lp.controller.as_ref());
                log.push_checked(row, t, &sig, limit)
            }
            Err(e) => log.fail(&e, t),
        }
    }
}

/// One tick's reading: encoders always; a frame when the sensor's chain delivers one (frames
/// at `sim.camera_period`, lost to the `[faults]` stages: see `SensorPlan::resolve`); the
/// perfect image-velocity sensor if the scenario uses it. The frame at t = 0 is never lost.
/// Returns the reading and whether a due frame was lost.
fn sampled_measurement(
    lp: &mut ClosedLoop,
    x: &[f64],
    t: f64,
) -> Result<(Measurement, bool), LoopError> {
    let (mut m, lost) = lp.sample(t, x)?;
    // The first reading carries the view at t = 0 whatever the faults (the controller was
    // reset with it), so it is not counted lost.
    if t == 0.0 {
        m.frame = lp.live_measure(t, x)?.frame;
        return Ok((m, false));
    }
    Ok((m, lost > 0))
}

/// The plant over one period with the command held (the controller's state is its own).
fn hold(
    lp: &mut ClosedLoop,
    x: &mut [f64],
    t0: f64,
    period: f64,
    step: f64,
    command: &Command,
    stats: &mut Stats,
) -> Result<(), LoopError> {
    let ls = LoopState::from_slice(x);
    let mut xp = [ls.q.x, ls.q.y, ls.qd.x, ls.qd.y];
    let mut t = t0;
    let mut f = |_: f64, xx: &[f64], dx: &mut [f64]| -> Result<(), LoopError> {
        if !xx.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        lp.plant.derivatives(xx, command, dx).map(|_| ())
    };
    rk4_advance(
        &mut t,
        &mut xp,
        t0 + period,
        step.min(period),
        stats,
        &mut f,
    )?;
    let q = Vector2::new(xp[0], xp[1]);
    lp.sensor.observe(&q);
    LoopState {
        q,
        qd: Vector2::new(xp[2], xp[3]),
    }
    .write_to(x);
    Ok(())
}
