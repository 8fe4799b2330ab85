//! Writes the project's generated environment maps:
//!
//! - `bench-sky.exr`: [`lobes::envmap::bench_sky`]`(512, 256)`, the sky Mitsuba's bench scene
//!   uses (identical texels to `write_env()` in `shared/anchors/mitsuba_render.py`);
//! - `studio.exr`: [`lobes::envmap::studio`]`(512, 256)`, the gallery's studio lighting.
//!
//! Usage: `cargo run --release -p lobes --example make-envmaps [-- OUTPUT_FOLDER]`; the folder
//! defaults to `scenes/env` of the repository and must exist.

use lobes::envmap::{EnvMap, bench_sky, studio, write_exr};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1);
    let out = match (args.next(), args.next()) {
        (None, _) => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes/env"),
        (Some(folder), None) => PathBuf::from(folder),
        (Some(_), Some(_)) => {
            eprintln!("usage: make-envmaps [OUTPUT_FOLDER]");
            return ExitCode::FAILURE;
        }
    };
    if !out.is_dir() {
        eprintln!("error: output folder {} does not exist", out.display());
        return ExitCode::FAILURE;
    }
    let (w, h) = (512, 256);
    for (name, data) in [("bench-sky.exr", bench_sky(w, h)), ("studio.exr", studio(w, h))] {
        let path = out.join(name);
        if let Err(e) = write_exr(&path, w, h, &data) {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
        // Read it back as the renderer will, to report what was written.
        match EnvMap::from_file(&path, 0.0) {
            Ok(env) => {
                let max = data.iter().map(|c| c.max_element()).fold(0.0f32, f32::max);
                let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
                println!(
                    "wrote {} ({} x {}, {bytes} bytes, max radiance {max})",
                    path.display(),
                    env.width(),
                    env.height()
                );
            }
            Err(e) => {
                eprintln!("error: the written map does not load: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
