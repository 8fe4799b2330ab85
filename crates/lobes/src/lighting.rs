//! Image-based lighting: reflected radiance from an environment map by multiple importance
//! sampling of the map and the BSDF.
//!
//! The estimator of `L_o(wo) = integral f(wi, wo) L_env(wi) cos_i dwi` (no emission, no
//! interreflection) takes, per iteration, one direction from the environment's sampler
//! ([`EnvMap::sample`]) and one from the material's ([`Bsdf::sample`]), and weights each by
//! Veach's power heuristic with beta = 2 (E. Veach, "Robust Monte Carlo Methods for Light
//! Transport Simulation", PhD thesis, Stanford 1997, section 9.2.4):
//!
//! ```text
//! w_env(wi)  = p_env(wi)^2  / (p_env(wi)^2 + p_bsdf(wi)^2)
//! w_bsdf(wi) = p_bsdf(wi)^2 / (p_env(wi)^2 + p_bsdf(wi)^2)
//! one iteration = w_env(wl) f(wl) L(wl) cos_l / p_env(wl)  +  w_bsdf(wb) f(wb) L(wb) cos_b / p_bsdf(wb)
//! ```
//!
//! with both densities in solid angle. Directions are converted with the shading [`Frame`]: the
//! material works in the local frame (z = N, x = T), the map in world space. A direction at or
//! below the frame's horizon (within [`MIN_COS`]) contributes nothing, from either strategy.
//! Occlusion enters through a visibility callback (`visible(wi_world) -> bool`, true when the
//! environment is seen along `wi_world`): it is asked once per candidate direction that would
//! contribute, so a renderer can trace a shadow ray there (and can apply a geometric-normal test
//! of its own there too).

use crate::bsdf::{Bsdf, MIN_COS};
use crate::envmap::EnvMap;
use crate::frame::Frame;
use crate::rng::Rng;
use glam::{DVec3, Vec3};

/// Veach's power heuristic (beta = 2) for a sample of the strategy with density `pdf_a` when the
/// other strategy has density `pdf_b` there: `pdf_a^2 / (pdf_a^2 + pdf_b^2)`, computed as
/// `1 / (1 + (pdf_b / pdf_a)^2)`, which cannot overflow (a huge ratio gives 1 / inf = 0); 0 when
/// `pdf_a` is 0 or NaN and 1 when only `pdf_b` is. Straight-line, so loops over lanes vectorise.
#[inline(always)]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let r = pdf_b / pdf_a;
    let w = 1.0 / (1.0 + r * r);
    if pdf_a.is_nan() || pdf_a <= 0.0 {
        0.0
    } else if pdf_b.is_nan() || pdf_b <= 0.0 {
        1.0
    } else {
        w
    }
}

/// A Monte Carlo estimate with its standard error (per RGB channel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The sample mean.
    pub mean: Vec3,
    /// The standard error of the mean: sample standard deviation / sqrt(n).
    pub std_error: Vec3,
    /// Iterations averaged.
    pub samples: usize,
}

/// One MIS iteration (one environment sample and one BSDF sample, power heuristic) for the
/// outgoing direction `wo_local` (already in `frame`'s local coordinates, above the horizon),
/// drawing its five uniform numbers from `rng`. The mean of this over many calls is L_o.
pub fn mis_iteration<B: Bsdf + ?Sized>(
    material: &B,
    frame: &Frame,
    wo_local: Vec3,
    env: &EnvMap,
    rng: &mut Rng,
    visible: &impl Fn(Vec3) -> bool,
) -> Vec3 {
    let mut sum = Vec3::ZERO;

    // Environment sample.
    let ul = [rng.uniform(), rng.uniform()];
    if let Some((wi_world, radiance, pdf_env)) = env.sample(ul) {
        let wi = frame.to_local(wi_world);
        if wi.z > MIN_COS && radiance != Vec3::ZERO {
            let f = material.eval(wi, wo_local);
            if f != Vec3::ZERO && visible(wi_world) {
                let pdf_bsdf = material.pdf(wo_local, wi);
                let w = power_heuristic(pdf_env, pdf_bsdf);
                sum += f * radiance * (wi.z * w / pdf_env);
            }
        }
    }

    // BSDF sample.
    let ub = [rng.uniform(), rng.uniform(), rng.uniform()];
    if let Some(s) = material.sample(wo_local, ub)
        && s.wi.z > MIN_COS
        && s.pdf > 0.0
        && s.weight.is_finite()
        && s.weight != Vec3::ZERO
    {
        let wi_world = frame.to_world(s.wi);
        let radiance = env.eval(wi_world);
        if radiance != Vec3::ZERO && visible(wi_world) {
            let pdf_env = env.pdf(wi_world);
            let w = power_heuristic(s.pdf, pdf_env);
            sum += s.weight * radiance * w;
        }
    }
    sum
}

/// The reflected radiance toward `wo_world` from `env` (no occlusion), estimated with `samples`
/// MIS iterations (each one environment sample and one BSDF sample). `wo_world` points from the
/// surface toward the viewer; zero when it is at or below the frame's horizon, or `samples` is 0.
pub fn reflected_radiance_env<B: Bsdf + ?Sized>(
    material: &B,
    frame: &Frame,
    wo_world: Vec3,
    env: &EnvMap,
    rng: &mut Rng,
    samples: usize,
) -> Vec3 {
    reflected_radiance_env_visible(material, frame, wo_world, env, rng, samples, |_| true).mean
}

/// [`reflected_radiance_env`] with occlusion: `visible(wi_world)` says whether the environment is
/// seen along `wi_world` (unit, pointing away from the surface). Returns the mean with its
/// standard error.
pub fn reflected_radiance_env_visible<B: Bsdf + ?Sized>(
    material: &B,
    frame: &Frame,
    wo_world: Vec3,
    env: &EnvMap,
    rng: &mut Rng,
    samples: usize,
    visible: impl Fn(Vec3) -> bool,
) -> Estimate {
    let zero = Estimate { mean: Vec3::ZERO, std_error: Vec3::ZERO, samples };
    let len = wo_world.length();
    if samples == 0 || !(len.is_finite() && len > 0.0) {
        return zero;
    }
    let wo = frame.to_local(wo_world / len);
    if wo.z <= MIN_COS {
        return zero;
    }
    // Mean and variance accumulated in f64 (Welford), so long runs do not lose precision.
    let (mut mean, mut m2) = (DVec3::ZERO, DVec3::ZERO);
    for k in 0..samples {
        let x = mis_iteration(material, frame, wo, env, rng, &visible).as_dvec3();
        let d = x - mean;
        mean += d / (k + 1) as f64;
        m2 += d * (x - mean);
    }
    let n = samples as f64;
    let var = if samples > 1 { m2 / (n - 1.0) } else { DVec3::ZERO };
    Estimate { mean: mean.as_vec3(), std_error: (var / n).map(f64::sqrt).as_vec3(), samples }
}
