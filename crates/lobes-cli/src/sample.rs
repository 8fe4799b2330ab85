//! `lobes sample` and `lobes pdf`: the importance samplers from the command line.

use crate::dirs;
use anyhow::{Context, Result, ensure};
use glam::Vec3;
use lobes::{Bsdf, Material};
use rayon::prelude::*;
use std::path::Path;

use lobes::sampling::MAX_DRAWS as MAX_SAMPLES;

/// Draws `n` samples for `wo` ([`lobes::sampling::draw`]): one row per draw, (wi xyz, weight rgb,
/// pdf); a lost draw is a row of zeros.
pub fn draw(m: &Material, wo: Vec3, n: usize, seed: u64) -> Vec<[f64; 7]> {
    lobes::sampling::draw(m, wo, n, seed)
        .into_iter()
        .map(|s| match s {
            Some(s) => [
                s.wi.x as f64,
                s.wi.y as f64,
                s.wi.z as f64,
                s.weight.x as f64,
                s.weight.y as f64,
                s.weight.z as f64,
                s.pdf as f64,
            ],
            None => [0.0; 7],
        })
        .collect()
}

/// `lobes sample`.
pub fn sample(material: &str, wo: [f64; 3], n: usize, output: &Path, seed: u64) -> Result<()> {
    ensure!((1..=MAX_SAMPLES).contains(&n), "-n {n}: allowed 1 to {MAX_SAMPLES}");
    let m = Material::from_source(material)?;
    let wo = dirs::unit("--wo", 0, "wo", &wo)?;
    let rows = draw(&m, wo, n, seed);
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    dirs::write_table(output, 7, &["wi_x", "wi_y", "wi_z", "weight_r", "weight_g", "weight_b", "pdf"], &flat)
        .with_context(|| format!("writing {}", output.display()))
}

/// `lobes pdf`: pdf(wo, wi) for each row of an N x 6 file (wi xyz, wo xyz).
pub fn pdf(material: &str, input: &Path, output: &Path) -> Result<()> {
    let m = Material::from_source(material)?;
    let table = dirs::read_table(input, 6)?;
    let pairs = dirs::pairs_from_table(&input.display().to_string(), &table)?;
    let values: Vec<f64> =
        (0..pairs.len()).into_par_iter().map(|k| m.pdf(pairs.wo.get(k), pairs.wi.get(k)) as f64).collect();
    dirs::write_table(output, 1, &["pdf"], &values).with_context(|| format!("writing {}", output.display()))
}
