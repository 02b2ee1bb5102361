//! The resolved plan of a run: a [`Scenario`](super::scenario::Scenario) (the file: serde, defaults, `--set`) validated
//! once into everything a run needs, so that nothing after validation reads the scenario.
//!
//! [`Plan::new`] (in `resolve.rs`) is the one validation path, in this order: the file's range checks
//! ([`Scenario::validate`](super::scenario::Scenario::validate), with its `[experiment]`, `[sensor]` and `[plant]` sections'); the
//! models (each URDF read once, its link and joints checked); the camera; the curve anchored
//! at the start; condition (15); the controller kind's factory (its keys parsed, rho resolved);
//! the sensor stages; then a trial start on the assembled loop (the start's checks, the
//! experiment's first frame in view), the pre-flight checks ([`super::preflight`]) and the
//! sampled implicit law's stability bound ([`super::drive`]'s stiffness checks). A plan is
//! then run any number of times ([`super::simulate_plan`]): each run builds a fresh
//! [`ClosedLoop`] from it ([`Plan::closed_loop`]).

use nalgebra::Vector2;

use super::closed_loop::{ClosedLoop, ModelFiles, UrdfPlant};
use super::plant::{JointTerms, ServoGains, VelocityServo};
use super::scenario::{
    CoordinatesChoice, ExperimentSection, InitialSection, IntegratorKind, ScenarioError,
};
use super::sensor::CameraSensor;
use crate::control::BoxedController;
use crate::task::PlanarTask;
use crate::vision::Camera;

/// How a plan makes a fresh controller for each run: a controller kind's settings, parsed from
/// the scenario at validation (`sim::kinds::KINDS`, [`crate::sim::kinds::controller_factory`]).
pub trait ControllerFactory: Send + Sync {
    /// A controller on (its own copy of) the nominal task.
    fn build(&self, nominal: PlanarTask) -> Result<BoxedController, ScenarioError>;
}

/// Which driver runs the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Driver {
    /// Plant and controller integrated together (`sim.mode = "continuous"`).
    Continuous,
    /// The controller's discrete update at `sim.control_period` (`sim.mode = "sampled"`).
    Sampled,
    /// The Section VI set-up of an `[experiment]` section.
    Experiment,
}

/// The run settings of `[sim]`, resolved (the steps' defaults applied).
#[derive(Clone, Debug)]
pub struct RunSettings {
    pub driver: Driver,
    pub duration: f64,
    pub output_rate: f64,
    pub integrator: IntegratorKind,
    pub coordinates: CoordinatesChoice,
    pub rtol: f64,
    pub atol: f64,
    pub max_step: f64,
    /// `sim.step` as given (the sampled driver shortens a default step to the plant's bound).
    pub step: Option<f64>,
    /// The "rk4" integrator's step ([`super::scenario::SimSection::rk4_step`]).
    pub rk4_step: f64,
    /// The sampled mode's sub-step ([`super::scenario::SimSection::hold_step`]).
    pub hold_step: f64,
    pub control_period: f64,
    pub max_evaluations: u64,
    pub divergence_limit: Option<f64>,
    pub tracking_tolerance: Option<f64>,
}

/// What the stiffness checks of the sliding-mode laws against a fixed step need
/// (`robust.smoothing`, K_D, epsilon, alpha, and the keys their messages name).
#[derive(Clone, Debug)]
pub struct LawChecks {
    /// The cascade with an explicit smoothing (boundary layer, tanh).
    pub explicit: bool,
    pub smoothing: &'static str,
    pub k_d_max: f64,
    pub epsilon: f64,
    /// What a message suggests instead of an unstable explicit law.
    pub remedy: &'static str,
}

/// What the log and the summary need beyond the run settings.
#[derive(Clone, Debug)]
pub struct SummarySettings {
    /// epsilon of (69): the boundary layer's width, for its entry time.
    pub epsilon: f64,
    /// `robot.position_limits = "stop"`.
    pub stop_at_limits: bool,
    /// The desired curve's extent in the image.
    pub curve_extent: f64,
    /// The cascade's image-velocity source (`servo.image_velocity`, "auto" resolved).
    pub image_velocity: &'static str,
    /// The unit theta-hat's ideal is divided by (`experiment.cartesian_unit`, else 1).
    pub theta_unit: f64,
}

/// What the files of a run need: the scenario as it ran and how to draw it.
#[derive(Clone, Debug)]
pub struct OutputSettings {
    /// scenario.toml's text: every `--set` applied, the URDF paths those actually read.
    pub scenario_toml: String,
    /// `camera.image_unit = "px"`: the Section VI figures.
    pub pixels: bool,
    /// `experiment.cartesian_unit`, for the command axis of the figures.
    pub cartesian_unit: Option<f64>,
    /// `sim.allow_large_trajectory`: a trajectory.csv over 1 GiB may be written.
    pub allow_large_trajectory: bool,
}

/// The start: `robot.q0` or `robot.start_point` (solved from `robot.ik_seed`), `robot.qd0` and
/// the `[initial]` overrides of the controller's state.
#[derive(Clone, Debug)]
pub struct StartSettings {
    pub q0: Option<Vector2<f64>>,
    pub start_point: Option<Vector2<f64>>,
    pub ik_seed: Vector2<f64>,
    pub qd0: Vector2<f64>,
    pub initial: InitialSection,
    /// The key a message about the start names (`robot.q0` or `robot.start_point`).
    pub key: &'static str,
}

/// The plant's settings beyond its model: limits, joint friction and armature, end stops.
#[derive(Clone, Debug)]
pub struct PlantSettings {
    pub torque_limits: bool,
    pub joints: JointTerms,
    pub end_stop: bool,
    /// Torque-driven (its inertia must be regular at the start), not velocity-controlled.
    pub torque_driven: bool,
    /// The key naming the plant's model (`robot.plant_urdf` or `robot.urdf`).
    pub key: &'static str,
}

/// The sensor chain, resolved from `[sensor]` and the modes' defaults: declared with its keys
/// (`sim/scenario/sensor.rs`).
pub use super::scenario::SensorPlan;

/// A validated scenario, resolved: see the module docs.
pub struct Plan {
    /// `name`.
    pub name: String,
    /// The nominal model's task (the controller's).
    pub nominal: PlanarTask,
    /// The plant's task (its URDF, mass scales applied).
    pub plant: PlanarTask,
    pub plant_settings: PlantSettings,
    /// The true camera.
    pub camera: Camera,
    pub sensor: SensorPlan,
    /// The controller kind's factory (`servo.form`).
    pub controller: Box<dyn ControllerFactory>,
    pub start: StartSettings,
    pub run: RunSettings,
    pub law: LawChecks,
    pub summary: SummarySettings,
    pub output: OutputSettings,
    /// The Section VI set-up's settings, for its driver.
    pub experiment: Option<ExperimentSection>,
    /// Where the models came from.
    pub files: ModelFiles,
    /// What the build noticed (the URDFs' warnings, inert link scales, a clamped step).
    pub warnings: Vec<String>,
    /// What the pre-flight checks noticed, added to a loop's warnings after its start's.
    pub preflight: Vec<String>,
}

impl Plan {
    /// A fresh loop: the URDF plant, the sensor chain, a controller from the factory.
    pub fn closed_loop(&self) -> Result<ClosedLoop, ScenarioError> {
        let controller = self.controller.build(self.nominal.clone())?;
        let settings = &self.plant_settings;
        let mut plant = UrdfPlant::new(self.plant.clone(), settings.torque_limits);
        plant.joints = settings.joints;
        let sensor = self.sensor.build(self.camera);
        let mut lp = match &self.experiment {
            // The Section VI velocity loop around the arm; it compensates gravity with the
            // nominal model.
            Some(e) => {
                let gains = ServoGains {
                    velocity_gain: e.velocity_gain,
                    rotor_inertia: e.rotor_inertia,
                    gravity_compensation: e.gravity_compensation,
                };
                let servo = VelocityServo::new(plant, self.nominal.clone(), &gains);
                ClosedLoop::from_parts(servo, sensor, controller)
            }
            None => ClosedLoop::from_parts(plant, sensor, controller),
        };
        lp.files = self.files.clone();
        lp.warnings = self.warnings.clone();
        Ok(lp)
    }

    /// The plan's sensor chain on its true camera, fresh (for a loop of the caller's own plant,
    /// [`ClosedLoop::from_parts`]).
    pub fn sensor(&self) -> CameraSensor {
        self.sensor.build(self.camera)
    }
}
