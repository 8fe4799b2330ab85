//! The render loop: pixels in parallel, each with its own numbers.
//!
//! Pixel `i` of a render with seed `s` draws its numbers ([`crate::sampler`]) from a seed hashed
//! from (s, i), so an image depends on the seed alone: not on the thread count or the order in
//! which threads take rows.

use crate::film::Image;
use crate::integrator::Stats;
use crate::packet::{LANES, Plan, packet_radiance};
use crate::sampler::{PixelSampler, mix64};
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// What a render produced.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub image: Image,
    pub stats: Stats,
    /// Samples taken (pixels x spp).
    pub samples: u64,
}

/// The sampler seed of pixel `index` for render seed `seed` (SplitMix64's finaliser, so nearby
/// pixels get unrelated numbers).
fn pixel_seed(seed: u64, index: u64) -> u64 {
    mix64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ index.wrapping_add(0xD1B5_4A32_D192_ED03))
}

/// Renders `scene` with `spp` samples per pixel. `progress(rows_done, rows_total)` is called as
/// rows finish (from worker threads); setting `cancel` stops the render early (the unfinished
/// rows stay black): `lobes render` sets it on Ctrl-C and then writes nothing.
pub fn render(scene: &Scene, progress: &(dyn Fn(u64, u64) + Sync), cancel: &AtomicBool) -> Rendered {
    render_with(scene, Plan::new(scene), progress, cancel)
}

/// [`render`] with the packet integrator's plan given ([`Plan::scalar`] renders the same image
/// lane by lane, shading points and lights, for tests).
pub fn render_with(scene: &Scene, plan: Plan, progress: &(dyn Fn(u64, u64) + Sync), cancel: &AtomicBool) -> Rendered {
    let (w, h) = (scene.film.width, scene.film.height);
    let spp = scene.spp;
    let mut image = Image::new(w, h);
    let done = AtomicU64::new(0);
    let stats: Stats = image
        .pixels
        .par_chunks_mut(w as usize)
        .enumerate()
        .map(|(y, row)| {
            let mut stats = Stats::default();
            if cancel.load(Ordering::Relaxed) {
                return stats;
            }
            for (x, px) in row.iter_mut().enumerate() {
                let index = y as u64 * w as u64 + x as u64;
                let mut sampler = PixelSampler::new(scene.sampler, pixel_seed(scene.seed, index));
                let mut sum = Vec3::ZERO;
                let bad_before = stats.bad_samples;
                let mut done = 0;
                while done < spp {
                    let n = (spp - done).min(LANES as u32) as usize;
                    let samples = done..done + n as u32;
                    sum += packet_radiance(scene, plan, x as u32, y as u32, samples, &mut sampler, &mut stats);
                    done += n as u32;
                }
                // A dropped (NaN or infinite) sample does not count: the pixel is the mean of the
                // good ones, and black only if none was good.
                let good = spp as u64 - (stats.bad_samples - bad_before);
                *px = if good > 0 { sum / good as f32 } else { Vec3::ZERO };
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, h as u64);
            stats
        })
        .reduce(Stats::default, |mut a, b| {
            a.add(&b);
            a
        });
    Rendered { image, stats, samples: w as u64 * h as u64 * spp as u64 }
}
