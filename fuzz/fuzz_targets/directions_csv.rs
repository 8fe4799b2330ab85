//! .csv tables: direction pairs (`lobes eval --dirs`, N x 6) and samples files (N x 9, a
//! measured material and fitting input).
#![no_main]
#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| {
    let _ = lobes::table::read_table(&common::measured(bytes, "csv"), 6);
});
