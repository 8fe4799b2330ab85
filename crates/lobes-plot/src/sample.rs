//! What the plots evaluate: directions from angles (from [`lobes::angles`]) and a checked
//! evaluator that refuses to paint NaN, inf or negative values.

use anyhow::{Result, bail};
use glam::Vec3;
use lobes::batch::{SoaVec, eval_batch};
use lobes::{Bsdf, Material};
use std::cell::Cell;

pub use lobes::angles::{half_diff_to_dirs, spherical};

/// A material evaluator that records every value that breaks the frame contract (NaN, infinite
/// or negative) instead of letting it reach a pixel. A plot asks [`Probe::finish`] before it
/// writes anything.
pub struct Probe<'a> {
    pub material: &'a Material,
    bad: Cell<usize>,
    first_bad: Cell<Option<(Vec3, Vec3, Vec3)>>,
}

impl<'a> Probe<'a> {
    pub fn new(material: &'a Material) -> Probe<'a> {
        Probe { material, bad: Cell::new(0), first_bad: Cell::new(None) }
    }

    /// f(wi, wo), or 0 (recorded) when the model returns a value that is not finite and >= 0.
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.check(wi, wo, self.material.eval(wi, wo))
    }

    /// f for every pair through the batch evaluator, each value checked as in [`Probe::eval`].
    pub fn eval_many(&self, wi: &[Vec3], wo: &[Vec3]) -> Vec<Vec3> {
        let (si, so) = (SoaVec::from_vecs(wi), SoaVec::from_vecs(wo));
        let mut out = SoaVec::zeros(wi.len());
        eval_batch(self.material, si.view(), so.view(), out.view_mut(), false);
        (0..out.len()).map(|k| self.check(wi[k], wo[k], out.get(k))).collect()
    }

    fn check(&self, wi: Vec3, wo: Vec3, f: Vec3) -> Vec3 {
        if f.is_finite() && f.min_element() >= 0.0 {
            f
        } else {
            self.bad.set(self.bad.get() + 1);
            if self.first_bad.get().is_none() {
                self.first_bad.set(Some((wi, wo, f)));
            }
            Vec3::ZERO
        }
    }

    /// An error if any evaluation so far broke the contract.
    pub fn finish(&self) -> Result<()> {
        if let Some((wi, wo, f)) = self.first_bad.get() {
            bail!(
                "the {} model returned {} value(s) that are NaN, infinite or negative (first: f = {f} at wi = {wi}, wo = {wo}); \
                 this is a bug in the model, so no plot was written",
                self.material.info().name,
                self.bad.get()
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_diff_round_trip() {
        for &(th, ph, td, pd) in &[(0.3f32, 0.5f32, 0.7f32, 1.2f32), (1.0, -2.0, 0.2, 1.5707964), (0.0, 0.0, 0.4, 0.0)]
        {
            let (wi, wo) = half_diff_to_dirs(th, ph, td, pd);
            assert!((wi.length() - 1.0).abs() < 1e-5 && (wo.length() - 1.0).abs() < 1e-5);
            let h = (wi + wo).normalize();
            assert!((h - spherical(th, ph)).length() < 1e-5, "h {h}");
            assert!((wi.dot(h).acos() - td).abs() < 1e-3, "theta_d");
        }
        // theta_h = 0 makes h the normal and d the local wi itself.
        let (wi, wo) = half_diff_to_dirs(0.0, 0.0, 0.5, 0.3);
        assert!((wi - spherical(0.5, 0.3)).length() < 1e-6);
        assert!((wo - spherical(0.5, 0.3 + std::f32::consts::PI)).length() < 1e-5);
    }

    #[test]
    fn probe_reports_bad_values() {
        let m = Material::preset("white_lambert").unwrap();
        let p = Probe::new(&m);
        assert!(p.check(Vec3::Z, Vec3::Z, Vec3::new(f32::NAN, 0.0, 0.0)) == Vec3::ZERO);
        let e = p.finish().unwrap_err().to_string();
        assert!(e.contains("NaN") && e.contains("lambert"), "{e}");
        let ok = Probe::new(&m);
        assert!(ok.eval(Vec3::Z, Vec3::Z).x > 0.0);
        ok.finish().unwrap();
    }
}
