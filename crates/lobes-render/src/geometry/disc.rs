//! Ray-disc intersection in object space: the disc rho <= radius in z = 0, normal +z,
//! parameterised as Mitsuba 3's `disk`: u = rho / radius (radial), v = phi / 2 pi.

use super::LocalHit;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// The intersection distance of `o + t d` with the disc, for 0 < t < t_max. A ray in the
/// disc's plane (d.z = 0) misses it.
#[inline(always)]
pub(super) fn hit_t(radius: f32, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
    let t = -o.z / d.z;
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    let x = o.x + t * d.x;
    let y = o.y + t * d.y;
    (x * x + y * y <= radius * radius).then_some(t)
}

/// The hit point at distance `t`, at z = 0 exactly: the rounding of x and y moves the point
/// within the plane only, which cannot put a spawned ray on the wrong side, so the object-space
/// error bound is 0.
#[inline(always)]
pub(super) fn surface_point(o: Vec3, d: Vec3, t: f32) -> Vec3 {
    Vec3::new(o.x + t * d.x, o.y + t * d.y, 0.0)
}

/// dp/du at a point `p` of the disc: radial, radius (cos phi, sin phi, 0). The radial direction is
/// undefined at the centre; +x there, as in Mitsuba.
#[inline(always)]
pub(super) fn dpdu(radius: f32, p: Vec3) -> Vec3 {
    let rho = p.x.hypot(p.y);
    let (cos_phi, sin_phi) = if rho > 0.0 { (p.x / rho, p.y / rho) } else { (1.0, 0.0) };
    Vec3::new(cos_phi, sin_phi, 0.0) * radius
}

/// The surface data of the hit at distance `t`.
pub(super) fn local_hit(radius: f32, o: Vec3, d: Vec3, t: f32) -> LocalHit {
    let p = surface_point(o, d, t);
    let rho = p.x.hypot(p.y);
    let mut phi = lobes::math::atan2(p.y, p.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let uv = Vec2::new((rho / radius).min(1.0), phi / (2.0 * PI));
    LocalHit { p, p_error: 0.0, n: Vec3::Z, ns: None, uv, dpdu: dpdu(radius, p), tangent: None }
}
