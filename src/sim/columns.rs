//! The columns of a run's table (trajectory.csv, [`crate::records::Records`]), each declared
//! once here: its name, unit, legend text, meaning and how it is computed from the loop's
//! [`Signals`] (or the experiment's own [`ExperimentSignals`]). The CSV header and the rows
//! ([`Layout`]), the summary's figures ([`super::tally`]), the paper figures
//! ([`super::figures`]) and the animation ([`super::animate`]) read columns through these
//! handles, never by a name of their own.
//!
//! A run's columns are, in order: [`BEFORE_THETA`], theta-hat's entries ([`THETA`]),
//! [`AFTER_THETA`], the experiment's [`EXPERIMENT`] (an `[experiment]` run only), and the
//! controller's own signals ([`crate::control::Controller::own_signals`]: an adaptive inner
//! law's base-parameter estimates pi-hat, named by base parameter).
//!
//! To add a column computed from the loop's signals: one entry in one of the lists below (and
//! `cargo run -- scenario --columns > docs/columns.md`).

use std::fmt::Write as _;

use nalgebra::Vector2;

use super::closed_loop::Signals;
use crate::control::{Controller, SignalInfo};
use crate::records::Records;

/// What a row is computed from: the time, the loop's signals and, in an `[experiment]` run,
/// the experiment's own.
pub struct RowInput<'a> {
    pub t: f64,
    pub sig: &'a Signals,
    pub experiment: Option<&'a ExperimentSignals>,
}

/// The Section VI experiment's quantities that the loop's [`Signals`] do not hold.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExperimentSignals {
    /// The joint velocity commands sent to the velocity servo.
    pub qd_cmd: Vector2<f64>,
    /// The motor-side joint angles.
    pub q_m: Vector2<f64>,
    /// The image point of the frame the controller last received.
    pub y_c_held: Vector2<f64>,
}

/// One column: a typed handle that every reader of a run's table uses.
#[derive(Debug)]
pub struct Column {
    /// The name in the CSV header.
    pub name: &'static str,
    /// Its unit ("image" for image units or pixels, "law length" for the controller's
    /// Cartesian unit: m, or mm in the experiment).
    pub unit: &'static str,
    /// The legend text of figures.
    pub label: &'static str,
    /// What it is, with the paper's equation.
    pub description: &'static str,
    value: fn(&RowInput) -> f64,
}

impl Column {
    /// Its position among `names` (a table's header).
    pub fn position(&self, names: &[String]) -> Option<usize> {
        names.iter().position(|c| c == self.name)
    }

    /// Its values in `r`, one per row (`None` if the table lacks it).
    pub fn of(&self, r: &Records) -> Option<Vec<f64>> {
        r.column(self.name)
    }

    /// Whether `r` has it.
    pub fn in_table(&self, r: &Records) -> bool {
        r.has(self.name)
    }

    /// The value of a row.
    pub fn value(&self, input: &RowInput) -> f64 {
        (self.value)(input)
    }
}

const fn col(
    name: &'static str,
    unit: &'static str,
    label: &'static str,
    description: &'static str,
    value: fn(&RowInput) -> f64,
) -> Column {
    Column {
        name,
        unit,
        label,
        description,
        value,
    }
}

/// The experiment's value of a row (NaN outside an experiment, which never has the column).
fn exp(r: &RowInput, f: fn(&ExperimentSignals) -> f64) -> f64 {
    r.experiment.map_or(f64::NAN, f)
}

pub const T: Column = col("t", "s", "t", "time", |r| r.t);
pub const Y1: Column = col(
    "y1",
    "m",
    "y1",
    "the plant's end effector in the task plane (25), x",
    |r| r.sig.y.x,
);
pub const Y2: Column = col(
    "y2",
    "m",
    "y2",
    "the plant's end effector in the task plane (25), y",
    |r| r.sig.y.y,
);
pub const YC1: Column = col(
    "yc1",
    "image",
    "y_c1",
    "its true image y_c (the camera on the plant), x",
    |r| r.sig.y_c.x,
);
pub const YC2: Column = col(
    "yc2",
    "image",
    "y_c2",
    "its true image y_c (the camera on the plant), y",
    |r| r.sig.y_c.y,
);
pub const YCD1: Column = col(
    "ycd1",
    "image",
    "y*_c1",
    "the desired image y*_c of (66), x",
    |r| r.sig.ystar_c.x,
);
pub const YCD2: Column = col(
    "ycd2",
    "image",
    "y*_c2",
    "the desired image y*_c of (66), y",
    |r| r.sig.ystar_c.y,
);
pub const EC1: Column = col(
    "ec1",
    "image",
    "e_c1",
    "the true image error e_c = y_c - y*_c, x",
    |r| r.sig.e_c.x,
);
pub const EC2: Column = col(
    "ec2",
    "image",
    "e_c2",
    "the true image error e_c = y_c - y*_c, y",
    |r| r.sig.e_c.y,
);
pub const S1: Column = col(
    "s1",
    "law length/s",
    "s1",
    "the sliding variable s of (28), x (cascade; 0 otherwise)",
    |r| r.sig.s.x,
);
pub const S2: Column = col(
    "s2",
    "law length/s",
    "s2",
    "the sliding variable s of (28), y (cascade; 0 otherwise)",
    |r| r.sig.s.y,
);
pub const RHO: Column = col(
    "rho",
    "N",
    "ρ",
    "the bound rho of (32)/(70) the inner law used (cascade; 0 otherwise)",
    |r| r.sig.rho,
);
pub const TAU1: Column = col(
    "tau1",
    "N m",
    "τ1",
    "the joint torque applied, after saturation, joint 1 (0 for a velocity command)",
    |r| r.sig.tau.x,
);
pub const TAU2: Column = col(
    "tau2",
    "N m",
    "τ2",
    "the joint torque applied, after saturation, joint 2 (0 for a velocity command)",
    |r| r.sig.tau.y,
);
pub const Q1: Column = col("q1", "rad", "q1", "the joint angle, joint 1", |r| r.sig.q.x);
pub const Q2: Column = col("q2", "rad", "q2", "the joint angle, joint 2", |r| r.sig.q.y);
pub const QD1: Column = col(
    "qd1",
    "rad/s",
    "qd1",
    "the joint velocity (the command, for a velocity command), joint 1",
    |r| r.sig.qd.x,
);
pub const QD2: Column = col(
    "qd2",
    "rad/s",
    "qd2",
    "the joint velocity (the command, for a velocity command), joint 2",
    |r| r.sig.qd.y,
);
pub const F1: Column = col(
    "F1",
    "N",
    "F1",
    "the Cartesian force F of (31) applied through tau = J^T F, x",
    |r| r.sig.force.x,
);
pub const F2: Column = col(
    "F2",
    "N",
    "F2",
    "the Cartesian force F of (31) applied through tau = J^T F, y",
    |r| r.sig.force.y,
);
pub const V1: Column = col(
    "v1",
    "law length/s",
    "v1",
    "v_r of (46) (cascade) or v of (24) (kinematic), x",
    |r| r.sig.v.x,
);
pub const V2: Column = col(
    "v2",
    "law length/s",
    "v2",
    "v_r of (46) (cascade) or v of (24) (kinematic), y",
    |r| r.sig.v.y,
);
pub const DET_J: Column = col(
    "det_j",
    "m^2",
    "det J",
    "det J of the nominal kinematics",
    |r| r.sig.det_j,
);
pub const SATURATED: Column = col(
    "saturated",
    "0/1",
    "saturated",
    "whether the command was clipped at a limit (at the sample or since the previous row)",
    |r| r.sig.saturated as u8 as f64,
);
pub const ECM1: Column = col(
    "ecm1",
    "image",
    "e_cm1",
    "the image error the controller measured (its last frame against y*_c), x",
    |r| r.sig.e_c_measured.x,
);
pub const ECM2: Column = col(
    "ecm2",
    "image",
    "e_cm2",
    "the image error the controller measured (its last frame against y*_c), y",
    |r| r.sig.e_c_measured.y,
);
pub const QDCMD1: Column = col(
    "qdcmd1",
    "rad/s",
    "qd_cmd1",
    "the joint velocity command sent to the velocity servo, joint 1",
    |r| exp(r, |e| e.qd_cmd.x),
);
pub const QDCMD2: Column = col(
    "qdcmd2",
    "rad/s",
    "qd_cmd2",
    "the joint velocity command sent to the velocity servo, joint 2",
    |r| exp(r, |e| e.qd_cmd.y),
);
pub const QM1: Column = col(
    "qm1",
    "rad",
    "q_m1",
    "the motor-side joint angle, joint 1",
    |r| exp(r, |e| e.q_m.x),
);
pub const QM2: Column = col(
    "qm2",
    "rad",
    "q_m2",
    "the motor-side joint angle, joint 2",
    |r| exp(r, |e| e.q_m.y),
);
pub const YCM1: Column = col(
    "ycm1",
    "image",
    "y_cm1",
    "the image point of the frame the controller last received, x",
    |r| exp(r, |e| e.y_c_held.x),
);
pub const YCM2: Column = col(
    "ycm2",
    "image",
    "y_cm2",
    "the image point of the frame the controller last received, y",
    |r| exp(r, |e| e.y_c_held.y),
);

/// Every run's columns before theta-hat's.
pub const BEFORE_THETA: [&Column; 12] = [
    &T, &Y1, &Y2, &YC1, &YC2, &YCD1, &YCD2, &EC1, &EC2, &S1, &S2, &RHO,
];

/// Every run's columns after theta-hat's.
pub const AFTER_THETA: [&Column; 14] = [
    &TAU1, &TAU2, &Q1, &Q2, &QD1, &QD2, &F1, &F2, &V1, &V2, &DET_J, &SATURATED, &ECM1, &ECM2,
];

/// An `[experiment]` run's own columns, after [`AFTER_THETA`].
pub const EXPERIMENT: [&Column; 6] = [&QDCMD1, &QDCMD2, &QM1, &QM2, &YCM1, &YCM2];

/// A family of numbered columns (`theta1`, `theta2`, ...).
#[derive(Debug)]
pub struct Family {
    /// The name's stem; entry i (from 1) is `{prefix}{i}`.
    pub prefix: &'static str,
    pub unit: &'static str,
    /// The legend text's stem.
    pub label: &'static str,
    pub description: &'static str,
}

impl Family {
    /// The name of entry `i` (from 1).
    pub fn name(&self, i: usize) -> String {
        format!("{}{i}", self.prefix)
    }

    /// The legend text of entry `i` (from 1).
    pub fn label(&self, i: usize) -> String {
        format!("{}{i}", self.label)
    }

    /// The position of entry `i` among `names`.
    pub fn position(&self, names: &[String], i: usize) -> Option<usize> {
        let name = self.name(i);
        names.iter().position(|c| *c == name)
    }
}

/// theta-hat's entries, one per adapted parameter (4, or 6 with bias columns).
pub const THETA: Family = Family {
    prefix: "theta",
    unit: "law length/image",
    label: "θ",
    description: "entry i of theta-hat of (13)/(43), the row-major vec of Theta-hat (entries \
                  5, 6: the bias columns')",
};

/// A column of a run of three or more joints only ([`crate::sim::redundant`]): its values come
/// from the k-joint driver (`sim::drive::redundant`), not from the two-joint [`Signals`].
#[derive(Debug)]
pub struct KColumn {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
}

impl KColumn {
    /// Its position among `names` (a table's header).
    pub fn position(&self, names: &[String]) -> Option<usize> {
        names.iter().position(|c| c == self.name)
    }
}

/// A k-joint run's torque of joint i: `tau1` ... `tauk` (the two-joint `tau1`, `tau2` extended).
pub const JOINT_TAU: Family = Family {
    prefix: "tau",
    unit: "N m",
    label: "τ",
    description: "the torque applied to active joint i, tau = J^T F + N^T tau_0 (clipped at the \
                  URDF effort limit with robot.torque_limits)",
};

/// A k-joint run's angle of joint i: `q1` ... `qk`.
pub const JOINT_Q: Family = Family {
    prefix: "q",
    unit: "rad",
    label: "q",
    description: "the angle of active joint i (in robot.active_joints' order)",
};

/// A k-joint run's velocity of joint i: `qd1` ... `qdk`.
pub const JOINT_QD: Family = Family {
    prefix: "qd",
    unit: "rad/s",
    label: "qd",
    description: "the velocity of active joint i",
};

/// The smallest singular value of the 2 x k task Jacobian.
pub const SIGMA_MIN_J: KColumn = KColumn {
    name: "sigma_min_j",
    unit: "m/rad",
    description: "the smallest singular value of the nominal J (2 x k) at the plant's q (the \
                  run stops singular below robot.singularity_threshold)",
};

/// The posture error of the null-space law.
pub const POSTURE_ERROR: KColumn = KColumn {
    name: "posture_error",
    unit: "rad",
    description: "|q - q_rest|, the null-space posture law's error (posture.rest, default the \
                  start)",
};

/// The null-space part of the torque.
pub const NULL_TORQUE: KColumn = KColumn {
    name: "null_torque",
    unit: "N m",
    description: "|N^T tau_0|, the null-space part of the torque (the posture law, and with \
                  robust.nominal = \"model\" the nominal gravity's null-space part)",
};

/// A k-joint run's two-joint columns after the joints' (their meaning unchanged).
pub const REDUNDANT_AFTER_JOINTS: [&Column; 5] = [&F1, &F2, &V1, &V2, &SATURATED];

/// A k-joint run's own columns, last.
pub const REDUNDANT_OWN: [&KColumn; 3] = [&SIGMA_MIN_J, &POSTURE_ERROR, &NULL_TORQUE];

/// The header of a k-joint run of the kinematic law (`servo.form = "kinematic"`, an ideal
/// velocity-controlled arm whose `qd<i>` is the command): `t` ... `ec2`, theta-hat's,
/// [`JOINT_Q`], [`JOINT_QD`], `v1`, `v2` (v of (24)), [`SIGMA_MIN_J`], [`POSTURE_ERROR`]. The
/// cascade's `s1`, `s2`, `rho`, torques, forces, `saturated` and `null_torque` are left out:
/// the law has none.
pub fn redundant_kinematic_names(k: usize, n_params: usize) -> Vec<String> {
    let mut names: Vec<String> = BEFORE_THETA[..9]
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    names.extend((1..=n_params).map(|i| THETA.name(i)));
    for family in [&JOINT_Q, &JOINT_QD] {
        names.extend((1..=k).map(|i| family.name(i)));
    }
    names.extend([&V1, &V2].iter().map(|c| c.name.to_string()));
    names.extend(
        [&SIGMA_MIN_J, &POSTURE_ERROR]
            .iter()
            .map(|c| c.name.to_string()),
    );
    names
}

/// The header of a run of `k` joints with `n_params` theta-hat entries: [`BEFORE_THETA`],
/// theta-hat's, [`JOINT_TAU`], [`JOINT_Q`], [`JOINT_QD`] (each 1 to k),
/// [`REDUNDANT_AFTER_JOINTS`], [`REDUNDANT_OWN`]. Two-joint columns that have no meaning
/// for k joints (`det_j`, the measured `ecm1`, `ecm2`) are left out.
pub fn redundant_names(k: usize, n_params: usize) -> Vec<String> {
    let mut names: Vec<String> = BEFORE_THETA.iter().map(|c| c.name.to_string()).collect();
    names.extend((1..=n_params).map(|i| THETA.name(i)));
    for family in [&JOINT_TAU, &JOINT_Q, &JOINT_QD] {
        names.extend((1..=k).map(|i| family.name(i)));
    }
    names.extend(REDUNDANT_AFTER_JOINTS.iter().map(|c| c.name.to_string()));
    names.extend(REDUNDANT_OWN.iter().map(|c| c.name.to_string()));
    names
}

/// The columns of one run: the fixed ones, theta-hat's `n_params`, the experiment's and the
/// controller's own signals; the header and every row come from it.
#[derive(Clone, Debug)]
pub struct Layout {
    n_params: usize,
    experiment: bool,
    /// The controller's own signals ([`Controller::own_signals`]), the last of its list.
    own: Vec<SignalInfo>,
    /// The length of the controller's whole signal list.
    n_signals: usize,
    names: Vec<String>,
}

impl Layout {
    /// The columns of a run of `controller`, with the experiment's when `experiment`.
    pub fn new(controller: &dyn Controller, experiment: bool) -> Self {
        let all = controller.signals();
        let n_own = controller.own_signals().min(all.len());
        let own = all[all.len() - n_own..].to_vec();
        Self::of(controller.n_params(), experiment, own, all.len())
    }

    fn of(n_params: usize, experiment: bool, own: Vec<SignalInfo>, n_signals: usize) -> Self {
        let mut names: Vec<String> = BEFORE_THETA.iter().map(|c| c.name.to_string()).collect();
        names.extend((1..=n_params).map(|i| THETA.name(i)));
        names.extend(AFTER_THETA.iter().map(|c| c.name.to_string()));
        if experiment {
            names.extend(EXPERIMENT.iter().map(|c| c.name.to_string()));
        }
        names.extend(own.iter().map(|s| s.name.clone()));
        Self {
            n_params,
            experiment,
            own,
            n_signals,
            names,
        }
    }

    /// The columns of a table without controller signals (for tests and readers).
    pub fn fixed(n_params: usize, experiment: bool) -> Self {
        Self::of(n_params, experiment, Vec::new(), 0)
    }

    /// The header.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The number of theta-hat columns.
    pub fn n_params(&self) -> usize {
        self.n_params
    }

    /// The controller's own signals that are columns (the last of the header).
    pub fn own(&self) -> &[SignalInfo] {
        &self.own
    }

    /// One row at `input`, the controller's own signals read from `controller` (one
    /// allocation, of the row's final size).
    pub fn row(&self, input: &RowInput, controller: &dyn Controller) -> Vec<f64> {
        let extra = if self.own.is_empty() {
            0
        } else {
            self.n_signals
        };
        let mut r = Vec::with_capacity(self.names.len() + extra);
        r.extend(BEFORE_THETA.iter().map(|c| c.value(input)));
        r.extend_from_slice(&input.sig.theta.as_slice()[..self.n_params]);
        r.extend(AFTER_THETA.iter().map(|c| c.value(input)));
        if self.experiment {
            r.extend(EXPERIMENT.iter().map(|c| c.value(input)));
        }
        if extra > 0 {
            let start = r.len();
            r.resize(start + self.n_signals, f64::NAN);
            if controller.signal_values(&mut r[start..]).is_err() {
                r[start..].fill(f64::NAN);
            }
            let own_from = start + self.n_signals - self.own.len();
            r.copy_within(own_from.., start);
            r.truncate(start + self.own.len());
        }
        r
    }
}

/// One markdown table row.
fn table_row(out: &mut String, name: &str, unit: &str, description: &str) {
    let _ = writeln!(out, "| `{name}` | {unit} | {description} |");
}

/// docs/columns.md: every column of trajectory.csv with its unit and meaning, from the table
/// (`iivs scenario --columns`).
pub fn reference() -> String {
    let mut out = String::from(
        "# trajectory.csv's columns\n\n\
         Generated from `src/sim/columns.rs` by `iivs scenario --columns` (do not edit: \
         `cargo run -- scenario --columns > docs/columns.md`; `tests/columns.rs` fails when this \
         file and the table differ). One row per output sample (`sim.output_rate`); numbers in \
         Rust's float syntax (`NaN`, `inf` included). Units: `image` is the camera's image unit \
         (`camera.image_unit`: image units in Section V, px in Section VI); `law length` is the \
         controller's Cartesian unit (m, or `experiment.cartesian_unit`).\n\n\
         The columns in order: every run's first ones, theta-hat's, every run's last ones, then \
         an `[experiment]` run's own, then the controller's own signals.\n\n\
         | column | unit | meaning |\n|---|---|---|\n",
    );
    for c in BEFORE_THETA {
        table_row(&mut out, c.name, c.unit, c.description);
    }
    let theta = format!(
        "{}; i = 1 ... n_params (4, or 6 with bias columns)",
        THETA.description
    );
    table_row(
        &mut out,
        &format!("{}<i>", THETA.prefix),
        THETA.unit,
        &theta,
    );
    for c in AFTER_THETA {
        table_row(&mut out, c.name, c.unit, c.description);
    }
    out.push_str("\nAn `[experiment]` run (Section VI) adds:\n\n| column | unit | meaning |\n|---|---|---|\n");
    for c in EXPERIMENT {
        table_row(&mut out, c.name, c.unit, c.description);
    }
    redundant_reference(&mut out);
    out.push_str(
        "\nThe controller's own signals follow (`Controller::own_signals`): with \
         `robust.law = \"adaptive\"`, the adaptive inner law's base-parameter estimates pi-hat \
         (docs/adaptive.md), one column per base parameter of the task, named \
         `pi_hat_<joint>_<parameter>` after the parameter whose column of the regressor it is \
         (`m`, `mcx`, `mcy`, `mcz`, `Ixx`, `Ixy`, `Iyy`, `Ixz`, `Iyz`, `Izz` of that joint's \
         body; a base parameter also holds the dependent ones). summary.json's `estimates` \
         gives each one's final value beside the plant's true base parameter, and \
         `estimates.png` draws them.\n",
    );
    out
}

/// docs/columns.md's section on a run of three or more joints.
fn redundant_reference(out: &mut String) {
    out.push_str(
        "\nA run of three or more active joints (docs/redundant.md, \"In a scenario\") has, in \
         order: every run's first columns (`t` ... `rho`), theta-hat's, then per joint i = 1 \
         ... k:\n\n| column | unit | meaning |\n|---|---|---|\n",
    );
    for f in [&JOINT_TAU, &JOINT_Q, &JOINT_QD] {
        table_row(out, &format!("{}<i>", f.prefix), f.unit, f.description);
    }
    out.push_str("\nthen:\n\n| column | unit | meaning |\n|---|---|---|\n");
    for c in REDUNDANT_AFTER_JOINTS {
        table_row(out, c.name, c.unit, c.description);
    }
    for c in REDUNDANT_OWN {
        table_row(out, c.name, c.unit, c.description);
    }
    out.push_str(
        "\n(`det_j`, `ecm1` and `ecm2` are not in it: J is 2 x k, and the camera is the plain \
         one, so the measured error is the true one.) With `servo.form = \"kinematic\"` (an \
         ideal velocity-controlled arm, `qd<i>` the command it follows) the columns are `t` \
         ... `ec2`, theta-hat's, `q<i>`, `qd<i>`, `v1`, `v2` (v of (24)), `sigma_min_j`, \
         `posture_error`: the law has no s, rho, torque or force.\n",
    );
}

/// A column as the figures read it.
#[cfg(feature = "figures")]
fn series(c: &Column) -> crate::plots::Series {
    crate::plots::Series::new(c.name, c.label)
}

/// The columns the paper figures read, with theta-hat's first `n_params` entries (at least
/// four are asked for, so a table without them says so on the figure).
#[cfg(feature = "figures")]
pub fn paper_columns(n_params: usize) -> crate::plots::PaperColumns {
    let theta = |i: usize| crate::plots::Series::new(THETA.name(i), THETA.label(i));
    crate::plots::PaperColumns {
        t: series(&T),
        error: [series(&EC1), series(&EC2)],
        torque: vec![series(&TAU1), series(&TAU2)],
        image: [series(&YC1), series(&YC2)],
        desired: [series(&YCD1), series(&YCD2)],
        parameters: (1..=n_params.max(4)).map(theta).collect(),
        command: [series(&V1), series(&V2)],
    }
}

/// The columns the animation reads.
#[cfg(feature = "animation")]
pub const ANIMATION: crate::plots::animation::AnimationColumns<'static> =
    crate::plots::animation::AnimationColumns {
        t: T.name,
        q: &[Q1.name, Q2.name],
        image: [YC1.name, YC2.name],
        desired: [YCD1.name, YCD2.name],
        error: [EC1.name, EC2.name],
        saturated: SATURATED.name,
    };
