//! Cook-Torrance microfacet reflection with anisotropic distributions.
//!
//! Citations:
//! - R. L. Cook and K. E. Torrance, 1982, "A reflectance model for computer graphics", ACM TOG 1(1),
//!   eq. (4): `f = D(h) G(wi, wo) F(wo.h) / (4 cos_i cos_o)` (with the 4 of later derivations
//!   in place of the paper's pi). V-cavity G, their eq. (5).
//! - Anisotropic Beckmann = the Ward NDF: `D = exp(-(hx^2/ax^2 + hy^2/ay^2) / hz^2) / (pi ax ay hz^4)`.
//! - Anisotropic GGX / Trowbridge-Reitz: `D = 1 / (pi ax ay (hx^2/ax^2 + hy^2/ay^2 + hz^2)^2)`
//!   (B. Walter, S. Marschner, H. Li, K. Torrance, 2007, "Microfacet models for refraction through
//!   rough surfaces", EGSR, eq. 33; anisotropic form as in E. Heitz, 2014, "Understanding the
//!   masking-shadowing function in microfacet-based BRDFs", JCGT 3(2), eq. 85).
//! - Smith G with `alpha(phi)^2 = cos^2(phi) ax^2 + sin^2(phi) ay^2` (Heitz 2014, section 5):
//!   GGX `Lambda = (-1 + sqrt(1 + alpha^2 tan^2 theta)) / 2`; Beckmann Lambda from Walter et al.
//!   2007's rational fit, eq. 27 (`a = 1/(alpha tan theta)`; `(1 - 1.259a + 0.396a^2) /
//!   (3.535a + 2.181a^2)` for a < 1.6, else 0). `smith_separable` G = G1(wi) G1(wo) with
//!   G1 = 1/(1 + Lambda); `smith_correlated` G = 1/(1 + Lambda(wi) + Lambda(wo)) (Heitz 2014, eq. 99).
//! - Fresnel: none (F = 1), Schlick 1994 `F0 + (1 - F0)(1 - wo.h)^5`, or the exact unpolarised
//!   conductor Fresnel for a complex index eta + i k.
//!
//! An optional Lambertian `diffuse` term is added as is (no energy coupling with the specular).
//!
//! Sampling (see `docs/sampling/cook_torrance.md`): GGX by visible normals (E. Heitz, 2018,
//! "Sampling the GGX distribution of visible normals", JCGT 7(4)), `pdf = G1(wo) D(h) / (4 wo.z)`
//! with Smith's G1 of GGX whatever `shadowing` is; Beckmann by D(h) cos(theta_h) (B. Walter,
//! 2005, "Notes on the Ward BRDF"), `pdf = D(h) h.z / (4 wo.h)`. A `diffuse` term adds cosine
//! sampling with `p_spec = lum(F(wo.z)) / (lum(F(wo.z)) + lum(diffuse))`.

use crate::bsdf::{Bsdf, MIN_COS, Sample, above, cosine_hemisphere};
use crate::math::{exp, pow5, safe_sqrt};
use crate::microfacet::{
    beckmann_reflection_pdf, mixture_pdf, reflect, sample_beckmann_h, sample_ggx_vndf, specular_probability,
};
use crate::models::ward::{MAX_ALPHA, MIN_ALPHA};
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::{finish, lum};
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

pub const PARAMS: &[Param] = &[
    Param::new(
        "distribution",
        "microfacet normal distribution D",
        Kind::Choice(&["beckmann", "ggx"]),
        0.0,
        0.0,
        Default::Choice("ggx"),
    ),
    Param::new("alpha_x", "roughness along the tangent T", Kind::Number, MIN_ALPHA, MAX_ALPHA, Default::Number(0.1)),
    Param::new("alpha_y", "roughness along the bitangent B", Kind::Number, MIN_ALPHA, MAX_ALPHA, Default::Number(0.3)),
    Param::new(
        "fresnel",
        "Fresnel term F",
        Kind::Choice(&["none", "schlick", "conductor"]),
        0.0,
        0.0,
        Default::Choice("none"),
    ),
    Param::new(
        "f0",
        "reflectance at normal incidence (Schlick)",
        Kind::Rgb,
        0.0,
        1.0,
        Default::Rgb([0.95, 0.64, 0.54]),
    )
    .when("fresnel", &["schlick"]),
    Param::new(
        "eta",
        "real part of the conductor's index of refraction",
        Kind::Rgb,
        0.01,
        10.0,
        Default::Rgb([1.66, 0.88, 0.52]),
    )
    .when("fresnel", &["conductor"]),
    Param::new(
        "k",
        "imaginary part (extinction) of the conductor's index",
        Kind::Rgb,
        0.0,
        20.0,
        Default::Rgb([9.22, 6.27, 4.84]),
    )
    .when("fresnel", &["conductor"]),
    Param::new(
        "shadowing",
        "shadowing-masking G",
        Kind::Choice(&["smith_separable", "smith_correlated", "v_cavity"]),
        0.0,
        0.0,
        Default::Choice("smith_separable"),
    ),
    Param::new(
        "diffuse",
        "optional Lambertian reflectance added to the specular",
        Kind::Rgb,
        0.0,
        1.0,
        Default::Absent,
    ),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "cook_torrance",
    title: "Cook-Torrance microfacet (anisotropic Beckmann / GGX)",
    citation: "R. L. Cook, K. E. Torrance, 1982, A reflectance model for computer graphics, ACM TOG 1(1), eq. 4; B. Walter et al., 2007, Microfacet models for refraction through rough surfaces, EGSR; E. Heitz, 2014, JCGT 3(2)",
    params: PARAMS,
    reciprocity: Reciprocity::Reciprocal,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    Beckmann,
    Ggx,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fresnel {
    /// F = 1.
    None,
    /// Schlick's approximation with `f0`.
    Schlick,
    /// Exact conductor Fresnel with `eta` + i `k`.
    Conductor,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shadowing {
    SmithSeparable,
    SmithCorrelated,
    VCavity,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CookTorrance {
    pub distribution: Distribution,
    pub alpha_x: f32,
    pub alpha_y: f32,
    pub fresnel: Fresnel,
    /// Schlick's normal-incidence reflectance (used when `fresnel` is `Schlick`).
    pub f0: Vec3,
    /// Conductor index, real and imaginary parts (used when `fresnel` is `Conductor`).
    pub eta: Vec3,
    pub k: Vec3,
    pub shadowing: Shadowing,
    /// The Lambertian term's reflectance; zero when the material file leaves `diffuse` out.
    pub diffuse: Vec3,
}

impl CookTorrance {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        let distribution =
            if f.choice("distribution")? == "beckmann" { Distribution::Beckmann } else { Distribution::Ggx };
        let fresnel = match f.choice("fresnel")? {
            "schlick" => Fresnel::Schlick,
            "conductor" => Fresnel::Conductor,
            _ => Fresnel::None,
        };
        let shadowing = match f.choice("shadowing")? {
            "smith_correlated" => Shadowing::SmithCorrelated,
            "v_cavity" => Shadowing::VCavity,
            _ => Shadowing::SmithSeparable,
        };
        Ok(CookTorrance {
            distribution,
            alpha_x: f.number("alpha_x")?,
            alpha_y: f.number("alpha_y")?,
            fresnel,
            f0: f.rgb("f0")?,
            eta: f.rgb("eta")?,
            k: f.rgb("k")?,
            shadowing,
            diffuse: f.rgb_opt("diffuse")?.unwrap_or(Vec3::ZERO),
        })
    }

    /// D(h) for a unit half vector h with h.z > 0.
    #[inline(always)]
    pub fn d(&self, dist: Distribution, h: Vec3) -> f32 {
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let (sx, sy) = (h.x / ax, h.y / ay);
        match dist {
            Distribution::Ggx => {
                let q = sx * sx + sy * sy + h.z * h.z;
                1.0 / (PI * ax * ay * q * q)
            }
            Distribution::Beckmann => {
                let hz2 = h.z * h.z;
                // Divided by hz^2 twice: hz^4 alone underflows f32 near grazing (0/0).
                exp(-(sx * sx + sy * sy) / hz2) / hz2 / (PI * ax * ay * hz2)
            }
        }
    }

    /// Smith's Lambda(w) for a direction with w.z > 0.
    #[inline(always)]
    pub fn lambda(&self, dist: Distribution, w: Vec3) -> f32 {
        // alpha^2 tan^2(theta) = (wx^2 ax^2 + wy^2 ay^2) / wz^2
        let (tx, ty) = (w.x * self.alpha_x, w.y * self.alpha_y);
        let a2t2 = (tx * tx + ty * ty) / (w.z * w.z);
        match dist {
            Distribution::Ggx => 0.5 * ((1.0 + a2t2).sqrt() - 1.0),
            Distribution::Beckmann => {
                let a = 1.0 / a2t2.sqrt();
                if a < 1.6 { (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a) } else { 0.0 }
            }
        }
    }

    /// G(wi, wo) for the unit half vector h.
    #[inline(always)]
    pub fn g(&self, dist: Distribution, shadowing: Shadowing, wi: Vec3, wo: Vec3, h: Vec3) -> f32 {
        match shadowing {
            Shadowing::SmithSeparable => 1.0 / ((1.0 + self.lambda(dist, wi)) * (1.0 + self.lambda(dist, wo))),
            Shadowing::SmithCorrelated => 1.0 / (1.0 + self.lambda(dist, wi) + self.lambda(dist, wo)),
            Shadowing::VCavity => {
                // wo.h = |wi + wo| / 2 for unit directions: wo.dot(h) cancels when wi ~ -wo
                // (grazing, from opposite sides), where it is off by 250 times for cosines near 1e-4.
                let k = 2.0 * h.z / (0.5 * (wi + wo).length());
                (k * wo.z).min(k * wi.z).min(1.0)
            }
        }
    }

    /// F at `c` = wo.h.
    #[inline(always)]
    pub fn f(&self, fresnel: Fresnel, c: f32) -> Vec3 {
        match fresnel {
            Fresnel::None => Vec3::ONE,
            Fresnel::Schlick => self.f0 + (Vec3::ONE - self.f0) * pow5(1.0 - c),
            Fresnel::Conductor => Vec3::new(
                fresnel_conductor(c, self.eta.x, self.k.x),
                fresnel_conductor(c, self.eta.y, self.k.y),
                fresnel_conductor(c, self.eta.z, self.k.z),
            ),
        }
    }

    /// f with the model's options passed in: the batch evaluator passes them as constants so each
    /// combination compiles to its own branch-free loop.
    #[inline(always)]
    pub fn eval_with(&self, dist: Distribution, shadowing: Shadowing, fresnel: Fresnel, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let spec = match (dist, shadowing) {
            (Distribution::Ggx, Shadowing::SmithSeparable | Shadowing::SmithCorrelated) => {
                self.ggx_smith(shadowing == Shadowing::SmithCorrelated, wi, wo)
            }
            _ => {
                // Both directions are above the horizon, so wi + wo has z > 0 and a unit half
                // vector exists.
                let h = (wi + wo).normalize();
                self.d(dist, h) * self.g(dist, shadowing, wi, wo, h) / (4.0 * wi.z * wo.z)
            }
        };
        let f = match fresnel {
            Fresnel::None => Vec3::ONE,
            // wo.h = |wi + wo| / 2 for unit directions (exact, no cancellation).
            _ => self.f(fresnel, 0.5 * (wi + wo).length()),
        };
        f * spec + self.diffuse * FRAC_1_PI
    }

    /// D G / (4 cos_i cos_o) for GGX with Smith shadowing, in a form with one division and two
    /// square roots (the batch evaluator's hot path; the same value as `d` and `g` give).
    /// With the unnormalised h = wi + wo and q = hx^2/ax^2 + hy^2/ay^2 + hz^2,
    /// D = |h|^4 / (pi ax ay q^2). With S(w) = sqrt(w.z^2 + (w.x ax)^2 + (w.y ay)^2),
    /// 1 + Lambda(w) = (w.z + S(w)) / (2 w.z), so G1 = 2 w.z / (w.z + S) and
    /// separable: D G / (4 cos_i cos_o) = D / ((cos_i + S_i)(cos_o + S_o)),
    /// correlated: G = 2 cos_i cos_o / (S_i cos_o + S_o cos_i), D G / (4 cos_i cos_o) = D / (2 (S_i cos_o + S_o cos_i)).
    #[inline(always)]
    fn ggx_smith(&self, correlated: bool, wi: Vec3, wo: Vec3) -> f32 {
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let (iax, iay) = (1.0 / ax, 1.0 / ay);
        let h = wi + wo;
        let h2 = h.length_squared();
        let (sx, sy) = (h.x * iax, h.y * iay);
        let q = sx * sx + sy * sy + h.z * h.z;
        let s = |w: Vec3| {
            let (tx, ty) = (w.x * ax, w.y * ay);
            (w.z * w.z + tx * tx + ty * ty).sqrt()
        };
        let (si, so) = (s(wi), s(wo));
        let g_denominator = if correlated { 2.0 * (si * wo.z + so * wi.z) } else { (wi.z + si) * (wo.z + so) };
        // |h|^2 / q first: q^2 alone underflows f32 at grazing mirror pairs of very smooth surfaces.
        let r = h2 / q;
        r * r / (PI * ax * ay * g_denominator)
    }
}

/// Unpolarised Fresnel reflectance of a conductor with index eta + i k at incidence cosine c
/// (exact; the standard closed form, e.g. pbrt-v3 section 8.2.1).
#[inline(always)]
pub fn fresnel_conductor(c: f32, eta: f32, k: f32) -> f32 {
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let (eta2, k2) = (eta * eta, k * k);
    let t0 = eta2 - k2 - s2;
    let a2b2 = safe_sqrt(t0 * t0 + 4.0 * eta2 * k2);
    let t1 = a2b2 + c2;
    let a = safe_sqrt(0.5 * (a2b2 + t0));
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    0.5 * (rs + rp)
}

impl CookTorrance {
    /// The chance that [`Bsdf::sample`] draws from the microfacet lobe rather than the cosine: the
    /// lobe's albedo is estimated by F at normal-ish incidence, F(wo.z) (the microfacet lobe without
    /// F reflects at most 1), the diffuse term's by lum(diffuse).
    #[inline(always)]
    pub fn specular_probability(&self, wo: Vec3) -> f32 {
        let d = lum(self.diffuse);
        if d.is_nan() || d <= 0.0 {
            return 1.0;
        }
        specular_probability(lum(self.f(self.fresnel, wo.z.min(1.0))), d)
    }

    /// The density of the microfacet strategy at `wi`; both above the horizon.
    #[inline(always)]
    fn specular_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        // The half vector exactly as `eval_with` computes it.
        let h = (wi + wo).normalize();
        match self.distribution {
            Distribution::Ggx => {
                // Visible normals: D_wo(h) = G1(wo) (wo.h) D(h) / wo.z, times 1 / (4 wo.h). G1 is
                // Smith's for GGX (the one that normalises D_wo), whatever G the model uses.
                let g1 = 1.0 / (1.0 + self.lambda(Distribution::Ggx, wo));
                (g1 * self.d(Distribution::Ggx, h) / (4.0 * wo.z)).min(f32::MAX)
            }
            Distribution::Beckmann => {
                // D(h) h.z / (4 wo.h), with D's Gaussian factor computed as in `d`.
                let (sx, sy) = (h.x / self.alpha_x, h.y / self.alpha_y);
                let e = exp(-(sx * sx + sy * sy) / (h.z * h.z));
                // wo.h = |wi + wo| / 2 for unit wi, wo: positive even where wo.dot(h) cancels
                // (wi ~ -wo at grazing).
                beckmann_reflection_pdf(e, self.alpha_x, self.alpha_y, h.z, 0.5 * (wi + wo).length())
            }
        }
    }
}

impl Bsdf for CookTorrance {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.eval_with(self.distribution, self.shadowing, self.fresnel, wi, wo)
    }

    /// `u[2]` picks the strategy (microfacet with [`CookTorrance::specular_probability`]), `u[0]`,
    /// `u[1]` draw the direction.
    #[inline(always)]
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if wo.z.is_nan() || wo.z <= MIN_COS {
            return None;
        }
        let wi = if u[2] < self.specular_probability(wo) {
            let (ax, ay) = (self.alpha_x, self.alpha_y);
            let h = match self.distribution {
                Distribution::Ggx => sample_ggx_vndf(wo, ax, ay, u[0], u[1]),
                Distribution::Beckmann => sample_beckmann_h(ax, ay, u[0], u[1]),
            };
            reflect(wo, h)
        } else {
            cosine_hemisphere(u[0], u[1])
        };
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    #[inline(always)]
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        mixture_pdf(self.specular_probability(wo), self.specular_pdf(wo, wi), wi)
    }
}

#[cfg(test)]
mod sampling_tests {
    use super::*;
    use crate::microfacet::testutil::{assert_fits, assert_robust};
    use crate::rng::Rng;

    fn ct(
        distribution: Distribution,
        ax: f32,
        ay: f32,
        shadowing: Shadowing,
        fresnel: Fresnel,
        diffuse: f32,
    ) -> CookTorrance {
        CookTorrance {
            distribution,
            alpha_x: ax,
            alpha_y: ay,
            fresnel,
            f0: Vec3::new(0.95, 0.64, 0.54),
            eta: Vec3::new(1.66, 0.88, 0.52),
            k: Vec3::new(9.22, 6.27, 4.84),
            shadowing,
            diffuse: Vec3::splat(diffuse),
        }
    }

    const SHADOWING: [Shadowing; 3] = [Shadowing::SmithSeparable, Shadowing::SmithCorrelated, Shadowing::VCavity];
    const FRESNEL: [Fresnel; 3] = [Fresnel::None, Fresnel::Schlick, Fresnel::Conductor];

    #[test]
    fn samples_follow_the_pdf() {
        let wos = [Vec3::Z, Vec3::new(0.5, 0.3, 0.81240386).normalize(), Vec3::new(-0.2, 0.9, 0.15).normalize()];
        let mut seed = 100;
        for dist in [Distribution::Ggx, Distribution::Beckmann] {
            for (ax, ay, sh, fr, d) in [
                (0.2, 0.4, Shadowing::SmithSeparable, Fresnel::None, 0.0),
                (0.5, 0.1, Shadowing::VCavity, Fresnel::Schlick, 0.3),
                (1.0, 0.7, Shadowing::SmithCorrelated, Fresnel::Conductor, 0.0),
            ] {
                let m = ct(dist, ax, ay, sh, fr, d);
                for &wo in &wos {
                    seed += 1;
                    assert_fits(&m, wo, 100_000, seed, 0.01);
                }
            }
        }
    }

    /// Heitz 2018's D_wo(h) = G1(wo) max(0, wo.h) D(h) / wo.z integrates to 1 over h.
    #[test]
    fn visible_normal_density_integrates_to_one() {
        for &(ax, ay) in &[(0.1f32, 0.1f32), (0.3, 0.05), (0.8, 0.4), (1.5, 2.0)] {
            let m = ct(Distribution::Ggx, ax, ay, Shadowing::SmithSeparable, Fresnel::None, 0.0);
            for wo in [Vec3::Z, Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.3, -0.9, 0.1).normalize()] {
                let g1 = 1.0 / (1.0 + m.lambda(Distribution::Ggx, wo) as f64);
                // theta = (pi/2) t^2 crowds the grid toward the normal, where D peaks.
                let (nt, np) = (1500usize, 600usize);
                let mut acc = 0.0;
                for i in 0..nt {
                    let t = (i as f64 + 0.5) / nt as f64;
                    let th = std::f64::consts::FRAC_PI_2 * t * t;
                    let jac = th.sin() * std::f64::consts::PI * t / nt as f64 * 2.0 * std::f64::consts::PI / np as f64;
                    for j in 0..np {
                        let ph = (j as f64 + 0.5) / np as f64 * 2.0 * std::f64::consts::PI;
                        let h = Vec3::new((th.sin() * ph.cos()) as f32, (th.sin() * ph.sin()) as f32, th.cos() as f32);
                        let dwo = (wo.dot(h) as f64).max(0.0);
                        acc += g1 * dwo * m.d(Distribution::Ggx, h) as f64 / wo.z as f64 * jac;
                    }
                }
                assert!((acc - 1.0).abs() < 2e-3, "ax {ax} ay {ay} wo {wo}: {acc}");
            }
        }
    }

    /// The sampled normals follow D_wo: compare moments of h with the density's.
    #[test]
    fn vndf_sampler_has_the_density_moments() {
        let (ax, ay) = (0.4f32, 0.15f32);
        let m = ct(Distribution::Ggx, ax, ay, Shadowing::SmithSeparable, Fresnel::None, 0.0);
        let wo = Vec3::new(0.5, -0.4, 0.3).normalize();
        let mut rng = Rng::new(9);
        let n = 400_000;
        let mut mean = glam::DVec3::ZERO;
        for _ in 0..n {
            mean += sample_ggx_vndf(wo, ax, ay, rng.uniform(), rng.uniform()).as_dvec3();
        }
        mean /= n as f64;
        let g1 = 1.0 / (1.0 + m.lambda(Distribution::Ggx, wo) as f64);
        let (nt, np) = (1500usize, 600usize);
        let mut want = glam::DVec3::ZERO;
        for i in 0..nt {
            let t = (i as f64 + 0.5) / nt as f64;
            let th = std::f64::consts::FRAC_PI_2 * t * t;
            let jac = th.sin() * std::f64::consts::PI * t / nt as f64 * 2.0 * std::f64::consts::PI / np as f64;
            for j in 0..np {
                let ph = (j as f64 + 0.5) / np as f64 * 2.0 * std::f64::consts::PI;
                let h = glam::DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                let p = g1 * wo.as_dvec3().dot(h).max(0.0) * m.d(Distribution::Ggx, h.as_vec3()) as f64 / wo.z as f64;
                want += h * p * jac;
            }
        }
        assert!((mean - want).abs().max_element() < 3e-3, "{mean} vs {want}");
    }

    #[test]
    fn ggx_pdf_is_heitz() {
        let m = ct(Distribution::Ggx, 0.3, 0.1, Shadowing::VCavity, Fresnel::Schlick, 0.0);
        let wo = Vec3::new(0.2, 0.1, 0.9).normalize();
        let wi = Vec3::new(-0.3, 0.05, 0.85).normalize();
        let h = (wi + wo).normalize();
        // pdf_h / (4 wo.h) with pdf_h = G1(wo) max(0, wo.h) D(h) / wo.z.
        let g1 = 1.0 / (1.0 + m.lambda(Distribution::Ggx, wo));
        let want = g1 * wo.dot(h) * m.d(Distribution::Ggx, h) / wo.z / (4.0 * wo.dot(h));
        assert!((m.pdf(wo, wi) / want - 1.0).abs() < 1e-5);
        // Separable Smith G: the weight is F G1(wi).
        let s = ct(Distribution::Ggx, 0.3, 0.1, Shadowing::SmithSeparable, Fresnel::None, 0.0)
            .sample(wo, [0.3, 0.6, 0.5])
            .unwrap();
        let g1i = 1.0 / (1.0 + m.lambda(Distribution::Ggx, s.wi));
        assert!((s.weight - Vec3::splat(g1i)).abs().max_element() < 1e-5, "{} vs {g1i}", s.weight);
    }

    #[test]
    fn robust_at_extreme_roughness() {
        for dist in [Distribution::Ggx, Distribution::Beckmann] {
            for &(ax, ay) in &[(1e-4f32, 1e-4f32), (1e-4, 2.0), (2.0, 2.0), (0.01, 0.05)] {
                for (i, &sh) in SHADOWING.iter().enumerate() {
                    for &d in &[0.0f32, 0.5] {
                        assert_robust(&ct(dist, ax, ay, sh, FRESNEL[i], d), 7);
                    }
                }
            }
        }
    }

    #[test]
    fn mixture_probability() {
        let m = ct(Distribution::Ggx, 0.2, 0.2, Shadowing::SmithSeparable, Fresnel::None, 0.0);
        assert_eq!(m.specular_probability(Vec3::Z), 1.0);
        let m = ct(Distribution::Ggx, 0.2, 0.2, Shadowing::SmithSeparable, Fresnel::None, 1.0);
        assert!((m.specular_probability(Vec3::Z) - 0.5).abs() < 1e-6);
        let m = ct(Distribution::Ggx, 0.2, 0.2, Shadowing::SmithSeparable, Fresnel::Schlick, 0.5);
        let (p_normal, p_grazing) =
            (m.specular_probability(Vec3::Z), m.specular_probability(Vec3::new(0.99, 0.0, 0.141)));
        assert!(p_normal > 0.0 && p_normal < p_grazing && p_grazing < 1.0);
    }
}
