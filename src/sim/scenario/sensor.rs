//! The `[sensor]` section: the camera effects, one set of keys for every mode (continuous,
//! sampled and the Section VI experiment), each a stage of the sensor's chain
//! ([`crate::sim::sensor`]). A stage's key, its checks, its resolved value ([`SensorPlan`],
//! the modes' defaults applied) and its place in the chain ([`SensorPlan::build`]) are all
//! here; the stage itself is a [`crate::sim::sensor::SensorStage`] in `sim/sensor/stages.rs`.

use serde::{Deserialize, Serialize};

use crate::sim::sensor::{stages, CameraSensor, FrameClock};
use crate::vision::Camera;

use super::{invalid, non_negative, positive, CoordinatesChoice, Scenario, ScenarioError};

/// The `[sensor]` keys' meanings, for the key reference ([`super::keys::KEYS`]).
pub const KEYS: &[(&str, &str)] = &[
    ("sensor", "The camera effects, in every mode (frame rate, latency, drop-outs, noise, quantisation, outliers, backlash); none given: the mode's camera as it is. Its keys below."),
    ("sensor.frame_rate", "Frames per second (Hz): continuous mode, the image point is held between frames; sampled, frames every 1/frame_rate s."),
    ("sensor.latency", "Fixed delay from a frame's capture to its delivery to the controller (s)."),
    ("sensor.exposure", "Exposure time (s): a frame's point is the centroid (mean) of the true image's motion over [capture - exposure, capture]; at most a frame period; sampled mode and experiment (default 0: the instant's point)."),
    ("sensor.latency_jitter", "A further delay uniform in [0, latency_jitter] s, drawn per frame."),
    ("sensor.dropout_rate", "Probability that a frame is lost (in [0, 1])."),
    ("sensor.dropout_burst", "Frames lost in a row once a drop-out starts (a whole number >= 1)."),
    ("sensor.noise_px", "Standard deviation of Gaussian noise on each image coordinate (px)."),
    ("sensor.quantisation_px", "The image point rounded to a multiple of this (px); 0 = exact."),
    ("sensor.outlier_rate", "Probability that a frame's point is replaced by a wrong detection (in [0, 1])."),
    ("sensor.backlash", "Backlash dead band of each active joint (rad, full width): the camera sees the link side. Sampled mode and experiment only."),
    ("sensor.pixel_size", "One pixel in the camera's image unit: the unit of noise_px, quantisation_px and the outliers' 100 px spread (default 1, the image unit is the pixel as with camera.pinhole; give it for a camera given by K_p or phi, h)."),
    ("sensor.seed", "Seed of the stages' random draws."),
];

/// The outliers' spread about the true point when the image has no bounds (px).
const OUTLIER_SPREAD_PX: f64 = 100.0;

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
    /// The size of one pixel in the camera's image unit: the unit of `noise_px`,
    /// `quantisation_px` and the outliers' 100 px spread (default 1: the image unit is the
    /// pixel, as with `[camera.pinhole]`; give it for a camera given by K_p).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixel_size: Option<f64>,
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

    /// `pixel_size`: positive, and only for a camera whose image unit is not the pixel already.
    fn validate_pixel_size(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let Some(p) = self.pixel_size else {
            return Ok(());
        };
        positive("sensor.pixel_size", p)?;
        if s.camera.pinhole.is_some() && p != 1.0 {
            return Err(invalid(
                "sensor.pixel_size",
                "is the pixel already with [camera.pinhole], whose image unit is the pixel: leave it out",
            ));
        }
        Ok(())
    }

    /// The delays, probabilities and amplitudes.
    fn validate_effects(&self, s: &Scenario) -> Result<(), ScenarioError> {
        self.validate_pixel_size(s)?;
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

/// The sensor chain of `[sensor]` (with the sampled mode's and the experiment's defaults), its
/// numbers resolved ([`SensorPlan::resolve`]); [`SensorPlan::build`] puts the stages in their
/// order.
#[derive(Clone, Debug, Default)]
pub struct SensorPlan {
    /// Frames every `period` s (`None`: the perfect camera, a frame at every evaluation).
    pub period: Option<f64>,
    /// The sampled mode's clock (frames due within a tick collapse into one).
    pub collapse: bool,
    pub seed: u64,
    pub resolution: [f64; 2],
    pub noise: f64,
    pub quantisation: f64,
    pub outliers: f64,
    /// The outliers' spread about the true point without image bounds (image units).
    pub outlier_spread: f64,
    pub drop_rate: f64,
    pub burst: usize,
    /// `sensor.exposure`: a frame's point is the centroid over the exposure (s).
    pub exposure: f64,
    pub blackouts: Vec<[f64; 2]>,
    pub nan_frames_at: Vec<f64>,
    pub image_bounds: bool,
    pub latency: f64,
    pub jitter: f64,
    pub backlash: [f64; 2],
    /// The perfect image-velocity sensor (the cascade's `servo.image_velocity = "sensor"`).
    pub velocity: bool,
}

impl SensorPlan {
    /// The scenario's sensor chain (see [`SensorSection`]), each key falling back
    /// on the mode's own: in the sampled mode frames every `sim.camera_period` (the control period
    /// by default) through the `[faults]` stages; in the Section VI experiment frames at
    /// `experiment.frame_rate` with its noise, quantisation, `latency_frames` and backlash; in the
    /// continuous mode, without a `sensor.frame_rate`, the perfect camera (a frame at every
    /// evaluation). `velocity`: the perfect image-velocity sensor as well.
    pub fn resolve(s: &Scenario, velocity: bool) -> SensorPlan {
        let (k, e) = (&s.sensor, s.experiment.as_ref());
        let sampled = s.sim.mode.is_sampled() && e.is_none();
        let period = k
            .frame_rate
            .map(|r| 1.0 / r)
            .or(e.map(|e| 1.0 / e.frame_rate));
        let period =
            period.or(sampled.then(|| s.sim.camera_period.unwrap_or(s.sim.control_period)));
        let Some(p) = period else {
            return SensorPlan {
                velocity,
                ..SensorPlan::default()
            };
        };
        let resolution = s.camera.pinhole.as_ref().map(|p| p.resolution);
        let f = &s.faults;
        let latency = k.latency.or(e.map(|e| e.latency_frames as f64 * p));
        let px = k.pixel_size.unwrap_or(1.0);
        SensorPlan {
            period,
            collapse: sampled,
            seed: k.seed.or(e.map(|e| e.seed)).unwrap_or(f.seed),
            resolution: resolution.unwrap_or([f64::INFINITY; 2]),
            noise: px * k.noise_px.or(e.map(|e| e.noise_std)).unwrap_or(0.0),
            quantisation: px
                * k.quantisation_px
                    .or(e.map(|e| e.quantization))
                    .unwrap_or(0.0),
            outlier_spread: px * OUTLIER_SPREAD_PX,
            outliers: k.outlier_rate.unwrap_or(0.0),
            drop_rate: k.dropout_rate.unwrap_or(f.drop_probability),
            burst: k.dropout_burst.unwrap_or(1),
            exposure: k.exposure.unwrap_or(0.0),
            blackouts: f.blackouts.clone(),
            nan_frames_at: f.nan_frames_at.clone(),
            // Frames outside the pinhole's image are lost (the sampled mode's camera without
            // `[sensor]` keeps every frame, as it always has; a camera given by K_p has no image
            // bounds).
            image_bounds: e.is_some() || (!k.is_empty() && s.camera.pinhole.is_some()),
            latency: latency.unwrap_or(0.0),
            jitter: k.latency_jitter.unwrap_or(0.0),
            backlash: k.backlash.or(e.map(|e| e.backlash)).unwrap_or([0.0; 2]),
            velocity,
        }
    }

    /// The chain on the true `camera`, fresh (its stages' random draws and buffers unused). A
    /// stage whose effect is off is left out (it would change nothing and draw nothing).
    pub fn build(&self, camera: Camera) -> CameraSensor {
        let sensor = CameraSensor::new(camera, self.velocity);
        let Some(period) = self.period else {
            return sensor;
        };
        let clock = FrameClock::Period {
            period,
            collapse: self.collapse,
        };
        let (resolution, rate) = (self.resolution, self.drop_rate);
        let (latency, jitter) = (self.latency, self.jitter);
        sensor
            .with_clock(clock, self.seed)
            .with_stage_if(self.exposure > 0.0, stages::Exposure::new(self.exposure))
            .with_stage_if(self.noise > 0.0, stages::Noise { std: self.noise })
            .with_stage_if(
                self.quantisation > 0.0,
                stages::Quantisation {
                    step: self.quantisation,
                },
            )
            .with_stage_if(
                self.outliers > 0.0,
                stages::Outliers {
                    rate: self.outliers,
                    resolution,
                    spread: self.outlier_spread,
                },
            )
            .with_stage_if(
                rate > 0.0 || !self.blackouts.is_empty(),
                stages::Dropout::new(rate, self.burst, self.blackouts.clone()),
            )
            .with_stage_if(
                !self.nan_frames_at.is_empty(),
                stages::NanFrames {
                    at: self.nan_frames_at.clone(),
                },
            )
            .with_stage_if(self.image_bounds, stages::ImageBounds { resolution })
            .with_stage_if(
                latency > 0.0 || jitter > 0.0,
                stages::Latency { latency, jitter },
            )
            .with_stage_if(
                self.backlash != [0.0; 2],
                stages::Backlash::new(self.backlash),
            )
    }
}
