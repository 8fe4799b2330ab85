//! Watertight ray-triangle intersection (Woop, Benthin and Wald, "Watertight ray/triangle
//! intersection", JCGT 2(1), 2013).
//!
//! The ray is turned into a shear frame in which it runs along +z from the origin; the
//! triangle's vertices are carried into that frame and the edge functions evaluated in 2D.
//! A point on an edge shared by two triangles gives the same edge function (up to sign) in
//! both, so a ray through an edge or vertex hits at least one of the triangles around it:
//! no cracks. Edge functions that come out exactly 0 are recomputed in f64, as the paper
//! prescribes, so that the sign decision is exact there too.

use glam::{Vec3, Vec3A};

/// A ray prepared for many triangle tests.
#[derive(Debug, Clone, Copy)]
pub(super) struct ShearRay {
    o: Vec3A,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl ShearRay {
    pub fn new(o: Vec3A, d: Vec3A) -> ShearRay {
        // The dominant axis becomes z; swapping x and y when d_z < 0 keeps the winding.
        let kz = d.abs().max_position();
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        ShearRay { o, kx, ky, kz, sx: d[kx] / d[kz], sy: d[ky] / d[kz], sz: 1.0 / d[kz] }
    }

    /// The hit of the triangle (`v0`, `v1`, `v2`) at 0 < t < t_max: (t, b1, b2) with b1, b2
    /// the barycentric weights of `v1` and `v2`.
    #[inline(always)]
    pub fn hit(&self, v: &[Vec3A; 3], t_max: f32) -> Option<(f32, f32, f32)> {
        let a = v[0] - self.o;
        let b = v[1] - self.o;
        let c = v[2] - self.o;
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v_ = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v_ == 0.0 || w == 0.0 {
            let f = |x0: f32, y0: f32, x1: f32, y1: f32| {
                (f64::from(x0) * f64::from(y1) - f64::from(y0) * f64::from(x1)) as f32
            };
            u = f(cx, cy, bx, by);
            v_ = f(ax, ay, cx, cy);
            w = f(bx, by, ax, ay);
        }
        if (u < 0.0 || v_ < 0.0 || w < 0.0) && (u > 0.0 || v_ > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v_ + w;
        if det == 0.0 {
            return None;
        }
        let az = self.sz * a[kz];
        let bz = self.sz * b[kz];
        let cz = self.sz * c[kz];
        let t_scaled = u * az + v_ * bz + w * cz;
        // t = t_scaled / det, compared without dividing (signs follow det's).
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
            return None;
        }
        let inv = 1.0 / det;
        let t = t_scaled * inv;
        (t > 0.0 && t < t_max).then_some((t, v_ * inv, w * inv))
    }
}

/// The triangle's (unnormalised) geometric normal in winding order.
pub(super) fn normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
    (p1 - p0).cross(p2 - p0)
}
