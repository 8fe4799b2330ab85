//! Ray throughput of the geometry module on one thread: closest hits and shadow (any-hit)
//! queries for an analytic sphere, a torus and the test meshes.
//!
//! cargo run --release -p lobes-render --example geometry-rays

use glam::{Affine3A, Vec3};
use lobes::rng::Rng;
use lobes_render::geometry::{Geometry, Instance, Mesh, MeshAccel, Ray, Shape};
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// Camera-like rays from (0, 0, 4) through a square that frames the shape's bounds.
fn rays(g: &Geometry, n: usize) -> Vec<Ray> {
    let b = g.bounds().expect("a shape");
    let half = 0.6 * (b.max - b.min).max_element();
    let c = Vec3::from(b.centroid());
    let o = c + Vec3::new(0.0, 0.0, 4.0 * half);
    let mut rng = Rng::new(1);
    (0..n)
        .map(|_| {
            let target = c + Vec3::new((2.0 * rng.uniform() - 1.0) * half, (2.0 * rng.uniform() - 1.0) * half, 0.0);
            Ray { o, d: (target - o).normalize() }
        })
        .collect()
}

fn measure(name: &str, g: &Geometry) {
    let rays = rays(g, 1 << 20);
    let start = Instant::now();
    let mut hits = 0usize;
    for r in &rays {
        hits += usize::from(black_box(g.intersect(r, f32::INFINITY)).is_some());
    }
    let closest = rays.len() as f64 / start.elapsed().as_secs_f64();
    let start = Instant::now();
    let mut blocked = 0usize;
    for r in &rays {
        blocked += usize::from(black_box(g.occluded(r, f32::INFINITY)));
    }
    let shadow = rays.len() as f64 / start.elapsed().as_secs_f64();
    assert_eq!(hits, blocked);
    println!(
        "{name:<28} {:>5.1}% hit  closest {:>6.2} Mrays/s  occluded {:>6.2} Mrays/s",
        100.0 * hits as f64 / rays.len() as f64,
        closest * 1e-6,
        shadow * 1e-6
    );
}

fn main() {
    let place = |shape: Shape| Geometry::new(vec![Instance::new(shape, Affine3A::IDENTITY)]);
    measure("sphere", &place(Shape::Sphere { radius: 1.0 }));
    measure("torus", &place(Shape::Torus { major: 1.0, minor: 0.3 }));
    let meshes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/meshes");
    for file in ["blob.obj", "knot.gltf"] {
        let mesh = Mesh::load(&meshes.join(file)).expect("test mesh");
        let label = format!("{file} ({} tris)", mesh.triangle_count());
        measure(&label, &place(Shape::Mesh(Arc::new(MeshAccel::new(mesh).expect("valid mesh")))));
    }
}
