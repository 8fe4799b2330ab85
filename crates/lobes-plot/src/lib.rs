//! lobes-plot: the figures of the front ends, as PNG files. `lobes plot` and `lobes gallery` are
//! [`plot`] and [`gallery`]; `lobes fit --report` is [`fit_report`]; `lobes albedo`'s curve is
//! drawn with [`curves`]. The CLI only parses arguments and calls these.
//!
//! - [`figure`](figure::figure): the four panels (two polar cuts, a Rusinkiewicz slice, a 3D lobe).
//! - `gallery`: every preset rendered (a sphere, and a brushed disc when anisotropic) and plotted,
//!   a contact sheet of the renders, one of plot thumbnails, and an index.
//! - `sample`: directions, the half/difference conversion, and the checked evaluator.
//! - `draw`: fonts (embedded, no system fonts), colours, PNG encoding.
//!
//! Every file is rendered into memory, encoded, and written with
//! [`lobes::io::write_bytes_atomic`], so an interrupted run leaves no truncated PNG.

mod backend;
pub mod curves;
mod draw;
mod figure;
pub mod fit_report;
pub mod gallery;
mod sample;

pub use draw::Size;
use figure::{Subject, View};

use anyhow::{Context, Result, bail};
use lobes::Material;
use std::path::Path;

/// `lobes plot`: the four panels of `material` for one incident direction, written to `output`.
pub fn plot(material: &str, theta_i: f64, phi_i: f64, output: &Path, size: Size, log: bool) -> Result<()> {
    let view = View::new(theta_i, phi_i, log)?;
    check_png("-o", output)?;
    let subject = subject(material)?;
    let png = figure::figure(&subject, &view, size)?.png()?;
    lobes::io::write_bytes_atomic(output, &png).with_context(|| "writing the plot".to_string())?;
    Ok(())
}

/// `lobes gallery`: renders of `size` px at `spp` samples per pixel, plots of `plot_size`.
pub fn gallery(
    dir: &Path,
    theta_i: f64,
    phi_i: f64,
    plot_size: Size,
    log: bool,
    size: u32,
    spp: u32,
    add: &[String],
) -> Result<()> {
    let view = View::new(theta_i, phi_i, log)?;
    let extra = add
        .iter()
        .enumerate()
        .map(|(k, s)| lobes::presets::Preset::from_source(s, k + 1))
        .collect::<Result<Vec<_>, _>>()?;
    // Each entry's pages are named after it, so two entries may not share a name.
    for (k, p) in extra.iter().enumerate() {
        if lobes::presets::find(&p.name).is_some() || extra[..k].iter().any(|q| q.name == p.name) {
            bail!("--add {:?}: the gallery already has an entry named {:?}", add[k], p.name);
        }
    }
    let studio = gallery::studio::Studio::new(size, spp)?;
    if dir.exists() && !dir.is_dir() {
        bail!("-o {}: exists and is not a folder", dir.display());
    }
    gallery::gallery(dir, view, plot_size, &studio, &extra)
}

/// The material and its display name: the preset's name and source, the file's name, or
/// "inline JSON".
fn subject(source: &str) -> Result<Subject> {
    let material = Material::from_source(source)?;
    let s = source.trim();
    let path = Path::new(s);
    let (name, source) = if s.starts_with('{') {
        ("inline JSON".to_string(), None)
    } else if s.ends_with(".toml") || s.ends_with(".json") || path.exists() {
        (path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| s.to_string()), None)
    } else {
        let p = lobes::presets::find(s);
        (s.to_string(), p.map(|p| p.source.clone()))
    };
    Ok(Subject { name, material, source })
}

/// A plot's output, given with `flag`, must be a .png in an existing folder (checked before the
/// work, so a typo fails fast).
pub fn check_png(flag: &str, output: &Path) -> Result<()> {
    let is_png = output.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        bail!("{flag} {}: the plot must be a .png file", output.display());
    }
    if output.is_dir() {
        bail!("{flag} {}: is a folder, not a file", output.display());
    }
    let parent = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!("{flag} {}: the folder {} does not exist", output.display(), parent.display());
    }
    Ok(())
}
