//! The control tick (task terms y, J, dJ/dt, H, D, W, rho, the I&I law, the sliding-mode law or
//! the adaptive inner law; the cascade's continuous output and its sampled update with the
//! sensor's chain) makes no heap allocation, and `derive_bounds` allocates the same for any number of samples:
//! counted by a global allocator wrapping the system one, per thread (the test harness
//! allocates on its own threads meanwhile).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use iivs::control::Measurement;
use iivs::sim::closed_loop::CONTROLLER;
use iivs::sim::{Scenario, DEFAULT_SCENARIO};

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

/// The Section V controller on the Zebra Zero's shoulder and elbow (vertical plane, gravity).
pub fn zebra_scenario(rho: &str) -> Scenario {
    let sets: Vec<String> = [
        "robot.urdf=\"robots/zebra_zero.urdf\"",
        "robot.link=\"marker\"",
        "robot.active_joints=[\"j2\",\"j3\"]",
        "robot.q0=[0.6,-1.2]",
        "robust.nominal=\"model\"",
        // Section V's curve, in the Zebra Zero's plane coordinates: out of reach (this test
        // counts allocations only).
        "reference.allow_unreachable=true",
        rho,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    Scenario::parse(DEFAULT_SCENARIO, "test", &sets).unwrap()
}

#[test]
fn the_counter_sees_allocations() {
    let before = allocations();
    let v = std::hint::black_box(vec![1.0f64; 16]);
    assert!(allocations() > before, "{}", v.len());
}

#[test]
fn a_control_tick_allocates_nothing() {
    for rho in [
        "robust.rho={form=\"paper70\",m_bar=20.0}",
        "robust.rho={form=\"per_body\",fraction=0.2}",
        "robust.rho={form=\"derived\",fraction=0.2}",
        // The adaptive inner law (Slotine-Li on the base parameters): its own states and
        // signals stacked after the cascade's.
        "robust.law=\"adaptive\"",
    ] {
        let s = zebra_scenario(rho);
        let plan = iivs::sim::Plan::new(&s).unwrap();
        let mut lp = plan.closed_loop().unwrap();
        let x = lp.initial_state(&plan).unwrap();
        let m = lp.measure(0.0, &x).unwrap();
        let c = x[CONTROLLER..].to_vec();
        let (mut z, mut dx, mut xk) = (x.clone(), x.clone(), x.clone());
        let mut signals = vec![0.0; lp.controller.signals().len()];
        lp.to_sliding(0.0, &x, &mut z).unwrap();
        // The discrete form with the implicit law, on its own loop.
        let mut sampled = s.clone();
        sampled.sim.mode = iivs::sim::scenario::Mode::Sampled;
        sampled.robust.smoothing = iivs::sim::scenario::SmoothingChoice::Implicit;
        // Its camera: frames every 3 ticks, 7 ms late, noisy, lost at random in bursts: the
        // sensor's chain of stages (capture, the stages, the delivery queue) at every tick.
        sampled.sensor.frame_rate = Some(1.0 / 3e-3);
        sampled.sensor.latency = Some(7e-3);
        sampled.sensor.noise_px = Some(0.5);
        sampled.sensor.dropout_rate = Some(0.2);
        sampled.sensor.dropout_burst = Some(2);
        let sampled = iivs::sim::Plan::new(&sampled).unwrap();
        let mut dl = sampled.closed_loop().unwrap();
        dl.initial_state(&sampled).unwrap();
        if rho.contains("adaptive") {
            // The law's own states (its estimates) follow the cascade's 16.
            assert!(lp.controller.n_states() > 16 && dl.controller.n_states() > 16);
        }
        // Warm up (first calls may size lazily-initialised buffers), then count.
        lp.controller.output(&c, &m).unwrap();
        dl.controller.update(&Measurement { t: 1e-3, ..m }).unwrap();
        lp.derivatives(0.0, &x, &mut dx).unwrap();
        lp.sliding_derivatives(0.0, &z, &mut dx, false).unwrap();
        let before = allocations();
        for k in 0..100 {
            // A new (q, qd) every tick, so that nothing comes from the loop's caches.
            let t = k as f64 * 1e-3;
            xk.copy_from_slice(&x);
            xk[0] += 1e-3 * k as f64;
            xk[3] += 1e-3 * k as f64;
            let m = lp.measure(t, &xk).unwrap();
            let tau = lp.controller.output(&xk[CONTROLLER..], &m).unwrap().value();
            assert!(tau.iter().all(|v| v.is_finite()));
            lp.controller.signal_values(&mut signals).unwrap();
            let md = Measurement {
                t: 2e-3 + t,
                frame: if k % 30 == 0 { m.frame } else { None },
                ..m
            };
            let tau = dl.controller.update(&md).unwrap().value();
            assert!(tau.iter().all(|v| v.is_finite()));
            dl.sample(t, &xk).unwrap();
            lp.derivatives(t, &xk, &mut dx).unwrap();
            lp.to_sliding(t, &xk, &mut z).unwrap();
            lp.sliding_derivatives(t, &z, &mut dx, false).unwrap();
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{rho}: {} heap allocations in 100 ticks",
            after - before
        );
    }
}

/// `derive_bounds` samples one configuration at a time: its allocations do not grow with the
/// number of samples (a collected list of configurations would reallocate as it grows, and
/// a request of 1e10 samples would exhaust memory instead of only taking time).
#[test]
fn deriving_bounds_allocates_the_same_for_any_number_of_samples() {
    use iivs::task::{derive_bounds, BoundsSampling, DerivedBoundsOptions};
    use iivs::task::{PlanarTask, PlanarTaskSpec};
    let model = iivs::Model::from_urdf_file("robots/ur5.urdf").unwrap();
    let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
    let task = PlanarTask::new(&model, &spec).unwrap();
    let allocated = |sampling| {
        let options = DerivedBoundsOptions {
            sampling,
            ..DerivedBoundsOptions::default()
        };
        let before = allocations();
        let bounds = derive_bounds(&task, &options).unwrap();
        (allocations() - before, bounds.samples)
    };
    let grid = |per_joint| BoundsSampling::Grid { per_joint };
    let random = |samples| BoundsSampling::Random { samples, seed: 3 };
    for (few, many) in [(grid(4), grid(60)), (random(10), random(5000))] {
        let (a, n_few) = allocated(few);
        let (b, n_many) = allocated(many);
        assert!(matches!((n_few, n_many), (16, 3600) | (10, 5000)));
        assert_eq!(a, b, "allocations for {n_few} and {n_many} samples");
    }
}
