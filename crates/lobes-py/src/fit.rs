//! `lobes.fit`: a model fitted to measured data or another material ([`lobes::fit`], as `lobes
//! fit` runs it), returning the fitted Material and a report dict.

use crate::material::{PyMaterial, material_arg, to_python, to_value};
use lobes::fit::{self as fitting, FitData, FitOptions, Loss, Space, SpaceOptions, lm};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;

/// A `fix` dict's values as the `KEY=VALUE` text `lobes fit --fix` takes: words stay words,
/// numbers and triples become JSON.
fn fixes(fix: Option<&Bound<PyAny>>) -> PyResult<Vec<(String, String)>> {
    let Some(fix) = fix else { return Ok(Vec::new()) };
    let d = fix.cast::<PyDict>().map_err(|_| PyTypeError::new_err("fix is a dict {key: value}"))?;
    d.iter()
        .map(|(k, v)| {
            let key: String = k.extract().map_err(|_| PyTypeError::new_err("fix: keys are parameter names"))?;
            let value = match to_value(&v, &key)? {
                serde_json::Value::String(s) => s,
                other => other.to_string(),
            };
            Ok((key, value))
        })
        .collect()
}

/// Fits `model` to `data` (a measured file, a samples file, or any material) and returns
/// (Material, report). The options are those of `lobes fit`; progress(run, runs, iteration,
/// best_objective) is called after every iteration (the runs: the starts, then the polishing).
/// An exception it raises, or Ctrl-C, stops the fit.
#[pyfunction]
#[pyo3(signature = (data, model, *, lobes = None, fix = None, init = None, loss = "cbrt", seed = 1,
    starts = fitting::DEFAULT_STARTS, pairs = fitting::data::DEFAULT_PAIRS, max_iterations = None,
    albedo_weight = fitting::DEFAULT_ALBEDO_WEIGHT, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn fit<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
    model: &str,
    lobes: Option<usize>,
    fix: Option<&Bound<'py, PyAny>>,
    init: Option<&Bound<'py, PyAny>>,
    loss: &str,
    seed: u64,
    starts: usize,
    pairs: usize,
    max_iterations: Option<usize>,
    albedo_weight: f64,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<(PyMaterial, Bound<'py, PyAny>)> {
    let material = material_arg(data)?;
    let name = data.str()?.to_string();
    let opts = FitOptions {
        loss: Loss::parse(loss).map_err(PyValueError::new_err)?,
        starts,
        seed,
        settings: lm::Settings {
            max_iterations: max_iterations.unwrap_or(lm::Settings::default().max_iterations).max(1),
            ..lm::Settings::default()
        },
        albedo_weight,
    };
    fitting::check_albedo_weight(albedo_weight).map_err(|e| PyValueError::new_err(format!("albedo_weight {e}")))?;
    let init = match init {
        Some(i) => Some(PyMaterial::from_spec(i)?.to_dict_value()),
        None => None,
    };
    let fit_data =
        FitData::from_material(&material, pairs, seed).map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?;
    let space_opts = SpaceOptions { fixes: fixes(fix)?, init, lobes, isotropic: fit_data.isotropic };
    let space = Space::new(model, &space_opts).map_err(PyValueError::new_err)?;
    if let Some(p) = progress
        && !p.is_callable()
    {
        return Err(PyTypeError::new_err("progress is a callable progress(run, runs, iteration, best_objective)"));
    }
    // The first error a progress callback raised, or Ctrl-C (checked after every iteration, with
    // or without a callback): it stops the fit and is raised here.
    let failed: Mutex<Option<PyErr>> = Mutex::new(None);
    let progress = progress.map(|p| p.clone().unbind());
    let result = py.detach(|| {
        fitting::fit(&fit_data, &space, &opts, &|p| {
            Python::attach(|py| {
                let outcome = py.check_signals().and_then(|_| match &progress {
                    Some(cb) => cb.call1(py, (p.start, p.starts, p.iteration, p.best)).map(drop),
                    None => Ok(()),
                });
                match outcome {
                    Ok(()) => true,
                    Err(e) => {
                        failed.lock().expect("no thread panics holding the lock").get_or_insert(e);
                        false
                    }
                }
            })
        })
    });
    if let Some(e) = failed.into_inner().expect("no thread panicked holding the lock") {
        return Err(e);
    }
    let result = result.map_err(PyValueError::new_err)?;
    let header = fitting::fit_header(&name, &fit_data, &space, &opts, &result);
    let report = serde_json::json!({
        "model": model,
        "loss_name": opts.loss.name(),
        "loss": result.loss,
        "rms": result.rms,
        "start_loss": result.start_loss,
        "objective": result.objective,
        "start_objective": result.start_objective,
        "albedo_error": result.albedo_error.map(|e| e.to_array()),
        "albedo_weight": opts.albedo_weight,
        "best_start": result.best_start,
        "starts": result.starts.iter().map(|s| serde_json::json!({
            "start_loss": s.start_loss, "loss": s.loss, "start_objective": s.start_objective,
            "objective": s.objective, "iterations": s.iterations
        })).collect::<Vec<_>>(),
        "evaluations": result.evaluations,
        "seconds": result.seconds,
        "pairs": fit_data.wi.len(),
        "sampling": fit_data.sampling,
        "isotropic": fit_data.isotropic,
        "toml": fitting::fit_toml(&result, &header),
    });
    let fitted = PyMaterial::from_value(&result.value, &format!("fit of {model} to {name}"))?;
    Ok((fitted, to_python(py, &report)?))
}
