//! Running a scenario: the continuous closed loop under an error-controlled integrator, or the
//! sampled-data loop (controller at a fixed period, zero-order hold, camera at its own rate),
//! recording every signal and stopping cleanly on singularity, divergence or interruption.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use super::closed_loop::{ClosedLoop, Held, LoopError, Signals, STATE_DIM, THETA_BIAS};
use super::continuous::{Continuous, CoordinateSwitch, Coordinates};
use super::integrate::{rk4_advance, Stats};
use super::scenario::{Scenario, ScenarioError};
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
    ] {
        c.push(name.to_string());
    }
    c
}

fn row(t: f64, s: &Signals, n_params: usize) -> Vec<f64> {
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
    ]);
    r
}

/// Runs a validated scenario to its end (or to the first fault). Errors are only those that
/// prevent starting (bad URDF, joint pair not planar-projectable, ...); faults during the run
/// end it with a status and keep the records.
pub fn simulate(s: &Scenario, control: &RunControl) -> Result<SimOutcome, ScenarioError> {
    if s.experiment.is_some() {
        return super::experiment::run_experiment(s, control);
    }
    let wall = Instant::now();
    let mut lp = ClosedLoop::new(s)?;
    let mut x = lp.initial_state(s)?;
    let np = lp.n_params();
    let mut records = Records::new(columns(np));
    let dt_out = 1.0 / s.sim.output_rate;
    let n_out = (s.sim.duration * s.sim.output_rate).round() as usize;
    let mut stats = Stats {
        min_step: f64::INFINITY,
        ..Stats::default()
    };
    let mut t = 0.0;
    let mut status = Status::Completed;
    let mut message = None;
    let mut singular = None;
    let mut saturated = 0usize;
    let mut dropped = 0usize;
    let mut last_progress = Instant::now();
    let fail = |e: &LoopError, t: f64| -> (Status, String, Option<SingularAt>) {
        match e {
            LoopError::Singular { q, value } => (
                Status::Singular,
                format!("t = {t:.4} s: {e}"),
                Some(SingularAt {
                    t,
                    q: *q,
                    value: *value,
                }),
            ),
            _ => (Status::Diverged, format!("t = {t:.4} s: {e}"), None),
        }
    };

    // The first row, at t = 0.
    let sampled = s.sim.mode == "sampled";
    match lp.signals(0.0, &x) {
        Ok(sig) => {
            // Continuous mode counts saturated rows (the CSV's `saturated` column); the sampled
            // mode counts saturated controller ticks.
            if !sampled {
                saturated += sig.saturated as usize;
            }
            records.rows.push(row(0.0, &sig, np));
        }
        Err(e) => {
            let (st, msg, sing) = fail(&e, 0.0);
            status = st;
            message = Some(msg);
            singular = sing;
        }
    }
    // The continuous loop's integrator (the cascade in sliding coordinates, see continuous.rs).
    let mut frozen = [false; STATE_DIM];
    if np == 4 {
        // Without bias columns the two bias parameters are constant and nothing reads them.
        frozen[THETA_BIAS] = true;
        frozen[THETA_BIAS + 1] = true;
    }
    let mut cont = None;
    if !sampled && status == Status::Completed {
        match Continuous::new(&mut lp, &s.sim, frozen, 0.0, &x) {
            Ok(c) => cont = Some(c),
            Err(e) => {
                let (st, msg, sing) = fail(&e, 0.0);
                status = st;
                message = Some(msg);
                singular = sing;
            }
        }
    }
    // Sampled-data state: the held command and measurement, the next camera frame.
    let period = s.sim.control_period;
    let frame_period = s.sim.camera_period.unwrap_or(period);
    let mut next_frame = 0.0;
    let mut last_y_c = lp.measure(&x).unwrap_or_else(|_| Vector2::zeros());
    let mut rng = rand::rngs::SmallRng::seed_from_u64(s.faults.seed);

    let mut k = 1;
    while status == Status::Completed && k <= n_out {
        let t_out = k as f64 * dt_out;
        let step_result: Result<(), LoopError> = if let Some(c) = cont.as_mut() {
            let mut r = c.advance(&mut lp, t_out);
            if let Err(e) = r.as_ref().map(|_| ()) {
                if c.falls_back_on(e) {
                    // Continue from the last output sample in joint coordinates.
                    let reason = e.to_string();
                    r = c
                        .fall_back(&mut lp, t, &x, reason)
                        .and_then(|()| c.advance(&mut lp, t_out));
                }
            }
            r.map(|xn| {
                x = xn;
                t = t_out;
            })
        } else {
            let mut r = Ok(());
            while t < t_out - 1e-12 && r.is_ok() {
                // A controller tick: read the camera if a frame is due, compute, hold.
                if t >= next_frame - 1e-12 {
                    next_frame += frame_period;
                    let lost = rng.gen::<f64>() < s.faults.drop_probability
                        || s.faults.blackouts.iter().any(|b| t >= b[0] && t < b[1]);
                    let y = lp.measure(&x);
                    let nan = s
                        .faults
                        .nan_frames_at
                        .iter()
                        .any(|&tf| (tf - t).abs() < 0.5 * frame_period);
                    match y {
                        Ok(y) if !lost && !nan && y.iter().all(|v| v.is_finite()) => last_y_c = y,
                        Ok(_) => dropped += 1,
                        Err(e) => {
                            r = Err(e);
                            break;
                        }
                    }
                }
                let held = match lp.command(t, &x, &last_y_c) {
                    Ok((command, v, sig)) => {
                        saturated += sig.saturated as usize;
                        Held {
                            y_c: last_y_c,
                            command,
                            v_r: v,
                        }
                    }
                    Err(e) => {
                        r = Err(e);
                        break;
                    }
                };
                let t_next = t + period;
                let mut f =
                    |tt: f64, xx: &[f64], dx: &mut [f64]| lp.derivatives(tt, xx, dx, Some(&held));
                r = rk4_advance(
                    &mut t,
                    &mut x,
                    t_next,
                    s.sim.step.min(period),
                    &mut stats,
                    &mut f,
                );
            }
            r
        };
        if let Err(e) = step_result {
            let (st, msg, sing) = fail(&e, t);
            status = st;
            message = Some(msg);
            singular = sing;
            break;
        }
        let sig = if sampled {
            lp.command(t, &x, &last_y_c).map(|(_, _, sig)| sig)
        } else {
            lp.signals(t, &x)
        };
        match sig {
            Ok(sig) => {
                if !sampled {
                    saturated += sig.saturated as usize;
                }
                records.rows.push(row(t, &sig, np));
                let e = sig.e_c.norm();
                if !e.is_finite() || e > s.sim.divergence_limit || !x.iter().all(|v| v.is_finite())
                {
                    status = Status::Diverged;
                    message = Some(format!(
                        "t = {t:.4} s: |e_c| = {e:.3e} exceeds sim.divergence_limit = {}",
                        s.sim.divergence_limit
                    ));
                }
            }
            Err(e) => {
                let (st, msg, sing) = fail(&e, t);
                status = st;
                message = Some(msg);
                singular = sing;
            }
        }
        if control.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) && status == Status::Completed
        {
            status = Status::Interrupted;
            message = Some(format!("interrupted at t = {t:.3} s"));
        }
        if let Some(p) = control.progress {
            if last_progress.elapsed().as_millis() >= 100 {
                p(t / s.sim.duration);
                last_progress = Instant::now();
            }
        }
        k += 1;
    }
    if let Some(c) = &cont {
        stats = c.stats();
    }
    let mut summary = summarize(
        s,
        &lp,
        &records,
        1.0,
        status,
        message,
        singular,
        saturated,
        dropped,
        &stats,
        t,
        wall.elapsed().as_secs_f64(),
    );
    if let Some(c) = cont {
        summary.coordinates = Some(c.coordinates);
        summary.coordinate_switch = c.switch;
    }
    Ok(SimOutcome { records, summary })
}

/// The summary of a run from its records; `theta_unit` divides theta-hat's ideal (the
/// experiment's commands are in `cartesian_unit`s, e.g. mm/s, so theta-hat is in mm/px).
#[allow(clippy::too_many_arguments)]
pub(crate) fn summarize(
    s: &Scenario,
    lp: &ClosedLoop,
    r: &Records,
    theta_unit: f64,
    status: Status,
    message: Option<String>,
    singular: Option<SingularAt>,
    saturated: usize,
    dropped: usize,
    stats: &Stats,
    t_end: f64,
    wall_seconds: f64,
) -> Summary {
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
    if lp.form == super::scenario::ServoForm::Cascade {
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
    Summary {
        scenario: s.name.clone(),
        status,
        message,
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
        saturated_samples: saturated,
        dropped_frames: dropped,
        singular,
        steps: stats.accepted,
        rejected_steps: stats.rejected,
        evaluations: stats.evaluations,
        min_step: if stats.min_step.is_finite() {
            stats.min_step
        } else {
            0.0
        },
        wall_seconds,
        // The sampled loop and the experiment step with fixed-step RK4 between ticks.
        integrator: if s.experiment.is_some() || s.sim.mode == "sampled" {
            "rk4".into()
        } else {
            s.sim.integrator.clone()
        },
        coordinates: None,
        coordinate_switch: None,
    }
}
