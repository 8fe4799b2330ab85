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
use crate::math::pow;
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

/// The fibre terms shared with Goldman's fur: sines of wi and wo to the fibre `t`, and the cone cosine.
#[inline(always)]
pub fn fibre_terms(t: Vec3, wi: Vec3, wo: Vec3) -> (f32, f32, f32) {
    let (ti, to) = (t.dot(wi), t.dot(wo));
    // The sines as |t x w|: for unit vectors they equal sqrt(1 - (t.w)^2), which cancels in f32
    // within about 1e-3 rad of the fibre (2% there).
    let (si, so) = (t.cross(wi).length(), t.cross(wo).length());
    (si, so, si * so - ti * to)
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
        let (si, _, cone) = fibre_terms(Vec3::X, wi, wo);
        self.kd * si + self.ks * pow(cone.max(0.0), self.exponent)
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
