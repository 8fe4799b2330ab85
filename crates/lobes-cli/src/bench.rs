//! `lobes bench`: batch-evaluation throughput, the median of several timed runs after a warm-up;
//! with `--gpu`, the GPU renderer's frames per second.

use anyhow::Result;
use glam::{Affine3A, Vec3};
use lobes::Material;
use lobes::batch::{SoaVec, eval_batch};
use lobes::rng::Rng;
use lobes_render::camera::Camera;
use lobes_render::film::Filter;
use lobes_render::geometry::{Geometry, Instance, Shape};
use lobes_render::light::Light;
use lobes_render::sampler::Sampler;
use lobes_render::scene::{FilmSettings, Integrator, Object, Scene};
use lobes_render::tangent::{Rotation, TangentField, TangentSource};
use std::time::Instant;

/// Uniform random pairs on the upper hemisphere, as the Mitsuba anchor draws them.
pub fn random_pairs(n: usize, seed: u64) -> (SoaVec, SoaVec) {
    let mut rng = Rng::new(seed);
    let (mut wi, mut wo) = (SoaVec::zeros(n), SoaVec::zeros(n));
    for k in 0..n {
        for s in [&mut wi, &mut wo] {
            let d = rng.hemisphere();
            (s.x[k], s.y[k], s.z[k]) = (d.x, d.y, d.z);
        }
    }
    (wi, wo)
}

/// Median M evals/s of `runs` timed batch evaluations after one warm-up.
pub fn measure(m: &Material, wi: &SoaVec, wo: &SoaVec, out: &mut SoaVec, runs: usize) -> f64 {
    let mut rates = Vec::with_capacity(runs);
    for r in 0..=runs {
        let t = Instant::now();
        eval_batch(m, wi.view(), wo.view(), out.view_mut(), false);
        let dt = t.elapsed().as_secs_f64();
        if r > 0 {
            rates.push(wi.len() as f64 / dt / 1e6);
        }
    }
    rates.sort_by(f64::total_cmp);
    rates[rates.len() / 2]
}

/// Median M samples/s of `runs` timed passes of `Bsdf::sample` over the (wo, u) draws in
/// `wo`/`u`, after one warm-up, writing each sample's direction and weight.
pub fn measure_sampling(m: &Material, wo: &SoaVec, u: &SoaVec, runs: usize) -> f64 {
    use lobes::Bsdf;
    use rayon::prelude::*;
    let n = wo.len();
    let mut out = vec![(glam::Vec3::ZERO, glam::Vec3::ZERO); n];
    let mut rates = Vec::with_capacity(runs);
    for r in 0..=runs {
        let t = Instant::now();
        out.par_chunks_mut(1 << 14).enumerate().for_each(|(c, chunk)| {
            for (k, o) in chunk.iter_mut().enumerate() {
                let i = c * (1 << 14) + k;
                *o = m
                    .sample(wo.get(i), [u.x[i], u.y[i], u.z[i]])
                    .map_or((glam::Vec3::ZERO, glam::Vec3::ZERO), |s| (s.wi, s.weight));
            }
        });
        let dt = t.elapsed().as_secs_f64();
        if r > 0 {
            rates.push(n as f64 / dt / 1e6);
        }
    }
    rates.sort_by(f64::total_cmp);
    rates[rates.len() / 2]
}

/// Median M evals/s of `runs` timed evaluations of a fit's loss (`cbrt`, residuals and their sum
/// of squares) of `m` on `data`, after one warm-up.
pub fn measure_loss(m: &Material, data: &lobes::fit::FitData, runs: usize) -> Result<f64> {
    let residuals = lobes::fit::Residuals::new(data, lobes::fit::Loss::Cbrt);
    let mut rates = Vec::with_capacity(runs);
    for r in 0..=runs {
        let t = Instant::now();
        residuals.rms(m).ok_or_else(|| anyhow::anyhow!("the loss of the material on its own pairs is not finite"))?;
        let dt = t.elapsed().as_secs_f64();
        if r > 0 {
            rates.push(data.len() as f64 / dt / 1e6);
        }
    }
    rates.sort_by(f64::total_cmp);
    Ok(rates[rates.len() / 2])
}

pub fn run(materials: &[String], json: bool, pairs: usize, runs: usize, sampling: bool, loss: bool) -> Result<()> {
    anyhow::ensure!(pairs > 0 && runs > 0, "--pairs and --runs must be positive");
    let names: Vec<String> = if materials.is_empty() {
        lobes::presets::REPRESENTATIVE.iter().map(|s| s.to_string()).collect()
    } else {
        materials.to_vec()
    };
    let mats: Vec<Material> = names.iter().map(|n| Material::from_source(n)).collect::<Result<_, _>>()?;
    let (wi, wo) = random_pairs(pairs, 1);
    let mut out = SoaVec::zeros(pairs);
    let mut rows = Vec::new();
    // For sampling: the uniform numbers, drawn once (wi's slot holds them).
    let u = if sampling {
        let mut rng = Rng::new(2);
        let mut u = SoaVec::zeros(pairs);
        for k in 0..pairs {
            (u.x[k], u.y[k], u.z[k]) = (rng.uniform(), rng.uniform(), rng.uniform());
        }
        Some(u)
    } else {
        None
    };
    if !json {
        let what = if sampling {
            "sampling, {pairs} random pairs"
        } else if loss {
            "fit loss (cbrt), {pairs} fit pairs"
        } else {
            "batch eval, {pairs} random pairs"
        }
        .replace("{pairs}", &pairs.to_string());
        println!(
            "{what}, {} threads, SIMD {:?}, median of {runs} runs",
            rayon::current_num_threads(),
            lobes::batch::simd_level()
        );
    }
    for (name, m) in names.iter().zip(&mats) {
        let (rate, key, unit) = match &u {
            Some(u) => (measure_sampling(m, &wo, u, runs), "m_samples_per_s", "M samples/s"),
            None if loss => {
                let data = lobes::fit::FitData::from_material(m, pairs, 1).map_err(anyhow::Error::msg)?;
                (measure_loss(m, &data, runs)?, "m_evals_per_s", "M evals/s")
            }
            None => (measure(m, &wi, &wo, &mut out, runs), "m_evals_per_s", "M evals/s"),
        };
        if json {
            rows.push(serde_json::json!({"material": name, key: (rate * 10.0).round() / 10.0}));
        } else {
            println!("  {name:32} {rate:9.1} {unit}");
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(())
}

/// `lobes bench --render`: each scene rendered `runs` times after a warm-up, on every core; prints
/// the median M samples/s (and seconds), or with `json` a list of {"scene", "width", "height",
/// "spp", "median_s", "m_samples_per_s"}.
pub fn run_render(
    scenes: &[String],
    json: bool,
    runs: usize,
    spp: Option<u32>,
    sampler: Option<Sampler>,
) -> Result<()> {
    use std::sync::atomic::AtomicBool;
    anyhow::ensure!(!scenes.is_empty(), "--render needs one or more scene files");
    anyhow::ensure!(runs > 0, "--runs must be positive");
    if let Some(s) = spp {
        crate::render::check_spp(s)?;
    }
    let mut rows = Vec::new();
    if !json {
        println!("CPU render, {} threads, median of {runs} runs after one warm-up", rayon::current_num_threads());
    }
    for path in scenes {
        let mut scene = lobes_render::scene_file::load(std::path::Path::new(path))?;
        if let Some(s) = spp {
            scene.spp = s;
        }
        if let Some(s) = sampler {
            scene.sampler = s;
        }
        let never = AtomicBool::new(false);
        let mut times = Vec::with_capacity(runs);
        let mut samples = 0;
        for r in 0..=runs {
            let t = Instant::now();
            samples = lobes_render::render::render(&scene, &|_, _| {}, &never).samples;
            if r > 0 {
                times.push(t.elapsed().as_secs_f64());
            }
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let rate = samples as f64 / median / 1e6;
        let (w, h) = (scene.film.width, scene.film.height);
        if json {
            rows.push(serde_json::json!({
                "scene": path, "width": w, "height": h, "spp": scene.spp, "sampler": scene.sampler.name(),
                "median_s": median, "m_samples_per_s": (rate * 100.0).round() / 100.0,
            }));
        } else {
            println!(
                "  {path}: {w}x{h} at {} spp ({}), {median:.3} s, {rate:.2} M samples/s",
                scene.spp,
                scene.sampler.name()
            );
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(())
}

/// `WIDTHxHEIGHT` for `--size`: each side in 1..=16384 (the renderer's limit).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WIDTHxHEIGHT in pixels such as 1920x1080, got {s:?}");
    let (w, h) = s.trim().split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    let max = lobes_render::scene::MAX_SIDE;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(format!("size {w}x{h} is out of range: each side must be in 1..={max}"));
    }
    Ok((w, h))
}

/// The GPU benchmark scene: a unit sphere (pole toward the camera, uv tangents, as
/// scenes/bench-sphere.toml) filling the frame, lit by one point light up and to the right.
pub fn gpu_bench_scene(material: Material, name: &str, (width, height): (u32, u32)) -> Result<Scene> {
    let camera = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 30.0, width, height)
        .map_err(|e| anyhow::anyhow!("bench camera: {e}"))?;
    Ok(Scene {
        camera,
        film: FilmSettings { width, height, filter: Filter::Box, exposure: 0.0 },
        integrator: Integrator::Direct,
        spp: 1,
        seed: 0,
        sampler: Sampler::default(),
        geometry: Geometry::new(vec![Instance::new(Shape::Sphere { radius: 1.0 }, Affine3A::IDENTITY)]),
        objects: vec![Object {
            name: name.to_string(),
            material,
            tangent: TangentField { source: TangentSource::Uv, rotation: Rotation::None },
            fur: None,
            emitter: None,
        }],
        lights: vec![Light::Point { position: Vec3::new(3.0, 3.0, 4.0), intensity: Vec3::splat(30.0) }],
        environment: None,
    })
}

/// `lobes bench --gpu`: per material, the shader compile time and the median frames per second
/// of `frames` timed one-sample frames after one warm-up.
pub fn run_gpu(materials: &[String], json: bool, size: (u32, u32), frames: usize) -> Result<()> {
    anyhow::ensure!(frames > 0, "--frames must be positive");
    let names: Vec<String> = if materials.is_empty() {
        lobes::presets::REPRESENTATIVE.iter().map(|s| s.to_string()).collect()
    } else {
        materials.to_vec()
    };
    let mats: Vec<Material> = names.iter().map(|n| Material::from_source(n)).collect::<Result<_, _>>()?;
    let gpu = lobes_gpu::Gpu::new()?;
    if !json {
        println!(
            "GPU renderer on {}: {}x{}, sphere and a point light, 1 sample per pixel per frame, median of {frames} \
             frames after one warm-up",
            gpu.adapter_name(),
            size.0,
            size.1
        );
    }
    let mut rows = Vec::new();
    for (name, m) in names.iter().zip(mats) {
        let scene = gpu_bench_scene(m, name, size)?;
        let prepared = gpu.prepare_scene(&scene)?;
        let mut times = Vec::with_capacity(frames);
        for f in 0..=frames {
            let dt = prepared.frame(&gpu, f as u64)?;
            if f > 0 {
                times.push(dt);
            }
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let fps = 1.0 / median;
        if json {
            rows.push(serde_json::json!({
                "material": name,
                "fps": (fps * 100.0).round() / 100.0,
                "frame_ms": (median * 1e4).round() / 10.0,
                "compile_s": (prepared.compile_s * 1000.0).round() / 1000.0,
            }));
        } else {
            println!(
                "  {name:32} {fps:9.2} frames/s ({:8.1} ms a frame; shader compile {:.2} s)",
                median * 1e3,
                prepared.compile_s
            );
        }
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"adapter": gpu.adapter_name(), "width": size.0, "height": size.1, "frames": frames, "materials": rows})
            )?
        );
    }
    Ok(())
}
