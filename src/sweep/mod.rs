//! Robustness sweeps: many simulations of one scenario with some keys varied over grids or
//! random draws ([`spec`]), run in parallel (rayon), one row per run ([`SweepRow`]), written as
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

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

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

    /// The scenario of one run: the common overrides, then the run's own.
    pub fn scenario(&self, run_sets: &[String]) -> Result<Scenario, sim::ScenarioError> {
        let mut sets = self.sets.clone();
        sets.extend_from_slice(run_sets);
        let origin = self
            .path
            .as_ref()
            .map_or("embedded default scenario".into(), |p| {
                p.display().to_string()
            });
        let mut s = Scenario::parse(&self.text, &origin, &sets)?;
        s.origin = self.path.clone();
        Ok(s)
    }

    /// The FNV-1a 64 fingerprint of the text and the common overrides (shards of one sweep
    /// share it).
    pub fn fingerprint(&self) -> String {
        crate::files::fnv1a64(&format!("{}{}", self.text, self.sets.join("\n")))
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
            message,
        }
    }
}

/// Threads, cancellation and progress of [`run_sweep`].
#[derive(Default)]
pub struct SweepOptions<'a> {
    /// Worker threads (default: all cores); no more than the shard's runs and [`MAX_THREADS`]
    /// are started.
    pub threads: Option<usize>,
    /// Set it to stop: runs not started are skipped, runs under way stop and are dropped.
    pub cancel: Option<&'a AtomicBool>,
    /// Called after each run with (runs done, runs in the shard).
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

/// The rows of a sweep (or shard) and whether every run finished.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    pub rows: Vec<SweepRow>,
    /// The shard's run count (rows holds fewer when cancelled).
    pub planned: usize,
    pub complete: bool,
    pub wall_seconds: f64,
    pub threads: usize,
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
        let s = base
            .scenario(&spec.sets(k))
            .map_err(|e| Box::new((e, None)))?;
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
            Ok(o) => Ok((o.summary, check)),
            Err(e) => Err(Box::new((e, check))),
        }
    }));
    match result {
        Ok(Ok((s, check))) => summary_row(k, values, s, check),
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
        message: s.message.unwrap_or_default(),
    }
}

/// The most worker threads a sweep takes (`iivs sweep --threads` refuses more).
pub const MAX_THREADS: usize = 1024;

/// The pool's threads: those asked for (at most [`MAX_THREADS`]), else every core, and never
/// more than the runs; 0 is rayon's default (`RAYON_NUM_THREADS`, else every core).
fn pool_threads(asked: Option<usize>, runs: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match asked {
        Some(n) => n.min(MAX_THREADS).min(runs).max(1),
        None if runs >= cores => 0,
        None => runs.max(1),
    }
}

/// Runs the shard's runs of `spec` on `base` in parallel; rows in run order.
pub fn run_sweep(
    base: &BaseScenario,
    spec: &SweepSpec,
    shard: Shard,
    opts: &SweepOptions,
) -> SweepOutcome {
    let started = Instant::now();
    let runs = shard.runs(spec.runs());
    let planned = runs.len();
    let done = AtomicUsize::new(0);
    let stopped = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let work = || {
        runs.clone()
            .into_par_iter()
            .map(|k| {
                if stopped() {
                    return None;
                }
                let row = run_one(base, spec, k, opts.cancel);
                // A run the cancellation cut short did not finish: it is not a result.
                if stopped() && row.status == "interrupted" {
                    return None;
                }
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(p) = opts.progress {
                    p(n, planned);
                }
                Some(row)
            })
            .collect::<Vec<_>>()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(pool_threads(opts.threads, planned))
        .build();
    let (rows, threads) = match pool {
        Ok(pool) => (pool.install(work), pool.current_num_threads()),
        Err(_) => (work(), rayon::current_num_threads()),
    };
    let rows: Vec<SweepRow> = rows.into_iter().flatten().collect();
    SweepOutcome {
        complete: rows.len() == planned,
        rows,
        planned,
        wall_seconds: started.elapsed().as_secs_f64(),
        threads,
    }
}

/// `sweep.json`: what a sweep (or shard) ran, so shards can be checked and merged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepManifest {
    /// The scenario file (or "embedded") and the fingerprint of its text and common overrides.
    pub scenario: String,
    pub fingerprint: String,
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
            fingerprint: base.fingerprint(),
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
