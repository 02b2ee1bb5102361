//! Figures of the paper (Figs. 1-5) and generic time-series plots, drawn as PNG files; and
//! [`animation`], a run drawn frame by frame as an animated GIF.
//!
//! Every function reads a [`Records`] table by the column names its caller gives ([`Series`],
//! [`PaperColumns`]: this module knows no table's names), writes one PNG and returns
//! [`PlotError`] naming the file on failure. Bad data never panics: non-finite samples break the
//! curve, a missing column leaves its axes empty with a red note saying which column is missing.
//!
//! Text uses DejaVu Sans compiled into the library (no system fonts are needed); curves are told
//! apart by colour and by the dash patterns of the paper's captions (`---` dashed, `-` solid,
//! `- · -` dash-dot, `···` dotted).

#[cfg(feature = "animation")]
pub mod animation;
mod panel;

mod style;
pub mod sweep;
mod text;

use std::path::{Path, PathBuf};

use plotters::prelude::*;

pub use crate::records::Records;
use panel::{Area, Curve, HLine, Panel};
pub use style::Dash;
use style::{colour, ensure_font};

/// Why a figure could not be written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Width or height outside 100..=16384 px.
    #[error("figure {}: invalid size {width}x{height} px", .path.display())]
    BadSize {
        path: PathBuf,
        width: u32,
        height: u32,
    },
    /// The embedded font could not be registered with plotters.
    #[error("figure {}: the embedded font could not be loaded", .path.display())]
    Font { path: PathBuf },
    /// Drawing or encoding failed (e.g. the directory does not exist, or the extension is not
    /// an image format).
    #[error("figure {}: {message}", .path.display())]
    Draw { path: PathBuf, message: String },
}

/// Options of the paper figures. `Default` (= [`FigureOptions::simulation`]) suits Section V;
/// [`FigureOptions::experiment`] suits Section VI.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureOptions {
    /// Image width in pixels (default 1000).
    pub width: u32,
    /// Image height in pixels (default 700).
    pub height: u32,
    /// Replaces the figure's default title.
    pub title: Option<String>,
    /// Unit of image coordinates and errors: "image units" (Section V) or "px" (Section VI).
    pub image_unit: String,
    /// Fig. 1 draws torques for t <= this (default 100 s, as in the paper); `None` = whole run.
    pub torque_until: Option<f64>,
    /// Ideal parameter values, drawn as thin horizontal lines in the parameter plots
    /// (entry i goes with theta{i+1}).
    pub theta_star: Option<Vec<f64>>,
    /// Camera-plane plots with the image y axis pointing down (pixel convention).
    pub image_y_down: bool,
    /// Camera-plane plots with equal scales on both axes (default true).
    pub equal_aspect: bool,
    /// Unit of the Cartesian command v in Fig. 3 (default "m/s").
    pub command_unit: String,
}

impl Default for FigureOptions {
    fn default() -> Self {
        Self {
            width: 1000,
            height: 700,
            title: None,
            image_unit: "image units".into(),
            torque_until: Some(100.0),
            theta_star: None,
            image_y_down: false,
            equal_aspect: true,
            command_unit: "m/s".into(),
        }
    }
}

impl FigureOptions {
    /// Section V (simulation): image units, torques until 100 s.
    pub fn simulation() -> Self {
        Self::default()
    }

    /// Section VI (experiment): pixels.
    pub fn experiment() -> Self {
        Self {
            image_unit: "px".into(),
            ..Self::default()
        }
    }
}

/// A column a figure reads: its name in the caller's table and its legend text.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub label: String,
}

impl Series {
    /// The column `name`, drawn with the legend `label`.
    pub fn new(name: impl Into<String>, label: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            label: label.into(),
        }
    }
}

/// The columns the paper figures read, by their role (the caller's table names them).
#[derive(Debug, Clone, PartialEq)]
pub struct PaperColumns {
    /// Time (s).
    pub t: Series,
    /// The image error e_c (Figs. 1, 3).
    pub error: [Series; 2],
    /// The joint torques (Fig. 1): one per active joint.
    pub torque: Vec<Series>,
    /// The image point y_c (Figs. 2, 5).
    pub image: [Series; 2],
    /// The desired image point y*_c (Figs. 2, 5).
    pub desired: [Series; 2],
    /// The adapted parameters (Figs. 2, 4; entry i goes with `FigureOptions::theta_star[i]`).
    pub parameters: Vec<Series>,
    /// The Cartesian command (Fig. 3, drawn when the table has it).
    pub command: [Series; 2],
}

const TITLE_H: u32 = 40;
const DEFAULT_W: u32 = 1000;
const DEFAULT_H: u32 = 700;

/// Creates the bitmap, draws the title and the body, writes the file.
fn render(
    path: &Path,
    (width, height): (u32, u32),
    title: &str,
    body: impl FnOnce(&Area<'_>) -> Result<(), String>,
) -> Result<(), PlotError> {
    if !(100..=16384).contains(&width) || !(100..=16384).contains(&height) {
        return Err(PlotError::BadSize {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    if !ensure_font() {
        return Err(PlotError::Font {
            path: path.to_path_buf(),
        });
    }
    let draw_err = |message: String| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    };
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
    let (top, inner) = root.split_vertically(TITLE_H);
    top.draw(
        &text::Label::new((width as i32 / 2, TITLE_H as i32 / 2 + 2), title, 24.0)
            .align(text::Align::Centre),
    )
    .map_err(|e| draw_err(e.to_string()))?;
    body(&inner).map_err(draw_err)?;
    root.present().map_err(|e| draw_err(e.to_string()))
}

fn missing_note(names: &[&str]) -> Option<String> {
    match names.len() {
        0 => None,
        1 => Some(format!("missing column: {}", names[0])),
        _ => Some(format!("missing columns: {}", names.join(", "))),
    }
}

/// Curves of some columns against the time column `t`, styled in the paper's caption order
/// (dashed, solid, dash-dot, dotted, ...), with notes for what is missing.
fn time_panel(
    r: &Records,
    t: &Series,
    cols: &[Series],
    y_label: String,
    until: Option<f64>,
) -> Panel {
    let mut p = Panel::new(format!("time {} (s)", t.label), y_label);
    let t_name = t.name.as_str();
    let t = r.column(t_name);
    let mut missing: Vec<&str> = Vec::new();
    if t.is_none() {
        missing.push(t_name);
    }
    for (i, c) in cols.iter().enumerate() {
        match (&t, r.column(&c.name)) {
            (Some(t), Some(y)) => p
                .curves
                .push(Curve::new(c.label.clone(), t.clone(), y).styled(colour(i), Dash::nth(i))),
            (_, None) => missing.push(&c.name),
            _ => {}
        }
    }
    p.notes.extend(missing_note(&missing));
    if r.is_empty() {
        p.notes.push("no samples".into());
    }
    if let (Some(u), Some(t)) = (until, &t) {
        let t0 = t
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NAN, f64::min);
        let t1 = t
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NAN, f64::max);
        if t0.is_finite() && t0 < u {
            p.x_range = Some((t0, t1.min(u)));
        }
    }
    p
}

fn theta_panel(r: &Records, cols: &PaperColumns, opts: &FigureOptions) -> Panel {
    let mut p = time_panel(r, &cols.t, &cols.parameters, "θ".into(), None);
    if let Some(star) = &opts.theta_star {
        for (i, &v) in star.iter().enumerate() {
            if v.is_finite() {
                p.hlines.push(HLine {
                    y: v,
                    colour: colour(i),
                    label: (i == 0).then(|| "θ* (ideal, thin lines)".to_string()),
                });
            }
        }
    }
    p
}

/// The image point's second coordinate against its first (solid), and the desired one's
/// (dashed).
fn plane_panel(r: &Records, cols: &PaperColumns, opts: &FigureOptions) -> Panel {
    let u = &opts.image_unit;
    let mut p = Panel::new(format!("y_c1 ({u})"), format!("y_c2 ({u})"));
    p.equal_aspect = opts.equal_aspect;
    p.y_down = opts.image_y_down;
    let mut missing = Vec::new();
    let [d1, d2] = &cols.desired;
    let [i1, i2] = &cols.image;
    let pairs = [
        (
            d1.name.as_str(),
            d2.name.as_str(),
            "y*_c desired",
            colour(0),
            Dash::Dashed,
        ),
        (
            i1.name.as_str(),
            i2.name.as_str(),
            "y_c measured",
            colour(1),
            Dash::Solid,
        ),
    ];
    for (a, b, label, c, d) in pairs {
        match (r.column(a), r.column(b)) {
            (Some(x), Some(y)) => p.curves.push(Curve::new(label, x, y).styled(c, d)),
            (x, y) => {
                if x.is_none() {
                    missing.push(a);
                }
                if y.is_none() {
                    missing.push(b);
                }
            }
        }
    }
    // Measured path first (drawn underneath, listed first), the dashed desired one over it.
    p.curves.reverse();
    p.notes.extend(missing_note(&missing));
    if r.is_empty() {
        p.notes.push("no samples".into());
    }
    p
}

fn title_or(opts: &FigureOptions, default: &str) -> String {
    opts.title.clone().unwrap_or_else(|| default.to_string())
}

fn size(opts: &FigureOptions) -> (u32, u32) {
    (opts.width, opts.height)
}

/// Fig. 1: image errors e_c1 (dashed), e_c2 (solid) over the run (top); torques tau1 (dashed),
/// tau2 (solid) until `opts.torque_until` (bottom).
pub fn fig1(
    records: &Records,
    cols: &PaperColumns,
    path: &Path,
    opts: &FigureOptions,
) -> Result<(), PlotError> {
    let u = &opts.image_unit;
    let top = time_panel(records, &cols.t, &cols.error, format!("e_c ({u})"), None)
        .caption("Image errors e_c = y_c − y*_c");
    let mut bottom = time_panel(
        records,
        &cols.t,
        &cols.torque,
        "τ (N m)".into(),
        opts.torque_until,
    );
    bottom.caption = Some(match opts.torque_until {
        Some(t) => format!("Joint torques (t ≤ {t} s)"),
        None => "Joint torques".into(),
    });
    let zoom = torque_zoom(records, &cols.t.name, &bottom);
    let title = title_or(opts, "Fig. 1. Simulation results: errors and torques");
    render(path, size(opts), &title, |area| {
        let parts = area.split_evenly((2, 1));
        panel::draw(&parts[0], &top)?;
        match &zoom {
            Some(z) => {
                let halves = parts[1].split_evenly((1, 2));
                panel::draw(&halves[0], &bottom)?;
                panel::draw(&halves[1], z)
            }
            None => panel::draw(&parts[1], &bottom),
        }
    })
}

/// The torques from 1 s after the start on, when the first second's peak (the descent onto the
/// boundary layer: 179 N m against 0.07 N m after it in Section V) would flatten the rest of
/// the curve to a line; `None` when the whole curve is readable on one scale.
fn torque_zoom(records: &Records, t_name: &str, full: &Panel) -> Option<Panel> {
    let t = records.column(t_name)?;
    let t0 = t.iter().copied().find(|v| v.is_finite())?;
    let (lo, hi) = match full.x_range {
        Some((_, b)) => (t0 + 1.0, b),
        None => (
            t0 + 1.0,
            t.iter()
                .copied()
                .filter(|v| v.is_finite())
                .fold(t0, f64::max),
        ),
    };
    if hi <= lo + 1.0 {
        return None;
    }
    let peak = |from: f64| {
        full.curves
            .iter()
            .flat_map(|c| c.x.iter().zip(&c.y))
            .filter(|(x, y)| **x >= from && **x <= hi && y.is_finite())
            .fold(0.0f64, |m, (_, y)| m.max(y.abs()))
    };
    let (all, later) = (peak(t0), peak(lo));
    if later.is_nan() || later <= 0.0 || later > 0.2 * all {
        return None;
    }
    let mut z = Panel::new(full.x_label.clone(), full.y_label.clone());
    z.curves = full.curves.clone();
    z.x_range = Some((lo, hi));
    z.caption = Some(format!("Joint torques, {lo:.0} s ≤ t ≤ {hi:.0} s"));
    Some(z)
}

/// Fig. 2: camera-plane trajectory y_c (solid) and desired y*_c (dashed) (left); adaptive
/// parameters (dashed, solid, dash-dot, dotted, ...), with `opts.theta_star` as thin reference
/// lines (right).
pub fn fig2(
    records: &Records,
    cols: &PaperColumns,
    path: &Path,
    opts: &FigureOptions,
) -> Result<(), PlotError> {
    let left = plane_panel(records, cols, opts).caption("Camera plane trajectories");
    let right = theta_panel(records, cols, opts).caption("Adaptive parameters");
    let title = title_or(
        opts,
        "Fig. 2. Simulation results: trajectories and parameters",
    );
    render(path, size(opts), &title, |area| {
        let parts = area.split_evenly((1, 2));
        panel::draw(&parts[0], &left)?;
        panel::draw(&parts[1], &right)
    })
}

/// Fig. 3: tracking errors e_c1 (dashed), e_c2 (solid) in `opts.image_unit` (top); Cartesian
/// commands v1 (dashed), v2 (solid) at the bottom when the table has them.
pub fn fig3(
    records: &Records,
    cols: &PaperColumns,
    path: &Path,
    opts: &FigureOptions,
) -> Result<(), PlotError> {
    let u = &opts.image_unit;
    let top = time_panel(records, &cols.t, &cols.error, format!("e_c ({u})"), None)
        .caption("Tracking errors");
    let has_command = cols.command.iter().any(|c| records.has(&c.name));
    let bottom = has_command.then(|| {
        let label = format!("v ({})", opts.command_unit);
        time_panel(records, &cols.t, &cols.command, label, None)
            .caption("Cartesian control signals")
    });
    let title = title_or(
        opts,
        "Fig. 3. Experimental results: tracking errors and commands",
    );
    render(path, size(opts), &title, |area| match &bottom {
        Some(b) => {
            let parts = area.split_evenly((2, 1));
            panel::draw(&parts[0], &top)?;
            panel::draw(&parts[1], b)
        }
        None => panel::draw(area, &top),
    })
}

/// Fig. 4: the adapted parameters (dashed, solid, dash-dot, dotted, ...) with optional
/// `opts.theta_star` reference lines.
pub fn fig4(
    records: &Records,
    cols: &PaperColumns,
    path: &Path,
    opts: &FigureOptions,
) -> Result<(), PlotError> {
    let p = theta_panel(records, cols, opts);
    let title = title_or(opts, "Fig. 4. Experimental results: parameters");
    render(path, size(opts), &title, |area| panel::draw(area, &p))
}

/// Fig. 5: camera-plane trajectories y_c (solid) and y*_c (dashed) in `opts.image_unit`; set
/// `opts.image_y_down` for the pixel convention.
pub fn fig5(
    records: &Records,
    cols: &PaperColumns,
    path: &Path,
    opts: &FigureOptions,
) -> Result<(), PlotError> {
    let p = plane_panel(records, cols, opts);
    let title = title_or(
        opts,
        "Fig. 5. Experimental results: camera plane trajectories",
    );
    render(path, size(opts), &title, |area| panel::draw(area, &p))
}

/// Estimates against the values they estimate: one panel per series (each on its own scale),
/// its curve against the time column `t` and `truth[i]` (when finite) as a thin line,
/// in a grid of two columns (`opts.width` x `opts.height`).
pub fn estimates(
    records: &Records,
    t: &Series,
    series: &[Series],
    truth: &[f64],
    path: &Path,
    opts: &FigureOptions,
) -> Result<(), PlotError> {
    let panels: Vec<Panel> = series
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut p = time_panel(records, t, std::slice::from_ref(s), s.label.clone(), None);
            if let Some(v) = truth.get(i).copied().filter(|v| v.is_finite()) {
                p.hlines.push(HLine {
                    y: v,
                    colour: colour(1),
                    label: Some("true value".into()),
                });
            }
            p
        })
        .collect();
    let title = title_or(opts, "Estimates and the values they estimate");
    let rows = panels.len().div_ceil(2).max(1);
    render(path, size(opts), &title, |area| {
        let parts = area.split_evenly((rows, 2));
        for (p, a) in panels.iter().zip(&parts) {
            panel::draw(a, p)?;
        }
        Ok(())
    })
}

/// The joints of a run: one panel per angle column `q[i]` with its position limits
/// `limits[i]` as thin lines (where finite), then one panel per `extra` column (a k-joint
/// run's posture error and the Jacobian's smallest singular value), in a grid of two columns
/// (`opts.width` x `opts.height`).
pub fn joints(
    records: &Records,
    t: &Series,
    q: &[Series],
    limits: &[(f64, f64)],
    extra: &[Series],
    path: &Path,
    opts: &FigureOptions,
) -> Result<(), PlotError> {
    let mut panels: Vec<Panel> = Vec::with_capacity(q.len() + extra.len());
    for (i, s) in q.iter().enumerate() {
        let mut p = time_panel(records, t, std::slice::from_ref(s), s.label.clone(), None);
        let (lo, hi) = limits.get(i).copied().unwrap_or((f64::NAN, f64::NAN));
        for (j, y) in [lo, hi].into_iter().enumerate() {
            if y.is_finite() {
                p.hlines.push(HLine {
                    y,
                    colour: colour(1),
                    label: (j == 0).then(|| "limits".to_string()),
                });
            }
        }
        panels.push(p.caption(format!("{} and its limits", s.label)));
    }
    for s in extra {
        panels.push(time_panel(
            records,
            t,
            std::slice::from_ref(s),
            s.label.clone(),
            None,
        ));
    }
    let title = title_or(opts, "Joints: angles within their limits");
    let rows = panels.len().div_ceil(2).max(1);
    render(path, size(opts), &title, |area| {
        let parts = area.split_evenly((rows, 2));
        for (p, a) in panels.iter().zip(&parts) {
            panel::draw(a, p)?;
        }
        Ok(())
    })
}

/// Any columns of one table against its time column `t` on one axis (1000x700 px). Styles
/// follow the paper's order: dashed, solid, dash-dot, dotted, long dash, dash-dot-dot.
pub fn time_series(
    records: &Records,
    t: &Series,
    columns: &[Series],
    path: &Path,
    title: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    let p = time_panel(records, t, columns, y_label.to_string(), None);
    render(path, (DEFAULT_W, DEFAULT_H), title, |area| {
        panel::draw(area, &p)
    })
}

/// One column of several runs against each run's own time column `t` (1000x700 px), e.g. with
/// and without backlash, or the four- against the six-parameter law. `runs` pairs a legend
/// label with a table; the first run is solid, then dashed, dash-dot, dotted, ...
pub fn overlay(
    runs: &[(&str, &Records)],
    t: &str,
    column: &str,
    path: &Path,
    title: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    const ORDER: [Dash; 6] = [
        Dash::Solid,
        Dash::Dashed,
        Dash::DashDot,
        Dash::Dotted,
        Dash::LongDash,
        Dash::DashDotDot,
    ];
    let mut p = Panel::new(format!("time {t} (s)"), y_label);
    for (i, (label, r)) in runs.iter().enumerate() {
        match (r.column(t), r.column(column)) {
            (Some(tv), Some(y)) => p
                .curves
                .push(Curve::new(*label, tv, y).styled(colour(i), ORDER[i % ORDER.len()])),
            (tv, y) => {
                let what: Vec<&str> = [(t, tv.is_none()), (column, y.is_none())]
                    .into_iter()
                    .filter_map(|(n, m)| m.then_some(n))
                    .collect();
                p.notes.push(format!(
                    "{label}: {}",
                    missing_note(&what).unwrap_or_default()
                ));
            }
        }
    }
    if runs.is_empty() {
        p.notes.push("no runs".into());
    }
    render(path, (DEFAULT_W, DEFAULT_H), title, |area| {
        panel::draw(area, &p)
    })
}

#[cfg(test)]
mod tests;
