//! `lobes albedo`, run as a user would: the built binary's table, JSON and PNG on known materials.

mod common;
use common::{lobes, ok, scratch};

use serde_json::Value;

/// One row of `--json`.
#[derive(Debug)]
struct Row {
    theta: f64,
    phi: f64,
    e: [f64; 3],
    se: [f64; 3],
}

fn rows(args: &[&str]) -> Vec<Row> {
    let mut all = vec!["albedo"];
    all.extend_from_slice(args);
    all.push("--json");
    let out = lobes(&all);
    ok(&out);
    let v: Value = serde_json::from_slice(&out.stdout).expect("--json prints JSON");
    let rgb = |x: &Value| -> [f64; 3] {
        let a = x.as_array().expect("an RGB list");
        assert_eq!(a.len(), 3);
        [a[0].as_f64().unwrap(), a[1].as_f64().unwrap(), a[2].as_f64().unwrap()]
    };
    v.as_array()
        .expect("a JSON list")
        .iter()
        .map(|r| {
            assert_eq!(r.as_object().unwrap().len(), 4, "{r}");
            Row {
                theta: r["theta_o"].as_f64().unwrap(),
                phi: r["phi_o"].as_f64().unwrap(),
                e: rgb(&r["albedo"]),
                se: rgb(&r["stderr"]),
            }
        })
        .collect()
}

const THETAS: [f64; 19] =
    [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0, 89.0];

#[test]
fn lambert_reflects_its_albedo_at_every_angle() {
    let r = rows(&["white_lambert", "--samples", "65536"]);
    assert_eq!(r.len(), 19);
    for (row, t) in r.iter().zip(THETAS) {
        assert_eq!((row.theta, row.phi), (t, 0.0));
        for c in 0..3 {
            // Cosine sampling makes every weight exactly the albedo: the error is f32 rounding.
            assert!((row.e[c] - 0.8).abs() <= 4.0 * row.se[c] + 1e-5, "{row:?}");
        }
    }
}

#[test]
fn normalised_phong_reflects_everything_at_normal_incidence() {
    let r = rows(&[r#"{"model": "phong", "diffuse": 0, "specular": 1, "exponent": 20}"#, "--samples", "262144"]);
    assert_eq!(r.len(), 19, "phong is isotropic");
    let normal = &r[0];
    assert_eq!(normal.theta, 0.0);
    assert!((normal.e[0] - 1.0).abs() <= 4.0 * normal.se[0] + 1e-5, "{normal:?}");
    // Toward grazing part of the lobe is cut off by the horizon.
    let grazing = r.last().unwrap();
    assert_eq!(grazing.theta, 89.0);
    assert!(grazing.e[0] < 0.7, "{grazing:?}");
}

#[test]
fn anisotropic_materials_get_four_azimuths() {
    let r = rows(&["brushed_aluminium", "--samples", "4096"]);
    assert_eq!(r.len(), 19 * 4);
    for (k, phi) in [0.0, 45.0, 90.0, 135.0].into_iter().enumerate() {
        for (j, t) in THETAS.into_iter().enumerate() {
            let row = &r[k * 19 + j];
            assert_eq!((row.theta, row.phi), (t, phi));
            assert!(row.e.iter().all(|e| e.is_finite() && *e > 0.0), "{row:?}");
            assert!(row.se.iter().all(|s| s.is_finite() && *s >= 0.0), "{row:?}");
        }
    }
    // Along the grooves and across them the material differs toward grazing.
    let (along, across) = (&r[16], &r[2 * 19 + 16]);
    assert!((along.e[0] - across.e[0]).abs() > 4.0 * (along.se[0] + across.se[0]), "{along:?} {across:?}");
    // --phi picks one azimuth; a negative one is wrapped into [0, 360).
    let one = rows(&["brushed_aluminium", "--samples", "4096", "--phi", "-45"]);
    assert_eq!(one.len(), 19);
    assert!(one.iter().all(|row| row.phi == 315.0), "{one:?}");
    // A row does not depend on which other azimuths were measured with it.
    let ninety = rows(&["brushed_aluminium", "--samples", "4096", "--phi", "90"]);
    for (a, b) in ninety.iter().zip(&r[2 * 19..3 * 19]) {
        assert_eq!(a.e, b.e);
    }
}

#[test]
fn isotropic_presets_get_one_azimuth() {
    for m in ["white_lambert", "phong_plastic", "blinn_plastic", "clay", "matte_finished_steel"] {
        let r = rows(&[m, "--samples", "1024"]);
        assert_eq!(r.len(), 19, "{m}");
        assert!(r.iter().all(|row| row.phi == 0.0), "{m}");
    }
    for m in ["ggx_anisotropic", "banks_brushed", "silk_fibres", "satin", "anisotropic_steel_lafortune"] {
        assert_eq!(rows(&[m, "--samples", "1024"]).len(), 19 * 4, "{m}");
    }
}

#[test]
fn the_seed_decides_the_estimates() {
    let args = |seed: &'static str| vec!["rolled_brass", "--samples", "4096", "--phi", "30", "--seed", seed];
    let (a, b, c) = (rows(&args("1")), rows(&args("1")), rows(&args("2")));
    assert!(a.iter().zip(&b).all(|(x, y)| x.e == y.e && x.se == y.se));
    assert!(a.iter().zip(&c).any(|(x, y)| x.e != y.e));
}

#[test]
fn the_table_has_a_header_and_one_line_per_direction() {
    let out = lobes(&["albedo", "satin", "--samples", "2048", "--phi", "10"]);
    ok(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("satin") && text.contains("ashikhmin_shirley"), "{text}");
    assert!(text.contains("theta_o") && text.contains("stderr_b"), "{text}");
    let data: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(data.len(), 19);
    for (row, t) in data.iter().zip(THETAS) {
        assert_eq!(row.len(), 8, "{row:?}");
        assert_eq!((row[0], row[1]), (t, 10.0));
    }
    assert!(text.contains("# largest E (luminance)"), "{text}");
}

#[test]
fn plot_writes_a_decodable_png() {
    let dir = scratch("plot");
    for (m, w) in [("white_lambert", 1500), ("phong_plastic", 1500), ("brushed_aluminium", 2280)] {
        let png = dir.join(format!("{m}.png"));
        let out = lobes(&["albedo", m, "--samples", "2048", "--plot", png.to_str().unwrap()]);
        ok(&out);
        // The table is still printed.
        assert!(String::from_utf8_lossy(&out.stdout).contains("theta_o"));
        let bytes = std::fs::metadata(&png).unwrap().len();
        assert!(bytes < 250_000, "{m}: {bytes} bytes");
        let img = image::open(&png).expect("the PNG decodes").to_rgb8();
        assert_eq!(img.width(), w, "{m}");
        let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(colours.len() > 50, "{m}: only {} colours, the plot looks blank", colours.len());
    }
    // The write is atomic: nothing but the PNGs is left behind.
    let names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 3, "{names:?}");
}

#[test]
fn bad_input_fails_cleanly() {
    let dir = scratch("bad");
    let png = dir.join("x.png");
    let p = png.to_str().unwrap();
    let jpg = dir.join("x.jpg");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["white_lambert", "--phi", "nan"], "--phi must be a finite angle"),
        (vec!["white_lambert", "--phi", "inf"], "--phi must be a finite angle"),
        (vec!["white_lambert", "--phi", "east"], "invalid value"),
        (vec!["white_lambert", "--samples", "0"], "--samples 0: allowed 1 to"),
        (vec!["white_lambert", "--samples", "1073741825"], "--samples 1073741825: allowed 1 to 1073741824"),
        (vec!["white_lambert", "--samples", "-5"], "-5"),
        (vec!["white_lambert", "--plot", jpg.to_str().unwrap()], "must be a .png file"),
        (
            vec!["white_lambert", "--plot", "/nonexistent-lobes-dir/x.png"],
            "the folder /nonexistent-lobes-dir does not exist",
        ),
        (vec!["white_lambert", "--plot", dir.to_str().unwrap()], "must be a .png file"),
        (vec!["no_such_preset", "--plot", p], "not a preset"),
        (vec![r#"{"model": "ward", "alpha_x": -1}"#], "alpha_x"),
    ];
    for (args, message) in cases {
        let mut all = vec!["albedo"];
        all.extend(args.iter().copied());
        let o = lobes(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(message), "{args:?}: expected {message:?} in {err:?}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(o.stdout.is_empty(), "{args:?} printed a result");
    }
    assert!(!png.exists() && !jpg.exists());
}
