//! The k-joint planar task (issue 37): Khatib's task model against Pinocchio 4.1 and NumPy
//! (tests/data/redundant, made by scripts/redundant_reference.py) to 1e-9, k = 2 against (25)'s
//! H, D, W to 1e-12, the null-space torque leaving the task's acceleration alone, and the
//! refusals.

mod common;

use common::*;
use iivs::task::{
    derive_bounds, derive_redundant_bounds, BoundsSampling, DerivedBoundsOptions, PlanarTask,
    PlanarTaskSpec, RedundantState, RedundantTask, RedundantTaskSpec, TaskError, TaskPlane,
};
use iivs::Model;
use nalgebra::{DMatrix, DVector, Vector2, Vector3};
use serde_json::Value;

const TOL: f64 = 1e-9;

fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::from_column_slice(&vector(v))
}

/// The reference's task: its robot, end link, active joints, locks and plane.
fn reference_task(r: &Value) -> RedundantTask {
    let model = Model::from_urdf_file(repo_path(r["urdf"].as_str().unwrap())).unwrap();
    let active: Vec<&str> = r["active"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let mut spec = RedundantTaskSpec::new(r["end_link"].as_str().unwrap(), &active);
    for l in r["locked"].as_array().unwrap() {
        spec = spec.lock(l[0].as_str().unwrap(), l[1].as_f64().unwrap());
    }
    let p = &r["plane"];
    let plane = TaskPlane {
        origin: vec3(&p["origin"]),
        e1: vec3(&p["e1"]),
        e2: vec3(&p["e2"]),
    };
    RedundantTask::new(&model, &spec.with_plane(plane)).unwrap()
}

fn dm<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |r, c| m[(r, c)])
}

/// The largest deviation of each quantity of `st` from the sample `s`.
fn deviations(st: &RedundantState, s: &Value) -> Vec<(&'static str, f64)> {
    vec![
        ("M", deviation(&st.m, &matrix(&s["M"]))),
        ("M_inv", deviation(&st.m_inv, &matrix(&s["M_inv"]))),
        ("C", deviation(&st.c, &matrix(&s["C"]))),
        ("G", deviation(&dm(&st.g), &dvec(&vector(&s["G"])))),
        ("y", deviation(&dm(&st.y), &dvec(&vector(&s["y"])))),
        ("J", deviation(&dm(&st.j), &matrix(&s["J"]))),
        ("Jdot", deviation(&dm(&st.jdot), &matrix(&s["Jdot"]))),
        ("Lambda", deviation(&dm(&st.lambda), &matrix(&s["Lambda"]))),
        ("Jbar", deviation(&dm(&st.j_bar), &matrix(&s["Jbar"]))),
        ("N", deviation(&st.null, &matrix(&s["N"]))),
        ("mu", deviation(&dm(&st.mu), &dvec(&vector(&s["mu"])))),
        ("p", deviation(&dm(&st.p), &dvec(&vector(&s["p_g"])))),
    ]
}

#[test]
fn three_joint_task_models_match_pinocchio() {
    for robot in ["ur5", "panda", "zebra_zero"] {
        let r = load_reference(&format!("redundant/{robot}"));
        let task = reference_task(&r);
        assert_eq!(task.k(), 3);
        let mut ws = task.workspace();
        let samples = r["samples"].as_array().unwrap();
        assert!(samples.len() >= 10, "{robot}: {} samples", samples.len());
        for (n, s) in samples.iter().enumerate() {
            let q = DVector::from_vec(vector(&s["q"]));
            let qd = DVector::from_vec(vector(&s["qd"]));
            let st = task.evaluate(&mut ws, &q, &qd).unwrap().clone();
            for (what, dev) in deviations(&st, s) {
                assert!(dev <= TOL, "{robot} sample {n}: {what} off by {dev:.3e}");
            }
            // The torque J^T (mu + p) + N^T tau_0 and our plant's accelerations under it.
            let tau0 = DVector::from_vec(vector(&s["tau0"]));
            let tau = st.torque(&(st.mu + st.p), &tau0);
            let dev = deviation(&dm(&tau), &dvec(&vector(&s["tau"])));
            assert!(dev <= TOL, "{robot} sample {n}: tau off by {dev:.3e}");
            let qdd = task.forward_dynamics(&mut ws, &q, &qd, &tau).unwrap();
            let dev = deviation(&dm(&qdd), &dvec(&vector(&s["qdd"])));
            assert!(dev <= TOL, "{robot} sample {n}: qdd off by {dev:.3e}");
        }
    }
}

/// Random states of a task's joints inside their limits (cut to one turn), velocities in
/// [-2, 2].
fn random_state(task: &RedundantTask, rng: &mut Lcg) -> (DVector<f64>, DVector<f64>) {
    let k = task.k();
    let q = DVector::from_fn(k, |i, _| {
        let (lo, hi) = task.limits(i);
        rng.uniform(lo.max(-3.0), hi.min(3.0))
    });
    (q, DVector::from_vec(rng.vec(k, -2.0, 2.0)))
}

fn three_joint_tasks() -> Vec<(&'static str, RedundantTask)> {
    [
        (
            "ur5",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint2", "panda_joint4", "panda_joint6"],
        ),
        ("zebra_zero", "tool", ["j2", "j3", "j5"]),
    ]
    .into_iter()
    .map(|(robot, end, active)| {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let spec = RedundantTaskSpec::new(end, &active).with_valid_locks(&model);
        (robot, RedundantTask::new(&model, &spec).unwrap())
    })
    .collect()
}

/// With `tau = J^T (mu + p) + N^T tau_0` the end link's acceleration is zero whatever `tau_0`,
/// and `N^T tau_0` alone changes the plant's task acceleration by nothing, at any state.
#[test]
fn null_space_torque_gives_no_task_acceleration() {
    let mut rng = Lcg(0x005e_ed37);
    for (robot, task) in three_joint_tasks() {
        let mut ws = task.workspace();
        let mut tried = 0;
        for _ in 0..40 {
            let (q, qd) = random_state(&task, &mut rng);
            let st = match task.evaluate(&mut ws, &q, &qd) {
                Ok(st) => st.clone(),
                Err(TaskError::SingularOfMany { .. }) => continue,
                Err(e) => panic!("{robot}: {e}"),
            };
            tried += 1;
            let tau0 = DVector::from_vec(rng.vec(3, -50.0, 50.0));
            let null = st.null_space_torque(&tau0);
            assert!(
                null.norm() > 1e-3,
                "{robot}: N^T tau_0 = {null}: the test tests nothing"
            );
            // Khatib's compensation and tau_0: the task stands still.
            let tau = st.torque(&(st.mu + st.p), &tau0);
            let a = st.task_acceleration(&task.forward_dynamics(&mut ws, &q, &qd, &tau).unwrap());
            assert!(a.norm() <= TOL, "{robot}: task acceleration {a} at q = {q}");
            // Any torque, with and without N^T tau_0: the same task acceleration.
            let base = DVector::from_vec(rng.vec(3, -30.0, 30.0));
            let a0 = st.task_acceleration(&task.forward_dynamics(&mut ws, &q, &qd, &base).unwrap());
            let a1 = st.task_acceleration(
                &task
                    .forward_dynamics(&mut ws, &q, &qd, &(&base + &null))
                    .unwrap(),
            );
            assert!(
                (a1 - a0).norm() <= TOL * a0.norm().max(1.0),
                "{robot}: {a0} vs {a1}"
            );
            // ...and a torque outside the null space does move it (the check can fail).
            let a2 = st.task_acceleration(
                &task
                    .forward_dynamics(&mut ws, &q, &qd, &(&base + &tau0))
                    .unwrap(),
            );
            assert!(
                (a2 - a0).norm() > 1e-3,
                "{robot}: tau_0 itself moved nothing"
            );
            // The model's Lambda^-1 (F - mu - p) is the plant's under tau = J^T F + N^T tau_0.
            let f = Vector2::new(rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0));
            let qdd = task
                .forward_dynamics(&mut ws, &q, &qd, &st.torque(&f, &tau0))
                .unwrap();
            let model = st.model_task_acceleration(&f).unwrap();
            let plant = st.task_acceleration(&qdd);
            assert!(
                (model - plant).norm() <= TOL * plant.norm().max(1.0),
                "{robot}"
            );
        }
        assert!(tried >= 30, "{robot}: only {tried} regular states");
    }
}

/// For two joints the task model is (25): Lambda = H, D = D, p = W (to 1e-12), Jbar = J^-1
/// and N = 0, on every robot's pair (the closed forms and the algorithms alike).
#[test]
fn two_joint_task_model_is_the_papers_25() {
    for (robot, end, pair) in [
        ("two_link_planar", "ee", ["joint1", "joint2"]),
        ("ur5", "tool0", ["shoulder_lift_joint", "elbow_joint"]),
        ("panda", "panda_hand_tcp", ["panda_joint2", "panda_joint4"]),
        ("zebra_zero", "tool", ["j2", "j3"]),
    ] {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let spec2 = PlanarTaskSpec::new(end, pair).with_valid_locks(&model);
        let planar = PlanarTask::new(&model, &spec2).unwrap();
        let spec = RedundantTaskSpec::new(end, &pair).with_valid_locks(&model);
        let task = RedundantTask::new(&model, &spec).unwrap();
        assert_eq!(
            task.plane(),
            planar.plane(),
            "{robot}: the same default plane"
        );
        let (mut wp, mut wr) = (planar.workspace(), task.workspace());
        let mut rng = Lcg(0x25);
        let mut compared = 0;
        for _ in 0..200 {
            let (q, qd) = random_state(&task, &mut rng);
            let (q2, qd2) = (Vector2::new(q[0], q[1]), Vector2::new(qd[0], qd[1]));
            let Ok(p) = planar.evaluate(&mut wp, &q2, &qd2) else {
                continue;
            };
            let r = task.evaluate(&mut wr, &q, &qd).unwrap();
            // Both invert J (H through J^-1, Lambda through J M^-1 J^T): their rounding grows
            // as cond(J)^2, so the comparison keeps to well-conditioned states.
            if r.sigma_max > 10.0 * r.sigma_min {
                continue;
            }
            let rel = |a: &DMatrix<f64>, b: &DMatrix<f64>| (a - b).norm() / b.norm().max(1.0);
            let checks = [
                ("H", rel(&dm(&r.lambda), &dm(&p.h))),
                ("D", rel(&dm(&r.d), &dm(&p.d))),
                ("W", rel(&dm(&r.p), &dm(&p.w))),
                ("mu = D yd", rel(&dm(&r.mu), &dm(&(p.d * p.yd)))),
                ("Jbar", rel(&dm(&r.j_bar), &dm(&p.j_inv))),
                ("J", rel(&dm(&r.j), &dm(&p.j))),
                ("y", rel(&dm(&r.y), &dm(&p.y))),
            ];
            for (what, e) in checks {
                assert!(e <= 1e-12, "{robot}: {what} off by {e:.3e} at q = {q}");
            }
            assert!(r.null.norm() <= 1e-12 * (1.0 + r.j_bar.norm() * r.j.norm()));
            compared += 1;
        }
        assert!(compared >= 40, "{robot}: only {compared} states compared");
    }
}

#[test]
fn k_joint_tasks_are_refused_with_the_reason() {
    let ur5 = Model::from_urdf_file(robot_path("ur5")).unwrap();
    let build = |active: &[&str]| {
        let spec = RedundantTaskSpec::new("tool0", active).with_valid_locks(&ur5);
        RedundantTask::new(&ur5, &spec)
    };
    // shoulder_pan turns about the vertical, the others about a horizontal axis.
    match build(&["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]) {
        Err(TaskError::AxesNotParallelOfMany { first, second, .. }) => {
            assert_eq!(
                (first.as_str(), second.as_str()),
                ("shoulder_pan_joint", "shoulder_lift_joint")
            );
        }
        other => panic!("{other:?}"),
    }
    // wrist_2 is not parallel to wrist_1 (the last pair is checked too).
    match build(&["shoulder_lift_joint", "elbow_joint", "wrist_2_joint"]) {
        Err(TaskError::AxesNotParallelOfMany { first, second, .. }) => {
            assert_eq!(
                (first.as_str(), second.as_str()),
                ("shoulder_lift_joint", "wrist_2_joint")
            );
        }
        other => panic!("{other:?}"),
    }
    let leaf_first = build(&["elbow_joint", "shoulder_lift_joint", "wrist_1_joint"]);
    assert!(
        matches!(leaf_first, Err(TaskError::ActiveOrderOfMany(_))),
        "{leaf_first:?}"
    );
    let twice = build(&["shoulder_lift_joint", "elbow_joint", "elbow_joint"]);
    assert!(matches!(twice, Err(TaskError::SameJoint(ref j)) if j == "elbow_joint"));
    let one = build(&["elbow_joint"]);
    assert!(matches!(one, Err(TaskError::TooFewActive(_))), "{one:?}");
    let task = build(&["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"]).unwrap();
    let mut ws = task.workspace();
    let short = task.evaluate(&mut ws, &DVector::zeros(2), &DVector::zeros(3));
    assert!(
        matches!(
            short,
            Err(TaskError::WrongLength {
                what: "q",
                expected: 3,
                got: 2
            })
        ),
        "{short:?}"
    );
    let nan = DVector::from_vec(vec![0.1, f64::NAN, 0.2]);
    let bad = task.evaluate(&mut ws, &DVector::zeros(3), &nan);
    assert!(matches!(bad, Err(TaskError::NonFinite("qd"))), "{bad:?}");
    // A state whose smallest singular value is below the threshold: refused, with the value.
    let q = DVector::from_vec(vec![-0.8, 1.2, 0.4]);
    let sigma = task
        .evaluate(&mut ws, &q, &DVector::zeros(3))
        .unwrap()
        .sigma_min;
    let mut spec = RedundantTaskSpec::new(
        "tool0",
        &["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
    )
    .with_valid_locks(&ur5);
    spec.singularity_threshold = 1.01 * sigma;
    let strict = RedundantTask::new(&ur5, &spec).unwrap();
    match strict.evaluate(&mut strict.workspace(), &q, &DVector::zeros(3)) {
        Err(e @ TaskError::SingularOfMany { .. }) => {
            assert!(e.to_string().contains("smallest singular value"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // A threshold no state reaches: the whole range is singular.
    spec.singularity_threshold = 1e3;
    let never = RedundantTask::new(&ur5, &spec);
    assert!(
        matches!(never, Err(TaskError::DegenerateJacobian { .. })),
        "{never:?}"
    );
}

/// Each URDF link's share of M, C, G (`RedundantState::links`, the per-link rho's terms): the
/// shares sum to the model's M, C, G and bias torque C qd + G, and each is that link's own: the
/// plant with one link twice as heavy (all ten parameters) has M, C, G larger by exactly that
/// link's share, at random states of the three three-joint tasks.
#[test]
fn link_shares_sum_to_the_dynamics_and_are_each_links_own() {
    let mut rng = Lcg(0x0037_0b0d);
    let cases = [
        (
            "ur5",
            "tool0",
            ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint"],
        ),
        (
            "panda",
            "panda_hand_tcp",
            ["panda_joint2", "panda_joint4", "panda_joint6"],
        ),
        ("zebra_zero", "tool", ["j2", "j3", "j5"]),
    ];
    for (robot, end, active) in cases {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let spec = RedundantTaskSpec::new(end, &active).with_valid_locks(&model);
        let task = RedundantTask::new(&model, &spec).unwrap();
        let mut ws = task.workspace();
        let names: Vec<String> = ws
            .state
            .links
            .links
            .iter()
            .map(|l| l.link.clone())
            .collect();
        assert!(names.len() >= 3, "{robot}: links {names:?}");
        for _ in 0..10 {
            let (q, qd) = random_state(&task, &mut rng);
            let Ok(st) = task.evaluate(&mut ws, &q, &qd) else {
                continue;
            };
            let st = st.clone();
            let k = task.k();
            let (mut m, mut c, mut g) = (
                DMatrix::zeros(k, k),
                DMatrix::zeros(k, k),
                DVector::zeros(k),
            );
            let mut bias = DVector::zeros(k);
            for b in 0..st.links.len() {
                let (mb, cb, gb) = st.links.matrices(b);
                assert!(
                    (&cb * &qd + &gb - st.links.bias_torque(b, &qd)).norm()
                        <= 1e-12 * gb.norm().max(1.0),
                    "{robot}: link {b}'s bias torque is not C_b qd + G_b"
                );
                m += mb;
                c += cb;
                g += gb;
                bias += st.links.bias_torque(b, &qd);
            }
            assert!(deviation(&m, &st.m) < 1e-12, "{robot}: sum of M_b");
            assert!(deviation(&c, &st.c) < 1e-12, "{robot}: sum of C_b");
            assert!(
                deviation(&dm(&g), &dm(&st.g)) < 1e-12,
                "{robot}: sum of G_b"
            );
            let cg = &st.c * &qd + &st.g;
            assert!(
                deviation(&dm(&bias), &dm(&cg)) < 1e-12,
                "{robot}: sum of bias"
            );
            // One link at a time, twice as heavy: the dynamics grow by its share.
            for (b, name) in names.iter().enumerate() {
                let heavier = model
                    .clone()
                    .with_scaled_links(|l| if l == name { 2.0 } else { 1.0 })
                    .unwrap();
                let plant = RedundantTask::new(&heavier, &spec).unwrap();
                let mut pw = plant.workspace();
                let p = plant.evaluate(&mut pw, &q, &qd).unwrap();
                let (mb, cb, gb) = st.links.matrices(b);
                assert!(
                    deviation(&(&p.m - &st.m), &mb) < 1e-10,
                    "{robot} {name}: M_b"
                );
                assert!(
                    deviation(&(&p.c - &st.c), &cb) < 1e-10,
                    "{robot} {name}: C_b"
                );
                assert!(
                    deviation(&dm(&(&p.g - &st.g)), &dm(&gb)) < 1e-10,
                    "{robot} {name}: G_b"
                );
            }
        }
    }
}

/// The derived bounds for k joints (`derive_redundant_bounds`): with two joints they are the
/// two-joint derivation's (its own per-link terms, `TaskState::body_matrices`) on the same
/// grid to 1e-12; with three, every norm at 400 random configurations between the grid's
/// points is within the bounds (margin 0.1 over a grid of 25 per joint).
#[test]
fn derived_bounds_for_k_joints_agree_with_two_and_hold_between_samples() {
    let grid = DerivedBoundsOptions {
        sampling: BoundsSampling::Grid { per_joint: 25 },
        margin: 0.1,
        range: None,
    };
    for (robot, end, pair) in [
        ("ur5", "tool0", ["shoulder_lift_joint", "elbow_joint"]),
        ("zebra_zero", "tool", ["j2", "j3"]),
    ] {
        let model = Model::from_urdf_file(robot_path(robot)).unwrap();
        let planar = PlanarTask::new(
            &model,
            &PlanarTaskSpec::new(end, pair).with_valid_locks(&model),
        )
        .unwrap();
        let spec = RedundantTaskSpec::new(end, &pair).with_valid_locks(&model);
        let task = RedundantTask::new(&model, &spec).unwrap();
        let (two, k) = (
            derive_bounds(&planar, &grid).unwrap(),
            derive_redundant_bounds(&task, &grid).unwrap(),
        );
        assert_eq!(
            (two.samples, &two.range, &two.active),
            (k.samples, &k.range, &k.active)
        );
        for (what, a, b) in [
            ("m_max", two.m_max, k.m_max),
            ("m_min", two.m_min, k.m_min),
            ("c_max", two.c_max, k.c_max),
            ("g_max", two.g_max, k.g_max),
            ("c_sum_max", two.c_sum_max, k.c_sum_max),
            ("g_sum_max", two.g_sum_max, k.g_sum_max),
        ] {
            assert!(
                (a - b).abs() <= 1e-12 * a.abs().max(1.0),
                "{robot} {what}: {a} vs {b}"
            );
        }
    }
    let mut rng = Lcg(0x0b0d);
    for (robot, task) in three_joint_tasks() {
        let b = derive_redundant_bounds(&task, &grid).unwrap();
        assert_eq!(b.samples, 25usize.pow(3));
        assert!(b.m_min > 0.0 && b.m_min <= b.m_max && b.c_sum_max >= b.c_max * 0.999);
        let mut ws = task.workspace();
        for _ in 0..400 {
            let q = DVector::from_fn(3, |i, _| rng.uniform(b.range[i][0], b.range[i][1]));
            let qd = DVector::from_vec(rng.vec(3, -2.0, 2.0));
            let Ok(st) = task.evaluate(&mut ws, &q, &qd) else {
                continue;
            };
            let eig = st.m.clone().symmetric_eigenvalues();
            let sum_c: f64 = (0..st.links.len())
                .map(|l| st.links.matrices(l).1.singular_values().max())
                .sum();
            let sum_g: f64 = (0..st.links.len())
                .map(|l| st.links.matrices(l).2.norm())
                .sum();
            let c = st.c.clone().singular_values().max();
            let qn = qd.norm();
            for (what, x, bound) in [
                ("lambda_max(M)", eig.max(), b.m_max),
                ("1 / lambda_min(M)", 1.0 / eig.min(), 1.0 / b.m_min),
                ("|C(q, qd)| / |qd|", c / qn, b.c_max),
                ("|G|", st.g.norm(), b.g_max),
                (
                    "sum_b |C_b| / |qd| (Frobenius)",
                    sum_c / qn,
                    b.c_sum_max * 3f64.sqrt(),
                ),
                ("sum_b |G_b|", sum_g, b.g_sum_max),
            ] {
                assert!(
                    x <= bound,
                    "{robot} {what}: {x:.4e} above the bound {bound:.4e} at q = {q}"
                );
            }
        }
    }
}

/// The norms of one configuration written out from `RedundantTask::evaluate` at `qd = e_i`
/// (each column of C(q, .)): lambda_max(M), lambda_min(M), |G|, sum_l |G_l|, and
/// (sum_i |C(q, e_i)|^2)^1/2 and (sum_i (sum_l |C_l(q, e_i)|)^2)^1/2 (spectral norms), the
/// Cauchy-Schwarz bounds on |C(q, qd)| / |qd| and its per-link sum.
fn sample_norms(task: &RedundantTask, q: &DVector<f64>) -> [f64; 6] {
    let k = q.len();
    let mut ws = task.workspace();
    let (mut out, mut c2, mut cs2) = ([0.0; 6], 0.0, 0.0);
    for i in 0..k {
        let st = task.evaluate(
            &mut ws,
            q,
            &DVector::from_fn(k, |r, _| (r == i) as u8 as f64),
        );
        let st = st.unwrap();
        c2 += st.c.clone().singular_values().max().powi(2);
        let links = 0..st.links.len();
        let cs: f64 = links
            .clone()
            .map(|l| st.links.matrices(l).1.singular_values().max())
            .sum();
        cs2 += cs * cs;
        if i == 0 {
            let eig = st.m.clone().symmetric_eigenvalues();
            let g_sum = links.map(|l| st.links.matrices(l).2.norm()).sum();
            out = [eig.max(), eig.min(), st.g.norm(), g_sum, 0.0, 0.0];
        }
    }
    out[4] = c2.sqrt();
    out[5] = cs2.sqrt();
    out
}

/// The derived bounds are the extremes of the norms at the grid's points (ends included, the
/// last joint fastest), each written out by `sample_norms`, then widened by the margin
/// (maxima times 1 + margin, lambda_min divided by it), with the argmax at its point: to 1e-12,
/// for two and three joints, at margins 0 and 0.25.
#[test]
fn derived_bounds_are_the_extremes_of_their_samples() {
    let range = [[-1.1, 0.4], [0.3, 2.0], [-0.8, 0.9]];
    let mut tasks = three_joint_tasks();
    let model = Model::from_urdf_file(robot_path("ur5")).unwrap();
    let pair = ["shoulder_lift_joint", "elbow_joint"];
    let spec = RedundantTaskSpec::new("tool0", &pair).with_valid_locks(&model);
    tasks.push((
        "ur5 (two joints)",
        RedundantTask::new(&model, &spec).unwrap(),
    ));
    for (robot, task) in &tasks {
        let k = task.k();
        let n = 4usize;
        let mut ext = [0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0];
        let mut argmax = [vec![], vec![], vec![]];
        for index in 0..n.pow(k as u32) {
            let q = DVector::from_fn(k, |j, _| {
                let step = (index / n.pow((k - 1 - j) as u32)) % n;
                range[j][0] + (range[j][1] - range[j][0]) * step as f64 / (n - 1) as f64
            });
            let x = sample_norms(task, &q);
            for (slot, (at, value)) in [(0, x[0]), (2, x[2]), (4, x[4])].into_iter().enumerate() {
                if value > ext[at] {
                    argmax[slot] = q.as_slice().to_vec();
                }
            }
            ext[1] = ext[1].min(x[1]);
            for i in [0, 2, 3, 4, 5] {
                ext[i] = ext[i].max(x[i]);
            }
        }
        for margin in [0.0, 0.25] {
            let options = DerivedBoundsOptions {
                sampling: BoundsSampling::Grid { per_joint: n },
                margin,
                range: Some(range[..k].to_vec()),
            };
            let b = derive_redundant_bounds(task, &options).unwrap();
            assert_eq!((b.samples, &b.range[..]), (n.pow(k as u32), &range[..k]));
            let w = 1.0 + margin;
            for (what, got, want) in [
                ("m_max", b.m_max, ext[0] * w),
                ("m_min", b.m_min, ext[1] / w),
                ("g_max", b.g_max, ext[2] * w),
                ("g_sum_max", b.g_sum_max, ext[3] * w),
                ("c_max", b.c_max, ext[4] * w),
                ("c_sum_max", b.c_sum_max, ext[5] * w),
            ] {
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "{robot} margin {margin} {what}: {got} vs {want}"
                );
            }
            let got = [&b.argmax_m, &b.argmax_g, &b.argmax_c];
            assert_eq!(got, [&argmax[0], &argmax[1], &argmax[2]], "{robot}");
        }
    }
}
