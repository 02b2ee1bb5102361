//! The cascade of Section IV on a redundant arm (issue 37): k > 2 joints in the plane, the
//! image task two-dimensional.
//!
//! # The law
//!
//! - The I&I servo (41)-(46), the desired trajectory (66), the reference model (26) and the
//!   sliding variable (28) are unchanged: they live in the image and the task plane, and
//!   `v_r` is a task velocity whatever the number of joints.
//! - The sliding-mode law (31)/(69) acts on the task dynamics seen through Khatib's
//!   dynamically consistent inverse ([`crate::task::RedundantTask`]):
//!   `F = F^ - K_D s - rho sigma(s)`, with `F^ = 0` or the nominal
//!   `F^ = Lambda^ ydd_r + mu^ + p^`.
//! - The joint torques are `tau = J^T F + N^T tau_0` with `N^T = I - J^T Jbar^T` and `tau_0` a
//!   posture law in the null space ([`PostureLaw`]: joint damping, attraction to a rest
//!   posture, joint-limit avoidance).
//!
//! Two forms: the continuous one ([`RedundantCascade::derivatives`] and
//! [`RedundantCascade::torque`], integrated with the plant by a simulator) and the sampled one
//! ([`RedundantCascade::reset`] and [`RedundantCascade::update`]: a robot's loop, one call per
//! tick, frames when they come), which also runs the implicit law of [`super::implicit`] on
//! `Lambda-hat` (stable for `alpha lambda_max(Lambda^-1 Lambda-hat) < 2`) and treats its
//! frames as the two-joint controller's discrete update does ([`super::watchdog`]: each frame's
//! capture stamp, latency compensation, which also carries the held frame between frames
//! with the joints' motion, the frame gate and the stale-frame watchdog with its safe hold;
//! [`RedundantCascade::set_frame_options`]).
//!
//! [`RedundantKinematic`] is the kinematic law of Section II-A / VI on a redundant
//! velocity-controlled arm: `qd = J^+_d v + (I - J^+ J) qd_0` with a damped pseudo-inverse.
//!
//! # What carries over from the paper and what is new
//!
//! With the plant's `Jbar` in place of the nominal one, `J^T F + N^T tau_0` gives the end
//! link `Lambda ydd + mu + p = F` whatever `tau_0`: the task dynamics have the structure of
//! (25) (`H -> Lambda`, `D yd + W -> mu + p`), the image loop sees (34) and the I&I analysis
//! of Section IV (Proposition 2, (47)-(62)) applies to it unchanged once `s -> 0`.
//!
//! New, and not in the paper's analysis:
//! - the nominal `N^` is not the plant's: `N^T tau_0` leaks the force
//!   `d_0 = Jbar^T N^T tau_0 = Lambda J (M^-1 - M^^-1) N^T tau_0` into the task, which rho has
//!   to cover (below); it vanishes when the plant is the nominal model scaled as a whole;
//! - `mu` holds the whole joint velocity, `mu = D yd + (Jbar^T C - Lambda dJ/dt) N qd`: the
//!   null-space motion couples into the task, and the skew-symmetry of `dH/dt - 2D` used after
//!   (30) is not available for `Lambda`. The bound below therefore covers all of `mu`, and
//!   `V = s^T Lambda s / 2` decreases outside the boundary layer when also
//!   `|dLambda/dt| < 2 min(K_D)` (checked along the runs of tests/redundant_cascade.rs, not
//!   guaranteed);
//! - the null-space dynamics (the posture) are not the paper's: they are stable for a
//!   damping `tau_0 = -K_d qd + ...` (the projected joint damping dissipates the null-space
//!   motion), which the tests measure.
//!
//! # rho of (32) for k joints
//!
//! With the plant's links the nominal ones scaled by factors `k_b` in `[1 - f, 1 + f]`, each
//! its own (all ten inertial parameters of a link together),
//! `(1 - f) M^ <= M <= (1 + f) M^` in the Loewner order (each link's share `M^_b` is positive
//! semi-definite), hence `(1 - f) Lambda^ <= Lambda <= (1 + f) Lambda^` and
//! `M^-1 = M^^-1/2 (I + E) M^^-1/2` with `|E| <= f / (1 - f)`. The rows of
//! `Lambda^1/2 J M^-1/2` are orthonormal, so `|Jbar^T x| <= |Lambda|^1/2 |M^-1|^1/2 |x|` for the
//! plant and the model alike. The plant's bias torque is `x = C qd + G = sum_b k_b x^_b` over
//! the links' shares `x^_b = C^_b qd + G^_b` ([`crate::task::LinkTerms`]), so
//! `|x| <= X = |x^| + f sum_b |x^_b|` and `|x - x^| <= f sum_b |x^_b|`. With
//! `S = (|Lambda^| |M^^-1|)^1/2`, `r = |ydd_r - dJ/dt qd|` and `z = |N^T tau_0|`:
//!
//! ```text
//! F^ = 0:       rho = (1 + f) |Lambda^| r + ((1 + f) / (1 - f))^1/2 S X + l + k_r
//! F^ nominal:   rho = f |Lambda^| r + 2 f / (1 - f) S X + f |Jbar^| sum_b |x^_b| + l + k_r
//! l = f (1 + f) / (1 - f) S z   (bounds the leak d_0)
//! ```
//!
//! (the task-space `Lambda ydd_r + mu + p = Lambda (ydd_r - dJ/dt qd) + Jbar^T x` bounded term
//! by term; for `F^` nominal `Jbar^T x - Jbar^^T x^ = (Jbar^T - Jbar^^T) x + Jbar^^T (x - x^)`
//! and `Jbar^T - Jbar^^T = (Lambda - Lambda^) J M^-1 + Lambda^ J (M^-1 - M^^-1)`, each part at
//! most `f / (1 - f) S`). With `f = 0` and `F^` nominal, rho is `k_r`.
//!
//! That is [`RhoTerms::Runtime`], from the nominal model at each state. [`RhoTerms::Bounds`]
//! takes norm bounds of the nominal joint-space model over the working range instead
//! ([`RedundantBounds`], given or derived by [`crate::task::derive_redundant_bounds`]) with the
//! kinematics, which are known: `M^ <= m_max I` gives `J M^^-1 J^T >= J J^T / m_max`, so
//! `|Lambda^| <= m_max / sigma_min(J)^2`; `|M^^-1| <= 1 / m_min`, so
//! `S <= (m_max / m_min)^1/2 / sigma_min(J)`, which bounds `|Jbar^|` too; `|x^| <= c |qd|^2 + g`
//! and `sum_b |x^_b| <= c_sum |qd|^2 + g_sum`. (For two joints this is the counterpart of
//! [`crate::task::Rho::NormBounds`], whose `|J^-1|` and joint-space reference it does not use:
//! the k-joint form has no `J^-1`.)

use nalgebra::{DVector, Vector2};

use super::controller::{check_reading, ControllerError, Desired, VisualCore, VisualState};
use super::error::{finite, positive, ControlError};
use super::ii_servo::{Form, IiOptions, IiServo, ServoInputRates};
use super::image_velocity::{camera_estimate, ImageVelocity};
use super::inner_law::implicit_law_force;
use super::measurement::{Frame, Measurement};
use super::sliding_mode::{ReferenceModel, RobustLaw, Smoothing};
use super::watchdog::{hold_torque, FrameEvent, FrameGuard, FrameOptions};
use crate::task::{DerivedBounds, NominalLaw, RedundantState, RedundantTask, RedundantWorkspace};

/// The null-space posture law `tau_0 = -k_d qd - k_p (q - q_rest) + tau_limits(q)`, with
/// `tau_limits` a spring of stiffness `limit_gain` pushing each joint back from within
/// `limit_margin` of its limits (zero farther in).
#[derive(Debug, Clone, PartialEq)]
pub struct PostureLaw {
    rest: DVector<f64>,
    stiffness: f64,
    damping: f64,
    limits: Vec<(f64, f64)>,
    limit_margin: f64,
    limit_gain: f64,
}

impl PostureLaw {
    /// Attraction to `rest` with stiffness `stiffness` (N m/rad, >= 0) and joint damping
    /// `damping` (N m s/rad, > 0); no limit avoidance until [`PostureLaw::with_limits`].
    pub fn new(rest: DVector<f64>, stiffness: f64, damping: f64) -> Result<Self, ControlError> {
        if !(finite("posture stiffness", stiffness)? >= 0.0) {
            return Err(ControlError::Negative {
                name: "posture stiffness",
                value: stiffness,
            });
        }
        positive("posture damping", damping)?;
        for &x in rest.iter() {
            finite("rest posture", x)?;
        }
        Ok(Self {
            rest,
            stiffness,
            damping,
            limits: Vec::new(),
            limit_margin: 0.0,
            limit_gain: 0.0,
        })
    }

    /// Adds the joint-limit spring: within `margin` (rad, > 0) of a limit of `limits` (one
    /// `(lower, upper)` per joint) the torque `gain (margin - distance)` pushes the joint away.
    pub fn with_limits(
        mut self,
        limits: Vec<(f64, f64)>,
        margin: f64,
        gain: f64,
    ) -> Result<Self, ControlError> {
        self.limit_margin = positive("limit margin", margin)?;
        self.limit_gain = positive("limit gain", gain)?;
        self.limits = limits;
        Ok(self)
    }

    /// The rest posture.
    pub fn rest(&self) -> &DVector<f64> {
        &self.rest
    }

    /// The joint damping `k_d` (N m s/rad).
    pub fn damping(&self) -> f64 {
        self.damping
    }

    /// `tau_0(q, qd)`.
    pub fn torque(&self, q: &DVector<f64>, qd: &DVector<f64>) -> DVector<f64> {
        let mut tau = -qd * self.damping - (q - &self.rest) * self.stiffness;
        for (i, &(lo, hi)) in self.limits.iter().enumerate().take(q.len()) {
            let m = self.limit_margin;
            let push = (lo + m - q[i]).max(0.0) - (q[i] - (hi - m)).max(0.0);
            tau[i] += self.limit_gain * push;
        }
        tau
    }

    /// `|q - q_rest|`.
    pub fn posture_error(&self, q: &DVector<f64>) -> f64 {
        (q - &self.rest).norm()
    }
}

/// The parameters of a [`RedundantCascade`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RedundantOptions {
    /// The I&I servo; its form must be [`Form::Cascade`] (lambda of (26)).
    pub servo: IiOptions,
    /// K_D, epsilon and the smoothing of (31)/(69) (the implicit law in the sampled form only,
    /// with `period`).
    pub law: RobustLaw,
    /// `F^`: zero or the nominal task model's.
    pub nominal: NominalLaw,
    /// The fraction `f` (in [0, 1)) the plant's links may differ from the nominal model by.
    pub fraction: f64,
    /// `k_r` of (32).
    pub k_r: f64,
    /// Where rho's nominal magnitudes come from: the model at each state or norm bounds.
    pub terms: RhoTerms,
    /// The sampled form's period T (s): required by [`Smoothing::Implicit`], which only the
    /// sampled form ([`RedundantCascade::update`]) runs.
    pub period: Option<f64>,
}

/// What the last [`RedundantCascade::torque`] computed.
#[derive(Debug, Clone, PartialEq)]
pub struct RedundantDiagnostics {
    pub y: Vector2<f64>,
    pub e_c: Vector2<f64>,
    pub v_r: Vector2<f64>,
    pub s: Vector2<f64>,
    pub rho: f64,
    pub force: Vector2<f64>,
    /// `tau_0` and its null-space part `N^T tau_0`.
    pub tau0: DVector<f64>,
    pub null_torque: DVector<f64>,
    pub torque: DVector<f64>,
    /// The smallest singular value of `J`.
    pub sigma_min: f64,
    /// The smallest eigenvalue of the nominal `Lambda-hat` (the sampled explicit law's
    /// stability number `T (rho / epsilon + k_d) / lambda_min(Lambda-hat)` reads it).
    pub lambda_min: f64,
    /// The sampled form's frames ([`RedundantCascade::set_frame_options`]): whether the
    /// stale-frame watchdog holds the arm, the frames dropped at the gate since the reset, and
    /// the age (s) of the newest valid frame's capture (infinite before the first).
    pub watchdog: bool,
    pub outliers: u64,
    pub frame_age: f64,
    /// Whether the sampled form's torques were clipped at
    /// [`RedundantCascade::set_torque_limits`] (`torque` is the clipped command).
    pub saturated: bool,
}

/// The cascade on a redundant arm (see the module docs), in continuous form: a simulator
/// integrates [`RedundantCascade::derivatives`] with the plant and applies
/// [`RedundantCascade::torque`]. The state is the cascade's [`VisualState`].
#[derive(Debug)]
pub struct RedundantCascade {
    task: RedundantTask,
    ws: RedundantWorkspace,
    core: VisualCore,
    reference_model: ReferenceModel,
    law: RobustLaw,
    nominal: NominalLaw,
    bound: RedundantRho,
    posture: PostureLaw,
    diag: RedundantDiagnostics,
    /// The sampled form's period (the implicit law's T).
    period: Option<f64>,
    /// The joint angles at which the watchdog engaged (its hold's set point).
    hold_at: Option<DVector<f64>>,
    /// The sampled form's torque limits (N m, k of them; infinite: none).
    torque_limit: DVector<f64>,
}

/// rho of (32) for k joints (see the module docs): the law `F^`, the fraction `f`, `k_r` and
/// where the nominal model's magnitudes come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RedundantRho {
    pub nominal: NominalLaw,
    pub fraction: f64,
    pub k_r: f64,
    pub terms: RhoTerms,
}

/// Where [`RedundantRho`] takes the nominal model's magnitudes from (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RhoTerms {
    /// The nominal model's own at each state, link by link (the tightest).
    #[default]
    Runtime,
    /// Norm bounds of the nominal joint-space model over the working range, with the
    /// kinematics at each state.
    Bounds(RedundantBounds),
}

/// Norm bounds of a k-joint task's nominal joint-space model over its working range:
/// `m_min I <= M^(q) <= m_max I`, `|C^(q, qd)| <= c_max |qd|`, `|G^(q)| <= g_max`, and the
/// per-link sums `sum_b |C^_b(q, qd)| <= c_sum_max |qd|`, `sum_b |G^_b(q)| <= g_sum_max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RedundantBounds {
    pub m_max: f64,
    pub m_min: f64,
    pub c_max: f64,
    pub g_max: f64,
    pub c_sum_max: f64,
    pub g_sum_max: f64,
}

impl RedundantBounds {
    /// The bounds [`crate::task::derive_redundant_bounds`] found (margin included).
    pub fn derived(b: &DerivedBounds) -> Self {
        Self {
            m_max: b.m_max,
            m_min: b.m_min,
            c_max: b.c_max,
            g_max: b.g_max,
            c_sum_max: b.c_sum_max,
            g_sum_max: b.g_sum_max,
        }
    }

    /// Given bounds, `c_max` and `g_max` read as bounds on the per-link sums (which bound the
    /// plain norms too), as [`crate::task::Rho::NormBounds`] reads them. Each must be finite and
    /// positive (`m_min`, `m_max` > 0, `c_max`, `g_max` >= 0, `m_min <= m_max`).
    pub fn given(m_max: f64, m_min: f64, c_max: f64, g_max: f64) -> Result<Self, ControlError> {
        positive("m_max", m_max)?;
        positive("m_min", m_min)?;
        for (name, v) in [("c_max", c_max), ("g_max", g_max)] {
            if !(finite(name, v)? >= 0.0) {
                return Err(ControlError::Negative { name, value: v });
            }
        }
        if m_min > m_max {
            return Err(ControlError::Negative {
                name: "m_max - m_min",
                value: m_max - m_min,
            });
        }
        Ok(Self {
            m_max,
            m_min,
            c_max,
            g_max,
            c_sum_max: c_max,
            g_sum_max: g_max,
        })
    }
}

/// The nominal model's magnitudes rho needs at one state (see the module docs).
struct Magnitudes {
    /// `|Lambda^|`, `S`, `|Jbar^|`, `|x^|` and `sum_b |x^_b|` (or their bounds).
    lambda: f64,
    s: f64,
    j_bar: f64,
    x: f64,
    x_sum: f64,
}

impl RedundantCascade {
    /// The controller on the nominal task `task`, tracking `desired`, with the posture law
    /// `posture` in the null space.
    pub fn new(
        task: RedundantTask,
        desired: Desired,
        o: RedundantOptions,
        posture: PostureLaw,
    ) -> Result<Self, ControllerError> {
        let lambda = match o.servo.form {
            Form::Cascade { lambda } => lambda,
            Form::Kinematic => return Err(ControlError::WrongForm.into()),
        };
        if o.law.smoothing() == Smoothing::Implicit && o.period.is_none() {
            return Err(ControlError::ImplicitNeedsPeriod.into());
        }
        if let Some(t) = o.period {
            positive("period", t)?;
        }
        if !(finite("fraction", o.fraction)? >= 0.0 && o.fraction < 1.0) {
            return Err(ControlError::Negative {
                name: "fraction (in [0, 1))",
                value: o.fraction,
            }
            .into());
        }
        if !(finite("k_r", o.k_r)? >= 0.0) {
            return Err(ControlError::Negative {
                name: "k_r",
                value: o.k_r,
            }
            .into());
        }
        if posture.rest.len() != task.k() {
            return Err(ControllerError::Task(crate::task::TaskError::WrongLength {
                what: "rest posture",
                expected: task.k(),
                got: posture.rest.len(),
            }));
        }
        let servo = IiServo::new(o.servo)?;
        let k = task.k();
        let diag = RedundantDiagnostics {
            y: Vector2::zeros(),
            e_c: Vector2::zeros(),
            v_r: Vector2::zeros(),
            s: Vector2::zeros(),
            rho: 0.0,
            force: Vector2::zeros(),
            tau0: DVector::zeros(k),
            null_torque: DVector::zeros(k),
            torque: DVector::zeros(k),
            sigma_min: 0.0,
            lambda_min: 0.0,
            watchdog: false,
            outliers: 0,
            frame_age: f64::INFINITY,
            saturated: false,
        };
        Ok(Self {
            ws: task.workspace(),
            task,
            core: VisualCore::new(servo, desired, ImageVelocity::Model, 0),
            reference_model: ReferenceModel::new(lambda)?,
            law: o.law,
            nominal: o.nominal,
            bound: RedundantRho {
                nominal: o.nominal,
                fraction: o.fraction,
                k_r: o.k_r,
                terms: o.terms,
            },
            posture,
            diag,
            period: o.period,
            hold_at: None,
            torque_limit: DVector::repeat(k, f64::INFINITY),
        })
    }

    /// The sampled form's torque limits (N m, one per joint, each > 0; infinite for none, the
    /// default): [`RedundantCascade::update`] clips its torques at them and, as the two-joint
    /// discrete update, holds theta-hat and y_m over a period whose command was clipped
    /// (anti-windup: the servo does not adapt to a motion the arm could not make). The
    /// continuous form's [`RedundantCascade::torque`] is not clipped (its simulator clips).
    pub fn set_torque_limits(&mut self, limits: &DVector<f64>) -> Result<(), ControllerError> {
        if limits.len() != self.task.k() {
            return Err(ControllerError::Task(crate::task::TaskError::WrongLength {
                what: "torque limits",
                expected: self.task.k(),
                got: limits.len(),
            }));
        }
        if let Some(&value) = limits.iter().find(|l| !(**l > 0.0)) {
            return Err(ControlError::NotPositive {
                name: "torque_limit",
                value,
            }
            .into());
        }
        self.torque_limit = limits.clone();
        Ok(())
    }

    /// The sampled form's torque limits (see [`RedundantCascade::set_torque_limits`]).
    pub fn torque_limits(&self) -> &DVector<f64> {
        &self.torque_limit
    }

    /// How the sampled form treats its frames, as the two-joint controller's discrete update
    /// ([`super::watchdog`]): latency compensation (the image point predicted from the frame's
    /// capture stamp to the tick, and the held frame carried between frames, by
    /// `K-hat_p (y(q(t)) - y(q(stamp)))` with the nominal task position `y(q)`), the frame gate
    /// and the stale-frame watchdog, whose hold is `tau = G-hat(q) + diag(M-hat(q)) (w^2 (q_h -
    /// q) - 2 w qdot)` about the angles `q_h` of the engagement. From the next
    /// [`RedundantCascade::reset`]; the default is the paper's (every frame at face value).
    pub fn set_frame_options(&mut self, o: FrameOptions) -> Result<(), ControllerError> {
        o.check()?;
        self.core.guard = FrameGuard::new(o);
        self.hold_at = None;
        Ok(())
    }

    /// The frame options (see [`RedundantCascade::set_frame_options`]).
    pub fn frame_options(&self) -> FrameOptions {
        self.core.guard.options
    }

    /// The nominal task.
    pub fn task(&self) -> &RedundantTask {
        &self.task
    }

    /// The posture law.
    pub fn posture(&self) -> &PostureLaw {
        &self.posture
    }

    /// What the last [`RedundantCascade::torque`] computed.
    pub fn diagnostics(&self) -> &RedundantDiagnostics {
        &self.diag
    }

    /// The default initial state at time `t` for the first frame's image point `y_c`, the end
    /// link at `y` (y^*_c = r(t), the filters at their inputs, y_m = y, theta-hat(0)).
    pub fn initial_state(&self, t: f64, y_c: &Vector2<f64>, y: &Vector2<f64>) -> VisualState {
        let ystar = self.core.desired.initial_state(t);
        VisualState {
            ystar_c: ystar,
            ii: self.core.servo.initial_state(y_c, &ystar),
            y_m: *y,
            y_c_filter: *y_c,
        }
    }

    /// dx/dt of the controller's state at time `t`, state `x` and image point `y_c`: (66),
    /// (4), (11), (43) and (26).
    pub fn derivatives(&self, t: f64, x: &VisualState, y_c: &Vector2<f64>) -> VisualState {
        let lambda = self.reference_model.lambda();
        self.core.derivatives(t, x, y_c, Some(lambda))
    }

    /// The sampled form's first reading (a robot's loop: joint readings every tick, camera
    /// frames when they come): the state set to [`RedundantCascade::initial_state`] for the
    /// first frame's image point `y_c` at time `t`, the end link at the nominal `y(q)`.
    pub fn reset(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        y_c: &Vector2<f64>,
    ) -> Result<(), ControllerError> {
        let y = self.task.position(&mut self.ws, q)?;
        self.hold_at = None;
        self.core.reset(
            &reading(
                t,
                Some(Frame {
                    y_c: *y_c,
                    stamp: t,
                }),
            ),
            &y,
        )?;
        self.core.guard_diagnostics(t);
        self.copy_frame_diagnostics();
        Ok(())
    }

    /// One tick of the sampled form: the state integrated from the previous reading to `t`
    /// with that period's image point held (RK4, steps of at most 0.25 / the fastest of the
    /// controller's rates, as the two-joint discrete update), the new frame `frame` (if one
    /// came) taken, and the torques of [`RedundantCascade::torque`] at `t`, to hold until the
    /// next tick. The sliding-mode law is the continuous one (boundary layer or tanh) sampled:
    /// the implicit law is the two-joint controller's. [`RedundantCascade::reset`] first.
    pub fn update(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        frame: Option<&Vector2<f64>>,
    ) -> Result<&DVector<f64>, ControllerError> {
        let frame = frame.map(|y_c| Frame {
            y_c: *y_c,
            stamp: t,
        });
        self.update_stamped(t, q, qd, frame)
    }

    /// [`RedundantCascade::update`] with the frame's capture stamp (at or before `t`: a camera
    /// delivers late), which latency compensation and the watchdog read
    /// ([`RedundantCascade::set_frame_options`]). While the watchdog holds, the torques are its
    /// hold's and the controller's states stand still; the first valid frame after resumes
    /// the servo re-initialised from it.
    pub fn update_stamped(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        frame: Option<Frame>,
    ) -> Result<&DVector<f64>, ControllerError> {
        let m = reading(t, frame);
        check_reading(&m)?;
        self.check_gap(t)?;
        let y = self.task.position(&mut self.ws, q)?;
        let lambda = self.reference_model.lambda();
        let a = self.core.advance(&m, Some(lambda), &y)?;
        if a.event == FrameEvent::Engaged {
            self.hold_at = Some(q.clone());
        }
        self.core.guard_diagnostics(t);
        let holding = self.core.guard.engaged;
        if holding {
            self.hold(q, qd, &a.y_c)?;
        } else {
            let x = VisualState::from_slice(&self.core.x);
            self.law_torque(t, &x, q, qd, &a.y_c)?;
        }
        self.copy_frame_diagnostics();
        let mut saturated = false;
        for (tau, limit) in self.diag.torque.iter_mut().zip(self.torque_limit.iter()) {
            let clipped = tau.clamp(-limit, *limit);
            saturated |= clipped != *tau;
            *tau = clipped;
        }
        self.diag.saturated = saturated;
        // Anti-windup over the next period (the hold's clip holds nothing: no state moves).
        self.core.saturated_last = saturated && !holding;
        Ok(&self.diag.torque)
    }

    /// The watchdog's safe hold at `(q, qd)` (see [`RedundantCascade::set_frame_options`]):
    /// the diagnostics keep the servo's last values but for the image error, the torques and
    /// the frame flags.
    fn hold(
        &mut self,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        y_c: &Vector2<f64>,
    ) -> Result<(), ControllerError> {
        let w = self.core.guard.options.hold_bandwidth;
        let q_h = self.hold_at.as_ref().unwrap_or(q);
        let st = self.task.evaluate(&mut self.ws, q, qd)?;
        let torque = DVector::from_fn(q.len(), |i, _| {
            hold_torque(st.g[i], st.m[(i, i)], q_h[i], q[i], qd[i], w)
        });
        if !torque.iter().all(|v| v.is_finite()) {
            return Err(ControllerError::NonFiniteLaw("hold torque"));
        }
        let ystar_c = VisualState::from_slice(&self.core.x).ystar_c;
        let d = &mut self.diag;
        d.e_c = y_c - ystar_c;
        d.tau0.fill(0.0);
        d.null_torque.fill(0.0);
        d.torque = torque;
        Ok(())
    }

    /// The frame flags the visual core keeps into the k-joint diagnostics.
    fn copy_frame_diagnostics(&mut self) {
        let core = &self.core.diag;
        (self.diag.watchdog, self.diag.outliers, self.diag.frame_age) =
            (core.watchdog, core.outliers, core.frame_age);
    }

    /// The implicit law steps over its declared period: a gap to the previous reading outside
    /// [T / 2, 2 T] is refused ([`ControllerError::PeriodMismatch`]; a gap of 0 recomputes), as
    /// in the two-joint controller.
    fn check_gap(&self, t: f64) -> Result<(), ControllerError> {
        let implicit = self.law.smoothing() == Smoothing::Implicit;
        let (Some(period), true, Some(prev)) = (self.period, implicit, self.core.previous) else {
            return Ok(());
        };
        let gap = t - prev.t;
        if gap > 0.0 && !(0.5 * period..=2.0 * period).contains(&gap) {
            return Err(ControllerError::PeriodMismatch { t, gap, period });
        }
        Ok(())
    }

    /// The sampled form's state (after [`RedundantCascade::update`]).
    pub fn sampled_state(&self) -> VisualState {
        VisualState::from_slice(&self.core.x)
    }

    /// Replaces the sampled form's state (initial conditions other than
    /// [`RedundantCascade::reset`]'s defaults: call it after `reset`).
    pub fn set_sampled_state(&mut self, x: &VisualState) {
        self.core.x.copy_from_slice(&x.to_array());
    }

    /// The joint torques `tau = J^T F + N^T tau_0` at time `t`, state `x`, joint reading
    /// `(q, qd)` and image point `y_c` (see the module docs): the continuous form. The
    /// implicit law is the sampled form's ([`RedundantCascade::update`]) and is refused here
    /// ([`ControlError::ImplicitIsSampled`]).
    pub fn torque(
        &mut self,
        t: f64,
        x: &VisualState,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        y_c: &Vector2<f64>,
    ) -> Result<&DVector<f64>, ControllerError> {
        if self.law.smoothing() == Smoothing::Implicit {
            return Err(ControlError::ImplicitIsSampled.into());
        }
        self.law_torque(t, x, q, qd, y_c)
    }

    /// [`RedundantCascade::torque`] of either form: the implicit law over `self.period`.
    fn law_torque(
        &mut self,
        t: f64,
        x: &VisualState,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        y_c: &Vector2<f64>,
    ) -> Result<&DVector<f64>, ControllerError> {
        let st = self.task.evaluate(&mut self.ws, q, qd)?;
        let (input, d) = self.core.servo_input(t, x, y_c);
        let servo = &self.core.servo;
        let v_r = servo.output(&x.ii, &input);
        let rates = ServoInputRates {
            y_c_dot: camera_estimate(&x.ii.theta_hat) * st.yd,
            ystar_c_ddot: d.y_ddot,
        };
        let v_r_dot = servo.output_rate(&x.ii, &input, &rates);
        let sl = self
            .reference_model
            .sliding(&st.y, &st.yd, &x.y_m, &v_r, &v_r_dot);
        // With F^ nominal, G^'s null-space part too (J^T p^ holds only its task part).
        let mut tau0 = self.posture.torque(q, qd);
        if self.nominal == NominalLaw::Model {
            tau0 += &st.g;
        }
        let null_torque = st.null_space_torque(&tau0);
        let f_hat = match self.nominal {
            NominalLaw::Zero => Vector2::zeros(),
            NominalLaw::Model => st.lambda * sl.yr_ddot + st.mu + st.p,
        };
        let rho = self.bound.value(st, &sl.yr_ddot, null_torque.norm());
        let force = match (self.law.smoothing(), self.period) {
            // The implicit law with H-hat -> Lambda-hat: inside the ball the loop's map is
            // I - alpha Lambda^-1 Lambda-hat, stable for alpha lambda_max(Lambda^-1
            // Lambda-hat) < 2, which (1 - f) Lambda-hat <= Lambda bounds by alpha / (1 - f).
            (Smoothing::Implicit, Some(period)) => {
                let indefinite =
                    || ControllerError::NonFiniteLaw("Lambda-hat + T K_D (not positive definite)");
                implicit_law_force(
                    &self.law, &st.lambda, &f_hat, &sl.s, rho, period, indefinite,
                )?
            }
            _ => self.law.force(&f_hat, &sl.s, rho),
        };
        let torque = st.j.tr_mul(&force) + &null_torque;
        if !torque.iter().all(|v| v.is_finite()) {
            return Err(ControllerError::NonFiniteLaw("torque"));
        }
        self.diag = RedundantDiagnostics {
            y: st.y,
            e_c: y_c - d.y,
            v_r,
            s: sl.s,
            rho,
            force,
            sigma_min: st.sigma_min,
            lambda_min: st.lambda.symmetric_eigenvalues().min(),
            tau0,
            null_torque,
            torque,
            watchdog: self.core.diag.watchdog,
            outliers: self.core.diag.outliers,
            frame_age: self.core.diag.frame_age,
            saturated: false,
        };
        Ok(&self.diag.torque)
    }
}

/// The reading the visual core takes in the sampled form: the time and the frame (the core
/// reads no joint of a two-joint reading; the k joints go to the law).
fn reading(t: f64, frame: Option<Frame>) -> Measurement {
    let m = Measurement::joints(t, Vector2::zeros(), Vector2::zeros());
    match frame {
        Some(f) => m.with_frame(f.y_c, f.stamp),
        None => m,
    }
}

impl RedundantRho {
    /// rho of (32) for k joints (see the module docs) at the nominal state `st`, reference
    /// acceleration `ydd_r` and `|N^T tau_0| = z`.
    pub fn value(&self, st: &RedundantState, ydd_r: &Vector2<f64>, z: f64) -> f64 {
        let f = self.fraction;
        let r = (ydd_r - &st.jdot * &st.qd).norm();
        let m = self.magnitudes(st);
        let spread = (1.0 + f) / (1.0 - f);
        let x_plant = m.x + f * m.x_sum;
        let leak = f * spread * m.s * z;
        match self.nominal {
            NominalLaw::Zero => {
                (1.0 + f) * m.lambda * r + spread.sqrt() * m.s * x_plant + leak + self.k_r
            }
            NominalLaw::Model => {
                f * m.lambda * r
                    + 2.0 * f / (1.0 - f) * m.s * x_plant
                    + f * m.j_bar * m.x_sum
                    + leak
                    + self.k_r
            }
        }
    }

    fn magnitudes(&self, st: &RedundantState) -> Magnitudes {
        match self.terms {
            RhoTerms::Runtime => {
                let lambda = spectral_norm_sym(&st.lambda);
                let m_inv = st.m_inv.symmetric_eigenvalues().amax();
                let links = &st.links;
                Magnitudes {
                    lambda,
                    s: (lambda * m_inv).sqrt(),
                    j_bar: st.j_bar_norm(),
                    x: (&st.c * &st.qd + &st.g).norm(),
                    x_sum: (0..links.len())
                        .map(|b| links.bias_torque(b, &st.qd).norm())
                        .sum(),
                }
            }
            RhoTerms::Bounds(b) => {
                let lambda = b.m_max / (st.sigma_min * st.sigma_min);
                let s = (lambda / b.m_min).sqrt();
                let qd2 = st.qd.norm_squared();
                Magnitudes {
                    lambda,
                    s,
                    j_bar: s,
                    x: b.c_max * qd2 + b.g_max,
                    x_sum: b.c_sum_max * qd2 + b.g_sum_max,
                }
            }
        }
    }
}

/// The spectral norm of a symmetric 2 x 2 matrix.
fn spectral_norm_sym(a: &nalgebra::Matrix2<f64>) -> f64 {
    a.symmetric_eigenvalues().amax()
}

/// The kinematic law on a redundant velocity-controlled arm (Section II-A, VI, issue 37 item
/// 3): the I&I servo's task velocity `v` of (24) mapped to joint velocities by the damped
/// pseudo-inverse, plus motion in the null space:
///
/// ```text
/// qd = J^+_d v + (I - J^+ J) qd_0,   J^+_d = J^T (J J^T + d^2 I)^-1,   J^+ = J^T (J J^T)^-1
/// ```
///
/// `d` (m/rad) trades accuracy for bounded joint speeds near singular postures (`d = 0` is the
/// pseudo-inverse); the projector uses the exact `J^+`, so `J (I - J^+ J) = 0` and the null-space
/// motion `qd_0` (the posture law's [`PostureLaw::torque`] at zero joint velocity, read as a
/// velocity: gains in 1/s) leaves the end link's velocity alone. For k = 2 and `d = 0` this is
/// the paper's `qd = J^-1 v`.
#[derive(Debug)]
pub struct RedundantKinematic {
    task: RedundantTask,
    ws: RedundantWorkspace,
    core: VisualCore,
    damping: f64,
    posture: PostureLaw,
}

impl RedundantKinematic {
    /// The law on the nominal task `task`, tracking `desired`, with the servo `servo` (form
    /// [`Form::Kinematic`]), damping `d` >= 0 and the null-space motion of `posture`.
    pub fn new(
        task: RedundantTask,
        desired: Desired,
        servo: IiOptions,
        damping: f64,
        posture: PostureLaw,
    ) -> Result<Self, ControllerError> {
        if servo.form != Form::Kinematic {
            return Err(ControlError::WrongForm.into());
        }
        if !(finite("damping", damping)? >= 0.0) {
            return Err(ControlError::Negative {
                name: "damping",
                value: damping,
            }
            .into());
        }
        let servo = IiServo::new(servo)?;
        Ok(Self {
            ws: task.workspace(),
            task,
            core: VisualCore::new(servo, desired, ImageVelocity::Model, 0),
            damping,
            posture,
        })
    }

    /// The nominal task.
    pub fn task(&self) -> &RedundantTask {
        &self.task
    }

    /// The default initial state at time `t` for the first frame's image point `y_c`.
    pub fn initial_state(&self, t: f64, y_c: &Vector2<f64>) -> VisualState {
        let ystar = self.core.desired.initial_state(t);
        VisualState {
            ystar_c: ystar,
            ii: self.core.servo.initial_state(y_c, &ystar),
            y_m: Vector2::zeros(),
            y_c_filter: *y_c,
        }
    }

    /// dx/dt of the state: (66), (4), (11), (13).
    pub fn derivatives(&self, t: f64, x: &VisualState, y_c: &Vector2<f64>) -> VisualState {
        self.core.derivatives(t, x, y_c, None)
    }

    /// The task velocity `v` of (24) at time `t`, state `x` and image point `y_c`.
    pub fn task_velocity(&self, t: f64, x: &VisualState, y_c: &Vector2<f64>) -> Vector2<f64> {
        let (input, _) = self.core.servo_input(t, x, y_c);
        self.core.servo.output(&x.ii, &input)
    }

    /// The joint-velocity command `J^+_d v + (I - J^+ J) qd_0` at `q` (see the type's docs).
    pub fn joint_velocity(
        &mut self,
        t: f64,
        x: &VisualState,
        q: &DVector<f64>,
        y_c: &Vector2<f64>,
    ) -> Result<DVector<f64>, ControllerError> {
        let v = self.task_velocity(t, x, y_c);
        let k = self.task.k();
        let st = self.task.evaluate(&mut self.ws, q, &DVector::zeros(k))?;
        let qd0 = self.posture.torque(q, &DVector::zeros(k));
        let (motion, null) = damped_motion(&st.j, self.damping, &v, &qd0)?;
        let qd = motion + null;
        if !qd.iter().all(|v| v.is_finite()) {
            return Err(ControllerError::NonFiniteLaw("joint velocity"));
        }
        Ok(qd)
    }
}

/// `(J^+_d v, (I - J^+ J) qd_0)` for a 2 x k `J` of rank 2 (see [`RedundantKinematic`]).
pub fn damped_motion(
    j: &nalgebra::Matrix2xX<f64>,
    damping: f64,
    v: &Vector2<f64>,
    qd0: &DVector<f64>,
) -> Result<(DVector<f64>, DVector<f64>), ControllerError> {
    let jjt: nalgebra::Matrix2<f64> = j * j.transpose();
    let singular = ControllerError::NonFiniteLaw("(J J^T)^-1");
    let damped = (jjt + nalgebra::Matrix2::identity() * damping * damping)
        .try_inverse()
        .ok_or(singular.clone())?;
    let exact = jjt.try_inverse().ok_or(singular)?;
    let motion = j.tr_mul(&(damped * v));
    let null = qd0 - j.tr_mul(&(exact * (j * qd0)));
    Ok((motion, null))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn posture_law_is_damping_attraction_and_limit_springs() {
        let rest = DVector::from_vec(vec![0.1, -0.2, 0.3]);
        let law = PostureLaw::new(rest.clone(), 4.0, 2.0).unwrap();
        let (q, qd) = (
            DVector::from_vec(vec![0.5, -0.2, 0.0]),
            DVector::from_vec(vec![1.0, 0.0, -1.0]),
        );
        let tau = law.torque(&q, &qd);
        let expect = DVector::from_vec(vec![-2.0 - 4.0 * 0.4, 0.0, 2.0 + 4.0 * 0.3]);
        assert!((tau - expect).norm() < 1e-15);
        assert!((law.posture_error(&q) - 0.5).abs() < 1e-15);
        // Within 0.2 of the upper limit 0.6 of joint 0: pushed back by 10 (0.2 - 0.1).
        let limited = law
            .with_limits(vec![(-1.0, 0.6), (-1.0, 1.0), (-1.0, 1.0)], 0.2, 10.0)
            .unwrap();
        let still = DVector::zeros(3);
        let at = DVector::from_vec(vec![0.5, -0.9, 0.3]);
        let tau = limited.torque(&at, &still);
        assert!((tau[0] - (-4.0 * 0.4 - 10.0 * 0.1)).abs() < 1e-12);
        assert!((tau[1] - (-4.0 * -0.7 + 10.0 * 0.1)).abs() < 1e-12);
        assert!(tau[2].abs() < 1e-15);
        assert!(PostureLaw::new(rest.clone(), -1.0, 2.0).is_err());
        assert!(PostureLaw::new(rest.clone(), 1.0, 0.0).is_err());
        let law = PostureLaw::new(rest, 1.0, 1.0).unwrap();
        assert!(law.with_limits(vec![], 0.0, 1.0).is_err());
    }
}
