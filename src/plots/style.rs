//! Line patterns, colours, fonts and number formatting shared by the figures.

use std::sync::OnceLock;

use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};

/// The embedded font (DejaVu Sans, see `assets/fonts/LICENSE-DejaVu.txt`), so that figures render
/// on machines without any system fonts.
pub(crate) static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Family name every text style in this module uses.
pub(crate) const FAMILY: &str = "sans-serif";

static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Registers the embedded font with plotters (once per process). Returns false if the font data
/// could not be parsed (it always can: the bytes are compiled in).
pub(crate) fn ensure_font() -> bool {
    *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    })
}

/// How a curve is stroked. The paper's captions use `---` (dashed), `-` (solid), `- · -`
/// (dash-dot) and `···` (dotted).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    /// Continuous line.
    Solid,
    /// `---`
    Dashed,
    /// `- · -`
    DashDot,
    /// `···`
    Dotted,
    /// Long dashes, for a fifth curve.
    LongDash,
    /// `- · · -`, for a sixth curve.
    DashDotDot,
}

impl Dash {
    /// On/off lengths in pixels (for a 2 px stroke), starting with "on"; empty = solid.
    fn pattern(self) -> &'static [f32] {
        match self {
            Dash::Solid => &[],
            Dash::Dashed => &[11.0, 7.0],
            Dash::DashDot => &[11.0, 5.0, 2.0, 5.0],
            Dash::Dotted => &[2.0, 5.0],
            Dash::LongDash => &[22.0, 8.0],
            Dash::DashDotDot => &[11.0, 4.0, 2.0, 4.0, 2.0, 4.0],
        }
    }

    /// The caption-style order of the paper: dashed, solid, dash-dot, dotted, then two more.
    pub fn nth(i: usize) -> Dash {
        [
            Dash::Dashed,
            Dash::Solid,
            Dash::DashDot,
            Dash::Dotted,
            Dash::LongDash,
            Dash::DashDotDot,
        ][i % 6]
    }
}

/// Curve colours, distinguishable and dark enough on white.
pub(crate) const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 100, 200), // blue
    RGBColor(200, 30, 30),  // red
    RGBColor(20, 140, 40),  // green
    RGBColor(120, 50, 170), // purple
    RGBColor(225, 120, 0),  // orange
    RGBColor(90, 90, 90),   // grey
];

pub(crate) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A polyline drawn with a [`Dash`] pattern measured in pixels, so dashes look the same however
/// dense the samples are. Works in any coordinate system (data or legend pixels).
pub(crate) struct Stroke<C> {
    points: Vec<C>,
    dash: Dash,
    style: ShapeStyle,
}

impl<C> Stroke<C> {
    pub(crate) fn new(points: Vec<C>, dash: Dash, style: ShapeStyle) -> Self {
        Self {
            points,
            dash,
            style,
        }
    }
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a Stroke<C> {
    type Point = &'a C;
    type IntoIter = std::slice::Iter<'a, C>;
    fn point_iter(self) -> Self::IntoIter {
        self.points.iter()
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for Stroke<C> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        pos: I,
        backend: &mut DB,
        _parent_dim: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        // Dense samples map to the same pixel many times over: drop repeats.
        let mut pts: Vec<BackendCoord> = Vec::new();
        for p in pos {
            if pts.last() != Some(&p) {
                pts.push(p);
            }
        }
        if pts.len() < 2 {
            if let Some(&p) = pts.first() {
                // A lone sample: a dot, so it is not invisible.
                backend.draw_circle(p, self.style.stroke_width.max(1), &self.style, true)?;
            }
            return Ok(());
        }
        let pattern = self.dash.pattern();
        if pattern.is_empty() {
            return backend.draw_path(pts, &self.style);
        }
        // Scale the pattern with the stroke so thick lines keep visible gaps.
        let scale = (self.style.stroke_width.max(1) as f32 / 2.0).max(1.0);
        let len = |k: usize| pattern[k % pattern.len()] * scale;
        let mut k = 0usize; // even = on, odd = off
        let mut left = len(0);
        let to_i = |p: (f32, f32)| (p.0.round() as i32, p.1.round() as i32);
        let mut cur = (pts[0].0 as f32, pts[0].1 as f32);
        let mut dash: Vec<BackendCoord> = vec![pts[0]];
        for &q in &pts[1..] {
            let end = (q.0 as f32, q.1 as f32);
            loop {
                let (dx, dy) = (end.0 - cur.0, end.1 - cur.1);
                let d = dx.hypot(dy);
                if d <= left {
                    left -= d;
                    cur = end;
                    if k % 2 == 0 {
                        dash.push(q);
                    }
                    break;
                }
                let f = left / d;
                cur = (cur.0 + dx * f, cur.1 + dy * f);
                if k % 2 == 0 {
                    dash.push(to_i(cur));
                    backend.draw_path(std::mem::take(&mut dash), &self.style)?;
                } else {
                    dash.push(to_i(cur));
                }
                k += 1;
                left = len(k);
            }
        }
        if k % 2 == 0 && dash.len() >= 2 {
            backend.draw_path(dash, &self.style)?;
        }
        Ok(())
    }
}

/// Formats a tick value with as many decimals as the axis span needs, without trailing zeros;
/// `negate` is for image axes drawn downwards (the plotted value is minus the real one).
pub(crate) fn tick_formatter(span: f64, negate: bool) -> impl Fn(&f64) -> String {
    let step = if span.is_finite() && span > 0.0 {
        span / 10.0
    } else {
        1.0
    };
    let decimals = (-(step.log10().floor()) + 1.0).clamp(0.0, 10.0) as usize;
    let tiny = step < 1e-5;
    move |v: &f64| {
        let v = if negate { -*v } else { *v };
        if tiny && v != 0.0 {
            return format!("{v:.2e}");
        }
        let mut s = format!("{v:.decimals$}");
        if s.contains('.') {
            while s.ends_with('0') {
                s.pop();
            }
            if s.ends_with('.') {
                s.pop();
            }
        }
        if s == "-0" {
            s = "0".into();
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn font_registers() {
        assert!(ensure_font());
        assert!(ensure_font());
    }

    #[test]
    fn ticks_read_well() {
        let f = tick_formatter(0.04, false);
        assert_eq!(f(&0.005), "0.005");
        assert_eq!(f(&0.0025), "0.0025");
        assert_eq!(f(&-0.0), "0");
        let g = tick_formatter(400.0, true);
        assert_eq!(g(&-120.0), "120");
        let h = tick_formatter(1e-6, false);
        assert_eq!(h(&2.5e-7), "2.50e-7");
    }
}
