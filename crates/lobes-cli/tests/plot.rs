//! `lobes plot` and `lobes gallery`, run as a user would: the built binary on real presets, its PNGs
//! decoded and inspected.

mod common;
use common::{lobes, ok, scratch};

use std::collections::HashSet;
use std::path::Path;

fn plot(material: &str, theta_i: &str, size: &str, path: &Path) -> image::RgbImage {
    ok(&lobes(&[
        "plot",
        material,
        "--theta-i",
        theta_i,
        "--phi-i",
        "20",
        "--size",
        size,
        "-o",
        path.to_str().unwrap(),
    ]));
    image::open(path).expect("the PNG decodes").to_rgb8()
}

fn distinct_colours(img: &image::RgbImage) -> usize {
    img.pixels().map(|p| p.0).collect::<HashSet<_>>().len()
}

#[test]
fn plot_writes_a_decodable_png_of_the_requested_size() {
    let dir = scratch("size");
    for (material, size, (w, h)) in
        [("phong_plastic", "800x600", (800, 600)), ("ggx_anisotropic", "900x700", (900, 700))]
    {
        let path = dir.join(format!("{material}.png"));
        let img = plot(material, "45", size, &path);
        assert_eq!(img.dimensions(), (w, h), "{material}");
        let n = distinct_colours(&img);
        assert!(n > 500, "{material}: only {n} distinct colours, the plot looks blank");
        // Nothing but the PNG is left behind (the write is atomic through a temporary file).
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert!(names.iter().all(|n| n.to_string_lossy().ends_with(".png")), "{names:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_plane_of_incidence_panel_follows_theta_i() {
    let dir = scratch("theta");
    let a = plot("phong_plastic", "0", "800x600", &dir.join("a.png"));
    let b = plot("phong_plastic", "60", "800x600", &dir.join("b.png"));
    // Panel (a): the top-left quadrant under the title band, without its two text lines.
    let (x0, x1, y0, y1) = (10, 390, 90, 300);
    let mut differ = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            if a.get_pixel(x, y) != b.get_pixel(x, y) {
                differ += 1;
            }
        }
    }
    let area = (x1 - x0) * (y1 - y0);
    assert!(differ > area / 50, "only {differ} of {area} pixels of panel (a) changed between theta_i 0 and 60");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_a_clear_error_and_writes_nothing() {
    let dir = scratch("bad");
    let out = dir.join("x.png");
    let o = out.to_str().unwrap();
    let missing = dir.join("no/such/folder/x.png");
    let gallery_dir = dir.join("g");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["plot", "phong_plastic", "--theta-i", "95", "-o", o], "--theta-i"),
        (vec!["plot", "phong_plastic", "--theta-i", "90", "-o", o], "[0, 90)"),
        (vec!["plot", "phong_plastic", "--theta-i", "-5", "-o", o], "--theta-i"),
        (vec!["plot", "phong_plastic", "--theta-i", "NaN", "-o", o], "--theta-i"),
        (vec!["plot", "phong_plastic", "--theta-i", "30", "--phi-i", "inf", "-o", o], "--phi-i"),
        (vec!["plot", "no_such_preset", "--theta-i", "30", "-o", o], "not a preset"),
        (vec!["plot", "phong_plastic", "--theta-i", "30", "-o", missing.to_str().unwrap()], "does not exist"),
        (vec!["plot", "phong_plastic", "--theta-i", "30", "-o", "x.jpg"], ".png"),
        (vec!["plot", "phong_plastic", "--theta-i", "30", "--size", "10x10", "-o", o], "out of range"),
        (vec!["plot", "phong_plastic", "--theta-i", "30", "--size", "wide", "-o", o], "WIDTHxHEIGHT"),
        (vec!["gallery", "-o", gallery_dir.to_str().unwrap(), "--theta-i", "100"], "--theta-i"),
        (vec!["gallery", "-o", gallery_dir.to_str().unwrap(), "--size", "2"], "--size"),
        (vec!["gallery", "-o", gallery_dir.to_str().unwrap(), "--size", "wide"], "--size"),
        (vec!["gallery", "-o", gallery_dir.to_str().unwrap(), "--spp", "0"], "--spp"),
        (vec!["gallery", "-o", gallery_dir.to_str().unwrap(), "--plot-size", "10x10"], "out of range"),
    ];
    for (args, needle) in cases {
        let r = lobes(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: the message does not mention {needle:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    assert!(!out.exists() && !dir.join("g").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Whether f changes when both directions turn about the normal, at a few fixed pairs and two
/// angles that are no symmetry of any model (an independent check of the gallery's own test).
fn changes_under_rotation(m: &lobes::Material) -> bool {
    use lobes::Bsdf;
    let dir = |theta: f32, phi: f32| {
        let (t, p) = (theta.to_radians(), phi.to_radians());
        glam::Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
    };
    let turn = |v: glam::Vec3, a: f32| glam::Quat::from_rotation_z(a.to_radians()) * v;
    let pairs =
        [(30.0, 10.0, 40.0, 200.0), (50.0, 100.0, 50.0, 270.0), (65.0, 200.0, 25.0, 60.0), (20.0, 0.0, 60.0, 150.0)];
    pairs.iter().any(|&(ti, pi, to, po)| {
        let (wi, wo) = (dir(ti, pi), dir(to, po));
        let f = m.eval(wi, wo);
        [37.0, 71.0].iter().any(|&a| {
            let g = m.eval(turn(wi, a), turn(wo, a));
            (f - g).abs().max_element() > 1e-3 * f.max_element().max(g.max_element())
        })
    })
}

/// Mean of the 8-bit values over the central `k` x `k` pixels.
fn centre_mean(img: &image::RgbImage, k: u32) -> f64 {
    let (x0, y0) = ((img.width() - k) / 2, (img.height() - k) / 2);
    let mut sum = 0.0;
    for y in y0..y0 + k {
        for x in x0..x0 + k {
            sum += img.get_pixel(x, y).0.iter().map(|&c| c as f64).sum::<f64>() / 3.0;
        }
    }
    sum / (k * k) as f64
}

#[test]
fn gallery_renders_and_plots_every_preset_with_contact_sheets_and_an_index() {
    let dir = scratch("gallery");
    let g = dir.join("g");
    let out = lobes(&["gallery", "-o", g.to_str().unwrap(), "--size", "24", "--spp", "2", "--plot-size", "480x360"]);
    ok(&out);
    let index = std::fs::read_to_string(g.join("index.md")).unwrap();
    assert!(index.contains("24 x 24 px") && index.contains("2 per pixel"), "index.md lacks the settings");
    let names = lobes::presets::names();
    let mut discs = 0;
    for name in &names {
        let page = image::open(g.join(format!("{name}.png"))).unwrap_or_else(|e| panic!("{name}.png: {e}")).to_rgb8();
        assert!(distinct_colours(&page) > 100, "{name}.png looks blank");
        let plot = image::open(g.join(format!("plots/{name}.png"))).unwrap().to_rgb8();
        assert_eq!(plot.dimensions(), (480, 360), "plots/{name}.png");
        assert!(distinct_colours(&plot) > 100, "plots/{name}.png looks blank");
        for link in
            [format!("[{name}]({name}.png)"), format!("(plots/{name}.png)"), format!("(renders/{name}-sphere.png)")]
        {
            assert!(index.contains(&link), "index.md lacks {link}");
        }
        let source = &lobes::presets::find(name).unwrap().source;
        assert!(index.contains(source.as_str()), "index.md lacks the source of {name}");

        let sphere = image::open(g.join(format!("renders/{name}-sphere.png"))).unwrap().to_rgb8();
        assert_eq!(sphere.dimensions(), (24, 24), "{name}");
        // The object fills the middle of the frame; auto-exposure keeps it visible.
        let m = centre_mean(&sphere, 6);
        assert!(m > 8.0, "{name}: the sphere is black (mean {m})");
        let disc = g.join(format!("renders/{name}-disc.png"));
        let anisotropic = changes_under_rotation(&lobes::presets::find(name).unwrap().material());
        assert_eq!(disc.exists(), anisotropic, "{name}: a disc render exists iff the preset is anisotropic");
        assert_eq!(index.contains(&format!("(renders/{name}-disc.png)")), anisotropic, "{name}: index.md");
        if anisotropic {
            discs += 1;
            let img = image::open(&disc).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), (24, 24), "{name}");
            let m = centre_mean(&img, 4);
            assert!(m > 8.0, "{name}: the disc is black (mean {m})");
        }
    }
    assert!(discs > 0 && discs < names.len(), "{discs} of {} presets are anisotropic", names.len());
    for sheet in ["contact-sheet.png", "plots/contact-sheet.png"] {
        let img = image::open(g.join(sheet)).unwrap().to_rgb8();
        assert!(img.width() > 900 && distinct_colours(&img) > 1000, "{sheet} looks blank");
    }
    // Exactly the expected files, and no temporary ones.
    let list = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    };
    assert_eq!(list(&g).len(), names.len() + 4, "{:?}", list(&g));
    assert_eq!(list(&g.join("plots")).len(), names.len() + 1);
    assert_eq!(list(&g.join("renders")).len(), names.len() + discs);
    std::fs::remove_dir_all(&dir).unwrap();
}
