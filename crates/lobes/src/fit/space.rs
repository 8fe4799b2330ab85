//! The parameter space of a fit: which numbers of a model's material table are free, their
//! bounds, and the coordinates the optimiser moves them in.
//!
//! A fit starts from a material table (the model's defaults, or `--init`), sets the `--fix`ed keys,
//! and frees every other number and RGB component the model's parameter table lists
//! ([`crate::params`] is the single source of truth: bounds are its ranges). A point of the space is
//! a vector `u`; [`Space::value`] writes it into the table and [`Space::material`] builds the
//! material through the same validation as a material file, so a fit can never produce a material
//! a file could not hold.
//!
//! Coordinates: a parameter whose range starts above 0 moves as `ln x`; one from 0 to at least 100
//! (exponents, Banks' and Kajiya-Kay's intensities) as `ln(1 + x)`, so that an exponent of 10 and
//! one of 1000 are equally easy to adjust; every other parameter as itself.

use crate::material::model_info;
use crate::models::lafortune;
use crate::params::{Default, Kind, ModelInfo, Param, closest};
use crate::rng::Rng;
use crate::{Material, MaterialError};
use serde_json::{Map, Value, json};

/// Models whose continuous parameters can be fitted (fake fur is a layered scene-scale model, and
/// measured data has nothing continuous).
pub const FITTABLE: &[&str] = &[
    "lambert",
    "phong",
    "blinn_phong",
    "lafortune",
    "ward",
    "cook_torrance",
    "ashikhmin_shirley",
    "banks",
    "kajiya_kay",
];

/// Pairs of parameters a fit to isotropic data moves together (one roughness, one exponent): on
/// isotropic data their difference is not determined by the data.
pub const ISOTROPIC_TIES: &[(&str, &str, &str)] =
    &[("ward", "alpha_x", "alpha_y"), ("cook_torrance", "alpha_x", "alpha_y"), ("ashikhmin_shirley", "nu", "nv")];

/// Choices a fit starts from where the model's own default would leave nothing to fit: a
/// Cook-Torrance without Fresnel has no specular scale.
pub const FIT_CHOICES: &[(&str, &str, &str)] = &[("cook_torrance", "fresnel", "schlick")];

/// Start value of an optional RGB term (Cook-Torrance's diffuse): a fit includes it unless fixed.
const OPTIONAL_RGB_START: f64 = 0.1;

/// Lafortune lobes in a fit when `--lobes` is not given.
pub const DEFAULT_LOBES: usize = 3;

/// How a parameter moves (see the module text).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coordinate {
    Linear,
    Log,
    Log1p,
}

impl Coordinate {
    fn of(p: &Param) -> Coordinate {
        if p.min > 0.0 {
            Coordinate::Log
        } else if p.min == 0.0 && p.max >= 100.0 {
            Coordinate::Log1p
        } else {
            Coordinate::Linear
        }
    }

    pub fn to_u(self, x: f64) -> f64 {
        match self {
            Coordinate::Linear => x,
            Coordinate::Log => x.ln(),
            Coordinate::Log1p => x.ln_1p(),
        }
    }

    /// dx/du at u: how fast the parameter moves with its coordinate.
    pub fn dx_du(self, u: f64) -> f64 {
        match self {
            Coordinate::Linear => 1.0,
            Coordinate::Log => u.exp(),
            Coordinate::Log1p => u.exp(),
        }
    }

    pub fn to_x(self, u: f64) -> f64 {
        match self {
            Coordinate::Linear => u,
            Coordinate::Log => u.exp(),
            Coordinate::Log1p => u.exp_m1(),
        }
    }
}

/// What a slot of a Lafortune space is, for the fit's analytic derivatives
/// ([`Space::lafortune_roles`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LafortuneRole {
    Diffuse,
    /// A coefficient or the exponent of lobe `.0`.
    Lobe(usize, LobeKey),
}

/// Which number of a Lafortune lobe; `Cxy` is the isotropic lobe's shared cx = cy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LobeKey {
    Cx,
    Cy,
    Cxy,
    Cz,
    N,
}

/// One step of a path into a material table.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(&'static str),
    Index(usize),
}

/// One free number.
#[derive(Debug, Clone)]
pub struct Slot {
    /// As a user reads it: `alpha_x`, `specular.g`, `lobes[1].cz.r`, or `alpha_x = alpha_y`.
    pub name: String,
    /// The colour channel it affects alone (an RGB component), or `None` for all three.
    pub channel: Option<usize>,
    /// Bounds in the parameter's own units (the parameter table's range).
    pub lo: f64,
    pub hi: f64,
    pub coordinate: Coordinate,
    /// For a Lafortune coefficient: the slot of its lobe's exponent in the same channel (the lobe
    /// is `C^n`, so its sensitivity to C grows with n; see [`Space::difference_step`]).
    exponent: Option<usize>,
    /// Where it is written (two places for a tied pair), with the RGB component if any.
    writes: Vec<(Vec<Step>, Option<usize>)>,
}

/// The free numbers of a fit and the table they are written into.
#[derive(Debug, Clone)]
pub struct Space {
    pub model: &'static ModelInfo,
    template: Value,
    pub slots: Vec<Slot>,
    /// Slots perturbed together when differentiating: the three components of one RGB parameter
    /// touch three different channels, so one evaluation gives all three derivatives.
    pub groups: Vec<Vec<usize>>,
    /// The keys `--fix` set.
    pub fixed: Vec<String>,
}

/// What shapes a fit's space besides the model.
#[derive(Debug, Clone, Default)]
pub struct SpaceOptions {
    /// `(key, value)` pairs held fixed; a value is JSON (`0.2`, `[0.1, 0.2, 0.3]`) or a word.
    pub fixes: Vec<(String, String)>,
    /// A material table to start from (of the same model).
    pub init: Option<Value>,
    /// Lafortune's lobe count.
    pub lobes: Option<usize>,
    /// The data is isotropic: tie [`ISOTROPIC_TIES`], use Lafortune's isotropic `cxy`.
    pub isotropic: bool,
}

fn start_error(model: &str, e: MaterialError) -> String {
    let field = if e.field.is_empty() { String::new() } else { format!("field `{}`: ", e.field) };
    format!("the {model} fit's start: {field}{}", e.message)
}

impl Space {
    /// The space of `model` under `opts`. Errors name the key and what it allows.
    pub fn new(model: &str, opts: &SpaceOptions) -> Result<Space, String> {
        let info = model_info(model).ok_or_else(|| {
            let hint = closest(model, FITTABLE).map(|c| format!(" (did you mean {c:?}?)")).unwrap_or_default();
            format!("unknown model {model:?}{hint}; models that can be fitted: {}", FITTABLE.join(", "))
        })?;
        if !FITTABLE.contains(&info.name) {
            return Err(format!(
                "model {:?} cannot be fitted (it has no continuous parameters of its own to fit); models that can: {}",
                info.name,
                FITTABLE.join(", ")
            ));
        }
        if opts.lobes.is_some() && info.name != "lafortune" {
            return Err(format!("--lobes applies only to lafortune, not to {}", info.name));
        }
        let mut fixes = Map::new();
        for (key, text) in &opts.fixes {
            let Some(p) = info.params.iter().find(|p| p.name == key) else {
                let names: Vec<&str> = info.params.iter().map(|p| p.name).collect();
                let hint = closest(key, &names).map(|c| format!(" (did you mean `{c}`?)")).unwrap_or_default();
                return Err(format!(
                    "--fix {key}: {} has no parameter `{key}`{hint}; parameters: {}",
                    info.name,
                    names.join(", ")
                ));
            };
            if !matches!(p.kind, Kind::Number | Kind::Rgb | Kind::Choice(_)) {
                return Err(format!(
                    "--fix {key}: `{key}` is a {:?} parameter; only numbers, RGB values and choices can be fixed",
                    p.kind
                ));
            }
            let value = serde_json::from_str(text).unwrap_or_else(|_| Value::String(text.clone()));
            if fixes.insert(key.clone(), value).is_some() {
                return Err(format!("--fix {key}: given twice"));
            }
        }
        let mut template = match &opts.init {
            Some(v) => {
                let given = v.get("model").and_then(Value::as_str).unwrap_or("");
                if given != info.name {
                    return Err(format!("--init is a {given:?} material, but the fit is of {}", info.name));
                }
                v.clone()
            }
            None => json!({ "model": info.name }),
        };
        let map = template.as_object_mut().expect("a material table is an object");
        for (k, v) in &fixes {
            map.insert(k.clone(), v.clone());
        }
        if opts.init.is_none() {
            for &(m, key, word) in FIT_CHOICES {
                if m == info.name && !fixes.contains_key(key) {
                    map.insert(key.into(), json!(word));
                }
            }
        }
        // Choices first: they decide which conditional parameters apply.
        for p in info.params {
            if let (Kind::Choice(_), Default::Choice(d)) = (p.kind, p.default) {
                map.entry(p.name).or_insert_with(|| json!(d));
            }
        }
        let applies = |map: &Map<String, Value>, p: &Param| match p.only_when {
            Some((other, vals)) => map.get(other).and_then(Value::as_str).is_some_and(|c| vals.contains(&c)),
            None => true,
        };
        for p in info.params {
            if !applies(map, p) {
                if fixes.contains_key(p.name) {
                    let (other, vals) = p.only_when.expect("only a conditional parameter fails to apply");
                    return Err(format!(
                        "--fix {}: `{}` applies only when `{other}` is {}",
                        p.name,
                        p.name,
                        vals.join(" or ")
                    ));
                }
                map.remove(p.name);
                continue;
            }
            if map.contains_key(p.name) {
                continue;
            }
            let start = match (p.kind, p.default) {
                (Kind::Number, Default::Number(x)) => json!(x),
                (Kind::Rgb, Default::Rgb(c)) => json!(c),
                (Kind::Rgb, Default::Absent) => json!(vec![OPTIONAL_RGB_START; 3]),
                (Kind::List(_), _) if info.name == "lafortune" => {
                    lafortune_lobes(opts.lobes.unwrap_or(DEFAULT_LOBES), opts.isotropic, None)?
                }
                _ => continue,
            };
            map.insert(p.name.into(), start);
        }
        if let (Some(k), Some(Value::Array(lobes))) = (opts.lobes, map.get("lobes"))
            && lobes.len() != k
        {
            return Err(format!("--lobes {k} conflicts with the {} lobes of --init", lobes.len()));
        }
        Material::from_value(&template, "the fit's start").map_err(|e| start_error(info.name, e))?;
        let mut space = Space {
            model: info,
            template,
            slots: Vec::new(),
            groups: Vec::new(),
            fixed: fixes.keys().cloned().collect(),
        };
        space.collect_slots(opts.isotropic)?;
        Ok(space)
    }

    fn collect_slots(&mut self, isotropic: bool) -> Result<(), String> {
        let map = self.template.as_object_mut().expect("a material table is an object");
        let ties: Vec<(&str, &str)> = ISOTROPIC_TIES
            .iter()
            .filter(|(m, a, b)| isotropic && *m == self.model.name && !self.fixed.iter().any(|f| f == a || f == b))
            .map(|&(_, a, b)| (a, b))
            .collect();
        let mut slots = Vec::new();
        let mut groups = Vec::new();
        for p in self.model.params {
            if self.fixed.iter().any(|f| f == p.name) || ties.iter().any(|t| t.1 == p.name) {
                continue;
            }
            let Some(v) = map.get_mut(p.name) else { continue };
            let mut path = vec![Step::Key(p.name)];
            let twin = ties.iter().find(|t| t.0 == p.name).map(|t| t.1);
            match p.kind {
                Kind::Number | Kind::Rgb => {
                    let name = match twin {
                        Some(b) => format!("{} = {b}", p.name),
                        None => p.name.to_string(),
                    };
                    let mut writes = vec![path.clone()];
                    if let Some(b) = twin {
                        writes.push(vec![Step::Key(b)]);
                    }
                    push_param(&mut slots, &mut groups, p, v, &name, &writes);
                }
                Kind::List(rows) => {
                    let Value::Array(items) = v else { continue };
                    for (i, item) in items.iter_mut().enumerate() {
                        path.push(Step::Index(i));
                        for row in rows {
                            let Some(iv) = item.get_mut(row.name) else { continue };
                            let mut p2 = path.clone();
                            p2.push(Step::Key(row.name));
                            push_param(
                                &mut slots,
                                &mut groups,
                                row,
                                iv,
                                &format!("{}[{i}].{}", p.name, row.name),
                                &[p2],
                            );
                        }
                        path.pop();
                    }
                }
                _ => {}
            }
        }
        if slots.is_empty() {
            return Err(format!(
                "nothing left to fit: every continuous parameter of {} is fixed ({})",
                self.model.name,
                self.fixed.join(", ")
            ));
        }
        // Each Lafortune coefficient learns its lobe's exponent slot in the same channel.
        let names: Vec<String> = slots.iter().map(|s| s.name.clone()).collect();
        for slot in slots.iter_mut() {
            let Some((lobe, rest)) = slot.name.split_once("].") else { continue };
            let Some((key, ch)) = rest.split_once('.') else { continue };
            if key.starts_with('c') {
                slot.exponent = names.iter().position(|n| *n == format!("{lobe}].n.{ch}"));
            }
        }
        self.slots = slots;
        self.groups = groups;
        Ok(())
    }

    /// The central-difference step of slot `i` at `u`: 1e-3 of the coordinate's size (at least
    /// 1e-3). A Lafortune coefficient C of a lobe with exponent n takes 1e-3 |C| / n instead: the
    /// lobe `C^n` changes by the factor `(1 + h/C)^n`, which a fixed step would make e^5 at
    /// n = 5000. The models evaluate in f32 with elementary functions good to ~2e-6, so a much
    /// smaller relative change of f drowns in rounding.
    pub fn difference_step(&self, i: usize, u: &[f64]) -> f64 {
        match self.slots[i].exponent {
            Some(j) => {
                let n = self.slots[j].coordinate.to_x(u[j]).clamp(self.slots[j].lo, self.slots[j].hi);
                1e-3 * u[i].abs().max(1e-3) / n.max(1.0)
            }
            None => 1e-3 * u[i].abs().max(1.0),
        }
    }

    /// For a Lafortune space, each slot's role and colour channel (a Lafortune slot is always one
    /// RGB component); `None` for every other model.
    pub fn lafortune_roles(&self) -> Option<Vec<(LafortuneRole, usize)>> {
        if self.model.name != "lafortune" {
            return None;
        }
        self.slots
            .iter()
            .map(|s| {
                let [(path, Some(c))] = s.writes.as_slice() else { return None };
                let role = match path.as_slice() {
                    [Step::Key("diffuse")] => LafortuneRole::Diffuse,
                    [Step::Key("lobes"), Step::Index(l), Step::Key(k)] => LafortuneRole::Lobe(
                        *l,
                        match *k {
                            "cx" => LobeKey::Cx,
                            "cy" => LobeKey::Cy,
                            "cxy" => LobeKey::Cxy,
                            "cz" => LobeKey::Cz,
                            "n" => LobeKey::N,
                            _ => return None,
                        },
                    ),
                    _ => return None,
                };
                Some((role, *c))
            })
            .collect()
    }

    /// The table with every tie written (so the start is consistent) and `u` applied.
    pub fn value(&self, u: &[f64]) -> Value {
        let xs: Vec<f64> = self.slots.iter().zip(u).map(|(s, &ui)| s.coordinate.to_x(ui).clamp(s.lo, s.hi)).collect();
        self.write(&xs)
    }

    /// The table with the parameter values `xs` (in the parameters' own units) written.
    fn write(&self, xs: &[f64]) -> Value {
        let mut v = self.template.clone();
        for (s, &x) in self.slots.iter().zip(xs) {
            for (path, comp) in &s.writes {
                let mut at = &mut v;
                for step in path {
                    at = match step {
                        Step::Key(k) => &mut at[*k],
                        Step::Index(i) => &mut at[*i],
                    };
                }
                match comp {
                    Some(c) => at[*c] = json!(x),
                    None => *at = json!(x),
                }
            }
        }
        v
    }

    /// [`Space::value`] with every fitted number rounded to 6 significant digits (what FIT.toml
    /// holds: f32 evaluation cannot tell more digits apart).
    pub fn rounded_value(&self, u: &[f64]) -> Value {
        let rounded: Vec<f64> = self
            .slots
            .iter()
            .zip(u)
            .map(|(s, &ui)| {
                let x = s.coordinate.to_x(ui).clamp(s.lo, s.hi);
                format!("{x:.5e}").parse::<f64>().expect("a formatted number").clamp(s.lo, s.hi)
            })
            .collect();
        self.write(&rounded)
    }

    /// The material at `u`.
    pub fn material(&self, u: &[f64]) -> Result<Material, MaterialError> {
        Material::from_value(&self.value(&u), "a fit's trial point")
    }

    /// The start point: the template's numbers.
    pub fn start(&self) -> Vec<f64> {
        self.slots
            .iter()
            .map(|s| {
                let (path, comp) = &s.writes[0];
                let mut at = &self.template;
                for step in path {
                    at = match step {
                        Step::Key(k) => &at[*k],
                        Step::Index(i) => &at[*i],
                    };
                }
                let x = match comp {
                    Some(c) => at[*c].as_f64(),
                    None => at.as_f64(),
                }
                .expect("a validated template holds numbers where its slots are");
                s.coordinate.to_u(x.clamp(s.lo, s.hi))
            })
            .collect()
    }

    /// Bounds of `u`.
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.slots.iter().map(|s| (s.coordinate.to_u(s.lo), s.coordinate.to_u(s.hi))).unzip()
    }

    /// Another start, drawn from `rng` around [`Space::start`]: Lafortune gets fresh lobes (Phong
    /// lobes of random exponent and albedo, see [`lafortune_lobes`]); every other parameter moves
    /// by a random factor about e^(+-0.5) (a random step of 0.5 in log coordinates, or 25% of its
    /// value plus 2% of its range in linear ones). A draw the model refuses is drawn again.
    pub fn random_start(&self, rng: &mut Rng) -> Vec<f64> {
        let (lo, hi) = self.bounds();
        for _ in 0..16 {
            let mut space = self.clone();
            if self.model.name == "lafortune" && !self.fixed.iter().any(|f| f == "lobes") {
                let Value::Array(old) = &self.template["lobes"] else { break };
                let iso = old.first().is_some_and(|l| l.get("cxy").is_some());
                match lafortune_lobes(old.len(), iso, Some(rng)) {
                    Ok(lobes) => space.template["lobes"] = lobes,
                    Err(_) => continue,
                }
            }
            let mut u = space.start();
            for (i, s) in self.slots.iter().enumerate() {
                if s.name.starts_with("lobes[") {
                    continue;
                }
                let g = gaussian(rng);
                u[i] = match s.coordinate {
                    Coordinate::Linear => u[i] + g * (0.25 * u[i].abs() + 0.02 * (s.hi - s.lo)),
                    _ => u[i] + 0.5 * g,
                }
                .clamp(lo[i], hi[i]);
            }
            if space.material(&u).is_ok() {
                return u;
            }
        }
        self.start()
    }
}

fn push_param(
    slots: &mut Vec<Slot>,
    groups: &mut Vec<Vec<usize>>,
    p: &Param,
    v: &mut Value,
    name: &str,
    writes: &[Vec<Step>],
) {
    let coordinate = Coordinate::of(p);
    let mut group = Vec::new();
    match p.kind {
        Kind::Rgb => {
            if let Some(x) = v.as_f64() {
                *v = json!([x, x, x]);
            }
            for (c, ch) in ["r", "g", "b"].iter().enumerate() {
                group.push(slots.len());
                slots.push(Slot {
                    name: format!("{name}.{ch}"),
                    channel: Some(c),
                    lo: p.min,
                    hi: p.max,
                    coordinate,
                    exponent: None,
                    writes: writes.iter().map(|w| (w.clone(), Some(c))).collect(),
                });
            }
        }
        _ => {
            group.push(slots.len());
            slots.push(Slot {
                name: name.to_string(),
                channel: None,
                lo: p.min,
                hi: p.max,
                coordinate,
                exponent: None,
                writes: writes.iter().map(|w| (w.clone(), None)).collect(),
            });
        }
    }
    groups.push(group);
}

/// A standard normal draw (Box-Muller).
fn gaussian(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.uniform_f64();
    let u2 = rng.uniform_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `k` Lafortune lobes to start a fit from: normalised Phong lobes (`-cx = -cy = cz = (rho (n+2)
/// / (2 pi))^(1/n)`, the form of Lafortune et al. 1997 section 4) of exponents spread
/// geometrically from 8 to 400 and albedo 0.6 / k each. With `rng` every exponent moves by a
/// random factor e^(+-0.7), every albedo by e^(+-0.5), and `cx`, `cy` by a further 5%, so a start
/// may hold off-specular and anisotropic lobes.
pub fn lafortune_lobes(k: usize, isotropic: bool, mut rng: Option<&mut Rng>) -> Result<Value, String> {
    if !(1..=lafortune::MAX_LOBES).contains(&k) {
        return Err(format!("--lobes {k}: a Lafortune material has 1 to {} lobes", lafortune::MAX_LOBES));
    }
    let mut jitter = |sigma: f64| rng.as_deref_mut().map_or(1.0, |r| (sigma * gaussian(r)).exp());
    let lobes = (0..k)
        .map(|j| {
            let t = if k == 1 { 0.5 } else { j as f64 / (k - 1) as f64 };
            let n = (8.0 * 50f64.powf(t) * jitter(0.7)).clamp(1.0, 5000.0);
            let rho = 0.6 / k as f64 * jitter(0.5);
            let cz = (rho * (n + 2.0) / std::f64::consts::TAU).powf(1.0 / n);
            let mut lobe = Map::new();
            if isotropic {
                lobe.insert("cxy".into(), json!(vec![-cz * jitter(0.05); 3]));
            } else {
                lobe.insert("cx".into(), json!(vec![-cz * jitter(0.05); 3]));
                lobe.insert("cy".into(), json!(vec![-cz * jitter(0.05); 3]));
            }
            lobe.insert("cz".into(), json!(vec![cz; 3]));
            lobe.insert("n".into(), json!(vec![n; 3]));
            Value::Object(lobe)
        })
        .collect();
    Ok(Value::Array(lobes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_follow_the_parameter_table() {
        let s = Space::new("ward", &SpaceOptions { isotropic: true, ..SpaceOptions::default() }).unwrap();
        let names: Vec<&str> = s.slots.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            ["diffuse.r", "diffuse.g", "diffuse.b", "specular.r", "specular.g", "specular.b", "alpha_x = alpha_y"]
        );
        let v = s.value(&s.start());
        assert_eq!(v["alpha_x"], v["alpha_y"]);
        let s = Space::new("lafortune", &SpaceOptions { lobes: Some(2), ..SpaceOptions::default() }).unwrap();
        assert_eq!(s.slots.len(), 3 + 2 * 4 * 3);
        assert_eq!(s.groups.len(), 1 + 2 * 4);
    }

    #[test]
    fn coordinates_round_trip() {
        for c in [Coordinate::Linear, Coordinate::Log, Coordinate::Log1p] {
            assert!((c.to_x(c.to_u(37.5)) - 37.5).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_fixes_are_named() {
        let fix = |k: &str, v: &str| SpaceOptions { fixes: vec![(k.into(), v.into())], ..SpaceOptions::default() };
        let e = Space::new("ward", &fix("alpha", "0.1")).unwrap_err();
        assert!(e.contains("no parameter `alpha`") && e.contains("alpha_x"), "{e}");
        let e = Space::new("ward", &fix("alpha_x", "-1")).unwrap_err();
        assert!(e.contains("alpha_x") && e.contains("out of range"), "{e}");
        let e = Space::new("ward", &fix("variant", "nope")).unwrap_err();
        assert!(e.contains("variant"), "{e}");
        let e = Space::new("cook_torrance", &fix("eta", "1.5")).unwrap_err();
        assert!(e.contains("applies only when `fresnel`"), "{e}");
        let e = Space::new("lambert", &fix("albedo", "0.5")).unwrap_err();
        assert!(e.contains("nothing left to fit"), "{e}");
        let e = Space::new("fakefur", &SpaceOptions::default()).unwrap_err();
        assert!(e.contains("cannot be fitted"), "{e}");
        let e = Space::new("ward", &SpaceOptions { lobes: Some(2), ..SpaceOptions::default() }).unwrap_err();
        assert!(e.contains("--lobes applies only to lafortune"), "{e}");
        let e = Space::new("lafortune", &SpaceOptions { lobes: Some(9), ..SpaceOptions::default() }).unwrap_err();
        assert!(e.contains("1 to 8 lobes"), "{e}");
    }
}
