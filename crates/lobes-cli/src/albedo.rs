//! `lobes albedo`: the directional albedo E(ωo) = ∫ f(ωi, ωo) cos θi dωi of a material, by
//! importance sampling through [`lobes::albedo::directional_albedo`], as a function of θo (and of
//! φo for anisotropic materials), printed as a table or JSON and optionally plotted.
//!
//! E > 1 means the model reflects more energy than it receives from that direction; an
//! energy-conserving BRDF has E ≤ 1 everywhere.

use anyhow::{Context, Result, bail};
use glam::Vec3;
use lobes::Material;
use lobes::albedo::{Albedo, albedo_at};
use lobes_plot::curves::{self, Chart, Curve, Panel, Point};
use std::path::{Path, PathBuf};

/// The outgoing polar angles θo (degrees): every 5° from the normal, and 89° for grazing.
pub const THETAS: [f64; 19] =
    [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0, 89.0];

/// The outgoing azimuths φo (degrees, from the tangent T toward B) of an anisotropic material.
/// Together with the model's own symmetries these cover the tangent, the bitangent and both
/// diagonals; a material need not be mirror-symmetric about T, so 135° is measured as well as 45°.
pub const ANISOTROPIC_PHIS: [f64; 4] = [0.0, 45.0, 90.0, 135.0];

pub use lobes::albedo::{DEFAULT_SAMPLES, MAX_SAMPLES};

/// What `lobes albedo` was asked for.
pub struct Args {
    pub material: String,
    pub phi: Option<f64>,
    pub plot: Option<PathBuf>,
    pub samples: usize,
    pub seed: u64,
    pub json: bool,
}

/// One measured direction.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub theta_o: f64,
    pub phi_o: f64,
    pub albedo: Albedo,
}

/// `lobes albedo`.
pub fn run(args: &Args) -> Result<()> {
    // Every argument is checked before the (possibly long) measurement starts.
    if !(1..=MAX_SAMPLES).contains(&args.samples) {
        bail!("--samples {}: allowed 1 to {MAX_SAMPLES} (2^30) per direction", args.samples);
    }
    if let Some(phi) = args.phi.filter(|p| !p.is_finite()) {
        bail!("--phi must be a finite angle in degrees (from the tangent T toward B); got {phi}");
    }
    if let Some(out) = &args.plot {
        lobes_plot::check_png("--plot", out)?;
    }
    let material = Material::from_source(&args.material)?;
    let (name, source) = describe(&args.material);
    let isotropic = lobes::albedo::is_isotropic(&material);
    let phis: Vec<f64> = match (args.phi, isotropic) {
        (Some(p), _) => vec![p.rem_euclid(360.0)],
        (None, true) => vec![0.0],
        (None, false) => ANISOTROPIC_PHIS.to_vec(),
    };
    let rows = measure(&material, &phis, args.samples, args.seed);
    if let Some(r) = rows.iter().find(|r| !(r.albedo.mean.is_finite() && r.albedo.stderr.is_finite())) {
        bail!(
            "the {} model's sampler returned non-finite weights at θo = {}°, φo = {}° (E = {}); \
             this is a bug in the model or its sampler",
            material.info().name,
            r.theta_o,
            r.phi_o,
            r.albedo.mean
        );
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json(&rows)).context("formatting the JSON")?);
    } else {
        print_table(&name, &material, isotropic, &rows, args);
    }
    if let Some(out) = &args.plot {
        let info = material.info();
        let png = curves::render(&chart(&name, source.as_deref(), info, &rows, args.samples, args.seed))?;
        lobes::io::write_bytes_atomic(out, &png).context("writing the plot")?;
    }
    Ok(())
}

/// E for every θo in [`THETAS`] at every φo of `phis`, φo-major ([`albedo_at`] for each).
pub fn measure(m: &Material, phis: &[f64], samples: usize, seed: u64) -> Vec<Row> {
    let mut rows = Vec::with_capacity(phis.len() * THETAS.len());
    for &phi_o in phis {
        for &theta_o in &THETAS {
            rows.push(Row { theta_o, phi_o, albedo: albedo_at(m, theta_o, phi_o, samples, seed) });
        }
    }
    rows
}

/// Rec. 709 / sRGB luminance.
pub fn luminance(v: Vec3) -> f64 {
    0.2126 * v.x as f64 + 0.7152 * v.y as f64 + 0.0722 * v.z as f64
}

/// An upper bound on the standard error of the luminance of E: the channels' estimates share
/// their samples, so their errors are correlated, and Σ c_k σ_k bounds σ(Σ c_k E_k) whatever the
/// correlation (it is exact for a grey material, whose channels are identical).
pub fn luminance_stderr(a: &Albedo) -> f64 {
    luminance(a.stderr)
}

/// Whether every row's three channels agree (to 1e-6 relative): the plot then shows one curve per
/// φo instead of one panel per channel.
fn is_grey(rows: &[Row]) -> bool {
    rows.iter().all(|r| {
        let v = r.albedo.mean;
        v.max_element() - v.min_element() <= 1e-6 * v.max_element()
    })
}

// ------------------------------------------------------------------------------------------------
// Output

/// An `f32` as the shortest decimal that reads back to it (0.8, not 0.800000011920929).
fn short(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

fn json(rows: &[Row]) -> serde_json::Value {
    let rgb = |v: Vec3| serde_json::json!([short(v.x), short(v.y), short(v.z)]);
    serde_json::Value::Array(
        rows.iter()
            .map(|r| {
                serde_json::json!({
                    "theta_o": r.theta_o,
                    "phi_o": r.phi_o,
                    "albedo": rgb(r.albedo.mean),
                    "stderr": rgb(r.albedo.stderr),
                })
            })
            .collect(),
    )
}

fn print_table(name: &str, m: &Material, isotropic: bool, rows: &[Row], args: &Args) {
    let info = m.info();
    let phis: Vec<String> = dedup(rows.iter().map(|r| r.phi_o)).iter().map(|p| format!("{p}")).collect();
    println!(
        "# directional albedo E(wo) = integral of f(wi, wo) cos(theta_i) dwi: {name}, {} ({})",
        info.name, info.title
    );
    println!(
        "# {}; phi_o = {} deg; {} importance samples per row, seed {}; stderr = standard error of E",
        if isotropic { "isotropic (f unchanged by rotations about the normal)" } else { "anisotropic" },
        phis.join(", "),
        args.samples,
        args.seed
    );
    println!(
        "# {:>7} {:>7} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "theta_o", "phi_o", "E_r", "E_g", "E_b", "stderr_r", "stderr_g", "stderr_b"
    );
    for r in rows {
        let (e, s) = (r.albedo.mean, r.albedo.stderr);
        println!(
            "  {:>7} {:>7} {:>10.6} {:>10.6} {:>10.6} {:>10.3e} {:>10.3e} {:>10.3e}",
            r.theta_o, r.phi_o, e.x, e.y, e.z, s.x, s.y, s.z
        );
    }
    let lum = |r: &&Row| luminance(r.albedo.mean);
    if let (Some(hi), Some(lo)) =
        (rows.iter().max_by(|a, b| lum(a).total_cmp(&lum(b))), rows.iter().min_by(|a, b| lum(a).total_cmp(&lum(b))))
    {
        for (what, r) in [("largest", hi), ("smallest", lo)] {
            println!(
                "# {what} E (luminance): {:.4} ± {:.1e} at theta_o = {}, phi_o = {}",
                luminance(r.albedo.mean),
                luminance_stderr(&r.albedo),
                r.theta_o,
                r.phi_o
            );
        }
        let over = rows.iter().filter(|r| luminance(r.albedo.mean) > 1.0 + 4.0 * luminance_stderr(&r.albedo)).count();
        println!("# rows with E (luminance) above 1 by more than 4 standard errors: {over} of {}", rows.len());
    }
}

/// The distinct values of `xs`, in order of first appearance.
fn dedup(xs: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for x in xs {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

/// A display name for the material source, and where its numbers come from: a preset's name and
/// source, a file's name, or "inline JSON" with the JSON itself.
fn describe(source: &str) -> (String, Option<String>) {
    let s = source.trim();
    let path = Path::new(s);
    if s.starts_with('{') {
        let compact = serde_json::from_str::<serde_json::Value>(s).map(|v| v.to_string()).unwrap_or_else(|_| s.into());
        ("inline JSON".into(), Some(compact))
    } else if s.ends_with(".toml") || s.ends_with(".json") || path.exists() {
        (path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| s.to_string()), None)
    } else {
        (s.to_string(), lobes::presets::find(s).map(|p| p.source.clone()))
    }
}

/// The albedo chart: one panel of luminance (grey materials) or one curve per channel (a single
/// φo), else one panel per channel with a curve per φo.
fn chart(
    name: &str,
    source: Option<&str>,
    info: &lobes::params::ModelInfo,
    rows: &[Row],
    samples: usize,
    seed: u64,
) -> Chart {
    let phis = dedup(rows.iter().map(|r| r.phi_o));
    let grey = is_grey(rows);
    let curve = |phi: f64, value: &dyn Fn(&Albedo) -> (f64, f64), label: String, color| Curve {
        label,
        color,
        points: rows
            .iter()
            .filter(|r| r.phi_o == phi)
            .map(|r| {
                let (y, se) = value(&r.albedo);
                Point { x: r.theta_o, y, err: 2.0 * se }
            })
            .collect(),
    };
    let channel = |c: usize| move |a: &Albedo| (a.mean[c] as f64, a.stderr[c] as f64);
    let phi_label = |p: f64| format!("φo = {}°", curves::num(p));
    let (panels, what) = if grey {
        let curves =
            phis.iter().enumerate().map(|(k, &p)| curve(p, &channel(0), phi_label(p), curves::palette(k))).collect();
        (vec![Panel { title: String::new(), curves }], "E (R = G = B)")
    } else if phis.len() == 1 {
        let p = phis[0];
        let curves = ["R", "G", "B"]
            .iter()
            .enumerate()
            .map(|(c, n)| curve(p, &channel(c), format!("{n}, {}", phi_label(p)), curves::CHANNELS[c]))
            .collect();
        (vec![Panel { title: String::new(), curves }], "E per channel")
    } else {
        let panels = ["red", "green", "blue"]
            .iter()
            .enumerate()
            .map(|(c, n)| Panel {
                title: format!("{n} channel"),
                curves: phis
                    .iter()
                    .enumerate()
                    .map(|(k, &p)| curve(p, &channel(c), phi_label(p), curves::palette(k)))
                    .collect(),
            })
            .collect();
        (panels, "E per channel")
    };
    let mut subtitle: Vec<String> = source.map(|s| truncate(s, 190)).into_iter().collect();
    subtitle.push(format!(
        "E(ωo) = ∫ f(ωi, ωo) cos θi dωi by importance sampling, {samples} samples per point (seed {seed}); \
         error bars ±2 standard errors; E > 1 reflects more than it receives."
    ));
    Chart {
        title: format!("{name} — {} ({}): directional albedo E(θo)", info.name, info.title),
        subtitle,
        x_desc: "θo [deg]".into(),
        y_desc: what.into(),
        x_range: (0.0, 90.0),
        reference: Some(1.0),
        panels,
    }
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n { s.to_string() } else { format!("{}…", s.chars().take(n - 1).collect::<String>()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_do_not_depend_on_their_neighbours() {
        let m = Material::preset("brushed_aluminium").unwrap();
        let all = measure(&m, &ANISOTROPIC_PHIS, 4096, 3);
        let one = measure(&m, &[90.0], 4096, 3);
        assert_eq!(all.len(), 4 * THETAS.len());
        for (a, b) in all[2 * THETAS.len()..3 * THETAS.len()].iter().zip(&one) {
            assert_eq!(a.albedo, b.albedo);
        }
    }

    #[test]
    fn short_floats() {
        assert_eq!(short(0.8), 0.8);
        assert_eq!(short(1.0 / 3.0), 0.33333334);
    }
}
