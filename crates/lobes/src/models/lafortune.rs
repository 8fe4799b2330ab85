//! Lafortune's generalised cosine lobes.
//!
//! Citation: E. P. F. Lafortune, S.-C. Foo, K. E. Torrance and D. P. Greenberg, 1997, "Non-linear
//! approximation of reflectance functions", SIGGRAPH 97, eq. (4), per colour channel:
//! `f = rho_d / pi + sum_j max(0, Cx_j wi.x wo.x + Cy_j wi.y wo.y + Cz_j wi.z wo.z)^(n_j)`.
//! The base is clamped at 0 before the power. Cx = Cy is isotropic; Cx != Cy anisotropic.
//! A normalised Phong lobe of exponent n and albedo rho_s is `-Cx = -Cy = Cz = (rho_s (n + 2) /
//! (2 pi))^(1/n)`: the lobe's scale lives inside the C's.

use crate::bsdf::{Bsdf, above};
use crate::math::pow;
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// Largest |C| accepted. Published fits stay below 3; a larger value makes lobes whose peak
/// overflows f32 for moderate exponents.
pub const MAX_C: f64 = 100.0;

pub const LOBE_PARAMS: &[Param] = &[
    Param::new("cx", "coefficient of wi.x wo.x (along the tangent)", Kind::Rgb, -MAX_C, MAX_C, Default::Absent),
    Param::new("cy", "coefficient of wi.y wo.y (along the bitangent)", Kind::Rgb, -MAX_C, MAX_C, Default::Absent),
    Param::new("cxy", "sets cx = cy (isotropic lobe); excludes cx and cy", Kind::Rgb, -MAX_C, MAX_C, Default::Absent),
    Param::new("cz", "coefficient of wi.z wo.z (along the normal)", Kind::Rgb, -MAX_C, MAX_C, Default::Required),
    Param::new("n", "lobe exponent", Kind::Rgb, 0.0, MAX_EXPONENT, Default::Required),
];

/// Largest log2 of a lobe's peak value accepted: 2^100 leaves f32 (max 2^128) room for eight
/// lobes and the cosine and pdf arithmetic done with f.
pub const MAX_LOG2_PEAK: f32 = 100.0;

/// Most lobes a material may have.
pub const MAX_LOBES: usize = 8;

pub const PARAMS: &[Param] = &[
    Param::new("diffuse", "diffuse reflectance rho_d", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.0; 3])),
    Param::new(
        "lobes",
        "the lobes, each {cx, cy, cz, n} or {cxy, cz, n}",
        Kind::List(LOBE_PARAMS),
        1.0,
        MAX_LOBES as f64,
        Default::Required,
    ),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "lafortune",
    title: "Lafortune generalised cosine lobes",
    citation: "E. P. F. Lafortune, S.-C. Foo, K. E. Torrance, D. P. Greenberg, 1997, Non-linear approximation of reflectance functions, SIGGRAPH 97, eq. 4",
    params: PARAMS,
    reciprocity: Reciprocity::Reciprocal,
};

/// One lobe, per RGB channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lobe {
    pub cx: Vec3,
    pub cy: Vec3,
    pub cz: Vec3,
    pub n: Vec3,
}

impl Lobe {
    /// The lobe's value per channel (no diffuse).
    #[inline(always)]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        let base = self.cx * (wi.x * wo.x) + self.cy * (wi.y * wo.y) + self.cz * (wi.z * wo.z);
        Vec3::new(pow(base.x.max(0.0), self.n.x), pow(base.y.max(0.0), self.n.y), pow(base.z.max(0.0), self.n.z))
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Lafortune {
    pub diffuse: Vec3,
    pub lobes: Vec<Lobe>,
}

impl Lafortune {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        let mut lobes = Vec::new();
        for l in f.list("lobes")? {
            let (cx, cy) = match (l.rgb_opt("cxy")?, l.has("cx") || l.has("cy")) {
                (Some(_), true) => {
                    return Err(l.err("cxy", "give either `cxy` or both `cx` and `cy`, not both forms".into()));
                }
                (Some(c), false) => (c, c),
                (None, _) => match (l.rgb_opt("cx")?, l.rgb_opt("cy")?) {
                    (Some(cx), Some(cy)) => (cx, cy),
                    (None, _) => return Err(l.err("cx", "missing: give `cxy`, or both `cx` and `cy`".into())),
                    (_, None) => return Err(l.err("cy", "missing: give `cxy`, or both `cx` and `cy`".into())),
                },
            };
            let (cz, n) = (l.rgb("cz")?, l.rgb("n")?);
            // |Cx wi.x wo.x + Cy wi.y wo.y + Cz wi.z wo.z| <= max|C| for unit directions
            // (Cauchy-Schwarz), so max|C|^n bounds the lobe; keep it well inside f32.
            for ch in 0..3 {
                let c = cx[ch].abs().max(cy[ch].abs()).max(cz[ch].abs());
                let log2_peak = n[ch] * c.log2();
                if log2_peak > MAX_LOG2_PEAK {
                    return Err(l.err(
                        "n",
                        format!(
                            "the lobe's peak max(|cx|, |cy|, |cz|)^n = {c}^{} = 2^{log2_peak:.0} overflows; \
                             needs n log2(max |C|) <= {MAX_LOG2_PEAK} in every channel",
                            n[ch]
                        ),
                    ));
                }
            }
            lobes.push(Lobe { cx, cy, cz, n });
        }
        Ok(Lafortune { diffuse: f.rgb("diffuse")?, lobes })
    }
}

/// f for a diffuse term and a list of lobes.
#[inline(always)]
fn eval_lobes(diffuse: Vec3, lobes: &[Lobe], wi: Vec3, wo: Vec3) -> Vec3 {
    if !above(wi, wo) {
        return Vec3::ZERO;
    }
    // A plain indexed loop: iterator adaptors are not always inlined into the SIMD kernels.
    let mut f = diffuse * FRAC_1_PI;
    for k in 0..lobes.len() {
        f += lobes[k].eval(wi, wo);
    }
    f
}

impl Bsdf for Lafortune {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        eval_lobes(self.diffuse, &self.lobes, wi, wo)
    }
}
