use std::path::{Component, Path, PathBuf};

use iivs::sim::init::{init_scenario, InitOptions};
use iivs::Model;

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// The arm's URDF.
    urdf: PathBuf,
    /// The end link the camera sees (the marker).
    #[arg(long)]
    link: String,
    /// The joints that move it in a plane, root first: two, or three to six about parallel
    /// axes (a k-joint scenario: the redundant cascade with a null-space posture law).
    #[arg(long, num_args = 2..=6, value_names = ["J1", "J2"])]
    active: Vec<String>,
    /// A locked joint's angle, NAME=VALUE (repeatable); the others are chosen: 0 within their
    /// limits, else the middle of them.
    #[arg(long = "locked", value_name = "NAME=VALUE")]
    locked: Vec<String>,
    /// K_p of (71): rotation PHI (rad) and discrepancy H.
    #[arg(long, num_args = 2, value_names = ["PHI", "H"], default_values_t = [0.5, 0.5], allow_negative_numbers = true)]
    camera: Vec<f64>,
    /// Write the scenario here (default: standard output); its robot.urdf is then relative to
    /// the file's folder.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub(crate) fn parse_lock(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or(format!("--locked {text}: want NAME=VALUE"))?;
    let q: f64 = value
        .trim()
        .parse()
        .map_err(|e| format!("--locked {text}: {e}"))?;
    if !q.is_finite() {
        return Err(format!("--locked {text}: the angle must be finite"));
    }
    Ok((name.trim().to_string(), q))
}

/// `target` relative to the folder `base` (both absolute), or `target` itself when they share
/// no root.
fn relative_to(base: &Path, target: &Path) -> PathBuf {
    let (b, t): (Vec<Component>, Vec<Component>) =
        (base.components().collect(), target.components().collect());
    let common = b.iter().zip(&t).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return target.to_path_buf();
    }
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c);
    }
    out
}

/// The URDF path as the scenario names it: relative to the output file's folder, or absolute.
fn urdf_path(urdf: &Path, out: Option<&Path>) -> Result<String, String> {
    let abs = urdf
        .canonicalize()
        .map_err(|e| format!("{}: {e}", urdf.display()))?;
    let path = match out {
        Some(out) => {
            let dir = out.parent().filter(|d| !d.as_os_str().is_empty());
            let dir = std::path::absolute(dir.unwrap_or(Path::new(".")))
                .map_err(|e| format!("{}: {e}", out.display()))?;
            let dir = dir.canonicalize().unwrap_or(dir);
            relative_to(&dir, &abs)
        }
        None => abs,
    };
    path.to_str()
        .map(str::to_string)
        .ok_or(format!("{}: the path is not UTF-8", urdf.display()))
}

pub fn run(args: Args) -> CliResult {
    let locked = args
        .locked
        .iter()
        .map(|l| parse_lock(l))
        .collect::<Result<Vec<_>, _>>()?;
    let model = Model::from_urdf_file(&args.urdf)?;
    let options = InitOptions {
        urdf_path: urdf_path(&args.urdf, args.out.as_deref())?,
        link: args.link,
        active: args.active.clone(),
        locked,
        camera: (args.camera[0], args.camera[1]),
    };
    let made = init_scenario(&model, &options)?;
    for c in &made.choices {
        super::note(&format!("init: {c}\n"));
    }
    match &args.out {
        Some(out) => {
            std::fs::write(out, &made.toml).map_err(|e| format!("{}: {e}", out.display()))?;
            super::note(&format!("init: wrote {}\n", out.display()));
        }
        None => super::emit(&made.toml)?,
    }
    Ok(())
}
