//! Watertight ray-triangle intersection (Woop, Benthin and Wald, "Watertight ray/triangle
//! intersection", JCGT 2(1), 2013).
//!
//! The ray is turned into a shear frame in which it runs along +z from the origin; the
//! triangle's vertices are carried into that frame and the edge functions evaluated in 2D.
//! A point on an edge shared by two triangles gives the same edge function (up to sign) in
//! both, so a ray through an edge or vertex hits at least one of the triangles around it:
//! no cracks. Edge functions that come out exactly 0 are recomputed in f64, as the paper
//! prescribes, so that the sign decision is exact there too.

use glam::{BVec4A, Vec3, Vec3A, Vec4};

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

    /// The nearest hit at 0 < t < `t_max` among the first `lanes` (1 to 4) triangles of `tri`:
    /// (lane, t, b1, b2) with b1, b2 the barycentric weights of vertices 1 and 2. The four
    /// triangles are tested at once, each lane by the same operations in the same order as the
    /// paper's single-triangle test; of hits at the same distance the lowest lane wins.
    #[inline(always)]
    pub fn hit4(&self, tri: &Tri4, lanes: usize, t_max: f32) -> Option<(usize, f32, f32, f32)> {
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let rel = |v: &[Vec4; 3], k: usize| v[k] - Vec4::splat(self.o[k]);
        let (sx, sy, sz) = (Vec4::splat(self.sx), Vec4::splat(self.sy), Vec4::splat(self.sz));
        let [a, b, c] = &tri.v;
        let (a_z, b_z, c_z) = (rel(a, kz), rel(b, kz), rel(c, kz));
        let ax = rel(a, kx) - sx * a_z;
        let ay = rel(a, ky) - sy * a_z;
        let bx = rel(b, kx) - sx * b_z;
        let by = rel(b, ky) - sy * b_z;
        let cx = rel(c, kx) - sx * c_z;
        let cy = rel(c, ky) - sy * c_z;
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        let zero = u.cmpeq(Vec4::ZERO) | v.cmpeq(Vec4::ZERO) | w.cmpeq(Vec4::ZERO);
        if zero.any() {
            // An edge function that rounds to exactly 0 is recomputed in f64, where the products
            // of f32 values are exact, so the sign decision on a shared edge is exact.
            let f = |x0: Vec4, y0: Vec4, x1: Vec4, y1: Vec4, k: usize| {
                (f64::from(x0[k]) * f64::from(y1[k]) - f64::from(y0[k]) * f64::from(x1[k])) as f32
            };
            for k in (0..4).filter(|&k| zero.test(k)) {
                u[k] = f(cx, cy, bx, by, k);
                v[k] = f(ax, ay, cx, cy, k);
                w[k] = f(bx, by, ax, ay, k);
            }
        }
        let negative = u.cmplt(Vec4::ZERO) | v.cmplt(Vec4::ZERO) | w.cmplt(Vec4::ZERO);
        let positive = u.cmpgt(Vec4::ZERO) | v.cmpgt(Vec4::ZERO) | w.cmpgt(Vec4::ZERO);
        let det = u + v + w;
        let t_scaled = u * (sz * a_z) + v * (sz * b_z) + w * (sz * c_z);
        // t = t_scaled / det lies in (0, t_max): compared without dividing, signs following det's.
        let limit = Vec4::splat(t_max) * det;
        let behind_neg = det.cmplt(Vec4::ZERO) & (t_scaled.cmpge(Vec4::ZERO) | t_scaled.cmplt(limit));
        let behind_pos = det.cmpgt(Vec4::ZERO) & (t_scaled.cmple(Vec4::ZERO) | t_scaled.cmpgt(limit));
        let inv = Vec4::ONE / det;
        let t = t_scaled * inv;
        let hit = BVec4A::from(LANE_USED[lanes])
            & !(negative & positive)
            & det.cmpne(Vec4::ZERO)
            & !behind_neg
            & !behind_pos
            & t.cmpgt(Vec4::ZERO)
            & t.cmplt(Vec4::splat(t_max));
        if !hit.any() {
            return None;
        }
        let ts = Vec4::select(hit, t, Vec4::INFINITY);
        let nearest = ts.min_element();
        let k = (0..4).find(|&k| ts[k] == nearest)?;
        Some((k, t[k], v[k] * inv[k], w[k] * inv[k]))
    }
}

/// Which of a packet's lanes hold triangles, by how many do (0 to 4).
const LANE_USED: [[bool; 4]; 5] = [
    [false, false, false, false],
    [true, false, false, false],
    [true, true, false, false],
    [true, true, true, false],
    [true, true, true, true],
];

/// Four triangles as lanes, for [`ShearRay::hit4`]: `v[i][axis]` holds vertex `i`'s coordinate
/// along `axis` for each triangle. 144 bytes against 192 for four `[Vec3A; 3]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Tri4 {
    v: [[Vec4; 3]; 3],
}

impl Tri4 {
    /// The packet of up to four triangles (vertices 0, 1, 2 each); unused lanes repeat the first.
    pub fn new(tris: &[[Vec3A; 3]]) -> Tri4 {
        let lane = |k: usize| tris.get(k).unwrap_or(&tris[0]);
        Tri4 {
            v: std::array::from_fn(|i| {
                std::array::from_fn(|a| Vec4::from_array(std::array::from_fn(|k| lane(k)[i][a])))
            }),
        }
    }
}

/// The triangle's (unnormalised) geometric normal in winding order.
pub(super) fn normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
    (p1 - p0).cross(p2 - p0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lobes::rng::Rng;

    fn v(x: f32, y: f32, z: f32) -> Vec3A {
        Vec3A::new(x, y, z)
    }

    /// The unit square in z = 0 as two triangles sharing the diagonal from (1, 0) to (0, 1).
    fn square() -> [[Vec3A; 3]; 2] {
        [[v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)], [v(1.0, 0.0, 0.0), v(1.0, 1.0, 0.0), v(0.0, 1.0, 0.0)]]
    }

    #[test]
    fn a_hit_by_hand() {
        // Straight down from 2 above (0.25, 0.5): t = 2, weights 0.25 (vertex 1) and 0.5 (vertex 2).
        let ray = ShearRay::new(v(0.25, 0.5, 2.0), v(0.0, 0.0, -1.0));
        assert_eq!(ray.hit4(&Tri4::new(&square()[..1]), 1, 10.0), Some((0, 2.0, 0.25, 0.5)));
        // From below, the back of the triangle is hit as well; t_max excludes it at and below 2.
        let ray = ShearRay::new(v(0.25, 0.5, -2.0), v(0.0, 0.0, 1.0));
        assert_eq!(ray.hit4(&Tri4::new(&square()[..1]), 1, 10.0), Some((0, 2.0, 0.25, 0.5)));
        assert_eq!(ray.hit4(&Tri4::new(&square()[..1]), 1, 2.0), None);
        // Away from the triangle, and leaving it behind.
        assert_eq!(
            ShearRay::new(v(0.75, 0.75, 2.0), v(0.0, 0.0, -1.0)).hit4(&Tri4::new(&square()[..1]), 1, 10.0),
            None
        );
        assert_eq!(ShearRay::new(v(0.25, 0.5, 2.0), v(0.0, 0.0, 1.0)).hit4(&Tri4::new(&square()[..1]), 1, 10.0), None);
    }

    #[test]
    fn the_nearest_used_lane_wins() {
        let [a, b] = square();
        let up = |t: &[Vec3A; 3], z: f32| t.map(|p| p + v(0.0, 0.0, z));
        // Three copies of the first triangle at heights 0, 1 and 0.5, and the second beside them.
        let packet = Tri4::new(&[a, up(&a, 1.0), up(&a, 0.5), b]);
        let ray = ShearRay::new(v(0.2, 0.2, 3.0), v(0.0, 0.0, -1.0));
        // The distance to within its rounding (t_scaled / det, a few ulps).
        let lane_and_t = |lanes: usize, t_max: f32| ray.hit4(&packet, lanes, t_max).map(|h| (h.0, (h.1 * 1e5).round()));
        assert_eq!(lane_and_t(4, 10.0), Some((1, 2e5)));
        assert_eq!(lane_and_t(1, 10.0), Some((0, 3e5)));
        assert_eq!(lane_and_t(4, 2.6), Some((1, 2e5)));
        // The limit is strict: the hit at 2 is not below 2.
        assert_eq!(lane_and_t(4, 2.0), None);
        assert_eq!(lane_and_t(1, 2.9), None);
        // Equal distances: the lower lane.
        let packet = Tri4::new(&[b, a, a, a]);
        assert_eq!(ray.hit4(&packet, 4, 10.0).map(|h| h.0), Some(1));
        // Unused lanes are never hit.
        assert_eq!(ray.hit4(&packet, 1, 10.0), None);
    }

    /// Rays through the shared diagonal, at every slant, hit at least one of the two triangles:
    /// no ray slips through the crack. One in ten runs straight down through a point of the
    /// diagonal, where an edge function is exactly 0 (decided by the f64 recomputation).
    #[test]
    fn rays_through_shared_edges_do_not_slip_through() {
        let packet = Tri4::new(&square());
        let mut rng = Rng::new(3);
        for i in 0..20_000 {
            let (s, d) = if i % 10 == 0 {
                ((1 + i / 10 % 7) as f32 / 8.0, v(0.0, 0.0, -1.0))
            } else {
                (rng.uniform(), v(rng.uniform() - 0.5, rng.uniform() - 0.5, -1.0).normalize())
            };
            let on_edge = v(1.0 - s, s, 0.0);
            let o = on_edge - d * (1.0 + rng.uniform());
            let hit = ShearRay::new(o, d).hit4(&packet, 2, f32::INFINITY);
            assert!(hit.is_some(), "a ray through ({}, {}) on the diagonal missed both", 1.0 - s, s);
        }
    }
}
