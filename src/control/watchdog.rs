//! A frame for what it is (issue 35, items 3 and 4): each frame's capture stamp, latency
//! compensation, frame gating and the stale-frame watchdog, in the controller's discrete update.
//!
//! A real camera delivers its image point late (exposure, transfer, detection), at its own frame
//! rate, sometimes not at all and sometimes wrong. The controller keeps the nominal end-effector
//! position y(q) of (25) at each of its readings (encoders are read at every tick, with no
//! latency) and, with [`FrameOptions::latency_compensation`], predicts the image point from a
//! frame's capture stamp to the present with its own camera estimate K-hat_p = -Theta-hat^{-1}
//! ([`super::camera_estimate`]):
//!
//! y_c(t) ~ y_c(stamp) + K-hat_p (y(q(t)) - y(q(stamp))),
//!
//! the integral of the image velocity K-hat_p J(q) qdot of [`super::ImageVelocity::Model`] over
//! the joints' motion since the stamp (exact for a camera of (1) once theta-hat = theta^*, up to
//! the nominal kinematics' error). The same prediction carries the held point between frames.
//!
//! A frame farther than [`FrameOptions::gate`] from the prediction of the held frame to its
//! stamp is an outlier: dropped and counted. After no valid frame for
//! [`FrameOptions::max_frame_age`] (the age of the newest valid frame's capture), the watchdog
//! engages: the controller stops servoing (its states are held, the adaptation stops) and
//! commands a safe hold (torque: the nominal gravity G-hat(q) with joint damping and a joint
//! stiffness about the angles of the engagement, [`FrameOptions::hold_bandwidth`]; velocity:
//! zero). The first valid frame after it resumes the servo with its filters re-initialised
//! from that frame (y^*_c = y_c, so the image error restarts at zero and (66) brings y^*_c back
//! onto the curve at its rate; theta-hat and a law's own estimates are kept).
//!
//! Only the discrete update ([`super::Controller::update`]) does this: the continuous form
//! (`output`, `derivatives`) takes the frame it is given, as before.

use nalgebra::{Matrix2, Vector2};

use super::error::ControlError;
use super::measurement::Frame;

/// How the controller treats its frames. The default is the paper's: every frame at face value,
/// no prediction, no watchdog.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameOptions {
    /// Predict the image point from each frame's capture stamp to the reading's time with
    /// K-hat_p (y(q(t)) - y(q(stamp))) (see the module docs).
    pub latency_compensation: bool,
    /// A frame whose point lies farther than this (image units) from the prediction of the held
    /// frame to its stamp is an outlier (dropped, counted). Infinite: no gate.
    pub gate: f64,
    /// After no valid frame captured within this (s), the watchdog holds the robot. Infinite:
    /// no watchdog.
    pub max_frame_age: f64,
    /// The hold's bandwidth w (rad/s): a torque-controlled robot is held at the joint angles q_h
    /// of the engagement by tau = G-hat(q) + diag(M-hat(q)) (w^2 (q_h - q) - 2 w qdot), the
    /// nominal gravity with a critically damped joint stiffness (per joint, the nominal model's
    /// own inertia).
    pub hold_bandwidth: f64,
}

impl Default for FrameOptions {
    fn default() -> Self {
        Self {
            latency_compensation: false,
            gate: f64::INFINITY,
            max_frame_age: f64::INFINITY,
            hold_bandwidth: 10.0,
        }
    }
}

impl FrameOptions {
    /// Refuses a gate or frame age that is not positive (NaN included) and a hold bandwidth that
    /// is not a finite number > 0.
    pub fn check(&self) -> Result<(), ControlError> {
        for (name, value) in [
            ("frame gate", self.gate),
            ("max_frame_age", self.max_frame_age),
        ] {
            if !(value > 0.0) {
                return Err(ControlError::NotPositive { name, value });
            }
        }
        if !(self.hold_bandwidth > 0.0 && self.hold_bandwidth.is_finite()) {
            return Err(ControlError::NotPositive {
                name: "hold_bandwidth",
                value: self.hold_bandwidth,
            });
        }
        Ok(())
    }

    /// Whether the controller needs y(q) at past readings (a prediction to a stamp).
    fn needs_history(&self) -> bool {
        self.latency_compensation || self.gate.is_finite()
    }
}

/// What a reading's frame did (see `FrameGuard::observe`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameEvent {
    /// No frame, and the watchdog's state did not change.
    Nothing,
    /// A frame taken.
    Taken,
    /// A frame beyond the gate: dropped.
    Outlier,
    /// No valid frame for `max_frame_age`: the watchdog engaged at this reading.
    Engaged,
    /// The first valid frame after the watchdog: the servo resumes, re-initialised.
    Resumed,
}

/// One joint's torque of the watchdog's hold ([`FrameOptions::hold_bandwidth`] `w`): the
/// nominal gravity torque `g` with a critically damped stiffness on the joint's own nominal
/// inertia `m_ii` about the angle `q_h` of the engagement, `g + m_ii (w^2 (q_h - q) - 2 w qdot)`
/// (the two-joint and the redundant cascades').
pub(crate) fn hold_torque(g: f64, m_ii: f64, q_h: f64, q: f64, qd: f64, w: f64) -> f64 {
    g + m_ii * ((q_h - q) * (w * w) - qd * (2.0 * w))
}

/// The most past readings the guard keeps (y(q) at each, for the prediction to a stamp): 4096,
/// 4 s at a 1 ms period. A stamp older than the oldest is predicted from the oldest.
pub const HISTORY: usize = 4096;

/// The held frame: its point, stamp and the nominal position y(q) at the stamp.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Held {
    y_c: Vector2<f64>,
    stamp: f64,
    y_at_stamp: Vector2<f64>,
}

/// The frame bookkeeping of a controller's discrete update (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct FrameGuard {
    pub options: FrameOptions,
    /// (t, y(q(t))) of past readings, a ring of [`HISTORY`] (allocated once).
    history: Vec<(f64, Vector2<f64>)>,
    /// The next slot of the ring, and how many are filled.
    head: usize,
    len: usize,
    held: Option<Held>,
    /// Whether the watchdog holds the robot.
    pub engaged: bool,
    /// Frames dropped at the gate since the reset.
    pub outliers: u64,
}

impl FrameGuard {
    pub fn new(options: FrameOptions) -> Self {
        let cap = if options.needs_history() { HISTORY } else { 0 };
        Self {
            options,
            history: vec![(f64::NEG_INFINITY, Vector2::zeros()); cap],
            head: 0,
            len: 0,
            held: None,
            engaged: false,
            outliers: 0,
        }
    }

    /// Forgets everything; the first reading's frame `f` with y(q) = `y` at its time.
    pub fn reset(&mut self, t: f64, y: &Vector2<f64>, f: &Frame) {
        self.head = 0;
        self.len = 0;
        self.engaged = false;
        self.outliers = 0;
        self.push(t, y);
        self.held = Some(Held {
            y_c: f.y_c,
            stamp: f.stamp,
            y_at_stamp: self.position_at(f.stamp, y),
        });
    }

    fn push(&mut self, t: f64, y: &Vector2<f64>) {
        if self.history.is_empty() {
            return;
        }
        self.history[self.head] = (t, *y);
        self.head = (self.head + 1) % self.history.len();
        self.len = (self.len + 1).min(self.history.len());
    }

    /// The k-th newest entry (0 = newest).
    fn newest(&self, k: usize) -> (f64, Vector2<f64>) {
        let n = self.history.len();
        self.history[(self.head + n - 1 - k) % n]
    }

    /// y(q) at time `stamp`, linear between the readings around it (the newest reading's for a
    /// stamp at or after it, the oldest's before it; `now` without a history).
    fn position_at(&self, stamp: f64, now: &Vector2<f64>) -> Vector2<f64> {
        if self.len == 0 {
            return *now;
        }
        let (t1, y1) = self.newest(0);
        if stamp >= t1 {
            return y1;
        }
        let (mut tb, mut yb) = (t1, y1);
        for k in 1..self.len {
            let (ta, ya) = self.newest(k);
            if ta <= stamp {
                let w = if tb > ta {
                    (stamp - ta) / (tb - ta)
                } else {
                    1.0
                };
                return ya + (yb - ya) * w;
            }
            (tb, yb) = (ta, ya);
        }
        yb
    }

    /// The held frame predicted to a time at which y(q) is `y` (without compensation: the held
    /// point as it is).
    pub fn image_point(&self, y: &Vector2<f64>, k_hat: &Matrix2<f64>) -> Option<Vector2<f64>> {
        let h = self.held?;
        Some(if self.options.latency_compensation {
            h.y_c + k_hat * (y - h.y_at_stamp)
        } else {
            h.y_c
        })
    }

    /// Whether [`FrameGuard::observe`] and [`FrameGuard::image_point`] read their camera
    /// estimate (a gate or latency compensation); without, a caller need not form it.
    pub fn needs_camera_estimate(&self) -> bool {
        self.options.needs_history()
    }

    /// The age (s) of the held frame's capture at `t`.
    pub fn frame_age(&self, t: f64) -> f64 {
        self.held.map_or(f64::INFINITY, |h| t - h.stamp)
    }

    /// One reading at `t` with y(q) = `y` and frame `frame` (if one arrived), the camera
    /// estimate `k_hat`: the gate, the held frame, the watchdog.
    pub fn observe(
        &mut self,
        t: f64,
        y: &Vector2<f64>,
        frame: Option<Frame>,
        k_hat: &Matrix2<f64>,
    ) -> FrameEvent {
        self.push(t, y);
        let mut event = FrameEvent::Nothing;
        if let Some(f) = frame {
            let y_at = self.position_at(f.stamp, y);
            // A frame not newer than the held one is ignored when the guard predicts (with the
            // defaults every frame is taken, as the paper's loop takes it).
            let newer =
                !self.options.needs_history() || self.held.map_or(true, |h| f.stamp > h.stamp);
            let gated = !self.engaged && self.options.gate.is_finite();
            let predicted = || self.held.map(|h| h.y_c + k_hat * (y_at - h.y_at_stamp));
            let outlier =
                gated && predicted().is_some_and(|p| (f.y_c - p).norm() > self.options.gate);
            if outlier {
                self.outliers += 1;
                event = FrameEvent::Outlier;
            } else if newer {
                self.held = Some(Held {
                    y_c: f.y_c,
                    stamp: f.stamp,
                    y_at_stamp: y_at,
                });
                if self.engaged {
                    self.engaged = false;
                    return FrameEvent::Resumed;
                }
                return FrameEvent::Taken;
            }
        }
        if !self.engaged && self.frame_age(t) > self.options.max_frame_age {
            self.engaged = true;
            return FrameEvent::Engaged;
        }
        event
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn frame(y: f64, stamp: f64) -> Frame {
        Frame {
            y_c: Vector2::new(y, 0.0),
            stamp,
        }
    }

    #[test]
    fn the_position_at_a_stamp_interpolates_between_readings() {
        let mut g = FrameGuard::new(FrameOptions {
            latency_compensation: true,
            ..FrameOptions::default()
        });
        g.reset(0.0, &Vector2::zeros(), &frame(0.0, 0.0));
        for k in 1..=10 {
            let t = k as f64 * 0.01;
            g.push(t, &Vector2::new(2.0 * t, -t));
        }
        assert_relative_eq!(
            g.position_at(0.035, &Vector2::zeros()),
            Vector2::new(0.07, -0.035),
            epsilon = 1e-12
        );
        // After the newest reading: the newest; before the oldest: the oldest.
        assert_eq!(
            g.position_at(1.0, &Vector2::zeros()),
            Vector2::new(0.2, -0.1)
        );
        assert_eq!(g.position_at(-1.0, &Vector2::zeros()), Vector2::zeros());
    }

    #[test]
    fn a_frame_beyond_the_gate_is_dropped_and_counted_and_the_age_engages_the_watchdog() {
        let mut g = FrameGuard::new(FrameOptions {
            gate: 0.1,
            max_frame_age: 0.05,
            ..FrameOptions::default()
        });
        let k = Matrix2::identity();
        let y = Vector2::zeros();
        g.reset(0.0, &y, &frame(0.0, 0.0));
        assert_eq!(
            g.observe(0.01, &y, Some(frame(0.05, 0.01)), &k),
            FrameEvent::Taken
        );
        assert_eq!(
            g.observe(0.02, &y, Some(frame(0.5, 0.02)), &k),
            FrameEvent::Outlier
        );
        assert_eq!(g.outliers, 1);
        assert_eq!(g.image_point(&y, &k), Some(Vector2::new(0.05, 0.0)));
        assert_eq!(g.observe(0.05, &y, None, &k), FrameEvent::Nothing);
        // 0.06 - 0.01 = 0.05 is not beyond the age; 0.07 is.
        assert_eq!(g.observe(0.06, &y, None, &k), FrameEvent::Nothing);
        assert_eq!(g.observe(0.07, &y, None, &k), FrameEvent::Engaged);
        assert!(g.engaged);
        // Engaged, any frame resumes (no gate against a stale prediction).
        assert_eq!(
            g.observe(0.5, &y, Some(frame(0.9, 0.5)), &k),
            FrameEvent::Resumed
        );
        assert!(!g.engaged);
    }
}
