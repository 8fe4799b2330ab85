//! Ashikhmin and Shirley's anisotropic Phong model.
//!
//! Citation: M. Ashikhmin and P. Shirley, 2000, "An anisotropic Phong BRDF model", Journal of
//! Graphics Tools 5(2), eqs. (4) and (5):
//! `f = rho_s + rho_d`,
//! `rho_s = sqrt((nu+1)(nv+1)) / (8 pi) (n.h)^(nu cos^2(phi_h) + nv sin^2(phi_h)) /
//!          ((h.k) max(n.k1, n.k2)) F(k.h)`, `F = Rs + (1 - Rs)(1 - k.h)^5`,
//! `rho_d = 28 Rd / (23 pi) (1 - Rs) (1 - (1 - n.k1/2)^5) (1 - (1 - n.k2/2)^5)`.
//! u = tangent, v = bitangent; k is either direction (h.k1 = h.k2). The exponent is written with
//! cos^2(phi_h) = hx^2 / (hx^2 + hy^2), avoiding the paper's quotient form (0/0 at h = n).

use crate::bsdf::{Bsdf, above};
use crate::math::{pow, pow5};
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use glam::Vec3;
use std::f32::consts::PI;

pub const PARAMS: &[Param] = &[
    Param::new("rs", "specular reflectance at normal incidence Rs", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.05; 3])),
    Param::new("rd", "diffuse reflectance Rd", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.5; 3])),
    Param::new("nu", "Phong exponent along the tangent T", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(100.0)),
    Param::new("nv", "Phong exponent along the bitangent B", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(10.0)),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "ashikhmin_shirley",
    title: "Ashikhmin-Shirley anisotropic Phong",
    citation: "M. Ashikhmin, P. Shirley, 2000, An anisotropic Phong BRDF model, Journal of Graphics Tools 5(2), eqs. 4-5",
    params: PARAMS,
    reciprocity: Reciprocity::Reciprocal,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AshikhminShirley {
    pub rs: Vec3,
    pub rd: Vec3,
    pub nu: f32,
    pub nv: f32,
}

impl AshikhminShirley {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        Ok(AshikhminShirley { rs: f.rgb("rs")?, rd: f.rgb("rd")?, nu: f.number("nu")?, nv: f.number("nv")? })
    }

    /// The half-vector exponent nu cos^2(phi_h) + nv sin^2(phi_h).
    #[inline(always)]
    pub fn exponent(&self, h: Vec3) -> f32 {
        let r2 = h.x * h.x + h.y * h.y;
        // At h = n the azimuth is undefined and (n.h)^e = 1 for any e: take e = nu.
        if r2 > 0.0 { (self.nu * h.x * h.x + self.nv * h.y * h.y) / r2 } else { self.nu }
    }
}

impl Bsdf for AshikhminShirley {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let h = (wi + wo).normalize();
        let kh = wi.dot(h);
        let norm = ((self.nu + 1.0) * (self.nv + 1.0)).sqrt() / (8.0 * PI);
        let lobe = norm * pow(h.z, self.exponent(h)) / (kh * wi.z.max(wo.z));
        let fresnel = self.rs + (Vec3::ONE - self.rs) * pow5(1.0 - kh);
        let diffuse_shape = (1.0 - pow5(1.0 - 0.5 * wi.z)) * (1.0 - pow5(1.0 - 0.5 * wo.z));
        let diffuse = self.rd * (Vec3::ONE - self.rs) * (28.0 / (23.0 * PI) * diffuse_shape);
        fresnel * lobe + diffuse
    }
}
