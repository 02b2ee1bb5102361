//! Named signals: what a controller computed at its last output or update, listed once by
//! name, unit and description ([`SignalInfo`]) and filled into a caller's slice, so that logs
//! and bindings read any controller's signals by name. The I&I controllers' signals are their
//! [`Diagnostics`] (the cascade's all of them: (46), (28), rho of (32)/(70), F of (31); the
//! kinematic law's v of (24) and the rest), one table for both.

use nalgebra::Vector2;

use super::ii_servo::Params;

/// One signal of a controller: its name (unique in the controller's list), unit and meaning.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SignalInfo {
    /// The name logs and bindings read it by.
    pub name: String,
    /// Its unit ("1" for a pure number, "0/1" for a flag).
    pub unit: String,
    /// What it is, with the paper's equation.
    pub description: String,
}

impl SignalInfo {
    /// A signal of these name, unit and description.
    pub fn new(
        name: impl Into<String>,
        unit: impl Into<String>,
        description: impl Into<String>,
    ) -> Self {
        Self {
            name: name.into(),
            unit: unit.into(),
            description: description.into(),
        }
    }
}

/// What a controller computed at its last output or update: its view of the loop (measured,
/// never true, quantities) for logging.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Time of the evaluation.
    pub t: f64,
    /// y of the nominal kinematics at the measured q.
    pub y: Vector2<f64>,
    /// The image point the law used (the last frame).
    pub y_c: Vector2<f64>,
    /// y^*_c.
    pub ystar_c: Vector2<f64>,
    /// The measured image error y_c - y^*_c.
    pub e_c: Vector2<f64>,
    /// v_r of (46) (cascade) or v of (24) (kinematic).
    pub v: Vector2<f64>,
    /// The image velocity the law used (cascade).
    pub y_c_dot: Vector2<f64>,
    /// s of (28) (cascade).
    pub s: Vector2<f64>,
    /// rho (cascade).
    pub rho: f64,
    /// The Cartesian force F of (31) (cascade).
    pub force: Vector2<f64>,
    /// The command sent (torques or joint velocities), after clipping.
    pub command: Vector2<f64>,
    /// theta-hat.
    pub theta_hat: Params,
    /// det J of the nominal kinematics.
    pub det_j: f64,
    /// Whether the command was clipped at a limit.
    pub saturated: bool,
    /// Whether the stale-frame watchdog holds the robot ([`super::watchdog`]).
    pub watchdog: bool,
    /// The age of the held frame's capture (s; discrete update, 0 in the continuous form).
    pub frame_age: f64,
    /// Frames dropped at the gate since the reset.
    pub outliers: u64,
}

/// One row of the I&I controllers' signal table.
struct Row {
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    /// Only the cascade computes it.
    cascade_only: bool,
    value: fn(&Diagnostics) -> f64,
}

const fn row(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    cascade_only: bool,
    value: fn(&Diagnostics) -> f64,
) -> Row {
    Row {
        name,
        unit,
        description,
        cascade_only,
        value,
    }
}

/// The I&I controllers' signals before theta-hat (which follows with its n_params entries),
/// then the rest.
const BEFORE_THETA: [Row; 19] = [
    row(
        "y_x",
        "m",
        "y of the nominal kinematics at the measured q (25), x",
        false,
        |d| d.y.x,
    ),
    row(
        "y_y",
        "m",
        "y of the nominal kinematics at the measured q (25), y",
        false,
        |d| d.y.y,
    ),
    row(
        "y_c_x",
        "image",
        "the image point the law used (its last frame), x",
        false,
        |d| d.y_c.x,
    ),
    row(
        "y_c_y",
        "image",
        "the image point the law used (its last frame), y",
        false,
        |d| d.y_c.y,
    ),
    row("ystar_c_x", "image", "y*_c of (66), x", false, |d| {
        d.ystar_c.x
    }),
    row("ystar_c_y", "image", "y*_c of (66), y", false, |d| {
        d.ystar_c.y
    }),
    row(
        "e_c_x",
        "image",
        "the measured image error y_c - y*_c, x",
        false,
        |d| d.e_c.x,
    ),
    row(
        "e_c_y",
        "image",
        "the measured image error y_c - y*_c, y",
        false,
        |d| d.e_c.y,
    ),
    row(
        "v_x",
        "law length/s",
        "v_r of (46) (cascade) or v of (24) (kinematic), x",
        false,
        |d| d.v.x,
    ),
    row(
        "v_y",
        "law length/s",
        "v_r of (46) (cascade) or v of (24) (kinematic), y",
        false,
        |d| d.v.y,
    ),
    row(
        "y_c_dot_x",
        "image/s",
        "the image velocity the law used, x",
        true,
        |d| d.y_c_dot.x,
    ),
    row(
        "y_c_dot_y",
        "image/s",
        "the image velocity the law used, y",
        true,
        |d| d.y_c_dot.y,
    ),
    row(
        "s_x",
        "m/s",
        "the sliding variable s of (28), x",
        true,
        |d| d.s.x,
    ),
    row(
        "s_y",
        "m/s",
        "the sliding variable s of (28), y",
        true,
        |d| d.s.y,
    ),
    row(
        "rho",
        "N",
        "the bound rho of (32)/(70) the inner law used",
        true,
        |d| d.rho,
    ),
    row(
        "force_x",
        "N",
        "the Cartesian force F of (31), x",
        true,
        |d| d.force.x,
    ),
    row(
        "force_y",
        "N",
        "the Cartesian force F of (31), y",
        true,
        |d| d.force.y,
    ),
    row(
        "command_1",
        "N m or rad/s",
        "the command sent (torque or joint velocity), after clipping, joint 1",
        false,
        |d| d.command.x,
    ),
    row(
        "command_2",
        "N m or rad/s",
        "the command sent (torque or joint velocity), after clipping, joint 2",
        false,
        |d| d.command.y,
    ),
];

/// The I&I controllers' signals after theta-hat.
const AFTER_THETA: [Row; 5] = [
    row(
        "det_j",
        "m^2",
        "det J of the nominal kinematics",
        false,
        |d| d.det_j,
    ),
    row(
        "saturated",
        "0/1",
        "whether the command was clipped at a limit",
        false,
        |d| d.saturated as u8 as f64,
    ),
    row(
        "watchdog",
        "0/1",
        "whether the stale-frame watchdog holds the robot (no valid frame within max_frame_age)",
        false,
        |d| d.watchdog as u8 as f64,
    ),
    row(
        "frame_age",
        "s",
        "the age of the held frame's capture at the reading (discrete update)",
        false,
        |d| d.frame_age,
    ),
    row(
        "outlier_frames",
        "1",
        "frames dropped at the frame gate since the reset (discrete update)",
        false,
        |d| d.outliers as f64,
    ),
];

fn rows(cascade: bool) -> impl Iterator<Item = &'static Row> {
    BEFORE_THETA
        .iter()
        .filter(move |r| cascade || !r.cascade_only)
}

fn rows_after() -> impl Iterator<Item = &'static Row> {
    AFTER_THETA.iter()
}

/// The signal list of an I&I controller (the cascade's with `cascade`) with `n_params`
/// adapted parameters.
pub(crate) fn diagnostic_signals(cascade: bool, n_params: usize) -> Vec<SignalInfo> {
    let info = |r: &Row| SignalInfo::new(r.name, r.unit, r.description);
    let mut list: Vec<SignalInfo> = rows(cascade).map(info).collect();
    list.extend((1..=n_params).map(|i| {
        SignalInfo::new(
            format!("theta_hat_{i}"),
            "law length / image",
            format!("theta-hat of (13)/(43), entry {i}"),
        )
    }));
    list.extend(rows_after().map(info));
    list
}

/// The number of signals of [`diagnostic_signals`].
pub(crate) fn diagnostic_count(cascade: bool, n_params: usize) -> usize {
    rows(cascade).count() + n_params + AFTER_THETA.len()
}

/// The values of [`diagnostic_signals`] from `d`, into the first
/// [`diagnostic_count`] numbers of `out` (which holds at least that many).
pub(crate) fn diagnostic_values(d: &Diagnostics, cascade: bool, n_params: usize, out: &mut [f64]) {
    let mut k = 0;
    for r in rows(cascade) {
        out[k] = (r.value)(d);
        k += 1;
    }
    for i in 0..n_params {
        out[k] = d.theta_hat[i];
        k += 1;
    }
    for r in rows_after() {
        out[k] = (r.value)(d);
        k += 1;
    }
}
