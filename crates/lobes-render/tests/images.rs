//! Image regression: small scenes rendered at a modest sample count against committed
//! references rendered by lobes at a high one (`tests/data/ref-*.exr`).
//!
//! Regenerate the references after an intended change of the renderer's output with
//!
//! ```sh
//! LOBES_BLESS=1 cargo test -p lobes-render --test images
//! ```
//!
//! # Tolerances from the noise
//! Each check renders the scene twice at [`TEST_SPP`] with two seeds, A and B. Per value
//! (pixel and channel) the noise of A - B has twice the variance of A's own noise, and A - ref
//! has (1 + r) times it, r = TEST_SPP / REF_SPP (the reference's own noise). For noise of one
//! shape scaled per pixel, the mean of |x| is proportional to the standard deviation, so if the
//! renderer is unchanged
//!
//! ```text
//! E mean|A - ref| = c E mean|A - B|,   c = sqrt((1 + r) / 2)
//! ```
//!
//! and the same holds for any quantile. The checks bound mean|A - ref| / (c mean|A - B|) by
//! [`MAD_MARGIN`] and p99|A - ref| / (c p99|A - B|) by [`P99_MARGIN`] (the 99th percentile of
//! the absolute differences), and require the mean signed difference to lie within [`Z_MAX`]
//! standard errors of 0 (the standard error estimated from c^2 (A - B)^2 per value).
//!
//! That noise model is independent samples' (variance proportional to 1 / spp), so the
//! references, A and B are rendered with `sampler = "independent"`. The default sampler's
//! Owen-scrambled Sobol' points are checked against the same reference with the same noise
//! estimate from A - B: their noise at TEST_SPP is lower than independent samples' (it falls
//! faster than 1 / spp), so the bounds hold for them a fortiori, and a bias would still break
//! them.
//!
//! The margins come from the ratios' measured scatter: over 8 seed pairs per scene (24 in all),
//! at 1024 spp against the committed references, the mean ratio lay in [0.91, 1.10], the
//! percentile ratio in [0.85, 1.20] and |z| at most 3.9. With the roughness of the material
//! changed by 10% (the check renders that too, with the noise estimate of the unchanged
//! scene), the mean ratio is 1.71 (sphere), 2.5 (quad light) and 2.3 (mesh): far beyond the
//! margin, so a small change of the material's response fails the check (5% gave 1.24, 1.62
//! and 1.49).

use glam::Vec3;
use lobes_render::film::Image;
use lobes_render::render::render;
use lobes_render::sampler::Sampler;
use lobes_render::scene::Scene;
use lobes_render::scene_file;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Samples per pixel of the references.
const REF_SPP: u32 = 8192;
/// Samples per pixel of the renders checked against them.
const TEST_SPP: u32 = 1024;
/// The references' seed, apart from the seeds of the checked renders.
const REF_SEED: u64 = 1_000_003;
const SEED_A: u64 = 1;
const SEED_B: u64 = 2;
/// Largest mean|A - ref| / (c mean|A - B|): 1 in expectation, measured in [0.91, 1.10] (module
/// docs), so this is about six times the measured scatter (0.05) above 1.
const MAD_MARGIN: f64 = 1.3;
/// Largest p99|A - ref| / (c p99|A - B|): measured in [0.85, 1.20]; the percentile scatters more.
const P99_MARGIN: f64 = 1.5;
/// Largest |mean(A - ref)| in standard errors: measured at most 3.9 (the standard error itself
/// is estimated from one pair of renders, so z is heavier-tailed than a normal variable).
const Z_MAX: f64 = 6.0;

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

/// One regression scene, with its roughness as a parameter.
struct Case {
    name: &'static str,
    /// The scene's TOML for a roughness value.
    text: fn(f64) -> String,
    /// The roughness of the reference.
    roughness: f64,
}

const CASES: &[Case] = &[
    Case { name: "env-sphere", text: env_sphere, roughness: 0.3 },
    Case { name: "quad-light", text: quad_light, roughness: 0.22 },
    Case { name: "mesh", text: mesh, roughness: 0.25 },
];

/// An anisotropic GGX sphere, its tangent along the parallels about a vertical axis, under the
/// studio environment; direct lighting.
fn env_sphere(alpha_y: f64) -> String {
    format!(
        r#"
[film]
width = 48
height = 48
[render]
integrator = "direct"
[camera]
position = [0, 0.6, 4]
look_at = [0, 0, 0]
fov = 32
[environment]
file = "env/studio.exr"
[[shapes]]
type = "sphere"
rotate = {{ axis = [1, 0, 0], angle = -90 }}
material = {{ model = "cook_torrance", distribution = "ggx", alpha_x = 0.06, alpha_y = {alpha_y}, fresnel = "schlick", f0 = [0.9, 0.8, 0.6] }}
"#
    )
}

/// A quad area light over a brushed Ward disc (concentric tangents) on a Lambert floor; path
/// tracer of depth 3 (one bounce of indirect light).
fn quad_light(alpha_y: f64) -> String {
    format!(
        r#"
[film]
width = 48
height = 48
[render]
integrator = "path"
max_depth = 3
[camera]
position = [0, 2.5, 3]
look_at = [0, 0, 0]
fov = 50
[[lights]]
type = "quad"
corner = [-0.6, 2, -1.6]
edge_u = [1.2, 0, 0]
edge_v = [0, -0.3, 1.0]
radiance = 12
[[shapes]]
type = "plane"
size = 20
rotate = {{ axis = [1, 0, 0], angle = -90 }}
material = {{ model = "lambert", albedo = 0.5 }}
[[shapes]]
type = "disc"
rotate = {{ axis = [1, 0, 0], angle = -90 }}
translate = [0, 0.01, 0]
material = {{ model = "ward", variant = "balanced", diffuse = 0.05, specular = 0.6, alpha_x = 0.04, alpha_y = {alpha_y} }}
tangent = {{ type = "concentric" }}
"#
    )
}

/// The blob mesh with MikkTSpace tangents in an anisotropic Ashikhmin-Shirley metal, lit by a
/// point light and the studio environment; direct lighting. The roughness parameter is the
/// exponent across the tangent, as 1 / roughness^2.
fn mesh(roughness: f64) -> String {
    let nv = 1.0 / (roughness * roughness);
    format!(
        r#"
[film]
width = 48
height = 48
[render]
integrator = "direct"
[camera]
position = [0, 0, 3.6]
look_at = [0, 0, 0]
fov = 40
[environment]
file = "env/studio.exr"
scale = 0.5
[[lights]]
type = "point"
position = [2, 3, 4]
intensity = 20
[[shapes]]
type = "mesh"
file = "meshes/blob.obj"
rotate = [{{ axis = [1, 0, 0], angle = -90 }}, {{ axis = [0, 1, 0], angle = 30 }}]
material = {{ model = "ashikhmin_shirley", rs = [0.8, 0.8, 0.85], rd = 0.05, nu = 400, nv = {nv} }}
tangent = "mikktspace"
"#
    )
}

fn load(text: &str, spp: u32, seed: u64, sampler: Sampler) -> Scene {
    let mut s = scene_file::from_str(text, "images.toml", &scenes_dir()).unwrap_or_else(|e| panic!("{e}"));
    s.spp = spp;
    s.seed = seed;
    s.sampler = sampler;
    s
}

fn run(scene: &Scene) -> Image {
    let r = render(scene, &|_, _| {}, &AtomicBool::new(false));
    assert_eq!(r.stats.bad_samples, 0, "NaN or infinite samples");
    r.image
}

fn ref_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/ref-{name}.exr"))
}

/// The committed reference of `case`; rendered and written first with `LOBES_BLESS=1`.
fn reference(case: &Case) -> Vec<Vec3> {
    let path = ref_path(case.name);
    if std::env::var_os("LOBES_BLESS").is_some_and(|v| v == "1") {
        run(&load(&(case.text)(case.roughness), REF_SPP, REF_SEED, Sampler::Independent)).save(&path, 0.0).unwrap();
    }
    let img = image::open(&path)
        .unwrap_or_else(|e| {
            panic!("{}: {e}; render it with LOBES_BLESS=1 cargo test -p lobes-render --test images", path.display())
        })
        .to_rgb32f();
    assert_eq!(img.dimensions(), (48, 48), "{}", path.display());
    img.pixels().map(|p| Vec3::from_array(p.0)).collect()
}

/// Every |a - b| over pixels and channels, sorted.
fn abs_diffs(a: &[Vec3], b: &[Vec3]) -> Vec<f64> {
    let mut d: Vec<f64> = a.iter().zip(b).flat_map(|(x, y)| (*x - *y).abs().to_array()).map(f64::from).collect();
    d.sort_by(f64::total_cmp);
    d
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn p99(sorted: &[f64]) -> f64 {
    sorted[(0.99 * (sorted.len() - 1) as f64).round() as usize]
}

/// The comparison of a render A with the reference, with the noise estimated from A - B.
#[derive(Debug)]
struct Comparison {
    /// mean|A - ref| / (c mean|A - B|): about 1 when only noise separates them.
    mad_ratio: f64,
    /// p99|A - ref| / (c p99|A - B|).
    p99_ratio: f64,
    /// mean(A - ref) in standard errors.
    z: f64,
}

impl Comparison {
    /// `test` against `reference`, with the noise of a render estimated from `a` - `b`, two
    /// renders of the reference's scene with different seeds.
    fn new(test: &[Vec3], (a, b): (&[Vec3], &[Vec3]), reference: &[Vec3]) -> Comparison {
        let c = ((1.0 + TEST_SPP as f64 / REF_SPP as f64) / 2.0).sqrt();
        let to_ref = abs_diffs(test, reference);
        let noise = abs_diffs(a, b);
        let signed: f64 = test.iter().zip(reference).flat_map(|(x, y)| (*x - *y).to_array()).map(f64::from).sum();
        // Var(test - ref) per value is (1 + r) Var(A) = c^2 E (A - B)^2.
        let var: f64 = a.iter().zip(b).flat_map(|(x, y)| (*x - *y).to_array()).map(|d| c * c * f64::from(d * d)).sum();
        Comparison {
            mad_ratio: mean(&to_ref) / (c * mean(&noise)),
            p99_ratio: p99(&to_ref) / (c * p99(&noise)),
            z: signed / var.sqrt(),
        }
    }

    fn passes(&self) -> bool {
        self.mad_ratio <= MAD_MARGIN && self.p99_ratio <= P99_MARGIN && self.z.abs() <= Z_MAX
    }
}

/// A render of `case` at `roughness` with `seed`, `sampler` and the test's sample count.
fn render_case(case: &Case, roughness: f64, seed: u64, sampler: Sampler) -> Vec<Vec3> {
    run(&load(&(case.text)(roughness), TEST_SPP, seed, sampler)).pixels
}

/// Checks the render of scene `name` against its reference with each sampler, and that a 10%
/// change of its roughness would not pass.
fn check(name: &str) {
    let case = CASES.iter().find(|c| c.name == name).unwrap();
    let reference = reference(case);
    let a = render_case(case, case.roughness, SEED_A, Sampler::Independent);
    let b = render_case(case, case.roughness, SEED_B, Sampler::Independent);
    let same = Comparison::new(&a, (&a, &b), &reference);
    assert!(same.passes(), "{name}: the render differs from tests/data/ref-{name}.exr beyond the noise: {same:?}");
    let sobol = Comparison::new(&render_case(case, case.roughness, SEED_A, Sampler::Sobol), (&a, &b), &reference);
    assert!(sobol.passes(), "{name}: the Sobol' render differs from the reference beyond the noise: {sobol:?}");
    let changed =
        Comparison::new(&render_case(case, case.roughness * 1.1, SEED_A, Sampler::Independent), (&a, &b), &reference);
    assert!(!changed.passes(), "{name}: a 10% roughness change went unnoticed: {changed:?} (unchanged: {same:?})");
    eprintln!("{name}: unchanged {same:?}; Sobol' {sobol:?}; roughness x 1.1 {changed:?}");
}

#[test]
fn anisotropic_sphere_under_the_environment_matches_its_reference() {
    check("env-sphere");
}

#[test]
fn quad_lit_brushed_disc_matches_its_reference() {
    check("quad-light");
}

#[test]
fn mesh_with_mikktspace_tangents_matches_its_reference() {
    check("mesh");
}
