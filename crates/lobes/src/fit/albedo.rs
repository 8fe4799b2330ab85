//! The directional-albedo term of a fit: the fit's albedo E(wo) = integral of f cos_i over the
//! hemisphere, matched to the data's at a few outgoing directions.
//!
//! The shape losses compare f at pairs drawn below the 80-degree cut and weight every pair alike,
//! so a model that cannot follow the data's shape is free to trade energy for shape, and its
//! behaviour at grazing wi (which the albedo integrates) is unconstrained. This term adds, for
//! each direction wo_k of [`albedo_directions`] and each channel, one residual
//! `s (E_fit(wo_k) - E_data(wo_k)) / E_data(wo_k)`: the relative error of the albedo.
//!
//! Both albedos are one fixed quadrature: [`ALBEDO_SAMPLES`] directions wi per wo, half drawn from
//! the cosine distribution and half by the data's own importance sampling, each on a stratified
//! grid, weighted by the balance heuristic over the two (Veach & Guibas 1995): the deterministic
//! mixture `w_j = cos_j / ((M / 2) (p_cos(wi_j) + p_data(wi_j)))`. The same weights apply to fit and
//! data, so the residual is the quadrature of f_fit - f_data, which is small wherever the fit is
//! close; and being linear in f_fit, it is differentiated as the pair residuals are.
//!
//! `s = sqrt(weight N / K)` (N pairs, K directions): with weight 1, the mean square of the albedo
//! residuals counts as much in the objective as the mean square of the pair residuals.

use crate::angles::spherical;
use crate::batch::{Soa, SoaVec, eval_batch};
use crate::bsdf::{Bsdf, cosine_hemisphere, cosine_pdf};
use crate::material::Material;
use crate::rng::Rng;
use glam::Vec3;

/// The outgoing directions (theta_o, phi_o in degrees) where the albedo is matched: every 10
/// degrees up to 60 at phi_o = 0, and for anisotropic data also at phi_o = 90 degrees.
pub const ALBEDO_THETAS: [f32; 7] = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0];

/// Quadrature directions per outgoing direction (a 16 x 32 grid for each of the two strategies).
pub const ALBEDO_SAMPLES: usize = 1024;

/// Weight of the albedo term by default (see the module's text). At weight 1 the fits that cannot
/// follow the data's shape still trade albedo for it: cg_sunflower's 3-lobe Lafortune ends 7% off
/// in luminance, 3% at weight 10.
pub const DEFAULT_ALBEDO_WEIGHT: f64 = 10.0;

/// A channel's albedo below this share of the direction's largest is measured against that share,
/// so that a nearly black channel does not turn noise into large relative errors.
const DARK_CHANNEL: f32 = 0.02;

/// The outgoing directions of the albedo term for isotropic or anisotropic data.
pub fn albedo_directions(isotropic: bool) -> Vec<(f32, f32)> {
    let phis: &[f32] = if isotropic { &[0.0] } else { &[0.0, 90.0] };
    phis.iter().flat_map(|&p| ALBEDO_THETAS.iter().map(move |&t| (t, p))).collect()
}

/// The quadrature and the data's albedo at each direction.
#[derive(Debug, Clone)]
pub struct AlbedoData {
    /// (theta_o, phi_o) in degrees, one per direction.
    pub directions: Vec<(f32, f32)>,
    /// [`ALBEDO_SAMPLES`] pairs per direction, direction after direction.
    pub wi: SoaVec,
    pub wo: SoaVec,
    /// The quadrature weight of each pair (0 where the data's sampler gave no direction).
    pub weight: Vec<f32>,
    /// The data's albedo at each direction, by the same quadrature.
    pub target: Vec<Vec3>,
    /// 1 / the albedo each direction's relative error is measured against.
    pub inv_scale: Vec<Vec3>,
}

impl AlbedoData {
    /// The quadrature for `data` (any material that samples itself), drawn with `seed`.
    pub fn new(data: &Material, isotropic: bool, seed: u64) -> AlbedoData {
        let directions = albedo_directions(isotropic);
        let m = ALBEDO_SAMPLES;
        let half = m / 2;
        let (cols, rows) = (16, half / 16);
        let mut rng = Rng::new(seed ^ 0x00a1_bed0);
        let (mut wi, mut wo, mut weight) = (Vec::new(), Vec::new(), Vec::new());
        for &(theta, phi) in &directions {
            let o = spherical(theta.to_radians(), phi.to_radians());
            // The sampler's third number (which lobe a mixture draws from) is stratified too, in a
            // shuffled order (a Latin hypercube over the grid's cells): drawn at random, it made
            // phong_plastic's albedo at the normal vary by 2% from seed to seed.
            let mut order: Vec<usize> = (0..half).collect();
            for k in (1..half).rev() {
                order.swap(k, (rng.uniform_f64() * (k + 1) as f64) as usize % (k + 1));
            }
            for j in 0..m {
                let cell = j % half;
                let u1 = ((cell % cols) as f32 + rng.uniform()) / cols as f32;
                let u2 = ((cell / cols) as f32 + rng.uniform()) / rows as f32;
                let drawn = if j < half {
                    Some(cosine_hemisphere(u1, u2))
                } else {
                    let u3 = (order[cell] as f32 + rng.uniform()) / half as f32;
                    data.sample(o, [u1, u2, u3]).map(|s| s.wi)
                };
                let i = drawn.filter(|i| i.z > 0.0 && i.is_finite());
                let density = i.map_or(0.0, |i| cosine_pdf(i) + data.pdf(o, i));
                match i {
                    Some(i) if density > 0.0 && density.is_finite() => {
                        wi.push(i);
                        weight.push(i.z / (half as f32 * density));
                    }
                    // The normal stands in for a lost sample (it must be a valid direction), and
                    // counts 0.
                    _ => {
                        wi.push(Vec3::Z);
                        weight.push(0.0);
                    }
                }
                wo.push(o);
            }
        }
        let (wi, wo) = (SoaVec::from_vecs(&wi), SoaVec::from_vecs(&wo));
        let mut f = SoaVec::zeros(wi.len());
        eval_batch(data, wi.view(), wo.view(), f.view_mut(), false);
        let target: Vec<Vec3> = (0..directions.len())
            .map(|k| quadrature(f.part(k * m..(k + 1) * m), &weight[k * m..(k + 1) * m]))
            .collect();
        let inv_scale = target
            .iter()
            .map(|t| {
                let floor = (DARK_CHANNEL * t.max_element()).max(f32::MIN_POSITIVE);
                Vec3::ONE / t.max(Vec3::splat(floor))
            })
            .collect();
        AlbedoData { directions, wi, wo, weight, target, inv_scale }
    }

    pub fn len(&self) -> usize {
        self.directions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.directions.is_empty()
    }

    /// The relative albedo error of `m` at direction `k`, per channel.
    pub fn relative_error(&self, m: &Material, k: usize) -> Vec3 {
        let r = k * ALBEDO_SAMPLES..(k + 1) * ALBEDO_SAMPLES;
        let mut f = SoaVec::zeros(ALBEDO_SAMPLES);
        eval_batch(m, self.wi.part(r.clone()), self.wo.part(r.clone()), f.view_mut(), false);
        (quadrature(f.view(), &self.weight[r]) - self.target[k]) * self.inv_scale[k]
    }
}

/// An albedo by the quadrature: the weighted sum of the values `f` of one direction's pairs, in
/// f64.
fn quadrature(f: Soa, weight: &[f32]) -> Vec3 {
    let sum = |c: &[f32]| super::dot(c, weight) as f32;
    Vec3::new(sum(f.x), sum(f.y), sum(f.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::albedo::albedo_at;

    fn material(s: &str) -> Material {
        Material::from_source(s).unwrap()
    }

    /// The largest relative albedo error of `m` per channel over `a`'s directions.
    fn worst_error(a: &AlbedoData, m: &Material) -> Vec3 {
        (0..a.len()).fold(Vec3::ZERO, |w, k| w.max(a.relative_error(m, k).abs()))
    }

    #[test]
    fn the_quadrature_of_a_lambertian_is_its_albedo() {
        // f = rho / pi sampled by its own cosine sampler: both strategies have p = cos / pi, every
        // weight is pi / M, and the sum is rho to rounding.
        let m = material(r#"{"model": "lambert", "albedo": [0.2, 0.5, 0.8]}"#);
        let a = AlbedoData::new(&m, true, 4);
        assert_eq!(a.len(), ALBEDO_THETAS.len());
        for t in &a.target {
            assert!((*t - Vec3::new(0.2, 0.5, 0.8)).abs().max_element() < 1e-5, "{t}");
        }
        assert_eq!(worst_error(&a, &m), Vec3::ZERO);
        let brighter = material(r#"{"model": "lambert", "albedo": [0.22, 0.5, 0.4]}"#);
        let e = worst_error(&a, &brighter);
        assert!((e - Vec3::new(0.1, 0.0, 0.5)).abs().max_element() < 1e-4, "{e}");
    }

    /// Within 2%: the fit compares fit and data on the same quadrature, so its noise largely
    /// cancels where the two are alike, but the albedo itself should be right too.
    #[test]
    fn the_quadrature_agrees_with_importance_sampling() {
        for (name, isotropic) in [("matte_finished_steel", true), ("ggx_anisotropic", false), ("phong_plastic", true)] {
            let m = material(name);
            let a = AlbedoData::new(&m, isotropic, 1);
            assert_eq!(a.len(), if isotropic { 7 } else { 14 }, "{name}");
            for (k, &(theta, phi)) in a.directions.iter().enumerate() {
                let want = albedo_at(&m, f64::from(theta), f64::from(phi), 400_000, 9);
                // The quadrature's own spread: phong_plastic's green albedo at theta_o = 30 degrees
                // ranges over 0.338 to 0.344 for seeds 1 to 7 (0.340 by 400,000 samples).
                let tol = 4.0 * want.stderr + 0.02 * want.mean;
                let err = (a.target[k] - want.mean).abs();
                assert!(err.cmple(tol).all(), "{name} at ({theta}, {phi}): {} against {}", a.target[k], want.mean);
            }
        }
    }

    #[test]
    fn a_dark_channel_is_measured_against_a_share_of_the_brightest() {
        let m = material(r#"{"model": "lambert", "albedo": [0.5, 0.5, 0.001]}"#);
        let a = AlbedoData::new(&m, true, 1);
        let off = material(r#"{"model": "lambert", "albedo": [0.5, 0.5, 0.002]}"#);
        // 0.001 off in blue, against 2% of 0.5.
        assert!((worst_error(&a, &off).z - 0.1).abs() < 1e-3, "{}", worst_error(&a, &off));
    }
}
