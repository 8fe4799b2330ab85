//! Line charts with error bars (as `lobes albedo --plot` draws them): one or more panels side by
//! side sharing the y axis range, each with curves of points, a dashed horizontal reference line,
//! a title, subtitle lines and a legend. Rendered into memory and returned as PNG bytes, for
//! [`lobes::io::write_bytes_atomic`].

use super::draw::*;
use anyhow::Result;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

pub use super::draw::{CHANNELS, num};
pub use plotters::style::RGBColor;

/// One measured value with the half-height of its error bar.
#[derive(Debug, Clone, Copy)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    /// The error bar spans y - err to y + err.
    pub err: f64,
}

/// A curve: points joined by lines, with markers and error bars.
#[derive(Debug, Clone)]
pub struct Curve {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<Point>,
}

/// One chart panel.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Drawn above the panel; empty for none.
    pub title: String,
    pub curves: Vec<Curve>,
}

/// A figure of panels side by side.
#[derive(Debug, Clone)]
pub struct Chart {
    pub title: String,
    /// Lines of text under the title.
    pub subtitle: Vec<String>,
    pub x_desc: String,
    pub y_desc: String,
    pub x_range: (f64, f64),
    /// A dashed horizontal line at this y.
    pub reference: Option<f64>,
    pub panels: Vec<Panel>,
}

/// Distinct colours for curves that are not colour channels (Okabe & Ito's colour-blind-safe
/// palette), cycling.
pub fn palette(k: usize) -> RGBColor {
    const P: [RGBColor; 7] = [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(230, 159, 0),
        RGBColor(86, 180, 233),
        RGBColor(20, 20, 20),
    ];
    P[k % P.len()]
}

/// The y range's top: above every error bar and the reference line, rounded up to a multiple of a
/// readable step.
fn y_top(chart: &Chart) -> f64 {
    let data = chart
        .panels
        .iter()
        .flat_map(|p| &p.curves)
        .flat_map(|c| &c.points)
        .map(|p| p.y + p.err.max(0.0))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let raw = data.max(chart.reference.unwrap_or(0.0)) * 1.06;
    if raw.is_nan() || raw <= 0.0 {
        return 1.0;
    }
    let step = nice_scale(raw).1 / 2.0;
    (raw / step).ceil() * step
}

/// Renders the chart as PNG bytes.
pub fn render(chart: &Chart) -> Result<Vec<u8>> {
    fonts()?;
    let n = chart.panels.len().max(1) as u32;
    let size = if n == 1 { Size { w: 1500, h: 950 } } else { Size { w: 760 * n, h: 900 } };
    let fs = 19.0;
    let small = fs * 0.85;
    let mut canvas = Canvas::new(size);
    {
        let root = canvas.area();
        root.fill(&PAPER).map_err(de)?;
        let pad = (fs * 0.9) as i32;
        let line = fs * 1.45;
        root.draw_text(&chart.title, &label(fs * 1.35), (pad, (fs * 0.6) as i32)).map_err(de)?;
        let mut y = fs * 0.6 + fs * 1.35 * 1.5;
        for sub in &chart.subtitle {
            root.draw_text(sub, &text(small, MUTED, HPos::Left, VPos::Top), (pad, y as i32)).map_err(de)?;
            y += line;
        }
        // Legend: the first panel's curves (every panel has the same ones), the error bars and the
        // reference line.
        y += fs * 0.3;
        let ly = (y + small * 0.6) as i32;
        let mut x = pad;
        let lw = 3;
        if let Some(p) = chart.panels.first() {
            for c in &p.curves {
                let len = (fs * 2.0) as i32;
                root.draw(&PathElement::new(vec![(x, ly), (x + len, ly)], c.color.stroke_width(lw))).map_err(de)?;
                root.draw(&Circle::new((x + len / 2, ly), (fs * 0.28) as i32, c.color.filled())).map_err(de)?;
                x += len + (fs * 0.4) as i32;
                root.draw_text(&c.label, &text(small, INK, HPos::Left, VPos::Center), (x, ly)).map_err(de)?;
                x += text_width(&root, &c.label, small) + (fs * 1.2) as i32;
            }
        }
        // The error-bar key only where some point has an error bar.
        if chart.panels.iter().flat_map(|p| &p.curves).flat_map(|c| &c.points).any(|p| p.err > 0.0) {
            let bar = (fs * 0.6) as i32;
            root.draw(&PathElement::new(vec![(x + bar / 2, ly - bar), (x + bar / 2, ly + bar)], MUTED.stroke_width(2)))
                .map_err(de)?;
            for dy in [-bar, bar] {
                root.draw(&PathElement::new(vec![(x, ly + dy), (x + bar, ly + dy)], MUTED.stroke_width(2)))
                    .map_err(de)?;
            }
            x += bar + (fs * 0.4) as i32;
            let s = "±2 standard errors";
            root.draw_text(s, &text(small, INK, HPos::Left, VPos::Center), (x, ly)).map_err(de)?;
            x += text_width(&root, s, small) + (fs * 1.2) as i32;
        }
        if let Some(r) = chart.reference {
            let len = (fs * 2.4) as i32;
            root.draw(&DashedPathElement::new(vec![(x, ly), (x + len, ly)], 8, 5, INK.stroke_width(2))).map_err(de)?;
            x += len + (fs * 0.4) as i32;
            root.draw_text(&format!("y = {}", num(r)), &text(small, INK, HPos::Left, VPos::Center), (x, ly))
                .map_err(de)?;
        }
        y += line + fs * 0.4;

        let (_, body) = root.split_vertically(y as u32);
        let top = y_top(chart);
        let panels = body.split_evenly((1, n as usize));
        for (panel, area) in chart.panels.iter().zip(&panels) {
            draw_panel(&area.margin(0, (fs * 0.6) as i32, pad, pad), chart, panel, top, fs)?;
        }
        root.present().map_err(de)?;
    }
    canvas.png()
}

fn draw_panel(area: &Area, chart: &Chart, panel: &Panel, top: f64, fs: f64) -> Result<()> {
    let small = fs * 0.85;
    let head = if panel.title.is_empty() { 0 } else { (fs * 1.6) as u32 };
    if !panel.title.is_empty() {
        area.draw_text(&panel.title, &label(fs), ((fs * 4.0) as i32, 0)).map_err(de)?;
    }
    let (_, area) = area.split_vertically(head);
    let (x0, x1) = chart.x_range;
    let mut cc = ChartBuilder::on(&area)
        .margin_top((fs * 0.5) as u32)
        .margin_right((fs * 0.8) as u32)
        .x_label_area_size((fs * 3.0) as u32)
        .y_label_area_size((fs * 4.0) as u32)
        .build_cartesian_2d(x0..x1, 0.0..top)
        .map_err(de)?;
    let axis = text(small, INK, HPos::Center, VPos::Center);
    cc.configure_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(GRID)
        .x_desc(chart.x_desc.as_str())
        .y_desc(chart.y_desc.as_str())
        .x_labels(((x1 - x0) / 10.0).round() as usize + 1)
        .y_labels(11)
        .x_label_formatter(&|v| num(*v))
        .y_label_formatter(&|v| num(*v))
        .label_style(axis.clone())
        .axis_desc_style(axis)
        .draw()
        .map_err(de)?;
    if let Some(r) = chart.reference {
        cc.draw_series(std::iter::once(DashedPathElement::new(vec![(x0, r), (x1, r)], 10, 7, INK.stroke_width(2))))
            .map_err(de)?;
    }
    // Error-bar caps are a fixed width in pixels, converted to x units.
    let xr = cc.plotting_area().get_pixel_range().0;
    let (px0, px1) = (xr.start, xr.end);
    let cap = 0.3 * fs * (x1 - x0) / ((px1 - px0).max(1) as f64);
    // Widest first, so that coinciding curves show as stacked stripes rather than hiding each other.
    let n = panel.curves.len();
    for (k, c) in panel.curves.iter().enumerate() {
        let width = 3 + 2 * (n - 1 - k).min(3) as u32;
        let pts: Vec<&Point> = c.points.iter().filter(|p| p.y.is_finite() && p.err.is_finite()).collect();
        let bar = c.color.mix(0.75).stroke_width(2);
        for p in &pts {
            let (lo, hi) = ((p.y - p.err).max(0.0), (p.y + p.err).min(top));
            if hi - lo > 0.0 {
                cc.draw_series([
                    PathElement::new(vec![(p.x, lo), (p.x, hi)], bar),
                    PathElement::new(vec![(p.x - cap, lo), (p.x + cap, lo)], bar),
                    PathElement::new(vec![(p.x - cap, hi), (p.x + cap, hi)], bar),
                ])
                .map_err(de)?;
            }
        }
        cc.draw_series(LineSeries::new(pts.iter().map(|p| (p.x, p.y)), c.color.stroke_width(width))).map_err(de)?;
        let r = (fs * 0.2) as i32 + width as i32 / 2;
        cc.draw_series(pts.iter().map(|p| Circle::new((p.x, p.y), r, c.color.filled()))).map_err(de)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_png() {
        let curve = |k: usize| Curve {
            label: format!("c{k}"),
            color: palette(k),
            points: (0..10).map(|i| Point { x: i as f64 * 10.0, y: 0.5 + 0.1 * k as f64, err: 0.02 }).collect(),
        };
        for n in [1, 3] {
            let chart = Chart {
                title: "test".into(),
                subtitle: vec!["sub".into()],
                x_desc: "x".into(),
                y_desc: "y".into(),
                x_range: (0.0, 90.0),
                reference: Some(1.0),
                panels: (0..n).map(|_| Panel { title: "p".into(), curves: vec![curve(0), curve(1)] }).collect(),
            };
            let png = render(&chart).unwrap();
            let img = image::load_from_memory(&png).unwrap();
            assert_eq!(img.width(), if n == 1 { 1500 } else { 760 * n as u32 });
        }
    }

    #[test]
    fn y_range_covers_the_data_and_the_reference() {
        let chart = |y: f64| Chart {
            title: String::new(),
            subtitle: Vec::new(),
            x_desc: String::new(),
            y_desc: String::new(),
            x_range: (0.0, 90.0),
            reference: Some(1.0),
            panels: vec![Panel {
                title: String::new(),
                curves: vec![Curve { label: String::new(), color: INK, points: vec![Point { x: 0.0, y, err: 0.1 }] }],
            }],
        };
        assert_eq!(y_top(&chart(0.5)), 1.25);
        assert!(y_top(&chart(2.6)) >= 2.7 && y_top(&chart(2.6)) <= 3.5);
    }
}
