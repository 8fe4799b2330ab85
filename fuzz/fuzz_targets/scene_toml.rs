//! Scene TOML text. Relative file references resolve against a folder holding one small file of
//! each kind a scene names (written once per process), so the scene reader's own checks are what
//! the fuzzer meets, not missing files.
#![no_main]
#[path = "common.rs"]
mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

fn assets() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = common::file_with(b"", "scene-assets");
        let _ = std::fs::remove_file(&dir);
        std::fs::create_dir_all(&dir).expect("the assets folder is writable");
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n";
        std::fs::write(dir.join("mesh.obj"), obj).expect("writable");
        let png = image::RgbImage::from_pixel(2, 2, image::Rgb([128, 128, 128]));
        png.save(dir.join("tex.png")).expect("writable");
        let env = image::Rgb32FImage::from_pixel(4, 2, image::Rgb([0.5, 0.5, 0.5]));
        env.save(dir.join("env.exr")).expect("writable");
        dir
    })
}

libfuzzer_sys::fuzz_target!(|text: &str| {
    let _ = lobes_render::scene_file::from_str(text, "fuzz.toml", assets());
});
