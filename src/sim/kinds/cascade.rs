//! The cascade kinds of `servo.form` (Section IV, (41)-(46)): "cascade", and the baselines
//! "calibrated" (theta fixed at the true theta^*) and "fixed" (theta fixed at theta-hat(0)).

use nalgebra::Vector2;

use super::{nominal_law, servo_options, smoothing, DesiredRecipe, KindInput};
use crate::control::{
    BoxedController, CascadeController, CascadeOptions, Form, FrameOptions, IiServo, ImageVelocity,
    InnerLaw, RobustLaw, SlidingModeLaw,
};
use crate::sim::plan::ControllerFactory;
use crate::sim::scenario::{
    model_error, ImageVelocityChoice, InnerLawChoice, RhoSection, Scenario, ScenarioError,
};
use crate::task::{
    derive_bounds, BoundsSampling, DerivedBoundsOptions, FrictionBound, NominalLaw, NormBounds,
    PlanarTask, Rho,
};

/// The inner law of the cascade (`robust.law`): the sliding-mode law of (31), with the joint
/// friction's part of rho when `[robust.rho]` states one, or the adaptive law.
enum Inner {
    SlidingMode,
    Friction(FrictionBound),
    Adaptive(Box<crate::control::adaptive_law::AdaptiveLaw>),
}

/// A cascade controller's settings, resolved.
struct CascadeFactory {
    options: CascadeOptions,
    inner: Inner,
    desired: DesiredRecipe,
    measured: bool,
    frames: FrameOptions,
}

/// The factory of the cascade kinds; `calibrated` is handed theta^* of the true camera, the
/// only truth any controller is given.
pub(super) fn factory(
    k: &KindInput,
    calibrated: bool,
) -> Result<Box<dyn ControllerFactory>, ScenarioError> {
    let s = k.scenario;
    let mut options = cascade_options(s, k.nominal)?;
    if calibrated {
        let servo = IiServo::new(options.servo).map_err(|e| model_error("servo", e))?;
        let star = servo
            .ideal_parameters(&k.camera.kp(), &k.camera.yc0())
            .map_err(|e| model_error("camera", e))?;
        options.servo.theta_hat0 = nalgebra::Vector4::new(star[0], star[1], star[2], star[3]);
        options.servo.bias_hat0 = Vector2::new(star[4], star[5]);
    }
    let (viscous, coulomb) = s.robust.rho.friction();
    let inner = if s.robust.law == InnerLawChoice::Adaptive {
        Inner::Adaptive(Box::new(s.robust.adaptive.law(k.nominal, s.robust.k_d)?))
    } else if viscous == 0.0 && coulomb == 0.0 {
        Inner::SlidingMode
    } else {
        Inner::Friction(FrictionBound { viscous, coulomb })
    };
    Ok(Box::new(CascadeFactory {
        options,
        inner,
        desired: k.desired.clone(),
        measured: k.measured,
        frames: k.frames,
    }))
}

impl ControllerFactory for CascadeFactory {
    fn build(&self, nominal: PlanarTask) -> Result<BoxedController, ScenarioError> {
        let (desired, o) = (self.desired.build()?, self.options);
        let inner: Option<Box<dyn InnerLaw>> = match &self.inner {
            Inner::SlidingMode => None,
            Inner::Adaptive(law) => Some(Box::new((**law).clone())),
            // rho of (32) with the joint friction's part (robust.rho.viscous, .coulomb).
            Inner::Friction(friction) => Some(Box::new(SlidingModeLaw {
                law: o.law,
                rho: o.rho,
                nominal: o.nominal,
                friction: *friction,
            })),
        };
        let mut c = match inner {
            None => CascadeController::from_task(nominal, desired, o),
            Some(law) => CascadeController::with_inner_law(nominal, desired, o, law),
        }
        .map_err(|e| model_error("servo", e))?;
        c.start_desired_at_measurement(self.measured);
        c.set_frame_options(self.frames)
            .map_err(|e| model_error("servo", e))?;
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
fn cascade_options(s: &Scenario, nominal: &PlanarTask) -> Result<CascadeOptions, ScenarioError> {
    let law = RobustLaw::new(
        Vector2::from(s.robust.k_d),
        s.robust.epsilon,
        smoothing(s.robust.smoothing),
    )
    .and_then(|l| l.with_implicit_alpha(s.robust.implicit_alpha))
    .map_err(|e| model_error("robust", e))?;
    let nominal_law = nominal_law(s.robust.nominal);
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
