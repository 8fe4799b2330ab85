//! Measured materials: the RGL reader against an independent float64 implementation of the
//! reference loader's formula (`scripts/rgl-reference-table.py`, table in
//! `tests/data/rgl-reference.csv`), chi-square tests of the formats' own samplers, synthetic
//! anisotropic files, and errors for bad files.
//!
//! The shared RGL files are read from `../shared/data/measured/` beside the repository (never
//! copied into it). Where that folder is missing the tests that need it say so and pass, except
//! under CI (`CI` set), where they fail.

use glam::Vec3;
use lobes::chi2::{self, Chi2Config};
use lobes::measured::tensor::{Dtype, encode, f32_bytes};
use lobes::rng::Rng;
use lobes::{Bsdf, Material};
use serde_json::json;
use std::path::{Path, PathBuf};

fn shared_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/measured");
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(std::env::var_os("CI").is_none(), "{} is missing under CI", dir.display());
    eprintln!("skipped: {} is missing", dir.display());
    None
}

fn measured(path: &Path) -> Material {
    Material::from_value(&json!({"model": "measured", "file": path}), "measured test")
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn shared_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bsdf"))
        .collect();
    files.sort();
    files
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lobes-measured-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn rgl_matches_the_independent_reference_table() {
    let Some(dir) = shared_dir() else { return };
    let table = include_str!("data/rgl-reference.csv");
    let mut materials = std::collections::HashMap::new();
    let (mut rows, mut worst_f, mut worst_pdf) = (0, 0.0f64, 0.0f64);
    for line in table.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let cols: Vec<&str> = line.split(',').collect();
        let file = cols[0];
        let v: Vec<f32> = cols[1..].iter().map(|c| c.parse().unwrap()).collect();
        let m = materials.entry(file.to_string()).or_insert_with(|| measured(&dir.join(file)));
        let (wi, wo) = (Vec3::new(v[0], v[1], v[2]), Vec3::new(v[3], v[4], v[5]));
        let (f_ref, pdf_ref) = (Vec3::new(v[6], v[7], v[8]), v[9]);
        let f = m.eval(wi, wo);
        let pdf = m.pdf(wo, wi);
        // Relative to the row's largest channel: the tables are f32 and the reference is f64.
        let scale = f_ref.max_element().max(1e-6);
        let ef = f64::from((f - f_ref).abs().max_element() / scale);
        let ep = f64::from((pdf - pdf_ref).abs() / pdf_ref.max(1e-6));
        assert!(ef < 2e-3, "{file} wi {wi} wo {wo}: f {f} vs reference {f_ref}");
        assert!(ep < 2e-3, "{file} wi {wi} wo {wo}: pdf {pdf} vs reference {pdf_ref}");
        worst_f = worst_f.max(ef);
        worst_pdf = worst_pdf.max(ep);
        rows += 1;
    }
    assert!(rows >= 7 * 32, "only {rows} rows");
    assert_eq!(materials.len(), shared_files(&dir).len(), "the table covers every shared file");
    eprintln!("{rows} rows: worst relative difference f {worst_f:.2e}, pdf {worst_pdf:.2e}");
}

/// Chi-square tests of a sampler at several views, each case one of `n_tests`; the grid is
/// refined around the mirror direction over `width` radians (about the lobe's width).
fn check_sampler(name: &str, m: &Material, views: &[f32], width: f32, n_tests: usize, failures: &mut Vec<String>) {
    for (k, &theta) in views.iter().enumerate() {
        let wo = Vec3::new(theta.sin() * 0.8, theta.sin() * 0.6, theta.cos());
        let mirror = Vec3::new(-wo.x, -wo.y, wo.z);
        let cfg = Chi2Config::new(400_000, 40, 80, 7 + k as u64).with_focus(mirror, width);
        let r = chi2::chi2_test(|u| m.sample(wo, u).map(|s| s.wi), |wi| m.pdf(wo, wi), &cfg, n_tests);
        eprintln!(
            "{name} theta_o {:.0}: p {:.3} mass {:.4} lost {:.4}",
            theta.to_degrees(),
            r.p_value,
            r.pdf_integral,
            r.lost_fraction
        );
        if !r.passed {
            failures.push(format!("{name} at theta_o {theta}: {}", r.report));
        }
        // Each sample's weight is f cos / pdf, and its pdf is what `pdf` says.
        let mut rng = Rng::new(k as u64);
        for _ in 0..2000 {
            let u = [rng.uniform(), rng.uniform(), rng.uniform()];
            let Some(s) = m.sample(wo, u) else { continue };
            let pdf = m.pdf(wo, s.wi);
            assert!((s.pdf - pdf).abs() <= 2e-3 * pdf, "{name}: sample pdf {} vs pdf {pdf}", s.pdf);
            let w = m.eval(s.wi, wo) * s.wi.z / s.pdf;
            assert!((s.weight - w).abs().max_element() <= 1e-5 * w.max_element().max(1.0), "{name}: weight");
        }
    }
}

#[test]
fn rgl_sampling_passes_chi_square() {
    let Some(dir) = shared_dir() else { return };
    // A matte, a satin and the glossiest of the shared files, with their lobes' widths.
    let files = [("paper_white_rgb.bsdf", 0.6), ("satin_rosaline_rgb.bsdf", 0.3), ("cg_sunflower_rgb.bsdf", 0.04)];
    let views = [0.05f32, 0.8, 1.3];
    let mut failures = Vec::new();
    for (f, width) in files {
        check_sampler(f, &measured(&dir.join(f)), &views, width, files.len() * views.len(), &mut failures);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A small anisotropic RGL file: `np` viewing azimuths over `span` radians, 3 elevations, an
/// elongated NDF, and tables that vary with the viewing direction.
fn synthetic_rgl(np: usize, span: f32) -> Vec<u8> {
    let pi = std::f32::consts::PI;
    let phi: Vec<f32> = (0..np).map(|k| -pi + span * k as f32 / (np - 1) as f32).collect();
    let theta = [0.0f32, 0.7, pi / 2.0];
    let (nw, nh) = (9usize, 7usize); // ndf, vndf: theta x phi nodes of the half vector
    let (lw, lh) = (6usize, 6usize);
    let node = |w: usize, i: usize| i as f32 / (w - 1) as f32;
    let ndf: Vec<f32> = (0..nh * nw)
        .map(|k| {
            let (u_t, u_p) = (node(nw, k % nw), node(nh, k / nw));
            let (t, p) = (u_t * u_t * pi / 2.0, (2.0 * u_p - 1.0) * pi);
            (-(t * t) * (p.cos().powi(2) / 0.05 + p.sin().powi(2) / 0.4)).exp() * 3.0 + 0.01
        })
        .collect();
    let sigma: Vec<f32> = (0..nh * nw).map(|k| 0.8 + 0.1 * node(nw, k % nw)).collect();
    let mut vndf = Vec::new();
    let mut lum = Vec::new();
    let mut rgb = Vec::new();
    for (a, &p) in phi.iter().enumerate() {
        for (b, &t) in theta.iter().enumerate() {
            // Like measured tables, the visible NDF carries the square's solid-angle factor
            // (u sin theta_m), so the density per steradian stays bounded at the normal.
            vndf.extend((0..nh * nw).map(|k| {
                let u_t = node(nw, k % nw);
                ndf[k] * (1.0 + 0.3 * (p + t).sin() * u_t) * u_t * (u_t * u_t * pi / 2.0).sin()
            }));
            lum.extend((0..lh * lw).map(|k| 0.5 + node(lw, k % lw) * (1.0 + a as f32) + 0.2 * b as f32));
            for c in 0..3 {
                rgb.extend((0..lh * lw).map(|k| 0.2 + 0.1 * c as f32 + 0.3 * node(lh, k / lw) * (p.cos() + 1.5)));
            }
        }
    }
    let nt = theta.len();
    encode(&[
        ("description", Dtype::U8, &[9], b"synthetic"),
        ("phi_i", Dtype::F32, &[np], &f32_bytes(&phi)),
        ("theta_i", Dtype::F32, &[nt], &f32_bytes(&theta)),
        ("ndf", Dtype::F32, &[nh, nw], &f32_bytes(&ndf)),
        ("sigma", Dtype::F32, &[nh, nw], &f32_bytes(&sigma)),
        ("vndf", Dtype::F32, &[np, nt, nh, nw], &f32_bytes(&vndf)),
        ("luminance", Dtype::F32, &[np, nt, lh, lw], &f32_bytes(&lum)),
        ("rgb", Dtype::F32, &[np, nt, 3, lh, lw], &f32_bytes(&rgb)),
        ("jacobian", Dtype::U8, &[1], &[1]),
    ])
}

#[test]
fn anisotropic_rgl_files_evaluate_and_sample() {
    let pi = std::f32::consts::PI;
    let full = scratch("aniso.bsdf");
    std::fs::write(&full, synthetic_rgl(5, 2.0 * pi)).unwrap();
    let m = measured(&full);
    let Material::Measured(d) = &m else { unreachable!() };
    let info = d.data.describe();
    assert_eq!(info[1].1, "anisotropic (azimuthal reduction 1)");
    // Anisotropic: turning both directions about the normal changes f.
    let (wi, wo) = (Vec3::new(0.3, 0.1, 0.95).normalize(), Vec3::new(-0.4, 0.2, 0.9).normalize());
    let turn = |v: Vec3| Vec3::new(-v.y, v.x, v.z);
    let (a, b) = (m.eval(wi, wo), m.eval(turn(wi), turn(wo)));
    assert!(a.max_element() > 0.0 && (a - b).abs().max_element() > 0.01 * a.max_element(), "{a} vs {b}");
    let mut failures = Vec::new();
    check_sampler("synthetic anisotropic", &m, &[0.1, 0.9, 1.35], 0.5, 6, &mut failures);
    // A quarter of the azimuths stored, unfolded by mirror symmetry: f is symmetric under both
    // mirrors, and the sampler still matches its pdf.
    let quarter = scratch("aniso-quarter.bsdf");
    std::fs::write(&quarter, synthetic_rgl(4, pi / 2.0)).unwrap();
    let q = measured(&quarter);
    let mx = |v: Vec3| Vec3::new(-v.x, v.y, v.z);
    let my = |v: Vec3| Vec3::new(v.x, -v.y, v.z);
    let f = q.eval(wi, wo);
    assert!(f.max_element() > 0.0);
    assert!((q.eval(mx(wi), mx(wo)) - f).abs().max_element() <= 1e-6 * f.max_element());
    assert!((q.eval(my(wi), my(wo)) - f).abs().max_element() <= 1e-6 * f.max_element());
    check_sampler("synthetic quarter", &q, &[0.1, 0.9, 1.35], 0.5, 6, &mut failures);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn bad_rgl_files_name_the_file_and_field() {
    let pi = std::f32::consts::PI;
    let good = synthetic_rgl(5, 2.0 * pi);
    let path = scratch("bad.bsdf");
    let err = |bytes: &[u8]| {
        std::fs::write(&path, bytes).unwrap();
        Material::from_value(&json!({"model": "measured", "file": &path}), "m.json").unwrap_err().to_string()
    };
    let name = path.display().to_string();
    let e = err(&good[..good.len() - 10]);
    assert!(
        e.starts_with(&format!("m.json: field `file`: {name}: field `rgb`: ")) && e.contains("past the end"),
        "{e}"
    );
    let mut b = good.clone();
    b[3] = b'X';
    assert!(err(&b).contains(&format!("{name}: not a tensor file")), "{}", err(&b));
    // A NaN in a table; a negative density.
    let t = lobes::measured::tensor::TensorFile::parse(good.clone(), "x").unwrap();
    let nan_at = |field: &str, value: f32| {
        let start = t.fields.iter().find(|f| f.name == field).unwrap().offset;
        let mut b = good.clone();
        b[start..start + 4].copy_from_slice(&value.to_le_bytes());
        b
    };
    let e = err(&nan_at("rgb", f32::NAN));
    assert!(e.contains("field `rgb`: element 0 is NaN"), "{e}");
    let e = err(&nan_at("vndf", -1.0));
    assert!(e.contains("field `vndf`: element 0 is -1; allowed finite, non-negative values"), "{e}");
    let e = err(&nan_at("sigma", 0.0));
    assert!(e.contains("field `sigma`: element 0 is 0; allowed 1e-10 to 1e10 (it divides)"), "{e}");
    // Values beyond measured::MAX_VALUE, which would overflow f32 in f and its sample weights.
    let e = err(&nan_at("rgb", -1e20));
    assert!(e.contains("field `rgb`: element 0 is -100000000000000000000; allowed magnitudes up to 1e10"), "{e}");
    for field in ["ndf", "vndf", "luminance", "sigma"] {
        let e = err(&nan_at(field, 2e10));
        assert!(
            e.contains(&format!("field `{field}`: element 0 is 20000000000; allowed magnitudes up to 1e10")),
            "{e}"
        );
    }
    // A mis-shaped field, a missing field.
    let e = err(&synthetic_with(|name| name == "vndf", &good));
    assert!(e.contains("field `vndf`: missing from the file"), "{e}");
    let e =
        Material::from_value(&json!({"model": "measured", "file": "no/such.bsdf"}), "m.json").unwrap_err().to_string();
    assert!(e.starts_with("m.json: field `file`: no/such.bsdf: cannot read the measured file"), "{e}");
    let e = Material::from_value(&json!({"model": "measured", "file": "x.png"}), "m.json").unwrap_err().to_string();
    assert!(e.contains("field `file`: \"x.png\" has no known extension; allowed a path to a .bsdf"), "{e}");
    let e = Material::from_value(&json!({"model": "measured"}), "m.json").unwrap_err().to_string();
    assert!(e.contains("field `file`: missing required key"), "{e}");
}

/// The synthetic file re-encoded without the fields `drop` names.
fn synthetic_with(drop: impl Fn(&str) -> bool, good: &[u8]) -> Vec<u8> {
    let t = lobes::measured::tensor::TensorFile::parse(good.to_vec(), "x").unwrap();
    let kept: Vec<_> = t.fields.iter().filter(|f| !drop(&f.name)).collect();
    let entries: Vec<(&str, Dtype, &[usize], &[u8])> =
        kept.iter().map(|f| (f.name.as_str(), f.dtype, f.shape.as_slice(), t.bytes(f))).collect();
    encode(&entries)
}

#[test]
fn relative_paths_resolve_against_the_material_file() {
    let dir = std::env::temp_dir().join(format!("lobes-measured-rel-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("data")).unwrap();
    std::fs::write(dir.join("data/a.bsdf"), synthetic_rgl(5, 2.0 * std::f32::consts::PI)).unwrap();
    std::fs::write(dir.join("m.toml"), "model = \"measured\"\nfile = \"data/a.bsdf\"\n").unwrap();
    let m = Material::from_file(&dir.join("m.toml")).unwrap();
    let Material::Measured(d) = m else { panic!() };
    assert_eq!(d.file, dir.join("data/a.bsdf"));
}

/// A small MERL file: a specular peak in theta_h over a diffuse floor, with every bin's value
/// distinct per channel so that a lookup's bin can be read back from its value.
fn synthetic_merl(extents: [usize; 3]) -> Vec<u8> {
    lobes::measured::merl::encode(extents, |c, [ih, id, ip]| {
        let peak = 3000.0 * (-(ih as f64) / 2.0).exp();
        150.0 + peak + c as f64 + 1e-3 * (ih * 10_000 + id * 100 + ip) as f64
    })
}

#[test]
fn merl_files_evaluate_by_bin() {
    use lobes::measured::merl::SCALE;
    let extents = [16, 8, 12];
    let path = scratch("small.binary");
    std::fs::write(&path, synthetic_merl(extents)).unwrap();
    let m = measured(&path);
    let stored = |c: usize, ih: usize, id: usize, ip: usize| {
        let peak = 3000.0 * (-(ih as f64) / 2.0).exp();
        ((150.0 + peak + c as f64 + 1e-3 * (ih * 10_000 + id * 100 + ip) as f64) * SCALE[c]) as f32
    };
    let expect = |ih, id, ip| Vec3::new(stored(0, ih, id, ip), stored(1, ih, id, ip), stored(2, ih, id, ip));
    let dir = |theta: f32, phi: f32| Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
    let deg = |d: f32| d.to_radians();
    // Normal incidence and view: every angle 0.
    assert_eq!(m.eval(Vec3::Z, Vec3::Z), expect(0, 0, 0));
    // Mirror pair at 60 degrees (built exactly, so that h is exactly the normal and phi_h = 0):
    // theta_h = 0, theta_d = 60 degrees, bin floor(60/90 8) = 5.
    let (s60, c60) = deg(60.0).sin_cos();
    assert_eq!(m.eval(Vec3::new(s60, 0.0, c60), Vec3::new(-s60, 0.0, c60)), expect(0, 5, 0));
    // wi = wo at 40 degrees: theta_h = 40 (bin floor(sqrt(40/90) 16) = 10), theta_d = 0.
    assert_eq!(m.eval(dir(deg(40.0), 0.3), dir(deg(40.0), 0.3)), expect(10, 0, 0));
    // Isotropic: turning both directions about the normal keeps the bin.
    let (wi, wo) = (dir(deg(50.0), 0.2), dir(deg(30.0), 2.5));
    let turn = |v: Vec3| Vec3::new(v.x * 0.6 - v.y * 0.8, v.x * 0.8 + v.y * 0.6, v.z);
    assert_eq!(m.eval(wi, wo), m.eval(turn(wi), turn(wo)));
    assert_eq!(m.eval(Vec3::new(0.6, 0.0, -0.8), wo), Vec3::ZERO);
    let Material::Measured(d) = &m else { unreachable!() };
    assert_eq!(d.data.describe()[1].1, "16 x 8 x 12 bins (theta_h, theta_d, phi_d); 0 of 1536 not measured");

    // Unmeasured bins (negative in the file) read as 0 and are counted.
    let holes = lobes::measured::merl::encode(extents, |_, [ih, _, _]| if ih == 0 { -1.0 } else { 100.0 });
    std::fs::write(&path, holes).unwrap();
    let m = measured(&path);
    assert_eq!(m.eval(Vec3::Z, Vec3::Z), Vec3::ZERO);
    let Material::Measured(d) = &m else { unreachable!() };
    assert!(d.data.describe()[1].1.ends_with("96 of 1536 not measured"));
}

#[test]
fn merl_sampling_passes_chi_square() {
    let path = scratch("sample.binary");
    std::fs::write(&path, synthetic_merl([24, 8, 12])).unwrap();
    let mut failures = Vec::new();
    check_sampler("synthetic MERL", &measured(&path), &[0.05, 0.8, 1.3], 0.5, 3, &mut failures);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn bad_merl_files_name_the_file_and_field() {
    let path = scratch("bad.binary");
    let name = path.display().to_string();
    let err = |bytes: &[u8]| {
        std::fs::write(&path, bytes).unwrap();
        Material::from_value(&json!({"model": "measured", "file": &path}), "m.json").unwrap_err().to_string()
    };
    let good = synthetic_merl([4, 4, 4]);
    let e = err(&good[..good.len() - 8]);
    assert!(
        e.starts_with(&format!("m.json: field `file`: {name}: is 1540 bytes, but extents [4, 4, 4] need 1548")),
        "{e}"
    );
    assert!(err(&good[..5]).contains("truncated MERL file: 5 bytes"));
    let mut b = good.clone();
    b[4..8].copy_from_slice(&(-3i32).to_le_bytes());
    assert!(
        err(&b).contains(&format!("{name}: field `n_theta_d`: header extent -3; allowed 1 to 4096")),
        "{}",
        err(&b)
    );
    // A header that claims gigabytes is refused by its length, before anything is allocated.
    let mut b = good.clone();
    b[0..12].copy_from_slice(&[4096i32, 4096, 4096].map(i32::to_le_bytes).concat());
    assert!(err(&b).contains("need 1649267441676 (12 + 3 x 8 x 68719476736)"), "{}", err(&b));
    let mut b = good.clone();
    b[12 + 8 * 70..20 + 8 * 70].copy_from_slice(&f64::NAN.to_le_bytes());
    assert!(err(&b).contains("field `green`: value 6 of the green plane is NaN"), "{}", err(&b));
    // Found by fuzzing: a value of 1e43 became an infinite f32 and infinite sample weights.
    let mut b = good.clone();
    b[12 + 8 * 3..20 + 8 * 3].copy_from_slice(&1e43f64.to_le_bytes());
    assert!(
        err(&b).contains("field `red`: value 3 of the red plane is 1e43, f = 6.666666666666666e39 1/sr after the channel's scale; allowed up to 1e10 1/sr"),
        "{}",
        err(&b)
    );
}

/// Every model fitted to every shared RGL material: no fit ends worse than its start (in what it
/// minimises, the loss with the albedo term), and for the best model of each material (by the
/// loss) the luminance of the fit's directional albedo is within 5% of the data's at theta_o up
/// to 60 degrees, by 400,000 importance samples of each (independent of the fit's quadrature).
/// (Fewer pairs and starts than `lobes fit`'s defaults, to keep CI short.)
#[test]
fn every_model_fits_every_shared_material() {
    use lobes::fit::{self, FitData, FitOptions, Space, SpaceOptions};
    let Some(dir) = shared_dir() else { return };
    let mut failures = Vec::new();
    for path in shared_files(&dir) {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let data_material = measured(&path);
        let data = FitData::from_material(&data_material, 4096, 1).unwrap();
        let opts = FitOptions { starts: 3, ..FitOptions::default() };
        let mut best: Option<(String, fit::FitResult)> = None;
        for (model, fixes) in fit::ALL_MODELS {
            let label = fit::variant_label(model, fixes);
            let fixes = fixes.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
            let space =
                Space::new(model, &SpaceOptions { fixes, isotropic: data.isotropic, ..Default::default() }).unwrap();
            let r = fit::fit(&data, &space, &opts, &|_| true).unwrap_or_else(|e| panic!("{name} {label}: {e}"));
            if r.objective > r.start_objective * (1.0 + 1e-6) {
                failures
                    .push(format!("{name} {label}: ended at {} above its start {}", r.objective, r.start_objective));
            }
            if best.as_ref().is_none_or(|b| r.loss < b.1.loss) {
                best = Some((label, r));
            }
        }
        let (label, r) = best.unwrap();
        for theta in [0.0, 15.0, 30.0, 45.0, 60.0] {
            let a = lobes::albedo::albedo_at(&data_material, theta, 0.0, 400_000, 3).mean;
            let b = lobes::albedo::albedo_at(&r.material, theta, 0.0, 400_000, 3).mean;
            let lum = |v: Vec3| lobes::sampling::lum(v);
            let err = ((lum(b) - lum(a)) / lum(a)).abs();
            if err > 0.05 {
                failures.push(format!("{name}: best model {label}: albedo at {theta} degrees {b} vs data {a}"));
            }
        }
        eprintln!("{name}: best {label}, loss {:.5}, albedo error by the quadrature {:?}", r.loss, r.albedo_error);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
