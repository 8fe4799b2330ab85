//! The GLSL library and the shaders generated from materials: every model and every preset's
//! fragment shader compiles for every target with glslangValidator (Debian's glslang-tools), the
//! uniforms cover every parameter with its value, and the library files keep their rules.

use lobes::Material;
use lobes::glsl::{
    self, FAKEFUR_MAX_LAYERS, FILES, Target, eval_call, fragment_shader, library_source, struct_literal, struct_name,
    uniforms,
};
use lobes::presets;
use serde_json::json;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::Command;

/// The validator, or a failure that says how to install it.
fn glslang() -> &'static str {
    let found = Command::new("glslangValidator").arg("--version").output().map(|o| o.status.success());
    assert!(
        matches!(found, Ok(true)),
        "glslangValidator not found: run `bash scripts/setup.sh` (it installs Debian's glslang-tools), then test again"
    );
    "glslangValidator"
}

/// Compiles `source` as a fragment shader for `target`: the compiler's messages on failure.
fn try_compile(source: &str, target: Target, what: &str) -> Result<(), String> {
    let dir = std::env::temp_dir().join(format!("lobes-glsl-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stem: String = what.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    let path: PathBuf = dir.join(format!("{stem}-{target}.frag"));
    std::fs::write(&path, source).unwrap();
    let mut cmd = Command::new(glslang());
    cmd.args(["-S", "frag"]);
    if target == Target::Vulkan {
        cmd.args(["-V", "-o"]).arg(dir.join(format!("{stem}.spv")));
    }
    let out = cmd.arg(&path).output().expect("glslangValidator runs");
    std::fs::remove_file(&path).unwrap();
    let _ = std::fs::remove_file(dir.join(format!("{stem}.spv")));
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
    }
}

/// As [`try_compile`], failing the test with the compiler's messages.
fn compile(source: &str, target: Target, what: &str) {
    if let Err(e) = try_compile(source, target, what) {
        panic!("{what} does not compile for {target}:\n{e}");
    }
}

/// One fragment shader that bakes every material of `all` with `struct_literal` as a constant in a
/// function of its own, which returns `eval_call`; `main` adds them all up. The fake-fur library
/// holds every model, so one compilation per target covers every material.
fn baked_shader(all: &[(String, Material)], target: Target) -> String {
    let (inputs, output) = match target {
        Target::Gl330 | Target::Gles300 => ("in vec3 v_wi;\nin vec3 v_wo;\n", "layout(location = 0) out vec4 color;\n"),
        _ => (
            "layout(location = 0) in vec3 v_wi;\nlayout(location = 1) in vec3 v_wo;\n",
            "layout(location = 0) out vec4 color;\n",
        ),
    };
    let mut s = format!("{}{}\n", target.preamble(), library_source("fakefur").unwrap());
    let mut sum = String::from("vec3(0.0)");
    for (k, (_, m)) in all.iter().enumerate() {
        s += &format!(
            "vec3 baked_{k}(vec3 wi, vec3 wo) {{\n    const {} M = {};\n    return {};\n}}\n",
            struct_name(m),
            struct_literal(m),
            eval_call(m)
        );
        sum += &format!(" + baked_{k}(v_wi, v_wo)");
    }
    s + &format!("{inputs}{output}void main() {{\n    color = vec4({sum}, 1.0);\n}}\n")
}

fn preset(name: &str) -> Material {
    Material::preset(name).unwrap_or_else(|| panic!("preset {name}"))
}

fn mat(v: serde_json::Value) -> Material {
    Material::from_value(&v, "test").unwrap()
}

/// One material per model and option, beyond the presets: every Ward variant and Cook-Torrance
/// combination, an anisotropic Lafortune with eight lobes, and fur over each kind of skin.
fn variants() -> Vec<(String, Material)> {
    let mut out = Vec::new();
    for v in ["ward", "duer", "balanced"] {
        out.push((format!("ward_{v}"), mat(json!({"model": "ward", "variant": v}))));
    }
    for d in ["beckmann", "ggx"] {
        for f in ["none", "schlick", "conductor"] {
            for s in ["smith_separable", "smith_correlated", "v_cavity"] {
                let mut m = json!({"model": "cook_torrance", "distribution": d, "fresnel": f, "shadowing": s});
                if s == "v_cavity" {
                    m["diffuse"] = json!([0.1, 0.2, 0.3]);
                }
                out.push((format!("ct_{d}_{f}_{s}"), mat(m)));
            }
        }
    }
    let lobes: Vec<_> = (0..8)
        .map(|j| json!({"cx": -1.0 - 0.01 * j as f64, "cy": [-0.9, -0.95, -0.99], "cz": 1.0, "n": 10.0 + j as f64}))
        .collect();
    out.push(("lafortune_8".into(), mat(json!({"model": "lafortune", "diffuse": 0.1, "lobes": lobes}))));
    for skin in [
        "white_lambert",
        "phong_plastic",
        "blinn_plastic",
        "banks_brushed",
        "rolled_brass",
        "brushed_gold",
        "satin",
        "silk_fibres",
    ] {
        out.push((format!("fur_over_{skin}"), mat(json!({"model": "fakefur", "skin": skin}))));
    }
    out.push(("fur_over_fur".into(), mat(json!({"model": "fakefur", "skin": "brown_fur", "density": 20.0}))));
    out
}

#[test]
fn every_library_file_compiles_alone_with_common_for_every_target() {
    for model in lobes::MODELS {
        let src = library_source(model.name).unwrap();
        for target in Target::ALL {
            let shader = format!(
                "{}{src}\nlayout(location = 0) out vec4 color;\nvoid main() {{\n    color = vec4(1.0);\n}}\n",
                target.preamble()
            );
            compile(&shader, target, &format!("library_{}", model.name));
        }
    }
}

#[test]
fn baked_materials_compile_for_every_target() {
    let mut all: Vec<(String, Material)> = presets::all().iter().map(|p| (p.name.clone(), p.material())).collect();
    all.extend(variants());
    for (name, m) in &all {
        glsl::check(m).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    for target in Target::ALL {
        compile(&baked_shader(&all, target), target, "baked_materials");
    }
}

#[test]
fn every_preset_fragment_shader_compiles_for_every_target() {
    let mut all: Vec<(String, Material)> = presets::all().iter().map(|p| (p.name.clone(), p.material())).collect();
    all.extend(variants().into_iter().filter(|(n, _)| n.starts_with("fur_over_fur") || n == "lafortune_8"));
    for (name, m) in &all {
        for target in Target::ALL {
            compile(&fragment_shader(m, target), target, &format!("fragment_{name}"));
        }
    }
}

/// The fields of `struct NAME { ... };` in a library file.
fn struct_fields(source: &str, name: &str) -> Vec<String> {
    let start = source.find(&format!("struct {name} {{")).unwrap_or_else(|| panic!("struct {name}"));
    let body = &source[start..start + source[start..].find("};").unwrap()];
    body.lines()
        .skip(1)
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .map(|l| l.trim_end_matches(';').split_whitespace().nth(1).unwrap().split('[').next().unwrap().to_string())
        .collect()
}

fn file(name: &str) -> &'static str {
    FILES.iter().find(|f| f.0 == name).unwrap_or_else(|| panic!("{name}")).1
}

/// The models whose Rust struct fields are exactly their parameter table's rows.
const PLAIN: [&str; 7] = ["lambert", "phong", "blinn_phong", "banks", "ward", "cook_torrance", "ashikhmin_shirley"];

#[test]
fn glsl_structs_mirror_the_parameters() {
    for info in lobes::MODELS.iter().filter(|m| PLAIN.contains(&m.name) || m.name == "kajiya_kay") {
        let m = lobes::presets::REPRESENTATIVE[lobes::MODELS.iter().position(|x| x.name == info.name).unwrap()];
        let fields = struct_fields(file(&format!("{}.glsl", info.name)), struct_name(&preset(m)));
        let params: Vec<&str> = info.params.iter().map(|p| p.name).collect();
        let (a, b): (BTreeSet<&str>, BTreeSet<&str>) =
            (fields.iter().map(String::as_str).collect(), params.iter().copied().collect());
        assert_eq!(a, b, "{}: GLSL struct fields vs. parameter table", info.name);
    }
    assert_eq!(struct_fields(file("lafortune.glsl"), "LafortuneLobe"), ["cx", "cy", "cz", "n"]);
    assert_eq!(struct_fields(file("lafortune.glsl"), "Lafortune"), ["diffuse", "lobes", "lobe_count"]);
    assert_eq!(
        struct_fields(file("fakefur.glsl"), "HairLayer"),
        [
            "kd",
            "ks",
            "exponent",
            "rho_reflect",
            "rho_transmit",
            "rho_surface",
            "cos_theta_max",
            "cos_theta_min",
            "coverage",
            "hair_shadow",
            "hair_tangent"
        ]
    );
    assert_eq!(struct_fields(file("fakefur.glsl"), "Fakefur"), ["skin", "hair", "layer_count"]);
}

#[test]
fn model_files_are_pure_and_cite_their_sources() {
    for (name, src) in FILES {
        for banned in ["uniform ", "#version", "#include", "layout(", "texture(", "sampler", "buffer "] {
            let code: String = src.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
            assert!(!code.contains(banned), "{name} contains `{banned}`");
        }
        if glsl::SHARED.contains(name) {
            continue;
        }
        let model = name.trim_end_matches(".glsl");
        let info = lobes::material::model_info(model).unwrap();
        let header: String = src.lines().take_while(|l| l.starts_with("//")).collect::<Vec<_>>().join("\n");
        // The first author's surname and the year, as the Rust citation gives them.
        let author = info.citation.split(',').next().unwrap().split_whitespace().last().unwrap();
        let year = info.citation.split(',').find(|p| p.trim().chars().all(|c| c.is_ascii_digit())).unwrap().trim();
        assert!(header.contains(author) && header.contains(year), "{name}: header lacks `{author}` / `{year}`");
        assert!(src.contains(&format!("vec3 {model}_eval(")), "{name} lacks {model}_eval");
        let struct_type = struct_name(&preset(
            lobes::presets::REPRESENTATIVE[lobes::MODELS.iter().position(|m| m.name == model).unwrap()],
        ));
        assert!(
            src.contains(&format!("LobesSample {model}_sample({struct_type} m, vec3 wo, vec3 u)")),
            "{name} lacks {model}_sample with the Rust argument order"
        );
        assert!(
            src.contains(&format!("float {model}_pdf({struct_type} m, vec3 wo, vec3 wi)")),
            "{name} lacks {model}_pdf with the Rust argument order"
        );
    }
}

#[test]
fn library_source_orders_its_files() {
    assert!(library_source("no_such_model").is_none());
    assert!(library_source("common").is_none());
    let ward = library_source("ward").unwrap();
    assert!(ward.starts_with(glsl::COMMON) && ward.contains(file("ward.glsl")) && !ward.contains("struct Phong"));
    let fur = library_source("fakefur").unwrap();
    let mut at = 0;
    for (name, src) in FILES {
        let pos = fur.find(src).unwrap_or_else(|| panic!("fakefur library lacks {name}"));
        assert!(pos >= at, "{name} out of order");
        at = pos;
    }
}

#[test]
fn material_source_narrows_fake_fur_to_its_skin() {
    // The SKIN_* values fakefur.glsl defines, by model name.
    let ids: Vec<(String, usize)> = file("fakefur.glsl")
        .lines()
        .filter_map(|l| l.strip_prefix("#define SKIN_"))
        .map(|l| {
            let (name, value) = l.split_once(' ').unwrap();
            (name.to_lowercase(), value.trim().parse().unwrap())
        })
        .collect();
    assert_eq!(ids.len(), 9, "{ids:?}");
    for (skin, id) in &ids {
        let named = lobes::presets::REPRESENTATIVE[lobes::MODELS.iter().position(|m| m.name == skin).unwrap()];
        let fur = Material::from_value(&json!({"model": "fakefur", "skin": named}), "test")
            .unwrap_or_else(|e| panic!("{skin}: {e}"));
        let src = glsl::material_source(&fur);
        assert!(src.starts_with(&format!("#define FAKEFUR_SKIN {id}\n")), "{skin}: {}", &src[..40]);
        assert!(src.ends_with(&library_source("fakefur").unwrap()));
        // Fur over fur narrows to the innermost skin.
        let deep =
            Material::from_value(&json!({"model": "fakefur", "skin": {"model": "fakefur", "skin": named}}), "test")
                .unwrap();
        assert!(glsl::material_source(&deep).starts_with(&format!("#define FAKEFUR_SKIN {id}\n")), "{skin}");
    }
    let ward = preset("brushed_aluminium");
    assert_eq!(glsl::material_source(&ward), library_source("ward").unwrap());
    // A scene's library narrows only when all its fur lies over one skin model.
    let fur = library_source("fakefur").unwrap();
    let (brown, sparse) = (preset("brown_fur"), preset("sparse_white_fur"));
    let over_ward = Material::from_value(&json!({"model": "fakefur", "skin": "brushed_aluminium"}), "test").unwrap();
    assert_eq!(glsl::shared_source(&[&ward]), fur);
    assert_eq!(glsl::shared_source(&[&ward, &over_ward]), glsl::material_source(&over_ward));
    assert_eq!(
        glsl::shared_source(&[&brown, &over_ward]),
        format!("#define LAFORTUNE_LOBES 3\n#define FAKEFUR_LAYERS 1\n{fur}")
    );
    assert!(glsl::shared_source(&[&brown, &sparse, &ward]).starts_with("#define FAKEFUR_SKIN "));
}

fn find<'a>(us: &'a [glsl::Uniform], name: &str) -> &'a glsl::Uniform {
    us.iter().find(|u| u.name == name).unwrap_or_else(|| panic!("no uniform {name} in {us:?}"))
}

#[test]
fn uniforms_list_every_parameter_with_its_value() {
    for info in lobes::MODELS.iter().filter(|m| PLAIN.contains(&m.name)) {
        for p in presets::all().iter().filter(|p| p.value["model"] == info.name) {
            let m = p.material();
            let us = uniforms(&m);
            let names: BTreeSet<&str> = us.iter().map(|u| u.name.as_str()).collect();
            let params: BTreeSet<&str> = info.params.iter().map(|p| p.name).collect();
            assert_eq!(names, params, "preset {}", p.name);
            for u in &us {
                assert_eq!(u.value.len(), if u.glsl_type == "vec3" { 3 } else { 1 }, "{}", u.name);
            }
        }
    }
    // Values, by hand from presets.toml.
    let us = uniforms(&preset("brushed_aluminium"));
    assert_eq!(find(&us, "alpha_x").value, [0.04]);
    assert_eq!(find(&us, "alpha_y").value, [0.22]);
    assert_eq!(find(&us, "specular").value, [0.55, 0.56, 0.57]);
    assert_eq!(find(&us, "diffuse").value, [0.05; 3]);
    assert_eq!((find(&us, "variant").glsl_type, find(&us, "variant").value[0]), ("int", 2.0));
    let us = uniforms(&preset("brushed_gold"));
    assert_eq!(find(&us, "distribution").value, [0.0]);
    assert_eq!(find(&us, "fresnel").value, [2.0]);
    assert_eq!(find(&us, "shadowing").value, [1.0]);
    assert_eq!(find(&us, "eta").value, [0.17, 0.43, 1.46]);
    assert_eq!(find(&us, "k").value, [3.6, 2.4, 1.9]);
    assert_eq!(find(&us, "diffuse").value, [0.0; 3]);
    let us = uniforms(&preset("satin"));
    assert_eq!((find(&us, "nu").value[0], find(&us, "nv").value[0]), (6.0, 180.0));
}

#[test]
fn lafortune_exposes_the_notes_27_lobe_values_and_the_diffuse_colour() {
    let us = uniforms(&preset("matte_finished_steel"));
    // The notes' table (VGP 352): lobe, C_xy, C_z, n per channel.
    let notes = [
        ([-1.11854, -1.11845, -1.11999], [1.01272, 1.01469, 1.01942], [15.8708, 15.6489, 15.4571]),
        ([-1.05334, -1.06409, -1.08378], [0.69541, 0.662178, 0.626672], [111.267, 88.9222, 65.2179]),
        ([-1.01684, -1.01635, -1.01529], [1.00132, 1.00112, 1.00108], [180.181, 184.152, 195.773]),
    ];
    let mut names = vec!["diffuse".to_string()];
    for (j, (cxy, cz, n)) in notes.iter().enumerate() {
        assert_eq!(find(&us, &format!("lobe{}_cxy", j + 1)).value, cxy);
        assert_eq!(find(&us, &format!("lobe{}_cz", j + 1)).value, cz);
        assert_eq!(find(&us, &format!("lobe{}_n", j + 1)).value, n);
        names.extend(["cxy", "cz", "n"].map(|c| format!("lobe{}_{c}", j + 1)));
    }
    assert_eq!(us.iter().map(|u| u.name.clone()).collect::<Vec<_>>(), names);
    let lobe_values: usize = us.iter().filter(|u| u.name.starts_with("lobe")).map(|u| u.value.len()).sum();
    assert_eq!(lobe_values, 27);
    assert_eq!(find(&us, "diffuse").value, [0.0; 3]);
    // An anisotropic lobe has cx and cy apart.
    let us = uniforms(&preset("anisotropic_steel_lafortune"));
    assert_eq!(find(&us, "lobe1_cx").value, [-1.11854, -1.11845, -1.11999]);
    assert_eq!(find(&us, "lobe2_cy").value, [-0.9965, -0.99602, -0.99498]);
    assert!(us.iter().all(|u| !u.name.ends_with("_cxy")));
}

#[test]
fn fur_uniforms_are_the_hair_layer_then_the_prefixed_skin() {
    let m = preset("brown_fur");
    let us = uniforms(&m);
    let skin = uniforms(&preset("skin"));
    let hair = [
        "kd",
        "ks",
        "exponent",
        "rho_reflect",
        "rho_transmit",
        "rho_surface",
        "cos_theta_max",
        "cos_theta_min",
        "coverage",
        "hair_shadow",
        "hair_tangent",
    ];
    assert_eq!(us.len(), hair.len() + skin.len());
    for (u, name) in us.iter().zip(hair) {
        assert_eq!(u.name, name);
    }
    for (u, s) in us[hair.len()..].iter().zip(&skin) {
        assert_eq!((u.name.clone(), &u.value), (format!("skin_{}", s.name), &s.value));
    }
    // brown_fur: theta 25..85 degrees, D = 200, l = 1, radii 0.01 and 0.004, elevation 15 degrees.
    let near = |name: &str, want: f32| {
        let got = find(&us, name).value[0];
        assert!((got - want).abs() < 1e-6, "{name} = {got}, want {want}");
    };
    near("cos_theta_min", 25f32.to_radians().cos());
    near("cos_theta_max", 85f32.to_radians().cos());
    near("coverage", 200.0 * (0.01 + 0.004) / 2.0);
    near("exponent", 25.0);
    assert_eq!(find(&us, "kd").value, [0.3, 0.17, 0.08]);
    let t = &find(&us, "hair_tangent").value;
    assert!((t[0] - 15f32.to_radians().cos()).abs() < 1e-6 && t[1] == 0.0);
    // Fur over fur: two layers, the inner one and its skin prefixed once and twice.
    let m2 = mat(json!({"model": "fakefur", "skin": "brown_fur", "density": 20.0}));
    let us2 = uniforms(&m2);
    near_in(&us2, "coverage", 20.0 * (0.01 + 0.005) / 2.0);
    near_in(&us2, "skin_coverage", 200.0 * (0.01 + 0.004) / 2.0);
    assert_eq!(find(&us2, "skin_skin_lobe1_cxy").value, find(&skin, "lobe1_cxy").value);
    assert!(struct_literal(&m2).ends_with(", 2)"), "{}", struct_literal(&m2));
}

fn near_in(us: &[glsl::Uniform], name: &str, want: f32) {
    let got = find(us, name).value[0];
    assert!((got - want).abs() < 1e-6, "{name} = {got}, want {want}");
}

#[test]
fn fragment_shader_comment_block_lists_every_uniform_with_its_value() {
    for p in presets::all() {
        let m = p.material();
        for target in Target::ALL {
            let s = fragment_shader(&m, target);
            assert!(s.starts_with(target.preamble()));
            let comment: Vec<&str> = s
                .lines()
                .take_while(|l| l.starts_with("//") || l.starts_with('#') || l.starts_with("precision"))
                .collect();
            for u in uniforms(&m) {
                let value = if u.glsl_type == "int" {
                    format!("{}", u.value[0] as i32)
                } else {
                    u.value.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ")
                };
                let line = comment.iter().find(|l| l.split_whitespace().nth(1) == Some(u.name.as_str()));
                let line = line.unwrap_or_else(|| panic!("{}: no comment line for {}", p.name, u.name));
                assert!(line.contains(&value), "{}: `{line}` lacks {value}", p.name);
                assert!(
                    s.contains(&format!("{} {};", u.glsl_type, u.name))
                        || s.contains(&format!("{} {} = ", u.glsl_type, u.name))
                );
            }
            for scene in ["light_position", "light_intensity", "camera_position"] {
                assert!(comment.iter().any(|l| l.contains(scene)), "{scene}");
            }
            assert_eq!(s.contains("uniform vec3 light_position = vec3("), target.uniform_initialisers(), "{target}");
            assert_eq!(s.contains("uniform LobesUniforms"), target == Target::Vulkan, "{target}");
        }
    }
    // The notes' numbers appear in the exported steel shader.
    let s = fragment_shader(&preset("matte_finished_steel"), Target::Gl330);
    for v in ["-1.11854, -1.11845, -1.11999", "0.69541, 0.662178, 0.626672", "180.181, 184.152, 195.773"] {
        assert!(s.contains(v), "{v}");
    }
    assert!(s.contains("uniform vec3 lobe2_n = vec3(111.267, 88.9222, 65.2179);"));
}

#[test]
fn struct_literal_and_eval_call() {
    let m = preset("brushed_aluminium");
    assert_eq!(struct_name(&m), "Ward");
    assert_eq!(eval_call(&m), "ward_eval(M, wi, wo)");
    assert_eq!(struct_literal(&m), "Ward(vec3(0.05), vec3(0.55, 0.56, 0.57), 0.04, 0.22, WARD_VARIANT_BALANCED)");
    let m = preset("brown_fur");
    assert_eq!(eval_call(&m), "fakefur_eval(M, wi, wo)");
    let lit = struct_literal(&m);
    assert!(
        lit.starts_with("Fakefur(Skin(SKIN_LAFORTUNE, SKIN_NO_LAMBERT, SKIN_NO_PHONG, SKIN_NO_BLINN_PHONG, Lafortune(")
    );
    assert!(lit.ends_with("HAIR_LAYER_NONE, HAIR_LAYER_NONE, HAIR_LAYER_NONE), 1)"), "{lit}");
    let m = preset("matte_finished_steel");
    let lit = struct_literal(&m);
    assert!(lit.starts_with("Lafortune(vec3(0.0), LafortuneLobe[LAFORTUNE_MAX_LOBES](LafortuneLobe(vec3(-1.11854, -1.11845, -1.11999), vec3(-1.11854, -1.11845, -1.11999), vec3(1.01272, 1.01469, 1.01942), vec3(15.8708, 15.6489, 15.4571)), "));
    assert!(lit.ends_with("LAFORTUNE_LOBE_NONE), 3)"), "{lit}");
}

#[test]
fn fur_nested_too_deep_is_refused_clearly() {
    let mut v = json!({"model": "lambert"});
    for _ in 0..FAKEFUR_MAX_LAYERS {
        v = json!({"model": "fakefur", "skin": v});
    }
    let ok = Material::from_value(&v, "t").unwrap();
    glsl::check(&ok).unwrap();
    compile(&fragment_shader(&ok, Target::Gles300), Target::Gles300, "fur_max_depth");
    let deep = Material::from_value(&json!({"model": "fakefur", "skin": v}), "t").unwrap();
    let e = glsl::check(&deep).unwrap_err().to_string();
    assert!(e.contains("nested 5 deep") && e.contains("FAKEFUR_MAX_LAYERS"), "{e}");
    let s = fragment_shader(&deep, Target::Gl330);
    assert!(s.lines().nth(1).unwrap().starts_with("#error fake fur nested 5 deep"), "{}", &s[..200]);
    // The validator refuses it, with the reason.
    let e = try_compile(&s, Target::Gl330, "fur_too_deep").unwrap_err();
    assert!(e.contains("fake fur nested 5 deep"), "{e}");
}

/// The vertex shader docs/glsl.md shows links with exported fragment shaders: the interface it
/// documents (v_position, v_normal, v_tangent) is the one the export uses.
#[test]
fn documented_vertex_shader_links_with_exported_fragment_shaders() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/glsl.md")).unwrap();
    let start = doc.find("```glsl\n#version 330 core").expect("docs/glsl.md shows a vertex shader") + "```glsl\n".len();
    let vertex = &doc[start..start + doc[start..].find("```").unwrap()];
    let dir = std::env::temp_dir().join(format!("lobes-glsl-link-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("doc.vert"), vertex).unwrap();
    for name in ["matte_finished_steel", "brown_fur"] {
        let frag = dir.join(format!("{name}.frag"));
        std::fs::write(&frag, fragment_shader(&preset(name), Target::Gl330)).unwrap();
        let out = Command::new(glslang()).arg("-l").arg(dir.join("doc.vert")).arg(&frag).output().unwrap();
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stdout));
    }
    // glslang does not match the stages' interfaces, so compare them here: the vertex shader's
    // outputs are the fragment shader's inputs, on every target.
    let decls = |src: &str, kw: &str| -> BTreeSet<String> {
        src.lines()
            .map(|l| {
                let l = l.trim();
                // Without a layout qualifier: `layout(location = 0) in vec3 v_position;`.
                if l.starts_with("layout(") {
                    l[l.find(") ").map_or(0, |k| k + 2)..].to_string()
                } else {
                    l.to_string()
                }
            })
            .filter(|l| l.starts_with(&format!("{kw} vec3 ")))
            .map(|l| l[kw.len() + 6..].trim_end_matches(';').to_string())
            .collect()
    };
    let outs = decls(vertex, "out");
    assert_eq!(outs, ["v_normal", "v_position", "v_tangent"].map(String::from).into());
    for target in Target::ALL {
        assert_eq!(decls(&fragment_shader(&preset("satin"), target), "in"), outs, "{target}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn lafortune_eval_fast_form_adds_every_lobe_slot() {
    // lafortune_eval's fast form (LOBES_NATIVE_MATH) is written out slot by slot: it must name
    // each of the MAX_LOBES slots once, and the array size must be the Rust limit.
    use lobes::models::lafortune::MAX_LOBES;
    let source = file("lafortune.glsl");
    assert!(source.contains(&format!("const int LAFORTUNE_MAX_LOBES = {MAX_LOBES};")));
    let body = &source[source.find("vec3 lafortune_eval(").unwrap()..];
    let body = &body[..body.find("\n}\n").unwrap()];
    for k in 0..MAX_LOBES {
        let line = format!("if (m.lobe_count > {k}) {{ f += lafortune_lobe_eval(m.lobes[{k}], wi, wo); }}");
        assert_eq!(body.matches(&line).count(), 1, "slot {k}");
    }
    // The slots, and the exact form's loop.
    assert_eq!(body.matches("lafortune_lobe_eval(").count(), MAX_LOBES + 1);
}

#[test]
fn the_environment_file_compiles_with_its_accessors_for_every_target() {
    // The accessors and constants the file's head asks its includer for, over a constant map.
    let accessors = "const uint ENV_W = 4u;\nconst uint ENV_H = 2u;\nconst float ENV_COS = 1.0;\n\
                     const float ENV_SIN = 0.0;\nconst float ENV_SCALE = 1.0;\n\
                     vec4 env_texel(uint x, uint y) { return vec4(1.0, float(x), float(y), 1.0); }\n\
                     vec2 env_row_alias(uint y) { return vec2(1.0, float(y)); }\n\
                     vec2 env_patch_alias(uint x, uint y) { return vec2(1.0, float(x + y)); }\n";
    for target in Target::ALL {
        let shader = format!(
            "{}{}\n{accessors}{}\nlayout(location = 0) out vec4 color;\nvoid main() {{\n    vec3 d;\n    \
             vec4 s = env_sample(vec2(0.3, 0.6), d);\n    vec4 e = env_eval_pdf(d);\n    \
             color = vec4(s.xyz + e.xyz, power_heuristic(s.w, e.w));\n}}\n",
            target.preamble(),
            lobes::glsl::COMMON,
            lobes::glsl::ENVIRONMENT
        );
        compile(&shader, target, "environment");
    }
}

#[test]
fn slot_defines_bound_the_lobes_and_layers_the_materials_use() {
    let steel = preset("matte_finished_steel");
    let Material::Lafortune(l) = &steel else { panic!("matte_finished_steel is not Lafortune") };
    let lobes = l.lobes.len();
    assert_eq!(glsl::slot_defines(&[&steel]), format!("#define LAFORTUNE_LOBES {lobes}\n"));
    assert!(glsl::material_source(&steel).starts_with(&format!("#define LAFORTUNE_LOBES {lobes}\n// ")));
    let one =
        Material::from_value(&json!({"model": "lafortune", "lobes": [{"cxy": -1.0, "cz": 1.0, "n": 5.0}]}), "test")
            .unwrap();
    // The most of all, fur over fur counting both layers and the Lafortune skin under them.
    let deep = Material::from_value(
        &json!({"model": "fakefur", "skin": {"model": "fakefur", "skin": "matte_finished_steel"}}),
        "test",
    )
    .unwrap();
    assert_eq!(
        glsl::slot_defines(&[&one, &deep, &preset("brushed_aluminium")]),
        format!("#define LAFORTUNE_LOBES {}\n#define FAKEFUR_LAYERS 2\n", lobes.max(1))
    );
    assert_eq!(glsl::slot_defines(&[&one]), "#define LAFORTUNE_LOBES 1\n");
    assert_eq!(glsl::slot_defines(&[&preset("brushed_aluminium")]), "");
    // Without the defines the files keep every slot: their defaults are the limits.
    use lobes::models::lafortune::MAX_LOBES;
    assert!(
        file("lafortune.glsl").contains(&format!("#ifndef LAFORTUNE_LOBES\n#define LAFORTUNE_LOBES {MAX_LOBES}\n"))
    );
    assert!(
        file("fakefur.glsl")
            .contains(&format!("#ifndef FAKEFUR_LAYERS\n#define FAKEFUR_LAYERS {}\n", lobes::glsl::FAKEFUR_MAX_LAYERS))
    );
}

#[test]
fn fakefur_eval_adds_every_layer_slot() {
    // fakefur_eval is written out slot by slot, innermost first: each of the FAKEFUR_MAX_LAYERS
    // slots once, and the array size is the Rust limit.
    let source = file("fakefur.glsl");
    assert!(source.contains(&format!("const int FAKEFUR_MAX_LAYERS = {};", lobes::glsl::FAKEFUR_MAX_LAYERS)));
    let body = &source[source.find("vec3 fakefur_eval(").unwrap()..];
    let body = &body[..body.find("\n}\n").unwrap()];
    let mut at = 0;
    for k in (0..lobes::glsl::FAKEFUR_MAX_LAYERS).rev() {
        let line = format!("if (m.layer_count > {k}) {{ f = fakefur_over(hair_layer_eval(m.hair[{k}], wi, wo), f); }}");
        let found = body[at..].find(&line).unwrap_or_else(|| panic!("slot {k} missing or out of order"));
        at += found + line.len();
    }
    assert_eq!(body.matches("hair_layer_eval(").count(), lobes::glsl::FAKEFUR_MAX_LAYERS);
}
