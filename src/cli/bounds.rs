use std::path::PathBuf;

use iivs::sim::scenario::{too_many, AnyScenario, MAX_GRID_POINTS};
use iivs::task::{
    derive_bounds, derive_redundant_bounds, sample_count, BoundsSampling, DerivedBounds,
    DerivedBoundsOptions, PlanarTask, PlanarTaskSpec, RedundantTask, RedundantTaskSpec,
};
use iivs::Model;

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// A scenario (.toml: its robot section defines the task, two joints or k) or a URDF (then
    /// give --link and --active).
    input: PathBuf,
    /// With a URDF: the controlled link.
    #[arg(long)]
    link: Option<String>,
    /// With a URDF: the active joints, root first (two, or three to six about parallel axes).
    #[arg(long, num_args = 2..=6, value_name = "JOINT")]
    active: Option<Vec<String>>,
    /// With a URDF: a locked joint, NAME=ANGLE (repeatable; others are locked at 0).
    #[arg(long = "lock", value_name = "NAME=ANGLE")]
    locks: Vec<String>,
    /// Grid points per active joint over its limits (cut to one turn): grid^k points in all,
    /// at most 4e6 (the cap of a scenario's robust.rho.grid). Default 61 for two joints; for k
    /// joints the most with grid^k <= 2e5 (58 for three, 21 for four, 7 for six).
    #[arg(long)]
    grid: Option<usize>,
    /// Safety margin: every sampled maximum is multiplied by 1 + margin.
    #[arg(long, default_value_t = 0.1)]
    margin: f64,
}

/// The task the bounds are derived for.
enum Task {
    Two(Box<PlanarTask>),
    Many(Box<RedundantTask>),
}

impl Task {
    fn k(&self) -> usize {
        match self {
            Task::Two(_) => 2,
            Task::Many(t) => t.k(),
        }
    }
}

pub fn run(args: Args) -> CliResult {
    let is_scenario = args.input.extension().is_some_and(|e| e == "toml");
    let mut friction = None;
    let task = if is_scenario {
        if args.link.is_some() || args.active.is_some() || !args.locks.is_empty() {
            return Err("with a scenario, the task is its [robot] section: --link, --active and --lock apply to a URDF only".into());
        }
        match AnyScenario::load(Some(&args.input), &[])? {
            AnyScenario::Planar(s) => {
                friction = Some(joint_friction(&s));
                Task::Two(Box::new(iivs::sim::build::nominal_task(&s)?))
            }
            AnyScenario::Redundant(r) => {
                Task::Many(Box::new(iivs::sim::redundant::redundant_nominal_task(&r)?))
            }
        }
    } else {
        urdf_task(&args)?
    };
    let bounds = derive(&task, &args)?;
    let mut out = serde_json::to_value(&bounds)?;
    if let (Some(f), Some(map)) = (friction, out.as_object_mut()) {
        map.insert("joint_friction".into(), f);
    }
    super::emit(&format!("{}\n", serde_json::to_string_pretty(&out)?))?;
    Ok(())
}

/// The task of `--link`, `--active` and `--lock` on the URDF `args.input`.
fn urdf_task(args: &Args) -> Result<Task, Box<dyn std::error::Error>> {
    let model = Model::from_urdf_file(&args.input)?;
    let link = args.link.clone().ok_or("with a URDF, give --link")?;
    super::link_frame(&model, &args.input, &link)?;
    let active = args
        .active
        .clone()
        .ok_or("with a URDF, give --active JOINT1 JOINT2 [JOINT3 ...]")?;
    let mut locks = Vec::new();
    for l in &args.locks {
        locks.push(parse_lock(&model, l)?);
    }
    Ok(if active.len() == 2 {
        let mut spec = PlanarTaskSpec::new(&link, [&active[0], &active[1]]);
        for (name, angle) in locks {
            spec = spec.lock(name, angle);
        }
        Task::Two(Box::new(PlanarTask::new(&model, &spec)?))
    } else {
        let names: Vec<&str> = active.iter().map(String::as_str).collect();
        let mut spec = RedundantTaskSpec::new(&link, &names);
        for (name, angle) in locks {
            spec = spec.lock(name, angle);
        }
        Task::Many(Box::new(RedundantTask::new(&model, &spec)?))
    })
}

/// The bounds over the grid of `--grid` (or the default for the task's joints).
fn derive(task: &Task, args: &Args) -> Result<DerivedBounds, Box<dyn std::error::Error>> {
    let k = task.k();
    let per_joint = args.grid.unwrap_or_else(|| default_grid(k));
    let sampling = BoundsSampling::Grid { per_joint };
    if let Some(why) = too_many(
        "grid points",
        sample_count(sampling, k) as f64,
        MAX_GRID_POINTS,
    ) {
        return Err(format!("--grid {per_joint} over {k} joints: {why}").into());
    }
    let options = DerivedBoundsOptions {
        sampling,
        margin: args.margin,
        range: None,
    };
    Ok(match task {
        Task::Two(t) => derive_bounds(t, &options)?,
        Task::Many(t) => derive_redundant_bounds(t, &options)?,
    })
}

/// 61 points per joint for two joints; for k, the most with `n^k <= 2e5`.
fn default_grid(k: usize) -> usize {
    if k == 2 {
        return 61;
    }
    (2..)
        .take_while(|&n| sample_count(BoundsSampling::Grid { per_joint: n }, k) <= 200_000)
        .last()
        .unwrap_or(2)
}

/// A scenario's joint-friction terms of rho (`robust.rho.viscous`, `robust.rho.coulomb`)
/// beside the plant's friction (`[plant]`), and whether they bound it (b >= every joint's
/// viscous coefficient, c >= every joint's Coulomb torque).
fn joint_friction(s: &iivs::sim::Scenario) -> serde_json::Value {
    let (viscous, coulomb) = s.robust.rho.friction();
    let max = |v: [f64; 2]| v[0].max(v[1]);
    let (pv, pc) = (max(s.plant.viscous), max(s.plant.coulomb));
    serde_json::json!({
        "rho_viscous": viscous,
        "rho_coulomb": coulomb,
        "plant_viscous_max": pv,
        "plant_coulomb_max": pc,
        "covers_plant": viscous >= pv && coulomb >= pc,
        "term": "|J^-1| (viscous |qd| + sqrt(2) coulomb), added to rho",
    })
}

/// `--lock NAME=ANGLE`: a joint of the URDF and an angle within its position limits (as a
/// scenario's `robot.locked` must be).
fn parse_lock<'a>(model: &Model, l: &'a str) -> Result<(&'a str, f64), String> {
    let (name, angle) = l
        .split_once('=')
        .ok_or_else(|| format!("--lock {l}: expected NAME=ANGLE"))?;
    let (name, angle) = (name.trim(), angle.trim());
    let angle: f64 = angle
        .parse()
        .ok()
        .filter(|a: &f64| a.is_finite())
        .ok_or_else(|| format!("--lock {l}: '{angle}' is not a finite number"))?;
    let j = model.joint_id(name).ok_or_else(|| {
        let joints = model.joint_names().join(", ");
        format!("--lock {l}: no joint named '{name}' in the URDF (joints: {joints})")
    })?;
    let lim = model.joints[j].limits;
    if !(lim.lower..=lim.upper).contains(&angle) {
        return Err(format!(
            "--lock {l}: {angle} is outside the limits [{}, {}] of joint '{name}'",
            lim.lower, lim.upper
        ));
    }
    Ok((name, angle))
}
