//! Argument parsing and dispatch. Each subcommand lives in its own file and only formats what the
//! library computes.

mod animate;
mod bench;
mod bounds;
mod check;
mod dynamics;
mod init;
mod inspect;
mod scenario;
mod simulate;
mod sweep;
mod timing;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "iivs",
    version,
    about = "I&I adaptive visual servoing of URDF manipulators"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a URDF: joints in order (kind, axis, limits), links, total mass, warnings.
    Inspect(inspect::Args),
    /// Write a complete, commented scenario for an arm from its URDF, end link and two active
    /// joints: a well-conditioned start, valid locks, a reachable curve anchored at the start,
    /// derived rho, the digital law; one line per choice saying why.
    Init(init::Args),
    /// Dynamics quantities at given states, as JSON (tau, M, C, g, J, Jdot, placement).
    Dynamics(dynamics::Args),
    /// Run a scenario (default: the paper's Section V) and write trajectory.csv, summary.json,
    /// scenario.toml (the scenario as it ran) and the figures.
    Simulate(simulate::Args),
    /// Draw a finished run's folder as animation.gif: the arm in its task plane and the camera
    /// image, frame by frame.
    Animate(animate::Args),
    /// Time the dynamics algorithms (ns per call, JSON), to compare with benches/pinocchio.
    Bench(bench::Args),
    /// The stability certificate of a scenario: condition (15), alpha, delta, gamma of (59)-(62)
    /// and the smallest eigenvalue of B of (55).
    Check(check::Args),
    /// Norm bounds |M| <= m_max, |C| <= c_max |qd|, |G| <= g_max of a planar task, derived from
    /// its URDF by sampling (for rho of (32)); paste them into a scenario's [robust.rho].
    Bounds(bounds::Args),
    /// Many simulations of a scenario in parallel with keys varied over grids or random draws:
    /// sweep.csv (one row per run), sweep.json, sweep.png.
    Sweep(sweep::Args),
    /// Check and concatenate the shards of a sweep (`iivs sweep --shard I/N`) in order.
    SweepMerge(sweep::MergeArgs),
    /// The scenario key reference: every key with its Section V value and meaning (`--keys`).
    Scenario(scenario::Args),
}

/// Runs the command line; returns the process exit code. Errors go to stderr, never stdout.
pub fn run() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(a) => inspect::run(a),
        Command::Init(a) => init::run(a),
        Command::Dynamics(a) => dynamics::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Animate(a) => animate::run(a),
        Command::Check(a) => check::run(a),
        Command::Bounds(a) => bounds::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::SweepMerge(a) => sweep::run_merge(a),
        Command::Scenario(a) => scenario::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            let top = e.to_string();
            note(&format!("iivs: error: {top}\n"));
            // A cause already spelled out in the message above is not repeated.
            let mut shown = top;
            let mut source = e.source();
            while let Some(s) = source {
                let text = s.to_string();
                if !shown.contains(&text) {
                    note(&format!("  caused by: {text}\n"));
                    shown.push_str(&text);
                }
                source = s.source();
            }
            1
        }
    }
}

/// Writes `text` to stdout. A closed stdout (`iivs inspect ... | head -1`) is not an error: the
/// reader has what it wanted, so the rest is dropped quietly.
pub fn emit(text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other,
    }
}

/// Writes `text` to stderr. A stderr that cannot take it (a closed pipe, a full device) loses
/// the text, nothing else: `eprint!` panics there, which turned exit code 1 into 101 and lost
/// `iivs bench`'s report.
pub(crate) fn note(text: &str) {
    use std::io::Write;
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// The CLI's error type: any library error, with context.
pub type CliResult = Result<(), Box<dyn std::error::Error>>;

/// Refuses a `--grid` of more points over two axes than a scenario's `robust.rho.grid` may take.
fn refuse_large_grid(grid: usize) -> CliResult {
    match iivs::sim::scenario::grid_too_large(grid) {
        Some(why) => Err(format!("--grid {grid}: {why}").into()),
        None => Ok(()),
    }
}

/// The frame of `--link NAME` in the model read from `urdf`, or an error that says the URDF has
/// no such link and lists the links it has.
fn link_frame(model: &iivs::Model, urdf: &std::path::Path, name: &str) -> Result<usize, String> {
    model.frame_id(name).ok_or_else(|| {
        format!(
            "--link {name}: no link named '{name}' in {} (links: {})",
            urdf.display(),
            model.link_names().join(", ")
        )
    })
}

/// The progress bar at fraction `f`, redrawn in place on stderr.
pub(crate) fn draw_progress(f: f64) {
    draw_progress_with(f, "");
}

/// [`draw_progress`] followed by `detail` (counts, rate, ETA).
pub(crate) fn draw_progress_with(f: f64, detail: &str) {
    let width = 40;
    let n = ((f.clamp(0.0, 1.0)) * width as f64) as usize;
    note(&format!(
        "\r  [{}{}] {:5.1}%{detail}",
        "#".repeat(n),
        " ".repeat(width - n),
        100.0 * f
    ));
}

/// Creates and locks an output folder for this process ([`iivs::files::lock_dir`]); the error
/// names the folder.
pub(crate) fn lock_out(dir: &std::path::Path) -> Result<iivs::files::DirLock, String> {
    iivs::files::lock_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))
}
