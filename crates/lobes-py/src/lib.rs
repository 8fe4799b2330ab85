//! `lobes._lobes`: the Python extension module behind `import lobes` (the package in `python/`
//! adds progress bars and re-exports it). A thin front end: every function here converts numpy
//! arrays and Python values and calls the library functions the CLI calls, so that Python and
//! `lobes` give the same numbers (`tests/test_cli.py` checks it bit for bit).

mod arrays;
mod fit;
mod material;
mod pool;
mod render;

use material::{PyMaterial, material_arg, to_python};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    lobes,
    MaterialError,
    PyValueError,
    "A material that is wrong: the message names where it came from, the field and the allowed values. Attributes: origin, field, message."
);
create_exception!(
    lobes,
    SceneError,
    PyValueError,
    "A scene that is wrong: the message names the file, line, field and the allowed values."
);

/// A [`lobes::MaterialError`] as a `lobes.MaterialError` with `origin`, `field` and `message`.
pub fn material_error(e: lobes::MaterialError) -> PyErr {
    Python::attach(|py| {
        let err = MaterialError::new_err(e.to_string());
        let v = err.value(py);
        for (k, x) in [("origin", &e.origin), ("field", &e.field), ("message", &e.message)] {
            if let Err(e) = v.setattr(k, x) {
                return e;
            }
        }
        err
    })
}

/// Every model with its parameter table: {name: {"title", "citation", "reciprocal",
/// "not_reciprocal_because", "params": [{"name", "meaning", "kind", "min", "max", "default",
/// "required", "allowed", "only_when", and "choices" / "extensions" / "rows" by kind}]}}.
#[pyfunction]
fn models(py: Python) -> PyResult<Bound<PyAny>> {
    let map: serde_json::Map<String, serde_json::Value> =
        lobes::all_models().map(|m| (m.name.to_string(), m.to_json())).collect();
    to_python(py, &serde_json::Value::Object(map))
}

/// Every preset: {name: {"model", "source", "material": the completed material dict}}.
#[pyfunction]
fn presets(py: Python) -> PyResult<Bound<PyAny>> {
    let mut map = serde_json::Map::new();
    for p in lobes::presets::all() {
        let origin = format!("preset {:?}", p.name);
        let material = lobes::material::complete_value(&p.value, &origin).map_err(material_error)?;
        map.insert(
            p.name.clone(),
            serde_json::json!({ "model": p.value["model"], "source": p.source, "material": material }),
        );
    }
    to_python(py, &serde_json::Value::Object(map))
}

/// A self-contained GLSL fragment shader for the material (what `lobes export-glsl` writes);
/// target is gl330, gl450, gles300 (WebGL 2) or vulkan.
#[pyfunction]
#[pyo3(signature = (material, target = "gl330"))]
fn export_glsl(material: &Bound<PyAny>, target: &str) -> PyResult<String> {
    let m = material_arg(material)?;
    let target: lobes::glsl::Target = target.parse().map_err(PyValueError::new_err)?;
    lobes::glsl::check(&m)
        .map_err(|e| PyValueError::new_err(format!("this material cannot be exported to GLSL: {e}")))?;
    Ok(lobes::glsl::fragment_shader(&m, target))
}

#[pymodule]
fn _lobes(m: &Bound<PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MaterialError", m.py().get_type::<MaterialError>())?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("DEFAULT_ALBEDO_SAMPLES", lobes::albedo::DEFAULT_SAMPLES)?;
    m.add("DEFAULT_FIT_PAIRS", lobes::fit::data::DEFAULT_PAIRS)?;
    m.add("DEFAULT_ALBEDO_WEIGHT", lobes::fit::DEFAULT_ALBEDO_WEIGHT)?;
    m.add_class::<PyMaterial>()?;
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(export_glsl, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    Ok(())
}
