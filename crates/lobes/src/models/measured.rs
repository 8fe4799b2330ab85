//! Measured reflectance as a material: `{"model": "measured", "file": "PATH"}`.
//!
//! Citation: the format of the file (see [`crate::measured`]): J. Dupuy and W. Jakob, 2018, "An
//! Adaptive Parameterization for Efficient Material Acquisition and Rendering", ACM TOG 37(6), for
//! RGL `.bsdf` files; W. Matusik, H. Pfister, M. Brand and L. McMillan, 2003, "A Data-Driven
//! Reflectance Model", ACM TOG 22(3), for MERL `.binary` files. f, the sampler and its pdf are the format's own (see each reader); the
//! frame is the one of [`crate::bsdf`]: x along the measured sample's tangent.

use crate::bsdf::{Bsdf, Sample};
use crate::measured::{self, Data};
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use glam::Vec3;
use std::path::PathBuf;
use std::sync::Arc;

pub const PARAMS: &[Param] = &[Param::new(
    "file",
    "the measured data: an RGL .bsdf, a MERL .binary, or a samples file (.npy / .csv, N x 9)",
    Kind::File(measured::EXTENSIONS),
    0.0,
    0.0,
    Default::Required,
)];

pub const INFO: ModelInfo = ModelInfo {
    name: "measured",
    title: "Measured reflectance (tabulated data)",
    citation: "J. Dupuy and W. Jakob, 2018, An Adaptive Parameterization for Efficient Material Acquisition and \
               Rendering, ACM TOG 37(6) (RGL .bsdf); W. Matusik et al., 2003, A Data-Driven Reflectance \
               Model, ACM TOG 22(3) (MERL .binary)",
    params: PARAMS,
    reciprocity: Reciprocity::NotReciprocal("measured data holds whatever the instrument saw"),
};

/// A measured material: the file it was read from and its data (shared between copies).
#[derive(Debug, Clone)]
pub struct Measured {
    /// The file, as resolved (relative to the material or scene file that named it).
    pub file: PathBuf,
    pub data: Arc<Data>,
}

/// Two measured materials are equal when they were read from the same file.
impl PartialEq for Measured {
    fn eq(&self, other: &Measured) -> bool {
        self.file == other.file
    }
}

impl Measured {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        let file = f.path("file")?;
        let data = measured::load(&file).map_err(|e| f.err("file", e.to_string()))?;
        Ok(Measured { file, data: Arc::new(data) })
    }
}

impl Bsdf for Measured {
    #[inline]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.data.eval(wi, wo)
    }

    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        self.data.sample(wo, u)
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.data.pdf(wo, wi)
    }
}
