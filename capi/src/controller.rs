//! The controller handle: the cascade of Section IV (the I&I servo (13)-(14) with the reference
//! model (26) and the sliding-mode law (31)/(69)) from gains, or whatever controller a scenario
//! TOML builds; `reset` and `update` with plain-C measurements.
//!
//! `update` allocates nothing and cannot panic across the boundary: the measurement is read
//! into the library's `Measurement` on the stack, a failure's message is written into the
//! handle's fixed buffer, and the body runs under `catch_unwind`.

use std::ffi::c_char;
use std::path::Path;

use iivs::control::{
    BoxedController, CascadeController, CascadeOptions, Command, DesiredTrajectory, Ellipse, Form,
    Frame, IiOptions, Measurement, RobustLaw, Smoothing,
};
use iivs::nalgebra::{Matrix2, Vector2, Vector4};
use iivs::sim::scenario::ImageVelocityChoice;
use iivs::sim::Scenario;
use iivs::task::{derive_bounds, DerivedBoundsOptions, NominalLaw, PlanarTask, Rho};

use crate::error::{
    construct, finite, free, guard, pair, report, text, CapiError, IivsStatus, Message,
};
use crate::task::{out_pair, IivsTask};

/// A controller (opaque): the cascade from gains, or a scenario's controller.
pub struct IivsController {
    ctrl: BoxedController,
    message: Message,
}

/// The smoothing of the sliding-mode law (the `smoothing` field of [`IivsCascadeGains`]).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IivsSmoothing {
    /// s / (|s| + epsilon), the boundary layer of (69).
    BoundaryLayer = 0,
    /// tanh(s_i / epsilon) componentwise.
    Tanh = 1,
    /// The unsmoothed s / |s| of (31).
    Sign = 2,
    /// The implicit (backward-Euler) discrete form of (31); needs `period` > 0.
    Implicit = 3,
}

/// The bound rho of the sliding-mode law (the `rho_form` field of [`IivsCascadeGains`]).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IivsRhoForm {
    /// The paper's (70) with `rho_m_bar` and `rho_k`.
    Paper70 = 0,
    /// Norm bounds derived from the task's URDF (form 3), scaled by `rho_fraction`, plus `rho_k`.
    Derived = 1,
    /// Per-link runtime terms (the tightest form 2), `rho_fraction`, plus `rho_k`.
    PerBody = 2,
}

/// F-hat of (31) (the `nominal` field of [`IivsCascadeGains`]).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IivsNominalLaw {
    /// F-hat = 0 (the paper's Section V).
    Zero = 0,
    /// F-hat from the nominal model.
    Model = 1,
}

/// What [`IivsCommand::value`] is.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IivsCommandKind {
    /// Joint torques (N m) of the two active joints (the cascade).
    Torque = 0,
    /// Joint velocity set-points (rad/s) for a velocity-controlled robot (Section II-A, VI).
    JointVelocity = 1,
}

/// The cascade's gains; [`iivs_cascade_gains_default`] fills in the paper's Section V.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IivsCascadeGains {
    /// lambda of (26) (1/s), the image error's rate.
    pub lambda: f64,
    /// Gamma of (14), row-major.
    pub gamma: [f64; 4],
    /// lambda_f, the filter rate of (13) (1/s).
    pub lambda_f: f64,
    /// theta-hat(0): the initial estimate of K_p, row-major.
    pub theta_hat0: [f64; 4],
    /// K_D of (31), diagonal.
    pub k_d: [f64; 2],
    /// epsilon of (69).
    pub epsilon: f64,
    /// An [`IivsSmoothing`].
    pub smoothing: u32,
    /// An [`IivsRhoForm`].
    pub rho_form: u32,
    /// M-bar of (70) (form Paper70).
    pub rho_m_bar: f64,
    /// The model's relative uncertainty (forms Derived and PerBody).
    pub rho_fraction: f64,
    /// The additive k of (70) or k_r of forms 2 and 3.
    pub rho_k: f64,
    /// An [`IivsNominalLaw`].
    pub nominal: u32,
    /// The two joints' torque limits (N m); INFINITY for none.
    pub torque_limit: [f64; 2],
    /// The period `update` is called at (s); 0 for none (required by the implicit law).
    pub period: f64,
}

/// The desired image curve: an ellipse y*(t) = centre + (r_x cos(omega t + phase), r_y
/// sin(omega t + phase)), filtered by (66).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IivsEllipse {
    pub centre: [f64; 2],
    pub radii: [f64; 2],
    /// rad/s; negative runs clockwise.
    pub omega: f64,
    /// rad at t = 0.
    pub phase: f64,
}

/// A camera frame: the image point and when the image was captured (s, the loop's clock).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IivsFrame {
    pub y: [f64; 2],
    pub stamp: f64,
}

/// One reading of the sensors at time `t`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct IivsMeasurement {
    /// Time (s); readings come in time order.
    pub t: f64,
    /// The two active joints' angles, root first (`q_len` must be 2).
    pub q: *const f64,
    pub q_len: usize,
    /// Their velocities (`qdot_len` must be 2).
    pub qdot: *const f64,
    pub qdot_len: usize,
    /// A new camera frame, or NULL when none arrived since the previous reading.
    pub frame: *const IivsFrame,
}

/// What the controller sends: `kind` says whether `value` is torques or joint velocities.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IivsCommand {
    pub kind: IivsCommandKind,
    pub value: [f64; 2],
}

impl IivsMeasurement {
    /// The library's measurement, every number checked.
    ///
    /// # Safety
    /// `q`, `qdot` NULL or their lengths' doubles; `frame` NULL or readable.
    unsafe fn read(&self) -> Result<Measurement, CapiError> {
        finite(&[self.t], "measurement.t")?;
        // SAFETY: the caller's contract.
        let q = unsafe { pair(self.q, self.q_len, "measurement.q") }?;
        // SAFETY: the caller's contract.
        let qd = unsafe { pair(self.qdot, self.qdot_len, "measurement.qdot") }?;
        let mut m = Measurement::joints(self.t, q.into(), qd.into());
        // SAFETY: the caller's contract.
        if let Some(f) = unsafe { self.frame.as_ref() } {
            finite(&f.y, "measurement.frame.y")?;
            finite(&[f.stamp], "measurement.frame.stamp")?;
            m.frame = Some(Frame {
                y_c: f.y.into(),
                stamp: f.stamp,
            });
        }
        Ok(m)
    }
}

/// Fills `*gains` with the paper's Section V: lambda 1, Gamma diag(8e-3, 1e-2), lambda_f 10,
/// theta-hat(0) (-1.5, 0.001, -0.008, -2.5), K_D diag(2, 2), epsilon 1e-2 with the boundary
/// layer (69), rho of (70) with M-bar 20 and k 0, F-hat = 0, no torque limits, no period.
/// Returns IIVS_STATUS_NULL_POINTER for a NULL `gains`.
///
/// # Safety
/// `gains` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn iivs_cascade_gains_default(gains: *mut IivsCascadeGains) -> IivsStatus {
    let r = guard(|| {
        // SAFETY: the caller's contract.
        let out = unsafe { gains.as_mut() }.ok_or(CapiError::Null("gains"))?;
        *out = paper_section_v();
        Ok(())
    });
    r.map_or_else(|e| e.status(), |()| IivsStatus::Ok)
}

/// [`CascadeOptions::paper_section_v`] as C gains.
fn paper_section_v() -> IivsCascadeGains {
    let o = CascadeOptions::paper_section_v();
    let (m_bar, k) = match o.rho {
        Rho::Paper70 { m_bar, k } => (m_bar, k),
        _ => (20.0, 0.0),
    };
    let lambda = match o.servo.form {
        Form::Cascade { lambda } => lambda,
        _ => 1.0,
    };
    let g = o.servo.gamma;
    IivsCascadeGains {
        lambda,
        gamma: [g[(0, 0)], g[(0, 1)], g[(1, 0)], g[(1, 1)]],
        lambda_f: o.servo.lambda_f,
        theta_hat0: o.servo.theta_hat0.into(),
        k_d: o.law.k_d().into(),
        epsilon: o.law.epsilon(),
        smoothing: IivsSmoothing::BoundaryLayer as u32,
        rho_form: IivsRhoForm::Paper70 as u32,
        rho_m_bar: m_bar,
        rho_fraction: 0.2,
        rho_k: k,
        nominal: IivsNominalLaw::Zero as u32,
        torque_limit: [f64::INFINITY; 2],
        period: 0.0,
    }
}

fn invalid(what: &'static str, value: u32, why: &'static str) -> CapiError {
    CapiError::Invalid {
        what,
        value: value as f64,
        why,
    }
}

impl IivsCascadeGains {
    fn smoothing(&self) -> Result<Smoothing, CapiError> {
        Ok(match self.smoothing {
            0 => Smoothing::BoundaryLayer,
            1 => Smoothing::Tanh,
            2 => Smoothing::Sign,
            3 => Smoothing::Implicit,
            v => return Err(invalid("gains.smoothing", v, "an IivsSmoothing is 0 to 3")),
        })
    }

    fn nominal(&self) -> Result<NominalLaw, CapiError> {
        Ok(match self.nominal {
            0 => NominalLaw::Zero,
            1 => NominalLaw::Model,
            v => return Err(invalid("gains.nominal", v, "an IivsNominalLaw is 0 or 1")),
        })
    }

    fn rho(&self, task: &PlanarTask, nominal: NominalLaw) -> Result<Rho, CapiError> {
        Ok(match self.rho_form {
            0 => Rho::Paper70 {
                m_bar: self.rho_m_bar,
                k: self.rho_k,
            },
            1 => {
                let bounds = derive_bounds(task, &DerivedBoundsOptions::default())?;
                Rho::derived(&bounds, nominal, self.rho_fraction, self.rho_k)
            }
            2 => Rho::PerBody {
                law: nominal,
                fraction: self.rho_fraction,
                k_r: self.rho_k,
            },
            v => return Err(invalid("gains.rho_form", v, "an IivsRhoForm is 0 to 2")),
        })
    }

    fn check(&self) -> Result<(), CapiError> {
        finite(
            &[self.lambda, self.lambda_f, self.epsilon],
            "gains.lambda, lambda_f, epsilon",
        )?;
        finite(&self.gamma, "gains.gamma")?;
        finite(&self.theta_hat0, "gains.theta_hat0")?;
        finite(&self.k_d, "gains.k_d")?;
        finite(
            &[self.rho_m_bar, self.rho_fraction, self.rho_k],
            "gains.rho_m_bar, rho_fraction, rho_k",
        )?;
        finite(&[self.period], "gains.period")?;
        if self.period < 0.0 || self.torque_limit.iter().any(|v| v.is_nan() || *v <= 0.0) {
            return Err(CapiError::Invalid {
                what: "gains.period or gains.torque_limit",
                value: self.period,
                why: "the period is 0 (none) or > 0, the torque limits > 0 (INFINITY for none)",
            });
        }
        Ok(())
    }

    /// The library's cascade options for `task`.
    fn options(&self, task: &PlanarTask) -> Result<CascadeOptions, CapiError> {
        self.check()?;
        let g = &self.gamma;
        let t = &self.theta_hat0;
        let nominal = self.nominal()?;
        Ok(CascadeOptions {
            servo: IiOptions {
                gamma: Matrix2::new(g[0], g[1], g[2], g[3]),
                lambda_f: self.lambda_f,
                form: Form::Cascade {
                    lambda: self.lambda,
                },
                theta_hat0: Vector4::new(t[0], t[1], t[2], t[3]),
                ..IiOptions::paper_section_v()
            },
            law: RobustLaw::new(self.k_d.into(), self.epsilon, self.smoothing()?)?,
            rho: self.rho(task, nominal)?,
            nominal,
            torque_limit: Vector2::from(self.torque_limit),
            period: (self.period > 0.0).then_some(self.period),
            ..CascadeOptions::paper_section_v()
        })
    }
}

fn ellipse(e: &IivsEllipse) -> Result<Ellipse, CapiError> {
    Ok(Ellipse::new(
        e.centre.into(),
        e.radii.into(),
        e.omega,
        e.phase,
    )?)
}

/// The cascade of Section IV on `task` (copied) with `gains`, tracking `desired`, into `*out`
/// (NULL on failure, the reason in `message`).
///
/// # Safety
/// `task`, `gains`, `desired` NULL or live/readable; `out`, `message` as in
/// `iivs_model_from_urdf_file`.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_new_cascade(
    task: *const IivsTask,
    gains: *const IivsCascadeGains,
    desired: *const IivsEllipse,
    out: *mut *mut IivsController,
    message: *mut c_char,
    message_len: usize,
) -> IivsStatus {
    let f = || {
        // SAFETY: the caller's contract (three pointers checked for NULL).
        let (task, gains, desired) = unsafe { (task.as_ref(), gains.as_ref(), desired.as_ref()) };
        let task = &task.ok_or(CapiError::Null("task"))?.task;
        let gains = gains.ok_or(CapiError::Null("gains"))?;
        let desired = ellipse(desired.ok_or(CapiError::Null("desired"))?)?;
        let options = gains.options(task)?;
        let trajectory = DesiredTrajectory::new(desired).boxed();
        let ctrl = CascadeController::from_task(task.clone(), trajectory, options)?;
        Ok(IivsController {
            ctrl: Box::new(ctrl),
            message: Message::default(),
        })
    };
    // SAFETY: the caller's contract.
    unsafe { construct(f, out, message, message_len) }
}

/// The controller `Plan::closed_loop` builds for `s`, as a loop calling `update` runs it: a real
/// robot's loop is sampled and has no perfect image-velocity sensor, so `servo.image_velocity =
/// "auto"` resolves as in `sim.mode = "sampled"` (K-hat_p J qdot, "model"), and "sensor" is
/// refused.
fn from_scenario(s: &Scenario) -> Result<IivsController, CapiError> {
    let mut s = s.clone();
    match s.servo.image_velocity.unwrap_or_default() {
        // Only the cascade reads dy_c/dt; another form refuses the key set at all.
        ImageVelocityChoice::Auto if s.servo.form.is_cascade() => {
            s.servo.image_velocity = Some(ImageVelocityChoice::Model)
        }
        ImageVelocityChoice::Sensor if s.servo.form.is_cascade() => {
            return Err(CapiError::NeedsSensor)
        }
        _ => {}
    }
    let lp = iivs::sim::Plan::new(&s)?.closed_loop()?;
    Ok(IivsController {
        ctrl: lp.controller,
        message: Message::default(),
    })
}

/// The controller a scenario's TOML text builds, as `iivs simulate` builds it (its robot.urdf
/// relative to the working directory; the library's built-in URDFs by their bare names), into
/// `*out`. `servo.image_velocity = "auto"` is taken as "model" (a loop calling update is
/// sampled), and "sensor" (a simulator's perfect sensor) is refused.
///
/// # Safety
/// `toml` NULL or NUL-terminated; `out`, `message` as in `iivs_model_from_urdf_file`.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_from_scenario(
    toml: *const c_char,
    out: *mut *mut IivsController,
    message: *mut c_char,
    message_len: usize,
) -> IivsStatus {
    let f = || {
        // SAFETY: the caller's contract.
        let toml = unsafe { text(toml, "toml") }?;
        from_scenario(&Scenario::parse(toml, "scenario text", &[])?)
    };
    // SAFETY: the caller's contract.
    unsafe { construct(f, out, message, message_len) }
}

/// As [`iivs_controller_from_scenario`], from a scenario file (its relative paths from the
/// file's folder).
///
/// # Safety
/// As [`iivs_controller_from_scenario`], `path` in place of `toml`.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_from_scenario_file(
    path: *const c_char,
    out: *mut *mut IivsController,
    message: *mut c_char,
    message_len: usize,
) -> IivsStatus {
    let f = || {
        // SAFETY: the caller's contract.
        let path = unsafe { text(path, "path") }?;
        from_scenario(&Scenario::from_file(Path::new(path), &[])?)
    };
    // SAFETY: the caller's contract.
    unsafe { construct(f, out, message, message_len) }
}

impl IivsController {
    fn run(&mut self, f: impl FnOnce(&mut BoxedController) -> Result<(), CapiError>) -> IivsStatus {
        let r = guard(|| f(&mut self.ctrl));
        report(r, &mut self.message)
    }
}

/// Starts the controller at the first reading, which must carry a frame: the servo's
/// estimate and the reference model start there.
///
/// # Safety
/// `ctrl` NULL or live; `m` NULL or valid as [`IivsMeasurement`] says.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_reset(
    ctrl: *mut IivsController,
    m: *const IivsMeasurement,
) -> IivsStatus {
    // SAFETY: the caller's contract.
    let Some(c) = (unsafe { ctrl.as_mut() }) else {
        return IivsStatus::NullPointer;
    };
    c.run(|ctrl| {
        // SAFETY: the caller's contract.
        let m = unsafe { m.as_ref() }.ok_or(CapiError::Null("measurement"))?;
        // SAFETY: the caller's contract.
        let m = unsafe { m.read() }?;
        Ok(ctrl.reset(&m)?)
    })
}

/// One control step: advances the controller's states to the reading's time and writes the
/// command into `*command`. Allocates nothing. On failure `*command` is left as it was.
///
/// # Safety
/// `ctrl` NULL or live; `m` NULL or valid as [`IivsMeasurement`] says; `command` NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_update(
    ctrl: *mut IivsController,
    m: *const IivsMeasurement,
    command: *mut IivsCommand,
) -> IivsStatus {
    // SAFETY: the caller's contract.
    let Some(c) = (unsafe { ctrl.as_mut() }) else {
        return IivsStatus::NullPointer;
    };
    c.run(|ctrl| {
        // SAFETY: the caller's contract.
        let (m, out) = unsafe { (m.as_ref(), command.as_mut()) };
        let m = m.ok_or(CapiError::Null("measurement"))?;
        let out = out.ok_or(CapiError::Null("command"))?;
        // SAFETY: the caller's contract.
        let m = unsafe { m.read() }?;
        *out = match ctrl.update(&m)? {
            Command::Torque(v) => IivsCommand {
                kind: IivsCommandKind::Torque,
                value: v.into(),
            },
            Command::JointVelocity(v) => IivsCommand {
                kind: IivsCommandKind::JointVelocity,
                value: v.into(),
            },
        };
        Ok(())
    })
}

/// The desired image point y*_c of the last reset/update (the filtered curve (66)) into `y`
/// (2 doubles).
///
/// # Safety
/// `ctrl` NULL or live; `y` NULL or 2 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_desired(
    ctrl: *mut IivsController,
    y: *mut f64,
) -> IivsStatus {
    // SAFETY: the caller's contract.
    let Some(c) = (unsafe { ctrl.as_mut() }) else {
        return IivsStatus::NullPointer;
    };
    c.run(|ctrl| {
        let out = out_pair(y, "y")?;
        let d = ctrl.diagnostics().ystar_c;
        *out = [d.x, d.y];
        Ok(())
    })
}

/// The message of the controller's last failed call ("" after a success); valid until the
/// next call on `ctrl`. NULL for a NULL controller.
///
/// # Safety
/// `ctrl` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_last_error(ctrl: *const IivsController) -> *const c_char {
    // SAFETY: the caller's contract.
    unsafe { ctrl.as_ref() }.map_or(std::ptr::null(), |c| c.message.as_ptr())
}

/// Frees a controller (NULL is ignored).
///
/// # Safety
/// `ctrl` NULL or live, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn iivs_controller_free(ctrl: *mut IivsController) {
    // SAFETY: the caller's contract.
    unsafe { free(ctrl) }
}
