//! Wavefront OBJ meshes, read as a scene's mesh shape reads them.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    let _ = lobes_render::geometry::Mesh::load(&common::file_with(bytes, "obj"));
});
