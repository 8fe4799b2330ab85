//! Draws the figures of docs/fur.md: for each parameter of Goldman's fake fur, one PNG with a row
//! of five renders of the same furry ball, each labelled with its value.
//!
//! ```text
//! cargo run --release -p lobes-render --example fur-figures -- [OUT_DIR]   (default docs/img/fur)
//! ```
//!
//! Every render is the scene [`scene_text`] with one material setting changed from [`BASE`]: a unit
//! sphere with its pole up, hair combed down the meridians (the uv tangent turned by -90 degrees),
//! lit by a key point light from the right and a little behind, so that the lit side runs from
//! facing the light to grazing at the terminator, and a dim fill light near the camera.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use lobes_render::render::render;
use lobes_render::scene_file;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Side of one render, in pixels.
const PANEL: u32 = 128;
/// Space between panels and around the row.
const GAP: u32 = 4;
/// Height of the label strip under each panel.
const LABEL: u32 = 20;
const FONT_SIZE: f32 = 14.0;
const BACKGROUND: [u8; 3] = [24, 24, 27];
const INK: [f32; 3] = [0.86, 0.86, 0.84];

/// The material every panel starts from, as `key = value` TOML pairs: brownish hair over a
/// pinkish Lambert skin, with a coverage D l (rb + rt) / 2 = 120 x 1 x 0.0075 = 0.9, so that the
/// skin shows through where the hair is seen end-on and hides it toward the rim.
const BASE: &[(&str, &str)] = &[
    ("skin", "{ model = \"lambert\", albedo = [0.55, 0.36, 0.33] }"),
    ("kd", "[0.45, 0.28, 0.14]"),
    ("ks", "[0.3, 0.28, 0.25]"),
    ("exponent", "20"),
    ("rho_reflect", "1"),
    ("rho_transmit", "0.4"),
    ("rho_surface", "0.7"),
    ("theta_min", "20"),
    ("theta_max", "85"),
    ("density", "120"),
    ("hair_length", "1"),
    ("radius_base", "0.01"),
    ("radius_top", "0.005"),
    ("hair_shadow", "0.5"),
    ("hair_elevation", "20"),
];

/// The skin row's density: a third of [`BASE`]'s, so that more of the skin shows.
const SKIN_ROW_DENSITY: &str = "40";

/// One figure: its file stem and five (label, settings) panels; each panel's settings replace
/// those keys of [`BASE`].
struct Row {
    stem: &'static str,
    panels: Vec<(String, Vec<(&'static str, String)>)>,
}

/// A row that sets one key to five values, labelled `key = value`.
fn sweep(stem: &'static str, key: &'static str, values: &[&str]) -> Row {
    Row { stem, panels: values.iter().map(|v| (format!("{key} = {v}"), vec![(key, v.to_string())])).collect() }
}

/// A row of grey RGB values [v, v, v] for `key`.
fn grey_sweep(key: &'static str, values: &[&str]) -> Row {
    Row {
        stem: key,
        panels: values.iter().map(|v| (format!("{key} = {v}"), vec![(key, format!("[{v}, {v}, {v}]"))])).collect(),
    }
}

fn rows() -> Vec<Row> {
    let pairs =
        |stem, (ka, kb): (&'static str, &'static str), label: fn(&str, &str) -> String, values: &[(&str, &str)]| Row {
            stem,
            panels: values.iter().map(|(a, b)| (label(a, b), vec![(ka, a.to_string()), (kb, b.to_string())])).collect(),
        };
    vec![
        grey_sweep("kd", &["0", "0.1", "0.25", "0.5", "1"]),
        grey_sweep("ks", &["0", "0.1", "0.3", "0.6", "1.2"]),
        sweep("exponent", "exponent", &["2", "8", "20", "60", "200"]),
        sweep("rho_reflect", "rho_reflect", &["0", "0.25", "0.5", "0.75", "1"]),
        sweep("rho_transmit", "rho_transmit", &["0", "0.25", "0.5", "0.75", "1"]),
        sweep("rho_surface", "rho_surface", &["0", "0.25", "0.5", "0.75", "1"]),
        pairs(
            "theta",
            ("theta_min", "theta_max"),
            |a, b| format!("θ {a}° to {b}°"),
            &[("0", "30"), ("0", "60"), ("20", "85"), ("50", "90"), ("75", "90")],
        ),
        sweep("density", "density", &["0", "20", "60", "200", "1000"]),
        sweep("hair_length", "hair_length", &["0.1", "0.3", "1", "3", "10"]),
        pairs(
            "radii",
            ("radius_base", "radius_top"),
            |a, b| format!("r {a} / {b}"),
            &[("0.002", "0"), ("0.005", "0.002"), ("0.01", "0.005"), ("0.02", "0.01"), ("0.05", "0.05")],
        ),
        sweep("hair_shadow", "hair_shadow", &["0", "0.25", "0.5", "0.75", "1"]),
        sweep("hair_elevation", "hair_elevation", &["0", "20", "45", "70", "90"]),
        Row {
            stem: "skin",
            panels: [
                ("black Lambert", "{ model = \"lambert\", albedo = 0 }"),
                ("white Lambert", "{ model = \"lambert\", albedo = 0.9 }"),
                ("preset skin", "\"skin\""),
                ("green plastic", "\"blinn_plastic\""),
                ("brushed aluminium", "\"brushed_aluminium\""),
            ]
            .iter()
            .map(|(label, skin)| {
                (label.to_string(), vec![("skin", skin.to_string()), ("density", SKIN_ROW_DENSITY.into())])
            })
            .collect(),
        },
    ]
}

/// The inline TOML table of [`BASE`] with `changes` applied.
fn material(changes: &[(&'static str, String)]) -> String {
    let fields: Vec<String> = BASE
        .iter()
        .map(|(k, v)| {
            let v = changes.iter().find(|(c, _)| c == k).map_or(*v, |(_, c)| c.as_str());
            format!("{k} = {v}")
        })
        .collect();
    format!("{{ model = \"fakefur\", {} }}", fields.join(", "))
}

/// The figures' scene: [`PANEL`]-pixel square, 32 samples per pixel (only the pixel filter is
/// sampled: point lights need no more), the ball 4 units from the camera. The key light is 5
/// units away, up 30 degrees and 95 degrees around from the camera to the right (a little
/// behind the ball, so its terminator crosses the visible side); a dim fill light from the
/// camera's upper left shows the rest of the ball with the light near the view.
fn scene_text(material: &str) -> String {
    format!(
        r#"
[film]
width = {PANEL}
height = {PANEL}
filter = "gaussian"
exposure = 0.4
[render]
spp = 32
integrator = "direct"
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
fov = 36
[[lights]]
type = "point"
position = [4.31, 2.5, -0.38]
intensity = 60
[[lights]]
type = "point"
position = [-2.37, 1.0, 4.1]
intensity = 7
[[shapes]]
type = "sphere"
rotate = {{ axis = [1, 0, 0], angle = -90 }}
tangent = "uv"
tangent_rotation = -90
material = {material}
"#
    )
}

/// An 8-bit RGB image.
struct Canvas {
    width: u32,
    height: u32,
    px: Vec<[u8; 3]>,
}

impl Canvas {
    fn new(width: u32, height: u32) -> Canvas {
        Canvas { width, height, px: vec![BACKGROUND; (width * height) as usize] }
    }

    fn blit(&mut self, x0: u32, y0: u32, w: u32, h: u32, rgb: &[u8]) {
        for y in 0..h {
            for x in 0..w {
                let i = ((y * w + x) * 3) as usize;
                self.px[((y0 + y) * self.width + x0 + x) as usize] = [rgb[i], rgb[i + 1], rgb[i + 2]];
            }
        }
    }

    fn blend(&mut self, x: i64, y: i64, c: [f32; 3], alpha: f32) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let p = &mut self.px[(y as u32 * self.width + x as u32) as usize];
        let a = alpha.clamp(0.0, 1.0);
        for k in 0..3 {
            p[k] = (p[k] as f32 * (1.0 - a) + c[k] * 255.0 * a).round() as u8;
        }
    }

    /// `text` centred on `centre_x`, its baseline at `baseline`, in the embedded Ubuntu Light
    /// (pen advance plus kerning, each glyph drawn at its own pixel bounds).
    fn text(&mut self, font: &FontRef, text: &str, centre_x: f32, baseline: f32) {
        let scale = PxScale::from(FONT_SIZE);
        let f = font.as_scaled(scale);
        let mut pen = 0.0;
        let mut prev = None;
        let mut glyphs = Vec::new();
        for c in text.chars() {
            let id = f.glyph_id(c);
            if let Some(p) = prev {
                pen += f.kern(p, id);
            }
            glyphs.push((id, pen));
            pen += f.h_advance(id);
            prev = Some(id);
        }
        let x0 = (centre_x - 0.5 * pen).round();
        for (id, x) in glyphs {
            let glyph = id.with_scale_and_position(scale, point(x0 + x, baseline));
            if let Some(outline) = font.outline_glyph(glyph) {
                let b = outline.px_bounds();
                outline.draw(|gx, gy, c| self.blend(b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64, INK, c));
            }
        }
    }

    fn save(&self, path: &Path) -> Result<(), String> {
        let bytes: Vec<u8> = self.px.iter().flatten().copied().collect();
        let mut png = Vec::new();
        PngEncoder::new_with_quality(&mut png, CompressionType::Best, FilterType::Adaptive)
            .write_image(&bytes, self.width, self.height, image::ExtendedColorType::Rgb8)
            .map_err(|e| format!("cannot encode {}: {e}", path.display()))?;
        lobes::io::write_bytes_atomic(path, &png).map_err(|e| e.to_string())
    }
}

/// Renders one row and writes `<out>/<stem>.png`.
fn draw_row(row: &Row, font: &FontRef, out: &Path) -> Result<(), String> {
    let n = row.panels.len() as u32;
    let mut canvas = Canvas::new(n * PANEL + (n + 1) * GAP, PANEL + LABEL + 2 * GAP);
    for (i, (label, changes)) in row.panels.iter().enumerate() {
        let text = scene_text(&material(changes));
        let scene = scene_file::from_str(&text, &format!("{} panel {i}", row.stem), Path::new("."))
            .map_err(|e| format!("{e}\n{text}"))?;
        let r = render(&scene, &|_, _| {}, &AtomicBool::new(false));
        if r.stats.bad_samples > 0 {
            return Err(format!("{} panel {i}: {} NaN or infinite samples", row.stem, r.stats.bad_samples));
        }
        let x0 = GAP + i as u32 * (PANEL + GAP);
        canvas.blit(x0, GAP, PANEL, PANEL, &r.image.to_srgb8(scene.film.exposure));
        canvas.text(font, label, (x0 + PANEL / 2) as f32, (GAP + PANEL + LABEL - 5) as f32);
    }
    canvas.save(&out.join(format!("{}.png", row.stem)))
}

fn main() {
    let out = std::env::args().nth(1).map(PathBuf::from).unwrap_or_else(|| PathBuf::from("docs/img/fur"));
    let run = || -> Result<(), String> {
        std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
        let font = FontRef::try_from_slice(epaint_default_fonts::UBUNTU_LIGHT)
            .map_err(|e| format!("the embedded font does not parse: {e}"))?;
        let t = Instant::now();
        for row in rows() {
            draw_row(&row, &font, &out)?;
            println!("{}", out.join(format!("{}.png", row.stem)).display());
        }
        println!("{:.1} s", t.elapsed().as_secs_f64());
        Ok(())
    };
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
