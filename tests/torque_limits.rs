//! Torque limits the controller knows (issue 35, item 5): over the robustness runs of the Zebra
//! Zero cascade (late frames, drop-outs, a blackout held by the watchdog, Coulomb friction,
//! the adaptive inner law; sampled and continuous), every command that reaches the plant is
//! within the URDF's effort limits. The plant below sees the controller's command before any
//! clip of its own, so a command beyond a limit cannot hide behind the plant's saturation.

use std::sync::{Arc, Mutex};

use iivs::control::Command;
use iivs::nalgebra::Vector2;
use iivs::sim::closed_loop::LoopError;
use iivs::sim::plant::{Plant, UrdfPlant};
use iivs::sim::{simulate_loop, ClosedLoop, Plan, Rows, RunControl, Scenario};

mod common;

/// The scenario's plant, recording the largest |tau_i| / limit_i of the commands it is given.
struct Recording {
    inner: Box<dyn Plant>,
    worst: Arc<Mutex<f64>>,
}

impl Recording {
    fn record(&self, command: &Command) {
        let Command::Torque(tau) = command else {
            panic!("the torque plant is given torques")
        };
        let limit = self.inner.effort_limits();
        let r = (tau.x.abs() / limit.x).max(tau.y.abs() / limit.y);
        let mut w = self.worst.lock().unwrap();
        *w = w.max(if r.is_nan() { f64::INFINITY } else { r });
    }
}

impl Plant for Recording {
    fn derivatives(
        &mut self,
        x: &[f64],
        command: &Command,
        dx: &mut [f64],
    ) -> Result<bool, LoopError> {
        self.record(command);
        self.inner.derivatives(x, command, dx)
    }
    fn applied(&self, command: &Command, qd: &Vector2<f64>) -> (Command, bool) {
        self.inner.applied(command, qd)
    }
    fn end_effector(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        self.inner.end_effector(q, qd)
    }
    fn position_violation(&self, q: &Vector2<f64>) -> Option<LoopError> {
        self.inner.position_violation(q)
    }
    fn effort_limits(&self) -> Vector2<f64> {
        self.inner.effort_limits()
    }
    fn max_rk4_step(&self) -> Option<f64> {
        self.inner.max_rk4_step()
    }
    fn urdf(&self) -> Option<&UrdfPlant> {
        self.inner.urdf()
    }
    fn urdf_mut(&mut self) -> Option<&mut UrdfPlant> {
        self.inner.urdf_mut()
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// The Zebra Zero cascade with `sets`: the worst |tau_i| / limit_i its plant was given, and the
/// summary's saturated fraction.
fn worst_command(sets: &[&str]) -> (f64, f64) {
    worst_command_in("scenarios/zebra_zero_cascade.toml", sets)
}

/// [`worst_command`] on the scenario file `path`.
fn worst_command_in(path: &str, sets: &[&str]) -> (f64, f64) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let file = common::repo_path(path);
    let s = Plan::new(&Scenario::load(Some(&file), &sets).unwrap()).unwrap();
    let lp = s.closed_loop().unwrap();
    let worst = Arc::new(Mutex::new(0.0));
    let plant = Recording {
        inner: lp.plant,
        worst: worst.clone(),
    };
    let lp = ClosedLoop::from_parts(plant, lp.sensor, lp.controller);
    let out = simulate_loop(&s, lp, &RunControl::default(), Rows::in_memory()).unwrap();
    let w = *worst.lock().unwrap();
    (w, out.summary.saturated_fraction)
}

const SAMPLED: [&str; 3] = [
    "sim.mode=\"sampled\"",
    "robust.smoothing=\"implicit\"",
    "sim.duration=10",
];

#[test]
fn no_command_beyond_the_effort_limits_reaches_the_plant() {
    let runs: Vec<Vec<&str>> = vec![
        // 30 frames/s, 200 ms late: the uncompensated law saturates and fails.
        vec!["sensor.frame_rate=30", "sensor.latency=0.2"],
        vec![
            "sensor.frame_rate=30",
            "sensor.latency=0.1",
            "servo.latency_compensation=true",
        ],
        vec![
            "sensor.frame_rate=30",
            "sensor.dropout_rate=0.5",
            "sensor.seed=3",
        ],
        vec!["sensor.frame_rate=30", "faults.blackouts=[[4.0, 6.0]]"],
        vec!["plant.coulomb=[5.0, 5.0]"],
        vec!["plant.coulomb=[3.0, 3.0]", "robust.rho.coulomb=3.0"],
        vec!["robust.law=\"adaptive\"", "robot.plant_mass_scale=1.5"],
    ];
    let mut saturated_somewhere = false;
    for sets in &runs {
        let mut all = SAMPLED.to_vec();
        all.extend_from_slice(sets);
        let (worst, fraction) = worst_command(&all);
        assert!(worst <= 1.0, "{sets:?}: a command at {worst} of its limit");
        saturated_somewhere |= fraction > 0.0 && worst == 1.0;
    }
    // The continuous mode (RODAS4 in joint coordinates with the late frames).
    let (worst, _) = worst_command(&[
        "sim.duration=5",
        "sensor.frame_rate=30",
        "sensor.latency=0.1",
    ]);
    assert!(
        worst <= 1.0,
        "continuous: a command at {worst} of its limit"
    );
    // The clip was exercised: some run commanded its limit exactly.
    assert!(saturated_somewhere);
}

/// The same over the camera study's harshest corners (docs/robustness.md section 8,
/// scripts/camera_study.py: sampled, 30 frames/s) for every form it runs on both of its robots:
/// the kinematic law and IBVS through their PD velocity loop (which clips its torques at the
/// nominal URDF's effort limits, as the cascade does), and the cascade on the UR5. Before the
/// loop clipped, the plant was handed up to 3.3 times a limit (Zebra Zero, IBVS 100 ms late
/// with half the frames lost) and 2.9 times on the UR5 (kinematic_pd, the same corner).
#[test]
fn no_command_of_any_form_beyond_the_effort_limits_reaches_the_plant() {
    let corners: [&[&str]; 4] = [
        &[
            "sensor.latency=0.1",
            "sensor.dropout_rate=0.5",
            "sensor.seed=2",
        ],
        &[
            "sensor.latency=0.1",
            "sensor.noise_px=0.0033",
            "sensor.seed=1",
        ],
        &["plant.coulomb=[5.0, 5.0]"],
        &["sensor.latency=0.1", "servo.latency_compensation=true"],
    ];
    let mut saturated = Vec::new();
    for path in [
        "scenarios/zebra_zero_cascade.toml",
        "scenarios/ur5_planar.toml",
    ] {
        for form in ["kinematic_pd", "ibvs", "cascade"] {
            let form_set = format!("servo.form=\"{form}\"");
            for corner in corners {
                let mut sets = vec![
                    "sim.mode=\"sampled\"",
                    "sim.duration=10",
                    "sensor.frame_rate=30",
                    &form_set,
                ];
                if form == "cascade" {
                    sets.push("robust.smoothing=\"implicit\"");
                }
                sets.extend_from_slice(corner);
                let (worst, fraction) = worst_command_in(path, &sets);
                assert!(
                    worst <= 1.0,
                    "{path} {sets:?}: a command at {worst} of its limit"
                );
                if fraction > 0.0 && worst == 1.0 {
                    saturated.push(format!("{path} {form} {corner:?}"));
                }
            }
        }
    }
    // The clip was exercised by the velocity loop: IBVS late on the Zebra Zero commands its
    // limit exactly.
    assert!(
        saturated
            .iter()
            .any(|s| s.contains("zebra") && s.contains("ibvs")),
        "{saturated:?}"
    );
}
