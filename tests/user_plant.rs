//! A plant written here, behind `iivs::sim::plant::Plant`: the paper's Section V two-link arm
//! from its printed closed forms (M of a1..a4, C qd, no gravity, y = O + [L1 c1 + L2 c12,
//! L1 s1 + L2 s12]), closed with the scenario's controller, the library's camera sensor and its
//! stages and the sampled driver's logging by `iivs::sim::simulate_loop`. Its run equals the
//! library's own (the URDF plant) row by row: the sensor stages and the logging apply to it
//! unchanged.

use iivs::control::Command;
use iivs::nalgebra::{Matrix2, Vector2};
use iivs::sim::closed_loop::{ClosedLoop, LoopError};
use iivs::sim::plant::Plant;
use iivs::sim::{simulate, simulate_loop, Plan, Rows, RunControl, Scenario};

mod common;
use common::paper_two_link::{m_and_cqd, L1, L2, O};

/// The two-link arm of Section V (delta_e = 0), with effort limits of its own.
struct PaperArm {
    effort: f64,
    evaluations: usize,
}

impl Plant for PaperArm {
    fn derivatives(&mut self, x: &[f64], c: &Command, dx: &mut [f64]) -> Result<bool, LoopError> {
        self.evaluations += 1;
        let (q, qd) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
        let (Command::Torque(tau), saturated) = self.applied(c, &qd) else {
            return Err(LoopError::NonFinite);
        };
        let (m, cqd) = m_and_cqd(&q, &qd);
        let qdd = m.try_inverse().ok_or(LoopError::NonFinite)? * (tau - cqd);
        dx.copy_from_slice(&[qd.x, qd.y, qdd.x, qdd.y]);
        Ok(saturated)
    }

    fn applied(&self, c: &Command, _qd: &Vector2<f64>) -> (Command, bool) {
        let (v, clipped) = iivs::control::clip(&c.value(), &Vector2::repeat(self.effort));
        (Command::Torque(v), clipped)
    }

    fn end_effector(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        let (a, b) = (q[0], q[0] + q[1]);
        let y = Vector2::new(
            O[0] + L1 * a.cos() + L2 * b.cos(),
            O[1] + L1 * a.sin() + L2 * b.sin(),
        );
        let j = Matrix2::new(
            -L1 * a.sin() - L2 * b.sin(),
            -L2 * b.sin(),
            L1 * a.cos() + L2 * b.cos(),
            L2 * b.cos(),
        );
        Ok((y, j * qd))
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

fn scenario(sets: &[&str]) -> Scenario {
    let mut all = vec![
        "sim.mode=\"sampled\"".to_string(),
        "robust.smoothing=\"implicit\"".to_string(),
        "sim.control_period=1e-3".to_string(),
        "sim.duration=3".to_string(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    Scenario::parse(iivs::sim::DEFAULT_SCENARIO, "default", &all).unwrap()
}

fn user_run(s: &Scenario, effort: f64) -> (iivs::sim::SimOutcome, usize) {
    let plan = Plan::new(s).unwrap();
    let parts = plan.closed_loop().unwrap();
    let sensor = plan.sensor();
    let plant = PaperArm {
        effort,
        evaluations: 0,
    };
    let lp = ClosedLoop::from_parts(plant, sensor, parts.controller);
    let out = simulate_loop(&plan, lp, &RunControl::default(), Rows::in_memory()).unwrap();
    (out, 0)
}

fn column(o: &iivs::sim::SimOutcome, name: &str) -> Vec<f64> {
    let i = o.records.columns.iter().position(|c| c == name).unwrap();
    o.records.rows.iter().map(|r| r[i]).collect()
}

/// With frames lost at random (the `[faults]` stage, seeded), the user's arm and the URDF arm
/// give the same rows (to 1e-9 of the image's scale: CRBA against the printed closed forms), the
/// same dropped-frame count and the same status.
#[test]
fn a_user_plant_runs_with_the_library_sensor_stages_and_logging() {
    let s = scenario(&["faults.drop_probability=0.3", "faults.seed=4"]);
    let library = simulate(&s, &RunControl::default()).unwrap();
    let (user, _) = user_run(&s, f64::INFINITY);
    assert_eq!(user.summary.status, library.summary.status);
    assert!(
        library.summary.dropped_frames > 500,
        "the fault stage acted"
    );
    assert_eq!(user.summary.dropped_frames, library.summary.dropped_frames);
    assert_eq!(user.records.rows.len(), library.records.rows.len());
    for name in ["ec1", "ec2", "q1", "q2", "tau1", "tau2"] {
        let (a, b) = (column(&user, name), column(&library, name));
        let scale = b.iter().fold(1e-3_f64, |m, v| m.max(v.abs()));
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!((x - y).abs() <= 1e-9 * scale, "{name} row {k}: {x} vs {y}");
        }
    }
}

/// The user's limits are the ones the loop applies and counts.
#[test]
fn a_user_plants_effort_limit_is_applied_and_counted() {
    let s = scenario(&[]);
    let (user, _) = user_run(&s, 0.05);
    let tau = column(&user, "tau1");
    assert!(tau.iter().all(|t| t.abs() <= 0.05 + 1e-15));
    assert!(user.summary.saturated_samples > 0);
}
