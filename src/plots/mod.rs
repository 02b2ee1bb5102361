//! Figures of the paper (Figs. 1-5) and generic time-series plots, drawn as PNG files; and
//! [`animation`], a run drawn frame by frame as an animated GIF.
//!
//! Every function reads a [`Records`] table by column name, writes one PNG and returns
//! [`PlotError`] naming the file on failure. Bad data never panics: non-finite samples break the
//! curve, a missing column leaves its axes empty with a red note saying which column is missing.
//!
//! Text uses DejaVu Sans compiled into the library (no system fonts are needed); curves are told
//! apart by colour and by the dash patterns of the paper's captions (`---` dashed, `-` solid,
//! `- · -` dash-dot, `···` dotted).
//!
//! Column names read: `t`; `ec1, ec2`; `tau1, tau2`; `yc1, yc2`; `ycd1, ycd2`;
//! `theta1..theta4` (and `theta5, theta6` when present); `v1, v2` or else `vr1, vr2`.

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

/// Readable legend text for a column name: `ec1` -> `e_c1`, `tau2` -> `τ2`, `theta3` -> `θ3`,
/// `ycd1` -> `y*_c1`; others unchanged.
pub fn pretty_name(name: &str) -> String {
    let split = name.trim_end_matches(|c: char| c.is_ascii_digit());
    let idx = &name[split.len()..];
    match split {
        "ec" => format!("e_c{idx}"),
        "tau" => format!("τ{idx}"),
        "theta" => format!("θ{idx}"),
        "yc" => format!("y_c{idx}"),
        "ycd" => format!("y*_c{idx}"),
        "vr" => format!("v_r{idx}"),
        "rho" => "ρ".into(),
        _ => name.to_string(),
    }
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

/// Curves of some columns against `t`, styled in the paper's caption order (dashed, solid,
/// dash-dot, dotted, ...), with notes for what is missing.
fn time_panel(r: &Records, cols: &[&str], y_label: String, until: Option<f64>) -> Panel {
    let mut p = Panel::new("time t (s)", y_label);
    let t = r.column("t");
    let mut missing: Vec<&str> = Vec::new();
    if t.is_none() {
        missing.push("t");
    }
    for (i, &name) in cols.iter().enumerate() {
        match (&t, r.column(name)) {
            (Some(t), Some(y)) => p
                .curves
                .push(Curve::new(pretty_name(name), t.clone(), y).styled(colour(i), Dash::nth(i))),
            (_, None) => missing.push(name),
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

/// The `theta*` columns present: theta1..theta4 always asked for, theta5, theta6 if there.
fn theta_columns(r: &Records) -> Vec<&'static str> {
    let mut cols = vec!["theta1", "theta2", "theta3", "theta4"];
    for extra in ["theta5", "theta6"] {
        if r.has(extra) {
            cols.push(extra);
        }
    }
    cols
}

fn theta_panel(r: &Records, opts: &FigureOptions) -> Panel {
    let cols = theta_columns(r);
    let mut p = time_panel(r, &cols, "θ".into(), None);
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

/// yc2 against yc1 (solid) and ycd2 against ycd1 (dashed).
fn plane_panel(r: &Records, opts: &FigureOptions) -> Panel {
    let u = &opts.image_unit;
    let mut p = Panel::new(format!("y_c1 ({u})"), format!("y_c2 ({u})"));
    p.equal_aspect = opts.equal_aspect;
    p.y_down = opts.image_y_down;
    let mut missing = Vec::new();
    let pairs = [
        ("ycd1", "ycd2", "y*_c desired", colour(0), Dash::Dashed),
        ("yc1", "yc2", "y_c measured", colour(1), Dash::Solid),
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
pub fn fig1(records: &Records, path: &Path, opts: &FigureOptions) -> Result<(), PlotError> {
    let u = &opts.image_unit;
    let top = time_panel(records, &["ec1", "ec2"], format!("e_c ({u})"), None)
        .caption("Image errors e_c = y_c − y*_c");
    let mut bottom = time_panel(
        records,
        &["tau1", "tau2"],
        "τ (N m)".into(),
        opts.torque_until,
    );
    bottom.caption = Some(match opts.torque_until {
        Some(t) => format!("Joint torques (t ≤ {t} s)"),
        None => "Joint torques".into(),
    });
    let zoom = torque_zoom(records, &bottom);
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
fn torque_zoom(records: &Records, full: &Panel) -> Option<Panel> {
    let t = records.column("t")?;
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
/// parameters theta1 (dashed), theta2 (solid), theta3 (dash-dot), theta4 (dotted), plus theta5,
/// theta6 if present, with `opts.theta_star` as thin reference lines (right).
pub fn fig2(records: &Records, path: &Path, opts: &FigureOptions) -> Result<(), PlotError> {
    let left = plane_panel(records, opts).caption("Camera plane trajectories");
    let right = theta_panel(records, opts).caption("Adaptive parameters");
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
/// commands v1 (dashed), v2 (solid) (or vr1, vr2) at the bottom when the table has them.
pub fn fig3(records: &Records, path: &Path, opts: &FigureOptions) -> Result<(), PlotError> {
    let u = &opts.image_unit;
    let top =
        time_panel(records, &["ec1", "ec2"], format!("e_c ({u})"), None).caption("Tracking errors");
    let cmd = if records.has("v1") || records.has("v2") {
        Some(["v1", "v2"])
    } else if records.has("vr1") || records.has("vr2") {
        Some(["vr1", "vr2"])
    } else {
        None
    };
    let bottom = cmd.map(|cols| {
        time_panel(records, &cols, format!("v ({})", opts.command_unit), None)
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

/// Fig. 4: parameters theta1 (dashed), theta2 (solid), theta3 (dash-dot), theta4 (dotted) (plus
/// theta5, theta6 if present) with optional `opts.theta_star` reference lines.
pub fn fig4(records: &Records, path: &Path, opts: &FigureOptions) -> Result<(), PlotError> {
    let p = theta_panel(records, opts);
    let title = title_or(opts, "Fig. 4. Experimental results: parameters");
    render(path, size(opts), &title, |area| panel::draw(area, &p))
}

/// Fig. 5: camera-plane trajectories y_c (solid) and y*_c (dashed) in `opts.image_unit`; set
/// `opts.image_y_down` for the pixel convention.
pub fn fig5(records: &Records, path: &Path, opts: &FigureOptions) -> Result<(), PlotError> {
    let p = plane_panel(records, opts);
    let title = title_or(
        opts,
        "Fig. 5. Experimental results: camera plane trajectories",
    );
    render(path, size(opts), &title, |area| panel::draw(area, &p))
}

/// Any columns of one table against `t` on one axis (1000x700 px). Styles follow the paper's
/// order: dashed, solid, dash-dot, dotted, long dash, dash-dot-dot.
pub fn time_series(
    records: &Records,
    columns: &[&str],
    path: &Path,
    title: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    let p = time_panel(records, columns, y_label.to_string(), None);
    render(path, (DEFAULT_W, DEFAULT_H), title, |area| {
        panel::draw(area, &p)
    })
}

/// One column of several runs against each run's own `t` (1000x700 px), e.g. with and without
/// backlash, or the four- against the six-parameter law. `runs` pairs a legend label with a
/// table; the first run is solid, then dashed, dash-dot, dotted, ...
pub fn overlay(
    runs: &[(&str, &Records)],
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
    let mut p = Panel::new("time t (s)", y_label);
    for (i, (label, r)) in runs.iter().enumerate() {
        match (r.column("t"), r.column(column)) {
            (Some(t), Some(y)) => p
                .curves
                .push(Curve::new(*label, t, y).styled(colour(i), ORDER[i % ORDER.len()])),
            (t, y) => {
                let what: Vec<&str> = [("t", t.is_none()), (column, y.is_none())]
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
