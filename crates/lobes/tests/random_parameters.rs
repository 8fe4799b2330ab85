//! Property tests over random valid parameter sets of every model, drawn from the models' own
//! parameter tables (the rows that validate materials, so a new parameter is drawn as soon as it
//! is declared): f finite and non-negative, and zero below the horizon; sample weights finite and
//! equal to f cos / pdf; the pdf of a sampled direction equal to the density `sample` reports;
//! reciprocity where the material claims it.
//!
//! `tests/properties.rs` holds the hand-picked extremes; this file covers the space between them.
//! Each case is one seed; the material it stands for is printed with any failure.

use glam::Vec3;
use lobes::params::{Default as ParamDefault, Kind, Param};
use lobes::rng::Rng;
use lobes::{Bsdf, MODELS, Material, presets};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use serde_json::{Map, Value, json};

fn config(cases: u32) -> Config {
    Config { cases, failure_persistence: None, rng_seed: RngSeed::Fixed(0x5eed_0f_1ab5), ..Config::default() }
}

/// A number in `[min, max]`: often an end of the range (where models meet their limits), else
/// log-uniform over the range's decades when it spans several (exponents from 0 to 10^4 would
/// otherwise almost never be small), else uniform. A range through zero draws a sign and a
/// log-uniform magnitude.
fn number(rng: &mut Rng, min: f64, max: f64) -> f64 {
    let u = rng.uniform_f64();
    let log_uniform = |lo: f64, hi: f64, u: f64| (lo.ln() + u * (hi.ln() - lo.ln())).exp();
    match (rng.uniform_f64() * 8.0) as u32 {
        0 => min,
        1 => max,
        _ if min < 0.0 => {
            let magnitude = log_uniform(1e-3, max.max(-min), u);
            if rng.uniform_f64() < 0.5 { (-magnitude).max(min) } else { magnitude.min(max) }
        }
        // Below 1e-3 of the top the draws are as good as 0, which the ends already cover.
        _ if max > 100.0 * min.max(1e-3 * max) => log_uniform(min.max(1e-3), max, u),
        _ => min + u * (max - min),
    }
}

/// A random table for the rows `params`: every key whose condition holds, drawn within its range
/// (optional keys half the time); a nested material is a random preset.
fn table(rng: &mut Rng, params: &[Param]) -> Map<String, Value> {
    let mut t = Map::new();
    // Choices first, so that conditional keys see them.
    for p in params.iter().filter(|p| matches!(p.kind, Kind::Choice(_))) {
        let Kind::Choice(words) = p.kind else { unreachable!() };
        t.insert(p.name.into(), json!(words[(rng.uniform_f64() * words.len() as f64) as usize % words.len()]));
    }
    for p in params {
        if let Some((other, values)) = p.only_when
            && !t.get(other).and_then(Value::as_str).is_some_and(|v| values.contains(&v))
        {
            continue;
        }
        let optional = !matches!(p.default, ParamDefault::Required);
        let value = match p.kind {
            Kind::Choice(_) | Kind::File(_) => continue,
            _ if optional && rng.uniform_f64() < 0.25 => continue,
            Kind::Number => json!(number(rng, p.min, p.max)),
            Kind::Rgb => json!([0, 1, 2].map(|_| number(rng, p.min, p.max))),
            Kind::Material => {
                let all = presets::all();
                json!(all[(rng.uniform_f64() * all.len() as f64) as usize % all.len()].name)
            }
            Kind::List(rows) => {
                let count = p.min as usize + (rng.uniform_f64() * (p.max - p.min + 1.0)) as usize;
                Value::Array((0..count.min(p.max as usize)).map(|_| Value::Object(lobe(rng, rows))).collect())
            }
        };
        t.insert(p.name.into(), value);
    }
    t
}

/// A Lafortune lobe: its table, within Lafortune's two rules across keys (the only model with
/// any): `cxy` or else `cx` and `cy`, and a peak max|C|^n within f32 (each channel's `n` is
/// lowered to the largest the lobe's coefficients allow, where the draw exceeds it).
fn lobe(rng: &mut Rng, rows: &[Param]) -> Map<String, Value> {
    let mut t = table(rng, rows);
    if rng.uniform_f64() < 0.5 {
        t.remove("cxy");
        for key in ["cx", "cy"] {
            let p = rows.iter().find(|p| p.name == key).expect("a lobe row");
            t.entry(key).or_insert_with(|| json!([0, 1, 2].map(|_| number(rng, p.min, p.max))));
        }
    } else {
        t.remove("cx");
        t.remove("cy");
        let p = rows.iter().find(|p| p.name == "cxy").expect("a lobe row");
        t.entry("cxy").or_insert_with(|| json!([0, 1, 2].map(|_| number(rng, p.min, p.max))));
    }
    let channel =
        |t: &Map<String, Value>, key: &str, c: usize| t.get(key).map_or(0.0, |v| v[c].as_f64().unwrap().abs());
    let mut n: Vec<f64> = (0..3).map(|c| channel(&t, "n", c)).collect();
    for (c, n) in n.iter_mut().enumerate() {
        let peak = ["cx", "cy", "cxy", "cz"].iter().map(|k| channel(&t, k, c)).fold(0.0, f64::max);
        // A margin of 1% below the limit, so that the f32 rounding of n cannot cross it.
        if peak > 1.0 {
            *n = n.min(0.99 * lobes::models::lafortune::MAX_LOG2_PEAK as f64 / peak.log2());
        }
    }
    t.insert("n".into(), json!(n));
    t
}

/// The material of a seed: a model picked by the seed, its table drawn from the seed; `None` when
/// validation refuses it (the count of those is bounded by the first test).
fn material(seed: u64) -> Option<(Value, Material)> {
    let mut rng = Rng::new(seed);
    let info = MODELS[(rng.uniform_f64() * MODELS.len() as f64) as usize % MODELS.len()];
    let mut t = table(&mut rng, info.params);
    t.insert("model".into(), json!(info.name));
    let v = Value::Object(t);
    Material::from_value(&v, "random").ok().map(|m| (v, m))
}

fn upper(rng: &mut Rng) -> Vec3 {
    rng.hemisphere()
}

/// Whether two values agree to `rel` relative, or both are below `abs`.
fn close(a: f32, b: f32, rel: f32, abs: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) || a.abs().max(b.abs()) < abs
}

/// Most draws are valid materials, of every model: the properties below are not vacuous.
#[test]
fn most_draws_are_valid_materials_of_every_model() {
    let mut per_model = std::collections::HashMap::new();
    let valid = (0..4000u64)
        .filter_map(material)
        .inspect(|(v, _)| *per_model.entry(v["model"].clone()).or_insert(0) += 1)
        .count();
    assert!(valid > 3000, "only {valid} of 4000 draws are valid");
    for info in MODELS {
        let n = per_model.get(&json!(info.name)).copied().unwrap_or(0);
        assert!(n > 100, "{}: {n} valid draws", info.name);
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn random_materials_keep_the_frame_contract(seed in any::<u64>()) {
        let Some((v, m)) = material(seed) else { return Ok(()) };
        let mut rng = Rng::new(seed ^ 0x9e37_79b9_7f4a_7c15);
        for _ in 0..64 {
            let (wi, wo) = (upper(&mut rng), upper(&mut rng));
            let f = m.eval(wi, wo);
            prop_assert!(f.is_finite() && f.cmpge(Vec3::ZERO).all(), "{v}: f({wi:?}, {wo:?}) = {f:?}");
            let below = Vec3::new(wi.x, wi.y, -wi.z);
            prop_assert_eq!(m.eval(below, wo), Vec3::ZERO, "{}: f below the horizon", v);
            prop_assert_eq!(m.eval(wi, Vec3::new(wo.x, wo.y, -wo.z)), Vec3::ZERO, "{}: f below the horizon", v);
            if m.is_reciprocal() {
                let (a, b) = (f, m.eval(wo, wi));
                for c in 0..3 {
                    prop_assert!(close(a[c], b[c], 2e-4, 1e-6 * a.max_element().max(1.0)), "{v}: f(wi, wo) = {a:?}, f(wo, wi) = {b:?} for {wi:?}, {wo:?}");
                }
            }
        }
    }

    #[test]
    fn random_materials_sample_consistently(seed in any::<u64>()) {
        let Some((v, m)) = material(seed) else { return Ok(()) };
        let mut rng = Rng::new(seed ^ 0x51ab_1e5a_3141_5926);
        for _ in 0..64 {
            let wo = upper(&mut rng);
            let u = [rng.uniform(), rng.uniform(), rng.uniform()];
            let Some(s) = m.sample(wo, u) else { continue };
            prop_assert!(s.wi.is_finite() && (s.wi.length() - 1.0).abs() < 1e-4, "{v}: sampled wi {:?}", s.wi);
            prop_assert!(s.pdf.is_finite() && s.pdf > 0.0, "{v}: sample pdf {}", s.pdf);
            prop_assert!(s.weight.is_finite() && s.weight.cmpge(Vec3::ZERO).all(), "{v}: weight {:?}", s.weight);
            // The density the sampler reports is the one pdf() gives for its direction.
            let pdf = m.pdf(wo, s.wi);
            prop_assert!(close(pdf, s.pdf, 1e-3, 0.0), "{v}: sample pdf {} but pdf(wo, wi) = {pdf} for wo {wo:?}, wi {:?}", s.pdf, s.wi);
            // And the weight is f cos / pdf.
            let want = m.eval(s.wi, wo) * s.wi.z / s.pdf;
            for c in 0..3 {
                prop_assert!(close(s.weight[c], want[c], 1e-3, 1e-6 * want.max_element().max(1e-3)), "{v}: weight {:?} but f cos / pdf = {want:?}", s.weight);
            }
        }
    }
}
