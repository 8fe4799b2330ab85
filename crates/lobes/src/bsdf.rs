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
//! - Models whose published form is a reflected intensity with the cosine already folded in
//!   (Banks, Kajiya-Kay, Goldman's fur) document in their own files how that form becomes f.

use glam::Vec3;

/// A reflectance model in the local shading frame (see the module docs for the contract).
pub trait Bsdf {
    /// f(wi, wo) per RGB channel, without the cosine; 0 below either horizon.
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3;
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
