//! Lambert's ideal diffuse reflector: `f = albedo / pi`.
//!
//! Citation: J. H. Lambert, 1760, "Photometria"; the BRDF form as in the reference formulas
//! (`docs/models/lambert.md`).

use crate::bsdf::{Bsdf, Sample, above, cosine_hemisphere, cosine_pdf};
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::finish;
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

pub const PARAMS: &[Param] =
    &[Param::new("albedo", "diffuse reflectance rho_d", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.8; 3]))];

pub const INFO: ModelInfo = ModelInfo {
    name: "lambert",
    title: "Lambertian diffuse",
    citation: "J. H. Lambert, 1760, Photometria; f = rho_d / pi",
    params: PARAMS,
    reciprocity: Reciprocity::Reciprocal,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambert {
    pub albedo: Vec3,
}

impl Lambert {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        Ok(Lambert { albedo: f.rgb("albedo")? })
    }
}

impl Bsdf for Lambert {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        self.albedo * FRAC_1_PI
    }

    /// Cosine-hemisphere sampling (`docs/sampling/lambert.md`): f cos_i / pdf = albedo exactly.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        let wi = cosine_hemisphere(u[0], u[1]);
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    /// cos_i / pi above both horizons, else 0.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) { 0.0 } else { cosine_pdf(wi) }
    }
}
