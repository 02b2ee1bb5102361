//! `iivs animate`: a finished run's folder (`trajectory.csv`, `summary.json` and the
//! `scenario.toml` it ran) drawn as `animation.gif` by [`crate::plots::animation`], for a run
//! of two joints or of three or more (every active joint drawn: its angles are the columns
//! `q1` ... `qk`). A run that stopped early (singular, diverged, interrupted, ...) is drawn up
//! to its last row, with how it ended on the last frame.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::build::plant_task;
use super::columns::{ANIMATION, JOINT_Q};
use super::output::write_atomic;
use super::redundant::redundant_plant_task;
use super::scenario::AnyScenario;
use super::scenario::UrdfSource;
use super::seconds::Seconds;
use super::{Scenario, ScenarioError};
use crate::files::{read_text_limited, MAX_INPUT_BYTES};
use crate::plots::animation::{
    check, write_animation, AnimationError, AnimationInput, AnimationOptions, AnimationReport,
    Skeleton,
};
use crate::records::Records;
use crate::task::PlanarArm;

/// The largest trajectory.csv read (a run of 2e6 rows, the most a scenario may ask for).
pub const MAX_TRAJECTORY_BYTES: u64 = 1 << 30;

/// What to check when trajectory.csv or summary.json is missing.
const RUN_FOLDER_HINT: &str = "is this a run's output folder?";

/// Why a run folder could not be animated. Every variant names the path.
#[derive(Debug, thiserror::Error)]
pub enum AnimateError {
    /// The folder does not exist or is not a directory.
    #[error("{}: no such directory (give the output folder of an `iivs simulate` run)", .0.display())]
    NoFolder(PathBuf),
    /// A file the animation needs is not in the folder.
    #[error("{}: not found ({hint})", .path.display())]
    Missing {
        /// The file looked for.
        path: PathBuf,
        /// What to do about it.
        hint: &'static str,
    },
    /// A file could not be read or makes no sense.
    #[error("{}: {message}", .path.display())]
    Bad {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The recorded scenario does not build (e.g. its URDF is gone).
    #[error("{}: {source}", .path.display())]
    Scenario {
        /// scenario.toml.
        path: PathBuf,
        /// Why it does not build.
        source: ScenarioError,
    },
    /// The options, the data or the drawing.
    #[error("{0}")]
    Animation(#[from] AnimationError),
    /// Writing animation.gif.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// What `iivs animate` reads from a run's folder.
pub struct RunFolder {
    /// trajectory.csv's columns that the animation draws ([`ANIMATION`], with `q1` ... `qk`
    /// for k joints).
    pub records: Records,
    /// scenario.toml (of either path).
    pub scenario: AnyScenario,
    /// The summary's `scenario` (the scenario's name).
    pub name: String,
    /// The summary's `status` ("completed", "singular", ...).
    pub status: String,
    /// The summary's `t_end`: the time the run reached.
    pub t_end: f64,
    /// The summary's `message` (why it stopped).
    pub message: Option<String>,
    /// The URDF fingerprint the run recorded for the arm drawn (plant or nominal).
    pub urdf_fnv1a64: Option<String>,
}

fn read(path: &Path, limit: u64, hint: &'static str) -> Result<String, AnimateError> {
    read_text_limited(path, limit).map_err(|e| io_error(path, e, hint))
}

fn io_error(path: &Path, e: std::io::Error, hint: &'static str) -> AnimateError {
    match e.kind() {
        std::io::ErrorKind::NotFound => AnimateError::Missing {
            path: path.to_path_buf(),
            hint,
        },
        _ => AnimateError::Bad {
            path: path.to_path_buf(),
            message: e.to_string(),
        },
    }
}

/// trajectory.csv parsed a line at a time, holding only the columns the animation draws
/// ([`ANIMATION`]'s and every joint angle `q<i>`: the scenario, read after, says how many
/// joints; not the file's text, nor the other signals), refusing a file of more than
/// [`MAX_TRAJECTORY_BYTES`].
fn read_trajectory(path: &Path) -> Result<Records, AnimateError> {
    let hint = RUN_FOLDER_HINT;
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e, hint))?;
    let bad = |message: String| AnimateError::Bad {
        path: path.to_path_buf(),
        message,
    };
    let size = file.metadata().map_err(|e| io_error(path, e, hint))?.len();
    if size > MAX_TRAJECTORY_BYTES {
        return Err(bad(format!(
            "{size} bytes, larger than the {} MiB a trajectory may have",
            MAX_TRAJECTORY_BYTES >> 20
        )));
    }
    // The limit again while reading, should the file grow meanwhile.
    let reader = std::io::BufReader::new(file.take(MAX_TRAJECTORY_BYTES));
    let read = ANIMATION.names();
    let angle = |name: &str| {
        let digits = name.strip_prefix(JOINT_Q.prefix);
        digits.is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    Records::from_csv_reader_keeping(reader, |name| read.contains(&name) || angle(name))
        .map_err(bad)
}

/// The active joints' angle columns of a run of `k` joints: `q1` ... `qk`.
fn angle_columns(k: usize) -> Vec<String> {
    (1..=k).map(|i| JOINT_Q.name(i)).collect()
}

/// The number of active joints of a scenario.
fn joints(s: &AnyScenario) -> usize {
    match s {
        AnyScenario::Planar(_) => 2,
        AnyScenario::Redundant(r) => r.k(),
    }
}

/// The two-joint sections of a scenario of either path.
fn common(s: &AnyScenario) -> &Scenario {
    match s {
        AnyScenario::Planar(s) => s,
        AnyScenario::Redundant(r) => &r.common,
    }
}

/// Reads a run's folder.
pub fn read_run(dir: &Path) -> Result<RunFolder, AnimateError> {
    if !dir.is_dir() {
        return Err(AnimateError::NoFolder(dir.to_path_buf()));
    }
    let records = read_trajectory(&dir.join("trajectory.csv"))?;
    let sum_path = dir.join("summary.json");
    let text = read(&sum_path, MAX_INPUT_BYTES, RUN_FOLDER_HINT)?;
    let bad = |message: String| AnimateError::Bad {
        path: sum_path.clone(),
        message,
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let field = |k: &str| v.get(k).and_then(|x| x.as_str()).map(str::to_string);
    let status = field("status").ok_or_else(|| bad("no \"status\"".into()))?;
    let scen_path = dir.join("scenario.toml");
    read(
        &scen_path,
        MAX_INPUT_BYTES,
        "written by `iivs simulate` since it records the scenario: run it again",
    )?;
    let scenario =
        AnyScenario::load(Some(&scen_path), &[]).map_err(|source| AnimateError::Scenario {
            path: scen_path.clone(),
            source,
        })?;
    let files = v.get("model_files");
    let print = |k: &str| {
        files
            .and_then(|f| f.get(k))
            .and_then(|x| x.as_str())
            .map(str::to_string)
    };
    Ok(RunFolder {
        records,
        name: field("scenario").unwrap_or_else(|| scenario.name().to_string()),
        t_end: v.get("t_end").and_then(|x| x.as_f64()).unwrap_or(f64::NAN),
        message: field("message"),
        urdf_fnv1a64: print("plant_urdf_fnv1a64").or_else(|| print("urdf_fnv1a64")),
        scenario,
        status,
    })
}

/// What [`animate_run`] made.
pub struct Animated {
    /// `DIR/animation.gif`.
    pub path: PathBuf,
    /// Its frames, times and panels.
    pub report: AnimationReport,
    /// E.g. the URDF changed since the run.
    pub warnings: Vec<String>,
    /// What the last frame says about how the run ended (`None`: it completed).
    pub end_note: Option<String>,
}

/// Draws `dir/animation.gif` from the run in `dir`. `opts` gives the size, rate, speed and
/// window; its title, image unit and end note are set from the run (the scenario's name and
/// unit; how the run ended when it did not complete).
pub fn animate_run(
    dir: &Path,
    opts: &AnimationOptions,
    progress: Option<&dyn Fn(f64)>,
) -> Result<Animated, AnimateError> {
    opts.validate()?;
    let run = read_run(dir)?;
    let scen_path = dir.join("scenario.toml");
    let (task, urdf) = arm_of(&run.scenario).map_err(|source| AnimateError::Scenario {
        path: scen_path.clone(),
        source,
    })?;
    let task = task.as_ref();
    let mut warnings = Vec::new();
    if run
        .urdf_fnv1a64
        .as_ref()
        .is_some_and(|f| *f != urdf.fnv1a64)
    {
        warnings.push(format!(
            "{} changed since the run (its fingerprint differs from summary.json's): the arm is drawn from the file as it is now",
            urdf.origin
        ));
    }
    // The loader's parse, so animate accepts every URDF that simulate does.
    let robot = crate::multibody::parse_robot(&urdf.text).map_err(|e| AnimateError::Bad {
        path: PathBuf::from(&urdf.origin),
        message: e.to_string(),
    })?;
    let skeleton = Skeleton::from_urdf(&robot, task).map_err(|message| AnimateError::Bad {
        path: PathBuf::from(&urdf.origin),
        message,
    })?;
    let mut o = opts.clone();
    o.title = run.name.clone();
    o.image_unit = common(&run.scenario)
        .camera
        .image_unit
        .clone()
        .unwrap_or_else(|| "image units".into());
    o.end_note = (run.status != "completed").then(|| {
        format!(
            "the run ended {} at t = {} s",
            run.status.replace('_', " "),
            Seconds(run.t_end)
        )
    });
    let angles = angle_columns(joints(&run.scenario));
    let q: Vec<&str> = angles.iter().map(String::as_str).collect();
    let columns = crate::plots::animation::AnimationColumns { q: &q, ..ANIMATION };
    check(&run.records, &columns, &o).map_err(|e| AnimateError::Bad {
        path: dir.join("trajectory.csv"),
        message: e.to_string(),
    })?;
    let input = AnimationInput {
        task,
        skeleton: &skeleton,
        records: &run.records,
        columns: &columns,
    };
    let mut report = None;
    let path = write_atomic(dir, "animation.gif", |w| {
        let r = write_animation(w, &input, &o, progress).map_err(std::io::Error::other)?;
        report = Some(r);
        Ok(())
    })?;
    let report = report.ok_or_else(|| std::io::Error::other("no animation was written"))?;
    Ok(Animated {
        path,
        report,
        warnings,
        end_note: o.end_note,
    })
}

/// The plant's planar task of a run's scenario (two joints or k) and its URDF.
fn arm_of(s: &AnyScenario) -> Result<(Box<dyn PlanarArm>, UrdfSource), ScenarioError> {
    Ok(match s {
        AnyScenario::Planar(s) => {
            let (task, urdf) = plant_task(s)?;
            (Box::new(task), urdf)
        }
        AnyScenario::Redundant(r) => {
            let (task, urdf) = redundant_plant_task(r)?;
            (Box::new(task), urdf)
        }
    })
}
