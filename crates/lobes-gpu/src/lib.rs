//! lobes-gpu: the lobes models on the GPU through wgpu.
//!
//! [`Gpu`] opens a headless device (any backend wgpu finds: a Vulkan GPU, Metal, D3D12, or Mesa's
//! lavapipe software Vulkan driver, which `scripts/setup.sh` installs) and evaluates a material on
//! N direction pairs with a GLSL 4.50 compute shader: the model's shader library
//! (`lobes::glsl::material_source`), the material's parameters as a GLSL constant
//! (`lobes::glsl::struct_literal`) and one `<model>_eval` call per pair (`lobes::glsl::eval_call`).
//! The pairs travel as rows of six `f32` (wi xyz, then wo xyz, local frame; the rows of
//! `lobes eval --dirs`) and come back as rows of three (f per RGB channel, without the cosine).
//!
//! Pipelines are cached per shader text, so evaluating the same material again skips the shader
//! compile. Batches larger than the device's buffer or dispatch limits are split.
//! `tests/agreement.rs` checks the results against the CPU batch evaluator.
//!
//! [`Gpu::prepare_scene`] and [`Gpu::render`] (module [`render`]) render a `lobes-render` scene
//! on the device; `tests/render_agreement.rs` checks the images against the CPU renderer's.

pub mod render;

pub use render::{GpuRendered, GpuScene, check_scene};

use glam::Vec3;
use lobes::Material;
use lobes::bsdf::Sample;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Invocations per workgroup (one pair each): a multiple of every vendor's SIMD width.
pub const WORKGROUP_SIZE: u32 = 64;
/// `f32`s per input row: wi xyz, wo xyz.
const ROW_IN: usize = 6;
/// `f32`s per output row: f r g b.
const ROW_OUT: usize = 3;
/// Pairs per dispatch unless [`Gpu::with_max_batch`] says otherwise: 192 MiB of buffers, so a
/// large batch does not need the whole device memory at once, and large enough that the split costs
/// nothing measurable.
pub const DEFAULT_MAX_BATCH: usize = 1 << 22;
/// Bytes of one pair in the input and output buffers.
const BYTES_IN: u64 = (ROW_IN * 4) as u64;
const BYTES_OUT: u64 = (ROW_OUT * 4) as u64;

/// What can go wrong on the GPU path.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found ({reason}); install a Vulkan driver — on Debian/Ubuntu scripts/setup.sh \
         installs Mesa's lavapipe software Vulkan (package mesa-vulkan-drivers) — or pick a backend \
         with WGPU_BACKEND=vulkan|metal|dx12"
    )]
    NoAdapter { reason: String },
    #[error("cannot open a device on the GPU adapter {adapter}: {message}")]
    Device { adapter: String, message: String },
    #[error("this {model} material has no GLSL form: {reason}")]
    NoShader { model: String, reason: String },
    #[error("the compute shader for {label} does not compile on {adapter}: {message}")]
    Shader { label: String, adapter: String, message: String },
    #[error("wi has {wi} directions but wo has {wo}; they must pair up")]
    Length { wi: usize, wo: usize },
    #[error("pair {index}: {which} = {value} is not a finite direction")]
    Direction { index: usize, which: &'static str, value: Vec3 },
    #[error("{label} gave the non-finite value {value} at pair {index} on {adapter} (a shader bug)")]
    NonFinite { label: String, adapter: String, index: usize, value: Vec3 },
    #[error("GPU {what} failed on {adapter}: {message}")]
    Run { what: &'static str, adapter: String, message: String },
    #[error("the GPU renderer does not support {what}; render this scene on the CPU (without --gpu)")]
    Unsupported { what: String },
    #[error("the render was cancelled")]
    Cancelled,
}

/// A headless GPU device with the pipelines compiled on it so far.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    /// The most pairs one dispatch can take on this device ([`batch_limit`]).
    limit: usize,
    /// Pairs per dispatch: [`DEFAULT_MAX_BATCH`] or what [`Gpu::with_max_batch`] set, within `limit`.
    max_batch: usize,
    /// Compiled pipelines by shader text.
    pipelines: Mutex<HashMap<String, Arc<wgpu::ComputePipeline>>>,
}

/// Throughput of one material on the GPU (see [`Gpu::bench_eval`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpuBench {
    /// Pairs per run.
    pub pairs: usize,
    /// Seconds to build the pipeline (shader translation and driver compile); about 0 when this
    /// [`Gpu`] had built it already.
    pub compile_s: f64,
    /// Median evaluations per second of the kernel alone: directions already on the device,
    /// dispatch to completion, no transfers.
    pub kernel_evals_per_s: f64,
    /// Median evaluations per second of [`Gpu::eval`]: upload, dispatch, read-back, checks.
    pub end_to_end_evals_per_s: f64,
}

/// The largest batch the limits allow: whole input rows within one storage binding and one
/// buffer, one row of workgroups, and a count that fits the shader's `uint`.
fn batch_limit(l: &wgpu::Limits) -> usize {
    let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
    let by_buffer = binding / BYTES_IN;
    let by_dispatch = u64::from(l.max_compute_workgroups_per_dimension) * u64::from(WORKGROUP_SIZE);
    let pairs = by_buffer.min(by_dispatch).min(u64::from(u32::MAX));
    usize::try_from(pairs).unwrap_or(usize::MAX)
}

/// The GLSL 4.50 compute shader that evaluates `expression` (GLSL of type `vec3` in `wi` and `wo`,
/// and `pass_index`, a number the dispatch sets: one shader can give several results of the same
/// work, one per dispatch) on every pair, after `globals` (the model library and the material
/// constant).
pub fn compute_shader(globals: &str, expression: &str) -> String {
    format!(
        "#version 450
// Generated by lobes-gpu: one invocation per direction pair.
layout(local_size_x = {WORKGROUP_SIZE}) in;

{globals}

// Rows of six floats (wi xyz, wo xyz) in, rows of three (f rgb) out.
layout(std430, set = 0, binding = 0) readonly buffer Pairs {{ float pairs[]; }};
layout(std430, set = 0, binding = 1) buffer Values {{ float values[]; }};
layout(std140, set = 0, binding = 2) uniform Batch {{ uint count; uint pass_index; }};

void main() {{
    uint k = gl_GlobalInvocationID.x;
    if (k >= count) {{
        return;
    }}
    uint a = {ROW_IN}u * k;
    vec3 wi = vec3(pairs[a], pairs[a + 1u], pairs[a + 2u]);
    vec3 wo = vec3(pairs[a + 3u], pairs[a + 4u], pairs[a + 5u]);
    vec3 f = {expression};
    uint b = {ROW_OUT}u * k;
    values[b] = f.x;
    values[b + 1u] = f.y;
    values[b + 2u] = f.z;
}}
"
    )
}

/// The device buffers of one evaluation, sized for `capacity` pairs.
struct Buffers {
    capacity: usize,
    input: wgpu::Buffer,
    output: wgpu::Buffer,
    readback: wgpu::Buffer,
    params: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl Gpu {
    /// Opens the first adapter wgpu offers (honouring `WGPU_BACKEND`, `WGPU_ADAPTER_NAME` and
    /// `WGPU_POWER_PREF`) with its own limits, so batches can be as large as it allows.
    pub fn new() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env().unwrap_or(wgpu::PowerPreference::HighPerformance),
            force_fallback_adapter: false,
            compatible_surface: None,
        };
        let adapter = pollster::block_on(instance.request_adapter(&options))
            .map_err(|e| GpuError::NoAdapter { reason: e.to_string() })?;
        let info = adapter.get_info();
        let desc = wgpu::DeviceDescriptor {
            label: Some("lobes-gpu"),
            // 64-bit floats where the adapter has them: the renderer's torus needs them.
            required_features: adapter.features() & wgpu::Features::SHADER_F64,
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&desc))
            .map_err(|e| GpuError::Device { adapter: info.name.clone(), message: e.to_string() })?;
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lobes-gpu pairs"),
            entries: &[
                storage(0, true),
                storage(1, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lobes-gpu"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let limit = batch_limit(&device.limits());
        Ok(Gpu {
            device,
            queue,
            info,
            layout,
            pipeline_layout,
            limit,
            max_batch: DEFAULT_MAX_BATCH.min(limit),
            pipelines: Mutex::new(HashMap::new()),
        })
    }

    /// The adapter's name and backend, e.g. "llvmpipe (LLVM 19.1.7, 256 bits) (Vulkan)".
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.info.name, self.info.backend)
    }

    /// Whether the device has 64-bit floats (wgpu's `SHADER_F64`), which the renderer's torus
    /// needs.
    pub fn has_f64(&self) -> bool {
        self.device.features().contains(wgpu::Features::SHADER_F64)
    }

    /// The adapter's full description (vendor, device type, driver).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// The most pairs one dispatch takes; larger batches are split into dispatches of this size.
    pub fn max_batch(&self) -> usize {
        self.max_batch
    }

    /// The most pairs one dispatch could take on this device (its buffer and dispatch limits).
    pub fn batch_limit(&self) -> usize {
        self.limit
    }

    /// Sets the pairs per dispatch to `pairs`, within 1 and [`Gpu::batch_limit`]: the device memory
    /// one evaluation holds is 48 bytes per pair of a dispatch (input, output and read-back rows).
    pub fn with_max_batch(mut self, pairs: usize) -> Gpu {
        self.max_batch = pairs.clamp(1, self.limit);
        self
    }

    /// f(wi[k], wo[k]) for every k, per RGB channel, without the cosine: what
    /// `lobes::batch::eval_batch` computes on the CPU. Directions are unit vectors in the local
    /// frame (see `lobes::bsdf`); non-finite ones are an error naming the pair.
    pub fn eval(&self, material: &Material, wi: &[Vec3], wo: &[Vec3]) -> Result<Vec<Vec3>, GpuError> {
        let (label, pipeline) = self.material_pipeline(material)?;
        self.run(&label, &pipeline, wi, wo)
    }

    /// As [`Gpu::eval`] for any GLSL: `globals` (functions, structs, constants) and `expression`,
    /// of type `vec3`, in the pair's `vec3 wi` and `vec3 wo`. `label` names it in errors.
    pub fn eval_glsl(
        &self,
        label: &str,
        globals: &str,
        expression: &str,
        wi: &[Vec3],
        wo: &[Vec3],
    ) -> Result<Vec<Vec3>, GpuError> {
        let pipeline = self.pipeline(label, &compute_shader(globals, expression))?;
        self.run(label, &pipeline, wi, wo)
    }

    /// Throughput of `material` on the pairs (`wi[k]`, `wo[k]`): the median of `runs` timed runs
    /// after one warm-up, for the kernel alone and for [`Gpu::eval`] as a whole. The kernel runs
    /// keep every chunk of the batch on the device at once (48 bytes per pair).
    pub fn bench_eval(&self, material: &Material, wi: &[Vec3], wo: &[Vec3], runs: usize) -> Result<GpuBench, GpuError> {
        check_pairs(wi, wo)?;
        let runs = runs.max(1);
        let t = Instant::now();
        let (label, pipeline) = self.material_pipeline(material)?;
        let compile_s = t.elapsed().as_secs_f64();
        let n = wi.len();
        let median = |mut rates: Vec<f64>| {
            rates.sort_by(f64::total_cmp);
            rates[rates.len() / 2]
        };
        // Kernel alone: upload every chunk once, then time dispatches of the whole batch.
        let chunks: Vec<(usize, Buffers)> = (0..n)
            .step_by(self.max_batch.max(1))
            .map(|start| {
                let len = self.max_batch.min(n - start);
                let b = self.buffers(len)?;
                self.upload(&b, &wi[start..start + len], &wo[start..start + len], 0);
                Ok((len, b))
            })
            .collect::<Result<_, GpuError>>()?;
        let mut kernel = Vec::with_capacity(runs);
        for r in 0..=runs {
            let t = Instant::now();
            for (len, b) in &chunks {
                self.dispatch(&pipeline, b, *len, false);
            }
            self.wait("dispatch")?;
            if r > 0 {
                kernel.push(n as f64 / t.elapsed().as_secs_f64());
            }
        }
        drop(chunks);
        let mut whole = Vec::with_capacity(runs);
        for r in 0..=runs {
            let t = Instant::now();
            self.run(&label, &pipeline, wi, wo)?;
            if r > 0 {
                whole.push(n as f64 / t.elapsed().as_secs_f64());
            }
        }
        Ok(GpuBench { pairs: n, compile_s, kernel_evals_per_s: median(kernel), end_to_end_evals_per_s: median(whole) })
    }

    /// The material's label (model name) and pipeline.
    fn material_pipeline(&self, material: &Material) -> Result<(String, Arc<wgpu::ComputePipeline>), GpuError> {
        let model = material.info().name;
        let source = compute_shader(&material_globals(material)?, &lobes::glsl::eval_call(material));
        Ok((model.to_string(), self.pipeline(model, &source)?))
    }

    /// Importance samples of `material` drawn by the GLSL library's `<model>_sample`: for each k,
    /// the sample for the outgoing `wo[k]` (local frame, unit) and the uniform numbers `u[k]` in
    /// [0, 1)^3, `None` where it is lost. What `lobes::Bsdf::sample` draws on the CPU, by the same
    /// scheme (`docs/sampling.md`); `tests/sampling.rs` checks the two against each other.
    pub fn sample(&self, material: &Material, wo: &[Vec3], u: &[Vec3]) -> Result<Vec<Option<Sample>>, GpuError> {
        let model = material.info().name;
        // One shader, three passes over the same draws (it returns a vec3 per pair); the sampler
        // is called once in it, since every call site inlines a copy for the driver to compile.
        let globals = format!(
            "{}
// Draws once and gives one part of the sample: 0 the direction, 1 the weight, 2 (pdf, 1, 0)
// (zeros for a lost draw).
vec3 lobes_draw(vec3 wo, vec3 u, uint part) {{
    LobesSample s = {};
    if (!s.valid) {{
        return vec3(0.0);
    }}
    return part == 0u ? s.wi : (part == 1u ? s.weight : vec3(s.pdf, 1.0, 0.0));
}}
",
            material_globals(material)?,
            lobes::glsl::sample_call(material)
        );
        let label = format!("{model} sampling");
        let pipeline = self.pipeline(&label, &compute_shader(&globals, "lobes_draw(wo, wi, pass_index)"))?;
        let [wi, weight, pdf] = [0, 1, 2].map(|pass| self.run_pass(&label, &pipeline, u, wo, pass));
        let (wi, weight, pdf) = (wi?, weight?, pdf?);
        Ok((0..wi.len())
            .map(|k| (pdf[k].y == 1.0).then_some(Sample { wi: wi[k], weight: weight[k], pdf: pdf[k].x }))
            .collect())
    }

    /// The sampling density of `material` by the GLSL library's `<model>_pdf`, in 1/sr: for each
    /// k, `pdf(wo[k], wi[k])` as `lobes::Bsdf::pdf` computes it on the CPU.
    pub fn pdf(&self, material: &Material, wo: &[Vec3], wi: &[Vec3]) -> Result<Vec<f32>, GpuError> {
        let label = format!("{} pdf", material.info().name);
        let expression = format!("vec3({}, 0.0, 0.0)", lobes::glsl::pdf_call(material));
        let pipeline = self.pipeline(&label, &compute_shader(&material_globals(material)?, &expression))?;
        Ok(self.run(&label, &pipeline, wi, wo)?.into_iter().map(|v| v.x).collect())
    }

    /// The pipeline for `source`, compiled on first use.
    fn pipeline(&self, label: &str, source: &str) -> Result<Arc<wgpu::ComputePipeline>, GpuError> {
        let mut cache = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = cache.get(source) {
            return Ok(p.clone());
        }
        let pipeline = self.compile(label, source, &self.pipeline_layout)?;
        let pipeline = Arc::new(pipeline);
        cache.insert(source.to_string(), pipeline.clone());
        Ok(pipeline)
    }

    /// Evaluates `pipeline` on the pairs, chunk by chunk, and checks the values are finite.
    fn run(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        wi: &[Vec3],
        wo: &[Vec3],
    ) -> Result<Vec<Vec3>, GpuError> {
        self.run_pass(label, pipeline, wi, wo, 0)
    }

    /// As [`Gpu::run`], with the shader's `pass_index` set to `pass`.
    fn run_pass(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        wi: &[Vec3],
        wo: &[Vec3],
        pass: u32,
    ) -> Result<Vec<Vec3>, GpuError> {
        check_pairs(wi, wo)?;
        let n = wi.len();
        let mut out = Vec::with_capacity(n);
        if n == 0 {
            return Ok(out);
        }
        let b = self.buffers(self.max_batch.min(n))?;
        for start in (0..n).step_by(b.capacity) {
            let len = b.capacity.min(n - start);
            self.upload(&b, &wi[start..start + len], &wo[start..start + len], pass);
            self.dispatch(pipeline, &b, len, true);
            self.read_back(&b, len, &mut out)?;
        }
        if let Some((index, &value)) = out.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(GpuError::NonFinite { label: label.into(), adapter: self.adapter_name(), index, value });
        }
        Ok(out)
    }

    /// Buffers and their bind group for `capacity` pairs.
    fn buffers(&self, capacity: usize) -> Result<Buffers, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let buffer = |label, size, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let cap = capacity as u64;
        use wgpu::BufferUsages as U;
        let input = buffer("lobes-gpu pairs", cap * BYTES_IN, U::STORAGE | U::COPY_DST);
        let output = buffer("lobes-gpu values", cap * BYTES_OUT, U::STORAGE | U::COPY_SRC);
        let readback = buffer("lobes-gpu read-back", cap * BYTES_OUT, U::MAP_READ | U::COPY_DST);
        // A std140 block of two uints occupies 16 bytes.
        let params = buffer("lobes-gpu batch", 16, U::UNIFORM | U::COPY_DST);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(self.run_error("buffer allocation", &e));
        }
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lobes-gpu"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: input.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: output.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: params.as_entire_binding() },
            ],
        });
        Ok(Buffers { capacity, input, output, readback, params, bind_group })
    }

    /// Writes the pairs as rows of six floats, their count and the pass index.
    fn upload(&self, b: &Buffers, wi: &[Vec3], wo: &[Vec3], pass: u32) {
        let rows: Vec<f32> = wi.iter().zip(wo).flat_map(|(i, o)| [i.x, i.y, i.z, o.x, o.y, o.z]).collect();
        self.queue.write_buffer(&b.input, 0, bytemuck::cast_slice(&rows));
        let count = u32::try_from(wi.len()).expect("batch_limit keeps a batch within u32");
        self.queue.write_buffer(&b.params, 0, bytemuck::cast_slice(&[count, pass, 0, 0]));
    }

    /// Submits one dispatch over `len` pairs (and the copy to the read-back buffer with `copy`).
    fn dispatch(&self, pipeline: &wgpu::ComputePipeline, b: &Buffers, len: usize, copy: bool) {
        let mut encoder =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("lobes-gpu eval") });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("lobes-gpu eval"),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &b.bind_group, &[]);
            pass.dispatch_workgroups((len as u32).div_ceil(WORKGROUP_SIZE), 1, 1);
        }
        if copy {
            encoder.copy_buffer_to_buffer(&b.output, 0, &b.readback, 0, len as u64 * BYTES_OUT);
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Blocks until the queue is idle.
    fn wait(&self, what: &'static str) -> Result<(), GpuError> {
        self.device.poll(wgpu::PollType::wait_indefinitely()).map(drop).map_err(|e| GpuError::Run {
            what,
            adapter: self.adapter_name(),
            message: e.to_string(),
        })
    }

    /// Maps the first `len` result rows and appends them to `out`.
    fn read_back(&self, b: &Buffers, len: usize, out: &mut Vec<Vec3>) -> Result<(), GpuError> {
        let slice = b.readback.slice(..len as u64 * BYTES_OUT);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver lives until the result arrives below; a failed send cannot happen.
            let _ = tx.send(r);
        });
        self.wait("read-back")?;
        let mapped = rx.recv().map_err(|e| GpuError::Run {
            what: "read-back",
            adapter: self.adapter_name(),
            message: e.to_string(),
        })?;
        mapped.map_err(|e| GpuError::Run {
            what: "read-back",
            adapter: self.adapter_name(),
            message: e.to_string(),
        })?;
        {
            let view = slice.get_mapped_range();
            let values: &[f32] = bytemuck::cast_slice(&view);
            out.extend(values.chunks_exact(ROW_OUT).map(|v| Vec3::new(v[0], v[1], v[2])));
        }
        b.readback.unmap();
        Ok(())
    }

    fn run_error(&self, what: &'static str, e: &wgpu::Error) -> GpuError {
        GpuError::Run { what, adapter: self.adapter_name(), message: error_text(e) }
    }
}

/// An error with its chain of sources (naga's diagnostics are in the sources).
fn error_text(e: &wgpu::Error) -> String {
    let mut text = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    text
}

/// The model's library and the material as the constant `M`: the globals of every shader that
/// evaluates or samples it (and of [`Gpu::eval_glsl`] shaders that call the model's functions on
/// `M`). Fails for a material [`lobes::glsl::check`] refuses.
pub fn material_globals(material: &Material) -> Result<String, GpuError> {
    let model = material.info().name;
    lobes::glsl::check(material).map_err(|e| GpuError::NoShader { model: model.into(), reason: e.to_string() })?;
    let library = lobes::glsl::material_source(material);
    Ok(format!(
        "{library}\nconst {} M = {};\n",
        lobes::glsl::struct_name(material),
        lobes::glsl::struct_literal(material)
    ))
}

/// Equal lengths and finite directions.
fn check_pairs(wi: &[Vec3], wo: &[Vec3]) -> Result<(), GpuError> {
    if wi.len() != wo.len() {
        return Err(GpuError::Length { wi: wi.len(), wo: wo.len() });
    }
    for (which, dirs) in [("wi", wi), ("wo", wo)] {
        if let Some((index, &value)) = dirs.iter().enumerate().find(|(_, d)| !d.is_finite()) {
            return Err(GpuError::Direction { index, which, value });
        }
    }
    Ok(())
}
