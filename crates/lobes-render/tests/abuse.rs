//! Limits under abuse: a million spheres and ten million triangles render within the memory
//! bounds stated in docs/robustness.md, and meshes made to defeat the hierarchy (every triangle
//! in one place, every triangle of zero area, NaN and infinite vertices) neither hang nor
//! overflow a stack; the invalid ones are errors that name the file and the vertex.
//!
//! Peak memory is the process's resident high-water mark (Linux's `VmHWM`), reset before each
//! case by writing 5 to `/proc/self/clear_refs`, so the cases take turns.

use glam::{Affine3A, Vec3};
use lobes_render::geometry::{Geometry, Instance, Mesh, MeshAccel, Shape};
use lobes_render::render::{Rendered, render};
use lobes_render::scene::{Object, Scene};
use lobes_render::scene_file;
use lobes_render::tangent::{Rotation, TangentField, TangentSource};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

mod support;
use support::glb::glb;

/// The cases take turns: the high-water mark is the whole process's.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Peak resident memory in MiB since the last reset.
fn peak_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status is readable");
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).expect("VmHWM in /proc/self/status");
    let kib: f64 = line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("VmHWM in kB");
    kib / 1024.0
}

/// Starts a new high-water mark at the current resident size.
fn reset_peak() {
    std::fs::write("/proc/self/clear_refs", "5").expect("/proc/self/clear_refs is writable");
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lobes-abuse-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(scene: &Scene) -> Rendered {
    render(scene, &|_, _| {}, &AtomicBool::new(false))
}

/// A 64 x 64 view down -z from z = 30 with a point light at the eye, one sample per pixel.
fn view(extra: &str) -> String {
    format!(
        "[film]\nwidth = 64\nheight = 64\n[render]\nspp = 1\n\
         [camera]\nposition = [0, 0, 30]\nlook_at = [0, 0, 0]\nfov = 20\n\
         [[lights]]\ntype = \"point\"\nposition = [0, 0, 30]\nintensity = 900\n{extra}"
    )
}

/// Pixels brighter than the black background.
fn lit_pixels(r: &Rendered) -> usize {
    (0..r.image.height)
        .flat_map(|y| (0..r.image.width).map(move |x| (x, y)))
        .filter(|&(x, y)| r.image.get(x, y).x > 0.0)
        .count()
}

/// 10^6 spheres of radius 0.04 on a 100^3 lattice of spacing 0.1 in front of the camera. The
/// scene is built through the library (a scene file this size, 73 MB, costs the TOML parser about 3 GB;
/// docs/robustness.md has that figure); the instances, their objects and the top-level BVH are
/// what the renderer holds for any million-shape scene.
#[test]
fn a_million_spheres_render() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let base = scene_file::from_str(
        &view("[[shapes]]\nmaterial = { model = \"lambert\", albedo = 0.5 }\nradius = 0.04\n"),
        "spheres.toml",
        Path::new("."),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    reset_peak();
    let clock = std::time::Instant::now();
    let side = 100;
    let mut instances = Vec::with_capacity(side * side * side);
    let mut objects = Vec::with_capacity(side * side * side);
    for i in 0..side * side * side {
        let (x, y, z) = (i % side, (i / side) % side, i / (side * side));
        let at = Vec3::new(x as f32 * 0.1 - 4.95, y as f32 * 0.1 - 4.95, -(z as f32) * 0.1);
        instances.push(Instance::new(Shape::Sphere { radius: 0.04 }, Affine3A::from_translation(at)));
        objects.push(Object {
            name: format!("shapes[{i}]"),
            material: base.objects[0].material.clone(),
            tangent: TangentField { source: TangentSource::Uv, rotation: Rotation::None },
            fur: None,
            emitter: None,
        });
    }
    let scene = Scene { geometry: Geometry::new(instances), objects, ..base };
    let r = run(&scene);
    let peak = peak_mib();
    println!("10^6 spheres: {:.1} s to build and render, peak resident {peak:.0} MiB", clock.elapsed().as_secs_f64());
    assert_eq!(r.stats.bad_samples, 0);
    // The lattice's front layer covers 3.5% of its square (pi 0.04^2 / 0.1^2 = 50%, seen through
    // a 20-degree view of a 10-unit square from 30 units, which fills about 95% of the image);
    // the layers behind fill the gaps, so nearly every pixel sees a lit sphere.
    let lit = lit_pixels(&r);
    assert!(lit > 64 * 64 * 8 / 10, "{lit} of 4096 pixels lit");
    // docs/robustness.md: a million spheres take under 1 GiB.
    assert!(peak < 1024.0, "peak {peak:.0} MiB");
}

/// A height field of `quads_x` x `quads_y` quads (two triangles each) over [-6, 6]^2, as a glTF
/// binary file with positions and 32-bit indices.
fn height_field_glb(quads_x: u32, quads_y: u32) -> Vec<u8> {
    let (vx, vy) = (quads_x + 1, quads_y + 1);
    let mut bin = Vec::with_capacity(12 * (vx * vy) as usize + 24 * (quads_x * quads_y) as usize);
    for j in 0..vy {
        for i in 0..vx {
            let (u, v) = (i as f32 / quads_x as f32, j as f32 / quads_y as f32);
            let z = 0.2 * (12.0 * u).sin() * (9.0 * v).cos();
            for c in [12.0 * u - 6.0, 12.0 * v - 6.0, z] {
                bin.extend(c.to_le_bytes());
            }
        }
    }
    let positions = bin.len();
    for j in 0..quads_y {
        for i in 0..quads_x {
            let a = j * vx + i;
            for k in [a, a + 1, a + vx + 1, a, a + vx + 1, a + vx] {
                bin.extend(k.to_le_bytes());
            }
        }
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": vx * vy, "type": "VEC3",
             "min": [-6, -6, -0.2], "max": [6, 6, 0.2]},
            {"bufferView": 1, "componentType": 5125, "count": 6 * quads_x * quads_y, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": positions},
            {"buffer": 0, "byteOffset": positions, "byteLength": bin.len() - positions}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    glb(json.to_string().as_bytes(), &bin)
}

/// Ten million triangles read from a .glb file through a scene file, as a user's would be: the
/// reader, the generated vertex normals and the BVH.
#[test]
fn ten_million_triangles_render() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("mesh");
    std::fs::write(dir.join("field.glb"), height_field_glb(2500, 2000)).unwrap();
    reset_peak();
    let clock = std::time::Instant::now();
    let text = view(
        "[[shapes]]\ntype = \"mesh\"\nfile = \"field.glb\"\nmaterial = { model = \"lambert\", albedo = 0.5 }\n\
         tangent = { type = \"axis\", direction = [1, 0, 0] }\n",
    );
    let scene = scene_file::from_str(&text, "mesh.toml", &dir).unwrap_or_else(|e| panic!("{e}"));
    let Shape::Mesh(accel) = &scene.geometry.instances()[0].shape else { panic!("a mesh shape") };
    assert_eq!(accel.mesh().triangle_count(), 10_000_000);
    let r = run(&scene);
    let peak = peak_mib();
    println!(
        "10^7 triangles: {:.1} s to read, build and render, peak resident {peak:.0} MiB",
        clock.elapsed().as_secs_f64()
    );
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(r.stats.bad_samples, 0);
    // The field (12 units across) fills the view (10.6 units across at z = 0).
    assert_eq!(lit_pixels(&r), 64 * 64);
    // docs/robustness.md: ten million triangles take under 2 GiB.
    assert!(peak < 2048.0, "peak {peak:.0} MiB");
}

/// `n` copies of `corners` as a mesh.
fn copies(name: &str, corners: [Vec3; 3], n: u32) -> Mesh {
    Mesh {
        name: name.to_string(),
        positions: corners.to_vec(),
        indices: vec![[0, 1, 2]; n as usize],
        ..Mesh::default()
    }
}

fn one_mesh(mesh: Mesh) -> Scene {
    let base = scene_file::from_str(
        &view("[[shapes]]\nmaterial = { model = \"lambert\", albedo = 0.5 }\n"),
        "base.toml",
        Path::new("."),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut mesh = mesh;
    mesh.generate_normals();
    let accel = MeshAccel::new(mesh).unwrap_or_else(|e| panic!("{e}"));
    let instance = Instance::new(Shape::Mesh(Arc::new(accel)), Affine3A::IDENTITY);
    Scene { geometry: Geometry::new(vec![instance]), ..base }
}

/// 10^5 triangles in one place: no split separates them, so the BVH halves them by count (a
/// depth of 17 for 10^5 leaves of at most 8), and every ray through the triangle tests all of
/// them: slow per ray, but bounded, and the stack holds.
#[test]
fn coincident_triangles_render() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let corners = [Vec3::new(-3.0, -3.0, 0.0), Vec3::new(3.0, -3.0, 0.0), Vec3::new(0.0, 3.0, 0.0)];
    let scene = one_mesh(copies("coincident", corners, 100_000));
    let r = run(&scene);
    assert_eq!(r.stats.bad_samples, 0);
    // The triangle (area 18) covers 16% of the view's 10.6-unit square at z = 0.
    assert!(lit_pixels(&r) > 64 * 64 / 8, "{} of 4096 pixels lit", lit_pixels(&r));

    // Zero-area triangles (all three corners in one point) are hit by no ray.
    let point = [Vec3::new(0.0, 0.0, 0.0); 3];
    let r = run(&one_mesh(copies("points", point, 100_000)));
    assert_eq!(r.stats.bad_samples, 0);
    assert_eq!(lit_pixels(&r), 0);
}

/// A NaN or infinite vertex anywhere in a large mesh is an error naming the file and the vertex,
/// found before the hierarchy is built.
#[test]
fn nan_and_infinite_vertices_are_errors() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("nan");
    for (what, value) in [("nan", f32::NAN), ("inf", f32::INFINITY), ("-inf", f32::NEG_INFINITY)] {
        let mut bytes = height_field_glb(500, 500);
        // Vertex 1234's y coordinate: the positions start after the header (12 bytes), the JSON
        // chunk (its 8-byte header and padded length) and the binary chunk's 8-byte header.
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let at = 12 + 8 + json_len + 8 + 1234 * 12 + 4;
        bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
        let file = format!("{what}.glb");
        std::fs::write(dir.join(&file), bytes).unwrap();
        let e = Mesh::load(&dir.join(&file)).unwrap_err().to_string();
        assert!(e.contains(&file) && e.contains("vertex 1234"), "{what}: {e}");
        let text =
            view(&format!("[[shapes]]\ntype = \"mesh\"\nfile = \"{file}\"\nmaterial = {{ model = \"lambert\" }}\n"));
        let e = scene_file::from_str(&text, "mesh.toml", &dir).unwrap_err().to_string();
        assert!(e.contains("mesh.toml") && e.contains("shapes[0].file") && e.contains("vertex 1234"), "{what}: {e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
