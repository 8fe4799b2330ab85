//! Ray-rectangle intersection in object space: |x| <= width / 2, |y| <= height / 2 in z = 0,
//! normal +z, uv = (x / width + 1/2, y / height + 1/2) as Mitsuba 3's `rectangle`.

use super::LocalHit;
use glam::{Vec2, Vec3};

/// The intersection distance of `o + t d` with the rectangle, for 0 < t < t_max. A ray in its
/// plane (d.z = 0) misses it.
#[inline(always)]
pub(super) fn hit_t(width: f32, height: f32, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
    let t = -o.z / d.z;
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    let x = o.x + t * d.x;
    let y = o.y + t * d.y;
    (x.abs() <= 0.5 * width && y.abs() <= 0.5 * height).then_some(t)
}

/// The surface data of the hit at distance `t`.
pub(super) fn local_hit(width: f32, height: f32, o: Vec3, d: Vec3, t: f32) -> LocalHit {
    // z = 0 exactly, as on the disc (bound 0).
    let p = super::disc::surface_point(o, d, t);
    // The clamp only absorbs the rounding of the division at the edges.
    let uv = Vec2::new((p.x / width + 0.5).clamp(0.0, 1.0), (p.y / height + 0.5).clamp(0.0, 1.0));
    LocalHit { p, p_error: 0.0, n: Vec3::Z, ns: None, uv, dpdu: dpdu(width), tangent: None }
}

/// dp/du on the rectangle: (width, 0, 0).
#[inline(always)]
pub(super) fn dpdu(width: f32) -> Vec3 {
    Vec3::new(width, 0.0, 0.0)
}
