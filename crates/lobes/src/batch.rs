//! Parallel, vectorised batch evaluation: the path `lobes eval --dirs` and `lobes bench` use.
//!
//! Directions and results are structure-of-arrays `f32` (one slice per component), so the compiler
//! turns the per-pair loop into SIMD code: every model's `eval` is `#[inline(always)]` and uses
//! only arithmetic and the vectorisable functions of [`crate::math`]. The loop is compiled three
//! times (AVX-512, AVX2+FMA, baseline x86-64 or the target's default) and the widest one the CPU
//! supports is chosen at run time. Rayon splits the pairs into chunks across threads.

use crate::bsdf::{Bsdf, above};
use crate::material::Material;
use crate::models::cook_torrance::{CookTorrance, Distribution, Fresnel, Shadowing};
use crate::models::fakefur::HairLayer;
use crate::models::lafortune::{Lafortune, Lobe};
use crate::models::measured::Measured;
use crate::models::ward::{Ward, WardVariant};
use glam::Vec3;
use rayon::prelude::*;
use std::ops::Range;

/// Pairs per parallel task: large enough to amortise scheduling, small enough to balance.
const CHUNK: usize = 16 * 1024;

/// Three equally long component slices (x, y, z or r, g, b).
#[derive(Debug, Clone, Copy)]
pub struct Soa<'a> {
    pub x: &'a [f32],
    pub y: &'a [f32],
    pub z: &'a [f32],
}

/// Three equally long mutable component slices.
#[derive(Debug)]
pub struct SoaMut<'a> {
    pub x: &'a mut [f32],
    pub y: &'a mut [f32],
    pub z: &'a mut [f32],
}

impl<'a> SoaMut<'a> {
    /// The first `k` entries and the rest, as two views.
    ///
    /// # Panics
    /// If `k` is beyond the length.
    pub fn split_at(self, k: usize) -> (SoaMut<'a>, SoaMut<'a>) {
        let ((hx, tx), (hy, ty), (hz, tz)) = (self.x.split_at_mut(k), self.y.split_at_mut(k), self.z.split_at_mut(k));
        (SoaMut { x: hx, y: hy, z: hz }, SoaMut { x: tx, y: ty, z: tz })
    }
}

/// Owned structure-of-arrays storage.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SoaVec {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
}

impl SoaVec {
    pub fn zeros(n: usize) -> SoaVec {
        SoaVec { x: vec![0.0; n], y: vec![0.0; n], z: vec![0.0; n] }
    }
    pub fn from_vecs(v: &[Vec3]) -> SoaVec {
        SoaVec {
            x: v.iter().map(|v| v.x).collect(),
            y: v.iter().map(|v| v.y).collect(),
            z: v.iter().map(|v| v.z).collect(),
        }
    }
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Resizes every component to `n` (new entries are zero).
    pub fn resize(&mut self, n: usize) {
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            c.resize(n, 0.0);
        }
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }
    pub fn view(&self) -> Soa<'_> {
        Soa { x: &self.x, y: &self.y, z: &self.z }
    }
    pub fn view_mut(&mut self) -> SoaMut<'_> {
        SoaMut { x: &mut self.x, y: &mut self.y, z: &mut self.z }
    }
    /// Entries `r` (a caller's range within the length).
    pub fn part(&self, r: std::ops::Range<usize>) -> Soa<'_> {
        Soa { x: &self.x[r.clone()], y: &self.y[r.clone()], z: &self.z[r] }
    }
    /// Entries `r`, to write.
    pub fn part_mut(&mut self, r: std::ops::Range<usize>) -> SoaMut<'_> {
        SoaMut { x: &mut self.x[r.clone()], y: &mut self.y[r.clone()], z: &mut self.z[r] }
    }
}

/// Runs `$body` compiled for the kernels' SIMD levels (the widest this CPU supports).
macro_rules! simd_versions {
    ($name:ident($($arg:ident: $ty:ty),*) -> $ret:ty $body:block) => {{
        #[inline(always)]
        fn body($($arg: $ty),*) -> $ret $body
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma,bmi2")]
            fn avx512($($arg: $ty),*) -> $ret {
                body($($arg),*)
            }
            #[target_feature(enable = "avx2,fma")]
            fn avx2($($arg: $ty),*) -> $ret {
                body($($arg),*)
            }
            match simd_level() {
                // SAFETY: the CPU supports the features these functions were compiled for.
                SimdLevel::Avx512 => return unsafe { avx512($($arg),*) },
                SimdLevel::Avx2 => return unsafe { avx2($($arg),*) },
                SimdLevel::Baseline => {}
            }
        }
        body($($arg),*)
    }};
}

/// Why three numbers are not a direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BadDirection {
    NotFinite,
    Zero,
}

impl std::fmt::Display for BadDirection {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            BadDirection::NotFinite => "is not finite",
            BadDirection::Zero => "is a zero vector; directions need a length",
        })
    }
}

/// Largest |len^2 - 1| of a direction that [`unit_direction`] takes as unit length, using its
/// components as given (rounded to f32) instead of dividing by the length. Directions normalised in
/// float32 (by numpy, a shader or a file writer) come within about 4e-7 of unit length squared, so
/// they pass; their length is then within 5e-7 of 1, about four f32 ulps, below the rounding noise
/// of the models' own f32 arithmetic. Skipping the square root and three divisions makes input
/// conversion several times faster than the evaluation it feeds.
const UNIT_LEN2_TOLERANCE: f64 = 1e-6;

/// A direction given as three f64 numbers, normalised in f64 and then rounded to f32 (or, when
/// already unit to within [`UNIT_LEN2_TOLERANCE`], rounded as given): how every front end (`lobes
/// eval --dirs`, Python's `Material.eval`) turns input into the evaluator's directions, so that
/// they agree bit for bit.
#[inline(always)]
pub fn unit_direction(v: [f64; 3]) -> Result<Vec3, BadDirection> {
    if !v.iter().all(|x| x.is_finite()) {
        return Err(BadDirection::NotFinite);
    }
    let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if (len2 - 1.0).abs() < UNIT_LEN2_TOLERANCE {
        return Ok(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
    }
    let len = len2.sqrt();
    // Directions shorter than this cannot be normalised reliably in f32.
    if len < 1e-12 {
        return Err(BadDirection::Zero);
    }
    Ok(Vec3::new((v[0] / len) as f32, (v[1] / len) as f32, (v[2] / len) as f32))
}

/// Directions held in the rows of a row-major table of numbers: direction k is
/// `data[k * stride + offset..][..3]` (an (N, 3) array has stride 3 and offset 0; the (N, 6) pairs
/// of `lobes eval --dirs` stride 6 with offsets 0 and 3).
#[derive(Debug, Clone, Copy)]
pub struct Rows<'a, T> {
    pub data: &'a [T],
    pub stride: usize,
    pub offset: usize,
}

/// A row of [`eval_rows`]' input that is not a direction: the row, which input (0 = wi, 1 =
/// wo), its numbers and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BadRow {
    pub row: usize,
    pub input: usize,
    pub value: [f64; 3],
    pub error: BadDirection,
}

/// Pairs per task of [`eval_rows`]: a task's directions and values (9 f32 each) fill 18 KiB,
/// within the L1 data cache, where they are written, evaluated and read back.
const ROW_BLOCK: usize = 512;

thread_local! {
    /// Each thread's directions and values of one [`eval_rows`] task, kept between tasks: fresh
    /// buffers per task cost as much as normalising the input.
    static STAGE: std::cell::RefCell<[SoaVec; 3]> = std::cell::RefCell::default();
}

/// [`eval_batch`] over directions as rows of numbers, normalised by [`unit_direction`], writing
/// interleaved RGB (`out[3 k..3 k + 3]`), in one parallel pass: each task splits its rows into
/// components (the kernels vectorise over components, not over interleaved rows), evaluates them
/// and writes its values back while they are in cache, and meanwhile prefetches the next block
/// (the rows are read once, so without that each block would wait for memory, then compute). The
/// values are those of [`eval_batch`] on the normalised directions. A row that is not a direction
/// is an error (the first in row order).
///
/// # Panics
/// If a table holds fewer rows than `out` (a caller bug, not bad data).
pub fn eval_rows<A, B, O>(m: &Material, wi: Rows<A>, wo: Rows<B>, cosine: bool, out: &mut [O]) -> Result<(), BadRow>
where
    A: RowNumber,
    B: RowNumber,
    O: ValueNumber,
{
    let n = out.len() / 3;
    let rows_needed = |len: usize, stride: usize, offset: usize| n == 0 || len >= (n - 1) * stride + offset + 3;
    assert!(rows_needed(wi.data.len(), wi.stride, wi.offset), "eval_rows: wi has too few rows");
    assert!(rows_needed(wo.data.len(), wo.stride, wo.offset), "eval_rows: wo has too few rows");
    let first = |x: Result<(), BadRow>, y: Result<(), BadRow>| match (x, y) {
        (Err(a), Err(b)) => Err(if (a.row, a.input) <= (b.row, b.input) { a } else { b }),
        (Err(a), _) | (_, Err(a)) => Err(a),
        _ => Ok(()),
    };
    // The output's address, for prefetching the next block's values (a hint, not an access), as
    // an integer: raw pointers do not cross into parallel tasks.
    let values = out.as_ptr() as usize;
    out.par_chunks_mut(3 * ROW_BLOCK)
        .enumerate()
        .map(|(c, o)| {
            let values = values as *const u8;
            let (base, len) = (c * ROW_BLOCK, o.len() / 3);
            let next = ROW_BLOCK.min(n - base - len);
            let ahead = [
                wi.span(base + len, next),
                wo.span(base + len, next),
                (values.wrapping_add(3 * (base + len) * size_of::<O>()), 3 * next * size_of::<O>()),
            ];
            // Float32 rows of three, to float32 values: evaluated where they lie, unless a row
            // is not unit length (the block is then redone below, which normalises or refuses it).
            if let (Some(i), Some(w), Some(out)) = (wi.f32_rows(base, len), wo.f32_rows(base, len), O::as_f32_rows(o))
                && eval_chunk(m, RowPairs { wi: i, wo: w, out, ahead }, cosine)
            {
                return Ok(());
            }
            STAGE.with_borrow_mut(|[a, b, f]| {
                for s in [&mut *a, &mut *b, &mut *f] {
                    s.resize(len);
                }
                first(stage_rows(&wi, 0, base, a), stage_rows(&wo, 1, base, b))?;
                in_slices(len, ahead, |r| {
                    eval_chunk(m, SoaPairs { wi: a.part(r.clone()), wo: b.part(r.clone()), out: f.part_mut(r) }, cosine)
                });
                O::write_rows(f.view(), o);
                Ok(())
            })
        })
        .reduce(|| Ok(()), first)
}

/// Slices of an [`eval_rows`] block, each followed by a prefetch of its share of the next block.
const PREFETCH_SLICES: usize = 8;

/// `eval` on the slices of an [`eval_rows`] block of `len` rows, each followed by a prefetch of
/// its share of `ahead` (see [`Prefetch`]). Returns whether every call returned true.
fn in_slices(len: usize, ahead: [(*const u8, usize); 3], mut eval: impl FnMut(Range<usize>) -> bool) -> bool {
    let slice = len.div_ceil(PREFETCH_SLICES).max(1);
    let mut prefetch = Prefetch::new(ahead, len.div_ceil(slice));
    let mut all = true;
    for start in (0..len).step_by(slice) {
        all &= eval(start..(start + slice).min(len));
        prefetch.done();
    }
    all
}

/// The next [`eval_rows`] block's rows and values (`ahead`: start and bytes of each), brought in
/// a share at a time while a block is evaluated, so that they arrive from memory meanwhile (all
/// at once, the requests would queue up and stall the evaluation instead): one share of
/// [`PREFETCH_SLICES`] after each `per_share` of the block's units of work.
struct Prefetch {
    ahead: [(*const u8, usize); 3],
    per_share: usize,
    left: usize,
    share: usize,
}

impl Prefetch {
    /// For a block of `units` units of work (slices, or groups of rows).
    fn new(ahead: [(*const u8, usize); 3], units: usize) -> Prefetch {
        let per_share = units.div_ceil(PREFETCH_SLICES).max(1);
        Prefetch { ahead, per_share, left: per_share, share: 0 }
    }

    /// One unit of work is done.
    #[inline(always)]
    fn done(&mut self) {
        self.left -= 1;
        if self.left == 0 {
            for (start, bytes) in self.ahead {
                prefetch_part(start, bytes, self.share);
            }
            (self.left, self.share) = (self.per_share, self.share + 1);
        }
    }
}

/// Asks the CPU to bring share `k` (of [`PREFETCH_SLICES`]) of the `bytes` bytes from `start`
/// into its L2 cache: a hint, which reads nothing the program sees (so `start` need not point
/// into anything this code may read) and never faults.
fn prefetch_part(start: *const u8, bytes: usize, k: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T1, _mm_prefetch};
        let share = bytes.div_ceil(PREFETCH_SLICES);
        for line in (k * share..((k + 1) * share).min(bytes)).step_by(64) {
            // SAFETY: SSE is part of every x86-64 CPU, and a prefetch is no memory access.
            unsafe { _mm_prefetch::<_MM_HINT_T1>(start.wrapping_add(line) as *const i8) };
        }
    }
}

impl<'a, T: RowNumber> Rows<'a, T> {
    /// Rows `base..base + len` as float32 rows of three, when the table is float32 with rows back
    /// to back.
    fn f32_rows(&self, base: usize, len: usize) -> Option<&'a [[f32; 3]]> {
        let data = T::as_f32(self.data).filter(|_| self.stride == 3)?;
        Some(data[3 * base + self.offset..][..3 * len].as_chunks().0)
    }
}

impl<T> Rows<'_, T> {
    /// Where rows `base..base + len` start, and their span in bytes (0 when `len` is 0).
    fn span(&self, base: usize, len: usize) -> (*const u8, usize) {
        let start = self.data.as_ptr().wrapping_add(base * self.stride + self.offset) as *const u8;
        (start, len.checked_sub(1).map_or(0, |l| (l * self.stride + 3) * std::mem::size_of::<T>()))
    }
}

/// Largest |len^2 - 1| of a float32 row, with len^2 summed in f32, that [`eval_rows`] takes as
/// unit length. The f32 sum of three squares of numbers below 1 errs by at most 3 ulps of 1
/// (1.8e-7) and the subtraction from 1 is exact, so the exact len^2 of such a row is within
/// 6.8e-7 < [`UNIT_LEN2_TOLERANCE`] of 1: [`unit_direction`] takes it as given too.
const F32_UNIT_LEN2: f32 = 5e-7;

/// Whether a float32 row is unit length to within [`F32_UNIT_LEN2`], its squared length summed
/// in f32 (false for NaN and infinities).
#[inline(always)]
fn is_unit_f32(v: [f32; 3]) -> bool {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] - 1.0).abs() < F32_UNIT_LEN2
}

/// Rows into components; returns whether every row is unit length to within [`F32_UNIT_LEN2`]
/// (false for NaN and infinities). One pass that vectorises: the shortcut of [`eval_rows`] for
/// float32 input, which is nearly always unit length.
fn split_unit(rows: &[[f32; 3]], d: SoaMut) -> bool {
    simd_versions!(split_unit(rows: &[[f32; 3]], d: SoaMut) -> bool {
        let n = rows.len();
        let (x, y, z) = (&mut d.x[..n], &mut d.y[..n], &mut d.z[..n]);
        // An integer OR of the failures, so that the loop vectorises.
        let mut off = 0u32;
        for (j, v) in rows.iter().enumerate() {
            (x[j], y[j], z[j]) = (v[0], v[1], v[2]);
            off |= !is_unit_f32(*v) as u32;
        }
        off == 0
    })
}

/// Rows `base..base + d.len()` of `rows`, normalised into `d` as [`unit_direction`] normalises
/// them: by [`split_unit`] when they are unit float32 rows of three back to back, else by
/// [`fill_rows`].
fn stage_rows<T: RowNumber>(rows: &Rows<T>, input: usize, base: usize, d: &mut SoaVec) -> Result<(), BadRow> {
    if let Some(data) = T::as_f32(rows.data).filter(|_| rows.stride == 3) {
        let n = d.len();
        if split_unit(data[3 * base + rows.offset..][..3 * n].as_chunks().0, d.view_mut()) {
            return Ok(());
        }
    }
    fill_rows(rows, input, base, d)
}

/// Rows `base..base + d.len()` of `rows`, normalised into `d` as [`unit_direction`] normalises
/// them. One pass copies the rows out as they are, checking their squared lengths; that is the
/// answer when every row is already unit length (the common case). Otherwise a SIMD pass
/// normalises the rows ([`normalise`]), and a chunk holding a row neither pass can vouch for (not
/// finite, too short, or with a squared length beyond f64) is redone row by row, which finds the
/// error.
fn fill_rows<T: RowNumber>(rows: &Rows<T>, input: usize, base: usize, d: &mut SoaVec) -> Result<(), BadRow> {
    let n = d.len();
    let row = |j: usize| {
        let at = (base + j) * rows.stride + rows.offset;
        let v: [f64; 3] = [rows.data[at].into(), rows.data[at + 1].into(), rows.data[at + 2].into()];
        v
    };
    let (long, odd) = if rows.stride == 3 {
        T::copy_rows(&rows.data[3 * base + rows.offset..][..3 * n], d.view_mut())
    } else {
        let mut flags = (false, false);
        for j in 0..n {
            let v = row(j);
            let f = copy_row(v, j, &mut d.view_mut());
            flags = (flags.0 | f.0, flags.1 | f.1);
        }
        flags
    };
    if !long && !odd {
        return Ok(());
    }
    if !odd {
        let (mut x, mut y, mut z) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for v in (0..n).map(row) {
            x.push(v[0]);
            y.push(v[1]);
            z.push(v[2]);
        }
        if normalise(&x, &y, &z, d.view_mut()) {
            return Ok(());
        }
    }
    for j in 0..n {
        let v = row(j);
        let u = unit_direction(v).map_err(|error| BadRow { row: base + j, input, value: v, error })?;
        (d.x[j], d.y[j], d.z[j]) = (u.x, u.y, u.z);
    }
    Ok(())
}

/// Row `j` of `d` set to `v` rounded to f32; returns whether `v` is not unit length to within
/// [`UNIT_LEN2_TOLERANCE`], and whether it is odd: a superset of what [`unit_direction`]
/// refuses (NaN fails both comparisons), whose chunks go row by row.
#[inline(always)]
fn copy_row(v: [f64; 3], j: usize, d: &mut SoaMut) -> (bool, bool) {
    let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    (d.x[j], d.y[j], d.z[j]) = (v[0] as f32, v[1] as f32, v[2] as f32);
    ((len2 - 1.0).abs() >= UNIT_LEN2_TOLERANCE, !(len2 <= f64::MAX && len2 >= 1e-20))
}

/// The number types direction tables come in (numpy's float32 and float64).
pub trait RowNumber: Copy + Into<f64> + Sync {
    /// [`copy_row`] over contiguous rows of three (an (N, 3) array) into `d`; returns whether any
    /// row is long or odd.
    fn copy_rows(data: &[Self], d: SoaMut) -> (bool, bool);
    /// The table as f32, when it is f32.
    fn as_f32(data: &[Self]) -> Option<&[f32]>;
}

/// The number types [`eval_rows`] writes (numpy's float32 and float64).
pub trait ValueNumber: Copy + Send {
    /// Components `f` into interleaved RGB rows `out`.
    fn write_rows(f: Soa, out: &mut [Self]);
    /// `out` as rows of three float32s, when it is float32.
    fn as_f32_rows(out: &mut [Self]) -> Option<&mut [[f32; 3]]>;
}

impl ValueNumber for f32 {
    fn as_f32_rows(out: &mut [f32]) -> Option<&mut [[f32; 3]]> {
        Some(out.as_chunks_mut().0)
    }
    fn write_rows(f: Soa, out: &mut [f32]) {
        simd_versions!(f32_values(f: Soa, out: &mut [f32]) -> () {
            let rows: &mut [[f32; 3]] = out.as_chunks_mut().0;
            let n = rows.len();
            let (x, y, z) = (&f.x[..n], &f.y[..n], &f.z[..n]);
            for (j, v) in rows.iter_mut().enumerate() {
                *v = [x[j], y[j], z[j]];
            }
        })
    }
}

impl ValueNumber for f64 {
    fn as_f32_rows(_: &mut [f64]) -> Option<&mut [[f32; 3]]> {
        None
    }
    fn write_rows(f: Soa, out: &mut [f64]) {
        for (k, rgb) in out.chunks_exact_mut(3).enumerate() {
            rgb.copy_from_slice(&[f.x[k].into(), f.y[k].into(), f.z[k].into()]);
        }
    }
}

/// Whether the rows `x, y, z` (f64 components) hold a long or an odd one ([`copy_row`]'s flags,
/// as bits of an integer OR so that the loop vectorises).
#[inline(always)]
fn row_flags(x: impl Fn(usize) -> f64, y: impl Fn(usize) -> f64, z: impl Fn(usize) -> f64, n: usize) -> (bool, bool) {
    let mut flags = 0u32;
    for j in 0..n {
        let (a, b, c) = (x(j), y(j), z(j));
        let len2 = a * a + b * b + c * c;
        let long = (len2 - 1.0).abs() >= UNIT_LEN2_TOLERANCE;
        let odd = !((len2 <= f64::MAX) & (len2 >= 1e-20));
        flags |= long as u32 | (odd as u32) << 1;
    }
    (flags & 1 != 0, flags & 2 != 0)
}

impl RowNumber for f32 {
    /// Two passes over the chunk, each of which vectorises: the three components apart (exact),
    /// then the squared lengths in f64 from them.
    fn copy_rows(data: &[f32], d: SoaMut) -> (bool, bool) {
        simd_versions!(f32_rows(data: &[f32], d: SoaMut) -> (bool, bool) {
            let n = d.x.len();
            let (data, x, y, z) = (&data[..3 * n], &mut d.x[..n], &mut d.y[..n], &mut d.z[..n]);
            for (j, v) in data.chunks_exact(3).enumerate() {
                (x[j], y[j], z[j]) = (v[0], v[1], v[2]);
            }
            row_flags(|j| x[j] as f64, |j| y[j] as f64, |j| z[j] as f64, n)
        })
    }
    fn as_f32(data: &[f32]) -> Option<&[f32]> {
        Some(data)
    }
}

impl RowNumber for f64 {
    /// The squared lengths need the f64 components, which are rounded to f32 only after.
    fn copy_rows(data: &[f64], d: SoaMut) -> (bool, bool) {
        simd_versions!(f64_rows(data: &[f64], d: SoaMut) -> (bool, bool) {
            let n = d.x.len();
            let (data, x, y, z) = (&data[..3 * n], &mut d.x[..n], &mut d.y[..n], &mut d.z[..n]);
            for (j, v) in data.chunks_exact(3).enumerate() {
                (x[j], y[j], z[j]) = (v[0] as f32, v[1] as f32, v[2] as f32);
            }
            row_flags(|j| data[3 * j], |j| data[3 * j + 1], |j| data[3 * j + 2], n)
        })
    }
    fn as_f32(_: &[f64]) -> Option<&[f32]> {
        None
    }
}

/// [`unit_direction`] of every (x, y, z) into `out`, as a branch-free loop compiled for the
/// kernels' SIMD levels: the unit-length shortcut is a select (dividing by 1 changes nothing), so
/// each direction comes out exactly as [`unit_direction`] gives it. Returns false when some row
/// is not finite, shorter than [`unit_direction`] accepts, or has a squared length beyond f64:
/// then `out` is not to be used.
fn normalise(x: &[f64], y: &[f64], z: &[f64], out: SoaMut) -> bool {
    simd_versions!(normalise(x: &[f64], y: &[f64], z: &[f64], out: SoaMut) -> bool {
        let mut bad = false;
        let n = out.x.len();
        let (x, y, z) = (&x[..n], &y[..n], &z[..n]);
        for k in 0..n {
            let (a, b, c) = (x[k], y[k], z[k]);
            let len2 = a * a + b * b + c * c;
            let len = len2.sqrt();
            let s = if (len2 - 1.0).abs() < UNIT_LEN2_TOLERANCE { 1.0 } else { len };
            out.x[k] = (a / s) as f32;
            out.y[k] = (b / s) as f32;
            out.z[k] = (c / s) as f32;
            // NaN fails both comparisons; an infinite or overflowing component makes len2 infinite.
            bad |= !(len2 <= f64::MAX && len >= 1e-12);
        }
        !bad
    })
}

impl<'a> Soa<'a> {
    fn len(&self) -> usize {
        self.x.len()
    }
    fn slice(&self, r: Range<usize>) -> Soa<'a> {
        Soa { x: &self.x[r.clone()], y: &self.y[r.clone()], z: &self.z[r] }
    }
}

/// The pairs one pass of a kernel reads and the values it writes: components ([`SoaPairs`],
/// what [`eval_batch`] takes) or interleaved float32 rows ([`RowPairs`], an (N, 3) table, which
/// [`eval_rows`] evaluates where it lies instead of copying it into components and back). The
/// model code above the kernels ([`eval_chunk`] and the [`PairOp`]s) is the same for both.
trait Pairs {
    /// A range of the same pairs, borrowed.
    type Part<'b>: Pairs
    where
        Self: 'b;
    fn len(&self) -> usize;
    fn part(&mut self, r: Range<usize>) -> Self::Part<'_>;
    /// One pass of `p` over every pair ([`kernel`]), at the CPU's SIMD level. Returns false when
    /// an input row was not unit length (within [`F32_UNIT_LEN2`]); components are taken as
    /// given, so for them it is always true.
    fn run<P: PairOp>(self, p: P, cosine: bool) -> bool;
}

/// Directions and values as components.
struct SoaPairs<'a> {
    wi: Soa<'a>,
    wo: Soa<'a>,
    out: SoaMut<'a>,
}

impl Pairs for SoaPairs<'_> {
    type Part<'b>
        = SoaPairs<'b>
    where
        Self: 'b;
    fn len(&self) -> usize {
        self.out.x.len()
    }
    fn part(&mut self, r: Range<usize>) -> SoaPairs<'_> {
        let SoaMut { x, y, z } = &mut self.out;
        let out = SoaMut { x: &mut x[r.clone()], y: &mut y[r.clone()], z: &mut z[r.clone()] };
        SoaPairs { wi: self.wi.slice(r.clone()), wo: self.wo.slice(r), out }
    }
    fn run<P: PairOp>(self, p: P, cosine: bool) -> bool {
        dispatch(p, self.wi, self.wo, self.out, cosine);
        true
    }
}

/// Directions and values as rows of three float32s, and the next block to prefetch meanwhile
/// ([`Prefetch`]). [`row_kernel`] prefetches it itself, eight rows at a time, so that the model
/// is dispatched once per block: once per slice, as through [`in_slices`], the dispatch and the
/// kernel's setup took 5% of the time.
struct RowPairs<'a> {
    wi: &'a [[f32; 3]],
    wo: &'a [[f32; 3]],
    out: &'a mut [[f32; 3]],
    ahead: [(*const u8, usize); 3],
}

impl Pairs for RowPairs<'_> {
    type Part<'b>
        = RowPairs<'b>
    where
        Self: 'b;
    fn len(&self) -> usize {
        self.out.len()
    }
    fn part(&mut self, r: Range<usize>) -> RowPairs<'_> {
        RowPairs { wi: &self.wi[r.clone()], wo: &self.wo[r.clone()], out: &mut self.out[r], ahead: self.ahead }
    }
    fn run<P: PairOp>(self, p: P, cosine: bool) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma,bmi2")]
            fn avx512<P: PairOp>(p: P, b: RowPairs, cosine: bool) -> bool {
                row_kernel::<P, true>(p, b, cosine)
            }
            #[target_feature(enable = "avx2,fma")]
            fn avx2<P: PairOp>(p: P, b: RowPairs, cosine: bool) -> bool {
                row_kernel::<P, true>(p, b, cosine)
            }
            match simd_level() {
                // SAFETY: the CPU supports the features these functions were compiled for.
                SimdLevel::Avx512 => return unsafe { avx512(p, self, cosine) },
                SimdLevel::Avx2 => return unsafe { avx2(p, self, cosine) },
                SimdLevel::Baseline => {}
            }
        }
        row_kernel::<P, false>(p, self, cosine)
    }
}

/// [`kernel`] over rows, eight at a time: each eight rows are transposed into components (in
/// registers), checked for unit length (the check [`split_unit`] makes; an integer OR of the
/// failures, so that the loop vectorises), evaluated by [`kernel`] and transposed back. Run on
/// the rows themselves, LLVM's transposes took as long as the model: on 2^22 float32 GGX pairs,
/// eval_rows ran at 0.80x of [`eval_batch`] then and at 0.94x to 0.99x this way (a probe
/// alternating the two, medians of 15 runs). `AVX`: the caller is compiled for AVX2 (and runs
/// only where the CPU has it), so the transposes are AVX shuffles.
#[inline(always)]
fn row_kernel<P: PairOp, const AVX: bool>(p: P, b: RowPairs, cosine: bool) -> bool {
    let RowPairs { wi, wo, out, ahead } = b;
    let n = out.len();
    let (i8, i_rest) = wi[..n].as_chunks::<8>();
    let (o8, o_rest) = wo[..n].as_chunks::<8>();
    let (f8, f_rest) = out.as_chunks_mut::<8>();
    let mut prefetch = Prefetch::new(ahead, f8.len());
    let mut unit = true;
    for ((i, o), f) in i8.iter().zip(o8).zip(f8) {
        unit &= rows8::<P, AVX>(p, i, o, f, cosine);
        prefetch.done();
    }
    if !f_rest.is_empty() {
        // The last rows, padded to eight with the normal (a unit direction).
        let pad = |rest: &[[f32; 3]]| {
            let mut r = [[0.0, 0.0, 1.0]; 8];
            r[..rest.len()].copy_from_slice(rest);
            r
        };
        let mut f = [[0.0; 3]; 8];
        f[..f_rest.len()].copy_from_slice(f_rest);
        unit &= rows8::<P, AVX>(p, &pad(i_rest), &pad(o_rest), &mut f, cosine);
        f_rest.copy_from_slice(&f[..f_rest.len()]);
    }
    unit
}

/// [`row_kernel`] on eight rows.
#[inline(always)]
fn rows8<P: PairOp, const AVX: bool>(
    p: P,
    wi: &[[f32; 3]; 8],
    wo: &[[f32; 3]; 8],
    out: &mut [[f32; 3]; 8],
    cosine: bool,
) -> bool {
    let [ix, iy, iz] = to_components::<AVX>(wi);
    let [ox, oy, oz] = to_components::<AVX>(wo);
    let mut off = 0u32;
    for l in 0..8 {
        off |= !(is_unit_f32([ix[l], iy[l], iz[l]]) & is_unit_f32([ox[l], oy[l], oz[l]])) as u32;
    }
    let [mut fx, mut fy, mut fz] = if P::READS_PREV { to_components::<AVX>(out) } else { [[0.0; 8]; 3] };
    let (i, o) = (Soa { x: &ix, y: &iy, z: &iz }, Soa { x: &ox, y: &oy, z: &oz });
    kernel(p, i, o, SoaMut { x: &mut fx, y: &mut fy, z: &mut fz }, cosine);
    to_rows::<AVX>([fx, fy, fz], out);
    off == 0
}

/// Eight rows as x, y and z components.
#[inline(always)]
fn to_components<const AVX: bool>(r: &[[f32; 3]; 8]) -> [[f32; 8]; 3] {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: `AVX` is set only by callers compiled for AVX2, which run only where the CPU
        // has it.
        return unsafe { rows8_to_components(r) };
    }
    std::array::from_fn(|c| std::array::from_fn(|k| r[k][c]))
}

/// Eight x, y and z components as rows.
#[inline(always)]
fn to_rows<const AVX: bool>(c: [[f32; 8]; 3], r: &mut [[f32; 3]; 8]) {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: as in `to_components`.
        return unsafe { components_to_rows8(c, r) };
    }
    *r = std::array::from_fn(|k| [c[0][k], c[1][k], c[2][k]]);
}

// The two transposes of eight rows of three (24 floats; 3 x 8 as components) below are written
// with AVX shuffles by hand: no SIMD crate on stable Rust offers an interleaved load or store of
// three, and LLVM's own sequence takes twice as many shuffles. Each 128-bit half holds four rows:
// the halves of `a`, `b` and `c` are floats 0-3, 4-7 and 8-11 of rows 0-3 (x0 y0 z0 x1 |
// y1 z1 x2 y2 | z2 x3 y3 z3) and of rows 4-7, and `_mm256_shuffle_ps` works within each half.

/// The immediate of `_mm256_shuffle_ps(a, b)` that gives, in each half, a[a0] a[a1] b[b0] b[b1].
#[cfg(target_arch = "x86_64")]
const fn pick(a0: i32, a1: i32, b0: i32, b1: i32) -> i32 {
    a0 | a1 << 2 | b0 << 4 | b1 << 6
}

/// Eight rows into eight x, y and z components.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn rows8_to_components(r: &[[f32; 3]; 8]) -> [[f32; 8]; 3] {
    use std::arch::x86_64::*;
    let p = r.as_ptr() as *const f32;
    // SAFETY: each load reads floats p + k .. p + k + 4 with k + 4 <= 24, inside `r`.
    let (a, b, c) = unsafe {
        (
            _mm256_loadu2_m128(p.add(12), p),
            _mm256_loadu2_m128(p.add(16), p.add(4)),
            _mm256_loadu2_m128(p.add(20), p.add(8)),
        )
    };
    let xy = _mm256_shuffle_ps::<{ pick(2, 3, 1, 2) }>(b, c); // x2 y2 x3 y3
    let yz = _mm256_shuffle_ps::<{ pick(1, 2, 0, 1) }>(a, b); // y0 z0 y1 z1
    let vx = _mm256_shuffle_ps::<{ pick(0, 3, 0, 2) }>(a, xy); // x0 x1 x2 x3
    let vy = _mm256_shuffle_ps::<{ pick(0, 2, 1, 3) }>(yz, xy); // y0 y1 y2 y3
    let vz = _mm256_shuffle_ps::<{ pick(1, 3, 0, 3) }>(yz, c); // z0 z1 z2 z3
    // SAFETY: a vector of eight floats is eight floats.
    unsafe { std::mem::transmute([vx, vy, vz]) }
}

/// Eight x, y and z components into eight rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn components_to_rows8(c: [[f32; 8]; 3], r: &mut [[f32; 3]; 8]) {
    use std::arch::x86_64::*;
    // SAFETY: eight floats are a vector of eight floats.
    let [vx, vy, vz]: [__m256; 3] = unsafe { std::mem::transmute(c) };
    let xy = _mm256_shuffle_ps::<{ pick(0, 2, 0, 2) }>(vx, vy); // x0 x2 y0 y2
    let yz = _mm256_shuffle_ps::<{ pick(1, 3, 1, 3) }>(vy, vz); // y1 y3 z1 z3
    let zx = _mm256_shuffle_ps::<{ pick(0, 2, 1, 3) }>(vz, vx); // z0 z2 x1 x3
    let a = _mm256_shuffle_ps::<{ pick(0, 2, 0, 2) }>(xy, zx); // x0 y0 z0 x1
    let b = _mm256_shuffle_ps::<{ pick(0, 2, 1, 3) }>(yz, xy); // y1 z1 x2 y2
    let c = _mm256_shuffle_ps::<{ pick(1, 3, 1, 3) }>(zx, yz); // z2 x3 y3 z3
    let p = r.as_mut_ptr() as *mut f32;
    // SAFETY: each store writes floats p + k .. p + k + 4 with k + 4 <= 24, inside `r`.
    unsafe {
        _mm256_storeu2_m128(p.add(12), p, a);
        _mm256_storeu2_m128(p.add(16), p.add(4), b);
        _mm256_storeu2_m128(p.add(20), p.add(8), c);
    }
}

/// Evaluates `m` on every pair (`wi[k]`, `wo[k]`) into `out[k]`: f, or f max(0, wi.z) with
/// `cosine`. Directions must be unit vectors in the local frame (see [`crate::bsdf`]).
///
/// # Panics
/// If the slices differ in length (a caller bug, not bad data).
pub fn eval_batch(m: &Material, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    let n = wi.len();
    for s in [wi.y, wi.z, wo.x, wo.y, wo.z] {
        assert_eq!(s.len(), n, "eval_batch: input slices differ in length");
    }
    for s in [&*out.y, &*out.z] {
        assert_eq!(s.len(), n, "eval_batch: output slices differ in length");
    }
    assert_eq!(out.x.len(), n, "eval_batch: output slices differ in length");
    out.x.par_chunks_mut(CHUNK).zip(out.y.par_chunks_mut(CHUNK)).zip(out.z.par_chunks_mut(CHUNK)).enumerate().for_each(
        |(c, ((ox, oy), oz))| {
            let r = c * CHUNK..(c * CHUNK + ox.len());
            let (wi, wo) = (wi.slice(r.clone()), wo.slice(r));
            eval_chunk(m, SoaPairs { wi, wo, out: SoaMut { x: ox, y: oy, z: oz } }, cosine);
        },
    );
}

/// What the kernel computes per pair: a new value from the directions and, for layered models,
/// the value already in the output (the layer below, evaluated by an earlier pass).
///
/// Operations are `Copy` and the kernel takes them by value: parameters reached through a reference
/// would be reloaded on every pair (the compiler cannot prove the output stores leave them alone),
/// which blocks vectorisation.
trait PairOp: Copy {
    /// Whether `apply` reads the previous output value (else the kernel does not load it).
    const READS_PREV: bool;
    fn apply(&self, wi: Vec3, wo: Vec3, prev: Vec3) -> Vec3;
}

/// A plain model: f(wi, wo).
#[derive(Clone, Copy)]
struct Plain<B>(B);

impl<B: Bsdf + Copy> PairOp for Plain<B> {
    const READS_PREV: bool = false;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, _prev: Vec3) -> Vec3 {
        self.0.eval(wi, wo)
    }
}

/// A measured material, through a reference: its tables are looked up, not vectorised, so the
/// loop gains nothing from a copy of the data.
#[derive(Clone, Copy)]
struct Tabulated<'a>(&'a Measured);

impl PairOp for Tabulated<'_> {
    const READS_PREV: bool = false;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, _prev: Vec3) -> Vec3 {
        self.0.eval(wi, wo)
    }
}

/// Goldman's hair layer over a skin value already in the output.
#[derive(Clone, Copy)]
struct HairOverSkin(HairLayer);

impl PairOp for HairOverSkin {
    const READS_PREV: bool = true;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, skin: Vec3) -> Vec3 {
        let (hair, w) = self.0.eval(wi, wo);
        hair + skin * w
    }
}

/// Cook-Torrance with its three options fixed at compile time (see [`CookTorrance::eval_with`]).
#[derive(Clone, Copy)]
struct FixedCt<const D: u8, const S: u8, const F: u8>(CookTorrance);

impl<const D: u8, const S: u8, const F: u8> PairOp for FixedCt<D, S, F> {
    const READS_PREV: bool = false;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, _prev: Vec3) -> Vec3 {
        let d = [Distribution::Ggx, Distribution::Beckmann][D as usize];
        let s = [Shadowing::SmithSeparable, Shadowing::SmithCorrelated, Shadowing::VCavity][S as usize];
        let f = [Fresnel::None, Fresnel::Schlick, Fresnel::Conductor][F as usize];
        self.0.eval_with(d, s, f, wi, wo)
    }
}

/// Ward with its variant fixed at compile time.
#[derive(Clone, Copy)]
struct FixedWard<const V: u8>(Ward);

impl<const V: u8> PairOp for FixedWard<V> {
    const READS_PREV: bool = false;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, _prev: Vec3) -> Vec3 {
        self.0.eval_with([WardVariant::Ward, WardVariant::Duer, WardVariant::Balanced][V as usize], wi, wo)
    }
}

fn ct_chunk<B: Pairs>(m: &CookTorrance, b: B, cosine: bool) -> bool {
    match m.distribution {
        Distribution::Ggx => ct_shadowing::<0, B>(m, b, cosine),
        Distribution::Beckmann => ct_shadowing::<1, B>(m, b, cosine),
    }
}

fn ct_shadowing<const D: u8, B: Pairs>(m: &CookTorrance, b: B, cosine: bool) -> bool {
    match m.shadowing {
        Shadowing::SmithSeparable => ct_fresnel::<D, 0, B>(m, b, cosine),
        Shadowing::SmithCorrelated => ct_fresnel::<D, 1, B>(m, b, cosine),
        Shadowing::VCavity => ct_fresnel::<D, 2, B>(m, b, cosine),
    }
}

fn ct_fresnel<const D: u8, const S: u8, B: Pairs>(m: &CookTorrance, b: B, cosine: bool) -> bool {
    match m.fresnel {
        Fresnel::None => b.run(FixedCt::<D, S, 0>(*m), cosine),
        Fresnel::Schlick => b.run(FixedCt::<D, S, 1>(*m), cosine),
        Fresnel::Conductor => b.run(FixedCt::<D, S, 2>(*m), cosine),
    }
}

/// Lafortune, one pass per lobe over the chunk: a loop over the lobes inside the loop over pairs
/// would not vectorise. The passes add the terms in the same order as [`Bsdf::eval`], so the
/// results are identical.
fn lafortune_chunk<B: Pairs>(m: &Lafortune, mut b: B, cosine: bool) -> bool {
    let (last, n) = (m.lobes.len() - 1, b.len());
    // The first pass adds its lobe to the diffuse term rather than to a pass of its own.
    let diffuse = m.diffuse * std::f32::consts::FRAC_1_PI;
    let mut unit = true;
    // The passes run block by block, so that a block's directions and values stay in the L1/L2
    // cache from one lobe's pass to the next instead of streaming the whole chunk from memory
    // once per lobe.
    for start in (0..n).step_by(LOBE_BLOCK) {
        let mut block = b.part(start..(start + LOBE_BLOCK).min(n));
        let len = block.len();
        for (k, lobe) in m.lobes.iter().enumerate() {
            let (cos, part) = (cosine && k == last, block.part(0..len));
            unit &= match (lobe.signs_agree(), k == 0) {
                (true, true) => part.run(AddLobe::<true, true>(*lobe, diffuse), cos),
                (true, false) => part.run(AddLobe::<true, false>(*lobe, diffuse), cos),
                (false, true) => part.run(AddLobe::<false, true>(*lobe, diffuse), cos),
                (false, false) => part.run(AddLobe::<false, false>(*lobe, diffuse), cos),
            };
        }
    }
    unit
}

/// Pairs per block of the Lafortune passes: 1024 pairs of directions and values are 36 KiB.
const LOBE_BLOCK: usize = 1024;

/// One Lafortune lobe (`.0`, `AGREE` being its [`Lobe::signs_agree`]) added to the value
/// already in the output, or, for the `FIRST` lobe, to the diffuse term rho_d / pi (`.1`).
#[derive(Clone, Copy)]
struct AddLobe<const AGREE: bool, const FIRST: bool>(Lobe, Vec3);

impl<const AGREE: bool, const FIRST: bool> PairOp for AddLobe<AGREE, FIRST> {
    const READS_PREV: bool = !FIRST;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, prev: Vec3) -> Vec3 {
        // The lobe is evaluated on every pair and then selected: a branch around it would keep
        // the loop scalar. Below the horizon f is 0, as the diffuse term's own eval gives.
        let lobe = self.0.eval_signs::<AGREE>(wi, wo);
        let (below, under) = if FIRST { (Vec3::ZERO, self.1) } else { (prev, prev) };
        if above(wi, wo) { under + lobe } else { below }
    }
}

/// One chunk: picks the model's monomorphic loop.
/// One chunk of pairs: the model's passes over it. Returns [`Pairs::run`]'s verdict on the rows
/// (for every pass).
fn eval_chunk<B: Pairs>(m: &Material, mut b: B, cosine: bool) -> bool {
    match m {
        Material::Lambert(m) => b.run(Plain(*m), cosine),
        Material::Phong(m) => b.run(Plain(*m), cosine),
        Material::BlinnPhong(m) => b.run(Plain(*m), cosine),
        Material::Lafortune(m) => lafortune_chunk(m, b, cosine),
        Material::Banks(m) => b.run(Plain(*m), cosine),
        Material::Ward(m) => match m.variant {
            WardVariant::Ward => b.run(FixedWard::<0>(*m), cosine),
            WardVariant::Duer => b.run(FixedWard::<1>(*m), cosine),
            WardVariant::Balanced => b.run(FixedWard::<2>(*m), cosine),
        },
        Material::CookTorrance(m) => ct_chunk(m, b, cosine),
        Material::AshikhminShirley(m) => b.run(Plain(*m), cosine),
        Material::KajiyaKay(m) => b.run(Plain(*m), cosine),
        Material::Measured(m) => b.run(Tabulated(m), cosine),
        Material::Fakefur(m) => {
            // Two passes over the chunk: the skin's own loop, then the hair layer over it.
            let n = b.len();
            let skin = eval_chunk(&m.skin, b.part(0..n), false);
            b.run(HairOverSkin(m.hair), cosine) & skin
        }
    }
}

#[inline(always)]
fn kernel<P: PairOp>(p: P, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    let n = out.x.len();
    let (wix, wiy, wiz) = (&wi.x[..n], &wi.y[..n], &wi.z[..n]);
    let (wox, woy, woz) = (&wo.x[..n], &wo.y[..n], &wo.z[..n]);
    let (ox, oy, oz) = (&mut out.x[..n], &mut out.y[..n], &mut out.z[..n]);
    for k in 0..n {
        let i = Vec3::new(wix[k], wiy[k], wiz[k]);
        let o = Vec3::new(wox[k], woy[k], woz[k]);
        let prev = if P::READS_PREV { Vec3::new(ox[k], oy[k], oz[k]) } else { Vec3::ZERO };
        let mut f = p.apply(i, o, prev);
        if cosine {
            f *= i.z.max(0.0);
        }
        ox[k] = f.x;
        oy[k] = f.y;
        oz[k] = f.z;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma,bmi2")]
fn kernel_avx512<P: PairOp>(b: P, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    kernel(b, wi, wo, out, cosine)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2<P: PairOp>(b: P, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    kernel(b, wi, wo, out, cosine)
}

/// The widest SIMD level this CPU runs, detected once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdLevel {
    Avx512,
    Avx2,
    Baseline,
}

/// The SIMD level the batch loops use on this machine.
pub fn simd_level() -> SimdLevel {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::OnceLock;
        static LEVEL: OnceLock<SimdLevel> = OnceLock::new();
        *LEVEL.get_or_init(|| {
            if std::env::var_os("LOBES_SIMD").is_some_and(|v| v == "baseline") {
                SimdLevel::Baseline
            } else if is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512vl")
                && is_x86_feature_detected!("avx512dq")
                && is_x86_feature_detected!("bmi2")
                && is_x86_feature_detected!("fma")
            {
                SimdLevel::Avx512
            } else if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                SimdLevel::Avx2
            } else {
                SimdLevel::Baseline
            }
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    SimdLevel::Baseline
}

/// One pass of [`kernel`] over components, at the CPU's widest SIMD level.
fn dispatch<P: PairOp>(b: P, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports the features these functions were compiled for (checked above).
        SimdLevel::Avx512 => return unsafe { kernel_avx512(b, wi, wo, out, cosine) },
        SimdLevel::Avx2 => return unsafe { kernel_avx2(b, wi, wo, out, cosine) },
        SimdLevel::Baseline => {}
    }
    kernel(b, wi, wo, out, cosine)
}

/// The dot product of `a` and `b` (of one length) in f64, compiled for the kernels' SIMD levels,
/// in eight partial sums so that the loop vectorises (and so gives the same sum at every level):
/// a fit's residual sums and the products of its Jacobian's columns.
pub fn dot(a: &[f32], b: &[f32]) -> f64 {
    simd_versions!(dot(a: &[f32], b: &[f32]) -> f64 {
        let mut acc = [0.0f64; 8];
        let (ca, cb) = (a.as_chunks::<8>(), b.as_chunks::<8>());
        let rest: f64 = ca.1.iter().zip(cb.1).map(|(&x, &y)| f64::from(x) * f64::from(y)).sum();
        for (x, y) in ca.0.iter().zip(cb.0) {
            for j in 0..8 {
                acc[j] += f64::from(x[j]) * f64::from(y[j]);
            }
        }
        acc.iter().sum::<f64>() + rest
    })
}

/// An elementwise operation for [`zip_map`]. Like [`PairOp`], `apply` is `#[inline(always)]` in
/// every implementation: a closure would be compiled on its own, outside the SIMD-enabled loop
/// (and its `floor` would become a call into the C library).
pub trait Elementwise: Copy {
    fn apply(&self, a: f32, b: f32, c: f32) -> f32;
}

/// The two factors of a Lafortune lobe's derivatives ([`Lobe::gradient`]) on every pair (`wi[k]`,
/// `wo[k]`): `per_base` and `by_n`, zero where either direction is below the horizon (where f is
/// 0). Two passes of the kernels (which return one RGB value per pair), on one thread: a fit's
/// Jacobian runs it on blocks in parallel.
///
/// # Panics
/// If the slices differ in length (a caller bug).
pub fn lobe_gradient_batch(lobe: Lobe, wi: Soa, wo: Soa, per_base: SoaMut, by_n: SoaMut) {
    let n = wi.len();
    for s in [wi.y, wi.z, wo.x, wo.y, wo.z] {
        assert_eq!(s.len(), n, "lobe_gradient_batch: input slices differ in length");
    }
    for o in [&per_base, &by_n] {
        assert!(
            o.x.len() == n && o.y.len() == n && o.z.len() == n,
            "lobe_gradient_batch: output slices differ in length"
        );
    }
    dispatch(LobeFactor::<false>(lobe), wi, wo, per_base, false);
    dispatch(LobeFactor::<true>(lobe), wi, wo, by_n, false);
}

/// One factor of [`Lobe::gradient`]: `by_n` if `BY_N`, else `per_base`.
#[derive(Clone, Copy)]
struct LobeFactor<const BY_N: bool>(Lobe);

impl<const BY_N: bool> PairOp for LobeFactor<BY_N> {
    const READS_PREV: bool = false;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, _prev: Vec3) -> Vec3 {
        let g = self.0.gradient(wi, wo);
        // Computed on every pair and then selected, as in the other kernels.
        let v = if BY_N { g.by_n } else { g.per_base };
        if above(wi, wo) { v } else { Vec3::ZERO }
    }
}

/// `a[k] = op(a[k], b[k], c[k])` for every k, compiled for the same SIMD levels as the kernels
/// (an elementwise pass after [`eval_batch`], such as a fit's residuals).
///
/// # Panics
/// If the slices differ in length (a caller bug).
pub fn zip_map<O: Elementwise>(op: O, a: &mut [f32], b: &[f32], c: &[f32]) {
    assert!(a.len() == b.len() && a.len() == c.len(), "zip_map: slices differ in length");
    #[inline(always)]
    fn body<O: Elementwise>(op: O, a: &mut [f32], b: &[f32], c: &[f32]) {
        for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
            *a = op.apply(*a, *b, *c);
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma,bmi2")]
        fn avx512<O: Elementwise>(op: O, a: &mut [f32], b: &[f32], c: &[f32]) {
            body(op, a, b, c)
        }
        #[target_feature(enable = "avx2,fma")]
        fn avx2<O: Elementwise>(op: O, a: &mut [f32], b: &[f32], c: &[f32]) {
            body(op, a, b, c)
        }
        match simd_level() {
            // SAFETY: the CPU supports the features these functions were compiled for.
            SimdLevel::Avx512 => return unsafe { avx512(op, a, b, c) },
            SimdLevel::Avx2 => return unsafe { avx2(op, a, b, c) },
            SimdLevel::Baseline => {}
        }
    }
    body(op, a, b, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// `dot` against a plain f64 sum, for lengths with and without a remainder past the eight
    /// partial sums.
    #[test]
    fn dot_matches_a_plain_sum() {
        let mut rng = Rng::new(9);
        for n in [0, 1, 7, 8, 9, 1000, 1003] {
            let a: Vec<f32> = (0..n).map(|_| rng.uniform() - 0.5).collect();
            let b: Vec<f32> = (0..n).map(|_| rng.uniform() * 3.0).collect();
            let want: f64 = a.iter().zip(&b).map(|(&x, &y)| f64::from(x) * f64::from(y)).sum();
            let got = dot(&a, &b);
            assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()), "n = {n}: {got} against {want}");
        }
    }

    /// `unit_direction` takes directions within the tolerance of unit length as given and
    /// normalises the others in f64; either way the result is unit to within 6.5e-7 (5e-7 and the
    /// rounding to f32). The SIMD pass
    /// of `eval_rows` gives the same directions and refuses what it refuses.
    #[test]
    fn unit_directions_and_their_simd_pass() {
        let mut rng = Rng::new(5);
        let mut rows = Vec::new();
        for k in 0..200_000 {
            let d = rng.hemisphere();
            // Lengths from 1 - 2e-6 to 1 + 2e-6 (both sides of the tolerance), and some far off.
            let s = 1.0 + (rng.uniform_f64() - 0.5) * 4e-6 * (k % 3) as f64 + if k % 5 == 0 { 2.0 } else { 0.0 };
            let v = [d.x as f64 * s, d.y as f64 * s, d.z as f64 * s];
            let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            let u = unit_direction(v).unwrap();
            if (len2 - 1.0).abs() < UNIT_LEN2_TOLERANCE {
                assert_eq!(u, Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
            } else {
                let len = len2.sqrt();
                assert_eq!(u, Vec3::new((v[0] / len) as f32, (v[1] / len) as f32, (v[2] / len) as f32));
            }
            assert!((u.as_dvec3().length() - 1.0).abs() < 6.5e-7, "{v:?} -> {u:?}");
            rows.push(v);
        }
        let col = |i: usize| rows.iter().map(|r| r[i]).collect::<Vec<f64>>();
        let mut out = SoaVec::zeros(rows.len());
        assert!(normalise(&col(0), &col(1), &col(2), out.view_mut()));
        for (k, r) in rows.iter().enumerate() {
            assert_eq!(out.get(k), unit_direction(*r).unwrap(), "{r:?}");
        }
        for bad in [[0.0, 0.0, 0.0], [f64::NAN, 0.0, 1.0], [1e200, 0.0, 0.0]] {
            let mut one = SoaVec::zeros(1);
            assert!(!normalise(&[bad[0]], &[bad[1]], &[bad[2]], one.view_mut()), "{bad:?}");
        }
        assert_eq!(unit_direction([0.0, 0.0, 2.0]).unwrap(), Vec3::Z);
        assert_eq!(unit_direction([0.0, 1e-13, 0.0]), Err(BadDirection::Zero));
        assert_eq!(unit_direction([f64::NAN, 0.0, 1.0]), Err(BadDirection::NotFinite));
    }

    /// Whether `split_unit` takes these rows as unit length.
    fn is_unit(rows: &[[f32; 3]]) -> bool {
        split_unit(rows, SoaVec::zeros(rows.len()).view_mut())
    }

    /// A float32 row that `split_unit` takes as unit length is one `unit_direction` takes as given,
    /// so the shortcut gives the directions the normalising path gives; rows just outside fail it.
    #[test]
    fn the_float32_shortcut_is_within_the_tolerance() {
        let mut rng = Rng::new(12);
        let (mut passed, mut failed) = (0, 0);
        for _ in 0..400_000 {
            let d = rng.hemisphere().as_dvec3() * (1.0 + (rng.uniform_f64() - 0.5) * 2e-6);
            let v = d.as_vec3().to_array();
            if is_unit(&[v]) {
                passed += 1;
                assert_eq!(unit_direction(v.map(f64::from)).unwrap(), Vec3::from_array(v), "{v:?}");
            } else {
                failed += 1;
            }
        }
        // Lengths squared spread over 1 +- 2e-6: both outcomes are common.
        assert!(passed > 100_000 && failed > 100_000, "{passed} passed, {failed} failed");
        assert!(!is_unit(&[[f32::NAN, 0.0, 1.0]]) && !is_unit(&[[0.0, f32::INFINITY, 0.0]]));
    }

    /// The AVX transposes of eight rows and their plain versions agree, both ways.
    #[test]
    fn the_avx_transposes_equal_the_plain_ones() {
        let rows: [[f32; 3]; 8] = std::array::from_fn(|k| std::array::from_fn(|c| (10 * k + c) as f32));
        let plain = to_components::<false>(&rows);
        assert_eq!(plain[1][6], 61.0);
        let (mut back, mut plain_back) = ([[0.0; 3]; 8], [[0.0; 3]; 8]);
        to_rows::<false>(plain, &mut plain_back);
        assert_eq!(plain_back, rows);
        if simd_level() != SimdLevel::Baseline {
            assert_eq!(to_components::<true>(&rows), plain);
            to_rows::<true>(plain, &mut back);
            assert_eq!(back, rows);
        }
    }

    /// `eval_rows` gives `eval_batch`'s values on the normalised rows, whatever the strides, and
    /// names the first bad row.
    #[test]
    fn rows_equal_the_batch_of_their_directions() {
        let mut rng = Rng::new(9);
        let n = 2 * ROW_BLOCK + 5;
        let table: Vec<f64> =
            (0..6 * n).map(|k| if k % 3 == 2 { 0.2 + rng.uniform_f64() } else { rng.uniform_f64() - 0.5 }).collect();
        let unit = |k: usize, o: usize| {
            unit_direction([table[6 * k + o], table[6 * k + o + 1], table[6 * k + o + 2]]).unwrap()
        };
        let wi = SoaVec::from_vecs(&(0..n).map(|k| unit(k, 0)).collect::<Vec<_>>());
        let wo = SoaVec::from_vecs(&(0..n).map(|k| unit(k, 3)).collect::<Vec<_>>());
        let m = crate::presets::find("brushed_aluminium").unwrap().material();
        let mut want = SoaVec::zeros(n);
        eval_batch(&m, wi.view(), wo.view(), want.view_mut(), true);
        let mut got = vec![0f64; 3 * n];
        let rows = |offset| Rows { data: &table[..], stride: 6, offset };
        eval_rows(&m, rows(0), rows(3), true, &mut got).unwrap();
        for k in 0..n {
            assert_eq!(
                [got[3 * k], got[3 * k + 1], got[3 * k + 2]],
                [want.x[k] as f64, want.y[k] as f64, want.z[k] as f64]
            );
        }
        // Contiguous (N, 3) tables of either type, as numpy hands them over.
        let wi64: Vec<f64> = (0..n).flat_map(|k| table[6 * k..6 * k + 3].to_vec()).collect();
        let wo32: Vec<f32> = (0..n).flat_map(|k| [wo.x[k], wo.y[k], wo.z[k]]).collect();
        let mut packed = vec![0f32; 3 * n];
        let (a, b) = (Rows { data: &wi64[..], stride: 3, offset: 0 }, Rows { data: &wo32[..], stride: 3, offset: 0 });
        eval_rows(&m, a, b, true, &mut packed).unwrap();
        assert!((0..n).all(|k| packed[3 * k..3 * k + 3] == [want.x[k], want.y[k], want.z[k]]));
        // Float32 tables evaluated where they lie, with one row of twice unit length: its block
        // is redone, normalising the row.
        let wi32: Vec<f32> = (0..n).flat_map(|k| [wi.x[k], wi.y[k], wi.z[k]]).collect();
        let mut long = wo32.clone();
        long[3 * 9..3 * 9 + 3].iter_mut().for_each(|c| *c *= 2.0);
        let f32_rows = |data| Rows { data, stride: 3, offset: 0 };
        eval_rows(&m, f32_rows(&wi32[..]), f32_rows(&long[..]), true, &mut packed).unwrap();
        let row9 = unit_direction(long[27..30].iter().map(|&c| c as f64).collect::<Vec<_>>().try_into().unwrap());
        assert_eq!(packed[27..30], (m.eval(wi.get(9), row9.unwrap()) * wi.z[9]).to_array());
        assert!((0..n).filter(|&k| k != 9).all(|k| packed[3 * k..3 * k + 3] == [want.x[k], want.y[k], want.z[k]]));
        // One direction for every row: stride 0.
        let one = [0.0f32, 0.0, 1.0];
        let mut single = vec![0f32; 3 * n];
        eval_rows(&m, rows(0), Rows { data: &one[..], stride: 0, offset: 0 }, false, &mut single).unwrap();
        assert_eq!(single[3 * 7], m.eval(wi.get(7), Vec3::Z).x);
        let mut bad = table.clone();
        for k in [ROW_BLOCK + 3, 2 * ROW_BLOCK + 1] {
            bad[6 * k + 3..6 * k + 6].copy_from_slice(&[0.0; 3]);
        }
        let e = eval_rows(
            &m,
            Rows { data: &bad[..], stride: 6, offset: 0 },
            Rows { data: &bad[..], stride: 6, offset: 3 },
            false,
            &mut got,
        );
        assert_eq!(e, Err(BadRow { row: ROW_BLOCK + 3, input: 1, value: [0.0; 3], error: BadDirection::Zero }));
        // A NaN among unit rows of a contiguous table.
        let mut nan = wo32.clone();
        nan[3 * 5 + 1] = f32::NAN;
        let e = eval_rows(&m, a, Rows { data: &nan[..], stride: 3, offset: 0 }, false, &mut packed).unwrap_err();
        assert_eq!((e.row, e.input, e.error), (5, 1, BadDirection::NotFinite));
    }

    /// The specialised batch kernels give exactly what the scalar `Bsdf::eval` gives, for every
    /// preset and every model's defaults, with and without the cosine, on every SIMD level's path
    /// that this machine runs (the dispatcher picks the widest).
    #[test]
    fn batch_equals_scalar_for_every_material() {
        let mut rng = Rng::new(3);
        let n = 3 * CHUNK + 17; // several chunks and a ragged tail
        let (wi, wo): (Vec<Vec3>, Vec<Vec3>) = (0..n)
            .map(|k| {
                // Include below-horizon and grazing directions.
                let mut a = rng.hemisphere();
                let b = rng.hemisphere();
                if k % 7 == 0 {
                    a.z = -a.z;
                }
                if k % 11 == 0 {
                    a.z = 1e-7;
                }
                (a.normalize(), b)
            })
            .unzip();
        let (wi, wo) = (SoaVec::from_vecs(&wi), SoaVec::from_vecs(&wo));
        let mut materials: Vec<(String, Material)> =
            crate::presets::all().iter().map(|p| (p.name.clone(), p.material())).collect();
        for info in crate::MODELS.iter().filter(|m| m.name != "lafortune") {
            let m = Material::from_value(&serde_json::json!({"model": info.name}), "test").unwrap();
            materials.push((info.name.to_string(), m));
        }
        for (d, g, f) in [
            ("beckmann", "v_cavity", "schlick"),
            ("ggx", "smith_correlated", "conductor"),
            ("beckmann", "smith_separable", "none"),
        ] {
            let json = serde_json::json!({"model": "cook_torrance", "distribution": d, "shadowing": g, "fresnel": f, "diffuse": 0.1});
            materials.push((format!("cook_torrance {d} {g} {f}"), Material::from_value(&json, "test").unwrap()));
        }
        // A measured material (a small synthetic MERL file), through the same chunked loop.
        let merl = std::env::temp_dir().join(format!("lobes-batch-{}.binary", std::process::id()));
        std::fs::write(
            &merl,
            crate::measured::merl::encode([6, 4, 8], |c, [h, d, p]| (100 + c + h * 32 + d * 8 + p) as f64),
        )
        .unwrap();
        let json = serde_json::json!({"model": "measured", "file": merl});
        materials.push(("measured".into(), Material::from_value(&json, "test").unwrap()));
        // A Lafortune lobe whose channels' signs differ (the general form of its kernel).
        let mixed = serde_json::json!({"model": "lafortune", "diffuse": 0.1, "lobes": [
            {"cxy": [-1.0, 0.9, -0.8], "cz": [0.9, 1.0, -0.3], "n": [12.0, 40.0, 3.0]},
            {"cxy": -1.02, "cz": 1.01, "n": 150.0}]});
        materials.push(("lafortune, mixed signs".into(), Material::from_value(&mixed, "test").unwrap()));
        for v in ["ward", "duer"] {
            materials.push((
                format!("ward {v}"),
                Material::from_value(&serde_json::json!({"model": "ward", "variant": v}), "test").unwrap(),
            ));
        }
        // The same directions as (N, 3) float32 tables, which eval_rows takes as unit length.
        let table = |s: &SoaVec| (0..n).map(|k| s.get(k).to_array()).collect::<Vec<_>>();
        let (wi_rows, wo_rows) = (table(&wi), table(&wo));
        assert!(is_unit(&wi_rows) && is_unit(&wo_rows), "the tables should take the shortcut");
        fn rows(t: &[[f32; 3]]) -> Rows<'_, f32> {
            Rows { data: t.as_flattened(), stride: 3, offset: 0 }
        }
        let mut out = SoaVec::zeros(n);
        let mut interleaved = vec![0f32; 3 * n];
        for (name, m) in &materials {
            for cosine in [false, true] {
                eval_batch(m, wi.view(), wo.view(), out.view_mut(), cosine);
                eval_rows(m, rows(&wi_rows), rows(&wo_rows), cosine, &mut interleaved).unwrap();
                for k in 0..n {
                    let mut want = m.eval(wi.get(k), wo.get(k));
                    if cosine {
                        want *= wi.get(k).z.max(0.0);
                    }
                    assert_eq!(out.get(k), want, "{name} (cosine {cosine}) pair {k}: batch differs from scalar");
                    let got = Vec3::from_slice(&interleaved[3 * k..3 * k + 3]);
                    assert_eq!(got, want, "{name} (cosine {cosine}) pair {k}: rows in place differ from scalar");
                }
            }
        }
    }
}
