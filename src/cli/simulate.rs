use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use iivs::sim::drive::redundant::write_redundant_data;
use iivs::sim::scenario::{AnyScenario, RedundantScenario};
use iivs::sim::seconds::Seconds;
use iivs::sim::{self, output, RunControl};
use iivs::sim::{simulate_redundant, RedundantPlan, RedundantSummary};

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// A TOML scenario (default: the embedded Section V scenario, scenarios/paper_section5.toml).
    scenario: Option<PathBuf>,
    /// Override a field: KEY=VALUE with a dotted key and a TOML value, e.g. robot.q0=[0.19,1.67].
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Output directory (default out/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Do not draw the figures.
    #[arg(long)]
    no_figures: bool,
    /// Also draw animation.gif (as `iivs animate OUT` with its defaults), after the figures.
    #[arg(long)]
    animate: bool,
}

/// The most rows the figures are drawn from (evenly spaced over the run); far more than a
/// figure's width in pixels.
const FIGURE_ROWS: usize = 100_000;

pub fn run(args: Args) -> CliResult {
    let any = AnyScenario::load(args.scenario.as_deref(), &args.sets)?;
    let scenario = match any {
        AnyScenario::Planar(s) => *s,
        AnyScenario::Redundant(r) => return run_redundant(args, &r),
    };
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&scenario.name));
    // Validated before the run folder is touched; a Ctrl-C during the validation (rho's bounds
    // over a grid of millions of points) stops it.
    let cancel = cancel_on_ctrl_c();
    let plan = iivs::task::with_cancel(Some(&cancel), || sim::Plan::new(&scenario))?;
    // Held until the run's last file is written: no other iivs process writes here meanwhile.
    let _lock = super::lock_out(&out)?;
    // The directory is checked (and an earlier run's files removed) before simulating: a long
    // run never ends on "File exists".
    let removed = output::prepare_run_dir(&out)?;
    // A progress bar on stderr, only on a terminal and only once a run has lasted a second.
    let shown = std::cell::Cell::new(false);
    let progress = progress_after_a_second(&shown);
    let tty = std::io::stderr().is_terminal();
    let control = RunControl {
        progress: if tty { Some(&progress) } else { None },
        cancel: Some(&cancel),
    };
    // The rows go to disk as they are made; enough of them stay in memory for the figures.
    let mut stream = trajectory_stream(&out, args.animate)?;
    let rows = sim::Rows {
        keep: sim::KeepRows::AtMost(FIGURE_ROWS),
        sink: Some(&mut stream),
    };
    let mut outcome = sim::simulate_plan(&plan, &control, rows)?;
    if shown.get() {
        super::draw_progress(1.0);
        super::note("\n");
    }
    let mut written = write_data(&out, &plan, &mut outcome.summary, stream)?;
    if !args.no_figures {
        written.extend(sim::figures::write_figures(
            &out,
            &plan.output,
            &outcome.records,
            Some(outcome.summary.theta_star.clone()),
            &outcome.summary.estimates,
        )?);
    }
    let animation = if args.animate {
        super::animate::animate(&out, &iivs::plots::animation::AnimationOptions::default())?
    } else {
        String::new()
    };
    let s = &outcome.summary;
    // Built whole, then written once: a closed stdout cannot stop the run reporting its status.
    let mut o = report(s)?;
    if !removed.is_empty() {
        writeln!(o, "  removed an earlier run's {}", removed.join(", "))?;
    }
    for p in written {
        writeln!(o, "  wrote {}", p.display())?;
    }
    o.push_str(&animation);
    super::emit(&o)?;
    ended(s, &out)
}

/// `iivs simulate` of a scenario of three or more active joints ([`iivs::sim::redundant`]):
/// validated before the run folder is touched, the rows streamed to trajectory.csv, the
/// figures (Figs. 1-2 with every joint, joints.png), then summary.json (naming the figures)
/// and scenario.toml, written whether or not the figures could be drawn; with `--animate`,
/// animation.gif (every active joint drawn) after them.
fn run_redundant(args: Args, r: &RedundantScenario) -> CliResult {
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&r.common.name));
    let cancel = cancel_on_ctrl_c();
    let plan = iivs::task::with_cancel(Some(&cancel), || RedundantPlan::new(r))?;
    let _lock = super::lock_out(&out)?;
    let removed = output::prepare_run_dir(&out)?;
    let shown = std::cell::Cell::new(false);
    let progress = progress_after_a_second(&shown);
    let tty = std::io::stderr().is_terminal();
    let control = RunControl {
        progress: if tty { Some(&progress) } else { None },
        cancel: Some(&cancel),
    };
    let mut stream = trajectory_stream(&out, args.animate)?;
    let rows = sim::Rows {
        keep: sim::KeepRows::AtMost(FIGURE_ROWS),
        sink: Some(&mut stream),
    };
    let mut outcome = simulate_redundant(&plan, &control, rows)?;
    if shown.get() {
        super::draw_progress(1.0);
        super::note("\n");
    }
    let figures = (!args.no_figures)
        .then(|| sim::figures::write_redundant_figures(&out, &plan, &outcome.records));
    let s = &mut outcome.summary;
    s.figures = match &figures {
        None => "not drawn (--no-figures)".into(),
        Some(Ok(files)) => file_names(files),
        Some(Err(e)) => format!("not drawn: {e}"),
    };
    let mut written = write_redundant_data(&out, &plan, s, stream.finish())?;
    let figures = figures.transpose()?;
    written.extend(figures.into_iter().flatten());
    let animation = if args.animate {
        super::animate::animate(&out, &iivs::plots::animation::AnimationOptions::default())?
    } else {
        String::new()
    };
    let mut o = redundant_report(s)?;
    if !removed.is_empty() {
        writeln!(o, "  removed an earlier run's {}", removed.join(", "))?;
    }
    for p in written {
        writeln!(o, "  wrote {}", p.display())?;
    }
    o.push_str(&animation);
    super::emit(&o)?;
    if s.status == sim::Status::Completed {
        return Ok(());
    }
    let why = s.message.as_deref().unwrap_or("no reason given");
    Err(format!(
        "the run ended {}: {why}; the partial results are in {}",
        s.status,
        out.display()
    )
    .into())
}

/// The files' names, comma separated.
fn file_names(files: &[PathBuf]) -> String {
    let name = |p: &PathBuf| p.file_name().map(|n| n.to_string_lossy().into_owned());
    files.iter().filter_map(name).collect::<Vec<_>>().join(", ")
}

/// A k-joint run's summary in a few lines.
fn redundant_report(s: &RedundantSummary) -> Result<String, std::fmt::Error> {
    let mut o = String::new();
    writeln!(
        o,
        "scenario {} ({} joints: {}): {} at t = {} s ({} rows, {} steps, {:.3} s wall)",
        s.scenario,
        s.active_joints.len(),
        s.active_joints.join(", "),
        s.status,
        Seconds(s.t_end),
        s.rows,
        s.steps,
        s.wall_seconds
    )?;
    if let Some(m) = &s.message {
        writeln!(o, "  {m}")?;
    }
    for w in &s.warnings {
        writeln!(o, "  warning: {w}")?;
    }
    writeln!(
        o,
        "  true |e_c|: final {:.3e}, peak {:.3e}, max over the last quarter {:.3e}, RMS {:.3e}; verdict {}",
        s.final_ec_norm, s.peak_ec_norm, s.max_ec_norm_last_quarter, s.rms_ec, s.verdict
    )?;
    if let Some(tau) = s.peak_tau {
        writeln!(o, "  peak |tau| {tau:.3} N m")?;
    } else {
        writeln!(
            o,
            "  the kinematic law on a velocity-controlled arm (no torques)"
        )?;
    }
    writeln!(
        o,
        "  smallest distance to a limit {:.3} rad, largest posture error {:.3} rad, smallest sigma(J) {:.3e}",
        s.min_limit_margin, s.max_posture_error, s.min_sigma_j
    )?;
    writeln!(
        o,
        "  theta-hat {:?} (theta* {:?})",
        round4(&s.theta_final),
        round4(&s.theta_star)
    )?;
    Ok(o)
}

/// The data files: trajectory.csv (closed), summary.json and scenario.toml, written before any
/// figure, so that a figure that cannot be drawn loses no results. A trajectory that could not
/// be written whole (a full disk) keeps its complete rows, and the summary still says how the
/// run ended, with the cause; the error then stops the run before any figure is drawn.
fn write_data(
    out: &Path,
    plan: &sim::Plan,
    s: &mut sim::Summary,
    stream: output::CsvStream,
) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    let csv = stream.finish();
    if let Err(e) = &csv {
        record_output_failure(s, e);
        rows_on_disk(out, s);
    }
    let mut failed = csv.as_ref().err().map(|e| e.to_string());
    let mut summary = output::write_summary(out, s);
    if let Some(f) = &mut failed {
        summary = cut_rows_until_summary_fits(out, s, summary, f);
    }
    let scenario_file = output::write_scenario(out, plan);
    if let Some(e) = failed {
        let also = [summary.err(), scenario_file.err()]
            .into_iter()
            .flatten()
            .map(|e| format!("; {e}"))
            .collect::<String>();
        return Err(format!("{e}{also}").into());
    }
    Ok(vec![csv?, summary?, scenario_file?])
}

/// trajectory.csv's stream; with `--animate`, limited to what `iivs animate` reads (checked
/// before the run: a run it could not read is not started).
fn trajectory_stream(out: &Path, animate: bool) -> std::io::Result<output::CsvStream> {
    let stream = output::CsvStream::create(out)?;
    Ok(if animate {
        stream.with_byte_limit(sim::preflight::ByteLimit {
            bytes: sim::animate::MAX_TRAJECTORY_BYTES,
            by: "that `iivs animate` (--animate) reads",
        })
    } else {
        stream
    })
}

/// The command's result: success for a completed run, otherwise how it ended and where its
/// partial results are.
fn ended(s: &sim::Summary, out: &Path) -> CliResult {
    if s.status == sim::Status::Completed {
        return Ok(());
    }
    Err(format!(
        "the run ended {}: {}; the partial results are in {}",
        s.status,
        s.message.as_deref().unwrap_or("no reason given"),
        out.display()
    )
    .into())
}

/// A progress callback that draws the bar once the run has lasted a second (and says so in
/// `shown`).
fn progress_after_a_second(shown: &std::cell::Cell<bool>) -> impl Fn(f64) + '_ {
    let started = std::time::Instant::now();
    move |f: f64| {
        if started.elapsed().as_secs_f64() >= 1.0 {
            shown.set(true);
            super::draw_progress(f);
        }
    }
}

/// On a full disk (the kept rows fill it), rows are given up from the end of trajectory.csv, a
/// little more each time, until the summary that says where they stop fits; the cut is noted
/// in the summary's message and in `failed`. Returns the last attempt to write the summary.
fn cut_rows_until_summary_fits(
    out: &Path,
    s: &mut sim::Summary,
    mut summary: std::io::Result<PathBuf>,
    failed: &mut String,
) -> std::io::Result<PathBuf> {
    let path = out.join("trajectory.csv");
    for room in [64u64 << 10, 1 << 20, 16 << 20, u64::MAX] {
        if summary.is_ok() || !path.is_file() {
            break;
        }
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let Ok(t) = output::cut_rows(&path, len.saturating_sub(room)) else {
            break;
        };
        let kept = match t {
            Some(t) => format!("up to t = {t}"),
            None => "none".to_string(),
        };
        let note =
            format!(" (cut to the rows {kept} to make room for summary.json on a full device)");
        s.message = s.message.take().map(|m| format!("{m}{note}"));
        failed.push_str(&note);
        rows_on_disk(out, s);
        summary = output::write_summary(out, s);
    }
    summary
}

/// After a failed write: the summary's `rows` and `t_end` say what trajectory.csv holds (the
/// rows on disk, not the rows simulated; no row: 0 and t = 0).
fn rows_on_disk(out: &Path, s: &mut sim::Summary) {
    if let Ok((rows, t)) = output::rows_on_disk(&out.join("trajectory.csv")) {
        s.rows = rows;
        s.t_end = t.unwrap_or(0.0);
    }
}

/// A trajectory.csv that could not be finished makes the run "output_failed" (its verdict
/// "failed") with the error, naming the cause and the rows kept; a run that had already ended
/// otherwise keeps its status, the error appended to its message.
fn record_output_failure(s: &mut sim::Summary, e: &std::io::Error) {
    let what = format!("writing the rows failed: {e}");
    if s.status == sim::Status::Completed {
        s.status = sim::Status::OutputFailed;
        s.verdict = sim::Verdict::Failed;
        s.message = Some(what);
    } else if s.status == sim::Status::OutputFailed {
        // The run's message names the first error already; the file's adds the rows kept.
        let kept = e.to_string();
        let kept = kept.rsplit_once("; ").map_or("", |(_, k)| k);
        let before = s.message.take().unwrap_or_default();
        s.message = Some(format!("{before}; {kept}"));
    } else {
        let before = s.message.take().unwrap_or_default();
        s.message = Some(format!("{before}; then {what}"));
    }
}

/// A flag the first Ctrl-C (SIGINT), SIGTERM or SIGHUP sets (the run stops and keeps its
/// results); a second exits at once. Signals within a second of the first are the same
/// request (Slurm's SIGTERM reaches both iivs and the batch script that forwards it).
pub fn cancel_on_ctrl_c() -> Arc<AtomicBool> {
    let cancel = Arc::new(AtomicBool::new(false));
    let c = cancel.clone();
    let mut first: Option<std::time::Instant> = None;
    let _ = ctrlc::set_handler(move || {
        let again = c.swap(true, Ordering::SeqCst);
        match first {
            Some(t) if again && t.elapsed().as_secs_f64() >= 1.0 => std::process::exit(130),
            Some(_) => {}
            None => first = Some(std::time::Instant::now()),
        }
    });
    cancel
}

/// The run's summary in a few lines.
fn report(s: &sim::Summary) -> Result<String, std::fmt::Error> {
    let mut o = String::new();
    writeln!(
        o,
        "scenario {}: {} at t = {} s ({} rows, {} steps, {:.3} s wall)",
        s.scenario,
        s.status,
        Seconds(s.t_end),
        s.rows,
        s.steps,
        s.wall_seconds
    )?;
    if let Some(m) = &s.message {
        writeln!(o, "  {m}")?;
    }
    for w in &s.warnings {
        writeln!(o, "  warning: {w}")?;
    }
    if let Some(sw) = &s.coordinate_switch {
        writeln!(
            o,
            "  {} in joint coordinates from t = {} s ({}): torques inside the boundary layer are less accurate there",
            s.integrator, Seconds(sw.t), sw.reason
        )?;
    }
    let source = match s.image_velocity.as_str() {
        "sensor" => "a perfect image-velocity sensor (the paper's idealisation)",
        "model" => "the controller's estimate K-hat_p J qdot",
        "frames" => "a filtered derivative of the frames",
        _ => "",
    };
    if !source.is_empty() {
        writeln!(o, "  dy_c/dt from {source}")?;
    }
    writeln!(
        o,
        "  true |e_c|: final {:.3e}, peak {:.3e}, max over the last quarter {:.3e}, RMS {:.3e}",
        s.final_ec_norm, s.peak_ec_norm, s.max_ec_norm_last_quarter, s.rms_ec
    )?;
    writeln!(
        o,
        "  peak |tau| {:.3} N m; theta-hat {:?} (theta* {:?})",
        s.peak_tau,
        round4(&s.theta_final),
        round4(&s.theta_star)
    )?;
    Ok(o)
}

fn round4(x: &[f64]) -> Vec<f64> {
    x.iter().map(|v| (v * 1e4).round() / 1e4).collect()
}
