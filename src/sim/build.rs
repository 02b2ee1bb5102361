//! The one place that resolves a validated [`Scenario`] into its [`Plan`]
//! ([`super::plan::Plan::new`] calls `plan`): the nominal and plant models (each URDF read
//! once), the camera, the sensor chain's settings, the controller kind's factory
//! ([`super::kinds`]), the start, run, log and output settings; and the start of a loop built
//! from a plan ([`ClosedLoop::initial_state`]). `iivs simulate`, `iivs check` and `iivs bounds`
//! all go through it.

use nalgebra::{Matrix2, Vector2};

use super::closed_loop::{ClosedLoop, EndStop, LoopState, ModelFiles, CONTROLLER};
use super::plan::{
    Driver, LawChecks, OutputSettings, Plan, PlantSettings, RunSettings, SensorPlan, StartSettings,
    SummarySettings,
};
use super::plant::JointTerms;
use super::scenario::{
    invalid, model_error, Anchor, ImageVelocityChoice, InitialSection, PositionLimits,
    ReferenceSection, Scenario, ScenarioError, SmoothingChoice, UrdfSource,
};
use crate::control::{condition15_min_eig, Desired, VisualState};
use crate::task::{PlanarTask, PlanarTaskSpec, SingularityMeasure};
use crate::vision::Camera;
use crate::Model;

pub fn task_spec(s: &Scenario) -> PlanarTaskSpec {
    let mut spec = PlanarTaskSpec::new(
        &s.robot.link,
        [&s.robot.active_joints[0], &s.robot.active_joints[1]],
    )
    .with_singularity(
        SingularityMeasure::SmallestSingularValue,
        s.robot.singularity_threshold,
    );
    for (j, q) in &s.robot.locked {
        spec = spec.lock(j, *q);
    }
    if let Some(m) = s.robot.marker {
        spec = spec.with_marker(m);
    }
    if let Some(a) = s.robot.planar_angle_tolerance {
        spec.tolerances.angle = a;
    }
    if let Some(d) = s.robot.planar_distance_tolerance {
        spec.tolerances.distance = d;
    }
    spec
}

/// The scenario's true camera (K_p given, by (71), or a pinhole).
pub fn scenario_camera(s: &Scenario) -> Result<Camera, ScenarioError> {
    match (s.camera.kp, s.camera.phi, s.camera.h, &s.camera.pinhole) {
        (Some(kp), _, _, _) => Camera::from_matrix(
            Matrix2::new(kp[0][0], kp[0][1], kp[1][0], kp[1][1]),
            Vector2::from(s.camera.yc0),
        ),
        (None, Some(phi), Some(h), _) => Camera::from_rotation_and_discrepancy(phi, h)
            .and_then(|c| c.with_bias(Vector2::from(s.camera.yc0))),
        (None, _, _, Some(p)) => {
            let (kp, yc0) = p.kp_and_bias();
            Camera::from_matrix(kp, yc0)
        }
        _ => return Err(invalid("camera", "give kp, phi and h, or [camera.pinhole]")),
    }
    .map_err(|e| model_error("camera", e))
}

/// The nominal and plant models of a scenario (the plant's URDF, mass scales applied), and
/// which files they came from.
fn models(s: &Scenario) -> Result<(Model, Model, ModelFiles), ScenarioError> {
    let (model, plant_model, files) = read_models(s)?;
    check_joints(s, &model)?;
    Ok((model, plant_model, files))
}

/// [`models`] without the check of the scenario's joints against the URDF (the k-joint path,
/// [`super::redundant`], checks its own k joints).
pub(crate) fn read_models(s: &Scenario) -> Result<(Model, Model, ModelFiles), ScenarioError> {
    let urdf = s.read_urdf("robot.urdf", &s.robot.urdf)?;
    let model = Model::from_urdf_str(&urdf.text)
        .map_err(|e| model_error("robot.urdf", format!("{}: {e}", urdf.origin)))?;
    let mut files = ModelFiles {
        urdf: urdf.origin,
        urdf_fnv1a64: urdf.fnv1a64,
        plant_urdf: None,
        plant_urdf_fnv1a64: None,
    };
    let plant_model = match &s.robot.plant_urdf {
        Some(p) => {
            let src = s.read_urdf("robot.plant_urdf", p)?;
            let m = Model::from_urdf_str(&src.text)
                .map_err(|e| model_error("robot.plant_urdf", format!("{}: {e}", src.origin)))?;
            files.plant_urdf = Some(src.origin);
            files.plant_urdf_fnv1a64 = Some(src.fnv1a64);
            m
        }
        None => model.clone(),
    };
    for link in s.robot.plant_link_scale.keys() {
        if plant_model.frame_id(link).is_none() {
            return Err(invalid(
                &format!("robot.plant_link_scale.{link}"),
                "no such link in the plant URDF",
            ));
        }
    }
    let scale = s.robot.plant_mass_scale;
    let per_link = s.robot.plant_link_scale.clone();
    let plant_model = plant_model
        .with_scaled_links(move |link| scale * per_link.get(link).copied().unwrap_or(1.0))
        .map_err(|e| model_error("robot.plant_mass_scale", e))?;
    Ok((model, plant_model, files))
}

/// A warning when the sampled mode's `sim.step` is longer than `sim.control_period`: the plant
/// is integrated in steps of at most one period (the command changes at every tick), so the
/// step asked for is not the one taken.
fn clamped_hold_step(s: &Scenario) -> Option<String> {
    let step = s
        .sim
        .step
        .filter(|&h| s.sim.mode.is_sampled() && h > s.sim.control_period)?;
    Some(format!(
        "sim.step: {step} s is longer than sim.control_period ({} s); the sampled mode integrates \
         the plant in steps of at most one period, so it takes {} s",
        s.sim.control_period,
        s.sim.hold_step()
    ))
}

/// A warning for each `robot.plant_link_scale` link that neither active joint moves (the base,
/// a link fixed to it, or one moved only by locked joints): its mass enters none of H, D, W of
/// (25), so its scale changes nothing.
fn inert_link_scales(s: &Scenario, plant: &Model) -> Vec<String> {
    let active: Vec<usize> = (s.robot.active_joints.iter())
        .filter_map(|name| plant.joint_id(name))
        .collect();
    let moved = |link: &str| {
        let carrier = plant
            .frame_id(link)
            .and_then(|f| plant.frames[f].parent_joint);
        carrier.is_some_and(|j| active.iter().any(|&a| plant.supports(a, j)))
    };
    (s.robot.plant_link_scale.keys())
        .filter(|link| !moved(link))
        .map(|link| {
            format!(
                "robot.plant_link_scale.{link}: neither {} nor {} moves this link, so its scale changes nothing",
                s.robot.active_joints[0], s.robot.active_joints[1]
            )
        })
        .collect()
}

/// `robot.link` is a link of the URDF (a refusal lists its links).
pub(crate) fn check_link(link: &str, model: &Model) -> Result<(), ScenarioError> {
    if model.frame_id(link).is_none() {
        return Err(invalid(
            "robot.link",
            format!(
                "no link named '{link}' in the URDF (links: {})",
                model.link_names().join(", ")
            ),
        ));
    }
    Ok(())
}

/// The scenario's link and joints are the URDF's (a refusal lists its names); locked angles
/// are within their limits.
fn check_joints(s: &Scenario, model: &Model) -> Result<(), ScenarioError> {
    check_link(&s.robot.link, model)?;
    for name in s.robot.locked.keys() {
        let Some(j) = model.joint_id(name) else {
            return Err(invalid(
                &format!("robot.locked.{name}"),
                "no such joint in the URDF",
            ));
        };
        let lim = model.joints[j].limits;
        let q = s.robot.locked[name];
        if q < lim.lower || q > lim.upper {
            return Err(invalid(
                &format!("robot.locked.{name}"),
                format!(
                    "{q} is outside the joint's limits [{}, {}]",
                    lim.lower, lim.upper
                ),
            ));
        }
    }
    for joint in &model.joints {
        let (lim, implicit) = (joint.limits, !s.robot.locked.contains_key(&joint.name));
        if implicit
            && !s.robot.active_joints.contains(&joint.name)
            && !(lim.lower <= 0.0 && 0.0 <= lim.upper)
        {
            return Err(invalid(
                "robot.locked",
                format!(
                    "joint '{}' is not listed, so it is locked at 0, outside its limits [{}, {}]: list it in [robot.locked] at an angle inside them",
                    joint.name, lim.lower, lim.upper
                ),
            ));
        }
    }
    for name in &s.robot.active_joints {
        if model.joint_id(name).is_none() {
            return Err(invalid(
                "robot.active_joints",
                format!(
                    "no joint named '{name}' in the URDF (joints: {})",
                    model.joint_names().join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// The scenario's nominal planar task (the controller's model), as `iivs bounds` sees it.
pub fn nominal_task(s: &Scenario) -> Result<PlanarTask, ScenarioError> {
    let (model, _, _) = models(s)?;
    PlanarTask::new(&model, &task_spec(s)).map_err(|e| model_error("robot", e))
}

/// The plant's planar task (the plant's URDF, or the nominal one when the scenario names none:
/// the arm the camera sees move) and that URDF, for drawing the arm (`iivs animate`). The mass
/// scales are left out: they change no kinematics.
pub fn plant_task(s: &Scenario) -> Result<(PlanarTask, UrdfSource), ScenarioError> {
    let (key, path) = match &s.robot.plant_urdf {
        Some(p) => ("robot.plant_urdf", p),
        None => ("robot.urdf", &s.robot.urdf),
    };
    let src = s.read_urdf(key, path)?;
    let model = Model::from_urdf_str(&src.text)
        .map_err(|e| model_error(key, format!("{}: {e}", src.origin)))?;
    let task = PlanarTask::new(&model, &task_spec(s)).map_err(|e| model_error("robot", e))?;
    Ok((task, src))
}

/// The desired trajectory (66) driven by the reference of a `[reference]` section (errors name
/// the `reference` keys).
pub fn desired_trajectory(section: &ReferenceSection) -> Result<Desired, ScenarioError> {
    super::kinds::DesiredRecipe::new(section)?.build()
}

/// Resolves a validated scenario into its plan, and the scenario with its curve anchored at the
/// start (for the checks [`Plan::new`] runs next). Each URDF is read once.
pub(crate) fn plan(raw: &Scenario) -> Result<(Plan, Scenario), ScenarioError> {
    let (model, plant_model, files) = models(raw)?;
    let spec = task_spec(raw);
    let nominal = PlanarTask::new(&model, &spec).map_err(|e| model_error("robot", e))?;
    let plant =
        PlanarTask::new(&plant_model, &spec).map_err(|e| model_error("robot.plant_urdf", e))?;
    let start = start_settings(raw);
    let anchored = anchored(raw, &start, &nominal, &plant)?;
    let s = &anchored;
    if nominal.active_joints() != &s.robot.active_joints {
        // The task orders its joints root first; the scenario's q0 is in the task's order.
        return Err(invalid(
            "robot.active_joints",
            format!("list them root first: {:?}", nominal.active_joints()),
        ));
    }
    let camera = scenario_camera(s)?;
    check_condition15(s, &camera)?;
    let controller = super::kinds::controller_factory(s, &nominal, &camera)?;
    let velocity = s.servo.form.is_cascade()
        && s.servo.resolved_image_velocity(s.sim.mode) == ImageVelocityChoice::Sensor;
    let mut warnings: Vec<String> = (model.warnings.iter())
        .map(|w| format!("robot.urdf: {w}"))
        .collect();
    if s.robot.plant_urdf.is_some() {
        // A URDF of its own: its warnings are not robot.urdf's.
        let plant = plant_model.warnings.iter();
        warnings.extend(plant.map(|w| format!("robot.plant_urdf: {w}")));
    }
    warnings.extend(inert_link_scales(s, &plant_model));
    warnings.extend(clamped_hold_step(s));
    warnings.extend(s.inert_keys());
    let plan = Plan {
        name: s.name.clone(),
        nominal,
        plant,
        plant_settings: plant_settings(s),
        camera,
        sensor: SensorPlan::resolve(s, velocity),
        controller,
        start,
        run: run_settings(s),
        law: law_checks(s),
        summary: summary_settings(s),
        output: output_settings(raw, &files)?,
        experiment: s.experiment.clone(),
        files,
        warnings,
        preflight: Vec::new(),
    };
    Ok((plan, anchored))
}

/// Condition (15) for the true camera, unless the form adapts nothing or the scenario allows
/// its failure (`servo.allow_condition15_failure`).
fn check_condition15(s: &Scenario, camera: &Camera) -> Result<(), ScenarioError> {
    let c15 = condition15_min_eig(&camera.kp(), &s.gamma());
    if (c15 <= 0.0 || c15.is_nan()) && s.servo.form.adapts() && !s.servo.allow_condition15_failure {
        return Err(invalid(
            "servo.gamma",
            format!("fails condition (15) K_p Gamma^T + Gamma K_p^T > 0 for this camera (smallest eigenvalue {c15:.3e}); set servo.allow_condition15_failure = true to run anyway"),
        ));
    }
    Ok(())
}

/// The scenario with its curve in absolute image coordinates (`reference.anchor = "start"`
/// resolved on the loaded models: see [`super::anchor`]).
fn anchored(
    s: &Scenario,
    start: &StartSettings,
    nominal: &PlanarTask,
    plant: &PlanarTask,
) -> Result<Scenario, ScenarioError> {
    if s.reference.anchor() != Anchor::Start {
        return Ok(s.clone());
    }
    let q0 = start_q(start, nominal)?;
    let y0 = plant
        .position(&mut plant.workspace(), &q0)
        .map_err(|e| invalid("robot.q0", e.to_string()))?;
    let y_c0 = scenario_camera(s)?.project(&y0);
    let mut out = s.clone();
    out.reference = anchored_reference(&s.reference, y_c0);
    Ok(out)
}

/// A `[reference]` anchored at the start, in absolute image coordinates given the first image
/// point `y_c0` (a section anchored in the image is returned as it is).
pub fn anchored_reference(section: &ReferenceSection, y_c0: Vector2<f64>) -> ReferenceSection {
    let mut out = section.clone();
    if let ReferenceSection::Ellipse {
        centre,
        radii,
        phase,
        anchor: anchor @ Anchor::Start,
        ..
    } = &mut out
    {
        let offset = Vector2::from(centre.unwrap_or([0.0; 2]));
        let on_curve = Vector2::new(radii[0] * phase.cos(), radii[1] * phase.sin());
        let resolved = y_c0 + offset - on_curve;
        *centre = Some([resolved.x, resolved.y]);
        *anchor = Anchor::Image;
    }
    out
}

/// The start configuration q_0: `robot.q0`, or `robot.start_point` solved by the nominal
/// model's inverse kinematics from `robot.ik_seed`.
fn start_q(start: &StartSettings, nominal: &PlanarTask) -> Result<Vector2<f64>, ScenarioError> {
    match (start.q0, start.start_point) {
        (Some(q), _) => Ok(q),
        (None, Some(p)) => nominal
            .inverse_kinematics(&p, &start.ik_seed)
            .map_err(|e| model_error("robot.start_point", e)),
        _ => Err(invalid("robot", "give q0 or start_point")),
    }
}

fn start_settings(s: &Scenario) -> StartSettings {
    let r = &s.robot;
    StartSettings {
        q0: r.q0.map(Vector2::from),
        start_point: r.start_point.map(Vector2::from),
        ik_seed: Vector2::from(r.ik_seed.unwrap_or([0.3, 1.2])),
        qd0: Vector2::from(r.qd0),
        initial: s.initial.clone(),
        key: if r.q0.is_some() {
            "robot.q0"
        } else {
            "robot.start_point"
        },
    }
}

fn plant_settings(s: &Scenario) -> PlantSettings {
    PlantSettings {
        torque_limits: s.robot.torque_limits,
        joints: JointTerms {
            viscous: Vector2::from(s.plant.viscous),
            coulomb: Vector2::from(s.plant.coulomb),
            coulomb_velocity: s.plant.coulomb_velocity,
            armature: Vector2::from(s.plant.armature),
            ..JointTerms::default()
        },
        end_stop: s.robot.position_limits == PositionLimits::EndStop,
        torque_driven: s.experiment.is_none() && !s.servo.form.kind().velocity_robot,
        key: if s.robot.plant_urdf.is_some() {
            "robot.plant_urdf"
        } else {
            "robot.urdf"
        },
    }
}

pub(crate) fn run_settings(s: &Scenario) -> RunSettings {
    let sim = &s.sim;
    let driver = match (s.experiment.is_some(), sim.mode.is_sampled()) {
        (true, _) => Driver::Experiment,
        (false, true) => Driver::Sampled,
        (false, false) => Driver::Continuous,
    };
    RunSettings {
        driver,
        duration: sim.duration,
        output_rate: sim.output_rate,
        integrator: sim.integrator,
        coordinates: sim.coordinates,
        rtol: sim.rtol,
        atol: sim.atol,
        max_step: sim.max_step,
        step: sim.step,
        rk4_step: sim.rk4_step(),
        hold_step: sim.hold_step(),
        control_period: sim.control_period,
        max_evaluations: sim.max_evaluations,
        divergence_limit: sim.divergence_limit,
        tracking_tolerance: sim.tracking_tolerance,
    }
}

fn law_checks(s: &Scenario) -> LawChecks {
    let explicit = matches!(
        s.robust.smoothing,
        SmoothingChoice::BoundaryLayer | SmoothingChoice::Tanh
    );
    LawChecks {
        explicit: explicit && s.servo.form.is_cascade(),
        smoothing: s.robust.smoothing.name(),
        k_d_max: s.robust.k_d[0].max(s.robust.k_d[1]),
        epsilon: s.robust.epsilon,
        remedy: super::drive::remedy(s.sim.mode.is_sampled()),
    }
}

fn summary_settings(s: &Scenario) -> SummarySettings {
    SummarySettings {
        epsilon: s.robust.epsilon,
        stop_at_limits: s.robot.position_limits == PositionLimits::Stop,
        curve_extent: s.reference.extent(),
        image_velocity: s.servo.resolved_image_velocity(s.sim.mode).name(),
        theta_unit: s.experiment.as_ref().map_or(1.0, |e| e.cartesian_unit),
    }
}

fn output_settings(s: &Scenario, files: &ModelFiles) -> Result<OutputSettings, ScenarioError> {
    Ok(OutputSettings {
        scenario_toml: scenario_text(s, files)?,
        pixels: s.camera.image_unit.as_deref() == Some("px"),
        cartesian_unit: s.experiment.as_ref().map(|e| e.cartesian_unit),
        allow_large_trajectory: s.sim.allow_large_trajectory,
    })
}

/// The text of scenario.toml for `scenario`, whose models came from `files` (see
/// [`write_scenario`]): made once, when the scenario is validated into its plan.
fn scenario_text(scenario: &Scenario, files: &ModelFiles) -> Result<String, ScenarioError> {
    let resolved = |origin: &str| {
        origin
            .strip_prefix("built-in:")
            .unwrap_or(origin)
            .to_string()
    };
    let mut s = scenario.clone();
    if !files.urdf.is_empty() {
        s.robot.urdf = resolved(&files.urdf);
    }
    if let Some(p) = &files.plant_urdf {
        s.robot.plant_urdf = Some(resolved(p));
    }
    toml::to_string(&s).map_err(|e| super::scenario::invalid("scenario", e.to_string()))
}

impl ClosedLoop {
    /// A start whose J is badly conditioned (the elbow nearly straight or folded) runs, but the
    /// summary says so: sigma_min / sigma_max below 0.05.
    fn warn_if_near_singular(
        &mut self,
        plan: &Plan,
        q0: &Vector2<f64>,
    ) -> Result<(), ScenarioError> {
        let task = self.nominal_task();
        let mut ws = task.workspace();
        ws.dynamics_terms = false;
        let joints = plan.nominal.active_joints();
        match task.evaluate_kinematics(&mut ws, q0, &Vector2::zeros()) {
            // A singular start (below robot.singularity_threshold) is refused before the run,
            // which would end "singular" at t = 0 with no row.
            Err(e @ crate::task::TaskError::Singular { .. }) => Err(invalid(
                plan.start.key,
                format!(
                    "the start q = [{}, {}] is a singular configuration: {e}; start away from it or lower robot.singularity_threshold",
                    q0.x, q0.y
                ),
            )),
            Err(_) => Ok(()),
            Ok(st) => {
                let ratio = st.sigma_min / st.sigma_max;
                if ratio < 0.05 {
                    self.warnings.push(format!(
                    "robot: the start q = [{:.4}, {:.4}] is near a singularity (sigma_min / sigma_max of J = {ratio:.2e}; {} and {} nearly aligned): expect large commands",
                    q0.x, q0.y, joints[0], joints[1]
                ));
                }
                Ok(())
            }
        }
    }

    /// The plan's pre-flight warnings ([`super::preflight`], made when it was validated) after
    /// the start's own ([`ClosedLoop::initial_state`]), on the URDF plant they were made on.
    pub fn preflight(&mut self, plan: &Plan) {
        if self.plant.urdf().is_some() {
            self.warnings.extend(plan.preflight.iter().cloned());
        }
    }

    /// The start configuration: `robot.q0`, or the nominal model's inverse kinematics of
    /// `robot.start_point`, checked against the plant's joint limits.
    pub fn start_configuration(&self, plan: &Plan) -> Result<Vector2<f64>, ScenarioError> {
        let q0 = start_q(&plan.start, &plan.nominal)?;
        let Some(plant) = self.plant.urdf() else {
            return Ok(q0);
        };
        let joints = plan.nominal.active_joints();
        for i in 0..2 {
            let lim = plant.task.model().joints[i].limits;
            if q0[i] < lim.lower || q0[i] > lim.upper {
                return Err(invalid(
                    "robot.q0",
                    format!(
                        "{} = {} is outside the joint's limits [{}, {}]",
                        joints[i], q0[i], lim.lower, lim.upper
                    ),
                ));
            }
        }
        Ok(q0)
    }

    /// Refuses a torque-driven plant whose inertia M of the active joints is singular at the
    /// start (a massless body, say): its forward dynamics are undefined, and the run would only
    /// end "diverged" on its first step. The velocity-controlled plants (`servo.form =
    /// "kinematic"`, the experiment with its rotor inertia) are not concerned.
    fn check_plant_inertia(&mut self, plan: &Plan, q0: &Vector2<f64>) -> Result<(), ScenarioError> {
        let settings = &plan.plant_settings;
        if !settings.torque_driven {
            return Ok(());
        }
        // A start the task cannot evaluate (singular) is refused by the checks that follow.
        let Some(Ok((lo, hi))) = self.plant.urdf_mut().map(|p| p.joint_inertia_eigs(q0)) else {
            return Ok(());
        };
        if lo > 1e-12 * hi && lo > 0.0 {
            if let Some(p) = self.plant.urdf_mut() {
                // The friction's RK4 step bound, on half the start's smallest inertia.
                p.joints.inertia_floor = 0.5 * (lo + p.joints.armature.min());
            }
            return Ok(());
        }
        let joints = plan.nominal.active_joints();
        Err(invalid(
            settings.key,
            format!(
                "the plant's inertia matrix of {} and {} is singular at the start (eigenvalues {lo:.3e}, {hi:.3e}): a body they move has no mass or inertia (see the URDF's warnings), so the torques cannot move it",
                joints[0], joints[1]
            ),
        ))
    }

    /// The initial state of design.md: the controller reset on the first reading (y*_c(0) =
    /// r(0); filters at the steady state of their inputs; y_m(0) = y(0); theta-hat(0)), with
    /// the plan's `[initial]` overrides.
    pub fn initial_state(&mut self, plan: &Plan) -> Result<Vec<f64>, ScenarioError> {
        let q0 = self.start_configuration(plan)?;
        self.warn_if_near_singular(plan, &q0)?;
        self.check_plant_inertia(plan, &q0)?;
        let plant = self.plant.urdf_mut();
        if let Some(p) = plant.filter(|_| plan.plant_settings.end_stop) {
            p.end_stop = Some(EndStop::new(p));
        }
        let qd0 = plan.start.qd0;
        let velocity_limit = self
            .plant
            .urdf()
            .map_or(Vector2::repeat(f64::INFINITY), |p| p.velocity_limit);
        self.sensor.observe(&q0);
        let joints = plan.nominal.active_joints();
        for i in 0..2 {
            let l = velocity_limit[i];
            if qd0[i].abs() > l {
                return Err(invalid(
                    "robot.qd0",
                    format!(
                        "{} = {} is above the joint's velocity limit {l}",
                        joints[i], qd0[i]
                    ),
                ));
            }
        }
        let mut x = vec![0.0; self.dim()];
        LoopState { q: q0, qd: qd0 }.write_to(&mut x);
        x[CONTROLLER..].copy_from_slice(self.controller.state());
        let m = self
            .live_measure(0.0, &x)
            .map_err(|e| model_error("robot.q0", e))?;
        let ctrl = &mut self.controller;
        ctrl.reset(&m).map_err(|e| model_error("robot.q0", e))?;
        x[CONTROLLER..].copy_from_slice(ctrl.state());
        initial_overrides(&plan.start.initial, &mut x[CONTROLLER..])?;
        self.controller
            .set_state(&x[CONTROLLER..])
            .map_err(|e| model_error("initial", e))?;
        self.check_first_command(&x)?;
        Ok(x)
    }

    /// Refuses a start whose first command is not finite although every input is: finite
    /// `[robust.rho]` bounds or gains, a theta-hat(0) or a start image point whose rho of
    /// (32), force or torque overflow double precision. The run would only end "diverged" at t = 0. (An evaluation that fails for
    /// another reason, a singular start say, is left to the checks that name it.)
    fn check_first_command(&mut self, x0: &[f64]) -> Result<(), ScenarioError> {
        let Ok(sig) = self.signals(0.0, x0) else {
            return Ok(());
        };
        if !sig.rho.is_finite() {
            return Err(invalid(
                "robust.rho",
                format!(
                    "rho of (32) at t = 0 is not finite ({}): a number it is formed from \
                     overflows double precision (the [robust.rho] bounds and gains, \
                     servo.theta0, the start's image point camera.yc0)",
                    sig.rho
                ),
            ));
        }
        let finite = |v: &Vector2<f64>| v.iter().all(|x| x.is_finite());
        if !(finite(&sig.force) && finite(&sig.tau) && finite(&sig.v)) {
            return Err(invalid(
                "robust",
                format!(
                    "the command at t = 0 is not finite (F = [{}, {}], tau = [{}, {}]) with rho = \
                     {:e}: a gain or estimate (robust, servo.theta0) overflows double precision",
                    sig.force[0], sig.force[1], sig.tau[0], sig.tau[1], sig.rho
                ),
            ));
        }
        Ok(())
    }

    /// States nothing depends on and that never change in this loop (for the integrator's
    /// Jacobian): the controller's unused states, as it declares them
    /// ([`crate::control::Controller::unused_states`]).
    pub fn frozen_states(&self) -> Vec<bool> {
        let mut frozen = vec![false; CONTROLLER];
        frozen.extend(self.controller.unused_states());
        frozen
    }
}

/// The `[initial]` overrides of the controller's state `c` (its I&I core's y*_c,
/// y_cf, y*_cf and y_m, the first [`VisualState::DIM`] numbers).
pub(crate) fn initial_overrides(i: &InitialSection, c: &mut [f64]) -> Result<(), ScenarioError> {
    let any = i.ystar_c.is_some() || i.y_cf.is_some() || i.ystar_cf.is_some() || i.y_m.is_some();
    if !any {
        return Ok(());
    }
    if c.len() < VisualState::DIM {
        return Err(invalid(
            "initial",
            "the controller has no I&I state to set (y*_c, y_cf, y*_cf, y_m)",
        ));
    }
    let mut v = VisualState::from_slice(c);
    if let Some(x) = i.ystar_c {
        v.ystar_c = Vector2::from(x);
    }
    if let Some(x) = i.y_cf {
        v.ii.y_cf = Vector2::from(x);
    }
    if let Some(x) = i.ystar_cf {
        v.ii.ystar_cf = Vector2::from(x);
    }
    if let Some(x) = i.y_m {
        v.y_m = Vector2::from(x);
    }
    c[..VisualState::DIM].copy_from_slice(&v.to_array());
    Ok(())
}
