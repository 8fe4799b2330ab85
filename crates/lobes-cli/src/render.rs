//! `lobes render`: a scene file to an image, with a progress bar, on the CPU or (`--gpu`) on a
//! GPU through wgpu (`lobes_gpu::render`).

use anyhow::{Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lobes_render::sampler::Sampler;
use lobes_render::scene::{MAX_SPP, Scene};
use lobes_render::{render, scene_file};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The command's options beyond the scene file.
pub struct Args {
    pub scene: PathBuf,
    pub output: PathBuf,
    pub spp: Option<u32>,
    pub seed: Option<u64>,
    pub sampler: Option<Sampler>,
    pub threads: Option<usize>,
    pub exposure: Option<f32>,
    pub quiet: bool,
    /// Render on the GPU (lobes-gpu) instead of the CPU.
    pub gpu: bool,
}

pub fn run(a: &Args) -> Result<()> {
    check_output(&a.output)?;
    let mut scene = scene_file::load(&a.scene)?;
    if let Some(spp) = a.spp {
        check_spp(spp)?;
        scene.spp = spp;
    }
    if let Some(seed) = a.seed {
        scene.seed = seed;
    }
    if let Some(sampler) = a.sampler {
        scene.sampler = sampler;
    }
    if let Some(e) = a.exposure {
        if !(e.is_finite() && e.abs() <= 30.0) {
            bail!("--exposure must be in [-30, 30] stops, found {e}");
        }
        scene.film.exposure = e;
    }
    let (image, bad_samples, tangent_fallbacks) = if a.gpu {
        if a.threads.is_some() {
            bail!("--threads sets the CPU renderer's worker threads; it does not apply with --gpu");
        }
        let r = render_gpu(&scene, a.quiet)?;
        (r.image, r.bad_samples, r.tangent_fallbacks)
    } else {
        let pool = {
            let mut b = rayon::ThreadPoolBuilder::new();
            if let Some(n) = a.threads {
                if n == 0 || n > 4096 {
                    bail!("--threads must be in [1, 4096], found {n}");
                }
                b = b.num_threads(n);
            }
            b.build()?
        };
        let r = pool.install(|| render_with_progress(&scene, a.quiet))?;
        (r.image, r.stats.bad_samples, r.stats.tangent_fallbacks)
    };
    image.save(&a.output, scene.film.exposure).map_err(anyhow::Error::msg)?;
    if bad_samples > 0 {
        eprintln!("warning: {bad_samples} samples were NaN or infinite and were dropped (not written into the image)");
    }
    if tangent_fallbacks > 0 {
        eprintln!(
            "note: the tangent field was undefined at {tangent_fallbacks} shading points (e.g. a pole or a field's \
             centre); a frame from the normal alone was used there"
        );
    }
    Ok(())
}

/// Refuses an output whose format cannot be written, before any rendering time is spent.
/// An `--spp` override within the renderer's range.
pub fn check_spp(spp: u32) -> Result<()> {
    if !(1..=MAX_SPP).contains(&spp) {
        bail!("--spp must be in [1, {MAX_SPP}], found {spp}");
    }
    Ok(())
}

fn check_output(p: &Path) -> Result<()> {
    match p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("png" | "exr") => Ok(()),
        _ => bail!("{}: the output must end in .png (tone-mapped sRGB) or .exr (linear float)", p.display()),
    }
}

/// Renders with a progress bar (rows, ETA) on stderr and prints the time and throughput.
/// Ctrl-C sets this: the render stops at the next row and nothing is written.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

pub fn render_with_progress(scene: &Scene, quiet: bool) -> Result<render::Rendered> {
    // A handler may already be installed (a second render in this process); it sets the same flag.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed));
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(scene.film.height as u64) };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {pos}/{len} rows, ETA {eta}")
            .expect("the template is valid"),
    );
    let t = Instant::now();
    let rendered = render::render(scene, &|done, _| bar.set_position(done), &INTERRUPTED);
    bar.finish_and_clear();
    if INTERRUPTED.load(Ordering::Relaxed) {
        bail!("interrupted: the render was stopped and no image was written");
    }
    let secs = t.elapsed().as_secs_f64();
    if !quiet {
        eprintln!(
            "rendered {}x{} at {} spp in {secs:.3} s ({:.2} M samples/s)",
            scene.film.width,
            scene.film.height,
            scene.spp,
            rendered.samples as f64 / secs / 1e6
        );
    }
    Ok(rendered)
}

/// Renders on the first GPU adapter with a progress bar over the samples (one step per
/// dispatch) and prints the adapter, compile and render times.
pub fn render_gpu(scene: &Scene, quiet: bool) -> Result<lobes_gpu::GpuRendered> {
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed));
    let gpu = lobes_gpu::Gpu::new()?;
    let t = Instant::now();
    let prepared = gpu.prepare_scene(scene)?;
    let prepare_s = t.elapsed().as_secs_f64();
    let total = scene.film.width as u64 * scene.film.height as u64 * scene.spp as u64;
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {percent}% of the samples, ETA {eta}")
            .expect("the template is valid"),
    );
    let t = Instant::now();
    let rendered = prepared.render(&gpu, scene.spp, scene.seed, &|done, _| bar.set_position(done), &INTERRUPTED);
    bar.finish_and_clear();
    let rendered = match rendered {
        Err(lobes_gpu::GpuError::Cancelled) => bail!("interrupted: the render was stopped and no image was written"),
        r => r?,
    };
    let secs = t.elapsed().as_secs_f64();
    if !quiet {
        eprintln!(
            "rendered {}x{} at {} spp on {} in {secs:.3} s ({:.2} M samples/s, {} dispatches; shader compile and \
             upload {prepare_s:.2} s)",
            scene.film.width,
            scene.film.height,
            scene.spp,
            gpu.adapter_name(),
            rendered.samples as f64 / secs / 1e6,
            rendered.dispatches
        );
    }
    Ok(rendered)
}
