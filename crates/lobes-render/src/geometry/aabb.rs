//! Axis-aligned bounding boxes and the ray-slab test.

use glam::{Affine3A, Vec3, Vec3A};

/// An axis-aligned box; empty when `min > max` in some axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3A,
    pub max: Vec3A,
}

impl Default for Aabb {
    fn default() -> Aabb {
        Aabb::EMPTY
    }
}

/// A ray prepared for slab tests: origin and per-axis reciprocal direction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlabRay {
    pub o: Vec3A,
    pub inv_d: Vec3A,
}

impl SlabRay {
    pub fn new(o: Vec3A, d: Vec3A) -> SlabRay {
        // A zero direction component gives an infinite reciprocal, and 0 * inf (an origin
        // exactly on a slab plane) would be NaN; clamping to the largest finite value keeps
        // that product 0 and every other one of the right sign.
        let inv_d = (Vec3A::ONE / d).clamp(Vec3A::splat(-f32::MAX), Vec3A::splat(f32::MAX));
        SlabRay { o, inv_d }
    }
}

/// Widening of a box's exit distance to absorb the rounding of the slab computation
/// (1 + 2 gamma_3 with gamma_n = n eps / (1 - n eps), Pharr, Jakob and Humphreys, "Physically
/// Based Rendering", 3rd ed., sec. 3.9.2), so that boxes touched by a ray are never culled.
pub(crate) const EXIT_WIDEN: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

impl Aabb {
    pub const EMPTY: Aabb = Aabb { min: Vec3A::splat(f32::INFINITY), max: Vec3A::splat(f32::NEG_INFINITY) };

    pub fn new(min: Vec3, max: Vec3) -> Aabb {
        Aabb { min: min.into(), max: max.into() }
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    pub fn grow(&mut self, p: Vec3A) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    pub fn centroid(&self) -> Vec3A {
        0.5 * (self.min + self.max)
    }

    /// Half the surface area (the SAH's measure); 0 for an empty box.
    pub fn half_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.max - self.min;
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    /// The box around this box's eight corners carried by `m`, widened by the rounding of the
    /// transform so that it contains every transformed point of the box.
    pub fn transformed(&self, m: &Affine3A) -> Aabb {
        if self.is_empty() {
            return Aabb::EMPTY;
        }
        let mut out = Aabb::EMPTY;
        for i in 0..8 {
            let c = Vec3A::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            );
            out.grow(m.transform_point3a(c));
        }
        // Each transformed coordinate is off by at most a few ulps of its magnitude
        // (2^-20 is about 8 ulps, as in the hit-point error bounds).
        let pad = (out.min.abs().max(out.max.abs())) * (1.0 / 1048576.0);
        Aabb { min: out.min - pad, max: out.max + pad }
    }

    /// The entry distance of the ray into the box if it meets it in [0, `t_max`).
    #[inline(always)]
    pub(crate) fn hit(&self, ray: &SlabRay, t_max: f32) -> Option<f32> {
        let t0 = (self.min - ray.o) * ray.inv_d;
        let t1 = (self.max - ray.o) * ray.inv_d;
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element() * EXIT_WIDEN;
        (near <= far && near < t_max).then_some(near)
    }
}
