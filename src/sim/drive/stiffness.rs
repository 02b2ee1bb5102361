//! The explicit sliding-mode laws against a fixed step: inside the boundary layer (69) and
//! tanh are a gain `rho / epsilon + k_d` on s, so s decays at the rate
//! `lambda = (rho / epsilon + k_d) / lambda_min(H)` (H the plant's task inertia). A zero-order
//! hold of period T keeps `s_next = (1 - T lambda) s` stable only for `T lambda < 2`; a
//! fixed-step RK4 of step h only for `h lambda` inside its stability interval (about 2.785 on
//! the negative real axis). Past either bound the run need not fail loudly: the torque swings
//! far past the true loop's and the error may stay small. A sampled run is refused at its first
//! tick (a later crossing is named in the message if the run diverges); a continuous RK4 run,
//! whose rho can grow a thousandfold after t = 0, ends as diverged at the first output sample
//! past the bound.

use nalgebra::Vector2;

use super::super::closed_loop::ClosedLoop;
use super::super::scenario::{invalid, Scenario, ScenarioError, SmoothingChoice};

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
}

/// `step * lambda` at joint angles `q` with the controller's current rho, when the scenario
/// runs the cascade's explicit law (boundary layer or tanh); `None` otherwise.
fn stiffness_number(s: &Scenario, lp: &mut ClosedLoop, q: &Vector2<f64>, step: f64) -> Option<f64> {
    let explicit = matches!(
        s.robust.smoothing,
        SmoothingChoice::BoundaryLayer | SmoothingChoice::Tanh
    );
    if !s.servo.form.is_cascade() || !explicit {
        return None;
    }
    let h_min = lp.plant.task_inertia_min_eig(q).ok()?;
    let rho = lp.controller.diagnostics().rho;
    let k_d = s.robust.k_d[0].max(s.robust.k_d[1]);
    Some(step * (rho / s.robust.epsilon + k_d) / h_min)
}

/// Why `step` is too long for the explicit law, or `None` when it is within the bound at `q`
/// and the controller's current rho (which moves with the state: it can grow a thousandfold
/// within the first milliseconds, so a continuous run checks at every output sample).
pub(super) fn unstable_step(
    s: &Scenario,
    lp: &mut ClosedLoop,
    q: &Vector2<f64>,
    step: &FixedStep,
) -> Option<String> {
    let number = stiffness_number(s, lp, q, step.value)?;
    (number >= step.limit).then(|| {
        format!(
            "the explicit law \"{}\" is unstable {} at {} = {} s: \
             step (rho/epsilon + k_d) / lambda_min(H) = {number:.3e} (rho = {:.3e}) must be below \
             {}; use {}, a shorter step, or a larger robust.epsilon",
            s.robust.smoothing.name(),
            step.what,
            step.key,
            step.value,
            lp.controller.diagnostics().rho,
            step.limit,
            remedy(s),
        )
    })
}

/// Refuses a sampled cascade whose explicit law is unstable at its period at the first tick.
pub(super) fn check_explicit_step(
    s: &Scenario,
    lp: &mut ClosedLoop,
    q0: &Vector2<f64>,
    step: &FixedStep,
) -> Result<(), ScenarioError> {
    match unstable_step(s, lp, q0, step) {
        Some(why) => Err(invalid("robust.smoothing", format!("{why} (at t = 0)"))),
        None => Ok(()),
    }
}

fn remedy(s: &Scenario) -> &'static str {
    if s.sim.mode.is_sampled() {
        "robust.smoothing = \"implicit\" (stable at any period)"
    } else {
        "sim.integrator = \"rodas4\" (the default, stable on stiff loops)"
    }
}
