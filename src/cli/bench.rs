use std::path::PathBuf;

use super::timing::{self as bench, BenchOptions};
use iivs::Model;

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// The URDF file.
    urdf: PathBuf,
    /// The frame of frame_jacobian and jacobian_dot (default: the last link of the deepest chain).
    #[arg(long)]
    link: Option<String>,
    /// Calls per timed repetition (states cycled through); at most 1000000.
    #[arg(long, default_value_t = BenchOptions::default().iters)]
    iters: usize,
    /// Timed repetitions per operation (the median is reported); at most 1000.
    #[arg(long, default_value_t = BenchOptions::default().repetitions)]
    reps: usize,
    /// States CSV (header q_<joint>..., v_..., a_..., tau_...), e.g. benches/pinocchio/states_ur5.csv;
    /// default: 1000 random states, seed 7.
    #[arg(long)]
    states: Option<PathBuf>,
    /// Time only these operations (comma-separated, e.g. rnea,crba); the others are left out.
    #[arg(long, value_delimiter = ',')]
    only: Option<Vec<String>>,
}

/// Refuses no calls or repetitions, and more than a bench may take.
fn refuse_bad_counts(args: &Args) -> CliResult {
    if args.iters == 0 || args.reps == 0 {
        return Err("--iters and --reps must be at least 1".into());
    }
    for (flag, n, limit) in [
        ("--iters", args.iters, bench::MAX_ITERS),
        ("--reps", args.reps, bench::MAX_REPETITIONS),
    ] {
        if n > limit {
            return Err(format!("{flag} {n}: more than the {limit} a bench may take").into());
        }
    }
    Ok(())
}

pub fn run(args: Args) -> CliResult {
    refuse_bad_counts(&args)?;
    let model = Model::from_urdf_file(&args.urdf)?;
    let frame = match &args.link {
        Some(name) => super::link_frame(&model, &args.urdf, name)?,
        None => model.default_end_frame(),
    };
    let states = match &args.states {
        Some(path) => bench::read_states(&model, path)?,
        None => bench::random_states(&model, bench::RANDOM_STATES, bench::RANDOM_SEED),
    };
    let opts = BenchOptions {
        iters: args.iters,
        repetitions: args.reps,
    };
    let report = bench::bench(
        &model,
        &args.urdf.display().to_string(),
        frame,
        &states,
        &opts,
        args.only.as_deref(),
    )?;
    let cpu = &report.cpu;
    super::note(&format!(
        "iivs bench: CPU {} (SIMD: {}); this binary uses {}\n",
        if cpu.model.is_empty() {
            "unknown"
        } else {
            &cpu.model
        },
        cpu.simd.join(" "),
        cpu.compiled_for.join(" ")
    ));
    super::emit(&format!("{}\n", serde_json::to_string(&report)?))?;
    Ok(())
}
