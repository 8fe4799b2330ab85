//! Light transport: a path tracer with next-event estimation and multiple importance sampling.
//!
//! At every surface vertex each light is sampled once (and the environment once, by its own
//! importance sampler), and the material is sampled once to continue the path; the BSDF sample
//! that reaches an emitter (an area light or the environment) and the light sample toward it are
//! weighted by Veach's power heuristic ([`lobes::lighting::power_heuristic`]). Point and
//! directional lights are deltas, which only light sampling finds; they are not weighted. From
//! the fourth vertex on, Russian roulette ends paths of low throughput. `Integrator::Direct` is
//! this with a depth of 2. The estimator runs over packets of samples, stage by stage
//! ([`crate::packet`]); this module holds what its stages share with their lane-by-lane forms.
//!
//! Surfaces are two-sided: the models only reflect, so a surface seen from behind (a quad's back,
//! a mesh's inside) shades with its frame flipped to face the viewer. A direction must lie on the
//! viewer's side of both the shading and the geometric normal to contribute, so that interpolated
//! normals cannot leak light through a surface.

use crate::geometry::{Hit, spawn};
use crate::light::Light;
use crate::scene::{Scene, Shader};
use crate::tangent::{SurfacePoint, TangentField};
use glam::{Affine3A, Vec3};
use lobes::Frame;
use lobes::bsdf::{Bsdf, MIN_COS};
use lobes::lighting::power_heuristic;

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

/// From this vertex on a path is continued by Russian roulette: its survival probability is its
/// throughput's luminance, capped at 0.95.
pub(crate) const ROULETTE_DEPTH: u32 = 4;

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

/// Every light of the scene (not the environment) sampled once at a hit at `p`, whose rounding
/// error is bounded by `p_error` ([`Hit::p_error`]); `u(l)` gives light `l`'s two numbers.
#[inline]
pub(crate) fn light_sampling(
    scene: &Scene,
    p: Vec3,
    p_error: f32,
    shading: &Shading,
    material: &Shader,
    wo: Vec3,
    mut u: impl FnMut(usize) -> [f32; 2],
) -> Vec3 {
    let mut l = Vec3::ZERO;
    for (i, light) in scene.lights.iter().enumerate() {
        let Some(ls) = light.sample(p, u(i)) else { continue };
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
