//! Measured reflectance: readers for the formats lobes takes in, each in its own file with its
//! format's citation, and [`Data`], what a `measured` material ([`crate::models::measured`])
//! holds.
//!
//! - [`rgl`]: the RGL material database's `.bsdf` tensor files (RGB variant), via [`tensor`] and
//!   the sampling tables of [`warp`];
//! - [`merl`]: the MERL BRDF database's `.binary` files;
//! - [`samples`]: scattered samples (`.npy` / `.csv`, N x 9).

pub mod merl;
pub mod rgl;
pub mod samples;
pub mod tensor;
pub mod warp;

use crate::bsdf::{Bsdf, Sample};
use crate::params::MaterialError;
use glam::Vec3;
use std::path::Path;

/// The largest measured file read (bytes): every RGL file is a few megabytes and a MERL file 35
/// MB, so anything far larger is not one of them, and is refused before it is read.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// Measured data, by format.
#[derive(Debug)]
pub enum Data {
    Rgl(rgl::Rgl),
    Merl(merl::Merl),
    Samples(samples::Samples),
}

/// The extensions [`load`] reads.
/// Largest value of f (1/sr, per channel) a measured file may hold: ten orders of magnitude above
/// a white diffuser's 1/pi, and far enough below f32's limit that sums of bins and sample
/// weights f cos / pdf stay finite (a fuzzed MERL file of 1e43 gave infinite weights). RGL files
/// hold f as a product of tables (rgb x ndf / (4 sigma)); each of their tables is bounded by it
/// too (the seven shared RGL files peak at 600, in a sharp gloss's ndf).
pub const MAX_VALUE: f64 = 1e10;

pub const EXTENSIONS: &[&str] = &["bsdf", "binary", "npy", "csv"];

impl Data {
    /// The format's name, for `lobes info`.
    pub fn format(&self) -> &'static str {
        match self {
            Data::Rgl(_) => "RGL material database tensor file (Dupuy & Jakob 2018), RGB",
            Data::Merl(_) => "MERL BRDF database file (Matusik et al. 2003)",
            Data::Samples(_) => "samples file (N x 9: wi xyz, wo xyz, f rgb)",
        }
    }

    /// What the file says about itself and its layout, one `key: value` line each.
    pub fn describe(&self) -> Vec<(String, String)> {
        match self {
            Data::Rgl(r) => {
                let [n, v, c] = r.resolution;
                vec![
                    ("description".into(), r.description.clone()),
                    (
                        "kind".into(),
                        if r.isotropic {
                            "isotropic".into()
                        } else {
                            format!("anisotropic (azimuthal reduction {})", r.reduction)
                        },
                    ),
                    (
                        "resolution".into(),
                        format!(
                            "{} viewing elevations x {} azimuths; ndf {}x{}, vndf {}x{}, rgb {}x{}",
                            r.theta_i.len(),
                            r.phi_i.len(),
                            n[0],
                            n[1],
                            v[0],
                            v[1],
                            c[0],
                            c[1]
                        ),
                    ),
                ]
            }
            Data::Merl(m) => {
                let [h, d, p] = m.extents;
                let n = h * d * p;
                vec![
                    ("kind".into(), "isotropic".into()),
                    (
                        "resolution".into(),
                        format!("{h} x {d} x {p} bins (theta_h, theta_d, phi_d); {} of {n} not measured", m.missing),
                    ),
                ]
            }
            Data::Samples(s) => vec![
                ("kind".into(), "scattered samples, interpolated (Shepard, 8 nearest)".into()),
                ("resolution".into(), format!("{} samples", s.len())),
            ],
        }
    }
}

impl Bsdf for Data {
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        match self {
            Data::Rgl(r) => r.eval(wi, wo),
            Data::Merl(m) => m.eval(wi, wo),
            Data::Samples(s) => s.eval(wi, wo),
        }
    }

    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        match self {
            Data::Rgl(r) => r.sample(wo, u),
            Data::Merl(m) => m.sample(wo, u),
            Data::Samples(s) => s.sample(wo, u),
        }
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Data::Rgl(r) => r.pdf(wo, wi),
            Data::Merl(m) => m.pdf(wo, wi),
            Data::Samples(s) => s.pdf(wo, wi),
        }
    }
}

/// Reads a measured file, by its extension.
pub fn load(path: &Path) -> Result<Data, MaterialError> {
    let origin = path.display().to_string();
    let err = |message: String| MaterialError { origin: origin.clone(), field: String::new(), message };
    let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read the measured file: {e}")))?;
    if meta.is_dir() {
        return Err(err("is a folder, not a measured file".into()));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(err(format!(
            "is {} bytes; measured files are read up to {MAX_FILE_BYTES} bytes (1 GiB)",
            meta.len()
        )));
    }
    let ext = path.extension().and_then(|e| e.to_str());
    if let Some("npy" | "csv") = ext {
        return Ok(Data::Samples(samples::Samples::read(path)?));
    }
    let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read the measured file: {e}")))?;
    match ext {
        Some("bsdf") => Ok(Data::Rgl(rgl::Rgl::from_tensor(&tensor::TensorFile::parse(bytes, &origin)?)?)),
        Some("binary") => Ok(Data::Merl(merl::Merl::parse(&bytes, &origin)?)),
        _ => Err(err(format!(
            "unknown measured format; allowed extensions: {}",
            EXTENSIONS.iter().map(|e| format!(".{e}")).collect::<Vec<_>>().join(", ")
        ))),
    }
}
