//! The C ABI against the library it wraps: the cascade built from C gains and the controller
//! built from scenario TOML give, reading for reading, the same commands as the library's own
//! objects built directly; NULL pointers, wrong lengths and non-finite numbers are refused
//! with their codes and a message naming the argument; a failed call's message is the handle's
//! until the next call.

use std::ffi::{c_char, CStr, CString};
use std::ptr::{null, null_mut};

use iivs::control::{
    CascadeController, CascadeOptions, Command, DesiredTrajectory, Ellipse, Form, IiOptions,
    Measurement, RobustLaw, Smoothing,
};
use iivs::nalgebra::{Matrix2, Vector2, Vector4};
use iivs::sim::{Scenario, DEFAULT_SCENARIO};
use iivs::task::{
    derive_bounds, DerivedBoundsOptions, NominalLaw, PlanarTask, PlanarTaskSpec, Rho,
};
use iivs_capi::*;

const UR5: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/ur5.urdf");

fn c(s: &str) -> CString {
    CString::new(s).unwrap()
}

fn message(buf: &[c_char]) -> String {
    // SAFETY: the library NUL-terminates the buffer.
    unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_str()
        .unwrap()
        .to_string()
}

fn controller_message(ctrl: *const IivsController) -> String {
    // SAFETY: a live controller's message is NUL-terminated.
    unsafe { CStr::from_ptr(iivs_controller_last_error(ctrl)) }
        .to_str()
        .unwrap()
        .to_string()
}

/// The UR5's shoulder and elbow task of `model` through the C ABI.
fn task_of(model: *const IivsModel) -> *mut IivsTask {
    let (link, j1, j2) = (c("tool0"), c("shoulder_lift_joint"), c("elbow_joint"));
    let mut buf = [0 as c_char; 256];
    // SAFETY: valid strings and buffers.
    unsafe {
        let spec = IivsTaskSpec {
            link: link.as_ptr(),
            active: [j1.as_ptr(), j2.as_ptr()],
            locked_names: null(),
            locked_values: null(),
            n_locked: 0,
        };
        let mut task = null_mut();
        let st = iivs_task_new(model, &spec, &mut task, buf.as_mut_ptr(), 256);
        assert_eq!(st, IivsStatus::Ok, "{}", message(&buf));
        task
    }
}

/// The UR5's shoulder and elbow task through the C ABI.
fn ur5_task() -> *mut IivsTask {
    let path = c(UR5);
    let mut model = null_mut();
    let mut buf = [0 as c_char; 256];
    // SAFETY: valid strings and buffers.
    unsafe {
        let st = iivs_model_from_urdf_file(path.as_ptr(), &mut model, buf.as_mut_ptr(), 256);
        assert_eq!(st, IivsStatus::Ok, "{}", message(&buf));
        let task = task_of(model);
        iivs_model_free(model);
        task
    }
}

/// robot_loop's gains (the implicit law at 1 kHz, rho derived, F-hat nominal), in C and Rust.
fn gains(radius: f64) -> (IivsCascadeGains, CascadeOptions) {
    let mut g = std::mem::MaybeUninit::<IivsCascadeGains>::uninit();
    // SAFETY: writable.
    assert_eq!(
        unsafe { iivs_cascade_gains_default(g.as_mut_ptr()) },
        IivsStatus::Ok
    );
    // SAFETY: filled by the call above.
    let mut g = unsafe { g.assume_init() };
    let gamma = 0.25 * radius * radius;
    g.lambda = 2.0;
    g.gamma = [gamma, 0.0, 0.0, gamma];
    g.theta_hat0 = [-1.0, 0.0, 0.0, -1.0];
    g.k_d = [5.0, 5.0];
    g.smoothing = IivsSmoothing::Implicit as u32;
    g.rho_form = IivsRhoForm::Derived as u32;
    g.rho_fraction = 0.3;
    g.rho_k = 0.1;
    g.nominal = IivsNominalLaw::Model as u32;
    g.period = 1e-3;
    let model = iivs::Model::from_urdf_file(UR5).unwrap();
    let task = PlanarTask::new(
        &model,
        &PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]),
    )
    .unwrap();
    let bounds = derive_bounds(&task, &DerivedBoundsOptions::default()).unwrap();
    let o = CascadeOptions {
        servo: IiOptions {
            gamma: Matrix2::identity() * gamma,
            form: Form::Cascade { lambda: 2.0 },
            theta_hat0: Vector4::new(-1.0, 0.0, 0.0, -1.0),
            ..IiOptions::paper_section_v()
        },
        law: RobustLaw::new(Vector2::new(5.0, 5.0), 1e-2, Smoothing::Implicit).unwrap(),
        rho: Rho::derived(&bounds, NominalLaw::Model, 0.3, 0.1),
        nominal: NominalLaw::Model,
        period: Some(1e-3),
        ..CascadeOptions::paper_section_v()
    };
    (g, o)
}

/// A deterministic wandering reading at tick `k` (1 kHz), a frame every 33 ticks.
fn reading(k: usize) -> (f64, [f64; 2], [f64; 2], Option<IivsFrame>) {
    let t = k as f64 * 1e-3;
    let q = [0.1 * (1.3 * t).sin(), 2.0 + 0.2 * (0.7 * t).cos()];
    let qd = [0.13 * (1.3 * t).cos(), -0.14 * (0.7 * t).sin()];
    let frame = (k % 33 == 0).then(|| IivsFrame {
        y: [0.02 * (0.5 * t).cos(), 0.015 * (0.5 * t).sin()],
        stamp: t,
    });
    (t, q, qd, frame)
}

fn rust_measurement(t: f64, q: [f64; 2], qd: [f64; 2], f: Option<IivsFrame>) -> Measurement {
    let m = Measurement::joints(t, q.into(), qd.into());
    match f {
        Some(f) => m.with_frame(f.y.into(), f.stamp),
        None => m,
    }
}

/// Runs `n` readings through the C handle and the Rust controller, asserting equal commands.
fn same_commands(ctrl: *mut IivsController, rust: &mut dyn iivs::control::Controller, n: usize) {
    for k in 0..n {
        let (t, q, qd, frame) = reading(k);
        let m = IivsMeasurement {
            t,
            q: q.as_ptr(),
            q_len: 2,
            qdot: qd.as_ptr(),
            qdot_len: 2,
            frame: frame.as_ref().map_or(null(), |f| f as *const IivsFrame),
        };
        let rm = rust_measurement(t, q, qd, frame);
        let mut cmd = IivsCommand {
            kind: IivsCommandKind::JointVelocity,
            value: [f64::NAN; 2],
        };
        // SAFETY: live handle, valid measurement.
        unsafe {
            if k == 0 {
                assert_eq!(iivs_controller_reset(ctrl, &m), IivsStatus::Ok);
                rust.reset(&rm).unwrap();
            }
            let st = iivs_controller_update(ctrl, &m, &mut cmd);
            assert_eq!(st, IivsStatus::Ok, "{}", controller_message(ctrl));
        }
        let (kind, v) = match rust.update(&rm).unwrap() {
            Command::Torque(v) => (IivsCommandKind::Torque, v),
            Command::JointVelocity(v) => (IivsCommandKind::JointVelocity, v),
        };
        assert_eq!(cmd.kind, kind, "tick {k}");
        assert_eq!(cmd.value, [v.x, v.y], "tick {k}");
        assert!(
            v.iter().all(|x| x.is_finite()) && v.norm() > 0.0,
            "tick {k}: {v:?}"
        );
    }
}

fn ellipse() -> IivsEllipse {
    IivsEllipse {
        centre: [0.0, 0.0],
        radii: [0.04, 0.03],
        omega: 0.5,
        phase: 0.0,
    }
}

fn ur5_cascade() -> *mut IivsController {
    let task = ur5_task();
    let (g, _) = gains(0.04);
    let mut ctrl = null_mut();
    let mut buf = [0 as c_char; 512];
    // SAFETY: valid pointers.
    let st = unsafe {
        iivs_controller_new_cascade(task, &g, &ellipse(), &mut ctrl, buf.as_mut_ptr(), 512)
    };
    assert_eq!(st, IivsStatus::Ok, "{}", message(&buf));
    // SAFETY: the controller keeps its own copy of the task.
    unsafe { iivs_task_free(task) };
    ctrl
}

#[test]
fn the_cascade_from_c_gains_is_the_library_cascade() {
    let ctrl = ur5_cascade();
    let (_, o) = gains(0.04);
    let model = iivs::Model::from_urdf_file(UR5).unwrap();
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let task = PlanarTask::new(&model, &spec).unwrap();
    let e = Ellipse::new(Vector2::zeros(), Vector2::new(0.04, 0.03), 0.5, 0.0).unwrap();
    let mut rust =
        CascadeController::from_task(task, DesiredTrajectory::new(e).boxed(), o).unwrap();
    same_commands(ctrl, &mut rust, 2000);
    // SAFETY: live, freed once.
    unsafe { iivs_controller_free(ctrl) };
}

/// The default gains are the paper's Section V (`CascadeOptions::paper_section_v`).
#[test]
fn the_default_gains_are_the_papers_section_v() {
    let task = ur5_task();
    let mut g = std::mem::MaybeUninit::<IivsCascadeGains>::uninit();
    let mut ctrl = null_mut();
    let mut buf = [0 as c_char; 512];
    // SAFETY: valid pointers; the gains are filled before use.
    unsafe {
        assert_eq!(iivs_cascade_gains_default(g.as_mut_ptr()), IivsStatus::Ok);
        let g = g.assume_init();
        let st =
            iivs_controller_new_cascade(task, &g, &ellipse(), &mut ctrl, buf.as_mut_ptr(), 512);
        assert_eq!(st, IivsStatus::Ok, "{}", message(&buf));
        assert_eq!(
            iivs_cascade_gains_default(null_mut()),
            IivsStatus::NullPointer
        );
        iivs_task_free(task);
    }
    let model = iivs::Model::from_urdf_file(UR5).unwrap();
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let task = PlanarTask::new(&model, &spec).unwrap();
    let e = Ellipse::new(Vector2::zeros(), Vector2::new(0.04, 0.03), 0.5, 0.0).unwrap();
    let desired = DesiredTrajectory::new(e).boxed();
    let mut rust =
        CascadeController::from_task(task, desired, CascadeOptions::paper_section_v()).unwrap();
    same_commands(ctrl, &mut rust, 500);
    // SAFETY: live, freed once.
    unsafe { iivs_controller_free(ctrl) };
}

#[test]
fn the_scenario_controller_is_the_one_simulate_builds() {
    let toml = c(DEFAULT_SCENARIO);
    let mut ctrl = null_mut();
    let mut buf = [0 as c_char; 512];
    // SAFETY: valid pointers.
    let st =
        unsafe { iivs_controller_from_scenario(toml.as_ptr(), &mut ctrl, buf.as_mut_ptr(), 512) };
    assert_eq!(st, IivsStatus::Ok, "{}", message(&buf));
    // "auto" is "model" for a loop calling update (the continuous simulation's "sensor" is no
    // real camera's).
    let model = ["servo.image_velocity=\"model\"".to_string()];
    let s = Scenario::parse(DEFAULT_SCENARIO, "test", &model).unwrap();
    let mut rust = iivs::sim::Plan::new(&s)
        .unwrap()
        .closed_loop()
        .unwrap()
        .controller;
    same_commands(ctrl, rust.as_mut(), 500);
    // SAFETY: live, freed once.
    unsafe { iivs_controller_free(ctrl) };
}

#[test]
fn a_scenario_file_is_read_with_its_folder_as_base() {
    let path = c(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/ur5_planar.toml"
    ));
    let mut ctrl = null_mut();
    let mut buf = [0 as c_char; 512];
    // SAFETY: valid pointers.
    let st = unsafe {
        iivs_controller_from_scenario_file(path.as_ptr(), &mut ctrl, buf.as_mut_ptr(), 512)
    };
    assert_eq!(st, IivsStatus::Ok, "{}", message(&buf));
    // SAFETY: live, freed once.
    unsafe { iivs_controller_free(ctrl) };
}

#[test]
fn constructors_refuse_with_a_code_and_a_message_in_the_callers_buffer() {
    let mut buf = [0 as c_char; 512];
    let mut model = null_mut();
    let missing = c("/nonexistent/arm.urdf");
    // SAFETY: valid pointers, or NULLs the functions must refuse.
    unsafe {
        let st = iivs_model_from_urdf_file(missing.as_ptr(), &mut model, buf.as_mut_ptr(), 512);
        assert_eq!(st, IivsStatus::Model);
        assert!(model.is_null());
        assert!(
            message(&buf).contains("/nonexistent/arm.urdf"),
            "{}",
            message(&buf)
        );
        let st = iivs_model_from_urdf_file(null(), &mut model, buf.as_mut_ptr(), 512);
        assert_eq!(st, IivsStatus::NullPointer);
        assert_eq!(message(&buf), "path is a null pointer");
        let bad = c("<robot name='x'><link name=");
        let st = iivs_model_from_urdf_text(bad.as_ptr(), &mut model, buf.as_mut_ptr(), 512);
        assert_eq!(st, IivsStatus::Model, "{}", message(&buf));
        // No message buffer: the code alone.
        let st = iivs_model_from_urdf_file(missing.as_ptr(), &mut model, null_mut(), 0);
        assert_eq!(st, IivsStatus::Model);
        let toml = c("[robot]\nurdf = 3");
        let mut ctrl = null_mut();
        let st = iivs_controller_from_scenario(toml.as_ptr(), &mut ctrl, buf.as_mut_ptr(), 512);
        assert_eq!(st, IivsStatus::Scenario, "{}", message(&buf));
        assert!(ctrl.is_null());
        let sensor =
            c(&DEFAULT_SCENARIO
                .replace("image_velocity = \"auto\"", "image_velocity = \"sensor\""));
        let st = iivs_controller_from_scenario(sensor.as_ptr(), &mut ctrl, buf.as_mut_ptr(), 512);
        assert_eq!(st, IivsStatus::Scenario, "{}", message(&buf));
        assert!(
            message(&buf).contains("image_velocity = \"sensor\""),
            "{}",
            message(&buf)
        );
        let st = iivs_controller_from_scenario(toml.as_ptr(), null_mut(), buf.as_mut_ptr(), 512);
        assert_eq!(
            (st, message(&buf).as_str()),
            (IivsStatus::NullPointer, "out is a null pointer")
        );
    }
}

/// An edit of the gains, the status it must give and a part of its message.
type GainsCase = (fn(&mut IivsCascadeGains), IivsStatus, &'static str);

#[test]
fn gains_out_of_range_are_refused_naming_the_field() {
    let task = ur5_task();
    let mut buf = [0 as c_char; 512];
    let mut ctrl = null_mut();
    let cases: [GainsCase; 5] = [
        (
            |g| g.smoothing = 7,
            IivsStatus::InvalidArgument,
            "gains.smoothing = 7",
        ),
        (
            |g| g.rho_form = 3,
            IivsStatus::InvalidArgument,
            "gains.rho_form = 3",
        ),
        (
            |g| g.gamma[2] = f64::NAN,
            IivsStatus::NotFinite,
            "gains.gamma[2] is NaN",
        ),
        (|g| g.period = 0.0, IivsStatus::InvalidArgument, "period"),
        (|g| g.k_d[1] = -1.0, IivsStatus::InvalidArgument, "k_d[1]"),
    ];
    for (edit, status, text) in cases {
        let (mut g, _) = gains(0.04);
        edit(&mut g);
        // SAFETY: valid pointers.
        let st = unsafe {
            iivs_controller_new_cascade(task, &g, &ellipse(), &mut ctrl, buf.as_mut_ptr(), 512)
        };
        assert_eq!(st, status, "{}", message(&buf));
        assert!(message(&buf).contains(text), "{text}: {}", message(&buf));
        assert!(ctrl.is_null());
    }
    // SAFETY: live, freed once.
    unsafe { iivs_task_free(task) };
}

/// One update with an edited measurement: its status and the handle's message.
fn update_with(
    ctrl: *mut IivsController,
    edit: impl Fn(&mut IivsMeasurement),
) -> (IivsStatus, String) {
    let (q, qd) = ([0.0, 2.0], [0.0, 0.0]);
    let frame = IivsFrame {
        y: [0.0, 0.0],
        stamp: 0.0,
    };
    let mut m = IivsMeasurement {
        t: 0.0,
        q: q.as_ptr(),
        q_len: 2,
        qdot: qd.as_ptr(),
        qdot_len: 2,
        frame: &frame,
    };
    edit(&mut m);
    let mut cmd = IivsCommand {
        kind: IivsCommandKind::Torque,
        value: [0.0; 2],
    };
    // SAFETY: live handle; the edited pointers are valid or NULL.
    let st = unsafe { iivs_controller_update(ctrl, &m, &mut cmd) };
    (st, controller_message(ctrl))
}

/// An edit of a reading, the status it must give and a part of its message.
type ReadingCase = (Box<dyn Fn(&mut IivsMeasurement)>, IivsStatus, &'static str);

#[test]
fn readings_with_null_pointers_wrong_lengths_or_nan_are_refused_and_named() {
    let ctrl = ur5_cascade();
    let nan = [f64::NAN, 2.0];
    let nan_frame = IivsFrame {
        y: [0.0, f64::INFINITY],
        stamp: 0.0,
    };
    // Before reset: the library's own refusal, with its message.
    let (st, msg) = update_with(ctrl, |_| {});
    assert_eq!(st, IivsStatus::Controller);
    assert!(msg.contains("has not been reset"), "{msg}");
    let cases: Vec<ReadingCase> = vec![
        (
            Box::new(|m| m.q = null()),
            IivsStatus::NullPointer,
            "measurement.q is a null pointer",
        ),
        (
            Box::new(|m| m.qdot = null()),
            IivsStatus::NullPointer,
            "measurement.qdot is a null pointer",
        ),
        (
            Box::new(|m| m.q_len = 6),
            IivsStatus::WrongLength,
            "measurement.q has 6 entries; 2 are needed",
        ),
        (
            Box::new(|m| m.qdot_len = 1),
            IivsStatus::WrongLength,
            "measurement.qdot has 1 entries",
        ),
        (
            Box::new(move |m| m.q = nan.as_ptr()),
            IivsStatus::NotFinite,
            "measurement.q[0] is NaN",
        ),
        (
            Box::new(|m| m.t = f64::NAN),
            IivsStatus::NotFinite,
            "measurement.t[0] is NaN",
        ),
        (
            Box::new(move |m| m.frame = &nan_frame),
            IivsStatus::NotFinite,
            "measurement.frame.y[1] is inf",
        ),
    ];
    for (edit, status, text) in &cases {
        let (st, msg) = update_with(ctrl, edit);
        assert_eq!((st, msg.contains(text)), (*status, true), "{text}: {msg}");
    }
    // NULL handle, measurement and command.
    let mut cmd = IivsCommand {
        kind: IivsCommandKind::Torque,
        value: [0.0; 2],
    };
    // SAFETY: NULLs are what is tested.
    unsafe {
        assert_eq!(
            iivs_controller_update(null_mut(), null(), &mut cmd),
            IivsStatus::NullPointer
        );
        assert_eq!(
            iivs_controller_update(ctrl, null(), &mut cmd),
            IivsStatus::NullPointer
        );
        assert_eq!(controller_message(ctrl), "measurement is a null pointer");
        assert!(iivs_controller_last_error(null()).is_null());
    }
    // SAFETY: live, freed once.
    unsafe { iivs_controller_free(ctrl) };
}

#[test]
fn a_success_clears_the_message_and_a_reading_from_the_past_is_refused() {
    let ctrl = ur5_cascade();
    let frame = IivsFrame {
        y: [0.0, 0.0],
        stamp: 0.0,
    };
    let (q, qd) = ([0.0, 2.0], [0.0, 0.0]);
    let m = IivsMeasurement {
        t: 0.0,
        q: q.as_ptr(),
        q_len: 2,
        qdot: qd.as_ptr(),
        qdot_len: 2,
        frame: &frame,
    };
    assert_eq!(update_with(ctrl, |_| {}).0, IivsStatus::Controller);
    // SAFETY: live handle, valid measurement.
    assert_eq!(unsafe { iivs_controller_reset(ctrl, &m) }, IivsStatus::Ok);
    assert_eq!(controller_message(ctrl), "");
    let (st, msg) = update_with(ctrl, |m| m.t = 1e-3);
    assert_eq!((st, msg.as_str()), (IivsStatus::Ok, ""));
    let (st, msg) = update_with(ctrl, |m| {
        m.t = 5e-4;
        m.frame = null();
    });
    assert_eq!(st, IivsStatus::Controller);
    assert!(msg.contains("earlier than the previous one"), "{msg}");
    // SAFETY: live, freed once.
    unsafe { iivs_controller_free(ctrl) };
}

#[test]
fn the_task_functions_are_the_library_task() {
    let task = ur5_task();
    let model = iivs::Model::from_urdf_file(UR5).unwrap();
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let rust = PlanarTask::new(&model, &spec).unwrap();
    let mut ws = rust.workspace();
    let (q, qd, tau) = ([0.3, 1.9], [0.2, -0.4], [1.0, -2.0]);
    let (mut y, mut a) = ([0.0; 2], [0.0; 2]);
    // SAFETY: live task, valid arrays.
    unsafe {
        assert_eq!(
            iivs_task_position(task, q.as_ptr(), 2, y.as_mut_ptr()),
            IivsStatus::Ok
        );
        let st = iivs_task_forward_dynamics(
            task,
            q.as_ptr(),
            qd.as_ptr(),
            tau.as_ptr(),
            2,
            a.as_mut_ptr(),
        );
        assert_eq!(st, IivsStatus::Ok);
    }
    let y_rust = rust.position(&mut ws, &q.into()).unwrap();
    let a_rust = rust
        .forward_dynamics(&mut ws, &q.into(), &qd.into(), &tau.into())
        .unwrap();
    assert_eq!((y, a), ([y_rust.x, y_rust.y], [a_rust.x, a_rust.y]));
    // The plane's origin moved to the point at q: y(q) = 0 there, and displacements kept.
    let q2 = [0.35, 1.8];
    let mut y2 = [0.0; 2];
    // SAFETY: as above.
    unsafe {
        assert_eq!(iivs_task_set_origin_at(task, q.as_ptr(), 2), IivsStatus::Ok);
        assert_eq!(
            iivs_task_position(task, q.as_ptr(), 2, y.as_mut_ptr()),
            IivsStatus::Ok
        );
        assert_eq!(
            iivs_task_position(task, q2.as_ptr(), 2, y2.as_mut_ptr()),
            IivsStatus::Ok
        );
    }
    let d = rust.position(&mut ws, &q2.into()).unwrap() - y_rust;
    assert!(y[0].abs() < 1e-12 && y[1].abs() < 1e-12, "{y:?}");
    assert!(
        (y2[0] - d.x).abs() < 1e-12 && (y2[1] - d.y).abs() < 1e-12,
        "{y2:?} {d:?}"
    );
    // Refusals.
    // SAFETY: the NULLs and wrong lengths are what is tested.
    unsafe {
        assert_eq!(
            iivs_task_position(task, q.as_ptr(), 3, y.as_mut_ptr()),
            IivsStatus::WrongLength
        );
        assert_eq!(
            iivs_task_position(task, q.as_ptr(), 2, null_mut()),
            IivsStatus::NullPointer
        );
        let msg = CStr::from_ptr(iivs_task_last_error(task)).to_str().unwrap();
        assert_eq!(msg, "y is a null pointer");
        let (mut lo, mut hi) = (0.0, 0.0);
        assert_eq!(
            iivs_task_joint_range(task, 2, &mut lo, &mut hi),
            IivsStatus::InvalidArgument
        );
        assert_eq!(
            iivs_task_joint_range(task, 1, &mut lo, &mut hi),
            IivsStatus::Ok
        );
        assert_eq!((lo, hi), rust.joint_range(1).unwrap());
        iivs_task_free(task);
    }
}

/// M, C and g all scale with the links' masses and inertias: at qdot = 0 the acceleration
/// qdd(tau) = M^-1 (tau - g) of the model scaled by 1.2 has the same gravity part qdd(0) and
/// 1/1.2 of the torque's part qdd(tau) - qdd(0).
#[test]
fn a_scaled_model_is_heavier_by_its_factor() {
    let path = c(UR5);
    let mut buf = [0 as c_char; 256];
    let (mut model, mut heavy) = (null_mut(), null_mut());
    let (q, qd, tau, zero) = ([0.3, 1.9], [0.0, 0.0], [4.0, -3.0], [0.0, 0.0]);
    let accel = |m: *mut IivsModel, tau: &[f64; 2]| {
        let task = task_of(m);
        let mut a = [0.0; 2];
        // SAFETY: live task, valid arrays.
        let st = unsafe {
            iivs_task_forward_dynamics(
                task,
                q.as_ptr(),
                qd.as_ptr(),
                tau.as_ptr(),
                2,
                a.as_mut_ptr(),
            )
        };
        assert_eq!(st, IivsStatus::Ok);
        // SAFETY: live, freed once.
        unsafe { iivs_task_free(task) };
        a
    };
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(
            iivs_model_from_urdf_file(path.as_ptr(), &mut model, buf.as_mut_ptr(), 256),
            IivsStatus::Ok
        );
        assert_eq!(
            iivs_model_scaled(model, 1.2, &mut heavy, buf.as_mut_ptr(), 256),
            IivsStatus::Ok
        );
    }
    let (g1, g2) = (accel(model, &zero), accel(heavy, &zero));
    let (a1, a2) = (accel(model, &tau), accel(heavy, &tau));
    for i in 0..2 {
        assert!(
            (g1[i] - g2[i]).abs() < 1e-9 * g1[i].abs().max(1.0),
            "{g1:?} {g2:?}"
        );
        let (d1, d2) = (a1[i] - g1[i], a2[i] - g2[i]);
        assert!((d2 * 1.2 - d1).abs() < 1e-9 * d1.abs(), "{d1} {d2}");
    }
    // SAFETY: valid pointers; a factor of -1 is refused.
    unsafe {
        let mut none = null_mut();
        assert_eq!(
            iivs_model_scaled(model, -1.0, &mut none, buf.as_mut_ptr(), 256),
            IivsStatus::Model
        );
        assert!(none.is_null() && !message(&buf).is_empty());
        iivs_model_free(model);
        iivs_model_free(heavy);
    }
}
