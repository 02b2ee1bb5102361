//! The controller kinds of `servo.form`, registered in one table, [`KINDS`]: each kind's name
//! in the file, what it answers (the checks and the plan read these, never a kind's name), and
//! its factory, which parses the kind's keys from the scenario at validation into a
//! [`ControllerFactory`]; the plan holds it and each run's loop is built from it
//! ([`crate::sim::Plan::closed_loop`]). The table also gives [`ServoForm`] its serde form and
//! its constants.
//!
//! A new kind is one file (its factory, and its controller if it is not one of
//! `crate::control`'s) and one row of [`KINDS`] (with its `mod` line here, and optionally a
//! constant `ServoForm::Name`).

use std::fmt::Write as _;

use serde::{de, Deserialize, Deserializer, Serialize, Serializer};

use crate::control::{Desired, DesiredTrajectory, FrameOptions};
use crate::sim::closed_loop::{CachedReference, Reference};
use crate::sim::plan::ControllerFactory;
use nalgebra::Vector2;

use crate::control::{Ellipse, Form, IiOptions, PaperReference, Smoothing};
use crate::sim::scenario::{
    invalid, model_error, Anchor, DesiredStart, NominalChoice, ReferenceSection, Scenario,
    ScenarioError, ServoForm, SmoothingChoice,
};
use crate::task::{NominalLaw, PlanarTask};
use crate::vision::Camera;

mod cascade;
mod kinematic;

/// A kind's factory: its settings parsed from the validated scenario.
pub type MakeFactory = fn(&KindInput) -> Result<Box<dyn ControllerFactory>, ScenarioError>;

/// One controller kind of `servo.form`.
pub struct Kind {
    /// Its name in the scenario file.
    pub name: &'static str,
    /// What it is (the key reference's `servo.form` lists the kinds with it).
    pub about: &'static str,
    /// Built on the cascade (torques from its inner law): the cascade's keys apply.
    pub cascade: bool,
    /// theta-hat is adapted (condition (15) is checked).
    pub adapts: bool,
    /// Velocity set-points that a PD loop turns into torques (outside the `[experiment]`).
    pub velocity_loop: bool,
    /// Its joint velocities drive a velocity-controlled robot outside the `[experiment]` (the
    /// plant is not torque-driven).
    pub velocity_robot: bool,
    /// It may run the `[experiment]`'s velocity-controlled robot.
    pub in_experiment: bool,
    pub factory: MakeFactory,
}

/// Every controller kind: the one registration of a kind.
pub static KINDS: &[Kind] = &[
    Kind {
        name: "cascade",
        about: "the paper's cascade (41)-(46) of Section IV: I&I servo, sliding-mode torques",
        cascade: true,
        adapts: true,
        velocity_loop: false,
        velocity_robot: false,
        in_experiment: false,
        factory: |k| cascade::factory(k, false),
    },
    Kind {
        name: "kinematic",
        about: "the paper's kinematic law (24) of Section II-A on a velocity-controlled robot",
        cascade: false,
        adapts: true,
        velocity_loop: false,
        velocity_robot: true,
        in_experiment: true,
        factory: |k| kinematic::factory(k, false, false),
    },
    Kind {
        name: "calibrated",
        about: "baseline: the cascade with I&I off and theta fixed at the true theta^* (the best any calibration could do)",
        cascade: true,
        adapts: false,
        velocity_loop: false,
        velocity_robot: false,
        in_experiment: false,
        factory: |k| cascade::factory(k, true),
    },
    Kind {
        name: "fixed",
        about: "baseline: the cascade with I&I off and theta fixed at theta-hat(0) (uncalibrated, non-adaptive)",
        cascade: true,
        adapts: false,
        velocity_loop: false,
        velocity_robot: false,
        in_experiment: false,
        factory: |k| cascade::factory(k, false),
    },
    Kind {
        name: "kinematic_pd",
        about: "baseline: the kinematic law (24) through J^-1 into a PD joint-velocity loop on the torque-driven plant",
        cascade: false,
        adapts: true,
        velocity_loop: true,
        velocity_robot: false,
        in_experiment: false,
        factory: |k| kinematic::factory(k, false, true),
    },
    Kind {
        name: "ibvs",
        about: "baseline: classical image-based visual servoing with the constant image Jacobian K-hat_p J(q(0)), K-hat_p = -Theta-hat(0)^-1, through the same velocity loop (directly on the velocity-controlled robot of an [experiment])",
        cascade: false,
        adapts: false,
        velocity_loop: true,
        velocity_robot: false,
        in_experiment: true,
        factory: |k| kinematic::factory(k, true, true),
    },
];

#[allow(non_upper_case_globals)]
impl ServoForm {
    pub const Cascade: ServoForm = ServoForm("cascade");
    pub const Kinematic: ServoForm = ServoForm("kinematic");
    pub const Calibrated: ServoForm = ServoForm("calibrated");
    pub const Fixed: ServoForm = ServoForm("fixed");
    pub const KinematicPd: ServoForm = ServoForm("kinematic_pd");
    pub const Ibvs: ServoForm = ServoForm("ibvs");

    /// The registered kind of this name, if there is one.
    pub fn by_name(name: &str) -> Option<ServoForm> {
        KINDS
            .iter()
            .find(|k| k.name == name)
            .map(|k| ServoForm(k.name))
    }

    /// Its row of [`KINDS`] (a form is made only from a registered name).
    pub fn kind(self) -> &'static Kind {
        KINDS
            .iter()
            .find(|k| k.name == self.0)
            .expect("a ServoForm names a registered kind")
    }

    /// Its name in the scenario file.
    pub fn name(self) -> &'static str {
        self.0
    }

    /// Forms built on the cascade controller (torques from the sliding-mode law).
    pub fn is_cascade(self) -> bool {
        self.kind().cascade
    }

    /// Forms built on the kinematic controller (joint-velocity set-points).
    pub fn is_kinematic(self) -> bool {
        !self.is_cascade()
    }

    /// Whether theta-hat is adapted.
    pub fn adapts(self) -> bool {
        self.kind().adapts
    }

    /// Forms whose velocity set-points a PD loop turns into torques (outside the experiment).
    pub fn has_velocity_loop(self) -> bool {
        self.kind().velocity_loop
    }
}

impl Serialize for ServoForm {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

impl<'de> Deserialize<'de> for ServoForm {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        ServoForm::by_name(&name).ok_or_else(|| {
            let names: Vec<String> = KINDS.iter().map(|k| format!("`{}`", k.name)).collect();
            de::Error::custom(format!(
                "unknown variant `{name}`, expected one of {}",
                names.join(", ")
            ))
        })
    }
}

/// The registered kinds as the key reference's `servo.form` lists them.
pub fn described() -> String {
    let mut o = String::new();
    for (i, k) in KINDS.iter().enumerate() {
        let sep = if i == 0 { "" } else { "; " };
        let _ = write!(o, "{sep}\"{}\" ({})", k.name, k.about);
    }
    o
}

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
    (s.servo.form.kind().factory)(&k)
}

/// The smoothing of the robust law that `robust.smoothing` names.
pub fn smoothing(choice: SmoothingChoice) -> Smoothing {
    match choice {
        SmoothingChoice::Tanh => Smoothing::Tanh,
        SmoothingChoice::Sign => Smoothing::Sign,
        SmoothingChoice::Implicit => Smoothing::Implicit,
        SmoothingChoice::BoundaryLayer => Smoothing::BoundaryLayer,
    }
}

/// The nominal force law that `robust.nominal` names.
pub fn nominal_law(choice: NominalChoice) -> NominalLaw {
    match choice {
        NominalChoice::Model => NominalLaw::Model,
        NominalChoice::Zero => NominalLaw::Zero,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_constant_names_a_registered_kind_and_names_are_unique() {
        for f in [
            ServoForm::Cascade,
            ServoForm::Kinematic,
            ServoForm::Calibrated,
            ServoForm::Fixed,
            ServoForm::KinematicPd,
            ServoForm::Ibvs,
        ] {
            assert_eq!(ServoForm::by_name(f.name()), Some(f));
        }
        for (i, a) in KINDS.iter().enumerate() {
            assert!(
                KINDS[i + 1..].iter().all(|b| b.name != a.name),
                "{}",
                a.name
            );
        }
        assert_eq!(ServoForm::by_name("slotine_li"), None);
    }
}
