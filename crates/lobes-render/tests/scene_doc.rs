//! docs/scene-format.md against the scene reader: every key and choice the reader accepts is
//! named in the page, every key the page's tables list is one the reader asks for, the page's
//! example loads, and the defaults it states are the reader's.

use lobes_render::film::Filter;
use lobes_render::geometry::Shape;
use lobes_render::scene::Integrator;
use lobes_render::scene_file;
use std::collections::BTreeSet;
use std::path::Path;

const READER: &str = include_str!("../src/scene_file/mod.rs");
const DOC: &str = include_str!("../../../docs/scene-format.md");

/// Getters of `reader::Table` (and the reader's own helpers) whose first argument is a key.
const KEY_FIRST: &[&str] = &[
    "get",
    "has",
    "number_in",
    "positive",
    "integer_in",
    "boolean",
    "string",
    "choice",
    "vec3",
    "color",
    "table",
    "tables",
    "err",
    "len",
    "value",
];
/// Helpers whose second argument is a key (`self.texture(&t, "file", ..)`, `self.material(t, "material")`).
const KEY_SECOND: &[&str] = &["texture", "material"];

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The string literal at the start of `s` (after spaces), if it is a lowercase identifier.
fn leading_literal(s: &str) -> Option<&str> {
    let rest = s.trim_start().strip_prefix('"')?;
    let lit = &rest[..rest.find('"')?];
    let ok = !lit.is_empty()
        && lit.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        && lit.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    ok.then_some(lit)
}

/// Every `"literal"` inside the first `[...]` at the start of `s`.
fn bracket_literals(s: &str) -> Vec<&str> {
    let Some(open) = s.find('[') else { return Vec::new() };
    let close = open + s[open..].find(']').expect("a closed array");
    s[open + 1..close].split(',').filter_map(leading_literal).collect()
}

/// Each call `name(...)` of `names` in `src` (not a suffix of a longer identifier), as the
/// text after its opening parenthesis.
fn calls<'a>(src: &'a str, names: &[&str]) -> Vec<&'a str> {
    let mut out = Vec::new();
    for name in names {
        let pattern = format!("{name}(");
        for (i, _) in src.match_indices(pattern.as_str()) {
            if !src[..i].chars().next_back().is_some_and(is_ident_char) {
                out.push(&src[i + pattern.len()..]);
            }
        }
    }
    out
}

/// The keys the reader asks for, and the values its `choice` calls accept.
fn reader_keys_and_choices() -> (BTreeSet<&'static str>, BTreeSet<&'static str>) {
    let mut keys = BTreeSet::new();
    let mut choices = BTreeSet::new();
    for args in calls(READER, KEY_FIRST) {
        keys.extend(leading_literal(args));
    }
    for args in calls(READER, KEY_SECOND) {
        if let Some((_, second)) = args.split_once(',') {
            keys.extend(leading_literal(second));
        }
    }
    for args in calls(READER, &["choice"]) {
        let (_, list) = args.split_once(',').expect("choice has two arguments");
        let list = list.trim_start();
        if list.starts_with("&[") {
            choices.extend(bracket_literals(list));
        } else {
            // A named constant: `const NAME: &[&str] = &[...]`.
            let name: String = list.chars().take_while(|c| is_ident_char(*c)).collect();
            let def = format!("const {name}: &[&str] = ");
            let at = READER.find(&def).unwrap_or_else(|| panic!("no definition of {name}"));
            choices.extend(bracket_literals(&READER[at + def.len()..]));
        }
    }
    (keys, choices)
}

/// Every name written as `name` (or a table as `[name]`, `[[name]]`) in the page's prose and
/// tables (inline code spans of one identifier; fenced code blocks are left out, their backticks would break the pairing).
fn doc_code_spans() -> BTreeSet<String> {
    let mut in_fence = false;
    let mut spans = BTreeSet::new();
    for line in DOC.lines() {
        if line.starts_with("```") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        // A table is named as `[film]` or `[[lights]]`.
        let names = line.split('`').skip(1).step_by(2).map(|s| s.trim_start_matches('[').trim_end_matches(']'));
        spans.extend(names.filter(|s| leading_literal(&format!("\"{s}\"")).is_some()).map(str::to_string));
    }
    spans
}

#[test]
fn the_scan_finds_the_reader_keys() {
    // A broken scan that found nothing would pass the check below vacuously.
    let (keys, choices) = reader_keys_and_choices();
    for k in [
        "film",
        "render",
        "camera",
        "environment",
        "lights",
        "shapes",
        "materials",
        "width",
        "stddev",
        "max_depth",
        "look_at",
        "rotation",
        "two_sided",
        "edge_v",
        "radius",
        "major",
        "minor",
        "size",
        "file",
        "scale",
        "rotate",
        "translate",
        "axis",
        "angle",
        "tangent",
        "tangent_rotation",
        "centre",
        "direction",
        "channel",
        "density",
        "radius_top",
        "name",
        "material",
        "fur",
        "type",
    ] {
        assert!(keys.contains(k), "the scan missed {k:?}; found {keys:?}");
    }
    for c in ["box", "gaussian", "direct", "path", "point", "quad", "torus", "mesh", "concentric", "map"] {
        assert!(choices.contains(c), "the scan missed the choice {c:?}; found {choices:?}");
    }
}

#[test]
fn every_key_and_choice_the_reader_accepts_is_documented() {
    let (keys, choices) = reader_keys_and_choices();
    let spans = doc_code_spans();
    let missing: Vec<_> = keys.iter().chain(&choices).filter(|k| !spans.contains(**k)).collect();
    assert!(missing.is_empty(), "docs/scene-format.md does not name (as `key`): {missing:?}");
}

#[test]
fn every_key_the_doc_tables_list_is_read() {
    let (keys, _) = reader_keys_and_choices();
    let mut in_key_table = false;
    let mut listed = Vec::new();
    for line in DOC.lines() {
        if !line.starts_with('|') {
            in_key_table = false;
            continue;
        }
        let first = line.split('|').nth(1).unwrap_or("").trim();
        if first == "key" || first == "table" {
            in_key_table = true;
            continue;
        }
        if in_key_table && !first.starts_with("---") {
            listed.extend(
                first.split('`').skip(1).step_by(2).map(|k| k.trim_start_matches("[[").trim_start_matches('[')),
            );
        }
    }
    let listed: Vec<&str> = listed.into_iter().map(|k| k.trim_end_matches(']')).collect();
    assert!(listed.len() > 40, "found only {} keys in the page's tables", listed.len());
    let unknown: Vec<_> = listed.iter().filter(|k| !keys.contains(*k)).collect();
    assert!(unknown.is_empty(), "docs/scene-format.md lists keys the reader never reads: {unknown:?}");
}

#[test]
fn the_docs_example_loads() {
    let start = DOC.find("```toml\n").expect("the page has a TOML example") + "```toml\n".len();
    let text = &DOC[start..start + DOC[start..].find("```").expect("closed")];
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let scene = scene_file::from_str(text, "example.toml", &scenes).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((scene.film.width, scene.film.height), (640, 360));
    assert_eq!(scene.integrator, Integrator::Path { max_depth: 4 });
    assert_eq!(scene.objects.len(), 2);
}

#[test]
fn documented_defaults_are_the_readers() {
    let camera = "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n";
    let s = scene_file::from_str(camera, "d.toml", Path::new(".")).unwrap();
    assert_eq!((s.film.width, s.film.height, s.film.filter, s.film.exposure), (512, 512, Filter::Box, 0.0));
    assert_eq!((s.integrator, s.spp, s.seed), (Integrator::Direct, 16, 0));
    assert!(s.environment.is_none() && s.lights.is_empty() && s.objects.is_empty());
    let s = scene_file::from_str(
        &format!(
            "{camera}[film]\nfilter = \"gaussian\"\n[render]\nintegrator = \"path\"\n\
             [[lights]]\nposition = [0, 1, 0]\nintensity = 1\n[[shapes]]\nmaterial = \"white_lambert\"\n"
        ),
        "d.toml",
        Path::new("."),
    )
    .unwrap();
    assert_eq!(s.film.filter, Filter::Gaussian { stddev: 0.5 });
    assert_eq!(s.integrator, Integrator::Path { max_depth: 8 });
    assert!(matches!(s.lights[0], lobes_render::light::Light::Point { .. }), "type defaults to point");
    // type defaults to a sphere of radius 1.
    assert_eq!(s.geometry.instances()[0].shape, Shape::Sphere { radius: 1.0 });
}

#[test]
fn unknown_key_messages_list_every_shape_key() {
    let text = "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n\
                [[shapes]]\ntype = \"sphere\"\nmaterial = \"white_lambert\"\nrotat = { axis = [1, 0, 0], angle = 3 }\n";
    let e = scene_file::from_str(text, "k.toml", Path::new(".")).unwrap_err().to_string();
    for k in ["name", "material", "scale", "rotate", "translate", "tangent", "tangent_rotation", "fur", "radius"] {
        assert!(e.contains(&format!(" {k}")), "{e:?} does not list {k}");
    }
    assert!(e.contains("rotat (did you mean rotate?)"), "{e}");
}
