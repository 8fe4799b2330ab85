//! `lobes render`: PNG and EXR output with known values, seeds and thread counts, and errors
//! that name the file and field and leave no file behind.

mod common;

use common::{lobes, ok, scratch};
use lobes_render::film::Image;
use lobes_render::texture::{Encoding, Texture};
use std::path::{Path, PathBuf};
use std::process::Output;

/// A Lambert sphere (albedo 0.5) lit by a point light of 9 W/sr at the camera, 3 units from its
/// nearest point, plus a dim grey environment so that the samples differ by seed.
fn scene_text() -> String {
    let env = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/env/studio.exr");
    format!(
        "[film]\nwidth = 24\nheight = 20\n[render]\nspp = 4\n\
         [camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov = 30\n\
         [environment]\nfile = {:?}\nscale = 0.001\n\
         [[lights]]\ntype = \"point\"\nposition = [0, 0, 4]\nintensity = 9\n\
         [[shapes]]\ntype = \"sphere\"\nmaterial = {{ model = \"lambert\", albedo = 0.5 }}\n",
        env.display().to_string()
    )
}

/// A scratch folder holding `scene.toml` with `text`.
fn with_scene(name: &str, text: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    (dir, scene)
}

fn render(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(extra);
    lobes(&args)
}

/// The names of the files in `dir`, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// The linear pixels of an EXR written by `lobes render`.
fn read_exr(path: &Path) -> Image {
    let t = Texture::load(path, Encoding::Linear).unwrap_or_else(|e| panic!("{e}"));
    let pixels = (0..t.height()).flat_map(|y| (0..t.width()).map(move |x| (x, y))).map(|(x, y)| {
        let p = t.texel(x, y).unwrap();
        glam::Vec3::new(p.x, p.y, p.z)
    });
    Image { width: t.width(), height: t.height(), pixels: pixels.collect() }
}

#[test]
fn writes_a_png_and_an_exr_of_the_same_image() {
    let (dir, scene) = with_scene("formats", &scene_text());
    let (png, exr) = (dir.join("out.png"), dir.join("out.exr"));
    ok(&render(&scene, &png, &[]));
    ok(&render(&scene, &exr, &[]));
    let linear = read_exr(&exr);
    assert_eq!((linear.width, linear.height), (24, 20));
    // The centre pixels see the sphere's nearest point head-on: L = (albedo / pi) I / d^2 with
    // I = 9 W/sr and d = 3, plus 0.1% of the studio environment's reflection (below 0.5%). The four
    // centre pixels cover directions within 0.9 degrees of the axis.
    let expected = 0.5 / std::f32::consts::PI;
    for (x, y) in [(11, 9), (12, 10)] {
        let v = linear.get(x, y);
        assert!((v.x - expected).abs() < 0.02 * expected, "pixel ({x}, {y}) = {v}, expected about {expected}");
    }
    // The PNG is the same linear image, tone-mapped: 8-bit sRGB at exposure 0.
    let decoded = image::open(&png).unwrap().to_rgb8();
    assert_eq!(decoded.dimensions(), (24, 20));
    assert_eq!(decoded.into_raw(), linear.to_srgb8(0.0));
    // --exposure scales the PNG only.
    let bright = dir.join("bright.png");
    ok(&render(&scene, &bright, &["--exposure", "1.5"]));
    assert_eq!(image::open(&bright).unwrap().to_rgb8().into_raw(), linear.to_srgb8(1.5));
    let bright_exr = dir.join("bright.exr");
    ok(&render(&scene, &bright_exr, &["--exposure", "1.5"]));
    assert_eq!(read_exr(&bright_exr), linear);
    assert_eq!(files(&dir), ["bright.exr", "bright.png", "out.exr", "out.png", "scene.toml"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_seed_changes_the_noise_and_the_thread_count_does_not() {
    let (dir, scene) = with_scene("seeds", &scene_text());
    let out = |name: &str, extra: &[&str]| {
        let p = dir.join(name);
        ok(&render(&scene, &p, extra));
        std::fs::read(&p).unwrap()
    };
    let one = out("t1.exr", &["--threads", "1", "--seed", "5"]);
    let two = out("t2.exr", &["--threads", "2", "--seed", "5"]);
    assert_eq!(one, two, "--threads 1 and --threads 2 differ");
    let again = out("again.exr", &["--seed", "5"]);
    assert_eq!(one, again);
    let other = out("s6.exr", &["--seed", "6"]);
    assert_ne!(one, other, "--seed 6 gives the image of --seed 5");
    // --spp overrides the scene's: a different sample count is a different image.
    let more = out("spp.exr", &["--seed", "5", "--spp", "5"]);
    assert_ne!(one, more);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs a failing render, checks its message names everything in `parts`, and that `dir` holds
/// only `scene.toml` afterwards (no output, no temporary file).
fn fails(dir: &Path, scene: &Path, out: &Path, extra: &[&str], parts: &[&str]) {
    let r = render(scene, out, extra);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{extra:?}: expected exit status 1; stderr: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    for p in parts {
        assert!(stderr.contains(p), "{extra:?}: {stderr:?} lacks {p:?}");
    }
    assert_eq!(files(dir), ["scene.toml"], "{extra:?} left files behind");
}

#[test]
fn bad_options_fail_without_writing_anything() {
    let (dir, scene) = with_scene("options", &scene_text());
    let png = dir.join("out.png");
    fails(&dir, &scene, &png, &["--spp", "0"], &["--spp", "[1, 1048576]", "found 0"]);
    fails(&dir, &scene, &png, &["--spp", "2000000000"], &["--spp", "[1, 1048576]", "2000000000"]);
    fails(&dir, &scene, &png, &["--threads", "0"], &["--threads"]);
    fails(&dir, &scene, &png, &["--exposure", "nan"], &["--exposure"]);
    fails(&dir, &scene, &dir.join("out.jpg"), &[], &["out.jpg", ".png", ".exr"]);
    fails(&dir, &scene, &dir.join("out"), &[], &["out", ".png", ".exr"]);
    // A folder that does not exist: the error names the output, and nothing is left there.
    fails(&dir, &scene, &dir.join("no-such-dir/out.png"), &[], &["no-such-dir/out.png"]);
    // An output that is a folder: the image is rendered and written to the temporary file, the
    // rename onto the folder fails, and the temporary file is removed.
    let folder = dir.join("taken.png");
    std::fs::create_dir(&folder).unwrap();
    let r = render(&scene, &folder, &[]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("taken.png"), "{stderr}");
    assert_eq!(files(&dir), ["scene.toml", "taken.png"]);
    assert!(std::fs::read_dir(&folder).unwrap().next().is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_scenes_fail_naming_the_file_and_field() {
    let (dir, scene) = with_scene("scenes", "");
    let png = dir.join("out.png");
    let s = scene.display().to_string();
    let missing = dir.join("missing.toml");
    let r = render(&missing, &png, &[]);
    assert_eq!(r.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(stderr.contains(&missing.display().to_string()) && stderr.contains("cannot read"), "{stderr}");
    assert_eq!(files(&dir), ["scene.toml"]);

    let write = |text: &str| std::fs::write(&scene, text).unwrap();
    // The unclosed array is noticed where the next line starts.
    write("[camera]\nposition = [0, 0, 4\nlook_at = [0, 0, 0]\n");
    fails(&dir, &scene, &png, &[], &[&format!("{s}:3:1:"), "expected"]);
    write(&scene_text().replace("fov = 30", "fov = \"wide\""));
    fails(&dir, &scene, &png, &[], &[&format!("{s}:9:"), "camera.fov", "expected a number"]);
    write(&scene_text().replace("spp = 4", "spp = 2000000000"));
    fails(&dir, &scene, &png, &[], &[&format!("{s}:5:"), "render.spp", "[1, 1048576]"]);
    write(&scene_text().replace("width = 24", "width = 1000000"));
    fails(&dir, &scene, &png, &[], &[&format!("{s}:2:"), "film.width", "[1, 16384]"]);
    write(&scene_text().replace("albedo = 0.5", "albedo = 0.5, albdo = 2"));
    fails(&dir, &scene, &png, &[], &[&s, "shapes[0].material", "albdo"]);
    write(&scene_text().replace("[[shapes]]\ntype = \"sphere\"", "[[shapes]]\ntype = \"sphere\"\nradus = 2"));
    fails(&dir, &scene, &png, &[], &[&s, "shapes[0].radus", "did you mean radius?"]);
    write(&scene_text().replace("type = \"sphere\"", "type = \"mesh\"\nfile = \"meshes/none.obj\""));
    fails(&dir, &scene, &png, &[], &[&s, "shapes[0].file", "meshes/none.obj"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ctrl_c_stops_the_render_and_writes_nothing() {
    let (dir, scene) = with_scene("interrupt", &scene_text());
    let out = dir.join("out.png");
    // Enough samples that the render is still running when the signal comes.
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_lobes"))
        .args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--spp", "100000"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(800));
    let killed = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let done = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(1), "{err}");
    assert!(err.contains("interrupted") && err.contains("no image was written"), "{err}");
    assert_eq!(files(&dir), ["scene.toml"]);
}

/// SIGKILL while the image is being written (no handler can run) leaves the destination holding
/// the previous complete file: the image goes to a temporary file beside it, renamed into place
/// only once complete. The kill comes as soon as the temporary file holds its first bytes, and
/// the test checks that it was still there (so the write was cut short).
#[test]
fn sigkill_during_the_write_keeps_the_previous_file() {
    use std::os::unix::process::ExitStatusExt;
    let (dir, scene) = with_scene("sigkill", &scene_text());
    // A 1024 x 1024 film: its file takes long enough to write (tens of milliseconds) that the
    // kill lands inside it.
    let big =
        scene_text().replace("width = 24\nheight = 20", "width = 1024\nheight = 1024").replace("spp = 4", "spp = 1");
    let big_scene = dir.join("big.toml");
    std::fs::write(&big_scene, big).unwrap();
    for name in ["out.exr", "out.png"] {
        let out = dir.join(name);
        ok(&render(&scene, &out, &[]));
        let previous = std::fs::read(&out).unwrap();
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_lobes"))
            .args(["render", big_scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
            .spawn()
            .unwrap();
        let tmp = lobes::io::temp_path_of(&out, child.id());
        let started = std::time::Instant::now();
        while !std::fs::metadata(&tmp).is_ok_and(|m| m.len() > 0) {
            assert!(child.try_wait().unwrap().is_none(), "{name}: the render ended before its file was seen");
            assert!(started.elapsed().as_secs() < 120, "{name}: no temporary file after 120 s");
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        child.kill().unwrap();
        let status = child.wait().unwrap();
        assert_eq!(status.signal(), Some(9), "{name}: {status:?}");
        assert!(tmp.exists(), "{name}: the temporary file was renamed before the kill");
        assert_eq!(std::fs::read(&out).unwrap(), previous, "{name}: the destination changed");
        std::fs::remove_file(&tmp).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `lobes bench --render` times the scenes it is given and reports what it rendered.
#[test]
fn bench_render_reports_samples_per_second() {
    let (_dir, scene) = with_scene("bench-render", &scene_text());
    let s = scene.to_str().unwrap();
    let out = lobes(&["bench", "--render", s, "--runs", "2", "--spp", "2", "--json"]);
    ok(&out);
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let row = &rows[0];
    assert_eq!((row["scene"].as_str(), row["width"].as_u64(), row["height"].as_u64()), (Some(s), Some(24), Some(20)));
    assert_eq!(row["spp"], 2);
    let (secs, rate) = (row["median_s"].as_f64().unwrap(), row["m_samples_per_s"].as_f64().unwrap());
    assert!(secs > 0.0 && rate > 0.0, "{row}");
    // The rate is the samples over the median time (the rate rounded to 0.01 in the JSON).
    let samples = 24.0 * 20.0 * 2.0;
    assert!((rate - samples / secs / 1e6).abs() <= 0.0051, "{row}");
    for (args, part) in [
        (vec!["bench", "--render"], "needs one or more scene files"),
        (vec!["bench", "--render", s, "--spp", "0"], "--spp must be in [1,"),
        (vec!["bench", "--render", "--gpu", s], "give one"),
        (vec!["bench", "--spp", "4"], "--spp applies to --render"),
        (vec!["bench", "--render", "/nonexistent/scene.toml"], "/nonexistent/scene.toml"),
    ] {
        let o = lobes(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(part), "{args:?}: {err}");
    }
}
