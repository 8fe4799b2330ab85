//! Normalised Blinn-Phong.
//!
//! Citation: J. F. Blinn, 1977, "Models of light reflection for computer synthesized pictures",
//! SIGGRAPH 77, with the usual approximate normalisation (n + 8) / (8 pi) (F. Giesen, 2009;
//! Akenine-Moller et al., Real-Time Rendering, eq. 7.48):
//! `f = rho_d / pi + rho_s (n + 8) / (8 pi) (n.h)^n`.

use crate::bsdf::{Bsdf, Sample, above, cosine_hemisphere, cosine_pdf, half_vector};
use crate::math::pow_cos;
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::{finish, lobe_sample, lum, normalise, pick};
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

/// `(n.h)^n` for the unit half vector h (h.z > -1), with n.h also as
/// `1 - h.z = (h.x^2 + h.y^2) / (1 + h.z)`, which keeps its relative precision where h.z itself
/// rounds to f32's spacing below 1 and n magnifies that (9% at n = 10^6; `math::pow_cos`).
#[inline(always)]
pub fn normal_lobe(h: Vec3, n: f32) -> f32 {
    pow_cos(h.z, (h.x * h.x + h.y * h.y) / (1.0 + h.z), n)
}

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

    /// Strategy probabilities [cosine, half vector] (`docs/sampling/blinn_phong.md`): proportional
    /// to lum(rho_d) and lum(rho_s); both black: cosine alone.
    #[inline]
    pub fn strategy_probabilities(&self) -> [f32; 2] {
        let mut w = [lum(self.diffuse), lum(self.specular)];
        normalise(&mut w, 0);
        w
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
        let lobe = (n + 8.0) / (8.0 * PI) * normal_lobe(h, n);
        self.diffuse * FRAC_1_PI + self.specular * lobe
    }

    /// The mixture of cosine-hemisphere sampling and half-vector sampling, h from the cos^n lobe
    /// around the normal and wi the mirror of wo about h (`docs/sampling/blinn_phong.md`). A
    /// half vector facing away from wo, or a wi below the horizon, is a lost sample.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if wo.z <= crate::bsdf::MIN_COS {
            return None;
        }
        let wi = match pick(u[2], &self.strategy_probabilities()).0 {
            0 => cosine_hemisphere(u[0], u[1]),
            _ => {
                let h = lobe_sample(Vec3::Z, self.exponent, u[0], u[1]);
                let o_h = wo.dot(h);
                if o_h <= 0.0 {
                    return None;
                }
                (2.0 * o_h * h - wo).normalize()
            }
        };
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    /// `p_d cos_i / pi + p_s (n + 1) / (2 pi) (n.h)^n / (4 wo.h)` above both horizons, else 0;
    /// h and (n.h)^n ([`normal_lobe`]) are computed as in `eval`.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        let [p_d, p_s] = self.strategy_probabilities();
        let mut p = p_d * cosine_pdf(wi);
        if p_s > 0.0
            && let Some(h) = half_vector(wi, wo)
        {
            let o_h = wo.dot(h);
            if h.z > 0.0 && o_h > 0.0 {
                let n = self.exponent;
                p += p_s * (n + 1.0) / (2.0 * PI) * normal_lobe(h, n) / (4.0 * o_h);
            }
        }
        p
    }
}
