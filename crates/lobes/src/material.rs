//! Materials: a model with its parameters, read from a preset name, a `.toml` or `.json` file, or
//! inline JSON, and validated against the model's parameter table.

use crate::bsdf::Bsdf;
use crate::models::{
    ashikhmin_shirley::{self, AshikhminShirley},
    banks::{self, Banks},
    blinn_phong::{self, BlinnPhong},
    cook_torrance::{self, CookTorrance},
    fakefur::{self, Fakefur},
    kajiya_kay::{self, KajiyaKay},
    lafortune::{self, Lafortune},
    lambert::{self, Lambert},
    measured::{self, Measured},
    phong::{self, Phong},
    ward::{self, Ward},
};
use crate::params::{Fields, MaterialError, ModelInfo, describe, toml_to_json};
use crate::presets;
use glam::Vec3;
use serde_json::Value;
use std::path::Path;

/// Every analytic model (a formula with parameters), in the order `lobes list` prints them.
pub const MODELS: &[&ModelInfo] = &[
    &lambert::INFO,
    &phong::INFO,
    &blinn_phong::INFO,
    &lafortune::INFO,
    &banks::INFO,
    &ward::INFO,
    &cook_torrance::INFO,
    &ashikhmin_shirley::INFO,
    &kajiya_kay::INFO,
    &fakefur::INFO,
];

/// The models whose values come from a data file rather than a formula; `lobes list` prints them
/// after [`MODELS`].
pub const DATA_MODELS: &[&ModelInfo] = &[&measured::INFO];

/// Every model: [`MODELS`], then [`DATA_MODELS`].
pub fn all_models() -> impl Iterator<Item = &'static ModelInfo> {
    MODELS.iter().chain(DATA_MODELS).copied()
}

/// The model's info by name.
pub fn model_info(name: &str) -> Option<&'static ModelInfo> {
    all_models().find(|m| m.name == name)
}

/// The material table a user typed (see [`Material::from_source`]), not yet validated, with the
/// origin that names it in errors.
pub fn source_value(source: &str) -> Result<(Value, String), MaterialError> {
    let s = source.trim();
    if s.starts_with('{') {
        return Ok((json_value(s, "inline JSON")?, "inline JSON".into()));
    }
    let path = Path::new(s);
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if crate::measured::EXTENSIONS.contains(&ext) {
        // A measured or samples file names itself: the material is `measured` over it (a relative
        // path is relative to the working directory).
        return Ok((serde_json::json!({ "model": "measured", "file": s }), format!("measured file {s:?}")));
    }
    if s.ends_with(".toml") || s.ends_with(".json") || path.exists() {
        return file_value(path);
    }
    if s.contains('=') {
        // No preset, model or file name has `key = value` in it: this is a TOML table.
        return Ok((toml_value(s, "inline TOML")?, "inline TOML".into()));
    }
    if let Some(p) = presets::find(s) {
        return Ok((p.value.clone(), format!("preset {s:?}")));
    }
    if let Some(info) = model_info(s) {
        return Ok((serde_json::json!({ "model": info.name }), format!("model {s:?} at its defaults")));
    }
    let models: Vec<&str> = all_models().map(|m| m.name).collect();
    Err(MaterialError {
        origin: format!("material {s:?}"),
        field: String::new(),
        message: format!(
            "not a preset, a model name, a .toml/.json file, a measured file, inline JSON or inline TOML; presets: \
             {}; models: {}",
            presets::names().join(", "),
            models.join(", ")
        ),
    })
}

/// The material table `v` (valid, see [`Material::from_value`]) with every parameter that applies
/// spelled out: the values given and the defaults of the rest, numbers as floats, RGB as `[r, g,
/// b]`, fake fur's skin as a completed table of its own and file paths made absolute. Keys whose
/// `only_when` condition is off, and optional terms not given, are left out. Reading the result
/// gives the same material; two tables that complete to the same value are the same material.
pub fn complete_value(v: &Value, origin: &str) -> Result<Value, MaterialError> {
    Material::from_value(v, origin)?;
    complete_at(v, origin, "")
}

fn complete_at(v: &Value, origin: &str, at: &str) -> Result<Value, MaterialError> {
    if let Value::String(name) = v {
        let p = presets::find(name).expect("a valid material names a known preset");
        return complete_at(&p.value, &format!("preset {name:?}"), at);
    }
    let name = v["model"].as_str().expect("a valid material has a model name");
    let info = model_info(name).expect("a valid material names a known model");
    let prefix = if at.is_empty() { String::new() } else { format!("{at}.") };
    let f = Fields::new(origin, &prefix, v, info.params, &["model"])?;
    let mut out = serde_json::Map::new();
    out.insert("model".into(), Value::from(name));
    complete_fields(&f, &mut out)?;
    Ok(Value::Object(out))
}

fn complete_fields(f: &Fields, out: &mut serde_json::Map<String, Value>) -> Result<(), MaterialError> {
    use crate::params::{Default, Kind};
    let float = |x: &Value| Value::from(x.as_f64().expect("a valid material's numbers are numbers"));
    let triple = |x: f64| Value::from(vec![x; 3]);
    for p in f.params() {
        if let Some((other, values)) = p.only_when
            && !values.contains(&f.choice(other)?)
        {
            continue;
        }
        let value = match (p.kind, f.raw(p.name), p.default) {
            (_, None, Default::Absent) => continue,
            (Kind::Number, Some(x), _) => float(x),
            (Kind::Number, None, Default::Number(d)) => Value::from(d),
            (Kind::Rgb, Some(Value::Array(a)), _) => Value::Array(a.iter().map(float).collect()),
            (Kind::Rgb, Some(x), _) => triple(x.as_f64().expect("a valid RGB value is a number or a triple")),
            (Kind::Rgb, None, Default::Rgb(c)) => Value::from(c.to_vec()),
            (Kind::Rgb, None, Default::Number(d)) => triple(d),
            (Kind::Choice(_), _, _) => Value::from(f.choice(p.name)?),
            (Kind::Material, raw, default) => {
                let given = match (raw, default) {
                    (Some(m), _) => m.clone(),
                    (None, Default::Preset(name)) => Value::from(name),
                    _ => unreachable!("a material parameter is given or has a preset default"),
                };
                complete_at(&given, f.origin(), &format!("{}{}", f.prefix(), p.name))?
            }
            (Kind::List(_), _, _) => {
                let mut entries = Vec::new();
                for entry in f.list(p.name)? {
                    let mut m = serde_json::Map::new();
                    complete_fields(&entry, &mut m)?;
                    entries.push(Value::Object(m));
                }
                Value::Array(entries)
            }
            (Kind::File(_), _, _) => {
                let path = f.path(p.name)?;
                let abs = std::path::absolute(&path).unwrap_or(path);
                Value::from(abs.display().to_string())
            }
            (_, None, _) => unreachable!("a valid material has every required key"),
        };
        out.insert(p.name.into(), value);
    }
    Ok(())
}

/// The table of a `.toml` or `.json` material file, with the file as its origin.
fn file_value(path: &Path) -> Result<(Value, String), MaterialError> {
    let origin = path.display().to_string();
    let err = |message: String| MaterialError { origin: origin.clone(), field: String::new(), message };
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read the material file: {e}")))?;
    let v = match path.extension().and_then(|e| e.to_str()) {
        Some("json") => json_value(&text, &origin)?,
        Some("toml") => toml_value(&text, &origin)?,
        _ => return Err(err("material files end in .toml or .json".into())),
    };
    Ok((v, origin))
}

fn json_value(text: &str, origin: &str) -> Result<Value, MaterialError> {
    serde_json::from_str(text).map_err(|e| MaterialError {
        origin: origin.into(),
        field: String::new(),
        message: format!("invalid JSON: {e}"),
    })
}

fn toml_value(text: &str, origin: &str) -> Result<Value, MaterialError> {
    let t: toml::Table = text.parse().map_err(|e: toml::de::Error| MaterialError {
        origin: origin.into(),
        field: String::new(),
        message: format!("invalid TOML: {}", e.to_string().trim_end()),
    })?;
    Ok(toml_to_json(toml::Value::Table(t)))
}

/// A material: one model with its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Material {
    Lambert(Lambert),
    Phong(Phong),
    BlinnPhong(BlinnPhong),
    Lafortune(Lafortune),
    Banks(Banks),
    Ward(Ward),
    CookTorrance(CookTorrance),
    AshikhminShirley(AshikhminShirley),
    KajiyaKay(KajiyaKay),
    Fakefur(Fakefur),
    Measured(Measured),
}

impl Material {
    /// A material from a JSON value (a table with a `model` key); `origin` names where it came from.
    pub fn from_value(v: &Value, origin: &str) -> Result<Material, MaterialError> {
        Material::from_value_at(v, origin, "")
    }

    /// As [`Material::from_value`] for a material nested at field path `at` (fakefur's skin). A
    /// string there names a preset.
    pub fn from_value_at(v: &Value, origin: &str, at: &str) -> Result<Material, MaterialError> {
        let err = |field: &str, message: String| MaterialError { origin: origin.into(), field: field.into(), message };
        let prefix = if at.is_empty() { String::new() } else { format!("{at}.") };
        let model_field = format!("{prefix}model");
        let map = match v {
            Value::String(name) if !at.is_empty() => {
                return Material::preset(name).ok_or_else(|| {
                    err(at, format!("unknown preset {name:?}; presets: {}", presets::names().join(", ")))
                });
            }
            Value::Object(m) => m,
            other => return Err(err(at, format!("expected a material table, found {}", describe(other)))),
        };
        let names: Vec<&str> = all_models().map(|m| m.name).collect();
        let name = match map.get("model") {
            Some(Value::String(s)) => s.as_str(),
            Some(other) => {
                return Err(err(
                    &model_field,
                    format!("expected a model name, found {}; models: {}", describe(other), names.join(", ")),
                ));
            }
            None => return Err(err(&model_field, format!("missing required key; models: {}", names.join(", ")))),
        };
        let info = model_info(name).ok_or_else(|| {
            let hint =
                crate::params::closest(name, &names).map(|c| format!(" (did you mean {c:?}?)")).unwrap_or_default();
            err(&model_field, format!("unknown model {name:?}{hint}; models: {}", names.join(", ")))
        })?;
        let f = Fields::new(origin, &prefix, v, info.params, &["model"])?;
        Ok(match name {
            "lambert" => Material::Lambert(Lambert::from_fields(&f)?),
            "phong" => Material::Phong(Phong::from_fields(&f)?),
            "blinn_phong" => Material::BlinnPhong(BlinnPhong::from_fields(&f)?),
            "lafortune" => Material::Lafortune(Lafortune::from_fields(&f)?),
            "banks" => Material::Banks(Banks::from_fields(&f)?),
            "ward" => Material::Ward(Ward::from_fields(&f)?),
            "cook_torrance" => Material::CookTorrance(CookTorrance::from_fields(&f)?),
            "ashikhmin_shirley" => Material::AshikhminShirley(AshikhminShirley::from_fields(&f)?),
            "kajiya_kay" => Material::KajiyaKay(KajiyaKay::from_fields(&f)?),
            "fakefur" => Material::Fakefur(Fakefur::from_fields(&f)?),
            "measured" => Material::Measured(Measured::from_fields(&f)?),
            _ => unreachable!("every name in MODELS has a constructor"),
        })
    }

    /// A material from JSON text.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Material, MaterialError> {
        Material::from_value(&json_value(text, origin)?, origin)
    }

    /// A material from TOML text (line and column of syntax errors included).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Material, MaterialError> {
        Material::from_value(&toml_value(text, origin)?, origin)
    }

    /// A material from a `.toml` or `.json` file.
    pub fn from_file(path: &Path) -> Result<Material, MaterialError> {
        let (v, origin) = file_value(path)?;
        Material::from_value(&v, &origin)
    }

    /// A preset by name.
    pub fn preset(name: &str) -> Option<Material> {
        presets::find(name).map(|p| p.material())
    }

    /// A material from what a user typed: inline JSON (starts with `{`), a measured or samples file
    /// (by its extension, [`crate::measured::EXTENSIONS`]), a material file (ends in `.toml` or
    /// `.json`, or exists), a preset name, a model name (the model at its defaults), or inline TOML
    /// (has a `=`).
    pub fn from_source(source: &str) -> Result<Material, MaterialError> {
        let (v, origin) = source_value(source)?;
        Material::from_value(&v, &origin)
    }

    /// The model's info.
    pub fn info(&self) -> &'static ModelInfo {
        match self {
            Material::Lambert(_) => &lambert::INFO,
            Material::Phong(_) => &phong::INFO,
            Material::BlinnPhong(_) => &blinn_phong::INFO,
            Material::Lafortune(_) => &lafortune::INFO,
            Material::Banks(_) => &banks::INFO,
            Material::Ward(_) => &ward::INFO,
            Material::CookTorrance(_) => &cook_torrance::INFO,
            Material::AshikhminShirley(_) => &ashikhmin_shirley::INFO,
            Material::KajiyaKay(_) => &kajiya_kay::INFO,
            Material::Fakefur(_) => &fakefur::INFO,
            Material::Measured(_) => &measured::INFO,
        }
    }

    /// What `lobes info` prints, as `(key, value)` lines: the model, its citation, reciprocity
    /// and, for measured data, the file with what it says about itself (fake fur's skin under
    /// `skin.` keys).
    pub fn info_lines(&self) -> Vec<(String, String)> {
        let info = self.info();
        let mut lines = vec![
            ("model".to_string(), format!("{} ({})", info.name, info.title)),
            ("citation".to_string(), info.citation.to_string()),
            ("reciprocal".to_string(), if self.is_reciprocal() { "yes" } else { "no" }.to_string()),
        ];
        match self {
            Material::Measured(m) => {
                lines.push(("file".into(), m.file.display().to_string()));
                lines.push(("format".into(), m.data.format().to_string()));
                lines.extend(m.data.describe());
            }
            Material::Fakefur(f) => {
                lines.extend(f.skin.info_lines().into_iter().map(|(k, v)| (format!("skin.{k}"), v)));
            }
            _ => {}
        }
        lines
    }

    /// Whether f(wi, wo) = f(wo, wi) for this material. Banks and Kajiya-Kay become reciprocal
    /// when their diffuse term is zero, fakefur when it has no hair over a reciprocal skin.
    pub fn is_reciprocal(&self) -> bool {
        match self {
            Material::Banks(b) => b.kd == Vec3::ZERO,
            Material::KajiyaKay(k) => k.kd == Vec3::ZERO,
            // With no hair the model is exactly its skin.
            Material::Fakefur(f) => f.hair.coverage == 0.0 && f.skin.is_reciprocal(),
            m => m.info().reciprocity == crate::params::Reciprocity::Reciprocal,
        }
    }
}

/// Calls `$body` with `$m` bound to the model inside a material.
macro_rules! each_model {
    ($mat:expr, $m:ident => $body:expr) => {
        match $mat {
            Material::Lambert($m) => $body,
            Material::Phong($m) => $body,
            Material::BlinnPhong($m) => $body,
            Material::Lafortune($m) => $body,
            Material::Banks($m) => $body,
            Material::Ward($m) => $body,
            Material::CookTorrance($m) => $body,
            Material::AshikhminShirley($m) => $body,
            Material::KajiyaKay($m) => $body,
            Material::Fakefur($m) => $body,
            Material::Measured($m) => $body,
        }
    };
}

impl Bsdf for Material {
    #[inline]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        each_model!(self, m => m.eval(wi, wo))
    }

    #[inline]
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<crate::bsdf::Sample> {
        each_model!(self, m => m.sample(wo, u))
    }

    #[inline]
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        each_model!(self, m => m.pdf(wo, wi))
    }
}
