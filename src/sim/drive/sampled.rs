//! The sampled driver: the controller's discrete update at `sim.control_period`, the plant
//! integrated between ticks with the command held, camera frames at `sim.camera_period` subject
//! to the scenario's faults.

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};

use super::super::closed_loop::{ClosedLoop, EndStop, LoopError, LoopState, STATE_DIM};
use super::super::log::{row, RunControl, RunLog};
use super::super::scenario::{Scenario, ScenarioError};
use super::stiffness::{check_explicit_step, check_implicit_law, unstable_step, FixedStep};
use crate::control::{Command, Frame, Measurement};
use crate::ode::{rk4_advance, Stats};

/// The sampled driver: at every tick of `sim.control_period` the sensors are read (a camera
/// frame when one is due, subject to the scenario's faults), the controller's discrete update
/// returns a command, and the plant alone is integrated over the period with the command held
/// (RK4, steps of `sim.step`, by default one per tick). Rows at the first tick at or after each
/// output sample.
pub(super) fn run(
    s: &Scenario,
    lp: &mut ClosedLoop,
    mut x: [f64; STATE_DIM],
    log: &mut RunLog,
    control: &RunControl,
) -> Result<(), ScenarioError> {
    let np = lp.n_params();
    let (period, mut step) = (s.sim.control_period, s.sim.hold_step());
    if lp.plant.end_stop.is_some() && s.sim.step.is_none() {
        // RK4 is stable on the stops' contact (rate 2 lambda) for steps under 2.78 / (2 lambda).
        step = step.min(EndStop::MAX_RK4_STEP);
    }
    let frame_period = s.sim.camera_period.unwrap_or(period);
    // Whole numbers (checked by the scenario): rows fall on the output grid, ticks on theirs.
    let per_row = (1.0 / (s.sim.output_rate * period)).round().max(1.0) as usize;
    let n_ticks = (s.sim.duration / period).round() as usize;
    let mut rng = rand::rngs::SmallRng::seed_from_u64(s.faults.seed);
    let mut stats = Stats {
        min_step: f64::INFINITY,
        ..Stats::default()
    };
    // Frames are counted, not accumulated: a sum of periods drifts off the tick times and
    // would skip a frame now and then.
    let (mut next_frame, mut t) = (0usize, 0.0);
    let explicit = FixedStep {
        key: "sim.control_period",
        value: s.sim.control_period,
        limit: 2.0,
        what: "sampled",
        nominal: true,
    };
    check_implicit_law(s, lp, &LoopState::from_slice(&x).q)?;
    for k in 0..=n_ticks {
        t = k as f64 * period;
        let m = match sampled_measurement(s, lp, &x, t, &mut next_frame, frame_period, &mut rng) {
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
            check_explicit_step(s, lp, &m.q, &explicit)?;
        } else if let Some(why) = unstable_step(s, lp, &m.q, &explicit) {
            log.fail(&LoopError::UnstableStep(why), t);
            break;
        }
        // Saturated as a continuous row is: the controller's clip, or the plant's (a torque at
        // its effort limit, a joint at its velocity limit).
        let qd = LoopState::from_slice(&x).qd;
        let plant_saturated = lp.plant.applied(&command, &qd).1;
        log.saturated += (lp.controller.diagnostics().saturated || plant_saturated) as usize;
        x = LoopState {
            controller: *lp.controller.state(),
            ..LoopState::from_slice(&x)
        }
        .to_array();
        if k % per_row == 0 {
            match lp.record_signals(&x, &command, plant_saturated) {
                Ok(sig) => {
                    let limit = lp.plant.position_violation(&sig.q);
                    log.push_checked(row(t, &sig, np), t, &sig, limit)
                }
                Err(e) => log.fail(&e, t),
            }
        }
        log.poll(control, t, s.sim.duration);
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

/// One tick's reading: encoders always; a frame when one is due and survives the faults
/// (dropped with `drop_probability`, in a blackout, or NaN: each time of `nan_frames_at` NaNs
/// the first frame due at or after it); the perfect image-velocity sensor if the scenario uses
/// it. The frame at t = 0 is never lost. Returns the reading and whether a due frame was lost.
fn sampled_measurement(
    s: &Scenario,
    lp: &mut ClosedLoop,
    x: &[f64; STATE_DIM],
    t: f64,
    next_frame: &mut usize,
    frame_period: f64,
    rng: &mut rand::rngs::SmallRng,
) -> Result<(Measurement, bool), LoopError> {
    let live = lp.measure(t, x)?;
    let mut m = Measurement {
        frame: None,
        ..live
    };
    let mut lost = false;
    let eps = 1e-9 * frame_period;
    if t >= *next_frame as f64 * frame_period - eps {
        // This tick takes the frames due from `first` on (several when frames are faster than
        // ticks); a NaN time hits the first frame due at or after it, so one in
        // ((first - 1) T, (next - 1) T] hits this one.
        let first = *next_frame;
        while *next_frame as f64 * frame_period <= t + eps {
            *next_frame += 1;
        }
        let (from, to) = (
            (first as f64 - 1.0) * frame_period,
            (*next_frame as f64 - 1.0) * frame_period,
        );
        let f = &s.faults;
        let dropped = rng.gen::<f64>() < f.drop_probability
            || f.blackouts.iter().any(|b| t >= b[0] && t < b[1]);
        let nan = f
            .nan_frames_at
            .iter()
            .any(|&tf| tf > from + eps && tf <= to + eps);
        if dropped || nan {
            lost = true;
        } else {
            m.frame = live.frame.map(|fr| Frame { stamp: t, ..fr });
        }
    }
    // The first reading carries the view at t = 0 whatever the faults (the controller was
    // reset with it), so it is not counted lost.
    if t == 0.0 {
        m.frame = live.frame;
        lost = false;
    }
    Ok((m, lost))
}

/// The plant over one period with the command held (the controller's state is its own).
fn hold(
    lp: &mut ClosedLoop,
    x: &mut [f64; STATE_DIM],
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
    *x = LoopState {
        q: Vector2::new(xp[0], xp[1]),
        qd: Vector2::new(xp[2], xp[3]),
        ..ls
    }
    .to_array();
    Ok(())
}
