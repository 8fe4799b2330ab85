//! Lafortune's generalised cosine lobes.
//!
//! Citation: E. P. F. Lafortune, S.-C. Foo, K. E. Torrance and D. P. Greenberg, 1997, "Non-linear
//! approximation of reflectance functions", SIGGRAPH 97, eq. (4), per colour channel:
//! `f = rho_d / pi + sum_j max(0, Cx_j wi.x wo.x + Cy_j wi.y wo.y + Cz_j wi.z wo.z)^(n_j)`.
//! The base is clamped at 0 before the power. Cx = Cy is isotropic; Cx != Cy anisotropic.
//! A normalised Phong lobe of exponent n and albedo rho_s is `-Cx = -Cy = Cz = (rho_s (n + 2) /
//! (2 pi))^(1/n)`: the lobe's scale lives inside the C's.

use crate::bsdf::{Bsdf, MIN_COS, Sample, above, cosine_hemisphere, cosine_pdf};
use crate::math::{log2_cos, pow_cos};
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::{LUMINANCE, finish, lobe_pdf, lobe_sample, lum, pick};
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, LN_2, PI, TAU};

/// Largest |C| accepted. Published fits stay below 3; a larger value makes lobes whose peak
/// overflows f32 for moderate exponents.
pub const MAX_C: f64 = 100.0;

pub const LOBE_PARAMS: &[Param] = &[
    Param::new(
        "cx",
        "coefficient of wi.x wo.x (along the tangent); with cy, instead of cxy",
        Kind::Rgb,
        -MAX_C,
        MAX_C,
        Default::Absent,
    ),
    Param::new(
        "cy",
        "coefficient of wi.y wo.y (along the bitangent); with cx, instead of cxy",
        Kind::Rgb,
        -MAX_C,
        MAX_C,
        Default::Absent,
    ),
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
        if self.signs_agree() { self.eval_signs::<true>(wi, wo) } else { self.eval_signs::<false>(wi, wo) }
    }

    /// Whether every channel's cx has one sign, and so for cy and cz: then the terms (a - s b)^2 of
    /// [`Lobe::eval_signs`] are one per axis, not one per axis and channel. (So it is for every
    /// published fit: their channels differ by a few percent.)
    #[inline(always)]
    pub fn signs_agree(&self) -> bool {
        let agree = |c: Vec3| {
            let neg = c.cmplt(Vec3::ZERO);
            neg.all() || !neg.any()
        };
        agree(self.cx) && agree(self.cy) && agree(self.cz)
    }

    /// [`Lobe::eval`], with `AGREE` saying that [`Lobe::signs_agree`] holds: the values are the
    /// same either way (the shared square is the same number as each channel's), only the
    /// operations fewer. The batch evaluator picks the form once per pass.
    #[inline(always)]
    pub fn eval_signs<const AGREE: bool>(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        let (base, d) = self.base::<AGREE>(wi, wo);
        Vec3::new(pow_cos(base.x, d.x, self.n.x), pow_cos(base.y, d.y, self.n.y), pow_cos(base.z, d.z, self.n.z))
    }

    /// The lobe's base `Cx wi.x wo.x + Cy wi.y wo.y + Cz wi.z wo.z` per channel, and `1 - base`
    /// computed on its own (see below), `AGREE` as in [`Lobe::eval_signs`].
    #[inline(always)]
    fn base<const AGREE: bool>(&self, wi: Vec3, wo: Vec3) -> (Vec3, Vec3) {
        let (qx, qy, qz) = (wi.x * wo.x, wi.y * wo.y, wi.z * wo.z);
        let base = self.cx * qx + self.cy * qy + self.cz * qz;
        // Near a lobe's peak the base rounds to f32's spacing at 1 (6e-8), which n magnifies
        // (6% at n = 10^6), so 1 - base is computed on its own (`math::pow_cos` takes both). For
        // unit wi, wo it is the sum over the axes k of (a^2 + b^2 - 2 C a b) / 2 (a = wi.k,
        // b = wo.k), and each term is written as (a - s b)^2 / 2 + (1 - |C|) s a b with s the
        // sign of C: near the peak a - s b is a difference of nearly equal numbers (exact) and
        // 1 - |C| is small, where a^2 + b^2 - 2 C a b would cancel. The halved squares are summed
        // first (with `AGREE`, once for all channels), then the terms in a b. Symmetric in wi and
        // wo, bit for bit.
        let sign = |c: Vec3| Vec3::select(c.cmplt(Vec3::ZERO), Vec3::NEG_ONE, Vec3::ONE);
        let (sx, sy, sz) = (sign(self.cx), sign(self.cy), sign(self.cz));
        let squares = if AGREE {
            let square = |s: f32, a: f32, b: f32| (a - s * b) * (a - s * b);
            Vec3::splat(0.5 * (square(sx.x, wi.x, wo.x) + square(sy.x, wi.y, wo.y) + square(sz.x, wi.z, wo.z)))
        } else {
            let square = |s: Vec3, a: f32, b: f32| (Vec3::splat(a) - s * b) * (Vec3::splat(a) - s * b);
            0.5 * (square(sx, wi.x, wo.x) + square(sy, wi.y, wo.y) + square(sz, wi.z, wo.z))
        };
        let weight = |c: Vec3, s: Vec3| (Vec3::ONE - c.abs()) * s;
        let d = squares + weight(self.cx, sx) * qx + weight(self.cy, sy) * qy + weight(self.cz, sz) * qz;
        (base, d)
    }

    /// The derivatives of the lobe's value L = max(0, base)^n (no diffuse, no horizon test) by
    /// its parameters, per channel, as two factors: `dL/dC_k = per_base wi.k wo.k` with
    /// `per_base = n L / base`, and `dL/dn = L ln(base)`; both 0 where base <= 0 (the clamped
    /// lobe is constant). A fit's Jacobian takes them in place of differences of [`Lobe::eval`]
    /// (`crate::fit`; a test ties the two).
    #[inline(always)]
    pub fn gradient(&self, wi: Vec3, wo: Vec3) -> LobeGradient {
        let (base, d) = self.base::<false>(wi, wo);
        let channel = |b: f32, d: f32, n: f32| {
            let value = pow_cos(b, d, n);
            // A base below the smallest normal f32 takes derivative 0: its value L is at most
            // base^n there, and for n >= 1 n L / base is below n base^(n-1) <= n 2^-126; for
            // n < 1 the true derivative grows without bound as the base goes to 0, and dividing
            // by a subnormal would overflow.
            let lit = b >= f32::MIN_POSITIVE;
            // Both computed on every pair and then selected, so that loops calling this vectorise.
            let (per_base, by_n) = (n * value / b, value * log2_cos(b, d) * LN_2);
            (if lit { per_base } else { 0.0 }, if lit { by_n } else { 0.0 })
        };
        let (x, y, z) =
            (channel(base.x, d.x, self.n.x), channel(base.y, d.y, self.n.y), channel(base.z, d.z, self.n.z));
        LobeGradient { per_base: Vec3::new(x.0, y.0, z.0), by_n: Vec3::new(x.1, y.1, z.1) }
    }
}

/// A lobe's derivatives by its parameters ([`Lobe::gradient`]), per channel: by `C_k`,
/// `per_base wi.k wo.k`; by n, `by_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LobeGradient {
    pub per_base: Vec3,
    pub by_n: Vec3,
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
    // The same order of additions as the batch evaluator's one-pass-per-lobe kernels.
    let mut f = diffuse * FRAC_1_PI;
    for lobe in lobes {
        f += lobe.eval(wi, wo);
    }
    f
}

/// Share of the lobe mixture spread evenly over the cosine strategy and every lobe strategy,
/// whatever their albedo estimates (`docs/sampling/lafortune.md`). Because the cosine strategy
/// always gets at least its part, the pdf is positive over the whole upper hemisphere, so wherever
/// f is: a lobe's f = |v|^n (a.wi)^n can be a normal f32 where its own density (a.wi)^n has
/// already underflowed (|v| > 1), and a dim lobe's estimate can underflow next to a bright one.
pub const DEFENSIVE_SHARE: f32 = 1e-3;

/// Most strategies of the lobe mixture: one per lobe and distinct colour channel.
const MAX_STRATEGIES: usize = 3 * MAX_LOBES;

/// A cos^n lobe strategy: axis, exponent and probability.
#[derive(Debug, Clone, Copy, Default)]
struct LobeStrategy {
    axis: Vec3,
    n: f32,
    p: f32,
}

/// The sampling mixture for one view: a cosine strategy and one cos^n lobe per (lobe, distinct
/// channel), each lobe around its own axis `normalize(Cx wo.x, Cy wo.y, Cz wo.z)`.
#[derive(Debug, Clone, Copy)]
struct Mixture {
    p_cos: f32,
    lobes: [LobeStrategy; MAX_STRATEGIES],
    len: usize,
}

/// ln E[max(0, wi.z)] for wi drawn from the cos^n lobe around unit `a`: wi.z has mean
/// `a.z (n + 1)/(n + 2)` and, in the lobe's Gaussian approximation, standard deviation
/// `sqrt((1 - a.z^2) / (n + 2))`; E[max(0, X)] of a Gaussian, sigma (phi(k) + k Phi(k)) with
/// k = mean / sigma, is approximated by sigma softplus(1.7 k) / 1.7, which errs high in the far
/// tail (lobes pointing below the horizon keep some probability). Never -inf for a.z > -1.
fn ln_expected_cos(az: f32, n: f32) -> f32 {
    let mean = az * (n + 1.0) / (n + 2.0);
    let sigma = ((1.0 - az * az).max(0.0) / (n + 2.0)).sqrt();
    if sigma < 1e-12 {
        return mean.max(1e-30).ln();
    }
    let x = 1.7 * mean / sigma;
    if x > 15.0 {
        mean.ln()
    } else if x < -15.0 {
        sigma.ln() + x - 1.7_f32.ln()
    } else {
        (sigma * x.exp().ln_1p() / 1.7).max(1e-30).ln()
    }
}

impl Lafortune {
    /// The mixture for `wo` (above the horizon). Weights, in ln space so that lobe peaks up to
    /// 2^100 neither overflow nor swamp the others' underflow:
    /// - cosine: lum(rho_d), plus pi times the luminance weight of every channel whose exponent is
    ///   0 (that channel's lobe is the constant 1, albedo pi);
    /// - lobe j, channel c: `L_c |v|^n (2 pi / (n + 1)) E[max(0, cos_i)]`, v = (Cx wo.x, Cy wo.y,
    ///   Cz wo.z): the lobe is `|v|^n (a.wi)^n`, a = v / |v|, so this is its exact albedo
    ///   `int f cos_i` up to the estimate of E[cos_i] ([`ln_expected_cos`]). Channels with equal
    ///   (Cx, Cy, Cz, n) share one strategy with the sum of their weights L_c. A lobe with v = 0,
    ///   or with a pointing straight down, is 0 over the upper hemisphere and gets no strategy.
    ///
    /// Then `p_k = (1 - DEFENSIVE_SHARE) w_k / sum w + DEFENSIVE_SHARE / K` over the K strategies,
    /// the cosine strategy always among them (with weight 0 when rho_d = 0 and no channel has
    /// n = 0, it still gets DEFENSIVE_SHARE / K).
    fn mixture(&self, wo: Vec3) -> Mixture {
        let mut mix = Mixture { p_cos: 0.0, lobes: [LobeStrategy::default(); MAX_STRATEGIES], len: 0 };
        let mut ln_w = [f32::NEG_INFINITY; MAX_STRATEGIES];
        let mut cos_weight = lum(self.diffuse);
        for lobe in self.lobes.iter().take(MAX_LOBES) {
            let channel = |c: usize| (lobe.cx[c], lobe.cy[c], lobe.cz[c], lobe.n[c]);
            for c in 0..3 {
                if (0..c).any(|e| channel(e) == channel(c)) {
                    continue; // counted with the first equal channel
                }
                let share: f32 = (c..3).filter(|&e| channel(e) == channel(c)).map(|e| LUMINANCE[e]).sum();
                let (cx, cy, cz, n) = channel(c);
                if n == 0.0 {
                    cos_weight += share * PI;
                    continue;
                }
                let v = Vec3::new(cx * wo.x, cy * wo.y, cz * wo.z);
                let len = v.length();
                if len <= 0.0 || !len.is_finite() || (v.x == 0.0 && v.y == 0.0 && v.z < 0.0) {
                    continue;
                }
                let a = v / len;
                ln_w[mix.len] = n * len.ln() + (TAU / (n + 1.0)).ln() + share.ln() + ln_expected_cos(a.z, n);
                mix.lobes[mix.len] = LobeStrategy { axis: a, n, p: 0.0 };
                mix.len += 1;
            }
        }
        let ln_cos = if cos_weight > 0.0 { cos_weight.ln() } else { f32::NEG_INFINITY };
        if mix.len == 0 {
            // Only the cosine strategy (f is rho_d / pi plus constant channels, or 0).
            mix.p_cos = 1.0;
            return mix;
        }
        let live = mix.len + 1;
        let top = ln_w[..mix.len].iter().copied().fold(ln_cos, f32::max);
        let w_cos = if cos_weight > 0.0 { (ln_cos - top).exp() } else { 0.0 };
        let mut total = w_cos;
        for (l, w) in mix.lobes[..mix.len].iter_mut().zip(&ln_w) {
            l.p = (w - top).exp();
            total += l.p;
        }
        let (scale, floor) = (1.0 - DEFENSIVE_SHARE, DEFENSIVE_SHARE / live as f32);
        mix.p_cos = scale * w_cos / total + floor;
        for l in &mut mix.lobes[..mix.len] {
            l.p = scale * l.p / total + floor;
        }
        mix
    }
}

impl Mixture {
    fn pdf(&self, wi: Vec3) -> f32 {
        let mut p = self.p_cos * cosine_pdf(wi);
        for l in &self.lobes[..self.len] {
            p += l.p * lobe_pdf(l.axis, l.n, wi);
        }
        p
    }
}

impl Bsdf for Lafortune {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        eval_lobes(self.diffuse, &self.lobes, wi, wo)
    }

    /// Lafortune et al. 1997's lobe mixture (`docs/sampling/lafortune.md`): u[2] picks the cosine
    /// strategy or one lobe; lobe samples below the horizon are lost.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if wo.z <= MIN_COS {
            return None;
        }
        let mix = self.mixture(wo);
        let mut probs = [0.0; MAX_STRATEGIES + 1];
        probs[0] = mix.p_cos;
        for k in 0..mix.len {
            probs[k + 1] = mix.lobes[k].p;
        }
        let wi = match pick(u[2], &probs[..mix.len + 1]).0 {
            0 => cosine_hemisphere(u[0], u[1]),
            k => {
                let l = mix.lobes[k - 1];
                lobe_sample(l.axis, l.n, u[0], u[1])
            }
        };
        if !above(wi, wo) {
            return None;
        }
        finish(self, wo, wi, mix.pdf(wi))
    }

    /// The mixture density: `p_cos cos_i / pi + sum_k p_k (n_k + 1)/(2 pi) max(0, a_k.wi)^n_k`
    /// above both horizons, else 0.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        self.mixture(wo).pdf(wi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The shared-square form of a lobe whose signs agree gives the general form's values, bit for
    /// bit (so the batch evaluator's choice of form cannot change a result).
    #[test]
    fn both_forms_of_a_lobe_agree() {
        let lobe = Lobe {
            cx: Vec3::new(-1.11854, -1.11845, -1.11999),
            cy: Vec3::new(-1.05, -1.06, -1.08),
            cz: Vec3::new(1.01272, 1.01469, 1.01942),
            n: Vec3::new(15.87, 111.3, 0.0),
        };
        assert!(lobe.signs_agree());
        assert!(!Lobe { cz: Vec3::new(1.0, -0.5, 1.0), ..lobe }.signs_agree());
        let mut rng = Rng::new(5);
        for _ in 0..20_000 {
            let (wi, wo) = (rng.hemisphere(), rng.hemisphere());
            let (a, b) = (lobe.eval_signs::<true>(wi, wo), lobe.eval_signs::<false>(wi, wo));
            assert_eq!(a.to_array().map(f32::to_bits), b.to_array().map(f32::to_bits), "{wi} {wo}");
            // Near the mirror direction too, where the squares decide.
            let m = Vec3::new(-wo.x, -wo.y, wo.z);
            let (a, b) = (lobe.eval_signs::<true>(m, wo), lobe.eval_signs::<false>(m, wo));
            assert_eq!(a.to_array().map(f32::to_bits), b.to_array().map(f32::to_bits), "{m} {wo}");
        }
    }
    /// The analytic derivatives agree with central differences of the lobe's value, by every
    /// parameter and channel, for isotropic, anisotropic, mixed-sign and |C| > 1 lobes, at random
    /// pairs and near the mirror direction.
    #[test]
    fn the_gradient_is_the_derivative_of_the_value() {
        let lobes = [
            Lobe {
                cx: Vec3::splat(-1.118),
                cy: Vec3::splat(-1.118),
                cz: Vec3::new(1.013, 1.015, 1.019),
                n: Vec3::new(15.87, 111.3, 0.0),
            },
            Lobe {
                cx: Vec3::new(-0.4, 0.3, -0.9),
                cy: Vec3::new(-1.3, -0.2, 0.5),
                cz: Vec3::new(0.8, 1.2, 0.6),
                n: Vec3::new(0.6, 3.0, 40.0),
            },
        ];
        type Get = fn(&mut Lobe) -> &mut Vec3;
        type Of = fn(&LobeGradient, Vec3, Vec3) -> Vec3;
        let params: [(&str, Get, Of); 4] = [
            ("cx", |l| &mut l.cx, |g, i, o| g.per_base * i.x * o.x),
            ("cy", |l| &mut l.cy, |g, i, o| g.per_base * i.y * o.y),
            ("cz", |l| &mut l.cz, |g, i, o| g.per_base * i.z * o.z),
            ("n", |l| &mut l.n, |g, _, _| g.by_n),
        ];
        let mut rng = Rng::new(8);
        let mut checked = 0;
        for lobe in lobes {
            for k in 0..4000 {
                let wo = rng.hemisphere();
                let wi = if k % 2 == 0 {
                    rng.hemisphere()
                } else {
                    (Vec3::new(-wo.x, -wo.y, wo.z) + 0.05 * rng.hemisphere()).normalize()
                };
                let g = lobe.gradient(wi, wo);
                let value = lobe.eval(wi, wo);
                for (name, get, of) in params {
                    for c in 0..3 {
                        let x = get(&mut lobe.clone())[c];
                        // Steps that change the value by about 1%: smaller drown in f32 rounding,
                        // larger in the difference's own error.
                        let q = match name {
                            "cx" => wi.x * wo.x,
                            "cy" => wi.y * wo.y,
                            _ => wi.z * wo.z,
                        };
                        let base = lobe.cx[c] * wi.x * wo.x + lobe.cy[c] * wi.y * wo.y + lobe.cz[c] * wi.z * wo.z;
                        let h = if name == "n" {
                            1e-2 / base.abs().ln().abs().max(1e-2)
                        } else {
                            (1e-2 * base / (lobe.n[c].max(1.0) * q.abs().max(1e-3))).min(0.1 * x.abs().max(0.1))
                        };
                        let at = |dx: f32| {
                            let mut l = lobe;
                            get(&mut l)[c] = x + dx;
                            f64::from(l.eval(wi, wo)[c])
                        };
                        // A clamped lobe at n = 0 jumps from 0^0 = 1 to 0: no derivative there.
                        if name == "n" && x == 0.0 && at(h) == 0.0 {
                            continue;
                        }
                        // At n = 0 the derivative by n is one-sided (n >= 0), here to second order.
                        let numeric = if name == "n" && x == 0.0 {
                            (4.0 * at(h) - 3.0 * at(0.0) - at(2.0 * h)) / (2.0 * f64::from(h))
                        } else {
                            (at(h) - at(-h)) / (2.0 * f64::from(h))
                        };
                        let analytic = f64::from(of(&g, wi, wo)[c]);
                        let tol =
                            2e-3 * numeric.abs() + 1e-5 * (1.0 + f64::from(value[c]) * f64::from(1.0 + lobe.n[c]));
                        assert!(
                            (analytic - numeric).abs() <= tol,
                            "d/d{name}[{c}] at {wi} {wo}: {analytic} against {numeric} (value {})",
                            value[c]
                        );
                        checked += usize::from(numeric.abs() > 1e-3);
                    }
                }
            }
        }
        assert!(checked > 20_000, "only {checked} derivatives were large enough to test");
    }
}
