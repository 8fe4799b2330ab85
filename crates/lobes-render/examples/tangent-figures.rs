//! Draws the figures of docs/tangents.md: each tangent source on a disc, a sphere or a square,
//! as short line segments (a dot marks the +t end; red dots are points where the field is
//! undefined).
//!
//! ```text
//! cargo run -p lobes-render --example tangent-figures -- [OUT_DIR]   (default docs/img/tangents)
//! ```

use glam::{Affine3A, Vec2, Vec3, Vec4};
use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use lobes_render::tangent::{Rotation, SurfacePoint, TangentField, TangentSource};
use lobes_render::texture::{Texture, Wrap};
use std::f32::consts::{PI, TAU};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Side of one square panel, in pixels.
const PANEL: u32 = 320;
const BACKGROUND: Vec3 = Vec3::new(0.13, 0.13, 0.15);
const SURFACE: Vec3 = Vec3::new(0.78, 0.76, 0.72);
const INK: Vec3 = Vec3::new(0.05, 0.12, 0.35);
const UNDEFINED: Vec3 = Vec3::new(0.85, 0.1, 0.1);

/// An RGB image with coverage-blended drawing.
struct Canvas {
    width: u32,
    height: u32,
    px: Vec<Vec3>,
}

impl Canvas {
    fn new(width: u32, height: u32) -> Canvas {
        Canvas { width, height, px: vec![BACKGROUND; (width * height) as usize] }
    }

    fn blend(&mut self, x: i64, y: i64, c: Vec3, alpha: f32) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height && alpha > 0.0 {
            let p = &mut self.px[(y as u32 * self.width + x as u32) as usize];
            *p = p.lerp(c, alpha.min(1.0));
        }
    }

    /// Paints every pixel whose centre `coverage` gives a non-zero weight for, with its colour.
    fn fill(&mut self, mut shade: impl FnMut(Vec2) -> Option<(Vec3, f32)>) {
        for y in 0..self.height as i64 {
            for x in 0..self.width as i64 {
                if let Some((c, a)) = shade(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)) {
                    self.blend(x, y, c, a);
                }
            }
        }
    }

    /// A segment `width` pixels wide, antialiased by the distance of each pixel centre to it.
    fn line(&mut self, a: Vec2, b: Vec2, width: f32, c: Vec3) {
        let pad = width + 1.0;
        let (lo, hi) = (a.min(b) - pad, a.max(b) + pad);
        let ab = b - a;
        for y in lo.y.floor() as i64..=hi.y.ceil() as i64 {
            for x in lo.x.floor() as i64..=hi.x.ceil() as i64 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                // The floor keeps a zero-length segment (a dot) from dividing by zero.
                let s = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
                let d = (p - (a + ab * s)).length();
                self.blend(x, y, c, (0.5 * width + 0.5 - d).clamp(0.0, 1.0));
            }
        }
    }

    fn dot(&mut self, centre: Vec2, radius: f32, c: Vec3) {
        let r = radius.ceil() as i64 + 1;
        let (cx, cy) = (centre.x.floor() as i64, centre.y.floor() as i64);
        for y in cy - r..=cy + r {
            for x in cx - r..=cx + r {
                let d = (Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - centre).length();
                self.blend(x, y, c, (radius + 0.5 - d).clamp(0.0, 1.0));
            }
        }
    }

    fn save(&self, path: &Path) -> Result<(), String> {
        let bytes: Vec<u8> =
            self.px.iter().flat_map(|p| p.to_array().map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)).collect();
        let mut png = Vec::new();
        PngEncoder::new_with_quality(&mut png, CompressionType::Best, FilterType::Adaptive)
            .write_image(&bytes, self.width, self.height, image::ExtendedColorType::Rgb8)
            .map_err(|e| format!("cannot encode {}: {e}", path.display()))?;
        lobes::io::write_bytes_atomic(path, &png).map_err(|e| e.to_string())
    }
}

/// An orthographic view: world point to pixel, with the panel's left edge at `x0`.
struct View {
    right: Vec3,
    up: Vec3,
    toward_viewer: Vec3,
    x0: f32,
    /// Pixels per world unit.
    scale: f32,
}

impl View {
    fn new(toward_viewer: Vec3, x0: f32) -> View {
        let w = toward_viewer.normalize();
        let right = Vec3::Z.cross(w).try_normalize().unwrap_or(Vec3::X);
        View { right, up: w.cross(right), toward_viewer: w, x0, scale: 0.44 * PANEL as f32 }
    }

    fn top() -> View {
        View { right: Vec3::X, up: Vec3::Y, toward_viewer: Vec3::Z, x0: 0.0, scale: 0.44 * PANEL as f32 }
    }

    fn pixel(&self, p: Vec3) -> Vec2 {
        let h = 0.5 * PANEL as f32;
        Vec2::new(self.x0 + h + p.dot(self.right) * self.scale, h - p.dot(self.up) * self.scale)
    }

    /// The world point on the plane through the origin facing the viewer, at a pixel.
    fn unproject(&self, px: Vec2) -> (f32, f32) {
        let h = 0.5 * PANEL as f32;
        ((px.x - self.x0 - h) / self.scale, (h - px.y) / self.scale)
    }
}

/// Draws the field's segment at one surface point, or a red dot where it is undefined.
fn draw_tangent(c: &mut Canvas, view: &View, field: &TangentField, sp: &SurfacePoint, length: f32) {
    let p = view.pixel(sp.p);
    match field.tangent(sp) {
        Some(t) => {
            let (a, b) = (view.pixel(sp.p - t * 0.5 * length), view.pixel(sp.p + t * 0.5 * length));
            c.line(a, b, 1.6, INK);
            c.dot(b, 1.7, INK);
        }
        None => c.dot(p, 3.5, UNDEFINED),
    }
}

/// A point of the unit disc in the z = 0 plane (normal +z), untransformed. The disc figures use
/// only sources that need no parameterisation, so dp/du and uv are left at zero.
fn disc_point(x: f32, y: f32) -> SurfacePoint {
    let p = Vec3::new(x, y, 0.0);
    SurfacePoint {
        p,
        p_object: p,
        n: Vec3::Z,
        dpdu: Vec3::ZERO,
        uv: Vec2::ZERO,
        vertex_tangent: None,
        object_to_world: Affine3A::IDENTITY,
    }
}

/// The unit disc seen from above, with the field on a square grid (the centre included).
fn disc_figure(field: &TangentField) -> Canvas {
    let mut c = Canvas::new(PANEL, PANEL);
    let view = View::top();
    let edge = 1.0 / view.scale;
    c.fill(|px| {
        let (x, y) = view.unproject(px);
        let inside = ((1.0 - x.hypot(y)) / edge + 0.5).clamp(0.0, 1.0);
        (inside > 0.0).then_some((SURFACE, inside))
    });
    let step = 0.125;
    for i in -8..=8 {
        for j in -8..=8 {
            let (x, y) = (i as f32 * step, j as f32 * step);
            if x.hypot(y) < 0.97 {
                draw_tangent(&mut c, &view, field, &disc_point(x, y), 0.8 * step);
            }
        }
    }
    c
}

/// A point of the unit sphere (object = world) with Mitsuba's parameterisation: dp/du is
/// 2 pi (-y, x, 0), the azimuthal direction about +z.
fn sphere_point(n: Vec3) -> SurfacePoint {
    let phi = n.y.atan2(n.x).rem_euclid(TAU);
    SurfacePoint {
        p: n,
        p_object: n,
        n,
        dpdu: TAU * Vec3::new(-n.y, n.x, 0.0),
        uv: Vec2::new(phi / TAU, n.z.clamp(-1.0, 1.0).acos() / PI),
        vertex_tangent: None,
        object_to_world: Affine3A::IDENTITY,
    }
}

/// The unit sphere seen from above the -y side (its +z pole visible), Lambert-shaded, with the
/// field at points spaced evenly in latitude and longitude, the pole included.
fn sphere_figure(field: &TangentField) -> Canvas {
    let mut c = Canvas::new(PANEL, PANEL);
    let view = View::new(Vec3::new(0.0, -1.0, 0.75), 0.0);
    let light = Vec3::new(-0.4, -0.5, 1.0).normalize();
    let edge = 1.0 / view.scale;
    c.fill(|px| {
        let (x, y) = view.unproject(px);
        let r2 = x * x + y * y;
        let inside = ((1.0 - r2.sqrt()) / edge + 0.5).clamp(0.0, 1.0);
        if inside <= 0.0 {
            return None;
        }
        let n = view.right * x + view.up * y + view.toward_viewer * (1.0 - r2).max(0.0).sqrt();
        Some((SURFACE * (0.35 + 0.65 * n.dot(light).max(0.0)), inside))
    });
    let mut points = vec![Vec3::Z];
    for lat in 1..12 {
        let theta = lat as f32 * PI / 12.0;
        let count = ((24.0 * theta.sin()).round() as usize).max(1);
        for k in 0..count {
            let phi = TAU * k as f32 / count as f32;
            points.push(Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
        }
    }
    // Front-facing only, and not too close to the silhouette, where segments foreshorten to dots.
    for n in points.into_iter().filter(|n| n.dot(view.toward_viewer) > 0.2) {
        draw_tangent(&mut c, &view, field, &sphere_point(n), 0.11);
    }
    c
}

/// The figure's tangent map: 64 x 64 texels whose tangent turns in waves down the image,
/// angle = 0.7 sin(4 pi v) about dp/du, encoded as R = (1 + cos) / 2, G = (1 + sin) / 2.
fn wave_map() -> Result<Texture, String> {
    let n = 64u32;
    let texels = (0..n)
        .flat_map(|y| {
            (0..n).map(move |_| {
                let v = (y as f32 + 0.5) / n as f32;
                let a = 0.7 * (2.0 * TAU * v).sin();
                Vec4::new(0.5 + 0.5 * a.cos(), 0.5 + 0.5 * a.sin(), 0.5, 1.0)
            })
        })
        .collect();
    Texture::from_texels("wave tangent map", n, n, texels).map_err(|e| e.to_string())
}

/// Left: the tangent map as an image; right: the field on the square [-1, 1]^2 (normal +z,
/// u along +x, v = 0 at the top edge as the map's top row).
fn map_figure(map: Arc<Texture>) -> Result<Canvas, String> {
    let mut c = Canvas::new(2 * PANEL, PANEL);
    let left = View::top();
    c.fill(|px| {
        let (x, y) = left.unproject(px);
        let inside = x.abs() <= 1.0 && y.abs() <= 1.0 && px.x < PANEL as f32;
        inside.then(|| (map.eval(Vec2::new((x + 1.0) / 2.0, (1.0 - y) / 2.0)).truncate(), 1.0))
    });
    let right = View { x0: PANEL as f32, ..View::top() };
    c.fill(|px| {
        let (x, y) = right.unproject(px);
        (px.x >= PANEL as f32 && x.abs() <= 1.0 && y.abs() <= 1.0).then_some((SURFACE, 1.0))
    });
    let field = TangentField::new(TangentSource::Map(map), Rotation::None).map_err(|e| e.to_string())?;
    let step = 0.125;
    for i in -7..=7 {
        for j in -7..=7 {
            let (x, y) = (i as f32 * step, j as f32 * step);
            let p = Vec3::new(x, y, 0.0);
            let sp = SurfacePoint {
                p,
                p_object: p,
                n: Vec3::Z,
                dpdu: Vec3::new(2.0, 0.0, 0.0),
                uv: Vec2::new((x + 1.0) / 2.0, (1.0 - y) / 2.0),
                vertex_tangent: None,
                object_to_world: Affine3A::IDENTITY,
            };
            draw_tangent(&mut c, &right, &field, &sp, 0.8 * step);
        }
    }
    Ok(c)
}

fn run(out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let field = |s: TangentSource, r: Rotation| TangentField::new(s, r).map_err(|e| e.to_string());
    let (axis, centre) = (Vec3::Z, Vec3::ZERO);
    let figures = [
        ("radial.png", disc_figure(&field(TangentSource::Radial { axis, centre }, Rotation::None)?)),
        ("concentric.png", disc_figure(&field(TangentSource::Concentric { axis, centre }, Rotation::None)?)),
        ("axis-disc.png", disc_figure(&field(TangentSource::Axis(Vec3::new(1.0, 0.5, 0.8)), Rotation::None)?)),
        ("axis-sphere.png", sphere_figure(&field(TangentSource::Axis(Vec3::Z), Rotation::None)?)),
        ("uv-sphere.png", sphere_figure(&field(TangentSource::Uv, Rotation::None)?)),
        (
            "concentric-rotated-45.png",
            disc_figure(&field(TangentSource::Concentric { axis, centre }, Rotation::Constant(45f32.to_radians()))?),
        ),
        ("map.png", map_figure(Arc::new(wave_map()?.with_wrap(Wrap::Clamp)))?),
    ];
    for (name, canvas) in figures {
        let path = out.join(name);
        canvas.save(&path)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn main() {
    let out = std::env::args().nth(1).map(PathBuf::from).unwrap_or_else(|| PathBuf::from("docs/img/tangents"));
    if let Err(e) = run(&out) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
