//! The GPU renderer: a `lobes_render::scene::Scene` rendered headlessly by one compute shader.
//!
//! [`Gpu::prepare_scene`] checks that the scene uses only what the GPU path supports, packs the
//! scene into one buffer of 32-bit words (layouts below), generates the shader (the model
//! library, one constant struct per distinct material, `material_eval` choosing among them, the
//! scene's constants, then `shaders/render/sampler.glsl` and `shaders/render/integrator.glsl`) and
//! compiles it.
//! [`GpuScene::render`] then accumulates samples in dispatches of about [`TARGET_DISPATCH_S`]
//! each (whole images, or bands of rows at one sample when an image at one sample takes longer),
//! so that no dispatch runs long enough for a driver's watchdog, and reads the image back.
//!
//! It renders what the CPU renderer does (`docs/glsl.md`, "The GPU renderer", says how the two
//! were shown to agree): both integrators (direct lighting, and the path tracer with next-event
//! estimation, MIS and Russian roulette); spheres, discs, quads, planes, cylinders and triangle
//! meshes under instance transforms; every tangent source and rotation (tangent and rotation maps
//! included); point and directional lights (exact, with shadow rays), quad area lights and the
//! environment map (MIS of their own sampling, the map's with the same tables, against the
//! models' own importance samplers, which also continue paths); fake fur with constant or textured
//! density, length and radii; the torus in double precision (`shaders/render/torus.glsl`), on
//! adapters with 64-bit floats (elsewhere a torus is refused with [`GpuError::Unsupported`]).
//!
//! # Word layouts
//! Offsets of each table are constants of the generated shader (`OFF_*`). `NONE` (all ones)
//! marks an absent offset.
//! - instance (`INST_WORDS`): kind (0 sphere, 1 disc, 2 quad, 3 cylinder, 4 mesh, 5 torus), mesh
//!   index, two shape parameters (radius; width, height; radius, height; major, minor), mirrors (0/1), material index,
//!   the light it emits as (a quad light's index) or `NONE`, fur record offset or `NONE`; to-world (4 columns of 3: linear part, translation) at
//!   `INST_TO_WORLD`, to-object at `INST_TO_OBJECT`, the normal matrix (3 columns) at
//!   `INST_NORMAL`, the largest row sum of |linear part| at `INST_ROW_SUM`, the world box at
//!   `INST_BOUNDS`;
//! - mesh (`MESH_WORDS`): node offset, triangle offset, normals, uvs, tangents offsets (or `NONE`);
//! - BVH node: 8 words, min xyz, first, max xyz, count (module `bvh`);
//! - triangle slot: 12 words, the three corners, then the three vertex indices;
//! - tangent field (`FIELD_WORDS`, one per instance): see `field_tangent` in the shader;
//! - texture: width, height, wrap, v origin, texel offset (RGBA floats);
//! - scalar (4 words): kind (0 constant, 1 texture), value or texture offset, channel, scale;
//! - light (`LIGHT_WORDS`): kind (0 point, 1 directional, 2 quad); a point's position and
//!   intensity, a directional light's direction and irradiance, or a quad's corner, edges,
//!   radiance and two-sidedness (0/1);
//! - environment: texel records (r, g, b, and the sampling density's node value), the alias table
//!   over the patch rows as (threshold, row) pairs, and each row's alias table over its patches as
//!   (threshold, column) pairs (`EnvMap::sampling_tables`).

use crate::{Gpu, GpuError, error_text};
use glam::{Affine3A, Vec3};
use lobes::Material;
use lobes_render::film::{Filter, Image};
use lobes_render::geometry::{MeshAccel, Shape};
use lobes_render::light::Light;
use lobes_render::sampler::Sampler;
use lobes_render::scene::Scene;
use lobes_render::tangent::{Rotation, TangentSource};
use lobes_render::texture::{Scalar, Texture, VOrigin, Wrap};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// `shaders/render/integrator.glsl`: the integrator.
pub const INTEGRATOR_GLSL: &str = include_str!("../../../shaders/render/integrator.glsl");
/// `shaders/render/torus.glsl`: the torus in double precision, for scenes that have one.
pub const TORUS_GLSL: &str = include_str!("../../../shaders/render/torus.glsl");
/// `shaders/render/words.glsl`: the scene words, their readers and the environment's accessors.
pub const WORDS_GLSL: &str = include_str!("../../../shaders/render/words.glsl");
/// `shaders/render/sampler.glsl`: the Sobol' points of `lobes_render::sampler`.
pub const SAMPLER_GLSL: &str = include_str!("../../../shaders/render/sampler.glsl");

/// Seconds one dispatch aims at: short enough for any driver's watchdog (about 2 s on desktop
/// systems) and for responsive progress and Ctrl-C, long enough that submitting costs nothing.
pub const TARGET_DISPATCH_S: f64 = 0.25;

/// Invocations per workgroup side (8 x 8 pixels).
const TILE: u32 = 8;
const NONE: u32 = u32::MAX;
const INST_WORDS: u32 = 48;
const INST_TO_WORLD: u32 = 8;
const INST_TO_OBJECT: u32 = 20;
const INST_NORMAL: u32 = 32;
const INST_ROW_SUM: u32 = 41;
const INST_BOUNDS: u32 = 42;
const MESH_WORDS: u32 = 8;
const FIELD_WORDS: u32 = 16;
const LIGHT_WORDS: u32 = 16;

/// What [`GpuScene::render`] produced.
#[derive(Debug, Clone)]
pub struct GpuRendered {
    pub image: Image,
    /// Samples whose value was NaN or infinite: dropped, as on the CPU.
    pub bad_samples: u64,
    /// Shading points where the tangent field was undefined (frame from the normal alone).
    pub tangent_fallbacks: u64,
    /// Samples taken (pixels x spp).
    pub samples: u64,
    /// Compute dispatches it took.
    pub dispatches: u32,
}

/// A scene on the device: its words, its compiled pipeline and its accumulation buffers.
pub struct GpuScene {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    words: wgpu::Buffer,
    accum: wgpu::Buffer,
    stats: wgpu::Buffer,
    width: u32,
    height: u32,
    /// Seconds the shader took to translate and compile.
    pub compile_s: f64,
    /// Bytes of scene data on the device.
    pub scene_bytes: u64,
}

/// Refuses what the GPU renderer cannot render on any adapter, naming it: a material without a
/// GLSL form, an emitter that is not a quad light. (A torus also needs 64-bit floats, which
/// [`Gpu::prepare_scene`] checks on its adapter.)
pub fn check_scene(scene: &Scene) -> Result<(), GpuError> {
    let unsupported = |what: String| Err(GpuError::Unsupported { what });
    for object in &scene.objects {
        if let Some(e) = object.emitter
            && !matches!(scene.lights.get(e as usize), Some(Light::Quad { .. }))
        {
            return unsupported(format!(
                "shape \"{}\" as the emitter of light {e}, which is not a quad light",
                object.name
            ));
        }
        lobes::glsl::check(&object.material).map_err(|e| GpuError::NoShader {
            model: object.material.info().name.into(),
            reason: format!("shape \"{}\": {e}", object.name),
        })?;
    }
    if scene.objects.len() != scene.geometry.instances().len() {
        return unsupported(format!(
            "a scene with {} objects for {} instances",
            scene.objects.len(),
            scene.geometry.instances().len()
        ));
    }
    Ok(())
}

/// The scene's words as they are built.
struct Packer {
    words: Vec<u32>,
    /// Texture record offsets by the texture's address, so each is uploaded once.
    textures: HashMap<*const Texture, u32>,
}

impl Packer {
    fn f(&mut self, x: f32) {
        self.words.push(x.to_bits());
    }

    fn v3(&mut self, v: Vec3) {
        self.words.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
    }

    fn at(&self) -> u32 {
        self.words.len() as u32
    }

    fn pad_to(&mut self, start: u32, len: u32) {
        self.words.resize((start + len) as usize, 0);
    }

    fn affine(&mut self, m: &Affine3A) {
        for c in [m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis, m.translation] {
            self.v3(c.into());
        }
    }

    /// The record of `tex`, written on first use (texels after the record).
    fn texture(&mut self, tex: &Arc<Texture>) -> u32 {
        if let Some(&at) = self.textures.get(&Arc::as_ptr(tex)) {
            return at;
        }
        let at = self.at();
        let wrap = match tex.wrap() {
            Wrap::Repeat => 0,
            Wrap::Clamp => 1,
        };
        let origin = match tex.v_origin() {
            VOrigin::Top => 0,
            VOrigin::Bottom => 1,
        };
        self.words.extend([tex.width(), tex.height(), wrap, origin, at + 8, 0, 0, 0]);
        for y in 0..tex.height() {
            for x in 0..tex.width() {
                let t = tex.texel(x, y).expect("x and y lie inside the texture");
                self.words.extend(t.to_array().map(f32::to_bits));
            }
        }
        self.textures.insert(Arc::as_ptr(tex), at);
        at
    }

    /// A scalar record (4 words), its texture written first when it has one.
    fn scalar(&mut self, s: &Scalar) -> [u32; 4] {
        match s {
            Scalar::Constant(c) => [0, c.to_bits(), 0, 0],
            Scalar::Texture { tex, channel, scale } => [1, self.texture(tex), channel.index() as u32, scale.to_bits()],
        }
    }
}

/// The generated declarations: distinct materials as constants, `material_eval`, `material_sample`
/// and `material_pdf`.
fn material_source(scene: &Scene) -> (String, Vec<u32>) {
    let mut literals: Vec<(String, &Material)> = Vec::new();
    let mut index = Vec::with_capacity(scene.objects.len());
    for o in &scene.objects {
        let key = format!("{} {}", lobes::glsl::struct_name(&o.material), lobes::glsl::struct_literal(&o.material));
        let i = literals.iter().position(|(k, _)| *k == key).unwrap_or_else(|| {
            literals.push((key, &o.material));
            literals.len() - 1
        });
        index.push(i as u32);
    }
    let mut s = String::new();
    for (i, (_, m)) in literals.iter().enumerate() {
        let _ = writeln!(s, "const {} M{i} = {};", lobes::glsl::struct_name(m), lobes::glsl::struct_literal(m));
    }
    // f, the importance sample and its density of material `id`, each a chain over the materials.
    let functions = [
        ("vec3 material_eval(uint id, float coverage, vec3 wi, vec3 wo)", "eval", "wi, wo", "vec3(0.0)"),
        (
            "LobesSample material_sample(uint id, float coverage, vec3 wo, vec3 u)",
            "sample",
            "wo, u",
            "LOBES_SAMPLE_LOST",
        ),
        ("float material_pdf(uint id, float coverage, vec3 wo, vec3 wi)", "pdf", "wo, wi", "0.0"),
    ];
    s.push_str(
        "\n// f (material_eval), the importance sample (material_sample) and its density (material_pdf)\n\
         // of material `id`; for fake fur, a coverage >= 0 replaces the outer hair layer's (textured\n\
         // hair sizes, scene.rs FurMaps::layer).\n",
    );
    for (signature, what, args, none) in functions {
        let _ = writeln!(s, "{signature} {{");
        for (i, (_, m)) in literals.iter().enumerate() {
            let model = m.info().name;
            let call = if let Material::Fakefur(_) = m {
                format!(
                    "Fakefur m = M{i};\n        if (coverage >= 0.0) {{\n            m.hair[0].coverage = coverage;\n        }}\n        \
                     return fakefur_{what}(m, {args});"
                )
            } else {
                format!("return {model}_{what}(M{i}, {args});")
            };
            let _ = writeln!(s, "    if (id == {i}u) {{\n        {call}\n    }}");
        }
        let _ = writeln!(s, "    return {none};\n}}");
    }
    (s, index)
}

fn glsl_vec3(v: Vec3) -> String {
    use lobes::glsl::float_literal as fl;
    format!("vec3({}, {}, {})", fl(v.x), fl(v.y), fl(v.z))
}

/// The camera's position and the unnormalised ray direction's terms, `forward + right (2x - 1) +
/// up (1 - 2y)`, recovered from its rays (the camera keeps them private): the centre ray is the
/// unit `forward`, and the ray through the middle of the right (top) edge is along
/// `forward + right` (`forward + up`), with `right` and `up` perpendicular to `forward`.
fn camera_terms(scene: &Scene) -> [Vec3; 4] {
    let c = scene.camera.ray(0.5, 0.5);
    let f = c.d;
    let r = scene.camera.ray(1.0, 0.5).d;
    let u = scene.camera.ray(0.5, 0.0).d;
    [c.o, f, r / r.dot(f) - f, u / u.dot(f) - f]
}

impl Gpu {
    /// Checks, packs, uploads and compiles `scene` (see the module documentation).
    pub fn prepare_scene(&self, scene: &Scene) -> Result<GpuScene, GpuError> {
        check_scene(scene)?;
        let instances = scene.geometry.instances();
        let torus = instances.iter().zip(&scene.objects).find(|(i, _)| matches!(i.shape, Shape::Torus { .. }));
        if let Some((_, object)) = torus
            && !self.has_f64()
        {
            return Err(GpuError::Unsupported {
                what: format!(
                    "the torus of shape \"{}\" on {}: its intersection needs 64-bit floats, which this adapter lacks; \
                     use a mesh instead",
                    object.name,
                    self.adapter_name()
                ),
            });
        }
        let n_inst = instances.len() as u32;
        let mut p = Packer { words: Vec::new(), textures: HashMap::new() };
        let (materials, material_index) = material_source(scene);

        // Meshes, once each.
        let mut meshes: Vec<&Arc<MeshAccel>> = Vec::new();
        let mut mesh_of = vec![0u32; instances.len()];
        for (i, inst) in instances.iter().enumerate() {
            if let Shape::Mesh(m) = &inst.shape {
                mesh_of[i] = match meshes.iter().position(|o| Arc::ptr_eq(o, m)) {
                    Some(k) => k as u32,
                    None => {
                        meshes.push(m);
                        meshes.len() as u32 - 1
                    }
                };
            }
        }
        let off_meshes = p.at();
        p.pad_to(off_meshes, MESH_WORDS * meshes.len() as u32);
        for (k, accel) in meshes.iter().enumerate() {
            let mesh = accel.mesh();
            let corners: Vec<[Vec3; 3]> = mesh.indices.iter().map(|t| t.map(|i| mesh.positions[i as usize])).collect();
            let (nodes, order) = accel.bvh();
            let node_at = p.at();
            for n in nodes {
                p.v3(n.min);
                p.words.push(n.first);
                p.v3(n.max);
                p.words.push(n.count);
            }
            let tri_at = p.at();
            for &t in order {
                for c in corners[t as usize] {
                    p.v3(c);
                }
                p.words.extend(mesh.indices[t as usize]);
            }
            let attribute = |p: &mut Packer, values: Option<Vec<f32>>| match values {
                Some(v) => {
                    let at = p.at();
                    p.words.extend(v.into_iter().map(f32::to_bits));
                    at
                }
                None => NONE,
            };
            let normals =
                attribute(&mut p, mesh.normals.as_ref().map(|n| n.iter().flat_map(|v| v.to_array()).collect()));
            let uvs = attribute(&mut p, mesh.uvs.as_ref().map(|n| n.iter().flat_map(|v| v.to_array()).collect()));
            let tangents =
                attribute(&mut p, mesh.tangents.as_ref().map(|n| n.iter().flat_map(|v| v.to_array()).collect()));
            let rec = (off_meshes + MESH_WORDS * k as u32) as usize;
            p.words[rec..rec + 5].copy_from_slice(&[node_at, tri_at, normals, uvs, tangents]);
        }

        // Instances, their tangent fields and fur records (filled after the fixed-size tables).
        let off_inst = p.at();
        p.pad_to(off_inst, INST_WORDS * n_inst);
        let off_fields = p.at();
        p.pad_to(off_fields, FIELD_WORDS * n_inst);
        for (i, (inst, object)) in instances.iter().zip(&scene.objects).enumerate() {
            let (kind, a, b) = match inst.shape {
                Shape::Sphere { radius } => (0, radius, 0.0),
                Shape::Disc { radius } => (1, radius, 0.0),
                Shape::Quad { width, height } => (2, width, height),
                Shape::Cylinder { radius, height } => (3, radius, height),
                Shape::Mesh(_) => (4, 0.0, 0.0),
                Shape::Torus { major, minor } => (5, major, minor),
            };
            let fur = match (&object.fur, &object.material) {
                (Some(maps), Material::Fakefur(_)) => {
                    let recs =
                        [&maps.density, &maps.hair_length, &maps.radius_base, &maps.radius_top].map(|s| p.scalar(s));
                    let at = p.at();
                    recs.iter().for_each(|r| p.words.extend(r));
                    at
                }
                _ => NONE,
            };
            let to_world = inst.to_world;
            let to_object = to_world.inverse();
            let normal = to_object.matrix3.transpose();
            let mirrors = to_world.matrix3.determinant() < 0.0;
            let m = to_world.matrix3;
            let row_sum = (m.x_axis.abs() + m.y_axis.abs() + m.z_axis.abs()).max_element();
            let bounds = inst.world_bounds();
            let mut rec = Packer { words: Vec::with_capacity(INST_WORDS as usize), textures: HashMap::new() };
            let emitter = object.emitter.unwrap_or(NONE);
            rec.words.extend([
                kind,
                mesh_of[i],
                a.to_bits(),
                b.to_bits(),
                mirrors as u32,
                material_index[i],
                emitter,
                fur,
            ]);
            rec.affine(&to_world);
            rec.affine(&to_object);
            for c in [normal.x_axis, normal.y_axis, normal.z_axis] {
                rec.v3(c.into());
            }
            rec.f(row_sum);
            rec.v3(bounds.min.into());
            rec.v3(bounds.max.into());
            let at = (off_inst + INST_WORDS * i as u32) as usize;
            p.words[at..at + rec.words.len()].copy_from_slice(&rec.words);

            let field = &object.tangent;
            let mut f = [0u32; FIELD_WORDS as usize];
            let put3 = |f: &mut [u32], k: usize, v: Vec3| f[k..k + 3].copy_from_slice(&v.to_array().map(f32::to_bits));
            match &field.source {
                TangentSource::Uv => f[0] = 0,
                TangentSource::Mikktspace => f[0] = 1,
                TangentSource::Radial { axis, centre } | TangentSource::Concentric { axis, centre } => {
                    f[0] = if matches!(field.source, TangentSource::Radial { .. }) { 2 } else { 3 };
                    put3(&mut f, 2, axis.normalize_or_zero());
                    put3(&mut f, 5, *centre);
                }
                TangentSource::Axis(d) => {
                    f[0] = 4;
                    put3(&mut f, 2, *d);
                }
                TangentSource::Map(tex) => {
                    f[0] = 5;
                    f[1] = p.texture(tex);
                }
            }
            match &field.rotation {
                Rotation::None => f[8] = 0,
                Rotation::Constant(a) => {
                    f[8] = 1;
                    f[9] = a.to_bits();
                }
                Rotation::Map { tex, channel, scale_degrees } => {
                    f[8] = 2;
                    f[10] = p.texture(tex);
                    f[11] = channel.index() as u32;
                    f[12] = scale_degrees.to_bits();
                }
            }
            let at = (off_fields + FIELD_WORDS * i as u32) as usize;
            p.words[at..at + FIELD_WORDS as usize].copy_from_slice(&f);
        }

        let off_lights = p.at();
        for light in &scene.lights {
            let start = p.at();
            match *light {
                Light::Point { position, intensity } => {
                    p.words.push(0);
                    p.v3(position);
                    p.v3(intensity);
                }
                Light::Directional { direction, irradiance } => {
                    p.words.push(1);
                    p.v3(direction);
                    p.v3(irradiance);
                }
                Light::Quad { corner, edge_u, edge_v, radiance, two_sided, .. } => {
                    p.words.push(2);
                    [corner, edge_u, edge_v, radiance].into_iter().for_each(|v| p.v3(v));
                    p.words.push(two_sided as u32);
                }
            }
            p.pad_to(start, LIGHT_WORDS);
        }

        let (mut env_consts, mut off_env) = (String::new(), [0u32; 3]);
        if let Some(env) = &scene.environment {
            let (w, h) = (env.width(), env.height());
            let (texels, row_alias, patch_alias) = env.sampling_tables();
            off_env[0] = p.at();
            texels.iter().flatten().for_each(|&x| p.f(x));
            off_env[1] = p.at();
            for (threshold, row) in row_alias {
                p.f(threshold);
                p.words.push(row);
            }
            off_env[2] = p.at();
            for (threshold, column) in patch_alias {
                p.f(threshold);
                p.words.push(column);
            }
            let r = (env.rotation_deg() as f64).to_radians();
            use lobes::glsl::float_literal as fl;
            env_consts = format!(
                "const uint ENV_W = {w}u;\nconst uint ENV_H = {h}u;\nconst float ENV_COS = {};\nconst float ENV_SIN = {};\n\
                 const float ENV_SCALE = {};\n",
                fl(r.cos() as f32),
                fl(r.sin() as f32),
                fl(env.scale())
            );
        } else {
            env_consts.push_str(
                "const uint ENV_W = 2u;\nconst uint ENV_H = 2u;\nconst float ENV_COS = 1.0;\nconst float ENV_SIN = 0.0;\n\
                 const float ENV_SCALE = 0.0;\n",
            );
        }
        if p.words.is_empty() {
            // An empty storage binding is invalid; one unused word keeps it legal.
            p.words.push(0);
        }

        let [cam_o, cam_f, cam_r, cam_u] = camera_terms(scene);
        let (gaussian, stddev) = match scene.film.filter {
            Filter::Box => (false, 0.5),
            Filter::Gaussian { stddev } => (true, stddev),
        };
        use lobes::glsl::float_literal as fl;
        let header = format!(
            "const uint FILM_W = {}u;\nconst uint FILM_H = {}u;\nconst uint N_INST = {n_inst}u;\nconst uint N_LIGHTS = {}u;\n\
             const bool HAS_ENV = {};\nconst uint MAX_DEPTH = {}u;\nconst bool HAS_EMITTERS = {};\nconst uint OFF_MESHES = {off_meshes}u;\nconst uint OFF_INST = {off_inst}u;\n\
             const uint OFF_FIELDS = {off_fields}u;\nconst uint OFF_LIGHTS = {off_lights}u;\n\
             const uint OFF_ENV_TEX = {}u;\nconst uint OFF_ENV_ROWS = {}u;\nconst uint OFF_ENV_ALIAS = {}u;\n\
             {env_consts}const uint INST_WORDS = {INST_WORDS}u;\n\
             const uint INST_TO_WORLD = {INST_TO_WORLD}u;\nconst uint INST_TO_OBJECT = {INST_TO_OBJECT}u;\n\
             const uint INST_NORMAL = {INST_NORMAL}u;\nconst uint INST_ROW_SUM = {INST_ROW_SUM}u;\n\
             const uint INST_BOUNDS = {INST_BOUNDS}u;\nconst uint MESH_WORDS = {MESH_WORDS}u;\n\
             const uint FIELD_WORDS = {FIELD_WORDS}u;\nconst uint LIGHT_WORDS = {LIGHT_WORDS}u;\n\
             const uint BVH_STACK = {}u;\nconst bool FILTER_GAUSSIAN = {gaussian};\nconst float FILTER_STDDEV = {};\n\
             const vec3 CAM_POSITION = {};\nconst vec3 CAM_FORWARD = {};\nconst vec3 CAM_RIGHT = {};\n\
             const vec3 CAM_UP = {};\nconst bool SAMPLER_SOBOL = {};\n",
            scene.film.width,
            scene.film.height,
            scene.lights.len(),
            scene.environment.is_some(),
            scene.integrator.max_depth(),
            scene.lights.iter().any(|l| matches!(l, Light::Quad { .. })),
            off_env[0],
            off_env[1],
            off_env[2],
            lobes_render::geometry::BVH_STACK,
            fl(stddev),
            glsl_vec3(cam_o),
            glsl_vec3(cam_f),
            glsl_vec3(cam_r),
            glsl_vec3(cam_u),
            scene.sampler == Sampler::Sobol,
        );
        let library = lobes::glsl::shared_source(&scene.objects.iter().map(|o| &o.material).collect::<Vec<_>>());
        let seed_consts = "layout(std140, set = 0, binding = 4) uniform Seed { uint SEED_LO; uint SEED_HI; };\n";
        let torus_source = if torus.is_some() { format!("#define LOBES_TORUS\n{TORUS_GLSL}\n") } else { String::new() };
        let source = format!(
            "#version 450\n// Generated by lobes-gpu for one scene (crates/lobes-gpu/src/render.rs).\n{library}\n\
             {header}{seed_consts}{materials}\n{torus_source}{WORDS_GLSL}\n{environment}\n{SAMPLER_GLSL}\n{INTEGRATOR_GLSL}",
            environment = lobes::glsl::ENVIRONMENT
        );
        self.upload_scene(scene, &source, p.words)
    }

    fn upload_scene(&self, scene: &Scene, source: &str, words: Vec<u32>) -> Result<GpuScene, GpuError> {
        let scene_bytes = words.len() as u64 * 4;
        let limits = self.device.limits();
        let binding = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
        let pixels = scene.film.width as u64 * scene.film.height as u64;
        for (what, bytes) in [("scene data", scene_bytes), ("image accumulator", pixels * 16)] {
            if bytes > binding {
                return Err(GpuError::Run {
                    what: "upload",
                    adapter: self.adapter_name(),
                    message: format!("the {what} takes {bytes} bytes; this device binds at most {binding}"),
                });
            }
        }
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        use wgpu::BufferBindingType as B;
        let layout = self.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lobes-gpu scene"),
            entries: &[
                entry(0, B::Storage { read_only: true }),
                entry(1, B::Storage { read_only: false }),
                entry(2, B::Storage { read_only: false }),
                entry(3, B::Uniform),
                entry(4, B::Uniform),
            ],
        });
        let pipeline_layout = self.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lobes-gpu scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let t = Instant::now();
        let pipeline = self.compile("scene renderer", source, &pipeline_layout)?;
        let compile_s = t.elapsed().as_secs_f64();

        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        use wgpu::BufferUsages as U;
        let buffer = |label, size, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let words_buf = buffer("lobes-gpu scene words", scene_bytes, U::STORAGE | U::COPY_DST);
        let accum = buffer("lobes-gpu accumulator", pixels * 16, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let stats = buffer("lobes-gpu stats", pixels * 8, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(self.run_error("buffer allocation", &e));
        }
        self.queue.write_buffer(&words_buf, 0, bytemuck::cast_slice(&words));
        Ok(GpuScene {
            pipeline,
            layout,
            words: words_buf,
            accum,
            stats,
            width: scene.film.width,
            height: scene.film.height,
            compile_s,
            scene_bytes,
        })
    }

    /// Renders `scene` as [`GpuScene::render`] does, after [`Gpu::prepare_scene`].
    pub fn render(
        &self,
        scene: &Scene,
        progress: &dyn Fn(u64, u64),
        cancel: &AtomicBool,
    ) -> Result<GpuRendered, GpuError> {
        self.prepare_scene(scene)?.render(self, scene.spp, scene.seed, progress, cancel)
    }
}

impl GpuScene {
    /// Renders with `spp` samples per pixel and `seed`; `progress(samples_done, samples_total)`
    /// is called after each dispatch. Setting `cancel` stops at the next dispatch with
    /// [`GpuError::Cancelled`].
    pub fn render(
        &self,
        gpu: &Gpu,
        spp: u32,
        seed: u64,
        progress: &dyn Fn(u64, u64),
        cancel: &AtomicBool,
    ) -> Result<GpuRendered, GpuError> {
        let (w, h) = (self.width, self.height);
        let pixels = w as u64 * h as u64;
        let total = pixels * spp as u64;
        let bind = self.start(gpu, seed);
        // Samples per second, first guessed low so that the first dispatch is short, then
        // measured on each dispatch.
        let mut rate = 1e5f64;
        let (mut done_spp, mut dispatches) = (0u32, 0u32);
        while done_spp < spp {
            let target = (rate * TARGET_DISPATCH_S).max(1.0);
            // Several samples of the whole image, or one sample of a band of rows whose height
            // follows the rate measured on the band before.
            let k =
                if target >= pixels as f64 { ((target / pixels as f64) as u32).clamp(1, spp - done_spp) } else { 1 };
            let mut row = 0;
            while row < h {
                if cancel.load(Ordering::Relaxed) {
                    return Err(GpuError::Cancelled);
                }
                let band = if k > 1 { h } else { ((rate * TARGET_DISPATCH_S / w as f64) as u32).max(1) };
                let rows = band.min(h - row);
                let t = Instant::now();
                self.dispatch(gpu, &bind, done_spp, k, row, rows)?;
                let dt = t.elapsed().as_secs_f64().max(1e-6);
                rate = (w as u64 * rows as u64 * k as u64) as f64 / dt;
                dispatches += 1;
                row += rows;
                progress(done_spp as u64 * pixels + (row as u64 * w as u64) * k as u64, total);
            }
            done_spp += k;
        }
        let (accum, stats) = self.read(gpu)?;
        let pixels = accum
            .chunks_exact(4)
            .map(|a| if a[3] > 0.0 { Vec3::new(a[0], a[1], a[2]) / a[3] } else { Vec3::ZERO })
            .collect();
        Ok(GpuRendered {
            image: Image { width: w, height: h, pixels },
            bad_samples: stats[0],
            tangent_fallbacks: stats[1],
            samples: total,
            dispatches,
        })
    }

    /// Seconds for one frame of one sample per pixel, after clearing (no read-back): what
    /// `lobes bench --gpu` times.
    pub fn frame(&self, gpu: &Gpu, seed: u64) -> Result<f64, GpuError> {
        let bind = self.start(gpu, seed);
        let t = Instant::now();
        self.dispatch(gpu, &bind, 0, 1, 0, self.height)?;
        Ok(t.elapsed().as_secs_f64())
    }

    /// Clears the accumulators and binds the buffers with a fresh pass and seed block.
    fn start(&self, gpu: &Gpu, seed: u64) -> (wgpu::BindGroup, wgpu::Buffer) {
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("clear") });
        encoder.clear_buffer(&self.accum, 0, None);
        encoder.clear_buffer(&self.stats, 0, None);
        gpu.queue.submit([encoder.finish()]);
        use wgpu::BufferUsages as U;
        let uniform = |label| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 16,
                usage: U::UNIFORM | U::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let pass = uniform("lobes-gpu pass");
        let seed_buf = uniform("lobes-gpu seed");
        gpu.queue.write_buffer(&seed_buf, 0, bytemuck::cast_slice(&[seed as u32, (seed >> 32) as u32, 0, 0]));
        let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lobes-gpu scene"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: self.words.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: self.accum.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: self.stats.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: pass.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: seed_buf.as_entire_binding() },
            ],
        });
        (group, pass)
    }

    /// One dispatch of samples `start .. start + count` over rows `row .. row + rows`, waited for.
    fn dispatch(
        &self,
        gpu: &Gpu,
        bind: &(wgpu::BindGroup, wgpu::Buffer),
        start: u32,
        count: u32,
        row: u32,
        rows: u32,
    ) -> Result<(), GpuError> {
        gpu.queue.write_buffer(&bind.1, 0, bytemuck::cast_slice(&[start, count, row, rows]));
        let mut encoder =
            gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("lobes-gpu render") });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("lobes-gpu render"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind.0, &[]);
            pass.dispatch_workgroups(self.width.div_ceil(TILE), rows.div_ceil(TILE), 1);
        }
        gpu.queue.submit([encoder.finish()]);
        gpu.wait("render dispatch")
    }

    /// The accumulator (RGB sum, count per pixel) and the stats counters summed over the pixels.
    fn read(&self, gpu: &Gpu) -> Result<(Vec<f32>, [u64; 2]), GpuError> {
        let size = self.accum.size() + self.stats.size();
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lobes-gpu image read-back"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("read") });
        encoder.copy_buffer_to_buffer(&self.accum, 0, &readback, 0, self.accum.size());
        encoder.copy_buffer_to_buffer(&self.stats, 0, &readback, self.accum.size(), self.stats.size());
        gpu.queue.submit([encoder.finish()]);
        let bytes = gpu.map_read(&readback, size)?;
        let floats: &[f32] = bytemuck::cast_slice(&bytes[..self.accum.size() as usize]);
        let counts: &[u32] = bytemuck::cast_slice(&bytes[self.accum.size() as usize..]);
        let mut stats = [0u64; 2];
        for c in counts.chunks_exact(2) {
            stats[0] += u64::from(c[0]);
            stats[1] += u64::from(c[1]);
        }
        Ok((floats.to_vec(), stats))
    }
}

impl Gpu {
    /// Compiles `source` against `layout`, reporting translation and validation errors.
    pub(crate) fn compile(
        &self,
        label: &str,
        source: &str,
        layout: &wgpu::PipelineLayout,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Glsl {
                shader: source.into(),
                stage: wgpu::naga::ShaderStage::Compute,
                defines: &[],
            },
        });
        let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader {
                label: label.into(),
                adapter: self.adapter_name(),
                message: error_text(&e),
            });
        }
        Ok(pipeline)
    }

    /// Waits for `buffer`'s first `size` bytes to map and copies them out.
    pub(crate) fn map_read(&self, buffer: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, GpuError> {
        let slice = buffer.slice(..size);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver lives until the result arrives below; a failed send cannot happen.
            let _ = tx.send(r);
        });
        self.wait("read-back")?;
        let err = |message: String| GpuError::Run { what: "read-back", adapter: self.adapter_name(), message };
        rx.recv().map_err(|e| err(e.to_string()))?.map_err(|e| err(e.to_string()))?;
        let bytes = slice.get_mapped_range().to_vec();
        buffer.unmap();
        Ok(bytes)
    }
}
