//! `iivs sweep` and `iivs sweep-merge`: parsing, progress and printing over `iivs::sweep`.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use iivs::sim::{output, ScenarioError};
use iivs::sweep::{
    self, merge, BaseScenario, Shard, SweepManifest, SweepOptions, SweepRow, SweepSpec, Vary,
};

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// A TOML scenario (default: the embedded Section V scenario).
    scenario: Option<PathBuf>,
    /// A key and its range: KEY=lo:hi:n (grid), KEY=[v1,v2,...] (TOML values),
    /// KEY=uniform(lo,hi) or KEY=loguniform(lo,hi) (a draw per run). Repeat for more keys.
    #[arg(long = "vary", value_name = "KEY=RANGE", required = true)]
    vary: Vec<String>,
    /// Runs per grid point (random keys are drawn anew for each).
    #[arg(long, default_value_t = 1)]
    samples: usize,
    /// Seed of the random draws (the draws depend on it and the run index only).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run the I-th of N disjoint parts (I from 1); their CSVs concatenate to the whole.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Worker threads (default: all cores; at most 1024, and no more than the shard's runs are
    /// started).
    #[arg(long)]
    threads: Option<usize>,
    /// Override a field of every run: KEY=VALUE, as for simulate.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Output directory (default out/sweep_<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Do not draw sweep.png.
    #[arg(long)]
    no_figure: bool,
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// The shard folders (each with sweep.json and sweep.csv), in any order.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Where the merged sweep.csv, sweep.json and sweep.png go.
    #[arg(long)]
    out: PathBuf,
    /// Do not draw sweep.png.
    #[arg(long)]
    no_figure: bool,
}

/// Parses the spec and checks that the first run's scenario is well formed (a misspelt key
/// would otherwise refuse every run).
fn prepare(args: &Args) -> Result<(BaseScenario, SweepSpec, Shard), Box<dyn std::error::Error>> {
    let base = match &args.scenario {
        Some(p) => BaseScenario::from_file(p, args.sets.clone())?,
        None => BaseScenario::embedded(args.sets.clone()),
    };
    base.scenario(&[])?;
    let vary = args
        .vary
        .iter()
        .map(|v| Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()?;
    let spec = SweepSpec::new(vary, args.samples, args.seed)?;
    if let Err(e @ (ScenarioError::Toml { .. } | ScenarioError::SetKey { .. })) =
        base.scenario(&spec.sets(0))
    {
        return Err(format!("the first run's scenario: {e}").into());
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::whole(),
    };
    match args.threads {
        Some(0) => return Err("--threads must be at least 1".into()),
        Some(n) if n > sweep::MAX_THREADS => {
            return Err(format!(
                "--threads {n}: more than the {} a sweep may take",
                sweep::MAX_THREADS
            )
            .into())
        }
        _ => {}
    }
    Ok((base, spec, shard))
}

pub fn run(args: Args) -> CliResult {
    let (base, spec, shard) = prepare(&args)?;
    let name = base.scenario(&[])?.name;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("sweep_{name}")));
    let _lock = super::lock_out(&out)?;
    // Checked (and an earlier sweep's files removed) before the first run: hours of runs
    // never end on a folder their results cannot be written to.
    let removed = output::prepare_dir(&out, &output::SWEEP_FILES)?;
    let cancel = super::simulate::cancel_on_ctrl_c();
    let bar = Progress::new(std::io::stderr().is_terminal());
    let progress = |done: usize, total: usize| bar.show(done, total);
    let opts = SweepOptions {
        threads: args.threads,
        cancel: Some(&cancel),
        progress: Some(&progress),
    };
    let outcome = sweep::run_sweep(&base, &spec, shard, &opts);
    bar.finish();
    let manifest = SweepManifest::new(&base, &spec, shard, &outcome);
    let csv = sweep::csv::to_string(&spec, &outcome.rows);
    let title = title_of(&name, outcome.rows.len(), &args.sets);
    let figure = (!args.no_figure).then_some((outcome.rows.as_slice(), title.as_str()));
    let written = write_sweep(&out, &manifest, &csv, &spec, figure)?;
    report(
        &manifest,
        &removed,
        &written,
        cancel.load(Ordering::Relaxed),
    )
}

/// The figure's title: the scenario, the runs and the common overrides (shortened to fit).
fn title_of(name: &str, runs: usize, sets: &[String]) -> String {
    let mut t = format!("sweep of {name}: {runs} runs");
    if !sets.is_empty() {
        let all = sets.join(", ");
        let shown: String = all.chars().take(70).collect();
        let more = if shown.len() < all.len() { "..." } else { "" };
        t.push_str(&format!(" ({shown}{more})"));
    }
    t
}

/// Writes sweep.csv, sweep.json and, given its rows and title, sweep.png; returns the paths.
fn write_sweep(
    out: &Path,
    manifest: &SweepManifest,
    csv: &str,
    spec: &SweepSpec,
    figure: Option<(&[SweepRow], &str)>,
) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    let mut written = vec![output::write_atomic(out, "sweep.csv", |w| {
        w.write_all(csv.as_bytes())
    })?];
    written.push(output::write_atomic(out, "sweep.json", |w| {
        serde_json::to_writer_pretty(&mut *w, manifest).map_err(std::io::Error::other)?;
        writeln!(w)
    })?);
    if let Some((rows, title)) = figure.filter(|(rows, _)| !rows.is_empty()) {
        let path = out.join("sweep.png");
        sweep::figure(&path, spec, rows, title)?;
        written.push(path);
    }
    Ok(written)
}

fn report(
    m: &SweepManifest,
    removed: &[String],
    written: &[PathBuf],
    cancelled: bool,
) -> CliResult {
    let mut o = String::new();
    writeln!(
        o,
        "sweep: {} of {} runs (shard {}/{}: runs {}..{}) in {:.1} s on {} threads, {:.1} runs/s",
        m.rows,
        m.runs[1] - m.runs[0],
        m.shard.index,
        m.shard.count,
        m.runs[0],
        m.runs[1],
        m.wall_seconds,
        m.threads,
        m.runs_per_second
    )?;
    let counts: Vec<String> = m.statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
    if counts.is_empty() {
        // More shards than runs (a job array rounded up): this one's range is empty, and its
        // empty files still merge.
        writeln!(o, "  no runs fall in this shard")?;
    } else {
        writeln!(o, "  {}", counts.join(", "))?;
    }
    if !removed.is_empty() {
        writeln!(o, "  removed an earlier sweep's {}", removed.join(", "))?;
    }
    for p in written {
        writeln!(o, "  wrote {}", p.display())?;
    }
    super::emit(&o)?;
    if m.complete {
        Ok(())
    } else if cancelled {
        Err(format!(
            "interrupted: {} of {} runs finished and were written",
            m.rows,
            m.runs[1] - m.runs[0]
        )
        .into())
    } else {
        Err("not every run finished".into())
    }
}

pub fn run_merge(args: MergeArgs) -> CliResult {
    out_is_no_shard(&args.out, &args.shards)?;
    let (manifest, csv, count) = merge::merge_dirs(&args.shards)?;
    let _lock = super::lock_out(&args.out)?;
    let removed = output::prepare_dir(&args.out, &output::SWEEP_FILES)?;
    let spec = manifest.spec.clone();
    let title = format!(
        "sweep: {} runs (merged from {} shards)",
        manifest.rows, count
    );
    // The merged rows exist only as the shards' CSV text: read back for the figure.
    let rows = if args.no_figure {
        Vec::new()
    } else {
        sweep::csv::parse_rows(&csv, spec.vary.len())?
    };
    let figure = (!args.no_figure).then_some((rows.as_slice(), title.as_str()));
    let written = write_sweep(&args.out, &manifest, &csv, &spec, figure)?;
    report(&manifest, &removed, &written, false)
}

/// Refuses an `--out` that is one of the shard folders: the merged sweep.json and sweep.csv
/// would replace that shard's, and the shards could not be merged again.
fn out_is_no_shard(out: &Path, shards: &[PathBuf]) -> Result<(), String> {
    let Ok(out_real) = std::fs::canonicalize(out) else {
        return Ok(()); // not there yet: no shard is there either
    };
    match shards
        .iter()
        .find(|s| std::fs::canonicalize(s).is_ok_and(|r| r == out_real))
    {
        Some(s) => Err(format!(
            "--out {} is the shard folder {}: the merged files would replace that shard's; give another folder",
            out.display(),
            s.display()
        )),
        None => Ok(()),
    }
}

/// A progress bar with an ETA on a terminal, redrawn at most every 200 ms.
struct Progress {
    on: bool,
    started: Instant,
    last: Mutex<Option<Instant>>,
}

impl Progress {
    fn new(on: bool) -> Arc<Self> {
        Arc::new(Self {
            on,
            started: Instant::now(),
            last: Mutex::new(None),
        })
    }

    fn show(&self, done: usize, total: usize) {
        if !self.on {
            return;
        }
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if last.is_some_and(|l| l.elapsed().as_millis() < 200) && done < total {
            return;
        }
        *last = Some(Instant::now());
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = done as f64 / elapsed.max(1e-9);
        let eta = (total - done.min(total)) as f64 / rate.max(1e-9);
        super::draw_progress_with(
            done as f64 / total.max(1) as f64,
            &format!(", {done}/{total} runs, {rate:.1} runs/s, ETA {eta:.0} s   "),
        );
    }

    fn finish(&self) {
        if self.on && self.last.lock().is_ok_and(|l| l.is_some()) {
            super::note("\n");
        }
    }
}
