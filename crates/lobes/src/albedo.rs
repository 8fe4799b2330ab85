//! Directional albedo E(wo) = integral of f(wi, wo) cos_i over the hemisphere, by importance
//! sampling: the mean of the sampler's weights f cos_i / pdf, lost samples counting as 0, with the
//! standard error of that mean per channel.

use crate::bsdf::Bsdf;
use crate::material::Material;
use crate::rng::Rng;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// An albedo estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Albedo {
    /// E per RGB channel.
    pub mean: Vec3,
    /// The standard error of `mean` per channel.
    pub stderr: Vec3,
}

/// Importance samples per direction by default (`lobes albedo`, Python's `Material.albedo`).
pub const DEFAULT_SAMPLES: usize = 1 << 18;

/// Most samples per direction.
pub const MAX_SAMPLES: usize = 1 << 30;

/// Samples per independent stream: streams are seeded from (seed, stream index), so the estimate
/// is the same whatever the thread count.
const STREAM: usize = 1 << 14;

/// E(wo) from `samples` importance samples of `bsdf`, reproducible for `seed`.
pub fn directional_albedo<B: Bsdf + Sync>(bsdf: &B, wo: Vec3, samples: usize, seed: u64) -> Albedo {
    let streams = samples.div_ceil(STREAM).max(1);
    let (sum, sum2) = (0..streams)
        .into_par_iter()
        .map(|s| {
            let mut rng = Rng::stream(seed, s as u64);
            let n = STREAM.min(samples - s * STREAM);
            let (mut a, mut b) = (DVec3::ZERO, DVec3::ZERO);
            for _ in 0..n {
                let u = [rng.uniform(), rng.uniform(), rng.uniform()];
                if let Some(smp) = bsdf.sample(wo, u) {
                    let w = smp.weight.as_dvec3();
                    a += w;
                    b += w * w;
                }
            }
            (a, b)
        })
        .reduce(|| (DVec3::ZERO, DVec3::ZERO), |x, y| (x.0 + y.0, x.1 + y.1));
    let n = samples.max(1) as f64;
    let mean = sum / n;
    // Unbiased sample variance of one weight, then the variance of the mean.
    let var = ((sum2 - sum * mean) / (n - 1.0).max(1.0)).max(DVec3::ZERO);
    Albedo { mean: mean.as_vec3(), stderr: (var / n).map(f64::sqrt).as_vec3() }
}

/// E at polar angle `theta_o` and azimuth `phi_o` (degrees; φ from the tangent T toward B), the
/// direction computed in f64. The random stream is a hash of (seed, θo, φo): a direction's
/// estimate does not depend on which others are measured with it (`lobes albedo` and Python's
/// `Material.albedo` give the same numbers).
pub fn albedo_at(m: &Material, theta_o: f64, phi_o: f64, samples: usize, seed: u64) -> Albedo {
    let (t, p) = (theta_o.to_radians(), phi_o.to_radians());
    let wo = Vec3::new((t.sin() * p.cos()) as f32, (t.sin() * p.sin()) as f32, t.cos() as f32);
    let s = splitmix(splitmix(splitmix(seed) ^ theta_o.to_bits()) ^ phi_o.to_bits());
    directional_albedo(m, wo, samples, s)
}

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a well-mixed 64-bit hash.
fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Random direction pairs [`is_isotropic`] checks.
const ISOTROPY_PAIRS: usize = 64;
/// Rotations about the normal (degrees) [`is_isotropic`] applies: generic angles, so that no
/// discrete symmetry (mirror, 90°, 180°) of an anisotropic model passes for isotropy.
const ISOTROPY_ANGLES: [f64; 6] = [17.0, 45.0, 90.0, 133.0, 180.0, 251.0];
/// Relative tolerance of [`is_isotropic`].
const ISOTROPY_REL: f32 = 1e-5;
/// Tiny rotations per pair that measure its f32 rounding noise.
const ISOTROPY_JITTERS: usize = 32;

/// Whether f is unchanged by rotations about the normal: f(R ωi, R ωo) = f(ωi, ωo) per channel,
/// within 1e-5 relative, for 64 fixed pseudo-random pairs and each rotation R about z by the
/// angles of [`ISOTROPY_ANGLES`] (384 comparisons per channel).
///
/// Half the pairs are uniform over the hemisphere; the other half put ωi within 1e-4 to 0.3 rad
/// (log-uniform) of the mirror direction of ωo, so that sharp lobes, which are 0 at almost every
/// uniform pair, are probed where they are non-zero.
///
/// f32 rounding must not pass for anisotropy. A rotated direction rounded to f32 is off the exact
/// rotation, and off unit length, by up to about 6e-8, and every f32 operation of the model rounds
/// afresh; a lobe of exponent n turns one unit in the last place of its cosine into a relative
/// change of about n 1e-7 (2.4e-5 for clay's Lafortune lobe of n = 201, 0.6% near the peak of
/// cos^n for n = 1e5). Hence three allowances:
/// - each pair's rounding noise is added to the tolerance: 4 times the largest change of f under
///   32 tiny rotations of the pair (1e-6 to 1e-4 rad, log-uniform, either way), which re-round
///   every component but move the pair by far too little to show anisotropy;
/// - values below 1e-7 of the largest value met count as equal, so that the far tails of a sharp
///   lobe (where f underflows toward 0 at slightly different places) do not decide;
/// - a rounding flip that the tiny rotations happened to miss is rare and isolated, whereas
///   anisotropy fails most comparisons where f is not negligible: the material counts as
///   anisotropic when at least 2, and at least 1/8, of those comparisons fail.
pub fn is_isotropic(m: &Material) -> bool {
    let (failed, informative) = isotropy_failures(m);
    failed < 2 || failed * 8 < informative
}

/// The comparisons of [`is_isotropic`] that failed, and those where f was not negligible.
fn isotropy_failures(m: &Material) -> (usize, usize) {
    let pairs = isotropy_pairs();
    let base: Vec<Vec3> = pairs.iter().map(|&(wi, wo)| m.eval(to_f32(wi), to_f32(wo))).collect();
    let fmax = base.iter().map(|f| f.max_element()).filter(|x| x.is_finite()).fold(0.0f32, f32::max);
    let floor = 1e-7 * fmax;
    let mut rng = Rng::new(0x0005_eed0_f150_u64);
    let (mut informative, mut failed) = (0usize, 0usize);
    for (k, &(wi, wo)) in pairs.iter().enumerate() {
        let f0 = base[k];
        // The change of f under rotations too small to matter: rounding noise alone.
        let mut noise = Vec3::ZERO;
        for _ in 0..ISOTROPY_JITTERS {
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            let eps = sign * 10f64.powf(-6.0 + 2.0 * rng.uniform_f64()).to_degrees();
            noise = noise.max((m.eval(to_f32(rotate(wi, eps)), to_f32(rotate(wo, eps))) - f0).abs());
        }
        for &angle in &ISOTROPY_ANGLES {
            let f1 = m.eval(to_f32(rotate(wi, angle)), to_f32(rotate(wo, angle)));
            for c in 0..3 {
                let (a, b) = (f0[c], f1[c]);
                if a.is_nan() || b.is_nan() {
                    // Not a value at all (a broken model): it decides only if just one side is NaN.
                    informative += 1;
                    failed += usize::from(a.is_nan() != b.is_nan());
                    continue;
                }
                if a.abs().max(b.abs()) <= floor {
                    continue;
                }
                informative += 1;
                let tol = ISOTROPY_REL * a.abs().max(b.abs()) + 4.0 * noise[c] + floor;
                if (a - b).abs() > tol {
                    failed += 1;
                }
            }
        }
    }
    (failed, informative)
}

/// The fixed pairs of [`is_isotropic`], in f64.
fn isotropy_pairs() -> Vec<([f64; 3], [f64; 3])> {
    let mut rng = Rng::new(0x0150_7209_u64);
    let mut u = || rng.uniform_f64();
    let mut out = Vec::with_capacity(ISOTROPY_PAIRS);
    let hemi = |a: f64, b: f64| {
        let z = a;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let p = std::f64::consts::TAU * b;
        [r * p.cos(), r * p.sin(), z]
    };
    for _ in 0..ISOTROPY_PAIRS / 2 {
        let (wi, wo) = (hemi(u(), u()), hemi(u(), u()));
        out.push((wi, wo));
    }
    for _ in 0..ISOTROPY_PAIRS - ISOTROPY_PAIRS / 2 {
        // ωo with cos θo in [0.05, 1]; ωi its mirror, tilted by delta toward a random azimuth.
        let wo = hemi(0.05 + 0.95 * u(), u());
        let mirror = [-wo[0], -wo[1], wo[2]];
        let delta = 10f64.powf(-4.0 + 3.5 * u());
        // An orthonormal basis around the mirror direction.
        let t = normalise(cross(if mirror[2].abs() < 0.9 { [0.0, 0.0, 1.0] } else { [1.0, 0.0, 0.0] }, mirror));
        let b = cross(mirror, t);
        let p = std::f64::consts::TAU * u();
        let (s, c) = (delta.sin(), delta.cos());
        let wi = normalise([
            c * mirror[0] + s * (p.cos() * t[0] + p.sin() * b[0]),
            c * mirror[1] + s * (p.cos() * t[1] + p.sin() * b[1]),
            c * mirror[2] + s * (p.cos() * t[2] + p.sin() * b[2]),
        ]);
        out.push((wi, wo));
    }
    out
}

fn rotate(v: [f64; 3], deg: f64) -> [f64; 3] {
    let (s, c) = deg.to_radians().sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalise(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

fn to_f32(v: [f64; 3]) -> Vec3 {
    Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isotropy_is_decided_numerically() {
        for iso in [
            r#"{"model": "lambert"}"#,
            r#"{"model": "phong", "exponent": 20}"#,
            r#"{"model": "phong", "exponent": 100000}"#,
            r#"{"model": "blinn_phong", "exponent": 1000000}"#,
            r#"{"model": "ward", "alpha_x": 0.2, "alpha_y": 0.2}"#,
            r#"{"model": "ward", "alpha_x": 0.0001, "alpha_y": 0.0001}"#,
            r#"{"model": "cook_torrance", "alpha_x": 0.01, "alpha_y": 0.01}"#,
            r#"{"model": "ashikhmin_shirley", "nu": 5000, "nv": 5000}"#,
            r#"{"model": "ashikhmin_shirley", "nu": 100000, "nv": 100000}"#,
            r#"{"model": "phong", "exponent": 1000000}"#,
            r#"{"model": "cook_torrance", "alpha_x": 0.0001, "alpha_y": 0.0001}"#,
            r#"{"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.0001, "alpha_y": 0.0001}"#,
            r#"{"model": "lafortune", "lobes": [{"cxy": -1.0, "cz": 1.0, "n": 100000}]}"#,
        ] {
            assert!(is_isotropic(&mat(iso)), "{iso} should be isotropic");
        }
        for name in ["white_lambert", "phong_plastic", "blinn_plastic", "clay", "matte_finished_steel", "skin"] {
            assert!(is_isotropic(&Material::preset(name).unwrap()), "{name} should be isotropic");
        }
        for aniso in [
            r#"{"model": "ward", "alpha_x": 0.2, "alpha_y": 0.21}"#,
            r#"{"model": "ward", "alpha_x": 0.001, "alpha_y": 0.002}"#,
            r#"{"model": "ward", "alpha_x": 0.0001, "alpha_y": 0.0002}"#,
            r#"{"model": "ashikhmin_shirley", "nu": 100000, "nv": 90000}"#,
            r#"{"model": "lafortune", "lobes": [{"cx": -1.0, "cy": -0.999, "cz": 1.0, "n": 1000}]}"#,
            r#"{"model": "cook_torrance", "alpha_x": 0.5, "alpha_y": 0.49}"#,
            r#"{"model": "ashikhmin_shirley", "nu": 10, "nv": 11}"#,
            r#"{"model": "banks", "kd": 0, "ks": 1, "exponent": 5}"#,
            r#"{"model": "kajiya_kay", "kd": 1, "ks": 0}"#,
        ] {
            assert!(!is_isotropic(&mat(aniso)), "{aniso} should be anisotropic");
        }
        // Isotropic presets fail no comparison at all; anisotropic ones fail over a third.
        for p in crate::presets::all() {
            let (failed, informative) = isotropy_failures(&p.material());
            assert!(failed == 0 || failed * 3 > informative, "{}: {failed} of {informative}", p.name);
        }
        for name in [
            "brushed_aluminium",
            "rolled_brass",
            "ggx_anisotropic",
            "satin",
            "banks_brushed",
            "silk_fibres",
            "brown_fur",
            "anisotropic_steel_lafortune",
        ] {
            assert!(!is_isotropic(&Material::preset(name).unwrap()), "{name} should be anisotropic");
        }
    }

    use crate::Material;

    fn wo(theta_deg: f32, phi_deg: f32) -> Vec3 {
        let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
        Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
    }

    fn mat(json: &str) -> Material {
        Material::from_json_str(json, "test").unwrap()
    }

    #[test]
    fn lambert_gives_its_albedo() {
        let m = mat(r#"{"model": "lambert", "albedo": [0.2, 0.5, 0.8]}"#);
        for t in [0.0, 45.0, 80.0] {
            let a = directional_albedo(&m, wo(t, 10.0), 200_000, 1);
            for c in 0..3 {
                let want = [0.2, 0.5, 0.8][c];
                assert!(
                    (a.mean[c] - want).abs() < 4.0 * a.stderr[c] + 1e-5,
                    "theta {t}: {} vs {want} ± {}",
                    a.mean[c],
                    a.stderr[c]
                );
            }
        }
    }

    #[test]
    fn normalised_phong_reflects_all_of_rho_s_at_normal_incidence() {
        // At wo = z the mirror lobe lies wholly above the horizon: E = rho_s (n+2)/(2 pi) *
        // 2 pi * integral_0^1 c^n c dc = rho_s.
        let m = mat(r#"{"model": "phong", "diffuse": 0.0, "specular": 0.7, "exponent": 20}"#);
        let a = directional_albedo(&m, Vec3::Z, 400_000, 2);
        assert!((a.mean.x - 0.7).abs() < 4.0 * a.stderr.x + 2e-3, "{a:?}");
        // At grazing, part of the lobe is cut off by the horizon.
        let g = directional_albedo(&m, wo(80.0, 0.0), 400_000, 3);
        assert!(g.mean.x < 0.7 - 10.0 * g.stderr.x, "{g:?}");
    }

    #[test]
    fn balanced_ward_never_exceeds_its_specular() {
        for (ax, ay) in [(0.05, 0.05), (0.05, 0.4), (0.5, 0.5)] {
            let m =
                mat(&format!(r#"{{"model": "ward", "diffuse": 0, "specular": 1, "alpha_x": {ax}, "alpha_y": {ay}}}"#));
            for t in [0.0, 45.0, 75.0, 89.0] {
                let a = directional_albedo(&m, wo(t, 30.0), 200_000, 4);
                assert!(a.mean.x <= 1.0 + 3.0 * a.stderr.x, "alpha {ax}/{ay} theta {t}: {a:?}");
            }
        }
    }

    #[test]
    fn cook_torrance_without_fresnel_never_exceeds_one() {
        for d in ["ggx", "beckmann"] {
            for g in ["smith_separable", "smith_correlated", "v_cavity"] {
                let m = mat(&format!(
                    r#"{{"model": "cook_torrance", "distribution": "{d}", "shadowing": "{g}", "alpha_x": 0.3, "alpha_y": 0.6}}"#
                ));
                for t in [0.0, 60.0, 85.0] {
                    let a = directional_albedo(&m, wo(t, 20.0), 200_000, 5);
                    assert!(a.mean.x <= 1.0 + 3.0 * a.stderr.x, "{d} {g} theta {t}: {a:?}");
                    assert!(a.mean.x > 0.5, "{d} {g} theta {t}: implausibly low {a:?}");
                }
            }
        }
    }

    #[test]
    fn estimates_are_reproducible_and_errors_shrink() {
        let m = mat(r#"{"model": "ward", "variant": "ward"}"#);
        let a = directional_albedo(&m, wo(50.0, 0.0), 100_000, 9);
        assert_eq!(a, directional_albedo(&m, wo(50.0, 0.0), 100_000, 9));
        let b = directional_albedo(&m, wo(50.0, 0.0), 400_000, 9);
        assert!(b.stderr.x < 0.6 * a.stderr.x, "{a:?} {b:?}");
    }
}
