//! Drawing helpers shared by the figure, the thumbnails and the contact sheet: the embedded fonts,
//! colours, the colour map, tick values, number formatting and PNG encoding.

use super::backend::{Backend, font_ok};
use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontFamily, FontStyle, register_font};
use std::sync::OnceLock;

/// A drawing area over an RGB buffer, in pixel coordinates.
pub type Area<'a> = DrawingArea<Backend<'a>, Shift>;

/// The font family every label uses: Ubuntu (Light), embedded from `epaint_default_fonts`, so no
/// system font is needed.
const SANS: &str = "lobes-sans";

/// Registers the embedded fonts (once per process).
pub fn fonts() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        // Also under plotters' default family name, for any style left at its default.
        font_ok()
            && [SANS, "sans-serif"]
                .iter()
                .all(|name| register_font(name, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT).is_ok())
    });
    if ok { Ok(()) } else { bail!("the embedded font could not be loaded") }
}

/// A text style of `size` pixels, anchored at (h, v).
pub fn text(size: f64, color: RGBColor, h: HPos, v: VPos) -> TextStyle<'static> {
    FontDesc::new(FontFamily::Name(SANS), size, FontStyle::Normal).color(&color).pos(Pos::new(h, v))
}

/// Black text anchored at its top-left corner.
pub fn label(size: f64) -> TextStyle<'static> {
    text(size, INK, HPos::Left, VPos::Top)
}

/// Width of `s` in pixels at `size`.
pub fn text_width(area: &Area, s: &str, size: f64) -> i32 {
    area.estimate_text_size(s, &label(size)).map(|(w, _)| w as i32).unwrap_or((s.len() as f64 * size * 0.5) as i32)
}

/// Plotters' errors carry the backend type; this turns them into plain messages.
pub fn de<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

pub const INK: RGBColor = RGBColor(20, 20, 20);
pub const MUTED: RGBColor = RGBColor(90, 90, 90);
pub const GRID: RGBColor = RGBColor(215, 215, 215);
pub const PAPER: RGBColor = RGBColor(255, 255, 255);
/// Below-horizon pixels of the half/difference slice: a neutral grey that the colour map avoids.
pub const BELOW_HORIZON: RGBColor = RGBColor(160, 160, 160);
/// The incident direction.
pub const INCIDENT: RGBColor = RGBColor(230, 120, 0);
/// The single curve of a grey material (all channels equal); distinct from the black mirror line.
pub const GREY_CURVE: RGBColor = RGBColor(110, 50, 170);
/// Curve colours for the R, G and B channels.
pub const CHANNELS: [RGBColor; 3] = [RGBColor(215, 35, 35), RGBColor(20, 150, 50), RGBColor(35, 75, 215)];

/// The viridis colour map (Smith & van der Walt), 11 stops, linearly interpolated; `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 11] = [
        (68, 1, 84),
        (72, 36, 117),
        (65, 68, 135),
        (53, 95, 141),
        (42, 120, 142),
        (33, 145, 140),
        (34, 168, 132),
        (68, 191, 112),
        (122, 209, 81),
        (189, 223, 38),
        (253, 231, 37),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * 10.0;
    let k = (t.floor() as usize).min(9);
    let u = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * u).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Scales a colour's brightness by `s` in [0, 1].
pub fn shade(c: RGBColor, s: f64) -> RGBColor {
    let m = |x: u8| (x as f64 * s).round().clamp(0.0, 255.0) as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

/// A "nice" upper bound >= `x` (1, 2 or 5 times a power of ten) and a ring step dividing it.
pub fn nice_scale(x: f64) -> (f64, f64) {
    if !(x > 0.0 && x.is_finite()) {
        return (1.0, 0.25);
    }
    let e = 10f64.powf(x.log10().floor());
    let m = x / e;
    let (top, step) = if m <= 1.0 + 1e-9 {
        (1.0, 0.25)
    } else if m <= 2.0 {
        (2.0, 0.5)
    } else if m <= 5.0 {
        (5.0, 1.0)
    } else {
        (10.0, 2.5)
    };
    (top * e, step * e)
}

/// A short, readable number: 3 significant digits, scientific notation outside [1e-3, 1e4).
pub fn num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
    } else {
        // 3 significant digits, trailing zeros dropped: 5e-4, 1.5e6.
        let s = format!("{v:.2e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            _ => s,
        }
    }
}

/// An angle in degrees for labels: integers without decimals.
pub fn deg(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 { format!("{}°", v.round()) } else { format!("{}°", num(v)) }
}

/// Image size in pixels, parsed from `WxH`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    pub w: u32,
    pub h: u32,
}

/// Smallest and largest accepted figure dimensions.
pub const MIN_SIZE: (u32, u32) = (400, 300);
pub const MAX_SIDE: u32 = 8192;

impl std::str::FromStr for Size {
    type Err = String;
    fn from_str(s: &str) -> Result<Size, String> {
        let bad = || format!("expected WIDTHxHEIGHT in pixels such as 1600x1200, got {s:?}");
        let (w, h) = s.trim().split_once(['x', 'X']).ok_or_else(bad)?;
        let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
        if w < MIN_SIZE.0 || h < MIN_SIZE.1 || w > MAX_SIDE || h > MAX_SIDE {
            return Err(format!(
                "size {w}x{h} is out of range: width {}..={MAX_SIDE}, height {}..={MAX_SIDE}",
                MIN_SIZE.0, MIN_SIZE.1
            ));
        }
        Ok(Size { w, h })
    }
}

/// An RGB8 canvas.
pub struct Canvas {
    pub size: Size,
    pub rgb: Vec<u8>,
}

impl Canvas {
    pub fn new(size: Size) -> Canvas {
        Canvas { size, rgb: vec![255; size.w as usize * size.h as usize * 3] }
    }

    /// A drawing area over the whole canvas.
    pub fn area(&mut self) -> Area<'_> {
        Backend(BitMapBackend::with_buffer(&mut self.rgb, (self.size.w, self.size.h))).into_drawing_area()
    }

    /// Copies `src` into this canvas with its top-left corner at (x, y), clipped.
    pub fn blit(&mut self, src: &Canvas, x: i64, y: i64) {
        let (w, h) = (self.size.w as i64, self.size.h as i64);
        for sy in 0..src.size.h as i64 {
            let ty = y + sy;
            if ty < 0 || ty >= h {
                continue;
            }
            let x0 = x.max(0);
            let x1 = (x + src.size.w as i64).min(w);
            if x0 >= x1 {
                continue;
            }
            let s = ((sy * src.size.w as i64 + (x0 - x)) * 3) as usize;
            let t = ((ty * w + x0) * 3) as usize;
            let n = ((x1 - x0) * 3) as usize;
            self.rgb[t..t + n].copy_from_slice(&src.rgb[s..s + n]);
        }
    }

    /// The canvas as PNG bytes (RGB8, maximum compression).
    pub fn png(&self) -> Result<Vec<u8>> {
        use image::codecs::png::{CompressionType, FilterType, PngEncoder};
        use image::{ExtendedColorType, ImageEncoder};
        let mut out = Vec::new();
        PngEncoder::new_with_quality(&mut out, CompressionType::Best, FilterType::Adaptive)
            .write_image(&self.rgb, self.size.w, self.size.h, ExtendedColorType::Rgb8)
            .context("encoding the PNG")?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_are_bounded() {
        assert_eq!("1600x1200".parse::<Size>(), Ok(Size { w: 1600, h: 1200 }));
        assert!("10x10".parse::<Size>().unwrap_err().contains("out of range"));
        assert!("big".parse::<Size>().unwrap_err().contains("WIDTHxHEIGHT"));
    }

    #[test]
    fn nice_numbers() {
        assert_eq!(nice_scale(0.43), (0.5, 0.1));
        assert_eq!(nice_scale(3.0), (5.0, 1.0));
        assert_eq!(num(0.12345), "0.123");
        assert_eq!(num(12.0), "12");
        assert_eq!(num(123456.0), "1.23e5");
        assert_eq!(num(5e-4), "5e-4");
        assert_eq!(num(1.5e6), "1.5e6");
        assert_eq!(deg(45.0), "45°");
    }
}
