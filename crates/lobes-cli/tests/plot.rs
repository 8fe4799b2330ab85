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

#[test]
fn gallery_writes_every_preset_a_contact_sheet_and_an_index() {
    let dir = scratch("gallery");
    let g = dir.join("g");
    ok(&lobes(&["gallery", "-o", g.to_str().unwrap(), "--size", "480x360"]));
    let index = std::fs::read_to_string(g.join("index.md")).unwrap();
    let names = lobes::presets::names();
    for name in &names {
        let img = image::open(g.join(format!("{name}.png"))).unwrap_or_else(|e| panic!("{name}.png: {e}")).to_rgb8();
        assert_eq!(img.dimensions(), (480, 360), "{name}");
        assert!(distinct_colours(&img) > 100, "{name}.png looks blank");
        assert!(index.contains(&format!("[{name}]({name}.png)")), "index.md lacks {name}");
    }
    let sheet = image::open(g.join("contact-sheet.png")).unwrap().to_rgb8();
    assert!(sheet.width() > 1000 && distinct_colours(&sheet) > 1000);
    // One PNG per preset plus the contact sheet, and the index; no temporary files.
    let files: Vec<String> =
        std::fs::read_dir(&g).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(files.len(), names.len() + 2, "{files:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
