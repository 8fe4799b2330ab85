//! Rays, hit records and the scene's geometry: shapes placed by affine transforms.
//!
//! Every shape is defined in its own object space and placed in the world by an affine
//! transform. A ray is intersected in object space (its direction is transformed, not
//! renormalised, so the hit distance `t` is the same in both spaces); the hit is carried back to
//! world space with normals transformed by the inverse transpose. Meshes are intersected in
//! object space too, so one [`MeshAccel`] (triangles and BVH) can be placed many times.
//!
//! # Shapes and their parameterisations
//!
//! | shape | object space | normal `ng` | uv | dp/du |
//! |---|---|---|---|---|
//! | [`Shape::Sphere`] | centre at the origin | outward | (phi / 2 pi, theta / pi), theta from +z | azimuthal, 2 pi (-y, x, 0) |
//! | [`Shape::Disc`] | z = 0, rho <= radius | +z | (rho / radius, phi / 2 pi) (Mitsuba's `disk`) | radial, radius (cos phi, sin phi, 0); +x at the centre |
//! | [`Shape::Quad`] | z = 0, centred, \|x\| <= w/2, \|y\| <= h/2 | +z | (x / w + 1/2, y / h + 1/2) (Mitsuba's `rectangle`) | (w, 0, 0) |
//! | [`Shape::Cylinder`] | axis +z, 0 <= z <= height, open | outward | (phi / 2 pi, z / height) (Mitsuba's `cylinder`) | azimuthal, 2 pi (-y, x, 0) |
//! | [`Shape::Torus`] | axis +z, ring in z = 0 | outward | (phi / 2 pi, psi / 2 pi) | azimuthal, 2 pi (R + r cos psi) (-sin phi, cos phi, 0) |
//! | [`Shape::Mesh`] | the mesh's coordinates | from the winding (counter-clockwise is the front) | interpolated | from the triangle's uv derivatives |
//!
//! phi is the azimuth about +z measured from +x, in [0, 2 pi). On the torus psi is the angle
//! around the tube, 0 on the outer equator, pi / 2 on top (+z). Planar shapes are hit from both
//! sides; their `ng` is +z (carried to the world) either way. Every `ng` faces "outside" as the
//! table says, whichever side the ray came from.
//!
//! # Meshes: shading normals
//!
//! A mesh's `ng` is the normalised cross product of its edges in winding order
//! (`(p1 - p0) x (p2 - p0)`). The shading normal `n` is the barycentric interpolation of the
//! vertex normals (or `ng` when the mesh has none or the interpolation vanishes). Where `n`
//! falls below `ng`'s tangent plane (possible at silhouettes of coarse meshes, or for a whole
//! triangle whose winding disagrees with its normals) it is mirrored across that plane
//! (`n - 2 (n . ng) ng`), which keeps its tangential part and is continuous where `n . ng`
//! crosses zero. So `ng` always keeps the winding's meaning, and `n . ng >= 0`.
//!
//! # Acceleration
//!
//! Meshes carry a BVH (module `bvh`), and the instances of a [`Geometry`] sit under a second one built
//! over their world bounds. See the `bvh` module for why it is written here rather than taken
//! from a crate.
//!
//! # Robust spawning
//!
//! Every shape computes its hit point on the surface (reprojected onto curved shapes,
//! barycentric on triangles, z = 0 exactly on planar ones) together with a bound on its
//! rounding error; the transform's own rounding is added when the point is carried to the
//! world ([`Hit::p_error`]). [`Hit::spawn`] pushes new rays off by twice that bound along `ng`,
//! so they start strictly on the side they leave on.

mod aabb;
pub mod bench_knot;
mod bvh;
mod cylinder;
mod disc;
mod error;
mod mesh;
mod mesh_gltf;
mod mesh_obj;
mod quad;
mod sphere;
mod tangents;
mod torus;
mod triangle;

pub use aabb::Aabb;
pub use bvh::{Node as BvhNode, STACK as BVH_STACK};
pub use error::GeometryError;
pub use mesh::{MAX_TRIANGLES, Mesh, MeshAccel};

use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A, Vec4};
use lobes::lanes::Lanes3;
use std::sync::Arc;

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
    /// parameterisation points to; for meshes, the front of the winding).
    pub ng: Vec3,
    /// Unit shading normal (interpolated for meshes), on the same side as `ng`.
    pub n: Vec3,
    /// Surface parameters.
    pub uv: Vec2,
    /// dp/du in world space (not normalised); zero where the parameterisation degenerates
    /// (and on meshes without UVs).
    pub dpdu: Vec3,
    /// The interpolated per-vertex tangent of a mesh (xyz world and unit, w = +-1 the
    /// handedness: bitangent = w n x t), if it has one.
    pub vertex_tangent: Option<Vec4>,
    /// The hit point in the shape's object space.
    pub p_object: Vec3,
    /// Index of the instance that was hit.
    pub instance: u32,
    /// Index of the triangle that was hit, in the mesh's `indices` (0 for analytic shapes).
    pub prim: u32,
    /// A bound on the absolute rounding error of `p` in each coordinate (world units).
    pub p_error: f32,
}

/// N rays as structure-of-arrays: a packet's lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayLanes<const N: usize> {
    pub o: Lanes3<N>,
    pub d: Lanes3<N>,
}

impl<const N: usize> RayLanes<N> {
    #[inline(always)]
    pub fn get(&self, k: usize) -> Ray {
        Ray { o: self.o.get(k), d: self.d.get(k) }
    }
}

/// What [`Geometry::surface_lanes`] gives for each lane: [`Hit`]'s fields that shading and
/// spawning need on shapes without shading normals or uv-dependent data (n = ng there).
#[derive(Debug, Clone, Copy)]
pub struct SurfaceLanes<const N: usize> {
    pub t: [f32; N],
    /// The instance hit, `u32::MAX` for none.
    pub instance: [u32; N],
    pub p: Lanes3<N>,
    pub ng: Lanes3<N>,
    pub dpdu: Lanes3<N>,
    pub p_object: Lanes3<N>,
    pub p_error: [f32; N],
}

/// A shape in its own object space (see the module documentation for each one's
/// parameterisation). Parameters are checked by [`Shape::validate`].
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Sphere of `radius` about the origin, parameterised as Mitsuba's: u = phi / 2 pi with phi
    /// the azimuth about +z measured from +x, v = theta / pi from +z; dp/du is azimuthal.
    Sphere { radius: f32 },
    /// Disc of `radius` in z = 0 about the origin, normal +z, parameterised as Mitsuba's
    /// `disk`: u = rho / radius, v = phi / 2 pi; dp/du is radial.
    Disc { radius: f32 },
    /// Rectangle `width` (along x) by `height` (along y) in z = 0, centred at the origin,
    /// normal +z, uv in [0, 1]^2 with u along +x (Mitsuba's `rectangle`).
    Quad { width: f32, height: f32 },
    /// Open tube of `radius` about +z from z = 0 to z = `height`, no caps, normal outward;
    /// u = phi / 2 pi, v = z / height (Mitsuba's `cylinder`); dp/du is azimuthal.
    Cylinder { radius: f32, height: f32 },
    /// Torus about +z: a tube of radius `minor` around a ring of radius `major` in z = 0;
    /// u = phi / 2 pi, v = psi / 2 pi; dp/du is azimuthal.
    Torus { major: f32, minor: f32 },
    /// A triangle mesh with its BVH, in the mesh's own coordinates.
    Mesh(Arc<MeshAccel>),
}

impl Shape {
    /// Checks the parameters: lengths finite and positive, a torus's tube thinner than its
    /// ring (`minor < major`, so that the hole stays open and psi is defined everywhere).
    pub fn validate(&self) -> Result<(), GeometryError> {
        let positive = |shape: &'static str, field: &'static str, value: f32| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(GeometryError::Parameter { shape, field, value, allowed: "finite and > 0" })
            }
        };
        match self {
            Shape::Sphere { radius } => positive("sphere", "radius", *radius),
            Shape::Disc { radius } => positive("disc", "radius", *radius),
            Shape::Quad { width, height } => {
                positive("quad", "width", *width)?;
                positive("quad", "height", *height)
            }
            Shape::Cylinder { radius, height } => {
                positive("cylinder", "radius", *radius)?;
                positive("cylinder", "height", *height)
            }
            Shape::Torus { major, minor } => {
                positive("torus", "major", *major)?;
                positive("torus", "minor", *minor)?;
                if minor < major {
                    Ok(())
                } else {
                    Err(GeometryError::Parameter {
                        shape: "torus",
                        field: "minor",
                        value: *minor,
                        allowed: "< major (a ring torus)",
                    })
                }
            }
            Shape::Mesh(_) => Ok(()),
        }
    }

    /// The shape's bounds in object space.
    pub fn bounds(&self) -> Aabb {
        match self {
            Shape::Sphere { radius } => Aabb::new(Vec3::splat(-radius), Vec3::splat(*radius)),
            Shape::Disc { radius } => Aabb::new(Vec3::new(-radius, -radius, 0.0), Vec3::new(*radius, *radius, 0.0)),
            Shape::Quad { width, height } => {
                let h = Vec3::new(0.5 * width, 0.5 * height, 0.0);
                Aabb::new(-h, h)
            }
            Shape::Cylinder { radius, height } => {
                Aabb::new(Vec3::new(-radius, -radius, 0.0), Vec3::new(*radius, *radius, *height))
            }
            Shape::Torus { major, minor } => {
                let e = major + minor;
                Aabb::new(Vec3::new(-e, -e, -minor), Vec3::new(e, e, *minor))
            }
            Shape::Mesh(accel) => accel.bounds(),
        }
    }
}

/// A shape placed in the world.
#[derive(Debug, Clone)]
pub struct Instance {
    pub shape: Shape,
    pub to_world: Affine3A,
    to_object: Affine3A,
    /// Inverse transpose of the linear part, for normals.
    normal_to_world: Mat3A,
    /// Whether `to_world` mirrors (negative determinant): tangent handedness flips.
    mirrors: bool,
    /// |linear part| (element by element), for the hit points' rounding-error bounds.
    abs_linear: Mat3A,
    /// The largest row sum of |linear part|: how much an object-space error bound can grow in
    /// the world.
    error_gain: f32,
}

/// What a shape reports about a hit before its surface data are computed: enough to pick the
/// nearest hit among instances and to compute the rest once.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    t: f32,
    /// Triangle index (meshes) or 0.
    prim: u32,
    /// Barycentric coordinates of vertices 1 and 2 (meshes) or zero.
    bary: Vec2,
}

/// An intersection in object space, before it is carried to the world.
#[derive(Debug, Clone, Copy)]
struct LocalHit {
    /// The hit point, on the surface.
    p: Vec3,
    /// Bound on the absolute rounding error of `p` in each coordinate.
    p_error: f32,
    /// Outward (geometric) normal, need not be unit length.
    n: Vec3,
    /// Shading normal where it differs from `n` (meshes with vertex normals).
    ns: Option<Vec3>,
    uv: Vec2,
    dpdu: Vec3,
    /// Interpolated vertex tangent (object space), meshes only.
    tangent: Option<Vec4>,
}

/// An affine map as three columns and a translation of plain `Vec3`s: the same arithmetic as
/// glam's `Mat3A` / `Affine3A` products (x column first, then y, z, translation), in a form whose
/// loops over lanes vectorise across the lanes.
pub(crate) struct Columns {
    x: Vec3,
    y: Vec3,
    z: Vec3,
    t: Vec3,
}

impl Columns {
    #[inline(always)]
    pub(crate) fn of(m: &Mat3A, t: Vec3A) -> Columns {
        Columns { x: m.x_axis.into(), y: m.y_axis.into(), z: m.z_axis.into(), t: t.into() }
    }

    #[inline(always)]
    pub(crate) fn vector(&self, v: Vec3) -> Vec3 {
        self.x * v.x + self.y * v.y + self.z * v.z
    }

    #[inline(always)]
    fn point(&self, p: Vec3) -> Vec3 {
        self.vector(p) + self.t
    }
}

/// Relative rounding error allowed for a computed coordinate: 2^-20, about 8 ulps of f32. The
/// hit-point computations (reprojection, barycentric interpolation, an affine transform) each
/// take 3 to 7 rounded operations, each off by at most half an ulp.
const REL_ERROR: f32 = 1.0 / 1048576.0;

impl Instance {
    /// Places `shape` with `to_world`, which must be invertible (checked by the scene reader).
    pub fn new(shape: Shape, to_world: Affine3A) -> Instance {
        let to_object = to_world.inverse();
        let m = to_world.matrix3;
        let abs_linear = Mat3A::from_cols(m.x_axis.abs(), m.y_axis.abs(), m.z_axis.abs());
        Instance {
            shape,
            to_world,
            to_object,
            normal_to_world: to_object.matrix3.transpose(),
            mirrors: to_world.matrix3.determinant() < 0.0,
            abs_linear,
            error_gain: (abs_linear * Vec3A::ONE).max_element(),
        }
    }

    /// The shape's bounds carried to the world (the box around its transformed corners).
    pub fn world_bounds(&self) -> Aabb {
        self.shape.bounds().transformed(&self.to_world)
    }

    #[inline(always)]
    fn object_ray(&self, ray: &Ray) -> (Vec3A, Vec3A) {
        (self.to_object.transform_point3a(Vec3A::from(ray.o)), self.to_object.transform_vector3a(Vec3A::from(ray.d)))
    }

    /// The nearest hit in (0, `t_max`), without its surface data.
    #[inline(always)]
    fn candidate(&self, ray: &Ray, t_max: f32) -> Option<Candidate> {
        let (o, d) = self.object_ray(ray);
        let analytic = |t: Option<f32>| t.map(|t| Candidate { t, prim: 0, bary: Vec2::ZERO });
        match &self.shape {
            Shape::Sphere { radius } => analytic(sphere::hit_t(*radius, o.into(), d.into(), t_max)),
            Shape::Disc { radius } => analytic(disc::hit_t(*radius, o.into(), d.into(), t_max)),
            Shape::Quad { width, height } => analytic(quad::hit_t(*width, *height, o.into(), d.into(), t_max)),
            Shape::Cylinder { radius, height } => {
                analytic(cylinder::hit_t(*radius, *height, o.into(), d.into(), t_max))
            }
            Shape::Torus { major, minor } => analytic(torus::hit_t(*major, *minor, o.into(), d.into(), t_max)),
            Shape::Mesh(accel) => accel.intersect(o, d, t_max),
        }
    }

    /// The lanes' rays in object space.
    #[inline(always)]
    fn object_lanes<const N: usize>(&self, rays: &RayLanes<N>) -> RayLanes<N> {
        let m = Columns::of(&self.to_object.matrix3, self.to_object.translation);
        let mut out = RayLanes { o: Lanes3::ZERO, d: Lanes3::ZERO };
        for k in 0..N {
            out.o.set(k, m.point(rays.o.get(k)));
            out.d.set(k, m.vector(rays.d.get(k)));
        }
        out
    }

    /// Lowers `best[k]` (and sets `instance[k]` to `index`) for every usable lane whose ray, in
    /// object space, `hit_t(o, d, best[k])` hits closer.
    #[inline(always)]
    fn nearest_in_lanes<const N: usize>(
        &self,
        rays: &RayLanes<N>,
        usable: &[bool; N],
        best: &mut [f32; N],
        instance: &mut [u32; N],
        index: usize,
        hit_t: impl Fn(Vec3, Vec3, f32) -> Option<f32>,
    ) {
        let local = self.object_lanes(rays);
        for k in 0..N {
            let t = hit_t(local.o.get(k), local.d.get(k), best[k]).unwrap_or(f32::INFINITY);
            let closer = usable[k] && t < best[k];
            best[k] = if closer { t } else { best[k] };
            instance[k] = if closer { index as u32 } else { instance[k] };
        }
    }

    /// The surface data of the lanes that hit this instance (`hits.instance[k] == index`, at
    /// `hits.t[k]`), written into `hits`; the object-space point, normal, dp/du and error bound
    /// come from `local(o, d, t)`. This is [`Instance::finish`] for shapes without shading normals,
    /// lane by lane.
    #[inline(always)]
    fn surface_in_lanes<const N: usize>(
        &self,
        rays: &RayLanes<N>,
        hits: &mut SurfaceLanes<N>,
        index: usize,
        local: impl Fn(Vec3, Vec3, f32) -> (Vec3, Vec3, Vec3, f32),
    ) {
        let ray = self.object_lanes(rays);
        let to_world = Columns::of(&self.to_world.matrix3, self.to_world.translation);
        // Every lane is computed and the results selected, so that the loop has no branches.
        for k in 0..N {
            let (p, n, dpdu, p_error) = local(ray.o.get(k), ray.d.get(k), hits.t[k]);
            let mine = hits.instance[k] == index as u32;
            let pick = |new: Vec3, old: Vec3| if mine { new } else { old };
            hits.ng.set(k, pick(self.world_normal(n), hits.ng.get(k)));
            hits.p.set(k, pick(to_world.point(p), hits.p.get(k)));
            let bound = self.world_error(p, p_error);
            hits.p_error[k] = if mine { bound } else { hits.p_error[k] };
            hits.dpdu.set(k, pick(to_world.vector(dpdu), hits.dpdu.get(k)));
            hits.p_object.set(k, pick(p, hits.p_object.get(k)));
        }
    }

    /// An object-space normal carried to the world (by the inverse transpose) and normalised.
    #[inline(always)]
    fn world_normal(&self, n: Vec3) -> Vec3 {
        Columns::of(&self.normal_to_world, Vec3A::ZERO).vector(n).normalize()
    }

    /// A bound on the rounding error of the world point of object-space point `p`, whose own
    /// bound is `p_error`: the transform's rounding (each output coordinate sums three products
    /// and the translation), plus `p_error` amplified by the linear part.
    #[inline(always)]
    fn world_error(&self, p: Vec3, p_error: f32) -> f32 {
        let m = Columns::of(&self.abs_linear, self.to_world.translation.abs()).point(p.abs());
        REL_ERROR * m.x.max(m.y).max(m.z) + p_error * self.error_gain
    }

    /// Whether anything of this instance lies in (0, `t_max`).
    #[inline(always)]
    fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        match &self.shape {
            Shape::Mesh(accel) => {
                let (o, d) = self.object_ray(ray);
                accel.occluded(o, d, t_max)
            }
            _ => self.candidate(ray, t_max).is_some(),
        }
    }

    /// The hit's surface data, in world space.
    #[inline(always)]
    fn finish(&self, ray: &Ray, c: Candidate, instance: u32) -> Hit {
        let (o, d) = self.object_ray(ray);
        let (o, d) = (Vec3::from(o), Vec3::from(d));
        let local = match &self.shape {
            Shape::Sphere { radius } => sphere::local_hit(*radius, o, d, c.t),
            Shape::Disc { radius } => disc::local_hit(*radius, o, d, c.t),
            Shape::Quad { width, height } => quad::local_hit(*width, *height, o, d, c.t),
            Shape::Cylinder { radius, height } => cylinder::local_hit(*radius, *height, o, d, c.t),
            Shape::Torus { major, minor } => torus::local_hit(*major, *minor, o, d, c.t),
            Shape::Mesh(accel) => accel.local_hit(c.prim, c.bary),
        };
        let ng = self.world_normal(local.n);
        let n = match local.ns {
            Some(ns) => {
                let n = self.world_normal(ns);
                let cos = n.dot(ng);
                if !n.is_finite() {
                    ng
                } else if cos < 0.0 {
                    // Mirrored across ng's tangent plane (see the module documentation).
                    n - ng * (2.0 * cos)
                } else {
                    n
                }
            }
            None => ng,
        };
        let p = self.to_world.transform_point3(local.p);
        let p_error = self.world_error(local.p, local.p_error);
        let vertex_tangent = local.tangent.and_then(|t| {
            let xyz = self.to_world.transform_vector3(t.truncate()).normalize_or_zero();
            let w = if (t.w < 0.0) != self.mirrors { -1.0 } else { 1.0 };
            (xyz != Vec3::ZERO).then(|| xyz.extend(w))
        });
        Hit {
            t: c.t,
            p,
            ng,
            n,
            uv: local.uv,
            dpdu: self.to_world.transform_vector3(local.dpdu),
            vertex_tangent,
            p_object: local.p,
            instance,
            prim: c.prim,
            p_error,
        }
    }
}

/// All shapes of a scene, under a BVH over their world bounds.
#[derive(Debug, Clone, Default)]
pub struct Geometry {
    instances: Vec<Instance>,
    top: bvh::Bvh,
    /// Whether the packet queries ([`Geometry::surface_lanes`], [`Geometry::first_hit_lanes`], [`Geometry::occluded_lanes`])
    /// test every instance against every lane instead of walking the BVH: few instances, all of
    /// them spheres, discs or quads, whose tests are a few lines of arithmetic.
    brute_force: bool,
}

/// Most instances the packet queries test without the BVH.
const BRUTE_FORCE_INSTANCES: usize = 8;

impl Geometry {
    pub fn new(instances: Vec<Instance>) -> Geometry {
        let bounds: Vec<Aabb> = instances.iter().map(Instance::world_bounds).collect();
        let top = bvh::Bvh::build(&bounds, 1);
        let brute_force = instances.len() <= BRUTE_FORCE_INSTANCES
            && instances
                .iter()
                .all(|i| matches!(i.shape, Shape::Sphere { .. } | Shape::Disc { .. } | Shape::Quad { .. }));
        Geometry { instances, top, brute_force }
    }

    /// Whether [`Geometry::surface_lanes`] applies: the scene is a few spheres, discs and quads,
    /// which the packet queries test lane by lane, all of them, without the BVH.
    pub fn analytic_lanes(&self) -> bool {
        self.brute_force
    }

    /// The nearest hit of every active lane (`t_max` infinite) with the surface data shading
    /// needs (no uv), for a scene where [`Geometry::analytic_lanes`] holds; lanes that hit
    /// nothing, or are inactive, get `instance = u32::MAX`. Elsewhere every lane is missed.
    #[inline(always)]
    pub fn surface_lanes<const N: usize>(&self, rays: &RayLanes<N>, active: &[bool; N]) -> SurfaceLanes<N> {
        let (t, instance) = if self.brute_force {
            self.nearest_lanes(rays, active, &[f32::INFINITY; N])
        } else {
            ([f32::INFINITY; N], [u32::MAX; N])
        };
        let mut hits = SurfaceLanes {
            t,
            instance,
            p: Lanes3::ZERO,
            ng: Lanes3::splat(Vec3::Z),
            dpdu: Lanes3::ZERO,
            p_object: Lanes3::ZERO,
            p_error: [0.0; N],
        };
        for (i, inst) in self.instances.iter().enumerate() {
            if !instance.contains(&(i as u32)) {
                continue;
            }
            // One loop per shape with its surface inlined (no `match` inside the lane loop).
            match inst.shape {
                Shape::Sphere { radius } => inst.surface_in_lanes(rays, &mut hits, i, |o, d, t| {
                    let p = sphere::surface_point(radius, o, d, t);
                    (p, p, sphere::dpdu(p), sphere::p_error(radius))
                }),
                Shape::Disc { radius } => inst.surface_in_lanes(rays, &mut hits, i, |o, d, t| {
                    let p = disc::surface_point(o, d, t);
                    (p, Vec3::Z, disc::dpdu(radius, p), 0.0)
                }),
                Shape::Quad { width, .. } => inst.surface_in_lanes(rays, &mut hits, i, |o, d, t| {
                    (disc::surface_point(o, d, t), Vec3::Z, quad::dpdu(width), 0.0)
                }),
                // Not in a brute-force scene, whose nearest hits were all the only ones found.
                Shape::Cylinder { .. } | Shape::Torus { .. } | Shape::Mesh(_) => {}
            }
        }
        hits
    }

    /// The distance and instance of each active lane's nearest hit (`t_max` infinite), without
    /// the surface data: `u32::MAX` where the ray hits nothing or the lane is inactive.
    #[inline(always)]
    pub fn first_hit_lanes<const N: usize>(&self, rays: &RayLanes<N>, active: &[bool; N]) -> ([f32; N], [u32; N]) {
        if !self.brute_force {
            let (mut t, mut instance) = ([f32::INFINITY; N], [u32::MAX; N]);
            for k in (0..N).filter(|&k| active[k]) {
                if let Some(h) = self.intersect(&rays.get(k), f32::INFINITY) {
                    (t[k], instance[k]) = (h.t, h.instance);
                }
            }
            return (t, instance);
        }
        self.nearest_lanes(rays, active, &[f32::INFINITY; N])
    }

    /// [`Geometry::occluded`] of every active lane with its own `t_max`; inactive lanes are not.
    #[inline(always)]
    pub fn occluded_lanes<const N: usize>(
        &self,
        rays: &RayLanes<N>,
        active: &[bool; N],
        t_max: &[f32; N],
    ) -> [bool; N] {
        let mut blocked = [false; N];
        if !self.brute_force {
            for k in (0..N).filter(|&k| active[k]) {
                blocked[k] = self.occluded(&rays.get(k), t_max[k]);
            }
            return blocked;
        }
        let (_, instance) = self.nearest_lanes(rays, active, t_max);
        for k in 0..N {
            blocked[k] = (instance[k] as usize) < self.instances.len();
        }
        blocked
    }

    /// The nearest hit distance and instance of each active lane with a finite ray, below its
    /// `t_max`, testing every instance (`brute_force` scenes only); `u32::MAX` where none.
    #[inline(always)]
    fn nearest_lanes<const N: usize>(
        &self,
        rays: &RayLanes<N>,
        active: &[bool; N],
        t_max: &[f32; N],
    ) -> ([f32; N], [u32; N]) {
        let mut best = *t_max;
        let mut instance = [u32::MAX; N];
        // A ray with a non-finite origin or direction hits nothing, as in `intersect`.
        let mut usable = [false; N];
        for k in 0..N {
            usable[k] = active[k] && rays.o.get(k).is_finite() && rays.d.get(k).is_finite();
        }
        for (i, inst) in self.instances.iter().enumerate() {
            // One loop per shape, with the shape's test inlined and no `match` left inside, so
            // that the loop over lanes vectorises.
            match inst.shape {
                Shape::Sphere { radius } => {
                    inst.nearest_in_lanes(rays, &usable, &mut best, &mut instance, i, |o, d, t| {
                        sphere::hit_t(radius, o, d, t)
                    })
                }
                Shape::Disc { radius } => {
                    inst.nearest_in_lanes(rays, &usable, &mut best, &mut instance, i, |o, d, t| {
                        disc::hit_t(radius, o, d, t)
                    })
                }
                Shape::Quad { width, height } => {
                    inst.nearest_in_lanes(rays, &usable, &mut best, &mut instance, i, |o, d, t| {
                        quad::hit_t(width, height, o, d, t)
                    })
                }
                _ => {
                    for k in (0..N).filter(|&k| usable[k]) {
                        if let Some(c) = inst.candidate(&rays.get(k), best[k]) {
                            (best[k], instance[k]) = (c.t, i as u32);
                        }
                    }
                }
            }
        }
        (best, instance)
    }

    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    /// The bounds of everything, or `None` when there is nothing.
    pub fn bounds(&self) -> Option<Aabb> {
        self.top.bounds()
    }

    /// The nearest hit along `ray` closer than `t_max` (and farther than 0). A ray with a
    /// non-finite origin or direction hits nothing.
    ///
    /// Inlined, with the instance and mesh queries below it (not the BVH traversals, which
    /// gained nothing from it), into its callers, so that the packet integrator's copies for
    /// AVX-512 and AVX2 ([`crate::packet`]) compile them with those features and without the
    /// calls: 1.12x as fast on the path race scene as one baseline copy called from them
    /// (median of 6 alternating single-threaded runs).
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        if !(ray.o.is_finite() && ray.d.is_finite()) {
            return None;
        }
        let mut best: Option<(u32, Candidate)> = None;
        self.top.traverse(Vec3A::from(ray.o), Vec3A::from(ray.d), t_max, |slot, limit| {
            // The BVH names its leaves' boxes by slot; `order` maps a slot to the instance.
            let i = self.top.order[slot as usize];
            let c = self.instances[i as usize].candidate(ray, limit)?;
            best = Some((i, c));
            Some(c.t)
        });
        best.map(|(i, c)| self.instances[i as usize].finish(ray, c, i))
    }

    /// Whether anything lies along `ray` closer than `t_max` (and farther than 0).
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        if !(ray.o.is_finite() && ray.d.is_finite()) {
            return false;
        }
        self.top.any(Vec3A::from(ray.o), Vec3A::from(ray.d), t_max, |slot| {
            self.instances[self.top.order[slot as usize] as usize].occluded(ray, t_max)
        })
    }
}

impl Hit {
    /// A ray leaving the surface toward `d` (unit), its origin pushed off the surface along the
    /// geometric normal, to the side `d` leaves on, by twice the bound on the hit point's
    /// rounding error ([`Hit::p_error`]) and then one more ulp per coordinate, so that it starts
    /// strictly on that side and does not hit the surface it leaves through rounding.
    #[inline(always)]
    pub fn spawn(&self, d: Vec3) -> Ray {
        spawn(self.p, self.ng, self.p_error, d)
    }
}

/// [`Hit::spawn`] from the fields it reads: the hit point `p`, its geometric normal `ng` (either
/// side) and the bound `p_error` on the rounding error of `p`.
#[inline(always)]
pub fn spawn(p: Vec3, ng: Vec3, p_error: f32, d: Vec3) -> Ray {
    let away = if d.dot(ng) >= 0.0 { ng } else { -ng };
    let o = p + away * (2.0 * p_error);
    let o = Vec3::new(nudge(o.x, away.x), nudge(o.y, away.y), nudge(o.z, away.z));
    Ray { o, d }
}

/// `x` moved one ulp in the direction of the sign of `dir` (`f32::next_up` for `dir > 0`,
/// `f32::next_down` for `dir < 0`, `x` itself for `dir = 0`), as selects on the bits so that a
/// loop over lanes vectorises. A non-finite `x` is returned as it is.
#[inline(always)]
fn nudge(x: f32, dir: f32) -> f32 {
    let bits = x.to_bits();
    // Away from zero the magnitude's bits grow by one, toward zero they shrink by one; from a zero
    // of either sign the step goes to the smallest subnormal of dir's sign.
    let away = (bits >> 31 == 0) == (dir > 0.0);
    let moved = if bits & 0x7fff_ffff == 0 {
        if dir > 0.0 { 1 } else { 0x8000_0001 }
    } else if away {
        bits + 1
    } else {
        bits - 1
    };
    if dir == 0.0 || !x.is_finite() { x } else { f32::from_bits(moved) }
}

#[cfg(test)]
mod tests {
    use super::nudge;
    use lobes::rng::Rng;

    /// `nudge` is `next_up` / `next_down` on every finite value: zeros of both signs, subnormals,
    /// the extremes, and random bit patterns.
    #[test]
    fn nudge_is_next_up_and_next_down() {
        let mut rng = Rng::new(7);
        let special =
            [0.0f32, -0.0, f32::from_bits(1), -f32::from_bits(1), f32::MIN_POSITIVE, f32::MAX, f32::MIN, 1.0, -1.0];
        let random = (0..100_000).map(|_| f32::from_bits((rng.uniform_f64() * u32::MAX as f64) as u32));
        for x in special.into_iter().chain(random).filter(|x| x.is_finite()) {
            assert_eq!(nudge(x, 1.0).to_bits(), x.next_up().to_bits(), "up from {x:e}");
            assert_eq!(nudge(x, -0.5).to_bits(), x.next_down().to_bits(), "down from {x:e}");
            assert_eq!(nudge(x, 0.0).to_bits(), x.to_bits());
        }
    }
}
