//! The one place that turns a validated [`Scenario`] into runtime objects: the nominal and
//! plant models, the camera sensor, the desired trajectory, rho, the controller object, the
//! assembled [`ClosedLoop`] and its initial state. `iivs simulate`, `iivs check` and
//! `iivs bounds` all go through it.

use nalgebra::{Matrix2, Vector2};

use super::closed_loop::{
    CachedReference, CameraSensor, ClosedLoop, EndStop, LoopState, ModelFiles, Reference,
    UrdfPlant, CONTROLLER,
};
use super::plant::{JointTerms, ServoGains, VelocityServo};
use super::scenario::{
    invalid, Anchor, DesiredStart, ImageVelocityChoice, InnerLawChoice, NominalChoice,
    PositionLimits, ReferenceSection, RhoSection, Scenario, ScenarioError, ServoForm,
    SmoothingChoice, UrdfSource,
};
use super::sensor::{stages, FrameClock};
use crate::control::{
    condition15_min_eig, BoxedController, CascadeController, CascadeOptions, Desired,
    DesiredTrajectory, Ellipse, Form, IiOptions, IiServo, ImageVelocity, KinematicController,
    KinematicOptions, PaperReference, RobustLaw, SlidingModeLaw, Smoothing, VelocityLoop,
    VisualState,
};
use crate::task::{
    derive_bounds, BoundsSampling, DerivedBoundsOptions, FrictionBound, NominalLaw, NormBounds,
    PlanarTask, PlanarTaskSpec, Rho, SingularityMeasure,
};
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
    if let Some(a) = s.robot.planar_angle_tolerance {
        spec.tolerances.angle = a;
    }
    if let Some(d) = s.robot.planar_distance_tolerance {
        spec.tolerances.distance = d;
    }
    spec
}

fn model_error(key: &str, e: impl std::fmt::Display) -> ScenarioError {
    let text = e.to_string();
    // A planarity refusal says which key relaxes it.
    let hint = if text.contains("not planar-projectable") {
        " (relax with robot.planar_angle_tolerance or robot.planar_distance_tolerance)"
    } else {
        ""
    };
    invalid(key, format!("{text}{hint}"))
}

/// The scenario's sensor: the true camera and the chain of stages of `[sensor]` (see
/// [`super::scenario::SensorSection`]), each key falling back on the mode's own: in the sampled
/// mode frames every `sim.camera_period` (the control period by default) through the `[faults]`
/// stages; in the Section VI experiment frames at `experiment.frame_rate` with its noise,
/// quantisation, `latency_frames` and backlash; in the continuous mode, without a
/// `sensor.frame_rate`, the perfect camera (a frame at every evaluation).
pub fn scenario_sensor(s: &Scenario, camera: Camera, velocity: bool) -> CameraSensor {
    let (k, e) = (&s.sensor, s.experiment.as_ref());
    let sensor = CameraSensor::new(camera, velocity);
    let sampled = s.sim.mode.is_sampled() && e.is_none();
    let period = k
        .frame_rate
        .map(|r| 1.0 / r)
        .or(e.map(|e| 1.0 / e.frame_rate));
    let period = period.or(sampled.then(|| s.sim.camera_period.unwrap_or(s.sim.control_period)));
    let Some(period) = period else {
        return sensor;
    };
    let clock = FrameClock::Period {
        period,
        collapse: sampled,
    };
    let seed = k.seed.or(e.map(|e| e.seed)).unwrap_or(s.faults.seed);
    let resolution = s.camera.pinhole.as_ref().map(|p| p.resolution);
    let resolution = resolution.unwrap_or([f64::INFINITY; 2]);
    let f = &s.faults;
    let backlash = k.backlash.or(e.map(|e| e.backlash)).unwrap_or([0.0; 2]);
    let noise = k.noise_px.or(e.map(|e| e.noise_std)).unwrap_or(0.0);
    let step = k.quantisation_px.or(e.map(|e| e.quantization));
    let step = step.unwrap_or(0.0);
    let outliers = k.outlier_rate.unwrap_or(0.0);
    let drop_rate = k.dropout_rate.unwrap_or(f.drop_probability);
    let burst = k.dropout_burst.unwrap_or(1);
    let exposure = k.exposure.unwrap_or(0.0);
    let latency = k.latency.or(e.map(|e| e.latency_frames as f64 * period));
    let (latency, jitter) = (latency.unwrap_or(0.0), k.latency_jitter.unwrap_or(0.0));
    // A stage whose effect is off is left out (it would change nothing and draw nothing).
    sensor
        .with_clock(clock, seed)
        .with_stage_if(exposure > 0.0, stages::Exposure::new(exposure))
        .with_stage_if(noise > 0.0, stages::Noise { std: noise })
        .with_stage_if(step > 0.0, stages::Quantisation { step })
        .with_stage_if(
            outliers > 0.0,
            stages::Outliers {
                rate: outliers,
                resolution,
                spread: 100.0,
            },
        )
        .with_stage_if(
            drop_rate > 0.0 || !f.blackouts.is_empty(),
            stages::Dropout::new(drop_rate, burst, f.blackouts.clone()),
        )
        .with_stage_if(
            !f.nan_frames_at.is_empty(),
            stages::NanFrames {
                at: f.nan_frames_at.clone(),
            },
        )
        // Frames outside the pinhole's image are lost (the sampled mode's camera without
        // `[sensor]` keeps every frame, as it always has; a camera given by K_p has no image
        // bounds).
        .with_stage_if(
            e.is_some() || (!k.is_empty() && s.camera.pinhole.is_some()),
            stages::ImageBounds { resolution },
        )
        .with_stage_if(
            latency > 0.0 || jitter > 0.0,
            stages::Latency { latency, jitter },
        )
        .with_stage_if(backlash != [0.0; 2], stages::Backlash::new(backlash))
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
    check_joints(s, &model)?;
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

/// The scenario's link and joints are the URDF's (a refusal lists its names); locked angles
/// are within their limits.
fn check_joints(s: &Scenario, model: &Model) -> Result<(), ScenarioError> {
    if model.frame_id(&s.robot.link).is_none() {
        return Err(invalid(
            "robot.link",
            format!(
                "no link named '{}' in the URDF (links: {})",
                s.robot.link,
                model.link_names().join(", ")
            ),
        ));
    }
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

/// The desired trajectory (66) of the scenario's `[reference]`.
pub fn scenario_desired(s: &Scenario) -> Result<Desired, ScenarioError> {
    desired_trajectory(&s.reference)
}

/// The desired trajectory (66) driven by the reference of a `[reference]` section (errors name
/// the `reference` keys).
pub fn desired_trajectory(section: &ReferenceSection) -> Result<Desired, ScenarioError> {
    let (reference, rate) = match section {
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
    };
    Ok(
        DesiredTrajectory::with_rate(CachedReference::new(reference), rate)
            .map_err(|e| model_error("reference.rate", e))?
            .boxed(),
    )
}

/// An ellipse's centre in image coordinates: anchored at the start, it must have been resolved
/// first ([`super::anchor::anchored`], which [`ClosedLoop::new`] applies).
fn absolute_centre(centre: &Option<[f64; 2]>, anchor: Anchor) -> Result<[f64; 2], ScenarioError> {
    match (centre, anchor) {
        (Some(c), Anchor::Image) => Ok(*c),
        _ => Err(invalid(
            "reference.anchor",
            "a curve anchored at the start needs the start's image point: build it from a whole scenario (simulate, sweep), not from the [reference] section alone",
        )),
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

/// The controller object of `servo.form` on the nominal task. Only the calibrated baseline is
/// handed something of the truth: theta^* of the true `camera`, as its fixed theta.
fn scenario_controller(
    s: &Scenario,
    nominal: PlanarTask,
    camera: &Camera,
) -> Result<BoxedController, ScenarioError> {
    let desired = scenario_desired(s)?;
    let form = s.servo.form;
    let measured = s.servo.desired_start == DesiredStart::Measured;
    if form.is_cascade() {
        let mut options = cascade_options(s, &nominal)?;
        if form == ServoForm::Calibrated {
            let servo = IiServo::new(options.servo).map_err(|e| model_error("servo", e))?;
            let star = servo
                .ideal_parameters(&camera.kp(), &camera.yc0())
                .map_err(|e| model_error("camera", e))?;
            options.servo.theta_hat0 = nalgebra::Vector4::new(star[0], star[1], star[2], star[3]);
            options.servo.bias_hat0 = Vector2::new(star[4], star[5]);
        }
        let (viscous, coulomb) = s.robust.rho.friction();
        let mut c = if s.robust.law == InnerLawChoice::Adaptive {
            let law = s.robust.adaptive.law(&nominal, s.robust.k_d)?;
            CascadeController::with_inner_law(nominal, desired, options, Box::new(law))
        } else if viscous == 0.0 && coulomb == 0.0 {
            CascadeController::from_task(nominal, desired, options)
        } else {
            // rho of (32) with the joint friction's part (robust.rho.viscous, .coulomb).
            let inner = SlidingModeLaw {
                law: options.law,
                rho: options.rho,
                nominal: options.nominal,
                friction: FrictionBound { viscous, coulomb },
            };
            CascadeController::with_inner_law(nominal, desired, options, Box::new(inner))
        }
        .map_err(|e| model_error("servo", e))?;
        c.start_desired_at_measurement(measured);
        c.set_frame_options(s.frame_options())
            .map_err(|e| model_error("servo", e))?;
        return Ok(Box::new(c));
    }
    // The nominal model's velocity limits: the controller's own datasheet, not the plant's.
    let limits = |i: usize| nominal.model().joints[i].limits.velocity;
    let unit = s.experiment.as_ref().map_or(1.0, |e| e.cartesian_unit);
    let options = KinematicOptions {
        servo: servo_options(s, Form::Kinematic),
        velocity_limit: Vector2::new(limits(0), limits(1)),
        cartesian_unit: unit,
        constant_jacobian: form == ServoForm::Ibvs,
    };
    let mut c = KinematicController::from_task(nominal, desired, options)
        .map_err(|e| model_error("servo", e))?;
    c.start_desired_at_measurement(measured);
    c.set_frame_options(s.frame_options())
        .map_err(|e| model_error("servo", e))?;
    if form.has_velocity_loop() && s.experiment.is_none() {
        let l = VelocityLoop::new(c, s.servo.velocity_bandwidth)
            .map_err(|e| model_error("servo.velocity_bandwidth", e))?;
        Ok(Box::new(l))
    } else {
        Ok(Box::new(c))
    }
}

/// rho of the scenario's `[robust.rho]` on the nominal task.
fn scenario_rho(s: &Scenario, nominal: &PlanarTask, law: NominalLaw) -> Result<Rho, ScenarioError> {
    Ok(match &s.robust.rho {
        RhoSection::Paper70 { m_bar, k, .. } => Rho::Paper70 {
            m_bar: *m_bar,
            k: *k,
        },
        RhoSection::NormBounds {
            m_max,
            c_max,
            g_max,
            fraction,
            k_r,
            ..
        } => Rho::NormBounds {
            bounds: NormBounds {
                m_max: *m_max,
                c_max: *c_max,
                g_max: *g_max,
            },
            law,
            fraction: *fraction,
            k_r: *k_r,
        },
        RhoSection::Derived {
            fraction,
            k_r,
            margin,
            grid,
            ..
        } => {
            let options = DerivedBoundsOptions {
                sampling: BoundsSampling::Grid { per_joint: *grid },
                margin: *margin,
                range: None,
            };
            let bounds =
                derive_bounds(nominal, &options).map_err(|e| model_error("robust.rho", e))?;
            Rho::derived(&bounds, law, *fraction, *k_r)
        }
        RhoSection::PerBody { fraction, k_r, .. } => Rho::PerBody {
            law,
            fraction: *fraction,
            k_r: *k_r,
        },
    })
}

/// The cascade controller's options from the scenario's `[servo]` and `[robust]` sections.
pub fn cascade_options(
    s: &Scenario,
    nominal: &PlanarTask,
) -> Result<CascadeOptions, ScenarioError> {
    let smoothing = match s.robust.smoothing {
        SmoothingChoice::Tanh => Smoothing::Tanh,
        SmoothingChoice::Sign => Smoothing::Sign,
        SmoothingChoice::Implicit => Smoothing::Implicit,
        SmoothingChoice::BoundaryLayer => Smoothing::BoundaryLayer,
    };
    let law = RobustLaw::new(Vector2::from(s.robust.k_d), s.robust.epsilon, smoothing)
        .and_then(|l| l.with_implicit_alpha(s.robust.implicit_alpha))
        .map_err(|e| model_error("robust", e))?;
    let nominal_law = match s.robust.nominal {
        NominalChoice::Model => NominalLaw::Model,
        NominalChoice::Zero => NominalLaw::Zero,
    };
    let image_velocity = match s.servo.resolved_image_velocity(s.sim.mode) {
        ImageVelocityChoice::Sensor => ImageVelocity::Sensor,
        ImageVelocityChoice::Frames => ImageVelocity::Frames {
            cutoff: s.servo.image_velocity_cutoff,
        },
        ImageVelocityChoice::Model | ImageVelocityChoice::Auto => ImageVelocity::Model,
    };
    let torque_limit = if s.robot.torque_limits {
        let l = |i: usize| nominal.model().joints[i].limits.effort;
        Vector2::new(l(0), l(1))
    } else {
        Vector2::repeat(f64::INFINITY)
    };
    Ok(CascadeOptions {
        servo: servo_options(
            s,
            Form::Cascade {
                lambda: s.robust.lambda,
            },
        ),
        law,
        rho: scenario_rho(s, nominal, nominal_law)?,
        nominal: nominal_law,
        image_velocity,
        torque_limit,
        period: s.sim.mode.is_sampled().then_some(s.sim.control_period),
    })
}

impl ClosedLoop {
    /// A start whose J is badly conditioned (the elbow nearly straight or folded) runs, but the
    /// summary says so: sigma_min / sigma_max below 0.05.
    fn warn_if_near_singular(
        &mut self,
        s: &Scenario,
        q0: &Vector2<f64>,
    ) -> Result<(), ScenarioError> {
        let task = self.nominal_task();
        let mut ws = task.workspace();
        ws.dynamics_terms = false;
        match task.evaluate_kinematics(&mut ws, q0, &Vector2::zeros()) {
            // A singular start (below robot.singularity_threshold) is refused before the run,
            // which would end "singular" at t = 0 with no row.
            Err(e @ crate::task::TaskError::Singular { .. }) => {
                let key = if s.robot.q0.is_some() {
                    "robot.q0"
                } else {
                    "robot.start_point"
                };
                return Err(invalid(
                    key,
                    format!(
                        "the start q = [{}, {}] is a singular configuration: {e}; start away from it or lower robot.singularity_threshold",
                        q0.x, q0.y
                    ),
                ));
            }
            Err(_) => {}
            Ok(st) => {
                let ratio = st.sigma_min / st.sigma_max;
                if ratio < 0.05 {
                    self.warnings.push(format!(
                    "robot: the start q = [{:.4}, {:.4}] is near a singularity (sigma_min / sigma_max of J = {ratio:.2e}; {} and {} nearly aligned): expect large commands",
                    q0.x, q0.y, s.robot.active_joints[0], s.robot.active_joints[1]
                ));
                }
            }
        }
        Ok(())
    }

    /// The pre-flight checks ([`super::preflight`]) on this loop's plant and camera, after the
    /// start's own checks ([`ClosedLoop::initial_state`]); their warnings join the loop's.
    pub fn preflight(&mut self, s: &Scenario) -> Result<(), ScenarioError> {
        let anchored = super::anchor::anchored(s)?;
        let Some(plant) = self.plant.urdf() else {
            return Ok(());
        };
        let arm = super::preflight::Arm {
            plant: &plant.task,
            camera: &self.sensor.camera,
            effort: plant.effort,
        };
        let more = super::preflight::check(anchored.as_ref(), &arm)?;
        self.warnings.extend(more);
        Ok(())
    }

    /// Builds every part from a validated scenario; fails before any simulation on a URDF or
    /// joint pair that is not planar-projectable, a singular camera, or a Gamma that fails (15).
    pub fn new(s: &Scenario) -> Result<ClosedLoop, ScenarioError> {
        let anchored = super::anchor::anchored(s)?;
        let s = anchored.as_ref();
        let (model, plant_model, files) = models(s)?;
        let spec = task_spec(s);
        let nominal = PlanarTask::new(&model, &spec).map_err(|e| model_error("robot", e))?;
        let plant =
            PlanarTask::new(&plant_model, &spec).map_err(|e| model_error("robot.plant_urdf", e))?;
        if nominal.active_joints() != &s.robot.active_joints {
            // The task orders its joints root first; the scenario's q0 is in the task's order.
            return Err(invalid(
                "robot.active_joints",
                format!("list them root first: {:?}", nominal.active_joints()),
            ));
        }
        let camera = scenario_camera(s)?;
        let c15 = condition15_min_eig(&camera.kp(), &s.gamma());
        if (c15 <= 0.0 || c15.is_nan())
            && s.servo.form.adapts()
            && !s.servo.allow_condition15_failure
        {
            return Err(invalid(
                "servo.gamma",
                format!("fails condition (15) K_p Gamma^T + Gamma K_p^T > 0 for this camera (smallest eigenvalue {c15:.3e}); set servo.allow_condition15_failure = true to run anyway"),
            ));
        }
        // The experiment's velocity loop compensates gravity with the nominal model.
        let servo_model = s.experiment.as_ref().map(|_| nominal.clone());
        let controller = scenario_controller(s, nominal, &camera)?;
        let velocity = s.servo.form.is_cascade()
            && s.servo.resolved_image_velocity(s.sim.mode) == ImageVelocityChoice::Sensor;
        let mut plant = UrdfPlant::new(plant, s.robot.torque_limits);
        plant.joints = JointTerms {
            viscous: Vector2::from(s.plant.viscous),
            coulomb: Vector2::from(s.plant.coulomb),
            coulomb_velocity: s.plant.coulomb_velocity,
            armature: Vector2::from(s.plant.armature),
            ..JointTerms::default()
        };
        let sensor = scenario_sensor(s, camera, velocity);
        let mut lp = match (s.experiment.as_ref(), servo_model) {
            (Some(e), Some(nominal)) => {
                let gains = ServoGains {
                    velocity_gain: e.velocity_gain,
                    rotor_inertia: e.rotor_inertia,
                    gravity_compensation: e.gravity_compensation,
                };
                let servo = VelocityServo::new(plant, nominal, &gains);
                ClosedLoop::from_parts(servo, sensor, controller)
            }
            _ => ClosedLoop::from_parts(plant, sensor, controller),
        };
        lp.files = files;
        let mut warnings: Vec<String> = model
            .warnings
            .iter()
            .map(|w| format!("robot.urdf: {w}"))
            .collect();
        if s.robot.plant_urdf.is_some() {
            // A URDF of its own: its warnings are not robot.urdf's.
            let plant = plant_model.warnings.iter();
            warnings.extend(plant.map(|w| format!("robot.plant_urdf: {w}")));
        }
        warnings.extend(inert_link_scales(s, &plant_model));
        warnings.extend(clamped_hold_step(s));
        lp.warnings = warnings;
        Ok(lp)
    }

    /// The start configuration: `robot.q0`, or the nominal model's inverse kinematics of
    /// `robot.start_point`, checked against the plant's joint limits.
    pub fn start_configuration(&self, s: &Scenario) -> Result<Vector2<f64>, ScenarioError> {
        let q0 = match (s.robot.q0, s.robot.start_point) {
            (Some(q), _) => Vector2::from(q),
            (None, Some(p)) => {
                let seed = Vector2::from(s.robot.ik_seed.unwrap_or([0.3, 1.2]));
                self.controller
                    .task()
                    .inverse_kinematics(&Vector2::from(p), &seed)
                    .map_err(|e| model_error("robot.start_point", e))?
            }
            _ => return Err(invalid("robot", "give q0 or start_point")),
        };
        let Some(plant) = self.plant.urdf() else {
            return Ok(q0);
        };
        for i in 0..2 {
            let lim = plant.task.model().joints[i].limits;
            if q0[i] < lim.lower || q0[i] > lim.upper {
                return Err(invalid(
                    "robot.q0",
                    format!(
                        "{} = {} is outside the joint's limits [{}, {}]",
                        s.robot.active_joints[i], q0[i], lim.lower, lim.upper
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
    fn check_plant_inertia(
        &mut self,
        s: &Scenario,
        q0: &Vector2<f64>,
    ) -> Result<(), ScenarioError> {
        if s.experiment.is_some() || s.servo.form == ServoForm::Kinematic {
            return Ok(());
        }
        let key = if s.robot.plant_urdf.is_some() {
            "robot.plant_urdf"
        } else {
            "robot.urdf"
        };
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
        Err(invalid(
            key,
            format!(
                "the plant's inertia matrix of {} and {} is singular at the start (eigenvalues {lo:.3e}, {hi:.3e}): a body they move has no mass or inertia (see the URDF's warnings), so the torques cannot move it",
                s.robot.active_joints[0], s.robot.active_joints[1]
            ),
        ))
    }

    /// The initial state of design.md: the controller reset on the first reading (y*_c(0) =
    /// r(0); filters at the steady state of their inputs; y_m(0) = y(0); theta-hat(0)), with
    /// the scenario's `[initial]` overrides.
    pub fn initial_state(&mut self, s: &Scenario) -> Result<Vec<f64>, ScenarioError> {
        let q0 = self.start_configuration(s)?;
        self.warn_if_near_singular(s, &q0)?;
        self.check_plant_inertia(s, &q0)?;
        let plant = self.plant.urdf_mut();
        if let Some(p) = plant.filter(|_| s.robot.position_limits == PositionLimits::EndStop) {
            p.end_stop = Some(EndStop::new(p));
        }
        let qd0 = Vector2::from(s.robot.qd0);
        let velocity_limit = self
            .plant
            .urdf()
            .map_or(Vector2::repeat(f64::INFINITY), |p| p.velocity_limit);
        self.sensor.observe(&q0);
        for i in 0..2 {
            let l = velocity_limit[i];
            if qd0[i].abs() > l {
                return Err(invalid(
                    "robot.qd0",
                    format!(
                        "{} = {} is above the joint's velocity limit {l}",
                        s.robot.active_joints[i], qd0[i]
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
        initial_overrides(s, &mut x[CONTROLLER..])?;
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

/// The scenario's `[initial]` overrides of the controller's state `c` (its I&I core's y*_c,
/// y_cf, y*_cf and y_m, the first [`VisualState::DIM`] numbers).
fn initial_overrides(s: &Scenario, c: &mut [f64]) -> Result<(), ScenarioError> {
    let i = &s.initial;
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
