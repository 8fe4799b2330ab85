//! `lobes bench`: batch-evaluation throughput, the median of several timed runs after a warm-up.

use anyhow::Result;
use lobes::Material;
use lobes::batch::{SoaVec, eval_batch};
use lobes::rng::Rng;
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

pub fn run(materials: &[String], json: bool, pairs: usize, runs: usize, sampling: bool) -> Result<()> {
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
        let what = if sampling { "sampling" } else { "batch eval" };
        println!(
            "{what}, {pairs} random pairs, {} threads, SIMD {:?}, median of {runs} runs",
            rayon::current_num_threads(),
            lobes::batch::simd_level()
        );
    }
    for (name, m) in names.iter().zip(&mats) {
        let (rate, key, unit) = match &u {
            Some(u) => (measure_sampling(m, &wo, u, runs), "m_samples_per_s", "M samples/s"),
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
