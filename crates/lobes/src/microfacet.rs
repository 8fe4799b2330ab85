//! Shared half-vector sampling for the microfacet-style models (Ward, Cook-Torrance,
//! Ashikhmin-Shirley's half-vector lobe lives in its own file), and the pieces every such sampler
//! repeats: the reflection about a sampled half vector, the specular/diffuse mixture and the final
//! `Sample` assembly.
//!
//! Citations:
//! - B. Walter, 2005, "Notes on the Ward BRDF", Cornell PCG technical report PCG-05-06, eqs. 6-9:
//!   half vectors distributed as D(h) cos(theta_h) for the anisotropic Gaussian (Ward / Beckmann)
//!   distribution; the reflection Jacobian d(omega_h)/d(omega_i) = 1 / (4 wo.h).
//! - E. Heitz, 2018, "Sampling the GGX distribution of visible normals", JCGT 7(4): GGX visible
//!   normals by stretching wo, sampling the projected hemisphere and unstretching.
//!
//! Everything here uses `std`'s `f32` functions (`ln`, `sin_cos`, `sqrt`): sampling is not part
//! of the vectorised batch evaluator, and the approximations of [`crate::math`] would lose accuracy
//! in the tails that the samplers reach.

use crate::bsdf::cosine_pdf;
use glam::Vec3;
use std::f32::consts::PI;

/// Smallest probability either component of a two-component mixture gets when both are present:
/// it keeps the mixture pdf positive wherever either term of f is, and it is larger than the
/// 2^-24 step of the uniform numbers, so the component is drawn with about that probability.
pub const MIN_LOBE_PROBABILITY: f32 = 1e-6;

/// The probability of drawing the specular component, from albedo estimates of the specular and
/// diffuse terms (both >= 0): `spec / (spec + diffuse)`, 1 when there is no diffuse term, 0 when
/// there is no specular one, otherwise kept within [`MIN_LOBE_PROBABILITY`] of 0 and 1. With both
/// estimates 0 (f = 0 everywhere) it is 1: any proper density will do.
#[inline(always)]
pub fn specular_probability(spec: f32, diffuse: f32) -> f32 {
    if diffuse.is_nan() || diffuse <= 0.0 {
        1.0
    } else if spec.is_nan() || spec <= 0.0 {
        0.0
    } else {
        (spec / (spec + diffuse)).clamp(MIN_LOBE_PROBABILITY, 1.0 - MIN_LOBE_PROBABILITY)
    }
}

/// The mixture density `p_spec spec + (1 - p_spec) cos_i / pi`, where `spec` is the specular
/// strategy's density at `wi` (ignored, even if NaN, when `p_spec` is 0). The caller has checked
/// that both directions are above the horizon. Straight-line, so loops over lanes vectorise.
#[inline(always)]
pub fn mixture_pdf(p_spec: f32, spec: f32, wi: Vec3) -> f32 {
    let s = if p_spec > 0.0 { p_spec * spec } else { 0.0 };
    let d = if p_spec < 1.0 { (1.0 - p_spec) * cosine_pdf(wi) } else { 0.0 };
    s + d
}

/// The mirror direction of `wo` about the unit half vector `h`, `2 (wo.h) h - wo`, renormalised
/// against rounding. When `wo.h <= 0` it lies below the horizon and the caller's check drops it.
#[inline(always)]
pub fn reflect(wo: Vec3, h: Vec3) -> Vec3 {
    let wi = 2.0 * wo.dot(h) * h - wo;
    let l2 = wi.length_squared();
    if l2 > 0.0 { wi / l2.sqrt() } else { wi }
}

/// A unit half vector distributed as `D(h) cos(theta_h)` for the anisotropic Gaussian
/// (Ward = Beckmann) distribution `D = exp(-tan^2(th) (cos^2(ph)/ax^2 + sin^2(ph)/ay^2)) /
/// (pi ax ay cos^4(th))` (Walter 2005).
///
/// Walter's form, `ph = atan((ay/ax) tan(2 pi u2))` (moved to the quadrant of `2 pi u2`) and
/// `tan^2(th) = -ln(u1) / (cos^2(ph)/ax^2 + sin^2(ph)/ay^2)`, is computed here through the slopes
/// it describes: `(tan(th) cos(ph), tan(th) sin(ph)) = sqrt(-ln u1) (ax cos(2 pi u2), ay sin(2 pi u2))`.
/// That is the same h (atan2 takes care of the quadrants) without tan's poles. `u1` enters as
/// `1 - u1`, which has the same distribution and keeps the logarithm finite for u1 in [0, 1).
#[inline(always)]
pub fn sample_beckmann_h(ax: f32, ay: f32, u1: f32, u2: f32) -> Vec3 {
    let r = (-crate::math::log2(1.0 - u1) * std::f32::consts::LN_2).max(0.0).sqrt();
    let (s, c) = crate::math::sin_cos_turns(u2);
    Vec3::new(ax * r * c, ay * r * s, 1.0).normalize()
}

/// The solid-angle density of `wi` when h is drawn by [`sample_beckmann_h`] and `wi` is the mirror
/// of `wo` about it: `D(h) h.z / (4 wo.h) = e / (4 pi ax ay h.z^3 wo.h)`, where `e` is the
/// distribution's Gaussian factor `exp(-tan^2(th) (...))` as the model's eval computes it (so that
/// the density is positive exactly where f's specular term is), `hz` = h.z and `wo_h` = wo.h for
/// the unit h. Callers have both directions above the horizon, so `hz` and `wo_h` are at least
/// about `MIN_COS`, and the denominator stays positive.
#[inline(always)]
pub fn beckmann_reflection_pdf(e: f32, ax: f32, ay: f32, hz: f32, wo_h: f32) -> f32 {
    if e.is_nan() || e <= 0.0 {
        return 0.0;
    }
    let den = 4.0 * PI * ax * ay * (hz * hz * hz) * wo_h;
    // e > 0 forces h near enough to the normal that this stays finite; the clamp is a backstop.
    (e / den).min(f32::MAX)
}

/// A unit microfacet normal drawn from the GGX distribution of normals visible from `wo`,
/// `D_wo(h) = G1(wo) max(0, wo.h) D(h) / wo.z` (Heitz 2018): stretch `wo` by (ax, ay), sample the
/// projected hemisphere of the stretched configuration (a disc whose half is shrunk to the visible
/// part), lift to the hemisphere and unstretch the normal.
#[inline(always)]
pub fn sample_ggx_vndf(wo: Vec3, ax: f32, ay: f32, u1: f32, u2: f32) -> Vec3 {
    // Section 1: the view direction in the stretched (alpha = 1) configuration.
    let vh = Vec3::new(ax * wo.x, ay * wo.y, wo.z).normalize();
    // Section 4.1: an orthonormal basis around it (T1 in the tangent plane).
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 { Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt() } else { Vec3::X };
    let t2 = vh.cross(t1);
    // Section 4.2: a uniform point on the disc, its lower half squeezed to the visible part.
    let r = u1.sqrt();
    let (sp, cp) = crate::math::sin_cos_turns(u2);
    let p1 = r * cp;
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * (r * sp);
    // Section 4.3: lift onto the hemisphere around vh.
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    // Section 4.4: back to the ellipsoid configuration.
    Vec3::new(ax * nh.x, ay * nh.y, nh.z.max(0.0)).normalize()
}

#[cfg(test)]
pub(crate) mod testutil {
    //! A binned goodness-of-fit check of a sampler against its own pdf, for the models' unit tests.
    //! Bins are equal in solid angle: `n_z` bands in cos(theta) times `n_phi` sectors.
    use crate::bsdf::Bsdf;
    use crate::rng::Rng;
    use glam::Vec3;
    use std::f64::consts::PI;

    pub struct Fit {
        /// The pdf's integral over the hemisphere (midpoint rule on each bin).
        pub integral: f64,
        /// Fraction of the draws that were lost.
        pub lost: f64,
        /// Pearson's statistic over the pooled bins and the lost category, and its dof.
        pub chi2: f64,
        pub dof: usize,
    }

    impl Fit {
        /// Wilson-Hilferty normal score of the statistic: about N(0, 1) under the null hypothesis.
        pub fn z(&self) -> f64 {
            let k = self.dof as f64;
            ((self.chi2 / k).powf(1.0 / 3.0) - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt()
        }
    }

    fn dir(z: f64, phi: f64) -> Vec3 {
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
    }

    /// Draws `n` samples for `wo`, checks each one (finite, `pdf` equal to `b.pdf`, weight equal to
    /// f cos / pdf) and compares the histogram with the pdf integrated over the bins.
    pub fn fit<B: Bsdf>(b: &B, wo: Vec3, n: usize, seed: u64) -> Fit {
        let (nz, nphi, sub) = (32usize, 64usize, 6usize);
        let mut rng = Rng::new(seed);
        let mut counts = vec![0f64; nz * nphi];
        let mut lost = 0usize;
        for _ in 0..n {
            let u = [rng.uniform(), rng.uniform(), rng.uniform()];
            let Some(s) = b.sample(wo, u) else {
                lost += 1;
                continue;
            };
            assert!(s.pdf.is_finite() && s.pdf > 0.0, "pdf {} for wo {wo} u {u:?}", s.pdf);
            assert!(s.weight.is_finite() && s.weight.min_element() >= 0.0, "weight {} for wo {wo} u {u:?}", s.weight);
            assert!((s.wi.length() - 1.0).abs() < 1e-5 && s.wi.z > crate::bsdf::MIN_COS);
            assert_eq!(s.pdf, b.pdf(wo, s.wi), "sample pdf differs from pdf() at wo {wo} wi {}", s.wi);
            let want = b.eval(s.wi, wo) * s.wi.z / s.pdf;
            assert!((s.weight - want).abs().max_element() <= 1e-6 * want.max_element(), "weight");
            let iz = ((s.wi.z as f64 * nz as f64) as usize).min(nz - 1);
            let phi = (s.wi.y as f64).atan2(s.wi.x as f64).rem_euclid(2.0 * PI);
            let ip = ((phi / (2.0 * PI) * nphi as f64) as usize).min(nphi - 1);
            counts[iz * nphi + ip] += 1.0;
        }
        // Expected probabilities: midpoint rule on sub x sub cells of each (z, phi) bin; dw = dz dphi.
        let (dz, dp) = (1.0 / nz as f64, 2.0 * PI / nphi as f64);
        let cell = dz * dp / (sub * sub) as f64;
        let mut expected = vec![0f64; nz * nphi];
        for iz in 0..nz {
            for ip in 0..nphi {
                let mut acc = 0.0;
                for a in 0..sub {
                    for c in 0..sub {
                        let z = (iz as f64 + (a as f64 + 0.5) / sub as f64) * dz;
                        let phi = (ip as f64 + (c as f64 + 0.5) / sub as f64) * dp;
                        let p = b.pdf(wo, dir(z, phi)) as f64;
                        assert!(p.is_finite() && p >= 0.0);
                        acc += p;
                    }
                }
                expected[iz * nphi + ip] = acc * cell;
            }
        }
        let integral: f64 = expected.iter().sum();
        let nf = n as f64;
        // Pearson's statistic; bins expecting fewer than 5 draws are pooled, the lost draws are a
        // category of their own.
        let mut cats: Vec<(f64, f64)> = expected.iter().zip(&counts).map(|(&e, &o)| (e * nf, o)).collect();
        cats.push(((1.0 - integral).max(0.0) * nf, lost as f64));
        let (mut pool_e, mut pool_o, mut chi2, mut k) = (0.0, 0.0, 0.0, 0usize);
        for (e, o) in cats {
            if e < 5.0 {
                pool_e += e;
                pool_o += o;
            } else {
                chi2 += (o - e) * (o - e) / e;
                k += 1;
            }
        }
        if pool_e >= 5.0 {
            chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
            k += 1;
        } else {
            assert!(pool_o <= 5.0 + 5.0 * pool_e, "{pool_o} draws where the pdf expects {pool_e}");
        }
        Fit { integral, lost: lost as f64 / nf, chi2, dof: k.max(2) - 1 }
    }

    /// Runs [`fit`] and asserts: the pdf integrates to 1 minus the lost fraction (within `tol`) and
    /// the histogram agrees with it (normal score below 5).
    pub fn assert_fits<B: Bsdf + std::fmt::Debug>(b: &B, wo: Vec3, n: usize, seed: u64, tol: f64) {
        let f = fit(b, wo, n, seed);
        let sigma = (f.lost * (1.0 - f.lost) / n as f64).sqrt();
        assert!(
            (f.integral - (1.0 - f.lost)).abs() < tol + 4.0 * sigma,
            "{b:?} wo {wo}: pdf integrates to {} but {} of the draws were lost",
            f.integral,
            f.lost
        );
        assert!(f.z() < 5.0, "{b:?} wo {wo}: chi2 {} with {} dof (z = {:.2})", f.chi2, f.dof, f.z());
    }

    /// Random direction pairs above the horizon (grazing ones included) for the positivity and
    /// finiteness checks.
    pub fn pairs(seed: u64, n: usize) -> Vec<(Vec3, Vec3)> {
        let mut rng = Rng::new(seed);
        let mut v = Vec::with_capacity(n);
        let grazing = [1e-7f32, 1e-5, 1e-3, 0.05];
        for k in 0..n {
            let mut a = rng.hemisphere();
            let mut b = rng.hemisphere();
            if k % 7 == 0 {
                a = Vec3::new(a.x, a.y, grazing[k / 7 % 4]).normalize();
            }
            if k % 11 == 0 {
                b = Vec3::new(b.x, b.y, grazing[k / 11 % 4]).normalize();
            }
            v.push((a, b));
        }
        // Nearly opposite grazing pairs, where wi + wo almost cancels.
        for k in 0..400 {
            let a = rng.hemisphere();
            let t = Vec3::new(a.x, a.y, 0.0).normalize_or(Vec3::X);
            let (z1, z2) = (grazing[k % 4] * rng.uniform(), grazing[(k / 4) % 4] * rng.uniform());
            let d = 1e-4 * (rng.uniform() - 0.5);
            let wi = Vec3::new(t.x + d * t.y, t.y - d * t.x, z1).normalize();
            v.push((wi, Vec3::new(-t.x, -t.y, z2).normalize()));
        }
        v
    }

    /// Asserts the contract on random pairs and random draws: pdf finite, >= 0, 0 below the
    /// horizon, > 0 wherever f > 0; sample weights finite.
    pub fn assert_robust<B: Bsdf + std::fmt::Debug>(b: &B, seed: u64) {
        let mut rng = Rng::new(seed ^ 0x5eed);
        for (wi, wo) in pairs(seed, 4000) {
            let p = b.pdf(wo, wi);
            let f = b.eval(wi, wo);
            assert!(p.is_finite() && p >= 0.0, "{b:?}: pdf {p} at wi {wi} wo {wo}");
            if f.max_element() > 0.0 {
                assert!(p > 0.0, "{b:?}: f = {f} but pdf = 0 at wi {wi} wo {wo}");
            }
            let below = Vec3::new(wi.x, wi.y, -wi.z);
            assert_eq!(b.pdf(wo, below), 0.0);
            assert_eq!(b.pdf(below, wi), 0.0);
            for _ in 0..4 {
                let u = [rng.uniform(), rng.uniform(), rng.uniform()];
                if let Some(s) = b.sample(wo, u) {
                    assert!(s.weight.is_finite() && s.pdf.is_finite() && s.pdf > 0.0, "{b:?}: {s:?} wo {wo} u {u:?}");
                    assert!(s.wi.z > crate::bsdf::MIN_COS && s.wi.is_finite());
                }
            }
            assert!(b.sample(below, [0.3, 0.6, 0.2]).is_none());
        }
        // The corners of the unit cube of random numbers.
        for wo in [Vec3::Z, Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.0, (1.0f32 - 1e-12).sqrt(), 1e-6)] {
            for a in [0.0, 0.5, 1.0 - 1.0 / 16_777_216.0] {
                for c in [0.0, 0.25, 0.5, 0.75, 1.0 - 1.0 / 16_777_216.0] {
                    for d in [0.0, 0.999_999_9] {
                        if let Some(s) = b.sample(wo, [a, c, d]) {
                            assert!(s.weight.is_finite() && s.pdf > 0.0 && s.pdf.is_finite(), "{b:?}: {s:?}");
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Walter's explicit angles give the same half vector as the slope form.
    #[test]
    fn beckmann_sampler_matches_walters_angles() {
        let mut rng = Rng::new(7);
        for &(ax, ay) in &[(0.1f32, 0.3f32), (0.5, 0.05), (1.0, 1.0), (2.0, 1e-2)] {
            for _ in 0..2000 {
                let (u1, u2) = (rng.uniform(), rng.uniform());
                let h = sample_beckmann_h(ax, ay, u1, u2);
                // Walter 2005 with u1 -> 1 - u1; the quadrant follows 2 pi u2.
                let (a, b) = (f64::from(ax), f64::from(ay));
                let t = 2.0 * std::f64::consts::PI * f64::from(u2);
                let mut phi = (b / a * t.tan()).atan();
                if t.cos() < 0.0 {
                    phi += std::f64::consts::PI;
                }
                let q = phi.cos().powi(2) / (a * a) + phi.sin().powi(2) / (b * b);
                let theta = (-(1.0 - f64::from(u1)).ln() / q).sqrt().atan();
                let want = [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()];
                for k in 0..3 {
                    assert!((f64::from(h[k]) - want[k]).abs() < 2e-5, "u {u1} {u2}: {h} vs {want:?}");
                }
            }
        }
    }

    #[test]
    fn specular_probability_handles_zeros() {
        assert_eq!(specular_probability(0.0, 0.0), 1.0);
        assert_eq!(specular_probability(0.3, 0.0), 1.0);
        assert_eq!(specular_probability(0.0, 0.3), 0.0);
        assert!((specular_probability(0.3, 0.1) - 0.75).abs() < 1e-6);
        assert!(specular_probability(1e-20, 1.0) > 0.0);
        assert!(specular_probability(1.0, 1e-20) < 1.0);
    }

    #[test]
    fn vndf_normals_face_the_viewer() {
        let mut rng = Rng::new(3);
        for _ in 0..2000 {
            let wo = rng.hemisphere();
            if wo.z < 1e-4 {
                continue;
            }
            let h = sample_ggx_vndf(wo, 0.4, 0.1, rng.uniform(), rng.uniform());
            assert!(h.is_finite() && (h.length() - 1.0).abs() < 1e-5 && h.z >= 0.0);
            assert!(wo.dot(h) >= -1e-5, "wo {wo} h {h}");
        }
    }
}
