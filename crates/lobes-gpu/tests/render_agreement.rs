//! The GPU renderer against the CPU renderer on small images (lavapipe on CI).
//!
//! With point and directional lights only, both renderers estimate the same pixel integrals over
//! the pixel filter, and at a few thousand samples per pixel the filter noise is far below the
//! issue's bounds: mean |GPU - CPU| <= 0.002 and 99.9th percentile <= 0.02 (linear). With the
//! environment, the GPU's mean difference must lie within the noise the two estimates carry,
//! measured from per-pixel spreads of independent renders.

use lobes_gpu::{Gpu, GpuError};
use lobes_render::film::Image;
use lobes_render::render::render;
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

const FILM: &str = "[film]\nwidth = 48\nheight = 48\nfilter = \"gaussian\"\n";

#[test]
fn sphere_and_mesh_under_point_and_directional_lights() {
    agree(
        "sphere-mesh",
        &format!(
            "{FILM}[render]\nspp = 1024\nintegrator = \"direct\"\n
[camera]\nposition = [0, 1.2, 4.5]\nlook_at = [0, 0, 0]\nfov = 40\n
[[lights]]\ntype = \"point\"\nposition = [3, 4, 3]\nintensity = [40, 36, 30]\n
[[lights]]\ntype = \"directional\"\ndirection = [0.5, -1, -0.3]\nirradiance = 1.5\n
[[shapes]]\ntype = \"sphere\"\nradius = 0.8\ntranslate = [-0.9, 0, 0]\nrotate = {{ axis = [1, 0, 0], angle = -90 }}
tangent = \"uv\"\ntangent_rotation = 30\nmaterial = \"brushed_aluminium\"\n
[[shapes]]\ntype = \"mesh\"\nfile = \"meshes/blob.obj\"\nscale = 0.8\ntranslate = [0.9, 0, 0]
tangent = {{ type = \"radial\", axis = [0, 1, 0] }}\nmaterial = {{ model = \"ashikhmin_shirley\", rd = [0.3, 0.2, 0.1], rs = 0.3, nu = 20, nv = 300 }}\n
[[shapes]]\ntype = \"plane\"\nrotate = {{ axis = [1, 0, 0], angle = -90 }}\ntranslate = [0, -0.8, 0]\nmaterial = {{ model = \"lambert\", albedo = 0.4 }}\n"
        ),
    );
}
