//! Ray-cylinder intersection in object space: the open tube x^2 + y^2 = radius^2 for
//! 0 <= z <= height (no caps), normal outward, uv = (phi / 2 pi, z / height) as Mitsuba 3's
//! `cylinder`, dp/du azimuthal.

use super::{LocalHit, REL_ERROR};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// The nearest intersection distance of `o + t d` with the tube, for 0 < t < t_max. The
/// quadratic in the xy-plane is solved as the sphere's (distance of the axis to the ray's
/// line, non-cancelling root); a ray parallel to the axis misses the tube.
#[inline]
pub(super) fn hit_t(radius: f32, height: f32, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
    let (ox, oy, dx, dy) = (o.x, o.y, d.x, d.y);
    let a = dx * dx + dy * dy;
    if a.is_nan() || a <= 0.0 {
        return None;
    }
    let b = -(ox * dx + oy * dy);
    let r2 = radius * radius;
    let (lx, ly) = (ox + dx * (b / a), oy + dy * (b / a));
    let disc = a * (r2 - (lx * lx + ly * ly));
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let c = ox * ox + oy * oy - r2;
    let q = b + b.signum() * disc.sqrt();
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
    let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
    [t0, t1].into_iter().find(|&t| {
        let z = o.z + t * d.z;
        t > 0.0 && t < t_max && (0.0..=height).contains(&z)
    })
}

/// The surface data of the hit at distance `t`.
pub(super) fn local_hit(radius: f32, height: f32, o: Vec3, d: Vec3, t: f32) -> LocalHit {
    let p = o + d * t;
    // Back onto the tube (radially) and into its z range (the clamp absorbs rounding at the
    // rims), as for the sphere.
    let s = radius / p.x.hypot(p.y);
    let p = Vec3::new(p.x * s, p.y * s, p.z.clamp(0.0, height));
    let mut phi = p.y.atan2(p.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let uv = Vec2::new(phi / (2.0 * PI), p.z / height);
    let dpdu = Vec3::new(-p.y, p.x, 0.0) * (2.0 * PI);
    LocalHit { p, p_error: REL_ERROR * radius, n: Vec3::new(p.x, p.y, 0.0), ns: None, uv, dpdu, tangent: None }
}
