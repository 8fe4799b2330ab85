//! The GLSL library's importance samplers (`<model>_sample`, `<model>_pdf`), run on the GPU through
//! [`Gpu::sample`] and [`Gpu::pdf`], against the CPU's:
//!
//! - the chi-square harness of `lobes::chi2` on every parameter set and incident angle of the CPU
//!   sampling tests (the same cases, `crates/lobes/tests/support/sampling_sets.rs`): GPU draws
//!   binned against the CPU density `Bsdf::pdf`, Sidak-corrected over all the cases;
//! - for every GPU draw: its pdf equals the GPU `<model>_pdf` at its direction, and both equal the
//!   CPU `Bsdf::pdf` there to [`PDF_REL`]; its weight equals the CPU's f cos_i / pdf to
//!   [`WEIGHT_REL`];
//! - on pairs from both hemispheres: the GPU pdf equals the CPU pdf, and is exactly 0 where the
//!   CPU's is 0 below a horizon.
//!
//! `LOBES_GPU_CHI2_SAMPLES` overrides the draws per case (default [`SAMPLES`]: lavapipe runs on the
//! CPU, and a quarter of the CPU tests' draws keeps the suite's time in bounds; the test's power
//! is that of a 2.5 x 10^5 sample histogram).

use glam::Vec3;
use lobes::chi2::{Chi2Result, chi2_test_batch};
use lobes::rng::Rng;
use lobes::{Bsdf, Material};
use lobes_gpu::Gpu;

#[path = "../../lobes/tests/support/sampling_sets.rs"]
mod sampling_sets;

use sampling_sets::*;

/// Draws per chi-square case unless `LOBES_GPU_CHI2_SAMPLES` says otherwise.
const SAMPLES: usize = 250_000;
/// GPU pdf vs CPU pdf, relative (the bound).
const PDF_REL: f64 = 1e-4;
/// GPU weight vs CPU f cos_i / pdf, relative: the eval and pdf tolerances together.
const WEIGHT_REL: f64 = 2e-4;
/// Below this the pdf and weight comparisons are absolute (float32 densities this small carry
/// rounding of their own size).
const TINY: f64 = 1e-6;

fn samples() -> usize {
    std::env::var("LOBES_GPU_CHI2_SAMPLES").ok().and_then(|s| s.parse().ok()).unwrap_or(SAMPLES)
}

fn gpu() -> Gpu {
    Gpu::new().unwrap_or_else(|e| panic!("{e}"))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + TINY * rel
}

/// One case's outcome: the chi-square result and the per-draw disagreements.
struct Case {
    name: String,
    result: Chi2Result,
    problems: Vec<String>,
}

fn run_case(gpu: &Gpu, set: &Set, theta: f32, seed: u64, n_cases: usize) -> Case {
    let m = &set.material;
    let wo = dir_deg(theta, WO_PHI);
    let cfg = config_with(samples(), set.layout, wo, seed);
    let mut drawn = Vec::new();
    let mut error = None;
    let result = chi2_test_batch(
        |u| {
            let u: Vec<Vec3> = u.iter().map(|u| Vec3::from_array(*u)).collect();
            match gpu.sample(m, &vec![wo; u.len()], &u) {
                Ok(d) => drawn = d,
                Err(e) => {
                    error = Some(e.to_string());
                    drawn = vec![None; u.len()];
                }
            }
            drawn.iter().map(|s| s.map(|s| s.wi)).collect()
        },
        |wi| m.pdf(wo, wi),
        &cfg,
        n_cases,
    );
    let name = format!("{} @ wo theta {theta}", set.name);
    let mut problems = Vec::new();
    if let Some(e) = error {
        problems.push(format!("{name}: {e}"));
    }
    let valid: Vec<_> = drawn.iter().flatten().copied().collect();
    let wis: Vec<Vec3> = valid.iter().map(|s| s.wi).collect();
    let gpu_pdf = gpu.pdf(m, &vec![wo; wis.len()], &wis).unwrap_or_else(|e| panic!("{name}: {e}"));
    for (s, &gp) in valid.iter().zip(&gpu_pdf) {
        let cpu = m.pdf(wo, s.wi) as f64;
        let f = m.eval(s.wi, wo) * s.wi.z;
        let at = || format!("{name}: wi {}", s.wi);
        if !close(s.pdf as f64, gp as f64, 1e-5) {
            problems.push(format!("{}: the draw's pdf {} but the GPU pdf gives {gp}", at(), s.pdf));
        }
        if !close(gp as f64, cpu, PDF_REL) {
            problems.push(format!("{}: GPU pdf {gp}, CPU pdf {cpu}", at()));
        }
        for c in 0..3 {
            let want = f[c] as f64 / cpu;
            if !close(s.weight[c] as f64, want, WEIGHT_REL) {
                problems.push(format!("{}: weight {} but CPU f cos / pdf = {want} (channel {c})", at(), s.weight));
                break;
            }
        }
    }
    Case { name, result, problems }
}

#[test]
fn gpu_samplers_pass_the_cpu_chi2_harness_with_the_cpu_pdf_and_weights() {
    let gpu = gpu();
    let only = std::env::var("LOBES_GPU_SAMPLING_ONLY").ok();
    let cases: Vec<(usize, &Set)> =
        sets().iter().enumerate().filter(|(_, s)| only.as_deref().is_none_or(|o| s.name.contains(o))).collect();
    let n_cases = cases.len() * WO_THETA.len();
    let mut failures = Vec::new();
    for (i, set) in cases {
        for (j, &theta) in WO_THETA.iter().enumerate() {
            let t = std::time::Instant::now();
            let c = run_case(&gpu, set, theta, 0x6b0_1000 + (i * WO_THETA.len() + j) as u64, n_cases);
            println!(
                "{:<58} p = {:9.3e}  chi2 = {:8.1} dof = {:5}  lost = {:.6}  {} per-draw problems  {:5.2} s{}",
                c.name,
                c.result.p_value,
                c.result.statistic,
                c.result.dof,
                c.result.lost_fraction,
                c.problems.len(),
                t.elapsed().as_secs_f64(),
                if c.result.passed { "" } else { "  FAILED" }
            );
            if !c.result.passed {
                failures.push(format!("{}:\n{}", c.name, c.result.report));
            }
            let count = c.problems.len();
            failures.extend(c.problems.into_iter().take(3));
            if count > 3 {
                failures.push(format!("{}: ... {} per-draw problems in all", c.name, count));
            }
        }
    }
    assert!(failures.is_empty(), "GPU sampling disagrees with the CPU:\n{}", failures.join("\n"));
}

/// A direction uniform on the whole sphere.
fn sphere(rng: &mut Rng) -> Vec3 {
    let z = 2.0 * rng.uniform() - 1.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * rng.uniform();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[test]
fn gpu_pdf_equals_the_cpu_pdf_on_pairs_from_both_hemispheres() {
    let gpu = gpu();
    let mut rng = Rng::new(0x9df);
    let n = 20_000;
    let mut failures = Vec::new();
    for set in sets() {
        let m: &Material = &set.material;
        let (wo, wi): (Vec<Vec3>, Vec<Vec3>) = (0..n).map(|_| (sphere(&mut rng), sphere(&mut rng))).unzip();
        let g = gpu.pdf(m, &wo, &wi).unwrap_or_else(|e| panic!("{}: {e}", set.name));
        let mut worst = (0.0f64, 0usize);
        for k in 0..n {
            let c = m.pdf(wo[k], wi[k]) as f64;
            if c == 0.0 && g[k] != 0.0 {
                failures.push(format!("{}: wo {} wi {}: CPU pdf 0, GPU {}", set.name, wo[k], wi[k], g[k]));
            }
            let rel = (g[k] as f64 - c).abs() / (c.abs() + TINY);
            if rel > worst.0 {
                worst = (rel, k);
            }
        }
        let k = worst.1;
        println!("{:<44} max relative pdf difference {:.2e}", set.name, worst.0);
        if worst.0 > PDF_REL {
            failures.push(format!(
                "{}: wo {} wi {}: GPU pdf {}, CPU pdf {} ({:.2e} relative)",
                set.name,
                wo[k],
                wi[k],
                g[k],
                m.pdf(wo[k], wi[k]),
                worst.0
            ));
        }
    }
    assert!(failures.is_empty(), "GPU and CPU pdfs disagree:\n{}", failures.join("\n"));
}

/// The fused `<model>_sample_pdf(m, wo, u, wi, out pdf)` of the models that have one (their
/// mixtures computed once for both) gives what `<model>_sample(m, wo, u)` and
/// `<model>_pdf(m, wo, wi)` give apart, through the body `lobes::glsl::sample_pdf_body` writes for
/// the explorer's studio view: on a three-lobe and an anisotropic Lafortune set and on the fur
/// preset (the other sets of the two models agree as exactly, but each fur shader takes lavapipe
/// about 40 s to compile), for wo on the whole sphere (so below the horizon too) and a second
/// direction from the same numbers. Measured: no difference at all.
#[test]
fn the_fused_sample_and_pdf_equal_the_two_calls() {
    let gpu = gpu();
    let mut rng = Rng::new(0x5a3);
    let n = 20_000;
    let mut failures = Vec::new();
    let mut checked = 0;
    let picked = ["lafortune matte_finished_steel", "lafortune anisotropic cx=-1.1 cy=-0.6", "fakefur brown_fur"];
    for set in sets().iter().filter(|s| picked.contains(&s.name.as_str())) {
        let m = &set.material;
        let globals = format!(
            "{}
LobesSample fused(vec3 wo, vec3 u, vec3 wi, out float pdf) {{
    {}
}}
float rel(float a, float b) {{
    return a == b ? 0.0 : abs(a - b) / max(max(abs(a), abs(b)), 1e-30);
}}
// (validity differs, largest difference of the two samples, relative difference of the pdfs).
vec3 check(vec3 wo, vec3 u) {{
    vec3 wi = normalize(vec3(2.0 * u.y - 1.0, 2.0 * u.x - 1.0, u.z - 0.2));
    float pdf;
    LobesSample a = fused(wo, u, wi, pdf);
    LobesSample b = {};
    float d = 0.0;
    if (a.valid && b.valid) {{
        d = max(length(a.wi - b.wi), max(rel(a.pdf, b.pdf), max(rel(a.weight.x, b.weight.x),
            max(rel(a.weight.y, b.weight.y), rel(a.weight.z, b.weight.z)))));
    }}
    return vec3(a.valid == b.valid ? 0.0 : 1.0, d, rel(pdf, {}));
}}
",
            lobes_gpu::material_globals(m).unwrap_or_else(|e| panic!("{}: {e}", set.name)),
            lobes::glsl::sample_pdf_body(m),
            lobes::glsl::sample_call(m),
            lobes::glsl::pdf_call(m)
        );
        let (wo, u): (Vec<Vec3>, Vec<Vec3>) =
            (0..n).map(|_| (sphere(&mut rng), Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()))).unzip();
        // The batch's rows are (wi, wo): the numbers u travel as its wi.
        let out = gpu
            .eval_glsl(&set.name, &globals, "check(wo, wi)", &u, &wo)
            .unwrap_or_else(|e| panic!("{}: {e}", set.name));
        let worst = out.iter().fold(Vec3::ZERO, |a, &b| a.max(b));
        println!("{:<44} validity differs {}, sample {:.1e}, pdf {:.1e}", set.name, worst.x, worst.y, worst.z);
        if worst.x != 0.0 || worst.y > 1e-6 || worst.z > 1e-6 {
            failures.push(format!("{}: {worst}", set.name));
        }
        checked += 1;
    }
    assert_eq!(checked, picked.len(), "the picked parameter sets are not all in sets()");
    assert!(failures.is_empty(), "the fused form differs from the two calls:\n{}", failures.join("\n"));
}
