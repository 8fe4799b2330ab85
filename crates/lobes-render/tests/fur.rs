//! Fur on surfaces: the fakefur material with hair sizes from a shape's `fur` table (constants or
//! textures), checked by rendering.
//!
//! Each pixel draws from its own seeded generator, and a fur shader consumes the same random
//! numbers whatever its density, so two renders of one view differ only where the shading
//! differs: where it is equal, the pixels are bit-identical. Most views here use point lights and
//! direct lighting, where every value is an evaluation of f (no sampled direction carries light).

use glam::Vec3;
use lobes_render::render::{Rendered, render};
use lobes_render::scene::{FurMaps, Scene};
use lobes_render::scene_file;
use lobes_render::texture::Scalar;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// The repository's scenes/ folder (textures and meshes are found relative to it).
fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn scene(text: &str) -> Scene {
    scene_file::from_str(text, "fur-test.toml", &scenes_dir()).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn error(text: &str) -> String {
    match scene_file::from_str(text, "bad.toml", &scenes_dir()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{msg:?} lacks {p:?}");
    }
}

fn run(s: &Scene) -> Rendered {
    render(s, &|_, _| {}, &AtomicBool::new(false))
}

/// A folder of its own under Cargo's scratch space for integration tests.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fur-tests").join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A fakefur material as an inline table: `hair` and `skin` are TOML key-value lists.
fn fur(skin: &str, hair: &str) -> String {
    format!("{{ model = \"fakefur\", skin = {skin}, {hair} }}")
}

const HAIR: &str = "kd = [0.5, 0.3, 0.15], ks = [0.3, 0.3, 0.3], exponent = 20, density = 150, \
                    hair_length = 1, radius_base = 0.01, radius_top = 0.005, hair_elevation = 20";
const SKIN: &str = "{ model = \"lambert\", albedo = [0.6, 0.4, 0.35] }";

/// 32 x 32 pixels, one point light, direct lighting, 2 samples per pixel, camera at `camera`
/// looking at the origin (`fov` degrees across), and `shape` (TOML keys of one `[[shapes]]`).
fn view(camera: [f32; 3], fov: f32, light: [f32; 3], shape: &str) -> String {
    format!(
        "[film]\nwidth = 32\nheight = 32\nfilter = \"box\"\n[render]\nspp = 2\nintegrator = \"direct\"\n\
         [camera]\nposition = {camera:?}\nlook_at = [0, 0, 0]\nfov = {fov}\n\
         [[lights]]\ntype = \"point\"\nposition = {light:?}\nintensity = 20\n\
         [[shapes]]\n{shape}\n"
    )
}

/// The blob mesh (UVs, no tangents: the hair follows dp/du) under the studio environment and a
/// point light, path traced to depth 3, 32 x 32 pixels at 2 samples per pixel.
fn blob(material: &str, extra: &str) -> String {
    format!(
        "[film]\nwidth = 32\nheight = 32\n[render]\nspp = 2\nintegrator = \"path\"\nmax_depth = 3\n\
         [camera]\nposition = [0, 0.5, 3.5]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [environment]\nfile = \"env/studio.exr\"\n\
         [[lights]]\ntype = \"point\"\nposition = [2.5, 2, 2]\nintensity = 20\n\
         [[shapes]]\ntype = \"mesh\"\nfile = \"meshes/blob.obj\"\nmaterial = {material}\n{extra}\n"
    )
}

fn lit_pixels(r: &Rendered) -> usize {
    r.image.pixels.iter().filter(|p| p.max_element() > 0.0).count()
}

#[test]
fn fur_of_density_zero_on_a_mesh_renders_the_bare_skin_exactly() {
    // With no hair, alpha_f = 0 both ways: f is the skin's value and the fur's sampler picks the
    // skin's own with probability 1, so even the sampled directions (environment, bounces) match.
    for skin in ["\"skin\"", "\"brushed_aluminium\""] {
        let bare = run(&scene(&blob(skin, "")));
        assert!(lit_pixels(&bare) > 200, "the blob must fill part of the image");
        // Zero density in the material, in the fur table, and from an all-black texture.
        let cases = [
            blob(&fur(skin, &HAIR.replace("density = 150", "density = 0")), ""),
            blob(&fur(skin, HAIR), "fur = { density = 0 }"),
            blob(&fur(skin, HAIR), &format!("fur = {{ density = {{ file = \"{}\", scale = 500 }} }}", black_png())),
        ];
        for text in &cases {
            let r = run(&scene(text));
            assert_eq!(r.stats.bad_samples, 0);
            for (i, (a, b)) in r.image.pixels.iter().zip(&bare.image.pixels).enumerate() {
                assert_eq!(a, b, "pixel {i}: fur of density 0 {a} differs from the bare skin {b}\n{text}");
            }
        }
        // The same fur with hair on it does differ (the comparison can fail).
        let hairy = run(&scene(&blob(&fur(skin, HAIR), "")));
        let differ = hairy.image.pixels.iter().zip(&bare.image.pixels).filter(|(a, b)| a != b).count();
        assert!(differ > 200, "{skin}: only {differ} pixels changed");
    }
}

/// An all-black 4 x 4 PNG (a density texture of zeros).
fn black_png() -> String {
    let path = scratch("black").join("black.png");
    image::GrayImage::new(4, 4).save(&path).unwrap();
    path.display().to_string()
}

/// A quad filling the view exactly: side 2 at distance 1 with a 90-degree field of view, so
/// that u = (x + 1/2) / 32 at pixel column x's centre.
fn quad(material: &str, extra: &str) -> String {
    view(
        [0.0, 0.0, 1.0],
        90.0,
        [1.5, 0.8, 0.6],
        &format!("type = \"quad\"\nwidth = 2\nheight = 2\nmaterial = {material}\n{extra}"),
    )
}

#[test]
fn a_density_texture_that_is_zero_on_one_half_shows_the_skin_there_and_the_fur_elsewhere() {
    // 64 x 1 texels: 0 for u < 1/2, 1 beyond. Bilinear lookups blend only within half a texel
    // (1/128) of u = 1/2 and of the wrap at u = 0; pixel columns cover 1/32 of u each.
    let dir = scratch("half");
    let path = dir.join("half.png");
    image::GrayImage::from_fn(64, 1, |x, _| image::Luma([if x < 32 { 0 } else { 255 }])).save(&path).unwrap();
    let dense = 150.0;
    let textured = run(&scene(&quad(
        &fur(SKIN, HAIR),
        &format!("fur = {{ density = {{ file = \"{}\", channel = \"r\", scale = {dense} }} }}", path.display()),
    )));
    let skin = run(&scene(&quad(&fur(SKIN, HAIR), "fur = { density = 0 }")));
    let furry = run(&scene(&quad(&fur(SKIN, HAIR), &format!("fur = {{ density = {dense} }}"))));
    let column = |r: &Rendered, x: u32| (0..32).map(|y| r.image.get(x, y)).collect::<Vec<Vec3>>();
    for x in 1..=14 {
        assert_eq!(column(&textured, x), column(&skin, x), "column {x} (u < 1/2) must be the bare skin");
        assert_ne!(column(&furry, x), column(&skin, x), "column {x}: fur and skin must differ");
    }
    for x in 17..=30 {
        assert_eq!(column(&textured, x), column(&furry, x), "column {x} (u > 1/2) must be the full fur");
    }
}

fn sphere(material: &str, extra: &str) -> String {
    view(
        [0.0, 0.0, 4.0],
        34.0,
        [3.0, 2.0, 2.5],
        &format!("type = \"sphere\"\nrotate = {{ axis = [1, 0, 0], angle = -70 }}\nmaterial = {material}\n{extra}"),
    )
}

/// The largest difference between two renders relative to the brightest pixel of the first.
fn relative_difference(a: &Rendered, b: &Rendered) -> f32 {
    let peak = a.image.pixels.iter().map(|p| p.max_element()).fold(0.0, f32::max);
    assert!(peak > 0.0, "a black render proves nothing");
    let d = a.image.pixels.iter().zip(&b.image.pixels).map(|(p, q)| (*p - *q).abs().max_element()).fold(0.0, f32::max);
    d / peak
}

#[test]
fn hair_along_the_normal_does_not_care_where_the_tangent_points() {
    // hair_elevation = 90 turns the hair tangent onto N: every term of the model then depends on
    // the directions' angles to N alone, over an isotropic skin.
    let upright = HAIR.replace("hair_elevation = 20", "hair_elevation = 90");
    let tilted = HAIR.replace("hair_elevation = 20", "hair_elevation = 30");
    let render_with = |hair: &str, rotation: &str| run(&scene(&sphere(&fur(SKIN, hair), rotation)));
    let base = render_with(&upright, "tangent = \"uv\"");
    for rotation in ["tangent = \"uv\"\ntangent_rotation = 37", "tangent = { type = \"axis\", direction = [0, 1, 0] }"]
    {
        let d = relative_difference(&base, &render_with(&upright, rotation));
        // cos(90 degrees) in f32 leaves the hair 4e-8 off N, and the frames' rounding is ~1e-7.
        assert!(d < 1e-5, "{rotation}: hair along N changed by {d} of the peak");
        // Tilted hair does follow the tangent: the check can fail.
        let d = relative_difference(&render_with(&tilted, "tangent = \"uv\""), &render_with(&tilted, rotation));
        assert!(d > 0.02, "{rotation}: tilted hair changed by only {d} of the peak");
    }
}

#[test]
fn more_hair_moves_every_pixel_monotonically_to_the_dense_fur_limit() {
    // The light sits at the camera, so wi = wo at every point and alpha_f(wi) = alpha_f(wo) = a.
    // Black hair over a white skin: f = (1 - a)^2 f_skin falls to exactly 0 (a = 1 once exp
    // underflows). Bright hair with s = 1/2 over a dim skin: f = a (1 - a/2) H + (1 - a)^2 S,
    // increasing in a when H >= 2 S, toward H / 2.
    let at_camera = |material: &str| {
        let text = view(
            [0.0, 0.0, 4.0],
            34.0,
            [0.0, 0.0, 4.0],
            &format!("type = \"sphere\"\ntangent = \"uv\"\nmaterial = {material}\n"),
        );
        scene(&text)
    };
    let densities = [0.0, 5.0, 20.0, 60.0, 200.0, 1000.0, 1e6];
    let cases = [
        ("black hair", "kd = 0, ks = 0", "{ model = \"lambert\", albedo = 0.9 }", -1.0),
        ("bright hair", "kd = 0.6, ks = 0.1, hair_shadow = 0.5", "{ model = \"lambert\", albedo = 0.15 }", 1.0),
    ];
    for (name, hair, skin, sign) in cases {
        let base = at_camera(&fur(skin, &format!("{hair}, density = 0")));
        let renders: Vec<Rendered> = densities
            .iter()
            .map(|&d| {
                let mut s = base.clone();
                let maps = FurMaps {
                    density: Scalar::Constant(d),
                    hair_length: Scalar::Constant(1.0),
                    radius_base: Scalar::Constant(0.01),
                    radius_top: Scalar::Constant(0.005),
                };
                s.objects[0].fur = Some(maps);
                run(&s)
            })
            .collect();
        let limit = &renders[densities.len() - 1];
        let mut checked = 0;
        for i in 0..renders[0].image.pixels.len() {
            let v: Vec<f32> = renders.iter().map(|r| r.image.pixels[i].y).collect();
            if v[0] == 0.0 {
                continue;
            }
            checked += 1;
            for k in 1..v.len() {
                assert!(
                    sign * (v[k] - v[k - 1]) >= 0.0,
                    "{name}, pixel {i}: density {} gives {} after {} at density {}",
                    densities[k],
                    v[k],
                    v[k - 1],
                    densities[k - 1]
                );
            }
            assert!(sign * (v[1] - v[0]) > 0.0, "{name}, pixel {i}: 5 hairs per unit area changed nothing");
            if sign < 0.0 {
                assert_eq!(limit.image.pixels[i], Vec3::ZERO, "{name}, pixel {i}: opaque black hair");
            }
        }
        assert!(checked > 300, "{name}: {checked} pixels on the sphere");
    }
}

#[test]
fn the_furry_scenes_load_and_render_without_nan() {
    for name in ["furry-sphere.toml", "furry-mesh.toml"] {
        let path = scenes_dir().join(name);
        let mut s = scene_file::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let textured = |x: &Scalar| matches!(x, Scalar::Texture { .. });
        assert!(
            s.objects.iter().filter_map(|o| o.fur.as_ref()).any(|f| textured(&f.density) || textured(&f.hair_length)),
            "{name}: a furry shape with a textured density or hair length"
        );
        assert!(s.environment.is_some() && !s.lights.is_empty(), "{name}: an environment and a light");
        // The camera works in film fractions, so a film of the same aspect keeps the view.
        let (w, h) = (s.film.width, s.film.height);
        s.film.width = 24;
        s.film.height = (24 * h).div_ceil(w);
        s.spp = 4;
        let r = run(&s);
        assert_eq!(r.stats.bad_samples, 0, "{name}");
        assert!(r.image.pixels.iter().all(|p| p.is_finite() && p.min_element() >= 0.0), "{name}");
        assert!(lit_pixels(&r) > 24 * 24 / 2, "{name}: mostly black");
    }
}

#[test]
fn bad_fur_input_names_the_field() {
    let shape = |fur_table: &str| blob(&fur(SKIN, HAIR), &format!("fur = {fur_table}"));
    assert_mentions(&error(&shape("{ density = -1 }")), &["shapes[0].fur.density", "-1", "[0, 1000000]"]);
    assert_mentions(&error(&shape("{ hair_length = nan }")), &["shapes[0].fur.hair_length", "finite"]);
    assert_mentions(&error(&shape("{ radius_top = \"thin\" }")), &["shapes[0].fur.radius_top", "a string"]);
    assert_mentions(&error(&shape("{ densty = 3 }")), &["densty (did you mean density?)"]);
    assert_mentions(
        &error(&shape("{ density = { file = \"no/such/density.png\" } }")),
        &["shapes[0].fur.density.file", "no/such/density.png"],
    );
    assert_mentions(
        &error(&shape("{ density = { file = \"textures/tiger-stripes.png\", channel = \"x\" } }")),
        &["shapes[0].fur.density.channel", "\"x\""],
    );
    assert_mentions(
        &error(&shape("{ density = { file = \"textures/tiger-stripes.png\", scale = -2 } }")),
        &["shapes[0].fur.density.scale", "-2"],
    );
    // Float textures can hold values that no scale check catches: 3 x 1e6 and -0.5 x 10.
    let dir = scratch("range");
    let exr = |name: &str, v: f32| {
        let p = dir.join(name);
        image::Rgb32FImage::from_pixel(2, 2, image::Rgb([v, v, v])).save(&p).unwrap();
        p.display().to_string()
    };
    let big = exr("big.exr", 3.0);
    let negative = exr("negative.exr", -0.5);
    assert_mentions(
        &error(&shape(&format!("{{ radius_base = {{ file = \"{big}\", scale = 1000000 }} }}"))),
        &["shapes[0].fur.radius_base.file", "3000000", "radius_base must stay in [0, 1000000]"],
    );
    assert_mentions(
        &error(&shape(&format!("{{ density = {{ file = \"{negative}\", scale = 10 }} }}"))),
        &["shapes[0].fur.density.file", "-5", "density must stay in [0, 1000000]"],
    );
    // A fur table needs a fur material.
    let msg = error(&blob(SKIN, "fur = { density = 10 }"));
    assert_mentions(&msg, &["shapes[0].fur", "fakefur"]);
    // The material's own checks still name the material's fields.
    let msg = error(&blob(&fur(SKIN, &HAIR.replace("density = 150", "density = -3")), ""));
    assert_mentions(&msg, &["shapes[0].material.density", "-3"]);
}

// Input checks of the fur table that go beyond each value's own range.

#[test]
fn a_fur_texture_on_a_mesh_without_uvs_is_refused() {
    // pillow.obj has no texture coordinates; its hits report uv = (0, 0) (geometry/mesh.rs), so a
    // textured density would be the texel at (0, 0) all over the mesh. The tangent field's own
    // check (scene_file/mod.rs, `tangent.needs_uv()`) refuses uv-based tangents there; the fur
    // table's textures need the same check.
    let text = view(
        [0.0, 0.5, 3.5],
        40.0,
        [2.5, 2.0, 2.0],
        &format!(
            "type = \"mesh\"\nfile = \"meshes/pillow.obj\"\ntangent = {{ type = \"axis\", direction = [0, 1, 0] }}\n\
             material = {}\nfur = {{ density = {{ file = \"textures/tiger-stripes.png\", scale = 100 }} }}\n",
            fur(SKIN, HAIR)
        ),
    );
    assert_mentions(&error(&text), &["shapes[0].fur.density", "uv"]);
}

#[test]
fn a_fur_table_with_hairs_wider_at_the_tip_is_refused() {
    // The material refuses radius_top > radius_base ("hairs taper", models/fakefur.rs); the fur
    // table's constants bypass that check (scene_file/mod.rs, `fur_maps`).
    let msg = error(&blob(&fur(SKIN, HAIR), "fur = { radius_base = 0.002, radius_top = 0.02 }"));
    assert_mentions(&msg, &["shapes[0].fur.radius_top", "radius_base"]);
}
