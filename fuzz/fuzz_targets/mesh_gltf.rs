//! glTF meshes (JSON; buffers they name resolve next to the file, where there are none), read as a scene's mesh shape reads them.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    let _ = lobes_render::geometry::Mesh::load(&common::file_with(bytes, "gltf"));
});
