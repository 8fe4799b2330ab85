//! The explorer page in a real browser: Debian's headless Chromium with WebGL 2 on SwiftShader,
//! driven through the DevTools protocol (`support`'s client). The page must load with no console
//! error, compile every preset's shader, show the library's numbers in its plots, keep working
//! after a bad material, and draw the lit sphere as `lobes render` does. The screenshots of
//! docs/explore.md are written here (`LOBES_EXPLORE_SHOTS=DIR`).
//!
//! Set `LOBES_BROWSER=/path/to/chromium` to use another browser; without one (no `chromium` on
//! the PATH) the tests fail and say so: scripts/setup.sh installs it.

mod support;

use lobes::Material;
use lobes::batch::{Rows, eval_rows};
use serde_json::{Value, json};
use support::{Page, open, server};

/// The batch evaluator on the page's direction lists (what `lobes eval --dirs` computes).
fn library_eval(m: &Material, wi: &[f64], wo: &[f64]) -> Vec<f32> {
    let n = wi.len().max(wo.len()) / 3;
    let rows = |d, len: usize| Rows { data: d, stride: if len == 3 { 0 } else { 3 }, offset: 0 };
    let mut f = vec![0f32; 3 * n];
    eval_rows(m, rows(wi, wi.len()), rows(wo, wo.len()), false, &mut f).unwrap();
    f
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap_or_else(|| panic!("not a list: {v}")).iter().map(|x| x.as_f64().unwrap()).collect()
}

fn floats(v: &Value) -> Vec<f32> {
    numbers(v).into_iter().map(|x| x as f32).collect()
}

/// The active material as the page holds it (the server's completed table), read by the library.
fn page_material(page: &Page) -> Material {
    let m = page.eval("return window.lobesExplore.state.slots[window.lobesExplore.state.active].material;");
    Material::from_value(&m, "the page's material").unwrap()
}

/// Every plot's numbers are the library's for the page's own directions: the polar plots, the 3D
/// lobe (the server's hemisphere grid), the theta_h / theta_d slice and the albedo curve.
fn assert_plots_are_the_librarys(page: &Page) {
    let m = page_material(page);
    let v = page.eval(
        "const s = window.lobesExplore.state; return { polar: s.polar[s.active], lobe: s.lobe, albedo: s.albedo[s.active], view: s.view };",
    );
    let (wi, wo) = (numbers(&v["polar"]["wi"]), numbers(&v["polar"]["wo"]));
    assert_eq!(wo.len(), 2 * 181 * 3);
    assert_eq!(floats(&v["polar"]["f"]), library_eval(&m, &wi, &wo), "polar plots");
    let grid = lobes_explore::api::hemisphere_grid(32, 64);
    assert_eq!(floats(&v["lobe"]["f"]), library_eval(&m, &numbers(&v["lobe"]["wi"]), &grid), "3D lobe");
    let a = &v["albedo"];
    let phi = v["view"]["phi_i"].as_f64().unwrap();
    for (k, t) in numbers(&a["theta_o"]).into_iter().enumerate() {
        let e = lobes::albedo::albedo_at(&m, t, phi, a["samples"].as_u64().unwrap() as usize, 0);
        assert_eq!(floats(&a["mean"][k]), e.mean.to_array(), "albedo at {t}");
        assert_eq!(floats(&a["stderr"][k]), e.stderr.to_array(), "albedo error at {t}");
    }
}

#[test]
fn the_page_loads_cleanly_and_every_presets_shader_compiles() {
    let addr = server(&[]);
    let page = open(addr, "");
    assert_eq!(page.errors(), Vec::<String>::new());
    let status = page.eval("return document.getElementById('status').textContent;");
    assert!(status.as_str().unwrap().starts_with("views updated"), "{status}");
    page.screenshot("explore-page.png");
    let failures = page.eval(
        "const out = {}; for (const name of Object.keys(window.lobesExplore.state.presets)) { \
           const r = await fetch('/api/glsl', { method: 'POST', body: JSON.stringify({ material: name, target: 'gles300' }) }); \
           const g = await r.json(); const t = performance.now(); \
           out[name] = { error: r.ok ? window.lobesExplore.compile(g.library_fast) || window.lobesExplore.compile(g.library) : g.error.text, ms: performance.now() - t }; } \
         return out;",
    );
    let presets = lobes::presets::all();
    assert_eq!(failures.as_object().unwrap().len(), presets.len());
    for p in presets {
        let r = &failures[&p.name];
        println!("{}: compiled and linked in {:.0} ms", p.name, r["ms"].as_f64().unwrap());
        assert_eq!(r["error"], Value::Null, "{}: {}", p.name, r["error"]);
    }
    assert_eq!(page.errors(), Vec::<String>::new());
}

#[test]
fn after_a_slider_change_the_plots_show_the_librarys_numbers() {
    let addr = server(&[]);
    let page = open(addr, "");
    assert_plots_are_the_librarys(&page);
    let before = page.eval("return window.lobesExplore.state.slots[0].material.alpha_x;");
    // Move the alpha_x slider as a user would: a new value and an input event.
    page.eval(
        "const r = document.querySelector('input[type=range][aria-label=alpha_x]'); r.value = '300'; \
         r.dispatchEvent(new Event('input')); await window.lobesExplore.settled(); return null;",
    );
    let after = page.eval("return window.lobesExplore.state.slots[0].material.alpha_x;");
    assert_ne!(before, after);
    let shown =
        page.eval("return Number(document.querySelector('input[type=number][aria-label=\"alpha_x value\"]').value);");
    assert_eq!(shown, after);
    assert_plots_are_the_librarys(&page);
    // The text box and the URL follow.
    let text = page.eval("return document.getElementById('text').value;");
    let m: Value = serde_json::from_str(text.as_str().unwrap()).unwrap();
    assert_eq!(m["alpha_x"], after);
    let hash = page.eval("return decodeURIComponent(location.hash.slice(1));");
    let state: Value = serde_json::from_str(hash.as_str().unwrap()).unwrap();
    assert_eq!(state["slots"][0]["alpha_x"], after);
    assert_eq!(page.errors(), Vec::<String>::new());
}

#[test]
fn a_bad_material_shows_its_error_and_the_page_keeps_working() {
    let addr = server(&[]);
    let page = open(addr, "");
    let bad = r#"{"model": "ward", "alpha_x": -1}"#;
    let shown = page.eval(&format!(
        "const t = document.getElementById('text'); t.value = {}; t.dispatchEvent(new Event('input')); \
         await window.lobesExplore.settled(); const e = document.getElementById('error'); \
         return {{ hidden: e.hidden, text: e.textContent }};",
        serde_json::to_string(bad).unwrap()
    ));
    let cli = Material::from_source(bad).unwrap_err().to_string();
    assert_eq!(shown, json!({ "hidden": false, "text": cli }));
    // The views keep the last good material; a preset picked next clears the error.
    page.eval(
        "const p = document.getElementById('preset'); p.value = 'satin'; p.dispatchEvent(new Event('change')); \
         await window.lobesExplore.settled(); return null;",
    );
    let shown = page.eval("const e = document.getElementById('error'); return { hidden: e.hidden, model: window.lobesExplore.state.slots[0].material.model };");
    assert_eq!(shown, json!({ "hidden": true, "model": "ashikhmin_shirley" }));
    assert_plots_are_the_librarys(&page);
    assert_eq!(page.errors(), Vec::<String>::new());
}

#[test]
fn compared_materials_come_back_from_the_link() {
    let addr = server(&[]);
    let state = json!({ "slots": ["satin", { "model": "ward", "alpha_x": 0.1, "alpha_y": 0.4 }], "active": 1, "view": { "theta_i": 30, "phi_i": 40 } });
    let hash = format!("#{}", urlencode(&state.to_string()));
    let page = open(addr, &hash);
    let v = page.eval(
        "const s = window.lobesExplore.state; return { n: s.slots.length, active: s.active, polar: s.polar.length, albedo: s.albedo.length, theta: s.view.theta_i };",
    );
    assert_eq!(v, json!({ "n": 2, "active": 1, "polar": 2, "albedo": 2, "theta": 30 }));
    assert_plots_are_the_librarys(&page);
    page.screenshot("explore-compare.png");
    assert_eq!(page.errors(), Vec::<String>::new());
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// `lobes render` of the lit view's scene: the page's sphere, camera and point light, the page's
/// material, direct lighting, 512 x 512, box filter.
fn cpu_render(material: &Value, light: [f64; 3], spp: u32) -> lobes_render::film::Image {
    cpu_render_shape(material, light, spp, "type = \"sphere\"\nradius = 1\n")
}

/// [`cpu_render`] with another shape table.
fn cpu_render_shape(material: &Value, light: [f64; 3], spp: u32, shape: &str) -> lobes_render::film::Image {
    let light = format!(
        "[[lights]]\ntype = \"point\"\nposition = [{}, {}, {}]\nintensity = 25\n",
        light[0] * 5.0,
        light[1] * 5.0,
        light[2] * 5.0
    );
    cpu_render_scene(material, spp, &light, shape)
}

/// `lobes render` of the page's camera (512 x 512, box filter, direct lighting) with `lighting`
/// (scene file tables) and one shape of the page's material.
fn cpu_render_scene(material: &Value, spp: u32, lighting: &str, shape: &str) -> lobes_render::film::Image {
    let mut scene: toml::Table = toml::from_str(&format!(
        "[film]\nwidth = 512\nheight = 512\nfilter = \"box\"\n[render]\nspp = {spp}\nintegrator = \"direct\"\n\
         [camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 30\n{lighting}[[shapes]]\n{shape}"
    ))
    .unwrap();
    let m = toml::Value::try_from(material).unwrap();
    scene["shapes"].as_array_mut().unwrap()[0].as_table_mut().unwrap().insert("material".into(), m);
    let text = toml::to_string(&scene).unwrap();
    let s = lobes_render::scene_file::from_str(&text, "lit-view.toml", std::path::Path::new("."))
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
    lobes_render::render::render(&s, &|_, _| {}, &std::sync::atomic::AtomicBool::new(false)).image
}

/// |page - CPU| luminance over the CPU image's peak, sorted, on the pixels that both images cover
/// with a 2-pixel margin (a pixel-centre sample against a box-filtered one differ at an outline
/// by coverage, not shading). The page's rows run bottom to top, the film's top to bottom.
fn lit_differences(gpu: &[f64], cpu: &lobes_render::film::Image) -> Vec<f64> {
    let lum = |r: f64, g: f64, b: f64| 0.2126 * r + 0.7152 * g + 0.0722 * b;
    // Page rows run bottom to top, the film's top to bottom.
    let at_gpu = |x: usize, y: usize| {
        let k = 4 * ((511 - y) * 512 + x);
        lum(gpu[k], gpu[k + 1], gpu[k + 2])
    };
    let at_cpu = |x: usize, y: usize| {
        let p = cpu.pixels[y * 512 + x];
        lum(p.x as f64, p.y as f64, p.z as f64)
    };
    let max = (0..512 * 512).map(|k| at_cpu(k % 512, k / 512)).fold(0.0, f64::max);
    let mut diffs = Vec::new();
    for y in 2..510 {
        for x in 2..510 {
            // Pixels lit in both images with their neighbours (shadowed pixels, black in the CPU
            // image, drop out).
            let inside = (y - 2..=y + 2).all(|j| (x - 2..=x + 2).all(|i| at_cpu(i, j) > 0.0 && at_gpu(i, j) > 0.0));
            if inside {
                diffs.push((at_gpu(x, y) - at_cpu(x, y)).abs() / max);
            }
        }
    }
    diffs.sort_by(f64::total_cmp);
    diffs
}

#[test]
fn after_a_slider_change_the_lit_sphere_matches_lobes_render() {
    let addr = server(&[]);
    let page = open(addr, "");
    let v = page.eval(
        "const r = document.querySelector('input[type=range][aria-label=alpha_y]'); r.value = '520'; \
         r.dispatchEvent(new Event('input')); await window.lobesExplore.settled(); \
         const s = window.lobesExplore.state; s.view.light = [0.3, 0.5, Math.sqrt(1 - 0.34)]; s.view.exposure = 1; \
         window.lobesExplore.drawLit(); \
         const gl = document.getElementById('lit').getContext('webgl2'); const screen = new Uint8Array(512 * 512 * 4); \
         gl.readPixels(0, 0, 512, 512, gl.RGBA, gl.UNSIGNED_BYTE, screen); \
         const pixels = Array.from(window.lobesExplore.readLinear()); s.view.exposure = 0; window.lobesExplore.drawLit(); \
         return { material: s.slots[0].material, light: s.view.light, pixels, screen: Array.from(screen) };",
    );
    let light: Vec<f64> = numbers(&v["light"]);
    let gpu = numbers(&v["pixels"]);
    let cpu = cpu_render(&v["material"], [light[0], light[1], light[2]], 16);
    let diffs = lit_differences(&gpu, &cpu);
    let q = |p: f64| diffs[((diffs.len() - 1) as f64 * p) as usize];
    println!(
        "{} pixels compared; |GPU - CPU| / max: median {:.2e}, 99% {:.2e}, max {:.2e}",
        diffs.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    assert!(diffs.len() > 40_000, "{} pixels", diffs.len());
    // The tolerance: half the pixels within 1e-4 of the peak, 99% within 1e-3 (f32 shading
    // against f32 shading: measured 4e-8 and 5e-7), every pixel within 10% (the box filter's
    // 16 samples average the highlight's steepest gradients; measured 4%).
    assert!(q(0.5) < 1e-4 && q(0.99) < 1e-3 && q(1.0) < 0.1, "{:e} {:e} {:e}", q(0.5), q(0.99), q(1.0));
    assert_ne!(v["material"]["alpha_y"], json!(0.22), "the slider moved alpha_y");
    // The screen (drawn straight by the point light's main) is the linear image times
    // 2^exposure in 8-bit sRGB: within one level, the rounding of two float evaluations.
    let screen = numbers(&v["screen"]);
    let srgb = |c: f64| {
        let c = c.clamp(0.0, 1.0);
        if c < 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
    };
    let mut worst = 0.0f64;
    for (k, (&s, &l)) in screen.iter().zip(&gpu).enumerate() {
        let want = if k % 4 == 3 { 255.0 } else { (255.0 * srgb(2.0 * l)).round() };
        worst = worst.max((s - want).abs());
    }
    assert!(worst <= 1.0, "the screen differs from the encoded linear image by {worst} levels");
    page.screenshot("explore-lit.png");
}

/// `lobes render` of the studio view's scene: the page's sphere and camera under
/// `scenes/env/studio.exr` (the map the server generates), direct lighting with MIS, 512 x 512,
/// box filter.
fn cpu_render_studio(material: &Value, spp: u32) -> lobes_render::film::Image {
    let env = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/env/studio.exr");
    let lighting = format!("[environment]\nfile = {:?}\n", env.canonicalize().unwrap().to_str().unwrap());
    cpu_render_scene(material, spp, &lighting, "type = \"sphere\"\nradius = 1\n")
}

/// Side of the blocks over which the studio comparison averages (pixels).
const BLOCK: usize = 8;

/// The studio view's sphere converges to `lobes render` of the same scene: after 16 and 128 passes
/// the page's 8 x 8 block means of luminance are compared with the CPU's at 256 samples per pixel,
/// over the blocks the sphere covers whole. The error must be small and must fall as the samples
/// grow (a biased estimator would stall at its bias). Measured: mean -6.9e-4 and rms 3.9e-2 of the
/// CPU's mean after 128 passes (the CPU's own 256 samples carry part of it), rms 9.6e-2 after 16.
#[test]
fn the_studio_view_converges_to_lobes_render() {
    let addr = server(&[]);
    let page = open(addr, "");
    let v = page.eval(&format!(
        "const x = window.lobesExplore; const sel = document.getElementById('lighting'); sel.value = 'studio'; \
         sel.dispatchEvent(new Event('input')); await x.settled(); \
         const blocks = () => {{ const p = x.readLinear(); const out = []; \
           for (let by = 0; by < 512 / {BLOCK}; by++) for (let bx = 0; bx < 512 / {BLOCK}; bx++) {{ let sum = 0; \
             for (let j = 0; j < {BLOCK}; j++) for (let i = 0; i < {BLOCK}; i++) {{ const k = 4 * ((by * {BLOCK} + j) * 512 + bx * {BLOCK} + i); \
               sum += 0.2126 * p[k] + 0.7152 * p[k + 1] + 0.0722 * p[k + 2]; }} \
             out.push(sum / {BLOCK2}); }} \
           return out; }}; \
         x.drawLit(); x.accumulate(16); const early = blocks(); const n_early = x.accumulate(0); \
         x.accumulate(112); const late = blocks(); const n_late = x.accumulate(0); \
         return {{ material: x.state.slots[0].material, early, late, n_early, n_late, \
           label: document.getElementById('samples').textContent }};",
        BLOCK2 = BLOCK * BLOCK
    ));
    assert_eq!((v["n_early"].as_u64(), v["n_late"].as_u64()), (Some(16), Some(128)), "{}", v["label"]);
    assert_eq!(v["label"], "128 samples per pixel");
    let cpu = cpu_render_studio(&v["material"], 256);
    let side = 512 / BLOCK;
    // The CPU's blocks, rows flipped to the page's bottom-to-top order, and which of them the
    // sphere covers whole (every pixel's centre within 0.97 of the outline's radius).
    let mut reference = vec![0.0; side * side];
    let mut inside = vec![true; side * side];
    let radius = 512.0 / 2.0 * (1.0 / 15f64.sqrt()) / (15f64.to_radians().tan());
    for y in 0..512 {
        for x in 0..512 {
            let p = cpu.pixels[(511 - y) * 512 + x];
            let b = (y / BLOCK) * side + x / BLOCK;
            reference[b] += (0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z) as f64 / (BLOCK * BLOCK) as f64;
            let (dx, dy) = (x as f64 + 0.5 - 256.0, y as f64 + 0.5 - 256.0);
            inside[b] &= (dx * dx + dy * dy).sqrt() < 0.97 * radius;
        }
    }
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    let picked: Vec<usize> = (0..side * side).filter(|&b| inside[b]).collect();
    let cpu_mean = mean(&picked.iter().map(|&b| reference[b]).collect::<Vec<_>>());
    let error = |page: &Value| {
        let page = numbers(page);
        let diffs: Vec<f64> = picked.iter().map(|&b| (page[b] - reference[b]) / cpu_mean).collect();
        let rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt();
        (mean(&diffs), rms)
    };
    let (early_bias, early_rms) = error(&v["early"]);
    let (late_bias, late_rms) = error(&v["late"]);
    println!(
        "{} blocks; (page - CPU) / CPU mean: 16 passes mean {early_bias:.2e} rms {early_rms:.2e}; \
         128 passes mean {late_bias:.2e} rms {late_rms:.2e}",
        picked.len()
    );
    assert!(picked.len() > 600, "{} blocks", picked.len());
    assert!(late_bias.abs() < 0.01 && late_rms < 0.06, "{late_bias:e} {late_rms:e}");
    assert!(early_rms > 1.5 * late_rms, "{early_rms:e} against {late_rms:e}: the error does not fall with the samples");
    assert_eq!(page.errors(), Vec::<String>::new());
    page.screenshot("explore-studio.png");
}

/// The lit view draws with the driver's `pow` (`glsl::fragment_library_fast`). On the notes'
/// Lafortune fit, whose exponents reach 196, its sphere differs from the same page drawn with the
/// exact powers (`glsl::fragment_library`) by less than 1e-4 of the peak anywhere (measured
/// 8.5e-6), and matches `lobes render` as the meshes do: median below 1e-4 of the peak, 95th
/// percentile below 1e-3, 99th below 1e-2 (measured 1.1e-7, 5.6e-4, and 1.5e-3 at the 99th percentile
/// with either power: the 16 box-filtered samples of the CPU average the sharp highlight's
/// gradient, where the page samples the pixel centre).
#[test]
fn with_the_drivers_pow_the_lafortune_sphere_matches_lobes_render() {
    let addr = server(&[]);
    let page = open(addr, "");
    let v = page.eval(
        "const x = window.lobesExplore; const p = document.getElementById('preset'); p.value = 'matte_finished_steel'; \
         p.dispatchEvent(new Event('change')); await x.settled(); x.state.view.light = [-0.2, 0.3, Math.sqrt(1 - 0.13)]; \
         const s = x.state.slots[0]; x.drawLit(); const fast = Array.from(x.readLinear()); \
         const keep = s.glsl.library_fast; s.glsl.library_fast = s.glsl.library; x.drawLit(); \
         const exact = Array.from(x.readLinear()); s.glsl.library_fast = keep; x.drawLit(); \
         return { material: s.material, light: x.state.view.light, fast, exact, native: keep.includes('#define LOBES_NATIVE_MATH') };",
    );
    assert_eq!(v["material"]["model"], "lafortune");
    assert_eq!(v["native"], true);
    let (fast, exact) = (numbers(&v["fast"]), numbers(&v["exact"]));
    let peak = exact.iter().fold(0.0, |m: f64, &x| m.max(x));
    let apart = fast.iter().zip(&exact).fold(0.0, |m: f64, (a, b)| m.max((a - b).abs())) / peak;
    let light = numbers(&v["light"]);
    let cpu = cpu_render(&v["material"], [light[0], light[1], light[2]], 16);
    let diffs = lit_differences(&fast, &cpu);
    let q = |p: f64| diffs[((diffs.len() - 1) as f64 * p) as usize];
    println!(
        "driver's pow against exact: {apart:.2e} of the peak; {} pixels compared with lobes render; \
         |GPU - CPU| / max: median {:.2e}, 95% {:.2e}, 99% {:.2e}",
        diffs.len(),
        q(0.5),
        q(0.95),
        q(0.99)
    );
    assert!(apart > 0.0 && apart < 1e-4, "{apart:e}");
    assert!(diffs.len() > 40_000, "{} pixels", diffs.len());
    assert!(q(0.5) < 1e-4 && q(0.95) < 1e-3 && q(0.99) < 1e-2, "{:e} {:e} {:e}", q(0.5), q(0.95), q(0.99));
}

/// The shape table of a shipped mesh as the page places it (`/api/meshes`): the file, the
/// placement into the unit ball and the tangent source.
fn mesh_shape(m: &lobes_explore::meshes::LitMesh) -> String {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/meshes");
    let t = -m.centre / m.radius;
    let tangent = match m.tangent {
        lobes_explore::meshes::Tangent::Mikktspace => "\"mikktspace\"".to_string(),
        lobes_explore::meshes::Tangent::AxisX => "{ type = \"axis\", direction = [1, 0, 0] }".to_string(),
    };
    format!(
        "type = \"mesh\"\nfile = {:?}\nscale = {:e}\ntranslate = [{:e}, {:e}, {:e}]\ntangent = {tangent}\n",
        dir.join(m.file).canonicalize().unwrap().to_str().unwrap(),
        1.0 / m.radius,
        t.x,
        t.y,
        t.z
    )
}

/// On every shipped mesh, the lit view under the point light matches `lobes render` of the same
/// scene (the page's camera, light and material; the mesh placed as the page places it, with its
/// tangent source), on the pixels lit in both with a 2-pixel margin (the view casts no shadow
/// rays: pixels the CPU finds in shadow drop out). Tolerance, as a fraction of the peak: median
/// below 1e-4, 95th percentile below 1e-3, 99th below 1e-2 (the box filter's 16 samples straddle
/// the pillow's flat faces and the blob's and knot's shadow edges, where the page samples the
/// pixel centre). Measured: median 5.7e-7, 1.9e-7, 1.6e-6; 95% 1.5e-5, 1.1e-4, 8.9e-5; 99%
/// 3.5e-3, 9.2e-4, 3.1e-3 (blob, pillow, knot).
#[test]
fn the_lit_meshes_match_lobes_render() {
    let addr = server(&[]);
    let page = open(addr, "");
    let light = [0.3, 0.5, (1.0f64 - 0.34).sqrt()];
    let meshes = lobes_explore::meshes::all();
    for m in &meshes {
        let v = page.eval(&format!(
            "const x = window.lobesExplore; const o = document.getElementById('object'); o.value = {:?}; \
             o.dispatchEvent(new Event('input')); await x.settled(); x.state.view.light = [{}, {}, {}]; x.drawLit(); \
             return {{ material: x.state.slots[0].material, pixels: Array.from(x.readLinear()) }};",
            m.name, light[0], light[1], light[2]
        ));
        let gpu = numbers(&v["pixels"]);
        let cpu = cpu_render_shape(&v["material"], light, 16, &mesh_shape(m));
        let diffs = lit_differences(&gpu, &cpu);
        let q = |p: f64| diffs[((diffs.len() - 1) as f64 * p) as usize];
        println!(
            "{}: {} pixels compared; |GPU - CPU| / max: median {:.2e}, 95% {:.2e}, 99% {:.2e}",
            m.name,
            diffs.len(),
            q(0.5),
            q(0.95),
            q(0.99)
        );
        assert!(diffs.len() > 15_000, "{}: {} pixels", m.name, diffs.len());
        assert!(
            q(0.5) < 1e-4 && q(0.95) < 1e-3 && q(0.99) < 1e-2,
            "{}: {:e} {:e} {:e}",
            m.name,
            q(0.5),
            q(0.95),
            q(0.99)
        );
        if m.name == "knot" {
            page.screenshot("explore-knot.png");
        }
    }
    assert_eq!(page.errors(), Vec::<String>::new());
}

/// A measured material named on the command line opens in the page; its plots are the
/// library's, and the lit view says why it draws nothing (measured data has no GLSL form). A
/// model fitted to it from the page joins it in the plots and is drawn.
#[test]
fn a_measured_file_from_the_command_line_is_explored() {
    let file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/measured/paper_white_rgb.bsdf");
    let file = file.canonicalize().unwrap_or_else(|e| panic!("{}: {e} (the shared RGL files)", file.display()));
    let addr = server(&[file.to_str().unwrap()]);
    let page = open(addr, "");
    let v = page.eval("const s = window.lobesExplore.state; return { model: s.slots[0].material.model, status: document.getElementById('status').textContent };");
    assert_eq!(v["model"], "measured");
    assert!(v["status"].as_str().unwrap().contains("is not drawn"), "{v}");
    assert_plots_are_the_librarys(&page);
    // Fit Ward to it from the page: the fit joins as the second material, is `lobes fit`'s, is
    // overlaid in the plots with the library's values, and the lit view draws it.
    let v = page.eval(
        "const x = window.lobesExplore; document.getElementById('fitbox').open = true; document.getElementById('fit-model').value = 'ward'; \
         document.getElementById('fit').click(); await x.settled(); const s = x.state; \
         const right = Array.from(x.readLinear()).filter((_, k) => k % 4 === 0 && (k / 4) % 512 >= 256 && (k / 4) % 512 < 512); \
         return { n: s.slots.length, fit: s.slots[1].material, polar: s.polar[1], \
           result: document.getElementById('fit-result').textContent, lit: right.filter((r) => r > 0).length, \
           status: document.getElementById('status').textContent };",
    );
    assert_eq!(v["n"], 2, "{v}");
    let data = Material::from_source(file.to_str().unwrap()).unwrap();
    let want = {
        use lobes::fit::{FitData, FitOptions, Space, SpaceOptions};
        let opts = FitOptions::default();
        let fd = FitData::from_material(&data, lobes::fit::data::DEFAULT_PAIRS, opts.seed).unwrap();
        let space =
            Space::new("ward", &SpaceOptions { fixes: vec![], init: None, lobes: None, isotropic: fd.isotropic })
                .unwrap();
        lobes::fit::fit(&fd, &space, &opts, &|_| true).unwrap()
    };
    assert_eq!(v["fit"], lobes::material::complete_value(&want.value, "the fit").unwrap());
    assert!(v["result"].as_str().unwrap().contains("final loss"), "{v}");
    let fit = Material::from_value(&v["fit"], "the fit").unwrap();
    let (wi, wo) = (numbers(&v["polar"]["wi"]), numbers(&v["polar"]["wo"]));
    assert_eq!(floats(&v["polar"]["f"]), library_eval(&fit, &wi, &wo), "the fit's polar plots");
    assert!(v["lit"].as_u64().unwrap() > 20_000, "the fit is drawn in the right half: {v}");
    assert!(v["status"].as_str().unwrap().contains("material 1 is not drawn"), "{v}");
    assert_eq!(page.errors(), Vec::<String>::new());
    page.screenshot("explore-fit.png");
}

/// The sphere and the disc are drawn as a polygon around their outline, and the sphere under the
/// point light as one around its lit part (explore.js `objectCorners`): a white Lambert object
/// must be lit on every pixel whose centre's ray (the page's camera, as `lit_hit` casts it, here
/// in f64) meets it where the light reaches (cos_i > 0), and black on every other pixel. For the
/// disc the light is on the camera's axis behind it, which lights every point the camera sees; the
/// sphere is lit from there, from the default direction (83% of it lit), from the side, from
/// below and behind (a crescent) and from straight behind (nothing lit). Rays that pass within
/// 1e-4 of the outline, or meet the sphere within 1e-3 of the terminator (|cos_i| < 1e-3), may go
/// either way (f32 against f64).
#[test]
fn the_object_polygons_cover_every_pixel_their_objects_hit() {
    let addr = server(&[]);
    let page = open(addr, "");
    let (tx, s60, c60) = ((15.0f64).to_radians().tan(), (60.0f64).to_radians().sin(), (60.0f64).to_radians().cos());
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    };
    let cases = [
        ("disc", [0.0, 0.0, 1.0]),
        ("sphere", [0.0, 0.0, 1.0]),
        ("sphere", [-0.45, 0.55, 0.7]),
        ("sphere", [1.0, 0.0, 0.0]),
        ("sphere", [0.3, -0.5, -0.81]),
        ("sphere", [0.0, 0.0, -1.0]),
    ];
    for (object, light) in cases {
        let light = norm(light);
        let v = page.eval(&format!(
            "const x = window.lobesExplore; const p = document.getElementById('preset'); p.value = 'white_lambert'; \
             p.dispatchEvent(new Event('change')); const o = document.getElementById('object'); o.value = {object:?}; \
             o.dispatchEvent(new Event('input')); await x.settled(); x.state.view.light = {light:?}; x.drawLit(); \
             return Array.from(x.readLinear());"
        ));
        let gpu = numbers(&v);
        // The page's light: the direction at 5 units (explore.js LIGHT_DISTANCE).
        let lp = light.map(|c| 5.0 * c);
        let (mut hit, mut lit_count, mut wrong) = (0, 0, Vec::new());
        for y in 0..512 {
            for x in 0..512 {
                // Page rows run bottom to top, as gl_FragCoord does.
                let ndc = [2.0 * (x as f64 + 0.5) / 512.0 - 1.0, 2.0 * (y as f64 + 0.5) / 512.0 - 1.0];
                let d = norm([ndc[0] * tx, ndc[1] * tx, -1.0]);
                // The camera at (0, 0, 4): the sphere's discriminant, or the disc's radius at the
                // ray's crossing of its plane (normal (0, sin 60, cos 60) through the origin); and
                // the cosine of the light's direction at the hit with the normal.
                let (edge, cos_i) = if object == "sphere" {
                    let b = 4.0 * d[2];
                    let disc = 16.0 - b * b;
                    let t = -b - (b * b - 15.0).max(0.0).sqrt();
                    let p = [t * d[0], t * d[1], 4.0 + t * d[2]];
                    let to = norm([lp[0] - p[0], lp[1] - p[1], lp[2] - p[2]]);
                    (1.0 - disc, p[0] * to[0] + p[1] * to[1] + p[2] * to[2])
                } else {
                    let s = -(4.0 * c60) / (d[1] * s60 + d[2] * c60);
                    let p = [s * d[0], s * d[1], 4.0 + s * d[2]];
                    (1.0 - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt(), 1.0)
                };
                let lit = gpu[4 * (y * 512 + x)] > 0.0;
                let want = edge > 0.0 && cos_i > 0.0;
                hit += usize::from(edge > 0.0);
                lit_count += usize::from(want);
                if lit != want && edge.abs() > 1e-4 && cos_i.abs() > 1e-3 {
                    wrong.push((x, y, edge, cos_i));
                }
            }
        }
        println!("{object}, light {light:.2?}: {hit} pixels hit, {lit_count} lit");
        assert!(hit > 60_000, "{object}: {hit} pixels");
        assert!(
            wrong.is_empty(),
            "{object}, light {light:?}: {} pixels wrong, e.g. {:?}",
            wrong.len(),
            &wrong[..wrong.len().min(5)]
        );
    }
    assert_eq!(page.errors(), Vec::<String>::new());
}

/// After a change the studio view shows a preview at once, one sample per pixel at a quarter of
/// the resolution each way (explore.js PREVIEW_SHRINK), and starts its full-resolution passes
/// once the view has been still for REFINE_DELAY_MS. The preview is the same image: its mean
/// luminance over the sphere (pixel centres within 0.9 of the outline's radius) and over the
/// background (beyond 1.1 of it) are the converged view's within 5% (one sample per coarse pixel
/// over about 9,000 and 4,000 of them, a fixed draw: measured 2.7% and 0.0%).
#[test]
fn the_studio_view_previews_a_change_then_refines() {
    let addr = server(&[]);
    let page = open(addr, "");
    let v = page.eval(
        "const x = window.lobesExplore; const sel = document.getElementById('lighting'); sel.value = 'studio'; \
         sel.dispatchEvent(new Event('input')); await x.settled(); x.drawLit(); \
         const label = document.getElementById('samples').textContent; const preview = Array.from(x.readLinear(true)); \
         await new Promise((r) => setTimeout(r, 1500)); const refined = document.getElementById('samples').textContent; \
         x.accumulate(127); return { label, refined, preview, full: Array.from(x.readLinear()) };",
    );
    assert_eq!(v["label"], "preview (1 sample per 4 x 4 pixels)");
    let refined = v["refined"].as_str().unwrap();
    assert!(refined.ends_with("per pixel") && !refined.starts_with("0 "), "{refined}");
    let (preview, full) = (numbers(&v["preview"]), numbers(&v["full"]));
    assert_eq!((preview.len(), full.len()), (128 * 128 * 4, 512 * 512 * 4));
    // The outline's radius in pixels of a side of `n` (the studio test's).
    let means = |p: &[f64], n: usize| {
        let radius = n as f64 / 2.0 * (1.0 / 15f64.sqrt()) / 15f64.to_radians().tan();
        let (mut inside, mut outside) = ((0.0, 0), (0.0, 0));
        for y in 0..n {
            for x in 0..n {
                let r = ((x as f64 + 0.5 - n as f64 / 2.0).powi(2) + (y as f64 + 0.5 - n as f64 / 2.0).powi(2)).sqrt();
                let k = 4 * (y * n + x);
                let l = 0.2126 * p[k] + 0.7152 * p[k + 1] + 0.0722 * p[k + 2];
                if r < 0.9 * radius {
                    inside = (inside.0 + l, inside.1 + 1);
                } else if r > 1.1 * radius {
                    outside = (outside.0 + l, outside.1 + 1);
                }
            }
        }
        (inside.0 / inside.1 as f64, outside.0 / outside.1 as f64)
    };
    let ((pi, po), (fi, fo)) = (means(&preview, 128), means(&full, 512));
    println!("sphere: preview {pi:.5}, converged {fi:.5}; background: preview {po:.5}, converged {fo:.5}");
    assert!((pi / fi - 1.0).abs() < 0.05 && (po / fo - 1.0).abs() < 0.05, "{pi} {fi} {po} {fo}");
    assert_eq!(page.errors(), Vec::<String>::new());
}
