//! `lobes fit`: the CLI face of [`lobes::fit`] (a progress bar, FIT.toml, the ranking table).

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lobes::fit::{self, FitData, FitOptions, FitResult, Loss, Space, SpaceOptions, lm};
use lobes_plot::fit_report;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// What to fit to: a measured file (.bsdf, .binary), a samples file (.npy / .csv, N x 9: wi
    /// xyz, wo xyz, f rgb) or any material (preset, .toml/.json file, inline JSON).
    pub data: String,
    /// The model to fit (lafortune, ward, cook_torrance, ...).
    #[arg(long, required_unless_present = "all_models", conflicts_with = "all_models")]
    pub model: Option<String>,
    /// Fit every model (and Ward's and Cook-Torrance's variants) and print a ranking table.
    #[arg(long)]
    pub all_models: bool,
    /// Lafortune's number of lobes, 1 to 8 (default 3).
    #[arg(long)]
    pub lobes: Option<usize>,
    /// Hold a parameter at a value: a number, [r, g, b] or a word (distribution=beckmann).
    #[arg(long = "fix", value_name = "KEY=VALUE")]
    pub fix: Vec<String>,
    /// Start from this material (of the fitted model) instead of the defaults.
    #[arg(long)]
    pub init: Option<String>,
    /// cbrt (Fores et al. 2012), ngan (Ngan et al. 2005), log (Low et al. 2012) or l2.
    #[arg(long, default_value = "cbrt")]
    pub loss: String,
    /// The fitted material (.toml, with a comment block on the fit); with --all-models, a folder
    /// that receives one .toml per model.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write a report on the fit into this folder: index.md with the error table, polar
    /// plots, half/difference slices and sphere renders of data, fit and their difference.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Weight of the albedo term: the fit also matches the data's directional albedo at theta_o =
    /// 0 to 60 degrees (relative errors; 1 weighs them like the pairs' residuals; 0 leaves the
    /// term out). Samples files have no albedo term.
    #[arg(long, default_value_t = fit::DEFAULT_ALBEDO_WEIGHT)]
    pub albedo_weight: f64,
    /// Seed of the fit pairs and of the random starts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Starts (the first is the defaults or --init).
    #[arg(long, default_value_t = fit::DEFAULT_STARTS)]
    pub starts: usize,
    /// Direction pairs drawn from DATA (a samples file is fitted at its own rows).
    #[arg(long, default_value_t = fit::data::DEFAULT_PAIRS)]
    pub pairs: usize,
    /// Levenberg-Marquardt iterations per start, at most.
    #[arg(long, default_value_t = lm::Settings::default().max_iterations)]
    pub max_iterations: usize,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

fn parse_fixes(fixes: &[String]) -> Result<Vec<(String, String)>> {
    fixes
        .iter()
        .map(|f| match f.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() && !v.trim().is_empty() => {
                Ok((k.trim().to_string(), v.trim().to_string()))
            }
            _ => bail!("--fix {f:?}: expected KEY=VALUE, e.g. --fix distribution=beckmann or --fix alpha_x=0.1"),
        })
        .collect()
}

fn bar(quiet: bool, len: u64) -> ProgressBar {
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(len) };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {msg} ETA {eta}").expect("the template is valid"),
    );
    bar
}

/// One fit with a progress bar: the bar runs over starts x iterations, a start that converges
/// early jumping to the next.
fn run_one(data: &FitData, space: &Space, opts: &FitOptions, bar: &ProgressBar, label: &str) -> Result<FitResult> {
    let per_start = opts.settings.max_iterations as u64;
    let runs = fit::runs(data, opts) as u64;
    let base = bar.position();
    let result = fit::fit(data, space, opts, &|p| {
        bar.set_position(base + (p.start as u64 - 1) * per_start + p.iteration as u64);
        bar.set_message(format!(
            "{label}: run {}/{}, iteration {}, objective {:.5}",
            p.start, p.starts, p.iteration, p.best
        ));
        true
    })
    .map_err(anyhow::Error::msg)?;
    bar.set_position(base + runs * per_start);
    Ok(result)
}

pub fn run(a: &Args) -> Result<()> {
    let material = lobes::Material::from_source(&a.data)?;
    let opts = FitOptions {
        loss: Loss::parse(&a.loss).map_err(anyhow::Error::msg)?,
        starts: a.starts,
        seed: a.seed,
        settings: lm::Settings { max_iterations: a.max_iterations.max(1), ..lm::Settings::default() },
        albedo_weight: a.albedo_weight,
    };
    fit::check_albedo_weight(a.albedo_weight).map_err(|e| anyhow::anyhow!("--albedo-weight {e}"))?;
    let data = FitData::from_material(&material, a.pairs, a.seed).map_err(|e| anyhow::anyhow!("{}: {e}", a.data))?;
    let fixes = parse_fixes(&a.fix)?;
    let init = match &a.init {
        Some(s) => Some(lobes::source_value(s)?.0),
        None => None,
    };
    let Some(model) = &a.model else { return all_models(a, &data, &opts, &fixes) };
    let Some(output) = &a.output else { bail!("--model needs -o FIT.toml for the fitted material") };
    let space_opts = SpaceOptions { fixes, init, lobes: a.lobes, isotropic: data.isotropic };
    let space = Space::new(model, &space_opts).map_err(anyhow::Error::msg)?;
    let bar = bar(a.quiet, (fit::runs(&data, &opts) * opts.settings.max_iterations) as u64);
    let result = run_one(&data, &space, &opts, &bar, model)?;
    let header = fit::fit_header(&a.data, &data, &space, &opts, &result);
    let text = fit::fit_toml(&result, &header);
    lobes::io::write_bytes_atomic(output, text.as_bytes()).with_context(|| format!("writing {}", output.display()))?;
    if let Some(dir) = &a.report {
        let report = fit_report::Report {
            data_name: &a.data,
            data_material: &material,
            data: &data,
            result: &result,
            loss: opts.loss,
            header: &header,
            fit_toml: &text,
        };
        fit_report::write(dir, &report, &bar)?;
    }
    bar.finish_and_clear();
    for line in &header {
        println!("{line}");
    }
    println!("wrote {}", output.display());
    Ok(())
}

/// `--all-models`: every entry of [`fit::ALL_MODELS`], ranked by loss.
fn all_models(a: &Args, data: &FitData, opts: &FitOptions, fixes: &[(String, String)]) -> Result<()> {
    if a.lobes.is_some() || !fixes.is_empty() || a.init.is_some() || a.report.is_some() {
        bail!("--all-models fits every model from its defaults; --lobes, --fix, --init and --report go with --model");
    }
    if let Some(dir) = &a.output {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let bar = bar(a.quiet, (fit::ALL_MODELS.len() * fit::runs(data, opts) * opts.settings.max_iterations) as u64);
    let mut rows = Vec::new();
    for (model, fixes) in fit::ALL_MODELS {
        let label = fit::variant_label(model, fixes);
        let fixes = fixes.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        let space = Space::new(model, &SpaceOptions { fixes, isotropic: data.isotropic, ..Default::default() })
            .map_err(anyhow::Error::msg)?;
        let result = run_one(data, &space, opts, &bar, &label)?;
        if let Some(dir) = &a.output {
            let path = dir.join(format!("{}.toml", label.replace(' ', "-")));
            let header = fit::fit_header(&a.data, data, &space, opts, &result);
            lobes::io::write_bytes_atomic(&path, fit::fit_toml(&result, &header).as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
        }
        rows.push((label, result));
    }
    bar.finish_and_clear();
    rows.sort_by(|x, y| x.1.loss.total_cmp(&y.1.loss));
    println!(
        "{} model variants fitted to {} ({}), loss {}",
        fit::ALL_MODELS.len(),
        a.data,
        data.sampling,
        opts.loss.name()
    );
    print!("{}", fit::ranking_table(&rows));
    Ok(())
}
