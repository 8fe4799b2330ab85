//! `lobes bench`: batch-evaluation throughput, the median of several timed runs after a warm-up.

use anyhow::Result;
use lobes::Material;
use lobes::batch::{SoaVec, eval_batch};
use lobes::rng::Rng;
use std::time::Instant;

/// One representative preset per model, used when no material is named.
pub const DEFAULT_MATERIALS: &[&str] = &[
    "white_lambert",
    "phong_plastic",
    "blinn_plastic",
    "matte_finished_steel",
    "banks_brushed",
    "brushed_aluminium",
    "ggx_anisotropic",
    "satin",
    "silk_fibres",
    "brown_fur",
];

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

pub fn run(materials: &[String], json: bool, pairs: usize, runs: usize) -> Result<()> {
    anyhow::ensure!(pairs > 0 && runs > 0, "--pairs and --runs must be positive");
    let names: Vec<String> = if materials.is_empty() {
        DEFAULT_MATERIALS.iter().map(|s| s.to_string()).collect()
    } else {
        materials.to_vec()
    };
    let mats: Vec<Material> = names.iter().map(|n| Material::from_source(n)).collect::<Result<_, _>>()?;
    let (wi, wo) = random_pairs(pairs, 1);
    let mut out = SoaVec::zeros(pairs);
    let mut rows = Vec::new();
    if !json {
        println!(
            "batch eval, {pairs} random pairs, {} threads, SIMD {:?}, median of {runs} runs",
            rayon::current_num_threads(),
            lobes::batch::simd_level()
        );
    }
    for (name, m) in names.iter().zip(&mats) {
        let rate = measure(m, &wi, &wo, &mut out, runs);
        if json {
            rows.push(serde_json::json!({"material": name, "m_evals_per_s": (rate * 10.0).round() / 10.0}));
        } else {
            println!("  {name:32} {rate:9.1} M evals/s");
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(())
}
