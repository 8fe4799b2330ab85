//! `lobes sample` and `lobes pdf`, run as a user would: the built binary writes sample files,
//! which are read back with npyz and checked against `lobes eval` and `lobes pdf`.

mod common;
use common::{lobes, ok, scratch};

use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// An N x `cols` float64 .npy file, row-major.
fn read_npy(path: &Path, cols: usize) -> Vec<Vec<f64>> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let npy = npyz::NpyFile::new(&bytes[..]).expect("a valid .npy file");
    let shape = npy.shape().to_vec();
    assert_eq!(shape.len(), 2, "{}: shape {shape:?}", path.display());
    assert_eq!(shape[1], cols as u64, "{}: shape {shape:?}", path.display());
    assert_eq!(npy.dtype().descr(), "'<f8'", "{}: float64 expected", path.display());
    assert_eq!(npy.order(), npyz::Order::C);
    let data: Vec<f64> = npy.into_vec().expect("float64 data");
    assert_eq!(data.len() as u64, shape[0] * shape[1]);
    data.chunks(cols).map(|r| r.to_vec()).collect()
}

const MATERIAL: &str = "ggx_anisotropic";
const WO: [f64; 3] = [0.3, 0.2, 0.93];
const N: usize = 20_000;

/// Draws the brief's sample file: N x 7 (wi xyz, weight rgb, pdf).
fn draw(dir: &Path, name: &str, seed: &str) -> (PathBuf, Vec<Vec<f64>>) {
    let out = dir.join(name);
    ok(&lobes(&["sample", MATERIAL, "--wo", "0.3,0.2,0.93", "-n", &N.to_string(), "-o", s(&out), "--seed", seed]));
    let rows = read_npy(&out, 7);
    assert_eq!(rows.len(), N);
    (out, rows)
}

fn lost(r: &[f64]) -> bool {
    r.iter().all(|&x| x == 0.0)
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b { 0.0 } else { (a - b).abs() / a.abs().max(b.abs()) }
}

/// Writes (wi, wo) pairs as CSV with a header, numbers in Rust's shortest round-trip form.
fn write_pairs(path: &Path, wis: &[&[f64]], wo: [f64; 3]) {
    let mut text = String::from("wi_x,wi_y,wi_z,wo_x,wo_y,wo_z\n");
    for wi in wis {
        text.push_str(&format!("{},{},{},{},{},{}\n", wi[0], wi[1], wi[2], wo[0], wo[1], wo[2]));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn rows_are_samples_or_zero_rows() {
    let dir = scratch("rows");
    let (_, rows) = draw(&dir, "x.npy", "7");
    let mut kept = 0;
    for (k, r) in rows.iter().enumerate() {
        assert!(r.iter().all(|x| x.is_finite()), "row {k}: {r:?}");
        if lost(r) {
            continue;
        }
        kept += 1;
        let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-5, "row {k}: wi is not a unit vector: {r:?}");
        assert!(r[2] > 0.0, "row {k}: a kept sample below the horizon: {r:?}");
        assert!(r[3..6].iter().all(|&w| w >= 0.0), "row {k}: negative weight: {r:?}");
        assert!(r[6] > 0.0, "row {k}: a kept sample with pdf {}", r[6]);
    }
    // Most draws of this fairly smooth lobe at a moderate angle are kept.
    assert!(kept > N / 2, "only {kept} of {N} samples kept");
}

#[test]
fn weights_are_f_cos_over_pdf() {
    let dir = scratch("weights");
    let (_, rows) = draw(&dir, "x.npy", "7");
    // ~100 kept rows spread over the file.
    let picked: Vec<&Vec<f64>> = rows.iter().filter(|r| !lost(r)).step_by(180).take(100).collect();
    assert!(picked.len() >= 90, "{} rows", picked.len());
    let pairs = dir.join("pairs.csv");
    write_pairs(&pairs, &picked.iter().map(|r| &r[..3]).collect::<Vec<_>>(), WO);
    let f = dir.join("f.npy");
    ok(&lobes(&["eval", MATERIAL, "--dirs", s(&pairs), "-o", s(&f), "--cosine"]));
    let fcos = read_npy(&f, 3);
    assert_eq!(fcos.len(), picked.len());
    for (k, (r, fc)) in picked.iter().zip(&fcos).enumerate() {
        for c in 0..3 {
            let want = fc[c] / r[6];
            assert!(rel(r[3 + c], want) < 1e-4, "row {k} channel {c}: weight {} but f cos / pdf = {want}", r[3 + c]);
        }
    }
}

#[test]
fn pdf_reproduces_the_sampled_density() {
    let dir = scratch("pdf");
    let (_, rows) = draw(&dir, "x.npy", "7");
    let kept: Vec<&Vec<f64>> = rows.iter().filter(|r| !lost(r)).collect();
    // Every kept pair, written as .npy N x 6 (wi, wo).
    let pairs = dir.join("pairs.npy");
    {
        use npyz::WriterBuilder;
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[kept.len() as u64, 6])
            .writer(std::io::BufWriter::new(std::fs::File::create(&pairs).unwrap()))
            .begin_nd()
            .unwrap();
        for r in &kept {
            w.extend([r[0], r[1], r[2], WO[0], WO[1], WO[2]]).unwrap();
        }
        w.finish().unwrap();
    }
    let out = dir.join("pdf.npy");
    ok(&lobes(&["pdf", MATERIAL, "--dirs", s(&pairs), "-o", s(&out)]));
    let pdf = read_npy(&out, 1);
    assert_eq!(pdf.len(), kept.len());
    let mut worst = (0.0, 0);
    for (k, (r, p)) in kept.iter().zip(&pdf).enumerate() {
        let e = rel(r[6], p[0]);
        if e > worst.0 {
            worst = (e, k);
        }
    }
    assert!(
        worst.0 < 1e-5,
        "kept sample {}: pdf column {} but lobes pdf {}",
        worst.1,
        kept[worst.1][6],
        pdf[worst.1][0]
    );
}

#[test]
fn the_seed_decides_the_file() {
    let dir = scratch("seed");
    let (a, _) = draw(&dir, "a.npy", "7");
    let (b, _) = draw(&dir, "b.npy", "7");
    let (c, _) = draw(&dir, "c.npy", "8");
    let (a, b, c) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap(), std::fs::read(c).unwrap());
    assert!(a == b, "the same seed gave different files");
    assert!(a != c, "different seeds gave the same file");
    // CSV output holds the same numbers.
    let csv = dir.join("a.csv");
    ok(&lobes(&["sample", MATERIAL, "--wo", "0.3,0.2,0.93", "-n", "50", "-o", s(&csv), "--seed", "7"]));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("wi_x,wi_y,wi_z,weight_r,weight_g,weight_b,pdf"));
    let npy = dir.join("a50.npy");
    ok(&lobes(&["sample", MATERIAL, "--wo", "0.3,0.2,0.93", "-n", "50", "-o", s(&npy), "--seed", "7"]));
    let rows = read_npy(&npy, 7);
    for (line, row) in lines.zip(&rows) {
        let cells: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(&cells, row);
    }
}

/// Draws that land below the horizon are rows of zeros, and count as zero in the estimate: the
/// mean weight over all rows, lost ones included, is the directional albedo.
#[test]
fn lost_samples_are_zero_rows_and_count_as_zero() {
    let dir = scratch("lost");
    // A wide lobe around the mirror direction of a grazing view: much of it lies below the horizon.
    let material = r#"{"model": "phong", "diffuse": 0, "specular": 1, "exponent": 3}"#;
    let theta = 85f64.to_radians();
    let wo = format!("{},0,{}", theta.sin(), theta.cos());
    let out = dir.join("x.npy");
    let n = 200_000;
    ok(&lobes(&["sample", material, "--wo", &wo, "-n", &n.to_string(), "-o", s(&out), "--seed", "3"]));
    let rows = read_npy(&out, 7);
    let zero = rows.iter().filter(|r| lost(r)).count();
    assert!(zero > n / 20, "only {zero} of {n} samples lost for a lobe half below the horizon");
    for r in &rows {
        assert!(lost(r) || (r[2] > 0.0 && r[6] > 0.0), "a row that is neither a sample nor zero: {r:?}");
    }
    let w: Vec<f64> = rows.iter().map(|r| r[3]).collect();
    let mean = w.iter().sum::<f64>() / n as f64;
    let var = w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let se = (var / n as f64).sqrt();
    let json = lobes(&["albedo", material, "--phi", "0", "--samples", "200000", "--json"]);
    ok(&json);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let row = v.as_array().unwrap().iter().find(|r| r["theta_o"] == 85.0).expect("a row at 85 degrees");
    let (e, e_se) = (row["albedo"][0].as_f64().unwrap(), row["stderr"][0].as_f64().unwrap());
    let tol = 5.0 * (se * se + e_se * e_se).sqrt();
    assert!((mean - e).abs() < tol, "mean weight {mean} ± {se} vs lobes albedo {e} ± {e_se}");
    assert!(e < 0.9, "{e}: a lobe cut by the horizon cannot reflect everything");
}

#[test]
fn bad_input_fails_cleanly() {
    let dir = scratch("bad");
    let out = dir.join("x.npy");
    let txt = dir.join("x.txt");
    let missing = dir.join("missing.npy");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["sample", MATERIAL, "--wo", "0,0,0", "-n", "10", "-o", s(&out)], "zero vector"),
        (vec!["sample", MATERIAL, "--wo", "nan,0,1", "-n", "10", "-o", s(&out)], "not finite"),
        (vec!["sample", MATERIAL, "--wo", "0.3,0.2", "-n", "10", "-o", s(&out)], "three numbers"),
        (vec!["sample", MATERIAL, "--wo", "0.3,0.2,0.93", "-n", "0", "-o", s(&out)], "-n 0"),
        (vec!["sample", MATERIAL, "--wo", "0.3,0.2,0.93", "-n", "10", "-o", s(&txt)], ".npy or .csv"),
        (vec!["sample", "no_such_preset", "--wo", "0.3,0.2,0.93", "-n", "10", "-o", s(&out)], "not a preset"),
        (
            vec!["sample", MATERIAL, "--wo", "0.3,0.2,0.93", "-n", "10", "-o", "/nonexistent-lobes-dir/x.npy"],
            "/nonexistent-lobes-dir/x.npy",
        ),
        (vec!["pdf", MATERIAL, "--dirs", s(&missing), "-o", s(&out)], "cannot read"),
    ];
    for (args, message) in cases {
        let o = lobes(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(message), "{args:?}: expected {message:?} in {err:?}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    assert!(!out.exists() && !txt.exists(), "a failed run left a file behind");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "files left behind: {left:?}");
}

#[test]
fn a_model_name_alone_is_a_material_at_its_defaults() {
    let out = lobes(&["eval", "lambert", "--wi", "0,0,1", "--wo", "0,0,1"]);
    ok(&out);
    let f: Vec<f64> = String::from_utf8_lossy(&out.stdout).split_whitespace().map(|x| x.parse().unwrap()).collect();
    // Lambert's default albedo is 0.8: f = 0.8 / pi in each channel.
    for c in f {
        assert!((c - 0.8 / std::f64::consts::PI).abs() < 1e-6, "{c}");
    }
    let list = lobes(&["list"]);
    ok(&list);
    assert!(String::from_utf8_lossy(&list.stdout).contains("a model's name alone is a material at its defaults"));
}
