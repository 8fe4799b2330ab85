//! Rays, hit records and the scene's geometry: shapes placed by affine transforms.
//!
//! Every shape is defined in its own object space and placed in the world by an affine
//! transform. A ray is intersected in object space (its direction is transformed, not
//! renormalised, so the hit distance `t` is the same in both spaces); the hit is carried back to
//! world space with normals transformed by the inverse transpose.

mod sphere;

use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A, Vec4};

/// A ray `o + t d`, `d` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
}

/// A ray's first intersection with a surface, in world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f32,
    /// World position.
    pub p: Vec3,
    /// Unit geometric normal, facing the shape's outside (the side the normal of the shape's
    /// parameterisation points to).
    pub ng: Vec3,
    /// Unit shading normal (interpolated for meshes), on the same side as `ng`.
    pub n: Vec3,
    /// Surface parameters.
    pub uv: Vec2,
    /// dp/du in world space (not normalised); zero where the parameterisation degenerates.
    pub dpdu: Vec3,
    /// The interpolated per-vertex tangent of a mesh (xyz world, w handedness), if it has one.
    pub vertex_tangent: Option<Vec4>,
    /// The hit point in the shape's object space.
    pub p_object: Vec3,
    /// Index of the instance that was hit.
    pub instance: u32,
}

/// A shape in its own object space.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Sphere of `radius` about the origin, parameterised as Mitsuba's: u = phi / 2 pi with phi
    /// the azimuth about +z measured from +x, v = theta / pi from +z; dp/du is azimuthal.
    Sphere { radius: f32 },
}

/// A shape placed in the world.
#[derive(Debug, Clone)]
pub struct Instance {
    pub shape: Shape,
    pub to_world: Affine3A,
    to_object: Affine3A,
    /// Inverse transpose of the linear part, for normals.
    normal_to_world: Mat3A,
}

impl Instance {
    /// Places `shape` with `to_world`, which must be invertible (checked by the scene reader).
    pub fn new(shape: Shape, to_world: Affine3A) -> Instance {
        let to_object = to_world.inverse();
        Instance { shape, to_world, to_object, normal_to_world: to_object.matrix3.transpose() }
    }

    /// The transformed ray's intersection in (`t_min`, `t_max`), in world space.
    fn intersect(&self, ray: &Ray, t_max: f32, instance: u32) -> Option<Hit> {
        let o = self.to_object.transform_point3a(Vec3A::from(ray.o));
        let d = self.to_object.transform_vector3a(Vec3A::from(ray.d));
        let local = match &self.shape {
            Shape::Sphere { radius } => sphere::intersect(*radius, o.into(), d.into(), t_max)?,
        };
        let ng = Vec3::from(self.normal_to_world * Vec3A::from(local.n)).normalize();
        Some(Hit {
            t: local.t,
            p: ray.o + ray.d * local.t,
            ng,
            n: ng,
            uv: local.uv,
            dpdu: self.to_world.transform_vector3(local.dpdu),
            vertex_tangent: None,
            p_object: local.p,
            instance,
        })
    }
}

/// An intersection in object space, before it is carried to the world.
#[derive(Debug, Clone, Copy)]
struct LocalHit {
    t: f32,
    p: Vec3,
    /// Outward normal (need not be unit length).
    n: Vec3,
    uv: Vec2,
    dpdu: Vec3,
}

/// All shapes of a scene.
#[derive(Debug, Clone, Default)]
pub struct Geometry {
    instances: Vec<Instance>,
}

impl Geometry {
    pub fn new(instances: Vec<Instance>) -> Geometry {
        Geometry { instances }
    }

    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    /// The nearest hit along `ray` closer than `t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for (i, inst) in self.instances.iter().enumerate() {
            let limit = best.map_or(t_max, |h| h.t);
            if let Some(h) = inst.intersect(ray, limit, i as u32) {
                best = Some(h);
            }
        }
        best
    }

    /// Whether anything lies along `ray` closer than `t_max`.
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        self.instances.iter().enumerate().any(|(i, inst)| inst.intersect(ray, t_max, i as u32).is_some())
    }
}

impl Hit {
    /// A ray leaving the surface toward `d` (unit), its origin pushed off the surface along the
    /// geometric normal, to the side `d` leaves on, so that it does not hit the surface it
    /// starts on through rounding. The push scales with the point's magnitude: f32 positions
    /// carry a relative error of about 2^-23 per operation, and the intersection routines do
    /// a few dozen, hence 2^-17 (about 8e-6) relative, with a floor for points near the origin.
    pub fn spawn(&self, d: Vec3) -> Ray {
        let scale = self.p.abs().max_element().max(1.0);
        let offset = self.ng * (scale * SPAWN_EPSILON);
        let o = if d.dot(self.ng) >= 0.0 { self.p + offset } else { self.p - offset };
        Ray { o, d }
    }
}

/// Relative offset of a spawned ray's origin (see [`Hit::spawn`]).
const SPAWN_EPSILON: f32 = 1.0 / 131072.0;
