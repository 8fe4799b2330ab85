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
use crate::math::{pow_cos, safe_sqrt};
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
        let v_n = safe_sqrt(wo.y * wo.y + wo.z * wo.z);
        // V.R' = L.N' V.N' - (L.T)(V.T) is the dot product of the unit 2D vectors (L.T, L.N') and
        // (-V.T, V.N'), so 1 - V.R' = ((L.T + V.T)^2 + (L.N' - V.N')^2) / 2, where
        // L.N' - V.N' = (L.N'^2 - V.N'^2) / (L.N' + V.N') and the difference of squares is
        // (L.y - V.y)(L.y + V.y) + (L.z - V.z)(L.z + V.z). Each difference is formed from the
        // components before any product (exact where they are nearly equal, as L.T and -V.T are
        // near the mirror cone), so 1 - V.R' keeps its relative precision, while V.R' itself
        // rounds to f32's spacing below 1, which the exponent magnifies (13% at n = 10^6;
        // `math::pow_cos`). L.N' + V.N' > 0: both directions are above the horizon.
        let sin_diff = ((wi.y - wo.y) * (wi.y + wo.y) + (wi.z - wo.z) * (wi.z + wo.z)) / (l_n + v_n);
        let cos_sum = wi.x + wo.x;
        let one_minus_v_r = 0.5 * (cos_sum * cos_sum + sin_diff * sin_diff);
        let v_r = l_n * v_n - wi.x * wo.x;
        self.kd * l_n + self.ks * pow_cos(v_r, one_minus_v_r, self.exponent)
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
