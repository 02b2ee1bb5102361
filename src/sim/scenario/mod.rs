//! TOML scenarios: every number of the paper's experiments as a field. Unknown keys are errors;
//! `--set KEY=VALUE` overrides any field before validation.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use crate::ode::IntegratorKind;
pub use experiment::{ExperimentSection, PinholeSection};
pub use plant::PlantSection;
pub use redundant::{AnyScenario, PostureSection, RedundantScenario};
pub use sensor::{SensorPlan, SensorSection};

mod experiment;
mod frames;
mod inert;
pub mod keys;
mod plant;
pub mod redundant;
mod sensor;
mod validate;
mod whole;

/// The embedded default scenario: the paper's Section V (`scenarios/paper_section5.toml`).
pub const DEFAULT_SCENARIO: &str = include_str!("../../../scenarios/paper_section5.toml");

/// URDFs shipped inside the binary, found by file name when a path does not resolve.
const BUILTIN_URDFS: [(&str, &str); 2] = [
    (
        "two_link_planar.urdf",
        include_str!("../../../robots/two_link_planar.urdf"),
    ),
    (
        "zebra_zero.urdf",
        include_str!("../../../robots/zebra_zero.urdf"),
    ),
];

/// Why a scenario cannot be used. Each names the key.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{origin}: {message}")]
    Toml { origin: String, message: String },
    #[error("--set {0}: expected KEY=VALUE")]
    SetSyntax(String),
    #[error("--set {key}: {reason}")]
    SetKey { key: String, reason: String },
    #[error("{key}: {reason}")]
    Invalid { key: String, reason: String },
    #[error("{key}: cannot find '{path}' (looked in {looked})")]
    UrdfNotFound {
        key: String,
        path: String,
        looked: String,
    },
    #[error("{key}: cannot read {path}: {source}")]
    UrdfIo {
        key: String,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write the run's rows: {0}")]
    Output(std::io::Error),
}

/// The most points a grid over two axes may hold: `robust.rho.grid` squared, and the CLI's
/// `iivs bounds --grid` and `iivs check --grid` squared.
pub const MAX_GRID_POINTS: f64 = 4e6;

/// Why `n` of `what` is refused (more than `limit`), if it is.
pub fn too_many(what: &str, n: f64, limit: f64) -> Option<String> {
    (n > limit).then(|| format!("{what} = {n:.3e}, more than the {limit:.0e} a run may take"))
}

/// Why a grid of `per_axis` points on each of two axes is refused, if it is.
pub fn grid_too_large(per_axis: usize) -> Option<String> {
    too_many("grid points", (per_axis as f64).powi(2), MAX_GRID_POINTS)
}

pub(crate) fn invalid(key: &str, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        key: key.to_string(),
        reason: reason.into(),
    }
}

/// An error of the models or laws built from the value at `key`; a planarity refusal says
/// which keys relax it.
pub(crate) fn model_error(key: &str, e: impl std::fmt::Display) -> ScenarioError {
    let text = e.to_string();
    // A planarity refusal says which key relaxes it.
    let hint = if text.contains("not planar-projectable") {
        " (relax with robot.planar_angle_tolerance or robot.planar_distance_tolerance)"
    } else {
        ""
    };
    invalid(key, format!("{text}{hint}"))
}

/// `key` must hold a finite number > 0.
pub(crate) fn positive(key: &str, x: f64) -> Result<(), ScenarioError> {
    if x > 0.0 && x.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            key,
            format!("must be a finite number > 0, got {x}"),
        ))
    }
}

/// Every number of `xs` finite.
pub(crate) fn finite(key: &str, xs: &[f64]) -> Result<(), ScenarioError> {
    if xs.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(key, "must be finite"))
    }
}

/// `key` must hold a finite number >= 0.
pub(crate) fn non_negative(key: &str, x: f64) -> Result<(), ScenarioError> {
    if x >= 0.0 && x.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            key,
            format!("must be a finite number >= 0, got {x}"),
        ))
    }
}

/// A whole scenario (see `scenarios/paper_section5.toml` for every field with its meaning).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub robot: RobotSection,
    pub camera: CameraSection,
    pub reference: ReferenceSection,
    pub servo: ServoSection,
    #[serde(default)]
    pub robust: RobustSection,
    #[serde(default)]
    pub sim: SimSection,
    #[serde(default)]
    pub initial: InitialSection,
    #[serde(default)]
    pub faults: FaultSection,
    /// The camera effects, in every mode (`[sensor]`: frame rate, latency, drop-outs, noise,
    /// quantisation, outliers, backlash; see [`SensorSection`]).
    #[serde(default, skip_serializing_if = "SensorSection::is_empty")]
    pub sensor: SensorSection,
    /// What the simulated plant has beyond its URDF (`[plant]`: joint friction, armature).
    #[serde(default, skip_serializing_if = "PlantSection::is_empty")]
    pub plant: PlantSection,
    /// Section VI: a velocity-controlled robot with a real camera's timing (see
    /// [`crate::sim::drive::experiment`]); when present, `simulate` runs that loop instead of the cascade.
    #[serde(default)]
    pub experiment: Option<ExperimentSection>,
    /// Where the scenario came from (its directory resolves relative paths); not a TOML key.
    #[serde(skip)]
    pub origin: Option<PathBuf>,
    /// The dotted keys the TOML gave (after `--set`), for [`Scenario::inert_keys`]; not a
    /// TOML key.
    #[serde(skip)]
    pub(crate) given: std::collections::BTreeSet<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// The controller's (nominal) URDF.
    pub urdf: String,
    /// The controlled link (it carries the marker).
    pub link: String,
    /// The controlled point in `link`'s frame (m; default [0, 0, 0], the link's origin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub marker: Option<[f64; 3]>,
    /// The two joints that move the link in the plane. (Three to six are a
    /// [`redundant::RedundantScenario`], whose own fields hold them.)
    pub active_joints: [String; 2],
    /// Angles of the other joints (every joint not listed is locked at 0).
    #[serde(default)]
    pub locked: std::collections::BTreeMap<String, f64>,
    /// Start angles of the active joints (rad); alternatively `start_point`.
    #[serde(default)]
    pub q0: Option<[f64; 2]>,
    /// Start position in the task plane, solved by inverse kinematics from `ik_seed`.
    #[serde(default)]
    pub start_point: Option<[f64; 2]>,
    #[serde(default)]
    pub ik_seed: Option<[f64; 2]>,
    /// Start joint velocities (default 0).
    #[serde(default)]
    pub qd0: [f64; 2],
    /// The plant's URDF (default: the nominal one), so the plant can differ from the model.
    #[serde(default)]
    pub plant_urdf: Option<String>,
    /// Factor on every moving body's mass and inertia in the plant (default 1).
    #[serde(default = "one")]
    pub plant_mass_scale: f64,
    /// Per-link factors on the plant's masses and inertias (applied after the uniform one).
    #[serde(default)]
    pub plant_link_scale: std::collections::BTreeMap<String, f64>,
    /// Below this smallest singular value of J the run stops as singular.
    #[serde(default = "default_singular")]
    pub singularity_threshold: f64,
    /// Saturate joint torques at the URDF effort limits (counted in the summary).
    #[serde(default = "yes")]
    pub torque_limits: bool,
    /// Largest angle (rad) between the active axes, or of an axis out of the plane, that
    /// still counts as planar (default 1e-4).
    #[serde(default)]
    pub planar_angle_tolerance: Option<f64>,
    /// Largest out-of-plane motion (m) of the end link over the joints' range (default 1e-4).
    #[serde(default)]
    pub planar_distance_tolerance: Option<f64>,
    /// The URDF's position limits: "stop" (the run ends "joint_limit", the default),
    /// "end_stop" (the plant meets stiff end stops there and the run goes on) or "ignore"; rows
    /// beyond a limit are counted in `joint_limit_rows` either way.
    #[serde(default)]
    pub position_limits: PositionLimits,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    /// K_p by (71): rotation phi (rad) and discrepancy h; or `kp` given as a matrix.
    #[serde(default)]
    pub phi: Option<f64>,
    #[serde(default)]
    pub h: Option<f64>,
    #[serde(default)]
    pub kp: Option<[[f64; 2]; 2]>,
    /// The bias y_c0 of (1).
    #[serde(default)]
    pub yc0: [f64; 2],
    /// The unit of image coordinates in figures: "image units" (default) or "px".
    #[serde(default)]
    pub image_unit: Option<String>,
    /// K_p and y_c0 from a pinhole camera parallel to the task plane (instead of kp or phi, h).
    #[serde(default)]
    pub pinhole: Option<PinholeSection>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum ReferenceSection {
    /// (67)-(68) through the model (66): r_1 = a sin(w_r t) + c + d sin(1.5 w_r t),
    /// r_2 = b sin(w_r t + sigma) + c + d sin(1.5 w_r t + sigma). Its point at t = 0 is
    /// (c, b sin(sigma) + c + d sin(sigma)). Absolute image coordinates only.
    Paper {
        a: f64,
        b: f64,
        c: f64,
        d: f64,
        w_r: f64,
        sigma: f64,
        #[serde(default = "one")]
        rate: f64,
        #[serde(default, skip_serializing_if = "Anchor::is_image")]
        anchor: Anchor,
        /// Run even where the curve leaves the arm's workspace (the pre-flight check refuses
        /// it otherwise); the run then ends singular or at a joint limit there.
        #[serde(default, skip_serializing_if = "is_false")]
        allow_unreachable: bool,
    },
    /// An ellipse (a circle if the radii are equal) of angular rate omega, through (66):
    /// r(t) = centre + [r_x cos(omega t + phase), r_y sin(omega t + phase)], so its point at
    /// t = 0 is centre + (r_x cos(phase), r_y sin(phase)): centre + (r_x, 0) at phase 0, and
    /// omega > 0 runs counter-clockwise in image coordinates.
    Ellipse {
        /// With `anchor = "image"` (the default) the centre in image coordinates (required).
        /// With `anchor = "start"` an offset (default [0, 0]): the point at t = 0 is the first
        /// measured image point y_c(0) plus `centre`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        centre: Option<[f64; 2]>,
        radii: [f64; 2],
        omega: f64,
        #[serde(default)]
        phase: f64,
        #[serde(default = "one")]
        rate: f64,
        #[serde(default, skip_serializing_if = "Anchor::is_image")]
        anchor: Anchor,
        /// Run even where the curve leaves the arm's workspace (the pre-flight check refuses
        /// it otherwise); the run then ends singular or at a joint limit there.
        #[serde(default, skip_serializing_if = "is_false")]
        allow_unreachable: bool,
    },
}

impl ReferenceSection {
    /// `reference.allow_unreachable`.
    pub fn allow_unreachable(&self) -> bool {
        match self {
            Self::Paper {
                allow_unreachable, ..
            }
            | Self::Ellipse {
                allow_unreachable, ..
            } => *allow_unreachable,
        }
    }

    /// `reference.anchor`.
    pub fn anchor(&self) -> Anchor {
        match self {
            Self::Paper { anchor, .. } | Self::Ellipse { anchor, .. } => *anchor,
        }
    }

    /// The curve's extent in the image: the largest distance between two of its points, bounded
    /// above by the sum of its amplitudes (an ellipse: twice its larger radius; (67)-(68): twice
    /// the larger of |a| + |d| and |b| + |d|, reached when the tones align).
    pub fn extent(&self) -> f64 {
        match self {
            Self::Paper { a, b, d, .. } => 2.0 * (a.abs().max(b.abs()) + d.abs()),
            Self::Ellipse { radii, .. } => 2.0 * radii[0].abs().max(radii[1].abs()),
        }
    }
}

/// Declares a scenario option: a serde enum in snake_case (serde rejects unknown values with
/// the allowed names), its default and its name in scenario files.
macro_rules! choice {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $text:literal),+ $(,)? } default $default:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum $name {
            $($(#[$vdoc])* $variant,)+
        }

        impl $name {
            /// The name in scenario files.
            pub fn name(&self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }
        }
    };
}

choice! {
    /// `reference.anchor`: where the desired curve sits in the image.
    Anchor {
        /// The curve's constants are absolute image coordinates (the paper's).
        #[default]
        Image = "image",
        /// The curve is moved so that its point at t = 0 is the first measured image point
        /// y_c(0) (plus `reference.centre`, an offset here): camera, start and lock changes
        /// move the curve with the start. Ellipses only.
        Start = "start",
    } default Image
}

impl Anchor {
    /// The default, left out of a written scenario.
    pub fn is_image(&self) -> bool {
        *self == Anchor::Image
    }
}

choice! {
    /// `servo.desired_start`: where the desired trajectory y^*_c of (66) starts.
    DesiredStart {
        /// y^*_c(0) = r(0), on the curve (the paper's).
        #[default]
        Reference = "reference",
        /// y^*_c(0) = the first frame's y_c: no initial error; (66) brings y^*_c onto the curve
        /// at `reference.rate`.
        Measured = "measured",
    } default Reference
}

choice! {
    /// `robot.position_limits`: what the URDF's joint position limits mean for the plant.
    PositionLimits {
        /// The run ends with status "joint_limit" when an active joint leaves its range.
        #[default]
        Stop = "stop",
        /// The plant meets rigid end stops at the limits and the run goes on (see
        /// `sim::closed_loop::EndStop`); the summary counts the rows beyond the limits.
        EndStop = "end_stop",
        /// The limits are not applied (the summary still counts the rows outside them).
        Ignore = "ignore",
    } default Stop
}

choice! {
    /// `sim.mode`: the continuous loop, or the controller's discrete update at
    /// `sim.control_period` with zero-order hold.
    Mode { #[default] Continuous = "continuous", Sampled = "sampled" } default Continuous
}

choice! {
    /// `sim.coordinates`: the continuous cascade's integration coordinates.
    CoordinatesChoice {
        /// Sliding, falling back to joint coordinates when the torque saturates or no step
        /// resolves the boundary layer.
        #[default]
        Auto = "auto",
        /// s of (28) in place of the joint velocities.
        Sliding = "sliding",
        /// (q, qd).
        Joint = "joint",
    } default Auto
}

choice! {
    /// `robust.smoothing`: how s/|s| of (31) is smoothed or discretised.
    SmoothingChoice {
        /// (69).
        #[default]
        BoundaryLayer = "boundary_layer",
        Tanh = "tanh",
        /// The unsmoothed (31).
        Sign = "sign",
        /// The implicit discretisation (sampled mode only).
        Implicit = "implicit",
    } default BoundaryLayer
}

choice! {
    /// `robust.nominal`: the nominal law F-hat of (31).
    NominalChoice {
        /// F-hat = 0 (the paper's Section V).
        #[default]
        Zero = "zero",
        /// The nominal URDF's H-hat ydd_r + D-hat yd_r + W-hat.
        Model = "model",
    } default Zero
}

choice! {
    /// `servo.image_velocity`: where the cascade's controller takes dy_c/dt from.
    ImageVelocityChoice {
        /// "sensor" in the continuous mode, "model" in the sampled mode.
        Auto = "auto",
        /// K-hat_p J qdot from theta-hat (the default).
        #[default]
        Model = "model",
        /// A filtered derivative of the frames.
        Frames = "frames",
        /// The simulator's perfect image-velocity sensor.
        Sensor = "sensor",
    } default Model
}

impl Mode {
    pub fn is_sampled(&self) -> bool {
        *self == Mode::Sampled
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSection {
    /// The controller kind by its name ("cascade" by default): one of the kinds registered in
    /// `sim::kinds::KINDS` (see [`ServoForm`]).
    #[serde(default = "default_form")]
    pub form: ServoForm,
    /// The bandwidth (rad/s) of the PD joint-velocity loop of "kinematic_pd" and "ibvs":
    /// tau = K_v (qdot_cmd - qdot) + G-hat(q), K_v = bandwidth * diag(M-hat(q(0))).
    #[serde(default = "default_velocity_bandwidth")]
    pub velocity_bandwidth: f64,
    /// Gamma of (13)-(15): a diagonal [g1, g2] or a full 2x2 matrix.
    pub gamma: GammaField,
    pub lambda_f: f64,
    /// theta-hat(0) = row-major vec of Theta-hat(0).
    pub theta0: [f64; 4],
    /// Adapt two more bias columns (six parameters) for y_c0 != 0.
    #[serde(default)]
    pub bias_columns: bool,
    #[serde(default)]
    pub bias0: [f64; 2],
    /// kappa, the bias-column entry (scale it to the signal size, see control::ii_servo).
    #[serde(default = "one")]
    pub bias_scale: f64,
    /// Run even if Gamma fails condition (15) for the scenario's K_p (the theory then
    /// guarantees nothing).
    #[serde(default)]
    pub allow_condition15_failure: bool,
    /// Where the cascade's controller takes dy_c/dt from (see `control::image_velocity`):
    /// "model" (K-hat_p J qdot from theta-hat, the default), "frames" (a filtered derivative of
    /// the measured image), "sensor" (the simulator's perfect image-velocity sensor, the
    /// paper's continuous-time idealisation), or "auto" ("sensor" in the continuous mode,
    /// "model" in the sampled mode).
    /// Not given: "model" (kept apart from a given "model" so that a form without the cascade's
    /// law can refuse a source it would ignore).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_velocity: Option<ImageVelocityChoice>,
    /// Bandwidth (rad/s) of the "frames" estimate.
    #[serde(default = "default_image_velocity_cutoff")]
    pub image_velocity_cutoff: f64,
    /// "reference" (y^*_c(0) = r(0), the default) or "measured" (y^*_c(0) = y_c(0), a remedy
    /// for a start far from the curve).
    #[serde(default)]
    pub desired_start: DesiredStart,
    /// Predict the image point from each frame's capture stamp to the present with K-hat_p
    /// (y(q(t)) - y(q(stamp))) (sampled mode and experiment; `control::watchdog`).
    #[serde(default, skip_serializing_if = "is_false")]
    pub latency_compensation: bool,
    /// A frame farther than this (image units) from the prediction is an outlier, dropped and
    /// counted (default: no gate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_gate: Option<f64>,
    /// The stale-frame watchdog: no valid frame captured within this (s) holds the robot
    /// (default in the sampled mode: the latency + jitter + max(5 frame periods, 0.1 s); inf
    /// for none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_frame_age: Option<f64>,
}

fn default_image_velocity_cutoff() -> f64 {
    20.0
}

fn default_velocity_bandwidth() -> f64 {
    50.0
}

impl ServoSection {
    /// The image-velocity source this scenario's controller uses ("auto" resolved by
    /// `sim.mode`).
    pub fn resolved_image_velocity(&self, mode: Mode) -> ImageVelocityChoice {
        match (self.image_velocity.unwrap_or_default(), mode) {
            (ImageVelocityChoice::Auto, Mode::Sampled) => ImageVelocityChoice::Model,
            (ImageVelocityChoice::Auto, Mode::Continuous) => ImageVelocityChoice::Sensor,
            (v, _) => v,
        }
    }
}

/// `servo.form`: the controller kind, by its name in the file. Which kinds there are, what
/// each answers (`is_cascade`, `adapts`, ...), its factory and this type's serde form are
/// registered in one table, `sim::kinds::KINDS`, which also names each kind as a constant
/// (`ServoForm::Cascade`, `ServoForm::Kinematic`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ServoForm(pub(crate) &'static str);

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum GammaField {
    /// Gamma = g I.
    Scalar(f64),
    Diagonal([f64; 2]),
    Full([[f64; 2]; 2]),
}

mod adaptive;
pub use adaptive::{AdaptiveGamma, AdaptiveSection, InnerLawChoice, ProjectionChoice};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustSection {
    /// lambda of the reference model (26) and of (28).
    #[serde(default = "one")]
    pub lambda: f64,
    #[serde(default = "default_kd")]
    pub k_d: [f64; 2],
    /// Boundary layer width of (69).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
    /// "boundary_layer" (69), "tanh", "sign", or "implicit" (the implicit discretisation of
    /// the sign of (31); sampled mode only).
    #[serde(default)]
    pub smoothing: SmoothingChoice,
    /// The nominal law F-hat: "zero" (the paper) or "model" (the nominal URDF's H, D, W).
    #[serde(default)]
    pub nominal: NominalChoice,
    #[serde(default)]
    pub rho: RhoSection,
    /// alpha of the implicit law, in (0, 1]: the fraction of the dead-beat step (1). The sampled
    /// implicit loop is stable for alpha lambda_max(H^-1 H-hat) < 2 (control::implicit).
    #[serde(default = "one")]
    pub implicit_alpha: f64,
    /// The inner law: "sliding_mode" (31) (the default) or "adaptive" (Slotine-Li).
    #[serde(default, skip_serializing_if = "InnerLawChoice::is_sliding_mode")]
    pub law: InnerLawChoice,
    /// The adaptive law's gains (`robust.law = "adaptive"`).
    #[serde(default, skip_serializing_if = "AdaptiveSection::is_default")]
    pub adaptive: AdaptiveSection,
}

impl Default for RobustSection {
    fn default() -> Self {
        Self {
            lambda: 1.0,
            k_d: default_kd(),
            epsilon: default_epsilon(),
            smoothing: SmoothingChoice::default(),
            nominal: NominalChoice::default(),
            rho: RhoSection::default(),
            implicit_alpha: 1.0,
            law: InnerLawChoice::default(),
            adaptive: AdaptiveSection::default(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "form", rename_all = "snake_case")]
pub enum RhoSection {
    /// The paper's (70).
    Paper70 {
        m_bar: f64,
        #[serde(default)]
        k: f64,
        /// b of the joint friction's part of rho (N m s/rad; see [`crate::task::FrictionBound`]).
        #[serde(default)]
        viscous: f64,
        /// c of the joint friction's part of rho (N m).
        #[serde(default)]
        coulomb: f64,
    },
    /// (32) from given norm bounds |M| <= m_max, |C| <= c_max |qd|, |G| <= g_max; `m_min`
    /// (optional): a lower bound on the smallest eigenvalue of the plant's joint inertia, which
    /// with m_max bounds lambda_max(H^-1 H-hat) for the implicit law's stability check.
    NormBounds {
        m_max: f64,
        #[serde(default)]
        m_min: Option<f64>,
        c_max: f64,
        g_max: f64,
        #[serde(default)]
        fraction: f64,
        #[serde(default = "default_kr")]
        k_r: f64,
        /// b of the joint friction's part of rho (N m s/rad; see [`crate::task::FrictionBound`]).
        #[serde(default)]
        viscous: f64,
        /// c of the joint friction's part of rho (N m).
        #[serde(default)]
        coulomb: f64,
    },
    /// (32) with the bounds derived from the nominal URDF by sampling the joints' range.
    Derived {
        #[serde(default)]
        fraction: f64,
        #[serde(default = "default_kr")]
        k_r: f64,
        #[serde(default = "default_margin")]
        margin: f64,
        #[serde(default = "default_grid", deserialize_with = "whole::deserialize")]
        grid: usize,
        /// b of the joint friction's part of rho (N m s/rad; see [`crate::task::FrictionBound`]).
        #[serde(default)]
        viscous: f64,
        /// c of the joint friction's part of rho (N m).
        #[serde(default)]
        coulomb: f64,
    },
    /// (32) with per-link runtime terms of the nominal model (the tightest bound).
    PerBody {
        #[serde(default)]
        fraction: f64,
        #[serde(default = "default_kr")]
        k_r: f64,
        /// b of the joint friction's part of rho (N m s/rad; see [`crate::task::FrictionBound`]).
        #[serde(default)]
        viscous: f64,
        /// c of the joint friction's part of rho (N m).
        #[serde(default)]
        coulomb: f64,
    },
}

impl RhoSection {
    /// The joint friction's bounds (b, c) of this rho, in any form.
    pub fn friction(&self) -> (f64, f64) {
        match *self {
            RhoSection::Paper70 {
                viscous, coulomb, ..
            }
            | RhoSection::NormBounds {
                viscous, coulomb, ..
            }
            | RhoSection::Derived {
                viscous, coulomb, ..
            }
            | RhoSection::PerBody {
                viscous, coulomb, ..
            } => (viscous, coulomb),
        }
    }
}

impl Default for RhoSection {
    fn default() -> Self {
        RhoSection::Paper70 {
            m_bar: 20.0,
            k: 0.0,
            viscous: 0.0,
            coulomb: 0.0,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSection {
    /// Simulated time (s).
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Rows per second in trajectory.csv.
    #[serde(default = "default_output_rate")]
    pub output_rate: f64,
    /// The ODE method: one of [`IntegratorKind::ALL`] ("rodas4" by default; see
    /// [`IntegratorKind::about`]).
    #[serde(default)]
    pub integrator: IntegratorKind,
    /// Integration coordinates of the continuous cascade: "sliding" (s of (28) in place of the
    /// joint velocities: the tolerance then bounds the error of the boundary-layer torque),
    /// "joint" (q, qd), or "auto" (the default: sliding, falling back to joint for the rest of
    /// the run when the torque saturates or no step resolves the boundary layer).
    #[serde(default)]
    pub coordinates: CoordinatesChoice,
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    #[serde(default = "default_atol")]
    pub atol: f64,
    #[serde(default = "default_max_step")]
    pub max_step: f64,
    /// Step of "rk4" (default 1e-4 s), and the integration sub-step of the sampled mode (default:
    /// the control period, one RK4 step of the plant alone per tick; the plant under a held
    /// command is smooth: at 1 ms the Section V figures agree with 0.1 ms sub-steps to 1e-10).
    /// Read it through [`SimSection::rk4_step`] and [`SimSection::hold_step`].
    #[serde(default)]
    pub step: Option<f64>,
    /// "continuous", or "sampled" (controller at `control_period` with zero-order hold).
    #[serde(default)]
    pub mode: Mode,
    #[serde(default = "default_control_period")]
    pub control_period: f64,
    /// Camera frame period in the sampled mode (default: every control tick).
    #[serde(default)]
    pub camera_period: Option<f64>,
    /// The most closed-loop evaluations a continuous run may spend (it ends "stalled" then).
    #[serde(
        default = "default_max_evaluations",
        deserialize_with = "whole::deserialize"
    )]
    pub max_evaluations: u64,
    /// Stop as diverged when |e_c| exceeds this (image units). Default: 1000 times the larger
    /// of the desired curve's extent and |e_c(0)|, so that it means the same in metres and in
    /// pixels and does not depend on where the image origin is.
    #[serde(default)]
    pub divergence_limit: Option<f64>,
    /// The verdict's tolerance: a completed run "tracked" if its last-quarter max |e_c| is at
    /// most this (image units) and at most half its rows saturated. Default: a tenth of the
    /// desired curve's extent (the diagonal of the box that holds y*_c over the run), and at
    /// least a thousandth of the peak |e_c| (for a fixed target, whose extent is zero).
    #[serde(default)]
    pub tracking_tolerance: Option<f64>,
    /// Write a trajectory.csv of more than 1 GiB (refused without it, before the run: a typo
    /// of `output_rate` would otherwise start a file of many GB).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_large_trajectory: bool,
}

impl Default for SimSection {
    fn default() -> Self {
        Self {
            duration: default_duration(),
            output_rate: default_output_rate(),
            integrator: IntegratorKind::default(),
            coordinates: CoordinatesChoice::default(),
            rtol: default_rtol(),
            atol: default_atol(),
            max_step: default_max_step(),
            step: None,
            mode: Mode::default(),
            control_period: default_control_period(),
            camera_period: None,
            divergence_limit: None,
            tracking_tolerance: None,
            allow_large_trajectory: false,
            max_evaluations: default_max_evaluations(),
        }
    }
}

/// Initial conditions; each default is design.md's (filters at the steady state of their input).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSection {
    /// y*_c(0) (default r(0)).
    pub ystar_c: Option<[f64; 2]>,
    /// y_cf(0) (default y_c(0)/lambda_f).
    pub y_cf: Option<[f64; 2]>,
    /// y*_cf(0) (default y*_c(0)/lambda_f).
    pub ystar_cf: Option<[f64; 2]>,
    /// y_m(0) of (26) (default y(0)).
    pub y_m: Option<[f64; 2]>,
}

/// Camera faults, for the sampled mode.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSection {
    /// Probability that a frame is dropped.
    #[serde(default)]
    pub drop_probability: f64,
    /// Blackouts `[start, end]` (s): the frames due at times t with start <= t < end are lost
    /// (half-open, so `[0.5, 1.0]` and `[1.0, 1.5]` lose the frame at 1.0 once, and an empty
    /// `[t, t]` none).
    #[serde(default)]
    pub blackouts: Vec<[f64; 2]>,
    /// Times at which the measurement is NaN (a failed centroid): each NaNs the first frame
    /// due at or after it; times must lie in (0, the last frame due within sim.duration].
    #[serde(default)]
    pub nan_frames_at: Vec<f64>,
    #[serde(default, deserialize_with = "whole::deserialize")]
    pub seed: u64,
}

fn one() -> f64 {
    1.0
}
fn is_false(b: &bool) -> bool {
    !*b
}

fn yes() -> bool {
    true
}
fn default_singular() -> f64 {
    1e-3
}
fn default_form() -> ServoForm {
    ServoForm::Cascade
}
fn default_kd() -> [f64; 2] {
    [2.0, 2.0]
}
fn default_epsilon() -> f64 {
    1e-2
}
fn default_kr() -> f64 {
    0.1
}
fn default_margin() -> f64 {
    0.1
}
fn default_grid() -> usize {
    41
}
fn default_duration() -> f64 {
    200.0
}
fn default_output_rate() -> f64 {
    100.0
}
fn default_rtol() -> f64 {
    1e-7
}
fn default_atol() -> f64 {
    1e-9
}
fn default_max_step() -> f64 {
    0.05
}
/// The default of `sim.step` for "rk4".
pub const DEFAULT_RK4_STEP: f64 = 1e-4;

impl SimSection {
    /// The step of the "rk4" integrator: `sim.step`, default [`DEFAULT_RK4_STEP`].
    pub fn rk4_step(&self) -> f64 {
        self.step.unwrap_or(DEFAULT_RK4_STEP)
    }

    /// The sampled mode's integration sub-step between ticks: `sim.step`, default the control
    /// period (never longer than it).
    pub fn hold_step(&self) -> f64 {
        self.step
            .unwrap_or(self.control_period)
            .min(self.control_period)
    }
}
fn default_control_period() -> f64 {
    1e-3
}
fn default_max_evaluations() -> u64 {
    50_000_000
}

impl Scenario {
    /// The embedded Section V scenario.
    pub fn default_scenario() -> Scenario {
        Scenario::parse(DEFAULT_SCENARIO, "embedded default scenario", &[])
            .expect("the embedded scenario is valid")
    }

    /// The scenario `iivs simulate [PATH] --set ...` runs: the file at `path` (see
    /// [`Scenario::from_file`]), or the embedded Section V scenario when `path` is `None`, with
    /// the `KEY=VALUE` overrides applied before validation.
    pub fn load(path: Option<&Path>, sets: &[String]) -> Result<Scenario, ScenarioError> {
        match path {
            Some(p) => Scenario::from_file(p, sets),
            None => Scenario::parse(DEFAULT_SCENARIO, "embedded default scenario", sets),
        }
    }

    /// Reads a scenario file and applies `--set` overrides.
    pub fn from_file(path: &Path, sets: &[String]) -> Result<Scenario, ScenarioError> {
        let text = crate::files::read_text_limited(path, crate::files::MAX_INPUT_BYTES).map_err(
            |source| ScenarioError::Io {
                path: path.to_path_buf(),
                source,
            },
        )?;
        let mut s = Scenario::parse(&text, &path.display().to_string(), sets)?;
        s.origin = Some(path.to_path_buf());
        Ok(s)
    }

    /// Parses TOML text, applies `KEY=VALUE` overrides (dotted keys, TOML values; a value that
    /// is not TOML is taken as a string) and checks every field.
    pub fn parse(text: &str, origin: &str, sets: &[String]) -> Result<Scenario, ScenarioError> {
        let mut value: toml::Value = toml::from_str(text).map_err(|e| ScenarioError::Toml {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        for set in sets {
            apply_set(&mut value, set)?;
        }
        check_active_count(&value)?;
        let given = inert::given_keys(&value);
        let mut scenario: Scenario =
            value
                .try_into()
                .map_err(|e: toml::de::Error| ScenarioError::Toml {
                    origin: if sets.is_empty() {
                        origin.to_string()
                    } else {
                        format!("{origin} (after --set)")
                    },
                    message: e.to_string(),
                })?;
        scenario.given = given;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Gamma as a matrix.
    pub fn gamma(&self) -> nalgebra::Matrix2<f64> {
        match self.servo.gamma {
            GammaField::Scalar(g) => nalgebra::Matrix2::new(g, 0.0, 0.0, g),
            GammaField::Diagonal([a, b]) => nalgebra::Matrix2::new(a, 0.0, 0.0, b),
            GammaField::Full(m) => nalgebra::Matrix2::new(m[0][0], m[0][1], m[1][0], m[1][1]),
        }
    }

    /// The directory relative paths are resolved against.
    fn base_dir(&self) -> Option<PathBuf> {
        self.origin
            .as_ref()
            .and_then(|p| p.parent().map(Path::to_path_buf))
    }

    /// Reads a URDF named by the scenario's `key` (robot.urdf, robot.plant_urdf): absolute,
    /// else relative to the scenario's directory, else to the working directory. One of the
    /// URDFs built into the binary is used only for a bare file name (`zebra_zero.urdf`), or
    /// for the embedded default scenario's own `../robots/NAME` when no such file is there: a
    /// path that names a
    /// directory and does not exist is an error naming it, never a silent substitute.
    pub fn read_urdf(&self, key: &str, path: &str) -> Result<UrdfSource, ScenarioError> {
        let p = Path::new(path);
        let mut candidates = Vec::new();
        if p.is_absolute() {
            candidates.push(p.to_path_buf());
        } else {
            if let Some(dir) = self.base_dir() {
                candidates.push(dir.join(p));
            }
            candidates.push(p.to_path_buf());
        }
        for c in &candidates {
            if c.exists() {
                let text = crate::files::read_text_limited(c, crate::files::MAX_INPUT_BYTES)
                    .map_err(|source| ScenarioError::UrdfIo {
                        key: key.into(),
                        path: c.clone(),
                        source,
                    })?;
                let shown = std::fs::canonicalize(c).unwrap_or_else(|_| c.clone());
                return Ok(UrdfSource::new(shown.display().to_string(), text));
            }
        }
        let bare = p.parent().map_or(true, |d| d.as_os_str().is_empty());
        let file = p.file_name().and_then(|f| f.to_str()).unwrap_or("");
        // The embedded default scenario names its URDF as in scenarios/ ("../robots/...").
        let embedded = self.origin.is_none() && path.starts_with("../robots/");
        if bare || embedded {
            if let Some((name, text)) = BUILTIN_URDFS.iter().find(|(name, _)| *name == file) {
                return Ok(UrdfSource::new(
                    format!("built-in:{name}"),
                    text.to_string(),
                ));
            }
        }
        let looked = candidates
            .iter()
            .map(|c| c.display().to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let builtin = if bare {
            ", and the URDFs built into iivs"
        } else {
            ""
        };
        Err(ScenarioError::UrdfNotFound {
            key: key.into(),
            path: path.to_string(),
            looked: format!("{looked}{builtin}"),
        })
    }
}

/// A URDF's text and where it came from, for the run's record.
#[derive(Clone, Debug)]
pub struct UrdfSource {
    /// The absolute path read, or `built-in:NAME`.
    pub origin: String,
    /// FNV-1a 64 of the text ([`crate::files::fnv1a64`]).
    pub fnv1a64: String,
    pub text: String,
}

impl UrdfSource {
    fn new(origin: String, text: String) -> Self {
        Self {
            origin,
            fnv1a64: crate::files::fnv1a64(&text),
            text,
        }
    }
}

/// Applies one `KEY=VALUE` to a TOML document: the key is dotted; the value is parsed as TOML
/// (so `[0.1, 2]`, `true`, `1e-3`, `"text"`), or taken as a bare string if that fails.
fn apply_set(doc: &mut toml::Value, set: &str) -> Result<(), ScenarioError> {
    let (key, raw) = set
        .split_once('=')
        .ok_or_else(|| ScenarioError::SetSyntax(set.to_string()))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(ScenarioError::SetSyntax(set.to_string()));
    }
    let value = parse_value(raw.trim());
    let parts: Vec<&str> = key.split('.').collect();
    let mut node = doc;
    for (i, part) in parts.iter().enumerate() {
        let table = node.as_table_mut().ok_or_else(|| ScenarioError::SetKey {
            key: key.to_string(),
            reason: format!("'{}' is not a table", parts[..i].join(".")),
        })?;
        if i + 1 == parts.len() {
            table.insert(part.to_string(), value);
            return Ok(());
        }
        node = table
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::map::Map::new()));
    }
    Ok(())
}

/// What runs a task of three or more joints, for the refusal of one by [`Scenario::parse`]
/// (the two-joint scenario that Python's `from_scenario` and the C API read).
pub const K_JOINT_APIS: &str = "this reads two-joint scenarios (the simulator's plant, drivers \
     and columns are two-joint); `iivs simulate`, `sweep`, `check` and Python's iivs.simulate run three to six joints about parallel axes \
     (the cascade in the continuous or sampled mode: docs/redundant.md, \"In a scenario\"; in Rust \
     iivs::sim::redundant with iivs::sim::scenario::AnyScenario), and otherwise the library's \
     iivs::task::RedundantTask and iivs::control::RedundantCascade (or RedundantKinematic) run \
     them: `cargo run --example robot_loop -- URDF --link LINK --active J1 J2 J3` runs the \
     cascade, and in Python iivs.PlanarTask(model, link, [j1, j2, j3]) is the task and \
     iivs.RedundantCascade its controller (iivs.RedundantCascade.from_scenario builds a k-joint \
     scenario's; docs/redundant.md)";

/// `robot.active_joints` names exactly two joints: a list of another length is refused here,
/// before the fields are read, with what to use instead (issue 37: three or more joints are
/// a [`redundant::RedundantScenario`], which `iivs simulate` reads through [`AnyScenario`]).
fn check_active_count(value: &toml::Value) -> Result<(), ScenarioError> {
    let names = value
        .get("robot")
        .and_then(|r| r.get("active_joints"))
        .and_then(toml::Value::as_array);
    let Some(names) = names else {
        return Ok(());
    };
    let shown: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    let reason = match names.len() {
        2 if value.get("posture").is_some() => {
            return Err(invalid(
                "posture",
                "is the null-space posture law of three or more robot.active_joints; a \
                 two-joint task has no null space",
            ))
        }
        2 => return Ok(()),
        n if n > 2 => format!("{n} joints [{}]: {K_JOINT_APIS}", shown.join(", ")),
        n => format!(
            "names {n} joint(s) [{}]: a planar task takes two",
            shown.join(", ")
        ),
    };
    Err(ScenarioError::Invalid {
        key: "robot.active_joints".into(),
        reason,
    })
}

fn parse_value(raw: &str) -> toml::Value {
    let wrapped = format!("v = {raw}");
    match toml::from_str::<toml::Table>(&wrapped) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or(toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}
