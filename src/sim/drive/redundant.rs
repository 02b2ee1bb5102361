//! The driver of a run of three or more active joints ([`crate::sim::redundant`]): the
//! plant's k joints and the [`VisualState`] of the
//! [`RedundantCascade`](crate::control::RedundantCascade) integrated together in continuous
//! time by `sim.integrator` ([`Method`], the [`Integrator`] interface the continuous two-joint
//! driver uses), the camera seeing the plant's link at every evaluation,
//! rows at `sim.output_rate` in the columns of [`columns::redundant_names`].
//!
//! The state is `[q (k), qd (k), x (16)]`, sized at compile time for k = 3 to 6. At each
//! output time the loop is evaluated once more at the accepted state, so that a row's
//! controller signals (s, rho, F, the torques) are those of that state, not of the last trial
//! step. The summary's figures are over every row, whatever is kept in memory.

use std::time::Instant;

use nalgebra::DVector;
use serde::Serialize;

use nalgebra::Vector2;

use crate::control::{ControllerError, VisualState};
use crate::ode::{Integrator, Method, StepUnderflow, Tolerances};
use crate::records::Records;
use crate::sim::closed_loop::ModelFiles;
use crate::sim::columns;
use crate::sim::log::{
    FrameWatch, KeepRows, RowSink, Rows, RunControl, Status, Verdict, WatchdogEvent,
    MAX_ROWS_IN_MEMORY,
};
use crate::sim::redundant::{RedundantController, RedundantLaw, RedundantPlan};
use crate::sim::scenario::{invalid, ScenarioError};
use crate::sim::seconds::Seconds;
use crate::sim::tally::Tally;
use crate::task::{RedundantWorkspace, TaskError};

/// The summary of a k-joint run (summary.json): the two-joint summary's figures where they
/// mean the same (same names), then the k-joint ones.
#[derive(Clone, Debug, Serialize)]
pub struct RedundantSummary {
    pub scenario: String,
    /// `servo.form`: "cascade" (torques) or "kinematic" (an ideal velocity-controlled arm).
    pub form: String,
    pub status: Status,
    pub message: Option<String>,
    pub duration: f64,
    pub t_end: f64,
    pub rows: usize,
    /// As the two-joint verdict: completed, last-quarter max |e_c| within the tolerance and at
    /// most half the rows saturated (no chattering figure: it is two-joint).
    pub verdict: Verdict,
    pub tracking_tolerance: f64,
    pub joint_limit_rows: usize,
    pub saturated_fraction: f64,
    /// The true image error |y_c - y*_c| (the camera on the plant).
    pub final_ec_norm: f64,
    pub peak_ec_norm: f64,
    pub max_ec_norm_last_quarter: f64,
    pub rms_ec: f64,
    /// The largest |tau_i| over every joint and row (N m; none for the kinematic law).
    pub peak_tau: Option<f64>,
    pub peak_rho: f64,
    pub boundary_layer_entry: Option<f64>,
    pub theta_final: Vec<f64>,
    pub theta_star: Vec<f64>,
    pub theta_error: f64,
    pub saturated_samples: usize,
    pub singular: Option<SingularOfMany>,
    pub steps: u64,
    pub rejected_steps: u64,
    pub evaluations: u64,
    pub min_step: f64,
    pub wall_seconds: f64,
    pub integrator: String,
    /// Always "joint": the k-joint run integrates the joint coordinates.
    pub coordinates: String,
    /// "model" for the cascade (its dy_c/dt is K-hat_p J qdot), "none" for the kinematic law.
    pub image_velocity: String,
    pub model_files: ModelFiles,
    pub warnings: Vec<String>,
    /// The k active joints, root first.
    pub active_joints: Vec<String>,
    /// The smallest distance of any joint to one of its URDF limits over the rows (rad).
    pub min_limit_margin: f64,
    /// The largest posture error |q - q_rest| over the rows (rad).
    pub max_posture_error: f64,
    /// The smallest singular value of the nominal J over the rows (m/rad).
    pub min_sigma_j: f64,
    /// The largest |tau_i| of each joint (N m).
    pub peak_tau_per_joint: Vec<f64>,
    /// Frames the sampled mode's camera lost on the way (`[sensor]` dropout, `[faults]`, the
    /// pinhole's image bounds), as in a two-joint summary.
    pub dropped_frames: usize,
    /// The sampled form's frames dropped at its gate (`servo.frame_gate`) and its stale-frame
    /// watchdog's engagements (`servo.max_frame_age`), as in a two-joint summary (0 and none
    /// in the continuous mode).
    pub outlier_frames: u64,
    pub watchdog: Vec<WatchdogEvent>,
    /// The figures: "not drawn" from the library's run; `iivs simulate` names the files it
    /// drew (`sim::figures::write_redundant_figures`), or says why there are none.
    pub figures: String,
}

/// Where a singular run stopped.
#[derive(Clone, Debug, Serialize)]
pub struct SingularOfMany {
    pub t: f64,
    pub q: Vec<f64>,
    pub value: f64,
}

/// A k-joint run's records and summary, whatever its status.
pub struct RedundantOutcome {
    pub records: Records,
    pub summary: RedundantSummary,
}

/// Why the loop stopped inside an evaluation.
pub(super) enum Halt {
    Singular(SingularOfMany),
    Failed(String),
    Stalled,
    Underflow(StepUnderflow),
}

impl From<StepUnderflow> for Halt {
    fn from(u: StepUnderflow) -> Self {
        Halt::Underflow(u)
    }
}

/// The closed loop: the controller, the plant's workspace and what the last evaluation saw.
pub(super) struct KLoop<'p> {
    pub(super) plan: &'p RedundantPlan,
    pub(super) ctrl: RedundantController,
    pub(super) pws: RedundantWorkspace,
    /// The nominal task's workspace (the kinematic rows' sigma(J)).
    pub(super) nws: RedundantWorkspace,
    pub(super) evaluations: u64,
    /// The plant's link and its true image at the last evaluation.
    pub(super) y: Vector2<f64>,
    pub(super) y_c: Vector2<f64>,
    /// The cascade: the torques applied at the last evaluation (clipped at the effort
    /// limits); the kinematic law: the joint-velocity command the arm follows.
    pub(super) applied: DVector<f64>,
    /// The kinematic law's task velocity v of (24) at the last evaluation.
    pub(super) v: Vector2<f64>,
    /// A torque was clipped at an evaluation since the last row.
    pub(super) clipped: bool,
}

/// A controller's refusal at time `t` as a stop: singular, or a failure.
pub(super) fn controller_halt(t: f64, e: ControllerError) -> Halt {
    match e {
        ControllerError::Task(TaskError::SingularOfMany { q, value, .. }) => {
            Halt::Singular(SingularOfMany { t, q, value })
        }
        e => Halt::Failed(format!("t = {} s: {e}", Seconds(t))),
    }
}

impl KLoop<'_> {
    /// Where the controller's state starts in the loop's: after `[q, qd]` (the cascade) or
    /// after `q` (the kinematic law: qd is the command).
    fn x_offset(&self) -> usize {
        x_offset(self.plan)
    }

    /// d/dt of `[q, qd, x]` (the cascade) or `[q, x]` (the kinematic law) at time `t`.
    fn rhs(&mut self, t: f64, s: &[f64], ds: &mut [f64]) -> Result<(), Halt> {
        self.evaluations += 1;
        if self.evaluations > self.plan.run.max_evaluations {
            return Err(Halt::Stalled);
        }
        let (k, xo) = (self.plan.k(), self.x_offset());
        let q = DVector::from_column_slice(&s[..k]);
        let fail = |e: &dyn std::fmt::Display| Halt::Failed(format!("t = {} s: {e}", Seconds(t)));
        self.y = (self.plan.plant.position(&mut self.pws, &q)).map_err(|e| fail(&e))?;
        self.y_c = self.plan.camera.project(&self.y);
        let x = VisualState::from_slice(&s[xo..]);
        let dx = match &mut self.ctrl {
            RedundantController::Cascade(c) => {
                let qd = DVector::from_column_slice(&s[k..2 * k]);
                let tau =
                    (c.torque(t, &x, &q, &qd, &self.y_c)).map_err(|e| controller_halt(t, e))?;
                for i in 0..k {
                    let limit = self.plan.torque_limit[i];
                    self.applied[i] = tau[i].clamp(-limit, limit);
                    self.clipped |= self.applied[i] != tau[i];
                }
                let qdd = (self.plan.plant)
                    .forward_dynamics(&mut self.pws, &q, &qd, &self.applied)
                    .map_err(|e| fail(&e))?;
                ds[..k].copy_from_slice(qd.as_slice());
                ds[k..2 * k].copy_from_slice(qdd.as_slice());
                c.derivatives(t, &x, &self.y_c)
            }
            RedundantController::Kinematic(l) => {
                self.applied =
                    (l.joint_velocity(t, &x, &q, &self.y_c)).map_err(|e| controller_halt(t, e))?;
                self.v = l.task_velocity(t, &x, &self.y_c);
                ds[..k].copy_from_slice(self.applied.as_slice());
                l.derivatives(t, &x, &self.y_c)
            }
        };
        ds[xo..].copy_from_slice(&dx.to_array());
        if !ds.iter().all(|v| v.is_finite()) {
            return Err(fail(&"the closed loop's derivative is not finite"));
        }
        Ok(())
    }

    /// The row at time `t` and state `s` (after an evaluation there), in the columns of
    /// [`columns::redundant_names`] (the cascade) or [`columns::redundant_kinematic_names`].
    pub(super) fn row(&mut self, t: f64, s: &[f64], n_params: usize) -> Result<Vec<f64>, Halt> {
        let k = self.plan.k();
        let x = VisualState::from_slice(&s[self.x_offset()..]);
        let q = DVector::from_column_slice(&s[..k]);
        let posture = self.plan.posture.posture_error(&q);
        let RedundantController::Cascade(c) = &self.ctrl else {
            // The kinematic law: e_c against the desired trajectory's state y*_c.
            let e_c = self.y_c - x.ystar_c;
            let (y, y_c) = (self.y, self.y_c);
            let mut r = vec![
                t,
                y.x,
                y.y,
                y_c.x,
                y_c.y,
                x.ystar_c.x,
                x.ystar_c.y,
                e_c.x,
                e_c.y,
            ];
            r.extend_from_slice(&x.ii.theta_hat.as_slice()[..n_params]);
            r.extend_from_slice(&s[..k]);
            r.extend(self.applied.iter());
            let zero = DVector::zeros(k);
            let st = (self.plan.nominal.evaluate(&mut self.nws, &q, &zero))
                .map_err(|e| controller_halt(t, e.into()))?;
            r.extend([self.v.x, self.v.y, st.sigma_min, posture]);
            return Ok(r);
        };
        let d = c.diagnostics();
        // The true image against y*_c (the law's own e_c is of the frame it holds: the same in
        // the continuous form, older between frames in the sampled one).
        let e_c = self.y_c - x.ystar_c;
        let ycd = self.y_c - e_c;
        let mut r = vec![t, self.y.x, self.y.y, self.y_c.x, self.y_c.y, ycd.x, ycd.y];
        r.extend([e_c.x, e_c.y, d.s.x, d.s.y, d.rho]);
        r.extend_from_slice(&x.ii.theta_hat.as_slice()[..n_params]);
        r.extend(self.applied.iter());
        r.extend_from_slice(&s[..2 * k]);
        r.extend([d.force.x, d.force.y, d.v_r.x, d.v_r.y]);
        r.push(if self.clipped { 1.0 } else { 0.0 });
        r.extend([d.sigma_min, posture, d.null_torque.norm()]);
        Ok(r)
    }
}

/// [`KLoop::x_offset`] of a plan.
pub(super) fn x_offset(plan: &RedundantPlan) -> usize {
    if plan.is_kinematic() {
        plan.k()
    } else {
        2 * plan.k()
    }
}

/// The run's log: rows, how it ended, the running figures.
pub(super) struct KLog<'a> {
    names: Vec<String>,
    pub(super) records: Records,
    tally: Tally,
    keep: KeepRows,
    stride: usize,
    sink: Option<&'a mut dyn RowSink>,
    status: Status,
    message: Option<String>,
    singular: Option<SingularOfMany>,
    rows: usize,
    saturated: usize,
    joint_limit_rows: usize,
    min_limit_margin: f64,
    max_posture_error: f64,
    min_sigma_j: f64,
    peak_tau: Vec<f64>,
    divergence_limit: Option<f64>,
    t_end: f64,
    /// Warnings the run found (beside the plan's).
    pub(super) warnings: Vec<String>,
    /// The sampled form's gate drops and watchdog engagements.
    pub(super) frames: FrameWatch,
    /// Frames the sampled mode's camera chain lost (`[sensor]`, `[faults]`).
    pub(super) dropped: usize,
}

impl<'a> KLog<'a> {
    pub(super) fn new(plan: &RedundantPlan, rows: Rows<'a>) -> Result<Self, ScenarioError> {
        let names = if plan.is_kinematic() {
            columns::redundant_kinematic_names(plan.k(), plan.n_params)
        } else {
            columns::redundant_names(plan.k(), plan.n_params)
        };
        let run = &plan.run;
        let expected = run.duration * run.output_rate;
        if rows.keep == KeepRows::All && expected > MAX_ROWS_IN_MEMORY {
            return Err(invalid(
                "sim.output_rate",
                format!("rows (sim.duration * sim.output_rate) = {expected:.3e}, more than the {MAX_ROWS_IN_MEMORY:.0e} a run may hold in memory (the CLI streams them to disk and may take more)"),
            ));
        }
        let mut sink = rows.sink;
        if let Some(k) = sink.as_deref_mut() {
            let allow = plan.allow_large_trajectory;
            crate::sim::preflight::check_trajectory_size(run, allow, &names, k.byte_limit())?;
            k.begin(&names).map_err(ScenarioError::Output)?;
        }
        Ok(KLog {
            tally: Tally::new(&names, plan.n_params, epsilon(plan)),
            records: Records::new(names.clone()),
            names,
            keep: rows.keep,
            stride: 1,
            sink,
            status: Status::Completed,
            message: None,
            singular: None,
            rows: 0,
            saturated: 0,
            joint_limit_rows: 0,
            min_limit_margin: f64::INFINITY,
            max_posture_error: 0.0,
            min_sigma_j: f64::INFINITY,
            // The kinematic law has no torques.
            peak_tau: if plan.is_kinematic() {
                Vec::new()
            } else {
                vec![0.0; plan.k()]
            },
            divergence_limit: run.divergence_limit,
            t_end: 0.0,
            warnings: Vec::new(),
            frames: FrameWatch::default(),
            dropped: 0,
        })
    }

    pub(super) fn running(&self) -> bool {
        self.status == Status::Completed
    }

    fn end(&mut self, status: Status, message: String) {
        if self.running() {
            self.status = status;
            self.message = Some(message);
        }
    }

    /// Takes the row at `t` of the plan's `k` joints: the figures, the sink, the records, then
    /// the checks that end a run at a row (joint limits, divergence, non-finite values).
    pub(super) fn take(&mut self, plan: &RedundantPlan, row: Vec<f64>, t: f64) {
        self.tally.push(&row);
        self.rows += 1;
        self.t_end = t;
        self.figures(plan, &row);
        if let Some(k) = self.sink.as_deref_mut() {
            if let Err(e) = k.row(&row) {
                self.sink = None;
                let what = format!("t = {} s: writing the rows failed: {e}", Seconds(t));
                self.end(Status::OutputFailed, what);
            }
        }
        self.checks(plan, &row, t);
        self.keep_row(row);
    }

    fn keep_row(&mut self, row: Vec<f64>) {
        match self.keep {
            KeepRows::All => self.records.rows.push(row),
            KeepRows::None => {}
            KeepRows::AtMost(cap) => {
                if (self.rows - 1) % self.stride == 0 {
                    self.records.rows.push(row);
                    if self.records.rows.len() > cap.max(2) {
                        let mut i = 0;
                        self.records.rows.retain(|_| {
                            i += 1;
                            i % 2 == 1
                        });
                        self.stride *= 2;
                    }
                }
            }
        }
    }

    /// The k-joint figures of a row.
    fn figures(&mut self, plan: &RedundantPlan, row: &[f64]) {
        let at = |name: &str| self.names.iter().position(|c| c == name);
        let get = |name: &str| at(name).map_or(f64::NAN, |i| row[i]);
        for i in 0..plan.k() {
            if let Some(p) = columns::JOINT_TAU.position(&self.names, i + 1) {
                self.peak_tau[i] = nan_max(self.peak_tau[i], row[p].abs());
            }
            let q = get(&columns::JOINT_Q.name(i + 1));
            let (lo, hi) = plan.limits[i];
            self.min_limit_margin = self.min_limit_margin.min(q - lo).min(hi - q);
        }
        self.max_posture_error = nan_max(self.max_posture_error, get(columns::POSTURE_ERROR.name));
        self.min_sigma_j = self.min_sigma_j.min(get(columns::SIGMA_MIN_J.name));
        if get(columns::SATURATED.name) == 1.0 {
            self.saturated += 1;
        }
    }

    /// Joint limits, divergence and non-finite values at a row.
    fn checks(&mut self, plan: &RedundantPlan, row: &[f64], t: f64) {
        let q_at = |i: usize| {
            columns::JOINT_Q
                .position(&self.names, i + 1)
                .map(|p| row[p])
        };
        let outside = (0..plan.k()).find(|&i| {
            let (lo, hi) = plan.limits[i];
            q_at(i).is_some_and(|q| !(lo <= q && q <= hi))
        });
        if let Some(i) = outside {
            self.joint_limit_rows += 1;
            if plan.stop_at_limits {
                let (lo, hi) = plan.limits[i];
                let name = &plan.nominal.active_joints()[i];
                let q = q_at(i).unwrap_or(f64::NAN);
                let what = format!("t = {} s: joint '{name}' at {q} rad, outside its limits [{lo}, {hi}] (robot.position_limits = \"stop\")", Seconds(t));
                self.end(Status::JointLimit, what);
            }
        }
        let e = columns::EC1
            .position(&self.names)
            .map_or(f64::NAN, |i| row[i].hypot(row[i + 1]));
        let limit = *self
            .divergence_limit
            .get_or_insert_with(|| 1000.0 * plan.curve_extent.max(e));
        if !(e <= limit) || !row.iter().all(|v| v.is_finite()) {
            let what = format!("t = {} s: |e_c| = {e:.3e} beyond the divergence limit {limit:.3e} (or a value is not finite)", Seconds(t));
            self.end(Status::Diverged, what);
        }
    }
}

/// The boundary layer's epsilon (the kinematic law has none: no s columns).
fn epsilon(plan: &RedundantPlan) -> f64 {
    match plan.law {
        RedundantLaw::Cascade(o) => o.law.epsilon(),
        RedundantLaw::Kinematic { .. } => 0.0,
    }
}

/// max that keeps a NaN.
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The loop's start state (`[q0, qd0, x0]`, or `[q0, x0]` for the kinematic law) and the loop,
/// the controller's state from its defaults and `[initial]`.
pub(super) fn start<const N: usize>(
    plan: &RedundantPlan,
) -> Result<([f64; N], KLoop<'_>), ScenarioError> {
    let (k, xo) = (plan.k(), x_offset(plan));
    let ctrl = plan.controller()?;
    let mut pws = plan.plant.workspace();
    let y_plant = (plan.plant.position(&mut pws, &plan.q0))
        .map_err(|e| invalid("robot.q0", e.to_string()))?;
    let y_c = plan.camera.project(&y_plant);
    let y_nominal = (plan
        .nominal
        .position(&mut plan.nominal.workspace(), &plan.q0))
    .map_err(|e| invalid("robot.q0", e.to_string()))?;
    let x0 = match &ctrl {
        RedundantController::Cascade(c) => c.initial_state(0.0, &y_c, &y_nominal),
        RedundantController::Kinematic(l) => l.initial_state(0.0, &y_c),
    };
    let mut state = [0.0; N];
    state[..k].copy_from_slice(plan.q0.as_slice());
    if xo == 2 * k {
        state[k..2 * k].copy_from_slice(plan.qd0.as_slice());
    }
    state[xo..].copy_from_slice(&x0.to_array());
    crate::sim::build::initial_overrides(&plan.initial, &mut state[xo..])?;
    let lp = KLoop {
        plan,
        ctrl,
        pws,
        nws: plan.nominal.workspace(),
        evaluations: 0,
        y: y_plant,
        y_c,
        applied: DVector::zeros(k),
        v: Vector2::zeros(),
        clipped: false,
    };
    Ok((state, lp))
}

pub(super) fn run<const N: usize>(
    plan: &RedundantPlan,
    control: &RunControl,
    rows: Rows,
    wall: Instant,
) -> Result<RedundantOutcome, ScenarioError> {
    let (mut state, mut lp) = start::<N>(plan)?;
    let mut log = KLog::new(plan, rows)?;
    let run = &plan.run;
    let tol = Tolerances {
        rtol: run.rtol,
        atol: run.atol,
        max_step: run.max_step,
    };
    let mut method = Method::new(
        run.integrator,
        0.0,
        &state,
        tol,
        1e-5,
        run.rk4_step,
        [false; N],
    );
    let n = (run.duration * run.output_rate).round() as usize;
    let mut last_progress = Instant::now();
    for i in 0..=n {
        let t = if i == n {
            run.duration
        } else {
            i as f64 / run.output_rate
        };
        match sample(&mut lp, &mut method, &mut state, t, i == 0) {
            Ok(row) => log.take(plan, row, t),
            Err(h) => {
                halted(&mut log, h, t);
                break;
            }
        }
        lp.clipped = false;
        poll(control, &mut log, t / run.duration, &mut last_progress);
        if !log.running() {
            break;
        }
    }
    if let Some(k) = log.sink.as_deref_mut() {
        if let Err(e) = k.end() {
            let what = format!("writing the rows failed: {e}");
            log.end(Status::OutputFailed, what);
        }
    }
    let stats = method.stats();
    let summary = summarize(plan, &log, stats, lp.evaluations, wall);
    Ok(RedundantOutcome {
        records: log.records,
        summary,
    })
}

/// Advances the loop to the output time `t` (but for the first row) and makes its row, the
/// loop evaluated once more there (a row's signals are those of the accepted state).
fn sample<const N: usize>(
    lp: &mut KLoop,
    method: &mut Method<N>,
    state: &mut [f64; N],
    t: f64,
    first: bool,
) -> Result<Vec<f64>, Halt> {
    if !first {
        let mut f = |t: f64, s: &[f64], ds: &mut [f64]| lp.rhs(t, s, ds);
        method.advance_to(t, state, &mut f)?;
    }
    let mut ds = [0.0; N];
    lp.rhs(t, state, &mut ds)?;
    lp.row(t, state, lp.plan.n_params)
}

/// Ctrl-C and the progress callback (at most every 0.1 s) after a row, `done` the fraction.
pub(super) fn poll(control: &RunControl, log: &mut KLog, done: f64, last: &mut Instant) {
    if control
        .cancel
        .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    {
        let t = log.t_end;
        log.end(
            Status::Interrupted,
            format!("interrupted at t = {} s", Seconds(t)),
        );
    }
    if let Some(p) = control
        .progress
        .filter(|_| last.elapsed().as_secs_f64() > 0.1)
    {
        p(done);
        *last = Instant::now();
    }
}

/// A stop inside the integration, in the log.
pub(super) fn halted(log: &mut KLog, h: Halt, t: f64) {
    match h {
        Halt::Singular(at) => {
            let what = format!(
                "t = {} s: the nominal J's smallest singular value {:.3e} is below robot.singularity_threshold",
                Seconds(at.t),
                at.value
            );
            log.singular = Some(at);
            log.end(Status::Singular, what);
        }
        Halt::Failed(what) => log.end(Status::Diverged, what),
        Halt::Stalled => log.end(
            Status::Stalled,
            format!("sim.max_evaluations spent before t = {} s", Seconds(t)),
        ),
        Halt::Underflow(u) => log.end(
            Status::Stalled,
            format!("step underflow at t = {} s (h = {:.3e})", Seconds(u.t), u.h),
        ),
    }
}

pub(super) fn summarize(
    plan: &RedundantPlan,
    log: &KLog,
    stats: crate::ode::Stats,
    evaluations: u64,
    wall: Instant,
) -> RedundantSummary {
    let tally = &log.tally;
    let (final_ec, peak_ec, max_last, rms) = tally.error_figures();
    let tolerance = plan
        .run
        .tracking_tolerance
        .unwrap_or_else(|| tally.default_tolerance());
    let saturated_fraction = log.saturated as f64 / (log.rows.max(1) as f64);
    let verdict = if log.status != Status::Completed {
        Verdict::Failed
    } else if max_last <= tolerance && saturated_fraction <= 0.5 {
        Verdict::Tracked
    } else {
        Verdict::NotTracking
    };
    let theta_final = tally.final_theta().to_vec();
    let theta_error = (theta_final.iter().zip(&plan.theta_star))
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    RedundantSummary {
        scenario: plan.name.clone(),
        form: if plan.is_kinematic() {
            "kinematic"
        } else {
            "cascade"
        }
        .into(),
        status: log.status,
        message: log.message.clone(),
        duration: plan.run.duration,
        t_end: log.t_end,
        rows: log.rows,
        verdict,
        tracking_tolerance: tolerance,
        joint_limit_rows: log.joint_limit_rows,
        saturated_fraction,
        final_ec_norm: final_ec,
        peak_ec_norm: peak_ec,
        max_ec_norm_last_quarter: max_last,
        rms_ec: rms,
        peak_tau: (!plan.is_kinematic()).then(|| log.peak_tau.iter().copied().fold(0.0, nan_max)),
        peak_rho: tally.peak_rho(),
        boundary_layer_entry: tally.boundary_layer_entry(),
        theta_final,
        theta_star: plan.theta_star.clone(),
        theta_error,
        saturated_samples: log.saturated,
        singular: log.singular.clone(),
        steps: stats.accepted,
        rejected_steps: stats.rejected,
        evaluations,
        min_step: if stats.min_step.is_finite() {
            stats.min_step
        } else {
            0.0
        },
        wall_seconds: wall.elapsed().as_secs_f64(),
        integrator: plan.run.integrator.name().into(),
        coordinates: "joint".into(),
        image_velocity: if plan.is_kinematic() { "none" } else { "model" }.into(),
        model_files: plan.files.clone(),
        warnings: plan.warnings.iter().chain(&log.warnings).cloned().collect(),
        active_joints: plan.nominal.active_joints().to_vec(),
        min_limit_margin: log.min_limit_margin,
        max_posture_error: log.max_posture_error,
        min_sigma_j: log.min_sigma_j,
        peak_tau_per_joint: log.peak_tau.clone(),
        dropped_frames: log.dropped,
        outlier_frames: log.frames.outliers,
        watchdog: log.frames.watchdog.clone(),
        figures: "not drawn".into(),
    }
}

/// summary.json and scenario.toml of a k-joint run (after its trajectory.csv, whose result is
/// `csv`): a trajectory that could not be finished makes the run "output_failed" with the
/// error, the summary still written. Returns the files written.
pub fn write_redundant_data(
    out: &std::path::Path,
    plan: &RedundantPlan,
    summary: &mut RedundantSummary,
    csv: std::io::Result<std::path::PathBuf>,
) -> Result<Vec<std::path::PathBuf>, Box<dyn std::error::Error>> {
    if let Err(e) = &csv {
        let what = format!("writing the rows failed: {e}");
        if summary.status == Status::Completed {
            summary.status = Status::OutputFailed;
            summary.verdict = Verdict::Failed;
            summary.message = Some(what);
        }
    }
    let json = crate::sim::output::write_atomic(out, "summary.json", |w| {
        serde_json::to_writer_pretty(&mut *w, &*summary).map_err(std::io::Error::other)?;
        writeln!(w)
    });
    let toml = crate::sim::output::write_atomic(out, "scenario.toml", |w| {
        writeln!(
            w,
            "# The scenario of this run as it ran (overrides applied, URDF paths resolved)."
        )?;
        w.write_all(plan.scenario_toml.as_bytes())
    });
    Ok(vec![csv?, json?, toml?])
}
