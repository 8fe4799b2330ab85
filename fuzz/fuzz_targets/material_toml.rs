//! Material TOML text, as material files and inline TOML are read.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|text: &str| {
    if let Ok(m) = lobes::Material::from_toml_str(text, "fuzz.toml") {
        common::check_material(&m);
    }
});
