//! Keys given in a scenario with a value other than their default that this run does not read:
//! a warning each, naming what does read the key, so that a value set for another mode, law or
//! estimate (`sim.control_period` in the continuous mode, `robust.implicit_alpha` beside the
//! boundary layer) is not silently dropped. A key at its default changes nothing either way (a
//! run's own scenario.toml writes every key). Keys that the validation refuses where they
//! cannot act (`sim.camera_period` in the continuous mode, the k-joint path's refusals) are not
//! repeated here; nor are the adaptive integrators' tolerances in the sampled mode (the shipped
//! files set them for their continuous runs, and `--set sim.mode` switches).

use std::collections::BTreeSet;

use super::{
    default_control_period, default_image_velocity_cutoff, default_velocity_bandwidth,
    ImageVelocityChoice, InnerLawChoice, Mode, Scenario, SmoothingChoice,
};
use crate::ode::IntegratorKind;

/// The dotted keys present in a scenario's TOML (after `--set`): every table and every value,
/// `sim`, `sim.mode`, ... (arrays are values: their entries are not listed).
pub(super) fn given_keys(value: &toml::Value) -> BTreeSet<String> {
    fn walk(prefix: &str, table: &toml::value::Table, out: &mut BTreeSet<String>) {
        for (key, value) in table {
            let path = if prefix.is_empty() {
                key.clone()
            } else {
                format!("{prefix}.{key}")
            };
            if let toml::Value::Table(inner) = value {
                walk(&path, inner, out);
            }
            out.insert(path);
        }
    }
    let mut out = BTreeSet::new();
    if let toml::Value::Table(table) = value {
        walk("", table, &mut out);
    }
    out
}

impl Scenario {
    /// One warning for each key given, not at its default, that the run does not read (see
    /// the module docs). Scenarios built without their TOML (no keys recorded) have none.
    pub fn inert_keys(&self) -> Vec<String> {
        let sampled = self.sim.mode == Mode::Sampled;
        let experiment = self.experiment.is_some();
        let rk4 = self.sim.integrator == IntegratorKind::Rk4;
        let form = self.servo.form.name();
        let velocity = self.servo.resolved_image_velocity(self.sim.mode);
        let rules: [(&str, bool, String); 7] = [
            (
                "servo.velocity_bandwidth",
                !matches!(form, "kinematic_pd" | "ibvs")
                    && self.servo.velocity_bandwidth != default_velocity_bandwidth(),
                format!("the PD joint-velocity loop's of servo.form = \"kinematic_pd\" and \"ibvs\"; this run's form is \"{form}\""),
            ),
            (
                "servo.bias_scale",
                !self.servo.bias_columns && self.servo.bias_scale != 1.0,
                "the bias columns' (servo.bias_columns = true), which this run does not use".into(),
            ),
            (
                "servo.image_velocity_cutoff",
                velocity != ImageVelocityChoice::Frames
                    && self.servo.image_velocity_cutoff != default_image_velocity_cutoff(),
                format!("the \"frames\" estimate's (servo.image_velocity = \"frames\"); this run's image velocity is \"{}\"", velocity.name()),
            ),
            (
                "robust.implicit_alpha",
                self.robust.smoothing != SmoothingChoice::Implicit
                    && self.robust.implicit_alpha != 1.0,
                format!("the implicit law's (robust.smoothing = \"implicit\"); this run's smoothing is \"{}\"", self.robust.smoothing.name()),
            ),
            (
                "robust.adaptive",
                self.robust.law != InnerLawChoice::Adaptive && !self.robust.adaptive.is_default(),
                format!("the adaptive inner law's (robust.law = \"adaptive\"); this run's law is \"{}\"", self.robust.law.name()),
            ),
            (
                "sim.control_period",
                !sampled && !experiment && self.sim.control_period != default_control_period(),
                "the sampled mode's controller period (sim.mode = \"sampled\"); the continuous mode integrates the controller with the plant".into(),
            ),
            (
                "sim.step",
                !sampled && !experiment && !rk4,
                format!("the fixed step of sim.integrator = \"rk4\" and the sampled mode's sub-step; this run integrates with \"{}\"", self.sim.integrator.name()),
            ),
        ];
        rules
            .into_iter()
            .filter(|(key, inert, _)| *inert && self.given.contains(*key))
            .map(|(key, _, reader)| format!("{key}: has no effect on this run: it is {reader}"))
            .collect()
    }
}
