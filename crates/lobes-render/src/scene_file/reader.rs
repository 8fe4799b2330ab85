//! A validating reader over a parsed TOML document: typed getters that check ranges, remember
//! which keys were read so that the rest can be reported as unknown, and errors that name the
//! file, the line and column, the field's path and what is allowed.

use glam::Vec3;
use std::cell::{OnceCell, RefCell};
use std::fmt;
use toml::Value;
use toml::de::{DeTable, DeValue};

/// A scene file error: where (file, line and column when known, field path) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub file: String,
    /// 1-based line and column.
    pub position: Option<(usize, usize)>,
    /// The field's path, e.g. `shapes[2].radius`; empty for the document as a whole.
    pub field: String,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((line, col)) = self.position {
            write!(f, ":{line}:{col}")?;
        }
        if !self.field.is_empty() {
            write!(f, ": {}", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// One step of a field path.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Key(String),
    Index(usize),
}

/// A field path, printed as `a.b[2].c`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Path(pub Vec<Step>);

impl Path {
    pub fn key(&self, k: &str) -> Path {
        let mut p = self.clone();
        p.0.push(Step::Key(k.to_string()));
        p
    }

    pub fn index(&self, i: usize) -> Path {
        let mut p = self.clone();
        p.0.push(Step::Index(i));
        p
    }
}

impl fmt::Display for Path {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Step::Key(k) if i == 0 => write!(f, "{k}")?,
                Step::Key(k) => write!(f, ".{k}")?,
                Step::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// The document: its text (for positions), its name and its values.
pub struct Doc<'t> {
    pub file: String,
    text: &'t str,
    /// The spanned parse, made when the first error needs a position: a second parse of the
    /// whole text, which for a scene of a million shapes would double the reading time and add
    /// gigabytes to the peak memory of every scene that has no error.
    spans: OnceCell<Option<toml::Spanned<DeTable<'t>>>>,
}

impl<'t> Doc<'t> {
    /// Parses `text`; syntax and type errors carry the line and column.
    pub fn parse(file: &str, text: &'t str) -> Result<(Doc<'t>, toml::Table), SceneError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let doc = Doc { file: file.to_string(), text, spans: OnceCell::new() };
            SceneError {
                file: file.to_string(),
                position: e.span().map(|s| doc.line_col(s.start)),
                field: String::new(),
                message: e.message().trim_end().to_string(),
            }
        })?;
        Ok((Doc { file: file.to_string(), text, spans: OnceCell::new() }, table))
    }

    fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    }

    /// The line and column of the value at `path` (or of the nearest enclosing value found).
    pub fn position(&self, path: &Path) -> Option<(usize, usize)> {
        let root = self.spans.get_or_init(|| DeTable::parse(self.text).ok()).as_ref()?;
        let mut span = root.span();
        let mut here: Option<&DeValue> = None;
        let mut table: Option<&DeTable> = Some(root.get_ref());
        for step in &path.0 {
            let next = match (step, table, here) {
                (Step::Key(k), Some(t), _) => t.get(k.as_str()),
                (Step::Index(i), _, Some(DeValue::Array(a))) => a.get(*i),
                _ => None,
            };
            let Some(v) = next else { break };
            span = v.span();
            here = Some(v.get_ref());
            table = match v.get_ref() {
                DeValue::Table(t) => Some(t),
                _ => None,
            };
        }
        Some(self.line_col(span.start))
    }

    pub fn error(&self, path: &Path, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.file.clone(),
            position: self.position(path),
            field: path.to_string(),
            message: message.into(),
        }
    }
}

/// A table being read: remembers the keys asked for.
pub struct Table<'d, 't> {
    pub doc: &'d Doc<'t>,
    pub path: Path,
    pub table: &'d toml::Table,
    used: RefCell<Vec<&'static str>>,
}

/// A short description of a TOML value's type for messages.
pub fn describe(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

impl<'d, 't> Table<'d, 't> {
    pub fn new(doc: &'d Doc<'t>, path: Path, table: &'d toml::Table) -> Table<'d, 't> {
        Table { doc, path, table, used: RefCell::new(Vec::new()) }
    }

    pub fn err(&self, key: &str, message: impl Into<String>) -> SceneError {
        self.doc.error(&self.path.key(key), message)
    }

    /// The raw value of `key`, marking it as read.
    pub fn get(&self, key: &'static str) -> Option<&'d Value> {
        self.used.borrow_mut().push(key);
        self.table.get(key)
    }

    pub fn has(&self, key: &'static str) -> bool {
        self.used.borrow_mut().push(key);
        self.table.contains_key(key)
    }

    /// A finite number in [min, max].
    pub fn number_in(&self, key: &'static str, default: Option<f64>, min: f64, max: f64) -> Result<f64, SceneError> {
        let v = match (self.get(key), default) {
            (Some(v), _) => self.to_number(key, v)?,
            (None, Some(d)) => return Ok(d),
            (None, None) => return Err(self.err(key, format!("missing; expected a number in [{min}, {max}]"))),
        };
        if !(v >= min && v <= max) {
            return Err(self.err(key, format!("must be in [{min}, {max}], found {v}")));
        }
        Ok(v)
    }

    /// A finite number > 0 and at most `max`.
    pub fn positive(&self, key: &'static str, default: Option<f64>, max: f64) -> Result<f64, SceneError> {
        let v = self.number_in(key, default, 0.0, max)?;
        if v <= 0.0 {
            return Err(self.err(key, format!("must be > 0 (and at most {max}), found {v}")));
        }
        Ok(v)
    }

    fn to_number(&self, key: &str, v: &Value) -> Result<f64, SceneError> {
        let x = match v {
            Value::Integer(i) => *i as f64,
            Value::Float(f) => *f,
            other => return Err(self.err(key, format!("expected a number, found {}", describe(other)))),
        };
        if !x.is_finite() {
            return Err(self.err(key, format!("must be finite, found {x}")));
        }
        Ok(x)
    }

    /// An integer in [min, max].
    pub fn integer_in(&self, key: &'static str, default: u64, min: u64, max: u64) -> Result<u64, SceneError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Integer(i)) if *i >= min as i64 && (*i as u64) <= max => Ok(*i as u64),
            Some(Value::Integer(i)) => Err(self.err(key, format!("must be an integer in [{min}, {max}], found {i}"))),
            Some(other) => {
                Err(self.err(key, format!("expected an integer in [{min}, {max}], found {}", describe(other))))
            }
        }
    }

    pub fn boolean(&self, key: &'static str, default: bool) -> Result<bool, SceneError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(self.err(key, format!("expected true or false, found {}", describe(other)))),
        }
    }

    pub fn string(&self, key: &'static str) -> Result<Option<&'d str>, SceneError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.as_str())),
            Some(other) => Err(self.err(key, format!("expected a string, found {}", describe(other)))),
        }
    }

    /// One of `choices` (the first is the default when the key is absent).
    pub fn choice(&self, key: &'static str, choices: &[&'static str]) -> Result<&'static str, SceneError> {
        let Some(s) = self.string(key)? else { return Ok(choices[0]) };
        choices.iter().find(|c| **c == s).copied().ok_or_else(|| {
            let hint =
                lobes::params::closest(s, choices).map(|c| format!(" (did you mean {c:?}?)")).unwrap_or_default();
            self.err(key, format!("unknown value {s:?}{hint}; expected one of {}", choices.join(", ")))
        })
    }

    /// Three finite numbers, each within [-max, max].
    pub fn vec3(&self, key: &'static str, default: Option<Vec3>, max: f64) -> Result<Vec3, SceneError> {
        let v = match (self.get(key), default) {
            (Some(v), _) => v,
            (None, Some(d)) => return Ok(d),
            (None, None) => return Err(self.err(key, "missing; expected an array of 3 numbers")),
        };
        let Value::Array(a) = v else {
            return Err(self.err(key, format!("expected an array of 3 numbers, found {}", describe(v))));
        };
        if a.len() != 3 {
            return Err(self.err(key, format!("expected an array of 3 numbers, found {} elements", a.len())));
        }
        let mut out = [0.0f32; 3];
        for (i, e) in a.iter().enumerate() {
            let x = self.to_number(key, e)?;
            if x.abs() > max {
                return Err(self.err(key, format!("element {i} must be in [-{max}, {max}], found {x}")));
            }
            out[i] = x as f32;
        }
        Ok(Vec3::from_array(out))
    }

    /// A colour: one number (grey) or three, each in [0, max].
    pub fn color(&self, key: &'static str, default: Option<Vec3>, max: f64) -> Result<Vec3, SceneError> {
        match self.table.get(key) {
            Some(Value::Integer(_) | Value::Float(_)) => Ok(Vec3::splat(self.number_in(key, None, 0.0, max)? as f32)),
            _ => {
                let c = self.vec3(key, default, max)?;
                if c.min_element() < 0.0 {
                    return Err(self.err(key, format!("colour components must be in [0, {max}], found {c}")));
                }
                Ok(c)
            }
        }
    }

    /// A sub-table.
    pub fn table(&self, key: &'static str) -> Result<Option<Table<'d, 't>>, SceneError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Table(t)) => Ok(Some(Table::new(self.doc, self.path.key(key), t))),
            Some(other) => Err(self.err(key, format!("expected a table, found {}", describe(other)))),
        }
    }

    /// An array of tables (`[[key]]`), possibly absent (empty).
    pub fn tables(&self, key: &'static str) -> Result<Vec<Table<'d, 't>>, SceneError> {
        match self.get(key) {
            None => Ok(Vec::new()),
            Some(Value::Array(a)) => a
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::Table(t) => Ok(Table::new(self.doc, self.path.key(key).index(i), t)),
                    other => Err(self
                        .doc
                        .error(&self.path.key(key).index(i), format!("expected a table, found {}", describe(other)))),
                })
                .collect(),
            Some(other) => Err(self.err(key, format!("expected an array of tables, found {}", describe(other)))),
        }
    }

    /// Fails if the table holds keys that were never read, listing all of them with the closest
    /// known key for each.
    pub fn finish(&self) -> Result<(), SceneError> {
        let used = self.used.borrow();
        let unknown: Vec<&String> = self.table.keys().filter(|k| !used.contains(&k.as_str())).collect();
        let Some(first) = unknown.first() else { return Ok(()) };
        let listed: Vec<String> = unknown
            .iter()
            .map(|k| match lobes::params::closest(k, &used) {
                Some(c) => format!("{k} (did you mean {c}?)"),
                None => k.to_string(),
            })
            .collect();
        let mut known: Vec<&str> = used.clone();
        known.sort_unstable();
        known.dedup();
        let mut e = self.doc.error(
            &self.path.key(first),
            format!(
                "unknown key{} {}; known keys here: {}",
                if unknown.len() > 1 { "s" } else { "" },
                listed.join(", "),
                known.join(", ")
            ),
        );
        if unknown.len() > 1 {
            e.field = self.path.to_string();
        }
        Err(e)
    }
}
