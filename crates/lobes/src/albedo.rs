//! Directional albedo E(wo) = integral of f(wi, wo) cos_i over the hemisphere, by importance
//! sampling: the mean of the sampler's weights f cos_i / pdf, lost samples counting as 0, with the
//! standard error of that mean per channel.

use crate::bsdf::Bsdf;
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

/// Samples per independent stream: streams are seeded from (seed, stream index), so the estimate
/// is the same whatever the thread count.
const STREAM: usize = 1 << 14;

/// E(wo) from `samples` importance samples of `bsdf`, reproducible for `seed`.
pub fn directional_albedo<B: Bsdf + Sync>(bsdf: &B, wo: Vec3, samples: usize, seed: u64) -> Albedo {
    let streams = samples.div_ceil(STREAM).max(1);
    let (sum, sum2) = (0..streams)
        .into_par_iter()
        .map(|s| {
            let mut rng = Rng::new(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(s as u64));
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

#[cfg(test)]
mod tests {
    use super::*;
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
