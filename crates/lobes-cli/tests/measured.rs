//! Measured materials from the command line: `lobes info`, `eval` (with `--cosine`), `sample`,
//! `pdf`, `albedo`, `plot`, `render` (a scene whose material names a file relative to the scene),
//! fake fur over a measured skin, and a samples file that reproduces its own rows. The RGL files
//! are read from `../shared/data/measured/` (skipped where it is missing, except under CI).

mod common;

use common::{lobes, ok, scratch};
use std::path::{Path, PathBuf};

fn paper() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/measured/paper_white_rgb.bsdf");
    if p.is_file() {
        return Some(p);
    }
    assert!(std::env::var_os("CI").is_none(), "{} is missing under CI", p.display());
    eprintln!("skipped: {} is missing", p.display());
    None
}

fn stdout(args: &[&str]) -> String {
    let out = lobes(args);
    ok(&out);
    String::from_utf8(out.stdout).unwrap()
}

fn numbers(s: &str) -> Vec<f64> {
    s.split_whitespace().map(|x| x.parse().unwrap()).collect()
}

#[test]
fn info_eval_sample_pdf_albedo_and_plot_take_measured_materials() {
    let Some(paper) = paper() else { return };
    let dir = scratch("cli");
    let mat = dir.join("paper.toml");
    std::fs::write(&mat, format!("model = \"measured\"\nfile = {:?}\n", paper.display().to_string())).unwrap();
    let m = mat.to_str().unwrap();
    let info = stdout(&["info", m]);
    assert!(info.contains("model: measured"), "{info}");
    assert!(info.contains("description: White A4 paper (160 gsm)"), "{info}");
    assert!(info.contains("kind: isotropic"), "{info}");
    assert!(
        info.contains("resolution: 8 viewing elevations x 1 azimuths; ndf 2x128, vndf 128x128, rgb 32x32"),
        "{info}"
    );

    let f = numbers(&stdout(&["eval", m, "--wi", "0.3,0.2,0.9", "--wo", "-0.2,0.1,0.95"]));
    let fc = numbers(&stdout(&["eval", m, "--wi", "0.3,0.2,0.9", "--wo", "-0.2,0.1,0.95", "--cosine"]));
    let cos_i = 0.9 / (0.3f64 * 0.3 + 0.2 * 0.2 + 0.9 * 0.9).sqrt();
    // White paper: close to Lambertian with albedo about 0.8, f about 0.8 / pi.
    assert!(f.iter().all(|&x| (0.15..0.4).contains(&x)), "{f:?}");
    for k in 0..3 {
        assert!((fc[k] - f[k] * cos_i).abs() <= 1e-6 * f[k], "{fc:?} vs {f:?} cos {cos_i}");
    }

    let samples = dir.join("s.npy");
    ok(&lobes(&["sample", m, "--wo", "0.5,0,0.866", "-n", "2000", "-o", samples.to_str().unwrap(), "--seed", "3"]));
    let pdf = dir.join("p.npy");
    let pairs = dir.join("pairs.csv");
    std::fs::write(&pairs, "0.1,0.2,0.97,0.5,0,0.866\n-0.4,0.3,0.86,0.5,0,0.866\n").unwrap();
    ok(&lobes(&["pdf", m, "--dirs", pairs.to_str().unwrap(), "-o", pdf.to_str().unwrap()]));
    let albedo = stdout(&["albedo", m, "--json", "--samples", "20000"]);
    assert!(albedo.contains("\"albedo\""), "{albedo}");
    let plot = dir.join("lobe.png");
    ok(&lobes(&["plot", m, "--theta-i", "45", "-o", plot.to_str().unwrap()]));
    assert!(plot.is_file());

    // Fake fur over the measured paper.
    let fur = format!(
        "{{\"model\": \"fakefur\", \"skin\": {{\"model\": \"measured\", \"file\": {:?}}}}}",
        paper.display().to_string()
    );
    let info = stdout(&["info", &fur]);
    assert!(info.contains("skin.description: White A4 paper"), "{info}");
    assert_eq!(numbers(&stdout(&["eval", &fur, "--wi", "0,0.6,0.8", "--wo", "0.6,0,0.8"])).len(), 3);
    // No GLSL form: the exporter says why.
    let out = lobes(&["export-glsl", m, "-o", dir.join("x.frag").to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("measured material"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn scenes_render_measured_materials_named_relative_to_the_scene() {
    let Some(paper) = paper() else { return };
    let dir = scratch("scene");
    std::fs::create_dir_all(dir.join("data")).unwrap();
    std::fs::copy(&paper, dir.join("data/paper.bsdf")).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[film]\nwidth = 16\nheight = 16\n[render]\nspp = 4\n\
         [camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov = 30\n\
         [[lights]]\ntype = \"point\"\nposition = [0, 0, 4]\nintensity = 9\n\
         [[shapes]]\ntype = \"sphere\"\nmaterial = { model = \"measured\", file = \"data/paper.bsdf\" }\n",
    )
    .unwrap();
    let out = dir.join("out.exr");
    ok(&lobes(&["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]));
    let img = image::open(&out).unwrap().into_rgb32f();
    // The sphere's centre faces the light head-on: radiance f cos I / d^2 with f about 0.25.
    let c = img.get_pixel(8, 8).0;
    assert!(c.iter().all(|&x| (0.1..0.5).contains(&x)), "{c:?}");
}

#[test]
fn samples_files_reproduce_their_rows_and_report_bad_rows() {
    let dir = scratch("samples");
    let file = dir.join("gonio.csv");
    std::fs::write(&file, "wix,wiy,wiz,wox,woy,woz,r,g,b\n0,0,1,0,0,1,0.2,0.3,0.4\n0.6,0,0.8,-0.6,0,0.8,1.5,1.25,1\n")
        .unwrap();
    let m = format!("{{\"model\": \"measured\", \"file\": {:?}}}", file.display().to_string());
    assert_eq!(numbers(&stdout(&["eval", &m, "--wi", "0.6,0,0.8", "--wo", "-0.6,0,0.8"])), vec![1.5, 1.25, 1.0]);
    assert!(stdout(&["info", &m]).contains("resolution: 2 samples"));
    std::fs::write(&file, "0,0,1,0,0,1,0.2,0.3,0.4\n0.6,0,-0.8,-0.6,0,0.8,1,1,1\n").unwrap();
    let out = lobes(&["eval", &m, "--wi", "0,0,1", "--wo", "0,0,1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("field `row 1 wi`: [0.6, 0.0, -0.8] is not above the surface"), "{err}");
    std::fs::write(&file, "# nothing measured\n").unwrap();
    let err = String::from_utf8_lossy(&lobes(&["eval", &m, "--wi", "0,0,1", "--wo", "0,0,1"]).stderr).to_string();
    assert!(err.contains("holds no samples; expected N x 9 rows"), "{err}");
}

#[test]
fn a_measured_file_is_a_material_source_and_joins_the_gallery() {
    let Some(paper) = paper() else { return };
    let p = paper.to_str().unwrap();
    let info = stdout(&["info", p]);
    assert!(info.contains("model: measured") && info.contains("White A4 paper"), "{info}");
    let dir = scratch("gallery-add");
    let out = lobes(&[
        "gallery",
        "-o",
        dir.to_str().unwrap(),
        "--size",
        "16",
        "--spp",
        "1",
        "--plot-size",
        "400x300",
        "--add",
        p,
    ]);
    ok(&out);
    assert!(dir.join("paper_white_rgb.png").is_file() && dir.join("renders/paper_white_rgb-sphere.png").is_file());
    let index = std::fs::read_to_string(dir.join("index.md")).unwrap();
    assert!(index.contains("[paper_white_rgb](paper_white_rgb.png) | measured"), "{index}");
    let bad = lobes(&["gallery", "-o", dir.to_str().unwrap(), "--add", "satin"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("already has an entry named \"satin\""));
}
