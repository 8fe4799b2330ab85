//! Renders a scene file on the CPU and on the GPU and prints how far the images are apart:
//!
//! ```text
//! cargo run -p lobes-gpu --release --example compare -- SCENE.toml OUT_DIR [SPP]
//! ```
//!
//! OUT_DIR receives cpu.exr, gpu.exr and diff.png (|GPU - CPU| x 10, sRGB).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 2 && args.len() != 3 {
        return Err("usage: compare SCENE.toml OUT_DIR [SPP]".into());
    }
    let mut scene = lobes_render::scene_file::load(&PathBuf::from(&args[0]))?;
    if let Some(spp) = args.get(2) {
        scene.spp = spp.parse()?;
    }
    let out = PathBuf::from(&args[1]);
    std::fs::create_dir_all(&out)?;
    let cancel = AtomicBool::new(false);
    let t = Instant::now();
    let cpu = lobes_render::render::render(&scene, &|_, _| {}, &cancel);
    println!("CPU {:.2} s", t.elapsed().as_secs_f64());
    let gpu = lobes_gpu::Gpu::new()?;
    let t = Instant::now();
    let g = gpu.render(&scene, &|_, _| {}, &cancel)?;
    println!("GPU {:.2} s on {} ({} dispatches)", t.elapsed().as_secs_f64(), gpu.adapter_name(), g.dispatches);
    let diff = lobes_render::film::Image {
        width: g.image.width,
        height: g.image.height,
        pixels: cpu.image.pixels.iter().zip(&g.image.pixels).map(|(a, b)| (*b - *a).abs() * 10.0).collect(),
    };
    cpu.image.save(&out.join("cpu.exr"), 0.0)?;
    g.image.save(&out.join("gpu.exr"), 0.0)?;
    cpu.image.save(&out.join("cpu.png"), 0.0)?;
    g.image.save(&out.join("gpu.png"), 0.0)?;
    diff.save(&out.join("diff.png"), 0.0)?;
    let mut abs: Vec<f32> = diff.pixels.iter().flat_map(|p| (*p / 10.0).to_array()).collect();
    abs.sort_unstable_by(f32::total_cmp);
    let mean = abs.iter().map(|&x| x as f64).sum::<f64>() / abs.len() as f64;
    let p999 = abs[((abs.len() - 1) as f64 * 0.999).round() as usize];
    let signed = cpu.image.pixels.iter().zip(&g.image.pixels).map(|(a, b)| (*b - *a).as_dvec3()).sum::<glam::DVec3>()
        / cpu.image.pixels.len() as f64;
    println!(
        "mean |GPU - CPU| {mean:.5}, p999 {p999:.5}, mean GPU - CPU per channel {:.6} {:.6} {:.6}; bad samples {}, \
         tangent fallbacks GPU {} CPU {}",
        signed.x, signed.y, signed.z, g.bad_samples, g.tangent_fallbacks, cpu.stats.tangent_fallbacks
    );
    Ok(())
}
