//! The compute path itself, independent of the models: a known GLSL expression comes back exactly,
//! batches split across dispatches keep their order, and bad input is an error.

use glam::Vec3;
use lobes_gpu::{Gpu, GpuError};

fn pairs(n: usize) -> (Vec<Vec3>, Vec<Vec3>) {
    let wi = (0..n).map(|k| Vec3::new(k as f32, 0.5, -(k as f32))).collect();
    let wo = (0..n).map(|k| Vec3::new(1.0, k as f32 * 0.25, 2.0)).collect();
    (wi, wo)
}

#[test]
fn expression_round_trips_in_order_across_split_batches() {
    let gpu = Gpu::new().expect("a GPU adapter (scripts/setup.sh installs lavapipe)");
    println!("adapter: {}", gpu.adapter_name());
    // Products and sums of small integers and quarters are exact in f32 on any device.
    let globals = "vec3 combine(vec3 a, vec3 b) { return a * b + vec3(1.0, 2.0, 3.0); }";
    let n = 1000;
    let (wi, wo) = pairs(n);
    let want: Vec<Vec3> = wi.iter().zip(&wo).map(|(a, b)| *a * *b + Vec3::new(1.0, 2.0, 3.0)).collect();
    assert_eq!(gpu.eval_glsl("combine", globals, "combine(wi, wo)", &wi, &wo).unwrap(), want);
    // 1000 pairs in dispatches of 97: ten full chunks and a partial one.
    let small = gpu.with_max_batch(97);
    assert_eq!(small.max_batch(), 97);
    assert_eq!(small.eval_glsl("combine", globals, "combine(wi, wo)", &wi, &wo).unwrap(), want);
    assert!(small.eval_glsl("combine", globals, "combine(wi, wo)", &[], &[]).unwrap().is_empty());
}

#[test]
fn bad_input_and_bad_shaders_are_errors() {
    let gpu = Gpu::new().expect("a GPU adapter (scripts/setup.sh installs lavapipe)");
    let (wi, wo) = pairs(4);
    let e = gpu.eval_glsl("sum", "", "wi + wo", &wi, &wo[..3]).unwrap_err();
    assert!(matches!(e, GpuError::Length { wi: 4, wo: 3 }), "{e}");
    let mut bad = wi.clone();
    bad[2].y = f32::NAN;
    let e = gpu.eval_glsl("sum", "", "wi + wo", &bad, &wo).unwrap_err();
    assert!(matches!(e, GpuError::Direction { index: 2, which: "wi", .. }), "{e}");
    let e = gpu.eval_glsl("broken", "", "undefined_function(wi)", &wi, &wo).unwrap_err();
    assert!(matches!(e, GpuError::Shader { .. }), "{e}");
    assert!(e.to_string().contains("undefined_function"), "{e}");
    // 0 / 0 on the device is reported, not returned.
    let e = gpu.eval_glsl("nan", "", "(wi - wi) / (wo - wo)", &wi, &wo).unwrap_err();
    assert!(matches!(e, GpuError::NonFinite { index: 0, .. }), "{e}");
}

#[test]
fn limits_and_bench_are_sane() {
    let gpu = Gpu::new().expect("a GPU adapter (scripts/setup.sh installs lavapipe)");
    assert!(gpu.max_batch() >= 1 && gpu.max_batch() <= gpu.batch_limit());
    assert_eq!(gpu.max_batch(), lobes_gpu::DEFAULT_MAX_BATCH.min(gpu.batch_limit()));
    let limit = gpu.batch_limit();
    let gpu = gpu.with_max_batch(usize::MAX);
    assert_eq!(gpu.max_batch(), limit);
    let gpu = gpu.with_max_batch(0);
    assert_eq!(gpu.max_batch(), 1);
    // A bench over split batches: 3000 pairs in dispatches of 1024.
    let gpu = gpu.with_max_batch(1024);
    let m = lobes::Material::preset("brushed_aluminium").unwrap();
    let (wi, wo) = (vec![Vec3::Z; 3000], vec![Vec3::new(0.0, 0.6, 0.8); 3000]);
    let b = gpu.bench_eval(&m, &wi, &wo, 3).unwrap();
    assert_eq!(b.pairs, 3000);
    assert!(b.compile_s >= 0.0 && b.kernel_evals_per_s > 0.0 && b.end_to_end_evals_per_s > 0.0, "{b:?}");
    assert!(b.kernel_evals_per_s.is_finite() && b.end_to_end_evals_per_s.is_finite(), "{b:?}");
}
