//! What a controller sees of the robot and the camera, and what it sends back.
//!
//! These are the only inputs of the controller objects ([`super::CascadeController`],
//! [`super::KinematicController`]): joint encoders, the image point when a frame arrives, and
//! time. Nothing here can carry the true camera, the true K_p or the plant.

use nalgebra::Vector2;

/// One camera frame: the image point y_c of (1) and when the image was captured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// y_c, the measured image position of the end effector.
    pub y_c: Vector2<f64>,
    /// Capture time (s, the controller's clock). May be earlier than the [`Measurement`]'s
    /// `t` by the camera's latency.
    pub stamp: f64,
}

/// One reading of the sensors at time `t`: everything a real robot gives the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time (s).
    pub t: f64,
    /// Angles of the two active joints, in the task's order (root first).
    pub q: Vector2<f64>,
    /// Velocities of the two active joints.
    pub qd: Vector2<f64>,
    /// A new camera frame, if one arrived since the previous reading.
    pub frame: Option<Frame>,
    /// dy_c/dt read directly. No real camera gives it: only a simulator's perfect
    /// image-velocity sensor fills it, and only [`super::ImageVelocity::Sensor`] reads it.
    pub image_velocity: Option<Vector2<f64>>,
}

impl Measurement {
    /// Joint readings only (no frame arrived).
    pub fn joints(t: f64, q: Vector2<f64>, qd: Vector2<f64>) -> Self {
        Self {
            t,
            q,
            qd,
            frame: None,
            image_velocity: None,
        }
    }

    /// The same reading with a frame captured at `stamp`.
    pub fn with_frame(mut self, y_c: Vector2<f64>, stamp: f64) -> Self {
        self.frame = Some(Frame { y_c, stamp });
        self
    }

    /// The same reading with a perfect image-velocity sensor's value (simulation only).
    pub fn with_image_velocity(mut self, y_c_dot: Vector2<f64>) -> Self {
        self.image_velocity = Some(y_c_dot);
        self
    }
}

/// What a controller sends to the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Joint torques of the two active joints (the cascade of Section IV).
    Torque(Vector2<f64>),
    /// Joint velocity set-points for a velocity-controlled robot (Section II-A, VI).
    JointVelocity(Vector2<f64>),
}

impl Command {
    /// The two numbers, whatever their kind.
    pub fn value(&self) -> Vector2<f64> {
        match self {
            Command::Torque(v) | Command::JointVelocity(v) => *v,
        }
    }
}

/// `v` with each entry clipped at +-`limit` (an infinite limit clips nothing), and whether any
/// entry was.
pub fn clip(v: &Vector2<f64>, limit: &Vector2<f64>) -> (Vector2<f64>, bool) {
    let mut out = *v;
    let mut clipped = false;
    for i in 0..2 {
        let l = limit[i];
        if out[i].abs() > l {
            out[i] = out[i].clamp(-l, l);
            clipped = true;
        }
    }
    (out, clipped)
}
