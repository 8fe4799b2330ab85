//! numpy arrays in and out: directions of shape (..., 3) broadcast against each other, checked
//! (finite, non-zero, last axis 3) with errors naming the argument and index, and results
//! returned in the inputs' precision.

use lobes::batch::{SoaVec, unit_direction};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;

/// Directions per parallel task when checking and normalising input.
const CHUNK: usize = 1 << 14;

/// The floating-point type results are returned in: float32 when every array argument is
/// float32, float64 otherwise (float64 inputs, integers, lists).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Precision {
    F32,
    F64,
}

impl Precision {
    pub fn of(all: &[Precision]) -> Precision {
        if all.iter().all(|p| *p == Precision::F32) { Precision::F32 } else { Precision::F64 }
    }
}

/// An argument as a numpy array of real numbers, with its precision.
pub fn real_array<'py>(py: Python<'py>, x: &Bound<'py, PyAny>, name: &str) -> PyResult<(Bound<'py, PyAny>, Precision)> {
    let np = py.import("numpy")?;
    let a = np
        .call_method1("asarray", (x,))
        .map_err(|e| PyTypeError::new_err(format!("{name}: not an array of numbers ({e})")))?;
    let dtype = a.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    let size: usize = dtype.getattr("itemsize")?.extract()?;
    let precision = match (kind.as_str(), size) {
        ("f", 4) => Precision::F32,
        ("f" | "i" | "u", _) => Precision::F64,
        _ => {
            return Err(PyTypeError::new_err(format!(
                "{name} has dtype {}; expected real numbers (float32, float64 or integers)",
                dtype.str()?
            )));
        }
    };
    Ok((a, precision))
}

/// `x` as a float32 or float64 array (by its [`Precision`]) whose last axis has length 3 (a
/// direction or uniform triple per entry).
pub fn triples<'py>(py: Python<'py>, x: &Bound<'py, PyAny>, name: &str) -> PyResult<(Bound<'py, PyAny>, Precision)> {
    let (a, p) = real_array(py, x, name)?;
    let dtype = py.import("numpy")?.getattr(if p == Precision::F32 { "float32" } else { "float64" })?;
    let a = py.import("numpy")?.call_method1("asarray", (a, dtype))?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if shape.last() != Some(&3) {
        return Err(PyValueError::new_err(format!(
            "{name} has shape {}; its last axis must have length 3 (x, y, z)",
            shape_text(&shape)
        )));
    }
    Ok((a, p))
}

/// numpy's broadcast of `arrays`; an error names the arguments and their shapes.
pub fn broadcast<'py>(py: Python<'py>, arrays: &[(&Bound<'py, PyAny>, &str)]) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let np = py.import("numpy")?;
    let items: Vec<&Bound<PyAny>> = arrays.iter().map(|(a, _)| *a).collect();
    let out = np.getattr("broadcast_arrays")?.call1(pyo3::types::PyTuple::new(py, items)?).map_err(|_| {
        let parts: Vec<String> = arrays
            .iter()
            .map(|(a, n)| {
                let shape: Vec<usize> = a.getattr("shape").and_then(|s| s.extract()).unwrap_or_default();
                format!("{n} of shape {}", shape_text(&shape))
            })
            .collect();
        PyValueError::new_err(format!("{} do not broadcast against each other", parts.join(" and ")))
    })?;
    out.try_iter()?.collect()
}

/// The shape of `a`.
pub fn shape(a: &Bound<PyAny>) -> PyResult<Vec<usize>> {
    a.getattr("shape")?.extract()
}

/// The numbers of `a` as contiguous float64, row-major.
pub fn float64<'py>(py: Python<'py>, a: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let np = py.import("numpy")?;
    let c = np.getattr("ascontiguousarray")?.call1((a, np.getattr("float64")?))?;
    Ok(c.extract::<PyReadonlyArrayDyn<f64>>()?)
}

/// Python's `(2, 1)` form of a shape.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!("({})", s.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// The numpy index of entry `k` of an array of leading shape `lead` (row-major): `[2, 1]`, or
/// nothing for a single direction.
pub fn index_text(mut k: usize, lead: &[usize]) -> String {
    if lead.is_empty() {
        return String::new();
    }
    let mut idx = vec![0; lead.len()];
    for (d, n) in lead.iter().enumerate().rev() {
        idx[d] = k % n;
        k /= n;
    }
    format!("[{}]", idx.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "))
}

/// The directions of a broadcast (..., 3) array, normalised as `lobes eval --dirs` normalises
/// them ([`unit_direction`]), in parallel. A zero or non-finite direction is an error naming
/// `name` and its index (the first one in row-major order).
pub fn directions(py: Python, a: &Bound<PyAny>, name: &str) -> PyResult<SoaVec> {
    let lead = {
        let s = shape(a)?;
        s[..s.len() - 1].to_vec()
    };
    let data = float64(py, a)?;
    let flat = data.as_slice()?;
    let n = flat.len() / 3;
    let mut out = SoaVec::zeros(n);
    let bad = out
        .x
        .par_chunks_mut(CHUNK)
        .zip(out.y.par_chunks_mut(CHUNK))
        .zip(out.z.par_chunks_mut(CHUNK))
        .enumerate()
        .filter_map(|(c, ((x, y), z))| {
            for j in 0..x.len() {
                let k = c * CHUNK + j;
                let v = [flat[3 * k], flat[3 * k + 1], flat[3 * k + 2]];
                match unit_direction(v) {
                    Ok(d) => (x[j], y[j], z[j]) = (d.x, d.y, d.z),
                    Err(e) => return Some((k, v, e)),
                }
            }
            None
        })
        .min_by_key(|(k, _, _)| *k);
    match bad {
        Some((k, v, e)) => Err(PyValueError::new_err(format!("{name}{} = {v:?} {e}", index_text(k, &lead)))),
        None => Ok(out),
    }
}

/// Row-major numbers as an array of `shape` in `precision`.
pub fn to_array<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    shape: &[usize],
    precision: Precision,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = shape.to_vec();
    Ok(match precision {
        Precision::F64 => PyArray1::from_vec(py, values).reshape(shape)?.into_any(),
        Precision::F32 => {
            PyArray1::from_vec(py, values.into_iter().map(|v| v as f32).collect()).reshape(shape)?.into_any()
        }
    })
}

/// An RGB structure-of-arrays result as an array of shape `lead + (3,)` in `precision`.
pub fn rgb_array<'py>(
    py: Python<'py>,
    f: &SoaVec,
    lead: &[usize],
    precision: Precision,
) -> PyResult<Bound<'py, PyAny>> {
    let mut shape = lead.to_vec();
    shape.push(3);
    Ok(match precision {
        Precision::F32 => {
            let mut v = vec![0f32; 3 * f.len()];
            v.par_chunks_mut(3).enumerate().for_each(|(k, c)| c.copy_from_slice(&[f.x[k], f.y[k], f.z[k]]));
            PyArray1::from_vec(py, v).reshape(shape)?.into_any()
        }
        Precision::F64 => {
            let mut v = vec![0f64; 3 * f.len()];
            v.par_chunks_mut(3)
                .enumerate()
                .for_each(|(k, c)| c.copy_from_slice(&[f.x[k] as f64, f.y[k] as f64, f.z[k] as f64]));
            PyArray1::from_vec(py, v).reshape(shape)?.into_any()
        }
    })
}

/// A float32 or float64 table of directions, borrowed from numpy.
pub enum Table<'py> {
    F32(PyReadonlyArrayDyn<'py, f32>),
    F64(PyReadonlyArrayDyn<'py, f64>),
}

/// The directions of one argument of shape (..., 3) after broadcasting, as rows of a table
/// without a copy where numpy's layout allows: the array itself when it is C-contiguous, its
/// three numbers with row stride 0 when it is a single direction; otherwise a contiguous copy.
pub struct RowsArg<'py> {
    pub table: Table<'py>,
    pub stride: usize,
    /// The argument was one direction: errors name no index.
    pub single: bool,
}

/// `original` ([`triples`]' array) as broadcast to `broadcast`, as rows.
pub fn rows_arg<'py>(
    py: Python<'py>,
    original: &Bound<'py, PyAny>,
    broadcast: &Bound<'py, PyAny>,
) -> PyResult<RowsArg<'py>> {
    let np = py.import("numpy")?;
    let single = shape(original)? == [3];
    let contiguous: bool = broadcast.getattr("flags")?.getattr("c_contiguous")?.extract()?;
    let (source, stride) = if single {
        (np.call_method1("ascontiguousarray", (original,))?, 0)
    } else if contiguous {
        (broadcast.clone(), 3)
    } else {
        (np.call_method1("ascontiguousarray", (broadcast,))?, 3)
    };
    let table = match source.extract::<PyReadonlyArrayDyn<f32>>() {
        Ok(t) => Table::F32(t),
        Err(_) => Table::F64(source.extract::<PyReadonlyArrayDyn<f64>>()?),
    };
    Ok(RowsArg { table, stride, single })
}

/// The array a result of `shape` goes into: `out` when given (checked: a writeable, C-contiguous
/// numpy array of that shape and dtype), else a new one whose memory may be a freed result's
/// ([`crate::pool`]; the caller writes every element).
pub fn output<'py, T: crate::pool::Pooled>(
    py: Python<'py>,
    out: Option<&Bound<'py, PyAny>>,
    shape: &[usize],
) -> PyResult<Bound<'py, numpy::PyArrayDyn<T>>> {
    let Some(out) = out else { return crate::pool::array::<T>(py, shape) };
    let want = format!(
        "a writeable C-contiguous {} array of shape {}",
        std::any::type_name::<T>().replace("f32", "float32").replace("f64", "float64"),
        shape_text(shape)
    );
    let a = out.cast::<numpy::PyArrayDyn<T>>().map_err(|_| PyTypeError::new_err(format!("out must be {want}")))?;
    let flags = a.getattr("flags")?;
    let ok = numpy::PyUntypedArrayMethods::shape(a) == shape
        && flags.getattr("c_contiguous")?.extract::<bool>()?
        && flags.getattr("writeable")?.extract::<bool>()?;
    if !ok {
        let got: Vec<usize> = numpy::PyUntypedArrayMethods::shape(a).to_vec();
        return Err(PyValueError::new_err(format!("out must be {want}; found shape {}", shape_text(&got))));
    }
    Ok(a.clone())
}
