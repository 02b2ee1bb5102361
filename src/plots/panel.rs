//! One chart (axes, curves, legend, notes) drawn on a region of a bitmap. Every figure is a few
//! of these.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::{tick_formatter, Dash, Stroke, FAMILY};
use super::text::{measure, Align, Label};

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One curve: x and y of equal length; non-finite points break the line.
#[derive(Clone)]
pub(crate) struct Curve {
    pub label: Option<String>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub colour: RGBColor,
    pub dash: Dash,
    pub width: u32,
}

impl Curve {
    pub(crate) fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: Some(label.into()),
            x,
            y,
            colour: BLACK,
            dash: Dash::Solid,
            width: 2,
        }
    }

    pub(crate) fn styled(mut self, colour: RGBColor, dash: Dash) -> Self {
        self.colour = colour;
        self.dash = dash;
        self
    }

    /// Maximal runs of consecutive finite points.
    fn runs(&self) -> Vec<Vec<(f64, f64)>> {
        let mut out = Vec::new();
        let mut run = Vec::new();
        for (&x, &y) in self.x.iter().zip(&self.y) {
            if x.is_finite() && y.is_finite() {
                run.push((x, y));
            } else if !run.is_empty() {
                out.push(std::mem::take(&mut run));
            }
        }
        if !run.is_empty() {
            out.push(run);
        }
        out
    }
}

/// A horizontal reference line across the whole x range.
pub(crate) struct HLine {
    pub y: f64,
    pub colour: RGBColor,
    pub label: Option<String>,
}

pub(crate) struct Panel {
    pub caption: Option<String>,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
    pub hlines: Vec<HLine>,
    /// Shown in red inside the axes, e.g. "missing column: tau2".
    pub notes: Vec<String>,
    /// Fixed x range (e.g. the time window); otherwise the data's.
    pub x_range: Option<(f64, f64)>,
    /// Same data units per pixel on both axes.
    pub equal_aspect: bool,
    /// Plot y downwards (image convention): curves are drawn negated and ticks relabelled.
    pub y_down: bool,
    pub legend_at: Corner,
    /// Points the axes must hold and the automatic legend avoids, not drawn (the extent of what
    /// an animation draws over the panel later).
    pub include: Vec<(f64, f64)>,
}

/// Where the legend box sits inside the axes.
#[allow(dead_code)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Corner {
    /// The corner whose box covers the fewest curve points (ties: upper right first).
    Auto,
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

impl Panel {
    pub(crate) fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            caption: None,
            x_label: x_label.into(),
            y_label: y_label.into(),
            curves: Vec::new(),
            hlines: Vec::new(),
            notes: Vec::new(),
            x_range: None,
            equal_aspect: false,
            y_down: false,
            legend_at: Corner::Auto,
            include: Vec::new(),
        }
    }

    pub(crate) fn caption(mut self, c: impl Into<String>) -> Self {
        self.caption = Some(c.into());
        self
    }
}

const CAPTION_H: u32 = 28;
const MARGIN_TOP: u32 = 10;
const MARGIN_BOTTOM: u32 = 6;
const MARGIN_LEFT: u32 = 8;
const MARGIN_RIGHT: u32 = 24;
const X_LABEL_AREA: u32 = 52;
const Y_LABEL_AREA: u32 = 86;

/// Finite min and max of some values; None if there are none.
fn bounds<'a>(vals: impl Iterator<Item = &'a f64>) -> Option<(f64, f64)> {
    vals.filter(|v| v.is_finite())
        .fold(None, |acc, &v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens a degenerate range and pads a proper one by `pad` of its span on each side.
fn padded((lo, hi): (f64, f64), pad: f64) -> (f64, f64) {
    let span = hi - lo;
    if !(span.is_finite()) || span <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let half = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - half, hi + half);
    }
    (lo - pad * span, hi + pad * span)
}

/// The chart of a panel: f64 data coordinates on both axes.
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A legend line: the name, and the dash and style of its sample.
type LegendEntry = (String, Dash, ShapeStyle);

/// The data-to-pixel mapping of a drawn panel's axes (absolute pixels of the bitmap).
pub(crate) type PixelMap = Cartesian2d<RangedCoordf64, RangedCoordf64>;

pub(crate) fn draw(area: &Area<'_>, p: &Panel) -> Result<(), String> {
    draw_mapped(area, p).map(|_| ())
}

/// [`draw`], returning the mapping of the panel's axes so that more can be drawn over them.
pub(crate) fn draw_mapped(area: &Area<'_>, p: &Panel) -> Result<PixelMap, String> {
    let area = with_caption(area, p.caption.as_deref())?;
    let sign = if p.y_down { -1.0 } else { 1.0 };
    let r = Ranges::of(&area, p, sign);
    let ((x0, x1), (y0, y1)) = (r.x, r.y);
    let mut chart = ChartBuilder::on(&area)
        .margin_top(MARGIN_TOP)
        .margin_bottom(MARGIN_BOTTOM)
        .margin_left(MARGIN_LEFT)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    draw_mesh(&mut chart, &r, p.y_down)?;
    draw_axis_names(&area, &chart, p)?;
    let legend = draw_lines(&mut chart, p, &r, sign)?;
    let plot = chart.plotting_area().strip_coord_spec();
    let at = match p.legend_at {
        Corner::Auto => auto_corner(&chart, &plot, p, &legend, &r, sign),
        c => c,
    };
    draw_legend(&plot, &legend, at)?;
    draw_notes(&plot, &p.notes)?;
    Ok(chart.as_coord_spec().clone())
}

/// Draws the caption (if any) across the top and returns the area below it.
fn with_caption<'a>(area: &Area<'a>, caption: Option<&str>) -> Result<Area<'a>, String> {
    match caption {
        Some(c) => {
            let (top, rest) = area.split_vertically(CAPTION_H);
            let w = top.dim_in_pixel().0 as i32;
            top.draw(&Label::new((w / 2, CAPTION_H as i32 / 2 + 2), c, 20.0).align(Align::Centre))
                .map_err(|e| e.to_string())?;
            Ok(rest)
        }
        None => Ok(area.clone()),
    }
}

/// The axes' ranges of a panel and the x window its curves are clipped to.
struct Ranges {
    /// The fixed x range, or the data's; curves and the y range are taken inside it.
    clip: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
}

impl Ranges {
    /// `sign` is -1 for a panel drawn y downwards (its y values are negated).
    fn of(area: &Area<'_>, p: &Panel, sign: f64) -> Ranges {
        let data_x = bounds(
            p.curves
                .iter()
                .flat_map(|c| c.x.iter())
                .chain(p.include.iter().map(|(x, _)| x)),
        );
        let (x0, x1) = match p.x_range {
            Some((a, b)) if a.is_finite() && b.is_finite() && b > a => (a, b),
            _ => data_x.map(|r| padded(r, 0.0)).unwrap_or((0.0, 1.0)),
        };
        let in_x = |x: f64| x >= x0 && x <= x1;
        let ys = p.curves.iter().flat_map(|c| {
            c.x.iter()
                .zip(&c.y)
                .filter(|(x, _)| in_x(**x))
                .map(|(_, y)| sign * *y)
        });
        let hl: Vec<f64> = p.hlines.iter().map(|h| sign * h.y).collect();
        let extra = p
            .include
            .iter()
            .filter(|(x, _)| in_x(*x))
            .map(|(_, y)| sign * *y);
        let ys: Vec<f64> = ys.chain(hl.iter().copied()).chain(extra).collect();
        let (y0, y1) = bounds(ys.iter())
            .map(|r| padded(r, 0.06))
            .unwrap_or((-1.0, 1.0));
        let (x, y) = if p.equal_aspect {
            equal_aspect(area.dim_in_pixel(), (x0, x1), (y0, y1))
        } else {
            ((x0, x1), (y0, y1))
        };
        Ranges {
            clip: (x0, x1),
            x,
            y,
        }
    }

    fn in_x(&self, x: f64) -> bool {
        x >= self.clip.0 && x <= self.clip.1
    }
}

/// Widens the x or the y range about its centre so that both axes have the same data units per
/// pixel of the plotting area (an area of `w` x `h` pixels with the margins and label areas).
fn equal_aspect(
    (w, h): (u32, u32),
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> ((f64, f64), (f64, f64)) {
    let pw = w
        .saturating_sub(MARGIN_LEFT + MARGIN_RIGHT + Y_LABEL_AREA)
        .max(1) as f64;
    let ph = h
        .saturating_sub(MARGIN_TOP + MARGIN_BOTTOM + X_LABEL_AREA)
        .max(1) as f64;
    let (xs, yss) = ((x1 - x0) / pw, (y1 - y0) / ph);
    let s = xs.max(yss);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        (cx - s * pw / 2.0, cx + s * pw / 2.0),
        (cy - s * ph / 2.0, cy + s * ph / 2.0),
    )
}

/// The grid, the axes and their tick labels.
fn draw_mesh(chart: &mut Chart<'_, '_>, r: &Ranges, y_down: bool) -> Result<(), String> {
    let fx = tick_formatter(r.x.1 - r.x.0, false);
    let fy = tick_formatter(r.y.1 - r.y.0, y_down);
    chart
        .configure_mesh()
        .max_light_lines(4)
        .x_labels(9)
        .y_labels(8)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FAMILY, 15).into_font().color(&BLACK))
        .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
        .light_line_style(RGBColor(238, 238, 238).stroke_width(1))
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(|e| e.to_string())
}

/// Axis names, centred on the axes.
fn draw_axis_names(area: &Area<'_>, chart: &Chart<'_, '_>, p: &Panel) -> Result<(), String> {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let base = area.get_base_pixel();
    let (_, h) = area.dim_in_pixel();
    area.draw(
        &Label::new(
            (
                (xr.start + xr.end) / 2 - base.0,
                h as i32 - MARGIN_BOTTOM as i32 - 13,
            ),
            p.x_label.as_str(),
            17.0,
        )
        .align(Align::Centre),
    )
    .map_err(|e| e.to_string())?;
    area.draw(
        &Label::new(
            (MARGIN_LEFT as i32 + 10, (yr.start + yr.end) / 2 - base.1),
            p.y_label.as_str(),
            17.0,
        )
        .align(Align::Centre)
        .vertical(),
    )
    .map_err(|e| e.to_string())
}

/// The reference lines, then the curves (clipped to the x window); returns the legend entries,
/// curves first and reference lines after.
fn draw_lines(
    chart: &mut Chart<'_, '_>,
    p: &Panel,
    r: &Ranges,
    sign: f64,
) -> Result<Vec<LegendEntry>, String> {
    let mut legend: Vec<LegendEntry> = Vec::new();
    let (x0, x1) = r.x;
    for h in &p.hlines {
        let style = h.colour.mix(0.55).stroke_width(1);
        chart
            .draw_series(std::iter::once(Stroke::new(
                vec![(x0, sign * h.y), (x1, sign * h.y)],
                Dash::Solid,
                style,
            )))
            .map_err(|e| e.to_string())?;
        if let Some(l) = &h.label {
            legend.push((l.clone(), Dash::Solid, style));
        }
    }
    for c in &p.curves {
        let style = c.colour.stroke_width(c.width);
        let runs: Vec<Vec<(f64, f64)>> = c
            .runs()
            .into_iter()
            .flat_map(|run| clip_x(run, |x| r.in_x(x)))
            .map(|run| run.into_iter().map(|(x, y)| (x, sign * y)).collect())
            .collect();
        let dash = c.dash;
        chart
            .draw_series(runs.into_iter().map(|r| Stroke::new(r, dash, style)))
            .map_err(|e| e.to_string())?;
        if let Some(l) = &c.label {
            legend.push((l.clone(), dash, style));
        }
    }
    legend.rotate_left(p.hlines.iter().filter(|h| h.label.is_some()).count());
    Ok(legend)
}

/// The corner whose legend box covers the fewest curve points (ties: upper right first).
fn auto_corner(
    chart: &Chart<'_, '_>,
    plot: &Area<'_>,
    p: &Panel,
    legend: &[LegendEntry],
    r: &Ranges,
    sign: f64,
) -> Corner {
    // Curve points in plot pixels, thinned to a few thousand.
    let origin = chart.plotting_area().get_base_pixel();
    let mut pts: Vec<(i32, i32)> = Vec::new();
    for &(x, y) in &p.include {
        if x.is_finite() && y.is_finite() && r.in_x(x) {
            let b = chart.backend_coord(&(x, sign * y));
            pts.push((b.0 - origin.0, b.1 - origin.1));
        }
    }
    for c in &p.curves {
        let step = (c.x.len() / 3000).max(1);
        for (x, y) in c.x.iter().zip(&c.y).step_by(step) {
            if x.is_finite() && y.is_finite() && r.in_x(*x) {
                let b = chart.backend_coord(&(*x, sign * *y));
                pts.push((b.0 - origin.0, b.1 - origin.1));
            }
        }
    }
    let dim = plot.dim_in_pixel();
    let (w, h) = legend_size(legend);
    [
        Corner::UpperRight,
        Corner::UpperLeft,
        Corner::LowerRight,
        Corner::LowerLeft,
    ]
    .into_iter()
    .min_by_key(|&c| {
        let (x, y) = legend_origin(c, (w, h), dim);
        pts.iter()
            .filter(|p| p.0 >= x && p.0 <= x + w && p.1 >= y && p.1 <= y + h)
            .count()
    })
    .unwrap_or(Corner::UpperRight)
}

/// The notes in red, one a line, at the top left of the axes.
fn draw_notes(plot: &Area<'_>, notes: &[String]) -> Result<(), String> {
    for (i, n) in notes.iter().enumerate() {
        plot.draw(
            &Label::new((10, 16 + 21 * i as i32), n.as_str(), 16.0).colour(RGBColor(190, 0, 0)),
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

const LEGEND_SIZE: f32 = 16.0;
const ROW: i32 = 22;
const PAD: i32 = 9;
const SAMPLE: i32 = 36;

/// Pixel size of the legend box.
fn legend_size(entries: &[LegendEntry]) -> (i32, i32) {
    let text_w = entries
        .iter()
        .map(|(l, _, _)| measure(l, LEGEND_SIZE).0)
        .fold(0.0f32, f32::max)
        .ceil() as i32;
    (
        PAD + SAMPLE + 8 + text_w + PAD,
        2 * PAD - 4 + ROW * entries.len() as i32,
    )
}

/// Top-left corner of the legend box in plot pixels.
fn legend_origin(at: Corner, (w, h): (i32, i32), (pw, ph): (u32, u32)) -> (i32, i32) {
    let (pw, ph) = (pw as i32, ph as i32);
    let x = match at {
        Corner::UpperLeft | Corner::LowerLeft => 10,
        _ => pw - w - 10,
    };
    let y = match at {
        Corner::LowerRight | Corner::LowerLeft => ph - h - 10,
        _ => 10,
    };
    (x, y)
}

/// A boxed legend in a corner of the axes: a 36 px sample of each line, then its name.
fn draw_legend(plot: &Area<'_>, entries: &[LegendEntry], at: Corner) -> Result<(), String> {
    if entries.is_empty() {
        return Ok(());
    }
    let (w, h) = legend_size(entries);
    let (x, y) = legend_origin(at, (w, h), plot.dim_in_pixel());
    plot.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        WHITE.mix(0.9).filled(),
    ))
    .map_err(|e| e.to_string())?;
    plot.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        RGBColor(150, 150, 150).stroke_width(1),
    ))
    .map_err(|e| e.to_string())?;
    for (i, (label, dash, style)) in entries.iter().enumerate() {
        let cy = y + PAD - 2 + ROW * i as i32 + ROW / 2;
        let sx = x + PAD;
        plot.draw(&Stroke::new(
            vec![(sx, cy), (sx + SAMPLE, cy)],
            *dash,
            *style,
        ))
        .map_err(|e| e.to_string())?;
        plot.draw(&Label::new(
            (sx + SAMPLE + 8, cy),
            label.as_str(),
            LEGEND_SIZE,
        ))
        .map_err(|e| e.to_string())?;
    }

    Ok(())
}

/// Splits a run into the pieces whose x lies in the window.
fn clip_x(run: Vec<(f64, f64)>, in_x: impl Fn(f64) -> bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for p in run {
        if in_x(p.0) {
            cur.push(p);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_survive_degenerate_data() {
        assert_eq!(bounds([f64::NAN, f64::INFINITY].iter()), None);
        assert_eq!(bounds([1.0, f64::NAN, -2.0].iter()), Some((-2.0, 1.0)));
        let (lo, hi) = padded((0.0, 0.0), 0.05);
        assert!(lo < 0.0 && hi > 0.0);
        let (lo, hi) = padded((5.0, 5.0), 0.05);
        assert!(lo < 5.0 && hi > 5.0);
    }

    #[test]
    fn nan_breaks_a_curve() {
        let c = Curve::new("c", vec![0.0, 1.0, 2.0, 3.0], vec![1.0, f64::NAN, 2.0, 3.0]);
        let r = c.runs();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1], vec![(2.0, 2.0), (3.0, 3.0)]);
    }
}
