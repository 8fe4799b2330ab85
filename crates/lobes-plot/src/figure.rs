//! The four-panel figure of `lobes plot`: two polar cuts, a half/difference slice and a 3D lobe.
//!
//! Every panel reads the material through a [`Probe`], so a NaN, infinite or negative value stops
//! the figure with an error instead of reaching a pixel.

use super::draw::*;
use super::sample::{Probe, half_diff_to_dirs, spherical};
use anyhow::{Result, bail};
use glam::Vec3;
use lobes::Material;
use lobes::bsdf::MIN_COS;
use lobes::sampling::lum as luminance;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// The incident direction and the plot options.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// Polar angle of wi from the normal, degrees, in [0, 90).
    pub theta_i: f64,
    /// Azimuth of wi from the tangent T toward B, degrees.
    pub phi_i: f64,
    /// Logarithmic radius in the polar panels.
    pub log: bool,
}

impl View {
    /// A view with checked angles: clear messages for NaN, infinite or out-of-range input.
    pub fn new(theta_i: f64, phi_i: f64, log: bool) -> Result<View> {
        if !theta_i.is_finite() || !(0.0..90.0).contains(&theta_i) {
            bail!("--theta-i must be an angle in degrees in [0, 90) (0 is the normal, 90 the horizon); got {theta_i}");
        }
        if !phi_i.is_finite() {
            bail!("--phi-i must be a finite angle in degrees; got {phi_i}");
        }
        Ok(View { theta_i, phi_i: phi_i.rem_euclid(360.0), log })
    }

    /// The direction toward the light in the local frame.
    pub fn wi(&self) -> Vec3 {
        spherical(self.theta_i.to_radians() as f32, self.phi_i.to_radians() as f32)
    }
}

/// What a figure shows: a material and how to name it.
pub struct Subject {
    pub name: String,
    pub material: Material,
    /// Where the numbers come from (presets have one).
    pub source: Option<String>,
}

/// Decades shown by the logarithmic polar radius.
const LOG_DECADES: f64 = 4.0;

/// Font size for a canvas (or panel) of this many pixels; 17 px at the default 1600 x 1200.
pub fn font_size(w: u32, h: u32) -> f64 {
    (17.0 * (w as f64 / 1600.0).min(h as f64 / 1200.0)).max(9.0)
}

/// Renders the whole figure.
pub fn figure(subject: &Subject, view: &View, size: Size) -> Result<Canvas> {
    fonts()?;
    let probe = Probe::new(&subject.material);
    let mut canvas = Canvas::new(size);
    let fs = font_size(size.w, size.h);
    {
        let root = canvas.area();
        root.fill(&PAPER).map_err(de)?;
        let title_h = (fs * 4.2) as u32;
        let (top, body) = root.split_vertically(title_h);
        let info = subject.material.info();
        let title = format!(
            "{} — {} ({})    θi = {}, φi = {}",
            subject.name,
            info.name,
            info.title,
            deg(view.theta_i),
            deg(view.phi_i)
        );
        let pad = (fs * 0.8) as i32;
        top.draw_text(&title, &label(fs * 1.45), (pad, (fs * 0.7) as i32)).map_err(de)?;
        let sub = match &subject.source {
            Some(s) => format!("{s}.  Local frame: x = tangent T, y = B, z = normal N; f in 1/sr."),
            None => "Local frame: x = tangent T, y = B, z = normal N; f in 1/sr.".to_string(),
        };
        top.draw_text(&sub, &text(fs * 0.9, MUTED, HPos::Left, VPos::Top), (pad, (fs * 2.75) as i32)).map_err(de)?;
        let (bw, bh) = body.dim_in_pixel();
        let panels = body.split_evenly((2, 2));
        let m = (fs * 0.5) as i32;
        let wi = view.wi();
        let phi = view.phi_i;
        // (a) plane of incidence; the light is on the left, the mirror direction on the right.
        polar(&panels[0].margin(m, m, m, m), &probe, wi, &incidence_plane(view), view.log, fs, false)?;
        // (b) the great circle through N at azimuth phi_i + 90 degrees.
        let perp = Plane {
            title: "(b) Perpendicular plane: f·cos θi [1/sr] per channel".into(),
            right: spherical(std::f32::consts::FRAC_PI_2, (phi + 90.0).to_radians() as f32),
            ends: (format!("φo = {}", deg((phi + 270.0) % 360.0)), format!("φo = {}", deg((phi + 90.0) % 360.0))),
            incident: None,
            note: Some("the great circle through N at φo = φi ± 90°; ωi and its mirror lie outside it".into()),
        };
        polar(&panels[1].margin(m, m, m, m), &probe, wi, &perp, view.log, fs, false)?;
        slice(&panels[2].margin(m, m, m, m), &probe, view, fs)?;
        lobe(&panels[3].margin(m, m, m, m), &probe, view, fs, false)?;
        // Thin separators between the panels.
        let (bw, bh) = (bw as i32, bh as i32);
        let y0 = title_h as i32;
        for seg in [
            [(bw / 2, y0 + m), (bw / 2, y0 + bh - m)],
            [(m, y0 + bh / 2), (bw - m, y0 + bh / 2)],
            [(m, y0), (bw - m, y0)],
        ] {
            root.draw(&PathElement::new(seg.to_vec(), GRID.stroke_width(1))).map_err(de)?;
        }
        root.present().map_err(de)?;
    }
    probe.finish()?;
    Ok(canvas)
}

/// One polar cut: wo = sin(s) right + cos(s) N for s in [-90, 90] degrees.
pub struct Plane {
    pub title: String,
    /// The horizontal direction drawn to the right (s > 0).
    pub right: Vec3,
    /// Labels under the left and right horizon ends.
    pub ends: (String, String),
    /// Where wi and its mirror lie in this plane (s in degrees), if they do.
    pub incident: Option<(f64, f64)>,
    pub note: Option<String>,
}

/// Panel (a)'s plane: through N and wi, with wi on the left.
pub fn incidence_plane(view: &View) -> Plane {
    let phi = view.phi_i;
    Plane {
        title: "(a) Plane of incidence: f·cos θi [1/sr] per channel".into(),
        right: -spherical(std::f32::consts::FRAC_PI_2, phi.to_radians() as f32),
        ends: (format!("φo = {}", deg(phi)), format!("φo = {}", deg((phi + 180.0) % 360.0))),
        incident: Some((-view.theta_i, view.theta_i)),
        note: None,
    }
}

pub fn polar(area: &Area, probe: &Probe, wi: Vec3, plane: &Plane, log: bool, fs: f64, compact: bool) -> Result<()> {
    const N: usize = 3601;
    let cos_i = wi.z.max(0.0);
    let s_of = |k: usize| -90.0 + 180.0 * k as f64 / (N - 1) as f64;
    let vals: Vec<Vec3> = (0..N)
        .map(|k| {
            let s = s_of(k).to_radians() as f32;
            let wo = (plane.right * s.sin() + Vec3::Z * s.cos()).normalize();
            probe.eval(wi, wo) * cos_i
        })
        .collect();
    let (mut vmax, mut kmax) = (0.0f64, 0usize);
    for (k, v) in vals.iter().enumerate() {
        let m = v.max_element() as f64;
        if m > vmax {
            (vmax, kmax) = (m, k);
        }
    }
    // Among (near) ties, as for a flat diffuse curve, report the sample nearest the normal.
    if let Some(k) = (0..N)
        .filter(|&k| vals[k].max_element() as f64 >= vmax * (1.0 - 1e-5))
        .min_by(|&a, &b| s_of(a).abs().total_cmp(&s_of(b).abs()))
    {
        kmax = k;
    }
    let (top, step) = nice_scale(vmax);
    let hi = top.log10();
    let lo = hi - LOG_DECADES;
    let radius = |v: f64| -> f64 {
        if log {
            if v > 0.0 { ((v.log10() - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.0 }
        } else {
            (v / top).clamp(0.0, 1.0)
        }
    };

    let (aw, ah) = area.dim_in_pixel();
    let (aw, ah) = (aw as f64, ah as f64);
    let line = fs * 1.45;
    let header = if compact { fs * 0.3 } else { line * 2.0 + fs * 0.4 };
    let top_lbl = fs * 1.5;
    let footer = if compact { fs * 0.6 } else { line * 2.2 };
    let side = fs * 2.6;
    let r = ((aw - 2.0 * side) / 2.0).min(ah - header - top_lbl - footer).max(10.0);
    let (cx, cy) = (aw / 2.0, header + top_lbl + r);
    let at = |rad: f64, s_deg: f64| -> (i32, i32) {
        let s = s_deg.to_radians();
        ((cx + r * rad * s.sin()).round() as i32, (cy - r * rad * s.cos()).round() as i32)
    };
    let arc = |rad: f64| -> Vec<(i32, i32)> { (0..=180).map(|k| at(rad, -90.0 + k as f64)).collect() };
    let small = fs * 0.8;

    // Grid: rings at the scale's ticks, spokes every 15 degrees, the horizon.
    let rings: Vec<(f64, String)> = if log {
        (1..=LOG_DECADES as i32).map(|d| ((d as f64) / LOG_DECADES, num(10f64.powf(lo + d as f64)))).collect()
    } else {
        let n = (top / step).round() as i32;
        (1..=n).map(|k| (k as f64 / n as f64, num(k as f64 * step))).collect()
    };
    for (rad, _) in &rings {
        area.draw(&PathElement::new(arc(*rad), GRID.stroke_width(1))).map_err(de)?;
    }
    for k in -6..=6 {
        let s = k as f64 * 15.0;
        let c = if k % 2 == 0 { GRID } else { RGBColor(235, 235, 235) };
        area.draw(&PathElement::new(vec![at(0.0, s), at(1.0, s)], c.stroke_width(1))).map_err(de)?;
    }
    area.draw(&PathElement::new(vec![at(1.0, -90.0), at(1.0, 90.0)], MUTED.stroke_width(1))).map_err(de)?;
    if !compact {
        for k in -3..=3 {
            let s = k as f64 * 30.0;
            let (x, y) = at(1.0 + 0.35 * fs / r, s);
            let (h, v) = match k {
                0 => (HPos::Center, VPos::Bottom),
                -3 => (HPos::Right, VPos::Center),
                3 => (HPos::Left, VPos::Center),
                k if k < 0 => (HPos::Right, VPos::Bottom),
                _ => (HPos::Left, VPos::Bottom),
            };
            let t = if k == 0 { "θo = 0°".to_string() } else { deg(s.abs()) };
            area.draw_text(&t, &text(small, MUTED, h, v), (x, y)).map_err(de)?;
        }
        for (rad, t) in &rings {
            let (x, y) = at(*rad, 90.0);
            area.draw_text(t, &text(small * 0.95, MUTED, HPos::Center, VPos::Top), (x, y + (fs * 0.35) as i32))
                .map_err(de)?;
        }
        let ends_y = (cy + fs * 0.35 + line) as i32;
        area.draw_text(&plane.ends.0, &text(small, INK, HPos::Center, VPos::Top), (at(1.0, -90.0).0, ends_y))
            .map_err(de)?;
        area.draw_text(&plane.ends.1, &text(small, INK, HPos::Center, VPos::Top), (at(1.0, 90.0).0, ends_y))
            .map_err(de)?;
        if let Some(note) = &plane.note {
            area.draw_text(
                note,
                &text(small, MUTED, HPos::Center, VPos::Top),
                (cx as i32, ends_y + (line * 0.95) as i32),
            )
            .map_err(de)?;
        }
    }

    // Incident and mirror directions.
    if let Some((s_in, s_mirror)) = plane.incident {
        let lw = (fs / 8.0).round().max(1.0) as u32;
        area.draw(&PathElement::new(vec![at(0.0, s_in), at(1.0, s_in)], INCIDENT.stroke_width(lw + 1))).map_err(de)?;
        let dash = (fs * 0.6) as i32;
        area.draw(&DashedPathElement::new(
            vec![at(0.0, s_mirror), at(1.0, s_mirror)],
            dash,
            dash / 2 + 1,
            INK.stroke_width(lw),
        ))
        .map_err(de)?;
        if !compact {
            // Just inside the outer ring, offset along it toward the horizon: clear of the angle
            // labels outside the ring and of each other at normal incidence.
            let off = |s: f64, side: f64| {
                let (x, y) = at(0.97, s);
                let t = s.to_radians();
                ((x as f64 + 0.7 * fs * side * t.cos()) as i32, (y as f64 + 0.7 * fs * t.sin().abs()) as i32)
            };
            area.draw_text("ωi", &text(fs, INCIDENT, HPos::Right, VPos::Center), off(s_in, -1.0)).map_err(de)?;
            area.draw_text("mirror", &text(small, INK, HPos::Left, VPos::Center), off(s_mirror, 1.0)).map_err(de)?;
        }
    }

    // The three channels, widest first so that nearly equal channels show as stacked stripes; a
    // grey material (all three equal) is one dark curve.
    let k = (fs / 12.0).round().max(1.0) as u32;
    let grey = vals.iter().all(|v| (v.max_element() - v.min_element()) <= 1e-5 * v.max_element());
    let curves: &[(usize, u32, RGBColor)] = if grey {
        &[(0, k + 1, GREY_CURVE)]
    } else {
        &[(0, k + 2, CHANNELS[0]), (1, k + 1, CHANNELS[1]), (2, k, CHANNELS[2])]
    };
    for &(c, width, color) in curves {
        let pts = thin(vals.iter().enumerate().map(|(j, v)| at(radius(v[c] as f64), s_of(j))));
        area.draw(&PathElement::new(pts, color.stroke_width(width))).map_err(de)?;
    }

    if !compact {
        area.draw_text(&plane.title, &label(fs), (0, 0)).map_err(de)?;
        // Legend, right-aligned on the title line.
        let mut x = aw as i32;
        let entries: &[(&str, RGBColor)] = if grey {
            &[("R = G = B", GREY_CURVE)]
        } else {
            &[("B", CHANNELS[2]), ("G", CHANNELS[1]), ("R", CHANNELS[0])]
        };
        for &(name, color) in entries {
            x -= text_width(area, name, small) + (fs * 0.3) as i32;
            area.draw_text(name, &text(small, color, HPos::Left, VPos::Top), (x, (fs * 0.1) as i32)).map_err(de)?;
            let y = (fs * 0.55) as i32;
            x -= (fs * 0.25) as i32;
            area.draw(&PathElement::new(vec![(x - (fs * 1.4) as i32, y), (x, y)], color.stroke_width(k + 1)))
                .map_err(de)?;
            x -= (fs * 2.0) as i32;
        }
        let scale = if log {
            format!("log radius over {} decades, outer ring = {}", LOG_DECADES, num(top))
        } else {
            format!("linear radius, outer ring = {}", num(top))
        };
        let s = s_of(kmax);
        let side_name = if s < 0.0 { &plane.ends.0 } else { &plane.ends.1 };
        let max = if vmax > 0.0 {
            format!("max {} at θo = {}, {}", num(vmax), deg((s.abs() * 10.0).round() / 10.0), side_name)
        } else {
            "f·cos θi = 0 everywhere in this plane".to_string()
        };
        area.draw_text(&format!("{scale};  {max}"), &text(small, MUTED, HPos::Left, VPos::Top), (0, line as i32))
            .map_err(de)?;
    }
    Ok(())
}

/// Drops path points closer than 2 px to the last one kept: thick strokes over sub-pixel segments
/// come out ragged.
fn thin(pts: impl Iterator<Item = (i32, i32)>) -> Vec<(i32, i32)> {
    let mut out: Vec<(i32, i32)> = Vec::new();
    let mut last = None;
    for p in pts {
        match out.last() {
            Some(&q) if (p.0 - q.0).pow(2) + (p.1 - q.1).pow(2) < 4 => last = Some(p),
            _ => {
                out.push(p);
                last = None;
            }
        }
    }
    out.extend(last);
    out
}

/// (c) The Rusinkiewicz slice at phi_d = 90 degrees, phi_h = phi_i.
fn slice(area: &Area, probe: &Probe, view: &View, fs: f64) -> Result<()> {
    let line = fs * 1.45;
    let small = fs * 0.8;
    area.draw_text("(c) Half/difference slice: log10 luminance of f [1/sr]", &label(fs), (0, 0)).map_err(de)?;
    area.draw_text(
        &format!("Rusinkiewicz 1998 angles; φd = 90°, φh = φi = {}; grey: below the horizon", deg(view.phi_i)),
        &text(small, MUTED, HPos::Left, VPos::Top),
        (0, line as i32),
    )
    .map_err(de)?;
    let (_, body) = area.split_vertically((line * 2.0 + fs * 0.6) as u32);
    let (bw, bh) = body.dim_in_pixel();
    let bar_w = (fs * 5.5) as u32;
    let (xlab, ylab) = ((fs * 2.8) as u32, (fs * 3.4) as u32);
    let side =
        (bw.saturating_sub(bar_w + ylab + (fs * 1.5) as u32)).min(bh.saturating_sub(xlab + (fs * 0.8) as u32)).max(20);
    let chart_area =
        body.clone().shrink((0, (fs * 0.4) as u32), (side + ylab + (fs * 0.6) as u32, side + xlab + (fs * 0.4) as u32));
    let axis_style = text(small, INK, HPos::Center, VPos::Center);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin_top((fs * 0.4) as u32)
        .margin_right((fs * 0.6) as u32)
        .x_label_area_size(xlab)
        .y_label_area_size(ylab)
        .build_cartesian_2d(0f64..90f64, 0f64..90f64)
        .map_err(de)?;
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (nx, ny) = ((xr.end - xr.start).max(1) as usize, (yr.end - yr.start).max(1) as usize);
    let phi_h = view.phi_i.to_radians() as f32;
    let mut wi = Vec::with_capacity(nx * ny);
    let mut wo = Vec::with_capacity(nx * ny);
    for py in 0..ny {
        let td = (90.0 * (ny as f64 - py as f64 - 0.5) / ny as f64).to_radians() as f32;
        for px in 0..nx {
            let th = (90.0 * (px as f64 + 0.5) / nx as f64).to_radians() as f32;
            let (i, o) = half_diff_to_dirs(th, phi_h, td, std::f32::consts::FRAC_PI_2);
            wi.push(i);
            wo.push(o);
        }
    }
    let f = probe.eval_many(&wi, &wo);
    let lum: Vec<f64> = f.iter().map(|&v| luminance(v) as f64).collect();
    let above = |k: usize| wi[k].z > MIN_COS && wo[k].z > MIN_COS;
    let max = (0..lum.len()).filter(|&k| above(k)).map(|k| lum[k]).fold(0.0, f64::max);
    let min_pos = (0..lum.len()).filter(|&k| above(k) && lum[k] > 0.0).map(|k| lum[k]).fold(f64::INFINITY, f64::min);
    // The colour scale tops out at the 99.5th percentile: some models grow without bound toward
    // grazing (1/cos factors), and a handful of such pixels would leave the rest of the slice in
    // one colour. Brighter pixels saturate, and the bar says so.
    let mut sorted: Vec<f64> = (0..lum.len()).filter(|&k| above(k) && lum[k] > 0.0).map(|k| lum[k]).collect();
    sorted.sort_by(f64::total_cmp);
    let top = sorted
        .get(((sorted.len() as f64 * 0.995) as usize).min(sorted.len().saturating_sub(1)))
        .copied()
        .unwrap_or(max);
    let (lo, hi) = if max > 0.0 {
        let hi = top.log10().ceil();
        let lo = min_pos.log10().floor().max(hi - 6.0).min(hi - 1.0);
        (lo, hi)
    } else {
        (-1.0, 0.0)
    };
    let t_of = |l: f64| if l > 0.0 { (l.log10() - lo) / (hi - lo) } else { 0.0 };
    let plot = chart.plotting_area().strip_coord_spec();
    for py in 0..ny {
        for px in 0..nx {
            let k = py * nx + px;
            let c = if above(k) { viridis(t_of(lum[k])) } else { BELOW_HORIZON };
            plot.draw_pixel((px as i32, py as i32), &c).map_err(de)?;
        }
    }
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("θh [deg]")
        .y_desc("θd [deg]")
        .x_labels(7)
        .y_labels(7)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(axis_style.clone())
        .axis_desc_style(text(small, INK, HPos::Center, VPos::Center))
        .draw()
        .map_err(de)?;

    // Colour bar beside the chart, as tall as the plotting area.
    let bar_x = xr.end - body.get_pixel_range().0.start + (fs * 1.2) as i32;
    let bar_top = yr.start - body.get_pixel_range().1.start;
    let bar_area = body.clone().shrink((bar_x.max(0) as u32, bar_top.max(0) as u32), (bar_w, ny as u32));
    body.draw_text("log10", &text(small, INK, HPos::Left, VPos::Bottom), (bar_x, bar_top - (fs * 0.3) as i32))
        .map_err(de)?;
    if max > 10f64.powf(hi) {
        let note = format!("max {} saturates", num(max));
        let y = bar_top + ny as i32 + (fs * 0.5) as i32;
        body.draw_text(&note, &text(small * 0.9, MUTED, HPos::Left, VPos::Top), (bar_x - (fs * 0.4) as i32, y))
            .map_err(de)?;
    }
    let mut bar = ChartBuilder::on(&bar_area)
        .set_label_area_size(LabelAreaPosition::Right, (fs * 2.6) as u32)
        .build_cartesian_2d(0f64..1f64, lo..hi)
        .map_err(de)?;
    let steps = 128;
    bar.draw_series((0..steps).map(|k| {
        let (a, b) = (lo + (hi - lo) * k as f64 / steps as f64, lo + (hi - lo) * (k + 1) as f64 / steps as f64);
        Rectangle::new([(0.0, a), (1.0, b)], viridis((k as f64 + 0.5) / steps as f64).filled())
    }))
    .map_err(de)?;
    let n_ticks = (hi - lo).round() as usize + 1;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(n_ticks.min(8))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(axis_style)
        .draw()
        .map_err(de)?;
    if max == 0.0 {
        let (w, h) = plot.dim_in_pixel();
        plot.draw_text(
            "f = 0 on this slice",
            &text(fs, PAPER, HPos::Center, VPos::Center),
            (w as i32 / 2, h as i32 / 2),
        )
        .map_err(de)?;
    }
    Ok(())
}

/// Elevation of the 3D view's camera above the surface, degrees.
const CAMERA_ELEVATION: f64 = 30.0;

/// The camera's (toward-camera, screen-right, screen-up) vectors for azimuth `phi` (degrees).
fn camera(phi: f64) -> (Vec3, Vec3, Vec3) {
    let (p, e) = (phi.to_radians() as f32, CAMERA_ELEVATION.to_radians() as f32);
    let toward = Vec3::new(e.cos() * p.cos(), e.cos() * p.sin(), e.sin());
    let right = Vec3::Z.cross(toward).normalize();
    (toward, right, toward.cross(right))
}

/// The camera azimuth (degrees): near one of the four diagonals between T and B, so that neither
/// axis is seen edge-on and a lobe's spread along both shows; among those at least 30 degrees off the
/// plane of incidence (never edge-on to it), the one that best separates T, B, N, wi and the mirror
/// direction on screen.
fn camera_azimuth(view: &View) -> f64 {
    let wi = view.wi();
    let dirs = [Vec3::X, Vec3::Y, Vec3::Z, wi, Vec3::new(-wi.x, -wi.y, wi.z)];
    let mut best = (f64::NEG_INFINITY, 315.0);
    // Each diagonal and 20 degrees either side of it: T and B stay at least 25 degrees off edge-on.
    let candidates = [315.0, 225.0, 45.0, 135.0].into_iter().flat_map(|d: f64| [d, d - 20.0, d + 20.0]);
    for phi in candidates {
        if (phi - view.phi_i).to_radians().sin().abs() < 0.5 {
            continue;
        }
        let (_, right, up) = camera(phi);
        let p: Vec<(f64, f64)> = dirs.iter().map(|d| (d.dot(right) as f64, d.dot(up) as f64)).collect();
        let mut score = f64::INFINITY;
        for a in 0..p.len() {
            for b in a + 1..p.len() {
                // Normal incidence puts wi and its mirror on N: those pairs cannot be separated.
                if (dirs[a] - dirs[b]).length() < 1e-3 {
                    continue;
                }
                let ang = (p[a].1.atan2(p[a].0) - p[b].1.atan2(p[b].0)).abs().to_degrees();
                score = score.min(ang.min(360.0 - ang));
            }
        }
        if score > best.0 + 1.0 {
            best = (score, phi);
        }
    }
    best.1.rem_euclid(360.0)
}

/// Something the 3D view draws, sorted back to front.
enum Item {
    Face { pts: [(f64, f64); 4], color: RGBColor },
    Segment { a: (f64, f64), b: (f64, f64), color: RGBColor, width: u32 },
}

/// (d) The lobe r(wo) = lum f(wi, wo) cos_i / max over the upper hemisphere, seen from an oblique
/// orthographic camera, painted back to front.
pub fn lobe(area: &Area, probe: &Probe, view: &View, fs: f64, compact: bool) -> Result<()> {
    let wi = view.wi();
    let cos_i = wi.z.max(0.0);
    let (aw, ah) = area.dim_in_pixel();
    let nt = ((ah / 5) as usize).clamp(30, 120);
    let np = 2 * nt;
    let mut pts = vec![Vec3::ZERO; (nt + 1) * np];
    let mut rad = vec![0.0f32; (nt + 1) * np];
    for i in 0..=nt {
        let theta = std::f32::consts::FRAC_PI_2 * i as f32 / nt as f32;
        for j in 0..np {
            let phi = std::f32::consts::TAU * j as f32 / np as f32;
            let wo = spherical(theta, phi);
            let r = luminance(probe.eval(wi, wo)) * cos_i;
            pts[i * np + j] = wo;
            rad[i * np + j] = r;
        }
    }
    let max = rad.iter().copied().fold(0.0f32, f32::max);
    let norm = if max > 0.0 { 1.0 / max } else { 0.0 };
    for (p, r) in pts.iter_mut().zip(&mut rad) {
        *r *= norm;
        *p *= *r;
    }

    let cam_phi_deg = camera_azimuth(view);
    let (toward, right, up) = camera(cam_phi_deg);
    let proj = |p: Vec3| (p.dot(right) as f64, p.dot(up) as f64);
    let depth = |p: Vec3| p.dot(toward) as f64;

    let mut items: Vec<(f64, Item)> = Vec::new();
    for i in 0..nt {
        for j in 0..np {
            let jn = (j + 1) % np;
            let idx = [i * np + j, i * np + jn, (i + 1) * np + jn, (i + 1) * np + j];
            let rmax = idx.iter().map(|&k| rad[k]).fold(0.0, f32::max);
            if rmax < 1e-4 {
                continue;
            }
            let p = idx.map(|k| pts[k]);
            let mut n = (p[2] - p[0]).cross(p[3] - p[1]);
            if n.length_squared() < 1e-20 {
                n = (p[1] - p[0]).cross(p[3] - p[0]);
            }
            let lambert = if n.length_squared() > 0.0 { n.normalize().dot(toward).abs() } else { 1.0 };
            let t = idx.iter().map(|&k| rad[k]).sum::<f32>() / 4.0;
            let color = shade(viridis(0.1 + 0.9 * t as f64), 0.45 + 0.55 * lambert as f64);
            let d = p.iter().map(|&q| depth(q)).sum::<f64>() / 4.0;
            items.push((d, Item::Face { pts: p.map(proj), color }));
        }
    }
    // At least 2 px: plotters draws 1 px diagonals as a dotted, anti-aliased trail.
    let lw = (fs / 9.0).round().max(2.0) as u32;
    let mut line = |a: Vec3, b: Vec3, color: RGBColor, width: u32, pieces: usize| {
        for k in 0..pieces {
            let (p, q) = (a.lerp(b, k as f32 / pieces as f32), a.lerp(b, (k + 1) as f32 / pieces as f32));
            items.push((depth((p + q) * 0.5), Item::Segment { a: proj(p), b: proj(q), color, width }));
        }
    };
    for k in 0..96 {
        let (a, b) = (k as f32 / 96.0 * std::f32::consts::TAU, (k + 1) as f32 / 96.0 * std::f32::consts::TAU);
        line(Vec3::new(a.cos(), a.sin(), 0.0), Vec3::new(b.cos(), b.sin(), 0.0), GRID, 1, 1);
    }
    // Axes long enough to stand out of a Lambertian hemisphere (r = 1).
    let axes = [
        (Vec3::Z * 1.35, "N", INK),
        (Vec3::X * 1.35, "T", INK),
        (Vec3::Y * 1.2, "B", MUTED),
        (wi * 1.35, "ωi", INCIDENT),
    ];
    for (end, _, color) in axes {
        line(Vec3::ZERO, end, color, if color == INCIDENT { lw + 1 } else { lw }, 24);
    }
    line(Vec3::ZERO, -Vec3::X * 1.0, GRID, 1, 12);
    line(Vec3::ZERO, -Vec3::Y * 1.0, GRID, 1, 12);
    items.sort_by(|a, b| a.0.total_cmp(&b.0));

    // Fit everything (and room for the axis labels) into the panel.
    let header = if compact { 0.0 } else { fs * 1.45 * 2.0 + fs * 0.3 };
    let mut bounds = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    let mut grow = |(x, y): (f64, f64)| {
        bounds = (bounds.0.min(x), bounds.1.max(x), bounds.2.min(y), bounds.3.max(y));
    };
    for (_, it) in &items {
        match it {
            Item::Face { pts, .. } => pts.iter().for_each(|&p| grow(p)),
            Item::Segment { a, b, .. } => {
                grow(*a);
                grow(*b);
            }
        }
    }
    for (end, _, _) in axes {
        grow(proj(end * 1.08));
    }
    let m = fs * 1.2;
    let (w, h) = (aw as f64 - 2.0 * m, ah as f64 - header - 2.0 * m);
    let scale = (w / (bounds.1 - bounds.0)).min(h / (bounds.3 - bounds.2));
    let (ox, oy) = (
        m + (w - scale * (bounds.1 - bounds.0)) / 2.0 - scale * bounds.0,
        header + m + (h - scale * (bounds.3 - bounds.2)) / 2.0 + scale * bounds.3,
    );
    let px = |(x, y): (f64, f64)| ((ox + scale * x).round() as i32, (oy - scale * y).round() as i32);
    for (_, it) in &items {
        match it {
            Item::Face { pts, color } => {
                let p: Vec<(i32, i32)> = pts.iter().map(|&q| px(q)).collect();
                area.draw(&Polygon::new(p.clone(), color.filled())).map_err(de)?;
                // Outline in the face's own colour closes the hairline cracks between faces.
                area.draw(&PathElement::new(p, color.stroke_width(1))).map_err(de)?;
            }
            Item::Segment { a, b, color, width } => {
                area.draw(&PathElement::new(vec![px(*a), px(*b)], color.stroke_width(*width))).map_err(de)?;
            }
        }
    }
    let lbl = if compact { fs * 0.85 } else { fs };
    // Labels at the axis ends, each nudged right past any label it would overlap.
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    for (end, name, color) in axes {
        // Beyond the axis end, along its direction on screen.
        let (ex, ey) = px(proj(end));
        let (ox, oy) = px((0.0, 0.0));
        let (dx, dy) = ((ex - ox) as f64, (ey - oy) as f64);
        let len = dx.hypot(dy).max(1.0);
        let (mut x, y) = ((ex as f64 + dx / len * lbl * 0.9) as i32, (ey as f64 + dy / len * lbl * 0.9) as i32);
        let (w, h) = (text_width(area, name, lbl), (lbl * 1.2) as i32);
        while let Some(&(px0, _, px1, _)) =
            placed.iter().find(|b| x - w / 2 < b.2 && x + w / 2 > b.0 && y - h / 2 < b.3 && y + h / 2 > b.1)
        {
            x = px1.max(px0) + w / 2 + (lbl * 0.3) as i32;
        }
        placed.push((x - w / 2, y - h / 2, x + w / 2, y + h / 2));
        // A light backing keeps the label readable over the surface.
        let pad = (lbl * 0.2) as i32;
        area.draw(&Rectangle::new(
            [(x - w / 2 - pad, y - h / 2), (x + w / 2 + pad, y + h / 2)],
            PAPER.mix(0.8).filled(),
        ))
        .map_err(de)?;
        area.draw_text(name, &text(lbl, color, HPos::Center, VPos::Center), (x, y)).map_err(de)?;
    }
    if !compact {
        area.draw_text("(d) Lobe: r(ωo) = lum f(ωi, ωo)·cos θi, normalised to 1", &label(fs), (0, 0)).map_err(de)?;
        let note = if max > 0.0 {
            format!(
                "max {} 1/sr; colour by r; orthographic view from φ = {}, {} above the surface",
                num(max as f64),
                deg(cam_phi_deg),
                deg(CAMERA_ELEVATION)
            )
        } else {
            "f = 0 over the whole hemisphere for this ωi".to_string()
        };
        area.draw_text(&note, &text(fs * 0.8, MUTED, HPos::Left, VPos::Top), (0, (fs * 1.45) as i32)).map_err(de)?;
    }
    Ok(())
}
