//! The GPU gives the CPU's values: every model (every Cook-Torrance and Ward variant, fake fur
//! over several skins) on 10^5 direction pairs, compared with `lobes::batch::eval_batch`.
//!
//! Tolerance (float32 on both sides), per channel:
//! - where the CPU value exceeds 1e-6, |gpu - cpu| / cpu <= 1e-4;
//! - where it is at most 1e-6, |gpu - cpu| <= 1e-6.
//!
//! The pairs: 70% uniform on both hemispheres; 10% grazing (one or both cosines between 1e-6 and
//! 1e-3); 5% mirror pairs (half vector exactly along the normal); 5% pairs reflected about a
//! random half vector, or retro-reflected; 5% directions in the coordinate planes, along the normal
//! or along a fur tangent; 5% at or below the horizon (both sides must give exactly 0).

use glam::Vec3;
use lobes::Material;
use lobes::batch::{SoaVec, eval_batch};
use lobes::presets::REPRESENTATIVE;
use lobes::rng::Rng;
use lobes_gpu::Gpu;
use std::f64::consts::PI;
use std::time::Instant;

const PAIRS: usize = 100_000;
/// Above this CPU value the error is relative, at or below it absolute (see the module docs).
const SMALL: f64 = 1e-6;
const MAX_REL: f64 = 1e-4;
const MAX_ABS: f64 = 1e-6;

/// A unit vector from f64 components, rounded to f32.
fn unit(x: f64, y: f64, z: f64) -> Vec3 {
    let l = (x * x + y * y + z * z).sqrt();
    Vec3::new((x / l) as f32, (y / l) as f32, (z / l) as f32)
}

/// The direction with cosine `c` to the normal and azimuth `phi`.
fn polar(c: f64, phi: f64) -> Vec3 {
    let s = (1.0 - c * c).max(0.0).sqrt();
    unit(s * phi.cos(), s * phi.sin(), c)
}

fn uniform_dir(rng: &mut Rng) -> Vec3 {
    polar(rng.uniform_f64(), 2.0 * PI * rng.uniform_f64())
}

/// A cosine between 1e-6 and 1e-3, log-uniform.
fn grazing_cos(rng: &mut Rng) -> f64 {
    10f64.powf(-3.0 - 3.0 * rng.uniform_f64())
}

/// A direction in a coordinate plane, along the normal, or along a fur tangent (15 or 30 degrees
/// above T, the presets' hair elevations).
fn special_dir(rng: &mut Rng) -> Vec3 {
    match (rng.uniform() * 4.0) as u32 {
        0 => Vec3::Z,
        1 => polar(15f64.to_radians().sin(), 0.0),
        2 => polar(30f64.to_radians().sin(), 0.0),
        _ => {
            let c = rng.uniform_f64();
            let s = (1.0 - c * c).sqrt();
            // The x-z or y-z plane, either side, with the other component exactly 0 (the cosine
            // and sine of the plane's azimuth in floating point would not give an exact 0).
            let (x, y) = match (rng.uniform() * 4.0) as u32 {
                0 => (s, 0.0),
                1 => (0.0, s),
                2 => (-s, 0.0),
                _ => (0.0, -s),
            };
            unit(x, y, c)
        }
    }
}

/// `wi` reflected about the unit half vector `h` (f64), or None below the horizon.
fn reflect_about(wi: Vec3, h: [f64; 3]) -> Option<Vec3> {
    let w = [wi.x as f64, wi.y as f64, wi.z as f64];
    let d = w[0] * h[0] + w[1] * h[1] + w[2] * h[2];
    let o = [2.0 * d * h[0] - w[0], 2.0 * d * h[1] - w[1], 2.0 * d * h[2] - w[2]];
    (o[2] > 1e-3).then(|| unit(o[0], o[1], o[2]))
}

/// The test's pairs (see the module docs), seeded.
fn pairs(n: usize, seed: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut rng = Rng::new(seed);
    let (mut wi, mut wo) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        let (i, o) = match k % 20 {
            0..14 => (uniform_dir(&mut rng), uniform_dir(&mut rng)),
            14 | 15 => {
                let g = polar(grazing_cos(&mut rng), 2.0 * PI * rng.uniform_f64());
                match (rng.uniform() * 3.0) as u32 {
                    0 => (g, uniform_dir(&mut rng)),
                    1 => (uniform_dir(&mut rng), g),
                    _ => (g, polar(grazing_cos(&mut rng), 2.0 * PI * rng.uniform_f64())),
                }
            }
            16 => {
                let i = uniform_dir(&mut rng);
                (i, Vec3::new(-i.x, -i.y, i.z))
            }
            17 => {
                let i = uniform_dir(&mut rng);
                if rng.uniform() < 0.2 {
                    (i, i)
                } else {
                    // A half vector within 60 degrees of the normal: the specular peaks.
                    let h = polar(0.5 + 0.5 * rng.uniform_f64(), 2.0 * PI * rng.uniform_f64());
                    let h = [h.x as f64, h.y as f64, h.z as f64];
                    (i, reflect_about(i, h).unwrap_or(Vec3::new(-i.x, -i.y, i.z)))
                }
            }
            18 => (special_dir(&mut rng), special_dir(&mut rng)),
            _ => {
                let below = match (rng.uniform() * 4.0) as u32 {
                    0 => Vec3::X,
                    1 => unit(1.0, 1.0, 1e-9),
                    2 => polar(1e-8, 1.0),
                    _ => polar(-rng.uniform_f64(), 2.0 * PI * rng.uniform_f64()),
                };
                if rng.uniform() < 0.5 { (below, uniform_dir(&mut rng)) } else { (uniform_dir(&mut rng), below) }
            }
        };
        wi.push(i);
        wo.push(o);
    }
    (wi, wo)
}

fn material(json: &str) -> Material {
    Material::from_json_str(json, "agreement test").unwrap_or_else(|e| panic!("{e}"))
}

/// Every model and variant: the representative presets, the anisotropic Lafortune preset, the 18
/// Cook-Torrance combinations, the three Ward normalisations and fake fur over four skins.
fn materials() -> Vec<(String, Material)> {
    let mut out: Vec<(String, Material)> =
        REPRESENTATIVE.iter().map(|&n| (n.to_string(), Material::preset(n).expect("preset"))).collect();
    for n in ["anisotropic_steel_lafortune", "sparse_white_fur"] {
        out.push((n.to_string(), Material::preset(n).expect("preset")));
    }
    for d in ["ggx", "beckmann"] {
        for s in ["smith_separable", "smith_correlated", "v_cavity"] {
            for f in ["none", "schlick", "conductor"] {
                let fresnel_params = match f {
                    "schlick" => r#", "f0": [0.9, 0.6, 0.3]"#,
                    "conductor" => r#", "eta": [0.17, 0.43, 1.46], "k": [3.6, 2.4, 1.9]"#,
                    _ => "",
                };
                let json = format!(
                    r#"{{"model": "cook_torrance", "distribution": "{d}", "shadowing": "{s}", "fresnel": "{f}",
                        "alpha_x": 0.07, "alpha_y": 0.4, "diffuse": [0.02, 0.03, 0.04]{fresnel_params}}}"#
                );
                out.push((format!("cook_torrance {d} {s} {f}"), material(&json)));
            }
        }
    }
    for v in ["ward", "duer", "balanced"] {
        let json = format!(
            r#"{{"model": "ward", "variant": "{v}", "diffuse": [0.1, 0.05, 0.02], "specular": [0.4, 0.35, 0.2],
                "alpha_x": 0.05, "alpha_y": 0.25}}"#
        );
        out.push((format!("ward {v}"), material(&json)));
    }
    for skin in ["brushed_gold", "brushed_aluminium", "white_lambert"] {
        let json = format!(r#"{{"model": "fakefur", "skin": "{skin}", "density": 120.0, "hair_elevation": 30.0}}"#);
        out.push((format!("fakefur over {skin}"), material(&json)));
    }
    out
}

/// The largest errors of one material.
#[derive(Default)]
struct Errors {
    max_rel: f64,
    worst_rel: usize,
    max_abs_small: f64,
    worst_abs: usize,
}

fn compare(cpu: &SoaVec, gpu: &[Vec3]) -> Errors {
    let mut e = Errors::default();
    for (k, g) in gpu.iter().enumerate() {
        for (c, g) in [(cpu.x[k], g.x), (cpu.y[k], g.y), (cpu.z[k], g.z)] {
            let (c, g) = (c as f64, g as f64);
            if c.abs() > SMALL {
                let rel = (g - c).abs() / c.abs();
                if rel > e.max_rel {
                    (e.max_rel, e.worst_rel) = (rel, k);
                }
            } else if (g - c).abs() > e.max_abs_small {
                (e.max_abs_small, e.worst_abs) = ((g - c).abs(), k);
            }
        }
    }
    e
}

#[test]
fn gpu_matches_cpu_for_every_model() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    println!("adapter: {}", gpu.adapter_name());
    let (wi, wo) = pairs(PAIRS, 2024);
    let (swi, swo) = (SoaVec::from_vecs(&wi), SoaVec::from_vecs(&wo));
    let mut failures = Vec::new();
    println!("{:<44} {:>12} {:>12} {:>9}", "material", "max rel", "max abs<=1e-6", "GPU s");
    for (name, m) in materials() {
        let mut cpu = SoaVec::zeros(PAIRS);
        eval_batch(&m, swi.view(), swo.view(), cpu.view_mut(), false);
        let t = Instant::now();
        let out = gpu.eval(&m, &wi, &wo).unwrap_or_else(|e| panic!("{name}: {e}"));
        let secs = t.elapsed().as_secs_f64();
        assert_eq!(out.len(), PAIRS);
        let e = compare(&cpu, &out);
        println!("{name:<44} {:>12.3e} {:>12.3e} {secs:>9.3}", e.max_rel, e.max_abs_small);
        for (bad, k, what) in
            [(e.max_rel > MAX_REL, e.worst_rel, "relative"), (e.max_abs_small > MAX_ABS, e.worst_abs, "absolute")]
        {
            if bad {
                failures.push(format!(
                    "{name}: {what} error too large at pair {k}: wi = {:?}, wo = {:?}, cpu = {:?}, gpu = {:?}",
                    wi[k],
                    wo[k],
                    cpu.get(k),
                    out[k]
                ));
            }
        }
        // Below the horizon both sides give exactly 0 (the frame contract).
        for k in (19..PAIRS).step_by(20) {
            assert_eq!(out[k], cpu.get(k), "{name}: pair {k} at or below the horizon");
        }
    }
    assert!(failures.is_empty(), "GPU and CPU disagree:\n{}", failures.join("\n"));
}

#[test]
fn pair_classes_are_what_the_docs_say() {
    let (wi, wo) = pairs(2000, 7);
    for k in 0..2000 {
        let (i, o) = (wi[k], wo[k]);
        assert!((i.length() - 1.0).abs() < 1e-6 && (o.length() - 1.0).abs() < 1e-6, "pair {k} not unit");
        match k % 20 {
            14 | 15 => assert!(i.z.min(o.z) <= 1.01e-3 && i.z.min(o.z) >= 0.99e-6, "pair {k} not grazing"),
            16 => assert!(i.x == -o.x && i.y == -o.y && i.z == o.z, "pair {k} not a mirror pair"),
            19 => assert!(i.z <= 1e-8 || o.z <= 1e-8, "pair {k} not at the horizon"),
            _ => assert!(i.z >= 0.0 && o.z >= 0.0, "pair {k} below the horizon"),
        }
    }
}
