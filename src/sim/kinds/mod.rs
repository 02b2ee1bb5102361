//! The controller kinds of `servo.form`: each kind parses its keys from the scenario at
//! validation into a [`ControllerFactory`], which the plan holds and each run's loop is built
//! from ([`crate::sim::Plan::closed_loop`]).

use crate::control::{Desired, DesiredTrajectory, FrameOptions};
use crate::sim::closed_loop::{CachedReference, Reference};
use crate::sim::plan::ControllerFactory;
use nalgebra::Vector2;

use crate::control::{Ellipse, Form, IiOptions, PaperReference};
use crate::sim::scenario::{
    invalid, model_error, Anchor, DesiredStart, ReferenceSection, Scenario, ScenarioError,
    ServoForm,
};
use crate::task::PlanarTask;
use crate::vision::Camera;

mod cascade;
mod kinematic;

/// What a kind's factory is made from: the validated scenario (its keys), the nominal task
/// and the true camera (only the calibrated baseline reads it), and the desired trajectory.
pub struct KindInput<'a> {
    pub scenario: &'a Scenario,
    pub nominal: &'a PlanarTask,
    pub camera: &'a Camera,
    pub desired: DesiredRecipe,
    /// `servo.desired_start = "measured"`.
    pub measured: bool,
    /// How the controller treats its frames (`servo.latency_compensation`, the gate, the
    /// watchdog).
    pub frames: FrameOptions,
}

/// The desired trajectory (66) of `[reference]`, resolved: a fresh one per controller.
#[derive(Clone, Debug)]
pub struct DesiredRecipe {
    reference: Reference,
    rate: f64,
}

impl DesiredRecipe {
    /// The recipe of a `[reference]` section (anchored; errors name the `reference` keys).
    pub fn new(section: &ReferenceSection) -> Result<Self, ScenarioError> {
        let (reference, rate) = reference_signal(section)?;
        let recipe = DesiredRecipe { reference, rate };
        recipe.build()?;
        Ok(recipe)
    }

    /// A fresh desired trajectory.
    pub fn build(&self) -> Result<Desired, ScenarioError> {
        let cached = CachedReference::new(self.reference.clone());
        Ok(DesiredTrajectory::with_rate(cached, self.rate)
            .map_err(|e| model_error("reference.rate", e))?
            .boxed())
    }
}

/// The factory of the scenario's `servo.form` on the nominal task.
pub fn controller_factory(
    s: &Scenario,
    nominal: &PlanarTask,
    camera: &Camera,
) -> Result<Box<dyn ControllerFactory>, ScenarioError> {
    let k = KindInput {
        scenario: s,
        nominal,
        camera,
        desired: DesiredRecipe::new(&s.reference)?,
        measured: s.servo.desired_start == DesiredStart::Measured,
        frames: s.frame_options(),
    };
    match s.servo.form {
        ServoForm::Cascade | ServoForm::Fixed => cascade::factory(&k, false),
        ServoForm::Calibrated => cascade::factory(&k, true),
        ServoForm::Kinematic => kinematic::factory(&k, false, false),
        ServoForm::KinematicPd => kinematic::factory(&k, false, true),
        ServoForm::Ibvs => kinematic::factory(&k, true, true),
    }
}

/// The I&I options of the scenario's `[servo]` for the given form.
pub fn servo_options(s: &Scenario, form: Form) -> IiOptions {
    let t0 = &s.servo.theta0;
    IiOptions {
        gamma: s.gamma(),
        lambda_f: s.servo.lambda_f,
        form,
        theta_hat0: nalgebra::Vector4::new(t0[0], t0[1], t0[2], t0[3]),
        bias_columns: s.servo.bias_columns,
        bias_hat0: Vector2::from(s.servo.bias0),
        bias_scale: s.servo.bias_scale,
        adaptation: s.servo.form.adapts(),
    }
}

/// The reference r(t) of a `[reference]` section and its rate (errors name the `reference`
/// keys).
fn reference_signal(section: &ReferenceSection) -> Result<(Reference, f64), ScenarioError> {
    Ok(match section {
        ReferenceSection::Paper {
            a,
            b,
            c,
            d,
            w_r,
            sigma,
            rate,
            ..
        } => (
            Reference::Paper(
                PaperReference::new(*a, *b, *c, *d, *w_r, *sigma)
                    .map_err(|e| model_error("reference", e))?,
            ),
            *rate,
        ),
        ReferenceSection::Ellipse {
            centre,
            radii,
            omega,
            phase,
            rate,
            anchor,
            ..
        } => (
            Reference::Ellipse(
                Ellipse::new(
                    Vector2::from(absolute_centre(centre, *anchor)?),
                    Vector2::from(*radii),
                    *omega,
                    *phase,
                )
                .map_err(|e| model_error("reference", e))?,
            ),
            *rate,
        ),
    })
}

/// An ellipse's centre in image coordinates: anchored at the start, it must have been resolved
/// first ([`crate::sim::anchor::anchored`], which [`crate::sim::Plan::new`] applies).
fn absolute_centre(centre: &Option<[f64; 2]>, anchor: Anchor) -> Result<[f64; 2], ScenarioError> {
    match (centre, anchor) {
        (Some(c), Anchor::Image) => Ok(*c),
        _ => Err(invalid(
            "reference.anchor",
            "a curve anchored at the start needs the start's image point: build it from a whole scenario (simulate, sweep), not from the [reference] section alone",
        )),
    }
}
