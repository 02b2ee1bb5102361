//! The sampled driver of a k-joint run (`sim.mode = "sampled"`, the cascade): at every tick of
//! `sim.control_period` the joints are read and the camera's frames delivered by then (a
//! capture every `sim.camera_period`, default every tick, or at `sensor.frame_rate`, through
//! the stages of `[sensor]` and `[faults]` as in a two-joint sampled run: latency, exposure,
//! noise, quantisation, outliers, dropout, blackouts, NaN frames, the pinhole's image bounds;
//! the frame at t = 0 is the live view, as the two-joint driver's); the sampled form of the
//! redundant cascade
//! ([`crate::control::RedundantCascade::update`]) returns the torques, clipped at the effort
//! limits with `robot.torque_limits`; the plant alone is integrated over the period with them
//! held (RK4, steps of `sim.step`, by default one per tick, as the two-joint sampled driver).
//! Rows at the first tick at or after each output sample, in the continuous k-joint columns.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::redundant::{halted, poll, start, summarize, Halt, KLog, KLoop, RedundantOutcome};
use crate::control::{Frame, Smoothing, VisualState};
use crate::ode::Stats;
use crate::sim::log::{Rows, RunControl};
use crate::sim::redundant::{RedundantController, RedundantPlan};
use crate::sim::scenario::ScenarioError;
use crate::sim::seconds::Seconds;
use crate::sim::sensor::CameraSensor;

/// Runs the plan's sampled loop (the cascade's; see the module docs).
pub(super) fn run<const N: usize>(
    plan: &RedundantPlan,
    control: &RunControl,
    rows: Rows,
    wall: Instant,
) -> Result<RedundantOutcome, ScenarioError> {
    let (state, mut lp) = start::<N>(plan)?;
    let mut log = KLog::new(plan, rows)?;
    let run = &plan.run;
    let k = plan.k();
    let period = run.control_period;
    let mut sensor = plan.sensor.build(plan.camera);
    let per_row = (1.0 / (run.output_rate * period)).round().max(1.0) as usize;
    let n_ticks = (run.duration / period).round() as usize;
    let (mut q, mut qd) = (
        DVector::from_column_slice(&state[..k]),
        DVector::from_column_slice(&state[k..2 * k]),
    );
    let substeps = ((period / run.hold_step).round() as usize).max(1);
    let mut stats = Stats {
        min_step: period / substeps as f64,
        ..Stats::default()
    };
    let mut last_progress = Instant::now();
    for n in 0..=n_ticks {
        let t = n as f64 * period;
        match tick(&mut lp, &mut sensor, &state[2 * k..], t, &q, &qd, n == 0) {
            Ok((watchdog, outliers, lost)) => {
                log.frames.watch(t, watchdog, outliers);
                log.dropped += lost;
            }
            Err(h) => {
                halted(&mut log, h, t);
                break;
            }
        }
        if n == 0 {
            log.warnings.extend(explicit_law_warning(plan, &lp));
            log.warnings.extend(posture_damping_warning(plan, &q));
        }
        if n % per_row == 0 || n == n_ticks {
            let RedundantController::Cascade(c) = &lp.ctrl else {
                unreachable!("the sampled mode runs the cascade only")
            };
            let s: Vec<f64> = q
                .iter()
                .chain(qd.iter())
                .copied()
                .chain(c.sampled_state().to_array())
                .collect();
            match lp.row(t, &s, plan.n_params) {
                Ok(row) => log.take(plan, row, t),
                Err(h) => {
                    halted(&mut log, h, t);
                    break;
                }
            }
            lp.clipped = false;
        }
        poll(control, &mut log, t / run.duration, &mut last_progress);
        if n == n_ticks || !log.running() {
            break;
        }
        if let Err(h) = hold(&mut lp, &mut q, &mut qd, period, substeps, &mut stats) {
            halted(&mut log, h, t);
            break;
        }
    }
    Ok(RedundantOutcome {
        summary: summarize(plan, &log, stats, lp.evaluations, wall),
        records: log.records,
    })
}

/// The explicit sampled law (boundary layer or tanh) against its period at the first tick:
/// inside the layer it is the gain `rho / epsilon + k_d` over Lambda, stable for about
/// `T (rho / epsilon + k_d) / lambda_min(Lambda-hat) < 2`. A warning above (a run outside the
/// layer may still track: the UR5's shipped file at 1 ms has 7.9 and tracks), naming the
/// implicit law, which has no such bound.
fn explicit_law_warning(plan: &RedundantPlan, lp: &KLoop) -> Option<String> {
    let (RedundantController::Cascade(c), crate::sim::redundant::RedundantLaw::Cascade(o)) =
        (&lp.ctrl, &plan.law)
    else {
        return None;
    };
    let law = o.law;
    if !matches!(law.smoothing(), Smoothing::BoundaryLayer | Smoothing::Tanh) {
        return None;
    }
    let d = c.diagnostics();
    let k_d = law.k_d().max();
    let number = plan.run.control_period * (d.rho / law.epsilon() + k_d) / d.lambda_min;
    (number >= 2.0).then(|| {
        format!(
            "sim.control_period: the sampled explicit law's number T (rho/epsilon + k_d) / \
             lambda_min(Lambda-hat) = {number:.3} at t = 0 (rho = {:.3e}) is not below 2: \
             inside its layer the loop overshoots s = 0 at every tick and may chatter or \
             diverge; robust.smoothing = \"implicit\" has no such bound",
            d.rho
        )
    })
}

/// The posture law's joint damping is explicit in the sampled form too. In the null space the
/// damping torque `N^T (-k_d qd)` moves the joints through the null-space inverse inertia
/// `M^-1 N^T = M^-1 - M^-1 J^T Lambda J M^-1` (symmetric, of rank k - 2), so the sampled damping
/// overshoots for `T k_d lambda_max(M-hat^-1 N-hat^T)` of 2 or more. A warning at the start
/// (the xArm7's joint1 + 3 + 5 + 7 at 1 ms: its light last wrist leaves the limits).
fn posture_damping_warning(plan: &RedundantPlan, q0: &DVector<f64>) -> Option<String> {
    let k = plan.k();
    let mut ws = plan.nominal.workspace();
    let st = plan
        .nominal
        .evaluate(&mut ws, q0, &DVector::zeros(k))
        .ok()?;
    let mj = &st.m_inv * st.j.transpose();
    let null_inverse: DMatrix<f64> = &st.m_inv - &mj * st.lambda * mj.transpose();
    let symmetric = (&null_inverse + null_inverse.transpose()) * 0.5;
    let rate_per_damping = symmetric.symmetric_eigenvalues().max();
    let damping = plan.posture.damping();
    let number = plan.run.control_period * damping * rate_per_damping;
    (number >= 2.0).then(|| {
        format!(
            "posture.damping: the sampled posture damping's number T k_d lambda_max(M-hat^-1 \
             N-hat^T) = {number:.3} at the start (k_d = {damping}, lambda_max = \
             {rate_per_damping:.3e} per kg m^2) is not below 2: the null-space motion overshoots \
             at every tick and may leave the joint limits; lower posture.damping below {:.3e} \
             or sim.control_period",
            2.0 / (plan.run.control_period * rate_per_damping)
        )
    })
}

/// One tick: the plant's link seen by the camera and the frames the sensor's chain delivers by
/// `t`, the controller's reset (the first tick, with the live view) and update, the torques
/// clipped at the effort limits into `lp.applied`. Returns the controller's watchdog flag and
/// gate count, and the frames the chain lost at this tick.
fn tick(
    lp: &mut KLoop,
    sensor: &mut CameraSensor,
    x0: &[f64],
    t: f64,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    first: bool,
) -> Result<(bool, u64, usize), Halt> {
    let fail = |e: &dyn std::fmt::Display| Halt::Failed(format!("t = {} s: {e}", Seconds(t)));
    lp.y = (lp.plan.plant.position(&mut lp.pws, q)).map_err(|e| fail(&e))?;
    lp.y_c = lp.plan.camera.project(&lp.y);
    let RedundantController::Cascade(c) = &mut lp.ctrl else {
        return Err(fail(&"the sampled mode runs the cascade only"));
    };
    if first {
        c.reset(t, q, &lp.y_c).map_err(|e| fail(&e))?;
        // `[initial]` overrides, as the continuous driver's start state has them.
        c.set_sampled_state(&VisualState::from_slice(x0));
    }
    let y_c = lp.y_c;
    let lost = sensor.capture(t, || Ok(y_c)).map_err(|e| fail(&e))?;
    sensor.deliver(t);
    let delivered = sensor.take_frame();
    // The first reading carries the view at t = 0 whatever the chain (the reset's).
    let frame = if first {
        Some(Frame { y_c, stamp: t })
    } else {
        delivered
    };
    let tau = c
        .update_stamped(t, q, qd, frame)
        .map_err(|e| super::redundant::controller_halt(t, e))?;

    let tau = tau.clone();
    for i in 0..q.len() {
        let limit = lp.plan.torque_limit[i];
        lp.applied[i] = tau[i].clamp(-limit, limit);
        lp.clipped |= lp.applied[i] != tau[i];
    }
    let d = c.diagnostics();
    Ok((d.watchdog, d.outliers, if first { 0 } else { lost }))
}

/// The plant alone over one period with `lp.applied` held: RK4 in `substeps` steps.
fn hold(
    lp: &mut KLoop,
    q: &mut DVector<f64>,
    qd: &mut DVector<f64>,
    period: f64,
    substeps: usize,
    stats: &mut Stats,
) -> Result<(), Halt> {
    let h = period / substeps as f64;
    let plant = &lp.plan.plant;
    let (pws, tau) = (&mut lp.pws, &lp.applied);
    let mut evaluations = 0;
    let mut acc = |q: &DVector<f64>, v: &DVector<f64>| {
        evaluations += 1;
        plant
            .forward_dynamics(pws, q, v, tau)
            .map_err(|e| Halt::Failed(e.to_string()))
    };
    for _ in 0..substeps {
        let (q0, v0) = (q.clone(), qd.clone());
        let a1 = acc(&q0, &v0)?;
        let v2 = &v0 + &a1 * (h / 2.0);
        let a2 = acc(&(&q0 + &v0 * (h / 2.0)), &v2)?;
        let v3 = &v0 + &a2 * (h / 2.0);
        let a3 = acc(&(&q0 + &v2 * (h / 2.0)), &v3)?;
        let v4 = &v0 + &a3 * h;
        let a4 = acc(&(&q0 + &v3 * h), &v4)?;
        *q += (&v0 + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        *qd += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        stats.accepted += 1;
    }
    lp.evaluations += evaluations;
    if lp.evaluations > lp.plan.run.max_evaluations {
        return Err(Halt::Stalled);
    }
    if !(q.iter().chain(qd.iter()).all(|v| v.is_finite())) {
        return Err(Halt::Failed("the plant's state is not finite".into()));
    }
    Ok(())
}
