//! The GPU renderer against the CPU renderer on small images (lavapipe on CI).
//!
//! With point and directional lights only, both renderers estimate the same pixel integrals over
//! the pixel filter, and at a few thousand samples per pixel the filter noise is far below the
//! issue's bounds: mean |GPU - CPU| <= 0.002 and 99.9th percentile <= 0.02 (linear). With the
//! environment and for path tracing with a quad light, the GPU's difference must lie within the
//! noise the two estimates carry, measured from the spread of independent renders.

use lobes_gpu::{Gpu, GpuError};
use lobes_render::film::Image;
use lobes_render::render::render;
use lobes_render::sampler::Sampler;
use lobes_render::scene::Scene;
use lobes_render::scene_file;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

fn scenes_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn scene(name: &str, text: &str) -> Scene {
    scene_file::from_str(text, name, &scenes_dir()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn gpu() -> Gpu {
    Gpu::new().expect("a GPU adapter (scripts/setup.sh installs lavapipe)")
}

fn cpu_image(s: &Scene) -> Image {
    render(s, &|_, _| {}, &AtomicBool::new(false)).image
}

fn gpu_image(g: &Gpu, s: &Scene) -> lobes_gpu::GpuRendered {
    g.render(s, &|_, _| {}, &AtomicBool::new(false)).unwrap_or_else(|e| panic!("{e}"))
}

/// Mean |b - a| and the 99.9th percentile of |b - a| over every pixel and channel (as `lobes diff`).
fn metrics(a: &Image, b: &Image) -> (f64, f64) {
    let mut abs: Vec<f64> =
        a.pixels.iter().zip(&b.pixels).flat_map(|(x, y)| (*y - *x).abs().to_array()).map(f64::from).collect();
    abs.sort_unstable_by(f64::total_cmp);
    let mean = abs.iter().sum::<f64>() / abs.len() as f64;
    (mean, abs[((abs.len() - 1) as f64 * 0.999).round() as usize])
}

/// Renders `text` on both and checks the point-light bounds.
fn agree(name: &str, text: &str) {
    let g = gpu();
    let s = scene(name, text);
    let t = Instant::now();
    let c = cpu_image(&s);
    let cpu_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let r = gpu_image(&g, &s);
    let gpu_s = t.elapsed().as_secs_f64();
    let (mean, p999) = metrics(&c, &r.image);
    let mean_value = c.pixels.iter().map(|p| p.element_sum() as f64).sum::<f64>() / (3.0 * c.pixels.len() as f64);
    println!(
        "{name}: {}x{} at {} spp, CPU {cpu_s:.2} s, GPU {gpu_s:.2} s ({} dispatches); mean value {mean_value:.4}, \
         mean |diff| {mean:.5}, p999 {p999:.5}, bad {}, fallbacks {}",
        s.film.width, s.film.height, s.spp, r.dispatches, r.bad_samples, r.tangent_fallbacks
    );
    assert_eq!(r.bad_samples, 0);
    assert!(mean_value > 0.02, "{name}: the scene is too dark to test anything");
    assert!(mean <= 0.002 && p999 <= 0.02, "{name}: mean |diff| {mean}, p999 {p999}");
}

/// Film and render settings of the point-light scenes: 512 or 1024 samples per pixel put the
/// pixel-filter noise of both renderers inside the bounds (its spread halves at four times the
/// samples, which is how it was told apart from bias while writing these tests).
fn point_scene(width: u32, height: u32, spp: u32, rest: &str) -> String {
    format!(
        "[film]\nwidth = {width}\nheight = {height}\nfilter = \"gaussian\"\n[render]\nspp = {spp}\nintegrator = \"direct\"\n{rest}"
    )
}

/// A sphere with a rotated uv field (Ward) and an OBJ mesh with a radial field
/// (Ashikhmin-Shirley) on a Lambert floor, under a point and a directional light.
const SPHERE_AND_MESH: &str = r#"
[camera]
position = [0, 1.2, 4.5]
look_at = [0, 0, 0]
fov = 40
[[lights]]
type = "point"
position = [3, 4, 3]
intensity = [12, 11, 10]
[[lights]]
type = "directional"
direction = [0.5, -1, -0.3]
irradiance = 0.6
[[shapes]]
type = "sphere"
radius = 0.8
translate = [-0.9, 0, 0]
rotate = { axis = [1, 0, 0], angle = -90 }
tangent = "uv"
tangent_rotation = 30
material = { model = "ward", diffuse = 0.15, specular = 0.2, alpha_x = 0.15, alpha_y = 0.4 }
[[shapes]]
type = "mesh"
file = "meshes/blob.obj"
scale = 0.8
translate = [0.9, 0, 0]
tangent = { type = "radial", axis = [0, 1, 0] }
material = { model = "ashikhmin_shirley", rd = [0.3, 0.2, 0.1], rs = 0.2, nu = 10, nv = 80 }
[[shapes]]
type = "plane"
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [0, -0.8, 0]
material = { model = "lambert", albedo = 0.4 }
"#;

/// The three plates of scenes/tangent-map.toml (a tangent map, a concentric field with a
/// rotation map, a uv field with a rotation map), Ward plates, under a point light.
const TANGENT_MAPS: &str = r#"
[camera]
position = [0, 2.4, 7.6]
look_at = [0, 0.7, 0]
fov = 44
[[lights]]
type = "point"
position = [1.5, 3.5, 6]
intensity = 25
[[shapes]]
name = "floor"
type = "plane"
rotate = { axis = [1, 0, 0], angle = -90 }
material = { model = "lambert", albedo = 0.3 }
[[shapes]]
name = "engine-turned plate"
type = "quad"
width = 1.6
height = 1.6
rotate = [{ axis = [1, 0, 0], angle = -35 }, { axis = [0, 1, 0], angle = 12 }]
translate = [-2.0, 0.75, 0]
material = { model = "ward", diffuse = 0.1, specular = 0.25, alpha_x = 0.12, alpha_y = 0.45 }
tangent = { type = "map", file = "textures/tangent-engine-turned.png" }
[[shapes]]
name = "ringed disc"
type = "disc"
radius = 0.85
rotate = { axis = [1, 0, 0], angle = -35 }
translate = [0, 0.75, 0]
material = { model = "ward", diffuse = 0.1, specular = 0.25, alpha_x = 0.12, alpha_y = 0.45 }
tangent = { type = "concentric" }
tangent_rotation = { file = "textures/rotation-rings.png", scale = 90 }
[[shapes]]
name = "parquet plate"
type = "quad"
width = 1.6
height = 1.6
rotate = [{ axis = [1, 0, 0], angle = -35 }, { axis = [0, 1, 0], angle = -12 }]
translate = [2.0, 0.75, 0]
material = { model = "ward", diffuse = [0.2, 0.15, 0.05], specular = [0.25, 0.2, 0.1], alpha_x = 0.12, alpha_y = 0.45 }
tangent = "uv"
tangent_rotation = { file = "textures/rotation-parquet.png", channel = "r", scale = 90 }
"#;

/// scenes/furry-sphere.toml without its environment: fake fur with a density texture.
const FURRY_SPHERE: &str = r#"
[camera]
position = [0, 0.6, 4]
look_at = [0, 0, 0]
fov = 34
[[lights]]
type = "point"
position = [4, 3, 2.5]
intensity = [30, 27, 22]
[[shapes]]
name = "tiger ball"
type = "sphere"
radius = 1
rotate = { axis = [1, 0, 0], angle = -90 }
tangent = "uv"
tangent_rotation = -90
material = { model = "fakefur", skin = { model = "lambert", albedo = [0.035, 0.03, 0.028] }, kd = [0.5, 0.22, 0.05], ks = [0.35, 0.3, 0.25], exponent = 40, rho_reflect = 1.0, rho_transmit = 0.5, rho_surface = 0.6, theta_min = 20, theta_max = 85, density = 240, hair_length = 1, radius_base = 0.008, radius_top = 0.004, hair_shadow = 0.5, hair_elevation = 25 }
fur = { density = { file = "textures/tiger-stripes.png", channel = "r", scale = 240 } }
[[shapes]]
name = "floor"
type = "plane"
size = 40
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [0, -1, 0]
material = { model = "lambert", albedo = 0.45 }
"#;

/// scenes/furry-mesh.toml without its environment: fake fur on a glTF knot with mikktspace
/// tangents and a hair-length texture.
const FURRY_MESH: &str = r#"
[camera]
position = [0, -0.8, 3.6]
look_at = [0.05, 0, 0]
fov = 44
[[lights]]
type = "point"
position = [-3, 2, 3]
intensity = [14, 16, 20]
[[shapes]]
name = "furry knot"
type = "mesh"
file = "meshes/knot.gltf"
tangent = "mikktspace"
material = { model = "fakefur", skin = { model = "lambert", albedo = [0.05, 0.04, 0.035] }, kd = [0.6, 0.55, 0.45], ks = [0.3, 0.3, 0.32], exponent = 40, rho_reflect = 1.0, rho_transmit = 0.6, rho_surface = 0.6, theta_min = 20, theta_max = 85, density = 250, hair_length = 1, radius_base = 0.008, radius_top = 0.003, hair_shadow = 0.5, hair_elevation = 35 }
fur = { hair_length = { file = "textures/knot-rings.png", channel = "r", scale = 1.2 } }
[[shapes]]
name = "floor"
type = "plane"
size = 40
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [0, -1.3, 0]
material = { model = "lambert", albedo = 0.45 }
"#;

/// A Ward cylinder (uv field) and a Banks disc (radial field) under a rotation and a
/// non-uniform scale, on a floor, under a point light.
const CYLINDER_AND_DISC: &str = r#"
[camera]
position = [0, 1.5, 4.5]
look_at = [0, 0.3, 0]
fov = 40
[[lights]]
type = "point"
position = [2, 4, 3]
intensity = 15
[[shapes]]
type = "cylinder"
radius = 0.5
height = 1.2
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [-0.7, -0.5, 0]
tangent = "uv"
material = { model = "ward", diffuse = 0.2, specular = 0.2, alpha_x = 0.15, alpha_y = 0.4 }
[[shapes]]
type = "disc"
radius = 0.6
rotate = [{ axis = [1, 0, 0], angle = -60 }, { axis = [0, 1, 0], angle = -20 }]
translate = [0.8, 0.2, 0]
scale = [1, 0.7, 1]
tangent = { type = "radial" }
material = { model = "banks", kd = 0.3, ks = 0.3, exponent = 20 }
[[shapes]]
type = "plane"
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [0, -0.5, 0]
material = { model = "lambert", albedo = 0.4 }
"#;

#[test]
fn cylinder_and_scaled_disc() {
    agree("cylinder-disc", &point_scene(40, 40, 512, CYLINDER_AND_DISC));
}

#[test]
fn sphere_and_mesh_under_point_and_directional_lights() {
    agree("sphere-mesh", &point_scene(48, 48, 512, SPHERE_AND_MESH));
}

#[test]
fn tangent_and_rotation_maps() {
    agree("tangent-maps", &point_scene(64, 32, 512, TANGENT_MAPS));
}

#[test]
fn fur_with_textured_density_on_a_sphere() {
    agree("furry-sphere", &point_scene(40, 40, 1024, FURRY_SPHERE));
}

#[test]
fn fur_with_textured_length_on_a_mesh() {
    agree("furry-mesh", &point_scene(40, 40, 1024, FURRY_MESH));
}

/// A rough anisotropic sphere and a Ward mesh on a floor under the studio environment alone. At
/// 64 x 64 pixels: the noise of a few highlight pixels dominates the mean squares, and at 32 x 32
/// the ratio of `within_noise` scattered from 0.88 to 1.33 over pairings of four renders of each
/// renderer (0.88 to 1.03 at 64 x 64).
const ENVIRONMENT: &str = r#"
[film]
width = 64
height = 64
filter = "gaussian"
[render]
spp = 256
integrator = "direct"
[camera]
position = [0, 1.0, 4.5]
look_at = [0, 0, 0]
fov = 40
[environment]
file = "env/studio.exr"
rotation = 30
[[shapes]]
type = "sphere"
radius = 0.8
translate = [-0.9, 0, 0]
tangent = "uv"
material = { model = "cook_torrance", distribution = "ggx", alpha_x = 0.2, alpha_y = 0.45, fresnel = "none", shadowing = "smith_separable" }
[[shapes]]
type = "mesh"
file = "meshes/blob.obj"
scale = 0.8
translate = [0.9, 0, 0]
tangent = { type = "axis", direction = [0, 1, 0] }
material = { model = "ward", diffuse = [0.3, 0.2, 0.1], specular = 0.2, alpha_x = 0.2, alpha_y = 0.5 }
[[shapes]]
type = "plane"
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [0, -0.8, 0]
material = { model = "lambert", albedo = 0.4 }
"#;

fn with_seed(s: &Scene, seed: u64) -> Scene {
    Scene { seed, ..s.clone() }
}

/// Per pixel and channel, the values of an image.
fn values(i: &Image) -> Vec<f64> {
    i.pixels.iter().flat_map(|p| p.to_array()).map(f64::from).collect()
}

fn mean_sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len() as f64
}

/// Path tracing (depth 4) of a Ward sphere, a Lambert mesh, a floor and a wall lit by a quad area
/// light (and a point light): emitter hits, the quad's MIS and Russian roulette.
const PATH_AND_QUAD_LIGHT: &str = r#"
[film]
width = 32
height = 24
filter = "gaussian"
[render]
spp = 256
integrator = "path"
max_depth = 4
[camera]
position = [0, 2.0, 5.5]
look_at = [0, 0.4, 0]
fov = 45
[[lights]]
type = "quad"
corner = [-1.0, 3.0, -1.5]
edge_u = [2.0, 0, 0]
edge_v = [0, -0.3, 2.0]
radiance = [6, 5.6, 5]
[[lights]]
type = "point"
position = [-3, 2, 3]
intensity = 4
[[shapes]]
type = "plane"
rotate = { axis = [1, 0, 0], angle = -90 }
material = { model = "lambert", albedo = 0.5 }
[[shapes]]
type = "quad"
width = 10
height = 6
translate = [0, 3, -2.5]
material = { model = "lambert", albedo = [0.5, 0.3, 0.2] }
[[shapes]]
type = "sphere"
radius = 0.6
translate = [-0.9, 0.6, 0]
tangent = "uv"
material = { model = "ward", diffuse = 0.2, specular = 0.2, alpha_x = 0.3, alpha_y = 0.6 }
[[shapes]]
type = "mesh"
file = "meshes/blob.obj"
scale = 0.6
translate = [0.9, 0.6, 0]
material = { model = "lambert", albedo = [0.2, 0.5, 0.3] }
"#;

/// Two CPU renders (seeds 1, 2) and two GPU renders (seeds 11, 12) of `s`, as flat values.
/// The GPU has seeds of its own: the two renderers seed their generators alike per pixel, and
/// the same seed would correlate their noise (the statistics assume independent renders).
fn two_renders_each(s: &Scene) -> [Vec<f64>; 4] {
    let g = gpu();
    let c1 = values(&cpu_image(&with_seed(s, 1)));
    let c2 = values(&cpu_image(&with_seed(s, 2)));
    let prepared = g.prepare_scene(s).unwrap();
    let cancel = AtomicBool::new(false);
    let gr1 = prepared.render(&g, s.spp, 11, &|_, _| {}, &cancel).unwrap();
    let gr2 = prepared.render(&g, s.spp, 12, &|_, _| {}, &cancel).unwrap();
    assert_eq!(gr1.bad_samples + gr2.bad_samples, 0);
    [c1, c2, values(&gr1.image), values(&gr2.image)]
}

/// Two independent renders on each side measure each renderer's per-pixel variance; the GPU
/// and CPU images must then differ by no more than that noise (mean square), and the mean of
/// each image quadrant and channel must agree within four standard errors.
fn within_noise(name: &str, text: &str) {
    let s = scene(name, text);
    let [c1, c2, g1, g2] = two_renders_each(&s);
    // Per-value variances of one render.
    let var_c = mean_sq(&c1, &c2) / 2.0;
    let var_g = mean_sq(&g1, &g2) / 2.0;
    let msd = mean_sq(&g1, &c1);
    let mean_value = c1.iter().sum::<f64>() / c1.len() as f64;
    println!("{name}: mean value {mean_value:.4}, var CPU {var_c:.3e}, GPU {var_g:.3e}, mean sq diff {msd:.3e}");
    assert!(mean_value > 0.05, "{name}: the scene is too dark to test anything");
    // Without bias E[msd] = var_c + var_g; the estimates themselves scatter by some percent.
    assert!(
        msd <= 1.3 * (var_c + var_g),
        "{name}: mean square GPU - CPU {msd:e} exceeds the noise {:e}",
        var_c + var_g
    );
    // Quadrant means per channel: (g1 + g2) / 2 against (c1 + c2) / 2.
    let (w, h) = (s.film.width as usize, s.film.height as usize);
    for q in 0..4 {
        for ch in 0..3 {
            let idx: Vec<usize> =
                (0..w * h).filter(|&p| ((p % w) * 2 / w) + 2 * ((p / w) * 2 / h) == q).map(|p| 3 * p + ch).collect();
            let n = idx.len() as f64;
            let mean = |v: &[f64], u: &[f64]| idx.iter().map(|&i| (v[i] + u[i]) / 2.0).sum::<f64>() / n;
            let d = mean(&g1, &g2) - mean(&c1, &c2);
            let local = |v: &[f64], u: &[f64]| idx.iter().map(|&i| (v[i] - u[i]).powi(2)).sum::<f64>() / (2.0 * n);
            // Variance of a two-render mean of one value is var / 2; of the quadrant mean, / n.
            let se = ((local(&g1, &g2) + local(&c1, &c2)) / (2.0 * n)).sqrt();
            println!("  quadrant {q} channel {ch}: GPU - CPU {d:+.2e} (standard error {se:.2e})");
            assert!(
                d.abs() <= 4.0 * se,
                "{name}: quadrant {q}, channel {ch}: GPU - CPU mean {d:e}, standard error {se:e}"
            );
        }
    }
}

#[test]
fn environment_agrees_within_the_noise() {
    within_noise("environment", ENVIRONMENT);
}

#[test]
fn path_tracing_with_a_quad_light_agrees_within_the_noise() {
    within_noise("path-quad", PATH_AND_QUAD_LIGHT);
}

/// A Ward torus (uv field, tilted) on a floor under a point light: the double-precision quartic.
const TORUS: &str = r#"
[camera]
position = [0, 2.2, 3.8]
look_at = [0, 0, 0]
fov = 40
[[lights]]
type = "point"
position = [2, 4, 3]
intensity = 15
[[shapes]]
type = "torus"
major = 1.0
minor = 0.35
rotate = { axis = [1, 0, 0], angle = -70 }
tangent = "uv"
material = { model = "ward", diffuse = 0.2, specular = 0.2, alpha_x = 0.15, alpha_y = 0.4 }
[[shapes]]
type = "plane"
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [0, -0.6, 0]
material = { model = "lambert", albedo = 0.4 }
"#;

#[test]
fn torus() {
    let g = gpu();
    if !g.has_f64() {
        let s = scene("torus", &point_scene(8, 8, 1, TORUS));
        let e = g.prepare_scene(&s).err().expect("a torus without 64-bit floats is refused");
        assert!(matches!(e, GpuError::Unsupported { .. }) && e.to_string().contains("64-bit"), "{e}");
        return;
    }
    agree("torus", &point_scene(40, 40, 512, TORUS));
}

#[test]
fn a_material_without_a_glsl_form_is_an_error_naming_the_shape() {
    // Fur over fur five deep: the GLSL Fakefur holds four hair layers.
    let fur = "{ model = \"fakefur\", skin = ".repeat(5) + "\"white_lambert\"" + &" }".repeat(5);
    let text = format!(
        "[film]\nwidth = 8\nheight = 8\n[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [[shapes]]\nname = \"deep fur\"\ntype = \"sphere\"\nmaterial = {fur}\n"
    );
    let s = scene("deep-fur", &text);
    match lobes_gpu::check_scene(&s) {
        Err(e @ GpuError::NoShader { .. }) => {
            let text = e.to_string();
            assert!(text.contains("deep fur") && text.contains("FAKEFUR_MAX_LAYERS"), "{text}");
        }
        other => panic!("expected a NoShader error, got {other:?}"),
    }
}

#[test]
fn a_set_cancel_flag_stops_the_render() {
    let g = gpu();
    let s = scene("cancel", &point_scene(8, 8, 16, SPHERE_AND_MESH));
    let e = g.render(&s, &|_, _| {}, &AtomicBool::new(true)).unwrap_err();
    assert!(matches!(e, GpuError::Cancelled), "{e}");
}

/// The race scene (`scenes/bench-sphere.toml`: the anisotropic GGX sphere under the environment,
/// direct lighting with MIS) at 128 x 128 and 16 samples per pixel: both renderers are unbiased
/// (the tests above), so each one's RMSE is its noise, measured as the per-value variance of two
/// independent renders; with the models' own samplers on the BSDF side the GPU's is no worse than
/// the CPU's (10% allowed for the scatter of the two estimates, whose own standard error is about
/// 1% here). With each sampler: the Sobol' points' noise is lower than independent numbers' on
/// both, and the GPU's no worse than the CPU's.
#[test]
fn race_scene_gpu_noise_is_no_worse_than_the_cpus() {
    let path = scenes_dir().join("bench-sphere.toml");
    let mut s = scene_file::load(&path).unwrap_or_else(|e| panic!("{e}"));
    s.film.width = 128;
    s.film.height = 128;
    s.spp = 16;
    let mut gpu_rmse = Vec::new();
    for sampler in [Sampler::Sobol, Sampler::Independent] {
        s.sampler = sampler;
        let [c1, c2, g1, g2] = two_renders_each(&s);
        let rmse_c = (mean_sq(&c1, &c2) / 2.0).sqrt();
        let rmse_g = (mean_sq(&g1, &g2) / 2.0).sqrt();
        println!(
            "race scene, 128 x 128 at 16 spp, {sampler:?}: RMSE CPU {rmse_c:.5}, GPU {rmse_g:.5} (GPU / CPU {:.3})",
            rmse_g / rmse_c
        );
        assert!(rmse_g <= 1.1 * rmse_c, "{sampler:?}: GPU RMSE {rmse_g} against the CPU's {rmse_c}");
        gpu_rmse.push(rmse_g);
    }
    assert!(gpu_rmse[0] < gpu_rmse[1], "GPU RMSE: Sobol' {} against independent {}", gpu_rmse[0], gpu_rmse[1]);
}
