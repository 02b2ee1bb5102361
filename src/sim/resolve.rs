//! [`Plan::new`]: the one validation path from a [`Scenario`] to its [`Plan`] (see
//! [`super::plan`]'s docs for the order of the checks).

use super::build;
use super::closed_loop::{ClosedLoop, LoopState};
use super::plan::{Driver, Plan};
use super::scenario::{invalid, PinholeSection, Scenario, ScenarioError};

impl Plan {
    /// Validates `s` (see the module docs) into a plan; errors name the key.
    pub fn new(s: &Scenario) -> Result<Plan, ScenarioError> {
        s.validate()?;
        let (mut plan, anchored) = build::plan(s)?;
        let mut lp = plan.closed_loop()?;
        let x0 = lp.initial_state(&plan)?;
        if let Some(e) = &plan.experiment {
            lp.controller.set_update_substeps(e.controller_substeps);
            check_start_in_view(&mut lp, anchored.camera.pinhole.as_ref(), &x0)?;
        }
        let effort = lp.plant.urdf().map(|p| p.effort);
        let arm = super::preflight::Arm {
            plant: &plan.plant,
            camera: &plan.camera,
            effort: effort.unwrap_or(nalgebra::Vector2::repeat(f64::INFINITY)),
        };
        plan.preflight = super::preflight::check(&anchored, &arm)?;
        if plan.run.driver == Driver::Sampled {
            let q0 = LoopState::from_slice(&x0).q;
            let more = super::drive::check_implicit_law(&anchored, &mut lp, &q0)?;
            plan.preflight.extend(more);
        }
        Ok(plan)
    }
}

/// Refuses a start whose end effector the camera cannot see: the controller is reset on the
/// frame at t = 0, which such a camera has none of, and the run would go blind from the start.
fn check_start_in_view(
    lp: &mut ClosedLoop,
    pinhole: Option<&PinholeSection>,
    x0: &[f64],
) -> Result<(), ScenarioError> {
    let Some(resolution) = pinhole.map(|p| p.resolution) else {
        return Ok(());
    };
    let y_c0 = lp
        .live_measure(0.0, x0)
        .ok()
        .and_then(|m| m.frame)
        .map(|f| f.y_c);
    let Some(yc) = y_c0 else {
        return Ok(());
    };
    let inside =
        yc.x >= 0.0 && yc.x <= resolution[0] - 1.0 && yc.y >= 0.0 && yc.y <= resolution[1] - 1.0;
    if inside {
        return Ok(());
    }
    Err(invalid(
        "camera.pinhole",
        format!(
            "the end effector starts at y_c = ({:.1}, {:.1}) px at t = 0, outside the \
             {} x {} px image (camera.pinhole.resolution): the camera cannot see it, and \
             the controller has no first frame; move the camera (principal_point, \
             axis_point) or the start (robot.q0, robot.start_point)",
            yc.x, yc.y, resolution[0], resolution[1]
        ),
    ))
}
