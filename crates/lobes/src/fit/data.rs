//! What a fit is fitted to: direction pairs with the reflectance there, drawn from any material
//! (measured data, a samples file's own rows, or another model).
//!
//! Pairs are drawn in Rusinkiewicz's half/difference angles (S. Rusinkiewicz, 1998, "A new change
//! of variables for efficient BRDF representation", EGWR 98), with `theta_h = (pi/2) u^2`, the
//! spacing of the MERL tables (Matusik et al. 2003), so the specular peak is sampled as densely as
//! a measured isotropic BRDF is. Isotropic data is drawn over (theta_h, theta_d, phi_d) with
//! `phi_d` in [0, pi) (isotropy and reciprocity fold the rest); anisotropic data over all four
//! angles. The half vector's azimuth `phi_h` is drawn uniformly in both cases: isotropic data does
//! not depend on it, and a model with a tangent (Banks, Kajiya-Kay) sees every orientation. As
//! Ngan et al. 2005 did, pairs with either direction beyond 80 degrees from the normal are dropped.

use super::albedo::AlbedoData;
use crate::angles::half_diff_to_dirs;
use crate::batch::{SoaVec, eval_batch};
use crate::material::Material;
use crate::measured::Data;
use crate::rng::Rng;
use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// Directions farther than this from the normal are left out of fits (Ngan et al. 2005 drop
/// theta above about 80 degrees: measurements there are the least reliable, and every model's
/// grazing behaviour is its weakest part).
pub const MAX_THETA_DEGREES: f32 = 80.0;

/// Pairs drawn when fitting a material that is not a samples file.
pub const DEFAULT_PAIRS: usize = 16384;

/// The direction pairs of a fit and the data's f (without the cosine) at each.
#[derive(Debug, Clone)]
pub struct FitData {
    pub wi: SoaVec,
    pub wo: SoaVec,
    pub f: SoaVec,
    /// The data depends only on (theta_h, theta_d, phi_d): models are then fitted with their
    /// two roughnesses tied (see [`crate::fit::Space`]).
    pub isotropic: bool,
    /// What the pairs are, for the fit's report.
    pub sampling: String,
    /// The quadrature of the albedo term, for data that is a material (a samples file's f is
    /// known only at its rows).
    pub albedo: Option<AlbedoData>,
}

impl FitData {
    /// Pairs from `m`: a samples file's own rows, or `count` pairs drawn with `seed`.
    pub fn from_material(m: &Material, count: usize, seed: u64) -> Result<FitData, String> {
        if let Material::Measured(meas) = m
            && let Data::Samples(s) = &*meas.data
        {
            return FitData::from_pairs(&s.wi, &s.wo, &s.f, false, format!("the file's {} samples", s.len()));
        }
        if count == 0 {
            return Err("the number of fit pairs must be at least 1".into());
        }
        let isotropic = is_isotropic(m);
        let (wi, wo) = draw_pairs(count, isotropic, seed);
        let mut f = SoaVec::zeros(count);
        eval_batch(m, wi.view(), wo.view(), f.view_mut(), false);
        let space = if isotropic { "(theta_h, theta_d, phi_d)" } else { "(theta_h, phi_h, theta_d, phi_d)" };
        let sampling = format!("{count} pairs over {space}, seed {seed}");
        let data = FitData::from_pairs(&to_vecs(&wi), &to_vecs(&wo), &to_vecs(&f), isotropic, sampling)?;
        Ok(FitData { albedo: Some(AlbedoData::new(m, isotropic, seed)), ..data })
    }

    /// Pairs given directly. Every f must be finite and non-negative and every direction above
    /// the surface; an error names the first pair that is not.
    pub fn from_pairs(
        wi: &[Vec3],
        wo: &[Vec3],
        f: &[Vec3],
        isotropic: bool,
        sampling: String,
    ) -> Result<FitData, String> {
        if wi.is_empty() {
            return Err("there is nothing to fit to: the data has no samples".into());
        }
        if wi.len() != wo.len() || wi.len() != f.len() {
            return Err(format!(
                "{} wi, {} wo and {} f: the data's columns differ in length",
                wi.len(),
                wo.len(),
                f.len()
            ));
        }
        for (k, v) in f.iter().enumerate() {
            if !v.is_finite() || v.min_element() < 0.0 {
                return Err(format!("pair {k}: the data's f = {v} (finite and non-negative values only)"));
            }
            if !(wi[k].z > 0.0 && wo[k].z > 0.0) {
                return Err(format!("pair {k}: wi = {}, wo = {} (both must be above the surface)", wi[k], wo[k]));
            }
        }
        Ok(FitData {
            wi: SoaVec::from_vecs(wi),
            wo: SoaVec::from_vecs(wo),
            f: SoaVec::from_vecs(f),
            isotropic,
            sampling,
            albedo: None,
        })
    }

    pub fn len(&self) -> usize {
        self.wi.len()
    }

    pub fn is_empty(&self) -> bool {
        self.wi.is_empty()
    }
}

fn to_vecs(s: &SoaVec) -> Vec<Vec3> {
    (0..s.len()).map(|k| s.get(k)).collect()
}

/// Whether `m` is isotropic: what the file says for measured data; for a model, whether its
/// values survive turns about the normal ([`crate::albedo::is_isotropic`]).
pub fn is_isotropic(m: &Material) -> bool {
    if let Material::Measured(meas) = m {
        return match &*meas.data {
            Data::Rgl(r) => r.isotropic,
            Data::Merl(_) => true,
            Data::Samples(_) => false,
        };
    }
    crate::albedo::is_isotropic(m)
}

/// `count` pairs above the 80-degree cut, drawn with `seed` as the module's text describes.
pub fn draw_pairs(count: usize, isotropic: bool, seed: u64) -> (SoaVec, SoaVec) {
    let mut rng = Rng::new(seed);
    let cos_max = MAX_THETA_DEGREES.to_radians().cos();
    let phi_d_range = if isotropic { PI } else { TAU };
    let (mut wi, mut wo) = (Vec::with_capacity(count), Vec::with_capacity(count));
    while wi.len() < count {
        let u = [rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform()];
        let theta_h = FRAC_PI_2 * u[0] * u[0];
        let theta_d = FRAC_PI_2 * u[1];
        let phi_d = phi_d_range * u[2];
        let phi_h = TAU * u[3];
        let (i, o) = half_diff_to_dirs(theta_h, phi_h, theta_d, phi_d);
        if i.z >= cos_max && o.z >= cos_max {
            wi.push(i);
            wo.push(o);
        }
    }
    (SoaVec::from_vecs(&wi), SoaVec::from_vecs(&wo))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_stay_above_the_cut() {
        let (wi, wo) = draw_pairs(1000, true, 3);
        let c = MAX_THETA_DEGREES.to_radians().cos();
        assert!((0..1000).all(|k| wi.get(k).z >= c && wo.get(k).z >= c));
    }

    #[test]
    fn isotropy_is_detected() {
        let iso = Material::from_source("{\"model\": \"ward\", \"alpha_x\": 0.2, \"alpha_y\": 0.2}").unwrap();
        let aniso = Material::from_source("{\"model\": \"ward\", \"alpha_x\": 0.1, \"alpha_y\": 0.3}").unwrap();
        assert!(is_isotropic(&iso));
        assert!(!is_isotropic(&aniso));
    }
}
