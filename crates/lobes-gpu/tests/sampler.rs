//! `shaders/render/sampler.glsl` against `lobes_render::sampler`: the GPU's Sobol' points are
//! the CPU's, bit for bit, for the same index and seeds, and its groups are numbered alike.

use glam::Vec3;
use lobes::rng::Rng;
use lobes_gpu::Gpu;
use lobes_gpu::render::SAMPLER_GLSL;
use lobes_render::sampler::{Use, group, point_with_seeds};

#[test]
fn gpu_sobol_points_are_the_cpus() {
    let gpu = Gpu::new().expect("a GPU adapter (scripts/setup.sh installs lavapipe)");
    // The pair's components carry the index as a float (exact below 2^24) and the three seeds
    // as float bit patterns, kept to normal finite floats (exponent bits neither all zeros nor
    // all ones) so that no device flushes or rejects them.
    let mut rng = Rng::new(9);
    let mut seed = || {
        let bits = (rng.uniform_f64() * 4294967296.0) as u32;
        (bits & 0x807f_ffff) | ((1 + (bits >> 23) % 254) << 23)
    };
    let (mut wi, mut wo, mut want) = (Vec::new(), Vec::new(), Vec::new());
    for index in (0..300u32).chain([1023, 4096, 65535, 1 << 20, (1 << 24) - 1]) {
        let seeds = [seed(), seed(), seed()];
        wi.push(Vec3::new(index as f32, f32::from_bits(seeds[0]), f32::from_bits(seeds[1])));
        wo.push(Vec3::new(f32::from_bits(seeds[2]), 0.0, 0.0));
        let [x, y] = point_with_seeds(index, seeds);
        want.push(Vec3::new(x, y, 0.0));
    }
    let globals = format!("{}\n{}\n{SAMPLER_GLSL}", lobes::glsl::COMMON, lobes::glsl::SAMPLING);
    let expression = "vec3(point(uint(wi.x), uvec3(floatBitsToUint(wi.y), floatBitsToUint(wi.z), \
                      floatBitsToUint(wo.x))), 0.0)";
    let got = gpu.eval_glsl("sobol point", &globals, expression, &wi, &wo).unwrap_or_else(|e| panic!("{e}"));
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g.to_array().map(f32::to_bits), w.to_array().map(f32::to_bits), "pair {k}: GPU {g}, CPU {w}");
    }
}

#[test]
fn gpu_groups_are_numbered_as_on_the_cpu() {
    let gpu = Gpu::new().expect("a GPU adapter (scripts/setup.sh installs lavapipe)");
    // (depth, lights, what) as small floats; what 4 + l is light l.
    let (mut wi, mut want) = (Vec::new(), Vec::new());
    for depth in 1..8u32 {
        for lights in [0usize, 1, 3, 9] {
            let uses = [Use::Environment, Use::Material, Use::Strategy, Use::Roulette];
            for (what, u) in uses.into_iter().chain((0..lights).map(Use::Light)).enumerate() {
                wi.push(Vec3::new(depth as f32, lights as f32, what as f32));
                want.push(Vec3::new(group(depth, lights, u) as f32, 0.0, 0.0));
            }
        }
    }
    let wo = vec![Vec3::ZERO; wi.len()];
    let expression = "vec3(float(group(uint(wi.x), uint(wi.y), uint(wi.z))), 0.0, 0.0)";
    let globals = format!("{}\n{}\n{SAMPLER_GLSL}", lobes::glsl::COMMON, lobes::glsl::SAMPLING);
    let got = gpu.eval_glsl("sampler groups", &globals, expression, &wi, &wo).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(got, want);
}
