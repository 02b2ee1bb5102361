//! The controller's frame handling (issue 35, items 3 and 4): `servo.latency_compensation`,
//! `servo.frame_gate` and `servo.max_frame_age`, for the drivers that use the controller's
//! discrete update (the sampled mode and the Section VI experiment; see
//! [`crate::control::watchdog`]).

use super::{invalid, positive, Mode, Scenario, ScenarioError};
use crate::control::FrameOptions;

/// The default watchdog age beyond the frames' latency: five frame periods, at least this (s).
pub const MIN_DEFAULT_FRAME_AGE: f64 = 0.1;

impl Scenario {
    /// The frame period of the discrete drivers: 1 / `sensor.frame_rate`, `sim.camera_period`
    /// or `sim.control_period` (sampled), the experiment's 1 / frame rate.
    fn frame_period(&self) -> f64 {
        if let Some(r) = self.sensor.frame_rate {
            return 1.0 / r;
        }
        if let Some(e) = &self.experiment {
            return 1.0 / e.frame_rate;
        }
        self.sim.camera_period.unwrap_or(self.sim.control_period)
    }

    /// The default `servo.max_frame_age` (s): in the sampled mode, the latency and its jitter
    /// (`[sensor]`) plus five frame periods, at least `MIN_DEFAULT_FRAME_AGE` beyond the
    /// latency; elsewhere none (the experiment's watchdog only when given).
    pub fn default_max_frame_age(&self) -> f64 {
        if self.sim.mode != Mode::Sampled || self.experiment.is_some() {
            return f64::INFINITY;
        }
        let late = self.sensor.latency.unwrap_or(0.0) + self.sensor.latency_jitter.unwrap_or(0.0);
        late + (5.0 * self.frame_period()).max(MIN_DEFAULT_FRAME_AGE)
    }

    /// The controller's frame options of this scenario (the defaults outside the discrete
    /// drivers, where validation refuses the keys).
    pub fn frame_options(&self) -> FrameOptions {
        let s = &self.servo;
        FrameOptions {
            latency_compensation: s.latency_compensation,
            gate: s.frame_gate.unwrap_or(f64::INFINITY),
            max_frame_age: s
                .max_frame_age
                .unwrap_or_else(|| self.default_max_frame_age()),
            ..FrameOptions::default()
        }
    }

    /// The keys' checks: a gate or age that is not a finite number > 0 (`inf` for the age turns
    /// the watchdog off), and any of them in the continuous mode, whose form takes frames as
    /// given.
    pub(super) fn validate_frames(&self) -> Result<(), ScenarioError> {
        let s = &self.servo;
        if let Some(g) = s.frame_gate {
            positive("servo.frame_gate", g)?;
        }
        if let Some(a) = s.max_frame_age {
            if !(a > 0.0) {
                return Err(invalid(
                    "servo.max_frame_age",
                    format!("must be > 0 (s; inf for no watchdog), got {a}"),
                ));
            }
        }
        let discrete = self.sim.mode == Mode::Sampled || self.experiment.is_some();
        let given = [
            ("servo.latency_compensation", s.latency_compensation),
            ("servo.frame_gate", s.frame_gate.is_some()),
            ("servo.max_frame_age", s.max_frame_age.is_some()),
        ];
        match given.iter().find(|(_, g)| *g) {
            Some((key, _)) if !discrete => Err(invalid(
                key,
                "acts in the controller's discrete update only: set sim.mode = \"sampled\" (the continuous form takes each frame as given)",
            )),
            _ => Ok(()),
        }
    }
}
