//! Presets: the six published Lafortune fits plus hand-made materials, each with its source.
//!
//! The fits are the numbers of `presets/lafortune-fits.json` (as published in the pbrt v1 material
//! sources; `matte_finished_steel` is the lecture notes' material). The others are in
//! `presets/presets.toml` and say there whether they are hand-tuned.

use crate::material::Material;
use serde_json::{Value, json};
use std::sync::OnceLock;

const FITS: &str = include_str!("../presets/lafortune-fits.json");
const HAND_MADE: &str = include_str!("../presets/presets.toml");

/// One representative preset per model, in the order of [`crate::MODELS`]: what `lobes bench`,
/// the criterion benches and the docs' model plots use.
pub const REPRESENTATIVE: &[&str] = &[
    "white_lambert",
    "phong_plastic",
    "blinn_plastic",
    "matte_finished_steel",
    "banks_brushed",
    "brushed_aluminium",
    "ggx_anisotropic",
    "satin",
    "silk_fibres",
    "brown_fur",
];

/// A named material with its source.
#[derive(Debug, Clone)]
pub struct Preset {
    pub name: String,
    /// Where its numbers come from: a published table, or "hand-tuned".
    pub source: String,
    /// The material table, as a material file would hold it.
    pub value: Value,
}

impl Preset {
    /// The preset's material. Every preset is validated by this crate's tests, so a failure here is
    /// a bug in the shipped preset files.
    pub fn material(&self) -> Material {
        Material::from_value(&self.value, &format!("preset {:?}", self.name))
            .unwrap_or_else(|e| panic!("shipped preset is invalid: {e}"))
    }
}

impl Preset {
    /// A material a user names (any source [`Material::from_source`] takes) as a preset-like entry
    /// for the gallery: named after its file (or "inline JSON N" for the `n`-th inline table), its
    /// source the text given, and a measured file's path resolved (so that the table reads the
    /// same file from anywhere).
    pub fn from_source(source: &str, n: usize) -> Result<Preset, crate::MaterialError> {
        let (mut value, origin) = crate::material::source_value(source)?;
        let material = Material::from_value(&value, &origin)?;
        let resolved = |m: &Material| match m {
            Material::Measured(d) => Some(d.file.display().to_string()),
            _ => None,
        };
        if let Some(file) = resolved(&material) {
            value["file"] = json!(file);
        }
        if let Material::Fakefur(f) = &material
            && let Some(file) = resolved(&f.skin)
            && value["skin"].is_object()
        {
            value["skin"]["file"] = json!(file);
        }
        let s = source.trim();
        let name = if s.starts_with('{') {
            format!("inline JSON {n}")
        } else if let Some(p) = find(s) {
            p.name.clone()
        } else {
            std::path::Path::new(s).file_stem().map_or_else(|| s.to_string(), |n| n.to_string_lossy().into_owned())
        };
        Ok(Preset { name, source: format!("given on the command line: {s}"), value })
    }
}

/// Every preset, the published fits first.
pub fn all() -> &'static [Preset] {
    static ALL: OnceLock<Vec<Preset>> = OnceLock::new();
    ALL.get_or_init(|| {
        let fits: Value = serde_json::from_str(FITS).expect("presets/lafortune-fits.json is valid JSON");
        let mut out = Vec::new();
        for (name, m) in fits["materials"].as_object().expect("fits file has a `materials` table") {
            let lobes: Vec<Value> = m["lobes"]
                .as_array()
                .expect("each fit has lobes")
                .iter()
                .map(|l| json!({"cxy": l["cxy"], "cz": l["cz"], "n": l["n"]}))
                .collect();
            out.push(Preset {
                name: name.clone(),
                source: format!("published Lafortune et al. 1997 fit: {}", m["source"].as_str().unwrap_or("pbrt v1")),
                value: json!({"model": "lafortune", "diffuse": m["diffuse"], "lobes": lobes}),
            });
        }
        let table: toml::Table = HAND_MADE.parse().expect("presets/presets.toml is valid TOML");
        for p in table["preset"].as_array().expect("presets.toml has [[preset]] entries") {
            out.push(Preset {
                name: p["name"].as_str().expect("preset name").to_string(),
                source: p["source"].as_str().expect("preset source").to_string(),
                value: crate::params::toml_to_json(p["material"].clone()),
            });
        }
        out
    })
}

/// A preset by name.
pub fn find(name: &str) -> Option<&'static Preset> {
    all().iter().find(|p| p.name == name)
}

/// Every preset's name.
pub fn names() -> Vec<&'static str> {
    all().iter().map(|p| p.name.as_str()).collect()
}
