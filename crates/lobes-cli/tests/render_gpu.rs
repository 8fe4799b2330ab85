//! `lobes render --gpu` and `lobes bench --gpu` (on lavapipe in CI): the GPU image agrees with
//! the CPU image through `lobes diff`, bad combinations are refused before anything is written,
//! and a missing adapter says how to get one. The renderer's own agreement tests are in
//! crates/lobes-gpu/tests/render_agreement.rs.

mod common;
use common::{lobes, ok, scratch};
use std::process::Command;

/// A small sphere-and-floor scene lit by a point light (no environment: no noise beyond the
/// pixel filter's).
fn scene(extra: &str) -> String {
    format!(
        "[film]\nwidth = 24\nheight = 24\n[render]\nspp = 256\nintegrator = \"direct\"\n\
         [camera]\nposition = [0, 0.5, 4]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [[lights]]\ntype = \"point\"\nposition = [2, 3, 3]\nintensity = 20\n\
         [[shapes]]\ntype = \"sphere\"\nmaterial = \"brushed_aluminium\"\ntangent = \"uv\"\n\
         [[shapes]]\ntype = \"plane\"\nrotate = {{ axis = [1, 0, 0], angle = -90 }}\ntranslate = [0, -1, 0]\n\
         material = {{ model = \"lambert\", albedo = 0.5 }}\n{extra}"
    )
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn gpu_render_writes_what_the_cpu_renders() {
    let dir = scratch("render");
    let file = dir.join("scene.toml");
    std::fs::write(&file, scene("")).unwrap();
    let (cpu, gpu, png) = (dir.join("cpu.exr"), dir.join("gpu.exr"), dir.join("gpu.png"));
    let f = file.to_str().unwrap();
    ok(&lobes(&["render", f, "-o", cpu.to_str().unwrap(), "-q"]));
    let out = lobes(&["render", f, "-o", gpu.to_str().unwrap(), "--gpu"]);
    ok(&out);
    // The timing line names the adapter and the dispatches.
    assert!(stderr(&out).contains("dispatches"), "{}", stderr(&out));
    ok(&lobes(&["render", f, "-o", png.to_str().unwrap(), "--gpu", "-q", "--spp", "4", "--seed", "3"]));
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (24, 24));
    let out = lobes(&["diff", cpu.to_str().unwrap(), gpu.to_str().unwrap(), "--json"]);
    ok(&out);
    let d: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mean_abs = d["mean_abs"].as_f64().unwrap();
    // Both carry pixel-filter noise at 256 spp on the sphere's edge and highlight; bias would
    // show as a mean far above it.
    assert!(mean_abs > 0.0 && mean_abs < 0.01, "mean |GPU - CPU| {mean_abs}");
}

#[test]
fn bad_combinations_are_refused_and_write_nothing() {
    let dir = scratch("refused");
    let out_file = dir.join("out.exr");
    let o = out_file.to_str().unwrap();
    let plain = dir.join("plain.toml");
    std::fs::write(&plain, scene("")).unwrap();
    let out = lobes(&["render", plain.to_str().unwrap(), "-o", o, "--gpu", "--threads", "2"]);
    assert!(!out.status.success() && stderr(&out).contains("--threads"), "{}", stderr(&out));
    // Fur over fur five deep has no GLSL form (four hair layers at most).
    let fur = "{ model = \"fakefur\", skin = ".repeat(5) + "\"white_lambert\"" + &" }".repeat(5);
    let deep = dir.join("deep-fur.toml");
    std::fs::write(&deep, scene(&format!("[[shapes]]\ntype = \"disc\"\nmaterial = {fur}\n"))).unwrap();
    let out = lobes(&["render", deep.to_str().unwrap(), "-o", o, "--gpu"]);
    assert!(!out.status.success(), "fur five deep rendered on the GPU");
    assert!(stderr(&out).contains("no GLSL form") && stderr(&out).contains("FAKEFUR_MAX_LAYERS"), "{}", stderr(&out));
    assert!(!out_file.exists());
}

#[cfg(target_os = "linux")]
#[test]
fn no_adapter_says_how_to_get_one() {
    let dir = scratch("no-adapter");
    let file = dir.join("scene.toml");
    std::fs::write(&file, scene("")).unwrap();
    // Metal does not exist on Linux: wgpu finds no adapter.
    let out = Command::new(env!("CARGO_BIN_EXE_lobes"))
        .args(["render", file.to_str().unwrap(), "-o", dir.join("o.png").to_str().unwrap(), "--gpu"])
        .env("WGPU_BACKEND", "metal")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(stderr(&out).contains("scripts/setup.sh"), "{}", stderr(&out));
    assert!(!dir.join("o.png").exists());
}

#[test]
fn gpu_bench_reports_frames_per_second() {
    let out = lobes(&["bench", "--gpu", "--size", "32x18", "--frames", "1", "--json", "white_lambert", "brown_fur"]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((v["width"].as_u64(), v["height"].as_u64()), (Some(32), Some(18)));
    assert!(!v["adapter"].as_str().unwrap().is_empty());
    let rows = v["materials"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert!(r["fps"].as_f64().unwrap() > 0.0 && r["compile_s"].as_f64().unwrap() >= 0.0, "{r}");
    }
    let out = lobes(&["bench", "--gpu", "--size", "0x10"]);
    assert!(!out.status.success() && stderr(&out).contains("out of range"), "{}", stderr(&out));
}
