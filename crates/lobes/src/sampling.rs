//! Shared sampling routines (lobes around an axis, mixtures).
//!
//! Everything here works in the local shading frame of [`crate::bsdf`] and in solid-angle measure.
//! The models build their samplers from these pieces:
//! - [`lobe_sample`] / [`lobe_pdf`]: a cos^n lobe around an arbitrary unit axis (Lafortune &
//!   Willems 1994), density `(n + 1) / (2 pi) cos(alpha)^n` on the hemisphere around the axis.
//! - [`uniform_hemisphere`] / [`uniform_pdf`]: the upper hemisphere, density `1 / (2 pi)`.
//! - [`ConeBand`]: directions around a fibre's mirror cone (Banks, Kajiya-Kay, Goldman's fur),
//!   with an exact closed-form density.
//! - [`pick`]: choosing one strategy of a mixture with `u[2]`, and [`finish`]: turning a drawn
//!   direction and its (mixture) pdf into a [`Sample`].
//!
//! - [`draw`]: many seeded samples for one outgoing direction, in parallel.
//!
//! Sampling does not need to vectorise, so this module uses the `std` `f32` functions.

use crate::bsdf::{Bsdf, MIN_COS, Sample};
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, PI, TAU};

/// Rec. 709 luminance weights, used to turn RGB reflectances into strategy probabilities.
pub const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// The luminance of an RGB triple (all weights are positive, so it is 0 only for black).
#[inline]
pub fn lum(c: Vec3) -> f32 {
    c.dot(LUMINANCE)
}

/// Two unit vectors completing the unit `axis` to an orthonormal basis (Duff et al. 2017,
/// "Building an orthonormal basis, revisited", JCGT 6(1); continuous except at axis.z = 0 where
/// the sign flips, which does not matter for rotation-invariant lobes).
#[inline]
pub fn basis(axis: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0_f32.copysign(axis.z);
    let a = -1.0 / (sign + axis.z);
    let b = axis.x * axis.y * a;
    let t = Vec3::new(1.0 + sign * axis.x * axis.x * a, sign * b, -sign * axis.x);
    let s = Vec3::new(b, sign + axis.y * axis.y * a, -axis.y);
    (t, s)
}

/// A direction from the cos^n lobe around the unit `axis`: `cos(alpha) = (1 - u1)^(1/(n+1))`,
/// azimuth `2 pi u2`. `1 - cos(alpha)` is computed as `-expm1(ln(1 - u1) / (n + 1))`, so narrow
/// lobes (n up to 1e6) keep their shape in `f32`. Density [`lobe_pdf`]; the result may lie below
/// the surface's horizon (the caller decides whether that is a loss).
#[inline]
pub fn lobe_sample(axis: Vec3, n: f32, u1: f32, u2: f32) -> Vec3 {
    // 1 - u1 lies in (0, 1], so the logarithm is finite.
    let one_minus_cos = -((1.0 - u1).ln() / (n + 1.0)).exp_m1();
    let cos = 1.0 - one_minus_cos;
    let sin = (one_minus_cos * (2.0 - one_minus_cos)).max(0.0).sqrt();
    let (s_phi, c_phi) = (TAU * u2).sin_cos();
    let (b1, b2) = basis(axis);
    (b1 * (sin * c_phi) + b2 * (sin * s_phi) + axis * cos).normalize()
}

/// The density of [`lobe_sample`] at `w`: `(n + 1) / (2 pi) cos(alpha)^n` where
/// `cos(alpha) = axis.w` is positive, else 0. `cos(alpha)^n` comes from `1 - cos(alpha)` taken from the chord `|w - axis|`, which
/// stays accurate where the lobe is narrow. Defined for n >= 0 (n = 0 is the uniform hemisphere
/// around the axis).
#[inline]
pub fn lobe_pdf(axis: Vec3, n: f32, w: Vec3) -> f32 {
    let c = axis.dot(w);
    if c <= 0.0 {
        return 0.0;
    }
    let norm = (n + 1.0) * (0.5 * FRAC_1_PI);
    if n == 0.0 {
        return norm;
    }
    let (la, lw) = (axis.length(), w.length());
    // 1 - cos = (|w - a|^2 - (|w| - |a|)^2) / (2 |w| |a|): exact for any lengths, and free of the
    // cancellation of 1 - a.w near the axis.
    let one_minus_cos = (((w - axis).length_squared() - (lw - la) * (lw - la)) / (2.0 * la * lw)).clamp(0.0, 1.0);
    let p = if one_minus_cos < 0.5 { (n * (-one_minus_cos).ln_1p()).exp() } else { (c / (la * lw)).powf(n) };
    norm * p
}

/// A uniformly distributed direction on the upper hemisphere (z = 1 - u1, azimuth 2 pi u2).
#[inline]
pub fn uniform_hemisphere(u1: f32, u2: f32) -> Vec3 {
    let z = 1.0 - u1;
    let r = (u1 * (2.0 - u1)).max(0.0).sqrt();
    let (s, c) = (TAU * u2).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// The density of [`uniform_hemisphere`]: `1 / (2 pi)` above the horizon band, else 0.
#[inline]
pub fn uniform_pdf(w: Vec3) -> f32 {
    if w.z > MIN_COS { 0.5 * FRAC_1_PI } else { 0.0 }
}

/// Chooses strategy `k` with probability `probs[k]` (which sum to 1) from `u` in [0, 1), and
/// returns it with `u` rescaled to [0, 1) within the chosen interval, for a strategy that needs
/// a third random number of its own (a nested material's sampler). Strategies of probability 0
/// are never chosen.
#[inline]
pub fn pick(u: f32, probs: &[f32]) -> (usize, f32) {
    let mut start = 0.0;
    let mut last = 0;
    for (k, &p) in probs.iter().enumerate() {
        if p <= 0.0 {
            continue;
        }
        last = k;
        if u < start + p {
            return (k, ((u - start) / p).clamp(0.0, 1.0 - f32::EPSILON / 2.0));
        }
        start += p;
    }
    // Rounding left u just past the last interval: it belongs to the last live strategy.
    (last, 1.0 - f32::EPSILON / 2.0)
}

/// The [`Sample`] for a drawn `wi`, its density `pdf` (the same value [`Bsdf::pdf`] returns) and
/// `weight = f(wi, wo) cos_i / pdf`; `None` when either direction is within [`MIN_COS`] of the
/// horizon or below it, or the pdf is not a positive finite number (a lost sample).
#[inline(always)]
pub fn finish<B: Bsdf + ?Sized>(bsdf: &B, wo: Vec3, wi: Vec3, pdf: f32) -> Option<Sample> {
    if wo.z <= MIN_COS || wi.z <= MIN_COS || !(pdf > 0.0 && pdf.is_finite()) || !wi.is_finite() {
        return None;
    }
    Some(Sample { wi, weight: bsdf.eval(wi, wo) * wi.z / pdf, pdf })
}

/// Samples per independent random stream of [`draw`]: stream k is seeded from (seed, k), so the
/// samples depend on the seed alone, not on the thread count.
const STREAM: usize = 1 << 14;

/// Most samples one call of [`draw`] may make (`lobes sample` writes 56 bytes per sample).
pub const MAX_DRAWS: usize = 1 << 28;

/// `n` importance samples of `bsdf` for `wo` in parallel, reproducible for `seed` (`lobes sample`
/// and Python's `Material.sample`); `None` is a lost draw (below the horizon).
pub fn draw<B: Bsdf + Sync + ?Sized>(bsdf: &B, wo: Vec3, n: usize, seed: u64) -> Vec<Option<Sample>> {
    use rayon::prelude::*;
    (0..n.div_ceil(STREAM))
        .into_par_iter()
        .flat_map_iter(|s| {
            let mut rng = crate::rng::Rng::stream(seed, s as u64);
            let count = STREAM.min(n - s * STREAM);
            (0..count).map(move |_| bsdf.sample(wo, [rng.uniform(), rng.uniform(), rng.uniform()])).collect::<Vec<_>>()
        })
        .collect()
}

/// Normalises non-negative weights to probabilities in place; all zero (or none finite) gives
/// `fallback` probability 1. Returns whether the weights were usable.
pub fn normalise(weights: &mut [f32], fallback: usize) -> bool {
    let total: f32 = weights.iter().copied().filter(|w| w.is_finite() && *w > 0.0).sum();
    if !(total > 0.0 && total.is_finite()) {
        weights.iter_mut().for_each(|w| *w = 0.0);
        weights[fallback] = 1.0;
        return false;
    }
    for w in weights.iter_mut() {
        *w = if w.is_finite() && *w > 0.0 { *w / total } else { 0.0 };
    }
    true
}

/// An estimate of the angular width of a cos^p fall-off in one dimension:
/// `int_{-pi/2}^{pi/2} cos(d)^p dd`, which is `pi` at p = 0 and `sqrt(2 pi / p)` for large p;
/// `sqrt(2 pi / (p + 0.6))` is within 5% of it for every p >= 0 (checked in the tests).
#[inline]
pub fn cos_power_width(p: f32) -> f32 {
    (TAU / (p + 0.6)).sqrt()
}

/// How a [`ConeBand`] spreads its directions around the fibre.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Azimuth {
    /// Uniform over the full circle around the fibre: density 1 / (2 pi) in psi.
    Uniform,
    /// `sin(psi) / 2` on the half circle psi in (0, pi) on the side of `toward` (the surface
    /// normal): for a fibre in the tangent plane this is exactly the cosine factor cos_i.
    TowardNormal,
}

/// Directions near a fibre's mirror cone.
///
/// With T the unit fibre direction, write a direction as `w = cos(theta) T + sin(theta) (cos(psi)
/// b1 + sin(psi) b2)`, theta in [0, pi] its angle to T. Banks' and Kajiya-Kay's specular term is
/// `cos(theta - theta_r)^p`, `theta_r = pi - theta_o`: it depends on theta alone and peaks on the
/// mirror cone T.w = -T.wo. The band draws `d = theta - theta_r` from a logistic density of scale
/// `s = sqrt(3 / p) / pi` (the variance of cos^p's Gaussian approximation, 1/p), truncated to
/// `|d| < pi/2 + BAND_MARGIN` (the cone cosine is positive for |d| < pi/2) and to theta in
/// [0, pi]; its tails are heavier than cos^p's, so f / pdf stays bounded. psi is drawn per [`Azimuth`]. The solid-angle density is
/// `p_theta(d) p_psi(psi) / sin(theta)` (dw = sin(theta) dtheta dpsi).
#[derive(Debug, Clone, Copy)]
pub struct ConeBand {
    t: Vec3,
    b1: Vec3,
    b2: Vec3,
    theta_r: f32,
    /// cos(theta_r) and sin(theta_r), up to a common positive factor.
    cos_r: f32,
    sin_r: f32,
    s: f32,
    lo: f32,
    hi: f32,
    cdf_lo: f32,
    mass: f32,
    azimuth: Azimuth,
}

/// How far (radians) a [`ConeBand`] reaches past |d| = pi/2, where the cone cosine turns negative.
pub const BAND_MARGIN: f32 = 1e-3;

/// The logistic CDF 1 / (1 + e^(-x/s)), without overflow for either sign.
#[inline]
fn logistic_cdf(x: f32, s: f32) -> f32 {
    let z = x / s;
    if z >= 0.0 { 1.0 / (1.0 + (-z).exp()) } else { z.exp() / (1.0 + z.exp()) }
}

impl ConeBand {
    /// The band for fibre direction `t` (unit), view `wo` (unit) and cone exponent `p` > 0. With
    /// [`Azimuth::TowardNormal`], psi is measured so that b2 is the component of `toward`
    /// perpendicular to `t`; otherwise the basis around `t` is arbitrary.
    pub fn new(t: Vec3, wo: Vec3, p: f32, azimuth: Azimuth, toward: Vec3) -> ConeBand {
        let (b1, b2) = match azimuth {
            Azimuth::TowardNormal => {
                let b2 = (toward - toward.dot(t) * t).normalize_or_zero();
                if b2 == Vec3::ZERO { basis(t) } else { (b2.cross(t), b2) }
            }
            Azimuth::Uniform => basis(t),
        };
        let to = t.dot(wo);
        let so = (wo - to * t).length();
        let theta_o = so.atan2(to);
        let theta_r = PI - theta_o;
        // Scale from the Gaussian approximation cos^p d ~ exp(-p d^2 / 2) (variance 1/p) and the
        // logistic's variance s^2 pi^2 / 3; capped at 1 so that broad lobes keep an accurate CDF.
        let s = ((3.0 / p.max(1e-12)).sqrt() * FRAC_1_PI).min(1.0);
        // |d| < pi/2 (plus a margin, so that a cone cosine that rounds to a small positive value
        // while d rounds past pi/2 still has a density), within theta in [0, pi].
        let lo = (-FRAC_PI_2 - BAND_MARGIN).max(-theta_r);
        let hi = (FRAC_PI_2 + BAND_MARGIN).min(PI - theta_r);
        let cdf_lo = logistic_cdf(lo, s);
        let mass = logistic_cdf(hi, s) - cdf_lo;
        ConeBand { t, b1, b2, theta_r, cos_r: -to, sin_r: so, s, lo, hi, cdf_lo, mass, azimuth }
    }

    /// A direction from the band (may lie below the surface's horizon).
    pub fn sample(&self, u1: f32, u2: f32) -> Vec3 {
        let c = (self.cdf_lo + u1 * self.mass).clamp(0.0, 1.0);
        let d = if c <= 0.0 {
            self.lo
        } else if c >= 1.0 {
            self.hi
        } else {
            (self.s * (c / (1.0 - c)).ln()).clamp(self.lo, self.hi)
        };
        let theta = self.theta_r + d;
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = match self.azimuth {
            Azimuth::Uniform => (TAU * u2).sin_cos(),
            // cos(psi) = 1 - 2 u2 has density sin(psi) / 2 on (0, pi).
            Azimuth::TowardNormal => (2.0 * (u2 * (1.0 - u2)).max(0.0).sqrt(), 1.0 - 2.0 * u2),
        };
        (self.t * ct + (self.b1 * cp + self.b2 * sp) * st.max(0.0)).normalize()
    }

    /// The solid-angle density of [`ConeBand::sample`] at `w` (unit).
    pub fn pdf(&self, w: Vec3) -> f32 {
        if self.mass <= 0.0 || self.mass.is_nan() {
            return 0.0;
        }
        let (x, y, z) = (w.dot(self.t), w.dot(self.b1), w.dot(self.b2));
        let st = (y * y + z * z).sqrt();
        // d = theta - theta_r by one atan2 of its sine and cosine, which keeps d's relative
        // accuracy near the cone (d ~ 0, where the density peaks and varies fastest); the
        // difference of two atan2s would carry their absolute rounding there.
        let d = (st * self.cos_r - x * self.sin_r).atan2(x * self.cos_r + st * self.sin_r);
        if d < self.lo || d > self.hi {
            return 0.0;
        }
        let e = (-d.abs() / self.s).exp();
        let p_theta = e / (self.s * (1.0 + e) * (1.0 + e)) / self.mass;
        // Along the fibre itself (a single direction) the density is unbounded; keep it finite.
        let st = st.max(1e-20);
        let p_psi = match self.azimuth {
            Azimuth::Uniform => 0.5 * FRAC_1_PI,
            Azimuth::TowardNormal => {
                if z <= 0.0 {
                    return 0.0;
                }
                0.5 * (z / st).min(1.0)
            }
        };
        p_theta * p_psi / st
    }
}

/// Probabilities and densities of the fibre models' sampler (Banks and Kajiya-Kay share the same
/// f: `kd sin(T, wi) + ks max(0, cone)^p` with T = x): cosine-hemisphere for the diffuse term and a
/// [`ConeBand`] with [`Azimuth::TowardNormal`] for the specular one.
#[derive(Debug, Clone, Copy)]
pub struct FibreMix {
    /// Probability of the cosine strategy.
    pub p_cos: f32,
    /// Probability of the band strategy.
    pub p_band: f32,
    pub band: ConeBand,
}

impl FibreMix {
    /// The mixture for view `wo` (above the horizon): weights are the terms' albedo estimates,
    /// `lum(kd) 8/3` (exact: the integral of sin(T, wi) cos_i over the hemisphere) and
    /// `lum(ks) 2 (1 - wo.x^2) cos_power_width(p)` (the band's psi integral of sin(psi), 2, times
    /// sin^2(theta_r) = 1 - (T.wo)^2 from the solid angle and cos_i, times the width in theta).
    /// With p = 0 the specular term is the constant ks, whose albedo pi ks joins the cosine share.
    pub fn new(kd: Vec3, ks: Vec3, p: f32, wo: Vec3) -> FibreMix {
        let t = Vec3::X;
        let band = ConeBand::new(t, wo, p, Azimuth::TowardNormal, Vec3::Z);
        let mut w = [lum(kd) * (8.0 / 3.0), 0.0];
        if p == 0.0 {
            w[0] += lum(ks) * PI;
        } else {
            w[1] = lum(ks) * 2.0 * (1.0 - wo.x * wo.x).max(0.0) * cos_power_width(p);
        }
        normalise(&mut w, 0);
        FibreMix { p_cos: w[0], p_band: w[1], band }
    }

    /// `Bsdf::sample` of a fibre model with these terms (`bsdf` evaluates f for the weight).
    pub fn sample_bsdf<B: Bsdf + ?Sized>(
        bsdf: &B,
        kd: Vec3,
        ks: Vec3,
        p: f32,
        wo: Vec3,
        u: [f32; 3],
    ) -> Option<Sample> {
        if wo.z <= MIN_COS {
            return None;
        }
        let wi = FibreMix::new(kd, ks, p, wo).sample(u);
        finish(bsdf, wo, wi, FibreMix::pdf_bsdf(kd, ks, p, wo, wi))
    }

    /// `Bsdf::pdf` of a fibre model with these terms: the mixture's density above both horizons,
    /// else 0.
    pub fn pdf_bsdf(kd: Vec3, ks: Vec3, p: f32, wo: Vec3, wi: Vec3) -> f32 {
        if !crate::bsdf::above(wi, wo) {
            return 0.0;
        }
        FibreMix::new(kd, ks, p, wo).pdf(wi)
    }

    /// A direction for `u` (u[2] picks the strategy).
    pub fn sample(&self, u: [f32; 3]) -> Vec3 {
        match pick(u[2], &[self.p_cos, self.p_band]).0 {
            0 => crate::bsdf::cosine_hemisphere(u[0], u[1]),
            _ => self.band.sample(u[0], u[1]),
        }
    }

    /// The mixture density at `wi` (0 within MIN_COS of the horizon).
    pub fn pdf(&self, wi: Vec3) -> f32 {
        if wi.z <= MIN_COS {
            return 0.0;
        }
        let mut p = 0.0;
        if self.p_cos > 0.0 {
            p += self.p_cos * crate::bsdf::cosine_pdf(wi);
        }
        if self.p_band > 0.0 {
            p += self.p_band * self.band.pdf(wi);
        }
        p
    }
}

#[cfg(test)]
pub(crate) mod tests {
    //! Self-checks of the samplers in this module and of the models that use them: the pdf
    //! integrates to 1 minus the lost share, `sample`'s pdf and weight agree with `pdf` and
    //! `eval`, and a histogram of samples matches the pdf (a chi-square statistic per view).

    use super::*;
    use crate::bsdf::Bsdf;
    use crate::material::Material;
    use crate::rng::Rng;
    use serde_json::json;

    /// Directions on a (cos theta, phi) grid of equal-area cells, `nz` x `nphi`, each cell
    /// integrated by a `sub` x `sub` midpoint rule: the pdf's integral over each cell.
    fn cell_integrals(pdf: &dyn Fn(Vec3) -> f32, nz: usize, nphi: usize, sub: usize) -> Vec<f64> {
        let cell_area = TAU as f64 / (nz * nphi) as f64;
        let mut out = vec![0.0; nz * nphi];
        for iz in 0..nz {
            for ip in 0..nphi {
                let mut acc = 0.0f64;
                for a in 0..sub {
                    for b in 0..sub {
                        let z = ((iz * sub + a) as f64 + 0.5) / (nz * sub) as f64;
                        let phi = ((ip * sub + b) as f64 + 0.5) / (nphi * sub) as f64 * std::f64::consts::TAU;
                        let r = (1.0 - z * z).max(0.0).sqrt();
                        let w = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                        acc += pdf(w) as f64;
                    }
                }
                out[iz * nphi + ip] = acc / (sub * sub) as f64 * cell_area;
            }
        }
        out
    }

    fn cell_of(w: Vec3, nz: usize, nphi: usize) -> usize {
        let iz = ((w.z as f64 * nz as f64) as usize).min(nz - 1);
        let phi = (w.y as f64).atan2(w.x as f64).rem_euclid(std::f64::consts::TAU);
        let ip = ((phi / std::f64::consts::TAU * nphi as f64) as usize).min(nphi - 1);
        iz * nphi + ip
    }

    /// Checks one material at one view; returns a description of the first problem.
    pub(crate) fn check(name: &str, m: &dyn Bsdf, wo: Vec3, samples: usize, seed: u64) -> Result<(), String> {
        let (nz, nphi, sub) = (24, 48, 12);
        let expect = cell_integrals(&|w| m.pdf(wo, w), nz, nphi, sub);
        let integral: f64 = expect.iter().sum();
        let mut rng = Rng::new(seed);
        let mut counts = vec![0u64; nz * nphi];
        let mut kept = 0usize;
        for _ in 0..samples {
            let u = [rng.uniform(), rng.uniform(), rng.uniform()];
            let Some(s) = m.sample(wo, u) else { continue };
            kept += 1;
            let p = m.pdf(wo, s.wi);
            if s.pdf <= 0.0 || !s.pdf.is_finite() || (p - s.pdf).abs() > 1e-4 * p.max(s.pdf) {
                return Err(format!("{name} wo {wo}: sample pdf {} but pdf() {p} at {}", s.pdf, s.wi));
            }
            let want = m.eval(s.wi, wo) * s.wi.z / s.pdf;
            if !s.weight.is_finite() || (s.weight - want).abs().max_element() > 1e-4 * want.abs().max_element() + 1e-30
            {
                return Err(format!("{name} wo {wo}: weight {} but f cos / pdf = {want}", s.weight));
            }
            if s.wi.z <= MIN_COS || (s.wi.length() - 1.0).abs() > 1e-5 {
                return Err(format!("{name} wo {wo}: bad direction {}", s.wi));
            }
            counts[cell_of(s.wi, nz, nphi)] += 1;
        }
        let kept_share = kept as f64 / samples as f64;
        // The pdf's integral must equal the share of samples kept (binomial noise plus quadrature).
        let sd = (kept_share * (1.0 - kept_share) / samples as f64).sqrt();
        if (integral - kept_share).abs() > 5.0 * sd + 3e-3 {
            return Err(format!("{name} wo {wo}: pdf integrates to {integral:.5}, {kept_share:.5} of samples kept"));
        }
        // Chi-square over cells, pooling those expecting fewer than 5 samples.
        let (mut chi2, mut dof, mut pool_e, mut pool_o) = (0.0f64, 0usize, 0.0f64, 0.0f64);
        for (e, &o) in expect.iter().zip(&counts) {
            let e = e * samples as f64;
            if e < 5.0 {
                pool_e += e;
                pool_o += o as f64;
            } else {
                chi2 += (o as f64 - e).powi(2) / e;
                dof += 1;
            }
        }
        if pool_e >= 5.0 {
            chi2 += (pool_o - pool_e).powi(2) / pool_e;
            dof += 1;
        } else if pool_o > 20.0 + 5.0 * pool_e {
            return Err(format!("{name} wo {wo}: {pool_o} samples where the pdf expects {pool_e:.1}"));
        }
        if std::env::var_os("LOBES_SAMPLING_VERBOSE").is_some() {
            let k = dof.max(2) as f64 - 1.0;
            eprintln!(
                "{name} wo {wo}: integral {integral:.5} kept {kept_share:.5} chi2 z {:.2} ({dof} cells)",
                (chi2 - k) / (2.0 * k).sqrt()
            );
        }
        if dof > 1 {
            // Normal approximation to chi-square with dof - 1 degrees of freedom; generous bound
            // because the midpoint rule is only approximately the cell integral.
            let k = (dof - 1) as f64;
            let z = (chi2 - k) / (2.0 * k).sqrt();
            if z > 6.0 {
                return Err(format!("{name} wo {wo}: chi-square {chi2:.1} on {k} dof (z = {z:.1})"));
            }
        }
        Ok(())
    }

    pub(crate) fn views() -> Vec<Vec3> {
        let mut out = Vec::new();
        for &(theta, phi) in &[(0.0f32, 0.0f32), (30.0, 20.0), (60.0, 100.0), (80.0, 200.0), (45.0, 270.0)] {
            let (t, p) = (theta.to_radians(), phi.to_radians());
            out.push(Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()).normalize());
        }
        out
    }

    pub(crate) fn mat(v: serde_json::Value) -> Material {
        Material::from_value(&v, "sampling test").unwrap()
    }

    #[test]
    fn basis_is_orthonormal() {
        let mut rng = Rng::new(3);
        for _ in 0..1000 {
            let a = Vec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5).normalize();
            let (b1, b2) = basis(a);
            assert!(b1.dot(a).abs() < 1e-5 && b2.dot(a).abs() < 1e-5 && b1.dot(b2).abs() < 1e-5);
            assert!((b1.length() - 1.0).abs() < 1e-5 && (b2.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn cos_power_width_is_within_five_percent() {
        for k in 0..400 {
            let p = k as f64 * 0.25;
            // int_{-pi/2}^{pi/2} cos^p by the midpoint rule.
            let n = 20000;
            let exact: f64 = (0..n)
                .map(|i| {
                    (-std::f64::consts::FRAC_PI_2 + (i as f64 + 0.5) / n as f64 * std::f64::consts::PI).cos().powf(p)
                })
                .sum::<f64>()
                * std::f64::consts::PI
                / n as f64;
            let approx = cos_power_width(p as f32) as f64;
            assert!((approx / exact - 1.0).abs() < 0.05, "p = {p}: {approx} vs {exact}");
        }
    }

    /// The lobe's pdf integrates to 1 over its own hemisphere, and samples match it.
    #[test]
    fn lobe_sampler_matches_its_pdf() {
        struct Lobe(Vec3, f32);
        impl Bsdf for Lobe {
            fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
                if crate::bsdf::above(wi, wo) { Vec3::ONE } else { Vec3::ZERO }
            }
            fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
                let wi = lobe_sample(self.0, self.1, u[0], u[1]);
                finish(self, wo, wi, self.pdf(wo, wi))
            }
            fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
                if crate::bsdf::above(wi, wo) { lobe_pdf(self.0, self.1, wi) } else { 0.0 }
            }
        }
        for &(ax, n) in
            &[(Vec3::Z, 0.0), (Vec3::Z, 10.0), (Vec3::new(0.6, 0.0, 0.8), 40.0), (Vec3::new(0.0, 0.99, 0.141), 5.0)]
        {
            let l = Lobe(ax.normalize(), n);
            check("lobe", &l, Vec3::Z, 400_000, 7).unwrap();
        }
        // Narrow lobes keep their shape: the sampled angles' spread matches 1 - cos ~ Exp(1/(n+1)).
        let mut rng = Rng::new(11);
        for &n in &[1e3f32, 1e5, 1e6] {
            let mut mean = 0.0f64;
            let k = 20000;
            for _ in 0..k {
                let w = lobe_sample(Vec3::Z, n, rng.uniform(), rng.uniform());
                mean += 0.5 * ((w.x * w.x + w.y * w.y) as f64);
            }
            mean /= k as f64;
            // E[1 - cos] = 1/(n+2) for the cos^n lobe; sin^2/2 ~ 1 - cos for narrow lobes.
            assert!((mean * (n as f64 + 2.0) - 1.0).abs() < 0.05, "n = {n}: mean 1-cos {mean}");
            let p_axis = lobe_pdf(Vec3::Z, n, Vec3::Z);
            assert!((p_axis / ((n + 1.0) / TAU) - 1.0).abs() < 1e-6);
            let off = Vec3::new((1.0 / n).sqrt(), 0.0, 1.0).normalize();
            let want = (n as f64 + 1.0) / std::f64::consts::TAU * (-0.5f64).exp();
            assert!((lobe_pdf(Vec3::Z, n, off) as f64 / want - 1.0).abs() < 2e-3, "n = {n}");
        }
    }

    #[test]
    fn cone_band_matches_its_pdf() {
        struct Band(f32, Azimuth, Vec3);
        impl Bsdf for Band {
            fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
                if crate::bsdf::above(wi, wo) { Vec3::ONE } else { Vec3::ZERO }
            }
            fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
                let b = ConeBand::new(self.2, wo, self.0, self.1, Vec3::Z);
                let wi = b.sample(u[0], u[1]);
                finish(self, wo, wi, self.pdf(wo, wi))
            }
            fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
                if !crate::bsdf::above(wi, wo) {
                    return 0.0;
                }
                ConeBand::new(self.2, wo, self.0, self.1, Vec3::Z).pdf(wi)
            }
        }
        let tilted = Vec3::new(0.8, 0.0, 0.6);
        for &(p, az, t) in &[
            (30.0, Azimuth::TowardNormal, Vec3::X),
            (2.0, Azimuth::TowardNormal, Vec3::X),
            (0.3, Azimuth::TowardNormal, Vec3::X),
            (30.0, Azimuth::Uniform, Vec3::X),
            (20.0, Azimuth::Uniform, tilted),
            // (With T = N and wo = N the mirror cone is -N: everything is lost but a strip of width
            // BAND_MARGIN at the horizon, too thin for this test's midpoint quadrature.)
            (1.0, Azimuth::Uniform, Vec3::new(0.3, 0.0, 0.954)),
        ] {
            for wo in views() {
                check(&format!("band p {p} {az:?} t {t}"), &Band(p, az, t), wo, 300_000, 5).unwrap();
            }
        }
    }

    #[test]
    fn pick_respects_probabilities() {
        assert_eq!(pick(0.0, &[0.0, 1.0]).0, 1);
        assert_eq!(pick(0.3, &[0.5, 0.5]), (0, 0.6));
        assert_eq!(pick(0.75, &[0.5, 0.0, 0.5]), (2, 0.5));
        assert_eq!(pick(0.999_999_9, &[0.3, 0.7, 0.0]).0, 1);
    }

    /// Every model this module's author samples (and their presets): the full self-check.
    #[test]
    fn model_samplers_match_their_pdfs() {
        let mut list: Vec<(String, Material)> = Vec::new();
        for p in crate::presets::all() {
            let m = p.material();
            if matches!(
                m,
                Material::Lambert(_)
                    | Material::Phong(_)
                    | Material::BlinnPhong(_)
                    | Material::Lafortune(_)
                    | Material::Banks(_)
                    | Material::KajiyaKay(_)
                    | Material::Fakefur(_)
            ) {
                list.push((p.name.clone(), m));
            }
        }
        let extra = [
            json!({"model": "lambert"}),
            json!({"model": "phong"}),
            json!({"model": "phong", "diffuse": 0.0, "specular": 0.9, "exponent": 0.0}),
            json!({"model": "phong", "diffuse": 0.0, "specular": 0.9, "exponent": 3.0}),
            json!({"model": "phong", "diffuse": 0.0, "specular": 0.0}),
            json!({"model": "blinn_phong"}),
            json!({"model": "blinn_phong", "diffuse": 0.0, "specular": 1.0, "exponent": 0.0}),
            json!({"model": "blinn_phong", "diffuse": 0.0, "specular": 1.0, "exponent": 8.0}),
            json!({"model": "banks"}),
            json!({"model": "banks", "kd": 0.0, "ks": 1.0, "exponent": 5.0}),
            json!({"model": "banks", "kd": 0.0, "ks": 1.0, "exponent": 0.0}),
            json!({"model": "kajiya_kay"}),
            json!({"model": "kajiya_kay", "kd": 0.0, "ks": 1.0, "exponent": 300.0}),
            json!({"model": "fakefur"}),
            json!({"model": "fakefur", "density": 0.0}),
            json!({"model": "fakefur", "kd": 0.0, "hair_elevation": 60.0}),
            json!({"model": "fakefur", "skin": {"model": "phong"}, "hair_elevation": 90.0, "exponent": 0.0}),
            json!({"model": "lafortune", "lobes": [{"cxy": -1.0, "cz": 1.0, "n": 20.0}]}),
            // Retro-reflective, off-specular, anisotropic, below-horizon and n = 0 lobes.
            json!({"model": "lafortune", "diffuse": 0.1, "lobes": [{"cxy": 0.9, "cz": 0.9, "n": 10.0}]}),
            json!({"model": "lafortune", "lobes": [{"cxy": -1.2, "cz": 0.6, "n": 30.0}]}),
            json!({"model": "lafortune", "lobes": [{"cx": -1.1, "cy": -0.5, "cz": 1.0, "n": 12.0}]}),
            json!({"model": "lafortune", "lobes": [{"cxy": 1.0, "cz": -0.3, "n": 40.0}]}),
            json!({"model": "lafortune", "lobes": [{"cxy": 0.0, "cz": -1.0, "n": 4.0}, {"cxy": -1.0, "cz": 1.0, "n": 3.0}]}),
            json!({"model": "lafortune", "lobes": [{"cxy": 0.3, "cz": 0.2, "n": 0.0}]}),
            json!({"model": "lafortune", "lobes": [{"cxy": [-1.0, 0.5, 1.0], "cz": [1.0, -0.5, 0.2], "n": [5.0, 0.0, 60.0]}]}),
        ];
        for (i, v) in extra.iter().enumerate() {
            list.push((format!("extra {i} {v}"), mat(v.clone())));
        }
        let mut failures = Vec::new();
        for (k, (name, m)) in list.iter().enumerate() {
            for wo in views() {
                if let Err(e) = check(name, m, wo, 200_000, 1 + k as u64) {
                    failures.push(e);
                }
            }
        }
        assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
    }

    /// pdf > 0 wherever f > 0, and both are 0 below either horizon.
    #[test]
    fn model_pdfs_cover_their_brdfs() {
        let mut rng = Rng::new(99);
        let mut mats: Vec<Material> = crate::presets::all().iter().map(|p| p.material()).collect();
        mats.retain(|m| {
            matches!(
                m,
                Material::Lambert(_)
                    | Material::Phong(_)
                    | Material::BlinnPhong(_)
                    | Material::Lafortune(_)
                    | Material::Banks(_)
                    | Material::KajiyaKay(_)
                    | Material::Fakefur(_)
            )
        });
        mats.push(mat(json!({"model": "phong", "diffuse": 0.0, "exponent": 0.0})));
        mats.push(mat(json!({"model": "banks", "kd": 0.0, "exponent": 0.0})));
        mats.push(mat(json!({"model": "lafortune", "lobes": [{"cxy": 1.0, "cz": -0.3, "n": 40.0}]})));
        for m in &mats {
            for _ in 0..20000 {
                let wo = rng.hemisphere();
                let wi = rng.hemisphere();
                let f = m.eval(wi, wo);
                let p = m.pdf(wo, wi);
                assert!(p.is_finite() && p >= 0.0, "{m:?}: pdf {p}");
                if f.max_element() > 0.0 {
                    assert!(p > 0.0, "{m:?}: f {f} > 0 but pdf 0 at wi {wi} wo {wo}");
                }
                assert_eq!(m.pdf(wo, Vec3::new(wi.x, wi.y, -wi.z)), 0.0);
                assert_eq!(m.pdf(Vec3::new(wo.x, wo.y, -wo.z), wi), 0.0);
                assert!(m.sample(Vec3::new(wo.x, wo.y, -wo.z), [0.3, 0.6, 0.2]).is_none());
            }
        }
    }
}
