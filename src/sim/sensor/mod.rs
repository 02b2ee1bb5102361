//! The sensor: what of the plant's truth reaches the controller, and when.
//!
//! [`CameraSensor`] is the true camera (1) on the plant's end effector followed by a chain of
//! [`SensorStage`]s. Its frame clock decides when frames are captured (at every reading, the
//! continuous-time idealisation, or at a frame rate); each captured frame ([`Capture`]) goes
//! through the stages in order (noise, quantisation, outliers, drop-outs, failed centroids, the
//! image bounds, latency), any of which may change it or lose it; the frames that survive wait
//! until their delivery time and the newest delivered one reaches the controller in a
//! [`Measurement`], with its capture stamp. Stages may also stand between the joints and the
//! camera (backlash: the camera sees the link side). The stages draw from one generator, seeded
//! by the scenario, so runs are reproducible.
//!
//! A new camera effect is one type implementing [`SensorStage`] (in [`stages`]) and its place
//! in the chain ([`CameraSensor::with_stage`]; `sim::build` appends the scenario's).

use std::collections::VecDeque;

use nalgebra::Vector2;
use rand::rngs::SmallRng;
use rand::SeedableRng;

use super::loop_error::LoopError;
use super::plant::Plant;
use crate::control::{Frame, Measurement};
use crate::vision::Camera;

pub mod stages;

/// One captured frame on its way to the controller.
#[derive(Clone, Copy, Debug)]
pub struct Capture {
    /// When the image was taken (the driver's instant).
    pub instant: f64,
    /// The capture stamp the controller is given.
    pub stamp: f64,
    /// The image point (px), as the stages have made it.
    pub y_c: Vector2<f64>,
    /// The frame clock's indices `[first, next)` this capture stands for (several when frames
    /// are due faster than the driver stops).
    pub frames: (usize, usize),
    /// The frame clock's period (s; infinite without a frame rate).
    pub period: f64,
    /// When it reaches the controller (s).
    pub available_at: f64,
    /// Whether a stage replaced the point by a wrong detection.
    pub outlier: bool,
}

impl Capture {
    /// A capture at `instant` stamped `stamp`, delivered at once unless a stage delays it.
    pub fn at(
        instant: f64,
        stamp: f64,
        y_c: Vector2<f64>,
        frames: (usize, usize),
        period: f64,
    ) -> Self {
        Self {
            instant,
            stamp,
            y_c,
            frames,
            period,
            available_at: stamp,
            outlier: false,
        }
    }
}

/// One camera effect in the sensor's chain.
pub trait SensorStage: Send {
    /// A captured frame on its way: change it (its point, its delivery time) and return `true`,
    /// or lose it (`false`). Draw from `rng` only when the effect is on.
    fn frame(&mut self, c: &mut Capture, rng: &mut SmallRng) -> bool;

    /// The plant's joint angles after a plant step (for stages with a state of their own, such
    /// as backlash); by default nothing.
    fn observe(&mut self, _q: &Vector2<f64>) {}

    /// The joint angles the camera sees when the plant's are `q` (by default `q`).
    fn seen_joints(&self, q: &Vector2<f64>) -> Vector2<f64> {
        *q
    }

    /// Whether the stage needs the true image point at every driver stop
    /// ([`SensorStage::image`]: an exposure integrates the motion); by default not.
    fn wants_images(&self) -> bool {
        false
    }

    /// The true image point at driver stop `t`, at every stop when
    /// [`SensorStage::wants_images`] (before the frames due then are captured).
    fn image(&mut self, _t: f64, _y_c: &Vector2<f64>) {}
}

/// When frames are captured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrameClock {
    /// A frame at every reading, stamped then (the continuous-time idealisation).
    EveryReading,
    /// A frame every `period` s from t = 0. With `collapse`, the frames due at one driver stop
    /// make one capture at that instant, stamped then (the sampled mode's camera); without, each
    /// due frame is one capture stamped at its own time (the Section VI camera).
    Period { period: f64, collapse: bool },
}

/// The library's sensor: the true camera (1) on the plant's end effector and a chain of stages.
pub struct CameraSensor {
    pub camera: Camera,
    /// Also a perfect image-velocity sensor K_p dy/dt (the continuous-time idealisation).
    pub velocity: bool,
    pub clock: FrameClock,
    stages: Vec<Box<dyn SensorStage>>,
    rng: SmallRng,
    queue: VecDeque<Capture>,
    next_frame: usize,
    /// The newest frame delivered, and whether the controller has had it.
    held: Option<Frame>,
    fresh: bool,
    /// Frames lost on the way (by any stage), and outliers delivered.
    pub lost: usize,
    pub outliers: usize,
    /// Whether a stage wants the true image at every stop ([`SensorStage::wants_images`]).
    images: bool,
}

impl CameraSensor {
    /// A perfect camera: a frame of the true image at every reading.
    pub fn new(camera: Camera, velocity: bool) -> Self {
        Self {
            camera,
            velocity,
            clock: FrameClock::EveryReading,
            stages: Vec::new(),
            rng: SmallRng::seed_from_u64(0),
            queue: VecDeque::with_capacity(64),
            next_frame: 0,
            held: None,
            fresh: false,
            lost: 0,
            outliers: 0,
            images: false,
        }
    }

    /// The same sensor with its frames captured by `clock` and its stages drawing from a
    /// generator seeded with `seed`.
    pub fn with_clock(mut self, clock: FrameClock, seed: u64) -> Self {
        self.clock = clock;
        self.rng = SmallRng::seed_from_u64(seed);
        self
    }

    /// The same sensor with `stage` appended to its chain.
    pub fn with_stage(mut self, stage: impl SensorStage + 'static) -> Self {
        self.images |= stage.wants_images();
        self.stages.push(Box::new(stage));
        self
    }

    /// [`CameraSensor::with_stage`] when `on`.
    pub fn with_stage_if(self, on: bool, stage: impl SensorStage + 'static) -> Self {
        if on {
            self.with_stage(stage)
        } else {
            self
        }
    }

    /// Whether frames are the live truth at every reading (no frame clock, no stage).
    pub fn is_live(&self) -> bool {
        self.clock == FrameClock::EveryReading && self.stages.is_empty()
    }

    /// The joint angles the camera sees when the plant's are `q` (the stages' backlash).
    pub fn seen_joints(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.stages.iter().fold(*q, |q, s| s.seen_joints(&q))
    }

    /// The plant's joint angles after one of its steps, for the stages that follow them.
    pub fn observe(&mut self, q: &Vector2<f64>) {
        for s in &mut self.stages {
            s.observe(q);
        }
    }

    /// The true image point of the plant at joints `q` (through what the camera sees of them).
    pub fn true_image(
        &self,
        plant: &mut dyn Plant,
        q: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        let y = plant.end_effector_position(&self.seen_joints(q))?;
        Ok((y, self.camera.project(&y)))
    }

    /// The live reading at (t, q, qd): encoders, a frame of the true image captured now, and the
    /// perfect image-velocity sensor if on.
    pub fn live(
        &self,
        plant: &mut dyn Plant,
        t: f64,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<Measurement, LoopError> {
        let (y, yd) = plant.end_effector(&self.seen_joints(q), qd)?;
        let cam = &self.camera;
        let mut m = Measurement::joints(t, *q, *qd).with_frame(cam.project(&y), t);
        if self.velocity {
            m = m.with_image_velocity(cam.project_velocity(&yd));
        }
        Ok(m)
    }

    /// The frame period (infinite without a frame clock).
    fn period(&self) -> f64 {
        match self.clock {
            FrameClock::EveryReading => f64::INFINITY,
            FrameClock::Period { period, .. } => period,
        }
    }

    /// Captures the frames due up to `t` (the true image point then given by `image`, called
    /// only when a frame is due) and sends them down the chain; returns how many of them were
    /// lost. Without a frame clock, one capture now.
    pub fn capture(
        &mut self,
        t: f64,
        image: impl FnOnce() -> Result<Vector2<f64>, LoopError>,
    ) -> Result<usize, LoopError> {
        let (period, collapse) = match self.clock {
            FrameClock::EveryReading => (f64::INFINITY, true),
            FrameClock::Period { period, collapse } => (period, collapse),
        };
        // Due within 1e-9 of a period (a tick count times its period may fall an ulp short of
        // a frame count times its own), or of 1e-12 s for the Section VI camera.
        let eps = if collapse { 1e-9 * period } else { 1e-12 };
        let due = |n: usize| n as f64 * period <= t + eps;
        // The stages that integrate the motion see the true image at every stop.
        let mut image = Some(image);
        let mut seen = None;
        if self.images {
            if let Some(f) = image.take() {
                let y = f()?;
                self.stages.iter_mut().for_each(|s| s.image(t, &y));
                seen = Some(y);
            }
        }
        if period.is_finite() && !due(self.next_frame) {
            return Ok(0);
        }
        let y_c = match (seen, image.take()) {
            (Some(y), _) => y,
            (None, Some(f)) => f()?,
            (None, None) => return Ok(0),
        };
        let mut lost = 0;
        if collapse {
            let first = self.next_frame;
            while due(self.next_frame) {
                self.next_frame += 1;
            }
            let c = Capture::at(t, t, y_c, (first, self.next_frame.max(first + 1)), period);
            lost += !self.send(c) as usize;
        } else {
            while due(self.next_frame) {
                let n = self.next_frame;
                self.next_frame += 1;
                let tc = n as f64 * period;
                lost += !self.send(Capture::at(t, tc, y_c, (n, n + 1), period)) as usize;
            }
        }
        self.lost += lost;
        Ok(lost)
    }

    /// One capture through the chain, queued if it survives.
    fn send(&mut self, mut c: Capture) -> bool {
        for s in &mut self.stages {
            if !s.frame(&mut c, &mut self.rng) {
                return false;
            }
        }
        self.outliers += c.outlier as usize;
        // Kept in delivery order (a jitter may deliver a later capture first); without jitter
        // the capture goes last, the common case, and needs no search.
        match self.queue.back() {
            Some(last) if last.available_at > c.available_at => {
                let at = self
                    .queue
                    .partition_point(|q| q.available_at <= c.available_at);
                self.queue.insert(at, c);
            }
            _ => self.queue.push_back(c),
        }
        true
    }

    /// Delivers the frames available by `t`: the newest (by stamp) is the one the controller
    /// gets next; older ones delivered after it are discarded.
    pub fn deliver(&mut self, t: f64) {
        while let Some(c) = self.queue.front() {
            if c.available_at > t + 1e-12 {
                break;
            }
            let c = self.queue.pop_front().expect("front");
            if self.held.map_or(true, |h| c.stamp > h.stamp) {
                self.held = Some(Frame {
                    y_c: c.y_c,
                    stamp: c.stamp,
                });
                self.fresh = true;
            }
        }
    }

    /// The frame delivered since the last call, if any (then the controller has it).
    pub fn take_frame(&mut self) -> Option<Frame> {
        std::mem::take(&mut self.fresh)
            .then_some(self.held)
            .flatten()
    }

    /// The newest frame delivered (what the controller holds).
    pub fn held(&self) -> Option<Frame> {
        self.held
    }

    /// The next time after `t` at which a frame is captured or delivered (where a continuous
    /// integration must stop: the controller's input jumps there); `None` without a frame clock.
    pub fn next_event(&self, t: f64) -> Option<f64> {
        let period = self.period();
        if !period.is_finite() {
            return None;
        }
        let capture = (self.next_frame as f64 * period).max(t);
        let delivery = self.queue.front().map_or(f64::INFINITY, |c| c.available_at);
        Some(capture.min(delivery))
    }
}
