//! Bad scene files get errors that name the file, the line and column, the field and what is
//! allowed; nothing panics and nothing large is allocated first.

use lobes::envmap::EnvSampling;
use lobes_render::scene_file;
use std::path::Path;

const CAMERA: &str = "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n";

fn error(text: &str) -> String {
    match scene_file::from_str(text, "bad.toml", Path::new(".")) {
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
fn syntax_errors_give_line_and_column() {
    let msg = error("[camera]\nposition = [0, 0, 4\nlook_at = [0, 0, 0]\n");
    assert!(msg.starts_with("bad.toml:2:") || msg.starts_with("bad.toml:3:"), "{msg}");
}

#[test]
fn type_errors_name_the_field_and_its_line() {
    let msg = error(&format!("{CAMERA}fov = \"wide\"\n"));
    assert_mentions(&msg, &["bad.toml:4:", "camera.fov", "expected a number"]);
}

#[test]
fn unknown_keys_are_all_listed_with_suggestions() {
    let msg = error(&format!("{CAMERA}fvo = 30\nlook_a = 1\n"));
    assert_mentions(&msg, &["fvo (did you mean fov?)", "look_a (did you mean look_at?)", "known keys"]);
    let msg = error(&format!("{CAMERA}[[shapes]]\ntype = \"sphere\"\nradus = 2\nmaterial = \"white_lambert\"\n"));
    assert_mentions(&msg, &["bad.toml:6:", "shapes[0].radus", "did you mean radius?"]);
    let msg = error(&format!("{CAMERA}[rendr]\nspp = 4\n"));
    assert_mentions(&msg, &["rendr (did you mean render?)"]);
}

#[test]
fn absurd_sizes_are_refused_before_allocation() {
    let msg = error(&format!("{CAMERA}[film]\nwidth = 1000000\nheight = 1000000\n"));
    assert_mentions(&msg, &["film.width", "[1, 16384]", "1000000"]);
    let msg = error(&format!("{CAMERA}[film]\nwidth = 16384\nheight = 16384\n"));
    assert_mentions(&msg, &["exceeds the limit"]);
    let msg = error(&format!("{CAMERA}[render]\nspp = 1000000000\n"));
    assert_mentions(&msg, &["render.spp", "1048576"]);
}

#[test]
fn nan_negative_and_out_of_range_values_are_refused() {
    let msg = error(&format!("{CAMERA}[[shapes]]\ntype = \"sphere\"\nradius = nan\nmaterial = \"white_lambert\"\n"));
    assert_mentions(&msg, &["shapes[0].radius", "finite"]);
    let msg = error(&format!("{CAMERA}[[shapes]]\ntype = \"sphere\"\nradius = -1\nmaterial = \"white_lambert\"\n"));
    assert_mentions(&msg, &["shapes[0].radius", "-1"]);
    let msg = error(&format!("{CAMERA}[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = [1, -2, 1]\n"));
    assert_mentions(&msg, &["lights[0].intensity", "[0,"]);
    let msg = error(&format!("{CAMERA}fov = 180\n"));
    assert_mentions(&msg, &["camera.fov"]);
}

#[test]
fn degenerate_cameras_and_directions_are_refused() {
    let msg = error("[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 4]\n");
    assert_mentions(&msg, &["camera.look_at", "no viewing direction"]);
    let msg = error("[camera]\nposition = [0, 4, 0]\nlook_at = [0, 0, 0]\n");
    assert_mentions(&msg, &["parallel"]);
    let msg = error(&format!("{CAMERA}[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\nirradiance = 1\n"));
    assert_mentions(&msg, &["lights[0].direction", "zero"]);
}

#[test]
fn materials_errors_point_into_the_material() {
    let msg = error(&format!(
        "{CAMERA}[[shapes]]\ntype = \"sphere\"\nmaterial = {{ model = \"ward\", alpha_x = -0.1, alpha_y = 0.2 }}\n"
    ));
    assert_mentions(&msg, &["bad.toml:6:", "shapes[0].material.alpha_x"]);
    let msg = error(&format!("{CAMERA}[[shapes]]\ntype = \"sphere\"\nmaterial = \"brushed_alumnium\"\n"));
    assert_mentions(&msg, &["did you mean \"brushed_aluminium\"?"]);
    let msg = error(&format!("{CAMERA}[materials]\nsteel = {{ model = \"phong\", n = -3 }}\n"));
    assert_mentions(&msg, &["materials.steel"]);
}

#[test]
fn missing_files_name_their_path() {
    let msg = error(&format!("{CAMERA}[environment]\nfile = \"no/such/map.exr\"\n"));
    assert_mentions(&msg, &["environment.file", "no/such/map.exr"]);
    let msg = error(&format!("{CAMERA}[[shapes]]\ntype = \"sphere\"\nmaterial = \"missing.toml\"\n"));
    assert_mentions(&msg, &["missing.toml"]);
    let e = scene_file::load(Path::new("/no/such/scene.toml")).unwrap_err().to_string();
    assert_mentions(&e, &["/no/such/scene.toml", "cannot read"]);
}

#[test]
fn a_scene_needs_a_camera() {
    let msg = error("[[shapes]]\ntype = \"sphere\"\nmaterial = \"white_lambert\"\n");
    assert_mentions(&msg, &["camera", "missing"]);
}

#[test]
fn environment_sampling_takes_the_envmap_names() {
    let map = format!("{}/../../scenes/env/bench-sky.exr", env!("CARGO_MANIFEST_DIR"));
    for name in EnvSampling::NAMES {
        let text = format!("{CAMERA}[environment]\nfile = \"{map}\"\nsampling = \"{name}\"\n");
        let s = scene_file::from_str(&text, "test.toml", Path::new(".")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.environment.expect("an environment").sampling().name(), name);
    }
    let msg = error(&format!("{CAMERA}[environment]\nfile = \"{map}\"\nsampling = \"uniform\"\n"));
    assert_mentions(&msg, &["environment.sampling", "uniform", "compensated, luminance"]);
}
