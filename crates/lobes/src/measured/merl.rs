//! MERL BRDF database files (`.binary`), isotropic.
//!
//! Citation: W. Matusik, H. Pfister, M. Brand and L. McMillan, 2003, "A Data-Driven Reflectance
//! Model", ACM TOG 22(3) (SIGGRAPH 2003); the layout is that of the database's reader
//! (`BRDFRead.cpp`), summarised in the reference formulas.
//!
//! # Format
//! Three `int32` extents `(n_theta_h, n_theta_d, n_phi_d)` (90, 90, 180 in the database), then
//! three planes of `n_theta_h n_theta_d n_phi_d` `float64` values, all red, then green, then blue,
//! little-endian. Each value times its channel's scale (1/1500, 1.15/1500, 1.66/1500) is f in
//! 1/sr; a negative value means "not measured" and reads as 0.
//!
//! # Evaluation (the database's, nearest bin)
//! Rusinkiewicz's half/difference angles of (wi = light, wo = viewer): `h = normalize(wi + wo)`,
//! `theta_h`, `phi_h` its angles; `d` is `wi` turned by `-phi_h` about the normal and by
//! `-theta_h` about the bitangent, with angles `theta_d`, `phi_d`. `phi_d` is folded into
//! [0, pi) by adding pi (the database uses reciprocity to store half of it). The bin is
//! `i_theta_h = floor(sqrt(theta_h / (pi/2)) n_theta_h)`, `i_theta_d = floor(theta_d / (pi/2)
//! n_theta_d)`, `i_phi_d = floor(phi_d / pi n_phi_d)`, each clamped to its range, and the value
//! is the bin's (no interpolation, as the database's reader).
//!
//! # Sampling (lobes' scheme; exact pdf)
//! A mixture: with probability 1/4 a cosine-weighted direction; otherwise a half vector `h` from
//! the data's own distribution over the `theta_h` bins, reflected: `wi = 2 (wo.h) h - wo`. Bin
//! `i` spans `theta_h` from `(i/n)^2 pi/2` to `((i+1)/n)^2 pi/2`, a band of solid angle `A_i`; it
//! is chosen with probability `P_i` proportional to `A_i cos(theta_h) L_i`, where `L_i` is the
//! mean luminance of the data in that bin over `theta_d < 45` degrees and every `phi_d` (the
//! microfacet distribution's shape, read from the data); within the band `cos theta_h` and
//! `phi_h` are uniform, so the half vector's density is `P_i / A_i`. The solid-angle density of
//! `wi` is `pdf = cos_i / (4 pi) + (3/4) P_i / (A_i 4 (wo.h))`, exact, and positive wherever f
//! is (the cosine term covers the hemisphere).

use crate::bsdf::{Bsdf, MIN_COS, Sample, above, cosine_hemisphere, cosine_pdf, half_vector};
use crate::params::MaterialError;
use crate::sampling::{finish, lum};
use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI};

/// The channels' scales from stored values to 1/sr (the database's reader).
pub const SCALE: [f64; 3] = [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0];

/// The database's extents.
pub const DATABASE_EXTENTS: [usize; 3] = [90, 90, 180];

/// The largest extent accepted: finer than any measurement, and it bounds the allocation by the
/// file's length check too.
const MAX_EXTENT: usize = 4096;

/// The probability of a cosine-weighted sample in the mixture.
const COSINE_SHARE: f32 = 0.25;

/// A MERL material.
#[derive(Debug, Clone, PartialEq)]
pub struct Merl {
    /// (n_theta_h, n_theta_d, n_phi_d).
    pub extents: [usize; 3],
    /// f per bin, RGB interleaved, index `i_phi_d + n_phi_d (i_theta_d + n_theta_d i_theta_h)`.
    values: Vec<[f32; 3]>,
    /// Bins not measured (negative in the file).
    pub missing: usize,
    /// The cumulative probabilities of the theta_h bins (n_theta_h + 1 values, from 0 to 1).
    cdf: Vec<f32>,
}

/// Rotates `v` by `angle` about the unit `axis` (Rodrigues' formula).
fn rotate(v: Vec3, axis: Vec3, angle: f32) -> Vec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis * axis.dot(v) * (1.0 - c) + axis.cross(v) * s
}

/// The bin index of `x` in [0, 1) scaled to `n` bins, clamped.
fn bin(x: f32, n: usize) -> usize {
    // The float-to-int cast saturates: negative and NaN give 0.
    ((x * n as f32) as usize).min(n - 1)
}

/// The edges of theta_h bin `i` of `n`.
fn band(i: usize, n: usize) -> (f32, f32) {
    let edge = |k: usize| (k as f32 / n as f32).powi(2) * FRAC_PI_2;
    (edge(i), edge(i + 1))
}

/// The solid angle of the band between elevations `a` < `b`.
fn band_area(a: f32, b: f32) -> f32 {
    2.0 * PI * (a.cos() - b.cos())
}

impl Merl {
    /// Reads a MERL file held in `bytes`; `origin` names it in errors.
    pub fn parse(bytes: &[u8], origin: &str) -> Result<Merl, MaterialError> {
        let err = |field: &str, message: String| MaterialError { origin: origin.into(), field: field.into(), message };
        if bytes.len() < 12 {
            return Err(err(
                "",
                format!("truncated MERL file: {} bytes, shorter than its 12-byte header", bytes.len()),
            ));
        }
        let extent = |k: usize| i32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().expect("four bytes"));
        let mut extents = [0usize; 3];
        for (k, name) in ["n_theta_h", "n_theta_d", "n_phi_d"].iter().enumerate() {
            let e = extent(k);
            if !(1..=MAX_EXTENT as i32).contains(&e) {
                return Err(err(
                    name,
                    format!("header extent {e}; allowed 1 to {MAX_EXTENT} (the database's files have 90, 90, 180)"),
                ));
            }
            extents[k] = e as usize;
        }
        let n = extents.iter().product::<usize>();
        let expected = 12 + 3 * 8 * n;
        if bytes.len() != expected {
            return Err(err(
                "",
                format!(
                    "is {} bytes, but extents {extents:?} need {expected} (12 + 3 x 8 x {n}); truncated or not a MERL file",
                    bytes.len()
                ),
            ));
        }
        let value = |k: usize| f64::from_le_bytes(bytes[12 + 8 * k..20 + 8 * k].try_into().expect("eight bytes"));
        let mut values = vec![[0.0f32; 3]; n];
        let mut missing = 0;
        for (c, channel) in ["red", "green", "blue"].iter().enumerate() {
            for (i, v) in values.iter_mut().enumerate() {
                let x = value(c * n + i);
                if !x.is_finite() {
                    return Err(err(
                        channel,
                        format!("value {i} of the {channel} plane is {x}; allowed finite values"),
                    ));
                }
                if x < 0.0 {
                    missing += usize::from(c == 0);
                } else if x * SCALE[c] > super::MAX_VALUE {
                    return Err(err(
                        channel,
                        format!(
                            "value {i} of the {channel} plane is {x:e}, f = {:e} 1/sr after the channel's scale; \
                             allowed up to {:e} 1/sr",
                            x * SCALE[c],
                            super::MAX_VALUE
                        ),
                    ));
                } else {
                    v[c] = (x * SCALE[c]) as f32;
                }
            }
        }
        let cdf = theta_h_cdf(&values, extents);
        Ok(Merl { extents, values, missing, cdf })
    }

    /// The bin of a direction pair (wi toward the light, wo toward the viewer).
    fn index(&self, wi: Vec3, wo: Vec3) -> Option<usize> {
        let h = half_vector(wi, wo)?;
        let theta_h = h.z.clamp(-1.0, 1.0).acos();
        let phi_h = h.y.atan2(h.x);
        let d = rotate(rotate(wi, Vec3::Z, -phi_h), Vec3::Y, -theta_h);
        let theta_d = d.z.clamp(-1.0, 1.0).acos();
        let mut phi_d = d.y.atan2(d.x);
        if phi_d < 0.0 {
            phi_d += PI;
        }
        let [nh, nd, np] = self.extents;
        let ih = bin((theta_h / FRAC_PI_2).sqrt(), nh);
        let id = bin(theta_d / FRAC_PI_2, nd);
        let ip = bin(phi_d / PI, np);
        Some(ip + np * (id + nd * ih))
    }

    /// The half vector's density per steradian (the mixture's second part).
    fn half_pdf(&self, h: Vec3) -> f32 {
        let nh = self.extents[0];
        let i = bin((h.z.clamp(-1.0, 1.0).acos() / FRAC_PI_2).sqrt(), nh);
        let (a, b) = band(i, nh);
        (self.cdf[i + 1] - self.cdf[i]) / band_area(a, b)
    }
}

/// The theta_h bins' cumulative probabilities (see the module docs).
fn theta_h_cdf(values: &[[f32; 3]], [nh, nd, np]: [usize; 3]) -> Vec<f32> {
    // theta_d below 45 degrees: there f is closest to the distribution of normals (no grazing
    // Fresnel or shadowing). At least one bin.
    let near = nd.div_ceil(2);
    let mut weights: Vec<f64> = (0..nh)
        .map(|i| {
            let rows = &values[i * nd * np..(i * nd + near) * np];
            let mean = rows.iter().map(|v| f64::from(lum(Vec3::from_array(*v)))).sum::<f64>() / rows.len() as f64;
            let (a, b) = band(i, nh);
            f64::from(band_area(a, b)) * f64::from(0.5 * (a + b)).cos() * mean
        })
        .collect();
    let total: f64 = weights.iter().sum();
    if !(total > 0.0) {
        // No data: fall back to the bands' cosine-weighted areas.
        weights = (0..nh)
            .map(|i| {
                let (a, b) = band(i, nh);
                f64::from(band_area(a, b)) * f64::from(0.5 * (a + b)).cos()
            })
            .collect();
    }
    let total: f64 = weights.iter().sum();
    let mut cdf = Vec::with_capacity(nh + 1);
    let mut run = 0.0;
    cdf.push(0.0);
    for w in &weights {
        run += w / total;
        cdf.push(run as f32);
    }
    cdf[nh] = 1.0;
    cdf
}

impl Bsdf for Merl {
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        self.index(wi, wo).map_or(Vec3::ZERO, |i| Vec3::from_array(self.values[i]))
    }

    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if wo.z <= MIN_COS {
            return None;
        }
        let wi = if u[2] < COSINE_SHARE {
            cosine_hemisphere(u[0], u[1])
        } else {
            let nh = self.extents[0];
            // The bin whose cumulative range holds u[0], then u[0]'s place inside it.
            let i = self.cdf.partition_point(|&c| c <= u[0]).clamp(1, nh) - 1;
            let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
            let t = if c1 > c0 { ((u[0] - c0) / (c1 - c0)).clamp(0.0, 1.0) } else { 0.5 };
            let (a, b) = band(i, nh);
            let cos_t = a.cos() - t * (a.cos() - b.cos());
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let (s, c) = (2.0 * PI * u[1]).sin_cos();
            let h = Vec3::new(c * sin_t, s * sin_t, cos_t);
            2.0 * wo.dot(h) * h - wo
        };
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        let Some(h) = half_vector(wi, wo) else { return 0.0 };
        COSINE_SHARE * cosine_pdf(wi) + (1.0 - COSINE_SHARE) * self.half_pdf(h) / (4.0 * wo.dot(h))
    }
}

/// Encodes a MERL file (for tests and tools that write small synthetic materials): `f` gives the
/// stored value of each channel at bin `(i_theta_h, i_theta_d, i_phi_d)`.
pub fn encode(extents: [usize; 3], f: impl Fn(usize, [usize; 3]) -> f64) -> Vec<u8> {
    let [nh, nd, np] = extents;
    let mut out = Vec::with_capacity(12 + 24 * nh * nd * np);
    for e in extents {
        out.extend_from_slice(&(e as i32).to_le_bytes());
    }
    for c in 0..3 {
        for ih in 0..nh {
            for id in 0..nd {
                for ip in 0..np {
                    out.extend_from_slice(&f(c, [ih, id, ip]).to_le_bytes());
                }
            }
        }
    }
    out
}
