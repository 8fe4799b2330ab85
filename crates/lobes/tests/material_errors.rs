//! Bad material input gives clear errors: each names the field (as a path), the bad value and what
//! is allowed. Also: every preset parses, and `Material::from_source` accepts each kind of source.

use lobes::{MODELS, Material, MaterialError, presets};
use serde_json::{Value, json};
use std::path::PathBuf;

/// The error for a JSON material, which must be rejected.
fn json_err(v: Value) -> MaterialError {
    match Material::from_value(&v, "test.json") {
        Ok(m) => panic!("{v} was accepted as {m:?}"),
        Err(e) => e,
    }
}

fn toml_err(text: &str) -> MaterialError {
    match Material::from_toml_str(text, "test.toml") {
        Ok(m) => panic!("{text:?} was accepted as {m:?}"),
        Err(e) => e,
    }
}

/// Asserts the error is about `field` and its Display text contains every one of `parts`.
#[track_caller]
fn expect(e: &MaterialError, field: &str, parts: &[&str]) {
    let text = e.to_string();
    // `LOBES_SHOW_ERRORS=1 cargo test --test material_errors -- --nocapture` prints every message.
    if std::env::var_os("LOBES_SHOW_ERRORS").is_some() {
        eprintln!("{text}");
    }
    assert_eq!(e.field, field, "wrong field in: {text}");
    if !field.is_empty() {
        assert!(text.contains(&format!("`{field}`")), "field `{field}` not named in: {text}");
    }
    for p in parts {
        assert!(text.contains(p), "{p:?} missing from: {text}");
    }
}

/// A path under the temp dir unique to this process and test.
fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("lobes-material-errors-{}-{name}", std::process::id()))
}

struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str, text: &str) -> TempFile {
        let p = temp_path(name);
        std::fs::write(&p, text).unwrap();
        TempFile(p)
    }
    fn src(&self) -> &str {
        self.0.to_str().unwrap()
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Unknown keys, models, types
// ---------------------------------------------------------------------------------------------

#[test]
fn unknown_key_suggests_the_closest_valid_key() {
    let e = json_err(json!({"model": "ward", "alpha_X": 0.1}));
    expect(&e, "alpha_X", &["unknown key", "did you mean `alpha_x`?", "valid keys:", "alpha_y", "variant"]);
    assert!(e.to_string().starts_with("test.json: "), "{e}");

    let e = json_err(json!({"model": "phong", "specualr": 0.5}));
    expect(&e, "specualr", &["unknown key", "did you mean `specular`?", "diffuse, specular, exponent"]);

    // No suggestion when nothing is close, but the valid keys are still listed.
    let e = json_err(json!({"model": "lambert", "roughness": 0.5}));
    expect(&e, "roughness", &["unknown key", "valid keys: albedo"]);
    assert!(!e.to_string().contains("did you mean"), "{e}");

    // Inside a Lafortune lobe: the path includes the list index.
    let e =
        json_err(json!({"model": "lafortune", "lobes": [{"cxy": -1, "cz": 1, "n": 5}, {"cxy": -1, "cz": 1, "nn": 5}]}));
    expect(&e, "lobes[1].nn", &["unknown key", "did you mean `n`?", "cx, cy, cxy, cz, n"]);
}

#[test]
fn missing_or_unknown_model() {
    let e = json_err(json!({"alpha_x": 0.1}));
    expect(&e, "model", &["missing required key", "models:"]);
    for m in MODELS {
        assert!(e.to_string().contains(m.name), "model {} not listed in: {e}", m.name);
    }

    let e = json_err(json!({"model": "wardd"}));
    expect(&e, "model", &["unknown model \"wardd\"", "models:", "ward", "cook_torrance", "fakefur"]);

    let e = json_err(json!({"model": 3}));
    expect(&e, "model", &["expected a model name", "found 3", "models:", "lambert"]);

    // Not a table at all.
    let e = json_err(json!([1, 2]));
    expect(&e, "", &["expected a material table", "a list of 2 items"]);
    let e = Material::from_json_str("\"ward\"", "inline JSON").unwrap_err();
    expect(&e, "", &["expected a material table", "the string \"ward\""]);
}

#[test]
fn wrong_types() {
    let e = json_err(json!({"model": "phong", "exponent": "ten"}));
    expect(&e, "exponent", &["expected a number", "the string \"ten\"", "allowed 0 to 1e6"]);

    let e = json_err(json!({"model": "phong", "diffuse": [0.1, 0.2]}));
    expect(&e, "diffuse", &["RGB triple [r, g, b] or one number", "a list of 2 items"]);

    let e = json_err(json!({"model": "phong", "diffuse": [0.1, "x", 0.2]}));
    expect(&e, "diffuse[1]", &["expected a number", "the string \"x\"", "allowed 0 to 1 (each of r, g, b)"]);

    let e = json_err(json!({"model": "phong", "diffuse": true}));
    expect(&e, "diffuse", &["expected a number", "true", "allowed 0 to 1"]);

    let e = json_err(json!({"model": "ward", "variant": "duerr"}));
    expect(&e, "variant", &["\"duerr\" is not one of", "ward / duer / balanced"]);

    let e = json_err(json!({"model": "cook_torrance", "distribution": 2}));
    expect(&e, "distribution", &["expected one of beckmann / ggx", "found 2"]);

    let e = json_err(json!({"model": "lafortune", "lobes": {"cxy": 1, "cz": 1, "n": 1}}));
    expect(&e, "lobes", &["expected a list of tables", "a table"]);

    let e = json_err(json!({"model": "lafortune", "lobes": [3]}));
    expect(&e, "lobes[0]", &["expected a table", "found 3"]);
}

/// The wrong-length RGB error names the expected form and the allowed range, like every other
/// type error.
#[test]
fn rgb_wrong_length_error_names_the_allowed_range() {
    let e = json_err(json!({"model": "phong", "diffuse": [0.1, 0.2]}));
    expect(&e, "diffuse", &["a list of 2 items", "0 to 1"]);
}

// ---------------------------------------------------------------------------------------------
// Ranges and non-finite values
// ---------------------------------------------------------------------------------------------

#[test]
fn out_of_range_values_name_the_value_and_the_range() {
    let e = json_err(json!({"model": "ward", "alpha_x": -0.1}));
    expect(&e, "alpha_x", &["-0.1 is out of range", "allowed 1e-4 to 2"]);

    let e = json_err(json!({"model": "cook_torrance", "alpha_y": 0.0}));
    expect(&e, "alpha_y", &["0 is out of range", "allowed 1e-4 to 2"]);

    let e = json_err(json!({"model": "phong", "exponent": -1}));
    expect(&e, "exponent", &["-1 is out of range", "allowed 0 to 1e6"]);

    let e = json_err(json!({"model": "phong", "specular": 2}));
    expect(&e, "specular", &["2 is out of range", "allowed 0 to 1 (each of r, g, b)"]);

    let e = json_err(json!({"model": "phong", "specular": [0.5, 1.5, 0.5]}));
    expect(&e, "specular[1]", &["1.5 is out of range", "allowed 0 to 1"]);

    let e = json_err(json!({"model": "ashikhmin_shirley", "nu": 2e6}));
    expect(&e, "nu", &["2e6 is out of range", "allowed 0 to 1e6"]);

    let e = json_err(json!({"model": "lafortune", "lobes": [{"cxy": -1, "cz": 1, "n": [1, 2, -3]}]}));
    expect(&e, "lobes[0].n[2]", &["-3 is out of range", "allowed 0 to 1e6"]);

    let e = json_err(json!({"model": "fakefur", "hair_elevation": 91}));
    expect(&e, "hair_elevation", &["91 is out of range", "allowed 0 to 90"]);
}

#[test]
fn non_finite_toml_values_are_named_as_such() {
    let e = toml_err("model = \"ward\"\nalpha_x = nan\n");
    expect(&e, "alpha_x", &["NaN is not a finite number", "allowed 1e-4 to 2"]);
    assert!(e.to_string().starts_with("test.toml: "), "{e}");

    let e = toml_err("model = \"phong\"\nexponent = inf\n");
    expect(&e, "exponent", &["inf is not a finite number", "allowed 0 to 1e6"]);

    let e = toml_err("model = \"phong\"\nexponent = -inf\n");
    expect(&e, "exponent", &["-inf is not a finite number"]);

    let e = toml_err("model = \"phong\"\nspecular = [0.5, nan, 0.5]\n");
    expect(&e, "specular[1]", &["NaN is not a finite number", "allowed 0 to 1"]);

    let e = toml_err("model = \"lafortune\"\n[[lobes]]\ncxy = -1.0\ncz = 1.0\nn = +inf\n");
    expect(&e, "lobes[0].n", &["inf is not a finite number"]);

    // JSON has no NaN literal: it is a syntax error there.
    let e = Material::from_json_str(r#"{"model": "ward", "alpha_x": NaN}"#, "inline JSON").unwrap_err();
    expect(&e, "", &["inline JSON", "invalid JSON", "line 1 column"]);
}

// ---------------------------------------------------------------------------------------------
// Model-specific rules
// ---------------------------------------------------------------------------------------------

#[test]
fn conditional_keys_only_apply_with_their_choice() {
    let e = json_err(json!({"model": "cook_torrance", "f0": 0.5}));
    expect(&e, "f0", &["applies only when `fresnel` is schlick", "`fresnel` is none"]);

    let e = json_err(json!({"model": "cook_torrance", "fresnel": "none", "f0": 0.5}));
    expect(&e, "f0", &["applies only when `fresnel` is schlick", "`fresnel` is none"]);

    let e = json_err(json!({"model": "cook_torrance", "fresnel": "schlick", "eta": 1.5}));
    expect(&e, "eta", &["applies only when `fresnel` is conductor", "`fresnel` is schlick"]);

    let e = json_err(json!({"model": "cook_torrance", "fresnel": "conductor", "f0": 0.5, "k": 3}));
    expect(&e, "f0", &["applies only when `fresnel` is schlick", "`fresnel` is conductor"]);

    // With the right choice they are accepted.
    Material::from_value(&json!({"model": "cook_torrance", "fresnel": "schlick", "f0": 0.5}), "t").unwrap();
    Material::from_value(&json!({"model": "cook_torrance", "fresnel": "conductor", "eta": 1.5, "k": 3}), "t").unwrap();
}

#[test]
fn lafortune_lobe_rules() {
    let e = json_err(json!({"model": "lafortune", "lobes": [{"cxy": -1, "cx": -1, "cz": 1, "n": 5}]}));
    expect(&e, "lobes[0].cxy", &["either `cxy` or both `cx` and `cy`", "not both"]);

    let e = json_err(
        json!({"model": "lafortune", "lobes": [{"cxy": -1, "cz": 1, "n": 5}, {"cxy": -1, "cy": -1, "cz": 1, "n": 5}]}),
    );
    expect(&e, "lobes[1].cxy", &["either `cxy` or both `cx` and `cy`"]);

    let e = json_err(json!({"model": "lafortune", "lobes": []}));
    expect(&e, "lobes", &["has 0 entries", "allowed 1 to 8 entries"]);

    let lobe = json!({"cxy": -1, "cz": 1, "n": 5});
    let e = json_err(json!({"model": "lafortune", "lobes": vec![lobe.clone(); 9]}));
    expect(&e, "lobes", &["has 9 entries", "allowed 1 to 8 entries"]);
    Material::from_value(&json!({"model": "lafortune", "lobes": vec![lobe; 8]}), "t").unwrap();

    let e = json_err(json!({"model": "lafortune", "lobes": [{"cxy": -1, "n": 5}]}));
    expect(&e, "lobes[0].cz", &["missing required key", "allowed -100 to 100"]);

    let e = json_err(json!({"model": "lafortune", "lobes": [{"cxy": -1, "cz": 1}]}));
    expect(&e, "lobes[0].n", &["missing required key", "allowed 0 to 1e6"]);

    let e = json_err(json!({"model": "lafortune", "lobes": [{"cx": -1, "cz": 1, "n": 5}]}));
    expect(&e, "lobes[0].cy", &["missing", "give `cxy`, or both `cx` and `cy`"]);

    let e = json_err(json!({"model": "lafortune", "lobes": [{"cz": 1, "n": 5}]}));
    expect(&e, "lobes[0].cx", &["missing", "give `cxy`, or both `cx` and `cy`"]);

    let e = json_err(json!({"model": "lafortune"}));
    expect(&e, "lobes", &["missing required key", "allowed 1 to 8 entries"]);

    let e = json_err(json!({"model": "lafortune", "lobes": [{"cxy": -101, "cz": 1, "n": 5}]}));
    expect(&e, "lobes[0].cxy", &["-101 is out of range", "allowed -100 to 100"]);
}

#[test]
fn fakefur_rules() {
    let e = json_err(json!({"model": "fakefur", "theta_min": 50, "theta_max": 40}));
    expect(&e, "theta_max", &["must exceed theta_min (50)", "found 40"]);
    let e = json_err(json!({"model": "fakefur", "theta_min": 40, "theta_max": 40}));
    expect(&e, "theta_max", &["must exceed theta_min (40)", "found 40"]);
    // Against the default theta_max (85).
    let e = json_err(json!({"model": "fakefur", "theta_min": 86}));
    expect(&e, "theta_max", &["must exceed theta_min (86)", "found 85"]);

    let e = json_err(json!({"model": "fakefur", "radius_base": 0.01, "radius_top": 0.02}));
    expect(&e, "radius_top", &["radius_top (0.02) must not exceed radius_base (0.01)"]);
    Material::from_value(&json!({"model": "fakefur", "radius_base": 0.01, "radius_top": 0.01}), "t").unwrap();

    let e = json_err(json!({"model": "fakefur", "skin": "skni"}));
    expect(&e, "skin", &["unknown preset \"skni\"", "presets:", "skin", "clay", "white_lambert"]);

    let e = json_err(json!({"model": "fakefur", "skin": 3}));
    expect(&e, "skin", &["expected a material table", "found 3"]);

    let e = json_err(json!({"model": "fakefur", "skin": {"model": "ward", "alpha_x": -1}}));
    expect(&e, "skin.alpha_x", &["-1 is out of range", "allowed 1e-4 to 2"]);

    let e = json_err(json!({"model": "fakefur", "skin": {"model": "ward", "alpah_x": 0.1}}));
    expect(&e, "skin.alpah_x", &["unknown key", "did you mean `alpha_x`?"]);

    let e = json_err(json!({"model": "fakefur", "skin": {"alpha_x": 0.1}}));
    expect(&e, "skin.model", &["missing required key", "models:"]);

    let e = json_err(json!({"model": "fakefur", "skin": {"model": "lafortune", "lobes": [{"cxy": -1, "n": 2}]}}));
    expect(&e, "skin.lobes[0].cz", &["missing required key"]);

    let e =
        json_err(json!({"model": "fakefur", "skin": {"model": "fakefur", "skin": {"model": "phong", "exponent": -2}}}));
    expect(&e, "skin.skin.exponent", &["-2 is out of range"]);

    let e = json_err(json!({"model": "fakefur", "skin": {"model": "fakefur", "skin": "nope"}}));
    expect(&e, "skin.skin", &["unknown preset \"nope\""]);

    // A preset name and an inline table are both accepted.
    Material::from_value(&json!({"model": "fakefur", "skin": "clay"}), "t").unwrap();
    Material::from_value(&json!({"model": "fakefur", "skin": {"model": "lambert"}}), "t").unwrap();
}

// ---------------------------------------------------------------------------------------------
// Sources: files, syntax errors, presets
// ---------------------------------------------------------------------------------------------

#[test]
fn missing_file_names_its_path() {
    let e = Material::from_source("nope.toml").unwrap_err();
    expect(&e, "", &["nope.toml", "cannot read the material file"]);

    let p = temp_path("does-not-exist.json");
    let e = Material::from_source(p.to_str().unwrap()).unwrap_err();
    expect(&e, "", &[p.to_str().unwrap(), "cannot read the material file"]);
}

#[test]
fn bad_extension_is_an_error() {
    let f = TempFile::new("material.yaml", "model: ward\n");
    let e = Material::from_source(f.src()).unwrap_err();
    expect(&e, "", &[f.src(), ".toml or .json"]);
    let e = Material::from_file(&f.0).unwrap_err();
    expect(&e, "", &[f.src(), ".toml or .json"]);
}

#[test]
fn syntax_errors_say_where() {
    let e = Material::from_source(r#"{"model": "ward", "alpha_x": }"#).unwrap_err();
    expect(&e, "", &["inline JSON", "invalid JSON", "line 1 column 30"]);

    let f = TempFile::new("broken.json", "{\n  \"model\": \"ward\",\n  \"alpha_x\": 0.1,,\n}\n");
    let e = Material::from_source(f.src()).unwrap_err();
    expect(&e, "", &[f.src(), "invalid JSON", "line 3 column"]);

    let f = TempFile::new("broken.toml", "model = \"ward\"\nalpha_x = = 0.1\n");
    let e = Material::from_source(f.src()).unwrap_err();
    expect(&e, "", &[f.src(), "invalid TOML", "line 2, column 11"]);

    let e = Material::from_toml_str("model = \"ward\"\n[lobes\n", "x.toml").unwrap_err();
    expect(&e, "", &["x.toml", "invalid TOML", "line 2"]);

    // A valid file with a bad value names the file and the field.
    let f = TempFile::new("bad-value.toml", "model = \"ward\"\nalpha_y = 3.5\n");
    let e = Material::from_source(f.src()).unwrap_err();
    expect(&e, "alpha_y", &[f.src(), "3.5 is out of range", "allowed 1e-4 to 2"]);
}

#[test]
fn unknown_source_lists_the_presets() {
    let e = Material::from_source("brushed_aluminum").unwrap_err();
    expect(
        &e,
        "",
        &[
            "\"brushed_aluminum\"",
            "not a preset, a model name, a .toml/.json file, a measured file, inline JSON or inline TOML",
            "brushed_aluminium",
            "models: lambert, phong",
        ],
    );
}

#[test]
fn every_preset_parses_and_round_trips_through_every_source() {
    let all = presets::all();
    assert!(all.len() >= 20, "{} presets", all.len());
    let mut names: Vec<&str> = presets::names();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), all.len(), "preset names are not unique");
    for p in all {
        assert!(!p.source.is_empty(), "{} has no source", p.name);
        let m = Material::from_value(&p.value, &p.name).unwrap_or_else(|e| panic!("preset {}: {e}", p.name));
        assert_eq!(m, p.material());
        assert_eq!(Material::preset(&p.name).as_ref(), Some(&m));
        // By name, with surrounding whitespace.
        assert_eq!(Material::from_source(&format!("  {}\n", p.name)).unwrap(), m, "{}", p.name);
        // Inline JSON.
        let text = serde_json::to_string(&p.value).unwrap();
        assert_eq!(Material::from_source(&text).unwrap(), m, "{}", p.name);
        // A .json file and a .toml file.
        let f = TempFile::new(&format!("{}.json", p.name), &serde_json::to_string_pretty(&p.value).unwrap());
        assert_eq!(Material::from_source(f.src()).unwrap(), m, "{}", p.name);
        let toml_text = toml::to_string(&p.value).unwrap_or_else(|e| panic!("preset {} as TOML: {e}", p.name));
        let f = TempFile::new(&format!("{}.toml", p.name), &toml_text);
        assert_eq!(Material::from_source(f.src()).unwrap_or_else(|e| panic!("{e}\n{toml_text}")), m, "{}", p.name);
        assert_eq!(Material::from_toml_str(&toml_text, "t").unwrap(), m, "{}", p.name);
    }
}

#[test]
fn hand_written_files_of_both_kinds_are_accepted() {
    let toml_text = r#"
# A hand-written material file.
model = "lafortune"
diffuse = [0.1, 0.2, 0.3]

[[lobes]]
cx = -1.0
cy = -0.9
cz = 1.0
n = 20

[[lobes]]
cxy = [0.5, 0.5, 0.4]
cz = 0.3
n = 2.5
"#;
    let f = TempFile::new("hand.toml", toml_text);
    let a = Material::from_source(f.src()).unwrap();
    let json_text = r#"{"model": "lafortune", "diffuse": [0.1, 0.2, 0.3], "lobes": [
        {"cx": -1.0, "cy": -0.9, "cz": 1.0, "n": 20},
        {"cxy": [0.5, 0.5, 0.4], "cz": 0.3, "n": 2.5}]}"#;
    let f = TempFile::new("hand.json", json_text);
    let b = Material::from_source(f.src()).unwrap();
    assert_eq!(a, b);
    assert_eq!(Material::from_source(json_text).unwrap(), a);

    // Integers are numbers; a single number is a grey RGB.
    let c = Material::from_source(r#"{"model": "phong", "diffuse": 0, "specular": 1, "exponent": 7}"#).unwrap();
    let d = Material::from_source(
        r#"{"model": "phong", "diffuse": [0, 0, 0], "specular": [1.0, 1.0, 1.0], "exponent": 7.0}"#,
    )
    .unwrap();
    assert_eq!(c, d);

    // Every model's defaults (Lafortune aside, whose lobes are required) are accepted.
    for m in MODELS.iter().filter(|m| m.name != "lafortune") {
        Material::from_source(&format!("{{\"model\": \"{}\"}}", m.name)).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn a_model_name_alone_is_the_model_at_its_defaults() {
    for info in MODELS {
        let required: Vec<&str> =
            info.params.iter().filter(|p| p.default == lobes::params::Default::Required).map(|p| p.name).collect();
        match Material::from_source(info.name) {
            Ok(m) => {
                assert!(required.is_empty(), "{} parsed without {required:?}", info.name);
                assert_eq!(m, Material::from_value(&json!({ "model": info.name }), "test").unwrap(), "{}", info.name);
            }
            // Lafortune's lobes have no defaults: the error names them.
            Err(e) => {
                expect(&e, required[0], &[&format!("model {:?} at its defaults", info.name), "missing required key"])
            }
        }
    }
    // A preset of the same name would win, and none exists: the two namespaces are disjoint.
    for p in presets::all() {
        assert!(lobes::material::model_info(&p.name).is_none(), "preset {} shadows a model", p.name);
    }
    // Measured data has no defaults: the error names the missing file.
    let e = Material::from_source("measured").unwrap_err();
    expect(&e, "file", &["model \"measured\" at its defaults", "missing required key"]);
}

#[test]
fn completed_tables_spell_out_the_defaults_and_read_back_as_the_same_material() {
    let v = json!({ "model": "ward", "diffuse": 0.25, "alpha_x": 1 });
    let done = lobes::material::complete_value(&v, "test").unwrap();
    assert_eq!(
        done,
        json!({
            "model": "ward",
            "diffuse": [0.25, 0.25, 0.25],
            "specular": [0.3, 0.3, 0.3],
            "alpha_x": 1.0,
            "alpha_y": 0.3,
            "variant": "balanced",
        })
    );
    // Keys of a condition that is off stay out (Cook-Torrance's eta applies to the conductor Fresnel only).
    let ct = lobes::material::complete_value(&json!({ "model": "cook_torrance", "fresnel": "schlick" }), "t").unwrap();
    assert!(ct.get("eta").is_none(), "{ct}");
    // Fake fur's skin, a preset by default, becomes a table of its own.
    let fur = lobes::material::complete_value(&json!({ "model": "fakefur" }), "t").unwrap();
    assert!(fur["skin"]["model"].is_string(), "{fur}");
    for p in presets::all().iter().map(|p| (p.name.clone(), p.value.clone())).chain(
        MODELS.iter().filter(|i| i.name != "lafortune").map(|i| (i.name.to_string(), json!({ "model": i.name }))),
    ) {
        let (name, value) = p;
        let done = lobes::material::complete_value(&value, &name).unwrap();
        let again = lobes::material::complete_value(&done, &name).unwrap();
        assert_eq!(done, again, "{name}: completing twice changed the table");
        assert_eq!(
            Material::from_value(&done, &name).unwrap(),
            Material::from_value(&value, &name).unwrap(),
            "{name}: the completed table is another material"
        );
    }
}

#[test]
fn inline_toml_is_a_source_and_its_errors_say_so() {
    let m = Material::from_source("model = \"ward\"\nalpha_x = 0.2").unwrap();
    assert_eq!(m, Material::from_value(&json!({ "model": "ward", "alpha_x": 0.2 }), "t").unwrap());
    let e = Material::from_source("model = \"ward\"\nalpha_x = 7").unwrap_err();
    expect(&e, "alpha_x", &["inline TOML", "7 is out of range"]);
    let e = Material::from_source("model = ").unwrap_err();
    expect(&e, "", &["inline TOML", "invalid TOML"]);
}

#[test]
fn parameter_tables_as_json_carry_every_row() {
    for info in lobes::all_models() {
        let j = info.to_json();
        assert_eq!(j["name"], info.name);
        assert_eq!(j["params"].as_array().unwrap().len(), info.params.len(), "{}", info.name);
    }
    let ward = lobes::material::model_info("ward").unwrap().to_json();
    let alpha = &ward["params"][2];
    assert_eq!(
        (alpha["name"].as_str(), alpha["min"].as_f64(), alpha["max"].as_f64()),
        (Some("alpha_x"), Some(1e-4), Some(2.0))
    );
    assert_eq!(alpha["default"], 0.1);
    assert_eq!(ward["params"][4]["choices"], json!(["ward", "duer", "balanced"]));
    let laf = lobes::material::model_info("lafortune").unwrap().to_json();
    let lobes_row = laf["params"].as_array().unwrap().iter().find(|p| p["name"] == "lobes").unwrap();
    assert!(lobes_row["required"].as_bool().unwrap() && lobes_row["rows"].as_array().unwrap().len() >= 4);
}
