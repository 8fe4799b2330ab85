//! The explorer's speed: frames per second of the lit sphere (512 x 512, point light), passes
//! per second of its studio view (one sample per pixel each) and the time from a change to the
//! studio's preview on the screen (median of 3 runs of 5) for every analytic preset in headless
//! Chromium on SwiftShader, and the time an API eval of 65,536 pairs
//! (the 3D lobe's largest grid) takes to answer, request sent to response read, over loopback.
//! Medians of repeated runs; `cargo bench -p lobes-explore` (docs/explore.md quotes it), or
//! `cargo bench -p lobes-explore -- PRESET...` for some presets only.

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let addr = support::server(&[]);
    let body = serde_json::json!({ "material": "brushed_aluminium", "wi": [0.3, 0.2, 0.93], "wo": { "hemisphere": [256, 256] } })
        .to_string();
    let times: Vec<f64> = (0..41)
        .map(|_| {
            let t = Instant::now();
            let (status, answer) = support::request(addr, "POST", "/api/eval", body.as_bytes());
            assert!(status == 200 && answer.len() > 1 << 20, "status {status}");
            t.elapsed().as_secs_f64() * 1e3
        })
        .skip(1)
        .collect();
    println!(
        "API eval of 65536 pairs (brushed_aluminium): median {:.2} ms over {} requests",
        median(times.clone()),
        times.len()
    );

    let page = support::open(addr, "");
    println!(
        "lit sphere, 512 x 512, SwiftShader: point light frames per second (median of 9 runs of 20), studio passes per second and ms to a studio preview (medians of 3 runs of 5)"
    );
    let (mut worst, mut worst_studio, mut worst_preview) = (f64::INFINITY, f64::INFINITY, 0.0f64);
    // Cargo passes `--bench` (and any option given after `--`); the other arguments name presets.
    let only: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    for p in lobes::presets::all().iter().filter(|p| only.is_empty() || only.iter().any(|n| *n == p.name)) {
        let v = page.eval(&format!(
            "const x = window.lobesExplore; const l = document.getElementById('lighting'); \
             const p = document.getElementById('preset'); p.value = {:?}; p.dispatchEvent(new Event('change')); \
             l.value = 'point'; l.dispatchEvent(new Event('input')); await x.settled(); const point = []; \
             for (let i = 0; i < 9; i++) point.push(x.frameRate(20)); \
             l.value = 'studio'; l.dispatchEvent(new Event('input')); await x.settled(); const studio = []; \
             for (let i = 0; i < 3; i++) studio.push(x.passRate(5)); \
             const preview = []; for (let i = 0; i < 3; i++) preview.push(x.previewRate(5)); return {{ point, studio, preview }};",
            p.name
        ));
        let runs = |k: &str| v[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<f64>>();
        let point = runs("point");
        // The fastest run: what the machine does when nothing else takes its cores.
        let best = point.iter().copied().fold(0.0, f64::max);
        let (fps, studio) = (median(point), median(runs("studio")));
        // Milliseconds from a change to its preview on the screen.
        let preview = 1e3 / median(runs("preview"));
        worst_preview = worst_preview.max(preview);
        worst = worst.min(fps);
        worst_studio = worst_studio.min(studio);
        println!(
            "  {:28} {:16} {fps:6.1} fps (best run {best:5.1}) {studio:6.1} passes/s {preview:6.1} ms preview",
            p.name,
            p.value["model"].as_str().unwrap_or("")
        );
    }
    println!(
        "slowest preset: {worst:.1} fps, {worst_studio:.1} studio passes/s, {worst_preview:.1} ms to a studio preview"
    );
    assert!(page.errors().is_empty(), "{:?}", page.errors());
}
