//! The rendered side of the gallery: each preset's labelled page (`DIR/<preset>.png`: the renders
//! with the preset's name, model and parameters) and the contact sheet of every preset's renders
//! (`DIR/contact-sheet.png`, the picture the README shows).

use super::super::backend::text_advance;
use super::super::draw::*;
use super::studio::{BACKGROUND_EXPOSURE, Render, Shot, Studio};
use anyhow::Result;
use image::imageops::{FilterType, resize};
use image::{ImageBuffer, Rgb};
use lobes::params::{Kind, Param};
use lobes::presets::Preset;
use lobes_render::film::Image;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use serde_json::Value;

/// What one preset's renders produced.
pub struct Shown {
    /// The sphere, then the disc for an anisotropic preset.
    pub renders: Vec<Render>,
}

impl Shown {
    pub fn anisotropic(&self) -> bool {
        self.renders.iter().any(|r| r.shot == Shot::Disc)
    }

    /// "sphere EV +1.2, disc EV -0.3".
    pub fn exposures(&self) -> String {
        self.renders.iter().map(|r| format!("{} {}", r.shot.name(), ev(r.exposure))).collect::<Vec<_>>().join(", ")
    }
}

/// An exposure in stops, signed, one decimal.
pub fn ev(stops: f32) -> String {
    format!("EV {stops:+.1}")
}

/// A render, exposed ([`Render::exposed`]), as an sRGB canvas of its own size.
pub fn render_canvas(r: &Render) -> Canvas {
    srgb(&r.exposed())
}

/// An exposed linear image as sRGB, clipped at 1.
fn srgb(image: &Image) -> Canvas {
    Canvas { size: Size { w: image.width, h: image.height }, rgb: image.to_srgb8(0.0) }
}

/// A render, exposed and scaled to `side` x `side` (in linear values, with a triangle filter as
/// wide as the scale, so every source pixel counts).
fn thumbnail(r: &Render, side: u32) -> Canvas {
    let img = r.exposed();
    if img.width == side && img.height == side {
        return srgb(&img);
    }
    let flat: Vec<f32> = img.pixels.iter().flat_map(|p| p.to_array()).collect();
    let src: ImageBuffer<Rgb<f32>, Vec<f32>> =
        ImageBuffer::from_raw(img.width, img.height, flat).expect("the image holds width x height RGB pixels");
    let small = resize(&src, side, side, FilterType::Triangle);
    let pixels = small.pixels().map(|p| glam::Vec3::from_array(p.0)).collect();
    srgb(&Image { width: side, height: side, pixels })
}

/// Margin and gap of the pages, pixels.
const PAGE_MARGIN: u32 = 16;
/// Narrowest page: room for a line of parameters even under tiny renders.
const PAGE_MIN_WIDTH: u32 = 600;
const PAGE_TITLE: f64 = 24.0;
const PAGE_TEXT: f64 = 14.0;
const PAGE_SMALL: f64 = 12.5;

/// `DIR/<preset>.png`: the preset's name and model above its renders (sphere left, disc right, or
/// a note where the preset is isotropic), each captioned with its tangent field and exposure, and
/// the material's parameters and the render settings under them.
pub fn page(p: &Preset, shown: &Shown, studio: &Studio) -> Result<Canvas> {
    let s = studio.size;
    let m = PAGE_MARGIN;
    let pair = 2 * s + m;
    let w = (pair + 2 * m).max(PAGE_MIN_WIDTH);
    let text_w = (w - 2 * m) as f32;
    let info = lobes::material::model_info(p.value["model"].as_str().unwrap_or_default());
    let model = info.map_or_else(|| "?".to_string(), |i| format!("{} — {}", i.name, i.title));
    let params = wrap(&key_params(&p.value).join(",  "), PAGE_TEXT, text_w);
    let settings = wrap(
        &format!(
            "studio environment + one point light, direct lighting (MIS), {s} x {s} px, {} spp, seed fixed; \
             exposure automatic per render ({}), backdrop at EV {BACKGROUND_EXPOSURE}",
            studio.spp,
            Studio::exposure_rule()
        ),
        PAGE_SMALL,
        text_w,
    );
    let line = |size: f64| (size * 1.45).ceil() as u32;
    let top = m + line(PAGE_TITLE) + line(PAGE_TEXT) + 6;
    let captions = line(PAGE_SMALL) + 8;
    let h =
        top + s + captions + params.len() as u32 * line(PAGE_TEXT) + 6 + settings.len() as u32 * line(PAGE_SMALL) + m;
    let mut c = Canvas::new(Size { w, h });
    let x0 = (w - pair) / 2;
    let slot = |k: u32| x0 + k * (s + m);
    for (k, r) in shown.renders.iter().enumerate() {
        c.blit(&render_canvas(r), slot(k as u32) as i64, top as i64);
    }
    {
        let area = c.area();
        let (mi, top_i, si) = (m as i32, top as i32, s as i32);
        area.draw_text(&p.name, &label(PAGE_TITLE), (mi, mi)).map_err(de)?;
        area.draw_text(&model, &text(PAGE_TEXT, MUTED, HPos::Left, VPos::Top), (mi, mi + line(PAGE_TITLE) as i32))
            .map_err(de)?;
        let caption_y = top_i + si + 6;
        for (k, r) in shown.renders.iter().enumerate() {
            let field = match r.shot {
                Shot::Sphere => "sphere, uv tangents",
                Shot::Disc => "disc, concentric tangents",
            };
            let cx = (slot(k as u32) + s / 2) as i32;
            area.draw_text(
                &format!("{field}, {}", ev(r.exposure)),
                &text(PAGE_SMALL, MUTED, HPos::Center, VPos::Top),
                (cx, caption_y),
            )
            .map_err(de)?;
        }
        if !shown.anisotropic() {
            let (x, y) = (slot(1) as i32, top_i);
            area.draw(&Rectangle::new([(x, y), (x + si, y + si)], GRID.stroke_width(1))).map_err(de)?;
            for (j, t) in ["isotropic: f does not change under", "rotations about the normal, so no", "brushed disc"]
                .iter()
                .enumerate()
            {
                area.draw_text(
                    t,
                    &text(PAGE_SMALL, MUTED, HPos::Center, VPos::Center),
                    (x + si / 2, y + si / 2 + (j as i32 - 1) * line(PAGE_SMALL) as i32),
                )
                .map_err(de)?;
            }
        }
        let mut y = caption_y + captions as i32;
        for l in &params {
            area.draw_text(l, &label(PAGE_TEXT), (mi, y)).map_err(de)?;
            y += line(PAGE_TEXT) as i32;
        }
        y += 6;
        for l in &settings {
            area.draw_text(l, &text(PAGE_SMALL, MUTED, HPos::Left, VPos::Top), (mi, y)).map_err(de)?;
            y += line(PAGE_SMALL) as i32;
        }
        area.present().map_err(de)?;
    }
    Ok(c)
}

/// Largest side of a contact-sheet thumbnail; larger renders are scaled down to it.
const SHEET_THUMB: u32 = 200;
/// Renders per contact-sheet row: four anisotropic presets (sphere and disc), or more presets
/// where some are isotropic (sphere only).
const SHEET_ROW_RENDERS: usize = 8;
const SHEET_GAP: u32 = 18;
/// Gap between a cell's sphere and disc.
const PAIR_GAP: u32 = 4;
/// Narrowest cell: room for a preset's name under tiny renders.
const CELL_MIN_WIDTH: u32 = 200;
/// Height of the title band and of the labels under each cell.
const SHEET_HEADER: u32 = 84;
const CELL_LABEL: u32 = 46;

/// Where each preset's cell goes: (x, y, width), filling rows of [`SHEET_ROW_RENDERS`] renders
/// in order (a failed preset takes one render's place), and the sheet's size.
fn layout(results: &[Result<Shown>], thumb: u32) -> (Vec<(u32, u32, u32)>, Size) {
    let g = SHEET_GAP;
    let (mut cells, mut x, mut y, mut used, mut width) = (Vec::new(), g, SHEET_HEADER, 0, 0);
    for r in results {
        let k = r.as_ref().map_or(1, |s| s.renders.len());
        if used > 0 && used + k > SHEET_ROW_RENDERS {
            (x, y, used) = (g, y + thumb + CELL_LABEL + g, 0);
        }
        let w = (k as u32 * thumb + (k as u32 - 1) * PAIR_GAP).max(CELL_MIN_WIDTH);
        cells.push((x, y, w));
        x += w + g;
        used += k;
        width = width.max(x);
    }
    let height = if cells.is_empty() { y } else { y + thumb + CELL_LABEL + g / 2 };
    (cells, Size { w: width.max(CELL_MIN_WIDTH + 2 * g), h: height })
}

/// `DIR/contact-sheet.png`: a titled grid of every preset's renders (sphere, then disc where the
/// preset is anisotropic) with its name, model and exposures; a preset that failed says so in its
/// cell.
pub fn contact_sheet(presets: &[Preset], results: &[Result<Shown>], studio: &Studio) -> Result<Canvas> {
    let t = studio.size.min(SHEET_THUMB);
    let (cells, size) = layout(results, t);
    let mut sheet = Canvas::new(size);
    for (r, &(x, y, w)) in results.iter().zip(&cells) {
        if let Ok(shown) = r {
            let k = shown.renders.len() as u32;
            let x0 = x + (w - (k * t + (k - 1) * PAIR_GAP)) / 2;
            for (j, render) in shown.renders.iter().enumerate() {
                sheet.blit(&thumbnail(render, t), (x0 + j as u32 * (t + PAIR_GAP)) as i64, y as i64);
            }
        }
    }
    {
        let area = sheet.area();
        let gi = SHEET_GAP as i32;
        area.draw_text(
            "lobes gallery: every preset on a sphere; anisotropic ones also on a disc brushed in circles",
            &label(26.0),
            (gi, 14),
        )
        .map_err(de)?;
        area.draw_text(
            &format!(
                "Studio environment + one point light, direct lighting with MIS, {s} x {s} px at {} spp. \
                 Exposure set per render from its own luminance ({}), shown as EV; backdrop at EV {BACKGROUND_EXPOSURE}.",
                studio.spp,
                Studio::exposure_rule(),
                s = studio.size
            ),
            &text(15.0, MUTED, HPos::Left, VPos::Top),
            (gi, 52),
        )
        .map_err(de)?;
        for ((p, r), &(x, y, w)) in presets.iter().zip(results).zip(&cells) {
            let (cx, ty) = ((x + w / 2) as i32, (y + t + 6) as i32);
            let model = p.value["model"].as_str().unwrap_or("?");
            let (sub, color) = match r {
                Ok(shown) => (format!("{model};  {}", shown.exposures()), MUTED),
                Err(_) => (format!("{model}: FAILED (see index.md)"), RGBColor(200, 0, 0)),
            };
            area.draw_text(&p.name, &text(17.0, INK, HPos::Center, VPos::Top), (cx, ty)).map_err(de)?;
            area.draw_text(&sub, &text(12.5, color, HPos::Center, VPos::Top), (cx, ty + 22)).map_err(de)?;
        }
        area.present().map_err(de)?;
    }
    Ok(sheet)
}

/// The preset's parameters as "name value" items, in the order of the model's parameter table
/// (the table `lobes list` prints), only those the preset sets.
pub fn key_params(value: &Value) -> Vec<String> {
    let Some(info) = value["model"].as_str().and_then(lobes::material::model_info) else {
        return Vec::new();
    };
    items(info.params, value)
}

fn items(params: &[Param], value: &Value) -> Vec<String> {
    params
        .iter()
        .filter(|p| p.name != "model")
        .filter_map(|p| value.get(p.name).map(|v| format!("{} {}", p.name, show(p, v))))
        .collect()
}

/// One parameter's value: a number, an RGB triple (one number when its channels are equal), a
/// word, or for a list (Lafortune's lobes) each entry's own items in brackets.
fn show(p: &Param, v: &Value) -> String {
    match (v, p.kind) {
        (Value::Number(n), _) => num(n.as_f64().unwrap_or(f64::NAN)),
        (Value::Array(a), Kind::List(rows)) => {
            a.iter().map(|e| format!("[{}]", items(rows, e).join(", "))).collect::<Vec<_>>().join(" ")
        }
        (Value::Array(a), _) => {
            let xs: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
            if xs.len() == a.len() && !xs.is_empty() && xs.iter().all(|&x| x == xs[0]) {
                num(xs[0])
            } else {
                format!(
                    "({})",
                    a.iter().map(|e| e.as_f64().map_or_else(|| e.to_string(), num)).collect::<Vec<_>>().join(", ")
                )
            }
        }
        (Value::String(s), _) => s.clone(),
        (Value::Object(_), Kind::Material) => {
            let inner = key_params(v);
            format!("{{{} {}}}", v["model"].as_str().unwrap_or("?"), inner.join(", "))
        }
        (other, _) => other.to_string(),
    }
}

/// `s` broken at spaces into lines no wider than `width` pixels at `size` (a word wider than the
/// line gets a line of its own).
fn wrap(s: &str, size: f64, width: f32) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in s.split(' ') {
        let candidate = if line.is_empty() { word.to_string() } else { format!("{line} {word}") };
        if !line.is_empty() && text_advance(&candidate, size as f32) > width {
            lines.push(std::mem::replace(&mut line, word.to_string()));
        } else {
            line = candidate;
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_follow_the_model_table() {
        let ward = lobes::presets::find("brushed_aluminium").unwrap();
        assert_eq!(
            key_params(&ward.value),
            ["diffuse 0.05", "specular (0.55, 0.56, 0.57)", "alpha_x 0.04", "alpha_y 0.22", "variant balanced"]
        );
        let lobes = serde_json::json!({"model": "lafortune", "diffuse": [0.1, 0.1, 0.1],
            "lobes": [{"cxy": -1.0, "cz": 0.95, "n": 20.0}, {"cx": -0.5, "cy": -0.4, "cz": 0.9, "n": 5.0}]});
        let got = key_params(&lobes).join("; ");
        assert_eq!(got, "diffuse 0.1; lobes [cxy -1, cz 0.95, n 20] [cx -0.5, cy -0.4, cz 0.9, n 5]");
    }

    #[test]
    fn the_sheet_fills_rows_of_eight_renders() {
        let shown = |k: usize| -> Result<Shown> {
            let r = |shot| Render {
                shot,
                image: Image::new(1, 1),
                exposure: 0.0,
                silhouette: super::super::studio::Silhouette {
                    coverage: vec![0.0],
                    background: vec![glam::Vec3::ZERO],
                },
                stats: Default::default(),
            };
            Ok(Shown { renders: [Shot::Sphere, Shot::Disc][..k].iter().map(|&s| r(s)).collect() })
        };
        // Six spheres and a pair fill the first row; the next pair starts the second.
        let results: Vec<Result<Shown>> = [1, 1, 1, 1, 1, 1, 2, 2].into_iter().map(shown).collect();
        let (cells, size) = layout(&results, 200);
        let g = SHEET_GAP;
        assert_eq!(cells[0], (g, SHEET_HEADER, 200));
        assert_eq!(cells[6], (g + 6 * (200 + g), SHEET_HEADER, 404));
        assert_eq!(cells[7], (g, SHEET_HEADER + 200 + CELL_LABEL + g, 404));
        assert_eq!(size.w, g + 6 * (200 + g) + 404 + g);
        assert_eq!(size.h, SHEET_HEADER + 2 * (200 + CELL_LABEL + g) - g / 2);
    }

    #[test]
    fn wrapping_keeps_every_word_and_the_width() {
        let s = "one two three four five six seven eight nine ten eleven twelve";
        let lines = wrap(s, 14.0, 120.0);
        assert!(lines.len() > 2, "{lines:?}");
        assert_eq!(lines.join(" "), s);
        for l in &lines[..] {
            assert!(text_advance(l, 14.0) <= 120.0 || !l.contains(' '), "{l:?} is too wide");
        }
        assert_eq!(wrap("", 14.0, 100.0), Vec::<String>::new());
    }
}
