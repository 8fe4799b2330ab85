//! RGL material database files (.bsdf tensor files).
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    common::measured(bytes, "bsdf");
});
