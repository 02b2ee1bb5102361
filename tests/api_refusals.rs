//! Library calls that accepted what they cannot mean (issue 31, item 10): link scale factors
//! of 0, below 0, NaN or 1e308 (a negative-definite or singular M), and a planar task's active
//! joints given leaf first (silently reordered, so the user's q was read swapped; the CLI
//! refuses the same list); a scenario's IK seed that nothing reads or that is not finite.

mod common;
use common::robot_path;

use iivs::algorithms::crba;
use iivs::task::{PlanarTask, PlanarTaskSpec, TaskError};
use iivs::{Data, Model, ModelError};

fn two_link() -> Model {
    Model::from_urdf_file(robot_path("two_link_planar")).unwrap()
}

/// The smallest eigenvalue of M(q) of a model.
fn min_eig(m: &Model, q: &[f64]) -> f64 {
    let mut d = Data::new(m);
    let mass = crba(m, &mut d, q).unwrap().clone();
    mass.symmetric_eigen().eigenvalues.min()
}

#[test]
fn link_scale_factors_that_are_not_finite_and_positive_are_refused() {
    let q = [0.3, 1.1];
    for k in [0.0, -1.0, -1e-9, f64::NAN, f64::INFINITY] {
        match two_link().with_scaled_links(|_| k) {
            Err(ModelError::BadScale { factor, .. }) => {
                assert!(factor.to_bits() == k.to_bits(), "{factor} for {k}")
            }
            other => panic!("factor {k}: {:?}", other.map(|m| min_eig(&m, &q))),
        }
    }
    // Finite but past what the dynamics can take in double precision.
    let e = two_link().with_scaled_links(|_| 1e308).unwrap_err();
    assert!(matches!(e, ModelError::OutOfScale { .. }), "{e}");
    assert!(e.to_string().contains("scaled by 1e308"), "{e}");
    // One link's factor: named.
    let e = two_link()
        .with_scaled_links(|l| if l == "link2" { -2.0 } else { 1.0 })
        .unwrap_err();
    assert!(e.to_string().contains("link 'link2'"), "{e}");
    // A sensible factor scales M exactly and keeps it positive definite.
    let heavier = two_link().with_scaled_links(|_| 1.2).unwrap();
    let (mut d1, mut d2) = (Data::new(&heavier), Data::new(&two_link()));
    let (m1, m2) = (
        crba(&heavier, &mut d1, &q).unwrap().clone(),
        crba(&two_link(), &mut d2, &q).unwrap().clone(),
    );
    assert!((m1 - m2 * 1.2).norm() < 1e-12);
    assert!(min_eig(&heavier, &q) > 0.0);
}

#[test]
fn active_joints_given_leaf_first_are_refused_not_reordered() {
    let m = two_link();
    let e = PlanarTask::new(&m, &PlanarTaskSpec::new("ee", ["joint2", "joint1"])).unwrap_err();
    assert_eq!(
        e,
        TaskError::ActiveOrder(["joint2".into(), "joint1".into()])
    );
    assert!(
        e.to_string().contains("root first") && e.to_string().contains("['joint1', 'joint2']"),
        "{e}"
    );
    let t = PlanarTask::new(&m, &PlanarTaskSpec::new("ee", ["joint1", "joint2"])).unwrap();
    assert_eq!(
        t.active_joints(),
        &["joint1".to_string(), "joint2".to_string()]
    );
}

/// The refusal of `robust.smoothing = "sign"` in the continuous cascade suggested
/// `sim.mode = "sampled"` and `rk4`, where "sign" diverges (at t = 5 ms, and at the first
/// step): it names the implicit law of the sampled mode, and that suggestion runs.
#[test]
fn the_sign_refusal_suggests_what_runs() {
    use iivs::sim::{simulate, RunControl, Scenario};
    let sets = |more: &[&str]| {
        let mut v = vec![
            "robust.smoothing=\"sign\"".to_string(),
            "sim.duration=0.5".into(),
        ];
        v.extend(more.iter().map(|s| s.to_string()));
        v
    };
    let e = Scenario::load(None, &sets(&[])).unwrap_err().to_string();
    assert!(
        e.contains("\"implicit\"")
            && e.contains("sim.mode = \"sampled\"")
            && !e.contains("rk4\" ("),
        "{e}"
    );
    // Sign in the sampled mode diverges, as the message says; the suggestion completes.
    let sampled = Scenario::load(None, &sets(&["sim.mode=\"sampled\""])).unwrap();
    let o = simulate(&sampled, &RunControl::default()).unwrap();
    assert_eq!(o.summary.status.to_string(), "diverged");
    let implicit = Scenario::load(
        None,
        &[
            "robust.smoothing=\"implicit\"".into(),
            "sim.mode=\"sampled\"".into(),
            "sim.duration=0.5".into(),
        ],
    )
    .unwrap();
    let o = simulate(&implicit, &RunControl::default()).unwrap();
    assert_eq!(o.summary.status.to_string(), "completed");
}

/// `robot.ik_seed` seeds the inverse kinematics of `robot.start_point`: beside `robot.q0` it
/// would be read by nothing, and a seed that is not finite cannot seed anything.
#[test]
fn an_ik_seed_beside_q0_or_not_finite_is_refused() {
    use iivs::sim::{Scenario, DEFAULT_SCENARIO};
    let parse = |text: &str, set: &str| {
        Scenario::parse(text, "test", &[set.to_string()])
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let e = parse(DEFAULT_SCENARIO, "robot.ik_seed=[0.5, 1.4]");
    assert!(
        e.starts_with("robot.ik_seed: seeds the inverse kinematics"),
        "{e}"
    );
    let with_point = DEFAULT_SCENARIO.replace("q0 = [0.19, 1.67]", "start_point = [0.3, 0.2]");
    assert!(Scenario::parse(&with_point, "test", &["robot.ik_seed=[0.5, 1.4]".into()]).is_ok());
    let e = parse(&with_point, "robot.ik_seed=[0.5, nan]");
    assert!(e.starts_with("robot.ik_seed: "), "{e}");
}
