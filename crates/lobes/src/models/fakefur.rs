//! Goldman's "fake fur": a statistical layer of hairs over any other material (the skin).
//!
//! Citation: D. B. Goldman, 1997, "Fake fur rendering", SIGGRAPH 97, section 3 (eqs. 1-7). With T
//! the hair tangent and N the surface normal:
//! - `f_diffuse = Kd sin(T, wi)`; `f_specular = Ks max(0, sin(T,wi) sin(T,wo) - (T.wi)(T.wo))^p`
//!   (the Kajiya-Kay cone cosine for directions pointing away from the hair).
//! - `kappa = ((T x wi).(T x wo)) / (|T x wi| |T x wo|)`,
//!   `f_dir = (1 + kappa)/2 rho_reflect + (1 - kappa)/2 rho_transmit`.
//! - `f_surface = 1 + rho_surface (smoothstep(cos theta_max, cos theta_min, N.wi) - 1)`.
//! - `alpha_f(w) = 1 - exp(-D A_h g(w))`, `g(w) = sin(w, T) / (w.N)`, `A_h = l (r_base + r_top) / 2`.
//! - `f_hair = f_dir f_surface (f_diffuse + f_specular)`,
//!   `lambda_hair = K_L (1 - s alpha_f(wi)) f_hair`, `lambda_skin = K_L (1 - alpha_f(wi)) f_skin`,
//!   `L = alpha_f(wo) lambda_hair + (1 - alpha_f(wo)) lambda_skin`.
//!
//! # How Goldman's terms become a BRDF
//! Goldman's lambdas are reflected radiances for a light of intensity K_L. The hair terms carry no
//! cosine (Kajiya-Kay's sin(T, wi) plays its part); the skin's shading carries its own cosine,
//! `f_skin = f_skin_brdf cos_i`. The renderer computes `f Li cos_i`, so dividing L by `K_L cos_i`:
//!
//! `f = alpha_f(wo) (1 - s alpha_f(wi)) f_hair / cos_i + (1 - alpha_f(wo)) (1 - alpha_f(wi)) f_skin_brdf`.
//!
//! f cos_i stays bounded at grazing incidence (f itself grows like 1/cos_i, as the hair layer is lit
//! edge-on). With `density` = 0, alpha_f = 0 and f equals the skin exactly.
//! The hair tangent is T tilted toward N by `hair_elevation`: `(cos e, 0, sin e)` locally.
//! Not reciprocal (the diffuse and self-shadowing terms depend on wi alone).

use crate::bsdf::{Bsdf, MIN_COS, Sample, above};
use crate::material::Material;
use crate::math::{exp, exp_m1, pow_cos, smoothstep};
use crate::models::banks::MAX_INTENSITY;
use crate::models::kajiya_kay::fibre_terms;
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::{
    Azimuth, ConeBand, cos_power_width, finish, lum, normalise, pick, uniform_hemisphere, uniform_pdf,
};
use glam::Vec3;
use std::f32::consts::PI;

/// Largest hair density, length or radius accepted (scene units): far beyond any furry surface,
/// small enough that D A_h g stays finite in f32.
pub const MAX_SIZE: f64 = 1e6;

pub const PARAMS: &[Param] = &[
    Param::new("skin", "the material under the hair", Kind::Material, 0.0, 0.0, Default::Preset("skin")),
    Param::new("kd", "hair diffuse coefficient Kd", Kind::Rgb, 0.0, MAX_INTENSITY, Default::Rgb([0.35, 0.22, 0.12])),
    Param::new("ks", "hair specular coefficient Ks", Kind::Rgb, 0.0, MAX_INTENSITY, Default::Rgb([0.25, 0.22, 0.2])),
    Param::new("exponent", "hair specular exponent p", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(20.0)),
    Param::new(
        "rho_reflect",
        "weight of light reflected back toward its side of the hair",
        Kind::Number,
        0.0,
        1.0,
        Default::Number(1.0),
    ),
    Param::new(
        "rho_transmit",
        "weight of light transmitted through to the far side",
        Kind::Number,
        0.0,
        1.0,
        Default::Number(0.4),
    ),
    Param::new(
        "rho_surface",
        "strength of self-shadowing toward grazing light",
        Kind::Number,
        0.0,
        1.0,
        Default::Number(0.7),
    ),
    Param::new(
        "theta_min",
        "light angle from N (degrees) below which the hair is fully lit",
        Kind::Number,
        0.0,
        90.0,
        Default::Number(20.0),
    ),
    Param::new(
        "theta_max",
        "light angle from N (degrees) beyond which shadowing is full (1 - rho_surface)",
        Kind::Number,
        0.0,
        90.0,
        Default::Number(85.0),
    ),
    Param::new("density", "hairs per unit area D", Kind::Number, 0.0, MAX_SIZE, Default::Number(200.0)),
    Param::new("hair_length", "hair length l", Kind::Number, 0.0, MAX_SIZE, Default::Number(1.0)),
    Param::new("radius_base", "hair radius at the root", Kind::Number, 0.0, MAX_SIZE, Default::Number(0.01)),
    Param::new(
        "radius_top",
        "hair radius at the tip (at most radius_base)",
        Kind::Number,
        0.0,
        MAX_SIZE,
        Default::Number(0.005),
    ),
    Param::new(
        "hair_shadow",
        "hair-over-hair shadowing s (the notes fix it at 1/2)",
        Kind::Number,
        0.0,
        1.0,
        Default::Number(0.5),
    ),
    Param::new(
        "hair_elevation",
        "tilt of the hair from T toward N (degrees)",
        Kind::Number,
        0.0,
        90.0,
        Default::Number(0.0),
    ),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "fakefur",
    title: "Goldman fake fur over a skin material",
    citation: "D. B. Goldman, 1997, Fake fur rendering, SIGGRAPH 97, section 3, eqs. 1-7",
    params: PARAMS,
    reciprocity: Reciprocity::NotReciprocal("the hair diffuse and self-shadowing terms depend on wi alone"),
};

#[derive(Debug, Clone, PartialEq)]
pub struct Fakefur {
    /// The material under the hair.
    pub skin: Box<Material>,
    /// The hair layer's parameters.
    pub hair: HairLayer,
    /// The hair sizes the layer's coverage was computed from.
    pub sizes: HairSizes,
}

/// Hair density (per unit area), length and radii: the coverage D A_h of Goldman's opacity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HairSizes {
    pub density: f32,
    pub hair_length: f32,
    pub radius_base: f32,
    pub radius_top: f32,
}

/// The hair layer: everything of the model but the skin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HairLayer {
    pub kd: Vec3,
    pub ks: Vec3,
    pub exponent: f32,
    pub rho_reflect: f32,
    pub rho_transmit: f32,
    pub rho_surface: f32,
    /// cos(theta_max) and cos(theta_min): the smoothstep's edges in cosine space.
    pub cos_theta_max: f32,
    pub cos_theta_min: f32,
    /// D A_h: expected hair cross-section per unit area.
    pub coverage: f32,
    pub hair_shadow: f32,
    /// The hair tangent in the local frame.
    pub hair_tangent: Vec3,
}

impl Fakefur {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        let skin = match f.raw("skin") {
            Some(v) => Material::from_value_at(v, f.origin(), &format!("{}skin", f.prefix()))?,
            None => Material::preset("skin").expect("the `skin` preset exists"),
        };
        let (theta_min, theta_max) = (f.number("theta_min")?, f.number("theta_max")?);
        if theta_min >= theta_max {
            return Err(f.err("theta_max", format!("must exceed theta_min ({theta_min}), found {theta_max}")));
        }
        let (rb, rt) = (f.number("radius_base")?, f.number("radius_top")?);
        if rt > rb {
            return Err(
                f.err("radius_top", format!("hairs taper: radius_top ({rt}) must not exceed radius_base ({rb})"))
            );
        }
        let e = f.number("hair_elevation")?.to_radians();
        let hair = HairLayer {
            kd: f.rgb("kd")?,
            ks: f.rgb("ks")?,
            exponent: f.number("exponent")?,
            rho_reflect: f.number("rho_reflect")?,
            rho_transmit: f.number("rho_transmit")?,
            rho_surface: f.number("rho_surface")?,
            cos_theta_max: theta_max.to_radians().cos(),
            cos_theta_min: theta_min.to_radians().cos(),
            coverage: 0.0,
            hair_shadow: f.number("hair_shadow")?,
            hair_tangent: Vec3::new(e.cos(), 0.0, e.sin()),
        };
        let sizes = HairSizes {
            density: f.number("density")?,
            hair_length: f.number("hair_length")?,
            radius_base: rb,
            radius_top: rt,
        };
        Ok(Fakefur { skin: Box::new(skin), hair: hair.with_coverage(sizes), sizes })
    }
}

impl HairLayer {
    /// Goldman's opacity alpha_f(w) for a direction above the horizon, given sin(w, T):
    /// 1 - exp(-D A_h g(w)) as -expm1(-D A_h g(w)), which keeps the digits of a thin layer's
    /// opacity that 1 - transmittance loses (all of them below 6e-8).
    #[inline(always)]
    pub fn opacity(&self, w: Vec3, sin_t: f32) -> f32 {
        -exp_m1(-self.coverage * sin_t / w.z)
    }

    /// 1 - alpha_f(w) = exp(-D A_h g(w)), computed directly: 1 - opacity would keep only the
    /// digits of a nearly opaque layer that survive rounding alpha_f near 1.
    #[inline(always)]
    pub fn transmittance(&self, w: Vec3, sin_t: f32) -> f32 {
        exp(-self.coverage * sin_t / w.z)
    }
}

impl HairLayer {
    /// The hair layer's part of f and the weight (1 - alpha_f(wo)) (1 - alpha_f(wi)) of the skin:
    /// `f = hair + weight * f_skin`. Zero and zero below either horizon.
    #[inline(always)]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        if !above(wi, wo) {
            return (Vec3::ZERO, 0.0);
        }
        let ft = fibre_terms(self.hair_tangent, wi, wo);
        let (si, so) = (ft.sin_i, ft.sin_o);
        // kappa from the cross products themselves: their dot product equals wi.wo - (T.wi)(T.wo)
        // for unit T, but that form cancels when both directions are near the hair (wi.wo and
        // (T.wi)(T.wo) both near +-1). Undefined (0/0) when either direction runs along the hair,
        // where kappa = 0 weighs reflection and transmission equally.
        let denom = si * so;
        let kappa = if denom > 0.0 { (ft.cross_dot / denom).clamp(-1.0, 1.0) } else { 0.0 };
        let f_dir = 0.5 * (1.0 + kappa) * self.rho_reflect + 0.5 * (1.0 - kappa) * self.rho_transmit;
        // Goldman's 1 + rho_surface (smoothstep - 1) as (1 - rho_surface) + rho_surface smoothstep:
        // the same number without the cancellation that leaves 0 for rho_surface = 1 where the
        // smoothstep is below 6e-8.
        let lit = smoothstep(self.cos_theta_max, self.cos_theta_min, wi.z);
        let f_surface = (1.0 - self.rho_surface) + self.rho_surface * lit;
        let f_hair =
            (self.kd * si + self.ks * pow_cos(ft.cone, ft.one_minus_cone, self.exponent)) * (f_dir * f_surface);
        let (t_i, t_o) = (self.transmittance(wi, si), self.transmittance(wo, so));
        let a_o = self.opacity(wo, so);
        // 1 - s alpha_f(wi) as (1 - s) + s (1 - alpha_f(wi)): no cancellation when s = 1 and the
        // layer is nearly opaque.
        let unshadowed = (1.0 - self.hair_shadow) + self.hair_shadow * t_i;
        (f_hair * (a_o * unshadowed / wi.z), t_o * t_i)
    }
}

/// The sampling mixture for one view (`docs/sampling/fakefur.md`): probabilities of the skin's
/// own sampler, the uniform hemisphere and the hair's mirror-cone band, and the band.
#[derive(Debug, Clone, Copy)]
pub struct FurMixture {
    /// [skin, uniform hemisphere, band].
    pub probs: [f32; 3],
    pub band: Option<ConeBand>,
}

impl HairLayer {
    /// The mixture for `wo` (above the horizon). The skin's share is its weight in Goldman's blend,
    /// 1 - alpha_f(wo); the hair's, alpha_f(wo), is split between the uniform hemisphere (hair
    /// diffuse) and the band (hair specular) in proportion to the integrals over the hemisphere of
    /// f cos_i without the common factors alpha_f(wo) (1 - s alpha_f(wi)) f_dir f_surface:
    /// `lum(Kd) pi^2 / 2` (the integral of sin(T, wi), exact for T in the tangent plane and for
    /// T = N) and `lum(Ks) pi sin(T, wo) cos_power_width(p)` (half of the cone's circle, length
    /// 2 pi sin(T, wo), times its width). With p = 0 the specular term is the constant Ks,
    /// integral 2 pi lum(Ks), and joins the uniform share.
    pub fn mixture(&self, wo: Vec3) -> FurMixture {
        let t = self.hair_tangent;
        let to = t.dot(wo);
        let so = (1.0 - to * to).max(0.0).sqrt();
        let a_o = self.opacity(wo, so);
        let mut a_d = lum(self.kd) * (PI * PI / 2.0);
        let mut a_b = 0.0;
        let band = if self.exponent == 0.0 {
            a_d += lum(self.ks) * 2.0 * PI;
            None
        } else {
            a_b = lum(self.ks) * PI * so * cos_power_width(self.exponent);
            Some(ConeBand::new(t, wo, self.exponent, Azimuth::Uniform, Vec3::Z))
        };
        let hair = a_d + a_b;
        let mut probs =
            if hair > 0.0 { [1.0 - a_o, a_o * a_d / hair, a_o * a_b / hair] } else { [1.0 - a_o, 0.0, 0.0] };
        normalise(&mut probs, 1);
        FurMixture { probs, band }
    }
}

/// A fur layer over a borrowed skin: what [`Fakefur`] evaluates, and what a renderer builds per
/// shading point when the hair's density, length or radii come from textures (a
/// [`HairLayer`] with its own `coverage`), without copying the skin.
#[derive(Debug, Clone, Copy)]
pub struct FurAt<'a> {
    pub skin: &'a Material,
    pub hair: HairLayer,
}

impl Fakefur {
    /// This fur with `hair` in place of its own hair layer (same skin).
    pub fn at(&self, hair: HairLayer) -> FurAt<'_> {
        FurAt { skin: &self.skin, hair }
    }

    fn view(&self) -> FurAt<'_> {
        self.at(self.hair)
    }
}

impl HairLayer {
    /// The layer with the coverage D A_h = D l (r_base + r_top) / 2 of hairs of these sizes (all
    /// non-negative).
    pub fn with_coverage(mut self, s: HairSizes) -> HairLayer {
        self.coverage = s.density * (s.hair_length * (s.radius_base + s.radius_top) / 2.0);
        self
    }
}

impl FurAt<'_> {
    /// The mixture density at `wi` (both directions above the horizon).
    fn mixture_pdf(&self, mix: &FurMixture, wo: Vec3, wi: Vec3) -> f32 {
        let [p_skin, p_u, p_b] = mix.probs;
        let mut p = 0.0;
        if p_skin > 0.0 {
            p += p_skin * self.skin.pdf(wo, wi);
        }
        if p_u > 0.0 {
            p += p_u * uniform_pdf(wi);
        }
        if let (true, Some(band)) = (p_b > 0.0, mix.band) {
            p += p_b * band.pdf(wi);
        }
        p
    }
}

impl Bsdf for FurAt<'_> {
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        let (hair, skin_weight) = self.hair.eval(wi, wo);
        // Skip the skin where the hair hides it completely (and below the horizons).
        if skin_weight > 0.0 { hair + self.skin.eval(wi, wo) * skin_weight } else { hair }
    }

    /// A mixture of the skin's own sampler, the uniform hemisphere and a band around the hair's
    /// mirror cone (`docs/sampling/fakefur.md`). u[2] picks the strategy and, rescaled, becomes the
    /// skin sampler's own third number.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if wo.z <= MIN_COS {
            return None;
        }
        let mix = self.hair.mixture(wo);
        let (k, u2) = pick(u[2], &mix.probs);
        let wi = match (k, mix.band) {
            (0, _) => self.skin.sample(wo, [u[0], u[1], u2])?.wi,
            (2, Some(band)) => band.sample(u[0], u[1]),
            _ => uniform_hemisphere(u[0], u[1]),
        };
        if !above(wi, wo) {
            return None;
        }
        finish(self, wo, wi, self.mixture_pdf(&mix, wo, wi))
    }

    /// `p_skin pdf_skin + p_u / (2 pi) + p_band pdf_band` above both horizons, else 0.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        self.mixture_pdf(&self.hair.mixture(wo), wo, wi)
    }
}

impl Bsdf for Fakefur {
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.view().eval(wi, wo)
    }

    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        self.view().sample(wo, u)
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.view().pdf(wo, wi)
    }
}
