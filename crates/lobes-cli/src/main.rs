//! `lobes`: the command-line front end of the lobes toolkit.

mod albedo;
mod bench;
mod diff;
mod dirs;
mod export_glsl;
mod fit;
mod render;
mod sample;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use lobes::batch::{SoaVec, eval_batch};
use lobes::params::Param;
use lobes::{Bsdf, Material};
use lobes_render::sampler::Sampler;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "lobes", version, about = "Anisotropic reflectance models: evaluate, plot and benchmark them")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// MATERIAL everywhere is a preset name, a model name (the model at its defaults), a .toml or .json
/// file, or inline JSON such as
/// '{"model": "ward", "alpha_x": 0.05, "alpha_y": 0.3}'.
#[derive(Subcommand)]
enum Cmd {
    /// Every model with its parameter table, and every preset with its source.
    List,
    /// What a material is: its model and citation, and for measured data the file's own
    /// description, kind and resolution.
    Info {
        /// Preset name, .toml/.json file, or inline JSON.
        material: String,
    },
    /// Evaluate f (or f cos_i) for one direction pair or a file of pairs.
    Eval {
        /// Preset name, .toml/.json file, or inline JSON.
        material: String,
        /// Direction toward the light, local frame (z = normal, x = tangent): x,y,z.
        #[arg(long, value_parser = dirs::parse_vec3, allow_hyphen_values = true, requires = "wo", conflicts_with = "dirs")]
        wi: Option<[f64; 3]>,
        /// Direction toward the viewer, local frame: x,y,z.
        #[arg(long, value_parser = dirs::parse_vec3, allow_hyphen_values = true, requires = "wi")]
        wo: Option<[f64; 3]>,
        /// N x 6 pairs (wi xyz, wo xyz): .npy (float32/float64) or .csv.
        #[arg(long, requires = "output")]
        dirs: Option<PathBuf>,
        /// Output for --dirs: .npy (float64 N x 3) or .csv.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Multiply by max(0, wi.z).
        #[arg(long)]
        cosine: bool,
        /// Evaluate --dirs on the GPU (wgpu compute shader) instead of the CPU batch evaluator.
        #[arg(long, requires = "dirs")]
        gpu: bool,
    },
    /// Importance-sample incident directions: N x 7 rows (wi xyz, weight = f cos / pdf rgb, pdf).
    /// A lost sample (below the horizon) is a row of zeros.
    Sample {
        /// Preset name, .toml/.json file, or inline JSON.
        material: String,
        /// Direction toward the viewer, local frame: x,y,z.
        #[arg(long, value_parser = dirs::parse_vec3, allow_hyphen_values = true)]
        wo: [f64; 3],
        /// Number of samples.
        #[arg(short, default_value_t = 1000)]
        n: usize,
        /// Output: .npy (float64 N x 7) or .csv.
        #[arg(short, long)]
        output: PathBuf,
        /// Random seed: the same seed gives the same samples.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// The sampling density pdf(wo, wi) (1/sr) for each pair of a file.
    Pdf {
        /// Preset name, .toml/.json file, or inline JSON.
        material: String,
        /// N x 6 pairs (wi xyz, wo xyz): .npy (float32/float64) or .csv.
        #[arg(long)]
        dirs: PathBuf,
        /// Output: .npy (float64 N x 1) or .csv.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Directional albedo E(θo) = ∫ f cos θi dωi by importance sampling, at θo = 0, 5, ..., 85, 89°.
    ///
    /// Prints θo, φo, E per channel and its standard error. Anisotropic materials (decided
    /// numerically: f changes under rotations about the normal) are measured at φo = 0, 45, 90 and
    /// 135° unless --phi picks one; isotropic ones at φo = 0.
    Albedo {
        /// Preset name, .toml/.json file, or inline JSON.
        material: String,
        /// Only this outgoing azimuth, degrees from the tangent T toward B.
        #[arg(long, allow_hyphen_values = true)]
        phi: Option<f64>,
        /// Also draw the curves (E against θo, one curve per φo, ±2 standard errors) to this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Importance samples per direction, 1 to 2^30.
        #[arg(long, default_value_t = albedo::DEFAULT_SAMPLES)]
        samples: usize,
        /// Random seed: the same seed gives the same estimates.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print a JSON list of {"theta_o", "phi_o", "albedo": [r, g, b], "stderr": [r, g, b]}.
        #[arg(long)]
        json: bool,
    },
    /// A live BRDF explorer in the browser: serves the page and its API on a local port
    /// (docs/explore.md).
    Explore {
        /// Materials to open with (each as `lobes eval` takes it); measured files named here are
        /// the only files the page may read.
        materials: Vec<String>,
        /// Port to listen on (0: any free port).
        #[arg(long, default_value_t = 8417)]
        port: u16,
        /// Address to listen on; other machines reach the explorer only when this is not the
        /// loopback address.
        #[arg(long, default_value = "127.0.0.1")]
        host: String,
        /// Do not open a browser.
        #[arg(long)]
        no_open: bool,
    },
    /// Batch-evaluation throughput (M evals/s) on random pairs.
    Bench {
        /// Materials to time; by default one representative preset per model.
        materials: Vec<String>,
        /// Print a JSON list of {"material", "m_evals_per_s"}.
        #[arg(long)]
        json: bool,
        /// Number of random pairs.
        #[arg(long, default_value_t = 1 << 22)]
        pairs: usize,
        /// Timed runs (the median is reported), after one warm-up.
        #[arg(long, default_value_t = 7)]
        runs: usize,
        /// Time importance sampling (M samples/s) instead of evaluation.
        #[arg(long)]
        sample: bool,
        /// Time a fit's loss instead (residuals of the material against itself on the fit's
        /// pairs, cube-root loss): the throughput `lobes fit` gets from the batch evaluator.
        #[arg(long)]
        loss: bool,
        /// Frames per second of the GPU renderer: each material on a sphere lit by a point light,
        /// one sample per pixel per frame.
        #[arg(long)]
        gpu: bool,
        /// Frame size for --gpu, WIDTHxHEIGHT.
        #[arg(long, default_value = "1920x1080", value_parser = bench::parse_size)]
        size: (u32, u32),
        /// Timed frames per material for --gpu (the median is reported), after one warm-up.
        #[arg(long, default_value_t = 5)]
        frames: usize,
        /// Time the CPU renderer instead: the arguments are scene files, each rendered `--runs`
        /// times after one warm-up (M samples/s, the median; no image is written).
        #[arg(long)]
        render: bool,
        /// Samples per pixel for --render (default: each scene's own).
        #[arg(long)]
        spp: Option<u32>,
        /// The sampler for --render (default: each scene's own).
        #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(Sampler::NAMES))]
        sampler: Option<String>,
    },
    /// Four-panel PNG of one material for one incident direction.
    ///
    /// Panels: (a) the plane of incidence and (b) the perpendicular plane through the normal, as
    /// polar plots of f cos θi per channel; (c) a Rusinkiewicz θh/θd slice of log10 luminance of f;
    /// (d) the 3D lobe.
    Plot {
        /// Preset name, .toml/.json file, or inline JSON.
        material: String,
        /// Polar angle of the incident direction from the normal, degrees, in [0, 90).
        #[arg(long, allow_hyphen_values = true)]
        theta_i: f64,
        /// Azimuth of the incident direction from the tangent T toward B, degrees.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        phi_i: f64,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Image size in pixels, WIDTHxHEIGHT.
        #[arg(long, default_value = "1600x1200")]
        size: lobes_plot::Size,
        /// Logarithmic radius (4 decades) in the polar panels.
        #[arg(long)]
        log: bool,
    },
    /// Render a scene file (docs/scene-format.md) to a PNG (tone-mapped sRGB) or EXR (linear).
    ///
    /// Deterministic for a seed: each pixel has its own random sequence, so the thread count does
    /// not change the image.
    Render {
        /// The scene, a .toml file.
        scene: PathBuf,
        /// Output image: .png or .exr.
        #[arg(short, long)]
        output: PathBuf,
        /// Samples per pixel (overrides the scene's [render] spp).
        #[arg(long)]
        spp: Option<u32>,
        /// Random seed (overrides the scene's).
        #[arg(long)]
        seed: Option<u64>,
        /// How the samples draw their numbers (overrides the scene's [render] sampler).
        #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(Sampler::NAMES))]
        sampler: Option<String>,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// PNG exposure in stops (overrides the scene's [film] exposure).
        #[arg(long, allow_hyphen_values = true)]
        exposure: Option<f32>,
        /// No progress bar or timing line.
        #[arg(long, short)]
        quiet: bool,
        /// Render on the GPU (wgpu compute shader) instead of the CPU.
        #[arg(long)]
        gpu: bool,
    },
    /// A self-contained GLSL fragment shader for MATERIAL with a point light (docs/glsl.md).
    ExportGlsl(export_glsl::Args),
    /// Fit a model's parameters to measured data, a samples file or another material, by bounded
    /// Levenberg-Marquardt from several starts; writes the fit as a material file (see
    /// docs/fitting.md).
    Fit(fit::Args),
    /// Compare two linear images (EXR): mean of B - A per channel, RMSE, mean and 99.9th
    /// percentile of |B - A|.
    Diff {
        a: PathBuf,
        b: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Render and plot every preset: DIR/<preset>.png, DIR/contact-sheet.png, DIR/index.md.
    ///
    /// Every preset is rendered on a sphere, and each anisotropic one (f changes under rotations
    /// about the normal) also on a disc brushed in circles, in a studio environment with one point
    /// light, exposed automatically per render. DIR/<preset>.png holds the labelled renders,
    /// DIR/renders/ the renders alone, DIR/plots/ each preset's four-panel plot and a contact sheet
    /// of plot thumbnails; DIR/index.md lists every preset with its source and the render settings.
    Gallery {
        /// Output folder (created if missing).
        #[arg(short, long)]
        output: PathBuf,
        /// Samples per pixel of the renders.
        #[arg(long, default_value_t = lobes_plot::gallery::studio::DEFAULT_SPP)]
        spp: u32,
        /// Side of each (square) render in pixels.
        #[arg(long, default_value_t = lobes_plot::gallery::studio::DEFAULT_SIZE)]
        size: u32,
        /// Polar angle of the plots' incident direction, degrees, in [0, 90).
        #[arg(long, default_value_t = 45.0, allow_hyphen_values = true)]
        theta_i: f64,
        /// Azimuth of the plots' incident direction, degrees (off the tangent, so anisotropy shows).
        #[arg(long, default_value_t = 30.0, allow_hyphen_values = true)]
        phi_i: f64,
        /// Size of each preset's four-panel plot in pixels, WIDTHxHEIGHT.
        #[arg(long, default_value = "1600x1200")]
        plot_size: lobes_plot::Size,
        /// Logarithmic radius in the plots' polar panels.
        #[arg(long)]
        log: bool,
        /// Also show this material (repeatable): a measured file, a material file, inline JSON.
        #[arg(long, value_name = "MATERIAL")]
        add: Vec<String>,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::List => list(),
        Cmd::Info { material } => {
            for (key, value) in Material::from_source(&material)?.info_lines() {
                println!("{key}: {value}");
            }
            Ok(())
        }
        Cmd::Eval { material, wi, wo, dirs, output, cosine, gpu } => {
            let m = Material::from_source(&material)?;
            match (wi, wo, dirs, output) {
                (Some(wi), Some(wo), _, _) => {
                    let (wi, wo) = (dirs::unit("--wi", 0, "wi", &wi)?, dirs::unit("--wo", 0, "wo", &wo)?);
                    let mut f = m.eval(wi, wo);
                    if cosine {
                        f *= wi.z.max(0.0);
                    }
                    println!("{:e} {:e} {:e}", f.x, f.y, f.z);
                    Ok(())
                }
                (_, _, Some(input), Some(output)) => eval_file(&m, &input, &output, cosine, gpu),
                _ => anyhow::bail!("give --wi and --wo, or --dirs IN -o OUT"),
            }
        }
        Cmd::Sample { material, wo, n, output, seed } => sample::sample(&material, wo, n, &output, seed),
        Cmd::Pdf { material, dirs, output } => sample::pdf(&material, &dirs, &output),
        Cmd::Albedo { material, phi, plot, samples, seed, json } => {
            albedo::run(&albedo::Args { material, phi, plot, samples, seed, json })
        }
        Cmd::Explore { materials, port, host, no_open } => {
            lobes_explore::run(&lobes_explore::Options { materials, host, port, open: !no_open })
                .map_err(anyhow::Error::msg)
        }
        Cmd::Bench { materials, json, pairs, runs, sample, loss, gpu, size, frames, render, spp, sampler } => {
            anyhow::ensure!(
                [sample, loss, gpu, render].iter().filter(|&&x| x).count() <= 1,
                "--sample, --loss, --gpu and --render time different things; give one"
            );
            anyhow::ensure!(spp.is_none() || render, "--spp applies to --render");
            anyhow::ensure!(sampler.is_none() || render, "--sampler applies to --render");
            if render {
                bench::run_render(&materials, json, runs, spp, sampler.as_deref().and_then(Sampler::from_name))
            } else if gpu {
                bench::run_gpu(&materials, json, size, frames)
            } else {
                bench::run(&materials, json, pairs, runs, sample, loss)
            }
        }
        Cmd::Plot { material, theta_i, phi_i, output, size, log } => {
            lobes_plot::plot(&material, theta_i, phi_i, &output, size, log)
        }
        Cmd::Diff { a, b, json } => diff::run(&a, &b, json),
        Cmd::Render { scene, output, spp, seed, sampler, threads, exposure, quiet, gpu } => {
            let sampler = sampler.as_deref().and_then(Sampler::from_name);
            render::run(&render::Args { scene, output, spp, seed, sampler, threads, exposure, quiet, gpu })
        }
        Cmd::ExportGlsl(args) => export_glsl::run(&args),
        Cmd::Fit(args) => fit::run(&args),
        Cmd::Gallery { output, spp, size, theta_i, phi_i, plot_size, log, add } => {
            lobes_plot::gallery(&output, theta_i, phi_i, plot_size, log, size, spp, &add)
        }
    }
}

fn eval_file(m: &Material, input: &std::path::Path, output: &std::path::Path, cosine: bool, gpu: bool) -> Result<()> {
    let table = dirs::read_table(input, 6)?;
    let pairs = dirs::pairs_from_table(&input.display().to_string(), &table)?;
    let mut out = SoaVec::zeros(pairs.len());
    if gpu {
        let wi: Vec<_> = (0..pairs.len()).map(|k| pairs.wi.get(k)).collect();
        let wo: Vec<_> = (0..pairs.len()).map(|k| pairs.wo.get(k)).collect();
        let f = lobes_gpu::Gpu::new()?.eval(m, &wi, &wo)?;
        // The cosine as eval_batch applies it: f max(0, wi.z).
        let f: Vec<_> = f.iter().zip(&wi).map(|(f, wi)| if cosine { *f * wi.z.max(0.0) } else { *f }).collect();
        out = SoaVec::from_vecs(&f);
    } else {
        eval_batch(m, pairs.wi.view(), pairs.wo.view(), out.view_mut(), cosine);
    }
    let flat: Vec<f64> = (0..out.len())
        .flat_map(|k| {
            let f = out.get(k);
            [f.x as f64, f.y as f64, f.z as f64]
        })
        .collect();
    dirs::write_table(output, 3, &["r", "g", "b"], &flat).with_context(|| format!("writing {}", output.display()))
}

fn list() -> Result<()> {
    println!("MODELS (a model's name alone is a material at its defaults: lobes eval lambert --wi 0,0,1 --wo 0,0,1)\n");
    for m in lobes::all_models() {
        println!("{} — {}", m.name, m.title);
        println!("  {}", m.citation);
        if let lobes::params::Reciprocity::NotReciprocal(why) = m.reciprocity {
            println!("  not reciprocal: {why}");
        }
        print_params(m.params, "");
        println!();
    }
    println!("PRESETS\n");
    let width = lobes::presets::names().iter().map(|n| n.len()).max().unwrap_or(0);
    for p in lobes::presets::all() {
        let model = p.value["model"].as_str().unwrap_or("?");
        println!("  {:width$}  {:18} {}", p.name, model, p.source);
    }
    Ok(())
}

fn print_params(params: &[Param], prefix: &str) {
    for p in params {
        let name = format!("{prefix}{}", p.name);
        let cond = p.only_when.map(|(o, v)| format!(" [when {o} = {}]", v.join("/"))).unwrap_or_default();
        println!("    {:22} {:38} default {:24} {}{}", name, p.allowed(), p.default_text(), p.meaning, cond);
        if let lobes::params::Kind::List(rows) = p.kind {
            print_params(rows, &format!("{name}[]."));
        }
    }
}
