//! The simulator's path for three or more active joints (issue 37): a
//! [`RedundantScenario`] resolved into a [`RedundantPlan`], run by
//! [`super::drive::simulate_redundant`] (also `iivs::sim::simulate_redundant`). The two-joint
//! simulator (plant models, sensor stages, the Section VI driver, the `Controller` objects) is
//! not used: this path is the library's [`RedundantTask`] plant and [`RedundantCascade`]
//! controller, integrated together (the continuous mode) or the controller's sampled form at
//! `sim.control_period` with the plant integrated between ticks (`sim.mode = "sampled"`), as
//! `examples/robot_loop.rs` (`run_redundant`) does by hand.
//!
//! # What runs
//!
//! - The plant: the scenario's plant URDF (`robot.plant_urdf`, default `robot.urdf`) with
//!   `robot.plant_mass_scale` and `robot.plant_link_scale` applied as the two-joint path does,
//!   reduced to the k active joints ([`RedundantTask`], locked joints at `robot.locked` or 0),
//!   its rigid-body dynamics by ABA. With `robot.torque_limits` the torques are clipped at the
//!   URDF effort limits before they reach it (the `tau<i>` columns are the torques applied).
//! - The camera: `[camera]` (K_p by (71), a matrix or a pinhole), seeing the plant's link at
//!   every instant (no frame rate, latency or noise: `[sensor]` is refused).
//! - The controller: [`RedundantCascade`] on the nominal URDF's task: the I&I servo of
//!   `[servo]`, the sliding-mode law of `[robust]` (`k_d`, `epsilon`, `smoothing`, `nominal`,
//!   `lambda`), rho by [`crate::control::RedundantRho`] with the `fraction` and `k_r` of
//!   `robust.rho`, its nominal magnitudes from the model at each state (`form = "per_body"`),
//!   from given norm bounds (`"norm_bounds"`, with `m_min`) or from bounds derived over the
//!   active joints' range (`"derived"`, `grid^k` points); "paper70" (written with det J of
//!   the 2 x 2 model) is refused. The posture law of `[posture]` acts in the null space.
//! - `servo.form = "kinematic"`: [`RedundantKinematic`] instead, `qd = J^+_d v + (I - J^+ J)
//!   qd_0` with the damping `posture.pinv_damping` (default 0.01 m/rad) and the posture law at
//!   zero velocity as the null-space motion (its gains read as 1/s), on an ideal
//!   velocity-controlled arm: the plant's joints follow the command exactly (the state is
//!   `[q, x]`; no torques, so `[robust]` and `robot.torque_limits` have no effect, as in the
//!   two-joint kinematic form).
//! - The start: `robot.q0` (k angles) or `robot.start_point` solved by the nominal model's
//!   inverse kinematics nearest `robot.ik_seed` ([`RedundantTask::inverse_kinematics`]), and
//!   `robot.qd0` (default 0); the controller's state as in the two-joint path: y*_c(0) = r(0),
//!   the filters at their inputs' steady state, y_m(0) = y(q0) of the nominal model (what the
//!   controller can compute), theta-hat(0) = `servo.theta0`, each overridden by `[initial]`.
//!   `reference.anchor = "start"` anchors the curve at the plant's first image point.
//! - The integration: `sim.integrator` through [`crate::ode::Method`] over the state
//!   `[q, qd, x]` (`2 k + 16` numbers) in joint coordinates (the two-joint path's sliding
//!   coordinates are not offered: `sim.coordinates = "sliding"` is refused), with `sim.rtol`,
//!   `sim.atol`, `sim.max_step` (`sim.step` for "rk4"), rows at `sim.output_rate`.
//! - The ends, as in the two-joint path: "singular" when the nominal `J`'s smallest singular
//!   value falls below `robot.singularity_threshold`, "joint_limit" when a joint leaves its
//!   URDF range (`robot.position_limits = "stop"`; "ignore" only counts the rows),
//!   "diverged" beyond `sim.divergence_limit` (default 1000 times the larger of the curve's
//!   extent and |e_c(0)|), "stalled" after `sim.max_evaluations`, "interrupted" on Ctrl-C.
//!
//! Design choices (where the issue leaves them open): the k-joint columns extend the
//! two-joint names (`q1` ... `qk`, `qd1` ... `qdk`, `tau1` ... `tauk`, so that a reader of
//! `q1` works on both); `sigma_min_j` takes the place of `det_j` (J is 2 x k); the summary
//! keeps the two-joint figures' names where they mean the same and adds the k-joint ones;
//! `iivs simulate` draws Figs. 1-2 with every joint and joints.png
//! (`sim::figures::write_redundant_figures`).

use nalgebra::{DVector, Vector2};

use super::build::{anchored_reference, check_link, read_models, run_settings, scenario_camera};
use super::closed_loop::ModelFiles;
use super::kinds::{nominal_law, servo_options, smoothing, DesiredRecipe};
use super::plan::RunSettings;
use super::scenario::{
    invalid, model_error, too_many, Anchor, InitialSection, Mode, PositionLimits,
    RedundantScenario, RhoSection, Scenario, ScenarioError, SensorPlan, MAX_GRID_POINTS,
};
use crate::control::{
    condition15_min_eig, Form, FrameOptions, IiOptions, IiServo, PostureLaw, RedundantBounds,
    RedundantCascade, RedundantKinematic, RedundantOptions, RhoTerms, RobustLaw,
};
use crate::task::{
    derive_redundant_bounds, sample_count, BoundsSampling, DerivedBoundsOptions, RedundantTask,
    RedundantTaskSpec,
};
use crate::vision::Camera;
use crate::Model;

/// `posture.pinv_damping`'s default: the kinematic law's damping d of the pseudo-inverse
/// (m/rad), as tests/redundant_kinematic.rs runs it.
pub const DEFAULT_PINV_DAMPING: f64 = 0.01;

/// The law of a k-joint run.
#[derive(Clone, Copy, Debug)]
pub enum RedundantLaw {
    /// `servo.form = "cascade"`: [`RedundantCascade`] on a torque-driven plant.
    Cascade(RedundantOptions),
    /// `servo.form = "kinematic"`: [`RedundantKinematic`] on an ideal velocity-controlled arm
    /// (qd = the command), `damping` the pseudo-inverse's d.
    Kinematic { servo: IiOptions, damping: f64 },
}

impl RedundantLaw {
    /// The I&I servo's options.
    pub fn servo(&self) -> IiOptions {
        match self {
            RedundantLaw::Cascade(o) => o.servo,
            RedundantLaw::Kinematic { servo, .. } => *servo,
        }
    }
}

/// A fresh controller of a k-joint run.
#[derive(Debug)]
pub enum RedundantController {
    Cascade(Box<RedundantCascade>),
    Kinematic(Box<RedundantKinematic>),
}

/// A validated k-joint scenario, resolved: everything a run needs (see the module docs).
#[derive(Debug)]
pub struct RedundantPlan {
    pub name: String,
    /// `sim.mode = "sampled"`: the cascade's sampled form at `run.control_period`, frames
    /// from `sensor` (every `sim.camera_period`, default every tick).
    pub sampled: bool,
    /// The sampled form's frame handling (`servo.latency_compensation`, `servo.frame_gate`,
    /// `servo.max_frame_age`: [`crate::control::RedundantCascade::set_frame_options`]).
    pub frames: FrameOptions,
    /// The sampled mode's camera: its frame clock (`sim.camera_period` or `sensor.frame_rate`)
    /// and the stages of `[sensor]` and `[faults]`, as a two-joint sampled run's.
    pub sensor: SensorPlan,
    /// The controller's task (the nominal URDF).
    pub nominal: RedundantTask,
    /// The plant's task (the plant URDF, mass scales applied).
    pub plant: RedundantTask,
    pub camera: Camera,
    /// The desired trajectory (66) of `[reference]`, anchored.
    pub desired: DesiredRecipe,
    /// The desired curve's extent in the image (for the default divergence limit and
    /// tracking tolerance).
    pub curve_extent: f64,
    /// The law: the cascade's options, or the kinematic law's servo and damping.
    pub law: RedundantLaw,
    pub posture: PostureLaw,
    pub q0: DVector<f64>,
    pub qd0: DVector<f64>,
    pub initial: InitialSection,
    /// The URDF effort limits (infinite without `robot.torque_limits`).
    pub torque_limit: DVector<f64>,
    /// The URDF position limits of the active joints.
    pub limits: Vec<(f64, f64)>,
    /// `robot.position_limits = "stop"`.
    pub stop_at_limits: bool,
    pub run: RunSettings,
    /// `sim.allow_large_trajectory`.
    pub allow_large_trajectory: bool,
    /// theta^* of the true camera (the summary's `theta_star`), `n_params` entries.
    pub theta_star: Vec<f64>,
    pub n_params: usize,
    pub files: ModelFiles,
    pub warnings: Vec<String>,
    /// scenario.toml's text: the scenario as it ran, the URDFs as read.
    pub scenario_toml: String,
}

impl RedundantPlan {
    /// Resolves a validated k-joint scenario; errors name the key.
    pub fn new(r: &RedundantScenario) -> Result<RedundantPlan, ScenarioError> {
        let s = &r.common;
        let (model, plant_model, files) = read_models(s)?;
        check_names(r, &model)?;
        let spec = task_spec(r);
        let nominal = RedundantTask::new(&model, &spec).map_err(|e| model_error("robot", e))?;
        let plant = RedundantTask::new(&plant_model, &spec)
            .map_err(|e| model_error("robot.plant_urdf", e))?;
        if nominal.active_joints() != r.active_joints.as_slice() {
            return Err(invalid(
                "robot.active_joints",
                format!("list them root first: {:?}", nominal.active_joints()),
            ));
        }
        let k = r.k();
        let limits: Vec<(f64, f64)> = (0..k).map(|i| nominal.limits(i)).collect();
        let q0 = start_angles(r, &nominal)?;
        check_start(r, &limits, &q0)?;
        let camera = scenario_camera(s)?;
        check_condition15(s, &camera)?;
        let section = anchored_section(s, &plant, &camera, &q0)?;
        let desired = DesiredRecipe::new(&section)?;
        let law = law_of(r, &nominal)?;
        if s.sim.mode == Mode::Sampled {
            check_camera_period(s.sim.camera_period, s.sim.control_period)?;
            check_implicit_law(s, &law, &nominal, &plant, &q0)?;
        }
        let posture = posture_law(r, &limits, &q0)?;
        let n_params = if s.servo.bias_columns { 6 } else { 4 };
        let theta_star = theta_star(law.servo(), &camera, n_params)?;
        let torque_limit = torque_limits(s, &nominal);
        let mut warnings = warnings(s, &model, &plant_model);
        let arm = super::redundant_preflight::KArm {
            plant: &plant,
            camera: &camera,
            effort: (!s.servo.form.is_kinematic()).then_some(&torque_limit),
            joints: nominal.active_joints(),
        };
        warnings.extend(super::redundant_preflight::check(s, &section, &arm, &q0)?);
        let plan = RedundantPlan {
            name: s.name.clone(),
            sampled: s.sim.mode == Mode::Sampled,
            frames: s.frame_options(),
            sensor: SensorPlan::resolve(s, false),
            nominal,
            plant,
            camera,
            desired,
            curve_extent: section.extent(),
            law,
            posture,
            q0,
            qd0: DVector::from_column_slice(&r.qd0),
            initial: s.initial.clone(),
            torque_limit,
            limits,
            stop_at_limits: s.robot.position_limits == PositionLimits::Stop,
            run: run_settings(s),
            allow_large_trajectory: s.sim.allow_large_trajectory,
            theta_star,
            n_params,
            scenario_toml: scenario_toml(r, &files)?,
            files,
            warnings,
        };
        // The controller is built once here, so that what it refuses is refused before a run.
        plan.controller()?;
        Ok(plan)
    }

    /// The number of active joints.
    pub fn k(&self) -> usize {
        self.nominal.k()
    }

    /// A fresh controller.
    pub fn controller(&self) -> Result<RedundantController, ScenarioError> {
        let (task, posture) = (self.nominal.clone(), self.posture.clone());
        let desired = self.desired.build()?;
        match self.law {
            RedundantLaw::Cascade(o) => {
                RedundantCascade::new(task, desired, o, posture).and_then(|mut c| {
                    c.set_frame_options(self.frames)?;
                    // The sampled form's clip and anti-windup (the driver clips at them too).
                    c.set_torque_limits(&self.torque_limit)?;
                    Ok(RedundantController::Cascade(Box::new(c)))
                })
            }
            RedundantLaw::Kinematic { servo, damping } => {
                RedundantKinematic::new(task, desired, servo, damping, posture)
                    .map(|l| RedundantController::Kinematic(Box::new(l)))
            }
        }
        .map_err(|e| model_error("servo", e))
    }

    /// Whether the law is the kinematic one (an ideal velocity-controlled arm).
    pub fn is_kinematic(&self) -> bool {
        matches!(self.law, RedundantLaw::Kinematic { .. })
    }
}

/// The task of the k joints (the planarity tolerances and the singularity threshold of
/// `[robot]`).
/// `[reference]` anchored: at the plant's first image point with `reference.anchor = "start"`.
fn anchored_section(
    s: &Scenario,
    plant: &RedundantTask,
    camera: &Camera,
    q0: &DVector<f64>,
) -> Result<super::scenario::ReferenceSection, ScenarioError> {
    Ok(match s.reference.anchor() {
        Anchor::Start => {
            let y0 = (plant.position(&mut plant.workspace(), q0))
                .map_err(|e| invalid("robot.q0", e.to_string()))?;
            anchored_reference(&s.reference, camera.project(&y0))
        }
        Anchor::Image => s.reference.clone(),
    })
}

/// The law of `servo.form`: the cascade's options, or the kinematic law's.
fn law_of(r: &RedundantScenario, nominal: &RedundantTask) -> Result<RedundantLaw, ScenarioError> {
    let s = &r.common;
    Ok(if s.servo.form.is_kinematic() {
        let damping = r.posture.pinv_damping.unwrap_or(DEFAULT_PINV_DAMPING);
        RedundantLaw::Kinematic {
            servo: servo_options(s, Form::Kinematic),
            damping,
        }
    } else {
        RedundantLaw::Cascade(options(s, nominal)?)
    })
}

/// The URDF effort limits of the active joints with `robot.torque_limits`, else infinite.
fn torque_limits(s: &Scenario, nominal: &RedundantTask) -> DVector<f64> {
    let effort = |i: usize| nominal.model().joints[i].limits.effort;
    DVector::from_fn(nominal.k(), |i, _| {
        if s.robot.torque_limits {
            effort(i)
        } else {
            f64::INFINITY
        }
    })
}

/// The controller's k-joint task of a scenario (`robot.urdf`, its locks and plane), as the
/// run builds it: what `iivs bounds` derives the bounds of.
pub fn redundant_nominal_task(r: &RedundantScenario) -> Result<RedundantTask, ScenarioError> {
    let (model, _, _) = read_models(&r.common)?;
    check_names(r, &model)?;
    RedundantTask::new(&model, &task_spec(r)).map_err(|e| model_error("robot", e))
}

/// The plant's k-joint task of a scenario (the plant URDF, or the URDF, as read) and its URDF
/// source, for drawing the arm (`iivs animate`): as [`super::build::plant_task`] for two
/// joints.
pub fn redundant_plant_task(
    r: &RedundantScenario,
) -> Result<(RedundantTask, super::scenario::UrdfSource), ScenarioError> {
    let s = &r.common;
    let (key, path) = match &s.robot.plant_urdf {
        Some(p) => ("robot.plant_urdf", p),
        None => ("robot.urdf", &s.robot.urdf),
    };
    let src = s.read_urdf(key, path)?;
    let model = Model::from_urdf_str(&src.text)
        .map_err(|e| model_error(key, format!("{}: {e}", src.origin)))?;
    check_names(r, &model)?;
    let task = RedundantTask::new(&model, &task_spec(r)).map_err(|e| model_error("robot", e))?;
    Ok((task, src))
}

fn task_spec(r: &RedundantScenario) -> RedundantTaskSpec {
    let s = &r.common;
    let names: Vec<&str> = r.active_joints.iter().map(String::as_str).collect();
    let mut spec = RedundantTaskSpec::new(&s.robot.link, &names);
    for (j, q) in &s.robot.locked {
        spec = spec.lock(j, *q);
    }
    spec.singularity_threshold = s.robot.singularity_threshold;
    if let Some(a) = s.robot.planar_angle_tolerance {
        spec.tolerances.angle = a;
    }
    if let Some(d) = s.robot.planar_distance_tolerance {
        spec.tolerances.distance = d;
    }
    spec
}

/// The link, the active and the locked joints are the URDF's (a refusal lists its names).
fn check_names(r: &RedundantScenario, model: &Model) -> Result<(), ScenarioError> {
    let s = &r.common;
    check_link(&s.robot.link, model)?;
    for name in &r.active_joints {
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
    for name in s.robot.locked.keys() {
        if model.joint_id(name).is_none() {
            return Err(invalid(
                &format!("robot.locked.{name}"),
                "no such joint in the URDF",
            ));
        }
    }
    Ok(())
}

/// The start angles: `robot.q0`, or `robot.start_point` solved by the nominal model's inverse
/// kinematics (what the controller knows of the arm, as in the two-joint path) from
/// `robot.ik_seed`, by default `posture.rest` or else the middle of each joint's limits (0 for
/// a joint without them).
fn start_angles(
    r: &RedundantScenario,
    nominal: &RedundantTask,
) -> Result<DVector<f64>, ScenarioError> {
    if let Some(q0) = &r.q0 {
        return Ok(DVector::from_column_slice(q0));
    }
    let point = r.common.robot.start_point.ok_or_else(|| {
        invalid(
            "robot.q0",
            "a start is needed: robot.q0 or robot.start_point",
        )
    })?;
    let seed = match (&r.ik_seed, &r.posture.rest) {
        (Some(seed), _) | (None, Some(seed)) => DVector::from_column_slice(seed),
        (None, None) => DVector::from_fn(r.k(), |i, _| {
            let (lo, hi) = nominal.limits(i);
            match (lo.is_finite(), hi.is_finite()) {
                (true, true) => 0.5 * (lo + hi),
                _ => 0.0f64.max(lo).min(hi),
            }
        }),
    };
    nominal
        .inverse_kinematics(&Vector2::from(point), &seed)
        .map_err(|e| invalid("robot.start_point", e.to_string()))
}

/// `robot.q0` inside the URDF limits when the run stops at them (it would end at t = 0).
fn check_start(
    r: &RedundantScenario,
    limits: &[(f64, f64)],
    q0: &DVector<f64>,
) -> Result<(), ScenarioError> {
    if r.common.robot.position_limits != PositionLimits::Stop {
        return Ok(());
    }
    for (i, &(lo, hi)) in limits.iter().enumerate() {
        if !(lo <= q0[i] && q0[i] <= hi) {
            return Err(invalid(
                "robot.q0",
                format!(
                    "joint {} ('{}') starts at {} rad, outside its limits [{lo}, {hi}] (robot.position_limits = \"stop\" would end the run at t = 0)",
                    i + 1,
                    r.active_joints[i],
                    q0[i]
                ),
            ));
        }
    }
    Ok(())
}

/// Condition (15) for the true camera, unless `servo.allow_condition15_failure`.
fn check_condition15(s: &Scenario, camera: &Camera) -> Result<(), ScenarioError> {
    let c15 = condition15_min_eig(&camera.kp(), &s.gamma());
    if (c15 <= 0.0 || c15.is_nan()) && !s.servo.allow_condition15_failure {
        return Err(invalid(
            "servo.gamma",
            format!("fails condition (15) K_p Gamma^T + Gamma K_p^T > 0 for this camera (smallest eigenvalue {c15:.3e}); set servo.allow_condition15_failure = true to run anyway"),
        ));
    }
    Ok(())
}

/// The redundant cascade's options from `[servo]` and `[robust]`: rho is `RedundantRho` with
/// the form's fraction and k_r, its nominal magnitudes from the model at each state
/// ("per_body"), from given norm bounds ("norm_bounds", `m_min` required) or from bounds
/// derived over the joints' range ("derived", a grid of `robust.rho.grid` points per joint).
fn options(s: &Scenario, nominal: &RedundantTask) -> Result<RedundantOptions, ScenarioError> {
    let law = RobustLaw::new(
        Vector2::from(s.robust.k_d),
        s.robust.epsilon,
        smoothing(s.robust.smoothing),
    )
    .and_then(|l| l.with_implicit_alpha(s.robust.implicit_alpha))
    .map_err(|e| model_error("robust", e))?;
    let (fraction, k_r, terms) = rho_terms(&s.robust.rho, nominal)?;
    if !(0.0..1.0).contains(&fraction) {
        return Err(invalid(
            "robust.rho.fraction",
            format!("must lie in [0, 1) for k joints (the plant's links within that fraction of the model's), got {fraction}"),
        ));
    }
    let lambda = s.robust.lambda;
    Ok(RedundantOptions {
        servo: servo_options(s, Form::Cascade { lambda }),
        law,
        nominal: nominal_law(s.robust.nominal),
        fraction,
        k_r,
        terms,
        period: (s.sim.mode == Mode::Sampled).then_some(s.sim.control_period),
    })
}

/// `[robust.rho]`'s fraction, k_r and the source of RedundantRho's nominal magnitudes.
fn rho_terms(
    rho: &RhoSection,
    nominal: &RedundantTask,
) -> Result<(f64, f64, RhoTerms), ScenarioError> {
    Ok(match *rho {
        RhoSection::PerBody { fraction, k_r, .. } => (fraction, k_r, RhoTerms::Runtime),
        RhoSection::NormBounds {
            m_max,
            m_min,
            c_max,
            g_max,
            fraction,
            k_r,
            ..
        } => {
            let m_min = m_min.ok_or_else(|| {
                invalid(
                    "robust.rho.m_min",
                    "is needed for k joints: |M^-1| <= 1 / m_min bounds the dynamically consistent inverse Jbar",
                )
            })?;
            let bounds = RedundantBounds::given(m_max, m_min, c_max, g_max)
                .map_err(|e| model_error("robust.rho", e))?;
            (fraction, k_r, RhoTerms::Bounds(bounds))
        }
        RhoSection::Derived {
            fraction,
            k_r,
            margin,
            grid,
            ..
        } => {
            let sampling = BoundsSampling::Grid { per_joint: grid };
            let points = sample_count(sampling, nominal.k()) as f64;
            if let Some(why) = too_many("grid points", points, MAX_GRID_POINTS) {
                return Err(invalid(
                    "robust.rho.grid",
                    format!("{grid} per joint over {} joints: {why}", nominal.k()),
                ));
            }
            let options = DerivedBoundsOptions {
                sampling,
                margin,
                range: None,
            };
            let derived = derive_redundant_bounds(nominal, &options)
                .map_err(|e| model_error("robust.rho", e))?;
            (
                fraction,
                k_r,
                RhoTerms::Bounds(RedundantBounds::derived(&derived)),
            )
        }
        RhoSection::Paper70 { .. } => {
            return Err(invalid(
                "robust.rho.form",
                "\"paper70\" is a two-joint form",
            ))
        }
    })
}

/// The posture law of `[posture]`, its limit springs at the URDF limits, its rest posture by
/// default the start `q0`.
fn posture_law(
    r: &RedundantScenario,
    limits: &[(f64, f64)],
    q0: &DVector<f64>,
) -> Result<PostureLaw, ScenarioError> {
    let p = &r.posture;
    let rest = p
        .rest
        .as_deref()
        .map_or(q0.clone(), DVector::from_column_slice);
    PostureLaw::new(rest, p.stiffness, p.damping)
        .and_then(|l| l.with_limits(limits.to_vec(), p.limit_margin, p.limit_gain))
        .map_err(|e| model_error("posture", e))
}

/// theta^* of the true camera, its first `n` entries.
fn theta_star(o: IiOptions, camera: &Camera, n: usize) -> Result<Vec<f64>, ScenarioError> {
    let servo = IiServo::new(o).map_err(|e| model_error("servo", e))?;
    let star = servo
        .ideal_parameters(&camera.kp(), &camera.yc0())
        .map_err(|e| model_error("camera", e))?;
    Ok(star.iter().take(n).copied().collect())
}

/// The URDFs' warnings, and what a key given has no effect on here.
fn warnings(s: &Scenario, model: &Model, plant: &Model) -> Vec<String> {
    let mut w: Vec<String> = (model.warnings.iter())
        .map(|w| format!("robot.urdf: {w}"))
        .collect();
    if s.robot.plant_urdf.is_some() {
        w.extend(
            plant
                .warnings
                .iter()
                .map(|x| format!("robot.plant_urdf: {x}")),
        );
    }
    w.extend(s.inert_keys());
    w
}

/// scenario.toml: the scenario as it ran, `robot.urdf` and `robot.plant_urdf` replaced by the
/// files read (absolute paths, or the bare name of a built-in URDF).
fn scenario_toml(r: &RedundantScenario, files: &ModelFiles) -> Result<String, ScenarioError> {
    let mut value: toml::Value =
        toml::from_str(&r.text).map_err(|e| invalid("scenario", e.to_string()))?;
    let bare = |p: &str| p.strip_prefix("built-in:").unwrap_or(p).to_string();
    if let Some(robot) = value.get_mut("robot").and_then(toml::Value::as_table_mut) {
        robot.insert("urdf".into(), bare(&files.urdf).into());
        if let Some(p) = &files.plant_urdf {
            robot.insert("plant_urdf".into(), bare(p).into());
        }
    }
    toml::to_string(&value).map_err(|e| invalid("scenario", e.to_string()))
}

/// The sampled mode's `sim.camera_period` is a whole number of `sim.control_period`s; checked
/// when the plan is resolved.
fn check_camera_period(camera: Option<f64>, control: f64) -> Result<(), ScenarioError> {
    let Some(camera) = camera else {
        return Ok(());
    };
    let ratio = camera / control;
    let n = ratio.round();
    if !(n >= 1.0 && (ratio - n).abs() <= 1e-9 * n) {
        return Err(invalid(
            "sim.camera_period",
            format!("{camera} s must be a whole number of sim.control_period ({control} s)"),
        ));
    }
    Ok(())
}

/// The sampled implicit law on Lambda-hat is stable only for
/// `alpha lambda_max(Lambda^-1 Lambda-hat) < 2` (`control::null_space`): refused when the
/// scenario's uncertainty allows more (links within `1 +- robust.rho.fraction` of the model's:
/// the ratio is at most `1 / (1 - f)`), or when the simulated plant has more at the start.
fn check_implicit_law(
    s: &Scenario,
    law: &RedundantLaw,
    nominal: &RedundantTask,
    plant: &RedundantTask,
    q0: &DVector<f64>,
) -> Result<(), ScenarioError> {
    let RedundantLaw::Cascade(o) = law else {
        return Ok(());
    };
    if o.law.smoothing() != crate::control::Smoothing::Implicit {
        return Ok(());
    }
    let alpha = o.law.implicit_alpha();
    let refuse = |key: &str, r: f64, from: String| {
        Err(invalid(
            key,
            format!(
                "the sampled implicit law is stable only for alpha lambda_max(Lambda^-1 \
                 Lambda-hat) < 2, and {from} gives lambda_max up to {r:.4}: alpha = {alpha} \
                 gives {:.4}; set robust.implicit_alpha below {:.4}",
                alpha * r,
                2.0 / r
            ),
        ))
    };
    if let Some(r) = crate::task::inertia_ratio_bound(o.fraction, None) {
        if alpha * r >= 2.0 {
            let from = format!("robust.rho.fraction = {}", o.fraction);
            return refuse("robust.implicit_alpha", r, from);
        }
    }
    let zero = DVector::zeros(q0.len());
    let at = |task: &RedundantTask| {
        task.evaluate(&mut task.workspace(), q0, &zero)
            .map(|st| st.lambda)
            .map_err(|e| invalid("robot.q0", e.to_string()))
    };
    let ratio = crate::task::inertia_ratio(&at(plant)?, &at(nominal)?);
    match ratio {
        Some(r) if alpha * r >= 2.0 => {
            let from = format!(
                "the simulated plant at the start (robot.plant_mass_scale = {})",
                s.robot.plant_mass_scale
            );
            refuse("robot.plant_mass_scale", r, from)
        }
        _ => Ok(()),
    }
}
