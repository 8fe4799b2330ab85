//! GPU evaluation throughput for the representative presets (or the materials given), beside the
//! CPU batch evaluator on the same pairs:
//! `cargo run --release -p lobes-gpu --example gpu_bench -- [--pairs N] [--runs K] [MATERIAL ...]`.

use glam::Vec3;
use lobes::Material;
use lobes::batch::{SoaVec, eval_batch};
use lobes::rng::Rng;
use lobes_gpu::Gpu;
use std::time::Instant;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let (mut pairs, mut runs, mut names) = (1usize << 20, 5usize, Vec::new());
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--pairs" => pairs = args.next().ok_or("--pairs needs a number")?.parse()?,
            "--runs" => runs = args.next().ok_or("--runs needs a number")?.parse()?,
            _ => names.push(a),
        }
    }
    if pairs == 0 || runs == 0 {
        return Err("--pairs and --runs must be positive".into());
    }
    if names.is_empty() {
        names = lobes::presets::REPRESENTATIVE.iter().map(|s| s.to_string()).collect();
    }
    let gpu = Gpu::new()?;
    println!("adapter: {}; {pairs} uniform random pairs, median of {runs} runs", gpu.adapter_name());
    // Uniform pairs on the upper hemisphere, seeded as `lobes bench` draws them.
    let mut rng = Rng::new(1);
    let (wi, wo): (Vec<Vec3>, Vec<Vec3>) = (0..pairs).map(|_| (rng.hemisphere(), rng.hemisphere())).unzip();
    let (swi, swo) = (SoaVec::from_vecs(&wi), SoaVec::from_vecs(&wo));
    let mut out = SoaVec::zeros(pairs);
    println!(
        "{:<22} {:>10} {:>16} {:>18} {:>12}",
        "material", "compile s", "GPU kernel M/s", "GPU end-to-end M/s", "CPU M/s"
    );
    for name in &names {
        let m = Material::from_source(name)?;
        let b = gpu.bench_eval(&m, &wi, &wo, runs)?;
        let mut cpu = Vec::with_capacity(runs);
        for r in 0..=runs {
            let t = Instant::now();
            eval_batch(&m, swi.view(), swo.view(), out.view_mut(), false);
            if r > 0 {
                cpu.push(pairs as f64 / t.elapsed().as_secs_f64());
            }
        }
        cpu.sort_by(f64::total_cmp);
        println!(
            "{name:<22} {:>10.3} {:>16.1} {:>18.1} {:>12.1}",
            b.compile_s,
            b.kernel_evals_per_s / 1e6,
            b.end_to_end_evals_per_s / 1e6,
            cpu[cpu.len() / 2] / 1e6
        );
    }
    Ok(())
}
