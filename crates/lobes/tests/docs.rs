//! The docs stay in sync with the code.
//!
//! For every model in [`lobes::all_models`], `docs/models/<name>.md` must hold exactly
//! `info.markdown_table()` between the lines `<!-- params:begin -->` and `<!-- params:end -->`,
//! name the first author of the model's citation, and mention every parameter (in backticks,
//! outside the generated table). `docs/README.md` must link every model page.
//!
//! With `LOBES_BLESS=1` the tables are rewritten from the code instead of compared (the other
//! checks still apply):
//!
//!     LOBES_BLESS=1 cargo test -p lobes --test docs

use lobes::params::{Kind, ModelInfo, Param};
use std::fs;
use std::path::{Path, PathBuf};

const BEGIN: &str = "<!-- params:begin -->";
const END: &str = "<!-- params:end -->";
const REGEN: &str = "run `LOBES_BLESS=1 cargo test -p lobes --test docs` to regenerate";

/// `CARGO_MANIFEST_DIR/../../docs`, written without the `..` so messages show a plain path.
fn docs() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().and_then(Path::parent).unwrap_or(manifest).join("docs")
}

fn page_path(info: &ModelInfo) -> PathBuf {
    docs().join("models").join(format!("{}.md", info.name))
}

fn blessing() -> bool {
    std::env::var_os("LOBES_BLESS").is_some_and(|v| v == "1")
}

/// The page split at the marker lines: (text up to and including the begin line, the block, text
/// from the end line on). Errors say what is wrong with the markers.
fn split(text: &str) -> Result<(&str, &str, &str), String> {
    let line_at = |marker: &str| -> Result<usize, String> {
        let mut found = None;
        let mut offset = 0;
        for line in text.split_inclusive('\n') {
            if line.trim_end() == marker {
                if found.is_some() {
                    return Err(format!("the line {marker} appears more than once"));
                }
                found = Some(offset);
            }
            offset += line.len();
        }
        found.ok_or_else(|| format!("no line {marker}"))
    };
    let (b, e) = (line_at(BEGIN)?, line_at(END)?);
    if e < b {
        return Err(format!("{END} comes before {BEGIN}"));
    }
    let after_begin = b + text[b..].find('\n').map_or(text.len() - b, |i| i + 1);
    Ok((&text[..after_begin], &text[after_begin..e], &text[e..]))
}

/// Every parameter name, nested list rows included.
fn param_names(params: &'static [Param], out: &mut Vec<&'static str>) {
    for p in params {
        out.push(p.name);
        if let Kind::List(rows) = p.kind {
            param_names(rows, out);
        }
    }
}

/// The surname of the citation's first author: the last word before the first comma.
fn first_author_surname(citation: &str) -> &str {
    let author = citation.split(',').next().unwrap_or(citation);
    author.split_whitespace().last().unwrap_or(author)
}

#[test]
fn model_pages_hold_the_generated_parameter_tables() {
    let bless = blessing();
    let mut problems = Vec::new();
    for info in lobes::all_models() {
        let path = page_path(info);
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                problems.push(format!("{}: cannot read the page ({e})", path.display()));
                continue;
            }
        };
        let (head, block, tail) = match split(&text) {
            Ok(parts) => parts,
            Err(e) => {
                problems
                    .push(format!("{}: {e}; the page needs the two marker lines {BEGIN} and {END}", path.display()));
                continue;
            }
        };
        let want = info.markdown_table();
        if block == want {
            continue;
        }
        if bless {
            // Atomically, so the other tests (running in parallel) never read a half-written page.
            let updated = format!("{head}{want}{tail}");
            if let Err(e) = lobes::io::write_bytes_atomic(&path, updated.as_bytes()) {
                problems.push(format!("{}: cannot rewrite the page ({e})", path.display()));
            }
        } else {
            problems.push(format!(
                "{}: the parameter table differs from `{}::INFO.markdown_table()`.\n--- in the page:\n{block}--- from the code:\n{want}",
                path.display(),
                info.name
            ));
        }
    }
    assert!(problems.is_empty(), "{}\n\n{REGEN}", problems.join("\n\n"));
}

#[test]
fn model_pages_name_the_first_author_and_every_parameter() {
    let mut problems = Vec::new();
    for info in lobes::all_models() {
        let path = page_path(info);
        let Ok(text) = fs::read_to_string(&path) else {
            problems.push(format!("{}: cannot read the page", path.display()));
            continue;
        };
        let surname = first_author_surname(info.citation);
        if !text.contains(surname) {
            problems.push(format!(
                "{}: does not name the first author {surname:?} of the citation {:?}",
                path.display(),
                info.citation
            ));
        }
        // Outside the generated table, so that the prose explains every parameter.
        let prose = match split(&text) {
            Ok((head, _, tail)) => format!("{head}{tail}"),
            Err(_) => text.clone(),
        };
        let mut names = Vec::new();
        param_names(info.params, &mut names);
        for name in names {
            if !prose.contains(&format!("`{name}`")) {
                problems.push(format!(
                    "{}: the text outside the table never mentions the parameter `{name}`",
                    path.display()
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}\n\n(the tables themselves: {REGEN})", problems.join("\n"));
}

#[test]
fn docs_index_links_every_model_page() {
    let path = docs().join("README.md");
    let text =
        fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: cannot read the docs index ({e})", path.display()));
    let missing: Vec<&str> =
        lobes::all_models().map(|m| m.name).filter(|name| !text.contains(&format!("](models/{name}.md)"))).collect();
    assert!(
        missing.is_empty(),
        "{}: no link to the model pages of {missing:?} (write them as `[...](models/<name>.md)`)",
        path.display()
    );
}

#[test]
fn marker_splitting() {
    let page = format!("# T\n{BEGIN}\n| a |\n{END}\nrest\n");
    let (head, block, tail) = split(&page).unwrap();
    assert_eq!(head, format!("# T\n{BEGIN}\n"));
    assert_eq!(block, "| a |\n");
    assert_eq!(tail, format!("{END}\nrest\n"));
    assert_eq!(split(&format!("{BEGIN}\n{END}\n")).unwrap().1, "");
    assert!(split("no markers").is_err());
    assert!(split(&format!("{END}\n{BEGIN}\n")).is_err());
    assert!(split(&format!("{BEGIN}\n{BEGIN}\n{END}\n")).is_err());
    assert_eq!(first_author_surname("E. P. F. Lafortune, S.-C. Foo, 1997, x"), "Lafortune");
    assert_eq!(first_author_surname("J. H. Lambert, 1760, Photometria"), "Lambert");
}
