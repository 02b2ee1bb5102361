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
    /// Keep the finished rows of this sweep (and shard) already in --out (a sweep stopped or
    /// killed before its end) and run only the runs they lack; without it an earlier sweep's
    /// files are removed. Files of another sweep in --out are refused.
    #[arg(long)]
    resume: bool,
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// The shard folders (each with sweep.json and sweep.csv), in any order.
    #[arg(required_unless_present = "shards_from")]
    shards: Vec<PathBuf>,
    /// A file listing more shard folders, one per line (for more than a command line holds:
    /// scripts/slurm/merge passes 100 000 shards this way).
    #[arg(long, value_name = "FILE")]
    shards_from: Option<PathBuf>,
    /// Where the merged sweep.csv, sweep.json and sweep.png go.
    #[arg(long)]
    out: PathBuf,
    /// Do not draw sweep.png.
    #[arg(long)]
    no_figure: bool,
}

/// Parses the spec and checks that the first run's scenario is well formed (a misspelt key
/// would otherwise refuse every run). The base scenario itself is not validated: the runs are
/// (a base that is invalid until a varied key is set is a sweep of valid runs).
fn prepare(args: &Args) -> Result<(BaseScenario, SweepSpec, Shard), Box<dyn std::error::Error>> {
    let base = match &args.scenario {
        Some(p) => BaseScenario::from_file(p, args.sets.clone())?,
        None => BaseScenario::embedded(args.sets.clone()),
    };
    let vary = args
        .vary
        .iter()
        .map(|v| Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()?;
    let spec = SweepSpec::new(vary, args.samples, args.seed)?;
    if let Err(e @ (ScenarioError::Toml { .. } | ScenarioError::SetKey { .. })) =
        base.any_scenario(&spec.sets(0))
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

/// The sweep's name (for its default folder): the `name` of the first run's scenario that
/// parses, else the base text's `name` key, else "scenario".
fn sweep_name(base: &BaseScenario, spec: &SweepSpec) -> String {
    (0..spec.runs().min(64))
        .find_map(|k| {
            base.any_scenario(&spec.sets(k))
                .ok()
                .map(|s| s.name().to_string())
        })
        .or_else(|| {
            let doc: toml::Value = toml::from_str(&base.text).ok()?;
            doc.get("name")?.as_str().map(str::to_string)
        })
        .unwrap_or_else(|| "scenario".into())
}

pub fn run(args: Args) -> CliResult {
    let (base, spec, shard) = prepare(&args)?;
    let name = sweep_name(&base, &spec);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("sweep_{name}")));
    let _lock = super::lock_out(&out)?;
    // Checked (and an earlier sweep's files removed, unless resumed) before the first run:
    // hours of runs never end on a folder their results cannot be written to.
    let (kept, removed) = if args.resume {
        (resumed_rows(&out, &base, &spec, shard)?, Vec::new())
    } else {
        (Vec::new(), output::prepare_dir(&out, &output::SWEEP_FILES)?)
    };
    let started = SweepManifest::new(&base, &spec, shard, &partial_outcome(&kept, 0));
    write_manifest(&out, &started)?;
    let rows = RowFile::open(&out, &spec, kept.is_empty())?;
    let cancel = super::simulate::cancel_on_ctrl_c();
    let bar = Progress::new(std::io::stderr().is_terminal());
    let progress = |done: usize, total: usize| bar.show(done + kept.len(), total);
    let sink = |row: &SweepRow| rows.append(row);
    let kept_runs: std::collections::BTreeSet<usize> = kept.iter().map(|r| r.run).collect();
    let skip = |k: usize| kept_runs.contains(&k);
    let opts = SweepOptions {
        threads: args.threads,
        cancel: Some(&cancel),
        progress: Some(&progress),
        sink: Some(&sink),
        skip: (!kept.is_empty()).then_some(&skip),
    };
    let mut outcome = sweep::run_sweep(&base, &spec, shard, &opts);
    bar.finish();
    let finish = finish_rows(&out, &spec, &kept, &mut outcome);
    let manifest = SweepManifest::new(&base, &spec, shard, &outcome);
    let written = write_manifest(&out, &manifest).map(|p| vec![rows.path.clone(), p]);
    let mut written = written.map_err(|e| {
        format!("{e}\n  {} holds the finished rows; rerun with --resume to write sweep.json and run the rest", rows.path.display())
    })?;
    finish?;
    if let Some(e) = &outcome.sink_error {
        return Err(format!(
            "{}: {e}: the sweep stopped there; the file holds {} finished rows (rerun with --resume for the rest)",
            rows.path.display(),
            outcome.rows.len()
        )
        .into());
    }
    let title = title_of(&name, outcome.rows.len(), &args.sets);
    if !args.no_figure && !outcome.rows.is_empty() {
        written.push(draw(&out, &spec, &outcome.rows, &title)?);
    }
    if !kept.is_empty() {
        super::emit(&format!(
            "  kept {} finished rows of an earlier attempt (--resume); ran the other {}\n",
            kept.len(),
            manifest.rows - kept.len()
        ))?;
    }
    report(
        &manifest,
        &removed,
        &written,
        cancel.load(Ordering::Relaxed),
    )?;
    no_valid_run(&outcome.rows)
}

/// Exit 1 when every run of a sweep (or shard) was refused or panicked: the first reason.
fn no_valid_run(rows: &[SweepRow]) -> CliResult {
    let invalid = |r: &SweepRow| r.status == "refused" || r.status == "panicked";
    match rows.first() {
        Some(first) if rows.iter().all(invalid) => Err(format!(
            "no run of the sweep is valid ({} runs refused); run {}: {}",
            rows.len(),
            first.run,
            first.message
        )
        .into()),
        _ => Ok(()),
    }
}

/// The outcome of a sweep that has `kept` rows and has not run yet (the first sweep.json).
fn partial_outcome(kept: &[SweepRow], threads: usize) -> sweep::SweepOutcome {
    sweep::SweepOutcome {
        rows: kept.to_vec(),
        planned: 0,
        complete: false,
        wall_seconds: 0.0,
        threads,
        sink_error: None,
    }
}

/// After a resumed sweep: the kept rows and the new ones, in run order, are the outcome (and
/// sweep.csv is rewritten in that order, atomically, when it held two blocks).
fn finish_rows(
    out: &Path,
    spec: &SweepSpec,
    kept: &[SweepRow],
    outcome: &mut sweep::SweepOutcome,
) -> Result<(), Box<dyn std::error::Error>> {
    if kept.is_empty() {
        return Ok(());
    }
    let mut all = kept.to_vec();
    all.append(&mut outcome.rows);
    all.sort_by_key(|r| r.run);
    outcome.complete = outcome.sink_error.is_none() && all.len() == outcome.planned;
    outcome.rows = all;
    let csv = sweep::csv::to_string(spec, &outcome.rows);
    output::write_atomic(out, "sweep.csv", |w| w.write_all(csv.as_bytes()))?;
    Ok(())
}

/// The rows a `--resume` keeps: those of `out/sweep.csv` when `out/sweep.json` is this sweep's
/// (same fingerprint, spec and shard); none when the folder holds no sweep. A sweep.csv cut
/// inside a line loses that line only.
fn resumed_rows(
    out: &Path,
    base: &BaseScenario,
    spec: &SweepSpec,
    shard: Shard,
) -> Result<Vec<SweepRow>, Box<dyn std::error::Error>> {
    let (json, csv) = (out.join("sweep.json"), out.join("sweep.csv"));
    if !json.exists() && !csv.exists() {
        output::prepare_dir(out, &output::SWEEP_FILES)?;
        return Ok(Vec::new());
    }
    let refuse = |why: String| format!("--resume: {}: {why}", out.display());
    let shard_files = merge::read_shard(out).map_err(refuse)?;
    let m = &shard_files.manifest;
    if m.fingerprint != base.fingerprint(spec) || m.spec != *spec || m.shard != shard {
        return Err(refuse(format!(
            "it holds another sweep's files (shard {}/{}, fingerprint {}; this sweep is shard {}/{}, fingerprint {}): give another --out, or run without --resume to replace them",
            m.shard.index, m.shard.count, m.fingerprint, shard.index, shard.count, base.fingerprint(spec)
        ))
        .into());
    }
    let (rows, _) = sweep::csv::finished_rows(&shard_files.csv, spec)
        .map_err(|e| refuse(format!("sweep.csv: {e}")))?;
    let runs = shard.runs(spec.runs());
    let mut seen = std::collections::BTreeSet::new();
    if let Some(r) = rows
        .iter()
        .find(|r| !runs.contains(&r.run) || !seen.insert(r.run))
    {
        return Err(refuse(format!(
            "sweep.csv: run {} is outside the shard's runs {}..{} or appears twice",
            r.run, runs.start, runs.end
        ))
        .into());
    }
    Ok(rows)
}

/// `sweep.json`, written atomically.
fn write_manifest(out: &Path, m: &SweepManifest) -> std::io::Result<PathBuf> {
    output::write_atomic(out, "sweep.json", |w| {
        serde_json::to_writer_pretty(&mut *w, m).map_err(std::io::Error::other)?;
        writeln!(w)
    })
}

/// `sweep.csv` while a sweep runs: the header, then each row as its turn comes, each line one
/// write to the file itself (no temporary file and no buffer), so that a sweep stopped at any
/// moment (a second Ctrl-C, SIGKILL, the OOM killer, a full disk) leaves every finished run up
/// to a point. A line that cannot be written whole is cut off again.
struct RowFile {
    path: PathBuf,
    file: Mutex<(std::fs::File, u64)>,
}

impl RowFile {
    /// Creates `out/sweep.csv` with its header (`fresh`), or opens it to append after its last
    /// whole line (a resumed sweep).
    fn open(out: &Path, spec: &SweepSpec, fresh: bool) -> std::io::Result<Self> {
        use std::io::{Seek, Write};
        let path = out.join("sweep.csv");
        let at =
            |e: std::io::Error| std::io::Error::new(e.kind(), format!("{}: {e}", path.display()));
        let (file, len) = if fresh {
            let mut f = std::fs::File::create(&path).map_err(at)?;
            let header = format!("{}\n", sweep::csv::header(spec));
            f.write_all(header.as_bytes()).map_err(at)?;
            (f, header.len() as u64)
        } else {
            let text = std::fs::read_to_string(&path).map_err(at)?;
            let (_, whole) = sweep::csv::finished_rows(&text, spec)
                .map_err(|e| std::io::Error::other(format!("{}: {e}", path.display())))?;
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .map_err(at)?;
            f.set_len(whole as u64).map_err(at)?;
            f.seek(std::io::SeekFrom::End(0)).map_err(at)?;
            (f, whole as u64)
        };
        Ok(Self {
            path,
            file: Mutex::new((file, len)),
        })
    }

    fn append(&self, row: &SweepRow) -> std::io::Result<()> {
        use std::io::{Seek, Write};
        let mut g = self
            .file
            .lock()
            .map_err(|_| std::io::Error::other("poisoned"))?;
        let line = format!("{}\n", sweep::csv::line(row));
        let (file, len) = &mut *g;
        match file.write_all(line.as_bytes()) {
            Ok(()) => {
                *len += line.len() as u64;
                Ok(())
            }
            Err(e) => {
                // Cut the part of the line that was written (best effort: the disk is full).
                let _ = file.set_len(*len);
                let _ = file.seek(std::io::SeekFrom::Start(*len));
                Err(e)
            }
        }
    }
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

/// Draws `out/sweep.png`.
fn draw(
    out: &Path,
    spec: &SweepSpec,
    rows: &[SweepRow],
    title: &str,
) -> Result<PathBuf, Box<dyn std::error::Error>> {
    let path = out.join("sweep.png");
    sweep::figure(&path, spec, rows, title)?;
    Ok(path)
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

pub fn run_merge(mut args: MergeArgs) -> CliResult {
    if let Some(list) = &args.shards_from {
        let text = iivs::files::read_text_limited(list, iivs::files::MAX_INPUT_BYTES)
            .map_err(|e| format!("--shards-from {}: {e}", list.display()))?;
        let dirs = text.lines().filter(|l| !l.trim().is_empty());
        args.shards.extend(dirs.map(PathBuf::from));
    }
    out_is_no_shard(&args.out, &args.shards)?;
    // Every input is read and checked before anything in --out is touched.
    let (manifest, rows, count) = merge::merge_dirs(&args.shards)?;
    let spec = manifest.spec.clone();
    let csv = sweep::csv::to_string(&spec, &rows);
    let _lock = super::lock_out(&args.out)?;
    let removed = output::prepare_dir(&args.out, &output::SWEEP_FILES)?;
    let title = format!(
        "sweep: {} runs (merged from {} shards)",
        manifest.rows, count
    );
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
