//! The example scenes in scenes/: each loads, says what it shows, and renders a tiny image
//! without bad samples; and mesh and texture errors reached through scene files.

use lobes_render::render::render;
use lobes_render::scene::Scene;
use lobes_render::scene_file;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

/// Every `scenes/*.toml`, sorted.
fn scene_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .expect("scenes/ is readable")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn the_example_scenes_are_there() {
    let names: Vec<String> =
        scene_files().iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    for expected in ["area-light.toml", "bench-path.toml", "bench-sphere.toml", "showcase.toml", "tangent-map.toml"] {
        assert!(names.iter().any(|n| n == expected), "scenes/{expected} is missing; found {names:?}");
    }
}

#[test]
fn every_scene_starts_with_a_comment_saying_what_it_shows() {
    for path in scene_files() {
        let text = std::fs::read_to_string(&path).unwrap();
        let first = text.lines().next().unwrap_or("");
        assert!(first.starts_with("# ") && first.len() > 20, "{}: no header comment", path.display());
    }
}

/// A copy of `scene` at `width` pixels across (the height keeping the aspect ratio, so the
/// camera's field of view, fixed at load, is not stretched much) and `spp` samples.
fn tiny(scene: &Scene, width: u32, spp: u32) -> Scene {
    let mut s = scene.clone();
    let aspect = scene.film.height as f32 / scene.film.width as f32;
    s.film.width = width;
    s.film.height = ((width as f32 * aspect).round() as u32).max(1);
    s.spp = spp;
    s
}

#[test]
fn every_scene_loads_and_renders_a_tiny_image_without_bad_samples() {
    for path in scene_files() {
        let scene = scene_file::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!scene.objects.is_empty(), "{}: no objects", path.display());
        let s = tiny(&scene, 24, 2);
        let r = render(&s, &|_, _| {}, &AtomicBool::new(false));
        let name = path.display();
        assert_eq!(r.stats.bad_samples, 0, "{name}: NaN or infinite samples");
        assert_eq!(r.image.pixels.len(), (s.film.width * s.film.height) as usize);
        assert!(
            r.image.pixels.iter().all(|p| p.is_finite() && p.min_element() >= 0.0),
            "{name}: a pixel is negative or not finite"
        );
        // Something is lit, and the image is not one flat colour.
        let lit = r.image.pixels.iter().filter(|p| p.max_element() > 1e-3).count();
        assert!(lit > r.image.pixels.len() / 4, "{name}: only {lit} lit pixels");
        let first = r.image.pixels[0];
        assert!(r.image.pixels.iter().any(|p| (*p - first).abs().max_element() > 1e-3), "{name}: a flat image");
    }
}

const CAMERA: &str = "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n";

/// The error of a scene holding one shape with `keys`, read from scenes/.
fn shape_error(keys: &str) -> String {
    let text = format!("{CAMERA}[[shapes]]\nmaterial = \"brushed_aluminium\"\n{keys}\n");
    match scene_file::from_str(&text, "mesh.toml", &scenes_dir()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{msg:?} lacks {p:?}");
    }
}

#[test]
fn uv_based_tangents_on_a_mesh_without_uvs_are_refused() {
    let pillow = "type = \"mesh\"\nfile = \"meshes/pillow.obj\"";
    let msg = shape_error(&format!("{pillow}\ntangent = \"uv\""));
    assert_mentions(&msg, &["mesh.toml:", "shapes[0].tangent", "pillow.obj", "uv", "radial, concentric or axis"]);
    let msg = shape_error(&format!("{pillow}\ntangent = \"mikktspace\""));
    assert_mentions(&msg, &["shapes[0].tangent", "pillow.obj", "UVs"]);
    let msg = shape_error(&format!(
        "{pillow}\ntangent = {{ type = \"map\", file = \"textures/tangent-engine-turned.png\" }}"
    ));
    assert_mentions(&msg, &["shapes[0].tangent", "pillow.obj", "uv"]);
    let msg = shape_error(&format!(
        "{pillow}\ntangent = {{ type = \"radial\" }}\ntangent_rotation = {{ file = \"textures/rotation-parquet.png\" }}"
    ));
    assert_mentions(&msg, &["shapes[0].tangent", "pillow.obj", "uv"]);
    // The sources that need no uv work on it.
    for ok in [
        "{ type = \"radial\" }",
        "{ type = \"concentric\", axis = [0, 1, 0] }",
        "{ type = \"axis\", direction = [1, 0, 0] }",
    ] {
        let text = format!("{CAMERA}[[shapes]]\nmaterial = \"brushed_aluminium\"\n{pillow}\ntangent = {ok}\n");
        scene_file::from_str(&text, "mesh.toml", &scenes_dir()).unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
}

#[test]
fn a_missing_mesh_names_its_path() {
    let msg = shape_error("type = \"mesh\"\nfile = \"meshes/no-such-mesh.obj\"");
    assert_mentions(&msg, &["mesh.toml:", "shapes[0].file", "meshes/no-such-mesh.obj"]);
    let msg = shape_error("type = \"mesh\"\nfile = \"meshes/no-such-mesh.gltf\"");
    assert_mentions(&msg, &["shapes[0].file", "meshes/no-such-mesh.gltf"]);
    let msg = shape_error("type = \"mesh\"\nfile = \"meshes/README.md\"");
    assert_mentions(&msg, &["shapes[0].file", "README.md", ".obj, .gltf, .glb"]);
    let msg = shape_error("type = \"mesh\"");
    assert_mentions(&msg, &["shapes[0].file", "missing"]);
}

#[test]
fn a_missing_texture_names_its_path() {
    let msg = shape_error("type = \"quad\"\ntangent = { type = \"map\", file = \"textures/no-such-map.png\" }");
    assert_mentions(&msg, &["mesh.toml:", "shapes[0].tangent.file", "textures/no-such-map.png"]);
    let msg = shape_error("type = \"disc\"\ntangent_rotation = { file = \"textures/no-such-rotation.png\" }");
    assert_mentions(&msg, &["shapes[0].tangent_rotation.file", "textures/no-such-rotation.png"]);
    let text = format!(
        "{CAMERA}[[shapes]]\nmaterial = \"brown_fur\"\nfur = {{ density = {{ file = \"textures/no-such-density.png\" }} }}\n"
    );
    let msg = scene_file::from_str(&text, "fur.toml", &scenes_dir()).unwrap_err().to_string();
    assert_mentions(&msg, &["fur.toml:", "shapes[0].fur.density.file", "textures/no-such-density.png"]);
}

#[test]
fn a_tangent_map_must_be_colour_data() {
    // A one-channel image cannot hold a direction.
    let msg = shape_error("type = \"quad\"\ntangent = { type = \"map\", file = \"textures/rotation-parquet.png\" }");
    assert_mentions(&msg, &["shapes[0].tangent", "rotation-parquet.png", "channel"]);
}
