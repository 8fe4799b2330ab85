//! Normalised (modified) Phong.
//!
//! Citation: E. P. Lafortune and Y. D. Willems, 1994, "Using the modified Phong reflectance model
//! for physically based rendering", Tech. Rep. CW197, KU Leuven, eq. (3):
//! `f = rho_d / pi + rho_s (n + 2) / (2 pi) max(0, r.wo)^n`, `r = (-wi.x, -wi.y, wi.z)` the mirror
//! of `wi`. With rho_d + rho_s <= 1 it conserves energy.

use crate::bsdf::{Bsdf, Sample, above, cosine_hemisphere, cosine_pdf};
use crate::math::pow_cos;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::{finish, lobe_sample, lum, normalise, pick};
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

/// `max(0, r.wo)^n`, r = (-wi.x, -wi.y, wi.z) the mirror of wi, for unit wi and wo, with r.wo
/// also as `1 - r.wo = |r - wo|^2 / 2`: near the peak the components of r - wo are differences of
/// nearly equal numbers (exact), while r.wo itself rounds to f32's spacing below 1, which n
/// magnifies (6% at n = 10^6; `math::pow_cos`).
#[inline(always)]
pub fn mirror_lobe(wi: Vec3, wo: Vec3, n: f32) -> f32 {
    let r_dot_o = -wi.x * wo.x - wi.y * wo.y + wi.z * wo.z;
    let (dx, dy, dz) = (wi.x + wo.x, wi.y + wo.y, wi.z - wo.z);
    pow_cos(r_dot_o, 0.5 * (dx * dx + dy * dy + dz * dz), n)
}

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

    /// Strategy probabilities [cosine, lobe] (`docs/sampling/phong.md`): proportional to the
    /// terms' albedos lum(rho_d) and lum(rho_s). With n = 0 the lobe is the constant rho_s / pi,
    /// which the cosine strategy samples (the lobe sampler would miss r.wi < 0, where it is not 0).
    /// Both black: cosine alone.
    #[inline]
    pub fn strategy_probabilities(&self) -> [f32; 2] {
        let mut w = if self.exponent == 0.0 {
            [lum(self.diffuse) + lum(self.specular), 0.0]
        } else {
            [lum(self.diffuse), lum(self.specular)]
        };
        normalise(&mut w, 0);
        w
    }
}

impl Bsdf for Phong {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let n = self.exponent;
        let lobe = (n + 2.0) / (2.0 * PI) * mirror_lobe(wi, wo, n);
        self.diffuse * FRAC_1_PI + self.specular * lobe
    }

    /// The mixture of cosine-hemisphere sampling and the cos^n lobe around the mirror direction
    /// r = (-wo.x, -wo.y, wo.z) of Lafortune & Willems 1994 (`docs/sampling/phong.md`); lobe
    /// samples below the horizon are lost.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if wo.z <= crate::bsdf::MIN_COS {
            return None;
        }
        let wi = match pick(u[2], &self.strategy_probabilities()).0 {
            0 => cosine_hemisphere(u[0], u[1]),
            _ => lobe_sample(Vec3::new(-wo.x, -wo.y, wo.z), self.exponent, u[0], u[1]),
        };
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    /// `p_d cos_i / pi + p_s (n + 1) / (2 pi) max(0, r.wi)^n` above both horizons, else 0. The
    /// lobe is [`mirror_lobe`], as in `eval` (r.wi = r(wi).wo), so the lobe's pdf and f share
    /// their zeros.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        let [p_d, p_s] = self.strategy_probabilities();
        let mut p = p_d * cosine_pdf(wi);
        if p_s > 0.0 {
            let n = self.exponent;
            p += p_s * (n + 1.0) / (2.0 * PI) * mirror_lobe(wi, wo, n);
        }
        p
    }
}
