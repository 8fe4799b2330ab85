//! Material JSON text, as `lobes eval '{...}'` and Python's `Material(json)` read it.
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|text: &str| {
    if let Ok(m) = lobes::Material::from_json_str(text, "fuzz.json") {
        common::check_material(&m);
    }
});
