//! The sampling test cases, shared by the CPU sampling tests (`crates/lobes/tests/sampling.rs`)
//! and the GPU ones (`crates/lobes-gpu/tests/sampling.rs`), so that both run the same chi-square
//! cases: every model with at least three parameter sets, at three incident angles.

use glam::Vec3;
use lobes::Material;
use lobes::chi2::Chi2Config;
use serde_json::{Value, json};
use std::sync::OnceLock;

pub fn mat(v: Value) -> Material {
    Material::from_value(&v, "sampling test").unwrap_or_else(|e| panic!("test material {v} is invalid: {e}"))
}

pub fn preset(name: &str) -> Material {
    Material::preset(name).unwrap_or_else(|| panic!("no preset {name:?}"))
}

/// How a parameter set's chi-square grid is laid out.
#[derive(Debug, Clone, Copy)]
pub enum Layout {
    /// Equal-area: `res` rings over the sphere, 2 res sectors.
    Uniform(usize),
    /// Refined around the mirror direction of wo over `width` radians (a narrow lobe there, or
    /// an elongated one whose width is about `width`).
    Mirror(usize, f32),
}

pub struct Set {
    pub name: String,
    pub material: Material,
    pub layout: Layout,
    /// The sharpest lobe's exponent (for roughness alpha, the equivalent 2 / alpha^2). An `f32`
    /// lobe cos^n is resolved only to about n ulp(1) = n 6e-8 relative (a direction that is unit
    /// to one ulp moves cos^n by that much), so the pdf's mass is only that exact.
    #[allow(dead_code)] // the CPU tests size their mass tolerance with it; the GPU tests do not
    pub sharpness: f32,
}

pub fn set(name: &str, material: Material, layout: Layout, sharpness: f32) -> Set {
    Set { name: name.to_string(), material, layout, sharpness }
}

/// Every model with at least three parameter sets: isotropic, strongly anisotropic (where the
/// model has anisotropy), near-specular, and the model-specific ones the brief names.
pub fn sets() -> &'static [Set] {
    static SETS: OnceLock<Vec<Set>> = OnceLock::new();
    SETS.get_or_init(|| {
        use Layout::*;
        vec![
            // Lambert: no lobe; a grey, a coloured and a black one (f = 0 still has a density).
            set("lambert white_lambert", preset("white_lambert"), Uniform(40), 0.0),
            set("lambert coloured", mat(json!({"model": "lambert", "albedo": [0.9, 0.2, 0.05]})), Uniform(40), 0.0),
            set("lambert black", mat(json!({"model": "lambert", "albedo": 0.0})), Uniform(40), 0.0),
            // Phong (isotropic only): plastic, broad pure specular, near-specular.
            set("phong phong_plastic", preset("phong_plastic"), Uniform(40), 60.0),
            set(
                "phong broad n=3",
                mat(json!({"model": "phong", "diffuse": 0.0, "specular": 1.0, "exponent": 3.0})),
                Uniform(40),
                3.0,
            ),
            set(
                "phong near-specular n=2000",
                mat(json!({"model": "phong", "diffuse": 0.05, "specular": 0.9, "exponent": 2000.0})),
                Mirror(40, 0.022),
                2000.0,
            ),
            // Blinn-Phong (isotropic only).
            set("blinn_phong blinn_plastic", preset("blinn_plastic"), Uniform(40), 200.0),
            set(
                "blinn_phong broad n=5",
                mat(json!({"model": "blinn_phong", "diffuse": 0.0, "specular": 1.0, "exponent": 5.0})),
                Uniform(40),
                5.0,
            ),
            set(
                "blinn_phong near-specular n=4000",
                mat(json!({"model": "blinn_phong", "diffuse": 0.02, "specular": 0.9, "exponent": 4000.0})),
                Mirror(40, 0.032),
                4000.0,
            ),
            // Lafortune: the notes' steel, anisotropic cx != cy, retro-reflective, near-specular.
            set("lafortune matte_finished_steel", preset("matte_finished_steel"), Uniform(40), 196.0),
            set(
                "lafortune anisotropic cx=-1.1 cy=-0.6",
                mat(json!({"model": "lafortune", "diffuse": 0.1,
                           "lobes": [{"cx": -1.1, "cy": -0.6, "cz": 1.0, "n": 30.0}]})),
                Uniform(40),
                30.0,
            ),
            set(
                "lafortune retro-reflective",
                mat(json!({"model": "lafortune", "diffuse": 0.2,
                           "lobes": [{"cxy": 0.9, "cz": 0.9, "n": 40.0}, {"cxy": -1.0, "cz": 1.0, "n": 20.0}]})),
                Uniform(40),
                40.0,
            ),
            set(
                "lafortune near-specular n=3000",
                mat(json!({"model": "lafortune", "diffuse": 0.0, "lobes": [{"cxy": -1.0, "cz": 1.0, "n": 3000.0}]})),
                Mirror(40, 0.018),
                3000.0,
            ),
            // Banks: the specular lobe is a cone around T, so a finer uniform grid for the sharp one.
            set("banks banks_brushed", preset("banks_brushed"), Uniform(40), 60.0),
            set(
                "banks broad n=2",
                mat(json!({"model": "banks", "kd": 0.5, "ks": 0.5, "exponent": 2.0})),
                Uniform(40),
                2.0,
            ),
            set(
                "banks near-specular n=1000",
                mat(json!({"model": "banks", "kd": 0.0, "ks": 1.0, "exponent": 1000.0})),
                Uniform(60),
                1000.0,
            ),
            // Ward: isotropic, strongly anisotropic, near-specular; all three variants.
            set(
                "ward isotropic duer a=0.15",
                mat(json!({"model": "ward", "variant": "duer", "diffuse": 0.2, "specular": 0.3,
                           "alpha_x": 0.15, "alpha_y": 0.15})),
                Uniform(40),
                89.0,
            ),
            set("ward brushed_aluminium", preset("brushed_aluminium"), Mirror(40, 0.2), 1250.0),
            set("ward rolled_brass", preset("rolled_brass"), Mirror(40, 0.2), 556.0),
            set(
                "ward near-specular a=0.02,0.03",
                mat(json!({"model": "ward", "variant": "ward", "diffuse": 0.0, "specular": 0.8,
                           "alpha_x": 0.02, "alpha_y": 0.03})),
                Mirror(40, 0.035),
                5000.0,
            ),
            // Cook-Torrance: both distributions, every shadowing and Fresnel option.
            set(
                "cook_torrance isotropic ggx a=0.3",
                mat(json!({"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.3, "alpha_y": 0.3,
                           "fresnel": "schlick", "shadowing": "smith_correlated", "diffuse": 0.1})),
                Uniform(40),
                22.0,
            ),
            set("cook_torrance ggx_anisotropic", preset("ggx_anisotropic"), Mirror(40, 0.2), 800.0),
            set("cook_torrance brushed_gold", preset("brushed_gold"), Mirror(40, 0.2), 312.0),
            set(
                "cook_torrance near-specular ggx a=0.02",
                mat(json!({"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.02, "alpha_y": 0.02,
                           "fresnel": "none", "shadowing": "v_cavity"})),
                Mirror(40, 0.03),
                5000.0,
            ),
            set(
                "cook_torrance near-specular beckmann a=0.02,0.05",
                mat(json!({"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.02,
                           "alpha_y": 0.05, "fresnel": "conductor", "shadowing": "smith_separable"})),
                Mirror(40, 0.05),
                5000.0,
            ),
            // Ashikhmin-Shirley.
            set(
                "ashikhmin_shirley isotropic n=100",
                mat(json!({"model": "ashikhmin_shirley", "rs": 0.1, "rd": 0.3, "nu": 100.0, "nv": 100.0})),
                Uniform(40),
                100.0,
            ),
            set("ashikhmin_shirley satin", preset("satin"), Uniform(40), 180.0),
            set("ashikhmin_shirley brushed_metal_as", preset("brushed_metal_as"), Mirror(40, 0.2), 1000.0),
            set(
                "ashikhmin_shirley near-specular n=10000",
                mat(json!({"model": "ashikhmin_shirley", "rs": 0.9, "rd": 0.0, "nu": 10000.0, "nv": 10000.0})),
                Mirror(40, 0.02),
                10000.0,
            ),
            // Kajiya-Kay: a cone lobe like Banks.
            set("kajiya_kay silk_fibres", preset("silk_fibres"), Uniform(40), 80.0),
            set(
                "kajiya_kay broad n=2",
                mat(json!({"model": "kajiya_kay", "kd": 1.0, "ks": 0.5, "exponent": 2.0})),
                Uniform(40),
                2.0,
            ),
            set(
                "kajiya_kay near-specular n=2000",
                mat(json!({"model": "kajiya_kay", "kd": 0.0, "ks": 1.0, "exponent": 2000.0})),
                Uniform(60),
                2000.0,
            ),
            // Fake fur: the preset, a dense coat (alpha_f near 1), a sparse one with elevation.
            set("fakefur brown_fur", preset("brown_fur"), Uniform(40), 64.0),
            set(
                "fakefur dense",
                mat(json!({"model": "fakefur", "skin": "skin", "density": 20000.0, "hair_length": 1.0,
                           "radius_base": 0.01, "radius_top": 0.005, "exponent": 60.0})),
                Uniform(40),
                64.0,
            ),
            set("fakefur sparse_white_fur (elevation 30)", preset("sparse_white_fur"), Uniform(40), 201.0),
        ]
    })
}

/// Incident (wo) polar angles of the chi-square cases, degrees; the azimuth is 30 degrees.
pub const WO_THETA: [f32; 3] = [0.0, 45.0, 80.0];
pub const WO_PHI: f32 = 30.0;

/// A unit direction from polar and azimuthal angles in degrees.
pub fn dir_deg(theta: f32, phi: f32) -> Vec3 {
    let (st, ct) = theta.to_radians().sin_cos();
    let (sp, cp) = phi.to_radians().sin_cos();
    Vec3::new(st * cp, st * sp, ct)
}

pub fn mirror(wo: Vec3) -> Vec3 {
    Vec3::new(-wo.x, -wo.y, wo.z)
}

pub fn samples_per_case() -> usize {
    std::env::var("LOBES_CHI2_SAMPLES").ok().and_then(|s| s.parse().ok()).unwrap_or(1_000_000)
}

/// The chi-square grid of a parameter set's layout, with [`samples_per_case`] samples.
#[allow(dead_code)] // the GPU tests size their runs with `config_with`
pub fn config(layout: Layout, wo: Vec3, seed: u64) -> Chi2Config {
    config_with(samples_per_case(), layout, wo, seed)
}

/// The chi-square grid of a parameter set's layout, with `n` samples.
pub fn config_with(n: usize, layout: Layout, wo: Vec3, seed: u64) -> Chi2Config {
    match layout {
        Layout::Uniform(res) => Chi2Config::new(n, res, 2 * res, seed),
        Layout::Mirror(res, width) => Chi2Config::new(n, res, 2 * res, seed).with_focus(mirror(wo), width),
    }
}
