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
        let x = lp.initial_state(&s).unwrap();
        let y_c = lp.measure(&x).unwrap();
        c.bench_function(&format!("control_tick/zebra_zero/{name}"), |b| {
            b.iter(|| {
                lp.command(black_box(0.5), black_box(&x), black_box(&y_c))
                    .unwrap()
            })
        });
        let mut dx = [0.0; STATE_DIM];
        c.bench_function(&format!("closed_loop_derivative/zebra_zero/{name}"), |b| {
            b.iter(|| {
                lp.derivatives(black_box(0.5), black_box(&x), &mut dx, None)
                    .unwrap()
            })
        });
    }
}

criterion_group!(benches, control_tick);
criterion_main!(benches);
