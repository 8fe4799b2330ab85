//! Normalised (modified) Phong.
//!
//! Citation: E. P. Lafortune and Y. D. Willems, 1994, "Using the modified Phong reflectance model
//! for physically based rendering", Tech. Rep. CW197, KU Leuven, eq. (3):
//! `f = rho_d / pi + rho_s (n + 2) / (2 pi) max(0, r.wo)^n`, `r = (-wi.x, -wi.y, wi.z)` the mirror
//! of `wi`. With rho_d + rho_s <= 1 it conserves energy.

use crate::bsdf::{Bsdf, above};
use crate::math::pow;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

/// Largest exponent any lobe model accepts: beyond it f32 cannot resolve the lobe's width
/// (1 - cos of its half-width is below the f32 spacing near 1).
pub const MAX_EXPONENT: f64 = 1e6;

pub const PARAMS: &[Param] = &[
    Param::new("diffuse", "diffuse reflectance rho_d", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.2; 3])),
    Param::new("specular", "specular reflectance rho_s", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.5; 3])),
    Param::new("exponent", "Phong exponent n", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(50.0)),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "phong",
    title: "Normalised Phong",
    citation: "E. P. Lafortune, Y. D. Willems, 1994, Using the modified Phong reflectance model for physically based rendering, KU Leuven CW197, eq. 3",
    params: PARAMS,
    reciprocity: Reciprocity::Reciprocal,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phong {
    pub diffuse: Vec3,
    pub specular: Vec3,
    pub exponent: f32,
}

impl Phong {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        Ok(Phong { diffuse: f.rgb("diffuse")?, specular: f.rgb("specular")?, exponent: f.number("exponent")? })
    }
}

impl Bsdf for Phong {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let r_dot_o = -wi.x * wo.x - wi.y * wo.y + wi.z * wo.z;
        let n = self.exponent;
        let lobe = (n + 2.0) / (2.0 * PI) * pow(r_dot_o.max(0.0), n);
        self.diffuse * FRAC_1_PI + self.specular * lobe
    }
}
