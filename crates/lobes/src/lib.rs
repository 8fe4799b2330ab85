//! lobes: anisotropic reflectance models, evaluated, validated and batch-evaluated on the CPU.
//!
//! - [`bsdf`]: the [`Bsdf`] trait and the frame contract every model follows.
//! - [`frame`]: shading frames from a normal and a tangent; tangent rotation; orientation angle.
//! - [`models`]: one file per model, each with its citation and parameter table.
//! - [`params`]: parameter tables and the validating reader behind material files.
//! - [`material`]: [`Material`], the enum over all models, and how materials are read.
//! - [`presets`]: published fits and hand-made materials.
//! - [`batch`]: parallel SIMD evaluation over structure-of-arrays directions.
//! - [`math`]: vectorisable `f32` pow / exp / log2.
//! - [`measured`]: readers of measured reflectance (RGL `.bsdf`).
//! - [`io`]: atomic file output (temporary file, then rename).
//! - [`table`]: N x K tables of numbers from `.npy` and `.csv` files.
//! - [`rng`]: the seeded PCG32 generator.

pub mod albedo;
pub mod angles;
pub mod batch;
pub mod bsdf;
pub mod chi2;
pub mod envmap;
pub mod fit;
pub mod frame;
pub mod glsl;
pub mod io;
pub mod lanes;
pub mod lighting;
pub mod material;
pub mod math;
pub mod measured;
pub mod microfacet;
pub mod models;
pub mod params;
pub mod presets;
pub mod rng;
pub mod sampling;
pub mod table;

pub use bsdf::Bsdf;
pub use frame::{Frame, FrameError};
pub use material::{DATA_MODELS, MODELS, Material, all_models, source_value};
pub use params::MaterialError;
