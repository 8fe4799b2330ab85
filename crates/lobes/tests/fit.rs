//! Fitting: recovery of known parameters from noisy samples for every fittable model, the
//! channel structure the fitter relies on, cross-model fits, determinism and bad input.
//! (Fits to the shared measured files are in `tests/measured.rs`.)

use glam::Vec3;
use lobes::Material;
use lobes::batch::{SoaVec, eval_batch};
use lobes::fit::data::draw_pairs;
use lobes::fit::{self, FitData, FitOptions, Space, SpaceOptions};
use lobes::rng::Rng;
use serde_json::{Value, json};

fn material(v: &Value) -> Material {
    Material::from_value(v, "fit test").unwrap_or_else(|e| panic!("{e}"))
}

fn gaussian(rng: &mut Rng) -> f32 {
    let u1 = 1.0 - rng.uniform_f64();
    let u2 = rng.uniform_f64();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// `count` pairs of `truth` with multiplicative Gaussian noise of relative size `noise`.
fn samples(truth: &Material, isotropic: bool, count: usize, noise: f32, seed: u64) -> FitData {
    let (wi, wo) = draw_pairs(count, isotropic, seed);
    let mut f = SoaVec::zeros(count);
    eval_batch(truth, wi.view(), wo.view(), f.view_mut(), false);
    let mut rng = Rng::new(seed + 1);
    let vecs = |s: &SoaVec| (0..s.len()).map(|k| s.get(k)).collect::<Vec<Vec3>>();
    let f: Vec<Vec3> = vecs(&f)
        .into_iter()
        .map(|v| {
            v * Vec3::new(
                1.0 + noise * gaussian(&mut rng),
                1.0 + noise * gaussian(&mut rng),
                1.0 + noise * gaussian(&mut rng),
            )
        })
        .map(|v| v.max(Vec3::ZERO))
        .collect();
    FitData::from_pairs(&vecs(&wi), &vecs(&wo), &f, isotropic, format!("{count} noisy samples")).unwrap()
}

/// Keys compared against the truth with the shape tolerance (2%); all others are reflectances (1%).
const SHAPE_KEYS: &[&str] = &["exponent", "alpha_x", "alpha_y", "nu", "nv", "n"];

/// Every number of `truth` against `fitted` at the same place; returns the failures.
fn compare(truth: &Value, fitted: &Value, key: &str, path: &str, out: &mut Vec<String>) {
    match (truth, fitted) {
        (Value::Number(t), Value::Number(f)) => {
            let (t, f) = (t.as_f64().unwrap(), f.as_f64().unwrap());
            let tol = if SHAPE_KEYS.contains(&key) { 0.02 } else { 0.01 };
            if (f - t).abs() > tol * t.abs() {
                out.push(format!("{path}: fitted {f}, truth {t} (tolerance {}%)", tol * 100.0));
            }
        }
        (Value::Array(t), Value::Array(f)) if t.len() == f.len() => {
            for (k, (t, f)) in t.iter().zip(f).enumerate() {
                compare(t, f, key, &format!("{path}[{k}]"), out);
            }
        }
        (Value::Object(t), Value::Object(f)) => {
            for (k, tv) in t {
                match f.get(k) {
                    Some(fv) => compare(tv, fv, k, &format!("{path}.{k}"), out),
                    None => out.push(format!("{path}.{k}: missing from the fit")),
                }
            }
        }
        (t, f) if t == f => {}
        (t, f) => out.push(format!("{path}: fitted {f}, truth {t}")),
    }
}

/// Fits `truth`'s model (its choices fixed) to noisy samples of it, from the default starts.
fn recover(truth: Value, isotropic: bool) {
    let m = material(&truth);
    let data = samples(&m, isotropic, 16384, 0.01, 7);
    let model = truth["model"].as_str().unwrap();
    let info = lobes::material::model_info(model).unwrap();
    let fixes = info
        .params
        .iter()
        .filter(|p| matches!(p.kind, lobes::params::Kind::Choice(_)))
        .filter_map(|p| truth.get(p.name).map(|v| (p.name.to_string(), v.as_str().unwrap().to_string())))
        .collect();
    let lobes = truth.get("lobes").and_then(Value::as_array).map(Vec::len);
    let space = Space::new(model, &SpaceOptions { fixes, lobes, isotropic, init: None }).unwrap();
    let opts = FitOptions::default();
    let r = fit::fit(&data, &space, &opts, &|_| true).unwrap();
    let (truth_loss, _) = fit::loss_of(&m, &data, opts.loss).unwrap();
    let mut failures = Vec::new();
    compare(&truth, &r.value, "", model, &mut failures);
    assert!(
        failures.is_empty() && r.loss <= truth_loss * (1.0 + 1e-4),
        "{model}: loss {} (truth {truth_loss}); {}\nfitted {}",
        r.loss,
        failures.join("; "),
        r.value
    );
}

#[test]
fn recovers_lambert_phong_blinn() {
    recover(json!({"model": "lambert", "albedo": [0.6, 0.4, 0.2]}), true);
    recover(json!({"model": "phong", "diffuse": [0.3, 0.2, 0.1], "specular": [0.4, 0.5, 0.6], "exponent": 60.0}), true);
    recover(
        json!({"model": "blinn_phong", "diffuse": [0.2, 0.3, 0.1], "specular": [0.5, 0.4, 0.3], "exponent": 150.0}),
        true,
    );
}

#[test]
fn recovers_ward_in_each_variant() {
    recover(
        json!({"model": "ward", "variant": "balanced", "diffuse": [0.2, 0.1, 0.3], "specular": [0.3, 0.2, 0.25], "alpha_x": 0.15, "alpha_y": 0.15}),
        true,
    );
    recover(
        json!({"model": "ward", "variant": "ward", "diffuse": [0.1, 0.2, 0.3], "specular": [0.2, 0.3, 0.4], "alpha_x": 0.08, "alpha_y": 0.3}),
        false,
    );
    recover(
        json!({"model": "ward", "variant": "duer", "diffuse": [0.3, 0.3, 0.2], "specular": [0.4, 0.3, 0.2], "alpha_x": 0.25, "alpha_y": 0.06}),
        false,
    );
}

#[test]
fn recovers_cook_torrance_in_each_distribution_and_shadowing() {
    recover(
        json!({"model": "cook_torrance", "distribution": "ggx", "fresnel": "schlick", "f0": [0.9, 0.6, 0.5], "shadowing": "smith_separable", "alpha_x": 0.1, "alpha_y": 0.35, "diffuse": [0.1, 0.2, 0.3]}),
        false,
    );
    recover(
        json!({"model": "cook_torrance", "distribution": "beckmann", "fresnel": "schlick", "f0": [0.5, 0.6, 0.7], "shadowing": "smith_correlated", "alpha_x": 0.2, "alpha_y": 0.2, "diffuse": [0.2, 0.15, 0.1]}),
        true,
    );
    recover(
        json!({"model": "cook_torrance", "distribution": "ggx", "fresnel": "schlick", "f0": [0.7, 0.7, 0.4], "shadowing": "v_cavity", "alpha_x": 0.3, "alpha_y": 0.12, "diffuse": [0.3, 0.1, 0.1]}),
        false,
    );
}

#[test]
fn recovers_ashikhmin_shirley_banks_kajiya_kay() {
    recover(
        json!({"model": "ashikhmin_shirley", "rs": [0.3, 0.2, 0.1], "rd": [0.4, 0.5, 0.6], "nu": 200.0, "nv": 20.0}),
        false,
    );
    recover(
        json!({"model": "ashikhmin_shirley", "rs": [0.2, 0.3, 0.4], "rd": [0.5, 0.3, 0.2], "nu": 80.0, "nv": 80.0}),
        true,
    );
    recover(json!({"model": "banks", "kd": [0.3, 0.2, 0.1], "ks": [0.5, 0.6, 0.4], "exponent": 40.0}), false);
    recover(json!({"model": "kajiya_kay", "kd": [0.2, 0.3, 0.4], "ks": [0.6, 0.4, 0.3], "exponent": 25.0}), false);
}

#[test]
fn recovers_lafortune_isotropic_and_anisotropic() {
    recover(
        json!({"model": "lafortune", "diffuse": [0.2, 0.3, 0.1], "lobes": [{"cxy": [-0.9, -0.92, -0.95], "cz": [0.85, 0.87, 0.9], "n": [20.0, 22.0, 25.0]}]}),
        true,
    );
    recover(
        json!({"model": "lafortune", "diffuse": [0.1, 0.2, 0.3], "lobes": [{"cx": [-1.1, -1.05, -1.0], "cy": [-0.6, -0.65, -0.7], "cz": [0.9, 0.92, 0.95], "n": [30.0, 28.0, 26.0]}]}),
        false,
    );
}

/// The fitter perturbs the three components of an RGB parameter in one evaluation and reads each
/// channel's derivative off its own channel: that needs every model's channel c to depend only on
/// component c of each RGB parameter.
#[test]
fn an_rgb_component_changes_only_its_channel() {
    let (wi, wo) = draw_pairs(512, false, 11);
    for model in lobes::fit::space::FITTABLE {
        let space = Space::new(model, &SpaceOptions::default()).unwrap();
        let u0 = space.start();
        let eval = |u: &[f64]| {
            let mut out = SoaVec::zeros(wi.len());
            eval_batch(&space.material(u).unwrap(), wi.view(), wo.view(), out.view_mut(), false);
            out
        };
        let base = eval(&u0);
        for (i, slot) in space.slots.iter().enumerate() {
            let Some(c) = slot.channel else { continue };
            let mut u = u0.clone();
            u[i] += if u[i] + 0.01 <= space.bounds().1[i] { 0.01 } else { -0.01 };
            let moved = eval(&u);
            let chans = |s: &SoaVec| [s.x.clone(), s.y.clone(), s.z.clone()];
            let (b, m) = (chans(&base), chans(&moved));
            for other in (0..3).filter(|&o| o != c) {
                assert_eq!(b[other], m[other], "{model}: {} changed channel {other}", slot.name);
            }
            assert_ne!(b[c], m[c], "{model}: {} did not change its own channel", slot.name);
        }
    }
}

/// Lafortune's lobes approximate a GGX microfacet material: three lobes do far better than one
/// (the off-specular lobes follow the Fresnel and 1/(cos_i cos_o) rise toward grazing).
#[test]
fn three_lobes_fit_a_ggx_material() {
    let ggx = material(
        &json!({"model": "cook_torrance", "distribution": "ggx", "fresnel": "schlick", "f0": [0.9, 0.7, 0.5], "alpha_x": 0.2, "alpha_y": 0.2, "diffuse": [0.1, 0.1, 0.1]}),
    );
    let data = FitData::from_material(&ggx, 16384, 3).unwrap();
    let run = |lobes| {
        let space = Space::new(
            "lafortune",
            &SpaceOptions { lobes: Some(lobes), isotropic: data.isotropic, ..Default::default() },
        )
        .unwrap();
        fit::fit(&data, &space, &FitOptions::default(), &|_| true).unwrap()
    };
    let (one, three) = (run(1), run(3));
    assert!(three.loss < 0.07 && three.loss < 0.6 * one.loss, "3 lobes: {}, 1 lobe: {}", three.loss, one.loss);
}

#[test]
fn matte_finished_steel_refits_to_its_own_lobes() {
    let preset = lobes::presets::find("matte_finished_steel").unwrap();
    let truth = preset.material();
    let data = samples(&truth, true, 16384, 0.0, 5);
    let space =
        Space::new("lafortune", &SpaceOptions { lobes: Some(3), isotropic: true, ..Default::default() }).unwrap();
    let opts = FitOptions { starts: 16, ..FitOptions::default() };
    let r = fit::fit(&data, &space, &opts, &|_| true).unwrap();
    // Channels are independent, so lobes may be ordered differently in each channel: compare
    // channel by channel, lobes sorted by exponent.
    let lobes_of = |v: &Value, c: usize| {
        let mut l: Vec<[f64; 3]> = v["lobes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| ["cxy", "cz", "n"].map(|k| l[k][c].as_f64().unwrap()))
            .collect();
        l.sort_by(|a, b| a[2].total_cmp(&b[2]));
        l
    };
    let mut failures = Vec::new();
    for c in 0..3 {
        for (j, (t, f)) in lobes_of(&preset.value, c).iter().zip(&lobes_of(&r.value, c)).enumerate() {
            for (k, key) in ["cxy", "cz", "n"].iter().enumerate() {
                let tol = if *key == "n" { 0.02 } else { 0.01 };
                if (f[k] - t[k]).abs() > tol * t[k].abs() {
                    failures.push(format!("channel {c}, lobe {j}: {key} {} vs {}", f[k], t[k]));
                }
            }
        }
    }
    assert!(failures.is_empty(), "loss {}: {}\nfitted {}", r.loss, failures.join("; "), r.value);
}

#[test]
fn a_seed_makes_a_fit_repeatable() {
    let truth = material(&json!({"model": "ward", "diffuse": 0.2, "specular": 0.3, "alpha_x": 0.1, "alpha_y": 0.2}));
    let run = |seed| {
        let data = FitData::from_material(&truth, 4096, seed).unwrap();
        let space = Space::new("blinn_phong", &SpaceOptions::default()).unwrap();
        fit::fit(&data, &space, &FitOptions { seed, starts: 3, ..FitOptions::default() }, &|_| true).unwrap()
    };
    let (a, b, c) = (run(4), run(4), run(5));
    assert_eq!(a.value, b.value);
    assert_eq!(a.loss, b.loss);
    assert_ne!(a.loss, c.loss, "a different seed draws different pairs");
}

#[test]
fn fit_toml_is_a_material_file_with_its_record() {
    let truth = material(&json!({"model": "phong", "diffuse": 0.2, "specular": 0.4, "exponent": 30.0}));
    let data = FitData::from_material(&truth, 2048, 1).unwrap();
    let space = Space::new("phong", &SpaceOptions { isotropic: true, ..Default::default() }).unwrap();
    let opts = FitOptions { starts: 2, ..FitOptions::default() };
    let r = fit::fit(&data, &space, &opts, &|_| true).unwrap();
    let header = fit::fit_header("phong test", &data, &space, &opts, &r);
    let text = fit::fit_toml(&r, &header);
    for needle in [
        "# data: phong test",
        "# model: phong",
        "# loss: cbrt",
        "# final loss:",
        "# per-channel RMS:",
        "# time:",
        "# lobes ",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    assert_eq!(Material::from_toml_str(&text, "FIT.toml").unwrap(), r.material);
}

#[test]
fn bad_data_is_refused() {
    let e = FitData::from_pairs(&[], &[], &[], false, "empty".into()).unwrap_err();
    assert!(e.contains("no samples"), "{e}");
    let e =
        FitData::from_pairs(&[Vec3::Z], &[Vec3::Z], &[Vec3::new(f32::NAN, 0.0, 0.0)], false, "nan".into()).unwrap_err();
    assert!(e.contains("pair 0") && e.contains("finite"), "{e}");
    let e = fit::Loss::parse("cube").unwrap_err();
    assert!(e.contains("cbrt, ngan, log, l2"), "{e}");
}

#[test]
fn a_progress_callback_that_says_stop_ends_the_fit_at_once() {
    let truth = material(&json!({ "model": "ward", "alpha_x": 0.2, "alpha_y": 0.2 }));
    let data = samples(&truth, true, 2048, 0.0, 4);
    let space = Space::new("ward", &SpaceOptions { isotropic: true, ..Default::default() }).unwrap();
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let r = fit::fit(&data, &space, &FitOptions::default(), &|_| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        false
    });
    assert_eq!(r.unwrap_err(), fit::STOPPED);
    // No further iteration and no further start ran.
    assert_eq!(calls.into_inner(), 1);
}
