//! One control tick of the cascade controller object on the Zebra Zero (task terms, rho, the
//! I&I law, the sliding-mode law: `Controller::output` of the continuous form, and the discrete
//! `Controller::update` with the implicit law at 1 kHz) and one closed-loop derivative (the
//! tick plus the camera and the plant's forward dynamics), for the target of issue 6: a tick
//! at most half of Pinocchio's crba + coriolis + frame_jacobian + jacobian_dot on the same
//! model.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use iivs::sim::closed_loop::CONTROLLER;
use iivs::sim::{Scenario, DEFAULT_SCENARIO};

fn zebra(rho: &str) -> Scenario {
    let sets: Vec<String> = [
        "robot.urdf=\"robots/zebra_zero.urdf\"",
        "robot.link=\"marker\"",
        "robot.active_joints=[\"j2\",\"j3\"]",
        "robot.q0=[0.6,-1.2]",
        "robust.nominal=\"model\"",
        rho,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    Scenario::parse(DEFAULT_SCENARIO, "bench", &sets).unwrap()
}

fn control_tick(c: &mut Criterion) {
    for (name, rho) in [
        ("paper70", "robust.rho={form=\"paper70\",m_bar=20.0}"),
        ("derived", "robust.rho={form=\"derived\",fraction=0.2}"),
        ("per_body", "robust.rho={form=\"per_body\",fraction=0.2}"),
    ] {
        let s = zebra(rho);
        let plan = iivs::sim::Plan::new(&s).unwrap();
        let mut lp = plan.closed_loop().unwrap();
        let x0 = lp.initial_state(&plan).unwrap();
        // 64 states cycled through, each with its own (q, qd): the loop caches its task terms
        // per (q, qd), and a tick at a repeated state would time the cache.
        let states: Vec<_> = (0..64)
            .map(|k| {
                let mut x = x0.clone();
                x[0] += 2e-3 * k as f64;
                x[1] -= 1e-3 * k as f64;
                x[2] = 0.01 * k as f64;
                x[3] = -0.02 * k as f64;
                let m = lp.measure(0.5, &x).unwrap();
                (x, m)
            })
            .collect();
        let mut k = 0;
        c.bench_function(&format!("control_tick/zebra_zero/{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % states.len();
                let (x, m) = &states[k];
                let c = &x[CONTROLLER..];
                lp.controller.output(black_box(c), black_box(m)).unwrap()
            })
        });
        let mut dx = vec![0.0; x0.len()];
        c.bench_function(&format!("closed_loop_derivative/zebra_zero/{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % states.len();
                lp.derivatives(black_box(0.5), black_box(&states[k].0), &mut dx)
                    .unwrap()
            })
        });
        // The discrete update of the implicit law: the controller advances its own states
        // over 1 ms and solves the implicit inclusion.
        let mut s = s.clone();
        s.sim.mode = iivs::sim::scenario::Mode::Sampled;
        s.sim.control_period = 1e-3;
        s.robust.smoothing = iivs::sim::scenario::SmoothingChoice::Implicit;
        let plan = iivs::sim::Plan::new(&s).unwrap();
        let mut lp = plan.closed_loop().unwrap();
        lp.initial_state(&plan).unwrap();
        let mut tick = 0u64;
        c.bench_function(
            &format!("discrete_update_implicit/zebra_zero/{name}"),
            |b| {
                b.iter(|| {
                    tick += 1;
                    k = (k + 1) % states.len();
                    let mut m = states[k].1;
                    m.t = tick as f64 * 1e-3;
                    m.frame = None;
                    lp.controller.update(black_box(&m)).unwrap()
                })
            },
        );
    }
}

criterion_group!(benches, control_tick);
criterion_main!(benches);
