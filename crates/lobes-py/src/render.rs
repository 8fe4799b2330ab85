//! `lobes.render`: a scene to a linear float32 image, on a worker thread while the calling
//! thread waits without the GIL, reports progress and watches for Ctrl-C.

use crate::SceneError;
use crate::material::to_value;
use lobes_render::sampler::Sampler;
use lobes_render::scene::{MAX_SPP, Scene};
use lobes_render::{render as cpu, scene_file};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// How often the waiting thread wakes to report progress and check for Ctrl-C: short enough that
/// an interrupt feels immediate, long enough to cost nothing.
const POLL: Duration = Duration::from_millis(20);

fn scene_error(e: impl std::fmt::Display) -> PyErr {
    SceneError::new_err(e.to_string())
}

/// The scene from a path (str or os.PathLike naming an existing file or ending in .toml), TOML
/// text, or a dict of the same tables (relative paths then resolve against the working
/// directory).
fn load(py: Python, scene: &Bound<PyAny>) -> PyResult<Scene> {
    if scene.cast::<PyDict>().is_ok() {
        let v = to_value(scene, "")?;
        let t: toml::Value = toml::Value::try_from(&v).map_err(|e| scene_error(format!("scene dict: {e}")))?;
        let text = toml::to_string(&t).map_err(|e| scene_error(format!("scene dict: {e}")))?;
        return scene_file::from_str(&text, "scene dict", Path::new(".")).map_err(scene_error);
    }
    let text: String = if let Ok(s) = scene.cast::<PyString>() {
        s.extract::<String>()?
    } else if scene.hasattr("__fspath__")? {
        py.import("os")?.call_method1("fspath", (scene,))?.extract()?
    } else {
        return Err(PyTypeError::new_err(format!(
            "a scene is a path, TOML text or a dict; found {}",
            scene.get_type().name()?
        )));
    };
    let path = Path::new(&text);
    if text.trim_end().ends_with(".toml") && !text.contains('\n') || path.is_file() {
        scene_file::load(path).map_err(scene_error)
    } else {
        scene_file::from_str(&text, "scene text", Path::new(".")).map_err(scene_error)
    }
}

/// Renders `scene` (a path, TOML text or dict) and returns the linear RGB image as a numpy array
/// of shape (height, width, 3), float32. spp, seed and sampler ("sobol" or "independent")
/// override the scene's; threads sets the worker count (default: one per core);
/// progress(done_rows, total_rows) is called on the calling thread as rows finish. Ctrl-C stops
/// the render and raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (scene, spp = None, seed = None, threads = None, progress = None, sampler = None))]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    spp: Option<u32>,
    seed: Option<u64>,
    threads: Option<usize>,
    progress: Option<&Bound<'py, PyAny>>,
    sampler: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut scene = load(py, scene)?;
    if let Some(spp) = spp {
        if !(1..=MAX_SPP).contains(&spp) {
            return Err(PyValueError::new_err(format!("spp = {spp}: allowed 1 to {MAX_SPP}")));
        }
        scene.spp = spp;
    }
    if let Some(seed) = seed {
        scene.seed = seed;
    }
    if let Some(name) = sampler {
        scene.sampler = Sampler::from_name(name).ok_or_else(|| {
            PyValueError::new_err(format!("sampler = {name:?}: allowed {}", Sampler::NAMES.join(", ")))
        })?;
    }
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if !(1..=4096).contains(&n) {
            return Err(PyValueError::new_err(format!("threads = {n}: allowed 1 to 4096")));
        }
        pool = pool.num_threads(n);
    }
    let pool = pool.build().map_err(|e| PyValueError::new_err(format!("cannot start the worker threads: {e}")))?;
    if let Some(p) = progress
        && !p.is_callable()
    {
        return Err(PyTypeError::new_err("progress is a callable progress(done_rows, total_rows)"));
    }
    let total = scene.film.height as u64;
    let (cancel, done) = (AtomicBool::new(false), AtomicU64::new(0));
    let (scene, cancel, done) = (&scene, &cancel, &done);
    let rendered = std::thread::scope(|s| -> PyResult<cpu::Rendered> {
        let worker =
            s.spawn(move || pool.install(|| cpu::render(scene, &|d, _| done.store(d, Ordering::Relaxed), cancel)));
        let mut reported = u64::MAX;
        let stop = |e: PyErr| {
            cancel.store(true, Ordering::Relaxed);
            e
        };
        loop {
            let finished = py.detach(|| {
                std::thread::sleep(POLL);
                worker.is_finished()
            });
            py.check_signals().map_err(stop)?;
            let d = done.load(Ordering::Relaxed);
            if let Some(p) = progress
                && (d != reported || finished)
            {
                p.call1((d, total)).map_err(stop)?;
                reported = d;
            }
            if finished {
                break;
            }
        }
        Ok(worker.join().expect("the render thread does not panic"))
    })?;
    let img = rendered.image;
    let flat: Vec<f32> = img.pixels.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    Ok(PyArray1::from_vec(py, flat).reshape([img.height as usize, img.width as usize, 3])?.into_any())
}
