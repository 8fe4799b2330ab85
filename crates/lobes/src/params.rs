//! Parameter tables: the single source of truth for every model's parameters.
//!
//! Each model declares a [`ModelInfo`] with one [`Param`] row per parameter (name, meaning, kind,
//! range, default). Material files are validated against that table by [`Fields`], `lobes list`
//! prints it, and the docs' parameter tables are generated from it (a test keeps them in sync).

use glam::Vec3;
use serde_json::{Map, Value};
use std::fmt;

/// The kind of value a parameter takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// One number.
    Number,
    /// An RGB triple `[r, g, b]`; a single number `x` means `[x, x, x]`.
    Rgb,
    /// One of a fixed list of words.
    Choice(&'static [&'static str]),
    /// Another material: a preset name or an inline table.
    Material,
    /// A list of tables, each validated against the given rows; the count within `min..=max`.
    List(&'static [Param]),
    /// A path to a data file with one of these extensions; relative to the material or scene
    /// file that names it (to the working directory for inline JSON).
    File(&'static [&'static str]),
}

/// A parameter's default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Default {
    /// The key must be given.
    Required,
    Number(f64),
    Rgb([f64; 3]),
    Choice(&'static str),
    /// A preset's name (for [`Kind::Material`]).
    Preset(&'static str),
    /// No default: an optional key (an optional term, or one of two alternative forms); the reader
    /// returns `None` when it is left out.
    Absent,
}

/// One row of a model's parameter table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    pub name: &'static str,
    pub meaning: &'static str,
    pub kind: Kind,
    /// Inclusive range of a number or of each RGB component; for [`Kind::List`], the count.
    pub min: f64,
    pub max: f64,
    pub default: Default,
    /// The parameter is only meaningful when another parameter has one of these values.
    pub only_when: Option<(&'static str, &'static [&'static str])>,
}

impl Param {
    /// A row with no `only_when` condition.
    pub const fn new(
        name: &'static str,
        meaning: &'static str,
        kind: Kind,
        min: f64,
        max: f64,
        default: Default,
    ) -> Param {
        Param { name, meaning, kind, min, max, default, only_when: None }
    }

    /// The same row, valid only when `other` is one of `values`.
    pub const fn when(self, other: &'static str, values: &'static [&'static str]) -> Param {
        Param { only_when: Some((other, values)), ..self }
    }

    /// The allowed values in words, as error messages and tables print them.
    pub fn allowed(&self) -> String {
        match self.kind {
            Kind::Number => format!("{} to {}", fmt_num(self.min), fmt_num(self.max)),
            Kind::Rgb => format!("{} to {} (each of r, g, b)", fmt_num(self.min), fmt_num(self.max)),
            Kind::Choice(words) => words.join(" / "),
            Kind::Material => "a preset name or a material table".to_string(),
            Kind::List(_) => format!("{} to {} entries", self.min, self.max),
            Kind::File(exts) => {
                let exts: Vec<String> = exts.iter().map(|e| format!(".{e}")).collect();
                format!("a path to a {} file", exts.join(" / "))
            }
        }
    }

    /// The default in words.
    pub fn default_text(&self) -> String {
        match self.default {
            Default::Required => "required".into(),
            Default::Number(x) => fmt_num(x),
            Default::Rgb([r, g, b]) if r == g && g == b => fmt_num(r),
            Default::Rgb([r, g, b]) => format!("[{}, {}, {}]", fmt_num(r), fmt_num(g), fmt_num(b)),
            Default::Choice(w) | Default::Preset(w) => w.to_string(),
            Default::Absent => "none".into(),
        }
    }
}

/// Numbers as tables print them: no trailing zeros, exponents for very large or small values.
pub fn fmt_num(x: f64) -> String {
    if x == f64::INFINITY {
        "inf".into()
    } else if x != 0.0 && (x.abs() >= 1e5 || x.abs() < 1e-3) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Whether f(wi, wo) = f(wo, wi) for every parameter set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reciprocity {
    Reciprocal,
    /// Not reciprocal, with the reason.
    NotReciprocal(&'static str),
}

/// A model's identity: its name in material files, its citation and its parameter table.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo {
    /// The `model` key's value.
    pub name: &'static str,
    pub title: &'static str,
    /// Authors, year, title, venue and equation.
    pub citation: &'static str,
    pub params: &'static [Param],
    pub reciprocity: Reciprocity,
}

impl ModelInfo {
    /// The parameter table as Markdown (the docs embed exactly this).
    pub fn markdown_table(&self) -> String {
        let mut s = String::from("| name | meaning | kind | allowed | default |\n| --- | --- | --- | --- | --- |\n");
        table_rows(self.params, "", &mut s);
        s
    }

    /// The model's identity and parameter table as JSON (what Python's `lobes.models()` and the
    /// explorer's API return): name, title, citation, reciprocity and [`Param::to_json`] rows.
    pub fn to_json(&self) -> Value {
        let not_reciprocal = match self.reciprocity {
            Reciprocity::Reciprocal => Value::Null,
            Reciprocity::NotReciprocal(why) => Value::from(why),
        };
        serde_json::json!({
            "name": self.name,
            "title": self.title,
            "citation": self.citation,
            "reciprocal": not_reciprocal.is_null(),
            "not_reciprocal_because": not_reciprocal,
            "params": self.params.iter().map(Param::to_json).collect::<Vec<_>>(),
        })
    }
}

impl Param {
    /// One row as JSON: `name`, `meaning`, `kind` (as [`ModelInfo::markdown_table`] words it, in
    /// lower case), `min` / `max` (numbers, RGB components and list counts; null otherwise),
    /// `default` (null when required or absent), `required`, `allowed` in words, `only_when`
    /// (`{"key", "values"}` or null), and per kind `choices`, `extensions` or `rows`.
    pub fn to_json(&self) -> Value {
        let bounded = matches!(self.kind, Kind::Number | Kind::Rgb | Kind::List(_));
        let num = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
        let default = match self.default {
            Default::Required | Default::Absent => Value::Null,
            Default::Number(x) => num(x),
            Default::Rgb(c) => Value::from(c.to_vec()),
            Default::Choice(w) | Default::Preset(w) => Value::from(w),
        };
        let mut row = serde_json::json!({
            "name": self.name,
            "meaning": self.meaning,
            "kind": kind_word(self.kind).to_ascii_lowercase(),
            "min": if bounded { num(self.min) } else { Value::Null },
            "max": if bounded { num(self.max) } else { Value::Null },
            "default": default,
            "required": self.default == Default::Required,
            "allowed": self.allowed(),
            "only_when": self.only_when.map(|(key, values)| serde_json::json!({ "key": key, "values": values })),
        });
        match self.kind {
            Kind::Choice(words) => row["choices"] = Value::from(words.to_vec()),
            Kind::File(exts) => row["extensions"] = Value::from(exts.to_vec()),
            Kind::List(rows) => row["rows"] = Value::from(rows.iter().map(Param::to_json).collect::<Vec<_>>()),
            _ => {}
        }
        row
    }
}

fn kind_word(k: Kind) -> &'static str {
    match k {
        Kind::Number => "number",
        Kind::Rgb => "RGB",
        Kind::Choice(_) => "choice",
        Kind::Material => "material",
        Kind::List(_) => "list",
        Kind::File(_) => "file",
    }
}

fn table_rows(params: &[Param], prefix: &str, s: &mut String) {
    for p in params {
        let cond = match p.only_when {
            Some((other, vals)) => format!(" (only when `{other}` = {})", vals.join(" / ")),
            None => String::new(),
        };
        s.push_str(&format!(
            "| `{prefix}{}` | {}{} | {} | {} | {} |\n",
            p.name,
            p.meaning,
            cond,
            kind_word(p.kind),
            p.allowed(),
            p.default_text()
        ));
        if let Kind::List(rows) = p.kind {
            table_rows(rows, &format!("{prefix}{}[].", p.name), s);
        }
    }
}

/// A material description that is wrong, with where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialError {
    /// Where the material came from: a file path, "inline JSON" or a preset.
    pub origin: String,
    /// The field, as a path (`lobes[1].n`); empty for the document as a whole.
    pub field: String,
    pub message: String,
}

impl fmt::Display for MaterialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.origin, self.message)
        } else {
            write!(f, "{}: field `{}`: {}", self.origin, self.field, self.message)
        }
    }
}

impl std::error::Error for MaterialError {}

/// Short description of a JSON value for messages.
pub fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("the string {s:?}"),
        Value::Array(a) => format!("a list of {} items", a.len()),
        Value::Object(_) => "a table".into(),
        Value::Null => "null".into(),
        other => other.to_string(),
    }
}

/// The fields of one table (a material or a list entry), checked against its parameter rows.
pub struct Fields<'a> {
    origin: &'a str,
    prefix: String,
    map: &'a Map<String, Value>,
    params: &'static [Param],
}

impl<'a> Fields<'a> {
    /// Checks that `value` is a table whose keys all belong to `params` (plus the keys in
    /// `extra_keys`, such as `model`), and that conditional keys are given only when they apply.
    pub fn new(
        origin: &'a str,
        prefix: &str,
        value: &'a Value,
        params: &'static [Param],
        extra_keys: &[&str],
    ) -> Result<Fields<'a>, MaterialError> {
        let Value::Object(map) = value else {
            return Err(MaterialError {
                origin: origin.into(),
                field: prefix.trim_end_matches('.').into(),
                message: format!("expected a table, found {}", describe(value)),
            });
        };
        let fields = Fields { origin, prefix: prefix.to_string(), map, params };
        for key in map.keys() {
            if extra_keys.contains(&key.as_str()) {
                continue;
            }
            let Some(p) = params.iter().find(|p| p.name == key) else {
                let valid: Vec<&str> = params.iter().map(|p| p.name).chain(extra_keys.iter().copied()).collect();
                let hint = match closest(key, &valid) {
                    Some(c) => format!(" (did you mean `{c}`?)"),
                    None => String::new(),
                };
                return Err(fields.err(key, format!("unknown key{hint}; valid keys: {}", valid.join(", "))));
            };
            if let Some((other, vals)) = p.only_when {
                let current = fields.choice_of(other)?;
                if !vals.contains(&current) {
                    return Err(fields.err(
                        key,
                        format!("applies only when `{other}` is {}, but `{other}` is {current}", vals.join(" or ")),
                    ));
                }
            }
        }
        Ok(fields)
    }

    /// An error about `field` of this table.
    pub fn err(&self, field: &str, message: String) -> MaterialError {
        MaterialError { origin: self.origin.into(), field: format!("{}{}", self.prefix, field), message }
    }

    /// The parameter rows this table is checked against.
    pub fn params(&self) -> &'static [Param] {
        self.params
    }

    /// Where the material came from.
    pub fn origin(&self) -> &str {
        self.origin
    }

    /// The path prefix of this table's fields.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    fn param(&self, name: &str) -> &'static Param {
        self.params
            .iter()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("model code reads `{name}`, which its parameter table lacks"))
    }

    /// The raw value of a key, if given.
    pub fn raw(&self, name: &str) -> Option<&'a Value> {
        self.param(name);
        self.map.get(name)
    }

    fn missing(&self, p: &Param) -> MaterialError {
        self.err(
            p.name,
            format!("missing required key ({}: {}, allowed {})", kind_word(p.kind), p.meaning, p.allowed()),
        )
    }

    fn checked_number(&self, p: &Param, field: &str, v: &Value) -> Result<f32, MaterialError> {
        let x = match v {
            Value::Number(n) => n.as_f64().unwrap_or(f64::NAN),
            // Non-finite TOML floats arrive as strings (see `toml_to_json`); name them plainly.
            Value::String(s) if s.parse::<f64>().is_ok_and(|x| !x.is_finite()) => {
                return Err(self.err(field, format!("{s} is not a finite number; allowed {}", p.allowed())));
            }
            other => {
                return Err(
                    self.err(field, format!("expected a number, found {}; allowed {}", describe(other), p.allowed()))
                );
            }
        };
        if !(p.min..=p.max).contains(&x) {
            return Err(self.err(field, format!("{} is out of range; allowed {}", fmt_num(x), p.allowed())));
        }
        Ok(x as f32)
    }

    /// A [`Kind::Number`] parameter.
    pub fn number(&self, name: &str) -> Result<f32, MaterialError> {
        let p = self.param(name);
        match (self.map.get(name), p.default) {
            (Some(v), _) => self.checked_number(p, name, v),
            (None, Default::Number(d)) => Ok(d as f32),
            (None, _) => Err(self.missing(p)),
        }
    }

    /// A [`Kind::Rgb`] parameter; `None` when absent and its default is [`Default::Absent`].
    pub fn rgb_opt(&self, name: &str) -> Result<Option<Vec3>, MaterialError> {
        let p = self.param(name);
        let Some(v) = self.map.get(name) else {
            return match p.default {
                Default::Rgb([r, g, b]) => Ok(Some(Vec3::new(r as f32, g as f32, b as f32))),
                Default::Number(x) => Ok(Some(Vec3::splat(x as f32))),
                Default::Absent => Ok(None),
                _ => Err(self.missing(p)),
            };
        };
        match v {
            Value::Array(a) if a.len() == 3 => {
                let mut c = [0.0; 3];
                for (i, x) in a.iter().enumerate() {
                    c[i] = self.checked_number(p, &format!("{name}[{i}]"), x)?;
                }
                Ok(Some(Vec3::from(c)))
            }
            Value::Array(a) => Err(self.err(
                name,
                format!(
                    "expected an RGB triple [r, g, b] or one number, found a list of {} items; allowed {}",
                    a.len(),
                    p.allowed()
                ),
            )),
            _ => Ok(Some(Vec3::splat(self.checked_number(p, name, v)?))),
        }
    }

    /// A [`Kind::Rgb`] parameter that always has a value.
    pub fn rgb(&self, name: &str) -> Result<Vec3, MaterialError> {
        self.rgb_opt(name)?.ok_or_else(|| self.missing(self.param(name)))
    }

    /// A [`Kind::Choice`] parameter.
    pub fn choice(&self, name: &str) -> Result<&'static str, MaterialError> {
        self.choice_of(name)
    }

    fn choice_of(&self, name: &str) -> Result<&'static str, MaterialError> {
        let p = self.param(name);
        let Kind::Choice(words) = p.kind else { panic!("`{name}` is not a choice parameter") };
        match (self.map.get(name), p.default) {
            (Some(Value::String(s)), _) => words
                .iter()
                .find(|w| **w == s.as_str())
                .copied()
                .ok_or_else(|| self.err(name, format!("{s:?} is not one of {}", p.allowed()))),
            (Some(other), _) => {
                Err(self.err(name, format!("expected one of {}, found {}", p.allowed(), describe(other))))
            }
            (None, Default::Choice(d)) => Ok(d),
            (None, _) => Err(self.missing(p)),
        }
    }

    /// A [`Kind::List`] parameter: the entries, each as a [`Fields`] over the list's rows.
    pub fn list(&self, name: &str) -> Result<Vec<Fields<'a>>, MaterialError> {
        let p = self.param(name);
        let Kind::List(rows) = p.kind else { panic!("`{name}` is not a list parameter") };
        let items = match self.map.get(name) {
            Some(Value::Array(a)) => a,
            Some(other) => return Err(self.err(name, format!("expected a list of tables, found {}", describe(other)))),
            None => return Err(self.missing(p)),
        };
        if !(p.min..=p.max).contains(&(items.len() as f64)) {
            return Err(self.err(name, format!("has {} entries; allowed {}", items.len(), p.allowed())));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, item)| Fields::new(self.origin, &format!("{}{name}[{i}].", self.prefix), item, rows, &[]))
            .collect()
    }

    /// A [`Kind::File`] parameter: the path, resolved against the directory of the file the
    /// material came from when the origin is a file, with an allowed extension.
    pub fn path(&self, name: &str) -> Result<std::path::PathBuf, MaterialError> {
        let p = self.param(name);
        let Kind::File(exts) = p.kind else { panic!("`{name}` is not a file parameter") };
        let given = match self.map.get(name) {
            Some(Value::String(s)) if !s.trim().is_empty() => s,
            Some(other) => {
                return Err(
                    self.err(name, format!("expected a file path, found {}; allowed {}", describe(other), p.allowed()))
                );
            }
            None => return Err(self.missing(p)),
        };
        let path = std::path::Path::new(given);
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !exts.contains(&ext) {
            return Err(self.err(name, format!("{given:?} has no known extension; allowed {}", p.allowed())));
        }
        let origin = std::path::Path::new(self.origin);
        Ok(match origin.parent() {
            Some(dir) if path.is_relative() && origin.is_file() => dir.join(path),
            _ => path.to_path_buf(),
        })
    }

    /// Whether a key was given.
    pub fn has(&self, name: &str) -> bool {
        self.param(name);
        self.map.contains_key(name)
    }
}

/// The closest of `candidates` to `word` by edit distance, if it is close enough to be a typo.
pub fn closest<'c>(word: &str, candidates: &[&'c str]) -> Option<&'c str> {
    candidates
        .iter()
        .map(|c| (strsim::levenshtein(word, c), *c))
        .filter(|(d, c)| *d <= 2.max(c.len() / 3))
        .min()
        .map(|(_, c)| c)
}

/// TOML to JSON values. JSON has no NaN or infinity, so non-finite TOML floats become the strings
/// "NaN", "inf" and "-inf", which the number reader reports as not finite.
pub fn toml_to_json(v: toml::Value) -> Value {
    match v {
        toml::Value::String(s) => Value::String(s),
        toml::Value::Integer(i) => Value::from(i),
        toml::Value::Float(x) => {
            serde_json::Number::from_f64(x).map_or_else(|| Value::String(format!("{x}")), Value::Number)
        }
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => Value::String(d.to_string()),
        toml::Value::Array(a) => Value::Array(a.into_iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => Value::Object(t.into_iter().map(|(k, v)| (k, toml_to_json(v))).collect()),
    }
}
