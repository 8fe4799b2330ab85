//! `lobes.Material`: a validated material, evaluated, sampled and measured over numpy arrays.

use crate::arrays::{self, Precision};
use crate::material_error;
use glam::Vec3;
use lobes::batch::{BadRow, Rows, SoaVec, ValueNumber, eval_rows};
use lobes::{Bsdf, Material};
use numpy::PyArrayMethods;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use rayon::prelude::*;
use serde_json::Value;

/// A material: one model of lobes with its parameters, validated against the model's parameter
/// table. Immutable, so it may be shared between threads; pickles by value.
#[pyclass(frozen, module = "lobes", name = "Material")]
pub struct PyMaterial {
    pub material: Material,
    /// The completed table ([`lobes::material::complete_value`]): what `params`, equality,
    /// hashing and pickling use.
    spec: Value,
    /// `spec` as compact JSON.
    json: String,
    /// What equality and hashing compare: `spec` with every number rounded to f32, as the
    /// models hold them, so that 0.05 and float32(0.05) are the same material.
    key: String,
}

/// `v` with every number rounded to f32.
fn f32_rounded(v: &Value) -> Value {
    match v {
        Value::Number(n) => float_value(n.as_f64().map_or(f64::NAN, |x| x as f32 as f64)),
        Value::Array(a) => Value::Array(a.iter().map(f32_rounded).collect()),
        Value::Object(m) => Value::Object(m.iter().map(|(k, x)| (k.clone(), f32_rounded(x))).collect()),
        other => other.clone(),
    }
}

/// A Python value (dict, list, tuple, str, int, float, bool, None, numpy scalar or array) as
/// JSON. Non-finite floats become the strings "NaN" / "inf" / "-inf", which the material reader
/// reports as not finite (as for TOML).
pub fn to_value(o: &Bound<PyAny>, at: &str) -> PyResult<Value> {
    if o.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = o.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if let Ok(i) = o.cast::<PyInt>() {
        return Ok(match i.extract::<i64>() {
            Ok(i) => Value::from(i),
            Err(_) => float_value(i.extract::<f64>()?),
        });
    }
    if let Ok(s) = o.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = o.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "{}: keys are strings, found {}",
                    where_(at),
                    k.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?;
            let path = if at.is_empty() { key.clone() } else { format!("{at}.{key}") };
            map.insert(key, to_value(&v, &path)?);
        }
        return Ok(Value::Object(map));
    }
    if o.cast::<PyList>().is_ok() || o.cast::<PyTuple>().is_ok() {
        let items: PyResult<Vec<Value>> =
            o.try_iter()?.enumerate().map(|(i, v)| to_value(&v?, &format!("{at}[{i}]"))).collect();
        return Ok(Value::Array(items?));
    }
    if o.cast::<PyFloat>().is_ok() || o.hasattr("__float__")? && !o.hasattr("tolist")? {
        return Ok(float_value(o.extract::<f64>()?));
    }
    if o.hasattr("tolist")? {
        // A numpy array or scalar: its Python form.
        return to_value(&o.call_method0("tolist")?, at);
    }
    Err(PyTypeError::new_err(format!(
        "{}: expected a number, string, list or dict, found {}",
        where_(at),
        o.get_type().name()?
    )))
}

fn where_(at: &str) -> String {
    if at.is_empty() { "the material".into() } else { format!("`{at}`") }
}

fn float_value(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or_else(|| Value::String(format!("{x}")), Value::Number)
}

/// JSON as Python objects (through the `json` module, so dicts keep their order).
pub fn to_python<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

impl PyMaterial {
    /// The completed material table.
    pub fn to_dict_value(&self) -> Value {
        self.spec.clone()
    }

    pub fn from_value(v: &Value, origin: &str) -> PyResult<PyMaterial> {
        let material = Material::from_value(v, origin).map_err(material_error)?;
        let spec = lobes::material::complete_value(v, origin).map_err(material_error)?;
        Ok(PyMaterial { material, json: spec.to_string(), key: f32_rounded(&spec).to_string(), spec })
    }

    /// A material from what Python code passes: a Material, a dict, a str (preset or model name,
    /// path, JSON or TOML text) or an os.PathLike.
    pub fn from_spec(spec: &Bound<PyAny>) -> PyResult<PyMaterial> {
        if let Ok(m) = spec.cast::<PyMaterial>() {
            let m = m.get();
            return Ok(PyMaterial {
                material: m.material.clone(),
                spec: m.spec.clone(),
                json: m.json.clone(),
                key: m.key.clone(),
            });
        }
        if spec.cast::<PyDict>().is_ok() {
            return PyMaterial::from_value(&to_value(spec, "")?, "material dict");
        }
        let text: String = if let Ok(s) = spec.cast::<PyString>() {
            s.extract::<String>()?
        } else if spec.hasattr("__fspath__")? {
            spec.py().import("os")?.call_method1("fspath", (spec,))?.extract()?
        } else {
            return Err(PyTypeError::new_err(format!(
                "a material is a preset or model name, a path, JSON or TOML text, a dict or a lobes.Material; found {}",
                spec.get_type().name()?
            )));
        };
        let (v, origin) = lobes::source_value(&text).map_err(material_error)?;
        PyMaterial::from_value(&v, &origin)
    }
}

/// Whether `v` is a valid number of samples (1 to `max`).
fn check_count(name: &str, n: usize, max: usize) -> PyResult<()> {
    if !(1..=max).contains(&n) {
        return Err(PyValueError::new_err(format!("{name} = {n}: allowed 1 to {max}")));
    }
    Ok(())
}

/// Samples as (wi (..., 3), weight (..., 3), pdf (...)); a lost sample is zeros.
fn sample_arrays<'py>(
    py: Python<'py>,
    samples: &[Option<lobes::bsdf::Sample>],
    lead: &[usize],
    precision: Precision,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let wi: Vec<Vec3> = samples.iter().map(|s| s.map_or(Vec3::ZERO, |s| s.wi)).collect();
    let weight: Vec<Vec3> = samples.iter().map(|s| s.map_or(Vec3::ZERO, |s| s.weight)).collect();
    let pdf: Vec<f64> = samples.iter().map(|s| s.map_or(0.0, |s| s.pdf as f64)).collect();
    Ok((
        arrays::rgb_array(py, &SoaVec::from_vecs(&wi), lead, precision)?,
        arrays::rgb_array(py, &SoaVec::from_vecs(&weight), lead, precision)?,
        arrays::to_array(py, pdf, lead, precision)?,
    ))
}

#[pymethods]
impl PyMaterial {
    /// Material(spec): spec is a preset name (`"brushed_aluminium"`), a model name (the model at
    /// its defaults, `"ward"`), a path to a .toml / .json material or a measured file (.bsdf,
    /// .binary, samples .npy / .csv), JSON or TOML text, a dict such as
    /// `{"model": "ward", "alpha_x": 0.05}`, or another Material. Raises lobes.MaterialError
    /// (a ValueError) naming the field and its allowed range when the material is wrong.
    #[new]
    fn new(spec: &Bound<PyAny>) -> PyResult<PyMaterial> {
        PyMaterial::from_spec(spec)
    }

    /// The model's name (`"ward"`, `"cook_torrance"`, ...).
    #[getter]
    fn model(&self) -> String {
        self.material.info().name.to_string()
    }

    /// The parameters, validated, with the defaults of those not given filled in (a new dict).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut v = self.spec.clone();
        v.as_object_mut().expect("a completed material is a table").remove("model");
        to_python(py, &v)
    }

    /// The material as a dict: `model` and every parameter (`Material(m.to_dict()) == m`).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.spec)
    }

    /// The material as JSON text (what `lobes eval` and material files accept).
    fn to_json(&self) -> String {
        self.json.clone()
    }

    /// What `lobes info` prints: model and citation, reciprocity, and for measured data the
    /// file's own description.
    fn info(&self) -> Vec<(String, String)> {
        self.material.info_lines()
    }

    /// Whether f is unchanged by rotations about the normal (decided numerically, as `lobes
    /// albedo` and `lobes fit` decide it).
    #[getter]
    fn isotropic(&self) -> bool {
        lobes::albedo::is_isotropic(&self.material)
    }

    fn __repr__(&self) -> String {
        format!("lobes.Material({})", self.json)
    }

    fn __eq__(&self, other: &Bound<PyAny>) -> bool {
        other.cast::<PyMaterial>().is_ok_and(|o| o.get().key == self.key)
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.key.hash(&mut h);
        h.finish()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        Ok((slf.get_type().into_any(), (slf.get().json.clone(),)))
    }

    /// f(wi, wo) per RGB channel (f cos(theta_i) with cosine=True), for directions of shape
    /// (..., 3) that broadcast against each other, in the local frame (z = normal, x = tangent).
    /// Directions need not be unit length. Returns shape (..., 3): float32 when both inputs are
    /// float32, float64 otherwise; `out`, a C-contiguous array of that shape and dtype, receives
    /// the result instead of a new array (and is returned). Runs the batch SIMD evaluator with the
    /// GIL released.
    #[pyo3(signature = (wi, wo, cosine = false, out = None))]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        wi: &Bound<'py, PyAny>,
        wo: &Bound<'py, PyAny>,
        cosine: bool,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (wi, pi) = arrays::triples(py, wi, "wi")?;
        let (wo, po) = arrays::triples(py, wo, "wo")?;
        let b = arrays::broadcast(py, &[(&wi, "wi"), (&wo, "wo")])?;
        let mut shape = arrays::shape(&b[0])?;
        let lead = shape[..shape.len() - 1].to_vec();
        let (a, c) = (arrays::rows_arg(py, &wi, &b[0])?, arrays::rows_arg(py, &wo, &b[1])?);
        let bad = |e: BadRow| {
            let (name, arg) = if e.input == 0 { ("wi", &a) } else { ("wo", &c) };
            let at = if arg.single { String::new() } else { arrays::index_text(e.row, &lead) };
            PyValueError::new_err(format!("{name}{at} = {:?} {}", e.value, e.error))
        };
        shape.truncate(lead.len());
        shape.push(3);
        let m = &self.material;
        let (x, y) = ((Numbers::of(&a.table), a.stride), (Numbers::of(&c.table), c.stride));
        /// Evaluates into `out` (or a new array) of element type `O` without the GIL.
        fn eval_into<'py, O: crate::pool::Pooled + From<f32>>(
            py: Python<'py>,
            out: Option<&Bound<'py, PyAny>>,
            shape: &[usize],
            run: impl FnOnce(&mut [O]) -> Result<(), BadRow> + Send,
            bad: impl FnOnce(BadRow) -> PyErr,
        ) -> PyResult<Bound<'py, PyAny>> {
            let out = arrays::output::<O>(py, out, shape)?;
            let mut w = out.readwrite();
            let o = w.as_slice_mut()?;
            py.detach(|| run(o)).map_err(bad)?;
            drop(w);
            Ok(out.into_any())
        }
        match Precision::of(&[pi, po]) {
            Precision::F32 => eval_into::<f32>(py, out, &shape, |o| eval_rows_of(m, x, y, cosine, o), bad),
            Precision::F64 => eval_into::<f64>(py, out, &shape, |o| eval_rows_of(m, x, y, cosine, o), bad),
        }
    }

    /// The sampling density pdf(wo, wi) in 1/sr for directions of shape (..., 3); returns
    /// shape (...).
    fn pdf<'py>(&self, py: Python<'py>, wo: &Bound<'py, PyAny>, wi: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (wo, po) = arrays::triples(py, wo, "wo")?;
        let (wi, pi) = arrays::triples(py, wi, "wi")?;
        let b = arrays::broadcast(py, &[(&wo, "wo"), (&wi, "wi")])?;
        let shape = arrays::shape(&b[0])?;
        let wo = arrays::directions(py, &b[0], "wo")?;
        let wi = arrays::directions(py, &b[1], "wi")?;
        let m = &self.material;
        let pdf: Vec<f64> =
            py.detach(|| (0..wo.len()).into_par_iter().map(|k| m.pdf(wo.get(k), wi.get(k)) as f64).collect());
        arrays::to_array(py, pdf, &shape[..shape.len() - 1], Precision::of(&[po, pi]))
    }

    /// Importance-samples incident directions for wo. Returns (wi, weight, pdf) with weight = f
    /// cos(theta_i) / pdf per channel; a lost sample (below the horizon) has all three zero.
    /// - n: wo is one direction (shape (3,)); n samples drawn with `seed` (those of `lobes
    ///   sample`), shapes (n, 3), (n, 3), (n,).
    /// - u: random numbers in [0, 1) of shape (..., 3), broadcast against wo (..., 3).
    /// - neither: one sample per direction of wo (..., 3), drawn with `seed`.
    #[pyo3(signature = (wo, n = None, u = None, seed = 0))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        wo: &Bound<'py, PyAny>,
        n: Option<usize>,
        u: Option<&Bound<'py, PyAny>>,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (wo, p) = arrays::triples(py, wo, "wo")?;
        let m = &self.material;
        match (n, u) {
            (Some(_), Some(_)) => Err(PyValueError::new_err("give n or u, not both")),
            (Some(n), None) => {
                check_count("n", n, lobes::sampling::MAX_DRAWS)?;
                if arrays::shape(&wo)? != [3] {
                    return Err(PyValueError::new_err(format!(
                        "with n, wo is one direction of shape (3,), found shape {}; pass u to sample many directions",
                        arrays::shape_text(&arrays::shape(&wo)?)
                    )));
                }
                let wo = arrays::directions(py, &wo, "wo")?.get(0);
                let s = py.detach(|| lobes::sampling::draw(m, wo, n, seed));
                sample_arrays(py, &s, &[n], p)
            }
            (None, Some(u)) => {
                let (u, pu) = arrays::triples(py, u, "u")?;
                let b = arrays::broadcast(py, &[(&wo, "wo"), (&u, "u")])?;
                let shape = arrays::shape(&b[0])?;
                let wo = arrays::directions(py, &b[0], "wo")?;
                let u = arrays::float64(py, &b[1])?.as_slice()?.to_vec();
                if let Some(k) = u.iter().position(|x| !(0.0..1.0).contains(x)) {
                    return Err(PyValueError::new_err(format!(
                        "u{} = {} is outside [0, 1)",
                        arrays::index_text(k / 3, &shape[..shape.len() - 1]),
                        u[k]
                    )));
                }
                let s: Vec<_> = py.detach(|| {
                    (0..wo.len())
                        .into_par_iter()
                        .map(|k| m.sample(wo.get(k), [u[3 * k] as f32, u[3 * k + 1] as f32, u[3 * k + 2] as f32]))
                        .collect()
                });
                sample_arrays(py, &s, &shape[..shape.len() - 1], Precision::of(&[p, pu]))
            }
            (None, None) => {
                let shape = arrays::shape(&wo)?;
                let wo = arrays::directions(py, &wo, "wo")?;
                let s: Vec<_> = py.detach(|| {
                    (0..wo.len())
                        .into_par_iter()
                        .map(|k| {
                            let mut rng = lobes::rng::Rng::stream(seed, k as u64);
                            m.sample(wo.get(k), [rng.uniform(), rng.uniform(), rng.uniform()])
                        })
                        .collect()
                });
                sample_arrays(py, &s, &shape[..shape.len() - 1], p)
            }
        }
    }

    /// Directional albedo E = integral of f cos(theta_i) over the hemisphere, by importance
    /// sampling, at outgoing polar angles theta_o and azimuths phi_o in degrees (phi from the
    /// tangent toward the bitangent), broadcast against each other. Returns (E, stderr), each of
    /// shape (..., 3) in float64: the numbers `lobes albedo` prints for the same seed.
    #[pyo3(signature = (theta_o, phi_o = None, samples = lobes::albedo::DEFAULT_SAMPLES, seed = 0))]
    fn albedo<'py>(
        &self,
        py: Python<'py>,
        theta_o: &Bound<'py, PyAny>,
        phi_o: Option<&Bound<'py, PyAny>>,
        samples: usize,
        seed: u64,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        check_count("samples", samples, lobes::albedo::MAX_SAMPLES)?;
        let (t, _) = arrays::real_array(py, theta_o, "theta_o")?;
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        let (p, _) = arrays::real_array(py, phi_o.unwrap_or(&zero), "phi_o")?;
        let b = arrays::broadcast(py, &[(&t, "theta_o"), (&p, "phi_o")])?;
        let shape = arrays::shape(&b[0])?;
        let ts = arrays::float64(py, &b[0])?.as_slice()?.to_vec();
        let ps = arrays::float64(py, &b[1])?.as_slice()?.to_vec();
        if let Some(k) = ts.iter().position(|t| !(0.0..=90.0).contains(t)) {
            let at = arrays::index_text(k, &shape);
            return Err(PyValueError::new_err(format!("theta_o{at} = {}: allowed 0 to 90 degrees", ts[k])));
        }
        if let Some(k) = ps.iter().position(|p| !p.is_finite()) {
            let at = arrays::index_text(k, &shape);
            return Err(PyValueError::new_err(format!("phi_o{at} = {} is not a finite angle in degrees", ps[k])));
        }
        let m = &self.material;
        let e: Vec<lobes::albedo::Albedo> =
            py.detach(|| ts.iter().zip(&ps).map(|(&t, &p)| lobes::albedo::albedo_at(m, t, p, samples, seed)).collect());
        let mean = SoaVec::from_vecs(&e.iter().map(|a| a.mean).collect::<Vec<_>>());
        let err = SoaVec::from_vecs(&e.iter().map(|a| a.stderr).collect::<Vec<_>>());
        Ok((
            arrays::rgb_array(py, &mean, &shape, Precision::F64)?,
            arrays::rgb_array(py, &err, &shape, Precision::F64)?,
        ))
    }
}

/// The numbers of a table of directions, borrowed from numpy (plain slices cross into the code
/// that runs without the GIL).
#[derive(Clone, Copy)]
enum Numbers<'a> {
    F32(&'a [f32]),
    F64(&'a [f64]),
}

impl<'a> Numbers<'a> {
    fn of(t: &'a arrays::Table) -> Numbers<'a> {
        let contiguous = "rows_arg makes every table contiguous";
        match t {
            arrays::Table::F32(a) => Numbers::F32(a.as_slice().expect(contiguous)),
            arrays::Table::F64(a) => Numbers::F64(a.as_slice().expect(contiguous)),
        }
    }
}

/// [`eval_rows`] over two tables of whichever float types they hold (row strides `si`, `so`) into
/// `out` (RGB interleaved).
fn eval_rows_of<O: ValueNumber>(
    m: &Material,
    (wi, si): (Numbers, usize),
    (wo, so): (Numbers, usize),
    cosine: bool,
    out: &mut [O],
) -> Result<(), BadRow> {
    use Numbers::{F32, F64};
    match (wi, wo) {
        (F32(a), F32(b)) => {
            eval_rows(m, Rows { data: a, stride: si, offset: 0 }, Rows { data: b, stride: so, offset: 0 }, cosine, out)
        }
        (F32(a), F64(b)) => {
            eval_rows(m, Rows { data: a, stride: si, offset: 0 }, Rows { data: b, stride: so, offset: 0 }, cosine, out)
        }
        (F64(a), F32(b)) => {
            eval_rows(m, Rows { data: a, stride: si, offset: 0 }, Rows { data: b, stride: so, offset: 0 }, cosine, out)
        }
        (F64(a), F64(b)) => {
            eval_rows(m, Rows { data: a, stride: si, offset: 0 }, Rows { data: b, stride: so, offset: 0 }, cosine, out)
        }
    }
}

/// A material argument: a Material or anything `Material(...)` accepts.
pub fn material_arg(spec: &Bound<PyAny>) -> PyResult<Material> {
    match spec.cast::<PyMaterial>() {
        Ok(m) => Ok(m.get().material.clone()),
        Err(_) => Ok(PyMaterial::from_spec(spec)?.material),
    }
}
