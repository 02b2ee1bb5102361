//! Criterion benchmarks of the dynamics operations that `iivs bench` times, on UR5, Panda and
//! the Zebra Zero, over the states shared with the Pinocchio benchmark
//! (`benches/pinocchio/states_<robot>.csv`), cycled through.
//!
//!     cargo bench --bench dynamics [-- FILTER]
//!
//! The control-tick benchmark (one cascade controller update on the Zebra Zero, with its
//! zero-allocation test) is to be added here once the controller exists (issue 6, second part).

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use iivs::algorithms::{self, ReferenceFrame};
use iivs::{Data, Model};

// The states reader of `iivs bench` (a module of the CLI, not of the library's API).
#[allow(dead_code)]
#[path = "../src/cli/timing.rs"]
mod timing;
use timing::{read_states, BenchState};

const ROBOTS: [(&str, &str); 3] = [
    ("ur5", "tool0"),
    ("panda", "panda_hand"),
    ("zebra_zero", "tool"),
];

fn load(robot: &str, link: &str) -> (Model, usize, Vec<BenchState>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = Model::from_urdf_file(root.join(format!("robots/{robot}.urdf"))).expect("URDF");
    let frame = model.frame_id(link).expect("frame");
    let states = read_states(
        &model,
        &root.join(format!("benches/pinocchio/states_{robot}.csv")),
    )
    .expect("states");
    (model, frame, states)
}

/// Benchmarks `f` on `robot`, one state per iteration, cycling through the states.
fn bench_op(
    c: &mut Criterion,
    name: &str,
    robot: &str,
    (model, states): (&Model, &[BenchState]),
    mut f: impl FnMut(&Model, &mut Data, &BenchState),
) {
    let mut data = Data::new(model);
    let mut k = 0;
    c.bench_function(&format!("{name}/{robot}"), |b| {
        b.iter(|| {
            f(model, black_box(&mut data), black_box(&states[k]));
            k = (k + 1) % states.len();
        })
    });
}

fn dynamics(c: &mut Criterion) {
    let lwa = ReferenceFrame::LocalWorldAligned;
    for (robot, link) in ROBOTS {
        let (model, frame, states) = load(robot, link);
        let ms = (&model, states.as_slice());
        bench_op(c, "fk", robot, ms, |m, d, s| {
            algorithms::forward_kinematics(m, d, &s.q).unwrap();
        });
        bench_op(c, "rnea", robot, ms, |m, d, s| {
            black_box(algorithms::rnea(m, d, &s.q, &s.v, &s.a).unwrap());
        });
        bench_op(c, "crba", robot, ms, |m, d, s| {
            black_box(algorithms::crba(m, d, &s.q).unwrap());
        });
        bench_op(c, "nle", robot, ms, |m, d, s| {
            black_box(algorithms::nonlinear_effects(m, d, &s.q, &s.v).unwrap());
        });
        bench_op(c, "gravity", robot, ms, |m, d, s| {
            black_box(algorithms::generalized_gravity(m, d, &s.q).unwrap());
        });
        bench_op(c, "coriolis", robot, ms, |m, d, s| {
            black_box(algorithms::coriolis_matrix(m, d, &s.q, &s.v).unwrap());
        });
        bench_op(c, "aba", robot, ms, |m, d, s| {
            black_box(algorithms::aba(m, d, &s.q, &s.v, &s.tau).unwrap());
        });
        bench_op(c, "frame_jacobian", robot, ms, |m, d, s| {
            black_box(algorithms::frame_jacobian(m, d, &s.q, frame, lwa).unwrap());
        });
        bench_op(c, "jacobian_dot", robot, ms, |m, d, s| {
            let r = algorithms::frame_jacobian_time_variation(m, d, &s.q, &s.v, frame, lwa);
            black_box(r.unwrap());
        });
    }
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
