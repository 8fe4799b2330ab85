//! Without an adapter, `Gpu::new` is an error that says how to get one (its own test binary: it
//! sets `WGPU_BACKEND` for the whole process).

#[cfg(target_os = "linux")]
#[test]
fn no_adapter_is_an_error_naming_the_setup_script() {
    // Metal does not exist on Linux, so wgpu finds no adapter for it.
    // SAFETY: this test binary has no other test and starts no thread before this point.
    unsafe { std::env::set_var("WGPU_BACKEND", "metal") };
    let e = match lobes_gpu::Gpu::new() {
        Ok(gpu) => panic!("found an adapter on a Metal-only instance: {}", gpu.adapter_name()),
        Err(e) => e,
    };
    assert!(matches!(e, lobes_gpu::GpuError::NoAdapter { .. }), "{e}");
    let text = e.to_string();
    assert!(text.contains("scripts/setup.sh") && text.contains("mesa-vulkan-drivers"), "{text}");
}
