//! The explorer's JSON API: every route reads a JSON body (or nothing), calls the same library
//! functions as the `lobes` command line, and answers JSON. Errors are `{"error": {"message",
//! "origin", "field"}}` with a 4xx status, worded as the CLI words them.
//!
//! | route | body | answer |
//! |---|---|---|
//! | `GET /api/models` | | every model's parameter table (`ModelInfo::to_json`, as `lobes list`) |
//! | `GET /api/presets` | | `{name: {"model", "source", "material"}}`, materials completed |
//! | `GET /api/session` | | the materials named on the command line, completed, and the limits |
//! | `POST /api/material` | `{"material"}` | the completed table, its TOML and JSON text, `lobes info` lines, whether GLSL can draw it |
//! | `POST /api/eval` | `{"material", "wi", "wo" or "half_diff", "cosine"}` | `{"n", "f": [r, g, b, ...]}` (the batch evaluator of `lobes eval --dirs`) |
//! | `POST /api/albedo` | `{"material", "theta_o", "phi_o", "samples", "seed"}` | mean and standard error per angle (`lobes albedo`) |
//! | `POST /api/glsl` | `{"material", "target"}` | the fragment shader of `lobes export-glsl`, its library part (`glsl::fragment_library`), that part with the driver's `pow` (`glsl::fragment_library_fast`, the lit view's) and its uniforms |
//! | `POST /api/fit` | `{"data", "model", "lobes", "fix", "loss", "starts", "pairs", "seed", "albedo_weight"}` | the fitted material (completed), its FIT.toml text and comment lines, loss, per-channel RMS, objective and largest relative albedo error per channel (`lobes fit`) |
//! | `GET /api/environment` | | the studio environment's name, size, rotation and scale, and `glsl::ENVIRONMENT` (its lookup and sampler in GLSL) |
//! | `GET /api/meshes` | | the shipped meshes: name, file, triangles, placement (centre, radius) and tangent source |
//! | `GET /api/meshes/{name}` | | one mesh's triangles as little-endian `f32`: see [`mesh`] |
//! | `GET /api/environment/tables` | | its sampling tables as little-endian `f32` (`application/octet-stream`): see [`environment_tables`] |
//!
//! A material in a body is a table (`{"model": ..., ...}`), or a string: a preset name, a model
//! name, inline JSON or inline TOML, or one of the command line's material arguments. Files are
//! read only where the command line named them: a `file` in a request must be one of those.

use crate::State;
use axum::body::Bytes;
use axum::extract::{FromRequest, Request, State as Shared};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use lobes::Material;
use lobes::batch::{Rows, eval_rows};
use lobes::params::Kind;
use serde::Deserialize;
use serde_json::{Value, json};
use std::sync::Arc;

/// Most direction pairs of one `/api/eval` request: a 256 x 256 grid, the explorer's finest lobe.
pub const MAX_PAIRS: usize = 1 << 16;
/// Most albedo angles of one request (every degree from 0 to 90 twice over).
pub const MAX_ALBEDO_ANGLES: usize = 181;
/// Most importance samples per albedo angle, and over all angles of one request: about a second
/// of sampling on two cores for the slowest model.
pub const MAX_ALBEDO_SAMPLES: usize = 1 << 20;
pub const MAX_ALBEDO_TOTAL: usize = 1 << 23;
/// Most starts and direction pairs of one `/api/fit` request: the CLI's defaults are 8 and 16,384
/// (about a second for a three-lobe Lafortune fit on two cores); the limits allow four times as
/// much work each.
pub const MAX_FIT_STARTS: usize = 32;
pub const MAX_FIT_PAIRS: usize = 1 << 16;
/// Largest grid side of a generated direction set.
pub const MAX_GRID: usize = 1024;

/// An API error: the status and the JSON body.
#[derive(Debug)]
pub struct ApiError {
    pub status: StatusCode,
    pub message: String,
    pub origin: String,
    pub field: String,
}

impl ApiError {
    pub fn bad(field: &str, message: impl Into<String>) -> ApiError {
        ApiError {
            status: StatusCode::BAD_REQUEST,
            message: message.into(),
            origin: "request".into(),
            field: field.into(),
        }
    }
}

impl From<lobes::MaterialError> for ApiError {
    fn from(e: lobes::MaterialError) -> ApiError {
        ApiError { status: StatusCode::UNPROCESSABLE_ENTITY, message: e.message, origin: e.origin, field: e.field }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        // The sentence the CLI prints for a material error, and its parts for the page.
        let text = lobes::MaterialError {
            origin: self.origin.clone(),
            field: self.field.clone(),
            message: self.message.clone(),
        }
        .to_string();
        let body =
            json!({ "error": { "text": text, "message": self.message, "origin": self.origin, "field": self.field } });
        (self.status, axum::Json(body)).into_response()
    }
}

type ApiResult = Result<Response, ApiError>;

/// A request's body, its size checked ([`crate::MAX_BODY`]); the refusal is an [`ApiError`] like
/// every other.
pub struct Body(Bytes);

impl<S: Send + Sync> FromRequest<S> for Body {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Body, ApiError> {
        Bytes::from_request(req, state).await.map(Body).map_err(|e| ApiError {
            status: e.status(),
            message: format!("{} (bodies of at most {} bytes)", e.body_text(), crate::MAX_BODY),
            origin: "request".into(),
            field: "body".into(),
        })
    }
}

fn ok(v: Value) -> ApiResult {
    Ok(axum::Json(v).into_response())
}

/// The body as `T`, with serde's message (line, column, the field) on failure.
fn body<'a, T: Deserialize<'a>>(bytes: &'a [u8]) -> Result<T, ApiError> {
    serde_json::from_slice(bytes)
        .map_err(|e| ApiError::bad("", format!("the request body is not what this route takes: {e}")))
}

pub async fn models() -> ApiResult {
    let map: serde_json::Map<String, Value> = lobes::all_models().map(|m| (m.name.to_string(), m.to_json())).collect();
    ok(Value::Object(map))
}

pub async fn presets() -> ApiResult {
    let mut map = serde_json::Map::new();
    for p in lobes::presets::all() {
        let material = lobes::material::complete_value(&p.value, &format!("preset {:?}", p.name))?;
        map.insert(p.name.clone(), json!({ "model": p.value["model"], "source": p.source, "material": material }));
    }
    ok(Value::Object(map))
}

pub async fn session(Shared(state): Shared<Arc<State>>) -> ApiResult {
    let materials: Vec<Value> =
        state.materials.iter().map(|m| json!({ "source": m.source, "material": m.completed })).collect();
    ok(json!({
        "version": env!("CARGO_PKG_VERSION"),
        "materials": materials,
        "limits": {
            "body_bytes": crate::MAX_BODY,
            "pairs": MAX_PAIRS,
            "albedo_angles": MAX_ALBEDO_ANGLES,
            "albedo_samples": MAX_ALBEDO_SAMPLES,
            "albedo_total": MAX_ALBEDO_TOTAL,
        },
        "glsl_targets": lobes::glsl::Target::ALL.iter().map(|t| t.name()).collect::<Vec<_>>(),
    }))
}

/// The material of a request: see the module documentation.
fn material_value(state: &State, v: &Value) -> Result<(Value, String), ApiError> {
    let value = match v {
        Value::String(s) => {
            if let Some(m) = state.materials.iter().find(|m| m.source == *s) {
                return Ok((m.completed.clone(), format!("command-line material {s:?}")));
            }
            let t = s.trim();
            if lobes::presets::find(t).is_some() || lobes::material::model_info(t).is_some() || t.starts_with('{') {
                lobes::source_value(t)?
            } else if t.contains('=') {
                let table: toml::Table =
                    toml::from_str(t).map_err(|e| ApiError::from(toml_error("inline TOML", &e.to_string())))?;
                (serde_json::to_value(table).expect("a TOML table is JSON-shaped"), "inline TOML".into())
            } else {
                return Err(ApiError::bad(
                    "material",
                    format!(
                        "{s:?} is not a preset, a model name, inline JSON or inline TOML (the explorer reads files only \
                         when its command line names them)"
                    ),
                ));
            }
        }
        Value::Object(_) => (v.clone(), "material".into()),
        Value::Null => return Err(ApiError::bad("material", "missing: give a material table or a preset name")),
        other => {
            return Err(ApiError::bad(
                "material",
                format!("is {}; give a material table or a preset name", kind_of(other)),
            ));
        }
    };
    check_files(state, &value.0, "")?;
    Ok(value)
}

fn toml_error(origin: &str, message: &str) -> lobes::MaterialError {
    lobes::MaterialError { origin: origin.into(), field: String::new(), message: message.trim().to_string() }
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "a table",
    }
}

/// Refuses a file parameter (anywhere in the table, fake fur's skin included) that the command
/// line did not name. Paths are compared as text, so a request never touches the file system.
fn check_files(state: &State, v: &Value, at: &str) -> Result<(), ApiError> {
    let Some(info) = v.get("model").and_then(Value::as_str).and_then(lobes::material::model_info) else {
        // Not a table with a known model: the material reader words that error.
        return Ok(());
    };
    check_params(state, v, info.params, at)
}

fn check_params(state: &State, v: &Value, params: &[lobes::params::Param], at: &str) -> Result<(), ApiError> {
    for p in params {
        let Some(x) = v.get(p.name) else { continue };
        let field = if at.is_empty() { p.name.to_string() } else { format!("{at}.{}", p.name) };
        match p.kind {
            Kind::File(_) => {
                let named = x.as_str().is_some_and(|s| state.files.iter().any(|f| f == s));
                if !named {
                    return Err(ApiError {
                        status: StatusCode::FORBIDDEN,
                        message: format!(
                            "{} is not a file named on the explorer's command line; it reads only those ({})",
                            x,
                            if state.files.is_empty() { "none named".to_string() } else { state.files.join(", ") }
                        ),
                        origin: "material".into(),
                        field,
                    });
                }
            }
            Kind::Material => check_files(state, x, &field)?,
            Kind::List(rows) => {
                for (i, row) in x.as_array().into_iter().flatten().enumerate() {
                    check_params(state, row, rows, &format!("{field}[{i}]"))?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The material of a request, read (measured files from the cache the command line filled).
fn material(state: &State, v: &Value) -> Result<Arc<Material>, ApiError> {
    let (value, origin) = material_value(state, v)?;
    Ok(state.read(&value, &origin)?)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialRequest {
    #[serde(default)]
    material: Value,
}

pub async fn material_route(Shared(state): Shared<Arc<State>>, Body(bytes): Body) -> ApiResult {
    let req: MaterialRequest = body(&bytes)?;
    let (value, origin) = material_value(&state, &req.material)?;
    let m = state.read(&value, &origin)?;
    let completed = lobes::material::complete_value(&value, &origin)?;
    let toml = toml::to_string(&completed)
        .map_err(|e| ApiError::bad("material", format!("cannot be written as TOML: {e}")))?;
    let info: Vec<Value> = m.info_lines().into_iter().map(|(k, v)| json!([k, v])).collect();
    let glsl = lobes::glsl::check(&m).err().map(|e| e.to_string());
    ok(json!({
        "material": completed,
        "toml": toml,
        "json": serde_json::to_string_pretty(&completed).expect("a JSON value prints"),
        "info": info,
        "reciprocal": m.is_reciprocal(),
        "glsl_error": glsl,
    }))
}

/// Directions of an eval request: a flat list `[x, y, z, x, y, z, ...]`, one triple (used for
/// every pair), or a generated grid `{"hemisphere": [n_theta, n_phi]}`: direction (j, k), row
/// major, at theta = (j + 0.5) / n_theta x 90 degrees, phi = k / n_phi x 360 degrees (from the
/// tangent toward the bitangent), computed in f64.
#[derive(Deserialize)]
#[serde(untagged)]
enum Dirs {
    Flat(Vec<f64>),
    Grid { hemisphere: [usize; 2] },
}

impl Dirs {
    fn rows(&self, field: &str) -> Result<Vec<f64>, ApiError> {
        match self {
            Dirs::Flat(v) => {
                if v.is_empty() || v.len() % 3 != 0 {
                    return Err(ApiError::bad(field, format!("has {} numbers; give x, y, z per direction", v.len())));
                }
                Ok(v.clone())
            }
            Dirs::Grid { hemisphere: [nt, np] } => {
                if !(1..=MAX_GRID).contains(nt) || !(1..=MAX_GRID).contains(np) {
                    return Err(ApiError::bad(
                        field,
                        format!("hemisphere grid {nt} x {np}: each side 1 to {MAX_GRID}"),
                    ));
                }
                if nt * np > MAX_PAIRS {
                    return Err(ApiError::bad(
                        field,
                        format!("hemisphere grid {nt} x {np}: at most {MAX_PAIRS} directions"),
                    ));
                }
                Ok(hemisphere_grid(*nt, *np))
            }
        }
    }
}

/// The directions of `{"hemisphere": [nt, np]}` (see [`Dirs`]).
pub fn hemisphere_grid(nt: usize, np: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(nt * np * 3);
    for j in 0..nt {
        let theta = (j as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
        for k in 0..np {
            let phi = k as f64 / np as f64 * std::f64::consts::TAU;
            out.extend([theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()]);
        }
    }
    out
}

/// Pairs generated on the Rusinkiewicz half/difference grid (the theta_h / theta_d slice of `lobes
/// plot`): pair (j, k), row major, at theta_d = (j + 0.5) / n_d x 90 degrees, theta_h = (k + 0.5)
/// / n_h x 90 degrees, with the azimuths given in degrees, by [`lobes::angles::half_diff_to_dirs`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HalfDiff {
    /// [n_h, n_d].
    size: [usize; 2],
    #[serde(default)]
    phi_h: f64,
    #[serde(default = "right_angle")]
    phi_d: f64,
}

fn right_angle() -> f64 {
    90.0
}

impl HalfDiff {
    fn pairs(&self) -> Result<(Vec<f64>, Vec<f64>), ApiError> {
        let [nh, nd] = self.size;
        if !(1..=MAX_GRID).contains(&nh) || !(1..=MAX_GRID).contains(&nd) || nh * nd > MAX_PAIRS {
            return Err(ApiError::bad(
                "half_diff.size",
                format!("{nh} x {nd}: each side 1 to {MAX_GRID}, at most {MAX_PAIRS} pairs"),
            ));
        }
        for (field, x) in [("half_diff.phi_h", self.phi_h), ("half_diff.phi_d", self.phi_d)] {
            if !x.is_finite() || !(-360.0..=360.0).contains(&x) {
                return Err(ApiError::bad(field, format!("{x}: allowed -360 to 360 (degrees)")));
            }
        }
        let (mut wi, mut wo) = (Vec::with_capacity(3 * nh * nd), Vec::with_capacity(3 * nh * nd));
        let (ph, pd) = (self.phi_h.to_radians() as f32, self.phi_d.to_radians() as f32);
        for j in 0..nd {
            let td = ((j as f64 + 0.5) / nd as f64 * 90.0).to_radians() as f32;
            for k in 0..nh {
                let th = ((k as f64 + 0.5) / nh as f64 * 90.0).to_radians() as f32;
                let (i, o) = lobes::angles::half_diff_to_dirs(th, ph, td, pd);
                wi.extend(i.to_array().map(f64::from));
                wo.extend(o.to_array().map(f64::from));
            }
        }
        Ok((wi, wo))
    }
}

/// An eval request: `wi` and `wo` ([`Dirs`]), or `half_diff` ([`HalfDiff`]) for both.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalRequest {
    #[serde(default)]
    material: Value,
    wi: Option<Dirs>,
    wo: Option<Dirs>,
    half_diff: Option<HalfDiff>,
    #[serde(default)]
    cosine: bool,
}

pub async fn eval(Shared(state): Shared<Arc<State>>, Body(bytes): Body) -> ApiResult {
    let req: EvalRequest = body(&bytes)?;
    let m = material(&state, &req.material)?;
    let (wi, wo) = match (&req.wi, &req.wo, &req.half_diff) {
        (Some(wi), Some(wo), None) => (wi.rows("wi")?, wo.rows("wo")?),
        (None, None, Some(hd)) => hd.pairs()?,
        _ => return Err(ApiError::bad("wi", "give wi and wo, or half_diff")),
    };
    let (ni, no) = (wi.len() / 3, wo.len() / 3);
    let n = ni.max(no);
    if ni != no && ni != 1 && no != 1 {
        return Err(ApiError::bad("wo", format!("{no} directions against wi's {ni}: give as many, or one of either")));
    }
    if n > MAX_PAIRS {
        return Err(ApiError::bad("wi", format!("{n} pairs; at most {MAX_PAIRS} per request")));
    }
    let f = tokio::task::spawn_blocking(move || {
        // One triple is every row: a stride of 0 repeats it.
        let rows = |d, k| Rows { data: d, stride: if k == 1 { 0 } else { 3 }, offset: 0 };
        let mut f = vec![0f32; 3 * n];
        eval_rows(&m, rows(&wi[..], ni), rows(&wo[..], no), req.cosine, &mut f).map(|()| f)
    })
    .await
    .map_err(|e| ApiError { status: StatusCode::INTERNAL_SERVER_ERROR, ..ApiError::bad("", e.to_string()) })?
    .map_err(|e| {
        let field = if e.input == 0 { "wi" } else { "wo" };
        let [x, y, z] = e.value;
        ApiError::bad(field, format!("direction {} ({x}, {y}, {z}) {}", e.row, e.error))
    })?;
    // Serialised from f32 (the shortest text that reads back as the same f32), not through f64.
    #[derive(serde::Serialize)]
    struct Values {
        n: usize,
        f: Vec<f32>,
    }
    Ok(axum::Json(Values { n, f }).into_response())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AlbedoRequest {
    #[serde(default)]
    material: Value,
    theta_o: Vec<f64>,
    #[serde(default)]
    phi_o: f64,
    #[serde(default = "default_samples")]
    samples: usize,
    #[serde(default)]
    seed: u64,
}

fn default_samples() -> usize {
    lobes::albedo::DEFAULT_SAMPLES
}

pub async fn albedo(Shared(state): Shared<Arc<State>>, Body(bytes): Body) -> ApiResult {
    let req: AlbedoRequest = body(&bytes)?;
    let m = material(&state, &req.material)?;
    if req.theta_o.is_empty() || req.theta_o.len() > MAX_ALBEDO_ANGLES {
        return Err(ApiError::bad("theta_o", format!("{} angles; give 1 to {MAX_ALBEDO_ANGLES}", req.theta_o.len())));
    }
    if let Some((i, t)) = req.theta_o.iter().enumerate().find(|(_, t)| !(0.0..=90.0).contains(*t)) {
        return Err(ApiError::bad(&format!("theta_o[{i}]"), format!("{t}: allowed 0 to 90 (degrees)")));
    }
    if !req.phi_o.is_finite() || !(-360.0..=360.0).contains(&req.phi_o) {
        return Err(ApiError::bad("phi_o", format!("{}: allowed -360 to 360 (degrees)", req.phi_o)));
    }
    if !(1..=MAX_ALBEDO_SAMPLES).contains(&req.samples) || req.samples * req.theta_o.len() > MAX_ALBEDO_TOTAL {
        return Err(ApiError::bad(
            "samples",
            format!("{}: allowed 1 to {MAX_ALBEDO_SAMPLES} per angle and {MAX_ALBEDO_TOTAL} in all", req.samples),
        ));
    }
    let thetas = req.theta_o.clone();
    let out = tokio::task::spawn_blocking(move || {
        thetas.iter().map(|&t| lobes::albedo::albedo_at(&m, t, req.phi_o, req.samples, req.seed)).collect::<Vec<_>>()
    })
    .await
    .map_err(|e| ApiError { status: StatusCode::INTERNAL_SERVER_ERROR, ..ApiError::bad("", e.to_string()) })?;
    #[derive(serde::Serialize)]
    struct Curve {
        theta_o: Vec<f64>,
        phi_o: f64,
        samples: usize,
        seed: u64,
        mean: Vec<[f32; 3]>,
        stderr: Vec<[f32; 3]>,
    }
    let curve = Curve {
        theta_o: req.theta_o,
        phi_o: req.phi_o,
        samples: req.samples,
        seed: req.seed,
        mean: out.iter().map(|a| a.mean.to_array()).collect(),
        stderr: out.iter().map(|a| a.stderr.to_array()).collect(),
    };
    Ok(axum::Json(curve).into_response())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GlslRequest {
    #[serde(default)]
    material: Value,
    #[serde(default = "default_target")]
    target: String,
}

fn default_target() -> String {
    "gles300".into()
}

pub async fn glsl(Shared(state): Shared<Arc<State>>, Body(bytes): Body) -> ApiResult {
    let req: GlslRequest = body(&bytes)?;
    let m = material(&state, &req.material)?;
    let target: lobes::glsl::Target = req.target.parse().map_err(|e: String| ApiError::bad("target", e))?;
    lobes::glsl::check(&m).map_err(|e| ApiError::bad("material", format!("cannot be drawn in GLSL: {e}")))?;
    let uniforms: Vec<Value> = lobes::glsl::uniforms(&m)
        .into_iter()
        .map(|u| json!({ "name": u.name, "type": u.glsl_type, "value": u.value }))
        .collect();
    ok(json!({
        "target": target.name(),
        "source": lobes::glsl::fragment_shader(&m, target),
        "library": lobes::glsl::fragment_library(&m, target),
        "library_fast": lobes::glsl::fragment_library_fast(&m, target),
        "uniforms": uniforms,
    }))
}

pub async fn environment(Shared(state): Shared<Arc<State>>) -> ApiResult {
    let e = &state.environment;
    ok(json!({
        "name": e.origin(),
        "width": e.width(),
        "height": e.height(),
        "rotation_deg": e.rotation_deg(),
        "scale": e.scale(),
        "glsl": lobes::glsl::ENVIRONMENT,
    }))
}

/// The studio environment's sampling tables ([`lobes::envmap::EnvMap::sampling_tables`]) as one
/// array of little-endian `f32`: the `width x height` texel records (r, g, b, q), then the
/// `height - 1` row alias entries, then the `width x (height - 1)` patch alias entries, each entry
/// (keep threshold, alias index), the index as a float (exact: it is below 2^24).
pub async fn environment_tables(Shared(state): Shared<Arc<State>>) -> Response {
    let (texels, rows, patches) = state.environment.sampling_tables();
    let mut out = Vec::with_capacity(4 * (texels.len() * 4 + 2 * (rows.len() + patches.len())));
    for x in texels.iter().flatten() {
        out.extend_from_slice(&x.to_le_bytes());
    }
    for (threshold, alias) in rows.iter().chain(&patches) {
        out.extend_from_slice(&threshold.to_le_bytes());
        out.extend_from_slice(&(*alias as f32).to_le_bytes());
    }
    ([(axum::http::header::CONTENT_TYPE, "application/octet-stream")], out).into_response()
}

pub async fn meshes(Shared(state): Shared<Arc<State>>) -> ApiResult {
    let list: Vec<Value> = state
        .meshes
        .iter()
        .map(|m| {
            json!({
                "name": m.name,
                "file": m.file,
                "triangles": m.triangles(),
                "centre": m.centre.to_array(),
                "radius": m.radius,
                "tangent": match m.tangent {
                    crate::meshes::Tangent::Mikktspace => "mikktspace",
                    crate::meshes::Tangent::AxisX => "axis +x",
                },
            })
        })
        .collect();
    ok(Value::Array(list))
}

/// A shipped mesh's triangles, placed in the unit ball, as one array of little-endian `f32`:
/// per triangle three corners, per corner position, normal and tangent (world space), nine
/// floats ([`crate::meshes::LitMesh`]).
pub async fn mesh(
    Shared(state): Shared<Arc<State>>,
    axum::extract::Path(name): axum::extract::Path<String>,
) -> ApiResult {
    let Some(m) = state.meshes.iter().find(|m| m.name == name) else {
        let names: Vec<&str> = state.meshes.iter().map(|m| m.name).collect();
        return Err(ApiError {
            status: StatusCode::NOT_FOUND,
            message: format!("no shipped mesh {name:?}; the meshes are {}", names.join(", ")),
            origin: "request".into(),
            field: "name".into(),
        });
    };
    let bytes: Vec<u8> = m.corners.iter().flat_map(|x| x.to_le_bytes()).collect();
    Ok(([(axum::http::header::CONTENT_TYPE, "application/octet-stream")], bytes).into_response())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FitRequest {
    data: Value,
    model: String,
    #[serde(default)]
    lobes: Option<usize>,
    /// Parameters held fixed, `{"key": value}` (a number, `[r, g, b]` or a word).
    #[serde(default)]
    fix: serde_json::Map<String, Value>,
    #[serde(default = "default_loss")]
    loss: String,
    #[serde(default = "default_starts")]
    starts: usize,
    #[serde(default = "default_pairs")]
    pairs: usize,
    #[serde(default = "default_seed")]
    seed: u64,
    #[serde(default = "default_albedo_weight")]
    albedo_weight: f64,
}

fn default_albedo_weight() -> f64 {
    lobes::fit::DEFAULT_ALBEDO_WEIGHT
}

fn default_loss() -> String {
    "cbrt".into()
}

fn default_starts() -> usize {
    lobes::fit::DEFAULT_STARTS
}

fn default_pairs() -> usize {
    lobes::fit::data::DEFAULT_PAIRS
}

fn default_seed() -> u64 {
    lobes::fit::FitOptions::default().seed
}

/// `lobes fit DATA --model MODEL ...`: the same data pairs, space, options and result.
pub async fn fit(Shared(state): Shared<Arc<State>>, Body(bytes): Body) -> ApiResult {
    use lobes::fit::{FitData, FitOptions, Loss, Space, SpaceOptions, lm};
    let req: FitRequest = body(&bytes)?;
    let data_material = material(&state, &req.data)?;
    if !(1..=MAX_FIT_STARTS).contains(&req.starts) {
        return Err(ApiError::bad("starts", format!("{}; allowed 1 to {MAX_FIT_STARTS}", req.starts)));
    }
    if !(1..=MAX_FIT_PAIRS).contains(&req.pairs) {
        return Err(ApiError::bad("pairs", format!("{}; allowed 1 to {MAX_FIT_PAIRS}", req.pairs)));
    }
    let loss = Loss::parse(&req.loss).map_err(|e| ApiError::bad("loss", e))?;
    lobes::fit::check_albedo_weight(req.albedo_weight).map_err(|e| ApiError::bad("albedo_weight", e))?;
    let fixes: Vec<(String, String)> = req
        .fix
        .iter()
        .map(|(k, v)| (k.clone(), if let Value::String(w) = v { w.clone() } else { v.to_string() }))
        .collect();
    let opts = FitOptions {
        loss,
        starts: req.starts,
        seed: req.seed,
        settings: lm::Settings::default(),
        albedo_weight: req.albedo_weight,
    };
    let data_name = match &req.data {
        Value::String(s) => s.clone(),
        _ => "the page's material".to_string(),
    };
    let out = tokio::task::spawn_blocking(move || {
        let data = FitData::from_material(&data_material, req.pairs, req.seed).map_err(|e| ApiError::bad("data", e))?;
        let space_opts = SpaceOptions { fixes, init: None, lobes: req.lobes, isotropic: data.isotropic };
        let space = Space::new(&req.model, &space_opts).map_err(|e| ApiError::bad("model", e))?;
        let result = lobes::fit::fit(&data, &space, &opts, &|_| true).map_err(|e| ApiError::bad("model", e))?;
        let header = lobes::fit::fit_header(&data_name, &data, &space, &opts, &result);
        Ok::<_, ApiError>((lobes::fit::fit_toml(&result, &header), header, result))
    })
    .await
    .map_err(|e| ApiError { status: StatusCode::INTERNAL_SERVER_ERROR, ..ApiError::bad("", e.to_string()) })??;
    let (toml_text, header, result) = out;
    let completed = lobes::material::complete_value(&result.value, "the fit")?;
    ok(json!({
        "material": completed,
        "toml": toml_text,
        "header": header,
        "loss": result.loss,
        "rms": result.rms,
        "objective": result.objective,
        "albedo_error": result.albedo_error.map(|e| e.to_array()),
        "seconds": result.seconds,
    }))
}
