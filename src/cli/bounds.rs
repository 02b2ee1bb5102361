use std::path::PathBuf;

use iivs::task::{derive_bounds, BoundsSampling, DerivedBoundsOptions, PlanarTask, PlanarTaskSpec};
use iivs::Model;

use super::simulate::load_scenario;
use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// A scenario (.toml: its robot section defines the task) or a URDF (then give --link and
    /// --active).
    input: PathBuf,
    /// With a URDF: the controlled link.
    #[arg(long)]
    link: Option<String>,
    /// With a URDF: the two active joints.
    #[arg(long, num_args = 2, value_names = ["JOINT1", "JOINT2"])]
    active: Option<Vec<String>>,
    /// With a URDF: a locked joint, NAME=ANGLE (repeatable; others are locked at 0).
    #[arg(long = "lock", value_name = "NAME=ANGLE")]
    locks: Vec<String>,
    /// Grid points per active joint over its limits (cut to one turn); at most 2000 (the
    /// 4e6-point cap of a scenario's robust.rho.grid).
    #[arg(long, default_value_t = 61)]
    grid: usize,
    /// Safety margin: every sampled maximum is multiplied by 1 + margin.
    #[arg(long, default_value_t = 0.1)]
    margin: f64,
}

pub fn run(args: Args) -> CliResult {
    super::refuse_large_grid(args.grid)?;
    let is_scenario = args.input.extension().is_some_and(|e| e == "toml");
    let mut friction = None;
    let task = if is_scenario {
        if args.link.is_some() || args.active.is_some() || !args.locks.is_empty() {
            return Err("with a scenario, the task is its [robot] section: --link, --active and --lock apply to a URDF only".into());
        }
        let s = load_scenario(Some(&args.input), &[])?;
        friction = Some(joint_friction(&s));
        iivs::sim::build::nominal_task(&s)?
    } else {
        let model = Model::from_urdf_file(&args.input)?;
        let link = args.link.clone().ok_or("with a URDF, give --link")?;
        super::link_frame(&model, &args.input, &link)?;
        let active = args
            .active
            .clone()
            .ok_or("with a URDF, give --active JOINT1 JOINT2")?;
        let mut spec = PlanarTaskSpec::new(&link, [&active[0], &active[1]]);
        for l in &args.locks {
            let (name, angle) = parse_lock(&model, l)?;
            spec = spec.lock(name, angle);
        }
        PlanarTask::new(&model, &spec)?
    };
    let options = DerivedBoundsOptions {
        sampling: BoundsSampling::Grid {
            per_joint: args.grid,
        },
        margin: args.margin,
        range: None,
    };
    let bounds = derive_bounds(&task, &options)?;
    let mut out = serde_json::to_value(&bounds)?;
    if let (Some(f), Some(map)) = (friction, out.as_object_mut()) {
        map.insert("joint_friction".into(), f);
    }
    super::emit(&format!("{}\n", serde_json::to_string_pretty(&out)?))?;
    Ok(())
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
