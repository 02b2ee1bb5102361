//! One control tick of the cascade on the Zebra Zero (task terms, rho, the I&I law, the
//! sliding-mode law: `ClosedLoop::command`) and one closed-loop derivative (the tick plus the
//! plant's forward dynamics), for the target of issue 6: a tick at most half of Pinocchio's
//! crba + coriolis + frame_jacobian + jacobian_dot on the same model.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use iivs::sim::{closed_loop::STATE_DIM, ClosedLoop, Scenario, DEFAULT_SCENARIO};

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
        let mut lp = ClosedLoop::new(&s).unwrap();
        let x0 = lp.initial_state(&s).unwrap();
        // 64 states cycled through, each with its own (q, qd): the loop caches its task terms
        // per (q, qd), and a tick at a repeated state would time the cache.
        let states: Vec<_> = (0..64)
            .map(|k| {
                let mut x = x0;
                x[0] += 2e-3 * k as f64;
                x[1] -= 1e-3 * k as f64;
                x[2] = 0.01 * k as f64;
                x[3] = -0.02 * k as f64;
                let y_c = lp.measure(&x).unwrap();
                (x, y_c)
            })
            .collect();
        let mut k = 0;
        c.bench_function(&format!("control_tick/zebra_zero/{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % states.len();
                let (x, y_c) = &states[k];
                lp.command(black_box(0.5), black_box(x), black_box(y_c))
                    .unwrap()
            })
        });
        let mut dx = [0.0; STATE_DIM];
        c.bench_function(&format!("closed_loop_derivative/zebra_zero/{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % states.len();
                lp.derivatives(black_box(0.5), black_box(&states[k].0), &mut dx, None)
                    .unwrap()
            })
        });
    }
}

criterion_group!(benches, control_tick);
criterion_main!(benches);
