//! GIF output of an animation: one fixed palette for every frame (the colours the animation
//! draws with, each blended with white in eighths for antialiased edges, and a grey ramp), a
//! lookup table from RGB to palette index, and frames written as the rectangle that changed
//! since the previous frame, unchanged pixels transparent inside it, so that a frame in which
//! only the arm and a point moved costs a few kilobytes.

use std::borrow::Cow;
use std::io::Write;

use plotters::style::RGBColor;

/// Palette index that marks "unchanged" in delta frames.
const TRANSPARENT: u8 = 255;
/// Bits per channel of the lookup table.
const BITS: u32 = 6;

/// The palette and its RGB lookup table.
pub(crate) struct Palette {
    rgb: Vec<[u8; 3]>,
    lut: Vec<u8>,
}

impl Palette {
    /// A palette holding `colours` exactly, their blends with white in eighths, and 17 greys.
    pub(crate) fn new(colours: &[RGBColor]) -> Palette {
        let mut rgb: Vec<[u8; 3]> = (0..=16u32)
            .map(|k| {
                let g = (k * 255 / 16) as u8;
                [g, g, g]
            })
            .collect();
        for c in colours {
            for k in 1..=8u32 {
                let mix = |v: u8| (255 - (255 - v as u32) * k / 8) as u8;
                let p = [mix(c.0), mix(c.1), mix(c.2)];
                if !rgb.contains(&p) {
                    rgb.push(p);
                }
            }
        }
        rgb.truncate(TRANSPARENT as usize);
        let n = 1usize << BITS;
        let mut lut = vec![0u8; n * n * n];
        for (cell, slot) in lut.iter_mut().enumerate() {
            let centre = |shift: u32| {
                let level = (cell >> shift) & (n - 1);
                ((level << (8 - BITS)) + (1 << (7 - BITS))) as i32
            };
            let (r, g, b) = (centre(2 * BITS), centre(BITS), centre(0));
            *slot = nearest(&rgb, [r, g, b]);
        }
        Palette { rgb, lut }
    }

    /// The palette index of a colour.
    #[inline]
    pub(crate) fn index(&self, r: u8, g: u8, b: u8) -> u8 {
        let q = |v: u8| (v >> (8 - BITS)) as usize;
        self.lut[(q(r) << (2 * BITS)) | (q(g) << BITS) | q(b)]
    }

    /// The colour of a palette index.
    #[cfg(test)]
    pub(crate) fn colour(&self, i: u8) -> [u8; 3] {
        self.rgb.get(i as usize).copied().unwrap_or([255, 255, 255])
    }

    /// The 256-entry RGB table for the GIF header.
    fn table(&self) -> Vec<u8> {
        let mut t: Vec<u8> = self.rgb.iter().flatten().copied().collect();
        t.resize(256 * 3, 255);
        t
    }

    /// Palette indices of an RGB buffer.
    pub(crate) fn quantise(&self, rgb: &[u8], out: &mut Vec<u8>) {
        out.clear();
        out.extend(rgb.chunks_exact(3).map(|p| self.index(p[0], p[1], p[2])));
    }
}

fn nearest(palette: &[[u8; 3]], c: [i32; 3]) -> u8 {
    let d = |p: &[u8; 3]| {
        let (dr, dg, db) = (p[0] as i32 - c[0], p[1] as i32 - c[1], p[2] as i32 - c[2]);
        // Weighted towards green, as the eye is.
        3 * dr * dr + 4 * dg * dg + 2 * db * db
    };
    (0..palette.len())
        .min_by_key(|&i| d(&palette[i]))
        .unwrap_or(0) as u8
}

/// Writes frames of one size as a looping GIF, each as the rectangle that changed.
pub(crate) struct DeltaWriter<W: Write> {
    encoder: gif::Encoder<W>,
    size: (u16, u16),
    previous: Option<Vec<u8>>,
}

impl<W: Write> DeltaWriter<W> {
    pub(crate) fn new(out: W, palette: &Palette, (w, h): (u16, u16)) -> Result<Self, String> {
        let mut encoder = gif::Encoder::new(out, w, h, &palette.table()).map_err(gif_err)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
        Ok(Self {
            encoder,
            size: (w, h),
            previous: None,
        })
    }

    /// Appends a frame of palette indices shown for `delay` hundredths of a second.
    pub(crate) fn push(&mut self, indices: &[u8], delay: u16) -> Result<(), String> {
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        let frame = match &self.previous {
            None => gif::Frame {
                width: w as u16,
                height: h as u16,
                buffer: Cow::Borrowed(indices),
                delay,
                ..gif::Frame::default()
            },
            Some(prev) => delta_frame(prev, indices, w, delay),
        };
        self.encoder.write_frame(&frame).map_err(gif_err)?;
        match &mut self.previous {
            Some(p) => p.copy_from_slice(indices),
            None => self.previous = Some(indices.to_vec()),
        }
        Ok(())
    }

    /// Writes the trailer and hands the writer back.
    pub(crate) fn finish(self) -> Result<W, String> {
        self.encoder.into_inner().map_err(gif_err)
    }
}

/// The changed rectangle of `next` against `prev` (rows of `w` pixels), unchanged pixels
/// transparent; a single transparent pixel when nothing changed.
fn delta_frame<'a>(prev: &[u8], next: &[u8], w: usize, delay: u16) -> gif::Frame<'a> {
    let h = next.len() / w;
    let (mut x0, mut x1, mut y0, mut y1) = (w, 0, h, 0);
    for y in 0..h {
        let (a, b) = (&prev[y * w..(y + 1) * w], &next[y * w..(y + 1) * w]);
        if a == b {
            continue;
        }
        let first = a.iter().zip(b).position(|(p, q)| p != q).unwrap_or(0);
        let last = w
            - 1
            - a.iter()
                .rev()
                .zip(b.iter().rev())
                .position(|(p, q)| p != q)
                .unwrap_or(0);
        (x0, x1, y0, y1) = (x0.min(first), x1.max(last), y0.min(y), y1.max(y));
    }
    let mut f = gif::Frame {
        delay,
        transparent: Some(TRANSPARENT),
        dispose: gif::DisposalMethod::Keep,
        ..gif::Frame::default()
    };
    if x0 > x1 {
        (f.width, f.height, f.buffer) = (1, 1, Cow::Owned(vec![TRANSPARENT]));
        return f;
    }
    let mut buf = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (p, q) = (prev[y * w + x], next[y * w + x]);
            buf.push(if p == q { TRANSPARENT } else { q });
        }
    }
    (f.left, f.top) = (x0 as u16, y0 as u16);
    (f.width, f.height) = ((x1 - x0 + 1) as u16, (y1 - y0 + 1) as u16);
    f.buffer = Cow::Owned(buf);
    f
}

fn gif_err(e: gif::EncodingError) -> String {
    format!("GIF encoding: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_holds_its_colours_exactly() {
        let c = RGBColor(200, 0, 170);
        let p = Palette::new(&[c, RGBColor(31, 100, 200)]);
        assert_eq!(p.colour(p.index(200, 0, 170)), [200, 0, 170]);
        assert_eq!(p.colour(p.index(255, 255, 255)), [255, 255, 255]);
        assert_eq!(p.colour(p.index(0, 0, 0)), [0, 0, 0]);
        assert_eq!(p.colour(p.index(31, 100, 200)), [31, 100, 200]);
        assert!(p.rgb.len() < TRANSPARENT as usize);
    }

    #[test]
    fn a_delta_frame_is_the_changed_rectangle() {
        let prev = vec![1u8; 20];
        let mut next = prev.clone();
        next[6] = 3; // (1, 1) in rows of 5
        next[13] = 4; // (3, 2)
        let f = delta_frame(&prev, &next, 5, 5);
        assert_eq!((f.left, f.top, f.width, f.height), (1, 1, 3, 2));
        assert_eq!(&f.buffer[..], &[3, 255, 255, 255, 255, 4]);
        let same = delta_frame(&prev, &prev, 5, 5);
        assert_eq!((same.width, same.height), (1, 1));
    }
}
