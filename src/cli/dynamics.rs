use std::path::PathBuf;

use iivs::algorithms::{evaluate_samples, ReferenceFrame, SampleRequest};
use iivs::Model;

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// The URDF file.
    urdf: PathBuf,
    /// JSON {"joints": [...], "q": [[...]], "v": [[...]], "a": [[...]]}.
    #[arg(long)]
    samples: PathBuf,
    /// The link whose placement and Jacobian are reported (default: the last link of the deepest chain).
    #[arg(long)]
    link: Option<String>,
    /// Reference frame of J and Jdot.
    #[arg(long, default_value = "local_world_aligned")]
    frame: ReferenceFrame,
}

pub fn run(args: Args) -> CliResult {
    let model = Model::from_urdf_file(&args.urdf)?;
    let text = std::fs::read_to_string(&args.samples)
        .map_err(|e| format!("cannot read {}: {e}", args.samples.display()))?;
    let request: SampleRequest = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a samples file: {e}", args.samples.display()))?;
    let report = evaluate_samples(&model, &request, args.link.as_deref(), args.frame)
        .map_err(|e| format!("{}: {e}", args.samples.display()))?;
    super::emit(&format!("{}\n", serde_json::to_string_pretty(&report)?))?;
    Ok(())
}
