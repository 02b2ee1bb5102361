use std::fmt::Write as _;
use std::path::PathBuf;

use iivs::multibody::signless_zero;
use iivs::nalgebra::Vector2;
use iivs::task::{
    planar_pair_candidates_at, valid_lock_angle, PlanarTask, PlanarTaskSpec, PlanarTolerances,
    RedundantTask, RedundantTaskSpec,
};
use iivs::vision::Camera;
use iivs::{Data, Model};

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// The URDF file.
    urdf: PathBuf,
    /// The end link the planar pairs and the task are for (default: the URDF's deepest link).
    #[arg(long)]
    link: Option<String>,
    /// Two active joints: report their planar task (reach, link lengths in the plane, y(q),
    /// the condition of J, gravity against the effort limits).
    #[arg(long, num_args = 2, value_names = ["J1", "J2"])]
    active: Option<Vec<String>>,
    /// A locked joint's angle, NAME=VALUE (repeatable); the others are at 0 within their
    /// limits, else at the middle of them.
    #[arg(long = "locked", value_name = "NAME=VALUE")]
    locked: Vec<String>,
    /// The active joints' angles for the task report (default: the middle of their ranges).
    #[arg(long, num_args = 2, value_names = ["Q1", "Q2"], allow_negative_numbers = true)]
    q: Option<Vec<f64>>,
    /// A camera K_p of (71), rotation PHI and discrepancy H: also y_c(q) = K_p y(q).
    #[arg(long, num_args = 2, value_names = ["PHI", "H"], allow_negative_numbers = true)]
    camera: Option<Vec<f64>>,
    /// List planar pairs with a prismatic joint too (by default revolute pairs only: a
    /// finger's slide is no arm joint).
    #[arg(long)]
    prismatic: bool,
}

pub fn run(args: Args) -> CliResult {
    let model = Model::from_urdf_file(&args.urdf)?;
    let end_frame = match &args.link {
        Some(name) => super::link_frame(&model, &args.urdf, name)?,
        None => model.default_end_frame(),
    };
    let locked = args
        .locked
        .iter()
        .map(|l| super::init::parse_lock(l))
        .collect::<Result<Vec<_>, _>>()?;
    let q_locked = configuration(&model, &locked)?;
    let mut o = iivs::multibody::summary(&model);
    world_axes(&model, &q_locked, &mut o)?;
    planar_pairs(&model, end_frame, &q_locked, args.prismatic, &mut o)?;
    if let Some(active) = &args.active {
        task_report(&model, end_frame, active, &locked, &args, &mut o)?;
    }
    super::emit(&o)?;
    Ok(())
}

/// Every joint at its `--locked` angle, else at [`valid_lock_angle`].
fn configuration(model: &Model, locked: &[(String, f64)]) -> Result<Vec<f64>, String> {
    for (name, _) in locked {
        if model.joint_id(name).is_none() {
            return Err(format!(
                "--locked {name}: no such joint (joints: {})",
                model.joint_names().join(", ")
            ));
        }
    }
    Ok(model
        .joints
        .iter()
        .map(|j| match locked.iter().find(|(n, _)| *n == j.name) {
            Some((_, q)) => *q,
            None => valid_lock_angle(&j.limits),
        })
        .collect())
}

/// Each joint's axis in world coordinates at `q` (every joint at 0 within its limits, else at
/// their middle; the summary above gives it in the joint's own frame).
fn world_axes(model: &Model, q: &[f64], o: &mut String) -> std::fmt::Result {
    let mut data = Data::new(model);
    if iivs::algorithms::forward_kinematics(model, &mut data, q).is_err() {
        return Ok(());
    }
    let moved: Vec<String> = (model.joints.iter().zip(q))
        .filter(|(_, q)| **q != 0.0)
        .map(|(j, q)| format!("{} = {q:.4}", j.name))
        .collect();
    if moved.is_empty() {
        writeln!(o, "world axes at the zero pose (q = 0):")?;
    } else {
        writeln!(
            o,
            "world axes at q = 0 but {} (0 is outside their limits, or --locked):",
            moved.join(", ")
        )?;
    }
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

/// The joint pairs that drive the end link in a plane with the other joints at `q_locked`
/// (within their limits): the pairs a planar task (and a scenario's `robot.active_joints`)
/// can use. Pairs with a prismatic joint only with `prismatic`. Pairs whose axes cannot span
/// a plane are passed over without building a task; of the others, the first
/// [`MAX_PAIRS_LISTED`] that make a task are listed and the rest counted.
fn planar_pairs(
    model: &Model,
    end_frame: usize,
    q_locked: &[f64],
    prismatic: bool,
    o: &mut String,
) -> std::fmt::Result {
    let end = &model.frames[end_frame].name;
    let names = model.joint_names();
    let tol = PlanarTolerances::default().angle;
    let rotational = |j: usize| model.joints[j].kind.is_rotational();
    let candidates = planar_pair_candidates_at(model, end_frame, tol, q_locked)
        .into_iter()
        .filter(|p| prismatic || (rotational(p[0]) && rotational(p[1])));
    let mut found = Vec::new();
    let mut unchecked = 0;
    for [a, b] in candidates {
        if found.len() == MAX_PAIRS_LISTED {
            unchecked += 1;
            continue;
        }
        let mut spec = PlanarTaskSpec::new(end, [names[a], names[b]]);
        for (j, q) in model.joints.iter().zip(q_locked) {
            if j.name != names[a] && j.name != names[b] {
                spec = spec.lock(&j.name, *q);
            }
        }
        if let Ok(task) = PlanarTask::new(model, &spec) {
            found.push((task.active_joints().clone(), task.normal()));
        }
    }
    let kinds = if prismatic { "" } else { " revolute" };
    writeln!(
        o,
        "planar{kinds} pairs for end link '{end}' (other joints as in the world axes above):"
    )?;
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
    planar_sets(model, end_frame, q_locked, o)
}

/// Sets of more joints than this are named, not built (each pair's axes are checked over a
/// grid of the set's ranges).
const MAX_SET_CHECKED: usize = 6;

/// The sets of three or more revolute joints about parallel axes that drive the end link in a
/// plane (task::RedundantTask): for each class of mutually parallel joints on the link's path
/// (within [`PlanarTolerances::angle`], the other joints at `q_locked`), the whole class as one
/// set, built and checked when it has at most [`MAX_SET_CHECKED`] joints.
fn planar_sets(
    model: &Model,
    end_frame: usize,
    q_locked: &[f64],
    o: &mut String,
) -> std::fmt::Result {
    let end = &model.frames[end_frame].name;
    let names = model.joint_names();
    let tol = PlanarTolerances::default().angle;
    let rotational = |j: usize| model.joints[j].kind.is_rotational();
    let pairs: Vec<[usize; 2]> = planar_pair_candidates_at(model, end_frame, tol, q_locked)
        .into_iter()
        .filter(|p| rotational(p[0]) && rotational(p[1]))
        .collect();
    // Parallel revolute axes are an equivalence: each joint's class is itself and the joints
    // paired with it.
    let mut classes: Vec<Vec<usize>> = Vec::new();
    for &[a, b] in &pairs {
        match classes.iter_mut().find(|c| c.contains(&a)) {
            Some(c) if !c.contains(&b) => c.push(b),
            Some(_) => {}
            None => classes.push(vec![a, b]),
        }
    }
    classes.retain(|c| c.len() >= 3);
    if classes.is_empty() {
        return Ok(());
    }
    writeln!(
        o,
        "planar revolute sets of three or more joints for end link '{end}' (redundant for the \
         image task: task::RedundantTask):"
    )?;
    for class in classes {
        let set: Vec<&str> = class.iter().map(|&j| names[j]).collect();
        let label = set.join(" + ");
        if set.len() > MAX_SET_CHECKED {
            writeln!(o, "  {label} ({} joints), not checked further", set.len())?;
            continue;
        }
        let mut spec = RedundantTaskSpec::new(end, &set);
        for (j, q) in model.joints.iter().zip(q_locked) {
            if !set.contains(&j.name.as_str()) {
                spec = spec.lock(&j.name, *q);
            }
        }
        match RedundantTask::new(model, &spec) {
            Ok(task) => {
                let n = task.plane().normal().map(|c| signless_zero(c, 3));
                writeln!(
                    o,
                    "  {label} ({} joints), plane normal ({:+.3}, {:+.3}, {:+.3})",
                    set.len(),
                    n.x,
                    n.y,
                    n.z
                )?;
            }
            Err(e) => writeln!(o, "  {label}: {e}")?,
        }
    }
    Ok(())
}

/// The planar task of `--active` for the end link: reach and link lengths in the plane, y(q)
/// (and y_c(q) with `--camera`), the condition of J and the gravity torque against the
/// effort limits at `--q` (default: the middle of the ranges, cut to one turn).
fn task_report(
    model: &Model,
    end_frame: usize,
    active: &[String],
    locked: &[(String, f64)],
    args: &Args,
    o: &mut String,
) -> CliResult {
    let end = &model.frames[end_frame].name;
    let mut spec = PlanarTaskSpec::new(end, [active[0].as_str(), active[1].as_str()]);
    for (name, q) in locked {
        spec = spec.lock(name, *q);
    }
    let task = PlanarTask::new(model, &spec.with_valid_locks(model))
        .map_err(|e| format!("--active {} {}: {e}", active[0], active[1]))?;
    let [a0, a1] = task.active_joints().clone();
    let range = |i: usize| {
        use std::f64::consts::PI;
        let (lo, hi) = task.joint_range(i).unwrap_or((-PI, PI));
        (lo.max(-PI), hi.min(PI))
    };
    let q = match &args.q {
        Some(q) => Vector2::new(q[0], q[1]),
        None => Vector2::new(
            0.5 * (range(0).0 + range(0).1),
            0.5 * (range(1).0 + range(1).1),
        ),
    };
    let mut ws = task.workspace();
    let (reach, second) = reach_over_range(&task, range(0), range(1));
    writeln!(
        o,
        "planar task {a0} + {a1} moving '{end}' (joints in this order, root first):"
    )?;
    writeln!(
        o,
        "  reach over the ranges: {reach:.4} m from {a0}'s axis, {second:.4} m from {a1}'s"
    )?;
    writeln!(o, "  at q = [{:.4}, {:.4}]:", q.x, q.y)?;
    let y = task.position(&mut ws, &q)?;
    writeln!(o, "    y(q) = [{:.6}, {:.6}] m in the plane", y.x, y.y)?;
    if let Some(c) = &args.camera {
        let camera = Camera::from_rotation_and_discrepancy(c[0], c[1])?;
        let yc = camera.project(&y);
        writeln!(
            o,
            "    y_c(q) = [{:.6}, {:.6}] (K_p of (71), phi = {}, h = {})",
            yc.x, yc.y, c[0], c[1]
        )?;
    }
    match task.evaluate_kinematics(&mut ws, &q, &Vector2::zeros()) {
        Ok(st) => {
            writeln!(
                o,
                "    link lengths in the plane (axis to end link): {:.4} m ({a0}), {:.4} m ({a1})",
                st.j.column(0).norm(),
                st.j.column(1).norm()
            )?;
            writeln!(
                o,
                "    J: sigma_min = {:.4e}, sigma_max = {:.4e}, sigma_min / sigma_max = {:.4}",
                st.sigma_min,
                st.sigma_max,
                st.sigma_min / st.sigma_max
            )?;
        }
        Err(e) => writeln!(o, "    J: {e}")?,
    }
    let g = task.gravity(&mut ws, &q)?;
    for (i, name) in [a0, a1].iter().enumerate() {
        let effort = task.model().joints[i].limits.effort;
        writeln!(
            o,
            "    gravity torque on {name}: {:.4} of effort limit {effort} ({:.0} %; the URDF's masses)",
            g[i],
            100.0 * g[i].abs() / effort
        )?;
    }
    Ok(())
}

/// The largest distance in the plane from each active axis to the end link over a 25 x 25
/// grid of the ranges (|J|'s columns; for a revolute joint, the lever arm).
fn reach_over_range(task: &PlanarTask, r0: (f64, f64), r1: (f64, f64)) -> (f64, f64) {
    let mut ws = task.workspace();
    ws.dynamics_terms = false;
    let at = |r: (f64, f64), k: usize| r.0 + (r.1 - r.0) * k as f64 / 24.0;
    let (mut reach, mut second): (f64, f64) = (0.0, 0.0);
    for i in 0..=24 {
        for j in 0..=24 {
            let q = Vector2::new(at(r0, i), at(r1, j));
            if let Ok(st) = task.evaluate_kinematics(&mut ws, &q, &Vector2::zeros()) {
                reach = reach.max(st.j.column(0).norm());
                second = second.max(st.j.column(1).norm());
            }
        }
    }
    (reach, second)
}
