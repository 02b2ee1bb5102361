//! The sliding-mode laws against a fixed step.
//!
//! The explicit laws: inside the boundary layer (69) and tanh are a gain `rho / epsilon + k_d`
//! on s, so s decays at the rate `lambda = (rho / epsilon + k_d) / lambda_min(H)`. A zero-order
//! hold of period T keeps `s_next = (1 - T lambda) s` stable only for `T lambda < 2`; a
//! fixed-step RK4 of step h only for `h lambda` inside its stability interval (about 2.785 on
//! the negative real axis). Past either bound the run need not fail loudly: the torque swings
//! far past the true loop's and the error may stay small. The sampled controller's number is
//! the controller's own, on the nominal H-hat (what a real controller can check); RK4's is the
//! integrator's, on the plant's H (what it integrates). A sampled run is refused at its first
//! tick and stopped ("diverged", with the number) at the first later tick past the bound; a
//! continuous RK4 run, whose rho can grow a thousandfold after t = 0, ends as diverged at the
//! first output sample past the bound.
//!
//! The implicit law ([`crate::control::implicit`], "Stability"): stable at any period and rho,
//! but only for `alpha lambda_max(H^-1 H-hat) < 2`. [`check_implicit_law`] refuses a sampled
//! run whose `[robust.rho]` bounds (`fraction`, `m_min`) allow the ratio to break it, or whose
//! simulated plant breaks it at the start, and warns when the bounds state nothing.

use nalgebra::Vector2;

use super::super::closed_loop::ClosedLoop;
use super::super::plan::LawChecks;
use super::super::scenario::{invalid, RhoSection, Scenario, ScenarioError, SmoothingChoice};
use crate::task::{inertia_ratio, inertia_ratio_bound};

/// RK4's stability interval on the negative real axis: |1 + z + z^2/2 + z^3/6 + z^4/24| <= 1
/// for z in [-2.7853, 0].
pub(super) const RK4_REAL_STABILITY: f64 = 2.785;

/// A fixed step and what bounds it.
pub(super) struct FixedStep {
    /// The scenario key that sets it.
    pub key: &'static str,
    pub value: f64,
    /// The bound on `step * lambda`.
    pub limit: f64,
    /// How the law is run at that step ("sampled", "integrated by RK4").
    pub what: &'static str,
    /// lambda_min of the nominal H-hat (the sampled controller's own number) rather than of
    /// the plant's H (the integrator's).
    pub nominal: bool,
}

/// `step * lambda` at joint angles `q` with the controller's current rho, when the scenario
/// runs the cascade's explicit law (boundary layer or tanh); `None` otherwise.
fn stiffness_number(
    law: &LawChecks,
    lp: &mut ClosedLoop,
    q: &Vector2<f64>,
    step: &FixedStep,
) -> Option<f64> {
    if !law.explicit {
        return None;
    }
    let h_min = if step.nominal {
        nominal_task_inertia_min_eig(lp, q)?
    } else {
        lp.plant.urdf_mut()?.task_inertia_min_eig(q).ok()?
    };
    let rho = lp.controller.diagnostics().rho;
    Some(step.value * (rho / law.epsilon + law.k_d_max) / h_min)
}

fn nominal_task_inertia_min_eig(lp: &ClosedLoop, q: &Vector2<f64>) -> Option<f64> {
    let task = lp.nominal_task();
    let mut ws = task.workspace();
    let st = task.evaluate(&mut ws, q, &Vector2::zeros()).ok()?;
    Some(nalgebra::SymmetricEigen::new(st.h).eigenvalues.min())
}

/// Why `step` is too long for the explicit law, or `None` when it is within the bound at `q`
/// and the controller's current rho (which moves with the state: it can grow a thousandfold
/// within the first milliseconds, so a continuous run checks at every output sample).
pub(super) fn unstable_step(
    law: &LawChecks,
    lp: &mut ClosedLoop,
    q: &Vector2<f64>,
    step: &FixedStep,
) -> Option<String> {
    let number = stiffness_number(law, lp, q, step)?;
    (number >= step.limit).then(|| {
        format!(
            "the explicit law \"{}\" is unstable {} at {} = {} s: \
             step (rho/epsilon + k_d) / lambda_min({}) = {number:.3e} (rho = {:.3e}) must be below \
             {}; use {}, a shorter step, or a larger robust.epsilon",
            law.smoothing,
            step.what,
            step.key,
            step.value,
            if step.nominal { "H-hat" } else { "H" },
            lp.controller.diagnostics().rho,
            step.limit,
            law.remedy,
        )
    })
}

/// Refuses a sampled cascade whose explicit law is unstable at its period at the first tick.
pub(super) fn check_explicit_step(
    law: &LawChecks,
    lp: &mut ClosedLoop,
    q0: &Vector2<f64>,
    step: &FixedStep,
) -> Result<(), ScenarioError> {
    match unstable_step(law, lp, q0, step) {
        Some(why) => Err(invalid("robust.smoothing", format!("{why} (at t = 0)"))),
        None => Ok(()),
    }
}

pub(crate) fn remedy(sampled: bool) -> &'static str {
    if sampled {
        "robust.smoothing = \"implicit\" (stable at any period while alpha lambda_max(H^-1 H-hat) < 2)"
    } else {
        "sim.integrator = \"rodas4\" (the default, stable on stiff loops)"
    }
}

/// The implicit law's stability condition alpha lambda_max(H^-1 H-hat) < 2
/// ([`crate::control::implicit`], "Stability") before a sampled run: refused when the
/// `[robust.rho]` bounds allow the ratio to break it (`fraction`, `m_min`: see
/// [`crate::task::inertia_ratio_bound`]) or when the simulated plant breaks it at the start
/// (robot.plant_mass_scale, plant_link_scale or plant_urdf against the nominal model: the
/// simulator's truth, which the controller never reads, used only to refuse a run known to
/// fail); a warning when the bounds state nothing about the plant's inertia (rho of (70)).
pub(crate) fn check_implicit_law(
    s: &Scenario,
    lp: &mut ClosedLoop,
    q0: &Vector2<f64>,
) -> Result<Vec<String>, ScenarioError> {
    if s.robust.smoothing != SmoothingChoice::Implicit || !s.servo.form.is_cascade() {
        return Ok(Vec::new());
    }
    let alpha = s.robust.implicit_alpha;
    let stated = stated_ratio_bound(s);
    if let Some((r, from)) = &stated {
        if alpha * r >= 2.0 {
            return Err(invalid(
                "robust.implicit_alpha",
                format!(
                    "the sampled implicit law is stable only for alpha lambda_max(H^-1 H-hat) < 2, \
                     and {from} allows lambda_max(H^-1 H-hat) up to {r:.4}: alpha = {alpha} gives \
                     {:.4}; set robust.implicit_alpha below {:.4}",
                    alpha * r,
                    2.0 / r
                ),
            ));
        }
    }
    let Some(actual) = plant_ratio(lp, q0) else {
        return Ok(Vec::new());
    };
    if alpha * actual >= 2.0 {
        return Err(invalid(
            plant_key(s),
            format!(
                "the simulated plant has lambda_max(H^-1 H-hat) = {actual:.4} at the start against \
                 the nominal model (robot.plant_mass_scale = {}): the sampled implicit law with \
                 robust.implicit_alpha = {alpha} is unstable (alpha lambda_max = {:.4} must be \
                 below 2, see control::implicit); set robust.implicit_alpha below {:.4}",
                s.robot.plant_mass_scale,
                alpha * actual,
                2.0 / actual
            ),
        ));
    }
    let mut warnings = Vec::new();
    if stated.is_none() {
        warnings.push(format!(
            "robust.smoothing = \"implicit\": the sampled law is stable only for alpha \
             lambda_max(H^-1 H-hat) < 2 (alpha = robust.implicit_alpha = {alpha}); robust.rho = \
             \"{}\" states no bound on the plant's inertia, so that is unchecked for the plant \
             the law is meant for (the simulated one has {actual:.4} at the start)",
            rho_form(&s.robust.rho)
        ));
    }
    Ok(warnings)
}

/// The bound on lambda_max(H^-1 H-hat) that `[robust.rho]` states, and what states it.
fn stated_ratio_bound(s: &Scenario) -> Option<(f64, String)> {
    let (fraction, spectral) = match &s.robust.rho {
        RhoSection::Paper70 { .. } => return None,
        RhoSection::NormBounds {
            fraction,
            m_min,
            m_max,
            ..
        } => (*fraction, m_min.map(|m| (*m_max, m))),
        RhoSection::Derived { fraction, .. } | RhoSection::PerBody { fraction, .. } => {
            (*fraction, None)
        }
    };
    let r = inertia_ratio_bound(fraction, spectral)?;
    let from = match spectral {
        Some((m_max, m_min)) => {
            format!("robust.rho (fraction = {fraction}, m_max / m_min = {m_max} / {m_min})")
        }
        None => format!("robust.rho.fraction = {fraction} (1 / (1 - fraction))"),
    };
    Some((r, from))
}

/// lambda_max(M^-1 M-hat) of the simulated plant against the nominal model at `q`.
fn plant_ratio(lp: &mut ClosedLoop, q: &Vector2<f64>) -> Option<f64> {
    let task = lp.nominal_task();
    let mut ws = task.workspace();
    let m_hat = task.evaluate(&mut ws, q, &Vector2::zeros()).ok()?.m;
    let plant = &lp.plant.urdf()?.task;
    let mut pws = plant.workspace();
    let m = plant.evaluate(&mut pws, q, &Vector2::zeros()).ok()?.m;
    inertia_ratio(&m, &m_hat)
}

/// The scenario key that makes the simulated plant differ from the nominal model.
fn plant_key(s: &Scenario) -> &'static str {
    if s.robot.plant_urdf.is_some() {
        "robot.plant_urdf"
    } else if !s.robot.plant_link_scale.is_empty() {
        "robot.plant_link_scale"
    } else {
        "robot.plant_mass_scale"
    }
}

/// `[robust.rho]`'s `form`.
fn rho_form(r: &RhoSection) -> &'static str {
    match r {
        RhoSection::Paper70 { .. } => "paper70",
        RhoSection::NormBounds { .. } => "norm_bounds",
        RhoSection::Derived { .. } => "derived",
        RhoSection::PerBody { .. } => "per_body",
    }
}
