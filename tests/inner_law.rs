//! The cascade's inner law is a trait (`iivs::control::InnerLaw`): a law written outside the
//! crate (here a plain PD law on the sliding variable, F = -K s, a file's worth of code) runs
//! inside the cascade, which then applies tau = J^T F of it at the measured state; the default
//! cascade is the sliding-mode law behind the same trait, to the bit. A law with states of its
//! own (here the integral of s) has them stacked after the cascade's in the controller's
//! state vector: declared, named, reset, integrated by the continuous form's derivatives and
//! advanced by the discrete update.

use iivs::control::{
    CascadeController, CascadeOptions, Command, Controller, DesiredTrajectory, InnerForce,
    InnerLaw, Measurement, PaperReference, SignalInfo, SlidingModeLaw, SlidingVariables, TaskTerms,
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
        &mut self,
        _x: &[f64],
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

/// F = -K s - K_i z with z = integral of s: two states of the law's own, z(0) = `z0`, and
/// a signal of its own, |K_i z| at the last force.
#[derive(Debug)]
struct PiOnS {
    k: f64,
    k_i: f64,
    z0: [f64; 2],
    last: f64,
}

impl InnerLaw for PiOnS {
    fn task_terms(&self) -> TaskTerms {
        TaskTerms::default()
    }

    fn force(
        &mut self,
        x: &[f64],
        _st: &TaskState,
        sl: &SlidingVariables,
        _period: Option<f64>,
    ) -> Result<InnerForce, iivs::control::ControllerError> {
        let integral = Vector2::new(x[0], x[1]) * self.k_i;
        self.last = integral.norm();
        Ok(InnerForce {
            force: -sl.s * self.k - integral,
            rho: 0.0,
        })
    }

    fn signals(&self) -> Vec<SignalInfo> {
        vec![SignalInfo::new("integral_force", "N", "|K_i z|")]
    }

    fn signal_values(&self, out: &mut [f64]) {
        out[0] = self.last;
    }

    fn n_states(&self) -> usize {
        2
    }

    fn state_names(&self) -> Vec<String> {
        vec!["z_x".into(), "z_y".into()]
    }

    fn initial_state(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.z0);
    }

    fn derivatives(
        &mut self,
        _x: &[f64],
        _st: &TaskState,
        sl: &SlidingVariables,
        dx: &mut [f64],
    ) -> Result<(), iivs::control::ControllerError> {
        dx.copy_from_slice(sl.s.as_slice());
        Ok(())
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
        friction: Default::default(),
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

#[test]
fn a_law_with_states_of_its_own_has_them_stacked_after_the_cascades() {
    let (k, k_i, z0) = (7.5, 3.0, [0.5, -0.25]);
    let mut c = cascade(Some(Box::new(PiOnS {
        k,
        k_i,
        z0,
        last: f64::NAN,
    })));
    let mut plain = cascade(None);
    assert_eq!(c.n_states(), 18);
    let names = c.state_names();
    assert_eq!(&names[16..], ["z_x", "z_y"]);
    assert_eq!(&names[..16], &plain.state_names()[..]);
    assert_eq!(c.unused_states()[16..], [false, false]);
    c.reset(&reading(0.0)).unwrap();
    plain.reset(&reading(0.0)).unwrap();
    assert_eq!(&c.state()[16..], &z0);
    assert_eq!(&c.state()[..16], plain.state());
    // The continuous form: dz/dt = s at the state asked for, F of the law's z, and the
    // cascade's own 16 derivatives as without the law's states.
    let mut x = c.state().to_vec();
    x[16] = 0.125;
    let m = reading(0.01);
    c.output(&x, &m).unwrap();
    let d = *c.diagnostics();
    let (mut dx, mut dplain) = (vec![0.0; 18], vec![0.0; 16]);
    c.derivatives(&x, &m, &mut dx).unwrap();
    plain.derivatives(&x[..16], &m, &mut dplain).unwrap();
    assert_eq!(&dx[16..], d.s.as_slice());
    assert_eq!(&dx[..16], &dplain[..]);
    let expected = -d.s * k - Vector2::new(x[16], x[17]) * k_i;
    assert_eq!(d.force, expected);
    // The discrete update: z advances by dt s at the new reading (explicit Euler, the
    // default of InnerLaw::update), then the force uses the new z.
    for i in 1..=5 {
        let before = [c.state()[16], c.state()[17]];
        c.update(&reading(i as f64 * 1e-3)).unwrap();
        let d = *c.diagnostics();
        let after = Vector2::new(c.state()[16], c.state()[17]);
        for j in 0..2 {
            let want = before[j] + 1e-3 * d.s[j];
            assert!(
                (after[j] - want).abs() <= 1e-15 * (1.0 + want.abs()),
                "{i} {j}"
            );
        }
        let f = -d.s * k - after * k_i;
        assert!((d.force - f).norm() <= 1e-12 * (1.0 + f.norm()));
        // The law's signal, after the cascade's, by name.
        let list = c.signals();
        assert_eq!(list.last().unwrap().name, "integral_force");
        assert_eq!(list.len(), plain.signals().len() + 1);
        let mut values = vec![0.0; list.len()];
        c.signal_values(&mut values).unwrap();
        assert_eq!(*values.last().unwrap(), (after * k_i).norm());
    }
    // Its length is the declared one.
    assert!(c.set_state(&x[..16]).is_err());
    c.set_state(&x).unwrap();
    assert_eq!(c.state(), &x[..]);
}
