//! Renders with known answers: furnace tests, a point-lit sphere, a closed room with an
//! analytic interreflection solution, and determinism.

use glam::Vec3;
use lobes::envmap::EnvMap;
use lobes_render::light::Environment;
use lobes_render::render::{Rendered, render};
use lobes_render::sampler::Sampler;
use lobes_render::scene::Scene;
use lobes_render::scene_file;
use std::path::Path;
use std::sync::atomic::AtomicBool;

fn scene(text: &str) -> Scene {
    scene_file::from_str(text, "test.toml", Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

fn run(s: &Scene) -> Rendered {
    render(s, &|_, _| {}, &AtomicBool::new(false))
}

/// A constant environment of radiance `l`.
fn constant_env(l: f32) -> Environment {
    EnvMap::from_rgb(8, 4, vec![Vec3::splat(l); 32], 0.0).unwrap()
}

/// Mean and standard error of the pixels `keep` selects (first channel).
fn stats(r: &Rendered, keep: impl Fn(u32, u32) -> bool) -> (f64, f64, usize) {
    let mut v = Vec::new();
    for y in 0..r.image.height {
        for x in 0..r.image.width {
            if keep(x, y) {
                v.push(r.image.get(x, y).x as f64);
            }
        }
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt(), v.len())
}

const SPHERE_VIEW: &str = r#"
[film]
width = 48
height = 48
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
fov = 30
"#;

/// Pixels whose whole square lies on the unit sphere's image (the sphere subtends asin(1/4)).
fn inside_disc(x: u32, y: u32) -> bool {
    let c = |v: u32| (v as f32 + 0.5) / 48.0 * 2.0 - 1.0;
    let tan_half = (15f32).to_radians().tan();
    let r_img = (1.0f32 / 4.0).asin().tan() / tan_half;
    let r = c(x).hypot(c(y));
    r < r_img - 2.0 * std::f32::consts::SQRT_2 / 48.0
}

#[test]
fn lambert_sphere_in_a_white_furnace_reflects_its_albedo() {
    for integrator in ["direct", "path"] {
        let mut s = scene(&format!(
            "{SPHERE_VIEW}\n[render]\nspp = 16\nintegrator = \"{integrator}\"\n\
             [[shapes]]\ntype = \"sphere\"\nmaterial = {{ model = \"lambert\", albedo = 0.6 }}\n"
        ));
        s.environment = Some(constant_env(1.5));
        let r = run(&s);
        let (mean, se, n) = stats(&r, inside_disc);
        assert!(n > 900, "{n} pixels");
        // Convex: no interreflection, so L = albedo * L_env exactly, up to Monte Carlo noise.
        assert!((mean - 0.9).abs() < 4.0 * se + 1e-4, "{integrator}: mean {mean} +- {se}, expected 0.9");
        // The background is the environment itself.
        assert!((r.image.get(0, 0).x - 1.5).abs() < 1e-6);
        assert_eq!(r.stats.bad_samples, 0);
    }
}

#[test]
fn point_light_at_the_camera_gives_the_inverse_square_answer() {
    // Lambert albedo 0.5, light of intensity 9 W/sr at the camera, 3 units from the sphere's
    // nearest point: L = (0.5 / pi) * 9 / 3^2 * cos 0 at the centre pixel.
    let s = scene(&format!(
        "{SPHERE_VIEW}\n[render]\nspp = 4\n[[lights]]\ntype = \"point\"\nposition = [0, 0, 4]\nintensity = 9\n\
         [[shapes]]\ntype = \"sphere\"\nmaterial = {{ model = \"lambert\", albedo = 0.5 }}\n"
    ));
    let r = run(&s);
    let expected = 0.5 / std::f32::consts::PI;
    // The centre pixels cover directions within 0.3 degrees of the axis, where the answer
    // changes by < 0.2%.
    for (x, y) in [(23, 23), (24, 24), (23, 24), (24, 23)] {
        let v = r.image.get(x, y);
        assert!((v.x - expected).abs() < 2e-3 * expected, "pixel ({x}, {y}) = {v}, expected {expected}");
        assert_eq!(v.x, v.y);
    }
    assert_eq!(r.image.get(0, 0), Vec3::ZERO, "no environment: the background is black");
}

#[test]
fn closed_lambert_room_matches_the_interreflection_series() {
    // Inside a sphere of radius R with Lambert walls of albedo rho, every point sees every other
    // with the same form factor dA / A, so with a point light of intensity I at the centre the
    // wall radiance is rho I / (pi R^2 (1 - rho)) everywhere: the direct term rho I / (pi R^2)
    // plus all interreflections, a geometric series in rho.
    let (rho, i, r) = (0.5f64, 2.0f64, 2.0f64);
    let s = scene(&format!(
        "[film]\nwidth = 24\nheight = 24\n[camera]\nposition = [0.3, 0.2, 0.1]\nlook_at = [1, 0.5, 0]\nfov = 90\n\
         [render]\nspp = 256\nintegrator = \"path\"\nmax_depth = 64\n\
         [[lights]]\ntype = \"point\"\nposition = [0, 0, 0]\nintensity = {i}\n\
         [[shapes]]\ntype = \"sphere\"\nradius = {r}\nmaterial = {{ model = \"lambert\", albedo = {rho} }}\n"
    ));
    let out = run(&s);
    let (mean, se, _) = stats(&out, |_, _| true);
    let expected = rho * i / (std::f64::consts::PI * r * r * (1.0 - rho));
    assert!((mean - expected).abs() < 4.0 * se + 1e-4, "mean {mean} +- {se}, expected {expected}");
    // Direct lighting alone gives half of it (rho = 0.5).
    let mut direct = s.clone();
    direct.integrator = lobes_render::scene::Integrator::Direct;
    let (mean_d, se_d, _) = stats(&run(&direct), |_, _| true);
    let expected_d = rho * i / (std::f64::consts::PI * r * r);
    assert!((mean_d - expected_d).abs() < 4.0 * se_d + 1e-4, "direct {mean_d} +- {se_d}, expected {expected_d}");
}

#[test]
fn images_depend_on_the_seed_not_on_the_thread_count() {
    for sampler in [Sampler::Sobol, Sampler::Independent] {
        let mut s = scene(&format!(
            "{SPHERE_VIEW}\n[render]\nspp = 2\nseed = 7\nsampler = \"{}\"\n\
             [[shapes]]\ntype = \"sphere\"\nmaterial = \"brushed_aluminium\"\n",
            sampler.name()
        ));
        assert_eq!(s.sampler, sampler);
        s.environment = Some(constant_env(1.0));
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| run(&s));
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| run(&s));
        assert_eq!(one.image, three.image, "{sampler:?}");
        s.seed = 8;
        assert_ne!(run(&s).image, one.image, "{sampler:?}");
    }
}

/// A folder of scratch files for one test.
fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("lobes-render-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn fur_textures_set_the_hair_per_point() {
    let dir = scratch("fur");
    // A 2x1 grey map: left half 0, right half 255 (linear data), nearest-clamped at the ends.
    let img = image::GrayImage::from_raw(2, 1, vec![0, 255]).unwrap();
    img.save(dir.join("density.png")).unwrap();
    let base = format!(
        "{SPHERE_VIEW}\n[render]\nspp = 4\n[[lights]]\ntype = \"point\"\nposition = [0, 2, 4]\nintensity = 20\n\
         [[shapes]]\ntype = \"sphere\"\nmaterial = \"brown_fur\"\n"
    );
    let render_text = |extra: &str| {
        let s = scene_file::from_str(&format!("{base}{extra}"), "fur.toml", &dir).unwrap_or_else(|e| panic!("{e}"));
        run(&s).image
    };
    let plain = render_text("");
    // The material's own sizes as constants: the same image, bit for bit.
    let lobes::Material::Fakefur(f) = lobes::Material::preset("brown_fur").unwrap() else { panic!() };
    let same = render_text(&format!(
        "fur = {{ density = {}, hair_length = {}, radius_base = {}, radius_top = {} }}\n",
        f.sizes.density, f.sizes.hair_length, f.sizes.radius_base, f.sizes.radius_top
    ));
    assert_eq!(plain, same);
    // Density 0 everywhere: the bare skin.
    let bare = render_text("fur = { density = 0 }\n");
    let skin = scene_file::from_str(&base.replace("\"brown_fur\"", "\"skin\""), "skin.toml", &dir).unwrap();
    assert_eq!(bare, run(&skin).image);
    assert_ne!(bare, plain);
    // The map: u < 0.25 of the sphere (texel 0, density 0) looks like skin, u > 0.75 like fur.
    let mapped =
        render_text(&format!("fur = {{ density = {{ file = \"density.png\", scale = {} }} }}\n", f.sizes.density));
    assert_ne!(mapped, plain);
    assert_ne!(mapped, bare);
    // A fur table on a material without fur is refused.
    let e = scene_file::from_str(
        &format!("{}fur = {{ density = 1 }}\n", base.replace("\"brown_fur\"", "\"skin\"")),
        "x.toml",
        &dir,
    )
    .unwrap_err();
    assert!(e.to_string().contains("needs a fakefur material"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn quad_light_over_a_lambert_floor_matches_the_form_factor() {
    // A 2 x 2 light of radiance 3 facing down from height 1 over the origin of a Lambert floor of
    // albedo 0.5. The form factor from a point under the centre of a square of side 2 at height
    // 1 is four times that of a unit square over its corner, (1 / pi) (1/sqrt 2) atan(1/sqrt 2)
    // each: F = 0.5541..., and L = albedo F L_light.
    let f = 4.0 / std::f64::consts::PI * (0.5f64).sqrt() * (0.5f64).sqrt().atan();
    let expected = 0.5 * f * 3.0;
    for (integrator, depth) in [("direct", ""), ("path", "max_depth = 3")] {
        let s = scene(&format!(
            "[film]\nwidth = 8\nheight = 8\n[camera]\nposition = [0, -0.5, 0.5]\nlook_at = [0, 0, 0]\nup = [0, 0, 1]\nfov = 2\n\
             [render]\nspp = 256\nintegrator = \"{integrator}\"\n{depth}\n\
             [[lights]]\ntype = \"quad\"\ncorner = [-1, -1, 1]\nedge_u = [0, 2, 0]\nedge_v = [2, 0, 0]\nradiance = 3\n\
             [[shapes]]\ntype = \"plane\"\nmaterial = {{ model = \"lambert\", albedo = 0.5 }}\n"
        ));
        let (mean, se, _) = stats(&run(&s), |_, _| true);
        assert!(
            (mean - expected).abs() < 4.0 * se + 2e-3 * expected,
            "{integrator}: {mean} +- {se}, expected {expected}"
        );
    }
}

/// The floor under the light above, seen over a few centimetres, at 64 spp with each sampler:
/// both estimate the form factor's answer, and the Sobol' points, which stratify the light's
/// pairs (and the pixel's and the material's), scatter the pixels less than a third as far from
/// it as independent numbers do.
#[test]
fn sobol_points_estimate_the_same_light_with_less_noise() {
    let f = 4.0 / std::f64::consts::PI * (0.5f64).sqrt() * (0.5f64).sqrt().atan();
    let expected = 0.5 * f * 3.0;
    let rmse = |sampler: Sampler| {
        let s = scene(&format!(
            "[film]\nwidth = 16\nheight = 16\n[camera]\nposition = [0, -0.5, 0.5]\nlook_at = [0, 0, 0]\nup = [0, 0, 1]\nfov = 2\n\
             [render]\nspp = 64\nintegrator = \"direct\"\nsampler = \"{}\"\n\
             [[lights]]\ntype = \"quad\"\ncorner = [-1, -1, 1]\nedge_u = [0, 2, 0]\nedge_v = [2, 0, 0]\nradiance = 3\n\
             [[shapes]]\ntype = \"plane\"\nmaterial = {{ model = \"lambert\", albedo = 0.5 }}\n",
            sampler.name()
        ));
        let r = run(&s);
        let (mean, se, n) = stats(&r, |_, _| true);
        assert!(
            (mean - expected).abs() < 4.0 * se + 2e-3 * expected,
            "{sampler:?}: {mean} +- {se}, expected {expected}"
        );
        let sq: f64 = r.image.pixels.iter().map(|p| (p.x as f64 - expected).powi(2)).sum();
        (sq / n as f64).sqrt()
    };
    let (sobol, independent) = (rmse(Sampler::Sobol), rmse(Sampler::Independent));
    assert!(sobol < independent / 3.0, "RMSE: Sobol' {sobol}, independent {independent}");
}

#[test]
fn every_shape_renders_from_a_scene_file() {
    let text = format!(
        "[film]\nwidth = 32\nheight = 24\n[camera]\nposition = [0, -6, 3]\nlook_at = [0, 0, 0]\nup = [0, 0, 1]\nfov = 60\n\
         [render]\nspp = 1\n[[lights]]\ntype = \"directional\"\ndirection = [0.3, 0.4, -1]\nirradiance = 2\n\
         [[shapes]]\ntype = \"plane\"\nmaterial = \"white_lambert\"\n\
         [[shapes]]\ntype = \"sphere\"\nradius = 0.5\ntranslate = [-2, 0, 0.5]\nmaterial = \"ggx_anisotropic\"\n\
         [[shapes]]\ntype = \"disc\"\nradius = 0.6\ntranslate = [-0.7, 0, 0.01]\nmaterial = \"brushed_aluminium\"\n\
         tangent = {{ type = \"concentric\" }}\n\
         [[shapes]]\ntype = \"cylinder\"\nradius = 0.3\nheight = 1\ntranslate = [0.5, 0, 0]\nmaterial = \"satin\"\n\
         [[shapes]]\ntype = \"torus\"\nmajor = 0.5\nminor = 0.15\ntranslate = [1.8, 0, 0.3]\nrotate = {{ axis = [1, 0, 0], angle = 60 }}\nmaterial = \"silk_fibres\"\n\
         [[shapes]]\ntype = \"quad\"\nwidth = 0.5\nheight = 0.5\ntranslate = [0, 1.5, 0.5]\nrotate = {{ axis = [1, 0, 0], angle = 90 }}\nmaterial = \"phong_plastic\"\n\
         [[shapes]]\ntype = \"mesh\"\nfile = \"{}/../../scenes/meshes/knot.gltf\"\nscale = 0.3\ntranslate = [0, -1.5, 0.5]\nmaterial = \"brown_fur\"\ntangent = \"mikktspace\"\n",
        env!("CARGO_MANIFEST_DIR")
    );
    let s = scene(&text);
    assert_eq!(s.geometry.instances().len(), 7);
    let r = run(&s);
    assert_eq!(r.stats.bad_samples, 0);
    // Every shape shows: no pixel column band is empty of lit surface.
    let lit = r.image.pixels.iter().filter(|p| p.x > 0.0).count();
    assert!(lit > 32 * 24 / 2, "{lit} lit pixels");
}

#[test]
fn compensated_environment_sampling_renders_the_same_image_with_less_noise() {
    // The race's sphere and sky (a sun and a sky gradient) at 32 x 32, with the race's glossy GGX
    // and with a Lambertian sphere, each rendered twice (other seeds) per environment density. A
    // pixel's noise variance is half the mean squared difference of its two renders; the images'
    // means (first channel) agree within 4 standard errors of those noises, and the compensated
    // density's noise is lower. Measured: 0.275x the luminance density's RMSE for GGX, 0.228x for
    // Lambert.
    let materials = [
        (
            "glossy ggx",
            "{ model = \"cook_torrance\", distribution = \"ggx\", alpha_x = 0.05, alpha_y = 0.3, fresnel = \"none\", shadowing = \"smith_separable\" }",
            0.5,
        ),
        ("lambert", "{ model = \"lambert\", albedo = 0.8 }", 0.5),
    ];
    for (name, material, bound) in materials {
        let noise = |sampling: &str| {
            let images: Vec<Vec<f64>> = (0..2)
                .map(|seed| {
                    let s = scene(&format!(
                        "[film]\nwidth = 32\nheight = 32\n[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov = 30\n\
                         [render]\nspp = 16\nintegrator = \"direct\"\nseed = {seed}\n\
                         [environment]\nfile = \"{}/../../scenes/env/bench-sky.exr\"\nsampling = \"{sampling}\"\n\
                         [[shapes]]\ntype = \"sphere\"\nradius = 1\nmaterial = {material}\n",
                        env!("CARGO_MANIFEST_DIR")
                    ));
                    run(&s).image.pixels.iter().map(|p| p.x as f64).collect()
                })
                .collect();
            let n = images[0].len() as f64;
            let mean = images.iter().flatten().sum::<f64>() / (2.0 * n);
            let var = images[0].iter().zip(&images[1]).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / (2.0 * n);
            // The mean of 2n pixel values, each with its own noise of variance about `var`.
            (mean, var, (var / (2.0 * n)).sqrt())
        };
        let (luminance, compensated) = (noise("luminance"), noise("compensated"));
        let se = (luminance.2.powi(2) + compensated.2.powi(2)).sqrt();
        assert!(
            (luminance.0 - compensated.0).abs() < 4.0 * se,
            "{name}: mean {} with the luminance density, {} compensated (+- {se})",
            luminance.0,
            compensated.0
        );
        let ratio = (compensated.1 / luminance.1).sqrt();
        eprintln!("{name}: RMSE compensated / luminance = {ratio:.3}");
        assert!(ratio < bound, "{name}: RMSE compensated / luminance = {ratio:.3}");
    }
}
