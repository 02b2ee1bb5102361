//! What the two-joint ([`super::init`]) and the k-joint (`init_redundant`) `iivs init` share:
//! the options, the errors, the scenario written, the locked joints' angles and the camera's
//! scale.

use std::fmt::Write as _;

use nalgebra::Matrix2;

use crate::task::valid_lock_angle;
use crate::Model;

/// What `iivs init` is given.
#[derive(Clone, Debug)]
pub struct InitOptions {
    /// The URDF as the scenario will name it (`robot.urdf`, relative to the scenario's folder
    /// or absolute).
    pub urdf_path: String,
    pub link: String,
    /// The active joints: two, or three to six about parallel axes (a k-joint scenario,
    /// `init_redundant`).
    pub active: Vec<String>,
    /// Locked joints given (the others are chosen).
    pub locked: Vec<(String, f64)>,
    /// K_p of (71): rotation phi (rad) and discrepancy h.
    pub camera: (f64, f64),
}

/// Why no scenario can be written.
#[derive(Debug, thiserror::Error)]
pub enum InitError {
    #[error("the URDF: {0}")]
    Model(String),
    #[error("the planar task of {active:?} moving '{link}': {reason}")]
    Task {
        link: String,
        active: Vec<String>,
        reason: String,
    },
    #[error("the camera phi = {phi}, h = {h}: {reason}")]
    Camera { phi: f64, h: f64, reason: String },
    #[error("no start for {active:?}: {reason}")]
    NoStart { active: Vec<String>, reason: String },
    #[error("{0} active joints: iivs init takes two, or three to six about parallel axes")]
    JointCount(usize),
}

/// The scenario written, and the choices made (one line each, also in its comments).
#[derive(Clone, Debug)]
pub struct InitScenario {
    pub toml: String,
    pub choices: Vec<String>,
    /// The start angles, one per active joint.
    pub q0: Vec<f64>,
    /// The ellipse's radius r in the image.
    pub radius: f64,
}

/// The plant's mass scale the scenario writes (the controller's URDF is the nominal model).
pub(super) const PLANT_MASS_SCALE: f64 = 1.2;

/// The smaller singular value of K_p: the image radius per plane radius in the worst direction.
pub(super) fn camera_scale(kp: &Matrix2<f64>) -> f64 {
    kp.singular_values().min()
}

/// The angle of every joint neither active nor given: 0 within the limits, else the middle.
pub(super) fn choose_locks(
    model: &Model,
    options: &InitOptions,
    choices: &mut Vec<String>,
) -> Result<Vec<(String, f64)>, InitError> {
    for name in options
        .active
        .iter()
        .chain(options.locked.iter().map(|l| &l.0))
    {
        if model.joint_id(name).is_none() {
            return Err(InitError::Model(format!(
                "no joint named '{name}' (joints: {})",
                model.joint_names().join(", ")
            )));
        }
    }
    let mut locks = options.locked.clone();
    for joint in &model.joints {
        let given = locks.iter().any(|(n, _)| *n == joint.name);
        if given || options.active.contains(&joint.name) {
            continue;
        }
        let lim = joint.limits;
        let angle = valid_lock_angle(&lim);
        if angle != 0.0 {
            choices.push(format!(
                "{} locked at {angle:.4}: 0 is outside its limits [{}, {}], so the middle of them",
                joint.name, lim.lower, lim.upper
            ));
        }
        locks.push((joint.name.clone(), angle));
    }
    Ok(locks)
}

/// The scenario's sections both kinds of init write alike, after `robot.q0`: the plant's mass
/// scale and torque limits, the locked joints, the camera, the curve of image radius `radius`,
/// the servo and the robust law's gains.
pub(super) fn write_shared_sections(
    t: &mut String,
    options: &InitOptions,
    locks: &[(String, f64)],
    radius: f64,
) {
    let _ = writeln!(t, "# The plant: every moving link 20 % heavier than the controller's URDF.\nplant_mass_scale = {PLANT_MASS_SCALE:?}\ntorque_limits = true");
    let _ = writeln!(t, "[robot.locked]\n# Every joint neither active nor listed would be locked at 0: all are listed.");
    for (n, q) in locks {
        let _ = writeln!(t, "{n:?} = {q:?}");
    }
    let (phi, h) = options.camera;
    let _ = writeln!(t, "\n[camera]\n# K_p of (71): rotation phi, discrepancy h; unknown to the controller.\nphi = {phi:?}\nh = {h:?}\nyc0 = [0.0, 0.0]");
    let _ = writeln!(t, "\n[reference]\n# An ellipse whose point at t = 0 (phase 0: centre + (r_x, 0)) is the first image point,\n# so camera, start and lock changes move it with the start.");
    let _ = writeln!(t, "kind = \"ellipse\"\nanchor = \"start\"\nradii = [{radius:?}, {:?}]\nomega = 0.5\nrate = 1.0", 0.75 * radius);
    let _ = writeln!(t, "\n[servo]\nform = \"cascade\"\n# Gamma = 4 r^2 I: the adaptation's scale grows with the square of the image signals.");
    let _ = writeln!(t, "gamma = {:?}\nlambda_f = 10.0\n# K-hat_p(0) = I: the camera is not known.\ntheta0 = [-1.0, 0.0, 0.0, -1.0]", 4.0 * radius * radius);
    let _ = writeln!(t, "\n[robust]\n# The image error's rate 2/s, four times the ellipse's 0.5 rad/s.\nlambda = 2.0\nk_d = [5.0, 5.0]\nepsilon = 1e-2");
}
