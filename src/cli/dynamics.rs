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
    // Checked before the samples are read: an unknown link is the URDF's matter, not theirs.
    if let Some(name) = &args.link {
        super::link_frame(&model, &args.urdf, name)?;
    }
    let text = iivs::files::read_text_limited(&args.samples, iivs::files::MAX_INPUT_BYTES)
        .map_err(|e| format!("cannot read {}: {e}", args.samples.display()))?;
    let request: SampleRequest = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a samples file: {e}", args.samples.display()))?;
    // Each sample's report is a few kilobytes of JSON: bound the output, not only the input.
    const MAX_SAMPLES: usize = 100_000;
    if request.q.len() > MAX_SAMPLES {
        return Err(format!(
            "{}: {} samples, more than the {MAX_SAMPLES} one call may evaluate",
            args.samples.display(),
            request.q.len()
        )
        .into());
    }
    let report = evaluate_samples(&model, &request, args.link.as_deref(), args.frame)
        .map_err(|e| format!("{}: {e}", args.samples.display()))?;
    // JSON has no NaN or infinity (serde writes null): a non-finite result is an error that
    // says which sample, never a silent null.
    let value = serde_json::to_value(&report)?;
    if let Some(k) = first_non_finite_sample(&value) {
        return Err(format!(
            "{}: sample {k}: a result is not finite (inputs too large for double precision?)",
            args.samples.display()
        )
        .into());
    }
    super::emit(&format!("{}\n", serde_json::to_string_pretty(&value)?))?;
    Ok(())
}

/// The index of the first sample whose report holds a null (a non-finite number).
fn first_non_finite_sample(report: &serde_json::Value) -> Option<usize> {
    fn has_null(v: &serde_json::Value) -> bool {
        match v {
            serde_json::Value::Null => true,
            serde_json::Value::Array(a) => a.iter().any(has_null),
            serde_json::Value::Object(o) => o.values().any(has_null),
            _ => false,
        }
    }
    report["samples"].as_array()?.iter().position(has_null)
}
