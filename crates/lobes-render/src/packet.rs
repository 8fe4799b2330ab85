//! The path tracer ([`crate::integrator`]) over packets of samples.
//!
//! A packet is up to [`LANES`] samples of one pixel, traced together vertex by vertex: at each
//! vertex every light is sampled once, the environment once by its own importance sampler, and
//! the material once to continue the path; the emitters that the material samples reach are
//! weighted by the power heuristic against the emitters' own samplers. Direct lighting
//! (`Integrator::Direct`) is the depth of 2. The work of a vertex runs stage by stage over all
//! lanes, each stage's data in structure-of-arrays form (one array per component, indexed by
//! lane), with a mask of the lanes whose paths go on:
//!
//! 1. uniform numbers from the pixel's sampler ([`crate::sampler`], all lanes' at once: the
//!    film's and the first vertex's at the start, each further shaded vertex's before it, the
//!    lights' in stage 5), camera rays;
//! 2. hits and shading frames, and the emitters the rays reach: in a scene of a few spheres,
//!    discs and quads whose objects need no texture coordinates ([`Plan`]) lane by lane over
//!    arrays, one loop per object; elsewhere with the scalar BVH and [`Shading::new`], one lane
//!    after another. At the last vertex only the hit's emission counts, found without surface
//!    data;
//! 3. environment samples;
//! 4. the material, one loop per object over the lanes that hit it, monomorphised for its model
//!    (a material with textured hair sizes goes lane by lane);
//! 5. shadow rays, point, directional and area lights (one pass per light over the lanes), the
//!    throughputs and rays of the material samples, Russian roulette;
//! 6. once the paths have ended, the environment's radiance and density for the rays that
//!    escaped.
//!
//! The loops are straight-line code over independent lanes, so their table reads overlap instead
//! of stalling one after another, and the compiler vectorises them; the whole packet is compiled
//! for AVX-512 and for AVX2 as well as the baseline target, and the widest one the processor runs
//! is picked at run time, as the batch evaluator does ([`lobes::batch::simd_level`]). Both forms
//! of stage 2, and both forms of the light sampling (over arrays, or lane by lane with
//! [`light_sampling`]), give the same numbers, bit for bit (tested), so the choice changes only the
//! speed.

// Lane loops index several arrays by the lane number: that is the form the vectoriser reads best.
#![allow(clippy::needless_range_loop)]

use crate::film::Filter;
use crate::geometry::{Columns, RayLanes, SurfaceLanes, spawn};
use crate::integrator::{ROULETTE_DEPTH, SHADOW_SHORTEN, Shading, Stats, light_sampling};
use crate::light::{Light, LightSample};
use crate::sampler::PixelSampler;
use crate::scene::{Object, Scene};
use crate::tangent::{Rotation, TangentSource, from_axis_lane, project_lane};
use glam::{Vec2, Vec3, Vec3A};
use lobes::Frame;
use lobes::batch::{SimdLevel, simd_level};
use lobes::bsdf::{Bsdf, MIN_COS};
use lobes::envmap::EnvLanes;
use lobes::frame::rotate_about_normal;
use lobes::lanes::Lanes3;
use lobes::lighting::power_heuristic;
use lobes::material::Material;
use lobes::models::cook_torrance::{CookTorrance, Distribution, Fresnel, Shadowing};
use lobes::rng::MAX_LANE_DRAWS;
use std::ops::Range;

/// Samples per packet: one AVX-512 register of `f32` lanes.
pub const LANES: usize = 16;

type L3 = Lanes3<LANES>;
type Mask = [bool; LANES];

/// How a scene's packets find their shading points, decided once per render.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Plan {
    /// Stage 2 over arrays: every shape a sphere, disc or quad
    /// ([`crate::geometry::Geometry::analytic_lanes`]), every object's material plain (no
    /// textured hair sizes) and its tangent field free of texture lookups.
    analytic: bool,
    /// The lights over arrays ([`light_lanes`]) rather than lane by lane with [`light_sampling`].
    light_arrays: bool,
}

impl Plan {
    pub fn new(scene: &Scene) -> Plan {
        let lane_ready = |o: &Object| {
            plain(o)
                && matches!(
                    o.tangent.source,
                    TangentSource::Uv
                        | TangentSource::Radial { .. }
                        | TangentSource::Concentric { .. }
                        | TangentSource::Axis(_)
                )
                && matches!(o.tangent.rotation, Rotation::None | Rotation::Constant(_))
        };
        Plan { analytic: scene.geometry.analytic_lanes() && scene.objects.iter().all(lane_ready), light_arrays: true }
    }

    /// Whether stage 2 runs over arrays.
    pub fn analytic(&self) -> bool {
        self.analytic
    }

    /// The plan that finds every shading point with the scalar BVH and [`Shading::new`] and
    /// samples the lights lane by lane with [`light_sampling`] (the reference the array forms
    /// are tested against).
    pub fn scalar() -> Plan {
        Plan { analytic: false, light_arrays: false }
    }
}

/// Whether the object's material is the same at every point (not fur with textured sizes).
fn plain(o: &Object) -> bool {
    o.fur.is_none() || !matches!(o.material, Material::Fakefur(_))
}

/// The shading points of a packet, lane by lane.
struct Points {
    /// Lanes with a shading point whose viewer lies above the surface.
    shaded: Mask,
    /// The instance (= object) of each shaded lane.
    object: [u32; LANES],
    p: L3,
    p_error: [f32; LANES],
    /// The frame and the geometric normal, turned to the viewer's side.
    t: L3,
    b: L3,
    n: L3,
    ng: L3,
    /// The outgoing direction, local frame.
    wo: L3,
    /// Texture coordinates (filled by the scalar stage 2 only: the array form serves objects
    /// that do not read them).
    uv: [Vec2; LANES],
}

impl Points {
    fn frame(&self, k: usize) -> Frame {
        Frame { t: self.t.get(k), b: self.b.get(k), n: self.n.get(k) }
    }
}

/// What stage 4 gives for each lane: the environment sample's contribution before its shadow
/// test (zero when there is none), and the material sample: world direction, f cos / pdf and
/// density (0: no sample).
struct MaterialOut {
    env: L3,
    wi: L3,
    weight: L3,
    pdf: [f32; LANES],
}

/// The state of a packet's paths at a vertex: which lanes still trace, each one's throughput, and
/// the density of the material sample whose ray reached the vertex (-1 for camera rays, whose
/// emitter hits are not weighted).
struct Paths {
    live: Mask,
    throughput: L3,
    pdf: [f32; LANES],
}

/// Where a packet's sample paths leave the scene: direction, throughput and the density of the
/// material sample that left (-1 for camera rays, which are not weighted).
struct Escapes {
    d: L3,
    weight: L3,
    pdf: [f32; LANES],
}

impl Escapes {
    /// Lane `k` of `paths` leaves the scene along `d`.
    #[inline(always)]
    fn leave(&mut self, k: usize, d: Vec3, paths: &Paths) {
        self.d.set(k, d);
        self.weight.set(k, paths.throughput.get(k));
        self.pdf[k] = paths.pdf[k];
    }
}

/// The radiance `le` of an emitter that a path of throughput `throughput` reached by a ray of
/// density `pdf` ([`Paths::pdf`]), weighted against the emitter's own sampler (density
/// `emitter_pdf`) by the power heuristic; camera rays are not weighted.
#[inline(always)]
fn emitted(throughput: Vec3, pdf: f32, le: Vec3, emitter_pdf: f32) -> Vec3 {
    let w = if pdf < 0.0 { 1.0 } else { power_heuristic(pdf, emitter_pdf) };
    throughput * le * w
}

/// Lane `k` of `paths` reaches `object` along `d` at distance `t`: if the object is an area
/// light, what it emits toward the path ([`emitted`]) is added to `values`.
#[inline(always)]
fn add_emission(scene: &Scene, object: &Object, d: Vec3, t: f32, paths: &Paths, k: usize, values: &mut L3) {
    if let Some(e) = object.emitter {
        let (le, light_pdf) = scene.lights[e as usize].quad_emission(d, t);
        values.set(k, values.get(k) + emitted(paths.throughput.get(k), paths.pdf[k], le, light_pdf));
    }
}

/// Uniform numbers each vertex draws per lane: the environment sample 2, the material sample 3,
/// Russian roulette 1.
const VERTEX_DRAWS: usize = 6;

/// The sum of the radiances of samples `samples` (indices in the pixel's sequence, at most
/// [`LANES`] of them) of pixel (`px`, `py`).
pub fn packet_radiance(
    scene: &Scene,
    plan: Plan,
    px: u32,
    py: u32,
    samples: Range<u32>,
    sampler: &mut PixelSampler,
    stats: &mut Stats,
) -> Vec3 {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports the features these functions were compiled for (checked by
        // simd_level).
        SimdLevel::Avx512 => return unsafe { packet_avx512(scene, plan, px, py, samples, sampler, stats) },
        SimdLevel::Avx2 => return unsafe { packet_avx2(scene, plan, px, py, samples, sampler, stats) },
        SimdLevel::Baseline => {}
    }
    packet(scene, plan, px, py, samples, sampler, stats)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma,bmi2")]
fn packet_avx512(
    scene: &Scene,
    plan: Plan,
    px: u32,
    py: u32,
    samples: Range<u32>,
    sampler: &mut PixelSampler,
    stats: &mut Stats,
) -> Vec3 {
    packet(scene, plan, px, py, samples, sampler, stats)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn packet_avx2(
    scene: &Scene,
    plan: Plan,
    px: u32,
    py: u32,
    samples: Range<u32>,
    sampler: &mut PixelSampler,
    stats: &mut Stats,
) -> Vec3 {
    packet(scene, plan, px, py, samples, sampler, stats)
}

#[inline(always)]
fn packet(
    scene: &Scene,
    plan: Plan,
    px: u32,
    py: u32,
    samples: Range<u32>,
    sampler: &mut PixelSampler,
    stats: &mut Stats,
) -> Vec3 {
    const { assert!(ROULETTE_DEPTH > 1, "the first vertex draws no roulette number") };
    let (first, n) = (samples.start, samples.len().min(LANES));
    let max_depth = scene.integrator.max_depth();
    // Stage 1: seven uniform numbers per lane (film 2, then the first vertex's environment 2 and
    // material 3), camera rays.
    let u: [[f32; LANES]; 7] = sampler.camera(first, n, scene.lights.len());
    let (w, h) = (scene.film.width as f32, scene.film.height as f32);
    let (mut fx, mut fy) = ([0.0f32; LANES], [0.0f32; LANES]);
    match scene.film.filter {
        Filter::Box => {
            for k in 0..LANES {
                fx[k] = (px as f32 + 0.5 + (u[0][k] - 0.5)) / w;
                fy[k] = (py as f32 + 0.5 + (u[1][k] - 0.5)) / h;
            }
        }
        f => {
            for k in 0..LANES {
                let [dx, dy] = f.offset([u[0][k], u[1][k]]);
                (fx[k], fy[k]) = ((px as f32 + 0.5 + dx) / w, (py as f32 + 0.5 + dy) / h);
            }
        }
    }
    let mut rays = scene.camera.ray_lanes(&fx, &fy);
    let mut paths =
        Paths { live: std::array::from_fn(|k| k < n), throughput: L3::splat(Vec3::ONE), pdf: [-1.0; LANES] };
    let mut vertex_u: [[f32; LANES]; VERTEX_DRAWS] = [u[2], u[3], u[4], u[5], u[6], [0.0; LANES]];
    let mut values = L3::ZERO;
    let mut escapes = Escapes { d: rays.d, weight: L3::ZERO, pdf: [0.0; LANES] };
    let mut depth = 1;
    loop {
        if depth >= max_depth {
            // The last vertex: only its emission counts, which needs no surface data.
            let (t, instance) = scene.geometry.first_hit_lanes(&rays, &paths.live);
            for k in (0..LANES).filter(|&k| paths.live[k]) {
                let d = rays.d.get(k);
                match scene.objects.get(instance[k] as usize) {
                    Some(object) => add_emission(scene, object, d, t[k], &paths, k, &mut values),
                    None => escapes.leave(k, d, &paths),
                }
            }
            break;
        }
        if depth > 1 {
            vertex_u = sampler.vertex(first, n, depth, scene.lights.len());
        }

        // Stage 2: shading points, and the emitters the rays reached. Lanes whose ray escapes
        // go to stage 6.
        let points = if plan.analytic {
            analytic_points(scene, &rays, &paths, &mut values, &mut escapes, stats)
        } else {
            scalar_points(scene, &rays, &paths, &mut values, &mut escapes, stats)
        };
        if !points.shaded.iter().any(|&s| s) {
            break;
        }

        // Stage 3: environment samples.
        let env = match &scene.environment {
            Some(env) => env.sample_lanes(&vertex_u[0], &vertex_u[1]),
            None => EnvLanes { d: L3::splat(Vec3::Y), radiance: L3::ZERO, pdf: [0.0; LANES] },
        };

        // Stage 4: the material, one pass per object over the lanes that hit it.
        let mut out = MaterialOut { env: L3::ZERO, wi: L3::splat(Vec3::Z), weight: L3::ZERO, pdf: [0.0; LANES] };
        let mut todo = points.shaded;
        while let Some((id, active)) = next_object(&points, &mut todo) {
            let object = &scene.objects[id as usize];
            let u = [vertex_u[2], vertex_u[3], vertex_u[4]];
            if plain(object) {
                for_model(
                    &object.material,
                    SampleOp { active: &active, points: &points, u: &u, env: &env, out: &mut out },
                );
            } else {
                for k in (0..LANES).filter(|&k| active[k]) {
                    let shader = object.shader(points.uv[k]);
                    material_lane(&shader, &points, k, [u[0][k], u[1][k], u[2][k]], &env, &mut out);
                }
            }
        }

        // Stage 5: shadow rays toward the environment samples and the other lights.
        let mut want = [false; LANES];
        for k in 0..LANES {
            want[k] = points.shaded[k] && out.env.get(k) != Vec3::ZERO;
        }
        if want.iter().any(|&w| w) {
            let blocked = scene.geometry.occluded_lanes(&spawn_lanes(&points, &env.d), &want, &[f32::INFINITY; LANES]);
            for k in 0..LANES {
                if want[k] && !blocked[k] {
                    values.set(k, values.get(k) + paths.throughput.get(k) * out.env.get(k));
                }
            }
        }
        if !scene.lights.is_empty() {
            let lit = light_lanes(scene, plan, &points, depth, first, n, sampler);
            for k in 0..LANES {
                if points.shaded[k] {
                    values.set(k, values.get(k) + paths.throughput.get(k) * lit.get(k));
                }
            }
        }

        // The material samples continue the paths; from the fourth vertex on, Russian roulette
        // ends a path with probability 1 - its throughput's luminance (at least 0.05).
        let mut next = Paths { live: [false; LANES], throughput: L3::ZERO, pdf: out.pdf };
        for k in 0..LANES {
            let throughput = paths.throughput.get(k) * out.weight.get(k);
            next.throughput.set(k, throughput);
            next.live[k] = points.shaded[k] && out.pdf[k] > 0.0;
            if next.live[k] && !throughput.is_finite() {
                // A model's sample gave a NaN or infinite weight: the sample is dropped and
                // counted as bad.
                next.live[k] = false;
                values.set(k, Vec3::NAN);
            }
        }
        if depth >= ROULETTE_DEPTH {
            for k in 0..LANES {
                let q = lobes::sampling::lum(next.throughput.get(k)).min(0.95);
                next.live[k] &= vertex_u[5][k] < q;
                next.throughput.set(k, next.throughput.get(k) / q);
            }
        }
        if !next.live.iter().any(|&l| l) {
            break;
        }
        rays = spawn_lanes(&points, &out.wi);
        paths = next;
        depth += 1;
    }

    // Stage 6: the environment seen by the escaped rays.
    if let Some(env) = &scene.environment {
        let (le, env_pdf) = env.eval_pdf_lanes(&escapes.d);
        for k in 0..LANES {
            let l = emitted(escapes.weight.get(k), escapes.pdf[k], le.get(k), env_pdf[k]);
            values.set(k, values.get(k) + l);
        }
    }

    let mut sum = Vec3::ZERO;
    for k in 0..n {
        let v = values.get(k);
        if v.is_finite() {
            sum += v;
        } else {
            stats.bad_samples += 1;
        }
    }
    sum
}

/// Every light sampled once at each shaded lane of vertex `depth`: the sum over the lights of
/// what [`light_sampling`] computes, with the same numbers, over arrays (one loop per light and
/// step; the material per object, monomorphised). When the plan says so, or with the independent
/// sampler and more lights than one packet's draws allow ([`MAX_LANE_DRAWS`]), lane by lane with
/// `light_sampling`. Zero in lanes without a shading point.
#[inline(always)]
fn light_lanes(
    scene: &Scene,
    plan: Plan,
    points: &Points,
    depth: u32,
    first: u32,
    n: usize,
    sampler: &mut PixelSampler,
) -> L3 {
    let lights = scene.lights.len();
    let mut sum = L3::ZERO;
    let in_order = matches!(sampler, PixelSampler::Independent(_));
    if !plan.light_arrays || (in_order && 2 * lights * LANES > MAX_LANE_DRAWS) {
        for k in (0..n).filter(|&k| points.shaded[k]) {
            let shading = Shading { frame: points.frame(k), ng: points.ng.get(k) };
            let shader = scene.objects[points.object[k] as usize].shader(points.uv[k]);
            let index = first + k as u32;
            let u = |l: usize| sampler.light_pair(index, depth, lights, l);
            sum.set(
                k,
                light_sampling(scene, points.p.get(k), points.p_error[k], &shading, &shader, points.wo.get(k), u),
            );
        }
        return sum;
    }
    // The independent sampler's shaded lanes draw their two numbers per light in lane order, as
    // `light_sampling` does lane after lane.
    let numbers = sampler.lights(first, n, depth, lights, &points.shaded);
    for (l, light) in scene.lights.iter().enumerate() {
        let (mut wi, mut li_over_pdf, mut light_pdf, mut distance) = (L3::ZERO, L3::ZERO, [0.0; LANES], [0.0; LANES]);
        let mut ok = points.shaded;
        let mut take = |k: usize, s: Option<LightSample>| {
            let s = s.unwrap_or(LightSample { wi: Vec3::Z, li_over_pdf: Vec3::ZERO, pdf: 0.0, distance: 0.0 });
            wi.set(k, s.wi);
            li_over_pdf.set(k, s.li_over_pdf);
            light_pdf[k] = s.pdf;
            distance[k] = s.distance;
        };
        // One loop per kind of light (no `match` inside the lane loop).
        match *light {
            Light::Point { position, intensity } => {
                for k in 0..LANES {
                    let s = Light::sample_point(position, intensity, points.p.get(k));
                    ok[k] &= s.is_some();
                    take(k, s);
                }
            }
            _ => {
                let u = numbers.light(l);
                for k in 0..LANES {
                    let s = light.sample(points.p.get(k), [u[0][k], u[1][k]]);
                    ok[k] &= s.is_some();
                    take(k, s);
                }
            }
        }
        let mut local = L3::ZERO;
        for k in 0..LANES {
            let w = wi.get(k);
            let wl = points.frame(k).to_local(w);
            local.set(k, wl);
            ok[k] &= !(wl.z <= MIN_COS || w.dot(points.ng.get(k)) <= 0.0);
        }
        let (mut f, mut material_pdf) = (L3::ZERO, [0.0f32; LANES]);
        let area = matches!(light, Light::Quad { .. });
        let mut todo = ok;
        while let Some((id, active)) = next_object(points, &mut todo) {
            let object = &scene.objects[id as usize];
            if plain(object) {
                let op =
                    EvalOp { active: &active, points, wi: &local, with_pdf: area, f: &mut f, pdf: &mut material_pdf };
                for_model(&object.material, op);
            } else {
                for k in (0..LANES).filter(|&k| active[k]) {
                    let shader = object.shader(points.uv[k]);
                    f.set(k, shader.eval(local.get(k), points.wo.get(k)));
                    if area {
                        material_pdf[k] = shader.pdf(points.wo.get(k), local.get(k));
                    }
                }
            }
        }
        let mut t_max = [0.0f32; LANES];
        for k in 0..LANES {
            ok[k] &= f.get(k) != Vec3::ZERO;
            t_max[k] = distance[k] * SHADOW_SHORTEN;
        }
        let blocked = if ok.iter().any(|&o| o) {
            scene.geometry.occluded_lanes(&spawn_lanes(points, &wi), &ok, &t_max)
        } else {
            [false; LANES]
        };
        for k in 0..LANES {
            let w = if area { power_heuristic(light_pdf[k], material_pdf[k]) } else { 1.0 };
            let c = f.get(k) * li_over_pdf.get(k) * (local.get(k).z * w);
            if ok[k] && !blocked[k] {
                sum.set(k, sum.get(k) + c);
            }
        }
    }
    sum
}

/// The next object that lanes of `todo` hit, with the mask of those lanes, which are taken out of
/// `todo`: a loop over it gives one pass over the lanes per material. (A loop rather than a
/// function taking the pass as a closure: that closure, too large to inline, was compiled
/// without the packet's target features and the renders took twice as long.)
#[inline(always)]
fn next_object(points: &Points, todo: &mut Mask) -> Option<(u32, Mask)> {
    let first = todo.iter().position(|&x| x)?;
    let id = points.object[first];
    let mut active = [false; LANES];
    for k in 0..LANES {
        active[k] = todo[k] && points.object[k] == id;
        todo[k] &= !active[k];
    }
    Some((id, active))
}

/// Rays leaving every lane's shading point toward `d` ([`spawn`]).
#[inline(always)]
fn spawn_lanes(points: &Points, d: &L3) -> RayLanes<LANES> {
    let mut r = RayLanes { o: L3::ZERO, d: *d };
    for k in 0..LANES {
        r.o.set(k, spawn(points.p.get(k), points.ng.get(k), points.p_error[k], d.get(k)).o);
    }
    r
}

/// No shading point yet in any lane.
fn no_points() -> Points {
    Points {
        shaded: [false; LANES],
        object: [u32::MAX; LANES],
        p: L3::ZERO,
        p_error: [0.0; LANES],
        t: L3::splat(Vec3::X),
        b: L3::splat(Vec3::Y),
        n: L3::splat(Vec3::Z),
        ng: L3::splat(Vec3::Z),
        wo: L3::splat(Vec3::Z),
        uv: [Vec2::ZERO; LANES],
    }
}

/// Stage 2 with the scalar BVH and [`Shading::new`], lane after lane: the live lanes' shading
/// points, with what the emitters they reach give added to `values`; lanes that hit nothing
/// leave the scene into `escapes`.
#[inline(always)]
fn scalar_points(
    scene: &Scene,
    rays: &RayLanes<LANES>,
    paths: &Paths,
    values: &mut L3,
    escapes: &mut Escapes,
    stats: &mut Stats,
) -> Points {
    let mut points = no_points();
    for k in (0..LANES).filter(|&k| paths.live[k]) {
        let ray = rays.get(k);
        let Some(hit) = scene.geometry.intersect(&ray, f32::INFINITY) else {
            escapes.leave(k, ray.d, paths);
            continue;
        };
        let object = &scene.objects[hit.instance as usize];
        add_emission(scene, object, ray.d, hit.t, paths, k, values);
        let wo_world = -ray.d;
        let inst = &scene.geometry.instances()[hit.instance as usize];
        let Some(shading) = Shading::new(&hit, &object.tangent, &inst.to_world, wo_world, stats) else { continue };
        let wo = shading.frame.to_local(wo_world);
        if wo.z <= MIN_COS {
            continue;
        }
        points.shaded[k] = true;
        points.object[k] = hit.instance;
        points.p.set(k, hit.p);
        points.p_error[k] = hit.p_error;
        points.t.set(k, shading.frame.t);
        points.b.set(k, shading.frame.b);
        points.n.set(k, shading.frame.n);
        points.ng.set(k, shading.ng);
        points.wo.set(k, wo);
        points.uv[k] = hit.uv;
    }
    points
}

/// Stage 2 over arrays ([`Plan`]): the hits' surface data from
/// [`crate::geometry::Geometry::surface_lanes`], then each object's tangent field in a loop of
/// its own. Computes what [`scalar_points`] does, operation for operation.
#[inline(always)]
fn analytic_points(
    scene: &Scene,
    rays: &RayLanes<LANES>,
    paths: &Paths,
    values: &mut L3,
    escapes: &mut Escapes,
    stats: &mut Stats,
) -> Points {
    let hits = scene.geometry.surface_lanes(rays, &paths.live);
    let mut points = no_points();
    for k in (0..LANES).filter(|&k| paths.live[k]) {
        let d = rays.d.get(k);
        match scene.objects.get(hits.instance[k] as usize) {
            None => escapes.leave(k, d, paths),
            Some(object) => add_emission(scene, object, d, hits.t[k], paths, k, values),
        }
    }
    let instances = scene.geometry.instances();
    let mut fallback = [false; LANES];
    for (i, object) in scene.objects.iter().enumerate() {
        if !hits.instance.contains(&(i as u32)) {
            continue;
        }
        let to_world = &instances[i].to_world;
        let angle = match object.tangent.rotation {
            Rotation::Constant(a) => a,
            _ => 0.0,
        };
        // The rotation's (cos, sin), as `TangentField::tangent` computes them.
        let turn = (angle != 0.0).then(|| rotate_about_normal(Vec3::X, angle));
        let id = i as u32;
        // One loop per tangent source, its code inlined (no `match` inside the lane loop).
        let p = &mut points;
        match object.tangent.source {
            TangentSource::Axis(d) => frames_lanes(p, &mut fallback, &hits, rays, id, turn, |_, n| project_lane(n, d)),
            TangentSource::Radial { axis, centre } | TangentSource::Concentric { axis, centre } => {
                let concentric = matches!(object.tangent.source, TangentSource::Concentric { .. });
                // The scene reader refuses a zero or non-finite axis; were one here, every lane
                // would fall back.
                let (a, axis_ok) = axis.try_normalize().map_or((Vec3::Z, false), |a| (a, true));
                // `to_world.transform_vector3` in plain `Vec3`s, which vectorise across lanes.
                let linear = Columns::of(&to_world.matrix3, Vec3A::ZERO);
                frames_lanes(p, &mut fallback, &hits, rays, id, turn, |k, n| {
                    let (r, ok) = from_axis_lane(hits.p_object.get(k), a, centre);
                    let d = if concentric { a.cross(r) } else { r };
                    let (t, projected) = project_lane(n, linear.vector(d));
                    (t, axis_ok && ok && projected)
                })
            }
            // `Plan` admits no other source but the uv one.
            _ => frames_lanes(p, &mut fallback, &hits, rays, id, turn, |k, n| project_lane(n, hits.dpdu.get(k))),
        }
    }
    // Lanes whose field is undefined fall back to a frame from the normal, as `Shading::new` does.
    for k in 0..LANES {
        if fallback[k] {
            stats.tangent_fallbacks += 1;
            if let Ok(frame) = Frame::from_normal(points.n.get(k)) {
                let wo = frame.to_local(-rays.d.get(k));
                points.t.set(k, frame.t);
                points.b.set(k, frame.b);
                points.wo.set(k, wo);
                points.shaded[k] = wo.z > MIN_COS;
            }
        }
    }
    points
}

/// The shading frames of the lanes that hit instance `id`, as [`Shading::new`] computes them for
/// a shape without shading normals: the normal turned to the viewer, the tangent `source(k, n)`
/// turned by `turn` (cos, sin) when there is one. Lanes where the tangent is undefined are marked
/// in `fallback` and left unshaded.
#[inline(always)]
fn frames_lanes(
    points: &mut Points,
    fallback: &mut Mask,
    hits: &SurfaceLanes<LANES>,
    rays: &RayLanes<LANES>,
    id: u32,
    turn: Option<Vec3>,
    source: impl Fn(usize, Vec3) -> (Vec3, bool),
) {
    // Branch-free: every lane is computed, and the lanes of this instance take the results. Two
    // loops (the source's tangent, then the frame), each small enough to vectorise.
    let (mut normal, mut tangent, mut has_tangent) = (L3::ZERO, L3::ZERO, [false; LANES]);
    for k in 0..LANES {
        let (ng, wo_world) = (hits.ng.get(k), -rays.d.get(k));
        let ng = if wo_world.dot(ng) < 0.0 { -ng } else { ng };
        let (t, defined) = source(k, ng);
        normal.set(k, ng);
        tangent.set(k, t);
        has_tangent[k] = defined;
    }
    for k in 0..LANES {
        let mine = hits.instance[k] == id;
        let (ng, wo_world) = (normal.get(k), -rays.d.get(k));
        let (t, defined) = (tangent.get(k), has_tangent[k]);
        // Computed whether or not there is a turn, and selected (no branch in the loop).
        let l = turn.unwrap_or(Vec3::X);
        let turned = t * l.x + ng.cross(t) * l.y;
        // A NaN angle gives no tangent, as in `TangentField::tangent`.
        let (t, defined) = if turn.is_some() { (turned, defined && turned.is_finite()) } else { (t, defined) };
        let t = if defined { t } else { Vec3::X };
        let frame = Frame { t, b: ng.cross(t), n: ng };
        let wo = frame.to_local(wo_world);
        let pick = |new: Vec3, old: Vec3| if mine { new } else { old };
        points.object[k] = if mine { id } else { points.object[k] };
        points.p.set(k, pick(hits.p.get(k), points.p.get(k)));
        points.p_error[k] = if mine { hits.p_error[k] } else { points.p_error[k] };
        points.n.set(k, pick(ng, points.n.get(k)));
        points.ng.set(k, pick(ng, points.ng.get(k)));
        points.t.set(k, pick(frame.t, points.t.get(k)));
        points.b.set(k, pick(frame.b, points.b.get(k)));
        points.wo.set(k, pick(wo, points.wo.get(k)));
        fallback[k] = if mine { !defined } else { fallback[k] };
        points.shaded[k] = if mine { defined && wo.z > MIN_COS } else { points.shaded[k] };
    }
}

/// Work over lanes for one model, monomorphised per model by [`for_model`].
trait LaneOp {
    fn run<B: Bsdf>(self, b: &B);
}

/// Runs `op` with the material's model as a concrete type: one monomorphised copy of the lane
/// loops per model (and per Cook-Torrance option set).
#[inline(always)]
fn for_model(m: &Material, op: impl LaneOp) {
    match m {
        Material::Lambert(b) => op.run(b),
        Material::Phong(b) => op.run(b),
        Material::BlinnPhong(b) => op.run(b),
        Material::Lafortune(b) => op.run(b),
        Material::Banks(b) => op.run(b),
        Material::Ward(b) => op.run(b),
        Material::CookTorrance(b) => for_cook_torrance(b, op),
        Material::AshikhminShirley(b) => op.run(b),
        Material::KajiyaKay(b) => op.run(b),
        Material::Fakefur(b) => op.run(b),
        Material::Measured(b) => op.run(b),
    }
}

/// Stage 4 for a plain material over the active lanes ([`bsdf_lanes`]).
struct SampleOp<'a> {
    active: &'a Mask,
    points: &'a Points,
    u: &'a [[f32; LANES]; 3],
    env: &'a EnvLanes<LANES>,
    out: &'a mut MaterialOut,
}

impl LaneOp for SampleOp<'_> {
    #[inline(always)]
    fn run<B: Bsdf>(self, b: &B) {
        bsdf_lanes(b, self.active, self.points, self.u, self.env, self.out)
    }
}

/// A light's directions (local frame) through a plain material over the active lanes: f, and
/// the material's density when `with_pdf` (for MIS against an area light).
struct EvalOp<'a> {
    active: &'a Mask,
    points: &'a Points,
    wi: &'a L3,
    with_pdf: bool,
    f: &'a mut L3,
    pdf: &'a mut [f32; LANES],
}

impl LaneOp for EvalOp<'_> {
    #[inline(always)]
    fn run<B: Bsdf>(self, b: &B) {
        for k in 0..LANES {
            let (wi, wo) = (self.wi.get(k), self.points.wo.get(k));
            let f = b.eval(wi, wo);
            if self.active[k] {
                self.f.set(k, f);
            }
        }
        if self.with_pdf {
            for k in 0..LANES {
                let p = b.pdf(self.points.wo.get(k), self.wi.get(k));
                if self.active[k] {
                    self.pdf[k] = p;
                }
            }
        }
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

/// [`for_model`] for Cook-Torrance: one monomorphised copy per option combination.
#[inline(always)]
fn for_cook_torrance(m: &CookTorrance, op: impl LaneOp) {
    macro_rules! fixed {
        ($d:literal, $s:literal) => {
            match m.fresnel {
                Fresnel::None => op.run(&FixedCookTorrance::<$d, $s, 0>(*m)),
                Fresnel::Schlick => op.run(&FixedCookTorrance::<$d, $s, 1>(*m)),
                Fresnel::Conductor => op.run(&FixedCookTorrance::<$d, $s, 2>(*m)),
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

/// Stage 4 for one model over the active lanes, as two loops that the compiler vectorises (the
/// models' eval, pdf and sample are inlined, branch-light arithmetic): the environment samples'
/// contributions, then the material's own samples.
#[inline(always)]
fn bsdf_lanes<B: Bsdf>(
    b: &B,
    active: &Mask,
    points: &Points,
    u: &[[f32; LANES]; 3],
    env: &EnvLanes<LANES>,
    out: &mut MaterialOut,
) {
    let (t, bt, n, ng) = (&points.t, &points.b, &points.n, &points.ng);
    for k in 0..LANES {
        let (d, wo, pe) = (env.d.get(k), points.wo.get(k), env.pdf[k]);
        let wi = Vec3::new(d.dot(t.get(k)), d.dot(bt.get(k)), d.dot(n.get(k)));
        let f = b.eval(wi, wo);
        let w = power_heuristic(pe, b.pdf(wo, wi));
        let c = f * env.radiance.get(k) * (wi.z * w / pe);
        let ok = pe > 0.0 && wi.z > MIN_COS && d.dot(ng.get(k)) > 0.0;
        if active[k] {
            out.env.set(k, if ok { c } else { Vec3::ZERO });
        }
    }
    for k in 0..LANES {
        let (wi, w, p) = match b.sample(points.wo.get(k), [u[0][k], u[1][k], u[2][k]]) {
            Some(s) => (s.wi, s.weight, s.pdf),
            None => (Vec3::Z, Vec3::ZERO, 0.0),
        };
        let world = t.get(k) * wi.x + bt.get(k) * wi.y + n.get(k) * wi.z;
        let ok = p > 0.0 && w != Vec3::ZERO && world.dot(ng.get(k)) > 0.0;
        if active[k] {
            out.wi.set(k, world);
            out.weight.set(k, if ok { w } else { Vec3::ZERO });
            out.pdf[k] = if ok { p } else { 0.0 };
        }
    }
}

/// Stage 4 for lane `k` alone: the environment sample's contribution before its shadow test
/// (with the MIS weight against the material's density), and the material's own sample.
fn material_lane<B: Bsdf + ?Sized>(
    b: &B,
    points: &Points,
    k: usize,
    u: [f32; 3],
    env: &EnvLanes<LANES>,
    out: &mut MaterialOut,
) {
    let (frame, ng, wo) = (points.frame(k), points.ng.get(k), points.wo.get(k));
    let (d, pdf) = (env.d.get(k), env.pdf[k]);
    let wi = frame.to_local(d);
    if pdf > 0.0 && wi.z > MIN_COS && d.dot(ng) > 0.0 {
        let f = b.eval(wi, wo);
        if f != Vec3::ZERO {
            let w = power_heuristic(pdf, b.pdf(wo, wi));
            out.env.set(k, f * env.radiance.get(k) * (wi.z * w / pdf));
        }
    }
    if let Some(s) = b.sample(wo, u) {
        let wi_world = frame.to_world(s.wi);
        if s.weight != Vec3::ZERO && wi_world.dot(ng) > 0.0 {
            out.wi.set(k, wi_world);
            out.weight.set(k, s.weight);
            out.pdf[k] = s.pdf;
        }
    }
}
