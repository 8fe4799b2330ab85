//! Direct lighting (`Integrator::Direct`) over packets of samples.
//!
//! A packet is up to [`LANES`] samples of one pixel. The estimator is the path tracer's
//! ([`crate::integrator::radiance`]) at depth 2: at the camera ray's hit, every light is sampled
//! once, the environment once by its own importance sampler, and the material once; the
//! environment sample and the material sample that escapes to the environment are weighted by the
//! power heuristic. The work runs stage by stage over all lanes, each stage's data in arrays
//! indexed by lane:
//!
//! 1. uniform numbers (one generator per pixel, drawn lane after lane), camera rays;
//! 2. environment samples (they do not depend on the hits);
//! 3. hits and shading frames (the scalar BVH, lane by lane);
//! 4. the material: its value and density toward each environment sample, and its own sample; when
//!    every lane hit the same plain material the loop is monomorphised for that model;
//! 5. shadow rays, the material samples' rays, point, directional and area lights (lane by lane);
//! 6. the environment's radiance and density for the rays that escaped.
//!
//! Stages 2, 4 and 6 are loops of straight-line code over independent lanes, so their table reads
//! overlap instead of stalling one after another, and the compiler can vectorise them; the whole
//! packet is compiled for AVX-512 and for AVX2 as well as the baseline target, and the widest one
//! the processor runs is picked at run time, as the batch evaluator does
//! ([`lobes::batch::simd_level`]).

use crate::film::Filter;
use crate::geometry::{Hit, Ray};
use crate::integrator::{Shading, Stats, light_sampling};
use crate::scene::Scene;
use glam::Vec3;
use lobes::Frame;
use lobes::batch::{SimdLevel, simd_level};
use lobes::bsdf::{Bsdf, MIN_COS};
use lobes::envmap::{EnvSample, NO_SAMPLE};
use lobes::lighting::power_heuristic;
use lobes::material::Material;
use lobes::models::cook_torrance::{CookTorrance, Distribution, Fresnel, Shadowing};
use lobes::rng::Rng;

/// Samples per packet: one AVX-512 register of `f32` lanes.
pub const LANES: usize = 16;

/// What stage 4 needs of a lane and gives back.
#[derive(Clone, Copy)]
struct MaterialLane {
    frame: Frame,
    /// The geometric normal on the viewer's side.
    ng: Vec3,
    /// The outgoing direction, local frame.
    wo: Vec3,
    /// The material's uniform numbers.
    u: [f32; 3],
    /// The environment sample's contribution before its shadow test (zero when there is none).
    env: Vec3,
    /// The material sample: world direction, f cos / pdf, and density (0: no sample).
    bsdf_wi: Vec3,
    bsdf_weight: Vec3,
    bsdf_pdf: f32,
}

const EMPTY_LANE: MaterialLane = MaterialLane {
    frame: Frame { t: Vec3::X, b: Vec3::Y, n: Vec3::Z },
    ng: Vec3::Z,
    wo: Vec3::Z,
    u: [0.0; 3],
    env: Vec3::ZERO,
    bsdf_wi: Vec3::Z,
    bsdf_weight: Vec3::ZERO,
    bsdf_pdf: 0.0,
};

/// The sum of the radiances of `n` (at most [`LANES`]) samples of pixel (`px`, `py`).
pub fn direct_packet(scene: &Scene, px: u32, py: u32, n: usize, rng: &mut Rng, stats: &mut Stats) -> Vec3 {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports the features these functions were compiled for (checked by
        // simd_level).
        SimdLevel::Avx512 => return unsafe { packet_avx512(scene, px, py, n, rng, stats) },
        SimdLevel::Avx2 => return unsafe { packet_avx2(scene, px, py, n, rng, stats) },
        SimdLevel::Baseline => {}
    }
    packet(scene, px, py, n, rng, stats)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma,bmi2")]
fn packet_avx512(scene: &Scene, px: u32, py: u32, n: usize, rng: &mut Rng, stats: &mut Stats) -> Vec3 {
    packet(scene, px, py, n, rng, stats)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn packet_avx2(scene: &Scene, px: u32, py: u32, n: usize, rng: &mut Rng, stats: &mut Stats) -> Vec3 {
    packet(scene, px, py, n, rng, stats)
}

#[inline(always)]
fn packet(scene: &Scene, px: u32, py: u32, n: usize, rng: &mut Rng, stats: &mut Stats) -> Vec3 {
    let n = n.min(LANES);
    // Stage 1: seven uniform numbers per lane (film 2, environment 2, material 3), camera rays.
    let mut u = [[0.0f32; 7]; LANES];
    for uk in u.iter_mut().take(n) {
        for x in uk.iter_mut() {
            *x = rng.uniform();
        }
    }
    let (w, h) = (scene.film.width as f32, scene.film.height as f32);
    let mut rays = [Ray { o: Vec3::ZERO, d: Vec3::Z }; LANES];
    for (ray, uk) in rays.iter_mut().zip(&u) {
        let [dx, dy] = match scene.film.filter {
            Filter::Box => [uk[0] - 0.5, uk[1] - 0.5],
            f => f.offset([uk[0], uk[1]]),
        };
        *ray = scene.camera.ray((px as f32 + 0.5 + dx) / w, (py as f32 + 0.5 + dy) / h);
    }

    // Stage 2: environment samples.
    let mut env_samples = [NO_SAMPLE; LANES];
    if let Some(env) = &scene.environment {
        env.sample_lanes(&std::array::from_fn(|k| [u[k][2], u[k][3]]), &mut env_samples);
    }

    // Stage 3: hits and frames. Lanes whose camera ray escapes go straight to stage 6 with weight
    // 1 and no MIS (escape density -1).
    let mut values = [Vec3::ZERO; LANES];
    let mut hits: [Option<Hit>; LANES] = [None; LANES];
    let mut lanes = [EMPTY_LANE; LANES];
    let mut object_of = [usize::MAX; LANES];
    let mut escape_d = [Vec3::Z; LANES];
    let mut escape_weight = [Vec3::ZERO; LANES];
    let mut escape_pdf = [0.0f32; LANES];
    let mut live = [false; LANES];
    live[..n].fill(true);
    scene.geometry.intersect_lanes(&rays, &live, &mut hits);
    for k in 0..n {
        let ray = rays[k];
        let Some(hit) = hits[k] else {
            (escape_d[k], escape_weight[k], escape_pdf[k]) = (ray.d, Vec3::ONE, -1.0);
            continue;
        };
        let object = &scene.objects[hit.instance as usize];
        if let Some(e) = object.emitter {
            values[k] += scene.lights[e as usize].quad_emission(ray.d, hit.t).0;
        }
        let wo_world = -ray.d;
        let inst = &scene.geometry.instances()[hit.instance as usize];
        let Some(shading) = Shading::new(&hit, &object.tangent, &inst.to_world, wo_world, stats) else {
            hits[k] = None;
            continue;
        };
        let wo = shading.frame.to_local(wo_world);
        if wo.z <= MIN_COS {
            hits[k] = None;
            continue;
        }
        lanes[k] =
            MaterialLane { frame: shading.frame, ng: shading.ng, wo, u: [u[k][4], u[k][5], u[k][6]], ..EMPTY_LANE };
        object_of[k] = hit.instance as usize;
    }

    // Stage 4: the material, monomorphised when every shaded lane has the same plain material.
    let shaded = |k: usize| object_of[k] != usize::MAX;
    let first = (0..n).find(|&k| shaded(k));
    if let Some(f) = first {
        let object = &scene.objects[object_of[f]];
        let uniform = (0..n).all(|k| !shaded(k) || object_of[k] == object_of[f]);
        let plain = object.fur.is_none() || !matches!(object.material, Material::Fakefur(_));
        let active: [bool; LANES] = std::array::from_fn(shaded);
        if uniform && plain {
            material_lanes(&object.material, &active, &mut lanes, &env_samples);
        } else {
            for k in (0..n).filter(|&k| shaded(k)) {
                let hit = hits[k].as_ref().expect("shaded lanes have hits");
                let shader = scene.objects[object_of[k]].shader(hit.uv);
                material_lane(&shader, &mut lanes[k], &env_samples[k]);
            }
        }
    }

    // Stage 5: shadow rays toward the environment samples, the other lights, the material
    // samples' rays.
    let spawn = |k: usize, d: Vec3| hits[k].as_ref().map_or(Ray { o: Vec3::ZERO, d }, |h| h.spawn(d));
    let want: [bool; LANES] = std::array::from_fn(|k| hits[k].is_some() && lanes[k].env != Vec3::ZERO);
    let shadows: [Ray; LANES] = std::array::from_fn(|k| spawn(k, env_samples[k].d));
    let blocked = scene.geometry.occluded_lanes(&shadows, &want, &[f32::INFINITY; LANES]);
    for k in 0..LANES {
        if want[k] && !blocked[k] {
            values[k] += lanes[k].env;
        }
    }
    if !scene.lights.is_empty() {
        for k in 0..n {
            let Some(hit) = &hits[k] else { continue };
            let lane = &lanes[k];
            let shading = Shading { frame: lane.frame, ng: lane.ng };
            let shader = scene.objects[object_of[k]].shader(hit.uv);
            values[k] += light_sampling(scene, hit, &shading, &shader, lane.wo, rng);
        }
    }
    let go: [bool; LANES] = std::array::from_fn(|k| hits[k].is_some() && lanes[k].bsdf_pdf > 0.0);
    let next: [Ray; LANES] = std::array::from_fn(|k| spawn(k, lanes[k].bsdf_wi));
    let (next_t, next_instance) = scene.geometry.first_hit_lanes(&next, &go);
    for k in (0..LANES).filter(|&k| go[k]) {
        let lane = &lanes[k];
        match scene.objects.get(next_instance[k] as usize) {
            Some(object) => {
                if let Some(e) = object.emitter {
                    let (le, light_pdf) = scene.lights[e as usize].quad_emission(next[k].d, next_t[k]);
                    values[k] += lane.bsdf_weight * le * power_heuristic(lane.bsdf_pdf, light_pdf);
                }
            }
            None => (escape_d[k], escape_weight[k], escape_pdf[k]) = (lane.bsdf_wi, lane.bsdf_weight, lane.bsdf_pdf),
        }
    }

    // Stage 6: the environment seen by the escaped rays.
    if let Some(env) = &scene.environment {
        let mut seen = [(Vec3::ZERO, 0.0); LANES];
        env.eval_pdf_lanes(&escape_d, &mut seen);
        for k in 0..LANES {
            let (le, env_pdf) = seen[k];
            let w = if escape_pdf[k] < 0.0 { 1.0 } else { power_heuristic(escape_pdf[k], env_pdf) };
            values[k] += escape_weight[k] * le * w;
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

/// Stage 4 for a plain material shared by every active lane: one loop per model.
#[inline(always)]
fn material_lanes(m: &Material, active: &[bool; LANES], lanes: &mut [MaterialLane; LANES], env: &[EnvSample; LANES]) {
    match m {
        Material::Lambert(b) => bsdf_lanes(b, active, lanes, env),
        Material::Phong(b) => bsdf_lanes(b, active, lanes, env),
        Material::BlinnPhong(b) => bsdf_lanes(b, active, lanes, env),
        Material::Lafortune(b) => bsdf_lanes(b, active, lanes, env),
        Material::Banks(b) => bsdf_lanes(b, active, lanes, env),
        Material::Ward(b) => bsdf_lanes(b, active, lanes, env),
        Material::CookTorrance(b) => cook_torrance_lanes(b, active, lanes, env),
        Material::AshikhminShirley(b) => bsdf_lanes(b, active, lanes, env),
        Material::KajiyaKay(b) => bsdf_lanes(b, active, lanes, env),
        Material::Fakefur(b) => bsdf_lanes(b, active, lanes, env),
    }
}

/// A Cook-Torrance material with its options (distribution, shadowing, Fresnel) fixed at compile
/// time: a copy whose option fields are constants, so that the model's `match`es on them fold away
/// and the lane loops vectorise (a loop-invariant `match` inside a loop stops the vectoriser).
struct FixedCookTorrance<const D: u8, const S: u8, const F: u8>(CookTorrance);

impl<const D: u8, const S: u8, const F: u8> FixedCookTorrance<D, S, F> {
    #[inline(always)]
    fn model(&self) -> CookTorrance {
        CookTorrance {
            distribution: [Distribution::Ggx, Distribution::Beckmann][D as usize],
            shadowing: [Shadowing::SmithSeparable, Shadowing::SmithCorrelated, Shadowing::VCavity][S as usize],
            fresnel: [Fresnel::None, Fresnel::Schlick, Fresnel::Conductor][F as usize],
            ..self.0
        }
    }
}

impl<const D: u8, const S: u8, const F: u8> Bsdf for FixedCookTorrance<D, S, F> {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.model().eval(wi, wo)
    }
    #[inline(always)]
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<lobes::bsdf::Sample> {
        self.model().sample(wo, u)
    }
    #[inline(always)]
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.model().pdf(wo, wi)
    }
}

/// Stage 4 for Cook-Torrance: one monomorphised loop per option combination.
#[inline(always)]
fn cook_torrance_lanes(
    m: &CookTorrance,
    active: &[bool; LANES],
    lanes: &mut [MaterialLane; LANES],
    env: &[EnvSample; LANES],
) {
    macro_rules! fixed {
        ($d:literal, $s:literal) => {
            match m.fresnel {
                Fresnel::None => bsdf_lanes(&FixedCookTorrance::<$d, $s, 0>(*m), active, lanes, env),
                Fresnel::Schlick => bsdf_lanes(&FixedCookTorrance::<$d, $s, 1>(*m), active, lanes, env),
                Fresnel::Conductor => bsdf_lanes(&FixedCookTorrance::<$d, $s, 2>(*m), active, lanes, env),
            }
        };
    }
    match (m.distribution, m.shadowing) {
        (Distribution::Ggx, Shadowing::SmithSeparable) => fixed!(0, 0),
        (Distribution::Ggx, Shadowing::SmithCorrelated) => fixed!(0, 1),
        (Distribution::Ggx, Shadowing::VCavity) => fixed!(0, 2),
        (Distribution::Beckmann, Shadowing::SmithSeparable) => fixed!(1, 0),
        (Distribution::Beckmann, Shadowing::SmithCorrelated) => fixed!(1, 1),
        (Distribution::Beckmann, Shadowing::VCavity) => fixed!(1, 2),
    }
}

/// Three components of a vector per lane.
#[derive(Clone, Copy)]
struct Soa3 {
    x: [f32; LANES],
    y: [f32; LANES],
    z: [f32; LANES],
}

impl Soa3 {
    const ZERO: Soa3 = Soa3 { x: [0.0; LANES], y: [0.0; LANES], z: [0.0; LANES] };

    #[inline(always)]
    fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    #[inline(always)]
    fn set(&mut self, k: usize, v: Vec3) {
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
    }

    #[inline(always)]
    fn gather(f: impl Fn(usize) -> Vec3) -> Soa3 {
        let mut s = Soa3::ZERO;
        for k in 0..LANES {
            s.set(k, f(k));
        }
        s
    }
}

/// Stage 4 for one model shared by every active lane, as two loops over structure-of-arrays
/// data that the compiler vectorises (the models' eval, pdf and sample are inlined, branch-light
/// arithmetic): the environment samples' contributions, then the material's own samples.
#[inline(always)]
fn bsdf_lanes<B: Bsdf>(b: &B, active: &[bool; LANES], lanes: &mut [MaterialLane; LANES], env: &[EnvSample; LANES]) {
    let t = Soa3::gather(|k| lanes[k].frame.t);
    let bt = Soa3::gather(|k| lanes[k].frame.b);
    let n = Soa3::gather(|k| lanes[k].frame.n);
    let ng = Soa3::gather(|k| lanes[k].ng);
    let wo = Soa3::gather(|k| lanes[k].wo);
    let d = Soa3::gather(|k| env[k].d);
    let radiance = Soa3::gather(|k| env[k].radiance);
    let env_pdf: [f32; LANES] = std::array::from_fn(|k| env[k].pdf);
    let u: [[f32; 3]; LANES] = std::array::from_fn(|k| lanes[k].u);

    let mut contribution = Soa3::ZERO;
    for k in 0..LANES {
        let (d, wo, pe) = (d.get(k), wo.get(k), env_pdf[k]);
        let wi = Vec3::new(d.dot(t.get(k)), d.dot(bt.get(k)), d.dot(n.get(k)));
        let f = b.eval(wi, wo);
        let w = power_heuristic(pe, b.pdf(wo, wi));
        let c = f * radiance.get(k) * (wi.z * w / pe);
        let ok = active[k] && pe > 0.0 && wi.z > MIN_COS && d.dot(ng.get(k)) > 0.0;
        contribution.set(k, if ok { c } else { Vec3::ZERO });
    }

    let (mut wi_world, mut weight) = (Soa3::ZERO, Soa3::ZERO);
    let mut pdf = [0.0f32; LANES];
    for k in 0..LANES {
        let (wi, w, p) = match b.sample(wo.get(k), u[k]) {
            Some(s) => (s.wi, s.weight, s.pdf),
            None => (Vec3::Z, Vec3::ZERO, 0.0),
        };
        let world = t.get(k) * wi.x + bt.get(k) * wi.y + n.get(k) * wi.z;
        let ok = active[k] && p > 0.0 && w != Vec3::ZERO && world.dot(ng.get(k)) > 0.0;
        wi_world.set(k, world);
        weight.set(k, if ok { w } else { Vec3::ZERO });
        pdf[k] = if ok { p } else { 0.0 };
    }

    for (k, lane) in lanes.iter_mut().enumerate() {
        lane.env = contribution.get(k);
        (lane.bsdf_wi, lane.bsdf_weight, lane.bsdf_pdf) = (wi_world.get(k), weight.get(k), pdf[k]);
    }
}

/// Stage 4 for one lane: the environment sample's contribution before its shadow test (with the
/// MIS weight against the material's density), and the material's own sample.
#[inline(always)]
fn material_lane<B: Bsdf + ?Sized>(b: &B, lane: &mut MaterialLane, env: &EnvSample) {
    let wi = lane.frame.to_local(env.d);
    if env.pdf > 0.0 && wi.z > MIN_COS && env.d.dot(lane.ng) > 0.0 {
        let f = b.eval(wi, lane.wo);
        if f != Vec3::ZERO {
            let w = power_heuristic(env.pdf, b.pdf(lane.wo, wi));
            lane.env = f * env.radiance * (wi.z * w / env.pdf);
        }
    }
    if let Some(s) = b.sample(lane.wo, lane.u) {
        let wi_world = lane.frame.to_world(s.wi);
        if s.weight != Vec3::ZERO && wi_world.dot(lane.ng) > 0.0 {
            (lane.bsdf_wi, lane.bsdf_weight, lane.bsdf_pdf) = (wi_world, s.weight, s.pdf);
        }
    }
}
