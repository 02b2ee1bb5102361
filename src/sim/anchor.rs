//! `reference.anchor = "start"`: the desired curve placed relative to the first measured image
//! point, so that a change of camera, start or locked joint moves the curve with the start
//! instead of leaving it where the old start was.
//!
//! The first image point is y_c(0) = K_p y(q_0) + y_c0 of (1), with y(q_0) the plant's end
//! link in the task plane at the start q_0 (`robot.q0`, or `robot.start_point` solved by the
//! nominal model's inverse kinematics from `robot.ik_seed`), as the camera sensor sees it at
//! t = 0. The ellipse r(t) = centre + [r_x cos(omega t + phase), r_y sin(omega t + phase)] is
//! then given the centre y_c(0) + offset - [r_x cos(phase), r_y sin(phase)], so that
//! r(0) = y_c(0) + offset (`reference.centre` is the offset, default [0, 0]).

use std::borrow::Cow;

use nalgebra::Vector2;

use super::build::{anchored_reference, nominal_task, plant_task, scenario_camera};
use super::scenario::{invalid, Anchor, Scenario, ScenarioError};

/// The scenario with its curve in absolute image coordinates: itself when it is already
/// (`reference.anchor = "image"`), else a copy with the ellipse's centre resolved.
pub fn anchored(s: &Scenario) -> Result<Cow<'_, Scenario>, ScenarioError> {
    if s.reference.anchor() != Anchor::Start {
        return Ok(Cow::Borrowed(s));
    }
    let mut out = s.clone();
    out.reference = anchored_reference(&s.reference, start_image_point(s)?);
    Ok(Cow::Owned(out))
}

/// The start configuration q_0 of the scenario: `robot.q0`, or `robot.start_point` solved by
/// the nominal model's inverse kinematics from `robot.ik_seed` (default [0.3, 1.2]).
pub fn start_q(s: &Scenario) -> Result<Vector2<f64>, ScenarioError> {
    match (s.robot.q0, s.robot.start_point) {
        (Some(q), _) => Ok(Vector2::from(q)),
        (None, Some(p)) => {
            let seed = Vector2::from(s.robot.ik_seed.unwrap_or([0.3, 1.2]));
            nominal_task(s)?
                .inverse_kinematics(&Vector2::from(p), &seed)
                .map_err(|e| invalid("robot.start_point", e.to_string()))
        }
        _ => Err(invalid("robot", "give q0 or start_point")),
    }
}

/// The first measured image point y_c(0): the true camera on the plant's end link at q_0.
pub fn start_image_point(s: &Scenario) -> Result<Vector2<f64>, ScenarioError> {
    let q0 = start_q(s)?;
    let (plant, _) = plant_task(s)?;
    let y0 = plant
        .position(&mut plant.workspace(), &q0)
        .map_err(|e| invalid("robot.q0", e.to_string()))?;
    Ok(scenario_camera(s)?.project(&y0))
}
