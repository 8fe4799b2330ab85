//! Kajiya and Kay's fibre shading, for a surface whose fibres lie along the tangent T.
//!
//! Citation: J. T. Kajiya and T. L. Kay, 1989, "Rendering fur with three dimensional textures",
//! SIGGRAPH 89, section 4.3 (diffuse, eq. 14; specular, eq. 15):
//! `I = kd sin(T, L) + ks max(0, cos(cone))^p`, `sin(T, L) = sqrt(1 - (T.L)^2)`.
//! The paper writes the cone cosine `(T.L)(T.V) + sin(T,L) sin(T,V)` with L the direction the light
//! travels; with L and V both pointing away from the fibre (our contract) it is
//! `sin(T,L) sin(T,V) - (T.L)(T.V)`, which peaks on the mirror cone T.V = -T.L.
//! As with Banks, the renderer's cosine acts as the surface's self-shadowing and `f = I`.
//! Not reciprocal when kd > 0.

use crate::bsdf::{Bsdf, Sample, above};
use crate::math::pow_cos;
use crate::models::banks::MAX_INTENSITY;
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::FibreMix;
use glam::Vec3;

pub const PARAMS: &[Param] = &[
    Param::new(
        "kd",
        "diffuse coefficient (multiplies sin(T, wi))",
        Kind::Rgb,
        0.0,
        MAX_INTENSITY,
        Default::Rgb([0.3; 3]),
    ),
    Param::new("ks", "specular coefficient", Kind::Rgb, 0.0, MAX_INTENSITY, Default::Rgb([0.4; 3])),
    Param::new("exponent", "specular exponent p", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(30.0)),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "kajiya_kay",
    title: "Kajiya-Kay fibres",
    citation: "J. T. Kajiya, T. L. Kay, 1989, Rendering fur with three dimensional textures, SIGGRAPH 89, eqs. 14-15",
    params: PARAMS,
    reciprocity: Reciprocity::NotReciprocal("the diffuse term kd sin(T, wi) depends on wi alone"),
};

/// The fibre terms shared with Goldman's fur, for the unit fibre direction `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FibreTerms {
    /// sin(t, wi) and sin(t, wo).
    pub sin_i: f32,
    pub sin_o: f32,
    /// The cone cosine sin(t, wi) sin(t, wo) - (t.wi)(t.wo), and 1 - it computed on its own
    /// (`math::pow_cos` takes both).
    pub cone: f32,
    pub one_minus_cone: f32,
    /// (t x wi).(t x wo).
    pub cross_dot: f32,
}

/// The [`FibreTerms`] of `wi` and `wo` about the fibre `t`.
#[inline(always)]
pub fn fibre_terms(t: Vec3, wi: Vec3, wo: Vec3) -> FibreTerms {
    let (ci, co) = (t.cross(wi), t.cross(wo));
    // The sines as |t x w|: for unit vectors they equal sqrt(1 - (t.w)^2), which cancels in f32
    // within about 1e-3 rad of the fibre (2% there).
    let (si, so) = (ci.length(), co.length());
    // The cone cosine is the dot product of the unit 2D vectors (t.wi, si) and (-t.wo, so), so
    // 1 - cone = ((t.wi + t.wo)^2 + (si - so)^2) / 2 with si - so = (ci - co).(ci + co) / (si + so).
    // Each difference is formed before any product (exact where its terms are nearly equal, as
    // t.wi and -t.wo are near the mirror cone), so 1 - cone keeps its relative precision, while
    // the cone cosine itself rounds to f32's spacing below 1, which the exponent magnifies (13%
    // at p = 10^6; `math::pow_cos`). si + so is 0 only when both directions
    // run along the fibre, where the cone cosine is -(t.wi)(t.wo) and the sum term alone gives
    // 1 - cone.
    let (ti, to) = (t.dot(wi), t.dot(wo));
    let sum = ti + to;
    let s = si + so;
    let sin_diff = if s > 0.0 { (ci - co).dot(ci + co) / s } else { 0.0 };
    FibreTerms {
        sin_i: si,
        sin_o: so,
        cone: si * so - ti * to,
        one_minus_cone: 0.5 * (sum * sum + sin_diff * sin_diff),
        cross_dot: ci.dot(co),
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KajiyaKay {
    pub kd: Vec3,
    pub ks: Vec3,
    pub exponent: f32,
}

impl KajiyaKay {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        Ok(KajiyaKay { kd: f.rgb("kd")?, ks: f.rgb("ks")?, exponent: f.number("exponent")? })
    }
}

impl Bsdf for KajiyaKay {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let ft = fibre_terms(Vec3::X, wi, wo);
        self.kd * ft.sin_i + self.ks * pow_cos(ft.cone, ft.one_minus_cone, self.exponent)
    }

    /// A mixture of cosine-hemisphere sampling (diffuse) and a band around the mirror cone
    /// T.wi = -T.wo (specular), `docs/sampling/kajiya_kay.md`.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        FibreMix::sample_bsdf(self, self.kd, self.ks, self.exponent, wo, u)
    }

    /// The mixture's density above both horizons, else 0.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        FibreMix::pdf_bsdf(self.kd, self.ks, self.exponent, wo, wi)
    }
}
