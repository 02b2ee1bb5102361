//! The figure of a sweep: a heat map of a residual over two grid keys, or a scatter of it
//! against one key, with the runs that did not complete marked by their status.

use std::path::Path;

use plotters::prelude::*;

use super::panel::Chart;
use super::style::{ensure_font, FAMILY};
use super::text::{Align, Label};
use super::PlotError;

/// One run as the figure sees it.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    pub x: f64,
    /// The second grid key's value (heat map), or None (scatter).
    pub y: Option<f64>,
    /// The residual (NaN when the run has none).
    pub z: f64,
    /// `completed` (drawn by its residual), or another status (marked).
    pub status: String,
}

/// A blue-to-yellow ramp (viridis-like) at t in [0, 1].
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The marker colour and letter of a status that is not `completed`.
fn status_mark(status: &str) -> (RGBColor, &'static str) {
    match status {
        "singular" => (RGBColor(200, 30, 30), "S"),
        "diverged" => (RGBColor(120, 0, 0), "D"),
        "joint_limit" => (RGBColor(230, 120, 0), "J"),
        "refused" => (RGBColor(90, 90, 90), "R"),
        "stalled" => (RGBColor(150, 0, 150), "T"),
        "interrupted" => (RGBColor(0, 0, 0), "I"),
        _ => (RGBColor(0, 0, 0), "X"),
    }
}

/// log10 of a completed run's residual (None for a run drawn by its status instead).
fn log_residual(p: &SweepPoint) -> Option<f64> {
    (p.status == "completed" && p.z > 0.0 && p.z.is_finite()).then(|| p.z.log10())
}

/// The log10 range of the finite, positive residuals.
fn log_range(points: &[SweepPoint]) -> (f64, f64) {
    let logs = points.iter().filter_map(log_residual);
    let (lo, hi) = logs.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if lo.is_finite() && hi > lo {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 0.5, lo + 0.5)
    } else {
        (-3.0, 0.0)
    }
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The grid's distinct values, sorted, and half the smallest spacing.
fn axis(values: impl Iterator<Item = f64>) -> (Vec<f64>, f64) {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    let half = v
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let half = if half.is_finite() { half / 2.0 } else { 0.5 };
    (v, half)
}

/// Writes the sweep figure to `path` (PNG): a heat map when every point has a `y`, else a
/// scatter. `labels` are (x, y, residual) axis names; `title` goes on top.
pub fn sweep_figure(
    path: &Path,
    points: &[SweepPoint],
    labels: (&str, &str, &str),
    title: &str,
) -> Result<(), PlotError> {
    if !ensure_font() {
        return Err(PlotError::Font {
            path: path.to_path_buf(),
        });
    }
    let root = BitMapBackend::new(path, (1000, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    root.draw(&Label::new((480, 20), title, 20.0).align(Align::Centre))
        .map_err(|e| draw_err(path, e))?;
    let (plot, bar) = root.margin(40, 10, 10, 10).split_horizontally(880);
    let range = log_range(points);
    let heat = !points.is_empty() && points.iter().all(|p| p.y.is_some());
    let r = if heat {
        heat_map(&plot, &root, points, labels, range)
    } else {
        scatter(&plot, &root, points, labels, range)
    };
    r.map_err(|e| draw_err(path, e))?;
    colour_bar(&bar, range, labels.2).map_err(|e| draw_err(path, e))?;
    let legend = "runs that did not complete: S singular, D diverged, J joint limit, R refused \
                  before starting, T stalled, I interrupted, X other";
    root.draw(&Label::new((480, 745), legend, 13.0).align(Align::Centre))
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// The tick label of grid index `v` (empty between grid points).
fn grid_tick(values: &[f64], v: f64) -> String {
    let i = v.round();
    if (v - i).abs() > 1e-6 || i < 0.0 || i as usize >= values.len() {
        return String::new();
    }
    let x = values[i as usize];
    format!("{}", (x * 1e6).round() / 1e6)
}

/// The chart both kinds of figure draw on.
fn chart_on<'a, 'b>(
    area: &'a Area<'b>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<Chart<'a, 'b>, String> {
    ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())
}

/// A run without a residual: its status letter at `at` (backend pixels, hence on `abs`).
fn mark(abs: &Area, at: (i32, i32), status: &str, size: f32) -> Result<(), String> {
    let (c, letter) = status_mark(status);
    abs.draw(&Label::new(at, letter, size).align(Align::Centre).colour(c))
        .map_err(|e| e.to_string())
}

fn heat_map(
    area: &Area,
    abs: &Area,
    points: &[SweepPoint],
    labels: (&str, &str, &str),
    (lo, hi): (f64, f64),
) -> Result<(), String> {
    // Cells by grid index: an uneven grid (h in 0.2, 0.5, 1, 2) gets even cells.
    let (xs, _) = axis(points.iter().map(|p| p.x));
    let (ys, _) = axis(points.iter().filter_map(|p| p.y));
    let index = |v: &[f64], x: f64| v.iter().position(|g| *g == x).unwrap_or(0) as f64;
    let (nx, ny) = (xs.len() as f64, ys.len() as f64);
    let mut chart = chart_on(area, -0.5..nx - 0.5, -0.5..ny - 0.5)?;
    let (fx, fy) = (|v: &f64| grid_tick(&xs, *v), |v: &f64| grid_tick(&ys, *v));
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(xs.len().min(16) * 2 + 1)
        .y_labels(ys.len().min(16) * 2 + 1)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .draw()
        .map_err(|e| e.to_string())?;
    for p in points {
        let (i, j) = (index(&xs, p.x), index(&ys, p.y.unwrap_or(f64::NAN)));
        let rect = [(i - 0.5, j - 0.5), (i + 0.5, j + 0.5)];
        match log_residual(p) {
            Some(v) => {
                let c = ramp((v - lo) / (hi - lo));
                chart
                    .draw_series(std::iter::once(Rectangle::new(rect, c.filled())))
                    .map_err(|e| e.to_string())?;
            }
            None => mark(abs, chart.backend_coord(&(i, j)), &p.status, 14.0)?,
        }
    }
    Ok(())
}

fn scatter(
    area: &Area,
    abs: &Area,
    points: &[SweepPoint],
    labels: (&str, &str, &str),
    (lo, hi): (f64, f64),
) -> Result<(), String> {
    let (xs, hx) = axis(points.iter().map(|p| p.x));
    let (x0, x1) = match xs.as_slice() {
        [] => (0.0, 1.0),
        [x] => (x - 1.0, x + 1.0),
        v => (v[0] - hx, v[v.len() - 1] + hx),
    };
    let pad = 0.08 * (hi - lo);
    let (y0, y1) = (lo - pad, hi + 2.0 * pad);
    let mut chart = chart_on(area, x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(labels.0)
        .y_desc(format!("log10 {}", labels.2))
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .draw()
        .map_err(|e| e.to_string())?;
    for p in points {
        match log_residual(p) {
            Some(v) => {
                let c = ramp((v - lo) / (hi - lo));
                chart
                    .draw_series(std::iter::once(Circle::new((p.x, v), 3, c.filled())))
                    .map_err(|e| e.to_string())?;
            }
            // Runs without a residual sit along the top, marked by their status.
            None => mark(
                abs,
                chart.backend_coord(&(p.x, hi + 1.3 * pad)),
                &p.status,
                12.0,
            )?,
        }
    }
    Ok(())
}

fn colour_bar(area: &Area, (lo, hi): (f64, f64), label: &str) -> Result<(), String> {
    let h = area.dim_in_pixel().1;
    let (top, bottom) = (60i32, h as i32 - 80);
    let n = 60;
    for i in 0..n {
        let t = i as f64 / (n - 1) as f64;
        let y = bottom - ((bottom - top) as f64 * (i + 1) as f64 / n as f64) as i32;
        let y_next = bottom - ((bottom - top) as f64 * i as f64 / n as f64) as i32;
        area.draw(&Rectangle::new([(10, y), (34, y_next)], ramp(t).filled()))
            .map_err(|e| e.to_string())?;
    }
    for (v, y) in [(hi, top), (lo, bottom)] {
        area.draw(&Label::new((38, y), format!("1e{v:.1}"), 13.0))
            .map_err(|e| e.to_string())?;
    }
    // The label on two lines over the bar (its area is narrow), split at its comma.
    let (first, second) = label.split_once(", ").unwrap_or((label, ""));
    for (k, line) in [first, second].iter().enumerate() {
        let y = top - 38 + 15 * k as i32;
        area.draw(&Label::new((10, y), *line, 12.0))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}
