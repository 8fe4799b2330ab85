//! Geometry: hand-worked hits of every shape (plain and transformed), misses, rays from inside,
//! tangent planes, the mesh BVH against brute force, the torus against ray marching, robust
//! spawning, mesh files (OBJ, glTF, GLB) and their errors.

use glam::{Affine3A, DVec3, Quat, Vec2, Vec3};
use lobes::rng::Rng;
use lobes_render::geometry::{Geometry, GeometryError, Hit, Instance, Mesh, MeshAccel, Ray, Shape};
use std::f32::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod support;
use support::glb::glb;

fn meshes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/meshes")
}

fn one(shape: Shape, to_world: Affine3A) -> Geometry {
    shape.validate().unwrap();
    Geometry::new(vec![Instance::new(shape, to_world)])
}

fn ray(o: Vec3, d: Vec3) -> Ray {
    Ray { o, d: d.normalize() }
}

fn hit(g: &Geometry, o: Vec3, d: Vec3) -> Hit {
    let r = ray(o, d);
    let h = g.intersect(&r, f32::INFINITY).unwrap_or_else(|| panic!("{r:?} should hit"));
    assert!(g.occluded(&r, f32::INFINITY));
    assert!(!g.occluded(&r, h.t * 0.999), "occluded must respect t_max");
    h
}

fn miss(g: &Geometry, o: Vec3, d: Vec3) {
    let r = ray(o, d);
    assert_eq!(g.intersect(&r, f32::INFINITY), None, "{r:?} should miss");
    assert!(!g.occluded(&r, f32::INFINITY));
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

#[track_caller]
fn assert_close(a: Vec3, b: Vec3, tol: f32) {
    assert!(close(a, b, tol), "{a} != {b} (tolerance {tol})");
}

#[track_caller]
fn assert_near(a: f32, b: f32, tol: f32) {
    assert!((a - b).abs() <= tol, "{a} != {b} (tolerance {tol})");
}

fn unit(rng: &mut Rng) -> Vec3 {
    let z = 2.0 * rng.uniform() - 1.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * rng.uniform();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A random transform: non-uniform scale in [0.3, 3], any rotation, translation up to 50.
fn random_transform(rng: &mut Rng) -> Affine3A {
    let s = Vec3::new(0.3 + 2.7 * rng.uniform(), 0.3 + 2.7 * rng.uniform(), 0.3 + 2.7 * rng.uniform());
    let axis = unit(rng);
    let q = Quat::from_axis_angle(axis, 2.0 * PI * rng.uniform());
    let t = (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 100.0;
    Affine3A::from_scale_rotation_translation(s, q, t)
}

// ---------------------------------------------------------------------------------------
// Hand-worked hits

#[test]
fn sphere_hits() {
    let g = one(Shape::Sphere { radius: 1.0 }, Affine3A::IDENTITY);
    let h = hit(&g, Vec3::new(5.0, 0.0, 0.0), -Vec3::X);
    assert_near(h.t, 4.0, 1e-6);
    assert_close(h.p, Vec3::X, 1e-6);
    assert_close(h.ng, Vec3::X, 1e-6);
    assert_close(h.n, Vec3::X, 1e-6);
    assert_near(h.uv.x, 0.0, 1e-6);
    assert_near(h.uv.y, 0.5, 1e-6);
    assert_close(h.dpdu, Vec3::new(0.0, 2.0 * PI, 0.0), 1e-5);
    assert_eq!(h.vertex_tangent, None);
    let h = hit(&g, Vec3::new(0.0, 5.0, 0.0), -Vec3::Y);
    assert_near(h.uv.x, 0.25, 1e-6);
    assert_close(h.dpdu, Vec3::new(-2.0 * PI, 0.0, 0.0), 1e-5);
    // From the inside: the far side, normal still outward.
    let h = hit(&g, Vec3::ZERO, Vec3::Z);
    assert_near(h.t, 1.0, 1e-6);
    assert_close(h.ng, Vec3::Z, 1e-6);
    assert_near(h.uv.y, 0.0, 1e-6);
    miss(&g, Vec3::new(5.0, 1.01, 0.0), -Vec3::X);
    miss(&g, Vec3::new(5.0, 0.0, 0.0), Vec3::X);
}

#[test]
fn disc_hits() {
    let g = one(Shape::Disc { radius: 2.0 }, Affine3A::IDENTITY);
    let h = hit(&g, Vec3::new(1.0, 0.0, 2.0), -Vec3::Z);
    assert_near(h.t, 2.0, 1e-6);
    assert_close(h.p, Vec3::X, 1e-6);
    assert_close(h.ng, Vec3::Z, 0.0);
    assert_near(h.uv.x, 0.5, 1e-6);
    assert_near(h.uv.y, 0.0, 1e-6);
    // dp/du is radial with length radius (u = rho / radius).
    assert_close(h.dpdu, Vec3::new(2.0, 0.0, 0.0), 1e-6);
    // From below: the normal stays +z.
    let h = hit(&g, Vec3::new(0.0, 1.0, -1.0), Vec3::Z);
    assert_near(h.t, 1.0, 1e-6);
    assert_close(h.ng, Vec3::Z, 0.0);
    assert_near(h.uv.y, 0.25, 1e-6);
    assert_close(h.dpdu, Vec3::new(0.0, 2.0, 0.0), 1e-6);
    miss(&g, Vec3::new(2.01, 0.0, 1.0), -Vec3::Z);
    miss(&g, Vec3::new(0.0, 0.0, 1.0), Vec3::X);
}

#[test]
fn quad_hits() {
    let g = one(Shape::Quad { width: 2.0, height: 4.0 }, Affine3A::IDENTITY);
    let h = hit(&g, Vec3::new(0.5, 1.0, 3.0), -Vec3::Z);
    assert_near(h.t, 3.0, 1e-6);
    assert_close(h.p, Vec3::new(0.5, 1.0, 0.0), 1e-6);
    assert_close(h.ng, Vec3::Z, 0.0);
    assert_close(Vec3::new(h.uv.x, h.uv.y, 0.0), Vec3::new(0.75, 0.75, 0.0), 1e-6);
    assert_close(h.dpdu, Vec3::new(2.0, 0.0, 0.0), 0.0);
    let h = hit(&g, Vec3::new(-1.0, -2.0, -1.0), Vec3::Z);
    assert_close(Vec3::new(h.uv.x, h.uv.y, 0.0), Vec3::ZERO, 1e-6);
    miss(&g, Vec3::new(1.01, 0.0, 1.0), -Vec3::Z);
    miss(&g, Vec3::new(0.0, 2.01, 1.0), -Vec3::Z);
}

#[test]
fn cylinder_hits() {
    let g = one(Shape::Cylinder { radius: 1.0, height: 2.0 }, Affine3A::IDENTITY);
    let h = hit(&g, Vec3::new(5.0, 0.0, 1.0), -Vec3::X);
    assert_near(h.t, 4.0, 1e-6);
    assert_close(h.p, Vec3::new(1.0, 0.0, 1.0), 1e-6);
    assert_close(h.ng, Vec3::X, 1e-6);
    assert_near(h.uv.x, 0.0, 1e-6);
    assert_near(h.uv.y, 0.5, 1e-6);
    assert_close(h.dpdu, Vec3::new(0.0, 2.0 * PI, 0.0), 1e-5);
    // From the inside: outward normal.
    let h = hit(&g, Vec3::new(0.0, 0.0, 1.0), Vec3::Y);
    assert_near(h.t, 1.0, 1e-6);
    assert_close(h.ng, Vec3::Y, 1e-6);
    assert_near(h.uv.x, 0.25, 1e-6);
    // Through the open top onto the inside wall.
    let h = hit(&g, Vec3::new(0.0, 0.0, 2.5), Vec3::new(1.0, 0.0, -1.0));
    assert_near(h.t, 2f32.sqrt(), 1e-5);
    assert_close(h.p, Vec3::new(1.0, 0.0, 1.5), 1e-5);
    miss(&g, Vec3::new(5.0, 0.0, 2.01), -Vec3::X);
    miss(&g, Vec3::new(5.0, 0.0, -0.01), -Vec3::X);
    // Along the axis of an open tube.
    miss(&g, Vec3::new(0.0, 0.0, -1.0), Vec3::Z);
}

#[test]
fn torus_hits() {
    let g = one(Shape::Torus { major: 2.0, minor: 0.5 }, Affine3A::IDENTITY);
    let h = hit(&g, Vec3::new(5.0, 0.0, 0.0), -Vec3::X);
    assert_near(h.t, 2.5, 1e-6);
    assert_close(h.p, Vec3::new(2.5, 0.0, 0.0), 1e-6);
    assert_close(h.ng, Vec3::X, 1e-6);
    assert_close(Vec3::new(h.uv.x, h.uv.y, 0.0), Vec3::ZERO, 1e-6);
    assert_close(h.dpdu, Vec3::new(0.0, 2.0 * PI * 2.5, 0.0), 1e-4);
    // Top of the tube: psi = pi / 2.
    let h = hit(&g, Vec3::new(0.0, 2.0, 5.0), -Vec3::Z);
    assert_near(h.t, 4.5, 1e-6);
    assert_close(h.ng, Vec3::Z, 1e-6);
    assert_near(h.uv.x, 0.25, 1e-6);
    assert_near(h.uv.y, 0.25, 1e-6);
    // Inner equator, seen from the hole: psi = pi, normal toward the axis.
    let h = hit(&g, Vec3::ZERO, Vec3::X);
    assert_near(h.t, 1.5, 1e-6);
    assert_close(h.ng, -Vec3::X, 1e-6);
    assert_near(h.uv.y, 0.5, 1e-6);
    // From inside the tube.
    let h = hit(&g, Vec3::new(2.0, 0.0, 0.0), Vec3::X);
    assert_near(h.t, 0.5, 1e-6);
    assert_close(h.ng, Vec3::X, 1e-6);
    // Through the hole, and above.
    miss(&g, Vec3::new(0.0, 0.0, 5.0), -Vec3::Z);
    miss(&g, Vec3::new(5.0, 0.0, 0.51), -Vec3::X);
}

#[test]
fn transformed_instances_keep_normals_perpendicular() {
    // World = translate (1, 2, 3) . rotate 90 degrees about z . scale (2, 1, 1): an ellipsoid.
    let m = Affine3A::from_scale_rotation_translation(
        Vec3::new(2.0, 1.0, 1.0),
        Quat::from_rotation_z(PI / 2.0),
        Vec3::new(1.0, 2.0, 3.0),
    );
    let g = one(Shape::Sphere { radius: 1.0 }, m);
    for a in [0.3f32, 1.0, 2.0, 4.0] {
        let q = Vec3::new(a.cos(), a.sin(), 0.0);
        let p = m.transform_point3(q);
        // The normal of the scaled sphere: inverse transpose of the linear part times q.
        let n = (m.matrix3.inverse().transpose() * glam::Vec3A::from(q)).normalize();
        let n = Vec3::from(n);
        // From outside along the normal, a convex shape is first met at p.
        let h = hit(&g, p + 3.0 * n, -n);
        assert_near(h.t, 3.0, 1e-5);
        assert_close(h.p, p, 1e-5);
        assert_close(h.ng, n, 1e-5);
        assert_close(h.p_object, q, 1e-5);
        let dpdu = m.transform_vector3(Vec3::new(-q.y, q.x, 0.0) * (2.0 * PI));
        assert_close(h.dpdu, dpdu, 1e-4);
        assert!(h.dpdu.dot(h.ng).abs() < 1e-5 * h.dpdu.length());
        // The unscaled normal (q rotated) would not be perpendicular here.
        assert!(m.transform_vector3(q).normalize().dot(n) < 0.9999 || a == 0.0);
    }
    // A rotated, scaled quad: normal follows the rotation, uv and dp/du the scale.
    let m = Affine3A::from_scale_rotation_translation(
        Vec3::new(3.0, 1.0, 1.0),
        Quat::from_rotation_x(PI / 2.0),
        Vec3::new(0.0, 0.0, 10.0),
    );
    let g = one(Shape::Quad { width: 1.0, height: 1.0 }, m);
    let h = hit(&g, Vec3::new(0.75, -5.0, 10.25), Vec3::Y);
    assert_near(h.t, 5.0, 1e-5);
    assert_close(h.ng, -Vec3::Y, 1e-6);
    assert_close(Vec3::new(h.uv.x, h.uv.y, 0.0), Vec3::new(0.75, 0.75, 0.0), 1e-6);
    assert_close(h.dpdu, Vec3::new(3.0, 0.0, 0.0), 1e-5);
}

// ---------------------------------------------------------------------------------------
// Properties over random rays

fn analytic_shapes() -> Vec<Shape> {
    vec![
        Shape::Sphere { radius: 1.3 },
        Shape::Disc { radius: 1.1 },
        Shape::Quad { width: 2.0, height: 0.7 },
        Shape::Cylinder { radius: 0.8, height: 1.5 },
        Shape::Torus { major: 1.0, minor: 0.35 },
    ]
}

fn mesh_shape(file: &str, mikk: bool) -> Shape {
    let mut mesh = Mesh::load(&meshes_dir().join(file)).unwrap();
    if mikk {
        mesh.generate_mikktspace().unwrap();
    }
    Shape::Mesh(Arc::new(MeshAccel::new(mesh).unwrap()))
}

/// A ray from a random point around the instance toward a random point of its bounds.
fn aimed_ray(rng: &mut Rng, inst: &Instance) -> Ray {
    let b = inst.world_bounds();
    let size = (b.max - b.min).max_element();
    let c = b.centroid();
    let target = glam::Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * (b.max - b.min) + b.min;
    let o = c + glam::Vec3A::from(unit(rng)) * (2.0 * size);
    ray(o.into(), (target - o).into())
}

#[test]
fn tangent_planes_and_normals_are_consistent() {
    let mut rng = Rng::new(7);
    let mut shapes = analytic_shapes();
    shapes.push(mesh_shape("blob.obj", false));
    shapes.push(mesh_shape("knot.gltf", false));
    for shape in shapes {
        let mut hits = 0;
        for _ in 0..20 {
            let inst = Instance::new(shape.clone(), random_transform(&mut rng));
            let g = Geometry::new(vec![inst.clone()]);
            for _ in 0..50 {
                let r = aimed_ray(&mut rng, &inst);
                let Some(h) = g.intersect(&r, f32::INFINITY) else { continue };
                hits += 1;
                assert_near(h.ng.length(), 1.0, 1e-5);
                assert_near(h.n.length(), 1.0, 1e-4);
                assert!(h.n.dot(h.ng) >= -1e-6, "{shape:?}: n below ng");
                assert!(
                    h.dpdu.dot(h.ng).abs() <= 2e-4 * h.dpdu.length(),
                    "{shape:?}: dpdu . ng = {}",
                    h.dpdu.dot(h.ng)
                );
                assert_close(h.p, r.o + r.d * h.t, 1e-4 * (1.0 + h.t + r.o.abs().max_element()));
                assert_close(inst.to_world.transform_point3(h.p_object), h.p, 1e-4 * (1.0 + h.p.abs().max_element()));
                assert!(h.uv.x >= 0.0 && h.uv.x <= 1.0 && h.uv.y >= 0.0 && h.uv.y <= 1.0, "{shape:?}: uv {}", h.uv);
            }
        }
        assert!(hits > 200, "{shape:?}: only {hits} hits");
    }
}

/// Moeller-Trumbore in f64: the reference for the BVH.
fn brute_force(mesh: &Mesh, o: Vec3, d: Vec3) -> Option<(f64, usize)> {
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let mut best: Option<(f64, usize)> = None;
    for (k, tri) in mesh.indices.iter().enumerate() {
        let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize].as_dvec3());
        let (e1, e2) = (p1 - p0, p2 - p0);
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det == 0.0 {
            continue;
        }
        let s = o - p0;
        let u = s.dot(pv) / det;
        let qv = s.cross(e1);
        let v = d.dot(qv) / det;
        let t = e2.dot(qv) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, k));
        }
    }
    best
}

#[test]
fn mesh_bvh_matches_brute_force() {
    let mut rng = Rng::new(11);
    for (file, rays) in [("blob.obj", 5000), ("knot.gltf", 5000)] {
        let Shape::Mesh(accel) = mesh_shape(file, false) else { unreachable!() };
        let mesh = accel.mesh().clone();
        let inst = Instance::new(Shape::Mesh(accel), Affine3A::IDENTITY);
        let g = Geometry::new(vec![inst.clone()]);
        let (mut hits, mut edge_cases) = (0, 0);
        for _ in 0..rays {
            let r = aimed_ray(&mut rng, &inst);
            let got = g.intersect(&r, f32::INFINITY);
            let want = brute_force(&mesh, r.o, r.d);
            assert_eq!(g.occluded(&r, f32::INFINITY), got.is_some());
            match (got, want) {
                (Some(h), Some((t, k))) => {
                    hits += 1;
                    assert!((f64::from(h.t) - t).abs() <= 1e-5 * t, "{file}: t {} vs {t}", h.t);
                    if h.prim as usize != k {
                        // Only a ray through a shared edge may pick either triangle, at the same t.
                        edge_cases += 1;
                    }
                }
                (None, None) => {}
                (got, want) => panic!("{file}: BVH {got:?} vs brute force {want:?} for {r:?}"),
            }
        }
        assert!(hits > rays / 4, "{file}: {hits} hits");
        assert!(edge_cases <= 2, "{file}: {edge_cases} rays picked a different triangle");
    }
}

/// The torus's implicit function in f64 (negative inside the tube).
fn torus_g(major: f64, minor: f64, p: DVec3) -> f64 {
    let s = p.length_squared() + major * major - minor * minor;
    s * s - 4.0 * major * major * (p.x * p.x + p.y * p.y)
}

#[test]
fn torus_matches_ray_marching_including_grazing_rays() {
    let (major, minor) = (1.0f32, 0.3f32);
    let (mj, mn) = (f64::from(major), f64::from(minor));
    let g = one(Shape::Torus { major, minor }, Affine3A::IDENTITY);
    let mut rng = Rng::new(3);
    let step = 1e-3;
    let mut grazing_hits = 0;
    for k in 0..1500 {
        // A point on the torus, and a direction in (or near) its tangent plane for half the
        // rays: those graze the tube and cross it over tiny intervals.
        let (phi, psi) = (2.0 * PI * rng.uniform(), 2.0 * PI * rng.uniform());
        let n = Vec3::new(psi.cos() * phi.cos(), psi.cos() * phi.sin(), psi.sin());
        let p = Vec3::new(
            (major + minor * psi.cos()) * phi.cos(),
            (major + minor * psi.cos()) * phi.sin(),
            minor * psi.sin(),
        );
        let tangent = unit(&mut rng).reject_from(n).normalize();
        let grazing = k % 2 == 0;
        let d = if grazing { (tangent + n * (2e-3 * (rng.uniform() - 0.5))).normalize() } else { unit(&mut rng) };
        let o = p - d * 3.0;
        let r = Ray { o, d };
        let solved = g.intersect(&r, f32::INFINITY).map(|h| f64::from(h.t));
        // March from o in steps, bisecting the first sign change.
        let (od, dd) = (o.as_dvec3(), d.as_dvec3());
        let f = |t: f64| torus_g(mj, mn, od + dd * t);
        let mut marched = None;
        let mut t = 0.0;
        while t < 8.0 {
            if (f(t) < 0.0) != (f(t + step) < 0.0) {
                let (mut a, mut b) = (t, t + step);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if (f(a) < 0.0) == (f(m) < 0.0) { a = m } else { b = m }
                }
                marched = Some(0.5 * (a + b));
                break;
            }
            t += step;
        }
        if let Some(ts) = solved {
            // Every reported hit lies on the torus.
            let q = od + dd * ts;
            let ring = DVec3::new(q.x, q.y, 0.0).normalize() * mj;
            assert!(((q - ring).length() - mn).abs() < 1e-5, "hit at {ts} is off the surface");
            if grazing {
                grazing_hits += 1;
            }
        }
        match (solved, marched) {
            (Some(ts), Some(tm)) => {
                // The solver may find a crossing shorter than a marching step before the
                // marched one, never a later one.
                assert!(ts <= tm + 1e-5, "solver {ts} after marched {tm}");
                if ts < tm - 1e-5 {
                    assert!(tm - ts < 2.0 * step || f(0.5 * (ts + tm)) >= 0.0);
                }
            }
            (None, Some(tm)) => panic!("ray {k} ({r:?}): marching hits at {tm}, the solver misses"),
            _ => {}
        }
    }
    assert!(grazing_hits > 300, "{grazing_hits} grazing hits");
}

// ---------------------------------------------------------------------------------------
// Spawning

#[test]
fn spawned_rays_do_not_hit_their_own_surface() {
    let mut rng = Rng::new(5);
    let mut shapes = analytic_shapes();
    shapes.push(mesh_shape("blob.obj", false));
    shapes.push(mesh_shape("knot.gltf", false));
    for shape in shapes {
        let convex = matches!(shape, Shape::Sphere { .. } | Shape::Disc { .. } | Shape::Quad { .. });
        let mut tested = 0;
        for _ in 0..40 {
            // Scales from 0.01 to 100 and translations up to 1000: the offsets must follow.
            let scale = 10f32.powf(4.0 * rng.uniform() - 2.0);
            let m =
                Affine3A::from_translation(Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2000.0 - 1000.0)
                    * Affine3A::from_scale(Vec3::splat(scale))
                    * random_transform(&mut rng);
            let inst = Instance::new(shape.clone(), m);
            let g = Geometry::new(vec![inst.clone()]);
            for _ in 0..25 {
                let Some(h) = g.intersect(&aimed_ray(&mut rng, &inst), f32::INFINITY) else { continue };
                for _ in 0..8 {
                    let mut d = unit(&mut rng);
                    if d.dot(h.ng) < 0.0 {
                        d = -d;
                    }
                    // Outward, away from grazing: a surface bending back toward such a ray
                    // (the torus's saddle, a mesh's crease) is met only far from the start.
                    let outward = d.dot(h.ng) > 0.05;
                    let s = h.spawn(d);
                    tested += 1;
                    if let Some(again) = g.intersect(&s, f32::INFINITY) {
                        let size = (inst.world_bounds().max - inst.world_bounds().min).max_element();
                        assert!(
                            !(convex || matches!(shape, Shape::Cylinder { .. })) || !outward,
                            "{shape:?}: re-hit at {}",
                            again.t
                        );
                        let same_prim = matches!(shape, Shape::Mesh(_)) && again.prim == h.prim;
                        assert!(!same_prim, "{shape:?}: spawned ray hit its own triangle at {}", again.t);
                        if outward {
                            assert!(again.t > 1e-3 * size, "{shape:?}: re-hit at {} (size {size})", again.t);
                        }
                    }
                    // Inward from a sphere: the far side, never the start.
                    if matches!(shape, Shape::Sphere { .. }) {
                        let s = h.spawn(-d);
                        let far = g.intersect(&s, f32::INFINITY).expect("inward rays meet the far side");
                        assert!(far.t > 1e-3 * scale, "inward ray re-hit at {}", far.t);
                    }
                }
            }
        }
        assert!(tested > 2000, "{shape:?}: {tested}");
    }
}

// ---------------------------------------------------------------------------------------
// Several instances

#[test]
fn nearest_instance_wins_and_non_finite_rays_miss() {
    let spheres: Vec<Instance> = (0..30)
        .map(|i| {
            Instance::new(Shape::Sphere { radius: 0.4 }, Affine3A::from_translation(Vec3::new(i as f32, 0.0, 0.0)))
        })
        .collect();
    let g = Geometry::new(spheres);
    let h = hit(&g, Vec3::new(-5.0, 0.0, 0.0), Vec3::X);
    assert_eq!(h.instance, 0);
    assert_near(h.t, 4.6, 1e-5);
    let h = hit(&g, Vec3::new(40.0, 0.0, 0.0), -Vec3::X);
    assert_eq!(h.instance, 29);
    let h = hit(&g, Vec3::new(17.0, 5.0, 0.0), -Vec3::Y);
    assert_eq!(h.instance, 17);
    assert!(!g.occluded(&ray(Vec3::new(17.0, 5.0, 0.0), -Vec3::Y), 4.5));
    assert_eq!(g.intersect(&Ray { o: Vec3::new(f32::NAN, 0.0, 0.0), d: Vec3::X }, f32::INFINITY), None);
    assert_eq!(g.intersect(&Ray { o: Vec3::ZERO, d: Vec3::new(f32::INFINITY, 0.0, 0.0) }, f32::INFINITY), None);
    assert_eq!(Geometry::new(vec![]).intersect(&ray(Vec3::ZERO, Vec3::X), f32::INFINITY), None);
}

// ---------------------------------------------------------------------------------------
// Mesh files

#[test]
fn obj_with_uvs_loads() {
    let mesh = Mesh::load(&meshes_dir().join("blob.obj")).unwrap();
    assert_eq!(mesh.triangle_count(), 3024);
    // The grid has 57 x 29 vertices; tobj drops the two pole-ring corners no triangle uses.
    assert_eq!(mesh.positions.len(), 57 * 29 - 2);
    assert!(mesh.has_uvs() && mesh.normals.is_some() && mesh.tangents.is_none());
    let uvs = mesh.uvs.as_ref().unwrap();
    let (lo, hi) = uvs.iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), &t| (lo.min(t), hi.max(t)));
    assert_close(lo.extend(0.0), Vec3::ZERO, 1e-6);
    assert_close(hi.extend(0.0), Vec3::new(1.0, 1.0, 0.0), 1e-6);
    // Mitsuba's v (flipped from the OBJ's): v = 0 at the +z pole, as on the analytic sphere.
    for (p, t) in mesh.positions.iter().zip(uvs) {
        if t.y == 0.0 {
            assert!(p.z > 0.99);
        }
    }
}

#[test]
fn obj_without_uvs_gets_normals_but_no_mikktspace() {
    let mut mesh = Mesh::load(&meshes_dir().join("pillow.obj")).unwrap();
    assert_eq!(mesh.triangle_count(), 2352);
    assert_eq!(mesh.positions.len(), 6 * 14 * 14 + 2);
    assert!(!mesh.has_uvs() && mesh.normals.is_none());
    let err = mesh.generate_mikktspace().unwrap_err();
    assert!(matches!(err, GeometryError::NeedsUvs { .. }));
    assert!(
        err.to_string().contains("mikktspace tangents need UVs") && err.to_string().contains("pillow.obj"),
        "{err}"
    );
    mesh.generate_normals();
    let normals = mesh.normals.as_ref().unwrap();
    for (p, n) in mesh.positions.iter().zip(normals) {
        assert_near(n.length(), 1.0, 1e-5);
        assert!(n.dot(*p) > 0.0, "outward");
    }
    // The face centre's normal of the flat-ish top is +z.
    let top = mesh.positions.iter().position(|p| p.x.abs() < 1e-6 && p.y.abs() < 1e-6 && p.z > 0.0).unwrap();
    assert_close(normals[top], Vec3::Z, 1e-4);
    // A hit on a mesh without UVs: uv and dp/du zero, shading normal from the new normals.
    let g =
        Geometry::new(vec![Instance::new(Shape::Mesh(Arc::new(MeshAccel::new(mesh).unwrap())), Affine3A::IDENTITY)]);
    let h = hit(&g, Vec3::new(0.01, 0.02, 3.0), -Vec3::Z);
    assert_eq!(h.uv, Vec2::ZERO);
    assert_eq!(h.dpdu, Vec3::ZERO);
    assert_close(h.ng, Vec3::Z, 1e-3);
}

#[test]
fn gltf_loads_with_unit_tangents() {
    let mesh = Mesh::load(&meshes_dir().join("knot.gltf")).unwrap();
    assert_eq!(mesh.triangle_count(), 6144);
    assert_eq!(mesh.positions.len(), 193 * 17);
    let normals = mesh.normals.as_ref().unwrap();
    let tangents = mesh.tangents.as_ref().unwrap();
    let uvs = mesh.uvs.as_ref().unwrap();
    assert!(uvs.iter().all(|t| (0.0..=1.0).contains(&t.x) && (0.0..=1.0).contains(&t.y)));
    for (t, n) in tangents.iter().zip(normals) {
        assert_near(t.truncate().length(), 1.0, 1e-5);
        assert!(t.w == 1.0 || t.w == -1.0);
        assert!(t.truncate().dot(*n).abs() < 1e-4);
    }
    // Winding agrees with the normals.
    for tri in &mesh.indices {
        let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize]);
        assert!((p1 - p0).cross(p2 - p0).dot(normals[tri[0] as usize]) > 0.0);
    }
    // Hits carry the interpolated tangent, along dp/du (u runs along the knot).
    let inst = Instance::new(Shape::Mesh(Arc::new(MeshAccel::new(mesh).unwrap())), Affine3A::IDENTITY);
    let g = Geometry::new(vec![inst.clone()]);
    let mut rng = Rng::new(2);
    let mut n_hits = 0;
    for _ in 0..300 {
        let Some(h) = g.intersect(&aimed_ray(&mut rng, &inst), f32::INFINITY) else { continue };
        let t = h.vertex_tangent.expect("glTF tangents");
        assert_near(t.truncate().length(), 1.0, 1e-5);
        assert!(t.truncate().dot(h.dpdu.normalize()) > 0.95);
        n_hits += 1;
    }
    assert!(n_hits > 50);
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lobes-geometry-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Found by fuzzing: a POSITION naming an accessor that does not exist made the gltf crate panic
/// (an index out of bounds in its validation); it is an error naming the file, and nothing is
/// printed.
#[test]
fn a_primitive_naming_a_missing_accessor_is_an_error() {
    let json = std::fs::read_to_string(meshes_dir().join("knot.gltf")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    doc.as_object_mut().unwrap().remove("accessors");
    let path = scratch("missing-accessor").join("knot.gltf");
    std::fs::write(&path, doc.to_string()).unwrap();
    let e = Mesh::load(&path).unwrap_err().to_string();
    assert!(e.contains("knot.gltf") && e.contains("malformed glTF"), "{e}");
    // The panic hook still reports panics elsewhere (this thread reads no glTF now).
    let caught = std::panic::catch_unwind(|| panic!("an ordinary panic"));
    assert!(caught.is_err());
}

#[test]
fn glb_and_node_transforms() {
    let dir = meshes_dir();
    let json = std::fs::read_to_string(dir.join("knot.gltf")).unwrap();
    let bin = std::fs::read(dir.join("knot.bin")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    let tmp = scratch("glb");
    let path = tmp.join("knot.glb");
    std::fs::write(&path, glb(doc.to_string().as_bytes(), &bin)).unwrap();
    let a = Mesh::load(&dir.join("knot.gltf")).unwrap();
    let b = Mesh::load(&path).unwrap();
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.indices, b.indices);
    assert_eq!(a.tangents, b.tangents);
    // A mirroring node transform: positions move, winding is reversed to keep facing the
    // normals, and tangent handedness flips.
    doc["nodes"][0]["translation"] = serde_json::json!([1.0, 2.0, 3.0]);
    doc["nodes"][0]["scale"] = serde_json::json!([-1.0, 1.0, 1.0]);
    let path = tmp.join("mirrored.glb");
    std::fs::write(&path, glb(doc.to_string().as_bytes(), &bin)).unwrap();
    let m = Mesh::load(&path).unwrap();
    for (p, q) in a.positions.iter().zip(&m.positions) {
        assert_close(*q, Vec3::new(1.0 - p.x, p.y + 2.0, p.z + 3.0), 1e-6);
    }
    let normals = m.normals.as_ref().unwrap();
    for tri in &m.indices {
        let [p0, p1, p2] = tri.map(|i| m.positions[i as usize]);
        assert!((p1 - p0).cross(p2 - p0).dot(normals[tri[0] as usize]) > 0.0);
    }
    for (s, t) in a.tangents.as_ref().unwrap().iter().zip(m.tangents.as_ref().unwrap()) {
        assert_eq!(s.w, -t.w);
        assert_close(t.truncate(), Vec3::new(-s.x, s.y, s.z), 1e-6);
    }
    std::fs::remove_dir_all(tmp).unwrap();
}

#[test]
fn mikktspace_tangents_are_perpendicular_and_follow_u() {
    let mut mesh = Mesh::load(&meshes_dir().join("blob.obj")).unwrap();
    let before = mesh.positions.len();
    mesh.generate_mikktspace().unwrap();
    let normals = mesh.normals.as_ref().unwrap();
    let tangents = mesh.tangents.as_ref().unwrap();
    assert!(mesh.positions.len() >= before);
    assert_eq!(tangents.len(), mesh.positions.len());
    for (i, (t, n)) in tangents.iter().zip(normals).enumerate() {
        // The poles' vertices (u undefined) are allowed any tangent; all others are unit.
        if mesh.positions[i].z.abs() > 0.999 {
            continue;
        }
        assert_near(t.truncate().length(), 1.0, 1e-4);
        assert!(t.truncate().dot(*n).abs() < 1e-3, "vertex {i}: t . n = {}", t.truncate().dot(*n));
        assert!(t.w == 1.0 || t.w == -1.0);
    }
    mesh.validate().unwrap();
    let inst = Instance::new(Shape::Mesh(Arc::new(MeshAccel::new(mesh).unwrap())), Affine3A::IDENTITY);
    let g = Geometry::new(vec![inst.clone()]);
    let mut rng = Rng::new(9);
    let mut n_hits = 0;
    for _ in 0..300 {
        let Some(h) = g.intersect(&aimed_ray(&mut rng, &inst), f32::INFINITY) else { continue };
        if h.p.z.abs() > 0.9 {
            continue;
        }
        let t = h.vertex_tangent.expect("mikktspace tangents");
        assert!(t.truncate().dot(h.dpdu.normalize()) > 0.9, "tangent {t} vs dpdu {}", h.dpdu);
        n_hits += 1;
    }
    assert!(n_hits > 50);
}

// ---------------------------------------------------------------------------------------
// Errors

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn mesh_errors_name_the_file_and_the_problem() {
    let tmp = scratch("errors");
    let missing = tmp.join("missing.obj");
    let err = Mesh::load(&missing).unwrap_err();
    assert!(matches!(err, GeometryError::Io { .. }));
    assert!(err.to_string().contains("missing.obj") && err.to_string().contains("no such file"), "{err}");
    assert!(matches!(Mesh::load(&tmp.join("missing.glb")).unwrap_err(), GeometryError::Io { .. }));

    let p = write(&tmp, "bad.obj", "# comment\nv 0 0 0\nv 1 abc 0\nv 0 1 0\nf 1 2 3\n");
    let err = Mesh::load(&p).unwrap_err();
    assert!(matches!(err, GeometryError::Parse { line: Some(3), .. }), "{err:?}");
    assert!(err.to_string().contains("bad.obj: line 3"), "{err}");

    let p = write(&tmp, "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    assert!(matches!(Mesh::load(&p).unwrap_err(), GeometryError::NoTriangles { .. }));

    let p = write(&tmp, "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n");
    let err = Mesh::load(&p).unwrap_err();
    assert!(
        matches!(err, GeometryError::Parse { line: Some(5), .. } | GeometryError::IndexOutOfRange { .. }),
        "{err:?}"
    );

    // Found by fuzzing: a relative index reaching before the first normal made tobj 4.0 overflow
    // (a panic with overflow checks); every index is now checked first, naming the line.
    let p = write(&tmp, "relative.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//-5\n");
    let e = Mesh::load(&p).unwrap_err().to_string();
    assert!(
        e.contains(
            "relative.obj: line 5: face vertex `3//-5`: normal index -5 is out of range (1 normals before this line"
        ),
        "{e}"
    );
    let p = write(&tmp, "huge.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/6148914691236517206\n");
    let e = Mesh::load(&p).unwrap_err().to_string();
    assert!(e.contains("huge.obj: line 5: face vertex `3/6148914691236517206`: texture coordinate index"), "{e}");
    let p = write(&tmp, "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    let e = Mesh::load(&p).unwrap_err().to_string();
    assert!(e.contains("zero.obj: line 4: face vertex `0`: position index 0 is out of range"), "{e}");
    // A face may refer ahead to a vertex defined later in the file.
    let p = write(&tmp, "ahead.obj", "v 0 0 0\nf 1 2 3\nv 1 0 0\nv 0 1 0\n");
    assert_eq!(Mesh::load(&p).unwrap().triangle_count(), 1);

    let p = write(&tmp, "nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
    let err = Mesh::load(&p).unwrap_err();
    assert!(matches!(err, GeometryError::NonFinite { attribute: "position", vertex: 1, .. }), "{err:?}");
    assert!(err.to_string().contains("nan.obj") && err.to_string().contains("vertex 1"), "{err}");

    let p = write(&tmp, "mesh.ply", "ply\n");
    assert!(matches!(Mesh::load(&p).unwrap_err(), GeometryError::Format { .. }));

    let p = write(&tmp, "broken.gltf", "{\n  \"asset\": {\"version\": \"2.0\"},\n  \"meshes\": [\n");
    let err = Mesh::load(&p).unwrap_err();
    assert!(matches!(err, GeometryError::Parse { line: Some(_), .. }), "{err:?}");

    // A glTF whose accessors claim more triangles than allowed is refused before reading its
    // (absent) buffers.
    let huge = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5125, "count": 300_000_000u64, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 1_200_000_000u64}],
        "buffers": [{"uri": "absent.bin", "byteLength": 1_200_000_036u64}]
    });
    let p = write(&tmp, "huge.gltf", &huge.to_string());
    let err = Mesh::load(&p).unwrap_err();
    assert!(matches!(err, GeometryError::TooLarge { count: 100_000_000, .. }), "{err:?}");

    // An index past the vertices, in a glTF and in a mesh built in code.
    let mut bin = Vec::new();
    for v in [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend(v.to_le_bytes());
    }
    for i in [0u32, 1, 7] {
        bin.extend(i.to_le_bytes());
    }
    std::fs::write(tmp.join("tri.bin"), &bin).unwrap();
    let tri = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 12}],
        "buffers": [{"uri": "tri.bin", "byteLength": 48}]
    });
    let p = write(&tmp, "tri.gltf", &tri.to_string());
    let err = Mesh::load(&p).unwrap_err();
    assert!(matches!(err, GeometryError::IndexOutOfRange { index: 7, vertices: 3, .. }), "{err:?}");
    let mesh = Mesh {
        name: "in code".into(),
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        indices: vec![[0, 1, 3]],
        ..Default::default()
    };
    let err = MeshAccel::new(mesh).unwrap_err();
    assert!(err.to_string().contains("in code: triangle 0 refers to vertex 3"), "{err}");
    let mesh = Mesh {
        name: "short normals".into(),
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        normals: Some(vec![Vec3::Z]),
        indices: vec![[0, 1, 2]],
        ..Default::default()
    };
    assert!(matches!(MeshAccel::new(mesh).unwrap_err(), GeometryError::AttributeCount { .. }));
    std::fs::remove_dir_all(tmp).unwrap();
}

#[test]
fn shape_parameters_are_checked() {
    for (shape, field) in [
        (Shape::Sphere { radius: -1.0 }, "radius"),
        (Shape::Disc { radius: f32::NAN }, "radius"),
        (Shape::Quad { width: 1.0, height: 0.0 }, "height"),
        (Shape::Cylinder { radius: 1.0, height: f32::INFINITY }, "height"),
        (Shape::Torus { major: 1.0, minor: 1.0 }, "minor"),
    ] {
        let err = shape.validate().unwrap_err();
        assert!(matches!(err, GeometryError::Parameter { field: f, .. } if f == field), "{err:?}");
        assert!(err.to_string().contains(field));
    }
    Shape::Torus { major: 1.0, minor: 0.99 }.validate().unwrap();
}

#[test]
fn hits_name_the_instance_they_were_given_as() {
    // Instances in an order the BVH's build reorders: hits and shadow tests must still report
    // each one's own index.
    let xs = [5.0f32, -3.0, 0.0, 9.0, -7.0, 2.0, -1.0, 12.0];
    let instances = xs
        .iter()
        .map(|&x| Instance::new(Shape::Sphere { radius: 0.5 }, Affine3A::from_translation(Vec3::new(x, 0.0, 0.0))))
        .collect();
    let g = Geometry::new(instances);
    for (i, &x) in xs.iter().enumerate() {
        let ray = Ray { o: Vec3::new(x, 0.0, 5.0), d: Vec3::new(0.0, 0.0, -1.0) };
        let hit = g.intersect(&ray, f32::INFINITY).expect("the ray hits the sphere below it");
        assert_eq!(hit.instance, i as u32, "sphere at x = {x}");
        assert!((hit.p - Vec3::new(x, 0.0, 0.5)).length() < 1e-5);
        assert!(g.occluded(&ray, 10.0));
        assert!(!g.occluded(&Ray { o: Vec3::new(x, 3.0, 5.0), d: ray.d }, 10.0));
    }
}

#[test]
fn meshes_from_bytes_equal_meshes_from_files() {
    let dir = meshes_dir();
    let read = |f: &str| std::fs::read(dir.join(f)).unwrap();
    let bin = read("knot.bin");
    for (file, resources) in [("blob.obj", vec![]), ("pillow.obj", vec![]), ("knot.gltf", vec![("knot.bin", &bin[..])])]
    {
        let mut from_file = Mesh::load(&dir.join(file)).unwrap();
        let from_bytes = Mesh::from_bytes(file, &read(file), &resources).unwrap();
        from_file.name = file.to_string();
        assert_eq!(from_file, from_bytes, "{file}");
    }
    // A glTF buffer that is not given, or shorter than its declared length, is an error naming it.
    let e = Mesh::from_bytes("knot.gltf", &read("knot.gltf"), &[]).unwrap_err();
    assert!(e.to_string().contains("knot.gltf") && e.to_string().contains("buffer 0"), "{e}");
    let e = Mesh::from_bytes("knot.gltf", &read("knot.gltf"), &[("knot.bin", &bin[..100])]).unwrap_err();
    assert!(e.to_string().contains("less than its length"), "{e}");
}
