//! The explorer's API against the library it fronts: the same numbers as the CLI's functions,
//! errors worded as the CLI words them, the safety limits, and a server that keeps answering
//! after a thousand malformed requests.

mod support;

use lobes::Material;
use lobes::batch::{Rows, eval_rows};
use lobes::rng::Rng;
use serde_json::{Value, json};
use std::net::SocketAddr;
use support::{raw, request, server};

fn get(addr: SocketAddr, path: &str) -> (u16, Value) {
    let (status, body) = request(addr, "GET", path, b"");
    (status, serde_json::from_slice(&body).unwrap_or(Value::Null))
}

fn post(addr: SocketAddr, path: &str, body: &Value) -> (u16, Value) {
    let (status, body) = request(addr, "POST", path, body.to_string().as_bytes());
    (status, serde_json::from_slice(&body).unwrap_or_else(|e| panic!("{path}: not JSON ({e}): {body:?}")))
}

fn floats(v: &Value) -> Vec<f32> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect()
}

fn random_dirs(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n)
        .flat_map(|_| {
            let v = [rng.uniform() as f64 * 2.0 - 1.0, rng.uniform() as f64 * 2.0 - 1.0, rng.uniform() as f64];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-3);
            v.map(|x| x / l)
        })
        .collect()
}

fn library_eval(m: &Material, wi: &[f64], wo: &[f64], cosine: bool) -> Vec<f32> {
    let n = wi.len().max(wo.len()) / 3;
    let rows = |d, len: usize| Rows { data: d, stride: if len == 3 { 0 } else { 3 }, offset: 0 };
    let mut f = vec![0f32; 3 * n];
    eval_rows(m, rows(wi, wi.len()), rows(wo, wo.len()), cosine, &mut f).unwrap();
    f
}

#[test]
fn tables_are_the_librarys() {
    let addr = server(&[]);
    let (status, models) = get(addr, "/api/models");
    assert_eq!(status, 200);
    for info in lobes::all_models() {
        assert_eq!(models[info.name], info.to_json(), "{}", info.name);
    }
    let (status, presets) = get(addr, "/api/presets");
    assert_eq!(status, 200);
    assert_eq!(presets.as_object().unwrap().len(), lobes::presets::all().len());
    for p in lobes::presets::all() {
        let completed = lobes::material::complete_value(&p.value, "preset").unwrap();
        assert_eq!(presets[&p.name]["material"], completed, "{}", p.name);
    }
}

/// Every preset, on random pairs, with and without the cosine: the batch evaluator's values bit
/// for bit (the JSON numbers are the shortest text of each f32).
#[test]
fn eval_answers_the_batch_evaluators_values() {
    let addr = server(&[]);
    let (wi, wo) = (random_dirs(300, 1), random_dirs(300, 2));
    for (k, p) in lobes::presets::all().iter().enumerate() {
        let cosine = k % 2 == 1;
        let (status, v) = post(addr, "/api/eval", &json!({ "material": p.name, "wi": wi, "wo": wo, "cosine": cosine }));
        assert_eq!(status, 200, "{}: {v}", p.name);
        assert_eq!(v["n"], 300);
        assert_eq!(floats(&v["f"]), library_eval(&p.material(), &wi, &wo, cosine), "{}", p.name);
    }
}

#[test]
fn one_direction_is_used_for_every_pair_and_grids_are_generated() {
    let addr = server(&[]);
    let m = Material::from_source("brushed_aluminium").unwrap();
    let wi = [0.3, -0.2, 0.9];
    let (status, v) = post(
        addr,
        "/api/eval",
        &json!({ "material": "brushed_aluminium", "wi": wi, "wo": { "hemisphere": [16, 32] } }),
    );
    assert_eq!(status, 200, "{v}");
    let grid = lobes_explore::api::hemisphere_grid(16, 32);
    assert_eq!(grid.len(), 16 * 32 * 3);
    // Row (j, k) = (1, 8): theta = 1.5 / 16 x 90 degrees, phi = 90 degrees.
    let (t, d) = (1.5f64 / 16.0 * std::f64::consts::FRAC_PI_2, &grid[(32 + 8) * 3..][..3]);
    assert!((d[0] - 0.0).abs() < 1e-12 && (d[1] - t.sin()).abs() < 1e-12 && (d[2] - t.cos()).abs() < 1e-12, "{d:?}");
    assert_eq!(floats(&v["f"]), library_eval(&m, &wi, &grid, false));
    // The largest grid answers.
    let (status, v) =
        post(addr, "/api/eval", &json!({ "material": "ward", "wi": wi, "wo": { "hemisphere": [256, 256] } }));
    assert_eq!((status, v["n"].clone()), (200, json!(65536)));
}

fn error_text(v: &Value) -> &str {
    v["error"]["text"].as_str().unwrap_or_else(|| panic!("no error text in {v}"))
}

#[test]
fn material_errors_are_worded_as_the_cli_words_them() {
    let addr = server(&[]);
    let cases = [
        json!({ "model": "ward", "alpha_x": -1 }),
        json!({ "model": "ward", "alpha_x": "rough" }),
        json!({ "model": "phong", "exponent": 1e9 }),
        json!({ "model": "nope" }),
        json!({ "model": "lafortune", "lobes": [] }),
        json!({ "model": "fakefur", "skin": { "model": "ward", "alpha_y": 9 } }),
    ];
    for m in cases {
        let (status, v) = post(addr, "/api/material", &json!({ "material": m }));
        let cli = Material::from_value(&m, "material").unwrap_err().to_string();
        assert_eq!((status, error_text(&v)), (422, cli.as_str()), "{m}");
        // Every route that takes a material says the same.
        let (status, v) = post(addr, "/api/eval", &json!({ "material": m, "wi": [0, 0, 1], "wo": [0, 0, 1] }));
        assert_eq!((status, error_text(&v)), (422, cli.as_str()), "{m}");
    }
    // Inline JSON and TOML as the CLI reads them.
    for text in ["{\"model\": \"ward\", \"alpha_x\": -1}", "model = \"ward\"\nalpha_x = -1"] {
        let (status, v) = post(addr, "/api/material", &json!({ "material": text }));
        let cli = Material::from_source(text).unwrap_err();
        assert_eq!((status, v["error"]["field"].as_str()), (422, Some(cli.field.as_str())), "{text}: {v}");
        assert_eq!(v["error"]["message"].as_str(), Some(cli.message.as_str()), "{text}");
    }
    let (status, v) = post(addr, "/api/material", &json!({ "material": "model = \"ward\"\nalpha_x = " }));
    assert_eq!(status, 422, "{v}");
    assert!(error_text(&v).starts_with("inline TOML"), "{v}");
}

#[test]
fn material_route_completes_the_table_and_writes_toml() {
    let addr = server(&[]);
    let (status, v) = post(addr, "/api/material", &json!({ "material": "brushed_aluminium" }));
    assert_eq!(status, 200, "{v}");
    let p = lobes::presets::find("brushed_aluminium").unwrap();
    let completed = lobes::material::complete_value(&p.value, "preset").unwrap();
    assert_eq!(v["material"], completed);
    let from_toml = Material::from_toml_str(v["toml"].as_str().unwrap(), "toml").unwrap();
    let from_json = Material::from_json_str(v["json"].as_str().unwrap(), "json").unwrap();
    let (wi, wo) = (random_dirs(50, 3), random_dirs(50, 4));
    let want = library_eval(&p.material(), &wi, &wo, false);
    assert_eq!(library_eval(&from_toml, &wi, &wo, false), want);
    assert_eq!(library_eval(&from_json, &wi, &wo, false), want);
    assert_eq!(v["glsl_error"], Value::Null);
    assert!(v["info"].as_array().unwrap().iter().any(|row| row[0] == "model"), "{v}");
}

#[test]
fn albedo_is_lobes_albedos() {
    let addr = server(&[]);
    let (status, v) = post(
        addr,
        "/api/albedo",
        &json!({ "material": "brushed_aluminium", "theta_o": [0, 30, 60, 89], "phi_o": 20, "samples": 20000, "seed": 7 }),
    );
    assert_eq!(status, 200, "{v}");
    let m = Material::from_source("brushed_aluminium").unwrap();
    for (i, t) in [0.0, 30.0, 60.0, 89.0].into_iter().enumerate() {
        let a = lobes::albedo::albedo_at(&m, t, 20.0, 20000, 7);
        assert_eq!(floats(&v["mean"][i]), a.mean.to_array(), "theta {t}");
        assert_eq!(floats(&v["stderr"][i]), a.stderr.to_array(), "theta {t}");
    }
}

#[test]
fn glsl_is_lobes_export_glsl_for_every_target() {
    let addr = server(&[]);
    let m = Material::from_source("brushed_aluminium").unwrap();
    for t in lobes::glsl::Target::ALL {
        let (status, v) = post(addr, "/api/glsl", &json!({ "material": "brushed_aluminium", "target": t.name() }));
        assert_eq!(status, 200, "{v}");
        assert_eq!(v["source"].as_str(), Some(lobes::glsl::fragment_shader(&m, t).as_str()));
        assert_eq!(v["library"].as_str(), Some(lobes::glsl::fragment_library(&m, t).as_str()));
        let names: Vec<String> = lobes::glsl::uniforms(&m).into_iter().map(|u| u.name).collect();
        let got: Vec<&str> = v["uniforms"].as_array().unwrap().iter().map(|u| u["name"].as_str().unwrap()).collect();
        assert_eq!(got, names);
    }
    let (status, v) = post(addr, "/api/glsl", &json!({ "material": "ward", "target": "metal" }));
    assert_eq!(status, 400);
    assert!(error_text(&v).contains("unknown GLSL target \"metal\""), "{v}");
}

/// The synthetic samples file of the measured tests: 27 rows of (wi, wo, f).
fn samples_file(dir: &std::path::Path) -> String {
    let path = dir.join("samples.csv");
    let mut text = String::new();
    for i in 0..27 {
        let t = i as f64 * 0.05;
        text += &format!("{},0,{},{},0,{},0.2,0.3,0.4\n", t.sin(), t.cos(), -(t.sin()), t.cos());
    }
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn files_are_read_only_when_the_command_line_names_them() {
    let dir = std::env::temp_dir().join(format!("lobes-explore-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let named = samples_file(&dir);
    let other = dir.join("other.csv");
    std::fs::copy(&named, &other).unwrap();
    let addr = server(&[&named]);
    let (_, session) = get(addr, "/api/session");
    assert_eq!(session["materials"][0]["source"], named.as_str());
    let dirs = json!({ "wi": [0, 0, 1], "wo": [0, 0, 1] });
    let with = |m: Value| {
        let mut b = dirs.clone();
        b["material"] = m;
        b
    };
    // By its argument, by its table, and as fake fur's skin.
    for m in [
        json!(named),
        json!({ "model": "measured", "file": named }),
        json!({ "model": "fakefur", "skin": { "model": "measured", "file": named } }),
    ] {
        let (status, v) = post(addr, "/api/eval", &with(m.clone()));
        assert_eq!(status, 200, "{m}: {v}");
    }
    // Any other path is refused before anything is read, whether it exists or not.
    for path in [other.to_str().unwrap(), "/etc/passwd", "../../etc/passwd.csv"] {
        for m in [
            json!({ "model": "measured", "file": path }),
            json!({ "model": "fakefur", "skin": { "model": "measured", "file": path } }),
        ] {
            let (status, v) = post(addr, "/api/eval", &with(m.clone()));
            assert_eq!(status, 403, "{m}: {v}");
            assert!(error_text(&v).contains("not a file named on the explorer's command line"), "{v}");
        }
        let (status, v) = post(addr, "/api/eval", &with(json!(path)));
        assert_eq!(status, 400, "{path}: {v}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn requests_are_bounded() {
    let addr = server(&[]);
    let big = vec![0.5f64; 400_000];
    let (status, v) = post(addr, "/api/eval", &json!({ "material": "ward", "wi": [0, 0, 1], "wo": big }));
    assert_eq!(status, 413, "{v}");
    assert!(error_text(&v).contains("1048576 bytes"), "{v}");
    let cases = [
        (
            "/api/eval",
            json!({ "material": "ward", "wi": [0, 0, 1], "wo": { "hemisphere": [257, 256] } }),
            "at most 65536",
        ),
        ("/api/eval", json!({ "material": "ward", "wi": [0, 0, 1], "wo": { "hemisphere": [0, 4] } }), "each side 1 to"),
        ("/api/eval", json!({ "material": "ward", "wi": [0, 0, 1, 0], "wo": [0, 0, 1] }), "give x, y, z"),
        (
            "/api/eval",
            json!({ "material": "ward", "wi": [0, 0, 0], "wo": [0, 0, 1] }),
            "direction 0 (0, 0, 0) is a zero vector",
        ),
        (
            "/api/eval",
            json!({ "material": "ward", "wi": [0, 0, 1, 0, 0, 1], "wo": [0, 0, 1, 0, 0, 1, 0, 0, 1] }),
            "3 directions against wi's 2",
        ),
        ("/api/albedo", json!({ "material": "ward", "theta_o": [0], "samples": 1 << 21 }), "allowed 1 to 1048576"),
        ("/api/albedo", json!({ "material": "ward", "theta_o": vec![1.0; 182] }), "give 1 to 181"),
        ("/api/albedo", json!({ "material": "ward", "theta_o": [0, 95] }), "theta_o[1]"),
        ("/api/albedo", json!({ "material": "ward", "theta_o": vec![1.0; 100], "samples": 1 << 20 }), "in all"),
    ];
    for (route, body, says) in cases {
        let (status, v) = post(addr, route, &body);
        assert_eq!(status, 400, "{body}: {v}");
        assert!(error_text(&v).contains(says), "{body}: {v}");
    }
}

#[test]
fn only_the_page_and_the_api_are_served() {
    let addr = server(&[]);
    let (status, body) = request(addr, "GET", "/", b"");
    assert_eq!(status, 200);
    assert!(String::from_utf8_lossy(&body).contains("<title>lobes explore</title>"));
    for path in ["/explore.js", "/style.css"] {
        assert_eq!(request(addr, "GET", path, b"").0, 200, "{path}");
    }
    for path in [
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/src/lib.rs",
        "/api",
        "/api/nope",
        "/index.html/..",
        "/etc/passwd",
        "/api/meshes/..%2fCargo.toml",
        "/api/meshes/blob.obj",
    ] {
        let (status, body) = request(addr, "GET", path, b"");
        assert!(status == 404 || status == 400, "{path}: {status}");
        assert!(!String::from_utf8_lossy(&body).contains("[package]"), "{path}");
    }
    // The API's methods are its own.
    assert_eq!(request(addr, "GET", "/api/eval", b"").0, 405);
    assert_eq!(request(addr, "POST", "/api/models", b"{}").0, 405);
}

/// A thousand malformed requests of many kinds (broken HTTP, wrong routes and methods, bodies
/// that are not JSON, JSON of the wrong shape, bad values everywhere), then a good one: the
/// server answered every one with an error status and still answers correctly.
#[test]
fn a_thousand_malformed_requests_leave_the_server_answering() {
    let addr = server(&[]);
    let mut rng = Rng::new(99);
    let mut pick = |n: usize| (rng.uniform() * n as f32) as usize % n;
    let bodies: Vec<Vec<u8>> = vec![
        b"".to_vec(),
        b"{".to_vec(),
        b"nul".to_vec(),
        b"[1, 2, 3]".to_vec(),
        b"{\"material\": \"ward\", \"wi\": [0, 0, 1]}".to_vec(),
        b"{\"material\": \"ward\", \"wi\": \"up\", \"wo\": [0, 0, 1]}".to_vec(),
        b"{\"material\": \"ward\", \"wi\": [NaN, 0, 1], \"wo\": [0, 0, 1]}".to_vec(),
        b"{\"material\": \"ward\", \"wi\": [1e999, 0, 1], \"wo\": [0, 0, 1]}".to_vec(),
        b"{\"material\": {\"model\": \"ward\", \"alpha_x\": -3}, \"wi\": [0, 0, 1], \"wo\": [0, 0, 1]}".to_vec(),
        b"{\"material\": 5, \"wi\": [0, 0, 1], \"wo\": [0, 0, 1]}".to_vec(),
        b"{\"material\": \"ward\", \"wi\": [0, 0, 1], \"wo\": [0, 0, 1], \"extra\": 1}".to_vec(),
        b"{\"material\": \"ward\", \"theta_o\": [-5]}".to_vec(),
        b"{\"material\": \"ward\", \"theta_o\": [10], \"samples\": -1}".to_vec(),
        b"{\"material\": \"ward\", \"target\": \"dx12\"}".to_vec(),
        b"{\"material\": {\"model\": \"fakefur\", \"skin\": {\"model\": \"fakefur\", \"skin\": 7}}}".to_vec(),
        b"{\"material\": {\"model\": \"lafortune\", \"lobes\": [{\"cz\": \"x\"}]}}".to_vec(),
        b"{\"material\": \"ward\", \"wi\": {\"hemisphere\": [99999999999, 1]}, \"wo\": [0, 0, 1]}".to_vec(),
        "{\"material\": \"\u{1F600}\"}".as_bytes().to_vec(),
        vec![0xff, 0xfe, 0x00, 0x7b],
        format!("{}1{}", "[".repeat(5000), "]".repeat(5000)).into_bytes(),
    ];
    let routes = [
        "/api/eval",
        "/api/albedo",
        "/api/glsl",
        "/api/material",
        "/api/models",
        "/nope",
        "/api/eval/x",
        "/api/meshes/blob",
        "/api/environment",
    ];
    for i in 0..1000 {
        let (status, _) = match i % 5 {
            // Broken HTTP framing.
            0 => {
                let junk: &[&[u8]] = &[
                    b"GARBAGE\r\n\r\n",
                    b"POST /api/eval HTTP/1.1\r\nContent-Length: 99999999999999999999\r\n\r\n{}",
                    b"POST /api/eval HTTP/1.1\r\nHost: x\r\nContent-Length: 10\r\nConnection: close\r\n\r\n{\"a\"",
                    b"GET / HTTP/9.9\r\n\r\n",
                    b"POST /api/eval HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\nzz\r\n",
                    b"\x00\x01\x02\x03",
                ];
                raw(addr, junk[pick(junk.len())], true)
            }
            // Wrong methods.
            1 => {
                request(addr, ["PUT", "DELETE", "PATCH", "GET"][pick(4)], routes[pick(3)], &bodies[pick(bodies.len())])
            }
            _ => request(addr, "POST", routes[pick(routes.len())], &bodies[pick(bodies.len())]),
        };
        // An answer with an error status, or the connection closed on broken framing.
        assert!(status == 0 || (400..500).contains(&status), "request {i}: status {status}");
    }
    let (status, v) = post(addr, "/api/eval", &json!({ "material": "ward", "wi": [0, 0, 1], "wo": [0, 0, 1] }));
    assert_eq!(status, 200, "{v}");
    let want = library_eval(&Material::from_source("ward").unwrap(), &[0.0, 0.0, 1.0], &[0.0, 0.0, 1.0], false);
    assert_eq!(floats(&v["f"]), want);
}

#[test]
fn half_diff_pairs_are_the_plots_slice() {
    let addr = server(&[]);
    let (status, v) = post(
        addr,
        "/api/eval",
        &json!({ "material": "satin", "half_diff": { "size": [6, 4], "phi_h": 30, "phi_d": 90 } }),
    );
    assert_eq!(status, 200, "{v}");
    let (mut wi, mut wo) = (Vec::new(), Vec::new());
    for j in 0..4 {
        for k in 0..6 {
            let (th, td) = ((k as f64 + 0.5) / 6.0 * 90.0, (j as f64 + 0.5) / 4.0 * 90.0);
            let (i, o) = lobes::angles::half_diff_to_dirs(
                th.to_radians() as f32,
                30f64.to_radians() as f32,
                td.to_radians() as f32,
                90f64.to_radians() as f32,
            );
            wi.extend(i.to_array().map(f64::from));
            wo.extend(o.to_array().map(f64::from));
        }
    }
    assert_eq!(floats(&v["f"]), library_eval(&Material::from_source("satin").unwrap(), &wi, &wo, false));
    let (status, v) = post(addr, "/api/eval", &json!({ "material": "satin", "half_diff": { "size": [300, 300] } }));
    assert!(status == 400 && error_text(&v).contains("at most 65536 pairs"), "{v}");
    let (status, v) = post(addr, "/api/eval", &json!({ "material": "satin", "wi": [0, 0, 1] }));
    assert!(status == 400 && error_text(&v).contains("give wi and wo, or half_diff"), "{v}");
}

fn le_floats(bytes: &[u8]) -> Vec<f32> {
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

#[test]
fn the_environment_is_the_studio_map_and_its_tables() {
    let addr = server(&[]);
    let (status, v) = get(addr, "/api/environment");
    assert_eq!(status, 200);
    let (w, h) = lobes_explore::ENVIRONMENT_SIZE;
    assert_eq!((v["width"].as_u64(), v["height"].as_u64()), (Some(w as u64), Some(h as u64)));
    assert_eq!(v["glsl"], lobes::glsl::ENVIRONMENT);
    let map = lobes::envmap::EnvMap::from_rgb(w, h, lobes::envmap::studio(w, h), 0.0).unwrap();
    // The file lobes render reads for the studio is the same map.
    let file =
        lobes::envmap::EnvMap::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/env/studio.exr"), 0.0)
            .unwrap();
    let (texels, rows, patches) = map.sampling_tables();
    assert_eq!(file.sampling_tables().0, texels);
    let (status, body) = request(addr, "GET", "/api/environment/tables", b"");
    assert_eq!(status, 200);
    let mut want: Vec<f32> = texels.iter().flatten().copied().collect();
    for (threshold, alias) in rows.iter().chain(&patches) {
        want.extend([*threshold, *alias as f32]);
    }
    assert_eq!(le_floats(&body), want);
}

#[test]
fn the_meshes_are_the_shipped_files_placed_in_the_unit_ball() {
    let addr = server(&[]);
    let (status, list) = get(addr, "/api/meshes");
    assert_eq!(status, 200);
    let names: Vec<&str> = list.as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["blob", "pillow", "knot"]);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/meshes");
    for m in list.as_array().unwrap() {
        let file = lobes_render::geometry::Mesh::load(&dir.join(m["file"].as_str().unwrap())).unwrap();
        assert_eq!(m["triangles"].as_u64(), Some(file.triangle_count() as u64), "{m}");
        let (status, body) = request(addr, "GET", &format!("/api/meshes/{}", m["name"].as_str().unwrap()), b"");
        assert_eq!(status, 200);
        let corners = le_floats(&body);
        assert_eq!(corners.len(), 27 * file.triangle_count(), "{m}");
        let c: Vec<f32> = m["centre"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
        let r = m["radius"].as_f64().unwrap() as f32;
        let mut far = 0f32;
        for (k, corner) in corners.chunks_exact(9).enumerate() {
            let p = glam::Vec3::from_slice(&corner[0..3]);
            let (n, t) = (glam::Vec3::from_slice(&corner[3..6]), glam::Vec3::from_slice(&corner[6..9]));
            far = far.max(p.length());
            assert!((n.length() - 1.0).abs() < 1e-3 && (t.length() - 1.0).abs() < 1e-3, "{m} corner {k}: {n} {t}");
            // Corner k is vertex indices[k / 3][k % 3] of the file, moved by the placement.
            let tri = file.indices[k / 3];
            let q = file.positions[tri[k % 3] as usize];
            let want = (q - glam::Vec3::new(c[0], c[1], c[2])) / r;
            assert!((p - want).length() < 1e-5, "{m} corner {k}: {p} against {want}");
        }
        // The farthest corner touches the unit sphere.
        assert!((far - 1.0).abs() < 1e-5, "{m}: {far}");
    }
    let (status, v) = get(addr, "/api/meshes/teapot");
    assert_eq!(status, 404);
    assert!(v["error"]["text"].as_str().unwrap().contains("blob, pillow, knot"), "{v}");
}

/// `lobes fit`'s library call on `data` with the CLI's defaults for `model`.
fn library_fit(data: &Material, model: &str, lobes: Option<usize>) -> lobes::fit::FitResult {
    use lobes::fit::{FitData, FitOptions, Space, SpaceOptions};
    let opts = FitOptions::default();
    let fd = FitData::from_material(data, lobes::fit::data::DEFAULT_PAIRS, opts.seed).unwrap();
    let space = Space::new(model, &SpaceOptions { fixes: vec![], init: None, lobes, isotropic: fd.isotropic }).unwrap();
    lobes::fit::fit(&fd, &space, &opts, &|_| true).unwrap()
}

#[test]
fn fit_is_lobes_fit_and_recovers_a_known_material() {
    let addr = server(&[]);
    // Ward fitted to a Ward preset: the fit is the library's, and it finds the preset again.
    let (status, v) = post(addr, "/api/fit", &json!({ "data": "brushed_aluminium", "model": "ward" }));
    assert_eq!(status, 200, "{v}");
    let data = Material::from_source("brushed_aluminium").unwrap();
    let want = library_fit(&data, "ward", None);
    let completed = lobes::material::complete_value(&want.value, "the fit").unwrap();
    assert_eq!(v["material"], completed);
    assert_eq!(v["loss"].as_f64(), Some(want.loss));
    assert_eq!(v["objective"].as_f64(), Some(want.objective));
    let albedo_error: Vec<f64> = want.albedo_error.unwrap().to_array().iter().map(|&e| f64::from(e)).collect();
    assert_eq!(v["albedo_error"], json!(albedo_error));
    assert!(v["toml"].as_str().unwrap().starts_with("# lobes "), "{}", v["toml"]);
    assert!(want.loss < 1e-3, "loss {}", want.loss);
    let preset =
        lobes::material::complete_value(&lobes::presets::find("brushed_aluminium").unwrap().value, "p").unwrap();
    for key in ["alpha_x", "alpha_y"] {
        let (got, was) = (v["material"][key].as_f64().unwrap(), preset[key].as_f64().unwrap());
        assert!((got / was - 1.0).abs() < 0.02, "{key}: {got} against {was}");
    }
    // Bad requests name their field.
    for (body, field, words) in [
        (json!({ "data": "brushed_aluminium", "model": "nope" }), "model", "nope"),
        (json!({ "data": "brushed_aluminium", "model": "ward", "starts": 0 }), "starts", "allowed 1 to 32"),
        (json!({ "data": "brushed_aluminium", "model": "ward", "pairs": 1 << 20 }), "pairs", "allowed 1 to 65536"),
        (json!({ "data": "brushed_aluminium", "model": "ward", "loss": "l3" }), "loss", "l3"),
        (json!({ "data": "brushed_aluminium", "model": "ward", "albedo_weight": -1 }), "albedo_weight", "allowed 0"),
        (json!({ "data": "brushed_aluminium", "model": "ward", "albedo_weight": 1e9 }), "albedo_weight", "to 1000"),
        (
            json!({ "data": "brushed_aluminium", "model": "ward", "fix": { "variant": "sideways" } }),
            "model",
            "sideways",
        ),
        (json!({ "data": "no_such_preset", "model": "ward" }), "", "no_such_preset"),
    ] {
        let (status, v) = post(addr, "/api/fit", &body);
        assert!((400..500).contains(&status), "{body}: {status} {v}");
        let text = error_text(&v);
        assert!(text.contains(words), "{body}: {text}");
        if !field.is_empty() {
            assert_eq!(v["error"]["field"], field, "{body}: {v}");
        }
    }
}
