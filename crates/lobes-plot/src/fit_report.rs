//! `lobes fit --report DIR`: a Markdown page on a fit, with its error table, polar plots of data
//! and fit, half/difference slices, and sphere renders data | fit | difference under the
//! gallery's studio environment.

use super::curves::{self, Chart, Curve, Panel, Point, palette};
use super::draw::*;
use super::gallery::pages::render_canvas;
use super::gallery::studio::{Shot, Studio};
use super::sample::{Probe, half_diff_to_dirs, spherical};
use anyhow::{Context, Result};
use glam::Vec3;
use indicatif::ProgressBar;
use lobes::Material;
use lobes::fit::{FitData, FitResult, Loss, error_table};
use lobes::sampling::lum;
use lobes_render::film::Image;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::fmt::Write as _;
use std::path::Path;

/// Incident polar angles of the polar plots, degrees.
pub const POLAR_THETAS: [f64; 4] = [0.0, 30.0, 60.0, 75.0];
/// Side and samples per pixel of the report's sphere renders.
pub const SPHERE_SIZE: u32 = 192;
pub const SPHERE_SPP: u32 = 128;
/// The difference render is |data - fit| times this, so that small errors show.
pub const DIFFERENCE_GAIN: f32 = 4.0;
/// Importance samples per point of the albedo chart.
pub const ALBEDO_CHART_SAMPLES: usize = 1 << 16;

/// What a report is about.
pub struct Report<'a> {
    pub data_name: &'a str,
    pub data_material: &'a Material,
    pub data: &'a FitData,
    pub result: &'a FitResult,
    pub loss: Loss,
    /// The FIT.toml comment lines.
    pub header: &'a [String],
    pub fit_toml: &'a str,
}

/// Writes `DIR/index.md`, `polar.png`, `slices-theta-h.png`, `slices-theta-d.png`, `albedo.png`
/// and `spheres.png` (each atomically).
pub fn write(dir: &Path, r: &Report, bar: &ProgressBar) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let put = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        lobes::io::write_bytes_atomic(&path, bytes).with_context(|| format!("writing {}", path.display()))
    };
    put("polar.png", &polar_grid(r)?.png()?)?;
    put("slices-theta-h.png", &slices(r, true)?)?;
    put("slices-theta-d.png", &slices(r, false)?)?;
    put("albedo.png", &albedo_chart(r)?)?;
    put("spheres.png", &spheres(r, bar)?.png()?)?;
    put("index.md", page(r).as_bytes())
}

fn page(r: &Report) -> String {
    let mut s = format!("# {} fitted to {}\n\n", r.result.material.info().name, r.data_name);
    for line in r.header {
        let _ = writeln!(s, "- {line}");
    }
    s.push_str("\n## Error by incident angle\n\n| theta_i | pairs | loss | RMS r | RMS g | RMS b |\n| --- | --- | --- | --- | --- | --- |\n");
    for b in error_table(&r.result.material, r.data, r.loss) {
        let band = format!("{}-{} deg", b.band.0, b.band.1);
        match b.error {
            Some((l, c)) => {
                let _ = writeln!(s, "| {band} | {} | {l:.5} | {:.5} | {:.5} | {:.5} |", b.pairs, c[0], c[1], c[2]);
            }
            None => {
                let _ = writeln!(s, "| {band} | 0 | - | - | - | - |");
            }
        }
    }
    let _ = writeln!(
        s,
        "| all | {} | {:.5} | {:.5} | {:.5} | {:.5} |",
        r.data.len(),
        r.result.loss,
        r.result.rms[0],
        r.result.rms[1],
        r.result.rms[2]
    );
    let _ = write!(
        s,
        "\n## The fitted material\n\n```toml\n{}```\n\n## Polar plots\n\nLuminance of f cos theta_i, data solid and fit dashed, in the plane of incidence and across it, at theta_i = {}.\n\n![polar plots](polar.png)\n\n## Half/difference slices\n\nThe cube root of the luminance of f (what the `cbrt` loss compares) along theta_h and along theta_d (Rusinkiewicz 1998 angles, phi_d = 90 deg).\n\n![theta_h slices](slices-theta-h.png) ![theta_d slices](slices-theta-d.png)\n\n## Directional albedo\n\nE(theta_o) of data and fit per channel, {ALBEDO_CHART_SAMPLES} importance samples per point (phi_o = 0); the albedo term matches them up to theta_o = 60 deg.\n\n![albedo](albedo.png)\n\n## Renders\n\nData, fit, and |data - fit| x {DIFFERENCE_GAIN} (at the data's exposure), spheres under the gallery's studio environment, {SPHERE_SIZE} px, {SPHERE_SPP} spp.\n\n![spheres](spheres.png)\n",
        r.fit_toml.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect::<String>(),
        POLAR_THETAS.map(|t| format!("{t} deg")).join(", ")
    );
    s
}

/// The polar grid: one row per incident angle, the plane of incidence left, the plane across it
/// right.
fn polar_grid(r: &Report) -> Result<Canvas> {
    fonts()?;
    let (cell_w, cell_h) = (620u32, 400u32);
    let fs = 15.0;
    let top = 60u32;
    let mut canvas = Canvas::new(Size { w: 2 * cell_w, h: top + POLAR_THETAS.len() as u32 * cell_h });
    let (data, fit) = (Probe::new(r.data_material), Probe::new(&r.result.material));
    {
        let root = canvas.area();
        root.fill(&PAPER).map_err(de)?;
        root.draw_text(
            &format!(
                "{} (solid) and its {} fit (dashed): luminance of f·cos θi [1/sr]",
                r.data_name,
                r.result.material.info().name
            ),
            &label(fs * 1.2),
            (12, 12),
        )
        .map_err(de)?;
        for (row, &theta) in POLAR_THETAS.iter().enumerate() {
            let wi = spherical(theta.to_radians() as f32, 0.0);
            for (col, (right, name)) in
                [(Vec3::NEG_X, "in the plane of incidence"), (Vec3::Y, "across it")].into_iter().enumerate()
            {
                let x = col as i32 * cell_w as i32;
                let y = (top + row as u32 * cell_h) as i32;
                let cell = root.clone().shrink((x as u32, y as u32), (cell_w, cell_h));
                polar_overlay(&cell, &data, &fit, wi, right, &format!("θi = {theta}°, {name}"), fs)?;
            }
        }
    }
    data.finish()?;
    fit.finish()?;
    Ok(canvas)
}

/// One polar panel: f·cos θi luminance of data and fit along the half circle through the normal
/// and `right` (`right` at +90 degrees).
fn polar_overlay(area: &Area, data: &Probe, fit: &Probe, wi: Vec3, right: Vec3, title: &str, fs: f64) -> Result<()> {
    const N: usize = 721;
    let angle = |k: usize| -90.0 + 180.0 * k as f64 / (N - 1) as f64;
    let curve = |p: &Probe| -> Vec<f64> {
        let wo: Vec<Vec3> = (0..N)
            .map(|k| {
                let s = angle(k).to_radians() as f32;
                (right * s.sin() + Vec3::Z * s.cos()).normalize()
            })
            .collect();
        p.eval_many(&vec![wi; N], &wo).iter().map(|f| lum(*f * wi.z.max(0.0)) as f64).collect()
    };
    let (d, f) = (curve(data), curve(fit));
    let vmax = d.iter().chain(&f).cloned().fold(0.0, f64::max);
    let (top, step) = nice_scale(vmax);
    let (aw, ah) = area.dim_in_pixel();
    let header = fs * 1.8;
    let r = ((aw as f64 - 2.0 * fs * 2.0) / 2.0).min(ah as f64 - header - fs * 2.5).max(10.0);
    let (cx, cy) = (aw as f64 / 2.0, header + fs + r);
    let at = |rad: f64, s_deg: f64| -> (i32, i32) {
        let s = s_deg.to_radians();
        ((cx + r * rad * s.sin()).round() as i32, (cy - r * rad * s.cos()).round() as i32)
    };
    let rings = (top / step).round().max(1.0) as i32;
    for k in 1..=rings {
        let rad = k as f64 / rings as f64;
        area.draw(&PathElement::new(
            (0..=180).map(|j| at(rad, -90.0 + j as f64)).collect::<Vec<_>>(),
            GRID.stroke_width(1),
        ))
        .map_err(de)?;
        let (x, y) = at(rad, 90.0);
        area.draw_text(&num(k as f64 * step), &text(fs * 0.75, MUTED, HPos::Center, VPos::Top), (x, y + 4))
            .map_err(de)?;
    }
    for k in -6..=6 {
        area.draw(&PathElement::new(vec![at(0.0, k as f64 * 15.0), at(1.0, k as f64 * 15.0)], GRID.stroke_width(1)))
            .map_err(de)?;
    }
    let pts = |v: &[f64]| -> Vec<(i32, i32)> {
        v.iter().enumerate().map(|(k, &x)| at((x / top).clamp(0.0, 1.0), angle(k))).collect()
    };
    area.draw(&PathElement::new(pts(&d), INK.stroke_width(3))).map_err(de)?;
    area.draw(&DashedPathElement::new(pts(&f), 9, 6, INCIDENT.stroke_width(2))).map_err(de)?;
    area.draw_text(title, &label(fs), (8, 4)).map_err(de)?;
    area.draw_text(
        &format!(
            "outer ring {}; data max {}, fit max {}",
            num(top),
            num(d.iter().cloned().fold(0.0, f64::max)),
            num(f.iter().cloned().fold(0.0, f64::max))
        ),
        &text(fs * 0.8, MUTED, HPos::Left, VPos::Top),
        (8, (4.0 + fs * 1.3) as i32),
    )
    .map_err(de)?;
    Ok(())
}

/// Directional albedo of data and fit per channel over theta_o (phi_o = 0), by importance sampling
/// of each (`lobes albedo`'s estimate), the albedo term's range marked in the subtitle.
fn albedo_chart(r: &Report) -> Result<Vec<u8>> {
    let thetas: Vec<f64> = (0..=17).map(|k| 5.0 * k as f64).collect();
    let estimate = |m: &Material| -> Vec<lobes::albedo::Albedo> {
        thetas.iter().map(|&t| lobes::albedo::albedo_at(m, t, 0.0, ALBEDO_CHART_SAMPLES, 1)).collect()
    };
    let (data, fit) = (estimate(r.data_material), estimate(&r.result.material));
    let panels = ["red", "green", "blue"]
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let curve = |label: &str, e: &[lobes::albedo::Albedo], color| Curve {
                label: label.into(),
                color,
                points: e
                    .iter()
                    .zip(&thetas)
                    .map(|(a, &x)| Point { x, y: f64::from(a.mean[c]), err: 2.0 * f64::from(a.stderr[c]) })
                    .collect(),
            };
            Panel {
                title: format!("{name} channel"),
                curves: vec![curve("data", &data, palette(6)), curve("fit", &fit, curves::CHANNELS[c])],
            }
        })
        .collect();
    let term = match r.result.albedo_error {
        Some(e) => format!(
            "the fit's albedo term matched theta_o = 0 to 60°: largest relative error by its quadrature r {:.1}%, g {:.1}%, b {:.1}%",
            100.0 * e.x,
            100.0 * e.y,
            100.0 * e.z
        ),
        None => "the fit had no albedo term".into(),
    };
    let chart = Chart {
        title: format!("{} and its {} fit: directional albedo E(θo)", r.data_name, r.result.material.info().name),
        subtitle: vec![
            format!(
                "importance sampling, {ALBEDO_CHART_SAMPLES} samples per point, φo = 0; error bars ±2 standard errors"
            ),
            term,
        ],
        x_desc: "θo [°]".into(),
        y_desc: "E".into(),
        x_range: (0.0, 85.0),
        reference: None,
        panels,
    };
    curves::render(&chart)
}

/// The cube root of the luminance of f along theta_h (at theta_d = 0, 30, 60 degrees) or along
/// theta_d (at theta_h = 0, 15, 30 degrees), phi_d = 90 degrees, phi_h = 0: one chart each, since
/// the two have different curves.
fn slices(r: &Report, along_h: bool) -> Result<Vec<u8>> {
    let (data, fit) = (Probe::new(r.data_material), Probe::new(&r.result.material));
    let degrees: Vec<f64> = (0..=44).map(|k| 2.0 * k as f64).collect();
    let (fixed, word, along) =
        if along_h { ([0.0, 30.0, 60.0], "θd", "θh") } else { ([0.0, 15.0, 30.0], "θh", "θd") };
    let mut curves = Vec::new();
    for (j, &other) in fixed.iter().enumerate() {
        let (wi, wo): (Vec<Vec3>, Vec<Vec3>) = degrees
            .iter()
            .map(|&t| {
                let (th, td) = if along_h { (t, other) } else { (other, t) };
                half_diff_to_dirs(th.to_radians() as f32, 0.0, td.to_radians() as f32, std::f32::consts::FRAC_PI_2)
            })
            .unzip();
        for (name, probe, shade_by) in [("data", &data, 0.6), ("fit", &fit, 1.0)] {
            let points = probe
                .eval_many(&wi, &wo)
                .iter()
                .zip(&degrees)
                .map(|(f, &x)| Point { x, y: (lum(*f) as f64).max(0.0).cbrt(), err: 0.0 })
                .collect();
            curves.push(Curve {
                label: format!("{name}, {word} = {other}°"),
                color: shade(palette(j), shade_by),
                points,
            });
        }
    }
    let chart = Chart {
        title: format!("{} and its {} fit: slice along {along}", r.data_name, r.result.material.info().name),
        subtitle: vec![
            "cube root of the luminance of f [1/sr]^(1/3); φd = 90°, φh = 0; darker curves: data, lighter: the fit"
                .into(),
        ],
        x_desc: format!("{along} [°]"),
        y_desc: "lum(f)^(1/3)".into(),
        x_range: (0.0, 88.0),
        reference: None,
        panels: vec![Panel { title: String::new(), curves }],
    };
    data.finish()?;
    fit.finish()?;
    curves::render(&chart)
}

/// Data | fit | difference spheres.
fn spheres(r: &Report, bar: &ProgressBar) -> Result<Canvas> {
    fonts()?;
    let studio = Studio::new(SPHERE_SIZE, SPHERE_SPP)?;
    bar.set_length(2 * SPHERE_SIZE as u64);
    bar.set_position(0);
    bar.set_message("report: rendering data and fit spheres");
    let tick = || bar.inc(1);
    let data = studio.render(r.data_material, Shot::Sphere, &tick)?;
    let mut fit = studio.render(&r.result.material, Shot::Sphere, &tick)?;
    fit.exposure = data.exposure;
    let (a, b) = (data.exposed(), fit.exposed());
    let diff = Image {
        width: a.width,
        height: a.height,
        pixels: a.pixels.iter().zip(&b.pixels).map(|(p, q)| (*p - *q).abs() * DIFFERENCE_GAIN).collect(),
    };
    let tiles = [
        render_canvas(&data),
        render_canvas(&fit),
        Canvas { size: Size { w: diff.width, h: diff.height }, rgb: diff.to_srgb8(0.0) },
    ];
    let (gap, caption) = (12u32, 30u32);
    let s = SPHERE_SIZE;
    let mut canvas = Canvas::new(Size { w: 3 * s + 4 * gap, h: s + caption + 2 * gap });
    for (k, t) in tiles.iter().enumerate() {
        canvas.blit(t, (gap + k as u32 * (s + gap)) as i64, (gap + caption) as i64);
    }
    {
        let root = canvas.area();
        let names = ["data".to_string(), "fit".to_string(), format!("|data − fit| × {DIFFERENCE_GAIN}")];
        for (k, name) in names.iter().enumerate() {
            let x = (gap + k as u32 * (s + gap) + s / 2) as i32;
            root.draw_text(name, &text(15.0, INK, HPos::Center, VPos::Top), (x, gap as i32)).map_err(de)?;
        }
    }
    Ok(canvas)
}
