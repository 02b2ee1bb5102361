//! Pre-flight checks: what a scenario asks of the arm, checked before any run (by `iivs
//! simulate`, `sweep` and `check SCENARIO`, through [`super::Plan::new`]), so that a run
//! does not end "singular" or saturated for a reason a look at the numbers would have given.
//!
//! - The locked joints, listed or implicitly at 0, within their limits: refused by the task
//!   itself ([`crate::task::TaskError::LockedOutsideLimits`]).
//! - The plant's gravity torque G(q_0) of (25)'s joint space at the start within the effort
//!   limits of the active joints, when `robot.torque_limits` saturates the drives there and
//!   the plant is torque-driven: refused above the limit, a warning above 80 % of it.
//! - The desired curve r(t) reachable along one period: each point taken back to the task
//!   plane through the true camera, y = K_p^-1 (r - y_c0) of (1), and solved by inverse
//!   kinematics within the joint limits: refused where no solution exists (the curve leaves
//!   the workspace), a warning where a point is missed by less than half the curve's size
//!   (the curve grazes a joint limit; none with `reference.allow_unreachable`), a warning with
//!   the worst point where J is badly conditioned there.
//! - |e_c(0)| against the curve's extent: a warning when the start is farther from r(0) than
//!   the curve is wide.

use nalgebra::{Matrix2, Vector2};

use super::anchor::start_q;
use super::plan::RunSettings;
use super::scenario::{invalid, DesiredStart, ReferenceSection, Scenario, ScenarioError};
use crate::task::PlanarTask;
use crate::vision::Camera;

/// Points of the curve checked per period.
pub(super) const CURVE_POINTS: usize = 72;

/// Below this sigma_min / sigma_max of J along the curve, a warning (as for the start).
pub(super) const ILL_CONDITIONED: f64 = 0.05;

/// What the pre-flight checks are run on: the plant's task, the true camera and the effort
/// limits the plant saturates at (infinite when `robot.torque_limits` is off).
pub struct Arm<'a> {
    pub plant: &'a PlanarTask,
    pub camera: &'a Camera,
    pub effort: Vector2<f64>,
}

/// The checks on a scenario as `iivs check SCENARIO` runs them, without building the
/// controller: the curve anchored, the plant (its URDF, mass scales applied) and the camera.
pub fn run(s: &Scenario) -> Result<Vec<String>, ScenarioError> {
    let s = super::anchor::anchored(s)?;
    let (key, path) = match &s.robot.plant_urdf {
        Some(p) => ("robot.plant_urdf", p),
        None => ("robot.urdf", &s.robot.urdf),
    };
    let src = s.read_urdf(key, path)?;
    let scale = s.robot.plant_mass_scale;
    let per_link = s.robot.plant_link_scale.clone();
    let model = crate::Model::from_urdf_str(&src.text)
        .map_err(|e| invalid(key, format!("{}: {e}", src.origin)))?
        .with_scaled_links(move |l| scale * per_link.get(l).copied().unwrap_or(1.0))
        .map_err(|e| invalid("robot.plant_mass_scale", e.to_string()))?;
    let spec = super::build::task_spec(&s);
    let plant = PlanarTask::new(&model, &spec).map_err(|e| invalid("robot", e.to_string()))?;
    let camera = super::build::scenario_camera(&s)?;
    let limit = |i: usize| plant.model().joints[i].limits.effort;
    let effort = if s.robot.torque_limits {
        Vector2::new(limit(0), limit(1))
    } else {
        Vector2::repeat(f64::INFINITY)
    };
    let arm = Arm {
        plant: &plant,
        camera: &camera,
        effort,
    };
    check(&s, &arm)
}

/// Runs the checks on a scenario whose curve is in absolute image coordinates (anchored
/// already); returns the warnings, or the refusal naming the key. A start that cannot be
/// computed or lies outside the limits is left to the checks that name it.
pub fn check(s: &Scenario, arm: &Arm) -> Result<Vec<String>, ScenarioError> {
    let Ok(q0) = start_q(s) else {
        return Ok(Vec::new());
    };
    let mut warnings = Vec::new();
    let torque_driven = s.experiment.is_none() && !s.servo.form.kind().velocity_robot;
    if torque_driven {
        warnings.extend(gravity_at_start(s, arm, &q0)?);
    }
    match curve_reachable(s, arm, &q0) {
        Err(e) if s.reference.allow_unreachable() => {
            warnings.push(format!("{e} (run anyway: reference.allow_unreachable)"))
        }
        other => warnings.extend(other?),
    }
    warnings.extend(start_error(s, arm, &q0));
    Ok(warnings)
}

/// The key that names the start: `robot.q0`, or `robot.start_point` when the start is solved.
pub(super) fn start_key(s: &Scenario) -> &'static str {
    if s.robot.q0.is_some() {
        "robot.q0"
    } else {
        "robot.start_point"
    }
}

/// G(q_0) of the plant against the effort limits.
fn gravity_at_start(
    s: &Scenario,
    arm: &Arm,
    q0: &Vector2<f64>,
) -> Result<Option<String>, ScenarioError> {
    let Ok(g) = arm.plant.gravity(&mut arm.plant.workspace(), q0) else {
        return Ok(None);
    };
    let (i, ratio) = (0..2)
        .map(|i| (i, g[i].abs() / arm.effort[i]))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, 0.0));
    let joint = &s.robot.active_joints[i];
    let what = format!(
        "the plant's gravity torque at the start q = [{:.4}, {:.4}] is {:.4} on {joint}, {:.0} % of its effort limit {}",
        q0.x,
        q0.y,
        g[i].abs(),
        100.0 * ratio,
        arm.effort[i]
    );
    judge_gravity(s, what, ratio)
}

/// The start's gravity load `ratio` (the largest |G_i| / effort_i), described by `what`: refused
/// above 1, a warning above 0.8 (two joints or k).
pub(super) fn judge_gravity(
    s: &Scenario,
    what: String,
    ratio: f64,
) -> Result<Option<String>, ScenarioError> {
    if ratio > 1.0 {
        return Err(invalid(
            start_key(s),
            format!("{what} (robot.torque_limits saturates the drives there): the arm cannot hold the start; start where gravity loads the joint less, or set robot.torque_limits = false"),
        ));
    }
    Ok((ratio > 0.8).then(|| {
        format!(
            "{}: {what}: little torque is left to track the curve",
            start_key(s)
        )
    }))
}

/// The curve's image point at time t (the reference r of (66); anchored already).
pub(super) fn curve_point(r: &ReferenceSection, t: f64) -> Option<Vector2<f64>> {
    match r {
        ReferenceSection::Paper {
            a,
            b,
            c,
            d,
            w_r,
            sigma,
            ..
        } => Some(Vector2::new(
            a * (w_r * t).sin() + c + d * (1.5 * w_r * t).sin(),
            b * (w_r * t + sigma).sin() + c + d * (1.5 * w_r * t + sigma).sin(),
        )),
        ReferenceSection::Ellipse {
            centre,
            radii,
            omega,
            phase,
            ..
        } => centre.map(|c| {
            let a = omega * t + phase;
            Vector2::new(c[0] + radii[0] * a.cos(), c[1] + radii[1] * a.sin())
        }),
    }
}

/// One period of the curve (4 pi / w_r for (67)-(68), whose tones repeat together then).
pub(super) fn curve_period(r: &ReferenceSection) -> f64 {
    let w = match r {
        ReferenceSection::Paper { w_r, .. } => 0.5 * w_r.abs(),
        ReferenceSection::Ellipse { omega, .. } => omega.abs(),
    };
    if w > 0.0 {
        std::f64::consts::TAU / w
    } else {
        0.0
    }
}

/// The task-plane point the true camera shows at image point `yc`: K_p^-1 (yc - y_c0).
pub(super) fn to_plane(camera: &Camera, kp_inv: &Matrix2<f64>, yc: &Vector2<f64>) -> Vector2<f64> {
    kp_inv * (yc - camera.yc0())
}

/// The diagonal of the box that holds one period of the curve in the task plane.
fn plane_extent(s: &Scenario, camera: &Camera, kp_inv: &Matrix2<f64>, period: f64) -> f64 {
    let points = (0..CURVE_POINTS).filter_map(|k| {
        let t = period * k as f64 / CURVE_POINTS as f64;
        curve_point(&s.reference, t).map(|yc| to_plane(camera, kp_inv, &yc))
    });
    let (lo, hi) = points.fold(
        (
            Vector2::repeat(f64::INFINITY),
            Vector2::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), y| (lo.inf(&y), hi.sup(&y)),
    );
    (hi - lo).norm()
}

/// Inverse kinematics over one period of the curve, from the start and then from each
/// solution: a refusal where a point has none within the limits, a warning where one is
/// missed by less than half the curve's size (the run meets the limits there), a warning at
/// the worst conditioned point below [`ILL_CONDITIONED`].
fn curve_reachable(
    s: &Scenario,
    arm: &Arm,
    q0: &Vector2<f64>,
) -> Result<Vec<String>, ScenarioError> {
    let Some(kp_inv) = arm.camera.kp().try_inverse() else {
        return Ok(Vec::new());
    };
    let period = curve_period(&s.reference);
    let mut ws = arm.plant.workspace();
    ws.dynamics_terms = false;
    // A point missed by less than half the curve's size in the plane (its bounding box's
    // diagonal) is at the joint limits, not outside the workspace: a warning (the run meets
    // the limits there).
    let near = 0.5 * plane_extent(s, arm.camera, &kp_inv, period);
    let mut missed: Option<(f64, f64)> = None;
    let (mut seed, mut worst) = (*q0, (f64::INFINITY, 0.0, Vector2::zeros()));
    for k in 0..CURVE_POINTS {
        let t = period * k as f64 / CURVE_POINTS as f64;
        let Some(yc) = curve_point(&s.reference, t) else {
            return Ok(Vec::new());
        };
        let y = to_plane(arm.camera, &kp_inv, &yc);
        let q = match arm.plant.inverse_kinematics(&y, &seed) {
            Err(crate::task::TaskError::IkFailed { residual, .. }) if residual <= near => {
                missed = missed.or(Some((t, residual)));
                continue;
            }
            other => other,
        };
        let q = q.map_err(|e| {
            invalid(
                "reference",
                format!("the desired curve leaves the arm's workspace at t = {t:.3} s (image point [{:.4e}, {:.4e}], task-plane point [{:.4e}, {:.4e}]): {e}; make the curve smaller or move it (reference.anchor = \"start\" puts it at the start), or set reference.allow_unreachable = true to run anyway", yc.x, yc.y, y.x, y.y),
            )
        })?;
        let cond = match arm
            .plant
            .evaluate_kinematics(&mut ws, &q, &Vector2::zeros())
        {
            Ok(st) => st.sigma_min / st.sigma_max,
            Err(_) => 0.0,
        };
        if cond < worst.0 {
            worst = (cond, t, q);
        }
        seed = q;
    }
    // A near miss is left to the run, said (a curve that grazes a joint limit).
    let mut warnings: Vec<String> = missed
        .map(|(t, residual)| {
            format!(
                "reference: the desired curve passes outside the joint limits at t = {t:.3} s (missed by {residual:.3e} m within them): the run meets the limits there; make the curve smaller or move it, or set reference.allow_unreachable = true to say it is meant"
            )
        })
        .filter(|_| !s.reference.allow_unreachable())
        .into_iter()
        .collect();
    let (cond, t, q) = worst;
    warnings.extend((cond < ILL_CONDITIONED).then(|| {
        format!(
            "reference: the desired curve passes near a singularity: at t = {t:.3} s the arm is at q = [{:.4}, {:.4}] with sigma_min / sigma_max of J = {cond:.2e}; expect large commands there",
            q.x, q.y
        )
    }));
    Ok(warnings)
}

/// |e_c(0)| = |y_c(0) - y*_c(0)| against the curve's extent.
fn start_error(s: &Scenario, arm: &Arm, q0: &Vector2<f64>) -> Option<String> {
    let y0 = arm.plant.position(&mut arm.plant.workspace(), q0).ok()?;
    let yc0 = arm.camera.project(&y0);
    let ystar0 = match (s.initial.ystar_c, s.servo.desired_start) {
        (Some(v), _) => Vector2::from(v),
        (None, DesiredStart::Measured) => yc0,
        (None, DesiredStart::Reference) => curve_point(&s.reference, 0.0)?,
    };
    let (e0, extent) = ((yc0 - ystar0).norm(), s.reference.extent());
    (e0 > extent).then(|| {
        format!(
            "reference: |e_c(0)| = {e0:.3e} is {:.1} times the desired curve's extent {extent:.3e}: the start is far from the curve and the first seconds go to reaching it; reference.anchor = \"start\" starts the curve at the first image point, servo.desired_start = \"measured\" starts y*_c there",
            e0 / extent.max(f64::MIN_POSITIVE)
        )
    })
}

/// The most bytes one number of trajectory.csv takes with its separator: ryu's shortest
/// round trip is at most 24 characters (sign, 17 digits, the point, "e-308").
pub const MAX_BYTES_PER_VALUE: u64 = 25;

/// The most bytes of trajectory a run writes without `sim.allow_large_trajectory` (1 GiB).
pub const TRAJECTORY_BYTES_WITHOUT_ASKING: u64 = 1 << 30;

/// A limit a later step applies to the run's trajectory (e.g. `iivs animate`'s read limit),
/// checked before the run starts ([`check_trajectory_size`]).
#[derive(Clone, Copy, Debug)]
pub struct ByteLimit {
    pub bytes: u64,
    /// Who applies it, for the message (e.g. "`iivs animate` (--animate) reads").
    pub by: &'static str,
}

/// The most bytes trajectory.csv of a run of `s` with `width` numbers a row can take: its
/// rows (sim.duration * sim.output_rate, and the row at t = 0) times the row width at
/// [`MAX_BYTES_PER_VALUE`], and the header. An upper bound, so that a run that passes the
/// check cannot fail the limit after it is done.
pub fn trajectory_bytes(run: &RunSettings, columns: &[String]) -> (f64, f64) {
    let rows = (run.duration * run.output_rate).round() + 1.0;
    let header: usize = columns.iter().map(|c| c.len() + 1).sum();
    let per_row = (columns.len() as u64 * MAX_BYTES_PER_VALUE) as f64;
    (rows, rows * per_row + header as f64)
}

/// Before a run whose rows are streamed to a file (issue 31, class 9): its size bound against
/// every limit that will apply to it, `limit` (a later step's) and the 1 GiB that needs
/// `sim.allow_large_trajectory = true`, refused naming `sim.output_rate` with the numbers.
pub fn check_trajectory_size(
    run: &RunSettings,
    allow_large: bool,
    columns: &[String],
    limit: Option<ByteLimit>,
) -> Result<(), ScenarioError> {
    let (rows, bytes) = trajectory_bytes(run, columns);
    let size = format!(
        "trajectory.csv may take up to {:.3} GB ({rows:.3e} rows, sim.duration * sim.output_rate, of {} numbers at most {MAX_BYTES_PER_VALUE} bytes each)",
        bytes / 1e9,
        columns.len()
    );
    if let Some(l) = limit.filter(|l| bytes > l.bytes as f64) {
        return Err(invalid(
            "sim.output_rate",
            format!(
                "{size}, more than the {:.3} GB {}: lower sim.output_rate or sim.duration",
                l.bytes as f64 / 1e9,
                l.by
            ),
        ));
    }
    if bytes > TRAJECTORY_BYTES_WITHOUT_ASKING as f64 && !allow_large {
        return Err(invalid(
            "sim.output_rate",
            format!(
                "{size}, more than 1 GiB: set sim.allow_large_trajectory = true to write it, or lower sim.output_rate or sim.duration"
            ),
        ));
    }
    Ok(())
}
