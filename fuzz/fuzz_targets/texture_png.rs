//! PNG textures (colour and data encodings), and PNG as an environment map.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    common::image(bytes, "png");
    let path = common::file_with(bytes, "png");
    let _ = lobes_render::texture::Texture::load(&path, lobes_render::texture::Encoding::Srgb);
});
