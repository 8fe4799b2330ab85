//! `lobes diff`: how far two linear images are apart (renderer comparisons, convergence).

use anyhow::{Context, Result, bail};
use std::path::Path;

/// A linear RGB image read from an EXR (or any format the image crate reads, as linear data).
fn read(path: &Path) -> Result<(u32, u32, Vec<f32>)> {
    let img = image::open(path).with_context(|| format!("cannot read the image {}", path.display()))?;
    let rgb = img.to_rgb32f();
    Ok((rgb.width(), rgb.height(), rgb.into_raw()))
}

/// Statistics of `b - a` over every pixel and channel.
pub struct Diff {
    /// Mean of b - a per channel.
    pub mean: [f64; 3],
    /// Standard error of `mean` per channel: the sample standard deviation of the pixels' b - a
    /// over the square root of their count. For two independent renders of one scene that is the
    /// noise of `mean` (their pixels are independent estimates), so a mean difference within a
    /// few standard errors is no disagreement; one render against a reference of far lower noise
    /// gives the render's own.
    pub se: [f64; 3],
    /// Root mean square of b - a over all channels.
    pub rmse: f64,
    pub mean_abs: f64,
    /// 99.9th percentile of |b - a|.
    pub p999: f64,
}

pub fn diff(a: &[f32], b: &[f32]) -> Diff {
    let n = a.len() as f64;
    let mut mean = [0.0f64; 3];
    let mut sq = 0.0;
    let mut abs: Vec<f64> = Vec::with_capacity(a.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let d = (*y - *x) as f64;
        mean[i % 3] += d;
        sq += d * d;
        abs.push(d.abs());
    }
    let pixels = n / 3.0;
    mean.iter_mut().for_each(|m| *m /= pixels);
    // Second pass: the spread about the mean (one pixel has no spread: 0).
    let mut dev = [0.0f64; 3];
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let d = (*y - *x) as f64 - mean[i % 3];
        dev[i % 3] += d * d;
    }
    let se = dev.map(|v| if pixels > 1.0 { (v / (pixels - 1.0) / pixels).sqrt() } else { 0.0 });
    abs.sort_unstable_by(f64::total_cmp);
    let p999 = abs[((abs.len() - 1) as f64 * 0.999).round() as usize];
    Diff { mean, se, rmse: (sq / n).sqrt(), mean_abs: abs.iter().sum::<f64>() / n, p999 }
}

pub fn run(a: &Path, b: &Path, json: bool) -> Result<()> {
    let (wa, ha, pa) = read(a)?;
    let (wb, hb, pb) = read(b)?;
    if (wa, ha) != (wb, hb) {
        bail!("{} is {wa}x{ha} but {} is {wb}x{hb}", a.display(), b.display());
    }
    if let Some(i) = pa.iter().chain(&pb).position(|v| !v.is_finite()) {
        bail!("value {i} of the images is not finite");
    }
    let d = diff(&pa, &pb);
    if json {
        println!(
            "{{\"mean\": [{:e}, {:e}, {:e}], \"se\": [{:e}, {:e}, {:e}], \"rmse\": {:e}, \"mean_abs\": {:e}, \"p999\": {:e}}}",
            d.mean[0], d.mean[1], d.mean[2], d.se[0], d.se[1], d.se[2], d.rmse, d.mean_abs, d.p999
        );
    } else {
        println!(
            "mean (b - a) per channel: {:.6} {:.6} {:.6} (standard errors {:.6} {:.6} {:.6})",
            d.mean[0], d.mean[1], d.mean[2], d.se[0], d.se[1], d.se[2]
        );
        println!("rmse {:.6}  mean |b - a| {:.6}  99.9th percentile |b - a| {:.6}", d.rmse, d.mean_abs, d.p999);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::diff;

    #[test]
    fn the_mean_difference_comes_with_its_standard_error() {
        // Two pixels, b - a = (1, 2, 3) and (3, 4, 7): means (2, 3, 5); per channel the sample
        // standard deviations sqrt(2), sqrt(2), sqrt(8) over sqrt(2 pixels).
        let a = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let b = [1.0, 2.0, 3.0, 4.0, 5.0, 8.0];
        let d = diff(&a, &b);
        assert_eq!(d.mean, [2.0, 3.0, 5.0]);
        assert_eq!(d.se, [1.0, 1.0, 2.0]);
        assert_eq!(d.rmse, ((1.0 + 4.0 + 9.0 + 9.0 + 16.0 + 49.0) / 6.0f64).sqrt());
        // Equal images: no difference and no spread.
        let same = diff(&a, &a);
        assert_eq!((same.mean, same.se, same.rmse), ([0.0; 3], [0.0; 3], 0.0));
    }
}
