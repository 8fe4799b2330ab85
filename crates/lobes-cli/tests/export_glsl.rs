//! `lobes export-glsl`, run as a user would: the shader file it writes, its default target, and its
//! errors (bad material, bad target, unwritable output, fur nested too deep).

mod common;
use common::{lobes, ok, scratch};

use lobes::Material;
use lobes::glsl::{Target, fragment_shader};
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn writes_the_libraries_fragment_shader_for_each_target() {
    let dir = scratch("targets");
    let steel = Material::preset("matte_finished_steel").unwrap();
    for t in Target::ALL {
        let out = dir.join(format!("steel-{t}.frag"));
        ok(&lobes(&["export-glsl", "matte_finished_steel", "-o", s(&out), "--target", t.name()]));
        let text = std::fs::read_to_string(&out).unwrap();
        assert_eq!(text, fragment_shader(&steel, t), "{t}");
        assert!(text.starts_with(t.preamble()));
    }
    // The default target is OpenGL 3.3 core, and the notes' numbers are in the comment block.
    let out = dir.join("steel.frag");
    ok(&lobes(&["export-glsl", "matte_finished_steel", "-o", s(&out)]));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("#version 330 core\n"));
    assert!(text.contains("//   lobe2_cz         vec3   0.69541, 0.662178, 0.626672"), "{}", &text[..1500]);
    // No temporary file is left beside the output.
    let names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| n.ends_with(".frag") && !n.starts_with('.')), "{names:?}");
}

#[test]
fn inline_materials_and_replacing_an_old_file() {
    let dir = scratch("inline");
    let out = dir.join("ward.frag");
    std::fs::write(&out, "old contents").unwrap();
    let json = r#"{"model": "ward", "variant": "duer", "alpha_x": 0.05, "alpha_y": 0.4}"#;
    ok(&lobes(&["export-glsl", json, "-o", s(&out), "--target", "gles300"]));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("#version 300 es\nprecision highp float;\n"));
    assert!(text.contains("uniform float alpha_y;") && text.contains("//   alpha_y "));
    assert!(text.contains("int    1  (duer; 0 = ward, 1 = duer, 2 = balanced)"), "{}", &text[..1200]);
    // The struct is built from the uniforms once, in lobes_material(), which the shading calls.
    assert!(
        text.contains("Ward lobes_material() {\n    return Ward(diffuse, specular, alpha_x, alpha_y, variant);\n}")
    );
    assert!(text.contains("Ward M = lobes_material();\n    return ward_eval(M, wi, wo);"));
}

#[test]
fn errors_name_the_problem_and_leave_no_file() {
    let dir = scratch("errors");
    let out = dir.join("x.frag");
    let unwritable = dir.join("missing/x.frag");
    let cases: [(&[&str], &[&str]); 4] = [
        (&["export-glsl", "no_such_preset", "-o", s(&out)], &["error:", "no_such_preset", "presets:"]),
        (
            &["export-glsl", r#"{"model": "ward", "alpha_x": -1}"#, "-o", s(&out)],
            &["error:", "alpha_x", "-1", "1e-4 to 2"],
        ),
        (&["export-glsl", "satin", "-o", s(&out), "--target", "gl460"], &["gl460", "gl330", "gles300", "vulkan"]),
        (&["export-glsl", "satin", "-o", s(&unwritable)], &["error:", "missing/x.frag"]),
    ];
    for (args, wants) in cases {
        let r = lobes(args);
        assert!(!r.status.success(), "{args:?} succeeded");
        let e = stderr(&r);
        for w in wants {
            assert!(e.contains(w), "{args:?}: stderr lacks {w:?}:\n{e}");
        }
        assert!(!out.exists());
    }
    // Fur over fur over ... five deep has no GLSL form.
    let mut m = String::from(r#"{"model": "lambert"}"#);
    for _ in 0..5 {
        m = format!(r#"{{"model": "fakefur", "skin": {m}}}"#);
    }
    let r = lobes(&["export-glsl", &m, "-o", s(&out)]);
    assert_eq!(r.status.code(), Some(1));
    let e = stderr(&r);
    assert!(e.contains("cannot be exported to GLSL") && e.contains("FAKEFUR_MAX_LAYERS"), "{e}");
    assert!(!out.exists());
}
