//! Writes `scenes/meshes/bench-knot.glb`: the path race's knot
//! (`lobes_render::geometry::bench_knot::bench_knot_obj`, the anchor's OBJ text) as the OBJ
//! reader reads it, stored as glTF binary (1.6 MB where the OBJ text is 5.7 MB).
//!
//! cargo run --release -p lobes-render --example make-bench-knot [OUT.glb | OUT.obj]
//!
//! With a `.obj` path it writes the OBJ text itself (`scripts/race-mitsuba.sh path` compares it
//! with the file the anchor writes).
//!
//! `crates/lobes-render/tests/bench_knot.rs` checks that the committed file reads back as the
//! same mesh as the OBJ text, position for position, normal for normal, uv for uv.

#[path = "../tests/support/glb.rs"]
mod glb;

use lobes_render::geometry::Mesh;
use lobes_render::geometry::bench_knot::bench_knot_obj;

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/meshes/bench-knot.glb").to_string());
    let text = bench_knot_obj();
    if out.ends_with(".obj") {
        lobes::io::write_bytes_atomic(std::path::Path::new(&out), text.as_bytes()).expect("the file is written");
        return;
    }
    let mesh = Mesh::from_bytes("bench-knot.obj", text.as_bytes(), &[]).expect("the knot's OBJ text reads");
    // The file's own normals, as tobj reads them for the OBJ reader (which then normalises them):
    // the glTF reader normalises what it reads once too, and normalising twice can move the last
    // bit, so the file must hold them unnormalised for the meshes to be equal.
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| Err(tobj::LoadError::OpenFileFailed))
        .expect("the knot's OBJ text reads");
    let raw: Vec<f32> = models.iter().flat_map(|m| m.mesh.normals.iter().copied()).collect();
    assert_eq!(raw.len(), 3 * mesh.positions.len(), "one normal per vertex");
    let normals: Vec<[f32; 3]> = raw.chunks_exact(3).map(|n| [n[0], n[1], n[2]]).collect();
    let uvs = mesh.uvs.as_ref().expect("the knot has uvs");
    let floats = |v: &mut Vec<u8>, xs: &[f32]| xs.iter().for_each(|x| v.extend(x.to_le_bytes()));
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut view = |bin: &mut Vec<u8>, fill: &dyn Fn(&mut Vec<u8>)| {
        let start = bin.len();
        fill(bin);
        views.push(serde_json::json!({ "buffer": 0, "byteOffset": start, "byteLength": bin.len() - start }));
        views.len() - 1
    };
    let p = view(&mut bin, &|b| mesh.positions.iter().for_each(|p| floats(b, &p.to_array())));
    let n = view(&mut bin, &|b| normals.iter().for_each(|n| floats(b, n)));
    let t = view(&mut bin, &|b| uvs.iter().for_each(|t| floats(b, &t.to_array())));
    let i = view(&mut bin, &|b| mesh.indices.iter().flatten().for_each(|i| b.extend(i.to_le_bytes())));
    let bounds = mesh.bounds();
    let count = mesh.positions.len();
    let json = serde_json::json!({
        "asset": { "version": "2.0", "generator": "lobes make-bench-knot" },
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": [
            { "bufferView": p, "componentType": 5126, "count": count, "type": "VEC3",
              "min": bounds.min.to_array(), "max": bounds.max.to_array() },
            { "bufferView": n, "componentType": 5126, "count": count, "type": "VEC3" },
            { "bufferView": t, "componentType": 5126, "count": count, "type": "VEC2" },
            { "bufferView": i, "componentType": 5125, "count": mesh.indices.len() * 3, "type": "SCALAR" },
        ],
        "meshes": [{ "name": "bench-knot", "primitives": [{ "attributes": { "POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2 }, "indices": 3 }] }],
        "nodes": [{ "mesh": 0 }],
        "scenes": [{ "nodes": [0] }],
        "scene": 0,
    });
    let bytes = glb::glb(json.to_string().as_bytes(), &bin);
    lobes::io::write_bytes_atomic(std::path::Path::new(&out), &bytes).expect("the file is written");
    println!("{out}: {} vertices, {} triangles, {} bytes", count, mesh.indices.len(), bytes.len());
}
