//! Radiance HDR images, read as environment maps and as textures.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| common::image(bytes, "hdr"));
