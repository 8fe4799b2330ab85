//! The packet integrator's array forms agree bit for bit with its lane-by-lane forms: shading
//! points over arrays (a scene of spheres, discs and quads without texture lookups) against the
//! scalar BVH and `Shading::new`, and the lights over arrays against `light_sampling`, one lane
//! after another; with each sampler.

use lobes_render::packet::Plan;
use lobes_render::render::{Rendered, render_with};
use lobes_render::sampler::Sampler;
use lobes_render::scene::Scene;
use lobes_render::scene_file;
use std::path::Path;
use std::sync::atomic::AtomicBool;

fn scene(text: &str) -> Scene {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    scene_file::from_str(text, "test.toml", &dir).unwrap_or_else(|e| panic!("{e}"))
}

/// A scene file of `scenes/` (512 x 512 pixels) made `size` x `size`.
fn shipped_scene(file: &str, size: u32) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.contains("width = 512") && text.contains("height = 512"), "{file} is 512 x 512");
    text.replace("width = 512", &format!("width = {size}")).replace("height = 512", &format!("height = {size}"))
}

fn run(s: &Scene, plan: Plan) -> Rendered {
    render_with(s, plan, &|_, _| {}, &AtomicBool::new(false))
}

/// Renders `text` both ways (the scene must qualify for the array form of the shading points)
/// and compares every pixel's bits and the counts.
fn assert_same_both_ways(text: &str) -> Rendered {
    assert!(Plan::new(&scene(text)).analytic(), "the test scene should take the array form");
    assert_same_as_scalar(text)
}

/// Renders `text` with the plan `Plan::new` picks and lane by lane, with each sampler, and
/// compares every pixel's bits and the counts; returns the render with the default sampler.
fn assert_same_as_scalar(text: &str) -> Rendered {
    let mut s = scene(text);
    let plan = Plan::new(&s);
    let mut renders = Vec::new();
    for sampler in [Sampler::Sobol, Sampler::Independent] {
        s.sampler = sampler;
        let (arrays, scalar) = (run(&s, plan), run(&s, Plan::scalar()));
        for (i, (a, b)) in arrays.image.pixels.iter().zip(&scalar.image.pixels).enumerate() {
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits),
                "{sampler:?}, pixel {i}: {a} vs {b}"
            );
        }
        assert_eq!(arrays.stats, scalar.stats, "{sampler:?}");
        renders.push(arrays);
    }
    let independent = renders.pop().expect("two renders");
    let sobol = renders.pop().expect("two renders");
    assert_ne!(sobol.image.pixels, independent.image.pixels, "the samplers draw different numbers");
    sobol
}

/// Every analytic shape, every tangent source the array form takes (uv, radial, concentric,
/// axis, each with and without a turn), several models, all three kinds of light plus the
/// environment, a Gaussian filter, and 24 spp (a full packet and a partial one).
const SHAPES: &str = r#"
[film]
width = 40
height = 30
filter = "gaussian"
[render]
integrator = "direct"
spp = 24
[camera]
position = [0, 3.0, 7]
look_at = [0, 0.5, 0]
fov = 45
[environment]
file = "env/studio.exr"
[[lights]]
type = "point"
position = [-3, 5, 4]
intensity = 40
[[lights]]
type = "directional"
direction = [1, -1, -0.5]
irradiance = 2
[[lights]]
type = "quad"
corner = [-1.25, 4.2, -2.2]
edge_u = [2.5, 0, 0]
edge_v = [0, -0.6, 2.4]
radiance = [4, 3.8, 3.5]
[materials]
matte = { model = "lambert", albedo = 0.45 }
[[shapes]]
type = "plane"
size = 30
rotate = { axis = [1, 0, 0], angle = -90 }
material = "matte"
[[shapes]]
type = "disc"
radius = 1.1
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [0, 0.005, 0.6]
material = "brushed_aluminium"
tangent = { type = "concentric" }
[[shapes]]
type = "sphere"
radius = 0.6
rotate = { axis = [1, 0, 0], angle = -90 }
translate = [-1.6, 0.6, -0.3]
material = "ggx_anisotropic"
[[shapes]]
type = "sphere"
radius = 0.5
scale = [1, 1.4, 1]
translate = [1.6, 0.5, -0.3]
material = "matte_finished_steel"
tangent = { type = "radial" }
tangent_rotation = 20
[[shapes]]
type = "quad"
width = 1.2
height = 0.8
rotate = { axis = [0, 1, 0], angle = 30 }
translate = [0, 1.2, -1.5]
material = "satin"
tangent = { type = "axis", direction = [1, 0, 0] }
tangent_rotation = 30
[[shapes]]
type = "disc"
radius = 0.4
rotate = { axis = [0, 1, 0], angle = -40 }
translate = [-0.4, 1.6, -1.0]
material = "banks_brushed"
tangent = { type = "concentric", axis = [0.3, 0, 1], centre = [0.1, 0, 0] }
tangent_rotation = 90
"#;

#[test]
fn shapes_tangent_sources_lights_and_materials_agree_bit_for_bit() {
    let r = assert_same_both_ways(SHAPES);
    assert_eq!(r.stats.bad_samples, 0);
}

/// The path tracer at a depth where Russian roulette plays, in the scene above and in the path
/// race's (a mesh: the lights over arrays against lane by lane).
#[test]
fn path_tracing_agrees_bit_for_bit() {
    let deep = SHAPES.replace("integrator = \"direct\"", "integrator = \"path\"\nmax_depth = 6");
    let r = assert_same_both_ways(&deep.replace("spp = 24", "spp = 18"));
    assert_eq!(r.stats.bad_samples, 0);
    let race = shipped_scene("bench-path.toml", 20);
    assert!(race.contains("spp = 64"));
    let r = assert_same_as_scalar(&race.replace("spp = 64", "spp = 4"));
    assert_eq!(r.stats.bad_samples, 0);
    assert!(r.image.pixels.iter().all(|p| p.is_finite()) && r.image.pixels.iter().any(|p| p.x > 0.0));
}

/// Five lights: more than the independent sampler's packet draws take over arrays (so it samples
/// them lane by lane, the Sobol' sampler over arrays), against lane by lane.
#[test]
fn many_lights_agree_bit_for_bit() {
    let more = r#"
[[lights]]
type = "quad"
corner = [1.5, 3.0, 1.0]
edge_u = [0, 0, 1]
edge_v = [0.8, -0.3, 0]
radiance = 2
[[lights]]
type = "point"
position = [3, 2, -1]
intensity = 15
"#;
    let five = SHAPES.replacen("[materials]", &format!("{more}[materials]"), 1);
    let r = assert_same_both_ways(&five.replace("spp = 24", "spp = 12"));
    assert_eq!(r.stats.bad_samples, 0);
}

/// The race scene (box filter, environment only), small.
#[test]
fn the_race_scene_agrees_bit_for_bit() {
    assert_same_both_ways(&shipped_scene("bench-sphere.toml", 32));
}

/// The lights over arrays in scenes whose shading points are found lane by lane: a cylinder
/// (the BVH) under a point and a quad light, and the furry sphere (fur with textured sizes, so
/// the material is evaluated lane by lane).
#[test]
fn lights_over_arrays_agree_in_bvh_and_fur_scenes() {
    let cylinder = r#"
[film]
width = 24
height = 24
[render]
integrator = "direct"
spp = 20
[camera]
position = [0, 1, 4]
look_at = [0, 0.5, 0]
fov = 40
[[lights]]
type = "point"
position = [2, 3, 3]
intensity = 20
[[lights]]
type = "quad"
corner = [-1, 2.5, -1]
edge_u = [2, 0, 0]
edge_v = [0, 0, 2]
radiance = 3
[[shapes]]
type = "cylinder"
radius = 0.5
height = 1
rotate = { axis = [1, 0, 0], angle = -90 }
material = "brushed_aluminium"
"#;
    let r = assert_same_as_scalar(cylinder);
    assert!(r.image.pixels.iter().any(|p| p.x > 0.0), "the cylinder is lit");
    let fur = shipped_scene("furry-sphere.toml", 24);
    assert!(fur.contains("[[lights]]"), "the furry sphere scene has a light");
    assert_same_as_scalar(&fur.replace("spp = 64", "spp = 8"));
}

/// A tangent along the normal everywhere: every shading point falls back to the frame from the
/// normal, counted the same both ways.
#[test]
fn undefined_tangents_fall_back_alike() {
    let r = assert_same_both_ways(
        r#"
[film]
width = 16
height = 16
[render]
integrator = "direct"
spp = 16
[camera]
position = [0, 0, 3]
look_at = [0, 0, 0]
fov = 40
[environment]
file = "env/studio.exr"
[[shapes]]
type = "quad"
width = 4
height = 4
material = "satin"
tangent = { type = "axis", direction = [0, 0, 1] }
"#,
    );
    assert_eq!(r.stats.tangent_fallbacks, 16 * 16 * 16);
}

/// Shapes and fields the array form does not take: the scalar form is chosen.
#[test]
fn other_scenes_take_the_scalar_form() {
    let base = r#"
[film]
width = 8
height = 8
[render]
integrator = "direct"
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
"#;
    for shape in [
        "type = \"cylinder\"\nradius = 0.5\nheight = 1\nmaterial = \"satin\"",
        "type = \"sphere\"\nradius = 1\nmaterial = \"satin\"\ntangent = { type = \"map\", file = \"textures/tangent-engine-turned.png\" }",
    ] {
        let s = scene(&format!("{base}[[shapes]]\n{shape}\n"));
        assert!(!Plan::new(&s).analytic(), "{shape}");
    }
}
