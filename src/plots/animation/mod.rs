//! An animated GIF of a run: on the left the arm in its task plane (every link of the URDF
//! posed by forward kinematics, locked joints at their angles, the active joints, two or more,
//! from the run's `q1` ... `qk`; joints coloured when the command saturated or a joint left its
//! limits) with the path of the end effector so far; on the right the camera image with the desired curve, the
//! measured point and its recent trail; the time, the playback speed and |e_c| in the header.
//!
//! Frames are drawn on the figures' bitmap with their panels, font and colours, mapped to one
//! fixed palette and written as the rectangle that changed since the frame before. Playback: a constant `speed` (simulated seconds per second), or by default
//! the first [`REALTIME_SPAN`] s at 1x and the rest at the smallest of 2x, 5x, 10x, 20x, ...
//! that plays it within [`REALTIME_SPAN`] s. The last frame is held [`HOLD_CS`] hundredths of
//! a second and shows [`AnimationOptions::end_note`] (how a run that stopped early ended).
//!
//! The columns read are the caller's ([`AnimationColumns`]).

mod arm;
mod encode;
mod scene;

use std::io::Write;

pub use arm::{Bone, JointRole, Skeleton};

use crate::records::Records;
use crate::task::PlanarArm;

/// Simulated seconds played at 1x at the start, and the longest the rest lasts by default.
pub const REALTIME_SPAN: f64 = 20.0;
/// How long the last frame is held, in hundredths of a second.
pub const HOLD_CS: u16 = 300;
/// The colour of the end link's marker (nothing else is drawn in it).
pub const END_MARKER: [u8; 3] = [200, 0, 170];
/// The most frames an animation may have.
pub const MAX_FRAMES: usize = 20_000;

/// How an animation looks and plays.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimationOptions {
    /// Frame width in pixels (default 960).
    pub width: u32,
    /// Frame height in pixels (default 480).
    pub height: u32,
    /// Frames per second (default 20; GIF delays are whole hundredths of a second, so the
    /// played rate is 100 / round(100 / fps)).
    pub fps: f64,
    /// Simulated seconds per second of playback; `None`: 1x for the first
    /// [`REALTIME_SPAN`] s, then faster (see the module's documentation).
    pub speed: Option<f64>,
    /// Start of the simulated time window (s); `None`: the first row.
    pub from: Option<f64>,
    /// End of the simulated time window (s); `None`: the last row.
    pub to: Option<f64>,
    /// The header's title.
    pub title: String,
    /// Unit of image coordinates: "image units" or "px".
    pub image_unit: String,
    /// Shown in red on the last frame (e.g. "the run stopped singular at t = 3.4 s").
    pub end_note: Option<String>,
}

impl Default for AnimationOptions {
    fn default() -> Self {
        Self {
            width: 960,
            height: 480,
            fps: 20.0,
            speed: None,
            from: None,
            to: None,
            title: String::new(),
            image_unit: "image units".into(),
            end_note: None,
        }
    }
}

impl AnimationOptions {
    /// Checks sizes, rates and the window; the message names the option.
    pub fn validate(&self) -> Result<(), AnimationError> {
        let bad = |m: String| Err(AnimationError::Options(m));
        // Below 640 x 320 the axes' labels and legends no longer fit their panels.
        if !(640..=4096).contains(&self.width) || !(320..=4096).contains(&self.height) {
            return bad(format!(
                "--size {}x{}: width must be 640..=4096 and height 320..=4096 px",
                self.width, self.height
            ));
        }
        if !(self.fps.is_finite() && self.fps >= 1.0 && self.fps <= 50.0) {
            return bad(format!("--fps {}: must be between 1 and 50", self.fps));
        }
        if let Some(s) = self.speed {
            if !(s.is_finite() && s > 0.0) {
                return bad(format!("--speed {s}: must be a finite number > 0"));
            }
        }
        for (name, v) in [("--from", self.from), ("--to", self.to)] {
            if v.is_some_and(|v| !v.is_finite()) {
                return bad(format!("{name}: must be a finite time"));
            }
        }
        if let (Some(a), Some(b)) = (self.from, self.to) {
            if b <= a {
                return bad(format!("--from {a} --to {b}: the window is empty"));
            }
        }
        Ok(())
    }

    /// The GIF delay of a frame, hundredths of a second.
    fn delay_cs(&self) -> u16 {
        (100.0 / self.fps).round().clamp(2.0, 100.0) as u16
    }
}

/// Why an animation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AnimationError {
    /// An option out of range (the message names it).
    #[error("{0}")]
    Options(String),
    /// The run's records cannot be animated (a missing column, no rows in the window).
    #[error("{0}")]
    Data(String),
    /// Drawing or encoding failed.
    #[error("{0}")]
    Draw(String),
}

/// The data-to-pixel mapping of a panel of the animation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneView {
    /// Data range of the horizontal axis.
    pub x: (f64, f64),
    /// Data range of the vertical axis.
    pub y: (f64, f64),
    /// The pixel columns the ends of `x` fall on.
    pub px: (f64, f64),
    /// The pixel rows the ends of `y` fall on (the first below the second).
    pub py: (f64, f64),
}

impl PlaneView {
    /// The pixel (column, row; fractional) of a point in data coordinates.
    pub fn pixel(&self, p: [f64; 2]) -> (f64, f64) {
        let f =
            |v: f64, (a, b): (f64, f64), (pa, pb): (f64, f64)| pa + (v - a) / (b - a) * (pb - pa);
        (f(p[0], self.x, self.px), f(p[1], self.y, self.py))
    }
}

/// What an animation was made of.
#[derive(Debug, Clone)]
pub struct AnimationReport {
    /// Number of frames.
    pub frames: usize,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Simulated time of each frame.
    pub times: Vec<f64>,
    /// The row of the records each frame shows (the last at or before its time).
    pub rows: Vec<usize>,
    /// The GIF delay of each frame (hundredths of a second; the last is the hold).
    pub delays: Vec<u16>,
    /// The arm's panel (task-plane coordinates, m).
    pub arm_view: PlaneView,
    /// The camera's panel (image units or pixels).
    pub camera_view: PlaneView,
}

/// The columns an animation reads, by their role (the caller's table names them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimationColumns<'a> {
    /// Time (s), strictly increasing.
    pub t: &'a str,
    /// The active joints' angles (rad), one column per joint, root first.
    pub q: &'a [&'a str],
    /// The image point y_c.
    pub image: [&'a str; 2],
    /// The desired image point y*_c.
    pub desired: [&'a str; 2],
    /// The image error (optional: image - desired without it).
    pub error: [&'a str; 2],
    /// Whether the command saturated, 0/1 (optional).
    pub saturated: &'a str,
}

impl AnimationColumns<'_> {
    /// Every column read, the [`AnimationColumns::required`] ones first.
    pub fn names(&self) -> Vec<&str> {
        let mut names = vec![self.t];
        names.extend_from_slice(self.q);
        names.extend(self.image.iter().chain(&self.desired).chain(&self.error));
        names.push(self.saturated);
        names
    }

    /// How many of [`AnimationColumns::names`] are required: t, the angles, the image point
    /// and the desired one.
    pub fn required(&self) -> usize {
        5 + self.q.len()
    }
}

/// What is animated: the planar task of the plant (its model posed at the run's `q`), the
/// URDF's link tree over it and the run's records.
pub struct AnimationInput<'a> {
    /// The plant's planar task (two joints or k): its model is posed, its plane projects.
    pub task: &'a dyn PlanarArm,
    /// The URDF's link tree over the task model's frames.
    pub skeleton: &'a Skeleton,
    /// The run's rows.
    pub records: &'a Records,
    /// Which of its columns are read.
    pub columns: &'a AnimationColumns<'a>,
}

/// Checks that `records` can be animated with `opts` (the options, the `columns`, the window)
/// without drawing anything: the errors [`write_animation`] would stop on before its first
/// frame, except the drawing's.
pub fn check(
    records: &Records,
    columns: &AnimationColumns,
    opts: &AnimationOptions,
) -> Result<usize, AnimationError> {
    opts.validate()?;
    let series = scene::Series::of(records, columns)?;
    Ok(schedule(&series.t, opts)?.len())
}

/// Draws the animation and writes it to `out` as a GIF; `progress` is told the fraction of
/// frames done after each frame.
pub fn write_animation(
    out: impl Write,
    input: &AnimationInput<'_>,
    opts: &AnimationOptions,
    progress: Option<&dyn Fn(f64)>,
) -> Result<AnimationReport, AnimationError> {
    opts.validate()?;
    if !super::style::ensure_font() {
        return Err(AnimationError::Draw(
            "the embedded font could not be loaded".into(),
        ));
    }
    let series = scene::Series::of(input.records, input.columns)?;
    let frames = schedule(&series.t, opts)?;
    let mut scene = scene::Scene::new(input, &series, &frames, opts)?;
    let palette = encode::Palette::new(scene::COLOURS);
    let size = (opts.width as u16, opts.height as u16);
    let mut writer = encode::DeltaWriter::new(out, &palette, size).map_err(AnimationError::Draw)?;
    let mut indices = Vec::new();
    let mut delays = Vec::with_capacity(frames.len());
    for (k, f) in frames.iter().enumerate() {
        let last = k + 1 == frames.len();
        let rgb = scene.frame(k, f, last).map_err(AnimationError::Draw)?;
        palette.quantise(rgb, &mut indices);
        let delay = if last { HOLD_CS } else { opts.delay_cs() };
        writer.push(&indices, delay).map_err(AnimationError::Draw)?;
        delays.push(delay);
        if let Some(p) = progress {
            p((k + 1) as f64 / frames.len() as f64);
        }
    }
    writer.finish().map_err(AnimationError::Draw)?;
    Ok(AnimationReport {
        frames: frames.len(),
        width: opts.width,
        height: opts.height,
        times: frames.iter().map(|f| f.t).collect(),
        rows: frames.iter().map(|f| f.row).collect(),
        delays,
        arm_view: scene.arm_view(),
        camera_view: scene.camera_view(),
    })
}

/// One frame: its simulated time, the row it shows and the playback speed there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FrameAt {
    pub(crate) t: f64,
    pub(crate) row: usize,
    pub(crate) speed: f64,
}

/// The frames of a run whose row times are `t` (increasing).
fn schedule(t: &[f64], opts: &AnimationOptions) -> Result<Vec<FrameAt>, AnimationError> {
    let data = |m: String| AnimationError::Data(m);
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return Err(data("the run has no rows".into()));
    };
    if !(first.is_finite() && last.is_finite()) {
        return Err(data("the column t is not finite".into()));
    }
    let t0 = opts.from.map_or(first, |v| v.max(first));
    let t1 = opts.to.map_or(last, |v| v.min(last));
    if t0 > t1 {
        return Err(data(format!(
            "the window --from {} --to {} holds no rows: the run's rows span t = {first} s .. \
             {last} s",
            opts.from.map_or("(start)".into(), |v| v.to_string()),
            opts.to.map_or("(end)".into(), |v| v.to_string()),
        )));
    }
    let dt = opts.delay_cs() as f64 / 100.0;
    // Segments of constant speed: (start, speed).
    let segments = match opts.speed {
        Some(s) => vec![(t0, s)],
        None => vec![
            (t0, 1.0),
            (t0 + REALTIME_SPAN, fast_speed(t1 - t0 - REALTIME_SPAN)),
        ],
    };
    let row = |tau: f64| t.partition_point(|&x| x <= tau + 1e-9).saturating_sub(1);
    let mut frames = Vec::new();
    for (i, &(a, speed)) in segments.iter().enumerate() {
        let b = segments.get(i + 1).map_or(t1, |s| s.0.min(t1));
        let mut k = 0usize;
        loop {
            let tau = a + k as f64 * speed * dt;
            if tau >= b - 1e-9 {
                break;
            }
            if frames.len() >= MAX_FRAMES {
                return Err(AnimationError::Options(format!(
                    "more than {MAX_FRAMES} frames: raise --speed or shorten the window \
                     (--from, --to)"
                )));
            }
            frames.push(FrameAt {
                t: tau,
                row: row(tau),
                speed,
            });
            k += 1;
        }
    }
    let speed = frames.last().map_or(segments[0].1, |f: &FrameAt| f.speed);
    frames.push(FrameAt {
        t: t1,
        row: row(t1),
        speed,
    });
    Ok(frames)
}

/// The playback speed after the first [`REALTIME_SPAN`] s: the smallest of 1, 2, 5, 10, 20,
/// ... that plays `remaining` simulated seconds within [`REALTIME_SPAN`] s.
fn fast_speed(remaining: f64) -> f64 {
    let mut s = 1.0;
    let steps = [2.0, 2.5, 2.0];
    let mut k = 0;
    while remaining / s > REALTIME_SPAN && s < 1e9 {
        s *= steps[k % 3];
        k += 1;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(dt: f64, n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn section_v_plays_twenty_seconds_at_1x_then_10x() {
        let t = grid(0.01, 20_001);
        let f = schedule(&t, &AnimationOptions::default()).unwrap();
        assert_eq!(f.len(), 400 + 360 + 1);
        assert!(f[..400].iter().all(|f| f.speed == 1.0));
        assert!(f[400..].iter().all(|f| f.speed == 10.0));
        assert_eq!(f[1].row, 5);
        assert_eq!(f.last().unwrap().row, 20_000);
        assert!(f.windows(2).all(|w| w[1].t > w[0].t));
    }

    #[test]
    fn windows_speeds_and_short_runs() {
        let t = grid(0.01, 1001);
        let opts = AnimationOptions {
            speed: Some(2.0),
            from: Some(1.0),
            to: Some(3.0),
            ..Default::default()
        };
        let f = schedule(&t, &opts).unwrap();
        assert_eq!(f.len(), 21);
        assert_eq!((f[0].row, f[20].row), (100, 300));
        let one = schedule(&[0.0], &AnimationOptions::default()).unwrap();
        assert_eq!(one.len(), 1);
        let late = AnimationOptions {
            from: Some(50.0),
            ..Default::default()
        };
        assert!(matches!(schedule(&t, &late), Err(AnimationError::Data(_))));
        assert!(schedule(&[], &AnimationOptions::default()).is_err());
        assert_eq!(fast_speed(-1.0), 1.0);
        assert_eq!(fast_speed(180.0), 10.0);
        assert_eq!(fast_speed(401.0), 50.0);
    }

    #[test]
    fn options_are_checked() {
        let ok = AnimationOptions::default();
        assert!(ok.validate().is_ok());
        for bad in [
            AnimationOptions {
                width: 10,
                ..ok.clone()
            },
            AnimationOptions {
                fps: 0.0,
                ..ok.clone()
            },
            AnimationOptions {
                fps: f64::NAN,
                ..ok.clone()
            },
            AnimationOptions {
                speed: Some(-1.0),
                ..ok.clone()
            },
            AnimationOptions {
                from: Some(5.0),
                to: Some(1.0),
                ..ok.clone()
            },
        ] {
            assert!(
                matches!(bad.validate(), Err(AnimationError::Options(_))),
                "{bad:?}"
            );
        }
        assert_eq!(AnimationOptions { fps: 30.0, ..ok }.delay_cs(), 3);
    }
}
