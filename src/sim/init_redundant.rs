//! `iivs init` for three to six active joints about parallel axes (issue 37): a complete,
//! commented k-joint scenario ([`crate::sim::scenario::RedundantScenario`]) that runs and tracks
//! as written, with the choices of the two-joint [`crate::sim::init`] made on the k-joint task:
//!
//! - locked joints: the angle given, else 0 within the limits, else the middle of them;
//! - the start q_0: among 256 k Halton points over the middle 70 % of the active joints'
//!   ranges, the best conditioned J (sigma_min / sigma_max of the 2 x k Jacobian) whose plant
//!   gravity torque (the plant 20 % heavier, as written) is at most half of each effort limit,
//!   and around which the disc that holds the desired curve for cameras up to twice as far off
//!   has k-joint inverse-kinematics solutions within the limits everywhere (each nearest the
//!   previous one, as the run's posture follows the curve), at least half as well conditioned
//!   and within 80 % of the effort limits;
//! - the desired curve: an ellipse anchored at the start, radii r and 0.75 r in the image, r the
//!   camera's scale times 5 % of the arm's size in the plane (its first joint's reach), halved
//!   at most twice when no start has room;
//! - the cascade of the k-joint path: rho of (32) by `RedundantRho` (`form = "per_body"`,
//!   fraction 0.25 for a plant 20 % heavier, k_r 0.1), the nominal law F-hat from the URDF, the
//!   boundary-layer sliding-mode law (the k-joint path runs the continuous mode), Gamma =
//!   4 r^2 I, lambda = 2/s, the null-space posture law drawing towards the start; RODAS4, 60 s.

use std::fmt::Write as _;

use nalgebra::{DVector, Matrix2, Vector2};

use super::init_common::{
    camera_scale, choose_locks, write_shared_sections, InitError, InitOptions, InitScenario,
    PLANT_MASS_SCALE,
};
use crate::control::condition15_min_eig;
use crate::task::{RedundantTask, RedundantTaskSpec, RedundantWorkspace};
use crate::vision::Camera;
use crate::Model;

/// Start candidates per active joint.
const SAMPLES_PER_JOINT: usize = 256;

/// A start and the curve's plane radius.
struct Start {
    q0: DVector<f64>,
    cond: f64,
    plane_radius: f64,
}

/// The two task models of a k-joint init: the controller's and the plant's (20 % heavier).
struct Tasks {
    nominal: RedundantTask,
    plant: RedundantTask,
}

/// The k-joint scenario for `model` (see the module docs).
pub(super) fn init_redundant(
    model: &Model,
    options: &InitOptions,
) -> Result<InitScenario, InitError> {
    let mut choices = Vec::new();
    let locks = choose_locks(model, options, &mut choices)?;
    let tasks = tasks(model, options, &locks)?;
    let (phi, h) = options.camera;
    let camera = Camera::from_rotation_and_discrepancy(phi, h).map_err(|e| InitError::Camera {
        phi,
        h,
        reason: e.to_string(),
    })?;
    if condition15_min_eig(&camera.kp(), &Matrix2::identity()) <= 0.0 {
        return Err(InitError::Camera {
            phi,
            h,
            reason: "Gamma = g I fails condition (15) for this K_p (|phi| >= pi/2): no I&I gain of this form converges".into(),
        });
    }
    let start = pick_start(&tasks, &mut choices).map_err(|reason| InitError::NoStart {
        active: options.active.clone(),
        reason,
    })?;
    let radius_scale = camera_scale(&camera.kp());
    let radius = radius_scale * start.plane_radius;
    let shown: Vec<String> = start.q0.iter().map(|v| format!("{v:.4}")).collect();
    choices.push(format!(
        "start q0 = [{}]: the best conditioned J (sigma_min / sigma_max = {:.3}) of {} Halton points over the middle 70 % of the ranges with gravity at most half the effort limits and room for the curve",
        shown.join(", "),
        start.cond,
        SAMPLES_PER_JOINT * tasks.nominal.k()
    ));
    choices.push(format!(
        "curve: an ellipse through the start (reference.anchor = \"start\"), radii {radius:.4e} and {:.4e} in the image: the camera's scale {radius_scale:.3} times {:.4e} m in the plane",
        0.75 * radius,
        start.plane_radius
    ));
    let toml = write_toml(options, &tasks.nominal, &locks, &start, radius, &choices);
    Ok(InitScenario {
        toml,
        choices,
        q0: start.q0.iter().copied().collect(),
        radius,
    })
}

fn tasks(
    model: &Model,
    options: &InitOptions,
    locks: &[(String, f64)],
) -> Result<Tasks, InitError> {
    let names: Vec<&str> = options.active.iter().map(String::as_str).collect();
    let spec = (locks.iter()).fold(
        RedundantTaskSpec::new(&options.link, &names),
        |s, (n, q)| s.lock(n, *q),
    );
    let task_error = |e: crate::task::TaskError| InitError::Task {
        link: options.link.clone(),
        active: options.active.clone(),
        reason: e.to_string(),
    };
    let nominal = RedundantTask::new(model, &spec).map_err(task_error)?;
    let heavier = (model.clone().with_scaled_links(|_| PLANT_MASS_SCALE))
        .map_err(|e| InitError::Model(e.to_string()))?;
    let plant = RedundantTask::new(&heavier, &spec).map_err(task_error)?;
    Ok(Tasks { nominal, plant })
}

/// The joint range searched: the limits, cut to one turn.
fn range(task: &RedundantTask, i: usize) -> (f64, f64) {
    use std::f64::consts::PI;
    let (lo, hi) = task.joint_range(i).unwrap_or((-PI, PI));
    (lo.max(-PI), hi.min(PI))
}

/// The n-th point of the Halton sequence in base `base`, in [0, 1).
fn halton(mut n: usize, base: usize) -> f64 {
    let (mut x, mut f) = (0.0, 1.0 / base as f64);
    while n > 0 {
        x += (n % base) as f64 * f;
        n /= base;
        f /= base as f64;
    }
    x
}

/// sigma_min / sigma_max of J at q, or `None` where the task is singular.
fn conditioning(
    task: &RedundantTask,
    ws: &mut RedundantWorkspace,
    q: &DVector<f64>,
) -> Option<f64> {
    let st = task.evaluate(ws, q, &DVector::zeros(q.len())).ok()?;
    Some(st.sigma_min / st.sigma_max)
}

/// The largest |G_i(q)| / effort_i of the plant at q (infinite when G cannot be evaluated).
fn gravity_load(plant: &RedundantTask, ws: &mut RedundantWorkspace, q: &DVector<f64>) -> f64 {
    let Ok(st) = plant.evaluate(ws, q, &DVector::zeros(q.len())) else {
        return f64::INFINITY;
    };
    (0..q.len())
        .map(|i| st.g[i].abs() / plant.model().joints[i].limits.effort)
        .fold(0.0, f64::max)
}

/// The best conditioned start with gravity at most half the effort limits whose disc has room
/// for the curve (see the module docs).
fn pick_start(tasks: &Tasks, choices: &mut Vec<String>) -> Result<Start, String> {
    const PRIMES: [usize; 6] = [2, 3, 5, 7, 11, 13];
    let (nominal, plant) = (&tasks.nominal, &tasks.plant);
    let k = nominal.k();
    let (mut ws, mut pws) = (nominal.workspace(), plant.workspace());
    let ranges: Vec<(f64, f64)> = (0..k).map(|i| range(nominal, i)).collect();
    let (mut reach, mut heavy) = (0.0f64, 0usize);
    let mut candidates: Vec<(f64, DVector<f64>)> = Vec::new();
    for n in 1..=SAMPLES_PER_JOINT * k {
        let q = DVector::from_fn(k, |i, _| {
            let (lo, hi) = ranges[i];
            lo + (hi - lo) * (0.15 + 0.7 * halton(n, PRIMES[i]))
        });
        let Ok(st) = nominal.evaluate(&mut ws, &q, &DVector::zeros(k)) else {
            continue;
        };
        reach = reach.max(st.j.column(0).norm());
        let cond = st.sigma_min / st.sigma_max;
        if gravity_load(plant, &mut pws, &q) > 0.5 {
            heavy += 1;
            continue;
        }
        candidates.push((cond, q));
    }
    if candidates.is_empty() {
        return Err(format!(
            "at every non-singular sample ({heavy} of them) the plant's gravity torque exceeds half an effort limit of the active joints: the drives cannot hold the arm in this plane"
        ));
    }
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
    choices.push(format!(
        "arm size in the plane {reach:.4} m: the first joint's reach"
    ));
    for plane_radius in [1.0, 0.5, 0.25].map(|f| f * 0.05 * reach) {
        let fits = |c: &&(f64, DVector<f64>)| disc_fits(tasks, &mut ws, &mut pws, c, plane_radius);
        if let Some((cond, q0)) = candidates.iter().take(64).find(fits) {
            return Ok(Start {
                q0: q0.clone(),
                cond: *cond,
                plane_radius,
            });
        }
    }
    Err(format!(
        "none of the {} best conditioned starts has room for a curve of radius {:.3e} m (1.25 % of the arm's size {reach:.3e} m) within the joint limits, away from singularities and within 80 % of the effort limits",
        candidates.len().min(64),
        0.0125 * reach
    ))
}

/// Whether the disc of radius 4 `plane_radius` around the start's point has k-joint inverse
/// kinematics within the limits on three circles (each point nearest the previous solution),
/// at least half as well conditioned as the start and within 80 % of the effort limits.
fn disc_fits(
    tasks: &Tasks,
    ws: &mut RedundantWorkspace,
    pws: &mut RedundantWorkspace,
    (cond, q): &(f64, DVector<f64>),
    plane_radius: f64,
) -> bool {
    let nominal = &tasks.nominal;
    let Ok(y0) = nominal.position(ws, q) else {
        return false;
    };
    let mut seed = q.clone();
    for ring in [4.0 / 3.0, 8.0 / 3.0, 4.0] {
        for n in 0..16 {
            let a = n as f64 * std::f64::consts::TAU / 16.0;
            let target = y0 + Vector2::new(a.cos(), a.sin()) * (ring * plane_radius);
            let Ok(qn) = nominal.inverse_kinematics(&target, &seed) else {
                return false;
            };
            let conditioned = conditioning(nominal, ws, &qn).is_some_and(|c| c > 0.5 * cond);
            if !conditioned || gravity_load(&tasks.plant, pws, &qn) > 0.8 {
                return false;
            }
            seed = qn;
        }
    }
    true
}

/// A list of numbers as TOML.
fn list(x: &[f64]) -> String {
    let items: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// The scenario file, every choice commented.
fn write_toml(
    options: &InitOptions,
    task: &RedundantTask,
    locks: &[(String, f64)],
    start: &Start,
    radius: f64,
    choices: &[String],
) -> String {
    let mut t = String::new();
    let robot = &task.model().name;
    let name: String = (robot.chars())
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let joints = task.active_joints();
    let _ = writeln!(
        t,
        "# Written by `iivs init` for {robot} (link {}, active joints {}).",
        options.link,
        joints.join(", ")
    );
    let _ = writeln!(t, "# The choices made, and why:");
    for c in choices {
        let _ = writeln!(t, "#   - {c}");
    }
    let _ = writeln!(t, "name = {:?}", format!("{name}_init"));
    let _ = writeln!(t, "description = \"iivs init: the redundant cascade on {}, posture law, plant 20 % heavier\"\n", joints.join(" + "));
    let _ = writeln!(
        t,
        "[robot]\nurdf = {:?}\nlink = {:?}",
        options.urdf_path, options.link
    );
    let quoted: Vec<String> = joints.iter().map(|j| format!("{j:?}")).collect();
    let _ = writeln!(t, "# Root first, as the task orders them: {} joints, redundant for the image task.\nactive_joints = [{}]", joints.len(), quoted.join(", "));
    let _ = writeln!(t, "q0 = {}", list(start.q0.as_slice()));
    write_shared_sections(&mut t, options, locks, radius);
    let _ = writeln!(t, "# The boundary layer of (69): the k-joint path runs the continuous mode.\nsmoothing = \"boundary_layer\"\n# F-hat from the nominal URDF: Lambda-hat ydd_r + mu-hat + p-hat (and G-hat's null-space part).\nnominal = \"model\"");
    let _ = writeln!(t, "[robust.rho]\n# RedundantRho: rho of (32) for k joints from bounds on Lambda, the plant's links within\n# 25 % of the model's (it is 20 % heavier).\nform = \"per_body\"\nfraction = 0.25\nk_r = 0.1");
    let _ = writeln!(t, "\n[posture]\n# The null-space posture law: attraction to the start posture, joint damping, springs\n# within 0.2 rad of each URDF limit.\nstiffness = 10.0\ndamping = 2.0\nlimit_margin = 0.2\nlimit_gain = 50.0");
    let _ = writeln!(t, "\n[sim]\nduration = 60.0\noutput_rate = 100.0\n# RODAS4 in joint coordinates (the k-joint path's), steps of up to 50 ms.\nintegrator = \"rodas4\"\nrtol = 1e-5\natol = 1e-8\nmax_step = 0.05");
    t
}
