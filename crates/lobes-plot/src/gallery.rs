//! `lobes gallery`: every preset rendered, and plotted, with a contact sheet and an index.
//!
//! - `DIR/<preset>.png`: the preset on a sphere, and, when it is anisotropic (decided numerically
//!   by [`lobes::albedo::is_isotropic`]: f changes under rotations about the normal), also on a
//!   disc brushed in circles; labelled with the name, model and parameters (module `pages`).
//! - `DIR/renders/<preset>-sphere.png`, `DIR/renders/<preset>-disc.png`: the renders alone.
//! - `DIR/contact-sheet.png`: every preset's renders in one labelled grid.
//! - `DIR/plots/<preset>.png` and `DIR/plots/contact-sheet.png`: the four-panel plot of each preset
//!   and a sheet of plot thumbnails (module `plots`).
//! - `DIR/index.md`: every preset with its source and links to all of these, and the render
//!   settings ([`studio::Studio::describe`]).
//!
//! Every file is encoded in memory and written atomically.

pub mod pages;
mod plots;
pub mod studio;

use super::draw::Size;
use super::figure::View;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lobes::presets::Preset;
use pages::Shown;
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;
use studio::{Shot, Studio};

/// Writes the whole gallery into `dir` (see the module docs).
/// `extra` materials (`--add`) join the presets, after them.
pub fn gallery(dir: &Path, view: View, plot_size: Size, studio: &Studio, extra: &[Preset]) -> Result<()> {
    let start = Instant::now();
    let plot_dir = dir.join("plots");
    let render_dir = dir.join("renders");
    for d in [dir, &plot_dir, &render_dir] {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create the gallery folder {}", d.display()))?;
    }
    super::draw::fonts()?;
    let presets: Vec<Preset> = lobes::presets::all().iter().chain(extra).cloned().collect();
    let presets = presets.as_slice();

    let plotted = plots::plots(&plot_dir, presets, &view, plot_size)?;

    let shots: Vec<Vec<Shot>> = presets
        .iter()
        .map(|p| {
            if lobes::albedo::is_isotropic(&p.material()) { vec![Shot::Sphere] } else { vec![Shot::Sphere, Shot::Disc] }
        })
        .collect();
    let renders: usize = shots.iter().map(Vec::len).sum();
    let bar = ProgressBar::new((renders as u32 * studio.size) as u64).with_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} [{{bar:32}}] {renders} renders: {{percent}}%, {{elapsed}} elapsed, ETA {{eta}}  {{msg}}"
        ))
        .expect("the progress template is valid")
        .progress_chars("=> "),
    );
    let shown: Vec<Result<Shown>> = presets
        .par_iter()
        .zip(&shots)
        .map(|(p, shots)| {
            bar.set_message(p.name.clone());
            show(p, shots, dir, &render_dir, studio, &|| bar.inc(1)).with_context(|| format!("preset {}", p.name))
        })
        .collect();
    bar.finish_and_clear();

    let sheet_path = dir.join("contact-sheet.png");
    lobes::io::write_bytes_atomic(&sheet_path, &pages::contact_sheet(presets, &shown, studio)?.png()?)?;
    let index_path = dir.join("index.md");
    lobes::io::write_bytes_atomic(&index_path, index(presets, &shown, &plotted, &view, studio).as_bytes())?;

    let bad: u64 = shown.iter().flatten().flat_map(|s| &s.renders).map(|r| r.stats.bad_samples).sum();
    if bad > 0 {
        eprintln!("warning: {bad} samples were NaN or infinite and were dropped (not written into any image)");
    }
    let mut failed: Vec<String> = shown.iter().filter_map(|r| r.as_ref().err().map(|e| format!("{e:#}"))).collect();
    failed.extend(plotted.iter().filter_map(|r| r.as_ref().err().map(|e| format!("{e:#}"))));
    eprintln!(
        "wrote {renders} renders ({} x {} px, {} spp) and {} plots for {} presets, {} and {} in {:.1} s",
        studio.size,
        studio.size,
        studio.spp,
        plotted.iter().filter(|r| r.is_ok()).count(),
        presets.len(),
        sheet_path.display(),
        index_path.display(),
        start.elapsed().as_secs_f64()
    );
    if !failed.is_empty() {
        bail!("{} parts of the gallery failed:\n  {}", failed.len(), failed.join("\n  "));
    }
    Ok(())
}

/// Renders `shots` of preset `p`, writes its raw renders and its page.
fn show(
    p: &Preset,
    shots: &[Shot],
    dir: &Path,
    render_dir: &Path,
    studio: &Studio,
    row_done: &(dyn Fn() + Sync),
) -> Result<Shown> {
    let material = p.material();
    let mut renders = Vec::new();
    for &shot in shots {
        let r = studio.render(&material, shot, row_done)?;
        let path = render_dir.join(render_file(&p.name, shot));
        lobes::io::write_bytes_atomic(&path, &pages::render_canvas(&r).png()?)?;
        renders.push(r);
    }
    let shown = Shown { renders };
    let page = pages::page(p, &shown, studio)?;
    lobes::io::write_bytes_atomic(&dir.join(format!("{}.png", p.name)), &page.png()?)?;
    Ok(shown)
}

/// The raw render's file name under `renders/`.
fn render_file(name: &str, shot: Shot) -> String {
    format!("{name}-{}.png", shot.name())
}

fn index(presets: &[Preset], shown: &[Result<Shown>], plotted: &[Result<()>], view: &View, studio: &Studio) -> String {
    let mut s = format!(
        "# lobes gallery\n\n\
         Every preset rendered on a sphere, and each anisotropic one (f changes under rotations about the \
         normal, decided numerically) also on a disc brushed in circles; each preset's four-panel plot at \
         θi = {}°, φi = {}° is in plots/. Made by `lobes gallery --size {} --spp {} --theta-i {} --phi-i {}`.\n\n\
         ![contact sheet](contact-sheet.png)\n\n## Render settings\n\n",
        view.theta_i, view.phi_i, studio.size, studio.spp, view.theta_i, view.phi_i
    );
    for (k, v) in studio.describe() {
        s.push_str(&format!("- **{k}**: {v}\n"));
    }
    s.push_str(
        "\n## Presets\n\nThe preset's name links its labelled renders; the renders alone are in renders/. \
         Plot thumbnails: [plots/contact-sheet.png](plots/contact-sheet.png).\n\n\
         | preset | model | renders (exposure) | plot | source |\n| --- | --- | --- | --- | --- |\n",
    );
    let cell = |t: &str| t.replace('|', "\\|").replace('\n', " ");
    for ((p, r), plot) in presets.iter().zip(shown).zip(plotted) {
        let model = p.value["model"].as_str().unwrap_or("?");
        let (name, renders) = match r {
            Ok(sh) => (
                format!("[{}]({}.png)", p.name, p.name),
                sh.renders
                    .iter()
                    .map(|x| {
                        format!(
                            "[{}](renders/{}) ({})",
                            x.shot.name(),
                            render_file(&p.name, x.shot),
                            pages::ev(x.exposure)
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            Err(e) => (p.name.clone(), format!("failed: {}", cell(&format!("{e:#}")))),
        };
        let plot = match plot {
            Ok(_) => format!("[plot](plots/{}.png)", p.name),
            Err(e) => format!("failed: {}", cell(&format!("{e:#}"))),
        };
        s.push_str(&format!("| {name} | {model} | {renders} | {plot} | {} |\n", cell(&p.source)));
    }
    s
}
