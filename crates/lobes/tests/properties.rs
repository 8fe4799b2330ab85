//! Property tests over every model: the frame contract (finite, non-negative, zero below either
//! horizon), reciprocity, isotropy, the tangent-swap identity, Phong as a Lafortune lobe, the
//! fake-fur limit, energy bounds by quadrature, and frame conversions.
//!
//! Every proptest block runs a fixed number of cases from a fixed seed, without a regressions file,
//! so the suite is deterministic and leaves nothing behind.

use glam::{DVec3, Vec3};
use lobes::frame::rotate_about_normal;
use lobes::material::model_info;
use lobes::params::Reciprocity;
use lobes::{Bsdf, Frame, MODELS, Material, presets};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use serde_json::{Value, json};
use std::f32::consts::{FRAC_PI_2, PI, TAU};
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

fn config(cases: u32) -> Config {
    Config { cases, failure_persistence: None, rng_seed: RngSeed::Fixed(0x10be5), ..Config::default() }
}

fn mat(v: Value) -> Material {
    Material::from_value(&v, "test").unwrap_or_else(|e| panic!("test material {v} is invalid: {e}"))
}

/// A unit direction with cosine `z` to the normal and azimuth `phi` (z may be <= 0).
fn dir(z: f32, phi: f32) -> Vec3 {
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Upper-hemisphere direction strategy: z in (0, 1], phi in [0, 2 pi).
fn upper() -> impl Strategy<Value = Vec3> {
    (1e-4f32..=1.0, 0.0f32..TAU).prop_map(|(z, phi)| dir(z, phi))
}

fn close(a: f32, b: f32, rel: f32, abs: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

fn close3(a: Vec3, b: Vec3, rel: f32, abs: f32) -> bool {
    (0..3).all(|i| close(a[i], b[i], rel, abs))
}

/// Phong-normalised Lafortune coefficient for exponent n and albedo rho.
fn phong_c(rho: f64, n: f64) -> f64 {
    (rho * (n + 2.0) / (2.0 * std::f64::consts::PI)).powf(1.0 / n)
}

/// Every material the contract tests run over: each preset, each model's defaults, and
/// parameter extremes.
fn materials() -> &'static [(String, Material)] {
    static ALL: OnceLock<Vec<(String, Material)>> = OnceLock::new();
    ALL.get_or_init(|| {
        let mut out: Vec<(String, Material)> = Vec::new();
        for p in presets::all() {
            out.push((format!("preset {}", p.name), p.material()));
        }
        for m in MODELS {
            match Material::from_value(&json!({"model": m.name}), "defaults") {
                Ok(x) => out.push((format!("{} defaults", m.name), x)),
                // Lafortune has no default lobes: the only required key of any model.
                Err(e) => {
                    assert_eq!(m.name, "lafortune", "defaults of {} fail: {e}", m.name);
                    assert_eq!(e.field, "lobes", "{e}");
                    out.push((
                        "lafortune minimal".into(),
                        mat(json!({"model": "lafortune", "lobes": [{"cxy": -1.0, "cz": 1.0, "n": 10.0}]})),
                    ));
                }
            }
        }
        let mut add = |name: String, v: Value| {
            let m = mat(v);
            out.push((name, m));
        };
        // Exponent extremes.
        add("phong n=1e4".into(), json!({"model": "phong", "exponent": 1e4}));
        add("phong n=1e4 pure specular".into(), json!({"model": "phong", "diffuse": 0.0, "specular": 1.0, "exponent": 1e4}));
        add("phong n=0".into(), json!({"model": "phong", "exponent": 0.0}));
        add("blinn_phong n=1e4".into(), json!({"model": "blinn_phong", "exponent": 1e4}));
        add("banks n=1e4".into(), json!({"model": "banks", "exponent": 1e4}));
        add("banks kd=0".into(), json!({"model": "banks", "kd": 0.0}));
        add("banks kd=0 n=1e4".into(), json!({"model": "banks", "kd": 0.0, "exponent": 1e4}));
        add("kajiya_kay n=1e4".into(), json!({"model": "kajiya_kay", "exponent": 1e4}));
        add("kajiya_kay kd=0".into(), json!({"model": "kajiya_kay", "kd": 0.0}));
        add("kajiya_kay kd=0 n=1e4".into(), json!({"model": "kajiya_kay", "kd": 0.0, "exponent": 1e4}));
        for (nu, nv) in [(1e4, 1e4), (1e4, 1.0), (1.0, 1e4), (0.0, 0.0), (1e4, 0.0)] {
            add(format!("ashikhmin_shirley nu={nu} nv={nv}"), json!({"model": "ashikhmin_shirley", "nu": nu, "nv": nv}));
        }
        let c = phong_c(1.0, 1e4);
        add("lafortune phong lobe n=1e4".into(), json!({"model": "lafortune", "lobes": [{"cxy": -c, "cz": c, "n": 1e4}]}));
        add("lafortune unit lobe n=1e4".into(), json!({"model": "lafortune", "diffuse": 0.3, "lobes": [{"cxy": -1.0, "cz": 1.0, "n": 1e4}]}));
        add(
            "lafortune anisotropic n=1e4".into(),
            json!({"model": "lafortune", "lobes": [{"cx": -1.0, "cy": -0.3, "cz": 1.0, "n": 1e4}, {"cxy": 1.0, "cz": 1.0, "n": 1e4}]}),
        );
        // Roughness extremes: 1e-3 (as asked), 1e-4 (the smallest accepted), and 1e-3 x 1.
        let alphas = [(1e-3, 1e-3), (1e-4, 1e-4), (1e-3, 1.0), (1.0, 1e-3), (2.0, 2.0)];
        for variant in ["ward", "duer", "balanced"] {
            for (ax, ay) in alphas {
                add(format!("ward {variant} {ax}x{ay}"), json!({"model": "ward", "variant": variant, "alpha_x": ax, "alpha_y": ay}));
            }
        }
        for distribution in ["ggx", "beckmann"] {
            for shadowing in ["smith_separable", "smith_correlated", "v_cavity"] {
                for fresnel in ["none", "schlick", "conductor"] {
                    for (ax, ay) in alphas {
                        add(
                            format!("cook_torrance {distribution} {shadowing} {fresnel} {ax}x{ay}"),
                            json!({"model": "cook_torrance", "distribution": distribution, "shadowing": shadowing,
                                   "fresnel": fresnel, "alpha_x": ax, "alpha_y": ay, "diffuse": 0.1}),
                        );
                    }
                }
            }
        }
        // Fur extremes.
        add("fakefur density 0".into(), json!({"model": "fakefur", "density": 0.0}));
        add("fakefur dense".into(), json!({"model": "fakefur", "density": 1e6, "hair_length": 1e6, "radius_base": 1e6, "radius_top": 1e6}));
        add("fakefur hair along N".into(), json!({"model": "fakefur", "hair_elevation": 90.0}));
        add("fakefur full shadow range".into(), json!({"model": "fakefur", "theta_min": 0.0, "theta_max": 90.0, "hair_shadow": 1.0, "rho_surface": 1.0}));
        add("fakefur n=1e4".into(), json!({"model": "fakefur", "exponent": 1e4, "skin": "brushed_metal_as"}));
        add(
            "fakefur over sharp ward".into(),
            json!({"model": "fakefur", "skin": {"model": "ward", "alpha_x": 1e-3, "alpha_y": 1e-3}, "hair_elevation": 45.0}),
        );
        out
    })
}

/// Asserts the contract above both horizons: finite and non-negative in every channel.
fn assert_valid(name: &str, m: &Material, wi: Vec3, wo: Vec3) {
    let f = m.eval(wi, wo);
    assert!(f.is_finite() && f.cmpge(Vec3::ZERO).all(), "{name}: f({wi:?}, {wo:?}) = {f:?}, expected finite and >= 0");
}

/// Asserts f is exactly 0 (any direction at or below its horizon).
fn assert_zero(name: &str, m: &Material, wi: Vec3, wo: Vec3) {
    let f = m.eval(wi, wo);
    assert!(f == Vec3::ZERO, "{name}: f({wi:?}, {wo:?}) = {f:?}, expected exactly 0 below the horizon");
}

/// The mirror of `wi` about the normal.
fn mirror(w: Vec3) -> Vec3 {
    Vec3::new(-w.x, -w.y, w.z)
}

// ---------------------------------------------------------------------------------------------
// 1. Contract: finite, non-negative, zero below the horizon
// ---------------------------------------------------------------------------------------------

#[test]
fn material_set_is_broad() {
    let ms = materials();
    // Every preset and every model is represented.
    assert!(ms.len() > presets::all().len() + MODELS.len());
    for m in MODELS {
        assert!(ms.iter().any(|(_, x)| x.info().name == m.name), "no material of model {}", m.name);
    }
}

proptest! {
    #![proptest_config(config(384))]

    #[test]
    fn finite_and_non_negative_on_random_pairs(wi in upper(), wo in upper()) {
        for (name, m) in materials() {
            assert_valid(name, m, wi, wo);
            assert_valid(name, m, wo, wi);
        }
    }

    #[test]
    fn finite_and_non_negative_at_peaks(wi in upper(), phi in 0.0f32..TAU, z in 1e-4f32..=1.0) {
        // Phong / Ward / microfacet mirror, retro-reflection, and the fibre models' mirror cone
        // (wo.x = -wi.x with any split of the rest between y and z).
        let r = (1.0 - wi.x * wi.x).max(0.0).sqrt();
        let side = if phi < PI { 1.0 } else { -1.0 };
        let cone = Vec3::new(-wi.x, side * r * (1.0 - z * z).max(0.0).sqrt(), r * z);
        for (name, m) in materials() {
            assert_valid(name, m, wi, mirror(wi));
            assert_valid(name, m, wi, wi);
            assert_valid(name, m, wi, cone);
            assert_valid(name, m, cone, wi);
        }
    }

    #[test]
    fn finite_and_non_negative_at_grazing(a in upper(), phi_i in 0.0f32..TAU, phi_o in 0.0f32..TAU) {
        let gi = dir(1e-7, phi_i);
        let go = dir(1e-7, phi_o);
        for (name, m) in materials() {
            assert_valid(name, m, gi, a);
            assert_valid(name, m, a, go);
            assert_valid(name, m, gi, go);
            assert_valid(name, m, gi, mirror(gi));
            assert_valid(name, m, gi, gi);
            assert_valid(name, m, gi, Vec3::Z);
            assert_valid(name, m, Vec3::Z, go);
        }
    }

    #[test]
    fn finite_and_non_negative_at_normal_incidence(a in upper()) {
        for (name, m) in materials() {
            assert_valid(name, m, Vec3::Z, Vec3::Z);
            assert_valid(name, m, Vec3::Z, a);
            assert_valid(name, m, a, Vec3::Z);
        }
    }

    #[test]
    fn exactly_zero_below_either_horizon(
        a in upper(),
        zb in -1.0f32..=0.0,
        phi_b in 0.0f32..TAU,
    ) {
        let below = [dir(zb, phi_b), dir(0.0, phi_b), dir(-0.0, phi_b), dir(-1e-7, phi_b), -Vec3::Z, Vec3::new(1.0, 0.0, 0.0)];
        for (name, m) in materials() {
            for b in below {
                assert_zero(name, m, a, b);
                assert_zero(name, m, b, a);
                assert_zero(name, m, b, b);
                // The mirror of a below-horizon direction is below too.
                assert_zero(name, m, b, mirror(b));
            }
        }
    }
}

#[test]
fn finite_and_non_negative_at_exact_special_configurations() {
    let grazing = [dir(1e-7, 0.0), dir(1e-7, FRAC_PI_2), dir(1e-7, PI / 4.0), dir(1e-7, PI)];
    for (name, m) in materials() {
        assert_valid(name, m, Vec3::Z, Vec3::Z);
        for g in grazing {
            // Exact mirror at grazing: h = n, the sharpest lobes peak here.
            assert_valid(name, m, g, mirror(g));
            assert_valid(name, m, g, g);
            assert_valid(name, m, g, Vec3::Z);
            assert_valid(name, m, Vec3::Z, g);
            for g2 in grazing {
                assert_valid(name, m, g, g2);
            }
        }
        // Directions exactly along the tangent / bitangent, raised by the smallest grazing angle.
        for (x, y) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)] {
            let w = Vec3::new(x, y, 1e-7);
            assert_valid(name, m, w, Vec3::Z);
            assert_valid(name, m, w, mirror(w));
            assert_valid(name, m, w, w);
        }
    }
}

/// Beyond what the contract tests above ask: directions much closer to the horizon than 1e-7, down
/// to the smallest normal and a subnormal `f32`. Those within `MIN_COS` of the horizon count as
/// below it (f = 0); those just above it must still give finite values. The failure message lists,
/// per model, the largest cosine at which some material of that model fails, and examples.
#[test]
fn tiny_positive_cosines_stay_finite() {
    let mut zs: Vec<f32> = (8..=38).map(|k| 10f32.powi(-k)).collect();
    zs.extend([f32::MIN_POSITIVE, 1e-40, 1e-45, 1.01 * lobes::bsdf::MIN_COS, 2e-8, 5e-8]);
    let mut worst: std::collections::BTreeMap<&str, f32> = Default::default();
    let mut examples = Vec::new();
    for &z in &zs {
        for (name, m) in materials() {
            for phi in [0.0, PI / 3.0] {
                let g = dir(z, phi);
                for (wi, wo) in
                    [(g, mirror(g)), (g, g), (g, Vec3::Z), (Vec3::Z, g), (dir(0.5, 1.0), g), (g, dir(0.5, 1.0))]
                {
                    let f = m.eval(wi, wo);
                    if !(f.is_finite() && f.cmpge(Vec3::ZERO).all()) {
                        let e = worst.entry(m.info().name).or_insert(0.0);
                        if z > *e {
                            *e = z;
                            examples.push(format!("{name}: f({wi:?}, {wo:?}) = {f:?}"));
                        }
                    }
                    if wi.z <= lobes::bsdf::MIN_COS || wo.z <= lobes::bsdf::MIN_COS {
                        assert_eq!(f, Vec3::ZERO, "{name}: within MIN_COS of the horizon f must be 0");
                    }
                }
            }
        }
    }
    assert!(worst.is_empty(), "largest failing cosine per model: {worst:?}\nexamples:\n{}", examples.join("\n"));
}

/// Lafortune's |C| and n are each bounded by the table, but together they could make a lobe whose
/// peak overflows f32: validation rejects max|C|^n > 2^100, and what it accepts stays finite.
#[test]
fn lafortune_lobes_that_would_overflow_are_rejected() {
    for lobe in [r#"{"cxy": -1.2, "cz": 1.0, "n": 1000}"#, r#"{"cxy": 100, "cz": 100, "n": 20}"#] {
        let text = format!(r#"{{"model": "lafortune", "lobes": [{lobe}]}}"#);
        let e = Material::from_json_str(&text, "test").expect_err("an overflowing lobe must be rejected").to_string();
        assert!(e.contains("lobes[0].n") && e.contains("overflows"), "{e}");
    }
    // Just inside the bound: 2^99.6 at the peak, finite everywhere including grazing mirrors.
    let m = Material::from_json_str(r#"{"model": "lafortune", "lobes": [{"cxy": -1.2, "cz": 1.0, "n": 378}]}"#, "test")
        .expect("inside the bound");
    for z in [1e-3, 0.3, 1.0] {
        let g = dir(z, 0.0);
        let f = m.eval(g, mirror(g));
        assert!(f.is_finite(), "f = {f:?} at cos = {z}");
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Reciprocity
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(384))]

    #[test]
    fn reciprocal_materials_are_reciprocal(wi in upper(), wo in upper()) {
        let mut checked = 0;
        for (name, m) in materials().iter().filter(|(_, m)| m.is_reciprocal()) {
            checked += 1;
            for (a, b) in [(wi, wo), (wi, mirror(wi)), (wi, Vec3::Z)] {
                let (f1, f2) = (m.eval(a, b), m.eval(b, a));
                prop_assert!(close3(f1, f2, 1e-5, 1e-6), "{}: f(wi, wo) = {:?} but f(wo, wi) = {:?} for wi = {:?}, wo = {:?}", name, f1, f2, a, b);
            }
        }
        prop_assert!(checked > 50);
    }
}

#[test]
fn documented_non_reciprocal_models_are_exactly_banks_kajiya_kay_fakefur() {
    let non: Vec<&str> =
        MODELS.iter().filter(|m| matches!(m.reciprocity, Reciprocity::NotReciprocal(_))).map(|m| m.name).collect();
    assert_eq!(non, ["banks", "kajiya_kay", "fakefur"]);

    // A concrete pair for each where the two orders differ by far more than rounding.
    let wi = Vec3::new(0.8, 0.0, 0.6);
    let wo = Vec3::Z;
    for name in &non {
        let m = Material::from_value(&json!({"model": name}), "test").unwrap();
        assert!(!m.is_reciprocal(), "{name} defaults claim reciprocity");
        let (a, b) = (m.eval(wi, wo), m.eval(wo, wi));
        assert!(
            !close3(a, b, 1e-2, 1e-4),
            "{name}: f(wi, wo) = {a:?} and f(wo, wi) = {b:?} agree: the documented non-reciprocity is false"
        );
        let reason = match model_info(name).unwrap().reciprocity {
            Reciprocity::NotReciprocal(r) => r,
            Reciprocity::Reciprocal => unreachable!(),
        };
        assert!(reason.contains("wi"), "{name}: reason {reason:?}");
    }
    // Banks and Kajiya-Kay without the diffuse term are reciprocal (checked in the proptest), and
    // say so.
    for name in ["banks", "kajiya_kay"] {
        let m = Material::from_value(&json!({"model": name, "kd": 0.0}), "test").unwrap();
        assert!(m.is_reciprocal(), "{name} with kd = 0");
        let (a, b) = (
            m.eval(Vec3::new(0.6, 0.0, 0.8), Vec3::new(-0.3, 0.5, 0.81).normalize()),
            m.eval(Vec3::new(-0.3, 0.5, 0.81).normalize(), Vec3::new(0.6, 0.0, 0.8)),
        );
        assert!(close3(a, b, 1e-5, 1e-6), "{name} kd = 0: {a:?} vs {b:?}");
    }
    // Every other model claims reciprocity for its defaults.
    for m in MODELS.iter().filter(|m| !non.contains(&m.name) && m.name != "lafortune") {
        assert!(Material::from_value(&json!({"model": m.name}), "t").unwrap().is_reciprocal(), "{}", m.name);
    }
    // Fur stays non-reciprocal without its diffuse term and over a reciprocal skin: the
    // self-shadowing f_surface and the 1/cos_i of the hair term depend on wi alone. On the hair's
    // mirror cone (wo.x = -wi.x) the highlight makes the difference large.
    let m = Material::from_value(&json!({"model": "fakefur", "skin": "white_lambert", "kd": 0.0}), "t").unwrap();
    assert!(!m.is_reciprocal());
    // With no hair it is its skin, and as reciprocal as the skin.
    let bare =
        Material::from_value(&json!({"model": "fakefur", "skin": "white_lambert", "density": 0.0}), "t").unwrap();
    assert!(bare.is_reciprocal());
    let bare_banks =
        Material::from_value(&json!({"model": "fakefur", "skin": {"model": "banks"}, "density": 0.0}), "t").unwrap();
    assert!(!bare_banks.is_reciprocal());
    let (wi, wo) = (Vec3::new(0.6, 0.0, 0.8), Vec3::new(-0.6, 0.6, (0.28f32).sqrt()));
    let (a, b) = (m.eval(wi, wo), m.eval(wo, wi));
    assert!(!close3(a, b, 1e-2, 1e-4), "fakefur kd = 0 over lambert: {a:?} vs {b:?}");
}

// ---------------------------------------------------------------------------------------------
// 3. Isotropy and the tangent swap
// ---------------------------------------------------------------------------------------------

/// Whether the material's parameters are isotropic about the normal.
fn is_isotropic(m: &Material) -> bool {
    match m {
        Material::Lambert(_) | Material::Phong(_) | Material::BlinnPhong(_) => true,
        Material::Lafortune(l) => l.lobes.iter().all(|lobe| lobe.cx == lobe.cy),
        Material::Ward(w) => w.alpha_x == w.alpha_y,
        Material::CookTorrance(c) => c.alpha_x == c.alpha_y,
        Material::AshikhminShirley(a) => a.nu == a.nv,
        Material::Banks(_) | Material::KajiyaKay(_) | Material::Fakefur(_) | Material::Measured(_) => false,
    }
}

fn isotropic_materials() -> &'static [(String, Material)] {
    static ISO: OnceLock<Vec<(String, Material)>> = OnceLock::new();
    ISO.get_or_init(|| {
        let mut out: Vec<(String, Material)> =
            presets::all().iter().map(|p| (format!("preset {}", p.name), p.material())).filter(|(_, m)| is_isotropic(m)).collect();
        let c = phong_c(0.5, 20.0);
        for v in [
            json!({"model": "lambert"}),
            json!({"model": "phong", "exponent": 30.0}),
            json!({"model": "phong", "exponent": 1.0}),
            json!({"model": "blinn_phong", "exponent": 60.0}),
            json!({"model": "ward", "variant": "ward", "alpha_x": 0.2, "alpha_y": 0.2}),
            json!({"model": "ward", "variant": "duer", "alpha_x": 0.35, "alpha_y": 0.35}),
            json!({"model": "ward", "variant": "balanced", "alpha_x": 0.1, "alpha_y": 0.1}),
            json!({"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.2, "alpha_y": 0.2, "fresnel": "schlick", "f0": 0.5}),
            json!({"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.6, "alpha_y": 0.6, "shadowing": "smith_correlated"}),
            json!({"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.3, "alpha_y": 0.3, "fresnel": "conductor"}),
            json!({"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.15, "alpha_y": 0.15, "shadowing": "v_cavity"}),
            json!({"model": "ashikhmin_shirley", "nu": 40.0, "nv": 40.0}),
            json!({"model": "ashikhmin_shirley", "nu": 1.0, "nv": 1.0, "rd": 0.0}),
            json!({"model": "lafortune", "diffuse": 0.2, "lobes": [{"cxy": -c, "cz": c, "n": 20.0}, {"cxy": 0.6, "cz": 0.5, "n": 3.0}]}),
            json!({"model": "lafortune", "lobes": [{"cx": [-1.02, -1.0, -0.9], "cy": [-1.02, -1.0, -0.9], "cz": 1.0, "n": [15.0, 30.0, 60.0]}]}),
        ] {
            out.push((v.to_string(), mat(v)));
        }
        assert!(out.iter().all(|(_, m)| is_isotropic(m)));
        out
    })
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn isotropic_materials_are_rotation_invariant(wi in upper(), wo in upper(), angle in -PI..PI) {
        for (name, m) in isotropic_materials() {
            let (ri, ro) = (rotate_about_normal(wi, angle), rotate_about_normal(wo, angle));
            let (a, b) = (m.eval(wi, wo), m.eval(ri, ro));
            prop_assert!(close3(a, b, 2e-4, 1e-5), "{}: f = {:?}, rotated by {}: {:?} (wi {:?}, wo {:?})", name, a, angle, b, wi, wo);
            // Also through a rotated shading frame.
            let fr = Frame::IDENTITY.rotated(angle);
            let c = m.eval(fr.to_local(wi), fr.to_local(wo));
            prop_assert!(close3(a, c, 2e-4, 1e-5), "{}: f = {:?}, in the frame rotated by {}: {:?}", name, a, angle, c);
        }
    }
}

/// The invariance test can fail: anisotropic materials do change under the same rotation.
#[test]
fn anisotropic_materials_are_not_rotation_invariant() {
    let wi = dir(0.7, 0.3);
    let wo = dir(0.5, 0.3 + PI - 0.6);
    for v in [
        json!({"model": "ward", "alpha_x": 0.1, "alpha_y": 0.3}),
        json!({"model": "cook_torrance", "alpha_x": 0.1, "alpha_y": 0.3}),
        json!({"model": "ashikhmin_shirley", "nu": 100.0, "nv": 10.0}),
        json!({"model": "lafortune", "lobes": [{"cx": -1.0, "cy": -0.8, "cz": 1.0, "n": 10.0}]}),
        json!({"model": "banks"}),
        json!({"model": "kajiya_kay"}),
        json!({"model": "fakefur"}),
    ] {
        let m = mat(v.clone());
        assert!(!is_isotropic(&m));
        let a = m.eval(wi, wo);
        let b = m.eval(rotate_about_normal(wi, 1.0), rotate_about_normal(wo, 1.0));
        assert!(!close3(a, b, 1e-2, 1e-4), "{v}: {a:?} vs {b:?}");
    }
}

/// Pairs (material, the same with the two tangent-plane parameters swapped).
fn swap_pairs() -> Vec<(String, Material, Material)> {
    let mut out = Vec::new();
    let mut pair = |name: &str, a: Value, b: Value| out.push((name.to_string(), mat(a), mat(b)));
    for variant in ["ward", "duer", "balanced"] {
        pair(
            variant,
            json!({"model": "ward", "variant": variant, "alpha_x": 0.1, "alpha_y": 0.3}),
            json!({"model": "ward", "variant": variant, "alpha_x": 0.3, "alpha_y": 0.1}),
        );
    }
    for d in ["ggx", "beckmann"] {
        for s in ["smith_separable", "smith_correlated", "v_cavity"] {
            pair(
                &format!("cook_torrance {d} {s}"),
                json!({"model": "cook_torrance", "distribution": d, "shadowing": s, "fresnel": "schlick", "alpha_x": 0.08, "alpha_y": 0.4}),
                json!({"model": "cook_torrance", "distribution": d, "shadowing": s, "fresnel": "schlick", "alpha_x": 0.4, "alpha_y": 0.08}),
            );
        }
    }
    pair(
        "ashikhmin_shirley",
        json!({"model": "ashikhmin_shirley", "nu": 80.0, "nv": 5.0}),
        json!({"model": "ashikhmin_shirley", "nu": 5.0, "nv": 80.0}),
    );
    pair(
        "lafortune",
        json!({"model": "lafortune", "diffuse": 0.1, "lobes": [{"cx": -1.05, "cy": -0.7, "cz": 1.0, "n": 12.0}, {"cx": 0.4, "cy": [0.1, 0.2, 0.3], "cz": 0.3, "n": 2.0}]}),
        json!({"model": "lafortune", "diffuse": 0.1, "lobes": [{"cx": -0.7, "cy": -1.05, "cz": 1.0, "n": 12.0}, {"cx": [0.1, 0.2, 0.3], "cy": 0.4, "cz": 0.3, "n": 2.0}]}),
    );
    out
}

proptest! {
    #![proptest_config(config(256))]

    /// Swapping the x and y parameters is the material seen in a frame whose tangent is turned
    /// by 90 degrees: T' = B, B' = -T, so a direction's coordinates there are
    /// (v.T', v.B', v.N) = (y, -x, z), and f_swapped(wi, wo) = f(R wi, R wo) with R(x, y, z) = (y, -x, z).
    #[test]
    fn swapping_tangent_parameters_is_a_quarter_turn(wi in upper(), wo in upper()) {
        let quarter = Frame::IDENTITY.rotated(FRAC_PI_2);
        let r = |v: Vec3| Vec3::new(v.y, -v.x, v.z);
        for (name, m, swapped) in swap_pairs() {
            let (ri, ro) = (quarter.to_local(wi), quarter.to_local(wo));
            prop_assert!((ri - r(wi)).length() < 1e-6 && (ro - r(wo)).length() < 1e-6);
            // rotate_about_normal by -90 degrees is the same map.
            prop_assert!((rotate_about_normal(wi, -FRAC_PI_2) - r(wi)).length() < 1e-6);
            let (a, b) = (swapped.eval(wi, wo), m.eval(ri, ro));
            prop_assert!(close3(a, b, 1e-4, 1e-6), "{}: swapped f = {:?}, f in the quarter-turned frame = {:?} (wi {:?}, wo {:?})", name, a, b, wi, wo);
            // Evaluating in the exactly mapped coordinates agrees too.
            let c = m.eval(r(wi), r(wo));
            prop_assert!(close3(a, c, 1e-4, 1e-6), "{}: {:?} vs {:?}", name, a, c);
        }
    }
}

/// The swap test can fail: the swapped material differs from the original in the same frame.
#[test]
fn swapped_parameters_differ_without_the_rotation() {
    let wi = dir(0.7, 0.4);
    let wo = dir(0.65, 0.4 + PI - 0.2);
    for (name, m, swapped) in swap_pairs() {
        let (a, b) = (swapped.eval(wi, wo), m.eval(wi, wo));
        assert!(!close3(a, b, 1e-2, 1e-4), "{name}: {a:?} vs {b:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Phong as a Lafortune lobe; fake fur with no hair
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn phong_equivalent_lafortune_lobe_equals_phong(wi in upper(), wo in upper(), t in 0.0f32..1.0) {
        let diffuse = [0.3, 0.1, 0.05];
        let rho = [0.5, 0.7, 0.2];
        for n in [1.0, 2.0, 10.0, 37.5, 100.0, 1000.0] {
            let c: Vec<f64> = rho.iter().map(|&r| phong_c(r, n)).collect();
            let neg: Vec<f64> = c.iter().map(|x| -x).collect();
            let laf = mat(json!({"model": "lafortune", "diffuse": diffuse, "lobes": [{"cx": neg, "cy": neg, "cz": c, "n": n}]}));
            let phong = mat(json!({"model": "phong", "diffuse": diffuse, "specular": rho, "exponent": n}));
            // Random pairs, and pairs near the mirror direction where the lobe is large.
            let near = (mirror(wi) * (1.0 - 0.05 * t) + wo * (0.05 * t)).normalize();
            // x^n amplifies relative rounding of x by n: at n = 1000 one or two f32 ulps of the
            // lobe base (computed differently by the two models) already move f by 1e-4 (an f64
            // reference puts phong at -3.7e-5 and lafortune at -1.6e-4 at the worst pair found),
            // so the tolerance is 1e-4 or 3 ulps times n, whichever is larger.
            let rel = 1e-4f32.max(n as f32 * 3.0 * f32::EPSILON);
            for (a, b) in [(wi, wo), (wi, mirror(wi)), (wi, near)] {
                let (fl, fp) = (laf.eval(a, b), phong.eval(a, b));
                prop_assert!(close3(fl, fp, rel, 1e-6), "n = {}: lafortune {:?} vs phong {:?} at wi {:?}, wo {:?}", n, fl, fp, a, b);
            }
        }
    }
}

#[test]
fn fakefur_without_hair_is_its_skin_bit_for_bit() {
    let skins = [
        json!("skin"),
        json!("clay"),
        json!({"model": "ward", "variant": "duer", "alpha_x": 0.07, "alpha_y": 0.4, "diffuse": [0.2, 0.1, 0.05]}),
        json!({"model": "lambert", "albedo": [0.3, 0.6, 0.9]}),
        json!("brushed_metal_as"),
        json!({"model": "cook_torrance", "fresnel": "conductor"}),
    ];
    let mut dirs: Vec<Vec3> = Vec::new();
    for iz in 0..12 {
        for ip in 0..9 {
            let z = if iz == 0 { 1e-7 } else { iz as f32 / 11.0 };
            dirs.push(dir(z, ip as f32 * 0.7));
        }
    }
    dirs.extend([Vec3::Z, dir(0.0, 0.0), dir(-0.3, 1.0)]);
    for skin_v in skins {
        let skin = Material::from_value_at(&skin_v, "test", "skin").unwrap();
        for extra in [json!({}), json!({"hair_elevation": 40.0, "kd": 5.0, "exponent": 1e4})] {
            let mut v = json!({"model": "fakefur", "skin": skin_v, "density": 0.0});
            v.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
            let fur = mat(v);
            for &wi in &dirs {
                for &wo in &dirs {
                    let (a, b) = (fur.eval(wi, wo), skin.eval(wi, wo));
                    assert!(
                        a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits),
                        "skin {skin_v}: fur {a:?} vs skin {b:?} at wi {wi:?}, wo {wo:?}"
                    );
                }
            }
        }
        // And with hair it is not the skin (the test can fail).
        let fur = mat(json!({"model": "fakefur", "skin": skin_v}));
        let (wi, wo) = (dir(0.5, 0.0), dir(0.8, 2.0));
        assert!(fur.eval(wi, wo) != skin.eval(wi, wo));
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Energy by quadrature
// ---------------------------------------------------------------------------------------------

/// Directional albedo `∫ f(wi, wo) cos_i dwi` by the midpoint rule on an n_mu x n_phi grid in
/// (cos theta_i, phi_i), accumulated in f64. The azimuth grid is warped toward the mirror azimuth
/// of wo, `phi = phi_mirror + pi v^3` for v uniform in (-1, 1) (each cell weighted by its exact width): near grazing a
/// narrow lobe spans a few hundredths of a radian in phi, which a uniform 1024-step grid misses by
/// percents (a uniform grid gives 1.0098 for GGX, alpha 0.1, V-cavity at 89 degrees where the
/// converged value, checked in numpy in h-space, is 0.9852).
fn albedo(m: &Material, wo: Vec3, n_mu: usize, n_phi: usize) -> DVec3 {
    let phi_m = (wo.y as f64).atan2(wo.x as f64) + std::f64::consts::PI;
    let dmu = 1.0 / n_mu as f64;
    let phis: Vec<(f64, f64)> = (0..n_phi)
        .map(|j| {
            // Cell [v0, v1] in v; its exact phi width pi (v1^3 - v0^3) keeps the weights summing to 2 pi.
            let edge = |k: usize| 2.0 * k as f64 / n_phi as f64 - 1.0;
            let (v0, v1) = (edge(j), edge(j + 1));
            let v = 0.5 * (v0 + v1);
            (phi_m + std::f64::consts::PI * v * v * v, std::f64::consts::PI * (v1 * v1 * v1 - v0 * v0 * v0))
        })
        .collect();
    let mut sum = DVec3::ZERO;
    for i in 0..n_mu {
        let mu = (i as f64 + 0.5) * dmu;
        let r = (1.0 - mu * mu).sqrt();
        let mut row = DVec3::ZERO;
        for &(phi, w) in &phis {
            let wi = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, mu as f32);
            row += m.eval(wi, wo).as_dvec3() * w;
        }
        sum += row * mu;
    }
    sum * dmu
}

fn view(theta_deg: f32, phi: f32) -> Vec3 {
    dir(theta_deg.to_radians().cos(), phi)
}

#[test]
fn lambert_albedo_is_its_albedo() {
    let m = mat(json!({"model": "lambert", "albedo": [0.2, 0.5, 0.9]}));
    for theta in [0.0, 30.0, 60.0, 89.0] {
        let a = albedo(&m, view(theta, 0.3), 256, 64);
        assert!((a - DVec3::new(0.2, 0.5, 0.9)).abs().max_element() < 1e-3, "theta {theta}: {a:?}");
    }
}

#[test]
fn normalised_phong_lobe_has_unit_albedo_at_normal_incidence() {
    // wo = z, so r.wo = cos theta_i: (n+2)/(2 pi) 2 pi ∫ mu^n mu dmu = (n+2)/(n+2) = 1.
    for n in [1.0, 10.0, 50.0] {
        let m = mat(json!({"model": "phong", "diffuse": 0.0, "specular": 1.0, "exponent": n}));
        let a = albedo(&m, Vec3::Z, 4096, 16);
        assert!((a - DVec3::ONE).abs().max_element() < 1e-3, "n = {n}: albedo {a:?}");
        // Off normal incidence, the horizon cuts the lobe: at most 1.
        for theta in [30.0, 60.0, 85.0] {
            let a = albedo(&m, view(theta, 0.0), 1024, 256);
            assert!(a.max_element() <= 1.0 + 1e-3, "n = {n}, theta {theta}: albedo {a:?} > 1");
            assert!(
                a.min_element() > if theta <= 60.0 { 0.3 } else { 0.1 },
                "n = {n}, theta {theta}: albedo {a:?} implausibly low"
            );
        }
    }
}

#[test]
fn balanced_ward_albedo_never_exceeds_rho_s() {
    for (ax, ay) in [(0.1f64, 0.3f64), (0.3, 0.1), (0.2, 0.2), (0.5, 0.5), (1.0, 1.0), (0.1, 1.0)] {
        let m = mat(
            json!({"model": "ward", "variant": "balanced", "diffuse": 0.0, "specular": 0.8, "alpha_x": ax, "alpha_y": ay}),
        );
        for theta in [0.0, 30.0, 60.0, 80.0, 89.0] {
            for phi in [0.0, PI / 4.0, FRAC_PI_2] {
                let a = albedo(&m, view(theta, phi), 1024, 256);
                assert!(
                    a.max_element() <= 0.8 * (1.0 + 1e-3),
                    "alpha {ax} x {ay}, theta {theta}, phi {phi}: albedo {a:?} > rho_s = 0.8"
                );
                // Not vacuous: narrow lobes keep most of their energy away from grazing.
                if theta <= 60.0 && ax.max(ay) <= 0.3 {
                    assert!(a.min_element() > 0.4, "alpha {ax} x {ay}, theta {theta}: albedo {a:?} implausibly low");
                }
            }
        }
    }
    // The bound is not vacuous: Duer's 2006 normalisation (1 / (cos_i cos_o)) exceeds rho_s toward
    // grazing (about 1.25 rho_s at 85 degrees for alpha 0.3), which the same check catches.
    let m = mat(
        json!({"model": "ward", "variant": "duer", "diffuse": 0.0, "specular": 0.8, "alpha_x": 0.3, "alpha_y": 0.3}),
    );
    let a = albedo(&m, view(85.0, 0.0), 1024, 256);
    assert!(a.x > 0.8 * 1.1, "Duer 2006 at grazing: {a:?}");
}

#[test]
fn cook_torrance_without_fresnel_albedo_at_most_one() {
    for d in ["ggx", "beckmann"] {
        for s in ["smith_separable", "smith_correlated", "v_cavity"] {
            for (ax, ay) in [(0.1f64, 0.1f64), (0.3, 0.3), (0.1, 0.5), (1.0, 1.0), (2.0, 2.0)] {
                let m = mat(
                    json!({"model": "cook_torrance", "distribution": d, "shadowing": s, "fresnel": "none", "alpha_x": ax, "alpha_y": ay}),
                );
                for theta in [0.0, 45.0, 75.0, 89.0] {
                    let a = albedo(&m, view(theta, 0.5), 1024, 256);
                    assert!(
                        a.max_element() <= 1.0 + 1e-3,
                        "{d} {s} alpha {ax} x {ay}, theta {theta}: albedo {a:?} > 1"
                    );
                    // Not vacuous (an independent numpy quadrature gives 0.877 for GGX, alpha 0.3,
                    // separable Smith, at normal incidence).
                    if theta == 0.0 && ax.max(ay) <= 0.3 {
                        assert!(
                            a.min_element() > 0.85,
                            "{d} {s} alpha {ax} x {ay} at normal incidence: albedo {a:?} implausibly low"
                        );
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Frames
// ---------------------------------------------------------------------------------------------

fn unit_sphere() -> impl Strategy<Value = DVec3> {
    (-1.0f64..=1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(z, phi)| {
        let r = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

proptest! {
    #![proptest_config(config(256))]

    /// World directions built from local ones through a frame (computed here, in f64, by
    /// Gram-Schmidt with B = N x T) and converted back by `Frame::to_local` give the same f.
    #[test]
    fn world_directions_through_a_frame_give_the_local_f(
        n in unit_sphere(),
        t in unit_sphere(),
        scale_n in 0.1f64..10.0,
        scale_t in 0.1f64..10.0,
        wi in upper(),
        wo in upper(),
    ) {
        prop_assume!(n.cross(t).length() > 0.05);
        let frame = Frame::from_normal_tangent((n * scale_n).as_vec3(), (t * scale_t).as_vec3()).unwrap();
        let tt = (t - n * n.dot(t)).normalize();
        let bb = n.cross(tt);
        prop_assert!((frame.t.as_dvec3() - tt).length() < 1e-5 && (frame.b.as_dvec3() - bb).length() < 1e-5 && (frame.n.as_dvec3() - n).length() < 1e-5);
        let world = |v: Vec3| (tt * v.x as f64 + bb * v.y as f64 + n * v.z as f64).as_vec3();
        let (li, lo) = (frame.to_local(world(wi)), frame.to_local(world(wo)));
        prop_assert!((li - wi).length() < 1e-5 && (lo - wo).length() < 1e-5, "{:?} -> {:?}", wi, li);
        prop_assert!((frame.to_world(wi) - world(wi)).length() < 1e-5);
        for (name, m) in materials().iter().filter(|(name, _)| name.starts_with("preset") || name.ends_with("defaults")) {
            let (a, b) = (m.eval(wi, wo), m.eval(li, lo));
            prop_assert!(close3(a, b, 1e-3, 1e-5), "{}: local f = {:?}, through the frame {:?}", name, a, b);
        }
        // A world direction below the surface is below the local horizon.
        let below = world(Vec3::new(wi.x, wi.y, -wi.z));
        prop_assert!(frame.to_local(below).z < 0.0);
    }
}
