//! MERL BRDF database files (.binary).
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    common::measured(bytes, "binary");
});
