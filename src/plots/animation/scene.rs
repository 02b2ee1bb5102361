//! The drawing of an animation: a background (header space, both panels' axes, the desired
//! curve, legends) drawn once; the end effector's path drawn onto it as the run goes; and per
//! frame the arm, the camera's points and trail, and the header's text over a copy of it.

use nalgebra::Vector2;
use plotters::coord::CoordTranslate;
use plotters::prelude::*;

use super::arm::{JointRole, Poser};
use super::{
    AnimationColumns, AnimationError, AnimationInput, AnimationOptions, FrameAt, PlaneView,
};
use crate::plots::panel::{self, Curve, Panel, PixelMap};
use crate::plots::style::{colour, Dash, PALETTE};
use crate::plots::text::{Align, Label};
use crate::records::Records;

/// Height of the header strip (time, title, |e_c|).
const HEADER: u32 = 36;
/// The measured point's trail covers the rows of this many frames.
const TRAIL_FRAMES: usize = 30;
/// Links.
const LINK: RGBColor = RGBColor(110, 110, 110);
/// The end link's marker (a colour nothing else uses).
const END_MARKER: RGBColor = RGBColor(
    super::END_MARKER[0],
    super::END_MARKER[1],
    super::END_MARKER[2],
);
/// A joint whose command saturated in the row shown.
const SATURATED: RGBColor = PALETTE[4];
/// A joint outside its URDF position limits.
const OUTSIDE: RGBColor = PALETTE[1];
/// Locked joints.
const LOCKED: RGBColor = RGBColor(150, 150, 150);

/// Every colour drawn (the palette is made of these, blended with white).
pub(crate) const COLOURS: &[RGBColor] = &[
    BLACK,
    PALETTE[0],
    PALETTE[1],
    PALETTE[2],
    PALETTE[3],
    PALETTE[4],
    PALETTE[5],
    LINK,
    END_MARKER,
    LOCKED,
    RGBColor(200, 200, 200),
    RGBColor(238, 238, 238),
];

/// The columns an animation reads.
pub(crate) struct Series {
    pub(crate) t: Vec<f64>,
    /// One column per active joint.
    q: Vec<Vec<f64>>,
    yc: [Vec<f64>; 2],
    ycd: [Vec<f64>; 2],
    ec: Vec<f64>,
    saturated: Vec<bool>,
}

impl Series {
    pub(crate) fn of(r: &Records, c: &AnimationColumns) -> Result<Series, AnimationError> {
        let missing: Vec<&str> = c.names()[..c.required()]
            .iter()
            .copied()
            .filter(|n| !r.has(n))
            .collect();
        if !missing.is_empty() {
            return Err(AnimationError::Data(format!(
                "the trajectory has no column {}",
                missing.join(", ")
            )));
        }
        let col = |n: &str| r.column(n).unwrap_or_default();
        let (yc, ycd) = (c.image.map(col), c.desired.map(col));
        let ec = match (r.column(c.error[0]), r.column(c.error[1])) {
            (Some(a), Some(b)) => a.iter().zip(&b).map(|(x, y)| x.hypot(*y)).collect(),
            _ => (0..r.len())
                .map(|k| (yc[0][k] - ycd[0][k]).hypot(yc[1][k] - ycd[1][k]))
                .collect(),
        };
        let saturated = r
            .column(c.saturated)
            .map(|c| c.iter().map(|v| *v >= 0.5).collect())
            .unwrap_or_else(|| vec![false; r.len()]);
        let t = col(c.t);
        if t.windows(2)
            .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(AnimationError::Data(
                "the column t is not strictly increasing".into(),
            ));
        }
        Ok(Series {
            t,
            q: c.q.iter().map(|n| col(n)).collect(),
            yc,
            ycd,
            ec,
            saturated,
        })
    }

    fn q(&self, row: usize) -> Vec<f64> {
        self.q.iter().map(|c| c[row]).collect()
    }
}

/// The animation's drawing state.
pub(crate) struct Scene<'a> {
    input: &'a AnimationInput<'a>,
    series: &'a Series,
    frames: &'a [FrameAt],
    opts: &'a AnimationOptions,
    poser: Poser<'a>,
    /// The background with the end effector's path drawn up to `traced`.
    canvas: Vec<u8>,
    frame: Vec<u8>,
    arm: PixelMap,
    cam: PixelMap,
    /// The end effector in the task plane at every row from the first frame's.
    ee: Vec<Option<Vector2<f64>>>,
    traced: usize,
}

impl<'a> Scene<'a> {
    pub(crate) fn new(
        input: &'a AnimationInput<'a>,
        series: &'a Series,
        frames: &'a [FrameAt],
        opts: &'a AnimationOptions,
    ) -> Result<Scene<'a>, AnimationError> {
        let mut poser = Poser::new(input.task);
        let (first, last) = (frames[0].row, frames[frames.len() - 1].row);
        let end = input.skeleton.end;
        let ee: Vec<Option<Vector2<f64>>> = (first..=last)
            .map(|r| poser.pose(&series.q(r)).map(|p| p[end]))
            .collect();
        let mut reach: Vec<(f64, f64)> = ee.iter().flatten().map(|p| (p.x, p.y)).collect();
        for f in frames {
            if let Some(pose) = poser.pose(&series.q(f.row)) {
                reach.extend(pose.iter().map(|p| (p.x, p.y)));
            }
        }
        let (w, h) = (opts.width, opts.height);
        let mut canvas = vec![255u8; (w * h * 3) as usize];
        let (arm, cam) = background(
            &mut canvas,
            (w, h),
            input,
            series,
            (first, last),
            reach,
            opts,
        )
        .map_err(AnimationError::Draw)?;
        Ok(Scene {
            input,
            series,
            frames,
            opts,
            poser,
            frame: canvas.clone(),
            canvas,
            arm,
            cam,
            ee,
            traced: 0,
        })
    }

    pub(crate) fn arm_view(&self) -> PlaneView {
        view(&self.arm)
    }

    pub(crate) fn camera_view(&self) -> PlaneView {
        view(&self.cam)
    }

    /// Draws frame `k` (the last one with the end note) and returns its RGB pixels.
    pub(crate) fn frame(&mut self, k: usize, f: &FrameAt, last: bool) -> Result<&[u8], String> {
        let size = (self.opts.width, self.opts.height);
        let first = self.frames[0].row;
        let upto = f.row - first;
        if upto > self.traced {
            let pts: Vec<(i32, i32)> = self.ee[self.traced..=upto]
                .iter()
                .flatten()
                .map(|p| self.arm.translate(&(p.x, p.y)))
                .collect();
            let root = BitMapBackend::with_buffer(&mut self.canvas, size).into_drawing_area();
            stroke(&root, pts, colour(0).stroke_width(1))?;
            root.present().map_err(|e| e.to_string())?;
            self.traced = upto;
        }
        self.frame.copy_from_slice(&self.canvas);
        let trail_from = self.frames[k.saturating_sub(TRAIL_FRAMES)].row;
        let pose = self.poser.pose(&self.series.q(f.row));
        let root = BitMapBackend::with_buffer(&mut self.frame, size).into_drawing_area();
        if let Some(pose) = pose {
            let since = k.checked_sub(1).map_or(f.row, |j| self.frames[j].row + 1);
            let events = joint_events(&self.poser, self.series, since.min(f.row)..=f.row);
            draw_arm(&root, &self.arm, self.input, &pose, &events)?;
        }
        draw_camera(&root, &self.cam, self.series, (trail_from, f.row))?;
        draw_header(&root, self.opts, self.series, f, last)?;
        root.present().map_err(|e| e.to_string())?;
        drop(root);
        Ok(&self.frame)
    }
}

/// The mapping of a drawn panel as a [`PlaneView`].
fn view(map: &PixelMap) -> PlaneView {
    let (x, y) = (map.get_x_range(), map.get_y_range());
    let a = map.translate(&(x.start, y.start));
    let b = map.translate(&(x.end, y.end));
    PlaneView {
        x: (x.start, x.end),
        y: (y.start, y.end),
        px: (a.0 as f64, b.0 as f64),
        py: (a.1 as f64, b.1 as f64),
    }
}

/// The panels' axes, captions, legends and the desired curve; returns the arm's and the
/// camera's mappings.
fn background(
    buf: &mut [u8],
    size: (u32, u32),
    input: &AnimationInput<'_>,
    s: &Series,
    (first, last): (usize, usize),
    reach: Vec<(f64, f64)>,
    opts: &AnimationOptions,
) -> Result<(PixelMap, PixelMap), String> {
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (_, body) = root.split_vertically(HEADER);
    let parts = body.split_evenly((1, 2));
    let none = || (Vec::new(), Vec::new());
    let mut arm = Panel::new("y1 (m)", "y2 (m)")
        .caption(format!("{} in the task plane", input.task.arm_name()));
    arm.equal_aspect = true;
    arm.include = padded(reach);
    let window = first..=last;
    let events = [
        ("end-effector path", colour(0), true),
        (
            "saturated command",
            SATURATED,
            s.saturated[window.clone()].contains(&true),
        ),
        (
            "joint outside its limits",
            OUTSIDE,
            outside_limits(input, s, window.clone()),
        ),
    ];
    for (label, c, _) in events.into_iter().filter(|e| e.2) {
        let (x, y) = none();
        arm.curves
            .push(Curve::new(label, x, y).styled(c, Dash::Solid));
    }
    let u = &opts.image_unit;
    let mut cam = Panel::new(format!("y_c1 ({u})"), format!("y_c2 ({u})")).caption("Camera image");
    cam.equal_aspect = true;
    let (d1, d2) = (
        s.ycd[0][window.clone()].to_vec(),
        s.ycd[1][window.clone()].to_vec(),
    );
    cam.curves
        .push(Curve::new("y*_c desired", d1, d2).styled(colour(0), Dash::Dashed));
    let (x, y) = none();
    cam.curves
        .push(Curve::new("y_c measured", x, y).styled(colour(1), Dash::Solid));
    let points = window.flat_map(|k| [(s.yc[0][k], s.yc[1][k]), (s.ycd[0][k], s.ycd[1][k])]);
    cam.include = padded(points.collect());
    let arm_map = panel::draw_mapped(&parts[0], &arm)?;
    let cam_map = panel::draw_mapped(&parts[1], &cam)?;
    root.present().map_err(|e| e.to_string())?;
    Ok((arm_map, cam_map))
}

/// Whether an active joint leaves its limits in some row of `rows`.
fn outside_limits(
    input: &AnimationInput<'_>,
    s: &Series,
    rows: std::ops::RangeInclusive<usize>,
) -> bool {
    let poser = Poser::new(input.task);
    rows.into_iter().any(|k| {
        s.q.iter()
            .enumerate()
            .any(|(i, c)| poser.outside_limits(i, c[k]))
    })
}

/// `points` and the corners of their box widened by 4 % of its size on each side, so that
/// markers at the edge of the data are not cut by the axes.
fn padded(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let finite = points.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
    let (lo, hi) = finite.fold(
        (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            (
                (lo.0.min(p.0), lo.1.min(p.1)),
                (hi.0.max(p.0), hi.1.max(p.1)),
            )
        },
    );
    if lo.0 <= hi.0 {
        let m = 0.04 * (hi.0 - lo.0).max(hi.1 - lo.1);
        points.push((lo.0 - m, lo.1 - m));
        points.push((hi.0 + m, hi.1 + m));
    }
    points
}

type Root<'b> = DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>;

/// A polyline in pixels; a lone point as a dot.
fn stroke(root: &Root<'_>, pts: Vec<(i32, i32)>, style: ShapeStyle) -> Result<(), String> {
    match pts.len() {
        0 => Ok(()),
        1 => root
            .draw(&Circle::new(pts[0], 1, style.filled()))
            .map_err(|e| e.to_string()),
        _ => root
            .draw(&PathElement::new(pts, style))
            .map_err(|e| e.to_string()),
    }
}

/// Per active joint: whether the command saturated, whether the joint was outside its limits,
/// in some row of `rows` (the rows since the previous frame: no event falls between frames).
fn joint_events(
    poser: &Poser<'_>,
    s: &Series,
    rows: std::ops::RangeInclusive<usize>,
) -> Vec<(bool, bool)> {
    let saturated = s.saturated[rows.clone()].contains(&true);
    (0..s.q.len())
        .map(|i| {
            let outside = rows.clone().any(|k| poser.outside_limits(i, s.q[i][k]));
            (saturated, outside)
        })
        .collect()
}

/// Links as segments, joints as circles (coloured by `events`), the base and the end marker.
fn draw_arm(
    root: &Root<'_>,
    map: &PixelMap,
    input: &AnimationInput<'_>,
    pose: &[Vector2<f64>],
    events: &[(bool, bool)],
) -> Result<(), String> {
    let px = |f: usize| map.translate(&(pose[f].x, pose[f].y));
    let err = |e: plotters::drawing::DrawingAreaErrorKind<_>| e.to_string();
    let sk = input.skeleton;
    // The mounting (fixed joints between links fixed to the root, e.g. world -> base) is no
    // link of the arm: the base square marks where the arm starts.
    for b in sk.bones.iter().filter(|b| !b.mount) {
        let (a, c) = (px(b.parent), px(b.child));
        if a != c {
            root.draw(&PathElement::new(vec![a, c], LINK.stroke_width(5)))
                .map_err(err)?;
        }
    }
    for &f in &sk.base {
        let (x, y) = px(f);
        root.draw(&Rectangle::new(
            [(x - 8, y - 8), (x + 8, y + 8)],
            BLACK.filled(),
        ))
        .map_err(err)?;
    }
    for b in &sk.bones {
        let (radius, fill) = match b.role {
            JointRole::Fixed => continue,
            JointRole::Locked => (4, LOCKED),
            JointRole::Active(i) => match events[i] {
                (_, true) => (7, OUTSIDE),
                (true, false) => (7, SATURATED),
                _ => (6, BLACK),
            },
        };
        root.draw(&Circle::new(px(b.child), radius, fill.filled()))
            .map_err(err)?;
    }
    root.draw(&Circle::new(px(sk.end), 6, END_MARKER.filled()))
        .map_err(err)?;
    Ok(())
}

/// The measured point's recent trail, the error from y*_c to y_c, and both points.
fn draw_camera(
    root: &Root<'_>,
    map: &PixelMap,
    s: &Series,
    (from, row): (usize, usize),
) -> Result<(), String> {
    let finite = |k: usize| s.yc[0][k].is_finite() && s.yc[1][k].is_finite();
    let trail: Vec<(i32, i32)> = (from..=row)
        .filter(|&k| finite(k))
        .map(|k| map.translate(&(s.yc[0][k], s.yc[1][k])))
        .collect();
    stroke(root, trail, colour(1).mix(0.6).stroke_width(2))?;
    let d = (s.ycd[0][row], s.ycd[1][row]);
    let err = |e: plotters::drawing::DrawingAreaErrorKind<_>| e.to_string();
    if d.0.is_finite() && d.1.is_finite() {
        let dp = map.translate(&d);
        if finite(row) {
            let yp = map.translate(&(s.yc[0][row], s.yc[1][row]));
            root.draw(&PathElement::new(vec![dp, yp], BLACK.stroke_width(1)))
                .map_err(err)?;
        }
        root.draw(&Circle::new(dp, 7, colour(0).stroke_width(2)))
            .map_err(err)?;
    }
    if finite(row) {
        let yp = map.translate(&(s.yc[0][row], s.yc[1][row]));
        root.draw(&Circle::new(yp, 5, colour(1).filled()))
            .map_err(err)?;
    }
    Ok(())
}

/// Time and speed (left), the title or, on the last frame, the end note (centre), |e_c|
/// (right).
fn draw_header(
    root: &Root<'_>,
    opts: &AnimationOptions,
    s: &Series,
    f: &FrameAt,
    last: bool,
) -> Result<(), String> {
    let (w, mid) = (opts.width as i32, HEADER as i32 / 2 + 2);
    let speed = if f.speed >= 1.0 && f.speed.fract() == 0.0 {
        format!("{:.0}", f.speed)
    } else {
        format!("{}", f.speed)
    };
    let left = format!("t = {:.2} s  ({speed}×)", f.t);
    let right = format!("|e_c| = {:.2e} {}", s.ec[f.row], opts.image_unit);
    let err = |e: plotters::drawing::DrawingAreaErrorKind<_>| e.to_string();
    root.draw(&Label::new((10, mid), left, 18.0)).map_err(err)?;
    root.draw(&Label::new((w - 10, mid), right, 18.0).align(Align::Right))
        .map_err(err)?;
    let (centre, colour_c) = match (&opts.end_note, last) {
        (Some(note), true) => (note.as_str(), OUTSIDE),
        _ => (opts.title.as_str(), BLACK),
    };
    root.draw(
        &Label::new((w / 2, mid), centre, 18.0)
            .align(Align::Centre)
            .colour(colour_c),
    )
    .map_err(err)?;
    Ok(())
}
