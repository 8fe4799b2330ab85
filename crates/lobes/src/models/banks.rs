//! Banks' anisotropic reflection for surfaces with an embedded direction (brushed, scratched).
//!
//! Citation: D. C. Banks, 1994, "Illumination in diverse codimensions", SIGGRAPH 94, section 4.
//! With T the tangent, the effective normal is `N' = normalize(L - (L.T) T)`, the projection of L
//! onto the plane perpendicular to T, and
//! `I = kd (L.N') + ks max(0, V.R')^n`, `R' = 2 (L.N') N' - L`, so that
//! `L.N' = sqrt(1 - (L.T)^2)` and `V.R' = sqrt(1 - (L.T)^2) sqrt(1 - (V.T)^2) - (L.T)(V.T)`.
//! Banks multiplies I by a self-shadowing factor max(0, N.L); that factor is exactly the cosine the
//! renderer applies, so as a BRDF `f = I` (above both horizons). Not energy conserving, and not
//! reciprocal when kd > 0 (the diffuse term depends on L alone).

use crate::bsdf::{Bsdf, Sample, above};
use crate::math::{pow, safe_sqrt};
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::FibreMix;
use glam::Vec3;

/// Largest kd or ks accepted: the model is not normalised, so these are intensities, not
/// reflectances; beyond this the results are meaningless for any exposure.
pub const MAX_INTENSITY: f64 = 100.0;

pub const PARAMS: &[Param] = &[
    Param::new("kd", "diffuse coefficient (multiplies L.N')", Kind::Rgb, 0.0, MAX_INTENSITY, Default::Rgb([0.3; 3])),
    Param::new(
        "ks",
        "specular coefficient (multiplies (V.R')^n)",
        Kind::Rgb,
        0.0,
        MAX_INTENSITY,
        Default::Rgb([0.5; 3]),
    ),
    Param::new(
        "exponent",
        "specular exponent n (the notes' 1/r)",
        Kind::Number,
        0.0,
        MAX_EXPONENT,
        Default::Number(40.0),
    ),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "banks",
    title: "Banks anisotropic",
    citation: "D. C. Banks, 1994, Illumination in diverse codimensions, SIGGRAPH 94, section 4",
    params: PARAMS,
    reciprocity: Reciprocity::NotReciprocal("the diffuse term kd sqrt(1 - (wi.T)^2) depends on wi alone"),
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Banks {
    pub kd: Vec3,
    pub ks: Vec3,
    pub exponent: f32,
}

impl Banks {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        Ok(Banks { kd: f.rgb("kd")?, ks: f.rgb("ks")?, exponent: f.number("exponent")? })
    }
}

impl Bsdf for Banks {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        // sin(T, wi) from the components across the tangent: for a unit wi it equals sqrt(1 -
        // (wi.T)^2), which cancels in f32 within about 1e-3 rad of the tangent (2% there).
        let l_n = safe_sqrt(wi.y * wi.y + wi.z * wi.z);
        let v_r = l_n * safe_sqrt(wo.y * wo.y + wo.z * wo.z) - wi.x * wo.x;
        self.kd * l_n + self.ks * pow(v_r.max(0.0), self.exponent)
    }

    /// A mixture of cosine-hemisphere sampling (diffuse) and a band around the mirror cone
    /// T.wi = -T.wo (specular), `docs/sampling/banks.md`.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        FibreMix::sample_bsdf(self, self.kd, self.ks, self.exponent, wo, u)
    }

    /// The mixture's density above both horizons, else 0.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        FibreMix::pdf_bsdf(self.kd, self.ks, self.exponent, wo, wi)
    }
}
