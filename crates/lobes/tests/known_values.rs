//! Known values for every model.
//!
//! 1. Hand-worked closed forms: each expected value is written below as arithmetic (in f64), with a
//!    comment deriving it from the model's formula (docs: shared/docs/reference-formulas.md) at a
//!    direction pair where the formula collapses.
//! 2. A table (`tests/data/known_values.json`) of f(wi, wo) computed in float64 by an independent
//!    numpy implementation of every model (`scripts/known-values.py`, written from the reference
//!    formulas, not from this crate's code). Regenerate it with `python3 scripts/known-values.py`.
//!
//! Conventions (src/bsdf.rs): local frame x = T, y = B, z = N; wi toward the light, wo toward the
//! viewer; f without the cosine; exactly 0 below either horizon.

use glam::Vec3;
use lobes::{Bsdf, Material};
use serde_json::Value;
use std::f64::consts::PI;

fn mat(json: &str) -> Material {
    Material::from_json_str(json, "known_values test").unwrap_or_else(|e| panic!("{e}"))
}

/// A unit direction at polar angle `theta` (degrees from N) and azimuth `phi` (degrees from T).
fn dir(theta: f64, phi: f64) -> Vec3 {
    let (t, p) = (theta.to_radians(), phi.to_radians());
    Vec3::new((t.sin() * p.cos()) as f32, (t.sin() * p.sin()) as f32, t.cos() as f32)
}

/// The same direction as f64 components, for writing expected values.
fn dir64(theta: f64, phi: f64) -> [f64; 3] {
    let (t, p) = (theta.to_radians(), phi.to_radians());
    [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]
}

const Z: Vec3 = Vec3::Z;

/// Passes when every channel is within `rel` relative error, or within 1e-6 absolute (tiny values).
fn within(got: Vec3, want: [f64; 3], rel: f64) -> Result<(), String> {
    let g = [got.x as f64, got.y as f64, got.z as f64];
    for c in 0..3 {
        let err = (g[c] - want[c]).abs();
        if !(err <= rel * want[c].abs() || err <= 1e-6) {
            return Err(format!(
                "channel {c}: got {:?}, want {:?} (rel err {:.3e}, tol {rel:e})",
                g,
                want,
                err / want[c].abs()
            ));
        }
    }
    Ok(())
}

#[track_caller]
fn check(m: &Material, wi: Vec3, wo: Vec3, want: [f64; 3], rel: f64) {
    if let Err(e) = within(m.eval(wi, wo), want, rel) {
        panic!("wi = {wi}, wo = {wo}: {e}");
    }
}

/// Hand-worked values are exact formulas at f32-rounded directions: 1e-5 covers f32 arithmetic and
/// the direction rounding (~6e-8) amplified by the modest exponents used here.
const HAND: f64 = 1e-5;

fn splat(x: f64) -> [f64; 3] {
    [x; 3]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

// ------------------------------------------------------------------------------------------------
// 1. Hand-worked closed forms
// ------------------------------------------------------------------------------------------------

#[test]
fn lambert_is_albedo_over_pi_everywhere_above_the_horizon() {
    let m = mat(r#"{"model": "lambert", "albedo": [0.2, 0.5, 0.9]}"#);
    // f = rho_d / pi, independent of the directions.
    let want = [0.2 / PI, 0.5 / PI, 0.9 / PI];
    check(&m, Z, Z, want, HAND);
    check(&m, dir(20.0, 75.0), dir(65.0, 140.0), want, HAND);
    check(&m, dir(89.0, 0.0), dir(88.0, 181.0), want, HAND);
    // Default albedo 0.8 (the parameter table's default).
    check(&mat(r#"{"model": "lambert"}"#), dir(40.0, 10.0), Z, splat(0.8 / PI), HAND);
}

#[test]
fn below_either_horizon_is_exactly_zero_for_every_model() {
    let ms = [
        r#"{"model": "lambert"}"#,
        r#"{"model": "phong"}"#,
        r#"{"model": "blinn_phong"}"#,
        r#"{"model": "lafortune", "diffuse": 0.3, "lobes": [{"cxy": 1.0, "cz": 1.0, "n": 1.0}]}"#,
        r#"{"model": "banks"}"#,
        r#"{"model": "ward", "variant": "ward"}"#,
        r#"{"model": "ward", "variant": "duer"}"#,
        r#"{"model": "ward", "variant": "balanced"}"#,
        r#"{"model": "cook_torrance", "distribution": "ggx", "diffuse": 0.5}"#,
        r#"{"model": "cook_torrance", "distribution": "beckmann", "shadowing": "v_cavity"}"#,
        r#"{"model": "ashikhmin_shirley"}"#,
        r#"{"model": "kajiya_kay"}"#,
        r#"{"model": "fakefur"}"#,
        r#"{"model": "fakefur", "density": 0.0, "skin": {"model": "lambert"}}"#,
    ];
    let pairs = [
        (dir(100.0, 0.0), dir(30.0, 180.0)),
        (dir(30.0, 0.0), dir(95.0, 180.0)),
        (dir(120.0, 40.0), dir(120.0, 220.0)),
        // exactly on the horizon: cos <= 0 counts as below
        (dir(90.0, 0.0).with_z(0.0), Z),
        (Z, Vec3::new(0.0, 1.0, 0.0)),
        (-Z, -Z),
    ];
    for m in ms {
        let mm = mat(m);
        for (wi, wo) in pairs {
            assert_eq!(mm.eval(wi, wo), Vec3::ZERO, "{m} at wi = {wi}, wo = {wo}");
        }
    }
}

#[test]
fn phong_closed_forms() {
    let m = mat(r#"{"model": "phong", "diffuse": [0.5, 0.08, 0.06], "specular": 0.3, "exponent": 60.0}"#);
    let rd = [0.5 / PI, 0.08 / PI, 0.06 / PI];
    // At wi = wo = z, and at any mirror pair wo = r = (-wi.x, -wi.y, wi.z): r.wo = 1, so
    // f = rho_d/pi + rho_s (n + 2)/(2 pi).
    let peak = add(rd, splat(0.3 * 62.0 / (2.0 * PI)));
    check(&m, Z, Z, peak, HAND);
    check(&m, dir(60.0, 35.0), dir(60.0, 215.0), peak, HAND);
    check(&m, dir(30.0, 90.0), dir(30.0, 270.0), peak, HAND);
    // wo perpendicular to r: wi = (sin 60, 0, cos 60), r = (-sin 60, 0, cos 60), wo at theta 30 along
    // +T: r.wo = -sin60 sin30 + cos60 cos30 = cos(90) = 0, so only the diffuse term remains.
    check(&m, dir(60.0, 0.0), dir(30.0, 0.0), rd, HAND);

    // n = 2, light at the normal, view at 60 degrees: r = z, r.wo = cos 60 = 1/2,
    // f = rho_d/pi + rho_s (2 + 2)/(2 pi) (1/2)^2 = rho_d/pi + rho_s/(2 pi).
    let m2 = mat(r#"{"model": "phong", "diffuse": 0.1, "specular": [0.4, 0.5, 0.6], "exponent": 2.0}"#);
    check(
        &m2,
        Z,
        dir(60.0, 123.0),
        [0.1 / PI + 0.4 / (2.0 * PI), 0.1 / PI + 0.5 / (2.0 * PI), 0.1 / PI + 0.6 / (2.0 * PI)],
        HAND,
    );
    // Exponent 0: the lobe is the constant (0 + 2)/(2 pi) = 1/pi wherever r.wo >= 0 (0^0 = 1).
    let m0 = mat(r#"{"model": "phong", "diffuse": 0.0, "specular": 1.0, "exponent": 0.0}"#);
    check(&m0, dir(40.0, 10.0), dir(70.0, 300.0), splat(1.0 / PI), HAND);
}

#[test]
fn blinn_phong_closed_forms() {
    let m = mat(r#"{"model": "blinn_phong", "diffuse": [0.08, 0.4, 0.1], "specular": 0.3, "exponent": 200.0}"#);
    let rd = [0.08 / PI, 0.4 / PI, 0.1 / PI];
    // h = n at wi = wo = z and at every mirror pair: f = rho_d/pi + rho_s (n + 8)/(8 pi).
    let peak = add(rd, splat(0.3 * 208.0 / (8.0 * PI)));
    check(&m, Z, Z, peak, HAND);
    check(&m, dir(45.0, 90.0), dir(45.0, 270.0), peak, HAND);
    check(&m, dir(75.0, 10.0), dir(75.0, 190.0), peak, HAND);
    // n = 2, light at the normal, view at 60 degrees: h bisects them, at 30 degrees from n,
    // (n.h)^2 = cos^2 30 = 3/4: f = rho_d/pi + rho_s (2 + 8)/(8 pi) 3/4.
    let m2 = mat(r#"{"model": "blinn_phong", "diffuse": 0.25, "specular": 0.6, "exponent": 2.0}"#);
    check(&m2, Z, dir(60.0, 200.0), splat(0.25 / PI + 0.6 * 10.0 / (8.0 * PI) * 0.75), HAND);
}

#[test]
fn lafortune_closed_forms() {
    // At wi = wo = z the base is Cz: f = rho_d/pi + Cz^n.
    let m = mat(r#"{"model": "lafortune", "diffuse": 0.2, "lobes": [{"cxy": -0.95, "cz": 0.9, "n": 12.0}]}"#);
    check(&m, Z, Z, splat(0.2 / PI + 0.9f64.powi(12)), HAND);
    // Mirror pair at 60 degrees along T: base = Cx (-sin^2 60) + Cz cos^2 60 = 0.95 * 0.75 + 0.9 * 0.25.
    check(&m, dir(60.0, 0.0), dir(60.0, 180.0), splat(0.2 / PI + (0.95 * 0.75 + 0.9 * 0.25f64).powi(12)), HAND);

    // A normalised Phong lobe: -Cx = -Cy = Cz = C = (rho_s (n+2)/(2 pi))^(1/n). Then the base is
    // C (r.wo) with r the mirror of wi, and the lobe is rho_s (n+2)/(2 pi) (r.wo)^n, the Phong lobe.
    let (rs, n) = (0.5f64, 10.0f64);
    let c = (rs * (n + 2.0) / (2.0 * PI)).powf(1.0 / n);
    let lm =
        mat(&format!(r#"{{"model": "lafortune", "lobes": [{{"cx": {}, "cy": {}, "cz": {c}, "n": {n}}}]}}"#, -c, -c));
    check(&lm, dir(35.0, 50.0), dir(35.0, 230.0), splat(rs * (n + 2.0) / (2.0 * PI)), HAND);
    let (wi, wo) = (dir64(30.0, 10.0), dir64(40.0, 200.0));
    let r_wo = -wi[0] * wo[0] - wi[1] * wo[1] + wi[2] * wo[2];
    check(&lm, dir(30.0, 10.0), dir(40.0, 200.0), splat(rs * (n + 2.0) / (2.0 * PI) * r_wo.powf(n)), HAND);

    // Cx = Cy = Cz = 1, n = 1 at wi = wo: base = wi.wi = 1 (retro-reflection peak), f = rho_d/pi + 1.
    let retro = mat(r#"{"model": "lafortune", "diffuse": 0.1, "lobes": [{"cxy": 1.0, "cz": 1.0, "n": 1.0}]}"#);
    check(&retro, dir(50.0, 60.0), dir(50.0, 60.0), splat(0.1 / PI + 1.0), HAND);
    // A negative base is clamped to 0 before the power: Cz = -1 at wi = wo = z leaves rho_d/pi.
    let neg = mat(r#"{"model": "lafortune", "diffuse": 0.1, "lobes": [{"cxy": 0.8, "cz": -1.0, "n": 2.5}]}"#);
    check(&neg, Z, Z, splat(0.1 / PI), HAND);
    // Anisotropic: Cx != Cy. Light and view both along T at 90 - 45: base = Cx sin^2 45 + Cz cos^2 45
    // (wo = wi, same side); along B the same with Cy.
    let an = mat(r#"{"model": "lafortune", "lobes": [{"cx": 1.2, "cy": 0.4, "cz": 0.2, "n": 3.0}]}"#);
    check(&an, dir(45.0, 0.0), dir(45.0, 0.0), splat((0.5 * 1.2 + 0.5 * 0.2f64).powi(3)), HAND);
    check(&an, dir(45.0, 90.0), dir(45.0, 90.0), splat((0.5 * 0.4 + 0.5 * 0.2f64).powi(3)), HAND);
}

/// The lecture notes' matte-finished steel, as shipped (diffuse 0; pbrt v1 "brushedmetal").
#[test]
fn lafortune_matte_finished_steel_preset() {
    let m = Material::from_source("matte_finished_steel").expect("the preset exists");
    // (cxy, cz, n) per lobe and channel, from presets/lafortune-fits.json.
    let lobes: [([f64; 3], [f64; 3], [f64; 3]); 3] = [
        ([-1.11854, -1.11845, -1.11999], [1.01272, 1.01469, 1.01942], [15.8708, 15.6489, 15.4571]),
        ([-1.05334, -1.06409, -1.08378], [0.69541, 0.662178, 0.626672], [111.267, 88.9222, 65.2179]),
        ([-1.01684, -1.01635, -1.01529], [1.00132, 1.00112, 1.00108], [180.181, 184.152, 195.773]),
    ];
    // At wi = wo = z the base is Cz: f = sum_j Cz_j^n_j (diffuse 0).
    let at_normal: [f64; 3] = std::array::from_fn(|c| lobes.iter().map(|(_, cz, n)| cz[c].powf(n[c])).sum());
    check(&m, Z, Z, at_normal, HAND);
    // Mirror pair at 30 degrees in the T-N plane: base = -Cxy sin^2 30 + Cz cos^2 30 = -Cxy/4 + 3 Cz/4.
    // (The exponents near 200 amplify f32 rounding of the base: 3e-5.)
    let mirror: [f64; 3] =
        std::array::from_fn(|c| lobes.iter().map(|(cxy, cz, n)| (-cxy[c] * 0.25 + cz[c] * 0.75).powf(n[c])).sum());
    check(&m, dir(30.0, 0.0), dir(30.0, 180.0), mirror, 3e-5);
    // The preset equals the same numbers given inline.
    let inline = mat(r#"{"model": "lafortune", "diffuse": 0.0, "lobes": [
        {"cxy": [-1.11854, -1.11845, -1.11999], "cz": [1.01272, 1.01469, 1.01942], "n": [15.8708, 15.6489, 15.4571]},
        {"cxy": [-1.05334, -1.06409, -1.08378], "cz": [0.69541, 0.662178, 0.626672], "n": [111.267, 88.9222, 65.2179]},
        {"cxy": [-1.01684, -1.01635, -1.01529], "cz": [1.00132, 1.00112, 1.00108], "n": [180.181, 184.152, 195.773]}]}"#);
    for (wi, wo) in [(Z, Z), (dir(30.0, 0.0), dir(30.0, 180.0)), (dir(40.0, 30.0), dir(42.0, 205.0))] {
        assert_eq!(m.eval(wi, wo), inline.eval(wi, wo));
    }
}

#[test]
fn banks_closed_forms() {
    let m = mat(r#"{"model": "banks", "kd": [0.15, 0.15, 0.17], "ks": [0.6, 0.6, 0.62], "exponent": 60.0}"#);
    let (kd, ks) = ([0.15, 0.15, 0.17], [0.6, 0.6, 0.62]);
    // wi.x = 0 (light in the N-B plane, perpendicular to T): L.N' = sqrt(1 - 0) = 1 and
    // V.R' = 1 * sqrt(1 - (V.T)^2) - 0, so f = kd + ks (1 - wo.x^2)^(n/2).
    let wo = dir64(50.0, 20.0);
    check(&m, dir(40.0, 90.0), dir(50.0, 20.0), add(kd, scale(ks, (1.0 - wo[0] * wo[0]).powf(30.0))), HAND);
    // Light at the normal and view anywhere in the N-B plane: wo.x = 0 too, V.R' = 1: f = kd + ks.
    check(&m, Z, dir(70.0, 270.0), add(kd, ks), HAND);
    // Mirror pair along T at 30 degrees: L.T = 1/2, V.T = -1/2, L.N' = cos 30,
    // V.R' = cos^2 30 + 1/4 = 1: f = kd cos 30 + ks.
    let c30 = 30f64.to_radians().cos();
    check(&m, dir(30.0, 0.0), dir(30.0, 180.0), add(scale(kd, c30), ks), HAND);
    // View along the light (retro), both at 60 degrees from N along T: L.T = V.T = sin 60, so
    // L.N' = cos 60 = 1/2 and V.R' = cos^2 60 - sin^2 60 = -1/2 < 0, clamped: f = kd / 2.
    check(&m, dir(60.0, 0.0), dir(60.0, 0.0), scale(kd, 0.5), HAND);
}

#[test]
fn ward_at_h_equals_n() {
    // At a mirror pair at polar angle theta, h (unnormalised) = (0, 0, 2 cos theta): the exponent is 0,
    // exp(...) = 1, and cos_i = cos_o = c.
    //   ward:     rho_s / (4 pi ax ay sqrt(c c)) = rho_s / (4 pi ax ay c)
    //   duer:     rho_s / (4 pi ax ay c^2)
    //   balanced: rho_s (h.h) / (pi ax ay h.z^4) = rho_s 4c^2 / (pi ax ay 16 c^4) = rho_s / (4 pi ax ay c^2)
    let (ax, ay, rs, rd) = (0.06f64, 0.16f64, 0.45f64, 0.06f64);
    let c = 40f64.to_radians().cos();
    let (wi, wo) = (dir(40.0, 30.0), dir(40.0, 210.0));
    for (variant, lobe) in [
        ("ward", 1.0 / (4.0 * PI * ax * ay * c)),
        ("duer", 1.0 / (4.0 * PI * ax * ay * c * c)),
        ("balanced", 1.0 / (4.0 * PI * ax * ay * c * c)),
    ] {
        let m = mat(&format!(
            r#"{{"model": "ward", "variant": "{variant}", "diffuse": {rd}, "specular": {rs}, "alpha_x": {ax}, "alpha_y": {ay}}}"#
        ));
        check(&m, wi, wo, splat(rd / PI + rs * lobe), HAND);
        // At wi = wo = z: c = 1, and all three variants give rho_d/pi + rho_s / (4 pi ax ay).
        check(&m, Z, Z, splat(rd / PI + rs / (4.0 * PI * ax * ay)), HAND);
    }
}

#[test]
fn ward_off_peak_uses_ax_along_t_and_ay_along_b() {
    // Light at the normal, view at theta along T: h = (sin t, 0, 1 + cos t), h.x/h.z = tan(t/2), so
    // exp(-(tan(t/2)/ax)^2); along B the same with ay. Duer: divide by 4 pi ax ay cos_i cos_o.
    let (ax, ay) = (0.3f64, 0.1f64);
    let m =
        mat(r#"{"model": "ward", "variant": "duer", "diffuse": 0.0, "specular": 1.0, "alpha_x": 0.3, "alpha_y": 0.1}"#);
    let t = 12f64.to_radians();
    let th = (t / 2.0).tan();
    check(&m, Z, dir(12.0, 0.0), splat((-(th / ax).powi(2)).exp() / (4.0 * PI * ax * ay * t.cos())), HAND);
    check(&m, Z, dir(12.0, 90.0), splat((-(th / ay).powi(2)).exp() / (4.0 * PI * ax * ay * t.cos())), HAND);
}

#[test]
fn cook_torrance_at_normal_incidence() {
    // wi = wo = z: h = z, tan(theta_h) = 0, so D = 1/(pi ax ay) for both GGX and Beckmann;
    // Lambda(z) = 0, so both Smith G are 1; V-cavity: min(1, 2*1*1/1, 2) = 1; wo.h = 1.
    // f = D G F(1) / (4 * 1 * 1) = F(1) / (4 pi ax ay).
    let (ax, ay) = (0.25f64, 0.06f64);
    let base = 1.0 / (4.0 * PI * ax * ay);
    // F(1): none -> 1; Schlick -> f0; conductor -> ((eta-1)^2 + k^2) / ((eta+1)^2 + k^2).
    let cond = |eta: f64, k: f64| ((eta - 1.0).powi(2) + k * k) / ((eta + 1.0).powi(2) + k * k);
    let cases: [(&str, &str, [f64; 3]); 6] = [
        ("ggx", r#""fresnel": "none", "shadowing": "smith_separable""#, [1.0; 3]),
        ("beckmann", r#""fresnel": "none", "shadowing": "smith_correlated""#, [1.0; 3]),
        ("ggx", r#""fresnel": "schlick", "f0": [0.35, 0.42, 0.7], "shadowing": "smith_correlated""#, [0.35, 0.42, 0.7]),
        ("beckmann", r#""fresnel": "schlick", "f0": 0.04, "shadowing": "v_cavity""#, [0.04; 3]),
        (
            "ggx",
            r#""fresnel": "conductor", "eta": [0.2, 0.9, 1.5], "k": [3.9, 2.5, 1.8], "shadowing": "v_cavity""#,
            [cond(0.2, 3.9), cond(0.9, 2.5), cond(1.5, 1.8)],
        ),
        (
            "beckmann",
            r#""fresnel": "conductor", "eta": [0.17, 0.43, 1.46], "k": [3.6, 2.4, 1.9], "shadowing": "smith_separable""#,
            [cond(0.17, 3.6), cond(0.43, 2.4), cond(1.46, 1.9)],
        ),
    ];
    for (dist, rest, f1) in cases {
        let m = mat(&format!(
            r#"{{"model": "cook_torrance", "distribution": "{dist}", "alpha_x": {ax}, "alpha_y": {ay}, {rest}}}"#
        ));
        check(&m, Z, Z, scale(f1, base), HAND);
    }
    // The optional Lambertian term is added as is.
    let m = mat(r#"{"model": "cook_torrance", "alpha_x": 0.25, "alpha_y": 0.06, "diffuse": 0.3}"#);
    check(&m, Z, Z, splat(base + 0.3 / PI), HAND);
}

#[test]
fn cook_torrance_mirror_pair_shadowing() {
    // Mirror pair at 60 degrees along T: h = z, D = 1/(pi ax ay), wo.h = cos 60 = 1/2,
    // f = D G F / (4 (1/2)(1/2)) = D G F.
    // With ax = 1: alpha(phi = 0) tan 60 = sqrt 3.
    //   GGX Lambda = (-1 + sqrt(1 + 3))/2 = 1/2: separable G = (2/3)^2 = 4/9, correlated G = 1/2.
    //   Beckmann: a = 1/sqrt 3, Lambda = (1 - 1.259a + 0.396a^2)/(3.535a + 2.181a^2).
    //   V-cavity: min(1, 2 * 1 * (1/2)/(1/2), ...) = 1.
    let (ax, ay) = (1.0f64, 0.2f64);
    let d = 1.0 / (PI * ax * ay);
    let (wi, wo) = (dir(60.0, 0.0), dir(60.0, 180.0));
    let a = 1.0 / 3f64.sqrt();
    let lb = (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a);
    let schlick = 0.04 + 0.96 * 0.5f64.powi(5);
    for (dist, shadowing, fresnel, g, f) in [
        ("ggx", "smith_separable", r#""fresnel": "none""#, 4.0 / 9.0, 1.0),
        ("ggx", "smith_correlated", r#""fresnel": "none""#, 0.5, 1.0),
        ("ggx", "v_cavity", r#""fresnel": "schlick", "f0": 0.04"#, 1.0, schlick),
        (
            "beckmann",
            "smith_separable",
            r#""fresnel": "schlick", "f0": 0.04"#,
            1.0 / ((1.0 + lb) * (1.0 + lb)),
            schlick,
        ),
        ("beckmann", "smith_correlated", r#""fresnel": "none""#, 1.0 / (1.0 + 2.0 * lb), 1.0),
        ("beckmann", "v_cavity", r#""fresnel": "none""#, 1.0, 1.0),
    ] {
        let m = mat(&format!(
            r#"{{"model": "cook_torrance", "distribution": "{dist}", "alpha_x": {ax}, "alpha_y": {ay}, "shadowing": "{shadowing}", {fresnel}}}"#
        ));
        check(&m, wi, wo, splat(d * g * f), HAND);
    }
    // Along B at 45 degrees with ay = 1: Beckmann a = 1/(1 * tan 45) = 1 < 1.6, Lambda = 0.137/5.716.
    let m = mat(
        r#"{"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.3, "alpha_y": 1.0, "shadowing": "smith_correlated"}"#,
    );
    let lb1 = (1.0 - 1.259 + 0.396) / (3.535 + 2.181);
    // wo.h = cos 45, 4 cos_i cos_o = 2: f = D G / 2.
    check(&m, dir(45.0, 90.0), dir(45.0, 270.0), splat(1.0 / (PI * 0.3) / (1.0 + 2.0 * lb1) / 2.0), HAND);
    // Beckmann Lambda is 0 for a >= 1.6: alpha tan theta = 0.5 tan 30 < 1/1.6, so G = 1 exactly
    // and f = D F / (4 cos^2 30) at the mirror pair.
    let m = mat(
        r#"{"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.5, "alpha_y": 0.5, "shadowing": "smith_separable"}"#,
    );
    let c = 30f64.to_radians().cos();
    check(&m, dir(30.0, 0.0), dir(30.0, 180.0), splat(1.0 / (PI * 0.25) / (4.0 * c * c)), HAND);
}

#[test]
fn cook_torrance_beckmann_lambda_cutoff_at_a_1_6() {
    // Walter et al. 2007: Lambda = (1 - 1.259a + 0.396a^2) / (3.535a + 2.181a^2) for a < 1.6, else 0,
    // a = 1/(alpha tan theta). Mirror pair at 45 degrees along T: tan = 1, a = 1/ax; h = z,
    // D = 1/(pi ax ay), 4 cos_i cos_o = 2, correlated G = 1/(1 + 2 Lambda): f = D G / 2.
    // Just below the cutoff Lambda is small but not 0 (a = 1.55: 9e-5); just above it is exactly 0
    // (the fit itself would give -2.8e-5 at a = 1.62).
    for a in [1.55f64, 1.62] {
        let ax = (1.0 / a) as f32 as f64;
        let a = 1.0 / ax;
        let lambda = if a < 1.6 { (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a) } else { 0.0 };
        let m = mat(&format!(
            r#"{{"model": "cook_torrance", "distribution": "beckmann", "alpha_x": {ax}, "alpha_y": 0.2, "shadowing": "smith_correlated"}}"#
        ));
        check(&m, dir(45.0, 0.0), dir(45.0, 180.0), splat(1.0 / (PI * ax * 0.2) / (1.0 + 2.0 * lambda) / 2.0), HAND);
    }
}

#[test]
fn ashikhmin_shirley_closed_forms() {
    // wi = wo = z: h = n, n.h = 1 (the exponent does not matter), k.h = 1, F = Rs,
    // max(n.k1, n.k2) = 1: rho_s = sqrt((nu+1)(nv+1))/(8 pi) Rs;
    // rho_d = 28 Rd/(23 pi) (1 - Rs) (1 - (1/2)^5)^2 = 28 Rd/(23 pi) (1 - Rs) (31/32)^2.
    let (rs, rd, nu, nv) = (0.08f64, [0.55f64, 0.12, 0.2], 6.0f64, 180.0f64);
    let m = mat(r#"{"model": "ashikhmin_shirley", "rs": 0.08, "rd": [0.55, 0.12, 0.2], "nu": 6.0, "nv": 180.0}"#);
    let norm = ((nu + 1.0) * (nv + 1.0)).sqrt() / (8.0 * PI);
    let diff = |c1: f64, c2: f64| -> [f64; 3] {
        let shape = (1.0 - (1.0 - c1 / 2.0).powi(5)) * (1.0 - (1.0 - c2 / 2.0).powi(5));
        std::array::from_fn(|i| 28.0 * rd[i] / (23.0 * PI) * (1.0 - rs) * shape)
    };
    check(&m, Z, Z, add(splat(norm * rs), diff(1.0, 1.0)), HAND);
    // Mirror pair at theta: h = n again, k.h = n.k = c: rho_s = norm / (c * c) * (Rs + (1 - Rs)(1 - c)^5).
    let c = 50f64.to_radians().cos();
    let spec = norm / (c * c) * (rs + (1.0 - rs) * (1.0 - c).powi(5));
    check(&m, dir(50.0, 110.0), dir(50.0, 290.0), add(splat(spec), diff(c, c)), HAND);
    // Metal (Rd = 0), light at the normal, view at 2t along T: h at t from n along T, so the exponent
    // is nu (phi_h = 0); k.h = cos t, max(n.k) = 1: rho_s = norm cos(t)^nu / cos t * F(cos t).
    let m = mat(r#"{"model": "ashikhmin_shirley", "rs": 0.9, "rd": 0.0, "nu": 20.0, "nv": 300.0}"#);
    let norm = (21.0f64 * 301.0).sqrt() / (8.0 * PI);
    let t = 10f64.to_radians();
    let f = 0.9 + 0.1 * (1.0 - t.cos()).powi(5);
    check(&m, Z, dir(20.0, 0.0), splat(norm * t.cos().powf(20.0) / t.cos() * f), HAND);
    // The same along B: exponent nv.
    check(&m, Z, dir(20.0, 90.0), splat(norm * t.cos().powf(300.0) / t.cos() * f), 2e-5);
}

#[test]
fn kajiya_kay_closed_forms() {
    let m = mat(r#"{"model": "kajiya_kay", "kd": [0.35, 0.05, 0.1], "ks": [0.5, 0.45, 0.45], "exponent": 80.0}"#);
    let (kd, ks) = ([0.35, 0.05, 0.1], [0.5, 0.45, 0.45]);
    // The highlight is on the mirror cone T.V = -T.L: with T.L = a, sin(T,L) = sin(T,V) = sqrt(1-a^2),
    // cone = (1 - a^2) + a^2 = 1 whatever the azimuth around T: f = kd sqrt(1 - a^2) + ks.
    // wi at 30 degrees from N along T (T.L = 1/2), wo with T.V = -1/2 but elsewhere on the cone:
    // wo = (-1/2, sqrt(3)/2 sin(psi), sqrt(3)/2 cos(psi)), psi = 40 degrees.
    let psi = 40f64.to_radians();
    let s3 = 3f64.sqrt() / 2.0;
    let wo = Vec3::new(-0.5, (s3 * psi.sin()) as f32, (s3 * psi.cos()) as f32);
    check(&m, dir(30.0, 0.0), wo, add(scale(kd, s3), ks), HAND);
    check(&m, dir(30.0, 0.0), dir(30.0, 180.0), add(scale(kd, s3), ks), HAND);
    // Light perpendicular to the fibre (wi.x = 0): sin(T,L) = 1, cone = sqrt(1 - (wo.x)^2):
    // f = kd + ks (1 - wo.x^2)^(p/2).
    let w = dir64(35.0, 25.0);
    check(&m, dir(50.0, 270.0), dir(35.0, 25.0), add(kd, scale(ks, (1.0 - w[0] * w[0]).powf(40.0))), HAND);
    // Retro view along the light at 60 degrees from N along T: T.L = T.V = sin 60,
    // cone = cos^2 60 - sin^2 60 = -1/2, clamped: f = kd cos 60.
    check(&m, dir(60.0, 0.0), dir(60.0, 0.0), scale(kd, 0.5), HAND);
}

#[test]
fn fakefur_density_zero_is_the_skin() {
    // D = 0: alpha_f = 1 - exp(0) = 0 for every direction, so f = (1 - 0)(1 - 0) f_skin = f_skin.
    let m = mat(r#"{"model": "fakefur", "skin": {"model": "lambert", "albedo": 0.5}, "density": 0.0}"#);
    for (wi, wo) in [(Z, Z), (dir(20.0, 75.0), dir(65.0, 140.0)), (dir(87.0, 10.0), dir(30.0, 200.0))] {
        check(&m, wi, wo, splat(0.5 / PI), HAND);
    }
    let tilted = mat(
        r#"{"model": "fakefur", "skin": {"model": "ward", "variant": "duer", "diffuse": 0.3, "specular": 0.2, "alpha_x": 0.2, "alpha_y": 0.3}, "density": 0.0, "hair_elevation": 40.0}"#,
    );
    let skin =
        mat(r#"{"model": "ward", "variant": "duer", "diffuse": 0.3, "specular": 0.2, "alpha_x": 0.2, "alpha_y": 0.3}"#);
    for (wi, wo) in [(Z, Z), (dir(40.0, 30.0), dir(42.0, 205.0)), (dir(85.0, 0.0), dir(86.0, 178.0))] {
        let want = skin.eval(wi, wo);
        check(&tilted, wi, wo, [want.x as f64, want.y as f64, want.z as f64], 1e-6);
    }
}

#[test]
fn fakefur_opaque_hair_limit() {
    // D A_h huge: alpha_f = 1 for both directions (exp underflows), the skin is hidden and
    // f = (1 - s) f_hair / cos_i. At wi = wo = z with hair along T (elevation 0): T.wi = T.wo = 0,
    // sin = 1, cone = 1, kappa = wi.wo = 1 so f_dir = rho_reflect; N.wi = 1 > cos theta_min so
    // f_surface = 1: f = (1 - s) rho_reflect (kd + ks).
    let m = mat(
        r#"{"model": "fakefur", "skin": {"model": "lambert", "albedo": 0.9}, "kd": [0.3, 0.17, 0.08], "ks": [0.2, 0.18, 0.16],
        "exponent": 25.0, "rho_reflect": 0.8, "rho_transmit": 0.35, "rho_surface": 0.7, "theta_min": 25.0, "theta_max": 85.0,
        "density": 100000.0, "hair_length": 1.0, "radius_base": 0.01, "radius_top": 0.01, "hair_shadow": 0.25}"#,
    );
    let (kd, ks) = ([0.3, 0.17, 0.08], [0.2, 0.18, 0.16]);
    check(&m, Z, Z, scale(add(kd, ks), 0.75 * 0.8), HAND);
    // Light grazing beyond theta_max (N.wi = cos 88 < cos 85): f_surface = 1 - rho_surface = 0.3.
    // wi = (sin 88, 0, cos 88) along T, wo = z: sin(T,wi) = cos 88, sin(T,wo) = 1, T.wo = 0,
    // cone = cos 88; T x wi = (0, -cos 88, 0)... (T x wi).(T x wo) = wi.wo - (T.wi)(T.wo) = cos 88,
    // so kappa = cos 88 / (cos 88 * 1) = 1: f_dir = rho_reflect.
    // f = (1 - s) * 0.8 * 0.3 * (kd cos 88 + ks cos88^25) / cos 88.
    let c = 88f64.to_radians().cos();
    let want: [f64; 3] = std::array::from_fn(|i| 0.75 * 0.8 * 0.3 * (kd[i] * c + ks[i] * c.powf(25.0)) / c);
    check(&m, dir(88.0, 0.0), Z, want, 2e-5);
}

#[test]
fn fakefur_partial_cover_at_normal() {
    // wi = wo = z, hair along T: g = sin(T, z)/(z.N) = 1, alpha = 1 - exp(-D A_h),
    // A_h = l (rb + rt)/2 = 1 * (0.01 + 0.005)/2 = 0.0075, D = 100: D A_h = 0.75.
    // f = alpha (1 - s alpha) f_hair / 1 + (1 - alpha)^2 f_skin, with f_hair = rho_reflect (kd + ks)
    // (as in the opaque limit) and f_skin = 0.5/pi.
    let m = mat(r#"{"model": "fakefur", "skin": {"model": "lambert", "albedo": 0.5}, "kd": 0.3, "ks": 0.2,
        "rho_reflect": 0.9, "density": 100.0, "hair_length": 1.0, "radius_base": 0.01, "radius_top": 0.005, "hair_shadow": 0.5}"#);
    let a = 1.0 - (-0.75f64).exp();
    check(&m, Z, Z, splat(a * (1.0 - 0.5 * a) * 0.9 * 0.5 + (1.0 - a) * (1.0 - a) * 0.5 / PI), HAND);
}

#[test]
fn fakefur_tilted_hair() {
    // hair_elevation = 90: T = N. At wi = wo = z both directions run along the hair: sin(T, w) = 0,
    // g = 0, alpha_f = 0, so f = f_skin (kappa's 0/0 is irrelevant, its weight is 0).
    let m = mat(
        r#"{"model": "fakefur", "skin": {"model": "lambert", "albedo": 0.5}, "density": 500.0, "hair_elevation": 90.0}"#,
    );
    check(&m, Z, Z, splat(0.5 / PI), HAND);
    // Elevation 30: T = (cos 30, 0, sin 30). At wi = wo = z: T.wi = T.wo = 1/2, sin(T, w) = sqrt(3)/2,
    // cone = 3/4 - 1/4 = 1/2, kappa = (wi.wo - (T.wi)(T.wo)) / (sin sin) = (3/4)/(3/4) = 1 so
    // f_dir = rho_reflect; f_surface = 1; g = sin(T, z) / 1 = sqrt(3)/2, alpha = 1 - exp(-D A_h sqrt(3)/2).
    // f = alpha (1 - s alpha) rho_reflect (kd sqrt(3)/2 + ks (1/2)^p) + (1 - alpha)^2 f_skin.
    let m = mat(
        r#"{"model": "fakefur", "skin": {"model": "lambert", "albedo": 0.5}, "kd": 0.3, "ks": 0.2, "exponent": 4.0,
        "rho_reflect": 0.9, "density": 40.0, "hair_length": 1.0, "radius_base": 0.01, "radius_top": 0.01,
        "hair_shadow": 0.5, "hair_elevation": 30.0}"#,
    );
    let s3 = 3f64.sqrt() / 2.0;
    let a = 1.0 - (-40.0 * 0.01 * s3).exp();
    let f_hair = 0.9 * (0.3 * s3 + 0.2 * 0.5f64.powi(4));
    check(&m, Z, Z, splat(a * (1.0 - 0.5 * a) * f_hair + (1.0 - a) * (1.0 - a) * 0.5 / PI), HAND);
}

// ------------------------------------------------------------------------------------------------
// 2. The independent float64 table
// ------------------------------------------------------------------------------------------------

fn vec3(v: &Value) -> Vec3 {
    let a: Vec<f32> = v.as_array().expect("a direction is a list").iter().map(|x| x.as_f64().unwrap() as f32).collect();
    Vec3::new(a[0], a[1], a[2])
}

fn cases() -> Vec<Value> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/known_values.json");
    let text = std::fs::read_to_string(path).expect("tests/data/known_values.json (run scripts/known-values.py)");
    match serde_json::from_str(&text).expect("valid JSON") {
        Value::Array(a) => a,
        _ => panic!("known_values.json is a list of cases"),
    }
}

fn material_of(v: &Value) -> Material {
    match v {
        // a preset name, as a user would type it
        Value::String(s) => Material::from_source(s).unwrap_or_else(|e| panic!("{e}")),
        other => Material::from_json_str(&other.to_string(), "known_values.json").unwrap_or_else(|e| panic!("{e}")),
    }
}

#[test]
fn table_of_independent_values() {
    let cases = cases();
    assert!(cases.len() >= 150, "expected at least 150 cases, found {}", cases.len());
    let mut failures = Vec::new();
    let mut models = std::collections::BTreeMap::<String, usize>::new();
    // worst relative error per model (printed with --nocapture; a measure of the f32 headroom)
    let mut worst = std::collections::BTreeMap::<String, (f64, String)>::new();
    for c in &cases {
        let name = c["name"].as_str().unwrap();
        let m = material_of(&c["material"]);
        *models.entry(m.info().name.to_string()).or_default() += 1;
        let (wi, wo) = (vec3(&c["wi"]), vec3(&c["wo"]));
        let want: Vec<f64> = c["f"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let want = [want[0], want[1], want[2]];
        let got = m.eval(wi, wo);
        if want == [0.0; 3] && (wi.z <= 0.0 || wo.z <= 0.0) {
            // below a horizon: exactly zero, not merely small
            if got != Vec3::ZERO {
                failures.push(format!("{name}: below the horizon, got {got}, want exactly 0"));
            }
            continue;
        }
        let g = [got.x as f64, got.y as f64, got.z as f64];
        let rel =
            (0..3).filter(|&i| want[i].abs() > 1e-6).map(|i| ((g[i] - want[i]) / want[i]).abs()).fold(0.0, f64::max);
        let w = worst.entry(m.info().name.to_string()).or_insert((0.0, String::new()));
        if rel > w.0 {
            *w = (rel, name.to_string());
        }
        if let Err(e) = within(got, want, c["tol"].as_f64().unwrap_or(2e-5)) {
            failures.push(format!("{name}: wi = {wi}, wo = {wo}: {e}"));
        }
    }
    for (model, (rel, name)) in &worst {
        println!("{model:>18}: {:>3} cases, worst relative error {rel:.2e} ({name})", models[model]);
    }
    // Every model is in the table, with several direction pairs each.
    for info in lobes::MODELS {
        assert!(models.get(info.name).copied().unwrap_or(0) >= 6, "model {} has too few cases: {models:?}", info.name);
    }
    assert!(failures.is_empty(), "{} of {} cases disagree:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// Light within 1e-6 to 1e-3 rad of the tangent: the diffuse terms of Banks and Kajiya-Kay are
/// kd sin(T, wi), which sqrt(1 - (wi.T)^2) would lose to cancellation in f32 (2.4% at 1e-3 rad,
/// all of it below 3e-4 rad); from the components across the tangent they stay within 1e-5.
#[test]
fn fibre_sines_hold_near_the_tangent() {
    let banks = mat(r#"{"model": "banks", "kd": 1.0, "ks": 0.0}"#);
    let kk = mat(r#"{"model": "kajiya_kay", "kd": 1.0, "ks": 0.0}"#);
    for eps in [1e-6f64, 1e-5, 1e-4, 3e-4, 1e-3] {
        // wi at angle eps from T, tilted up toward the normal: sin(T, wi) = sin(eps).
        let wi = Vec3::new(eps.cos() as f32, 0.0, eps.sin() as f32);
        let want = eps.sin();
        for m in [&banks, &kk] {
            let f = m.eval(wi, dir(40.0, 200.0)).x as f64;
            assert!(((f - want) / want).abs() < 1e-5, "eps {eps}: f = {f}, sin = {want}");
        }
    }
}
