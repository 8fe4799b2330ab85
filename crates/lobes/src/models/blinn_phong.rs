//! Normalised Blinn-Phong.
//!
//! Citation: J. F. Blinn, 1977, "Models of light reflection for computer synthesized pictures",
//! SIGGRAPH 77, with the usual approximate normalisation (n + 8) / (8 pi) (F. Giesen, 2009;
//! Akenine-Moller et al., Real-Time Rendering, eq. 7.48):
//! `f = rho_d / pi + rho_s (n + 8) / (8 pi) (n.h)^n`.

use crate::bsdf::{Bsdf, above, half_vector};
use crate::math::pow;
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

pub const PARAMS: &[Param] = &[
    Param::new("diffuse", "diffuse reflectance rho_d", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.2; 3])),
    Param::new("specular", "specular reflectance rho_s", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.5; 3])),
    Param::new("exponent", "Blinn exponent n", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(100.0)),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "blinn_phong",
    title: "Normalised Blinn-Phong",
    citation: "J. F. Blinn, 1977, Models of light reflection for computer synthesized pictures, SIGGRAPH 77; normalisation (n+8)/(8 pi)",
    params: PARAMS,
    reciprocity: Reciprocity::Reciprocal,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlinnPhong {
    pub diffuse: Vec3,
    pub specular: Vec3,
    pub exponent: f32,
}

impl BlinnPhong {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        Ok(BlinnPhong { diffuse: f.rgb("diffuse")?, specular: f.rgb("specular")?, exponent: f.number("exponent")? })
    }
}

impl Bsdf for BlinnPhong {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let Some(h) = half_vector(wi, wo) else { return Vec3::ZERO };
        let n = self.exponent;
        let lobe = (n + 8.0) / (8.0 * PI) * pow(h.z, n);
        self.diffuse * FRAC_1_PI + self.specular * lobe
    }
}
