//! Render time of a scene file on a fixed number of threads, without the CLI (a quicker build for
//! profiling the integrator): the median of several renders, and samples per second.
//!
//! cargo run --profile profiling -p lobes-render --example render-bench -- SCENE.toml [SPP] [THREADS] [RUNS]
//!
//! The defaults are 64 spp, one thread and three runs. Under `perf record`, one run on one thread
//! gives a clean profile of the inner loop.

use lobes_render::render::render;
use lobes_render::scene_file;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: render-bench SCENE.toml [SPP] [THREADS] [RUNS]");
        std::process::exit(2);
    };
    let number = |i: usize, default: u32| args.get(i).map_or(default, |s| s.parse().expect("a whole number"));
    let (spp, threads, runs) = (number(2, 64), number(3, 1), number(4, 3));
    let mut scene = match scene_file::load(Path::new(path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    scene.spp = spp;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads as usize).build().expect("a thread pool");
    let mut times = Vec::new();
    for run in 0..runs {
        scene.seed = run as u64;
        let start = Instant::now();
        let r = pool.install(|| render(&scene, &|_, _| {}, &AtomicBool::new(false)));
        let t = start.elapsed().as_secs_f64();
        println!("run {run}: {t:.3} s, {:.2} M samples/s", r.samples as f64 / t / 1e6);
        times.push(t);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let samples = scene.film.width as f64 * scene.film.height as f64 * spp as f64;
    println!("median {median:.3} s, {:.2} M samples/s on {threads} thread(s)", samples / median / 1e6);
}
