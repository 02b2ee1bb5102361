//! The model and planar-task handles: a URDF model, and the planar task of two active joints
//! (Section II: y = h(q), the image point's plane coordinates, and the task dynamics (3)).
//! The task's kinematics and forward dynamics are offered too, so that a C program can stand
//! a simulated arm in for the robot (examples/c/robot_loop.c).

use std::ffi::c_char;

use iivs::nalgebra::Vector2;
use iivs::task::{PlanarTask, PlanarTaskSpec, TaskWorkspace};
use iivs::Model;

use crate::error::{
    construct, finite, free, guard, pair, report, text, CapiError, IivsStatus, Message,
};

/// A multibody model read from a URDF (opaque).
pub struct IivsModel {
    pub(crate) model: Model,
}

/// A planar task: the end link's point in the task plane as a function of two active joints,
/// the others locked (opaque; owns a copy of its model).
pub struct IivsTask {
    model: Model,
    spec: PlanarTaskSpec,
    pub(crate) task: PlanarTask,
    ws: TaskWorkspace,
    message: Message,
}

impl IivsTask {
    fn build(model: Model, spec: PlanarTaskSpec) -> Result<IivsTask, CapiError> {
        let task = PlanarTask::new(&model, &spec)?;
        Ok(IivsTask {
            ws: task.workspace(),
            model,
            spec,
            task,
            message: Message::default(),
        })
    }

    fn run(&mut self, f: impl FnOnce(&mut IivsTask) -> Result<(), CapiError>) -> IivsStatus {
        let r = guard(|| f(self));
        report(r, &mut self.message)
    }
}

/// Reads a URDF file into `*out` (NULL on failure, the reason in `message`, `message_len`
/// bytes, which may be NULL/0).
///
/// # Safety
/// `path` is NULL or NUL-terminated; `out` is NULL or writable; `message` is NULL or
/// `message_len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn iivs_model_from_urdf_file(
    path: *const c_char,
    out: *mut *mut IivsModel,
    message: *mut c_char,
    message_len: usize,
) -> IivsStatus {
    let f = || {
        // SAFETY: the caller's contract.
        let path = unsafe { text(path, "path") }?;
        Ok(IivsModel {
            model: Model::from_urdf_file(path)?,
        })
    };
    // SAFETY: the caller's contract.
    unsafe { construct(f, out, message, message_len) }
}

/// Parses URDF text into `*out` (as [`iivs_model_from_urdf_file`]; mesh files are not read).
///
/// # Safety
/// As [`iivs_model_from_urdf_file`], `urdf` in place of `path`.
#[no_mangle]
pub unsafe extern "C" fn iivs_model_from_urdf_text(
    urdf: *const c_char,
    out: *mut *mut IivsModel,
    message: *mut c_char,
    message_len: usize,
) -> IivsStatus {
    let f = || {
        // SAFETY: the caller's contract.
        let urdf = unsafe { text(urdf, "urdf") }?;
        Ok(IivsModel {
            model: Model::from_urdf_str(urdf)?,
        })
    };
    // SAFETY: the caller's contract.
    unsafe { construct(f, out, message, message_len) }
}

/// A copy of `model` with every link's mass and rotational inertia multiplied by `factor`
/// (finite, > 0): the "true" plant of an uncertain-dynamics test (Section V).
///
/// # Safety
/// `model` is NULL or a live model; the rest as [`iivs_model_from_urdf_file`].
#[no_mangle]
pub unsafe extern "C" fn iivs_model_scaled(
    model: *const IivsModel,
    factor: f64,
    out: *mut *mut IivsModel,
    message: *mut c_char,
    message_len: usize,
) -> IivsStatus {
    let f = || {
        // SAFETY: the caller's contract.
        let m = unsafe { model.as_ref() }.ok_or(CapiError::Null("model"))?;
        Ok(IivsModel {
            model: m.model.clone().with_scaled_links(|_| factor)?,
        })
    };
    // SAFETY: the caller's contract.
    unsafe { construct(f, out, message, message_len) }
}

/// Frees a model (NULL is ignored). Tasks built from it keep their own copy.
///
/// # Safety
/// `model` is NULL or a live model, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn iivs_model_free(model: *mut IivsModel) {
    // SAFETY: the caller's contract.
    unsafe { free(model) }
}

/// What a planar task is made of (the C form of `PlanarTaskSpec`).
#[repr(C)]
pub struct IivsTaskSpec {
    /// The end link whose origin is the image point.
    pub link: *const c_char,
    /// The two active joints, root first.
    pub active: [*const c_char; 2],
    /// `n_locked` names of joints held at `locked_values` (rad or m); NULL when `n_locked` is
    /// 0. Joints not named are at 0.
    pub locked_names: *const *const c_char,
    /// Their values.
    pub locked_values: *const f64,
    /// How many joints are locked.
    pub n_locked: usize,
}

impl IivsTaskSpec {
    /// The library's spec.
    ///
    /// # Safety
    /// The strings are NULL or NUL-terminated; the arrays NULL or `n_locked` entries.
    unsafe fn spec(&self) -> Result<PlanarTaskSpec, CapiError> {
        // SAFETY: the caller's contract.
        let (link, a0, a1) = unsafe {
            (
                text(self.link, "spec.link")?,
                text(self.active[0], "spec.active[0]")?,
                text(self.active[1], "spec.active[1]")?,
            )
        };
        let mut spec = PlanarTaskSpec::new(link, [a0, a1]);
        let n = self.n_locked;
        if n > 0 && self.locked_names.is_null() {
            return Err(CapiError::Null("spec.locked_names"));
        }
        if n > 0 && self.locked_values.is_null() {
            return Err(CapiError::Null("spec.locked_values"));
        }
        for i in 0..n {
            // SAFETY: n entries each, by the caller's contract.
            let name = unsafe { text(*self.locked_names.add(i), "spec.locked_names[i]") }?;
            // SAFETY: as above.
            let value = unsafe { *self.locked_values.add(i) };
            finite(&[value], "spec.locked_values")?;
            spec = spec.lock(name, value);
        }
        Ok(spec)
    }
}

/// The planar task of `spec` on `model` into `*out` (NULL on failure, the reason in
/// `message`). The task plane is the library's default (see [`iivs_task_set_origin_at`]).
///
/// # Safety
/// `model` is NULL or live; `spec` NULL or valid as [`IivsTaskSpec`] says; `out`, `message`
/// as in [`iivs_model_from_urdf_file`].
#[no_mangle]
pub unsafe extern "C" fn iivs_task_new(
    model: *const IivsModel,
    spec: *const IivsTaskSpec,
    out: *mut *mut IivsTask,
    message: *mut c_char,
    message_len: usize,
) -> IivsStatus {
    let f = || {
        // SAFETY: the caller's contract.
        let m = unsafe { model.as_ref() }.ok_or(CapiError::Null("model"))?;
        // SAFETY: the caller's contract.
        let spec = unsafe { spec.as_ref() }.ok_or(CapiError::Null("spec"))?;
        // SAFETY: the caller's contract.
        IivsTask::build(m.model.clone(), unsafe { spec.spec() }?)
    };
    // SAFETY: the caller's contract.
    unsafe { construct(f, out, message, message_len) }
}

/// Moves the task plane's origin to the end point at joint angles `q` (2 entries), so that
/// the task coordinates are 0 there (the plane's axes unchanged).
///
/// # Safety
/// `task` is NULL or live; `q` NULL or `q_len` doubles.
#[no_mangle]
pub unsafe extern "C" fn iivs_task_set_origin_at(
    task: *mut IivsTask,
    q: *const f64,
    q_len: usize,
) -> IivsStatus {
    // SAFETY: the caller's contract.
    let Some(t) = (unsafe { task.as_mut() }) else {
        return IivsStatus::NullPointer;
    };
    t.run(|t| {
        // SAFETY: the caller's contract.
        let q = Vector2::from(unsafe { pair(q, q_len, "q") }?);
        let mut plane = *t.task.plane();
        plane.origin = t.task.lift(&t.task.position(&mut t.ws, &q)?);
        let spec = t.spec.clone().with_plane(plane);
        let message = std::mem::take(&mut t.message);
        *t = IivsTask::build(t.model.clone(), spec)?;
        t.message = message;
        Ok(())
    })
}

/// The end point's task-plane coordinates y(q) into `y` (2 doubles).
///
/// # Safety
/// `task` is NULL or live; `q` NULL or `q_len` doubles; `y` NULL or 2 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn iivs_task_position(
    task: *mut IivsTask,
    q: *const f64,
    q_len: usize,
    y: *mut f64,
) -> IivsStatus {
    // SAFETY: the caller's contract.
    let Some(t) = (unsafe { task.as_mut() }) else {
        return IivsStatus::NullPointer;
    };
    t.run(|t| {
        // SAFETY: the caller's contract.
        let q = Vector2::from(unsafe { pair(q, q_len, "q") }?);
        let out = out_pair(y, "y")?;
        let p = t.task.position(&mut t.ws, &q)?;
        *out = [p.x, p.y];
        Ok(())
    })
}

/// The joint accelerations `qdd` (2 doubles) of the task's two-joint model under torques
/// `tau` at (q, qdot): the plant of (3), for simulating an arm.
///
/// # Safety
/// `task` is NULL or live; each input NULL or 2 doubles (lengths given); `qdd` NULL or 2
/// writable doubles.
#[no_mangle]
pub unsafe extern "C" fn iivs_task_forward_dynamics(
    task: *mut IivsTask,
    q: *const f64,
    qdot: *const f64,
    tau: *const f64,
    len: usize,
    qdd: *mut f64,
) -> IivsStatus {
    // SAFETY: the caller's contract.
    let Some(t) = (unsafe { task.as_mut() }) else {
        return IivsStatus::NullPointer;
    };
    t.run(|t| {
        // SAFETY: the caller's contract.
        let (q, qd, tau) = unsafe {
            (
                pair(q, len, "q")?,
                pair(qdot, len, "qdot")?,
                pair(tau, len, "tau")?,
            )
        };
        let out = out_pair(qdd, "qdd")?;
        let a = t
            .task
            .forward_dynamics(&mut t.ws, &q.into(), &qd.into(), &tau.into())?;
        *out = [a.x, a.y];
        Ok(())
    })
}

/// The range `[*lo, *hi]` of active joint `index` (0 or 1): its limits, cut to one turn.
///
/// # Safety
/// `task` is NULL or live; `lo`, `hi` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn iivs_task_joint_range(
    task: *mut IivsTask,
    index: usize,
    lo: *mut f64,
    hi: *mut f64,
) -> IivsStatus {
    // SAFETY: the caller's contract.
    let Some(t) = (unsafe { task.as_mut() }) else {
        return IivsStatus::NullPointer;
    };
    t.run(|t| {
        if lo.is_null() || hi.is_null() {
            return Err(CapiError::Null(if lo.is_null() { "lo" } else { "hi" }));
        }
        if index > 1 {
            return Err(CapiError::Invalid {
                what: "index",
                value: index as f64,
                why: "an active joint's index is 0 or 1",
            });
        }
        let (a, b) = t.task.joint_range(index)?;
        // SAFETY: checked non-null; writable by the caller's contract.
        unsafe { (*lo, *hi) = (a, b) };
        Ok(())
    })
}

/// The message of the task's last failed call ("" after a success); valid until the next
/// call on `task`. NULL for a NULL task.
///
/// # Safety
/// `task` is NULL or live.
#[no_mangle]
pub unsafe extern "C" fn iivs_task_last_error(task: *const IivsTask) -> *const c_char {
    // SAFETY: the caller's contract.
    unsafe { task.as_ref() }.map_or(std::ptr::null(), |t| t.message.as_ptr())
}

/// Frees a task (NULL is ignored). Controllers built from it keep their own copy.
///
/// # Safety
/// `task` is NULL or live, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn iivs_task_free(task: *mut IivsTask) {
    // SAFETY: the caller's contract.
    unsafe { free(task) }
}

/// A caller's output array of two doubles.
pub(crate) fn out_pair<'a>(p: *mut f64, what: &'static str) -> Result<&'a mut [f64; 2], CapiError> {
    // SAFETY: non-null is checked; the functions' contracts make it 2 writable doubles.
    unsafe { p.cast::<[f64; 2]>().as_mut() }.ok_or(CapiError::Null(what))
}
