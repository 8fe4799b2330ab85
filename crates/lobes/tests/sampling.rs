//! Sampling tests over every model: chi-square goodness of fit of `Bsdf::sample` against
//! `Bsdf::pdf` ([`lobes::chi2`]), the harness's power on deliberately wrong densities of real
//! models, per-sample consistency of the weight and pdf with `eval` and `pdf`, the pdf's support
//! and mass, and reproducibility for a seed.
//!
//! The tests hold for any valid sampler (the trait's cosine default or a model's importance
//! sampler): the expected counts come from integrating `Bsdf::pdf`, never from a formula for a
//! particular sampler.
//!
//! `LOBES_CHI2_SAMPLES` overrides the samples per chi-square case (default 10^6). Run with
//! `--nocapture` to see every case's p-value and time.

use glam::Vec3;
use lobes::bsdf::MIN_COS;
use lobes::chi2::{self, Chi2Config, Chi2Result};
use lobes::rng::Rng;
use lobes::{Bsdf, Material};
use serde_json::json;
use std::sync::OnceLock;
use std::time::Instant;

#[path = "support/sampling_sets.rs"]
mod sampling_sets;

use sampling_sets::*;

/// The number of chi-square cases, for Sidak's correction (the wrong-pdf tests use it too, so
/// they fail at the level the real cases are held to).
fn n_cases() -> usize {
    sets().len() * WO_THETA.len()
}

/// Runs `sample` against `pdf` for `m` at `wo`.
fn run(m: &Material, wo: Vec3, cfg: &Chi2Config, pdf: impl Fn(Vec3) -> f32 + Sync) -> Chi2Result {
    chi2::chi2_test(|u| m.sample(wo, u).map(|s| s.wi), pdf, cfg, n_cases())
}

struct CaseResult {
    name: String,
    sharpness: f32,
    result: Chi2Result,
    seconds: f64,
}

/// Every chi-square case, computed once and shared by the tests that read it.
fn results() -> &'static [CaseResult] {
    static RESULTS: OnceLock<Vec<CaseResult>> = OnceLock::new();
    RESULTS.get_or_init(|| {
        let start = Instant::now();
        let mut out = Vec::new();
        for (i, s) in sets().iter().enumerate() {
            for (j, &theta) in WO_THETA.iter().enumerate() {
                let wo = dir_deg(theta, WO_PHI);
                let cfg = config(s.layout, wo, 0xc4_1000 + (i * WO_THETA.len() + j) as u64);
                let t = Instant::now();
                let result = run(&s.material, wo, &cfg, |wi| s.material.pdf(wo, wi));
                let seconds = t.elapsed().as_secs_f64();
                let name = format!("{} @ wo theta {theta}", s.name);
                println!(
                    "{name:<58} p = {:9.3e}  chi2 = {:8.1} dof = {:5}  integral = {:.6} lost = {:.6}  {seconds:5.2} s{}",
                    result.p_value,
                    result.statistic,
                    result.dof,
                    result.pdf_integral,
                    result.lost_fraction,
                    if result.passed { "" } else { "  FAILED" }
                );
                out.push(CaseResult { name, sharpness: s.sharpness, result, seconds });
            }
        }
        let total: f64 = out.iter().map(|c| c.seconds).sum();
        let mut slow: Vec<&CaseResult> = out.iter().collect();
        slow.sort_by(|a, b| b.seconds.total_cmp(&a.seconds));
        println!(
            "{} chi-square cases, {} samples each, {total:.1} s in all ({:.1} s wall); slowest: {}",
            out.len(),
            samples_per_case(),
            start.elapsed().as_secs_f64(),
            slow.iter().take(4).map(|c| format!("{} ({:.2} s)", c.name, c.seconds)).collect::<Vec<_>>().join(", ")
        );
        out
    })
}

// ---------------------------------------------------------------------------------------------
// Chi-square
// ---------------------------------------------------------------------------------------------

#[test]
fn chi2_every_model_parameter_set_and_incident_angle() {
    let models: std::collections::BTreeSet<&str> = sets().iter().map(|s| s.material.info().name).collect();
    assert_eq!(models.len(), lobes::MODELS.len(), "every model is covered");
    for m in lobes::MODELS {
        let n = sets().iter().filter(|s| s.material.info().name == m.name).count();
        assert!(n >= 3, "{} has {n} parameter sets", m.name);
    }
    let failures: Vec<String> =
        results().iter().filter(|c| !c.result.passed).map(|c| format!("{}:\n{}", c.name, c.result.report)).collect();
    assert!(failures.is_empty(), "{} of {} cases fail:\n{}", failures.len(), n_cases(), failures.join("\n"));
}

#[test]
fn pdf_integrates_to_one_minus_the_lost_fraction() {
    let mut bad = Vec::new();
    for c in results() {
        let (i, lost) = (c.result.pdf_integral, c.result.lost_fraction);
        let n = samples_per_case() as f64;
        // The lost count is binomial: allow five standard errors (at least that of one sample),
        // plus the quadrature's error, plus the f32 resolution of the set's sharpest lobe.
        let q = (1.0 - i).clamp(1.0 / n, 1.0);
        let tol = 5.0 * (q * (1.0 - q) / n).sqrt() + 1e-5 + 1e-7 * c.sharpness as f64;
        if i > 1.0 + tol || ((1.0 - i) - lost).abs() > tol {
            bad.push(format!("{}: integral {i:.7}, lost {lost:.7}, tolerance {tol:.2e}", c.name));
        }
    }
    assert!(bad.is_empty(), "pdf mass disagrees with the lost fraction:\n{}", bad.join("\n"));
}

/// 1.1 on the half of the sphere on one side of the plane through the normal and the mirror
/// direction (splitting any lobe around the mirror direction in two), else 1.
fn half_factor(wo: Vec3, wi: Vec3) -> f32 {
    let b = Vec3::Z.cross(mirror(wo));
    let b = if b.length() > 1e-6 { b.normalize() } else { Vec3::Y };
    if wi.dot(b) > 0.0 { 1.1 } else { 1.0 }
}

#[test]
fn chi2_rejects_wrong_pdfs_of_real_models() {
    let wo = dir_deg(45.0, WO_PHI);
    let mut passed_wrongly = Vec::new();
    let mut check = |name: &str, r: Chi2Result| {
        println!("wrong pdf, {name:<60} p = {:.3e}  chi2 = {:.1} dof = {}", r.p_value, r.statistic, r.dof);
        if r.passed {
            passed_wrongly.push(format!("{name}:\n{}", r.report));
        }
    };

    // Ward's sampler against 1.1 x its pdf on one half of the sphere (the mass is wrong too).
    let ward = preset("brushed_aluminium");
    let cfg = config(Layout::Uniform(40), wo, 0xbad_0001);
    check(
        "ward brushed_aluminium, 1.1 x pdf on one half",
        run(&ward, wo, &cfg, |wi| half_factor(wo, wi) * ward.pdf(wo, wi)),
    );

    // A near-specular Phong lobe against the same split, renormalised: only the shape is wrong,
    // and the split runs through the lobe, so the focused grid sees it however narrow the lobe.
    let phong = mat(json!({"model": "phong", "diffuse": 0.05, "specular": 0.9, "exponent": 2000.0}));
    let cfg = config(Layout::Mirror(40, 0.022), wo, 0xbad_0002);
    let norm = chi2::pdf_integral(|wi| half_factor(wo, wi) * phong.pdf(wo, wi), &cfg)
        / chi2::pdf_integral(|wi| phong.pdf(wo, wi), &cfg);
    check(
        "phong n=2000, pdf x 1.1 on one half, renormalised",
        run(&phong, wo, &cfg, |wi| half_factor(wo, wi) * phong.pdf(wo, wi) / norm as f32),
    );

    // Phong plastic against its pdf times (1 + 0.1 cos_i), renormalised.
    let plastic = preset("phong_plastic");
    let wo0 = dir_deg(0.0, 0.0);
    let cfg = config(Layout::Uniform(40), wo0, 0xbad_0003);
    let norm = chi2::pdf_integral(|wi| (1.0 + 0.1 * wi.z) * plastic.pdf(wo0, wi), &cfg)
        / chi2::pdf_integral(|wi| plastic.pdf(wo0, wi), &cfg);
    check(
        "phong_plastic, pdf x (1 + 0.1 cos_i), renormalised",
        run(&plastic, wo0, &cfg, |wi| (1.0 + 0.1 * wi.z) * plastic.pdf(wo0, wi) / norm as f32),
    );

    assert!(passed_wrongly.is_empty(), "the harness accepted wrong pdfs:\n{}", passed_wrongly.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Per-sample consistency
// ---------------------------------------------------------------------------------------------

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

#[test]
fn every_sample_has_weight_f_cos_over_pdf_and_the_pdf_of_bsdf_pdf() {
    let mut problems = Vec::new();
    let mut checked = 0usize;
    for (i, s) in sets().iter().enumerate() {
        let m = &s.material;
        let mut rng = Rng::new(0x5a3d + i as u64);
        let mut mine = Vec::new();
        for theta in [0.0, 20.0, 45.0, 70.0, 80.0, 88.0] {
            for phi in [30.0, 200.0] {
                let wo = dir_deg(theta, phi);
                for _ in 0..5_000 {
                    let u = [rng.uniform(), rng.uniform(), rng.uniform()];
                    let Some(smp) = m.sample(wo, u) else { continue };
                    checked += 1;
                    let wi = smp.wi;
                    let at = || format!("{} wo theta {theta} phi {phi}, u {u:?}: wi {wi}", s.name);
                    if !wi.is_finite() || (wi.length() - 1.0).abs() > 1e-4 || wi.z <= MIN_COS {
                        mine.push(format!("{}: not a unit direction above the horizon", at()));
                        continue;
                    }
                    if !(smp.pdf.is_finite() && smp.pdf > 0.0) {
                        mine.push(format!("{}: pdf {}", at(), smp.pdf));
                        continue;
                    }
                    let pdf = m.pdf(wo, wi);
                    if !close(smp.pdf as f64, pdf as f64, 1e-4, 0.0) {
                        mine.push(format!("{}: sample pdf {} but Bsdf::pdf {pdf}", at(), smp.pdf));
                    }
                    let f = m.eval(wi, wo);
                    for c in 0..3 {
                        let want = f[c] as f64 * wi.z as f64 / smp.pdf as f64;
                        let got = smp.weight[c] as f64;
                        if !got.is_finite() || got < 0.0 || !close(got, want, 1e-4, 1e-6) {
                            mine.push(format!(
                                "{}: weight {} but f cos_i / pdf = {want} (channel {c})",
                                at(),
                                smp.weight
                            ));
                            break;
                        }
                    }
                }
            }
        }
        problems.extend(mine.into_iter().take(5));
    }
    println!("checked {checked} samples");
    assert!(checked > 500_000, "only {checked} samples were not lost");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// A random unit direction on the upper hemisphere, sometimes close to the horizon.
fn upper(rng: &mut Rng) -> Vec3 {
    let z = match rng.uniform() {
        x if x < 0.1 => 1e-6 + 1e-3 * rng.uniform(),
        _ => rng.uniform().max(1e-6),
    };
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * rng.uniform();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[test]
fn pdf_is_positive_wherever_f_is() {
    let mut problems = Vec::new();
    let mut smallest_f = f32::INFINITY;
    let mut tiny = 0usize;
    for (i, s) in sets().iter().enumerate() {
        let m = &s.material;
        let mut rng = Rng::new(0x90d + i as u64);
        let fmax = |wi: Vec3, wo: Vec3| m.eval(wi, wo).max_element();
        let mut check = |wi: Vec3, wo: Vec3, what: &str| {
            let f = fmax(wi, wo);
            if f > 0.0 {
                let p = m.pdf(wo, wi);
                if !(p > 0.0 && p.is_finite()) {
                    problems.push(format!("{} ({what}): f({wi}, {wo}) = {f:e} but pdf {p}", s.name));
                }
            }
            f
        };
        // Random pairs.
        for _ in 0..20_000 {
            let (wi, wo) = (upper(&mut rng), upper(&mut rng));
            check(wi, wo, "random pair");
        }
        // Pairs where f is tiny but nonzero: from the brightest of some candidate directions,
        // bisect toward a random direction to the edge of f's support (clamps, underflow).
        for _ in 0..300 {
            let wo = upper(&mut rng);
            let mut cands = vec![mirror(wo), wo, Vec3::Z];
            cands.extend(
                (0..8).filter_map(|_| m.sample(wo, [rng.uniform(), rng.uniform(), rng.uniform()]).map(|x| x.wi)),
            );
            cands.extend((0..32).map(|_| upper(&mut rng)));
            let Some(start) = cands.into_iter().max_by(|a, b| fmax(*a, wo).total_cmp(&fmax(*b, wo))) else { continue };
            if fmax(start, wo) <= 0.0 {
                continue;
            }
            for _ in 0..4 {
                let end = upper(&mut rng);
                if check(end, wo, "random end") > 0.0 {
                    continue;
                }
                let at = |t: f32| start.lerp(end, t).normalize();
                let (mut lo, mut hi) = (0.0f32, 1.0f32);
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    if fmax(at(mid), wo) > 0.0 { lo = mid } else { hi = mid }
                }
                let f = check(at(lo), wo, "edge of f's support");
                if f > 0.0 && f < 1e-10 {
                    tiny += 1;
                }
                smallest_f = smallest_f.min(f);
            }
        }
    }
    println!("{tiny} pairs with 0 < f < 1e-10 checked; smallest f {smallest_f:e}");
    assert!(tiny > 1000, "the bisection found only {tiny} pairs with tiny f");
    problems.truncate(20);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn pdf_is_zero_below_the_horizon_and_nothing_is_sampled_for_wo_below_it() {
    let mut problems = Vec::new();
    let mut rng = Rng::new(0x40e);
    for s in sets() {
        let m = &s.material;
        for _ in 0..200 {
            let wo = upper(&mut rng);
            let phi = std::f32::consts::TAU * rng.uniform();
            for z in [-1.0, -0.5, -1e-3, -1e-7, -0.0, 0.0, 0.5 * MIN_COS, MIN_COS] {
                let r = (1.0f32 - z * z).sqrt();
                let wi = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                let p = m.pdf(wo, wi);
                if p != 0.0 {
                    problems.push(format!("{}: pdf({wo}, {wi}) = {p} below the horizon", s.name));
                }
            }
        }
        for z in [-1.0, -0.3, -1e-4, 0.0, 0.5 * MIN_COS, MIN_COS] {
            let r = (1.0f32 - z * z).sqrt();
            let wo = Vec3::new(r * 0.6, r * 0.8, z);
            for _ in 0..200 {
                let wi = upper(&mut rng);
                let p = m.pdf(wo, wi);
                if p != 0.0 {
                    problems.push(format!("{}: pdf({wo}, {wi}) = {p} for wo below the horizon", s.name));
                }
                if let Some(x) = m.sample(wo, [rng.uniform(), rng.uniform(), rng.uniform()]) {
                    problems.push(format!("{}: wo {wo} below the horizon sampled {x:?}", s.name));
                }
            }
        }
    }
    problems.truncate(20);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Reproducibility
// ---------------------------------------------------------------------------------------------

type Bits = Option<([u32; 3], [u32; 3], u32)>;

fn sequence(m: &Material, wo: Vec3, seed: u64, n: usize) -> Vec<Bits> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            m.sample(wo, [rng.uniform(), rng.uniform(), rng.uniform()])
                .map(|s| (s.wi.to_array().map(f32::to_bits), s.weight.to_array().map(f32::to_bits), s.pdf.to_bits()))
        })
        .collect()
}

#[test]
fn sampling_is_reproducible_for_a_seed() {
    for s in sets() {
        for theta in WO_THETA {
            let wo = dir_deg(theta, WO_PHI);
            let a = sequence(&s.material, wo, 2024, 2000);
            assert_eq!(a, sequence(&s.material, wo, 2024, 2000), "{} at {theta}: same seed, other samples", s.name);
            assert_ne!(a, sequence(&s.material, wo, 2025, 2000), "{} at {theta}: other seed, same samples", s.name);
        }
    }
}
