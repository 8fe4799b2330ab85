//! The gallery's renders: every setting in one place ([`Studio`]), the two scenes (a sphere, and
//! a brushed disc for anisotropic materials), the render itself and its auto-exposure.
//!
//! Both scenes sit in the studio environment ([`lobes::envmap::studio`], the map of
//! `scenes/env/studio.exr`, generated here rather than read) with one point light, and are lit
//! directly with MIS (nothing else in the scene to bounce off: the shapes are convex or flat).
//! Renders are deterministic: a fixed seed, and per-pixel random streams (`lobes_render::render`).

use anyhow::{Context, Result, bail};
use glam::{Affine3A, Quat, Vec3};
use lobes::Material;
use lobes::envmap::EnvMap;
use lobes::sampling::lum;
use lobes_render::camera::Camera;
use lobes_render::film::{Filter, Image};
use lobes_render::geometry::{Geometry, Instance, Shape};
use lobes_render::integrator::Stats;
use lobes_render::light::Light;
use lobes_render::sampler::Sampler;
use lobes_render::scene::{FilmSettings, Integrator, MAX_SPP, Object, Scene};
use lobes_render::tangent::{Rotation, TangentField, TangentSource};
use std::sync::atomic::AtomicBool;

/// Render side in pixels by default.
pub const DEFAULT_SIZE: u32 = 256;
/// Samples per pixel by default (the whole gallery in well under a minute on 2 cores).
pub const DEFAULT_SPP: u32 = 20;
/// Accepted render sides: from a thumbnail for tests up to a print-size image.
pub const SIZE_RANGE: (u32, u32) = (8, 4096);

/// The render seed: fixed, so the gallery is the same on every run.
const SEED: u64 = 20240917;
/// The studio map's resolution (that of `scenes/env/studio.exr`).
const ENV_SIZE: (usize, usize) = (512, 256);
/// Full horizontal fields of view of the cameras, degrees: the sphere with a margin, the disc
/// filling most of the frame.
const SPHERE_FOV_DEG: f32 = 34.0;
const DISC_FOV_DEG: f32 = 31.0;
/// The Gaussian pixel filter's standard deviation in pixels (Mitsuba's default).
const FILTER_STDDEV: f32 = 0.5;

/// The sphere: radius 1 at the origin, seen from the camera on +z that the studio map is lit for.
const SPHERE_CAMERA: Vec3 = Vec3::new(0.0, 0.0, 4.0);
/// The sphere's brushing axis (its object +z, about which the `uv` tangent circles) points up,
/// tilted this far toward the camera so that the circles of the brushing show as curves.
const SPHERE_AXIS_TILT_DEG: f32 = 25.0;
/// The point light of the sphere scene: up and to the left, in front (the key softbox is on the
/// right).
const SPHERE_LIGHT: Vec3 = Vec3::new(-3.0, 2.5, 3.0);

/// The disc: radius 1 at the origin, facing +y (lying flat), brushed in circles about its centre,
/// seen from above and in front so that the reflections of the lights behind it (the studio's rim
/// softbox and the point light) cross it as radial streaks.
const DISC_CAMERA: Vec3 = Vec3::new(0.0, 2.9, 2.9);
/// The point light of the disc scene: above and behind the disc, off to the left, so its
/// reflection falls on the disc.
const DISC_LIGHT: Vec3 = Vec3::new(-1.6, 3.0, -2.4);
/// The camera aims this far below the disc's centre, which puts the foreshortened disc in the
/// middle of the frame.
const DISC_AIM: Vec3 = Vec3::new(0.0, -0.05, 0.0);

/// The studio map is turned this far about +y (degrees) for the disc: the small orange rim
/// softbox, which lies behind the disc in its mirror direction, then leaves a fainter second streak
/// at an angle to the point light's instead of a noisy glow over half the disc.
const DISC_ENV_ROTATION_DEG: f32 = -20.0;

/// Radiant intensity of the point light (W/sr per channel), a slightly cool white: at the
/// objects (4 to 5 units away) it gives about half the irradiance of the studio's key softbox
/// (radiance 14 over about 0.23 sr, some 3 W/m^2), so the key still dominates.
const LIGHT_INTENSITY: Vec3 = Vec3::new(36.0, 38.0, 42.0);

/// Auto-exposure: the exposure maps this percentile of the object's pixel luminance ...
const EXPOSURE_PERCENTILE: f32 = 0.9;
/// ... to this linear value (before the sRGB curve; 1 is white).
const EXPOSURE_TARGET: f32 = 0.8;
/// The exposure (stops) of the environment seen behind the objects.
pub const BACKGROUND_EXPOSURE: f32 = 0.0;
/// The silhouette is measured with this many rays per pixel along each axis (a stratified grid).
const SILHOUETTE_GRID: u32 = 4;
/// Auto-exposure stays within this many stops of 0: beyond, the object is black (no light
/// reaches the camera) or the percentile is noise, and no exposure makes it read.
const EXPOSURE_LIMIT: f32 = 12.0;

/// What a render shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shot {
    Sphere,
    /// A disc brushed in circles (`concentric` tangents), for anisotropic materials.
    Disc,
}

impl Shot {
    /// The file-name suffix and label.
    pub fn name(self) -> &'static str {
        match self {
            Shot::Sphere => "sphere",
            Shot::Disc => "disc",
        }
    }
}

/// A finished render with its exposure.
pub struct Render {
    pub shot: Shot,
    /// Linear radiance, as rendered.
    pub image: Image,
    /// The object's auto-exposure in stops (2^exposure scales its linear values).
    pub exposure: f32,
    /// Where the object is: per pixel, what the pixel's filter sees of it.
    pub silhouette: Silhouette,
    pub stats: Stats,
}

/// The object's coverage of each pixel, measured with [`SILHOUETTE_GRID`]² camera rays spread by
/// the pixel filter, and the environment radiance the rays that miss it bring.
pub struct Silhouette {
    /// Per pixel, the fraction of the rays that hit the object.
    pub coverage: Vec<f32>,
    /// Per pixel, the environment radiance along the rays that miss, summed and divided by the
    /// number of rays (so it is the background's share of the pixel's value).
    pub background: Vec<Vec3>,
}

impl Render {
    /// The image exposed for display: the object at [`Render::exposure`] and the environment
    /// behind it at [`BACKGROUND_EXPOSURE`], so that every render's backdrop looks the same. On the
    /// silhouette the background's share is taken out of the pixel, exposed as background, and the
    /// rest (never below 0: the two are estimated from different rays) exposed as object.
    pub fn exposed(&self) -> Image {
        let (object, backdrop) = (self.exposure.exp2(), BACKGROUND_EXPOSURE.exp2());
        let s = &self.silhouette;
        let pixels = self
            .image
            .pixels
            .iter()
            .zip(s.coverage.iter().zip(&s.background))
            .map(|(&p, (&a, &b))| if a == 0.0 { p * backdrop } else { (p - b).max(Vec3::ZERO) * object + b * backdrop })
            .collect();
        Image { width: self.image.width, height: self.image.height, pixels }
    }
}

/// The gallery's render settings.
pub struct Studio {
    /// Render side in pixels (square images).
    pub size: u32,
    pub spp: u32,
    env: EnvMap,
}

impl Studio {
    /// The studio for `size` x `size` renders at `spp` samples per pixel, checked.
    pub fn new(size: u32, spp: u32) -> Result<Studio> {
        if !(SIZE_RANGE.0..=SIZE_RANGE.1).contains(&size) {
            bail!("--size must be a render side in pixels in [{}, {}], found {size}", SIZE_RANGE.0, SIZE_RANGE.1);
        }
        if !(1..=MAX_SPP).contains(&spp) {
            bail!("--spp must be in [1, {MAX_SPP}], found {spp}");
        }
        let (w, h) = ENV_SIZE;
        let env = EnvMap::from_rgb_named("the studio map", w, h, lobes::envmap::studio(w, h), 0.0)
            .context("building the studio environment")?;
        Ok(Studio { size, spp, env })
    }

    /// The auto-exposure rule in a few words, for labels.
    pub fn exposure_rule() -> String {
        format!(
            "the {}th percentile of the object's luminance to {EXPOSURE_TARGET}",
            (EXPOSURE_PERCENTILE * 100.0).round()
        )
    }

    /// The settings as (name, value) lines, for index.md.
    pub fn describe(&self) -> Vec<(&'static str, String)> {
        let v = |p: Vec3| format!("({}, {}, {})", p.x, p.y, p.z);
        vec![
            ("image", format!("{0} x {0} px, Gaussian pixel filter (stddev {FILTER_STDDEV} px)", self.size)),
            ("samples", format!("{} per pixel, seed {SEED} (deterministic)", self.spp)),
            ("integrator", "direct lighting with MIS (point light, environment and BSDF samples)".into()),
            (
                "environment",
                format!(
                    "`lobes::envmap::studio({}, {})`, the map of scenes/env/studio.exr (generated, CC0), scale 1",
                    ENV_SIZE.0, ENV_SIZE.1
                ),
            ),
            ("point light", format!("intensity {} W/sr", v(LIGHT_INTENSITY))),
            (
                "sphere",
                format!(
                    "radius 1 at the origin, `uv` tangents (circles about its axis: up, tilted {SPHERE_AXIS_TILT_DEG}° \
                     toward the camera); camera at {} looking at the origin, field of view {SPHERE_FOV_DEG}°; light at {}",
                    v(SPHERE_CAMERA),
                    v(SPHERE_LIGHT)
                ),
            ),
            (
                "disc (anisotropic presets)",
                format!(
                    "radius 1, lying flat (normal +y), `concentric` tangents about its centre; camera at {} looking \
                     at {}, field of view {DISC_FOV_DEG}°; light at {}; the studio map turned {DISC_ENV_ROTATION_DEG}° \
                     about +y",
                    v(DISC_CAMERA),
                    v(DISC_AIM),
                    v(DISC_LIGHT)
                ),
            ),
            (
                "exposure",
                format!(
                    "automatic, per render: the {}th percentile of the luminance of the object's pixels is mapped \
                     to {} (linear, then sRGB, clipped at 1), within ±{EXPOSURE_LIMIT} stops; each label gives \
                     that exposure in stops (EV). The environment behind the object is shown at EV \
                     {BACKGROUND_EXPOSURE} in every render (on the silhouette, the environment's share of a pixel, \
                     traced separately, is exposed as backdrop and the rest as object)",
                    (EXPOSURE_PERCENTILE * 100.0).round(),
                    EXPOSURE_TARGET
                ),
            ),
        ]
    }

    /// The scene of `shot` with `material`.
    pub fn scene(&self, material: &Material, shot: Shot) -> Result<Scene> {
        let (camera, target, fov, light, env_rotation, shape, to_world, source) = match shot {
            Shot::Sphere => {
                // Object +z (the uv tangent's axis) up, then tilted toward the camera (+z).
                let up = Quat::from_rotation_x(-90f32.to_radians());
                let tilt = Quat::from_rotation_x(SPHERE_AXIS_TILT_DEG.to_radians());
                (
                    SPHERE_CAMERA,
                    Vec3::ZERO,
                    SPHERE_FOV_DEG,
                    SPHERE_LIGHT,
                    0.0,
                    Shape::Sphere { radius: 1.0 },
                    Affine3A::from_quat(tilt * up),
                    TangentSource::Uv,
                )
            }
            Shot::Disc => (
                DISC_CAMERA,
                DISC_AIM,
                DISC_FOV_DEG,
                DISC_LIGHT,
                DISC_ENV_ROTATION_DEG,
                Shape::Disc { radius: 1.0 },
                // Object +z (the disc's normal) onto +y.
                Affine3A::from_quat(Quat::from_rotation_x(-90f32.to_radians())),
                TangentSource::Concentric { axis: Vec3::Z, centre: Vec3::ZERO },
            ),
        };
        let camera = Camera::look_at(camera, target, Vec3::Y, fov, self.size, self.size)
            .map_err(|e| anyhow::anyhow!("the gallery's camera: {e}"))?;
        let tangent = TangentField::new(source, Rotation::None).context("the gallery's tangent field")?;
        let mut map = self.env.clone();
        map.set_rotation_deg(env_rotation).context("turning the studio map")?;
        Ok(Scene {
            camera,
            film: FilmSettings {
                width: self.size,
                height: self.size,
                filter: Filter::Gaussian { stddev: FILTER_STDDEV },
                exposure: 0.0,
            },
            integrator: Integrator::Direct,
            spp: self.spp,
            seed: SEED,
            sampler: Sampler::default(),
            geometry: Geometry::new(vec![Instance::new(shape, to_world)]),
            objects: vec![Object {
                name: shot.name().to_string(),
                material: material.clone(),
                tangent,
                fur: None,
                emitter: None,
            }],
            lights: vec![Light::Point { position: light, intensity: LIGHT_INTENSITY }],
            environment: Some(map),
        })
    }

    /// Renders `shot` of `material`; `row_done` is called once per finished row (from worker
    /// threads).
    pub fn render(&self, material: &Material, shot: Shot, row_done: &(dyn Fn() + Sync)) -> Result<Render> {
        let scene = self.scene(material, shot)?;
        let never = AtomicBool::new(false);
        let r = lobes_render::render::render(&scene, &|_, _| row_done(), &never);
        let silhouette = silhouette(&scene);
        let exposure = auto_exposure(&r.image, &silhouette.coverage);
        Ok(Render { shot, image: r.image, exposure, silhouette, stats: r.stats })
    }
}

/// The [`Silhouette`] of the scene's objects, from a stratified grid of [`SILHOUETTE_GRID`]² film
/// positions per pixel, each moved by the pixel filter (so that the rays spread as the render's do).
pub fn silhouette(scene: &Scene) -> Silhouette {
    let (w, h) = (scene.film.width, scene.film.height);
    let n = SILHOUETTE_GRID;
    let rays = (n * n) as f32;
    let (coverage, background) = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let (mut hits, mut env) = (0u32, Vec3::ZERO);
            for k in 0..n * n {
                let u = [((k % n) as f32 + 0.5) / n as f32, ((k / n) as f32 + 0.5) / n as f32];
                let [dx, dy] = scene.film.filter.offset(u);
                let ray = scene.camera.ray((x as f32 + 0.5 + dx) / w as f32, (y as f32 + 0.5 + dy) / h as f32);
                if scene.geometry.intersect(&ray, f32::INFINITY).is_some() {
                    hits += 1;
                } else if let Some(e) = &scene.environment {
                    env += e.eval(ray.d);
                }
            }
            (hits as f32 / rays, env / rays)
        })
        .unzip();
    Silhouette { coverage, background }
}

/// The exposure (stops) that maps the [`EXPOSURE_PERCENTILE`] of the luminance of the pixels
/// mostly covered by the object to [`EXPOSURE_TARGET`]; 0 when that luminance is 0 (a black
/// object) or no pixel is mostly covered.
pub fn auto_exposure(image: &Image, coverage: &[f32]) -> f32 {
    let mut lums: Vec<f32> =
        image.pixels.iter().zip(coverage).filter(|(_, a)| **a >= 0.5).map(|(&p, _)| lum(p)).collect();
    if lums.is_empty() {
        return 0.0;
    }
    let k = ((lums.len() - 1) as f32 * EXPOSURE_PERCENTILE).round() as usize;
    let (_, p, _) = lums.select_nth_unstable_by(k, f32::total_cmp);
    let p = *p;
    if !(p > 0.0 && p.is_finite()) {
        return 0.0;
    }
    (EXPOSURE_TARGET / p).log2().clamp(-EXPOSURE_LIMIT, EXPOSURE_LIMIT)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn render(name: &str, shot: Shot) -> Render {
        let studio = Studio::new(16, 2).unwrap();
        studio.render(&Material::preset(name).unwrap(), shot, &|| ()).unwrap()
    }

    #[test]
    fn renders_are_deterministic_and_see_the_object() {
        for (name, shot) in [("brushed_aluminium", Shot::Disc), ("brown_fur", Shot::Sphere)] {
            let (a, b) = (render(name, shot), render(name, shot));
            assert_eq!(a.image, b.image, "{name}");
            assert_eq!(a.exposure, b.exposure, "{name}");
            let s = &a.silhouette;
            // The middle of the frame is the object, the corners are the studio.
            let (c, corner) = (8 * 16 + 8, 0);
            assert_eq!((s.coverage[c], s.coverage[corner]), (1.0, 0.0), "{name}");
            assert_eq!(s.background[c], Vec3::ZERO);
            assert!(s.background[corner].min_element() > 0.0);
            assert!(lum(a.image.pixels[c]) > 0.0, "{name}: the object is black");
        }
    }

    #[test]
    fn exposure_maps_the_percentile_of_the_object_only() {
        // 100 object pixels of luminance 0.01 .. 1.00 (grey, so luminance = value) and 100
        // background pixels far brighter, which must not count.
        let mut pixels: Vec<Vec3> = (1..=100).map(|k| Vec3::splat(k as f32 / 100.0)).collect();
        pixels.extend((0..100).map(|_| Vec3::splat(50.0)));
        let coverage: Vec<f32> = (0..200).map(|k| if k < 100 { 1.0 } else { 0.0 }).collect();
        let image = Image { width: 20, height: 10, pixels };
        // The 90th percentile of 100 values (index round(99 x 0.9) = 89) is 0.9.
        let ev = auto_exposure(&image, &coverage);
        assert!((ev - (EXPOSURE_TARGET / 0.9).log2()).abs() < 1e-6, "{ev}");
        // A black object is left at 0, a nearly black one at the limit.
        assert_eq!(auto_exposure(&Image::new(4, 4), &[1.0; 16]), 0.0);
        let dim = Image { width: 1, height: 1, pixels: vec![Vec3::splat(1e-12)] };
        assert_eq!(auto_exposure(&dim, &[1.0]), EXPOSURE_LIMIT);
        assert_eq!(auto_exposure(&image, &[0.0; 200]), 0.0);
    }

    #[test]
    fn the_backdrop_keeps_its_exposure() {
        let image = Image { width: 3, height: 1, pixels: vec![Vec3::splat(0.5), Vec3::splat(0.5), Vec3::splat(0.3)] };
        let silhouette = Silhouette {
            coverage: vec![1.0, 0.5, 0.0],
            background: vec![Vec3::ZERO, Vec3::splat(0.2), Vec3::splat(0.3)],
        };
        let r = Render { shot: Shot::Sphere, image, exposure: 2.0, silhouette, stats: Stats::default() };
        let e = r.exposed().pixels;
        let bg = BACKGROUND_EXPOSURE.exp2();
        // Object x 4; on the edge (0.5 - 0.2) x 4 + 0.2 x backdrop; the backdrop alone.
        assert_eq!(e, vec![Vec3::splat(2.0), Vec3::splat(1.2 + 0.2 * bg), Vec3::splat(0.3 * bg)]);
    }
}
