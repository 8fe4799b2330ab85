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
//! An optional Lambertian `diffuse` term is added as is (no energy coupling with the specular).

use crate::bsdf::{Bsdf, above};
use crate::math::{exp, pow5, safe_sqrt};
use crate::models::ward::{MAX_ALPHA, MIN_ALPHA};
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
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
                let k = 2.0 * h.z / wo.dot(h);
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
        // Both directions are above the horizon, so wi + wo has z > 0 and a unit half vector exists.
        let h = (wi + wo).normalize();
        let spec = self.d(dist, h) * self.g(dist, shadowing, wi, wo, h) / (4.0 * wi.z * wo.z);
        self.f(fresnel, wo.dot(h)) * spec + self.diffuse * FRAC_1_PI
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

impl Bsdf for CookTorrance {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.eval_with(self.distribution, self.shadowing, self.fresnel, wi, wo)
    }
}
