//! Light transport: a path tracer with next-event estimation and multiple importance sampling.
//!
//! At every surface vertex each light is sampled once (and the environment once, by its own
//! importance sampler), and the material is sampled once to continue the path; the BSDF sample
//! that reaches an emitter (an area light or the environment) and the light sample toward it are
//! weighted by Veach's power heuristic ([`lobes::lighting::power_heuristic`]). Point and
//! directional lights are deltas, which only light sampling finds; they are not weighted.
//! `Integrator::Direct` is this with a depth of 2.
//!
//! Surfaces are two-sided: the models only reflect, so a surface seen from behind (a quad's back,
//! a mesh's inside) shades with its frame flipped to face the viewer. A direction must lie on the
//! viewer's side of both the shading and the geometric normal to contribute, so that interpolated
//! normals cannot leak light through a surface.

use crate::geometry::{Hit, Ray};
use crate::light::Light;
use crate::scene::{Scene, Shader};
use crate::tangent::{SurfacePoint, TangentField};
use glam::{Affine3A, Vec3};
use lobes::Frame;
use lobes::bsdf::{Bsdf, MIN_COS};
use lobes::lighting::power_heuristic;
use lobes::rng::Rng;

/// Counts of events worth reporting after a render.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Samples whose value was NaN or infinite; they are dropped, never written into the image.
    pub bad_samples: u64,
    /// Shading points whose tangent field was undefined, where the frame fell back to one derived
    /// from the normal alone.
    pub tangent_fallbacks: u64,
}

impl Stats {
    pub fn add(&mut self, o: &Stats) {
        self.bad_samples += o.bad_samples;
        self.tangent_fallbacks += o.tangent_fallbacks;
    }
}

/// Shadow rays stop this fraction short of a light at a finite distance, so that the light's own
/// surface (a quad) does not count as an occluder.
const SHADOW_SHORTEN: f32 = 1.0 - 1e-4;

/// Below this throughput (luminance) a path is continued by Russian roulette only, from the
/// fourth vertex on; its survival probability is its throughput, capped at 0.95.
const ROULETTE_DEPTH: u32 = 4;

/// The radiance arriving at the camera along `ray`.
pub fn radiance(scene: &Scene, mut ray: Ray, rng: &mut Rng, stats: &mut Stats) -> Vec3 {
    let max_depth = scene.integrator.max_depth();
    let mut l = Vec3::ZERO;
    let mut throughput = Vec3::ONE;
    // Solid-angle density of the BSDF sample that produced `ray`; None for the camera ray, whose
    // emitter hits are not weighted.
    let mut bsdf_pdf: Option<f32> = None;
    let mut depth = 1;
    loop {
        let Some(hit) = scene.geometry.intersect(&ray, f32::INFINITY) else {
            if let Some(env) = &scene.environment {
                let (le, env_pdf) = env.eval_pdf(ray.d);
                let w = match bsdf_pdf {
                    Some(p) => power_heuristic(p, env_pdf),
                    None => 1.0,
                };
                l += throughput * le * w;
            }
            break;
        };
        let object = &scene.objects[hit.instance as usize];
        if let Some(e) = object.emitter {
            let light = &scene.lights[e as usize];
            let (le, light_pdf) = light.quad_emission(ray.d, hit.t);
            let w = match bsdf_pdf {
                Some(p) => power_heuristic(p, light_pdf),
                None => 1.0,
            };
            l += throughput * le * w;
        }
        if depth >= max_depth {
            break;
        }
        let wo_world = -ray.d;
        let inst = &scene.geometry.instances()[hit.instance as usize];
        let Some(shading) = Shading::new(&hit, &object.tangent, &inst.to_world, wo_world, stats) else { break };
        let material = object.shader(hit.uv);
        let wo = shading.frame.to_local(wo_world);
        if wo.z <= MIN_COS {
            break;
        }
        let env_sample = sample_environment(scene, rng);
        l += throughput * direct(scene, &hit, &shading, &material, wo, env_sample, rng);

        let u = [rng.uniform(), rng.uniform(), rng.uniform()];
        let Some(s) = material.sample(wo, u) else { break };
        if s.weight == Vec3::ZERO {
            break;
        }
        let wi_world = shading.frame.to_world(s.wi);
        if wi_world.dot(shading.ng) <= 0.0 {
            break;
        }
        throughput *= s.weight;
        if depth >= ROULETTE_DEPTH {
            let q = lobes::sampling::lum(throughput).min(0.95);
            // A NaN throughput ends the path (its sample is then counted as bad).
            if q.is_nan() || rng.uniform() >= q {
                break;
            }
            throughput /= q;
        }
        bsdf_pdf = Some(s.pdf);
        ray = hit.spawn(wi_world);
        depth += 1;
    }
    if l.is_finite() {
        l
    } else {
        stats.bad_samples += 1;
        Vec3::ZERO
    }
}

/// The frame a hit is shaded in, turned to face the viewer.
struct Shading {
    frame: Frame,
    /// The geometric normal on the viewer's side.
    ng: Vec3,
}

impl Shading {
    fn new(hit: &Hit, field: &TangentField, to_world: &Affine3A, wo_world: Vec3, stats: &mut Stats) -> Option<Shading> {
        let (n, ng) = if wo_world.dot(hit.ng) < 0.0 { (-hit.n, -hit.ng) } else { (hit.n, hit.ng) };
        let sp = SurfacePoint {
            p: hit.p,
            p_object: hit.p_object,
            n,
            dpdu: hit.dpdu,
            uv: hit.uv,
            vertex_tangent: hit.vertex_tangent,
            object_to_world: *to_world,
        };
        // The field's tangent is unit and perpendicular to n, so the frame needs no checks.
        let frame = match field.tangent(&sp) {
            Some(t) => Frame { t, b: n.cross(t), n },
            None => {
                stats.tangent_fallbacks += 1;
                Frame::from_normal(n).ok()?
            }
        };
        Some(Shading { frame, ng })
    }
}

/// Light sampling at a hit: every light once, and the environment once.
#[inline]
fn direct(
    scene: &Scene,
    hit: &Hit,
    shading: &Shading,
    material: &Shader,
    wo: Vec3,
    env_sample: Option<EnvSample>,
    rng: &mut Rng,
) -> Vec3 {
    let mut l = Vec3::ZERO;
    for light in &scene.lights {
        let u = [rng.uniform(), rng.uniform()];
        let Some(ls) = light.sample(hit.p, u) else { continue };
        let wi = shading.frame.to_local(ls.wi);
        if wi.z <= MIN_COS || ls.wi.dot(shading.ng) <= 0.0 {
            continue;
        }
        let f = material.eval(wi, wo);
        if f == Vec3::ZERO {
            continue;
        }
        let shadow = hit.spawn(ls.wi);
        if scene.geometry.occluded(&shadow, ls.distance * SHADOW_SHORTEN) {
            continue;
        }
        let w = if let Light::Quad { .. } = light { power_heuristic(ls.pdf, material.pdf(wo, wi)) } else { 1.0 };
        l += f * ls.li_over_pdf * (wi.z * w);
    }
    if let Some((wi_world, le, pdf)) = env_sample {
        let wi = shading.frame.to_local(wi_world);
        if wi.z > MIN_COS && wi_world.dot(shading.ng) > 0.0 {
            let f = material.eval(wi, wo);
            if f != Vec3::ZERO && !scene.geometry.occluded(&hit.spawn(wi_world), f32::INFINITY) {
                let w = power_heuristic(pdf, material.pdf(wo, wi));
                l += f * le * (wi.z * w / pdf);
            }
        }
    }
    l
}

/// A direction drawn from the environment: world direction, radiance, solid-angle density.
type EnvSample = (Vec3, Vec3, f32);

/// One sample of the environment for a shading point (None without an environment).
#[inline]
fn sample_environment(scene: &Scene, rng: &mut Rng) -> Option<EnvSample> {
    let env = scene.environment.as_ref()?;
    env.sample([rng.uniform(), rng.uniform()])
}

/// Samples a chunk holds in [`direct_chunk`].
pub const CHUNK: usize = 16;

/// Direct lighting (`Integrator::Direct`) for up to [`CHUNK`] camera rays at once, returning
/// the sum of their radiances. The same estimator as [`radiance`] at depth 2, computed phase by
/// phase over the chunk: the environment samples first (they do not depend on the hits), then
/// the hits with their light and BSDF samples, then the environment lookups of the BSDF rays
/// that escaped. Each phase is a loop of independent iterations, so the environment's table
/// lookups, which miss the cache, overlap instead of stalling one after another.
pub fn direct_chunk(scene: &Scene, rays: &[Ray], rng: &mut Rng, stats: &mut Stats) -> Vec3 {
    let n = rays.len().min(CHUNK);
    let mut env_samples = [None; CHUNK];
    if let Some(env) = &scene.environment {
        let mut u = [[0.0f32; 2]; CHUNK];
        for uk in u.iter_mut().take(n) {
            *uk = [rng.uniform(), rng.uniform()];
            env.prefetch_sample(*uk);
        }
        for k in 0..n {
            env_samples[k] = env.sample(u[k]);
        }
    }
    let mut values = [Vec3::ZERO; CHUNK];
    // Rays that left the scene: (chunk index, direction, weight, BSDF density or None for a
    // camera ray).
    let mut escaped = [(0usize, Vec3::ZERO, Vec3::ZERO, None::<f32>); CHUNK];
    let mut m = 0;
    for k in 0..n {
        let ray = rays[k];
        let Some(hit) = scene.geometry.intersect(&ray, f32::INFINITY) else {
            escaped[m] = (k, ray.d, Vec3::ONE, None);
            m += 1;
            continue;
        };
        let object = &scene.objects[hit.instance as usize];
        if let Some(e) = object.emitter {
            values[k] += scene.lights[e as usize].quad_emission(ray.d, hit.t).0;
        }
        let wo_world = -ray.d;
        let inst = &scene.geometry.instances()[hit.instance as usize];
        let Some(shading) = Shading::new(&hit, &object.tangent, &inst.to_world, wo_world, stats) else { continue };
        let material = object.shader(hit.uv);
        let wo = shading.frame.to_local(wo_world);
        if wo.z <= MIN_COS {
            continue;
        }
        values[k] += direct(scene, &hit, &shading, &material, wo, env_samples[k], rng);
        let u = [rng.uniform(), rng.uniform(), rng.uniform()];
        let Some(s) = material.sample(wo, u) else { continue };
        let wi_world = shading.frame.to_world(s.wi);
        if s.weight == Vec3::ZERO || wi_world.dot(shading.ng) <= 0.0 {
            continue;
        }
        let next = hit.spawn(wi_world);
        match scene.geometry.intersect(&next, f32::INFINITY) {
            Some(h) => {
                if let Some(e) = scene.objects[h.instance as usize].emitter {
                    let (le, light_pdf) = scene.lights[e as usize].quad_emission(next.d, h.t);
                    values[k] += s.weight * le * power_heuristic(s.pdf, light_pdf);
                }
            }
            None => {
                escaped[m] = (k, wi_world, s.weight, Some(s.pdf));
                m += 1;
            }
        }
    }
    if let Some(env) = &scene.environment {
        let mut at = [None; CHUNK];
        for (a, e) in at.iter_mut().zip(&escaped[..m]) {
            let loc = env.locate(e.1);
            env.prefetch_at(&loc);
            *a = Some(loc);
        }
        for (&(k, _, weight, pdf), loc) in escaped[..m].iter().zip(&at) {
            let (le, env_pdf) = env.eval_pdf_at(&loc.expect("located above"));
            let w = pdf.map_or(1.0, |p| power_heuristic(p, env_pdf));
            values[k] += weight * le * w;
        }
    }
    let mut sum = Vec3::ZERO;
    for v in &values[..n] {
        if v.is_finite() {
            sum += *v;
        } else {
            stats.bad_samples += 1;
        }
    }
    sum
}
