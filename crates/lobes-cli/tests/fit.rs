//! `lobes fit` from the command line: a samples file in, a material file with its record out;
//! `--all-models` ranking; bad arguments named.

mod common;

use common::{lobes, ok, scratch};
use lobes::Material;
use lobes::batch::{SoaVec, eval_batch};
use lobes::fit::data::draw_pairs;

fn stderr(args: &[&str]) -> String {
    let out = lobes(args);
    assert!(!out.status.success(), "lobes {args:?} should fail");
    String::from_utf8(out.stderr).unwrap()
}

/// A CSV samples file (wi xyz, wo xyz, f rgb) of `m` at `n` pairs.
fn samples_csv(m: &Material, n: usize, path: &std::path::Path) {
    let (wi, wo) = draw_pairs(n, false, 9);
    let mut f = SoaVec::zeros(n);
    eval_batch(m, wi.view(), wo.view(), f.view_mut(), false);
    let mut text = String::from("wix,wiy,wiz,wox,woy,woz,r,g,b\n");
    for k in 0..n {
        let (i, o, v) = (wi.get(k), wo.get(k), f.get(k));
        text.push_str(&format!("{},{},{},{},{},{},{},{},{}\n", i.x, i.y, i.z, o.x, o.y, o.z, v.x, v.y, v.z));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn fits_a_samples_file_into_a_material_file() {
    let dir = scratch("fit");
    let truth =
        Material::from_source(r#"{"model": "phong", "diffuse": [0.3, 0.2, 0.1], "specular": 0.5, "exponent": 40}"#)
            .unwrap();
    let csv = dir.join("phong.csv");
    samples_csv(&truth, 3000, &csv);
    let out = dir.join("fit.toml");
    let run =
        lobes(&["fit", csv.to_str().unwrap(), "--model", "phong", "-o", out.to_str().unwrap(), "--starts", "2", "-q"]);
    ok(&run);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("# data: ") && text.contains("the file's 3000 samples"), "{text}");
    assert!(text.contains("# albedo term: none (the data is known only at its samples)"), "{text}");
    let fitted = Material::from_file(&out).unwrap();
    let Material::Phong(p) = fitted else { panic!("{fitted:?}") };
    assert!((p.exponent - 40.0).abs() < 0.4 && (p.diffuse.x - 0.3).abs() < 3e-3, "{p:?}");
    // The fit is a material like any other.
    ok(&lobes(&["eval", out.to_str().unwrap(), "--wi", "0,0,1", "--wo", "0,0,1"]));
}

#[test]
fn all_models_prints_a_ranking() {
    let dir = scratch("fit-all");
    let out = lobes(&[
        "fit",
        "brushed_aluminium",
        "--all-models",
        "--pairs",
        "512",
        "--starts",
        "1",
        "--max-iterations",
        "15",
        "-q",
        "-o",
        dir.to_str().unwrap(),
    ]);
    ok(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<&str> =
        text.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| rank") && !l.starts_with("| ---")).collect();
    assert_eq!(rows.len(), lobes::fit::ALL_MODELS.len(), "{text}");
    assert!(rows[0].starts_with("| 1 | "), "{text}");
    let losses: Vec<f64> = rows.iter().map(|r| r.split('|').nth(3).unwrap().trim().parse().unwrap()).collect();
    assert!(losses.windows(2).all(|w| w[0] <= w[1]), "{losses:?}");
    assert!(dir.join("ward-duer.toml").is_file() && dir.join("lafortune.toml").is_file());
}

#[test]
fn bad_fit_arguments_are_named() {
    let dir = scratch("fit-bad");
    let out = dir.join("x.toml");
    let o = out.to_str().unwrap();
    let e = stderr(&["fit", "white_lambert", "--model", "ward", "--fix", "alpha", "-o", o]);
    assert!(e.contains("expected KEY=VALUE"), "{e}");
    let e = stderr(&["fit", "white_lambert", "--model", "ward", "--fix", "roughness=0.1", "-o", o]);
    assert!(e.contains("no parameter `roughness`"), "{e}");
    let e = stderr(&["fit", "white_lambert", "--model", "ward", "--fix", "alpha_x=nan", "-o", o]);
    assert!(e.contains("alpha_x"), "{e}");
    let e = stderr(&["fit", "white_lambert", "--model", "lambert", "--fix", "albedo=0.5", "-o", o]);
    assert!(e.contains("nothing left to fit"), "{e}");
    let e = stderr(&["fit", "white_lambert", "--model", "wrd", "-o", o]);
    assert!(e.contains("did you mean \"ward\""), "{e}");
    let e = stderr(&["fit", "white_lambert", "--model", "ward", "--loss", "l1", "-o", o]);
    assert!(e.contains("unknown loss"), "{e}");
    let e = stderr(&["fit", "white_lambert", "--model", "ward", "--albedo-weight=-2", "-o", o]);
    assert!(e.contains("--albedo-weight -2; allowed 0 (no albedo term) to 1000"), "{e}");
    let e = stderr(&["fit", "white_lambert", "--model", "ward", "--albedo-weight", "nan", "-o", o]);
    assert!(e.contains("--albedo-weight NaN"), "{e}");
    let empty = dir.join("empty.csv");
    std::fs::write(&empty, "").unwrap();
    let e = stderr(&["fit", empty.to_str().unwrap(), "--model", "ward", "-o", o]);
    assert!(e.contains("empty.csv"), "{e}");
    let e = stderr(&["fit", "missing.bsdf", "--model", "ward", "-o", o]);
    assert!(e.contains("missing.bsdf"), "{e}");
    assert!(!out.exists(), "a failed fit writes nothing");
}

#[test]
fn report_writes_its_page_and_images() {
    let dir = scratch("fit-report");
    let report = dir.join("report");
    let out = dir.join("fit.toml");
    let run = lobes(&[
        "fit",
        "satin",
        "--model",
        "ward",
        "--pairs",
        "2000",
        "--starts",
        "1",
        "-q",
        "-o",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    ok(&run);
    for f in ["polar.png", "slices-theta-h.png", "slices-theta-d.png", "albedo.png", "spheres.png"] {
        let bytes = std::fs::read(report.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(bytes.starts_with(b"\x89PNG"), "{f}");
    }
    let page = std::fs::read_to_string(report.join("index.md")).unwrap();
    for needle in [
        "# ward fitted to satin",
        "| 0-20 deg |",
        "| all | 2000 |",
        "model = \"ward\"",
        "![polar plots](polar.png)",
        "![albedo](albedo.png)",
    ] {
        assert!(page.contains(needle), "missing {needle:?} in\n{page}");
    }
}
