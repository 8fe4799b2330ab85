//! What the fuzz targets share: a scratch file for readers that take a path (the extension picks
//! the format, as it does for users), and a check of the frame contract on whatever material a
//! reader accepts.

#![allow(dead_code)] // each target uses part of this module

use glam::Vec3;
use lobes::{Bsdf, Material};
use std::path::PathBuf;

/// `bytes` written to this process's scratch file ending in `.ext`, in memory where the system
/// has a RAM disk (a path-taking reader then reads no disk).
pub fn file_with(bytes: &[u8], ext: &str) -> PathBuf {
    let shm = std::path::Path::new("/dev/shm");
    let root = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    let path = root.join(format!("lobes-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&path, bytes).expect("the scratch file is writable");
    path
}

/// Directions that reach every branch of the models: the normal, grazing, mirror and tangent
/// configurations.
const DIRECTIONS: [[f32; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [0.6, 0.0, 0.8],
    [-0.6, 0.0, 0.8],
    [0.0, 0.6, 0.8],
    [0.999_999, 0.0, 0.001_414],
    [0.3, -0.4, 0.866_025],
];

/// A material a reader accepted keeps the frame contract: f finite and non-negative, samples
/// with finite weights. A NaN here would be a silent NaN in a user's render.
pub fn check_material(m: &Material) {
    for wi in DIRECTIONS.map(Vec3::from_array) {
        for wo in DIRECTIONS.map(Vec3::from_array) {
            let (wi, wo) = (wi.normalize(), wo.normalize());
            let f = m.eval(wi, wo);
            assert!(f.is_finite() && f.cmpge(Vec3::ZERO).all(), "f({wi}, {wo}) = {f}");
        }
        if let Some(s) = m.sample(wi.normalize(), [0.3, 0.7, 0.5]) {
            assert!(s.weight.is_finite() && s.pdf.is_finite() && s.pdf > 0.0, "sample {s:?}");
        }
    }
}

/// `bytes` as a measured file ending in `.ext`, read as a material and checked.
pub fn measured(bytes: &[u8], ext: &str) -> PathBuf {
    let path = file_with(bytes, ext);
    let source = serde_json::json!({"model": "measured", "file": path});
    if let Ok(m) = Material::from_value(&source, "fuzz") {
        check_material(&m);
    }
    path
}

/// `bytes` as an image file ending in `.ext`, read as an environment map and as a data texture.
pub fn image(bytes: &[u8], ext: &str) {
    let path = file_with(bytes, ext);
    let _ = lobes::envmap::EnvMap::from_file(&path, 0.0);
    let _ = lobes_render::texture::Texture::load(&path, lobes_render::texture::Encoding::Linear);
}
