//! `iivs init`: a complete, commented scenario for an arm the repository does not know, written
//! from its URDF, the end link and two active joints, that runs and tracks as written (three to
//! six joints: a k-joint scenario, written by the module `init_redundant`).
//!
//! Every choice is derived, and the scenario says why in a comment beside it:
//! - locked joints: the angle given, else 0 when it lies within the joint's limits, else the
//!   middle of the limits;
//! - the start q_0: on a grid over the middle 70 % of the active joints' ranges, the best
//!   conditioned J (sigma_min / sigma_max) whose plant gravity torque G(q_0) (the plant 20 %
//!   heavier, as written) is at most half of each effort limit, and around which the disc
//!   that holds the desired curve for cameras up to twice as far off as the given one has
//!   inverse-kinematics solutions within the limits everywhere, at least half as well
//!   conditioned and within 80 % of the effort limits;
//! - the desired curve: an ellipse anchored at the start (`reference.anchor = "start"`,
//!   radii r and 0.75 r in the image, r the camera's scale times 5 % of the arm's size in the
//!   plane, halved at most twice when no start has room);
//! - rho of (32) from the nominal URDF's per-link terms (`form = "per_body"`, fraction 0.25
//!   for a plant 20 % heavier), the nominal law F-hat from the URDF, the implicit (digital)
//!   sliding-mode law at 1 kHz with 30 Hz frames, Gamma = 4 r^2 I and lambda = 2/s; 60 s.
//!
//! An arm where no such start exists is refused with the reason ([`InitError`]).

use std::fmt::Write as _;

use nalgebra::{Matrix2, Vector2};

use super::init_common::{camera_scale, choose_locks, write_shared_sections, PLANT_MASS_SCALE};
pub use super::init_common::{InitError, InitOptions, InitScenario};
use crate::control::condition15_min_eig;
use crate::task::{PlanarTask, PlanarTaskSpec, TaskWorkspace};
use crate::vision::Camera;
use crate::Model;

/// Start candidates per joint.
const GRID: usize = 24;

/// A start and the curve's plane radius.
struct Start {
    q0: Vector2<f64>,
    cond: f64,
    plane_radius: f64,
}

/// Writes the scenario for `model` (parsed from `options.urdf_path`).
pub fn init_scenario(model: &Model, options: &InitOptions) -> Result<InitScenario, InitError> {
    match options.active.len() {
        2 => {}
        3..=super::scenario::redundant::MAX_REDUNDANT_JOINTS => {
            return super::init_redundant::init_redundant(model, options)
        }
        n => return Err(InitError::JointCount(n)),
    }
    let mut choices = Vec::new();
    let locks = choose_locks(model, options, &mut choices)?;
    let mut spec = PlanarTaskSpec::new(
        &options.link,
        [options.active[0].as_str(), options.active[1].as_str()],
    );
    for (name, q) in &locks {
        spec = spec.lock(name, *q);
    }
    let task_error = |e: crate::task::TaskError| InitError::Task {
        link: options.link.clone(),
        active: options.active.clone(),
        reason: e.to_string(),
    };
    let (nominal, spec) = nominal_task(model, spec, &mut choices).map_err(task_error)?;
    let heavier = (model.clone().with_scaled_links(|_| PLANT_MASS_SCALE))
        .map_err(|e| InitError::Model(e.to_string()))?;
    let plant = PlanarTask::new(&heavier, &spec).map_err(task_error)?;
    let (phi, h) = options.camera;
    let camera = Camera::from_rotation_and_discrepancy(phi, h).map_err(|e| InitError::Camera {
        phi,
        h,
        reason: e.to_string(),
    })?;
    let radius_scale = camera_scale(&camera.kp());
    let gamma_ok = condition15_min_eig(&camera.kp(), &Matrix2::identity()) > 0.0;
    if !gamma_ok {
        return Err(InitError::Camera {
            phi,
            h,
            reason: "Gamma = g I fails condition (15) for this K_p (|phi| >= pi/2): no I&I gain of this form converges".into(),
        });
    }
    let start =
        pick_start(&nominal, &plant, &mut choices).map_err(|reason| InitError::NoStart {
            active: nominal.active_joints().to_vec(),
            reason,
        })?;
    let radius = radius_scale * start.plane_radius;
    choices.push(format!(
        "start q0 = [{:.4}, {:.4}]: the best conditioned J (sigma_min / sigma_max = {:.3}) on a {GRID}x{GRID} grid over the middle 70 % of the ranges with gravity at most half the effort limits and room for the curve",
        start.q0.x, start.q0.y, start.cond
    ));
    choices.push(format!(
        "curve: an ellipse through the start (reference.anchor = \"start\"), radii {radius:.4e} and {:.4e} in the image: the camera's scale {radius_scale:.3} times {:.4e} m in the plane",
        0.75 * radius,
        start.plane_radius
    ));
    let toml = write_toml(options, &nominal, &locks, &start, radius, &choices);
    Ok(InitScenario {
        toml,
        choices,
        q0: vec![start.q0.x, start.q0.y],
        radius,
    })
}

/// The nominal task, with a marker point when the end link's origin is degenerate: when the
/// link's origin lies on the last active joint's axis (that joint never moves it, J is
/// singular everywhere), the controlled point is the link's centre of mass instead
/// (`robot.marker`), said in `choices`. Returns the spec the task was built from.
fn nominal_task(
    model: &Model,
    spec: PlanarTaskSpec,
    choices: &mut Vec<String>,
) -> Result<(PlanarTask, PlanarTaskSpec), crate::task::TaskError> {
    let e = match PlanarTask::new(model, &spec) {
        Ok(task) => return Ok((task, spec)),
        Err(e) => e,
    };
    let still = match &e {
        crate::task::TaskError::DegenerateJacobian { still: Some(j), .. } => j.clone(),
        _ => return Err(e),
    };
    let Some(com) = centre_of_mass(model, &spec.end_link) else {
        return Err(e);
    };
    let marked = spec.with_marker(com);
    let task = PlanarTask::new(model, &marked).map_err(|_| e)?;
    choices.push(format!(
        "robot.marker = [{:.4}, {:.4}, {:.4}]: the origin of {} lies on {still}'s axis ({still} never moves it, J is singular everywhere), so the controlled point is the link's centre of mass, in its frame",
        com[0], com[1], com[2], marked.end_link
    ));
    Ok((task, marked))
}

/// The centre of mass of URDF link `link` in its own frame (None for a massless link or one
/// whose centre is its origin).
fn centre_of_mass(model: &Model, link: &str) -> Option<[f64; 3]> {
    let frame = &model.frames[model.frame_id(link)?];
    let part = model.body_parts[frame.parent_joint?]
        .iter()
        .find(|p| p.link == link)?;
    let com = frame.placement.inverse().act_point(&part.inertia.com);
    (com.norm() > 1e-9).then(|| com.into())
}

/// The joint range searched: the limits, cut to one turn.
fn range(task: &PlanarTask, i: usize) -> (f64, f64) {
    use std::f64::consts::PI;
    let (lo, hi) = task.joint_range(i).unwrap_or((-PI, PI));
    (lo.max(-PI), hi.min(PI))
}

/// The best conditioned start with gravity at most half the effort limits whose disc has room
/// for the curve (see the module's documentation).
fn pick_start(
    nominal: &PlanarTask,
    plant: &PlanarTask,
    choices: &mut Vec<String>,
) -> Result<Start, String> {
    let mut ws = nominal.workspace();
    ws.dynamics_terms = false;
    let mut pws = plant.workspace();
    let (r0, r1) = (range(nominal, 0), range(nominal, 1));
    let at = |r: (f64, f64), k: usize| r.0 + (r.1 - r.0) * (0.15 + 0.7 * k as f64 / GRID as f64);
    let (mut reach, mut second, mut heavy): (f64, f64, usize) = (0.0, 0.0, 0);
    let mut candidates: Vec<(f64, Vector2<f64>)> = Vec::new();
    for i in 0..=GRID {
        for j in 0..=GRID {
            let q = Vector2::new(at(r0, i), at(r1, j));
            let Ok(st) = nominal.evaluate_kinematics(&mut ws, &q, &Vector2::zeros()) else {
                continue;
            };
            reach = reach.max(st.j.column(0).norm());
            second = second.max(st.j.column(1).norm());
            if gravity_load(plant, &mut pws, &q) > 0.5 {
                heavy += 1;
                continue;
            }
            candidates.push((st.sigma_min / st.sigma_max, q));
        }
    }
    if candidates.is_empty() {
        return Err(format!(
            "at every non-singular grid point ({heavy} of them) the plant's gravity torque exceeds half an effort limit of the active joints: the drives cannot hold the arm in this plane"
        ));
    }
    // Conditioning to nine digits (ties by symmetry), then nearest the middle of the ranges.
    let digits = |c: f64| (c * 1e9).round();
    let middle = Vector2::new(0.5 * (r0.0 + r0.1), 0.5 * (r1.0 + r1.1));
    let off = |q: &Vector2<f64>| (q - middle).norm();
    candidates.sort_by(|a, b| {
        (digits(b.0).total_cmp(&digits(a.0))).then(off(&a.1).total_cmp(&off(&b.1)))
    });
    let size = reach.min(2.0 * second);
    choices.push(format!(
        "arm size in the plane {size:.4} m: the smaller of the first joint's reach ({reach:.4} m) and twice the second's ({:.4} m)",
        2.0 * second
    ));
    for plane_radius in [1.0, 0.5, 0.25].map(|f| f * 0.05 * size) {
        let fits = |c: &&(f64, Vector2<f64>)| {
            disc_fits(nominal, plant, &mut ws, &mut pws, &c.1, c.0, plane_radius)
        };
        if let Some(&(cond, q0)) = candidates.iter().take(64).find(fits) {
            return Ok(Start {
                q0,
                cond,
                plane_radius,
            });
        }
    }
    Err(format!(
        "none of the {} best conditioned starts has room for a curve of radius {:.3e} m (1.25 % of the arm's size {size:.3e} m) within the joint limits, away from singularities and within 80 % of the effort limits",
        candidates.len().min(64),
        0.0125 * size
    ))
}

/// The largest |G_i(q)| / effort_i of the plant at q (infinite when G cannot be evaluated).
fn gravity_load(plant: &PlanarTask, ws: &mut TaskWorkspace, q: &Vector2<f64>) -> f64 {
    let Ok(g) = plant.gravity(ws, q) else {
        return f64::INFINITY;
    };
    let effort = |i: usize| plant.model().joints[i].limits.effort;
    (g[0].abs() / effort(0)).max(g[1].abs() / effort(1))
}

/// Whether the disc of radius 4 `plane_radius` around q's point (it holds any ellipse through
/// the start of semi-axes up to `plane_radius`, seen by a camera up to twice as far off) has
/// inverse kinematics within the limits on three circles, at least half as well conditioned
/// as the start and within 80 % of the effort limits.
fn disc_fits(
    nominal: &PlanarTask,
    plant: &PlanarTask,
    ws: &mut TaskWorkspace,
    pws: &mut TaskWorkspace,
    q: &Vector2<f64>,
    cond: f64,
    plane_radius: f64,
) -> bool {
    let Ok(y0) = nominal.position(ws, q) else {
        return false;
    };
    let mut seed = *q;
    for ring in [4.0 / 3.0, 8.0 / 3.0, 4.0] {
        for k in 0..16 {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            let target = y0 + Vector2::new(a.cos(), a.sin()) * (ring * plane_radius);
            let Ok(qk) = nominal.inverse_kinematics(&target, &seed) else {
                return false;
            };
            let conditioned = nominal
                .evaluate_kinematics(ws, &qk, &Vector2::zeros())
                .is_ok_and(|st| st.sigma_min > 0.5 * cond * st.sigma_max);
            if !conditioned || gravity_load(plant, pws, &qk) > 0.8 {
                return false;
            }
            seed = qk;
        }
    }
    true
}

/// The scenario file, every choice commented.
fn write_toml(
    options: &InitOptions,
    task: &PlanarTask,
    locks: &[(String, f64)],
    start: &Start,
    radius: f64,
    choices: &[String],
) -> String {
    let mut t = String::new();
    let name: String = (task.robot_name().chars())
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let [a0, a1] = task.active_joints();
    let _ = writeln!(
        t,
        "# Written by `iivs init` for {} (link {}, active joints {a0}, {a1}).",
        task.robot_name(),
        options.link
    );
    let _ = writeln!(t, "# The choices made, and why:");
    for c in choices {
        let _ = writeln!(t, "#   - {c}");
    }
    let _ = writeln!(t, "name = {:?}", format!("{name}_init"));
    let _ = writeln!(t, "description = \"iivs init: the cascade on {a0} + {a1}, digital law, derived rho, plant 20 % heavier\"\n");
    let _ = writeln!(
        t,
        "[robot]\nurdf = {:?}\nlink = {:?}",
        options.urdf_path, options.link
    );
    let m = task.marker();
    if m != [0.0; 3] {
        let _ = writeln!(t, "# The controlled point in {}'s frame: its origin lies on {a1}'s axis (see above).\nmarker = [{:?}, {:?}, {:?}]", options.link, m[0], m[1], m[2]);
    }
    let _ = writeln!(
        t,
        "# Root first, as the task orders them.\nactive_joints = [{a0:?}, {a1:?}]"
    );
    let _ = writeln!(t, "q0 = [{:?}, {:?}]", start.q0.x, start.q0.y);
    write_shared_sections(&mut t, options, locks, radius);
    let _ = writeln!(t, "# The implicit discretisation of the sign of (31): stable at any period (the digital law).\nsmoothing = \"implicit\"\n# F-hat from the nominal URDF (gravity compensation).\nnominal = \"model\"");
    let _ = writeln!(t, "[robust.rho]\n# (32) with the nominal URDF's per-link terms at the current state (the tightest bound;\n# bounds over the whole range saturate heavy arms' drives); the plant may differ from the\n# model by 25 % (it is 20 % heavier).\nform = \"per_body\"\nfraction = 0.25\nk_r = 0.1");
    let _ = writeln!(t, "\n[sim]\nduration = 60.0\noutput_rate = 100.0\n# The controller's discrete update at 1 kHz, zero-order hold, camera frames at 30 Hz.\nmode = \"sampled\"\ncontrol_period = 1e-3\ncamera_period = {:?}", 1.0 / 30.0);
    t
}
