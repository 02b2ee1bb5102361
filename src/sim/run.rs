//! Running a scenario: the continuous closed loop under an error-controlled integrator, or the
//! sampled-data loop (the controller's discrete update at a fixed period, zero-order hold, the
//! camera at its own rate), recording every signal into one [`RunLog`] and stopping cleanly on
//! singularity, divergence or interruption.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use super::closed_loop::{ClosedLoop, LoopError, Signals, STATE_DIM};
use super::continuous::{Continuous, CoordinateSwitch, Coordinates};
use super::integrate::{rk4_advance, Stats};
use super::scenario::{invalid, Scenario, ScenarioError, ServoForm, SmoothingChoice};
use crate::control::{Command, Frame, Measurement};
use crate::records::Records;

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Completed,
    Singular,
    Diverged,
    Interrupted,
}

/// Where a singular run stopped.
#[derive(Clone, Debug, Serialize)]
pub struct SingularAt {
    pub t: f64,
    pub q: [f64; 2],
    pub value: f64,
}

/// The run's summary (written as summary.json).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub status: Status,
    pub message: Option<String>,
    pub duration: f64,
    pub t_end: f64,
    pub rows: usize,
    /// The true image error |y_c - y*_c| (the camera on the plant), not the measured one.
    pub final_ec_norm: f64,
    pub peak_ec_norm: f64,
    pub max_ec_norm_last_quarter: f64,
    pub rms_ec: f64,
    pub peak_tau: f64,
    pub peak_rho: f64,
    /// First time after which |s| stays below epsilon to the end of the run (cascade only).
    pub boundary_layer_entry: Option<f64>,
    pub theta_final: Vec<f64>,
    pub theta_star: Vec<f64>,
    pub theta_error: f64,
    pub saturated_samples: usize,
    pub dropped_frames: usize,
    pub singular: Option<SingularAt>,
    pub steps: u64,
    pub rejected_steps: u64,
    pub evaluations: u64,
    pub min_step: f64,
    pub wall_seconds: f64,
    /// The integrator and, for the continuous loop, the coordinates it ended in and when it
    /// left sliding coordinates (see `sim.coordinates`).
    pub integrator: String,
    pub coordinates: Option<Coordinates>,
    pub coordinate_switch: Option<CoordinateSwitch>,
    /// Where the controller took dy_c/dt from: "sensor", "model" or "frames" (cascade), or
    /// "none" (the kinematic law needs none).
    pub image_velocity: String,
}

/// The outcome of a run: records and summary, whatever the status.
pub struct SimOutcome {
    pub records: Records,
    pub summary: Summary,
}

/// Hooks of a run: a progress callback (fraction done) and a cancellation flag.
#[derive(Default)]
pub struct RunControl<'a> {
    pub progress: Option<&'a dyn Fn(f64)>,
    pub cancel: Option<&'a AtomicBool>,
}

pub(crate) fn columns(n_params: usize) -> Vec<String> {
    let mut c: Vec<String> = [
        "t", "y1", "y2", "yc1", "yc2", "ycd1", "ycd2", "ec1", "ec2", "s1", "s2", "rho",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    c.extend((1..=n_params).map(|i| format!("theta{i}")));
    for name in [
        "tau1",
        "tau2",
        "q1",
        "q2",
        "qd1",
        "qd2",
        "F1",
        "F2",
        "v1",
        "v2",
        "det_j",
        "saturated",
        "ecm1",
        "ecm2",
    ] {
        c.push(name.to_string());
    }
    c
}

pub(crate) fn row(t: f64, s: &Signals, n_params: usize) -> Vec<f64> {
    let mut r = vec![
        t,
        s.y.x,
        s.y.y,
        s.y_c.x,
        s.y_c.y,
        s.ystar_c.x,
        s.ystar_c.y,
        s.e_c.x,
        s.e_c.y,
        s.s.x,
        s.s.y,
        s.rho,
    ];
    r.extend_from_slice(&s.theta.as_slice()[..n_params]);
    r.extend_from_slice(&[
        s.tau.x,
        s.tau.y,
        s.q.x,
        s.q.y,
        s.qd.x,
        s.qd.y,
        s.force.x,
        s.force.y,
        s.v.x,
        s.v.y,
        s.det_j,
        s.saturated as u8 as f64,
        s.e_c_measured.x,
        s.e_c_measured.y,
    ]);
    r
}

/// What every driver records: the rows, how the run ended and the counters.
pub(crate) struct RunLog {
    pub records: Records,
    pub status: Status,
    pub message: Option<String>,
    pub singular: Option<SingularAt>,
    pub saturated: usize,
    pub dropped: usize,
    divergence_limit: f64,
    last_progress: Instant,
}

impl RunLog {
    pub fn new(columns: Vec<String>, s: &Scenario) -> Self {
        Self {
            records: Records::new(columns),
            status: Status::Completed,
            message: None,
            singular: None,
            saturated: 0,
            dropped: 0,
            divergence_limit: s.sim.divergence_limit,
            last_progress: Instant::now(),
        }
    }

    pub fn running(&self) -> bool {
        self.status == Status::Completed
    }

    /// Ends the run on a fault at time `t`.
    pub fn fail(&mut self, e: &LoopError, t: f64) {
        self.message = Some(format!("t = {t:.4} s: {e}"));
        self.status = match e {
            LoopError::Singular { q, value } => {
                self.singular = Some(SingularAt {
                    t,
                    q: *q,
                    value: *value,
                });
                Status::Singular
            }
            _ => Status::Diverged,
        };
    }

    /// Appends a row, ending the run if the true image error has diverged.
    pub fn push(&mut self, row: Vec<f64>, t: f64, e_c: f64) {
        self.records.rows.push(row);
        if !e_c.is_finite() || e_c > self.divergence_limit {
            self.status = Status::Diverged;
            self.message = Some(format!(
                "t = {t:.4} s: |e_c| = {e_c:.3e} exceeds sim.divergence_limit = {}",
                self.divergence_limit
            ));
        }
    }

    /// Honours the cancellation flag and reports progress (at most every 100 ms).
    pub fn poll(&mut self, control: &RunControl, t: f64, duration: f64) {
        if control.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) && self.running() {
            self.status = Status::Interrupted;
            self.message = Some(format!("interrupted at t = {t:.3} s"));
        }
        if let Some(p) = control.progress {
            if self.last_progress.elapsed().as_millis() >= 100 {
                p(t / duration);
                self.last_progress = Instant::now();
            }
        }
    }
}

/// Runs a validated scenario to its end (or to the first fault). Errors are only those that
/// prevent starting (bad URDF, joint pair not planar-projectable, an explicit sampled law
/// unstable at its period, ...); faults during the run end it with a status and keep the
/// records.
pub fn simulate(s: &Scenario, control: &RunControl) -> Result<SimOutcome, ScenarioError> {
    if s.experiment.is_some() {
        return super::experiment::run_experiment(s, control);
    }
    let wall = Instant::now();
    let mut lp = ClosedLoop::new(s)?;
    let x = lp.initial_state(s)?;
    let mut log = RunLog::new(columns(lp.n_params()), s);
    let (stats, t, cont) = if s.sim.mode.is_sampled() {
        let (stats, t) = run_sampled(s, &mut lp, x, &mut log, control)?;
        (stats, t, None)
    } else {
        run_continuous(s, &mut lp, x, &mut log, control)
    };
    let mut summary = summarize(s, &lp, &log, 1.0, &stats, t, wall.elapsed().as_secs_f64());
    if let Some(c) = cont {
        summary.coordinates = Some(c.coordinates);
        summary.coordinate_switch = c.switch;
    }
    Ok(SimOutcome {
        records: log.records,
        summary,
    })
}

/// The continuous driver: plant and controller integrated together (the cascade in sliding
/// coordinates, see continuous.rs), rows at `sim.output_rate`.
fn run_continuous(
    s: &Scenario,
    lp: &mut ClosedLoop,
    mut x: [f64; STATE_DIM],
    log: &mut RunLog,
    control: &RunControl,
) -> (Stats, f64, Option<Continuous>) {
    let np = lp.n_params();
    let dt_out = 1.0 / s.sim.output_rate;
    let n_out = (s.sim.duration * s.sim.output_rate).round() as usize;
    let mut t = 0.0;
    let record = |lp: &mut ClosedLoop, log: &mut RunLog, t: f64, x: &[f64]| match lp.signals(t, x) {
        Ok(sig) => {
            log.saturated += sig.saturated as usize;
            log.push(row(t, &sig, np), t, sig.e_c.norm());
        }
        Err(e) => log.fail(&e, t),
    };
    record(lp, log, 0.0, &x);
    let mut cont = None;
    if log.running() {
        match Continuous::new(lp, &s.sim, lp.frozen_states(s), 0.0, &x) {
            Ok(c) => cont = Some(c),
            Err(e) => log.fail(&e, 0.0),
        }
    }
    let Some(c) = cont.as_mut() else {
        return (Stats::default(), t, None);
    };
    for k in 1..=n_out {
        if !log.running() {
            break;
        }
        let t_out = k as f64 * dt_out;
        let mut r = c.advance(lp, t_out);
        if let Err(e) = &r {
            if c.falls_back_on(e) {
                // Continue from the last output sample in joint coordinates.
                let reason = e.to_string();
                r = c
                    .fall_back(lp, t, &x, reason)
                    .and_then(|()| c.advance(lp, t_out));
            }
        }
        match r {
            Ok(xn) => {
                x = xn;
                t = t_out;
                record(lp, log, t, &x);
            }
            Err(e) => log.fail(&e, t),
        }
        log.poll(control, t, s.sim.duration);
    }
    (c.stats(), t, cont)
}

/// Refuses a sampled cascade whose explicit law is unstable at its period: inside the layer
/// the boundary layer (69) and tanh are a gain rho / epsilon + k_d on s, and the sampled loop
/// s_next = (1 - T gain / lambda(H)) s needs T (rho/epsilon + k_d) / lambda_min(H) < 2, with
/// H the plant's task inertia and rho the controller's at the first tick.
fn check_explicit_sampling(
    s: &Scenario,
    lp: &mut ClosedLoop,
    rho0: f64,
    q0: &Vector2<f64>,
) -> Result<(), ScenarioError> {
    if s.servo.form != ServoForm::Cascade
        || !matches!(
            s.robust.smoothing,
            SmoothingChoice::BoundaryLayer | SmoothingChoice::Tanh
        )
    {
        return Ok(());
    }
    let Ok(h_min) = lp.plant.task_inertia_min_eig(q0) else {
        return Ok(());
    };
    let k_d = s.robust.k_d[0].max(s.robust.k_d[1]);
    let number = s.sim.control_period * (rho0 / s.robust.epsilon + k_d) / h_min;
    if number >= 2.0 {
        return Err(invalid(
            "robust.smoothing",
            format!(
                "the explicit law \"{}\" is unstable sampled at sim.control_period = {} s: \
                 T (rho/epsilon + k_d) / lambda_min(H) = {number:.3e} at t = 0 (rho = {rho0:.3e}, \
                 lambda_min(H) = {h_min:.3e}) must be below 2; use robust.smoothing = \"implicit\" \
                 (stable at any period), a shorter period, or a larger robust.epsilon",
                s.robust.smoothing.name(),
                s.sim.control_period
            ),
        ));
    }
    Ok(())
}

/// The sampled driver: at every tick of `sim.control_period` the sensors are read (a camera
/// frame when one is due, subject to the scenario's faults), the controller's discrete update
/// returns a command, and the plant alone is integrated over the period with the command held
/// (RK4, steps of `sim.step`). Rows at the first tick at or after each output sample.
fn run_sampled(
    s: &Scenario,
    lp: &mut ClosedLoop,
    mut x: [f64; STATE_DIM],
    log: &mut RunLog,
    control: &RunControl,
) -> Result<(Stats, f64), ScenarioError> {
    let np = lp.n_params();
    let period = s.sim.control_period;
    let frame_period = s.sim.camera_period.unwrap_or(period);
    let dt_out = 1.0 / s.sim.output_rate;
    let n_ticks = (s.sim.duration / period).round() as usize;
    let mut rng = rand::rngs::SmallRng::seed_from_u64(s.faults.seed);
    let mut stats = Stats {
        min_step: f64::INFINITY,
        ..Stats::default()
    };
    // Frames are counted, not accumulated: a sum of periods drifts off the tick times and
    // would skip a frame now and then.
    let (mut next_frame, mut next_out, mut t) = (0usize, 0.0, 0.0);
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
        let command = match lp.controller.as_dyn().update(&m) {
            Ok(c) => c,
            Err(e) => {
                log.fail(&e.into(), t);
                break;
            }
        };
        if k == 0 {
            let rho0 = lp.controller.diagnostics().rho;
            check_explicit_sampling(s, lp, rho0, &m.q)?;
        }
        log.saturated += lp.controller.diagnostics().saturated as usize;
        let ctrl = lp.controller.as_dyn().state().to_array();
        x[4..].copy_from_slice(&ctrl);
        if t >= next_out - 1e-9 * period {
            next_out += dt_out;
            match lp.record_signals(&x, &command, false) {
                Ok(sig) => log.push(row(t, &sig, np), t, sig.e_c.norm()),
                Err(e) => log.fail(&e, t),
            }
        }
        log.poll(control, t, s.sim.duration);
        if k == n_ticks || !log.running() {
            break;
        }
        if let Err(e) = hold(lp, &mut x, t, period, s.sim.step, &command, &mut stats) {
            log.fail(&e, t);
            break;
        }
    }
    Ok((stats, t))
}

/// One tick's reading: encoders always; a frame when one is due and survives the faults
/// (dropped with `drop_probability`, in a blackout, or NaN); the perfect image-velocity sensor
/// if the scenario uses it. Returns the reading and whether a due frame was lost.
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
    if t >= *next_frame as f64 * frame_period - 1e-9 * frame_period {
        while *next_frame as f64 * frame_period <= t + 1e-9 * frame_period {
            *next_frame += 1;
        }
        let f = &s.faults;
        let dropped = rng.gen::<f64>() < f.drop_probability
            || f.blackouts.iter().any(|b| t >= b[0] && t < b[1]);
        let nan = f
            .nan_frames_at
            .iter()
            .any(|&tf| (tf - t).abs() < 0.5 * frame_period);
        if dropped || nan {
            lost = true;
        } else {
            m.frame = live.frame.map(|fr| Frame { stamp: t, ..fr });
        }
    }
    // The first reading must carry the view at t = 0 (the controller was reset with it).
    if t == 0.0 {
        m.frame = live.frame;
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
    let mut xp = [x[0], x[1], x[2], x[3]];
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
    x[..4].copy_from_slice(&xp);
    Ok(())
}

/// The summary of a run from its log; `theta_unit` divides theta-hat's ideal (the
/// experiment's commands are in `cartesian_unit`s, e.g. mm/s, so theta-hat is in mm/px).
pub(crate) fn summarize(
    s: &Scenario,
    lp: &ClosedLoop,
    log: &RunLog,
    theta_unit: f64,
    stats: &Stats,
    t_end: f64,
    wall_seconds: f64,
) -> Summary {
    let r = &log.records;
    let col = |n: &str| r.column(n).unwrap_or_default();
    let (t, e1, e2) = (col("t"), col("ec1"), col("ec2"));
    let en: Vec<f64> = e1.iter().zip(&e2).map(|(a, b)| a.hypot(*b)).collect();
    let last_quarter = 0.75 * s.sim.duration;
    let max_last = t
        .iter()
        .zip(&en)
        .filter(|(t, _)| **t >= last_quarter)
        .map(|(_, e)| *e)
        .fold(0.0, f64::max);
    let rms = if en.is_empty() {
        0.0
    } else {
        (en.iter().map(|e| e * e).sum::<f64>() / en.len() as f64).sqrt()
    };
    let peak_tau = col("tau1")
        .iter()
        .chain(col("tau2").iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let peak_rho = col("rho").iter().fold(0.0f64, |m, x| m.max(*x));
    let (s1, s2) = (col("s1"), col("s2"));
    let eps = s.robust.epsilon;
    let mut entry = None;
    if lp.form == ServoForm::Cascade {
        for i in (0..s1.len()).rev() {
            if s1[i].hypot(s2[i]) > eps {
                break;
            }
            entry = Some(t[i]);
        }
    }
    let np = lp.n_params();
    let theta_final: Vec<f64> = r
        .rows
        .last()
        .map(|row| {
            (1..=np)
                .map(|i| row[r.index_of(&format!("theta{i}")).unwrap()])
                .collect()
        })
        .unwrap_or_default();
    let theta_star: Vec<f64> = lp.theta_star().iter().map(|x| x / theta_unit).collect();
    let theta_error = theta_final
        .iter()
        .zip(&theta_star)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let image_velocity = match lp.form {
        ServoForm::Cascade => s.servo.resolved_image_velocity(s.sim.mode).name().into(),
        ServoForm::Kinematic => "none".into(),
    };
    Summary {
        scenario: s.name.clone(),
        status: log.status,
        message: log.message.clone(),
        duration: s.sim.duration,
        t_end,
        rows: r.len(),
        final_ec_norm: en.last().copied().unwrap_or(f64::NAN),
        peak_ec_norm: en.iter().copied().fold(0.0, f64::max),
        max_ec_norm_last_quarter: max_last,
        rms_ec: rms,
        peak_tau,
        peak_rho,
        boundary_layer_entry: entry,
        theta_final,
        theta_star,
        theta_error,
        saturated_samples: log.saturated,
        dropped_frames: log.dropped,
        singular: log.singular.clone(),
        steps: stats.accepted,
        rejected_steps: stats.rejected,
        evaluations: stats.evaluations,
        min_step: if stats.min_step.is_finite() {
            stats.min_step
        } else {
            0.0
        },
        wall_seconds,
        // The sampled loop and the experiment step the plant with fixed-step RK4 between ticks.
        integrator: if s.experiment.is_some() || s.sim.mode.is_sampled() {
            "rk4".into()
        } else {
            s.sim.integrator.name().into()
        },
        coordinates: None,
        coordinate_switch: None,
        image_velocity,
    }
}
