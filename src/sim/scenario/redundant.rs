//! Scenarios of three or more active joints (issue 37): `robot.active_joints` with k >= 3
//! names about parallel axes, run by [`crate::sim::redundant`] (the cascade on Khatib's task
//! dynamics, [`crate::control::RedundantCascade`], or the kinematic law
//! [`crate::control::RedundantKinematic`] on an ideal velocity-controlled arm, in the
//! continuous mode).
//!
//! A k-joint scenario is the same file as a two-joint one: the sections both paths read
//! (`[camera]`, `[reference]`, `[servo]`, `[robust]`, `[sim]`, `[initial]`, the rest of
//! `[robot]`) are read and range-checked by [`Scenario`]'s own parser and
//! [`Scenario::validate`], so every key means and is refused as in a two-joint scenario. The
//! keys sized by the number of joints are taken out first and read here:
//!
//! - `robot.active_joints`: 3 to [`MAX_REDUNDANT_JOINTS`] names, root first;
//! - `robot.q0`: k start angles, or instead `robot.start_point` (two numbers, left in
//!   `[robot]` for the two-joint validation) solved when the plan is resolved from
//!   `robot.ik_seed` (k angles);
//! - `robot.qd0`: k start velocities (default 0);
//! - `[posture]`: the null-space posture law ([`PostureSection`]), a table of k-joint
//!   scenarios only.
//!
//! What the k-joint path does not run is refused here, naming the key and what runs
//! (`refuse_unsupported`): `[experiment]`, `sim.mode = "sampled"` for the kinematic form,
//! `[sensor]` and `[faults]` outside the sampled mode, `sensor.backlash`, `[plant]`, a
//! `servo.form` other than "cascade" and "kinematic"; with "cascade",
//! `robust.law = "adaptive"`, `robust.rho.form = "paper70"` and rho's friction terms,
//! `servo.image_velocity` other than "model", `servo.desired_start = "measured"`,
//! `robust.implicit_alpha` outside the sampled mode; the sampled mode for the kinematic
//! form; `robot.marker`, `robot.position_limits = "end_stop"`,
//! `sim.coordinates = "sliding"`; `posture.pinv_damping` outside the kinematic form and a
//! nonzero `robot.qd0` in it (the velocity-controlled arm's qd is the command).
//!
//! The [`Scenario`] held in [`RedundantScenario::common`] is the file with the k-sized keys
//! replaced by two-joint placeholders (the first two joint names, the first two start
//! angles) for that validation only; the k-joint path reads the joints, the start and the
//! posture from [`RedundantScenario`]'s own fields, never the placeholders.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{
    apply_set, finite, invalid, non_negative, positive, FaultSection, ImageVelocityChoice,
    InnerLawChoice, Mode, PositionLimits, RhoSection, Scenario, ScenarioError, ServoForm,
};

/// The most active joints a k-joint scenario takes (the driver's state is sized at compile
/// time, `2 k + 16` numbers, for k = 3 to 6, as in `examples/robot_loop.rs`).
pub const MAX_REDUNDANT_JOINTS: usize = 6;

/// What a k-joint scenario runs, for the refusals of what it does not.
pub const REDUNDANT_RUNS: &str = "three or more robot.active_joints run the cascade \
     (servo.form = \"cascade\", robust.law = \"sliding_mode\", robust.rho.form = \"per_body\", \"norm_bounds\" or \"derived\") or \
     the kinematic law (servo.form = \"kinematic\", an ideal velocity-controlled arm) in \
     the continuous mode with the plain camera (the cascade also sampled, sim.mode = \"sampled\", \
     with [sensor] and [faults]), no [plant] or [experiment] (docs/redundant.md, \"In a scenario\")";

/// `[posture]`: the null-space posture law `tau_0 = -damping qd - stiffness (q - rest) +
/// limit springs` of [`crate::control::PostureLaw`] (k-joint scenarios only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostureSection {
    /// The rest posture (rad, k angles; default: the start `robot.q0`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest: Option<Vec<f64>>,
    /// Attraction to the rest posture (N m/rad, >= 0; default 10).
    #[serde(default = "default_stiffness")]
    pub stiffness: f64,
    /// Joint damping (N m s/rad, > 0; default 2).
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// Distance to a URDF limit within which the limit spring acts (rad, > 0; default 0.2).
    #[serde(default = "default_limit_margin")]
    pub limit_margin: f64,
    /// The limit spring's stiffness (N m/rad, > 0; default 50).
    #[serde(default = "default_limit_gain")]
    pub limit_gain: f64,
    /// `servo.form = "kinematic"` only: the damping d of the pseudo-inverse
    /// `J^T (J J^T + d^2 I)^-1` (m/rad, >= 0; default 0.01).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinv_damping: Option<f64>,
}

fn default_stiffness() -> f64 {
    10.0
}
fn default_damping() -> f64 {
    2.0
}
fn default_limit_margin() -> f64 {
    0.2
}
fn default_limit_gain() -> f64 {
    50.0
}

impl Default for PostureSection {
    fn default() -> Self {
        Self {
            rest: None,
            stiffness: default_stiffness(),
            damping: default_damping(),
            limit_margin: default_limit_margin(),
            limit_gain: default_limit_gain(),
            pinv_damping: None,
        }
    }
}

/// A validated scenario of k >= 3 active joints (see the module docs).
#[derive(Clone, Debug)]
pub struct RedundantScenario {
    /// The sections both paths read, validated as a two-joint scenario would be; its
    /// `robot.active_joints`, `robot.q0` and `robot.qd0` are placeholders (see the module docs).
    pub common: Scenario,
    /// `robot.active_joints`: the k names, root first.
    pub active_joints: Vec<String>,
    /// `robot.q0`: k start angles (rad); `None` when the start is `robot.start_point` (in
    /// [`RedundantScenario::common`]), solved by the k-joint inverse kinematics from
    /// [`RedundantScenario::ik_seed`] when the plan is resolved.
    pub q0: Option<Vec<f64>>,
    /// `robot.ik_seed`: k angles, the inverse kinematics' seed for `robot.start_point`
    /// (default: `posture.rest`, else the middle of each joint's limits).
    pub ik_seed: Option<Vec<f64>>,
    /// `robot.qd0`: k start velocities (rad/s).
    pub qd0: Vec<f64>,
    /// `[posture]`.
    pub posture: PostureSection,
    /// The scenario as read, every `--set` applied (written as the run's scenario.toml).
    pub text: String,
}

/// A scenario of either path: two joints ([`Scenario`]) or three or more.
#[derive(Clone, Debug)]
pub enum AnyScenario {
    Planar(Box<Scenario>),
    Redundant(Box<RedundantScenario>),
}

impl AnyScenario {
    /// The scenario `iivs simulate [PATH] --set ...` runs (as [`Scenario::load`]): a file whose
    /// `robot.active_joints` (after the overrides) names three or more joints is a
    /// [`RedundantScenario`], any other a [`Scenario`].
    pub fn load(path: Option<&Path>, sets: &[String]) -> Result<AnyScenario, ScenarioError> {
        let Some(path) = path else {
            return AnyScenario::parse(super::DEFAULT_SCENARIO, "embedded default scenario", sets);
        };
        let text = crate::files::read_text_limited(path, crate::files::MAX_INPUT_BYTES).map_err(
            |source| ScenarioError::Io {
                path: path.to_path_buf(),
                source,
            },
        )?;
        let mut any = AnyScenario::parse(&text, &path.display().to_string(), sets)?;
        match &mut any {
            AnyScenario::Planar(s) => s.origin = Some(path.to_path_buf()),
            AnyScenario::Redundant(r) => r.common.origin = Some(path.to_path_buf()),
        }
        Ok(any)
    }

    /// [`AnyScenario::load`] of TOML text.
    pub fn parse(text: &str, origin: &str, sets: &[String]) -> Result<AnyScenario, ScenarioError> {
        let value = read_value(text, origin, sets)?;
        if active_count(&value) >= 3 {
            let label = origin_label(origin, sets);
            let r = RedundantScenario::from_value(value, &label)?;
            Ok(AnyScenario::Redundant(Box::new(r)))
        } else {
            Ok(AnyScenario::Planar(Box::new(Scenario::parse(
                text, origin, sets,
            )?)))
        }
    }

    /// The scenario's name (its default output folder out/NAME).
    pub fn name(&self) -> &str {
        match self {
            AnyScenario::Planar(s) => &s.name,
            AnyScenario::Redundant(r) => &r.common.name,
        }
    }
}

/// The TOML document with the overrides applied.
fn read_value(text: &str, origin: &str, sets: &[String]) -> Result<toml::Value, ScenarioError> {
    let mut value: toml::Value = toml::from_str(text).map_err(|e| ScenarioError::Toml {
        origin: origin.to_string(),
        message: e.to_string(),
    })?;
    for set in sets {
        apply_set(&mut value, set)?;
    }
    Ok(value)
}

fn origin_label(origin: &str, sets: &[String]) -> String {
    if sets.is_empty() {
        origin.to_string()
    } else {
        format!("{origin} (after --set)")
    }
}

/// The length of `robot.active_joints` (0 when it is not a list).
fn active_count(value: &toml::Value) -> usize {
    value
        .get("robot")
        .and_then(|r| r.get("active_joints"))
        .and_then(toml::Value::as_array)
        .map_or(0, Vec::len)
}

impl RedundantScenario {
    /// Reads a k-joint scenario from a file, with `--set` overrides (see the module docs).
    pub fn from_file(path: &Path, sets: &[String]) -> Result<RedundantScenario, ScenarioError> {
        match AnyScenario::load(Some(path), sets)? {
            AnyScenario::Redundant(r) => Ok(*r),
            AnyScenario::Planar(_) => Err(two_joints()),
        }
    }

    /// Parses TOML text of a k-joint scenario, with `--set` overrides.
    pub fn parse(
        text: &str,
        origin: &str,
        sets: &[String],
    ) -> Result<RedundantScenario, ScenarioError> {
        match AnyScenario::parse(text, origin, sets)? {
            AnyScenario::Redundant(r) => Ok(*r),
            AnyScenario::Planar(_) => Err(two_joints()),
        }
    }

    /// The number of active joints.
    pub fn k(&self) -> usize {
        self.active_joints.len()
    }

    fn from_value(
        mut value: toml::Value,
        origin: &str,
    ) -> Result<RedundantScenario, ScenarioError> {
        let text = toml::to_string(&value).map_err(|e| invalid("scenario", e.to_string()))?;
        let posture = take_posture(&mut value, origin)?;
        let robot = value
            .get_mut("robot")
            .and_then(toml::Value::as_table_mut)
            .ok_or_else(|| invalid("robot", "a k-joint scenario needs its [robot] table"))?;
        let SizedKeys {
            active,
            q0,
            ik_seed,
            qd0,
        } = take_sized_keys(robot)?;
        let given = super::inert::given_keys(&value);
        let mut common: Scenario =
            value
                .try_into()
                .map_err(|e: toml::de::Error| ScenarioError::Toml {
                    origin: origin.to_string(),
                    message: e.to_string(),
                })?;
        common.given = given;
        refuse_unsupported(&common)?;
        common.validate()?;
        let r = RedundantScenario {
            common,
            active_joints: active,
            q0,
            ik_seed,
            qd0,
            posture,
            text,
        };
        r.validate_posture()?;
        if r.common.servo.form.is_kinematic() && r.qd0.iter().any(|v| *v != 0.0) {
            return Err(invalid(
                "robot.qd0",
                "the kinematic law drives an ideal velocity-controlled arm, whose qd is the command: it starts from the command, not from robot.qd0",
            ));
        }
        Ok(r)
    }

    /// `[posture]`: the gains' ranges and the rest posture's length.
    fn validate_posture(&self) -> Result<(), ScenarioError> {
        let p = &self.posture;
        non_negative("posture.stiffness", p.stiffness)?;
        positive("posture.damping", p.damping)?;
        positive("posture.limit_margin", p.limit_margin)?;
        positive("posture.limit_gain", p.limit_gain)?;
        if let Some(d) = p.pinv_damping {
            non_negative("posture.pinv_damping", d)?;
            if !self.common.servo.form.is_kinematic() {
                return Err(invalid(
                    "posture.pinv_damping",
                    "is the kinematic law's (servo.form = \"kinematic\"); the cascade maps its force through J^T and would ignore it",
                ));
            }
        }
        if let Some(rest) = &p.rest {
            sized("posture.rest", rest.len(), self.k())?;
            finite("posture.rest", rest)?;
        }
        Ok(())
    }
}

fn two_joints() -> ScenarioError {
    invalid(
        "robot.active_joints",
        "names two joints: a two-joint scenario is a Scenario (Scenario::parse), not a \
         RedundantScenario",
    )
}

/// `[posture]`, taken out of the document (default when absent).
fn take_posture(value: &mut toml::Value, origin: &str) -> Result<PostureSection, ScenarioError> {
    let table = value.as_table_mut().and_then(|t| t.remove("posture"));
    match table {
        None => Ok(PostureSection::default()),
        Some(t) => t
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Toml {
                origin: origin.to_string(),
                message: format!("posture: {e}"),
            }),
    }
}

/// The k-sized keys of `[robot]`.
struct SizedKeys {
    active: Vec<String>,
    q0: Option<Vec<f64>>,
    ik_seed: Option<Vec<f64>>,
    qd0: Vec<f64>,
}

/// `robot.active_joints`, `robot.q0`, `robot.ik_seed` and `robot.qd0` taken out of `[robot]`,
/// two-joint placeholders put in their place (see the module docs). `robot.start_point` (two
/// numbers whatever k) stays for the two-joint validation, which checks that exactly one of it
/// and `robot.q0` is given.
fn take_sized_keys(
    robot: &mut toml::map::Map<String, toml::Value>,
) -> Result<SizedKeys, ScenarioError> {
    let key = "robot.active_joints";
    let names = robot.get("active_joints").and_then(toml::Value::as_array);
    let active: Vec<String> = names
        .into_iter()
        .flatten()
        .map(|n| n.as_str().map(str::to_string))
        .collect::<Option<_>>()
        .ok_or_else(|| invalid(key, "must be a list of joint names (strings)"))?;
    let k = active.len();
    if k > MAX_REDUNDANT_JOINTS {
        return Err(invalid(
            key,
            format!("{k} joints: scenarios run 2 to {MAX_REDUNDANT_JOINTS} active joints"),
        ));
    }
    let q0 = numbers(robot.get("q0"), "robot.q0")?;
    if let Some(q0) = &q0 {
        sized("robot.q0", q0.len(), k)?;
    } else if !robot.contains_key("start_point") {
        return Err(invalid(
            "robot.q0",
            format!("a start is needed: {k} angles (rad) for the {k} robot.active_joints, or robot.start_point (a point of the task plane, solved by inverse kinematics)"),
        ));
    }
    let ik_seed = numbers(robot.remove("ik_seed").as_ref(), "robot.ik_seed")?;
    if let Some(seed) = &ik_seed {
        sized("robot.ik_seed", seed.len(), k)?;
        finite("robot.ik_seed", seed)?;
        // A placeholder: the two-joint validation refuses a seed beside robot.q0.
        robot.insert("ik_seed".into(), pair_of(seed));
    }
    let qd0 = numbers(robot.get("qd0"), "robot.qd0")?.unwrap_or_else(|| vec![0.0; k]);
    sized("robot.qd0", qd0.len(), k)?;
    let pair = |v: &[String]| toml::Value::Array(v[..2].iter().cloned().map(Into::into).collect());
    robot.insert("active_joints".into(), pair(&active));
    if let Some(q0) = &q0 {
        robot.insert("q0".into(), pair_of(q0));
    }
    robot.remove("qd0");
    Ok(SizedKeys {
        active,
        q0,
        ik_seed,
        qd0,
    })
}

/// The first two of k numbers, a two-joint placeholder.
fn pair_of(x: &[f64]) -> toml::Value {
    toml::Value::Array(vec![x[0].into(), x[1].into()])
}

/// A list of numbers at `key` (integers taken as numbers), if given.
fn numbers(v: Option<&toml::Value>, key: &str) -> Result<Option<Vec<f64>>, ScenarioError> {
    let Some(v) = v else { return Ok(None) };
    let list = v
        .as_array()
        .ok_or_else(|| invalid(key, "must be a list of numbers"))?;
    list.iter()
        .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
        .collect::<Option<Vec<f64>>>()
        .map(Some)
        .ok_or_else(|| invalid(key, "must be a list of numbers"))
}

/// `key` holds one value per active joint.
fn sized(key: &str, n: usize, k: usize) -> Result<(), ScenarioError> {
    if n == k {
        Ok(())
    } else {
        Err(invalid(
            key,
            format!(
                "{n} values for the {k} robot.active_joints: give one per joint, in their order"
            ),
        ))
    }
}

/// What the k-joint path does not run, refused naming the key (see the module docs).
pub(crate) fn refuse_unsupported(s: &Scenario) -> Result<(), ScenarioError> {
    let refuse = |key: &str, what: &str| Err(invalid(key, format!("{what}; {REDUNDANT_RUNS}")));
    if s.experiment.is_some() {
        return refuse("experiment", "the Section VI set-up is a two-joint run");
    }
    if s.sim.mode == Mode::Sampled && s.servo.form != ServoForm::Cascade {
        return refuse(
            "sim.mode",
            "\"sampled\" runs the redundant cascade's sampled form; the kinematic law on three or more joints has the continuous form only",
        );
    }
    let sampled = s.sim.mode == Mode::Sampled;
    if !s.sensor.is_empty() && !sampled {
        return refuse("sensor", "the camera's stages run in the k-joint sampled mode (sim.mode = \"sampled\"); the continuous k-joint camera sees the link at every instant, exactly");
    }
    if s.sensor.backlash.is_some() {
        return refuse(
            "sensor.backlash",
            "the camera's view through two joints' backlash is a two-joint stage",
        );
    }
    if !s.plant.is_empty() {
        return refuse(
            "plant",
            "joint friction and armature are two-joint runs' (the k-joint plant is the URDF's rigid-body dynamics)",
        );
    }
    if faults_given(&s.faults) && !sampled {
        return refuse(
            "faults",
            "camera faults are the sampled mode's (sim.mode = \"sampled\")",
        );
    }
    if s.servo.form != ServoForm::Cascade && s.servo.form != ServoForm::Kinematic {
        let form = s.servo.form.name();
        return refuse(
            "servo.form",
            &format!(
                "\"{form}\" is a two-joint controller (k joints run \"cascade\" and \"kinematic\")"
            ),
        );
    }
    if s.servo.form == ServoForm::Cascade {
        refuse_law_keys(s)?;
    }
    refuse_robot_keys(s)
}

fn faults_given(f: &FaultSection) -> bool {
    f.drop_probability != 0.0
        || !f.blackouts.is_empty()
        || !f.nan_frames_at.is_empty()
        || f.seed != 0
}

/// The cascade's keys the redundant cascade has no counterpart of.
fn refuse_law_keys(s: &Scenario) -> Result<(), ScenarioError> {
    let refuse = |key: &str, what: String| Err(invalid(key, format!("{what}; {REDUNDANT_RUNS}")));
    if s.robust.law != InnerLawChoice::SlidingMode {
        return refuse(
            "robust.law",
            format!("\"{}\" is a two-joint inner law", s.robust.law.name()),
        );
    }
    if let RhoSection::Paper70 { .. } = s.robust.rho {
        return refuse(
            "robust.rho.form",
            "\"paper70\": (70) is written with det J of the 2 x 2 model (25); for k joints use \"per_body\", \"norm_bounds\" or \"derived\" (RedundantRho)".into(),
        );
    }
    let (viscous, coulomb) = s.robust.rho.friction();
    if viscous != 0.0 || coulomb != 0.0 {
        return refuse(
            "robust.rho.viscous",
            "the joint friction's part of rho is a two-joint run's (the k-joint plant has no friction)".into(),
        );
    }
    if let Some(v) = s
        .servo
        .image_velocity
        .filter(|v| *v != ImageVelocityChoice::Model)
    {
        return refuse(
            "servo.image_velocity",
            format!("\"{}\": the redundant cascade takes dy_c/dt from its estimate K-hat_p J qdot (\"model\") only", v.name()),
        );
    }
    if s.servo.desired_start != super::DesiredStart::Reference {
        return refuse(
            "servo.desired_start",
            "\"measured\" is a two-joint run's (the k-joint run starts y*_c at r(0), or at initial.ystar_c)".into(),
        );
    }
    if s.robust.implicit_alpha != 1.0 && s.sim.mode != Mode::Sampled {
        return refuse(
            "robust.implicit_alpha",
            "is the implicit law's, which runs in the sampled mode (sim.mode = \"sampled\")".into(),
        );
    }
    Ok(())
}

/// `[robot]` and `[sim]` keys the k-joint run has no counterpart of.
fn refuse_robot_keys(s: &Scenario) -> Result<(), ScenarioError> {
    let refuse = |key: &str, what: &str| Err(invalid(key, format!("{what}; {REDUNDANT_RUNS}")));
    if s.robot.marker.is_some() {
        return refuse(
            "robot.marker",
            "the k-joint task's point is the link's origin (RedundantTask has no marker)",
        );
    }
    if s.robot.position_limits == PositionLimits::EndStop {
        return refuse(
            "robot.position_limits",
            "\"end_stop\" is the two-joint plant's (the k-joint run takes \"stop\" or \"ignore\")",
        );
    }
    if s.sim.coordinates == super::CoordinatesChoice::Sliding {
        return refuse(
            "sim.coordinates",
            "\"sliding\" is the two-joint cascade's (the k-joint run integrates the joint coordinates, \"joint\" or \"auto\")",
        );
    }
    Ok(())
}
