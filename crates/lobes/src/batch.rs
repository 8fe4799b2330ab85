//! Parallel, vectorised batch evaluation: the path `lobes eval --dirs` and `lobes bench` use.
//!
//! Directions and results are structure-of-arrays `f32` (one slice per component), so the compiler
//! turns the per-pair loop into SIMD code: every model's `eval` is `#[inline(always)]` and uses
//! only arithmetic and the vectorisable functions of [`crate::math`]. The loop is compiled three
//! times (AVX-512, AVX2+FMA, baseline x86-64 or the target's default) and the widest one the CPU
//! supports is chosen at run time. Rayon splits the pairs into chunks across threads.

use crate::bsdf::Bsdf;
use crate::material::Material;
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
        SoaVec { x: v.iter().map(|v| v.x).collect(), y: v.iter().map(|v| v.y).collect(), z: v.iter().map(|v| v.z).collect() }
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

impl Soa<'_> {
    fn len(&self) -> usize {
        self.x.len()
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
    out.x
        .par_chunks_mut(CHUNK)
        .zip(out.y.par_chunks_mut(CHUNK))
        .zip(out.z.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, ((ox, oy), oz))| {
            let r = c * CHUNK..(c * CHUNK + ox.len());
            let wi = Soa { x: &wi.x[r.clone()], y: &wi.y[r.clone()], z: &wi.z[r.clone()] };
            let wo = Soa { x: &wo.x[r.clone()], y: &wo.y[r.clone()], z: &wo.z[r] };
            eval_chunk(m, wi, wo, SoaMut { x: ox, y: oy, z: oz }, cosine);
        });
}

/// One chunk: picks the model's monomorphic loop.
fn eval_chunk(m: &Material, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    match m {
        Material::Lambert(b) => dispatch(b, wi, wo, out, cosine),
        Material::Phong(b) => dispatch(b, wi, wo, out, cosine),
        Material::BlinnPhong(b) => dispatch(b, wi, wo, out, cosine),
        Material::Lafortune(b) => dispatch(b, wi, wo, out, cosine),
        Material::Banks(b) => dispatch(b, wi, wo, out, cosine),
        Material::Ward(b) => dispatch(b, wi, wo, out, cosine),
        Material::CookTorrance(b) => dispatch(b, wi, wo, out, cosine),
        Material::AshikhminShirley(b) => dispatch(b, wi, wo, out, cosine),
        Material::KajiyaKay(b) => dispatch(b, wi, wo, out, cosine),
        Material::Fakefur(b) => dispatch(b, wi, wo, out, cosine),
    }
}

#[inline(always)]
fn kernel<B: Bsdf>(b: &B, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    let n = out.x.len();
    let (wix, wiy, wiz) = (&wi.x[..n], &wi.y[..n], &wi.z[..n]);
    let (wox, woy, woz) = (&wo.x[..n], &wo.y[..n], &wo.z[..n]);
    let (ox, oy, oz) = (&mut out.x[..n], &mut out.y[..n], &mut out.z[..n]);
    for k in 0..n {
        let i = Vec3::new(wix[k], wiy[k], wiz[k]);
        let o = Vec3::new(wox[k], woy[k], woz[k]);
        let mut f = b.eval(i, o);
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
fn kernel_avx512<B: Bsdf>(b: &B, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    kernel(b, wi, wo, out, cosine)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2<B: Bsdf>(b: &B, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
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

fn dispatch<B: Bsdf>(b: &B, wi: Soa, wo: Soa, out: SoaMut, cosine: bool) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports the features these functions were compiled for (checked above).
        SimdLevel::Avx512 => return unsafe { kernel_avx512(b, wi, wo, out, cosine) },
        SimdLevel::Avx2 => return unsafe { kernel_avx2(b, wi, wo, out, cosine) },
        SimdLevel::Baseline => {}
    }
    kernel(b, wi, wo, out, cosine)
}
