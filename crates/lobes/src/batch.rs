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
use crate::models::lambert::Lambert;
use crate::models::measured::Measured;
use crate::models::ward::{Ward, WardVariant};
use glam::Vec3;
use rayon::prelude::*;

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

/// Largest |len^2 - 1| of a direction that [`unit_direction`] takes as unit length: then |len - 1|
/// < 2^-26, so dividing by len moves each component by less than half an f32 ulp, and an
/// f32-representable component (any float32 input) rounds back to itself. Skipping the square
/// root and divisions for such input gives the same directions, several times faster.
const UNIT_LEN2_TOLERANCE: f64 = 1.0 / (1u64 << 25) as f64;

/// A direction given as three f64 numbers, normalised in f64 and then rounded to f32: how every
/// front end (`lobes eval --dirs`, Python's `Material.eval`) turns input into the evaluator's
/// directions, so that they agree bit for bit.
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

/// Pairs per task of [`eval_rows`]: small enough that a task's directions and values stay in the
/// L2 cache between normalising, evaluating and writing out.
const ROW_CHUNK: usize = 4096;

/// [`eval_batch`] over directions as rows of numbers, normalised by [`unit_direction`], writing
/// interleaved RGB (`out[3 k..3 k + 3]`), in one parallel pass: each task normalises, evaluates
/// and writes its pairs while they are in cache. The values are those of [`eval_batch`] on the
/// normalised directions. A row that is not a direction is an error (the first in row order).
///
/// # Panics
/// If a table holds fewer rows than `out` (a caller bug, not bad data).
pub fn eval_rows<A, B, O>(m: &Material, wi: Rows<A>, wo: Rows<B>, cosine: bool, out: &mut [O]) -> Result<(), BadRow>
where
    A: Copy + Into<f64> + Sync,
    B: Copy + Into<f64> + Sync,
    O: From<f32> + Copy + Send,
{
    let n = out.len() / 3;
    let rows_needed = |len: usize, stride: usize, offset: usize| n == 0 || len >= (n - 1) * stride + offset + 3;
    assert!(rows_needed(wi.data.len(), wi.stride, wi.offset), "eval_rows: wi has too few rows");
    assert!(rows_needed(wo.data.len(), wo.stride, wo.offset), "eval_rows: wo has too few rows");
    out.par_chunks_mut(3 * ROW_CHUNK)
        .enumerate()
        .map(|(c, o)| {
            let (base, len) = (c * ROW_CHUNK, o.len() / 3);
            let (mut a, mut b, mut f) = (SoaVec::zeros(len), SoaVec::zeros(len), SoaVec::zeros(len));
            fill_rows(&wi, 0, base, &mut a)?;
            fill_rows(&wo, 1, base, &mut b)?;
            eval_chunk(m, a.view(), b.view(), f.view_mut(), cosine);
            for (k, rgb) in o.chunks_exact_mut(3).enumerate() {
                rgb.copy_from_slice(&[f.x[k].into(), f.y[k].into(), f.z[k].into()]);
            }
            Ok(())
        })
        .reduce(
            || Ok(()),
            |x: Result<(), BadRow>, y| match (x, y) {
                (Err(a), Err(b)) => Err(if (a.row, a.input) <= (b.row, b.input) { a } else { b }),
                (Err(a), _) | (_, Err(a)) => Err(a),
                _ => Ok(()),
            },
        )
}

/// Rows `base..base + d.len()` of `rows`, normalised into `d`.
fn fill_rows<T: Copy + Into<f64>>(rows: &Rows<T>, input: usize, base: usize, d: &mut SoaVec) -> Result<(), BadRow> {
    for j in 0..d.len() {
        let at = (base + j) * rows.stride + rows.offset;
        let v = [rows.data[at].into(), rows.data[at + 1].into(), rows.data[at + 2].into()];
        let u = unit_direction(v).map_err(|error| BadRow { row: base + j, input, value: v, error })?;
        (d.x[j], d.y[j], d.z[j]) = (u.x, u.y, u.z);
    }
    Ok(())
}

impl Soa<'_> {
    fn len(&self) -> usize {
        self.x.len()
    }
}

/// `N` vectors as three fixed-size component arrays: the lanes of a packet of samples (the
/// renderer's and the environment sampler's). Loops over `0..N` that read and write lanes through
/// [`Lanes3::get`] and [`Lanes3::set`] vectorise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lanes3<const N: usize> {
    pub x: [f32; N],
    pub y: [f32; N],
    pub z: [f32; N],
}

impl<const N: usize> Lanes3<N> {
    pub const ZERO: Lanes3<N> = Lanes3 { x: [0.0; N], y: [0.0; N], z: [0.0; N] };

    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Lanes3<N> {
        Lanes3 { x: [v.x; N], y: [v.y; N], z: [v.z; N] }
    }

    #[inline(always)]
    pub fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    #[inline(always)]
    pub fn set(&mut self, k: usize, v: Vec3) {
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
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
            let wi = Soa { x: &wi.x[r.clone()], y: &wi.y[r.clone()], z: &wi.z[r.clone()] };
            let wo = Soa { x: &wo.x[r.clone()], y: &wo.y[r.clone()], z: &wo.z[r] };
            eval_chunk(m, wi, wo, SoaMut { x: ox, y: oy, z: oz }, cosine);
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

fn ct_chunk(m: &CookTorrance, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    match m.distribution {
        Distribution::Ggx => ct_shadowing::<0>(m, wi, wo, out, cosine),
        Distribution::Beckmann => ct_shadowing::<1>(m, wi, wo, out, cosine),
    }
}

fn ct_shadowing<const D: u8>(m: &CookTorrance, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    match m.shadowing {
        Shadowing::SmithSeparable => ct_fresnel::<D, 0>(m, wi, wo, out, cosine),
        Shadowing::SmithCorrelated => ct_fresnel::<D, 1>(m, wi, wo, out, cosine),
        Shadowing::VCavity => ct_fresnel::<D, 2>(m, wi, wo, out, cosine),
    }
}

fn ct_fresnel<const D: u8, const S: u8>(m: &CookTorrance, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    match m.fresnel {
        Fresnel::None => dispatch(FixedCt::<D, S, 0>(*m), wi, wo, out, cosine),
        Fresnel::Schlick => dispatch(FixedCt::<D, S, 1>(*m), wi, wo, out, cosine),
        Fresnel::Conductor => dispatch(FixedCt::<D, S, 2>(*m), wi, wo, out, cosine),
    }
}

/// Lafortune, one pass per lobe over the chunk: a loop over the lobes inside the loop over pairs
/// would not vectorise. The passes add the terms in the same order as [`Bsdf::eval`], so the
/// results are identical.
fn lafortune_chunk(m: &Lafortune, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    let last = m.lobes.len() - 1;
    let SoaMut { x, y, z } = out;
    // The passes run block by block, so that a block's directions and values stay in the L1/L2
    // cache from one lobe's pass to the next instead of streaming the whole chunk from memory
    // once per lobe.
    for (b, ((x, y), z)) in
        x.chunks_mut(LOBE_BLOCK).zip(y.chunks_mut(LOBE_BLOCK)).zip(z.chunks_mut(LOBE_BLOCK)).enumerate()
    {
        let r = b * LOBE_BLOCK..b * LOBE_BLOCK + x.len();
        let wi = Soa { x: &wi.x[r.clone()], y: &wi.y[r.clone()], z: &wi.z[r.clone()] };
        let wo = Soa { x: &wo.x[r.clone()], y: &wo.y[r.clone()], z: &wo.z[r] };
        dispatch(Plain(Lambert { albedo: m.diffuse }), wi, wo, SoaMut { x: &mut *x, y: &mut *y, z: &mut *z }, false);
        for (k, lobe) in m.lobes.iter().enumerate() {
            dispatch(AddLobe(*lobe), wi, wo, SoaMut { x: &mut *x, y: &mut *y, z: &mut *z }, cosine && k == last);
        }
    }
}

/// Pairs per block of the Lafortune passes: 1024 pairs of directions and values are 36 KiB.
const LOBE_BLOCK: usize = 1024;

/// One Lafortune lobe added to the value already in the output.
#[derive(Clone, Copy)]
struct AddLobe(Lobe);

impl PairOp for AddLobe {
    const READS_PREV: bool = true;
    #[inline(always)]
    fn apply(&self, wi: Vec3, wo: Vec3, prev: Vec3) -> Vec3 {
        // The lobe is evaluated on every pair and then selected: a branch around it would keep
        // the loop scalar.
        let lobe = self.0.eval(wi, wo);
        if above(wi, wo) { prev + lobe } else { prev }
    }
}

/// One chunk: picks the model's monomorphic loop.
fn eval_chunk(m: &Material, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    match m {
        Material::Lambert(b) => dispatch(Plain(*b), wi, wo, out, cosine),
        Material::Phong(b) => dispatch(Plain(*b), wi, wo, out, cosine),
        Material::BlinnPhong(b) => dispatch(Plain(*b), wi, wo, out, cosine),
        Material::Lafortune(b) => lafortune_chunk(b, wi, wo, out, cosine),
        Material::Banks(b) => dispatch(Plain(*b), wi, wo, out, cosine),
        Material::Ward(b) => match b.variant {
            WardVariant::Ward => dispatch(FixedWard::<0>(*b), wi, wo, out, cosine),
            WardVariant::Duer => dispatch(FixedWard::<1>(*b), wi, wo, out, cosine),
            WardVariant::Balanced => dispatch(FixedWard::<2>(*b), wi, wo, out, cosine),
        },
        Material::CookTorrance(b) => ct_chunk(b, wi, wo, out, cosine),
        Material::AshikhminShirley(b) => dispatch(Plain(*b), wi, wo, out, cosine),
        Material::KajiyaKay(b) => dispatch(Plain(*b), wi, wo, out, cosine),
        Material::Measured(b) => dispatch(Tabulated(b), wi, wo, out, cosine),
        Material::Fakefur(b) => {
            // Two passes over the chunk: the skin's own loop, then the hair layer over it.
            let SoaMut { x, y, z } = out;
            eval_chunk(&b.skin, wi, wo, SoaMut { x: &mut *x, y: &mut *y, z: &mut *z }, false);
            dispatch(HairOverSkin(b.hair), wi, wo, SoaMut { x, y, z }, cosine)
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

/// An elementwise operation for [`zip_map`]. Like [`PairOp`], `apply` is `#[inline(always)]` in
/// every implementation: a closure would be compiled on its own, outside the SIMD-enabled loop
/// (and its `floor` would become a call into the C library).
pub trait Elementwise: Copy {
    fn apply(&self, a: f32, b: f32, c: f32) -> f32;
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

    /// The unit-length shortcut of `unit_direction` changes nothing for float32 input: a
    /// direction within 2^-25 of unit length squared comes out as the full normalisation gives it.
    #[test]
    fn unit_shortcut_equals_normalising() {
        let mut rng = Rng::new(5);
        for k in 0..200_000 {
            let d = rng.hemisphere();
            // Nudge the length by up to ~2^-24 either way so both branches are exercised.
            let s = 1.0 + (rng.uniform() - 0.5) * 1.2e-7 * (k % 3) as f32;
            let v = [(d.x * s) as f64, (d.y * s) as f64, (d.z * s) as f64];
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let full = Vec3::new((v[0] / len) as f32, (v[1] / len) as f32, (v[2] / len) as f32);
            assert_eq!(unit_direction(v).unwrap(), full, "{v:?}");
        }
        assert_eq!(unit_direction([0.0, 0.0, 2.0]).unwrap(), Vec3::Z);
        assert_eq!(unit_direction([0.0, 1e-13, 0.0]), Err(BadDirection::Zero));
        assert_eq!(unit_direction([f64::NAN, 0.0, 1.0]), Err(BadDirection::NotFinite));
    }

    /// `eval_rows` gives `eval_batch`'s values on the normalised rows, whatever the strides, and
    /// names the first bad row.
    #[test]
    fn rows_equal_the_batch_of_their_directions() {
        let mut rng = Rng::new(9);
        let n = 2 * ROW_CHUNK + 5;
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
        // One direction for every row: stride 0.
        let one = [0.0f32, 0.0, 1.0];
        let mut single = vec![0f32; 3 * n];
        eval_rows(&m, rows(0), Rows { data: &one[..], stride: 0, offset: 0 }, false, &mut single).unwrap();
        assert_eq!(single[3 * 7], m.eval(wi.get(7), Vec3::Z).x);
        let mut bad = table.clone();
        for k in [ROW_CHUNK + 3, 2 * ROW_CHUNK + 1] {
            bad[6 * k + 3..6 * k + 6].copy_from_slice(&[0.0; 3]);
        }
        let e = eval_rows(
            &m,
            Rows { data: &bad[..], stride: 6, offset: 0 },
            Rows { data: &bad[..], stride: 6, offset: 3 },
            false,
            &mut got,
        );
        assert_eq!(e, Err(BadRow { row: ROW_CHUNK + 3, input: 1, value: [0.0; 3], error: BadDirection::Zero }));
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
        for v in ["ward", "duer"] {
            materials.push((
                format!("ward {v}"),
                Material::from_value(&serde_json::json!({"model": "ward", "variant": v}), "test").unwrap(),
            ));
        }
        let mut out = SoaVec::zeros(n);
        for (name, m) in &materials {
            for cosine in [false, true] {
                eval_batch(m, wi.view(), wo.view(), out.view_mut(), cosine);
                for k in 0..n {
                    let mut want = m.eval(wi.get(k), wo.get(k));
                    if cosine {
                        want *= wi.get(k).z.max(0.0);
                    }
                    assert_eq!(out.get(k), want, "{name} (cosine {cosine}) pair {k}: batch differs from scalar");
                }
            }
        }
    }
}
