//! The run log every driver writes into: the records, how the run ended (status, message,
//! where it stopped), the counters, the divergence, cancellation and progress checks, and the
//! summary made from them.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::closed_loop::{ClosedLoop, LoopError, Signals};
use super::columns::{ExperimentSignals, Layout, RowInput};
use super::plan::{Driver, Plan, RunSettings};
use super::scenario::ScenarioError;
use super::seconds::Seconds;
use super::tally::Tally;
use crate::ode::Stats;
use crate::records::Records;

/// The state coordinates the integrator works in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Coordinates {
    /// s of (28) in place of the joint velocities (cascade only).
    Sliding,
    /// The loop's own state (q, qd, ...).
    Joint,
}

/// Why and when a run left sliding coordinates.
#[derive(Clone, Debug, Serialize)]
pub struct CoordinateSwitch {
    /// The output sample the run continued from in joint coordinates.
    pub t: f64,
    pub reason: String,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Completed,
    Singular,
    Diverged,
    Interrupted,
    /// The evaluation budget ran out before the end (`sim.max_evaluations`).
    Stalled,
    /// An active joint left its URDF position range (`robot.position_limits = "stop"`).
    JointLimit,
    /// The rows could not be written (the disk is full, the file was removed, ...); the rows
    /// before the failure are kept.
    OutputFailed,
}

/// The word serde writes for a unit variant: messages print what summary.json says.
fn serde_word(v: impl Serialize, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    let word = serde_json::to_value(v).map_err(|_| std::fmt::Error)?;
    f.write_str(word.as_str().unwrap_or_default())
}

/// `completed`, `joint_limit`, ...: summary.json's `status`.
impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        serde_word(self, f)
    }
}

/// `tracked`, `not_tracking`, `failed`: summary.json's `verdict`.
impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        serde_word(self, f)
    }
}

/// Where a singular run stopped: the configuration `q` that was met, with its time `t` (in
/// the continuous mode an integrator's evaluation, which may lie after the last output row).
#[derive(Clone, Debug, Serialize)]
pub struct SingularAt {
    pub t: f64,
    pub q: [f64; 2],
    pub value: f64,
}

/// Whether a run did what it was for (see [`Summary::verdict`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Completed, last-quarter max |e_c| within the tolerance, at most half the rows saturated.
    Tracked,
    /// Completed and tracked as `Tracked` says, but its torque chatters: summary.json's
    /// `chattering` above [`super::chatter::CHATTER_THRESHOLD`] (see [`super::chatter`]).
    TrackedChattering,
    /// Completed, but the error or the saturation says it did not track.
    NotTracking,
    /// Did not complete (see `status`).
    Failed,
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
    /// Tracked / not tracking / failed: `status` says whether the run ended; this says whether
    /// it worked, against `tracking_tolerance` and `saturated_fraction`.
    pub verdict: Verdict,
    /// The tolerance the verdict used (image units; `sim.tracking_tolerance` or a tenth of the
    /// desired curve's extent, at least a thousandth of the peak |e_c|).
    pub tracking_tolerance: f64,
    /// Rows with an active joint outside its URDF position limits.
    pub joint_limit_rows: usize,
    /// The fraction of rows (continuous: at the sample or since the previous row) or
    /// controller ticks (sampled) that saturated.
    pub saturated_fraction: f64,
    /// mean |tau_k - tau_(k-1)| / max |tau_k| over the controller's ticks (sampled; else over
    /// the rows): above [`super::chatter::CHATTER_THRESHOLD`] a run that tracked is
    /// `tracked_chattering` (see [`super::chatter`]). None without two torques.
    pub chattering: Option<f64>,
    /// The true image error |y_c - y*_c| (the camera on the plant), not the measured one.
    /// `max_ec_norm_last_quarter` is over the last quarter of the time simulated (t >= 0.75
    /// t_end), also for a run that stopped early.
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
    /// Frames the controller dropped at its gate (`servo.frame_gate`).
    pub outlier_frames: u64,
    /// When the stale-frame watchdog held the robot (`servo.max_frame_age`; sampled mode).
    pub watchdog: Vec<WatchdogEvent>,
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
    /// The URDF files used (absolute paths or `built-in:NAME`) with their FNV-1a 64
    /// fingerprints.
    pub model_files: super::closed_loop::ModelFiles,
    /// What the build noticed (the URDFs' warnings, a start near a singularity).
    pub warnings: Vec<String>,
    /// The controller's own signals that are columns (an adaptive inner law's estimates
    /// pi-hat), each with its last value and the plant's true value (the plant's base
    /// parameters through the law's regressor: see `TaskRegressor::base_parameters_of`).
    /// Absent when the controller has none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub estimates: Vec<Estimate>,
}

/// One of the controller's own signals at the end of a run, beside the plant's value of what
/// it estimates.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    /// Its column in trajectory.csv.
    pub column: String,
    /// Its value in the last row.
    pub final_value: f64,
    /// The plant's true value (none when the plant is not the scenario's URDF plant, or the
    /// signal estimates nothing of it).
    pub plant: Option<f64>,
}

/// The controller's own signals at the end of the run beside the plant's true values.
fn estimates(lp: &ClosedLoop, log: &RunLog) -> Vec<Estimate> {
    let own = log.layout.own();
    if own.is_empty() {
        return Vec::new();
    }
    let truth = lp
        .plant
        .urdf()
        .and_then(|p| lp.controller.own_signal_truth(p.task.model()))
        .filter(|v| v.len() == own.len());
    own.iter()
        .zip(&log.last_own)
        .enumerate()
        .map(|(i, (info, &final_value))| Estimate {
            column: info.name.clone(),
            final_value,
            plant: truth.as_ref().map(|v| v[i]),
        })
        .collect()
}

/// One engagement of the controller's stale-frame watchdog: the tick it engaged at, and the
/// tick a valid frame resumed the servo at (none if the run ended first).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WatchdogEvent {
    pub engaged: f64,
    pub resumed: Option<f64>,
}

/// The controller's gate drops and watchdog engagements over a run (the two-joint and the
/// k-joint sampled drivers').
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameWatch {
    /// Frames dropped at the gate since the reset (the controller's count).
    pub outliers: u64,
    pub watchdog: Vec<WatchdogEvent>,
}

impl FrameWatch {
    /// After a discrete update at `t` whose controller reports `watchdog` (holding) and
    /// `outliers` (its gate's count): a watchdog event when the watchdog engaged or released.
    pub fn watch(&mut self, t: f64, watchdog: bool, outliers: u64) {
        self.outliers = outliers;
        let open = self.watchdog.last().is_some_and(|e| e.resumed.is_none());
        if watchdog && !open {
            self.watchdog.push(WatchdogEvent {
                engaged: t,
                resumed: None,
            });
        } else if !watchdog && open {
            if let Some(e) = self.watchdog.last_mut() {
                e.resumed = Some(t);
            }
        }
    }
}

/// The outcome of a run: records and summary, whatever the status.
pub struct SimOutcome {
    pub records: Records,
    pub summary: Summary,
}

/// Which of a run's rows stay in memory (every row reaches the summary's figures and the
/// [`RowSink`] whatever this says).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeepRows {
    /// Every row (at most [`MAX_ROWS_IN_MEMORY`]).
    All,
    /// Evenly spaced rows, at most this many (enough for figures of a run streamed to disk).
    AtMost(usize),
    /// None (a sweep needs only the summary).
    None,
}

/// The most rows a run may hold in memory ([`KeepRows::All`]): about 0.5 GB of Section V rows.
pub const MAX_ROWS_IN_MEMORY: f64 = 2e6;

/// Where a run's rows are written as they are made (a CSV file, for example), so a long run
/// needs no memory for them. An error ends the run with [`Status::OutputFailed`].
pub trait RowSink {
    /// Called once, before the first row, with the column names.
    fn begin(&mut self, columns: &[String]) -> std::io::Result<()>;
    /// One row, in time order. A sink that writes in the background may report here the
    /// error of an earlier row.
    fn row(&mut self, row: &[f64]) -> std::io::Result<()>;
    /// Called once when the run is over, before its summary: every row handed over is written
    /// by the time this returns (or its error is returned).
    fn end(&mut self) -> std::io::Result<()> {
        Ok(())
    }
    /// A limit a later step applies to what this sink writes (checked, with the 1 GiB of
    /// [`super::preflight::check_trajectory_size`], before the run starts). Default: none.
    fn byte_limit(&self) -> Option<super::preflight::ByteLimit> {
        None
    }
}

/// What happens to a run's rows: how many stay in memory and where they are streamed.
pub struct Rows<'a> {
    pub keep: KeepRows,
    pub sink: Option<&'a mut dyn RowSink>,
}

impl Rows<'_> {
    /// Every row in memory, none streamed (what [`super::simulate`] does).
    pub fn in_memory() -> Self {
        Self {
            keep: KeepRows::All,
            sink: None,
        }
    }
}

/// Hooks of a run: a progress callback (fraction done) and a cancellation flag.
#[derive(Default)]
pub struct RunControl<'a> {
    pub progress: Option<&'a dyn Fn(f64)>,
    pub cancel: Option<&'a AtomicBool>,
}

/// What every driver records: the rows, how the run ended and the counters.
pub struct RunLog<'a> {
    /// The run's columns ([`super::columns`]).
    pub layout: Layout,
    /// The rows kept in memory (see [`KeepRows`]).
    pub records: Records,
    /// The controller's own signals in the last row ([`Layout::own`]).
    last_own: Vec<f64>,
    /// The summary's figures over every row.
    pub tally: Tally,
    pub status: Status,
    pub message: Option<String>,
    pub singular: Option<SingularAt>,
    pub saturated: usize,
    pub dropped: usize,
    /// The controller's gate drops and watchdog engagements (see [`RunLog::watch`]).
    pub frames: FrameWatch,
    /// Rows with an active joint outside its URDF position limits.
    pub joint_limit_rows: usize,
    /// `robot.position_limits = "stop"`.
    stop_at_limits: bool,
    /// The integrators' counters.
    pub stats: Stats,
    /// The time the run reached.
    pub t_end: f64,
    /// When the run started (for the wall time).
    pub started: Instant,
    /// `sim.divergence_limit`, or 1000 times the larger of the desired curve's extent and
    /// |e_c| at the first row, set once the first row is in (never the image coordinates
    /// themselves: an image origin at the start point would make the limit tiny).
    divergence_limit: Option<f64>,
    /// The desired curve's extent in the image ([`super::scenario::ReferenceSection::extent`]).
    curve_extent: f64,
    last_progress: Instant,
    keep: KeepRows,
    /// Under [`KeepRows::AtMost`], every `stride`-th row is kept.
    stride: usize,
    sink: Option<&'a mut dyn RowSink>,
    /// The rows the sink took without an error and the last one's time.
    on_disk: (usize, f64),
    /// After the sink failed: `on_disk` then, what the summary's `rows` and `t_end` say (the
    /// rows on disk, not those simulated).
    written: Option<(usize, f64)>,
    /// The chattering figure's sums ([`super::chatter`]): fed per controller tick by the
    /// sampled driver (`chatter_per_tick`), else per row.
    pub chatter: super::chatter::Chatter,
    chatter_per_tick: bool,
}

impl<'a> RunLog<'a> {
    /// An empty log of a run of `plan` with the columns `layout` that started at `started`,
    /// its rows going where `rows` says. Errors if the sink cannot start, or if
    /// [`KeepRows::All`] would hold more than [`MAX_ROWS_IN_MEMORY`].
    pub fn new(
        layout: Layout,
        plan: &Plan,
        started: Instant,
        rows: Rows<'a>,
    ) -> Result<Self, ScenarioError> {
        let (run, settings) = (&plan.run, &plan.summary);
        let expected = run.duration * run.output_rate;
        if rows.keep == KeepRows::All && expected > MAX_ROWS_IN_MEMORY {
            return Err(ScenarioError::Invalid {
                key: "sim.output_rate".into(),
                reason: format!(
                    "rows (sim.duration * sim.output_rate) = {expected:.3e}, more than the \
                     {MAX_ROWS_IN_MEMORY:.0e} a run may hold in memory (the CLI streams them to \
                     disk and may take more)"
                ),
            });
        }
        let mut sink = rows.sink;
        let columns = layout.names().to_vec();
        if let Some(k) = sink.as_deref_mut() {
            let allow = plan.output.allow_large_trajectory;
            super::preflight::check_trajectory_size(run, allow, &columns, k.byte_limit())?;
            k.begin(&columns).map_err(ScenarioError::Output)?;
        }
        Ok(Self {
            tally: Tally::new(&columns, layout.n_params(), settings.epsilon),
            last_own: vec![f64::NAN; layout.own().len()],
            layout,
            stats: Stats::default(),
            joint_limit_rows: 0,
            stop_at_limits: settings.stop_at_limits,
            t_end: 0.0,
            started,
            records: Records::new(columns),
            status: Status::Completed,
            message: None,
            singular: None,
            saturated: 0,
            dropped: 0,
            frames: FrameWatch::default(),
            divergence_limit: run.divergence_limit,
            curve_extent: settings.curve_extent,
            last_progress: Instant::now(),
            keep: rows.keep,
            stride: 1,
            sink,
            on_disk: (0, 0.0),
            written: None,
            chatter: Default::default(),
            chatter_per_tick: run.driver == Driver::Sampled,
        })
    }

    /// After a discrete update at `t` with the controller's diagnostics `d`: the gate's count,
    /// and a watchdog event when the watchdog engaged or released.
    pub fn watch(&mut self, t: f64, d: &crate::control::Diagnostics) {
        self.frames.watch(t, d.watchdog, d.outliers);
    }

    /// Rows made so far (kept or not).
    pub fn rows(&self) -> usize {
        self.tally.rows()
    }

    /// The row at time `t` of the loop's signals `sig` (and the experiment's `experiment`),
    /// with `controller`'s own signals, in the log's [`Layout`].
    pub fn row(
        &self,
        t: f64,
        sig: &Signals,
        experiment: Option<&ExperimentSignals>,
        controller: &dyn crate::control::Controller,
    ) -> Vec<f64> {
        let input = RowInput { t, sig, experiment };
        self.layout.row(&input, controller)
    }

    /// Hands a row to the tally and the sink, and keeps it if [`KeepRows`] says so.
    fn take(&mut self, row: Vec<f64>, t: f64) {
        let index = self.tally.rows();
        self.tally.push(&row);
        if let Some(own) = row.len().checked_sub(self.last_own.len()) {
            self.last_own.copy_from_slice(&row[own..]);
        }
        if let Some(k) = self.sink.as_deref_mut() {
            match k.row(&row) {
                Ok(()) => self.on_disk = (index + 1, t),
                Err(e) => self.output_failed(t, e),
            }
        }
        match self.keep {
            KeepRows::All => self.records.rows.push(row),
            KeepRows::None => {}
            KeepRows::AtMost(cap) => {
                if index % self.stride == 0 {
                    self.records.rows.push(row);
                    if self.records.rows.len() > cap.max(2) {
                        // Keep every other kept row: the rows kept stay evenly spaced.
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

    /// Ends the run on a sink's error, found at time `t` (the sink's message may name an
    /// earlier row).
    fn output_failed(&mut self, t: f64, e: std::io::Error) {
        self.sink = None;
        self.written = Some(self.on_disk);
        let what = format!("t = {} s: writing the rows failed: {e}", Seconds(t));
        if self.running() {
            self.status = Status::OutputFailed;
            self.message = Some(what);
        } else {
            // The run had already ended for another reason: that stays its status.
            let before = self.message.take().unwrap_or_default();
            self.message = Some(format!("{before}; then {what}"));
        }
    }

    /// Lets the sink write out every row it was handed ([`RowSink::end`]); the drivers call
    /// this once, after the last row.
    pub fn end_rows(&mut self) {
        if let Some(k) = self.sink.as_deref_mut() {
            if let Err(e) = k.end() {
                self.output_failed(self.t_end, e);
            }
        }
        self.sink = None;
    }

    pub fn running(&self) -> bool {
        self.status == Status::Completed
    }

    /// Ends the run on a fault at time `t` (the last output row's in the continuous mode; a
    /// singular configuration met by an evaluation after it is reported at that evaluation's
    /// time, the time of its `q`).
    pub fn fail(&mut self, e: &LoopError, t: f64) {
        let t = match e {
            LoopError::Singular { t: Some(at), .. } => *at,
            _ => t,
        };
        self.message = Some(format!("t = {} s: {e}", Seconds(t)));
        self.status = match e {
            LoopError::Singular { q, value, .. } => {
                self.singular = Some(SingularAt {
                    t,
                    q: *q,
                    value: *value,
                });
                Status::Singular
            }
            LoopError::Interrupted { .. } => Status::Interrupted,
            LoopError::Stalled { .. } => Status::Stalled,
            LoopError::JointLimit { .. } => Status::JointLimit,
            _ => Status::Diverged,
        };
    }

    /// Appends a row, ending the run if the true image error has diverged or (with
    /// `robot.position_limits = "stop"`) `limit` says a joint left its range.
    pub fn push_checked(&mut self, row: Vec<f64>, t: f64, sig: &Signals, limit: Option<LoopError>) {
        self.push(row, t, sig);
        if let Some(e) = limit {
            self.joint_limit_rows += 1;
            if self.stop_at_limits && self.running() {
                self.fail(&e, t);
            }
        }
    }

    /// Appends a row, ending the run if the true image error has diverged.
    pub fn push(&mut self, row: Vec<f64>, t: f64, sig: &Signals) {
        self.take(row, t);
        if !self.chatter_per_tick {
            self.chatter.push(&sig.tau);
        }
        if !self.running() {
            return;
        }
        let e_c = sig.e_c.norm();
        let limit = *self.divergence_limit.get_or_insert_with(|| {
            let scale = self.curve_extent.max(e_c);
            1e3 * if scale > 0.0 { scale } else { 1.0 }
        });
        if !e_c.is_finite() || e_c > limit {
            self.status = Status::Diverged;
            self.message = Some(format!(
                "t = {} s: |e_c| = {e_c:.3e} exceeds the divergence limit {limit:.3e} \
                 (sim.divergence_limit)",
                Seconds(t)
            ));
        }
    }

    /// Honours the cancellation flag and reports progress (at most every 100 ms).
    pub fn poll(&mut self, control: &RunControl, t: f64, duration: f64) {
        if control.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) && self.running() {
            self.status = Status::Interrupted;
            self.message = Some(format!("interrupted at t = {} s", Seconds(t)));
        }
        if let Some(p) = control.progress {
            if self.last_progress.elapsed().as_millis() >= 100 {
                p(t / duration);
                self.last_progress = Instant::now();
            }
        }
    }
}

/// The verdict, the tolerance it used and the saturated fraction.
fn judge(run: &RunSettings, log: &RunLog, max_last: f64) -> (Verdict, f64, f64) {
    let tolerance = run
        .tracking_tolerance
        .unwrap_or_else(|| log.tally.default_tolerance());
    let counted = if run.driver == Driver::Sampled {
        (run.duration / run.control_period).round() + 1.0
    } else {
        log.rows() as f64
    };
    let saturated_fraction = log.saturated as f64 / counted.max(1.0);
    let chatters = log
        .chatter
        .figure()
        .is_some_and(|c| c > super::chatter::CHATTER_THRESHOLD);
    let verdict = if log.status != Status::Completed {
        Verdict::Failed
    } else if max_last <= tolerance && saturated_fraction <= 0.5 {
        if chatters {
            Verdict::TrackedChattering
        } else {
            Verdict::Tracked
        }
    } else {
        Verdict::NotTracking
    };
    (verdict, tolerance, saturated_fraction)
}

/// The summary of a run of `plan` from its log; the plan's `theta_unit` divides theta-hat's
/// ideal (the experiment's commands are in `cartesian_unit`s, e.g. mm/s, so theta-hat is in
/// mm/px).
pub fn summarize(plan: &Plan, lp: &ClosedLoop, log: &RunLog) -> Summary {
    let (run, theta_unit) = (&plan.run, plan.summary.theta_unit);
    let tally = &log.tally;
    let (final_ec, peak_ec, max_last, rms) = tally.error_figures();
    let (verdict, tolerance, saturated_fraction) = judge(run, log, max_last);
    let theta_final = tally.final_theta().to_vec();
    let theta_star: Vec<f64> = lp.theta_star().iter().map(|x| x / theta_unit).collect();
    let theta_error = theta_final
        .iter()
        .zip(&theta_star)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let image_velocity = if lp.is_cascade() {
        plan.summary.image_velocity
    } else {
        "none"
    };
    let stats = &log.stats;
    Summary {
        scenario: plan.name.clone(),
        status: log.status,
        verdict,
        tracking_tolerance: tolerance,
        saturated_fraction,
        chattering: log.chatter.figure(),
        joint_limit_rows: log.joint_limit_rows,
        message: log.message.clone(),
        duration: run.duration,
        t_end: log.written.map_or(log.t_end, |w| w.1),
        rows: log.written.map_or(log.rows(), |w| w.0),
        final_ec_norm: final_ec,
        peak_ec_norm: peak_ec,
        max_ec_norm_last_quarter: max_last,
        rms_ec: rms,
        peak_tau: tally.peak_tau(),
        peak_rho: tally.peak_rho(),
        boundary_layer_entry: lp
            .is_cascade()
            .then(|| tally.boundary_layer_entry())
            .flatten(),
        theta_final,
        theta_star,
        theta_error,
        saturated_samples: log.saturated,
        dropped_frames: log.dropped,
        outlier_frames: log.frames.outliers,
        watchdog: log.frames.watchdog.clone(),
        singular: log.singular.clone(),
        steps: stats.accepted,
        rejected_steps: stats.rejected,
        evaluations: stats.evaluations,
        min_step: if stats.min_step.is_finite() {
            stats.min_step
        } else {
            0.0
        },
        wall_seconds: log.started.elapsed().as_secs_f64(),
        // The sampled loop and the experiment step the plant with fixed-step RK4 between ticks.
        integrator: if run.driver == Driver::Continuous {
            run.integrator.name().into()
        } else {
            "rk4".into()
        },
        coordinates: None,
        coordinate_switch: None,
        image_velocity: image_velocity.into(),
        model_files: lp.files.clone(),
        warnings: lp.warnings.clone(),
        estimates: estimates(lp, log),
    }
}
