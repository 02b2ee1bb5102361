use std::fmt::Write as _;
use std::path::PathBuf;

use iivs::multibody::signless_zero;
use iivs::task::{planar_pair_candidates, PlanarTask, PlanarTaskSpec, PlanarTolerances};
use iivs::{Data, Model};

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// The URDF file.
    urdf: PathBuf,
}

pub fn run(args: Args) -> CliResult {
    let model = Model::from_urdf_file(&args.urdf)?;
    let mut o = iivs::multibody::summary(&model);
    world_axes(&model, &mut o)?;
    planar_pairs(&model, &mut o)?;
    super::emit(&o)?;
    Ok(())
}

/// Each joint's axis in world coordinates at q = 0 (the summary above gives it in the joint's
/// own frame).
fn world_axes(model: &Model, o: &mut String) -> std::fmt::Result {
    let mut data = Data::new(model);
    let q = vec![0.0; model.nv()];
    if iivs::algorithms::forward_kinematics(model, &mut data, &q).is_err() {
        return Ok(());
    }
    writeln!(o, "world axes at the zero pose (q = 0):")?;
    for (i, j) in model.joints.iter().enumerate() {
        let a = (data.o_m_i[i].rot * j.axis().into_inner()).map(|c| signless_zero(c, 3));
        writeln!(
            o,
            "  {i:>2} {:<24} ({:+.3}, {:+.3}, {:+.3})",
            j.name, a.x, a.y, a.z
        )?;
    }
    Ok(())
}

/// At most this many planar pairs are listed: a chain of n parallel joints has n (n - 1) / 2,
/// and each is checked by building its task.
const MAX_PAIRS_LISTED: usize = 24;

/// The joint pairs that drive the default end link in a plane with the other joints at 0:
/// the pairs a planar task (and a scenario's `robot.active_joints`) can use. Pairs whose axes
/// cannot span a plane are passed over without building a task; of the others, the first
/// [`MAX_PAIRS_LISTED`] that make a task are listed and the rest counted.
fn planar_pairs(model: &Model, o: &mut String) -> std::fmt::Result {
    let end_frame = model.default_end_frame();
    let end = &model.frames[end_frame].name;
    let names = model.joint_names();
    let candidates = planar_pair_candidates(model, end_frame, PlanarTolerances::default().angle);
    let mut found = Vec::new();
    let mut unchecked = 0;
    for [a, b] in candidates {
        if found.len() == MAX_PAIRS_LISTED {
            unchecked += 1;
            continue;
        }
        let spec = PlanarTaskSpec::new(end, [names[a], names[b]]);
        if let Ok(task) = PlanarTask::new(model, &spec) {
            found.push((task.active_joints().clone(), task.normal()));
        }
    }
    writeln!(o, "planar pairs for end link '{end}' (other joints at 0):")?;
    if found.is_empty() {
        writeln!(o, "  none")?;
    }
    for ([a, b], n) in found {
        let n = n.map(|c| signless_zero(c, 3));
        writeln!(
            o,
            "  {a} + {b}: plane normal ({:+.3}, {:+.3}, {:+.3})",
            n.x, n.y, n.z
        )?;
    }
    if unchecked > 0 {
        writeln!(
            o,
            "  ... and {unchecked} more pairs whose axes span a plane, not checked further \
             (`iivs check` with robot.active_joints checks one)"
        )?;
    }
    Ok(())
}
