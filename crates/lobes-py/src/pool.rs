//! Result arrays whose memory is reused between calls.
//!
//! A new numpy array of tens of megabytes comes from fresh pages of the operating system, which
//! the kernel faults in and zeroes on the first write. For `m.eval` on 2^22 pairs that was about
//! a third of the call (the whole call ran at 350 M evals/s, the same call with `out=` at 540).
//! Arrays made here hold their buffer in a Python object of this module; when Python frees the
//! array, the buffer goes to a small process-wide cache, and the next result of a like size
//! takes it back, already mapped. Dr.Jit's allocator does the same for Mitsuba.
//!
//! Written here because numpy's allocator hooks (`PyDataMem_SetHandler`) are not part of the
//! stable ABI the abi3 wheel is built against, and rust-numpy exposes no allocator.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{Element, PyArrayDyn};
use pyo3::prelude::*;
use std::sync::Mutex;

/// Buffers smaller than this are not kept: malloc reuses small freed blocks itself, from memory
/// that is already mapped.
const MIN_BYTES: usize = 1 << 20;

/// The most the cache holds, in bytes; beyond it the largest buffers are freed.
const MAX_BYTES: usize = 1 << 29;

/// A result's buffer is taken from a cached one at most this many times its size, so that a
/// small result does not hold on to a large buffer.
const MAX_WASTE: usize = 2;

/// The number types results come in, each with its cache of free buffers.
pub trait Pooled: Element + Copy + Default + Send + 'static {
    fn cache() -> &'static Mutex<Vec<Vec<Self>>>;
    fn wrap(a: ArrayD<Self>) -> Buffer;
    /// The array of a buffer [`Pooled::wrap`] made.
    fn unwrap(b: &Buffer) -> Option<&ArrayD<Self>>;
}

static F32_CACHE: Mutex<Vec<Vec<f32>>> = Mutex::new(Vec::new());
static F64_CACHE: Mutex<Vec<Vec<f64>>> = Mutex::new(Vec::new());

impl Pooled for f32 {
    fn cache() -> &'static Mutex<Vec<Vec<f32>>> {
        &F32_CACHE
    }
    fn wrap(a: ArrayD<f32>) -> Buffer {
        Buffer::F32(a)
    }
    fn unwrap(b: &Buffer) -> Option<&ArrayD<f32>> {
        if let Buffer::F32(a) = b { Some(a) } else { None }
    }
}

impl Pooled for f64 {
    fn cache() -> &'static Mutex<Vec<Vec<f64>>> {
        &F64_CACHE
    }
    fn wrap(a: ArrayD<f64>) -> Buffer {
        Buffer::F64(a)
    }
    fn unwrap(b: &Buffer) -> Option<&ArrayD<f64>> {
        if let Buffer::F64(a) = b { Some(a) } else { None }
    }
}

/// The memory behind a result array.
pub enum Buffer {
    F32(ArrayD<f32>),
    F64(ArrayD<f64>),
}

/// The owner of a result array's memory (the array's `base`); on drop its buffer goes back to
/// the cache.
#[pyclass(frozen, module = "lobes", name = "_ResultBuffer")]
pub struct ResultBuffer {
    /// `None` only while it is dropped.
    data: Option<Buffer>,
}

impl Drop for ResultBuffer {
    fn drop(&mut self) {
        match self.data.take() {
            Some(Buffer::F32(a)) => give_back(a.into_raw_vec_and_offset().0),
            Some(Buffer::F64(a)) => give_back(a.into_raw_vec_and_offset().0),
            None => {}
        }
    }
}

/// Bytes held by `v`.
fn bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * size_of::<T>()
}

/// A buffer of `len` numbers: a cached one of a like size (its old contents, which the caller
/// overwrites), or a new zeroed one.
fn take<T: Pooled>(len: usize) -> Vec<T> {
    let want = len * size_of::<T>();
    if want >= MIN_BYTES {
        let mut cache = T::cache().lock().unwrap_or_else(|p| p.into_inner());
        let fits = |v: &Vec<T>| v.capacity() >= len && bytes(v) <= MAX_WASTE * want;
        if let Some(k) = (0..cache.len()).filter(|&k| fits(&cache[k])).min_by_key(|&k| cache[k].capacity()) {
            let mut v = cache.swap_remove(k);
            v.resize(len, T::default());
            return v;
        }
    }
    let v = vec![T::default(); len];
    if want >= MIN_BYTES {
        advise_huge_pages(&v);
    }
    v
}

/// Asks Linux to back the whole 2 MiB pages inside `v` with huge pages where it can (a hint:
/// `madvise` may refuse, and nothing changes then), as numpy does for its own large arrays.
/// Streaming through a result then takes one TLB entry per 2 MiB instead of 512: on 2^22 pairs
/// numpy's inputs ran at 513 M evals/s with huge pages and 467 without.
fn advise_huge_pages<T>(v: &[T]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let (start, end) = (v.as_ptr() as usize, v.as_ptr() as usize + size_of_val(v));
        let first = start.next_multiple_of(HUGE);
        if end > first + HUGE {
            let len = (end - first) / HUGE * HUGE;
            // SAFETY: the range lies inside `v`'s allocation, and MADV_HUGEPAGE changes how its
            // pages are backed, never their contents.
            unsafe { libc::madvise(first as *mut libc::c_void, len, libc::MADV_HUGEPAGE) };
        }
    }
}

/// Keeps `v` for a later result; each of the two caches holds at most half of [`MAX_BYTES`].
fn give_back<T: Pooled>(v: Vec<T>) {
    if bytes(&v) < MIN_BYTES {
        return;
    }
    let mut cache = T::cache().lock().unwrap_or_else(|p| p.into_inner());
    cache.push(v);
    while cache.iter().map(bytes).sum::<usize>() > MAX_BYTES / 2 {
        let largest = (0..cache.len()).max_by_key(|&k| cache[k].capacity()).expect("the cache is not empty");
        cache.swap_remove(largest);
    }
}

/// A writeable C-contiguous array of `shape` whose memory is a cached buffer where one fits.
/// Its contents are unspecified: the caller writes every element.
pub fn array<'py, T: Pooled>(py: Python<'py>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let len = shape.iter().product();
    let a = ArrayD::from_shape_vec(IxDyn(shape), take::<T>(len)).expect("the buffer has the shape's length");
    let owner = Bound::new(py, ResultBuffer { data: Some(T::wrap(a)) })?;
    let a = owner.get().data.as_ref().and_then(T::unwrap).expect("a new buffer holds its array");
    // SAFETY: the array's memory belongs to `owner`, which numpy keeps alive as the new array's
    // base; it is neither moved nor reallocated before `owner` is dropped (only its Drop takes it).
    Ok(unsafe { PyArrayDyn::borrow_from_array(a, owner.clone().into_any()) })
}
