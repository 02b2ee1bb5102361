//! Text laid out and rasterised here rather than by plotters: plotters 0.3.7's `ab_glyph` path
//! places each glyph without its left side bearing and at truncated positions, which spaces
//! letters unevenly ("tim e"). Used for titles, axis names, legends and notes; tick labels
//! (digits, which all share one bearing) stay with plotters.

use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendColor, BackendCoord, DrawingErrorKind};

use super::style::FONT_BYTES;

fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).ok())
        .as_ref()
}

/// Horizontal placement of the text relative to its anchor point.
#[allow(dead_code)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Align {
    Left,
    Centre,
    Right,
}

/// Width and height (ascent + descent) in pixels of a line of text at `size` px.
pub(crate) fn measure(text: &str, size: f32) -> (f32, f32) {
    let Some(f) = font() else {
        return (0.6 * size * text.chars().count() as f32, size);
    };
    let sf = f.as_scaled(PxScale::from(size));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            w += sf.kern(p, id);
        }
        w += sf.h_advance(id);
        prev = Some(id);
    }
    (w, sf.ascent() - sf.descent())
}

/// One line of text. The anchor is the point the alignment refers to, vertically the middle of
/// the line; `vertical` turns the text 90° anticlockwise (reading upwards, for y-axis names).
pub(crate) struct Label {
    anchor: BackendCoord,
    text: String,
    size: f32,
    colour: RGBColor,
    align: Align,
    vertical: bool,
}

impl Label {
    pub(crate) fn new(anchor: BackendCoord, text: impl Into<String>, size: f32) -> Self {
        Self {
            anchor,
            text: text.into(),
            size,
            colour: BLACK,
            align: Align::Left,
            vertical: false,
        }
    }

    pub(crate) fn align(mut self, a: Align) -> Self {
        self.align = a;
        self
    }

    pub(crate) fn colour(mut self, c: RGBColor) -> Self {
        self.colour = c;
        self
    }

    pub(crate) fn vertical(mut self) -> Self {
        self.vertical = true;
        self
    }
}

impl<'a> PointCollection<'a, BackendCoord> for &'a Label {
    type Point = &'a BackendCoord;
    type IntoIter = std::iter::Once<&'a BackendCoord>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.anchor)
    }
}

impl<DB: DrawingBackend> Drawable<DB> for Label {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut pos: I,
        backend: &mut DB,
        _parent_dim: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let (Some(anchor), Some(f)) = (pos.next(), font()) else {
            return Ok(());
        };
        let scale = PxScale::from(self.size);
        let sf = f.as_scaled(scale);
        let (w, h) = measure(&self.text, self.size);
        let x0 = match self.align {
            Align::Left => 0.0,
            Align::Centre => -w / 2.0,
            Align::Right => -w,
        };
        // Baseline so that the line's box is centred on the anchor.
        let baseline = -h / 2.0 + sf.ascent();
        let rgb = (self.colour.0, self.colour.1, self.colour.2);
        let mut caret = x0;
        let mut prev = None;
        for c in self.text.chars() {
            let id = sf.glyph_id(c);
            if let Some(p) = prev {
                caret += sf.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(scale, point(caret, baseline));
            caret += sf.h_advance(id);
            let Some(outline) = f.outline_glyph(glyph) else {
                continue;
            };
            let b = outline.px_bounds();
            let mut px: Vec<(i32, i32, f32)> = Vec::new();
            outline.draw(|x, y, cov| {
                if cov > 0.01 {
                    px.push((b.min.x as i32 + x as i32, b.min.y as i32 + y as i32, cov));
                }
            });
            for (x, y, cov) in px {
                let p = if self.vertical {
                    (anchor.0 + y, anchor.1 - x)
                } else {
                    (anchor.0 + x, anchor.1 + y)
                };
                let colour = BackendColor {
                    alpha: cov.min(1.0) as f64,
                    rgb,
                };
                backend.draw_pixel(p, colour)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measures_grow_with_text_and_size() {
        let (w1, h1) = measure("time", 16.0);
        let (w2, _) = measure("time t (s)", 16.0);
        let (w3, h3) = measure("time", 32.0);
        assert!(w1 > 0.0 && w2 > w1);
        assert!((w3 / w1 - 2.0).abs() < 0.05 && h3 > h1);
        assert_eq!(measure("", 16.0).0, 0.0);
    }
}
