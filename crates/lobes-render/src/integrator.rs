//! Light transport: a path tracer with next-event estimation and multiple importance sampling.
//!
//! At every surface vertex each light is sampled once (and the environment once, by its own
//! importance sampler), and the material is sampled once to continue the path; the BSDF sample
//! that reaches an emitter (an area light or the environment) and the light sample toward it are
//! weighted by Veach's power heuristic ([`lobes::lighting::power_heuristic`]). Point and
//! directional lights are deltas, which only light sampling finds; they are not weighted.
//! `Integrator::Direct` is this with a depth of 2, computed over packets of samples
//! ([`crate::packet`]).
//!
//! Surfaces are two-sided: the models only reflect, so a surface seen from behind (a quad's back,
//! a mesh's inside) shades with its frame flipped to face the viewer. A direction must lie on the
//! viewer's side of both the shading and the geometric normal to contribute, so that interpolated
//! normals cannot leak light through a surface.

use crate::geometry::{Hit, Ray, spawn};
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
pub(crate) const SHADOW_SHORTEN: f32 = 1.0 - 1e-4;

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
pub(crate) struct Shading {
    pub(crate) frame: Frame,
    /// The geometric normal on the viewer's side.
    pub(crate) ng: Vec3,
}

impl Shading {
    pub(crate) fn new(
        hit: &Hit,
        field: &TangentField,
        to_world: &Affine3A,
        wo_world: Vec3,
        stats: &mut Stats,
    ) -> Option<Shading> {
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
    let mut l = light_sampling(scene, hit.p, hit.p_error, shading, material, wo, rng);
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

/// Every light of the scene (not the environment) sampled once at a hit at `p`, whose rounding
/// error is bounded by `p_error` ([`Hit::p_error`]).
#[inline]
pub(crate) fn light_sampling(
    scene: &Scene,
    p: Vec3,
    p_error: f32,
    shading: &Shading,
    material: &Shader,
    wo: Vec3,
    rng: &mut Rng,
) -> Vec3 {
    let mut l = Vec3::ZERO;
    for light in &scene.lights {
        let u = [rng.uniform(), rng.uniform()];
        let Some(ls) = light.sample(p, u) else { continue };
        let wi = shading.frame.to_local(ls.wi);
        if wi.z <= MIN_COS || ls.wi.dot(shading.ng) <= 0.0 {
            continue;
        }
        let f = material.eval(wi, wo);
        if f == Vec3::ZERO {
            continue;
        }
        let shadow = spawn(p, shading.ng, p_error, ls.wi);
        if scene.geometry.occluded(&shadow, ls.distance * SHADOW_SHORTEN) {
            continue;
        }
        let w = if let Light::Quad { .. } = light { power_heuristic(ls.pdf, material.pdf(wo, wi)) } else { 1.0 };
        l += f * ls.li_over_pdf * (wi.z * w);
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
