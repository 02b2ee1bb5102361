use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use iivs::plots::animation::AnimationOptions;
use iivs::sim::animate::animate_run;

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// A run's output folder (what `iivs simulate --out DIR` wrote: trajectory.csv,
    /// summary.json, scenario.toml).
    out_dir: PathBuf,
    /// Frames per second (1..=50).
    #[arg(long, default_value_t = 20.0)]
    fps: f64,
    /// Simulated seconds per second of playback (default: the first 20 s at 1x, the rest at
    /// the speed that plays it within 20 s).
    #[arg(long)]
    speed: Option<f64>,
    /// Start of the simulated time window (s).
    #[arg(long = "from", value_name = "T0")]
    from: Option<f64>,
    /// End of the simulated time window (s).
    #[arg(long = "to", value_name = "T1")]
    to: Option<f64>,
    /// Frame size in pixels.
    #[arg(long, value_name = "WxH", default_value = "960x480")]
    size: String,
}

/// `WIDTHxHEIGHT` in pixels.
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("--size '{s}': expected WIDTHxHEIGHT in pixels, e.g. 960x480");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    Ok((
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    ))
}

pub fn run(args: Args) -> CliResult {
    let (width, height) = parse_size(&args.size)?;
    let opts = AnimationOptions {
        width,
        height,
        fps: args.fps,
        speed: args.speed,
        from: args.from,
        to: args.to,
        ..AnimationOptions::default()
    };
    // A folder a run is still writing is refused (a missing one is reported by animate_run).
    let _lock = if args.out_dir.is_dir() {
        Some(super::lock_out(&args.out_dir)?)
    } else {
        None
    };
    let line = animate(&args.out_dir, &opts)?;
    super::emit(&line)?;
    Ok(())
}

/// Draws DIR/animation.gif (a progress bar on a terminal once it has taken a second) and
/// returns the lines that report it.
pub(super) fn animate(
    dir: &Path,
    opts: &AnimationOptions,
) -> Result<String, Box<dyn std::error::Error>> {
    let tty = std::io::stderr().is_terminal();
    let started = Instant::now();
    let shown = std::cell::Cell::new(false);
    let progress = |f: f64| {
        if started.elapsed().as_secs_f64() >= 1.0 {
            shown.set(true);
            super::draw_progress(f);
        }
    };
    let done = animate_run(dir, opts, if tty { Some(&progress) } else { None });
    if shown.get() {
        super::note("\n");
    }
    let done = done?;
    let r = &done.report;
    let bytes = std::fs::metadata(&done.path).map(|m| m.len()).unwrap_or(0);
    let playback: f64 = r.delays.iter().map(|&d| d as f64 / 100.0).sum();
    let mut o = String::new();
    for w in &done.warnings {
        o.push_str(&format!("  warning: {w}\n"));
    }
    o.push_str(&format!(
        "  wrote {} ({} frames, {}x{} px, {:.2} MB, {:.1} s of playback for t = {:.2} .. {:.2} s, drawn in {:.1} s)\n",
        done.path.display(),
        r.frames,
        r.width,
        r.height,
        bytes as f64 / 1e6,
        playback,
        r.times.first().copied().unwrap_or(0.0),
        r.times.last().copied().unwrap_or(0.0),
        started.elapsed().as_secs_f64()
    ));
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::parse_size;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("960x480"), Ok((960, 480)));
        assert_eq!(parse_size("640X360"), Ok((640, 360)));
        for bad in ["960", "x480", "960x", "-1x5", "axb", ""] {
            assert!(parse_size(bad).unwrap_err().contains("--size"), "{bad}");
        }
    }
}
