//! Ray-sphere intersection in object space.

use super::{LocalHit, REL_ERROR};
use glam::{Vec2, Vec3};
use lobes::math::atan2;
use std::f32::consts::PI;

/// The nearest intersection distance of `o + t d` (d not necessarily unit) with the sphere of
/// `radius` about the origin, for 0 < t < t_max. The discriminant is formed from the distance
/// of the centre to the ray's line (Haines et al., "Precision improvements for ray/sphere
/// intersection", Ray Tracing Gems 2019, ch. 7), which keeps its precision for distant
/// spheres; the near root is c / q, which does not cancel.
#[inline(always)]
pub(super) fn hit_t(radius: f32, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
    let a = d.length_squared();
    let b = -o.dot(d);
    let r2 = radius * radius;
    let l = o + d * (b / a);
    let disc = a * (r2 - l.length_squared());
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let c = o.length_squared() - r2;
    let q = b + b.signum() * disc.sqrt();
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
    let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
    let t = if t0 > 0.0 { t0 } else { t1 };
    (t > 0.0 && t < t_max).then_some(t)
}

/// The hit point at distance `t`, projected back onto the sphere: o + t d is off by rounding, and
/// everything derived from it (uv, normal, the spawn offset) is cleaner exactly on the surface.
/// It is also the outward normal (not unit: its length is the radius).
#[inline(always)]
pub(super) fn surface_point(radius: f32, o: Vec3, d: Vec3, t: f32) -> Vec3 {
    let p = o + d * t;
    p * (radius / p.length())
}

/// dp/du at a point `p` of the sphere: azimuthal, 2 pi (-y, x, 0).
#[inline(always)]
pub(super) fn dpdu(p: Vec3) -> Vec3 {
    Vec3::new(-p.y, p.x, 0.0) * (2.0 * PI)
}

/// The rounding-error bound of [`surface_point`].
#[inline(always)]
pub(super) fn p_error(radius: f32) -> f32 {
    REL_ERROR * radius
}

/// The surface data of the hit at distance `t`.
#[inline(always)]
pub(super) fn local_hit(radius: f32, o: Vec3, d: Vec3, t: f32) -> LocalHit {
    let p = surface_point(radius, o, d, t);
    // The polynomial atan2 (within 3e-7) instead of libm's atan2 and acos: theta as
    // atan2(rho, z) keeps its precision near the poles, and the whole hit vectorises.
    let phi = atan2(p.y, p.x);
    let phi = if phi < 0.0 { phi + 2.0 * PI } else { phi };
    let theta = atan2((p.x * p.x + p.y * p.y).sqrt(), p.z);
    let uv = Vec2::new(phi / (2.0 * PI), theta / PI);
    LocalHit { p, p_error: p_error(radius), n: p, ns: None, uv, dpdu: dpdu(p), tangent: None }
}
