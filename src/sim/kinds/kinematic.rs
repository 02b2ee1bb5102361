//! The kinematic kinds of `servo.form`: "kinematic" (Section II-A, (24), joint velocities),
//! and the baselines "kinematic_pd" and "ibvs" (constant image Jacobian), which outside the
//! `[experiment]` drive the torque plant through a PD joint-velocity loop.

use nalgebra::Vector2;

use super::{servo_options, DesiredRecipe, KindInput};
use crate::control::{
    BoxedController, Form, FrameOptions, KinematicController, KinematicOptions, VelocityLoop,
};
use crate::sim::plan::ControllerFactory;
use crate::sim::scenario::{model_error, ScenarioError};
use crate::task::PlanarTask;

/// A kinematic controller's settings, resolved.
struct KinematicFactory {
    options: KinematicOptions,
    desired: DesiredRecipe,
    measured: bool,
    frames: FrameOptions,
    /// The PD velocity loop's bandwidth (`servo.velocity_bandwidth`), when it has one.
    velocity_loop: Option<f64>,
    /// The loop's torque limits: the nominal URDF's effort limits with `robot.torque_limits`
    /// (infinite without).
    torque_limit: Vector2<f64>,
}

/// The factory of a kinematic kind: `constant_jacobian` for IBVS, `velocity_loop` for the
/// baselines on the torque plant (never in the `[experiment]`, whose robot is velocity
/// controlled).
pub(super) fn factory(
    k: &KindInput,
    constant_jacobian: bool,
    velocity_loop: bool,
) -> Result<Box<dyn ControllerFactory>, ScenarioError> {
    let s = k.scenario;
    // The nominal model's velocity limits: the controller's own datasheet, not the plant's.
    let limits = |i: usize| k.nominal.model().joints[i].limits.velocity;
    let unit = s.experiment.as_ref().map_or(1.0, |e| e.cartesian_unit);
    let options = KinematicOptions {
        servo: servo_options(s, Form::Kinematic),
        velocity_limit: Vector2::new(limits(0), limits(1)),
        cartesian_unit: unit,
        constant_jacobian,
    };
    let velocity_loop =
        (velocity_loop && s.experiment.is_none()).then_some(s.servo.velocity_bandwidth);
    let effort = |i: usize| k.nominal.model().joints[i].limits.effort;
    let torque_limit = if s.robot.torque_limits {
        Vector2::new(effort(0), effort(1))
    } else {
        Vector2::repeat(f64::INFINITY)
    };
    Ok(Box::new(KinematicFactory {
        options,
        desired: k.desired.clone(),
        measured: k.measured,
        frames: k.frames,
        velocity_loop,
        torque_limit,
    }))
}

impl ControllerFactory for KinematicFactory {
    fn build(&self, nominal: PlanarTask) -> Result<BoxedController, ScenarioError> {
        let desired = self.desired.build()?;
        let mut c = KinematicController::from_task(nominal, desired, self.options)
            .map_err(|e| model_error("servo", e))?;
        c.start_desired_at_measurement(self.measured);
        c.set_frame_options(self.frames)
            .map_err(|e| model_error("servo", e))?;
        let Some(bandwidth) = self.velocity_loop else {
            return Ok(Box::new(c));
        };
        let l = VelocityLoop::new(c, bandwidth)
            .map_err(|e| model_error("servo.velocity_bandwidth", e))?
            .with_torque_limit(self.torque_limit)
            .map_err(|e| model_error("robot.torque_limits", e))?;
        Ok(Box::new(l))
    }
}
