//! Robustness sweeps: many simulations of one scenario with some keys varied over grids or
//! random draws ([`spec`]), run in parallel on worker threads of its own, one row per run ([`SweepRow`]), written as
//! `sweep.csv` with a `sweep.json` that says what was run and whether every run finished.
//!
//! A run's values depend on the spec, the seed and its index only, and rows are written in
//! index order, so the CSV is the same whatever the thread count, and the CSVs of the shards of
//! a sweep (`--shard I/N`) concatenate, in order, to the unsharded one (apart from the
//! `wall_seconds` column). A refused or failed run is a row with its status and message.
//!
//! ```
//! use iivs::sweep::{run_sweep, BaseScenario, Shard, SweepOptions, SweepSpec, Vary};
//!
//! let base = BaseScenario::embedded(vec!["sim.duration=2".into()]);
//! let spec = SweepSpec::new(vec![Vary::parse("camera.phi=-0.5:0.5:3").unwrap()], 1, 7).unwrap();
//! let out = run_sweep(&base, &spec, Shard::whole(), &SweepOptions::default());
//! assert_eq!(out.rows.len(), 3);
//! assert!(out.rows.iter().all(|r| r.status == "completed"));
//! ```

pub mod spec;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::sim::scenario::{AnyScenario, RedundantScenario};
use crate::sim::{self, KeepRows, Rows, RunControl, Scenario};
pub use spec::{Range, Shard, SpecError, SweepSpec, Vary};

/// The scenario every run starts from: its text, where it came from (relative URDF paths are
/// resolved against its folder) and the `--set` overrides common to every run.
#[derive(Clone, Debug)]
pub struct BaseScenario {
    pub text: String,
    pub path: Option<PathBuf>,
    pub sets: Vec<String>,
}

impl BaseScenario {
    /// The embedded Section V scenario with these overrides.
    pub fn embedded(sets: Vec<String>) -> Self {
        Self {
            text: sim::DEFAULT_SCENARIO.to_string(),
            path: None,
            sets,
        }
    }

    /// A scenario file (read once, with the input size limit) with these overrides.
    pub fn from_file(path: &std::path::Path, sets: Vec<String>) -> std::io::Result<Self> {
        let text = crate::files::read_text_limited(path, crate::files::MAX_INPUT_BYTES)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        Ok(Self {
            text,
            path: Some(path.to_path_buf()),
            sets,
        })
    }

    /// The two-joint scenario of one run: the common overrides, then the run's own (a run
    /// of three or more joints is refused: see [`BaseScenario::any_scenario`]).
    pub fn scenario(&self, run_sets: &[String]) -> Result<Scenario, sim::ScenarioError> {
        let (origin, sets) = self.origin_and_sets(run_sets);
        let mut s = Scenario::parse(&self.text, &origin, &sets)?;
        s.origin = self.path.clone();
        Ok(s)
    }

    /// The scenario of one run, of either path: two joints, or three or more (a run's
    /// `robot.active_joints` may be varied between the two).
    pub fn any_scenario(&self, run_sets: &[String]) -> Result<AnyScenario, sim::ScenarioError> {
        let (origin, sets) = self.origin_and_sets(run_sets);
        let mut any = AnyScenario::parse(&self.text, &origin, &sets)?;
        match &mut any {
            AnyScenario::Planar(s) => s.origin = self.path.clone(),
            AnyScenario::Redundant(r) => r.common.origin = self.path.clone(),
        }
        Ok(any)
    }

    /// Where the text came from, and every override of a run.
    fn origin_and_sets(&self, run_sets: &[String]) -> (String, Vec<String>) {
        let mut sets = self.sets.clone();
        sets.extend_from_slice(run_sets);
        let origin = self
            .path
            .as_ref()
            .map_or("embedded default scenario".into(), |p| {
                p.display().to_string()
            });
        (origin, sets)
    }

    /// The FNV-1a 64 fingerprint of every input of the sweep's runs but the spec (which
    /// `sweep.json` holds whole): the iivs version, the scenario text, the common overrides
    /// and the [`BaseScenario::inputs`] (the model files' contents). Shards of one sweep share
    /// it; a shard run against an edited URDF or by another iivs does not.
    pub fn fingerprint(&self, spec: &SweepSpec) -> String {
        let mut parts = vec![self.text.clone(), self.sets.join("\n")];
        parts.extend(self.inputs(spec));
        crate::files::fnv1a64(&parts.join("\u{1f}"))
    }

    /// What the runs read besides the scenario text, one line each: the iivs version, then
    /// each model file as `KEY=PATH FNV-1a-64` (`robot.urdf`, `robot.plant_urdf`, and every
    /// file a `--vary` list of those keys names), resolved as the runs resolve them (from the
    /// first of the first 64 runs whose scenario parses, else the base).
    pub fn inputs(&self, spec: &SweepSpec) -> Vec<String> {
        let mut out = vec![format!("iivs {}", env!("CARGO_PKG_VERSION"))];
        let common = |a: AnyScenario| match a {
            AnyScenario::Planar(s) => *s,
            AnyScenario::Redundant(r) => r.common,
        };
        let parsed = (0..spec.runs().min(64))
            .find_map(|k| self.any_scenario(&spec.sets(k)).ok())
            .or_else(|| self.any_scenario(&[]).ok())
            .map(common);
        let Some(s) = parsed else {
            out.push("models: no run's scenario parses".into());
            return out;
        };
        let mut files: Vec<(&str, String)> = vec![("robot.urdf", s.robot.urdf.clone())];
        files.extend(s.robot.plant_urdf.clone().map(|p| ("robot.plant_urdf", p)));
        for v in &spec.vary {
            let key = match v.key.as_str() {
                "robot.urdf" => "robot.urdf",
                "robot.plant_urdf" => "robot.plant_urdf",
                _ => continue,
            };
            if let Range::List(items) = &v.range {
                let path = |i: &String| toml::from_str::<toml::Value>(&format!("v = {i}")).ok();
                files.extend(items.iter().filter_map(path).filter_map(|t| {
                    t.get("v")
                        .and_then(|x| x.as_str())
                        .map(|p| (key, p.to_string()))
                }));
            }
        }
        out.extend(
            files
                .into_iter()
                .map(|(key, p)| match s.read_urdf(key, &p) {
                    Ok(u) => format!("{key}={} {}", u.origin, u.fnv1a64),
                    Err(e) => format!("{key}={p} unreadable: {e}"),
                }),
        );
        out
    }
}

/// One run of a sweep: its values and what came of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    pub run: usize,
    /// The varied keys' values (TOML), in the spec's order.
    pub values: Vec<String>,
    /// The run's status (`completed`, `singular`, ...), `refused` (the scenario was refused
    /// before starting) or `panicked`.
    pub status: String,
    /// `tracked`, `not_tracking` or `failed` (empty when refused).
    pub verdict: String,
    pub max_ec_last_quarter: f64,
    pub rms_ec: f64,
    pub final_ec: f64,
    pub peak_tau: f64,
    /// |theta-hat - theta^*| at the end.
    pub theta_error: f64,
    pub saturated_fraction: f64,
    /// Condition (15) and the certificate of (55)-(62) for the run's camera and gains (None
    /// when the scenario was refused before they could be checked).
    pub condition15: Option<bool>,
    pub certificate: Option<bool>,
    pub steps: u64,
    pub evaluations: u64,
    pub wall_seconds: f64,
    /// Where the run's controller took dy_c/dt from (`model`, `frames` or `sensor`, the
    /// scenario's `servo.image_velocity` with "auto" resolved by `sim.mode`; `none` for a form
    /// without the cascade's law; empty when refused): a sweep's figures depend on it (issue 32).
    pub image_velocity: String,
    pub message: String,
}

impl SweepRow {
    fn refused(run: usize, values: Vec<String>, status: &str, message: String) -> Self {
        Self {
            run,
            values,
            status: status.into(),
            verdict: String::new(),
            max_ec_last_quarter: f64::NAN,
            rms_ec: f64::NAN,
            final_ec: f64::NAN,
            peak_tau: f64::NAN,
            theta_error: f64::NAN,
            saturated_fraction: f64::NAN,
            condition15: None,
            certificate: None,
            steps: 0,
            evaluations: 0,
            wall_seconds: 0.0,
            image_velocity: String::new(),
            message,
        }
    }
}

/// Threads, cancellation, progress and the row sink of [`run_sweep`].
#[derive(Default)]
pub struct SweepOptions<'a> {
    /// Worker threads (default: `RAYON_NUM_THREADS`, else all cores); no more than the shard's
    /// runs and [`MAX_THREADS`] are started.
    pub threads: Option<usize>,
    /// Set it to stop: runs not started are skipped, runs under way stop and are dropped.
    pub cancel: Option<&'a AtomicBool>,
    /// Called after each run with (runs done, runs in the shard).
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Given every row in run order as soon as the runs before it have finished (`iivs sweep`
    /// appends it to `sweep.csv`): rows that finish early wait in a reorder buffer of at most
    /// [`REORDER_ROWS`] runs ahead of the oldest unfinished one (a worker waits before starting
    /// a run further ahead). An error stops the sweep: no run starts after it, and it is
    /// returned in [`SweepOutcome::sink_error`].
    pub sink: Option<RowSink<'a>>,
    /// Runs (indices of the sweep) not to run: their rows exist already (`iivs sweep
    /// --resume`). They give no row and count as done for [`SweepOutcome::complete`].
    pub skip: Option<&'a (dyn Fn(usize) -> bool + Sync)>,
}

/// Where [`run_sweep`] hands each row (see [`SweepOptions::sink`]).
pub type RowSink<'a> = &'a (dyn Fn(&SweepRow) -> std::io::Result<()> + Sync);

/// How far ahead of the oldest unfinished run a sweep starts runs (the reorder buffer's bound).
pub const REORDER_ROWS: usize = 1024;

/// The rows of a sweep (or shard) and whether every run finished.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    /// The rows handed to the sink (all of them, in run order).
    pub rows: Vec<SweepRow>,
    /// The shard's run count (rows holds fewer when cancelled).
    pub planned: usize,
    pub complete: bool,
    pub wall_seconds: f64,
    pub threads: usize,
    /// The sink's first error (the sweep stopped there).
    pub sink_error: Option<String>,
}

/// Runs one simulation of the sweep; never panics (a panic is a row).
fn run_one(
    base: &BaseScenario,
    spec: &SweepSpec,
    k: usize,
    cancel: Option<&AtomicBool>,
) -> SweepRow {
    let values = spec.values(k);
    let result = catch_unwind(AssertUnwindSafe(|| {
        let any = base
            .any_scenario(&spec.sets(k))
            .map_err(|e| Box::new((e, None)))?;
        let s = match any {
            AnyScenario::Planar(s) => *s,
            AnyScenario::Redundant(r) => return Ok(Ran::Redundant(run_redundant(&r, cancel))),
        };
        let check = sim::check::check(&s, None).ok();
        let control = RunControl {
            progress: None,
            cancel,
        };
        let rows = Rows {
            keep: KeepRows::None,
            sink: None,
        };
        match sim::simulate_with(&s, &control, rows) {
            Ok(o) => Ok(Ran::Planar(Box::new(o.summary), check)),
            Err(e) => Err(Box::new((e, check))),
        }
    }));
    match result {
        Ok(Ok(Ran::Planar(s, check))) => summary_row(k, values, *s, check),
        Ok(Ok(Ran::Redundant(Ok((s, check))))) => redundant_row(k, values, *s, check),
        Ok(Ok(Ran::Redundant(Err(e)))) => SweepRow::refused(k, values, "refused", e.to_string()),
        Ok(Err(boxed)) => {
            let (e, check) = *boxed;
            SweepRow {
                condition15: check.as_ref().map(|c| c.condition15_holds),
                certificate: check.as_ref().map(|c| c.failure.is_none()),
                ..SweepRow::refused(k, values, "refused", e.to_string())
            }
        }
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            SweepRow::refused(k, values, "panicked", format!("the run panicked: {what}"))
        }
    }
}

/// A k-joint run's summary and its check (condition (15) and the certificate of (59)-(62),
/// which the image loop's analysis gives once s = 0, whatever the number of joints).
type RedundantRan = (Box<sim::RedundantSummary>, Option<sim::check::CheckReport>);

/// A run that started or was refused when its plan was resolved, with its check.
enum Ran {
    Planar(Box<sim::Summary>, Option<sim::check::CheckReport>),
    Redundant(Result<RedundantRan, sim::ScenarioError>),
}

/// A run of three or more joints ([`sim::redundant`]): its summary and its check.
fn run_redundant(
    r: &RedundantScenario,
    cancel: Option<&AtomicBool>,
) -> Result<RedundantRan, sim::ScenarioError> {
    let plan = sim::RedundantPlan::new(r)?;
    let check = sim::check::check(&r.common, None).ok();
    let control = RunControl {
        progress: None,
        cancel,
    };
    let rows = Rows {
        keep: KeepRows::None,
        sink: None,
    };
    let o = sim::simulate_redundant(&plan, &control, rows)?;
    Ok((Box::new(o.summary), check))
}

/// The row of a k-joint run: the two-joint row's figures of the same meaning (`peak_tau` NaN
/// for the kinematic law, which has no torques).
fn redundant_row(
    k: usize,
    values: Vec<String>,
    s: sim::RedundantSummary,
    check: Option<sim::check::CheckReport>,
) -> SweepRow {
    SweepRow {
        run: k,
        values,
        status: s.status.to_string(),
        verdict: s.verdict.to_string(),
        max_ec_last_quarter: s.max_ec_norm_last_quarter,
        rms_ec: s.rms_ec,
        final_ec: s.final_ec_norm,
        peak_tau: s.peak_tau.unwrap_or(f64::NAN),
        theta_error: s.theta_error,
        saturated_fraction: s.saturated_fraction,
        condition15: check.as_ref().map(|c| c.condition15_holds),
        certificate: check.as_ref().map(|c| c.failure.is_none()),
        steps: s.steps,
        evaluations: s.evaluations,
        wall_seconds: s.wall_seconds,
        image_velocity: s.image_velocity,
        message: s.message.unwrap_or_default(),
    }
}

/// The row of a run that started.
fn summary_row(
    k: usize,
    values: Vec<String>,
    s: sim::Summary,
    check: Option<sim::check::CheckReport>,
) -> SweepRow {
    SweepRow {
        run: k,
        values,
        status: s.status.to_string(),
        verdict: s.verdict.to_string(),
        max_ec_last_quarter: s.max_ec_norm_last_quarter,
        rms_ec: s.rms_ec,
        final_ec: s.final_ec_norm,
        peak_tau: s.peak_tau,
        theta_error: s.theta_error,
        saturated_fraction: s.saturated_fraction,
        condition15: check.as_ref().map(|c| c.condition15_holds),
        certificate: check.as_ref().map(|c| c.failure.is_none()),
        steps: s.steps,
        evaluations: s.evaluations,
        wall_seconds: s.wall_seconds,
        image_velocity: s.image_velocity,
        message: s.message.unwrap_or_default(),
    }
}

/// The most worker threads a sweep takes (`iivs sweep --threads` refuses more).
pub const MAX_THREADS: usize = 1024;

/// The worker threads: those asked for (at most [`MAX_THREADS`]), else `RAYON_NUM_THREADS`,
/// else every core, and never more than the runs.
fn pool_threads(asked: Option<usize>, runs: usize) -> usize {
    let default = || {
        std::env::var("RAYON_NUM_THREADS")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
            .filter(|&n| n > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    };
    asked
        .unwrap_or_else(default)
        .min(MAX_THREADS)
        .min(runs)
        .max(1)
}

/// The runs' order of a sweep: which run starts next, which row the sink takes next, and the
/// rows that finished before their turn (`None`: a run the cancellation cut short).
struct Order {
    next_start: usize,
    next_flush: usize,
    pending: std::collections::BTreeMap<usize, Option<SweepRow>>,
    rows: Vec<SweepRow>,
    skipped: usize,
    sink_error: Option<String>,
}

impl Order {
    /// Hands the rows whose turn has come to the sink (all of them with `all`: the end).
    fn flush(&mut self, sink: Option<RowSink<'_>>, all: bool) {
        while let Some(entry) = self.pending.first_entry() {
            if !all && *entry.key() != self.next_flush {
                break;
            }
            let (k, row) = entry.remove_entry();
            self.next_flush = k + 1;
            let Some(row) = row else { continue };
            if self.sink_error.is_some() {
                continue;
            }
            if let Some(Err(e)) = sink.map(|f| f(&row)) {
                self.sink_error = Some(e.to_string());
                continue;
            }
            self.rows.push(row);
        }
    }
}

/// Runs the shard's runs of `spec` on `base` in parallel; rows in run order, each given to
/// `opts.sink` as soon as its turn comes (see [`SweepOptions::sink`]).
pub fn run_sweep(
    base: &BaseScenario,
    spec: &SweepSpec,
    shard: Shard,
    opts: &SweepOptions,
) -> SweepOutcome {
    let started = Instant::now();
    let runs = shard.runs(spec.runs());
    let planned = runs.len();
    let threads = pool_threads(opts.threads, planned);
    let order = std::sync::Mutex::new(Order {
        next_start: 0,
        next_flush: 0,
        pending: Default::default(),
        rows: Vec::new(),
        skipped: 0,
        sink_error: None,
    });
    let turn = std::sync::Condvar::new();
    let done = AtomicUsize::new(0);
    let worker = || {
        worker(
            base,
            spec,
            runs.start,
            planned,
            opts,
            (&order, &turn),
            &done,
        )
    };
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(worker);
        }
    });
    let mut order = order.into_inner().unwrap_or_else(|p| p.into_inner());
    order.flush(opts.sink, true);
    SweepOutcome {
        complete: order.rows.len() + order.skipped == planned && order.sink_error.is_none(),
        rows: order.rows,
        planned,
        wall_seconds: started.elapsed().as_secs_f64(),
        threads,
        sink_error: order.sink_error,
    }
}

/// One worker of [`run_sweep`]: takes the next run (waiting while it is [`REORDER_ROWS`] ahead
/// of the oldest unfinished one), runs it, and files its row.
fn worker(
    base: &BaseScenario,
    spec: &SweepSpec,
    first: usize,
    planned: usize,
    opts: &SweepOptions,
    (order, turn): (&std::sync::Mutex<Order>, &std::sync::Condvar),
    done: &AtomicUsize,
) {
    let stopped = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    loop {
        let Ok(mut o) = order.lock() else { return };
        while o.next_start < planned && o.next_start >= o.next_flush + REORDER_ROWS {
            let Ok(g) = turn.wait(o) else { return };
            o = g;
        }
        if o.next_start >= planned || o.sink_error.is_some() || stopped() {
            return;
        }
        let i = o.next_start;
        o.next_start += 1;
        if opts.skip.is_some_and(|skip| skip(first + i)) {
            o.skipped += 1;
            o.pending.insert(i, None);
            o.flush(opts.sink, false);
            drop(o);
            turn.notify_all();
            continue;
        }
        drop(o);
        let row = run_one(base, spec, first + i, opts.cancel);
        // A run the cancellation cut short did not finish: it is not a result.
        let row = (!(stopped() && row.status == "interrupted")).then_some(row);
        if row.is_some() {
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = opts.progress {
                p(n, planned);
            }
        }
        let Ok(mut o) = order.lock() else { return };
        o.pending.insert(i, row);
        o.flush(opts.sink, false);
        drop(o);
        turn.notify_all();
    }
}

/// `sweep.json`: what a sweep (or shard) ran, so shards can be checked and merged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepManifest {
    /// The scenario file (or "embedded") and the fingerprint of every input of its runs
    /// ([`BaseScenario::fingerprint`]).
    pub scenario: String,
    pub fingerprint: String,
    /// What the fingerprint covers besides the scenario text and overrides, for the reader
    /// ([`BaseScenario::inputs`]: the iivs version and the model files).
    #[serde(default)]
    pub inputs: Vec<String>,
    pub sets: Vec<String>,
    pub spec: SweepSpec,
    /// The shard (1/1 for a whole sweep).
    pub shard: Shard,
    /// The sweep's runs, and those of this shard: [first, end).
    pub total_runs: usize,
    pub runs: [usize; 2],
    /// Rows written, and whether that is every run of the shard.
    pub rows: usize,
    pub complete: bool,
    /// Counts of each status.
    pub statuses: std::collections::BTreeMap<String, usize>,
    pub threads: usize,
    pub wall_seconds: f64,
    pub runs_per_second: f64,
}

impl SweepManifest {
    /// The manifest of an outcome.
    pub fn new(base: &BaseScenario, spec: &SweepSpec, shard: Shard, out: &SweepOutcome) -> Self {
        let r = shard.runs(spec.runs());
        let mut statuses = std::collections::BTreeMap::new();
        for row in &out.rows {
            *statuses.entry(row.status.clone()).or_insert(0) += 1;
        }
        Self {
            scenario: base
                .path
                .as_ref()
                .map_or("embedded".into(), |p| p.display().to_string()),
            fingerprint: base.fingerprint(spec),
            inputs: base.inputs(spec),
            sets: base.sets.clone(),
            spec: spec.clone(),
            shard,
            total_runs: spec.runs(),
            runs: [r.start, r.end],
            rows: out.rows.len(),
            complete: out.complete,
            statuses,
            threads: out.threads,
            wall_seconds: out.wall_seconds,
            runs_per_second: out.rows.len() as f64 / out.wall_seconds.max(1e-9),
        }
    }
}

pub mod csv;
pub mod merge;

/// A key's value in run `row` as a number for the figure: the number itself, or the index of a
/// list item that is not one (a controller form, say).
fn numeric(spec: &SweepSpec, key: usize, value: &str) -> f64 {
    value
        .parse::<f64>()
        .unwrap_or_else(|_| match &spec.vary[key].range {
            Range::List(items) => items.iter().position(|v| v == value).unwrap_or(0) as f64,
            _ => f64::NAN,
        })
}

/// Draws `sweep.png`: a heat map of the last-quarter residual over the first two keys when the
/// sweep is a plain two-key grid, else a scatter of it against the first key.
pub fn figure(
    path: &std::path::Path,
    spec: &SweepSpec,
    rows: &[SweepRow],
    title: &str,
) -> Result<(), crate::plots::PlotError> {
    use crate::plots::sweep::{sweep_figure, SweepPoint};
    let varied: Vec<usize> = (0..spec.vary.len())
        .filter(|&i| spec.vary[i].is_random() || spec.vary[i].grid_len() > 1)
        .collect();
    let heat =
        varied.len() == 2 && spec.samples == 1 && varied.iter().all(|&i| !spec.vary[i].is_random());
    let (kx, ky) = (varied.first().copied().unwrap_or(0), varied.get(1).copied());
    let name = |i: usize| {
        let v = &spec.vary[i];
        match &v.range {
            Range::List(items) if items.iter().any(|x| x.parse::<f64>().is_err()) => {
                format!("{} ({})", v.key, items.join(" / "))
            }
            _ => v.key.clone(),
        }
    };
    let points: Vec<SweepPoint> = rows
        .iter()
        .map(|r| SweepPoint {
            x: numeric(spec, kx, &r.values[kx]),
            y: ky.filter(|_| heat).map(|k| numeric(spec, k, &r.values[k])),
            z: r.max_ec_last_quarter,
            status: r.status.clone(),
        })
        .collect();
    let y_label = ky.filter(|_| heat).map(name).unwrap_or_default();
    let labels = (name(kx), y_label, "max |e_c|, last quarter".to_string());
    sweep_figure(path, &points, (&labels.0, &labels.1, &labels.2), title)
}
