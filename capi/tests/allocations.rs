//! `iivs_controller_update` makes no heap allocation: counted by a global allocator wrapping
//! the system one, per thread (the test harness allocates on its own threads meanwhile), over
//! a thousand updates with frames at 30 Hz, on the cascade from C gains (the implicit law at
//! 1 kHz, rho derived from the URDF) and on a scenario's controller; and a refused reading
//! (NaN, a wrong length) writes its message without allocating either.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{c_char, CString};
use std::ptr::{null, null_mut};

use iivs_capi::*;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // try_with: no panic while the thread's locals are being torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const UR5: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/ur5.urdf");

fn c(s: &str) -> CString {
    CString::new(s).unwrap()
}

/// The UR5 cascade with robot_loop's gains, through the C ABI.
fn ur5_cascade() -> *mut IivsController {
    let (path, link, j1, j2) = (
        c(UR5),
        c("tool0"),
        c("shoulder_lift_joint"),
        c("elbow_joint"),
    );
    let (mut model, mut task, mut ctrl) = (null_mut(), null_mut(), null_mut());
    let mut g = std::mem::MaybeUninit::<IivsCascadeGains>::uninit();
    let desired = IivsEllipse {
        centre: [0.0, 0.0],
        radii: [0.04, 0.03],
        omega: 0.5,
        phase: 0.0,
    };
    // SAFETY: valid strings, pointers and buffers.
    unsafe {
        let ok = IivsStatus::Ok;
        assert_eq!(
            iivs_model_from_urdf_file(path.as_ptr(), &mut model, null_mut(), 0),
            ok
        );
        let spec = IivsTaskSpec {
            link: link.as_ptr(),
            active: [j1.as_ptr(), j2.as_ptr()],
            locked_names: null(),
            locked_values: null(),
            n_locked: 0,
        };
        assert_eq!(iivs_task_new(model, &spec, &mut task, null_mut(), 0), ok);
        assert_eq!(iivs_cascade_gains_default(g.as_mut_ptr()), ok);
        let mut g = g.assume_init();
        g.smoothing = IivsSmoothing::Implicit as u32;
        g.rho_form = IivsRhoForm::Derived as u32;
        g.nominal = IivsNominalLaw::Model as u32;
        g.period = 1e-3;
        let st = iivs_controller_new_cascade(task, &g, &desired, &mut ctrl, null_mut(), 0);
        assert_eq!(st, ok);
        iivs_task_free(task);
        iivs_model_free(model);
    }
    ctrl
}

fn scenario_controller() -> *mut IivsController {
    // The Section V scenario, sampled at 1 kHz with the implicit law.
    let text = format!(
        "{}\n",
        iivs::sim::DEFAULT_SCENARIO
            .replace("[sim]", "[sim]\nmode = \"sampled\"")
            .replace("smoothing = \"boundary_layer\"", "smoothing = \"implicit\"")
    );
    let toml = c(&text);
    let mut ctrl = null_mut();
    let mut buf = [0 as c_char; 512];
    // SAFETY: valid pointers.
    let st =
        unsafe { iivs_controller_from_scenario(toml.as_ptr(), &mut ctrl, buf.as_mut_ptr(), 512) };
    // SAFETY: NUL-terminated.
    let msg = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) };
    assert_eq!(st, IivsStatus::Ok, "{msg:?}");
    ctrl
}

/// `n` updates at 1 kHz from t0 with a frame every 33 ticks; the allocations they made.
fn count_updates(ctrl: *mut IivsController, n: usize) -> usize {
    let mut cmd = IivsCommand {
        kind: IivsCommandKind::Torque,
        value: [0.0; 2],
    };
    let before = allocations();
    for k in 1..=n {
        let t = k as f64 * 1e-3;
        let q = [0.05 * (1.3 * t).sin(), 2.0 + 0.1 * (0.7 * t).cos()];
        let qd = [0.065 * (1.3 * t).cos(), -0.07 * (0.7 * t).sin()];
        let frame = IivsFrame {
            y: [0.01 * (0.5 * t).cos(), 0.01 * (0.5 * t).sin()],
            stamp: t,
        };
        let m = IivsMeasurement {
            t,
            q: q.as_ptr(),
            q_len: 2,
            qdot: qd.as_ptr(),
            qdot_len: 2,
            frame: if k % 33 == 0 { &frame } else { null() },
        };
        // SAFETY: live handle, valid measurement.
        let st = unsafe { iivs_controller_update(ctrl, &m, &mut cmd) };
        assert_eq!(st, IivsStatus::Ok);
        assert!(cmd.value.iter().all(|v| v.is_finite()));
    }
    allocations() - before
}

fn reset(ctrl: *mut IivsController, q: [f64; 2]) {
    let qd = [0.0, 0.0];
    let frame = IivsFrame {
        y: [0.01, 0.0],
        stamp: 0.0,
    };
    let m = IivsMeasurement {
        t: 0.0,
        q: q.as_ptr(),
        q_len: 2,
        qdot: qd.as_ptr(),
        qdot_len: 2,
        frame: &frame,
    };
    // SAFETY: live handle, valid measurement.
    assert_eq!(unsafe { iivs_controller_reset(ctrl, &m) }, IivsStatus::Ok);
}

#[test]
fn the_counter_sees_allocations() {
    let before = allocations();
    let v = std::hint::black_box(vec![1.0f64; 16]);
    assert!(allocations() > before, "{}", v.len());
}

#[test]
fn an_update_allocates_nothing() {
    for (name, ctrl, q) in [
        ("cascade from gains (UR5)", ur5_cascade(), [0.0, 2.0]),
        (
            "scenario (two-link, Section V)",
            scenario_controller(),
            [0.19, 1.67],
        ),
    ] {
        reset(ctrl, q);
        let ticks = 1000;
        let n = count_updates(ctrl, ticks);
        assert_eq!(n, 0, "{name}: {n} heap allocations in {ticks} updates");
        // SAFETY: live, freed once.
        unsafe { iivs_controller_free(ctrl) };
    }
}

#[test]
fn a_refused_reading_allocates_nothing_either() {
    let ctrl = ur5_cascade();
    reset(ctrl, [0.0, 2.0]);
    let (q, nan, qd) = ([0.0, 2.0], [f64::NAN, 2.0], [0.0, 0.0]);
    let mut cmd = IivsCommand {
        kind: IivsCommandKind::Torque,
        value: [0.0; 2],
    };
    let before = allocations();
    for (p, len, want) in [
        (nan.as_ptr(), 2, IivsStatus::NotFinite),
        (q.as_ptr(), 3, IivsStatus::WrongLength),
        (null(), 2, IivsStatus::NullPointer),
    ] {
        let m = IivsMeasurement {
            t: 1e-3,
            q: p,
            q_len: len,
            qdot: qd.as_ptr(),
            qdot_len: 2,
            frame: null(),
        };
        // SAFETY: live handle; the pointers are valid or NULL.
        assert_eq!(unsafe { iivs_controller_update(ctrl, &m, &mut cmd) }, want);
    }
    assert_eq!(allocations() - before, 0);
    // SAFETY: live, freed once.
    unsafe { iivs_controller_free(ctrl) };
}
