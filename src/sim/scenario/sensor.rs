//! The `[sensor]` section: the camera effects, one set of keys for every mode (continuous,
//! sampled and the Section VI experiment), each a stage of the sensor's chain
//! ([`crate::sim::sensor`]).

use serde::{Deserialize, Serialize};

use super::{invalid, non_negative, positive, CoordinatesChoice, Scenario, ScenarioError};

/// The camera effects (`[sensor]`); every key is optional, and a key not given leaves the mode's
/// camera as it is (a perfect camera in the continuous mode, frames every `sim.camera_period`
/// in the sampled mode, the `[experiment]` keys in the experiment, which a key given here
/// replaces).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSection {
    /// Frames per second (Hz). Continuous mode: the image point reaching the controller is
    /// held between frames; sampled: frames every 1/frame_rate s (as `sim.camera_period`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_rate: Option<f64>,
    /// Fixed delay from a frame's capture to its delivery to the controller (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency: Option<f64>,
    /// A further delay uniform in [0, latency_jitter] s, drawn per frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency_jitter: Option<f64>,
    /// Exposure time (s): a frame's point is the centroid of the motion over [capture - exposure,
    /// capture]. Sampled mode and experiment; at most a frame period.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposure: Option<f64>,
    /// Probability that a frame is lost (in [0, 1]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dropout_rate: Option<f64>,
    /// Frames lost in a row once a drop-out starts (a whole number >= 1).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "super::whole::deserialize_option"
    )]
    pub dropout_burst: Option<usize>,
    /// Standard deviation of Gaussian noise on each image coordinate (px).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_px: Option<f64>,
    /// The image point rounded to a multiple of this (px); 0 = exact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantisation_px: Option<f64>,
    /// Probability that a frame's point is replaced by a wrong detection (in [0, 1]): uniform in
    /// the image (`camera.pinhole.resolution`), or within 100 px of the true point without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outlier_rate: Option<f64>,
    /// Backlash dead band of each active joint (rad, full width): the camera sees the link
    /// side. Sampled mode and experiment only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash: Option<[f64; 2]>,
    /// Seed of the stages' random draws.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "super::whole::deserialize_option"
    )]
    pub seed: Option<u64>,
}

impl SensorSection {
    /// Whether no key is given (the mode's camera as it is).
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// The first camera effect given (a key other than `frame_rate` and `seed`).
    fn first_effect(&self) -> Option<&'static str> {
        [
            ("latency", self.latency.is_some()),
            ("latency_jitter", self.latency_jitter.is_some()),
            ("exposure", self.exposure.is_some()),
            ("dropout_rate", self.dropout_rate.is_some()),
            ("dropout_burst", self.dropout_burst.is_some()),
            ("noise_px", self.noise_px.is_some()),
            ("quantisation_px", self.quantisation_px.is_some()),
            ("outlier_rate", self.outlier_rate.is_some()),
            ("backlash", self.backlash.is_some()),
        ]
        .into_iter()
        .find_map(|(k, given)| given.then_some(k))
    }

    /// Range checks, each naming its key.
    pub(crate) fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        self.validate_frame_rate(s)?;
        self.validate_effects(s)?;
        self.validate_mode(s)
    }

    /// `frame_rate`: positive, more than one frame per run, one frame period given.
    fn validate_frame_rate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let duration = s.sim.duration;
        if let Some(r) = self.frame_rate {
            positive("sensor.frame_rate", r)?;
            if 1.0 / r >= duration {
                return Err(invalid(
                    "sensor.frame_rate",
                    format!("{r} frames/s is one frame in {} s, not less than sim.duration = {duration} s: only the frame at t = 0 would arrive", 1.0 / r),
                ));
            }
            if s.sim.camera_period.is_some() {
                return Err(invalid(
                    "sensor.frame_rate",
                    "and sim.camera_period both set the sampled camera's frame period: give one",
                ));
            }
            if duration * r > 1e8 {
                return Err(invalid(
                    "sensor.frame_rate",
                    format!(
                        "{} frames over sim.duration are more than 1e8",
                        duration * r
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `exposure`: the sampled mode or the experiment (the continuous driver stops only at the
    /// frames' events, so no motion during an exposure is seen), at most a frame period.
    fn validate_exposure(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let Some(x) = self.exposure.filter(|x| *x > 0.0) else {
            return Ok(());
        };
        if !s.sim.mode.is_sampled() && s.experiment.is_none() {
            return Err(invalid(
                "sensor.exposure",
                "applies to the sampled mode and the [experiment] only: the continuous driver \
                 stops only at the frames' events and sees no motion during an exposure (set \
                 sim.mode = \"sampled\")",
            ));
        }
        let period = self
            .frame_rate
            .map(|r| 1.0 / r)
            .or(s.experiment.as_ref().map(|e| 1.0 / e.frame_rate))
            .unwrap_or(s.sim.camera_period.unwrap_or(s.sim.control_period));
        if x > period {
            return Err(invalid(
                "sensor.exposure",
                format!("{x} s is longer than the frame period {period} s: a frame's exposure ends before the next begins"),
            ));
        }
        Ok(())
    }

    /// The delays, probabilities and amplitudes.
    fn validate_effects(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let duration = s.sim.duration;
        for (key, v) in [
            ("sensor.latency", self.latency),
            ("sensor.latency_jitter", self.latency_jitter),
            ("sensor.exposure", self.exposure),
            ("sensor.noise_px", self.noise_px),
            ("sensor.quantisation_px", self.quantisation_px),
        ] {
            if let Some(v) = v {
                non_negative(key, v)?;
            }
        }
        let delay = self.latency.unwrap_or(0.0) + self.latency_jitter.unwrap_or(0.0);
        if delay >= duration {
            let key = if self.latency.unwrap_or(0.0) >= duration {
                "sensor.latency"
            } else {
                "sensor.latency_jitter"
            };
            return Err(invalid(
                key,
                format!("a delay of up to {delay} s is not less than sim.duration = {duration} s: no frame might reach the controller"),
            ));
        }
        for (key, p) in [
            ("sensor.dropout_rate", self.dropout_rate),
            ("sensor.outlier_rate", self.outlier_rate),
        ] {
            if let Some(p) = p {
                if !(0.0..=1.0).contains(&p) {
                    return Err(invalid(key, format!("must lie in [0, 1], got {p}")));
                }
            }
        }
        if self.dropout_burst == Some(0) {
            return Err(invalid("sensor.dropout_burst", "must be >= 1 (frames)"));
        }
        if self.dropout_rate.is_some() && s.faults.drop_probability != 0.0 {
            return Err(invalid(
                "sensor.dropout_rate",
                "and faults.drop_probability both set the drop-out rate: give one",
            ));
        }
        Ok(())
    }

    /// What applies in which mode.
    fn validate_mode(&self, s: &Scenario) -> Result<(), ScenarioError> {
        self.validate_exposure(s)?;
        if let Some(b) = self.backlash {
            for (i, w) in b.iter().enumerate() {
                non_negative(&format!("sensor.backlash[{i}]"), *w)?;
            }
            if !s.sim.mode.is_sampled() && s.experiment.is_none() && b != [0.0, 0.0] {
                return Err(invalid(
                    "sensor.backlash",
                    "applies to the sampled mode and the [experiment] only: the continuous \
                     integrator cannot follow the play operator's path (set sim.mode = \"sampled\")",
                ));
            }
        }
        let continuous = !s.sim.mode.is_sampled() && s.experiment.is_none();
        if continuous && self.frame_rate.is_none() {
            if let Some(key) = self.first_effect() {
                return Err(invalid(
                    &format!("sensor.{key}"),
                    "needs sensor.frame_rate in the continuous mode: without one the controller \
                     sees the true image at every evaluation of the integrator, which has no \
                     frames to delay, lose or perturb",
                ));
            }
        }
        if continuous
            && self.frame_rate.is_some()
            && s.sim.coordinates == CoordinatesChoice::Sliding
        {
            return Err(invalid(
                "sim.coordinates",
                "\"sliding\" needs the live camera: with sensor.frame_rate the controller's image \
                 point is a held frame, not the state's, and s of (28) cannot be inverted from \
                 the state; use \"auto\" or \"joint\" (the run integrates in joint coordinates)",
            ));
        }
        if let Some(e) = &s.experiment {
            if let Some(r) = self.frame_rate {
                // The experiment's capture instants are its servo ticks.
                if 1.0 / r < e.servo_period {
                    return Err(invalid(
                        "sensor.frame_rate",
                        format!("{r} frames/s is faster than the experiment's servo loop (experiment.servo_period = {} s), whose ticks capture the frames", e.servo_period),
                    ));
                }
            }
        }
        Ok(())
    }
}
