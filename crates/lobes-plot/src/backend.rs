//! The drawing backend: plotters' RGB bitmap backend with its own text layout.
//!
//! Plotters' `ab_glyph` text drops each glyph's left side bearing and puts the baseline at half
//! the font size, which spaces letters unevenly ("Ph ong"). This backend forwards every shape to
//! [`BitMapBackend`] and lays text out itself with `ab_glyph`: pen advance plus kerning, each glyph
//! at its own bounds, baseline at the font's ascent. All text uses the embedded Ubuntu Light.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind};
use std::sync::OnceLock;

/// The embedded font, parsed once.
pub fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    // The bytes are a font shipped inside `epaint_default_fonts`; failing to parse them is a build
    // defect, which `super::draw::fonts` reports as an error before anything is drawn.
    FONT.get_or_init(|| FontRef::try_from_slice(epaint_default_fonts::UBUNTU_LIGHT).expect("embedded font parses"))
}

/// Whether the embedded font parses (checked before the first drawing).
pub fn font_ok() -> bool {
    FontRef::try_from_slice(epaint_default_fonts::UBUNTU_LIGHT).is_ok()
}

/// Pen positions of each glyph of `text`, the advance width and the (ascent, descent) in pixels.
fn layout(text: &str, size: f32) -> (Vec<(ab_glyph::GlyphId, f32)>, f32, f32, f32) {
    let f = font().as_scaled(PxScale::from(size));
    let mut pen = 0.0;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        glyphs.push((id, pen));
        pen += f.h_advance(id);
        prev = Some(id);
    }
    (glyphs, pen, f.ascent(), f.descent())
}

/// The advance width of `text` at `size` pixels, as drawn (no drawing area needed).
pub fn text_advance(text: &str, size: f32) -> f32 {
    layout(text, size).1
}

/// A [`BitMapBackend`] with correct text.
pub struct Backend<'a>(pub BitMapBackend<'a>);

impl DrawingBackend for Backend<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let (_, w, asc, desc) = layout(text, style.size() as f32);
        Ok((w.ceil() as u32, (asc - desc).ceil() as u32))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let size = style.size() as f32;
        let (glyphs, width, asc, desc) = layout(text, size);
        let height = asc - desc;
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let f = font();
        let scale = PxScale::from(size);
        let mut pixels = Vec::new();
        for (id, x) in glyphs {
            let g = id.with_scale_and_position(scale, point(x + dx, asc + dy));
            if let Some(outline) = f.outline_glyph(g) {
                let b = outline.px_bounds();
                outline.draw(|gx, gy, coverage| {
                    if coverage > 0.0 {
                        pixels.push((b.min.x as i32 + gx as i32, b.min.y as i32 + gy as i32, coverage));
                    }
                });
            }
        }
        for (x, y, coverage) in pixels {
            let (x, y) = trans.transform(x, y);
            // A slight gamma on the coverage keeps the light typeface readable at small sizes.
            let alpha = color.alpha * (coverage.min(1.0) as f64).powf(0.75);
            self.0.draw_pixel((pos.0 + x, pos.1 + y), BackendColor { alpha, rgb: color.rgb })?;
        }
        Ok(())
    }
}
