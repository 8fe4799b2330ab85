//! The path race's knot: the OBJ text that stands for the anchor's file, and the committed
//! `scenes/meshes/bench-knot.glb` that `scenes/bench-path.toml` reads.

use lobes_render::geometry::Mesh;
use lobes_render::geometry::bench_knot::{N_U, N_V, bench_knot_obj};
use std::path::Path;

#[test]
fn the_knot_text_has_the_anchors_lines_and_a_hand_worked_first_ring_point() {
    let text = bench_knot_obj();
    let count = |tag: &str| text.lines().filter(|l| l.split(' ').next() == Some(tag)).count();
    assert_eq!(count("v"), N_U * N_V);
    assert_eq!(count("vt"), (N_U + 1) * (N_V + 1));
    assert_eq!(count("vn"), N_U * N_V);
    assert_eq!(count("f"), 2 * N_U * N_V);
    assert!(text.ends_with('\n') && !text.ends_with("\n\n"));
    // At t = 0: r = 0.84, the centre line is at (0.84, 1.35, 0) heading along (0, 0.99, 1.68), so
    // n = normalise(tangent x y) = (-1, 0, 0): ring point 0 is 0.15 inside, at (0.69, 1.35, 0).
    let first = text.lines().next().unwrap();
    assert_eq!(first, "v 0.6900000 1.3500000 0.0000000");
    let normal = text.lines().find(|l| l.starts_with("vn ")).unwrap();
    assert_eq!(normal, "vn -1.0000000 0.0000000 0.0000000");
    // The last face closes the tube onto ring 0 and point 0.
    let last = text.lines().last().unwrap();
    let (i, j) = (N_U - 1, N_V - 1);
    let (v00, v10) = (i * N_V + j + 1, 1 + j);
    assert!(
        last.starts_with(&format!("f {v00}/"))
            && last.ends_with(&format!("{v10}/{}/{v10}", (i + 1) * (N_V + 1) + j + 1)),
        "{last}"
    );
}

#[test]
fn the_committed_glb_is_the_knot_text_read_as_obj() {
    let from_text = Mesh::from_bytes("bench-knot.obj", bench_knot_obj().as_bytes(), &[]).unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/meshes/bench-knot.glb");
    let committed = Mesh::load(&path).unwrap();
    assert_eq!(committed.positions, from_text.positions, "positions: rerun the make-bench-knot example");
    assert_eq!(committed.normals, from_text.normals, "normals");
    assert_eq!(committed.uvs, from_text.uvs, "uvs");
    assert_eq!(committed.indices, from_text.indices, "triangles");
    assert!(committed.tangents.is_none());
}
