//! The one interface every model implements, and its frame contract.
//!
//! # Frame contract (stated once, here)
//! - Directions are unit vectors in the local shading frame: x = tangent T, y = bitangent
//!   B = N x T, z = normal N.
//! - `wi` points from the surface toward the light, `wo` from the surface toward the viewer; both
//!   point away from the surface. `cos_i = wi.z`, `cos_o = wo.z`.
//! - [`Bsdf::eval`] returns the BRDF value f(wi, wo) per RGB channel, in 1/sr, WITHOUT the cosine:
//!   a renderer integrates `f * Li * cos_i`. It is exactly 0 when `cos_i <= 0` or `cos_o <= 0`
//!   (these models only reflect), and it is finite and non-negative everywhere else.
//! - Directions within [`MIN_COS`] of the horizon count as below it (f = 0): there `f32` cannot
//!   hold these models' values (powers of h.z underflow, 1/cos overflows), and the band they
//!   cover, 2 pi MIN_COS sr, carries no measurable energy.
//! - [`Bsdf::sample`] draws `wi` for a given `wo` from three uniform numbers in [0, 1) and returns
//!   `wi`, `weight = f(wi, wo) cos_i / pdf` and `pdf`, the density of `wi` in solid angle (1/sr).
//!   A sample that lands below the horizon (or within [`MIN_COS`] of it) is lost: `sample` returns
//!   `None`, and [`Bsdf::pdf`] is 0 there, so the pdf integrates to 1 minus the chance of a loss.
//! - [`Bsdf::pdf`]`(wo, wi)` is that same density, consistent with `sample` and positive wherever
//!   f is.
//! - Models whose published form is a reflected intensity with the cosine already folded in
//!   (Banks, Kajiya-Kay, Goldman's fur) document in their own files how that form becomes f.

use glam::Vec3;

/// A direction drawn by [`Bsdf::sample`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The incident direction, toward the light, local frame.
    pub wi: Vec3,
    /// f(wi, wo) cos_i / pdf, per RGB channel.
    pub weight: Vec3,
    /// Solid-angle density of `wi` (1/sr).
    pub pdf: f32,
}

/// A reflectance model in the local shading frame (see the module docs for the contract).
pub trait Bsdf {
    /// f(wi, wo) per RGB channel, without the cosine; 0 below either horizon.
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3;

    /// Draws an incident direction for the outgoing `wo` from `u` in [0, 1)^3; `None` when the
    /// sample is lost (below the horizon) or `wo` is below the horizon.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample>;

    /// The solid-angle density with which [`Bsdf::sample`] draws `wi` given `wo`.
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32;
}

/// A cosine-distributed direction on the upper hemisphere (Malley's method: a uniform point on
/// the unit disc, concentric mapping of Shirley & Chiu 1997, lifted to the hemisphere).
#[inline(always)]
pub fn cosine_hemisphere(u1: f32, u2: f32) -> Vec3 {
    let (a, b) = (2.0 * u1 - 1.0, 2.0 * u2 - 1.0);
    // The polar angle in turns: pi/4 (b/a) is (b/a)/8 of a turn.
    let (r, turns) = if a == 0.0 && b == 0.0 {
        (0.0, 0.0)
    } else if a.abs() > b.abs() {
        (a, 0.125 * (b / a))
    } else {
        (b, 0.25 - 0.125 * (a / b))
    };
    let (s, c) = crate::math::sin_cos_turns(turns);
    let (x, y) = (r * c, r * s);
    Vec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt())
}

/// The density of [`cosine_hemisphere`]: cos_i / pi above the horizon band, else 0.
#[inline(always)]
pub fn cosine_pdf(wi: Vec3) -> f32 {
    if wi.z > MIN_COS { wi.z * std::f32::consts::FRAC_1_PI } else { 0.0 }
}

/// The half vector `normalize(wi + wo)`; `None` when wi = -wo (no half vector exists).
#[inline(always)]
pub fn half_vector(wi: Vec3, wo: Vec3) -> Option<Vec3> {
    let h = wi + wo;
    let l2 = h.length_squared();
    // Opposite directions cancel to (near) zero; such pairs are below a horizon anyway.
    if l2 > 1e-20 { Some(h / l2.sqrt()) } else { None }
}

/// Smallest cosine to the normal that counts as above the horizon (see the module docs).
pub const MIN_COS: f32 = 1e-8;

/// Both directions above the horizon.
#[inline(always)]
pub fn above(wi: Vec3, wo: Vec3) -> bool {
    wi.z > MIN_COS && wo.z > MIN_COS
}
