//! The `[camera.pinhole]` and `[experiment]` sections of a scenario (the Section VI set-up).

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use super::{invalid, non_negative, positive, Scenario, ScenarioError};

/// A pinhole camera whose image plane is parallel to the task plane (`[camera.pinhole]`), an
/// alternative to giving K_p directly. With d the distance from the optical centre to the task
/// plane, f the focal length, (p_u, p_v) the pixel pitch and phi the camera's rotation about its
/// optical axis, K_p = diag(f/(d p_u), f/(d p_v)) [cos phi, sin phi; -sin phi, cos phi] and
/// y_c0 = c - K_p y_a, with c the principal point (px) and y_a the point of the task plane on the
/// optical axis. Image rows are counted upwards (v = height - 1 - row), so that K_p is a rotation
/// and scaling (det > 0); with rows counted downwards K_p holds a reflection and condition (15)
/// fails for every positive diagonal Gamma.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinholeSection {
    /// f (m).
    pub focal_length: f64,
    /// (p_u, p_v) (m per pixel).
    pub pixel_pitch: [f64; 2],
    /// d (m), optical centre to task plane.
    pub distance: f64,
    /// phi (rad) about the optical axis.
    #[serde(default)]
    pub rotation: f64,
    /// c (px).
    pub principal_point: [f64; 2],
    /// y_a (m, task-plane coordinates).
    #[serde(default)]
    pub axis_point: [f64; 2],
    /// Image size (px); frames whose centroid falls outside are lost.
    #[serde(default = "default_resolution")]
    pub resolution: [f64; 2],
}

fn default_resolution() -> [f64; 2] {
    [640.0, 480.0]
}

impl PinholeSection {
    /// K_p and y_c0 of this camera.
    pub fn kp_and_bias(&self) -> (Matrix2<f64>, Vector2<f64>) {
        let (s, c) = self.rotation.sin_cos();
        let ku = self.focal_length / (self.distance * self.pixel_pitch[0]);
        let kv = self.focal_length / (self.distance * self.pixel_pitch[1]);
        let kp = Matrix2::new(ku * c, ku * s, -kv * s, kv * c);
        let yc0 = Vector2::from(self.principal_point) - kp * Vector2::from(self.axis_point);
        (kp, yc0)
    }

    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        for (key, x) in [
            ("camera.pinhole.focal_length", self.focal_length),
            ("camera.pinhole.pixel_pitch[0]", self.pixel_pitch[0]),
            ("camera.pinhole.pixel_pitch[1]", self.pixel_pitch[1]),
            ("camera.pinhole.distance", self.distance),
            ("camera.pinhole.resolution[0]", self.resolution[0]),
            ("camera.pinhole.resolution[1]", self.resolution[1]),
        ] {
            positive(key, x)?;
        }
        for (key, xs) in [
            ("camera.pinhole.rotation", &[self.rotation][..]),
            ("camera.pinhole.principal_point", &self.principal_point[..]),
            ("camera.pinhole.axis_point", &self.axis_point[..]),
        ] {
            if !xs.iter().all(|x| x.is_finite()) {
                return Err(invalid(key, "must be finite"));
            }
        }
        Ok(())
    }
}

/// The Section VI set-up (`[experiment]`): a velocity-controlled robot under the kinematic law,
/// with a camera of finite frame rate, latency and resolution. See the module docs.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSection {
    /// Period of the visual law (s); the paper's 35 ms.
    #[serde(default = "default_visual_period")]
    pub visual_period: f64,
    /// RK4 steps per visual period for the controller's own states.
    #[serde(
        default = "default_controller_substeps",
        deserialize_with = "super::whole::deserialize"
    )]
    pub controller_substeps: usize,
    /// Period of the joint-velocity loop (s); the paper's 0.52 ms.
    #[serde(default = "default_servo_period")]
    pub servo_period: f64,
    /// RK4 steps of the plant per servo period.
    #[serde(default = "one_usize", deserialize_with = "super::whole::deserialize")]
    pub plant_substeps: usize,
    /// K_v of the proportional velocity loop, per active joint (N m s/rad).
    pub velocity_gain: [f64; 2],
    /// Motor inertia reflected to each active joint (kg m^2), added to the plant's M.
    #[serde(default)]
    pub rotor_inertia: [f64; 2],
    /// Add the nominal model's gravity torque to the velocity loop's output.
    #[serde(default)]
    pub gravity_compensation: bool,
    /// Backlash dead band of each active joint (rad, full width).
    #[serde(default)]
    pub backlash: [f64; 2],
    /// Camera frames per second.
    #[serde(default = "default_frame_rate")]
    pub frame_rate: f64,
    /// Frames between capture and delivery to the controller.
    #[serde(default = "one_usize", deserialize_with = "super::whole::deserialize")]
    pub latency_frames: usize,
    /// Resolution of the centroid (px); 0 = exact.
    #[serde(default = "default_quantization")]
    pub quantization: f64,
    /// Standard deviation of Gaussian noise on the centroid (px), before quantization.
    #[serde(default)]
    pub noise_std: f64,
    /// Seed of the noise.
    #[serde(default, deserialize_with = "super::whole::deserialize")]
    pub seed: u64,
    /// The controller's Cartesian length unit in metres (1e-3: v in mm/s, theta in mm/px).
    /// The gains Gamma act on v in this unit, so it sets the weight of the adaptation terms.
    #[serde(default = "default_cartesian_unit")]
    pub cartesian_unit: f64,
}

fn default_cartesian_unit() -> f64 {
    1e-3
}

fn default_visual_period() -> f64 {
    0.035
}
fn default_controller_substeps() -> usize {
    5
}
fn default_servo_period() -> f64 {
    0.52e-3
}
fn one_usize() -> usize {
    1
}
fn default_frame_rate() -> f64 {
    30.0
}
fn default_quantization() -> f64 {
    1.0
}

impl ExperimentSection {
    /// Range checks, each naming its key; the servo must be the kinematic law.
    pub(crate) fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        positive("experiment.visual_period", self.visual_period)?;
        positive("experiment.servo_period", self.servo_period)?;
        positive("experiment.frame_rate", self.frame_rate)?;
        if self.servo_period > self.visual_period {
            return Err(invalid(
                "experiment.servo_period",
                format!(
                    "{} s is longer than experiment.visual_period = {} s",
                    self.servo_period, self.visual_period
                ),
            ));
        }
        if self.visual_period >= s.sim.duration {
            return Err(invalid(
                "experiment.visual_period",
                format!(
                    "{} s is not less than sim.duration = {} s: the visual law would compute one \
                     command, at t = 0, and hold it for the whole run",
                    self.visual_period, s.sim.duration
                ),
            ));
        }
        // Rows are written at servo ticks (the first at or after each output time): more rows
        // per second than ticks would silently be fewer rows than asked for.
        let n_servo = (self.visual_period / self.servo_period).round().max(1.0);
        let tick = self.visual_period / n_servo;
        if s.sim.output_rate * tick > 1.0 + 1e-9 {
            return Err(invalid(
                "sim.output_rate",
                format!(
                    "{} rows/s is above the servo loop's {} ticks/s (experiment.servo_period, \
                     rounded to divide experiment.visual_period): rows are written at its ticks",
                    s.sim.output_rate,
                    1.0 / tick
                ),
            ));
        }
        if self.controller_substeps == 0 {
            return Err(invalid("experiment.controller_substeps", "must be >= 1"));
        }
        if self.plant_substeps == 0 {
            return Err(invalid("experiment.plant_substeps", "must be >= 1"));
        }
        for i in 0..2 {
            positive(
                &format!("experiment.velocity_gain[{i}]"),
                self.velocity_gain[i],
            )?;
            non_negative(
                &format!("experiment.rotor_inertia[{i}]"),
                self.rotor_inertia[i],
            )?;
            non_negative(&format!("experiment.backlash[{i}]"), self.backlash[i])?;
        }
        self.validate_latency(s.sim.duration)?;
        non_negative("experiment.quantization", self.quantization)?;
        non_negative("experiment.noise_std", self.noise_std)?;
        positive("experiment.cartesian_unit", self.cartesian_unit)?;
        if !s.servo.form.kind().in_experiment {
            let names: Vec<String> = crate::sim::kinds::KINDS
                .iter()
                .filter(|k| k.in_experiment)
                .map(|k| format!("\"{}\"", k.name))
                .collect();
            return Err(invalid(
                "servo.form",
                format!(
                    "an [experiment] runs the velocity-controlled robot of Section VI: set servo.form = {}",
                    names.join(" or ")
                ),
            ));
        }
        Ok(())
    }

    /// Every frame reaches the controller `latency_frames / frame_rate` s after its capture:
    /// from `sim.duration` on, not even the first one would, and the run would be blind.
    fn validate_latency(&self, duration: f64) -> Result<(), ScenarioError> {
        let delay = self.latency_frames as f64 / self.frame_rate;
        if delay < duration {
            return Ok(());
        }
        Err(invalid(
            "experiment.latency_frames",
            format!(
                "{} at experiment.frame_rate = {} frames/s delays every frame by {delay} s, \
                 not less than sim.duration = {duration} s: no camera frame would reach the controller",
                self.latency_frames, self.frame_rate
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinhole_gives_rotation_and_scale() {
        let p = PinholeSection {
            focal_length: 6e-3,
            pixel_pitch: [1e-5, 1e-5],
            distance: 1.0,
            rotation: 0.0,
            principal_point: [320.0, 240.0],
            axis_point: [0.3, 0.5],
            resolution: [640.0, 480.0],
        };
        let (kp, yc0) = p.kp_and_bias();
        assert!((kp[(0, 0)] - 600.0).abs() < 1e-9 && kp[(0, 1)] == 0.0);
        let y = Vector2::new(0.3, 0.5);
        assert!((kp * y + yc0 - Vector2::new(320.0, 240.0)).norm() < 1e-9);
    }
}
