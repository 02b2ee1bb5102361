//! The cascade's inner law is a trait (`iivs::control::InnerLaw`): a law written outside the
//! crate (here a plain PD law on the sliding variable, F = -K s, a file's worth of code) runs
//! inside the cascade, which then applies tau = J^T F of it at the measured state; the default
//! cascade is the sliding-mode law behind the same trait, to the bit.

use iivs::control::{
    CascadeController, CascadeOptions, Command, Controller, DesiredTrajectory, InnerForce,
    InnerLaw, Measurement, PaperReference, SlidingModeLaw, SlidingVariables, TaskTerms,
};
use iivs::task::{PlanarTask, PlanarTaskSpec, TaskState};
use nalgebra::Vector2;

/// F = -K s: no bound, no model.
#[derive(Debug)]
struct PdOnS {
    k: f64,
}

impl InnerLaw for PdOnS {
    fn task_terms(&self) -> TaskTerms {
        TaskTerms::default()
    }

    fn force(
        &self,
        _st: &TaskState,
        sl: &SlidingVariables,
        _period: Option<f64>,
    ) -> Result<InnerForce, iivs::control::ControllerError> {
        Ok(InnerForce {
            force: -sl.s * self.k,
            rho: 0.0,
        })
    }
}

fn task() -> PlanarTask {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
    let model = iivs::Model::from_urdf_file(path).unwrap();
    PlanarTask::new(&model, &PlanarTaskSpec::new("ee", ["joint1", "joint2"])).unwrap()
}

fn cascade(inner: Option<Box<dyn InnerLaw>>) -> CascadeController {
    let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
    let o = CascadeOptions {
        period: Some(1e-3),
        ..CascadeOptions::paper_section_v()
    };
    match inner {
        Some(inner) => CascadeController::with_inner_law(task(), desired, o, inner).unwrap(),
        None => CascadeController::from_task(task(), desired, o).unwrap(),
    }
}

/// Readings along a prescribed motion, a frame at each.
fn reading(t: f64) -> Measurement {
    let q = Vector2::new(0.19 + 0.05 * (2.0 * t).sin(), 1.67 + 0.03 * (3.0 * t).cos());
    let qd = Vector2::new(0.1 * (2.0 * t).cos(), -0.09 * (3.0 * t).sin());
    Measurement::joints(t, q, qd).with_frame(Vector2::new(0.01 * t, -0.02 * t), t)
}

#[test]
fn a_law_of_ones_own_runs_in_the_cascade_and_its_force_is_applied() {
    let k = 7.5;
    let mut c = cascade(Some(Box::new(PdOnS { k })));
    let task = task();
    let mut ws = task.workspace();
    c.reset(&reading(0.0)).unwrap();
    for i in 1..=20 {
        let m = reading(i as f64 * 1e-3);
        let Command::Torque(tau) = c.update(&m).unwrap() else {
            panic!("the cascade commands torques");
        };
        let d = *c.diagnostics();
        // The force is the law's, F = -K s, with the cascade's own s of (28) ...
        assert_eq!(d.force, -d.s * k);
        assert_eq!(d.rho, 0.0);
        // ... and tau = J^T F at the measured state (J from the task, independently).
        let st = task.evaluate(&mut ws, &m.q, &m.qd).unwrap();
        let expected = st.j.transpose() * d.force;
        for j in 0..2 {
            assert!((tau[j] - expected[j]).abs() <= 1e-12 * (1.0 + expected[j].abs()));
        }
    }
}

#[test]
fn the_default_cascade_is_the_sliding_mode_law_behind_the_trait() {
    let o = CascadeOptions::paper_section_v();
    let inner = SlidingModeLaw {
        law: o.law,
        rho: o.rho,
        nominal: o.nominal,
    };
    let (mut a, mut b) = (cascade(None), cascade(Some(Box::new(inner))));
    a.reset(&reading(0.0)).unwrap();
    b.reset(&reading(0.0)).unwrap();
    for i in 1..=50 {
        let m = reading(i as f64 * 1e-3);
        assert_eq!(a.update(&m).unwrap(), b.update(&m).unwrap());
        assert_eq!(a.diagnostics(), b.diagnostics());
        assert!(a.diagnostics().rho > 0.0);
    }
}
