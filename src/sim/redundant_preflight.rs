//! The pre-flight checks of a k-joint run (issue 37), the two-joint ones of
//! [`super::preflight`] on the k-joint plant, made when the plan is resolved
//! ([`super::RedundantPlan::new`]) and so by `iivs simulate`, `sweep` and `check`:
//!
//! - the plant's gravity torque G(q_0) at the start within the effort limits of every active
//!   joint, when `robot.torque_limits` saturates the drives and the arm is torque-driven (the
//!   cascade): refused above a limit, a warning above 80 % of it;
//! - the desired curve reachable along one period: each point taken back to the task plane
//!   through the true camera and solved by the k-joint inverse kinematics within the joint
//!   limits, from the start and then from each solution (nearest it, so the chain of solutions
//!   follows the posture the run would take): refused where a point has no solution (unless
//!   `reference.allow_unreachable`, then a warning), a warning at the worst-conditioned point
//!   below sigma_min / sigma_max = 0.05. Unlike the two-joint check, which leaves a point
//!   missed by less than half the curve's size to the run with a warning (a curve that grazes
//!   a limit), any miss is refused: with k joints the solver searches the whole limit box, and
//!   that tolerance grows with the curve;
//! - |e_c(0)| against the curve's extent: a warning when the start is farther from y*_c(0) than
//!   the curve is wide.

use nalgebra::{DVector, Vector2};

use super::preflight::{
    curve_period, curve_point, judge_gravity, to_plane, CURVE_POINTS, ILL_CONDITIONED,
};
use super::scenario::{invalid, DesiredStart, ReferenceSection, Scenario, ScenarioError};
use crate::task::{RedundantTask, TaskError};
use crate::vision::Camera;

/// What the k-joint checks are made on.
pub(crate) struct KArm<'a> {
    /// The plant's task (its URDF, mass scales applied).
    pub plant: &'a RedundantTask,
    pub camera: &'a Camera,
    /// The effort limits the drives saturate at (infinite without `robot.torque_limits`),
    /// `None` for a velocity-controlled arm (the kinematic law).
    pub effort: Option<&'a DVector<f64>>,
    /// The active joints' names, in the order of q.
    pub joints: &'a [String],
}

/// The checks on a k-joint scenario whose curve `reference` is anchored already; the warnings,
/// or the refusal naming the key (`robot.q0` or `robot.start_point`).
pub(crate) fn check(
    s: &Scenario,
    reference: &ReferenceSection,
    arm: &KArm,
    q0: &DVector<f64>,
) -> Result<Vec<String>, ScenarioError> {
    let mut warnings = Vec::new();
    if let Some(effort) = arm.effort {
        warnings.extend(gravity_at_start(s, arm, effort, q0)?);
    }
    match curve_reachable(reference, arm, q0) {
        Err(e) if s.reference.allow_unreachable() => {
            warnings.push(format!("{e} (run anyway: reference.allow_unreachable)"))
        }
        other => warnings.extend(other?),
    }
    warnings.extend(start_error(s, reference, arm, q0));
    Ok(warnings)
}

fn shown(q: &DVector<f64>) -> String {
    let parts: Vec<String> = q.iter().map(|v| format!("{v:.4}")).collect();
    format!("[{}]", parts.join(", "))
}

/// G(q_0) of the plant against the effort limits.
fn gravity_at_start(
    s: &Scenario,
    arm: &KArm,
    effort: &DVector<f64>,
    q0: &DVector<f64>,
) -> Result<Option<String>, ScenarioError> {
    let mut ws = arm.plant.workspace();
    let Ok(st) = arm.plant.evaluate(&mut ws, q0, &DVector::zeros(q0.len())) else {
        return Ok(None);
    };
    let (i, ratio) = (0..q0.len())
        .map(|i| (i, st.g[i].abs() / effort[i]))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, 0.0));
    let what = format!(
        "the plant's gravity torque at the start q = {} is {:.4} on {}, {:.0} % of its effort limit {}",
        shown(q0),
        st.g[i].abs(),
        arm.joints[i],
        100.0 * ratio,
        effort[i]
    );
    judge_gravity(s, what, ratio)
}

/// The k-joint inverse kinematics over one period of the curve (see the module docs).
fn curve_reachable(
    reference: &ReferenceSection,
    arm: &KArm,
    q0: &DVector<f64>,
) -> Result<Option<String>, ScenarioError> {
    let Some(kp_inv) = arm.camera.kp().try_inverse() else {
        return Ok(None);
    };
    let period = curve_period(reference);
    let mut ws = arm.plant.workspace();
    let zero = DVector::zeros(q0.len());
    let (mut seed, mut worst) = (q0.clone(), (f64::INFINITY, 0.0, q0.clone()));
    for k in 0..CURVE_POINTS {
        let t = period * k as f64 / CURVE_POINTS as f64;
        let Some(yc) = curve_point(reference, t) else {
            return Ok(None);
        };
        let y = to_plane(arm.camera, &kp_inv, &yc);
        let q = arm.plant.inverse_kinematics(&y, &seed).map_err(|e| {
            let e = match e {
                TaskError::IkFailed { residual, .. } => format!(
                    "no joint angles within the limits reach it (closest {residual:.3e} m away)"
                ),
                other => other.to_string(),
            };
            invalid(
                "reference",
                format!("the desired curve leaves the arm's workspace at t = {t:.3} s (image point [{:.4e}, {:.4e}], task-plane point [{:.4e}, {:.4e}]): {e}; make the curve smaller or move it (reference.anchor = \"start\" puts it at the start), or set reference.allow_unreachable = true to run anyway", yc.x, yc.y, y.x, y.y),
            )
        })?;
        let cond = match arm.plant.evaluate(&mut ws, &q, &zero) {
            Ok(st) => st.sigma_min / st.sigma_max,
            Err(_) => 0.0,
        };
        if cond < worst.0 {
            worst = (cond, t, q.clone());
        }
        seed = q;
    }
    let (cond, t, q) = worst;
    Ok((cond < ILL_CONDITIONED).then(|| {
        format!(
            "reference: the desired curve passes near a singularity: at t = {t:.3} s the arm is at q = {} with sigma_min / sigma_max of J = {cond:.2e}; expect large commands there",
            shown(&q)
        )
    }))
}

/// |e_c(0)| = |y_c(0) - y*_c(0)| against the curve's extent.
fn start_error(
    s: &Scenario,
    reference: &ReferenceSection,
    arm: &KArm,
    q0: &DVector<f64>,
) -> Option<String> {
    let y0 = arm.plant.position(&mut arm.plant.workspace(), q0).ok()?;
    let yc0 = arm.camera.project(&y0);
    let ystar0: Vector2<f64> = match (s.initial.ystar_c, s.servo.desired_start) {
        (Some(v), _) => Vector2::from(v),
        (None, DesiredStart::Measured) => yc0,
        (None, DesiredStart::Reference) => curve_point(reference, 0.0)?,
    };
    let (e0, extent) = ((yc0 - ystar0).norm(), reference.extent());
    (e0 > extent).then(|| {
        format!(
            "reference: |e_c(0)| = {e0:.3e} is {:.1} times the desired curve's extent {extent:.3e}: the start is far from the curve and the first seconds go to reaching it; reference.anchor = \"start\" starts the curve at the first image point",
            e0 / extent.max(f64::MIN_POSITIVE)
        )
    })
}
