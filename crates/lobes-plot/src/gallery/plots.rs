//! The four-panel plot of every preset (`DIR/plots/<preset>.png`) and a contact sheet of plot
//! thumbnails (`DIR/plots/contact-sheet.png`).
//!
//! A plot contact-sheet cell holds one thumbnail of each kind in [`THUMBNAILS`], side by side,
//! with the preset's name under them. Another kind of plot thumbnail is one more [`Thumbnail`]
//! implementation added to that list. (The rendered sphere and disc have their own sheet, the
//! gallery's main one: see `pages`.)

use super::super::draw::*;
use super::super::figure::{Subject, View, figure, incidence_plane, lobe, polar};
use super::super::sample::Probe;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use lobes::presets::Preset;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use rayon::prelude::*;
use std::path::Path;

/// One small picture of a material in a contact-sheet cell.
pub trait Thumbnail: Sync {
    /// What the contact sheet's caption says this thumbnail shows.
    fn caption(&self) -> &'static str;
    /// Draws the thumbnail over the whole of `area` (already filled white).
    fn draw(&self, area: &Area, probe: &Probe, view: &View) -> Result<()>;
}

/// Panel (d) without its text: the 3D lobe.
struct LobeThumb;

impl Thumbnail for LobeThumb {
    fn caption(&self) -> &'static str {
        "3D lobe, lum f·cos θi normalised (as panel d)"
    }
    fn draw(&self, area: &Area, probe: &Probe, view: &View) -> Result<()> {
        lobe(area, probe, view, THUMB_FONT, true)
    }
}

/// Panel (a) without its text: the cut through the plane of incidence.
struct IncidenceThumb;

impl Thumbnail for IncidenceThumb {
    fn caption(&self) -> &'static str {
        "plane of incidence, f·cos θi per channel, linear (as panel a)"
    }
    fn draw(&self, area: &Area, probe: &Probe, view: &View) -> Result<()> {
        polar(area, probe, view.wi(), &incidence_plane(view), false, THUMB_FONT, true)
    }
}

/// The thumbnails of each contact-sheet cell, left to right.
pub const THUMBNAILS: &[&dyn Thumbnail] = &[&LobeThumb, &IncidenceThumb];

const THUMB: Size = Size { w: 300, h: 230 };
const THUMB_FONT: f64 = 12.0;

/// What one preset's plot produced: its thumbnails.
struct Done {
    thumbs: Vec<Canvas>,
}

/// Writes `dir/<preset>.png` for every preset and `dir/contact-sheet.png` (the thumbnails). Returns,
/// per preset in order, whether its plot was written or why it failed.
pub fn plots(dir: &Path, presets: &[Preset], view: &View, size: Size) -> Result<Vec<Result<()>>> {
    let bar = ProgressBar::new(presets.len() as u64).with_style(
        ProgressStyle::with_template("{spinner} [{bar:32}] {pos}/{len} plots, {elapsed} elapsed, ETA {eta}  {msg}")
            .expect("the progress template is valid")
            .progress_chars("=> "),
    );
    let results: Vec<Result<Done>> = presets
        .par_iter()
        .map(|p| {
            bar.set_message(p.name.clone());
            let r = render_preset(p, dir, view, size).with_context(|| format!("preset {}: plot", p.name));
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let sheet = contact_sheet(presets, &results, view)?;
    lobes::io::write_bytes_atomic(&dir.join("contact-sheet.png"), &sheet.png()?)?;
    Ok(results.into_iter().map(|r| r.map(|_| ())).collect())
}

fn render_preset(p: &Preset, dir: &Path, view: &View, size: Size) -> Result<Done> {
    let subject = Subject { name: p.name.clone(), material: p.material(), source: Some(p.source.clone()) };
    let png = figure(&subject, view, size)?.png()?;
    let path = dir.join(format!("{}.png", p.name));
    lobes::io::write_bytes_atomic(&path, &png)?;
    let mut thumbs = Vec::new();
    for t in THUMBNAILS {
        let probe = Probe::new(&subject.material);
        let mut c = Canvas::new(THUMB);
        {
            let area = c.area();
            area.fill(&PAPER).map_err(de)?;
            t.draw(&area.margin(4, 4, 4, 4), &probe, view)?;
            area.present().map_err(de)?;
        }
        probe.finish()?;
        thumbs.push(c);
    }
    Ok(Done { thumbs })
}

fn contact_sheet(presets: &[Preset], results: &[Result<Done>], view: &View) -> Result<Canvas> {
    let n = presets.len().max(1);
    let cols = if n > 9 { 4 } else { (n as f64).sqrt().ceil() as usize };
    let rows = n.div_ceil(cols);
    let gap = 16u32;
    let label_h = 46u32;
    let cell_w = THUMB.w * THUMBNAILS.len() as u32 + gap;
    let cell_h = THUMB.h + label_h + gap;
    let header = 76u32;
    let size = Size { w: cols as u32 * cell_w + gap, h: header + rows as u32 * cell_h + gap / 2 };
    let mut sheet = Canvas::new(size);
    for (k, r) in results.iter().enumerate() {
        if let Ok(done) = r {
            let (x, y) = (gap + (k % cols) as u32 * cell_w, header + (k / cols) as u32 * cell_h);
            for (j, t) in done.thumbs.iter().enumerate() {
                sheet.blit(t, (x + j as u32 * THUMB.w) as i64, y as i64);
            }
        }
    }
    {
        let area = sheet.area();
        area.draw_text(
            &format!("lobes gallery, plots: every preset at θi = {}, φi = {}", deg(view.theta_i), deg(view.phi_i)),
            &label(24.0),
            (gap as i32, 12),
        )
        .map_err(de)?;
        let captions: Vec<String> = THUMBNAILS.iter().map(|t| t.caption().to_string()).collect();
        let order = ["left", "right"];
        let caption = if captions.len() == 2 {
            format!("{}: {};  {}: {}", order[0], captions[0], order[1], captions[1])
        } else {
            captions.join(";  ")
        };
        area.draw_text(&caption, &text(15.0, MUTED, HPos::Left, VPos::Top), (gap as i32, 46)).map_err(de)?;
        for (k, (p, r)) in presets.iter().zip(results).enumerate() {
            let (x, y) = ((gap + (k % cols) as u32 * cell_w) as i32, (header + (k / cols) as u32 * cell_h) as i32);
            let w = (THUMB.w * THUMBNAILS.len() as u32) as i32;
            area.draw(&Rectangle::new([(x, y), (x + w, y + THUMB.h as i32)], GRID.stroke_width(1))).map_err(de)?;
            let model = p.value["model"].as_str().unwrap_or("?");
            let ty = y + THUMB.h as i32 + 8;
            area.draw_text(&p.name, &text(17.0, INK, HPos::Center, VPos::Top), (x + w / 2, ty)).map_err(de)?;
            let sub = if r.is_ok() { model.to_string() } else { format!("{model}: FAILED (see the error)") };
            let color = if r.is_ok() { MUTED } else { RGBColor(200, 0, 0) };
            area.draw_text(&sub, &text(13.0, color, HPos::Center, VPos::Top), (x + w / 2, ty + 21)).map_err(de)?;
        }
        area.present().map_err(de)?;
    }
    Ok(sheet)
}
