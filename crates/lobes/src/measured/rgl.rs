//! RGL material database BSDFs (`.bsdf`, RGB variant), isotropic and anisotropic.
//!
//! Citation: J. Dupuy and W. Jakob, 2018, "An Adaptive Parameterization for Efficient Material
//! Acquisition and Rendering", ACM TOG 37(6) (SIGGRAPH Asia), section 5. Format and evaluation as
//! in the database's reference loader (`powitacq_rgb.h` / `.inl` in rgl-epfl/brdf-loader) and
//! Mitsuba 3's `measured` plugin; the file layout is in [`super::tensor`].
//!
//! # Evaluation
//! The tables are parameterised by the direction the acquisition starts from, which is the
//! viewer: the reference loader's `wi` is our `wo` (see [`crate::bsdf`]), and its sampler draws
//! the light direction. With `v = wo`, `l = wi`, half vector `m`, elevation `theta` and azimuth
//! `phi` of each, and the unit-square coordinates `u(theta) = sqrt(2 theta / pi)`,
//! `u(phi) = (phi + pi) / (2 pi)`:
//!
//! `f(l, v) cos_l = max(0, rgb(s)) ndf(u_m) / (4 sigma(u_v))`, where `s = vndf^-1(u_m)`
//!
//! is the point of the unit square that the visible-NDF warp (conditioned on the viewing
//! elevation and azimuth) maps to `u_m`; `rgb` is tabulated over that square per viewing
//! direction and interpolated bilinearly (and linearly between viewing directions). For
//! isotropic files `u_m` takes the azimuth relative to the viewer's, `phi_m - phi_v`, wrapped to
//! [0, 1). Negative `rgb` values (out of gamut in the spectral source) are clamped to 0, as the
//! reference does. The `ndf / (4 sigma)` factor applies when the file's `jacobian` flag is set
//! (every published file sets it; Mitsuba honours the flag, the reference loader assumes it).
//! The tables hold f times the light's cosine, so lobes divides by it: the reference loader
//! documents its `eval` as "f_r * cos", Mitsuba's `measured` returns the same value from its
//! (cosine-weighted) eval, and pbrt-v4's measured BxDF divides by the cosine too.
//! Anisotropic files that store only a half or a quarter of the azimuths (`reduction` 2 or 4)
//! are folded by the mirror symmetry they rely on, as Mitsuba does.
//!
//! # Sampling (the database's own)
//! For the viewer `v`: a point of the unit square from the luminance table (conditioned on `v`),
//! warped by the visible NDF to `u_m`, gives the half vector `m`, and `l = 2 (m.v) m - v`. The
//! density in solid angle is `pdf_vndf(u_m) pdf_lum(s) / (2 pi^2 u_theta sin theta_m 4 (v.m))`:
//! `d omega_m = 2 pi^2 u_theta sin theta_m du_theta du_phi` from the square's mapping, and the
//! reflection's `d omega_l = 4 (v.m) d omega_m`.
//!
//! Elevations are computed as `2 asin(|d - z| / 2)` (Mitsuba's form), which keeps full precision
//! near the normal, where `acos(d.z)` loses it.

use super::MAX_VALUE;
use super::tensor::{Dtype, TensorFile};
use super::warp::{Axes, Warp2d};
use crate::bsdf::{Bsdf, Sample, above, half_vector};
use crate::params::MaterialError;
use crate::sampling::finish;
use glam::Vec3;
use std::f32::consts::PI;

/// A measured RGL material, ready to evaluate and sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Rgl {
    /// The file's own description of the material.
    pub description: String,
    /// Viewing elevations and azimuths at which the tables were measured.
    pub theta_i: Vec<f32>,
    pub phi_i: Vec<f32>,
    ndf: Warp2d,
    sigma: Warp2d,
    vndf: Warp2d,
    luminance: Warp2d,
    rgb: Warp2d,
    /// Table resolutions for `lobes info`: ndf, vndf and rgb (height x width).
    pub resolution: [[usize; 2]; 3],
    pub isotropic: bool,
    jacobian: bool,
    /// Azimuthal symmetry of anisotropic data: 1 (none), 2 or 4 (mirror folds).
    pub reduction: u32,
}

fn u2theta(u: f32) -> f32 {
    u * u * (PI / 2.0)
}

fn u2phi(u: f32) -> f32 {
    (2.0 * u - 1.0) * PI
}

fn theta2u(theta: f32) -> f32 {
    (theta * (2.0 / PI)).sqrt()
}

fn phi2u(phi: f32) -> f32 {
    (phi + PI) * (0.5 / PI)
}

/// The angle between `d` and the normal, accurate near the normal.
fn elevation(d: Vec3) -> f32 {
    let chord = (d.x * d.x + d.y * d.y + (d.z - 1.0) * (d.z - 1.0)).sqrt();
    // A chord of a unit vector is at most 2; rounding can exceed it by an ulp.
    2.0 * (0.5 * chord).min(1.0).asin()
}

/// The solid-angle Jacobian of the half-vector square and of the reflection about `m`.
fn jacobian(u_theta: f32, sin_theta_m: f32, v_dot_m: f32) -> f32 {
    // The reference's floor: at the normal (u_theta = 0) the square's mapping is singular, and
    // the floor keeps the density finite there.
    (2.0 * PI * PI * u_theta * sin_theta_m).max(1e-6) * 4.0 * v_dot_m
}

/// A reversible mirror fold of the azimuth (for reduced anisotropic data): the signs that move a
/// direction into the stored part of the azimuth range.
#[derive(Debug, Clone, Copy)]
struct Fold {
    x: f32,
    y: f32,
}

impl Fold {
    /// Mitsuba's convention: reduction 2 keeps y <= 0, reduction 4 also x <= 0.
    fn of(v: Vec3, reduction: u32) -> Fold {
        let flip = |c: f32| if c >= 0.0 { -1.0 } else { 1.0 };
        match reduction {
            2 => Fold { x: flip(v.y), y: flip(v.y) },
            4 => Fold { x: flip(v.x), y: flip(v.y) },
            _ => Fold { x: 1.0, y: 1.0 },
        }
    }

    fn apply(self, d: Vec3) -> Vec3 {
        Vec3::new(d.x * self.x, d.y * self.y, d.z)
    }
}

/// Where a viewer and a half vector fall in the tables.
struct Coords {
    params: [f32; 2],
    u_v: [f32; 2],
    u_m: [f32; 2],
}

impl Rgl {
    /// Reads and checks an RGL tensor file.
    pub fn from_tensor(t: &TensorFile) -> Result<Rgl, MaterialError> {
        let err =
            |field: &str, message: String| MaterialError { origin: t.origin().into(), field: field.into(), message };
        if t.has("spectra") && !t.has("rgb") {
            return Err(err(
                "rgb",
                "missing: this is a spectral RGL file; lobes reads the database's RGB variant (files named *_rgb.bsdf)"
                    .into(),
            ));
        }
        let description =
            String::from_utf8_lossy(t.bytes(t.field("description", Dtype::U8, 1)?)).trim_end_matches('\0').to_string();
        let jacobian = t.bytes(t.field("jacobian", Dtype::U8, 1)?);
        if jacobian.len() != 1 {
            return Err(err("jacobian", format!("has {} elements; expected 1", jacobian.len())));
        }
        let jacobian = jacobian[0] != 0;
        let axis = |name: &str, lo: f32, hi: f32| -> Result<Vec<f32>, MaterialError> {
            let (_, v) = t.f32s(name, 1, false)?;
            if v.is_empty() {
                return Err(err(name, "is empty; expected at least one angle".into()));
            }
            if let Some(x) = v.iter().find(|x| !(lo..=hi).contains(*x)) {
                return Err(err(name, format!("holds {x}; allowed {lo} to {hi} radians")));
            }
            if v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(err(name, "is not strictly increasing".into()));
            }
            Ok(v)
        };
        // Angles a little past the ends are rounding of pi / 2 and pi in the files' f32.
        let theta_i = axis("theta_i", 0.0, PI / 2.0 + 1e-5)?;
        let phi_i = axis("phi_i", -PI - 1e-5, PI + 1e-5)?;
        let (np, nt) = (phi_i.len(), theta_i.len());
        let isotropic = np <= 2;
        let reduction = if isotropic {
            1
        } else {
            let r = (2.0 * PI / (phi_i[np - 1] - phi_i[0])).round();
            if ![1.0, 2.0, 4.0].contains(&r) {
                return Err(err(
                    "phi_i",
                    format!(
                        "spans {} radians: a 1/{r} azimuthal reduction; allowed full, 1/2 or 1/4",
                        phi_i[np - 1] - phi_i[0]
                    ),
                ));
            }
            r as u32
        };
        let table = |name: &str, rank: usize, lead: &[usize], non_negative: bool| {
            let (shape, v) = t.f32s(name, rank, non_negative)?;
            if shape[..lead.len()] != *lead {
                return Err(err(
                    name,
                    format!("has shape {shape:?}; its leading extents must be {lead:?} (phi_i, theta_i, ...)"),
                ));
            }
            if shape[rank - 2] < 2 || shape[rank - 1] < 2 {
                return Err(err(name, format!("has shape {shape:?}; each table needs at least 2 x 2 nodes")));
            }
            if let Some(i) = v.iter().position(|x| f64::from(x.abs()) > MAX_VALUE) {
                return Err(err(name, format!("element {i} is {}; allowed magnitudes up to {MAX_VALUE:e}", v[i])));
            }
            Ok((shape[rank - 2], shape[rank - 1], v))
        };
        let (nh, nw, ndf) = table("ndf", 2, &[], true)?;
        let (sh, sw, sigma) = table("sigma", 2, &[], true)?;
        // sigma divides rgb x ndf (each at most MAX_VALUE): at least 1 / MAX_VALUE keeps the
        // quotient, and the sample weights made from it, inside f32.
        if let Some(i) = sigma.iter().position(|&s| f64::from(s) < 1.0 / MAX_VALUE) {
            return Err(err(
                "sigma",
                format!("element {i} is {}; allowed {:e} to {MAX_VALUE:e} (it divides)", sigma[i], 1.0 / MAX_VALUE),
            ));
        }
        let (vh, vw, vndf) = table("vndf", 4, &[np, nt], true)?;
        let (lh, lw, luminance) = table("luminance", 4, &[np, nt], true)?;
        if lh != lw {
            return Err(err("luminance", format!("tables are {lh} x {lw}; expected square tables")));
        }
        let (rh, rw, rgb) = table("rgb", 5, &[np, nt, 3], false)?;
        if (rh, rw) != (lh, lw) {
            return Err(err("rgb", format!("tables are {rh} x {rw}; expected the luminance tables' {lh} x {lw}")));
        }
        let axes = Axes { values: [phi_i.clone(), theta_i.clone()] };
        Ok(Rgl {
            description,
            ndf: Warp2d::interpolant(nw, nh, 1, ndf, Axes::none()),
            sigma: Warp2d::interpolant(sw, sh, 1, sigma, Axes::none()),
            vndf: Warp2d::density(vw, vh, vndf, axes.clone()),
            luminance: Warp2d::density(lw, lh, luminance, axes.clone()),
            rgb: Warp2d::interpolant(rw, rh, 3, rgb, axes),
            resolution: [[nh, nw], [vh, vw], [rh, rw]],
            theta_i,
            phi_i,
            isotropic,
            jacobian,
            reduction,
        })
    }

    /// Table coordinates of the (folded) viewer `v` and half vector `m`.
    fn coords(&self, v: Vec3, m: Vec3) -> Coords {
        let (theta_v, phi_v) = (elevation(v), v.y.atan2(v.x));
        let phi_m = m.y.atan2(m.x);
        let u_phi = phi2u(if self.isotropic { phi_m - phi_v } else { phi_m });
        Coords {
            params: [phi_v, theta_v],
            u_v: [theta2u(theta_v), phi2u(phi_v)],
            u_m: [theta2u(elevation(m)), u_phi - u_phi.floor()],
        }
    }

    /// f cos_l at the tables' point `s` for the coordinates `k`; 0 where the warp has no inverse
    /// (a viewing slice whose visible NDF vanishes, as at exactly 90 degrees).
    fn value(&self, s: [f32; 2], k: &Coords) -> Vec3 {
        if !(s[0].is_finite() && s[1].is_finite()) {
            return Vec3::ZERO;
        }
        let c = self.rgb.corners(k.params);
        let rgb = Vec3::from_array([0, 1, 2].map(|ch| self.rgb.eval_channel(s, &c, ch).max(0.0)));
        if !self.jacobian {
            return rgb;
        }
        let none = self.ndf.corners([0.0, 0.0]);
        rgb * (self.ndf.eval(k.u_m, &none) / (4.0 * self.sigma.eval(k.u_v, &none)))
    }
}

impl Bsdf for Rgl {
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let fold = Fold::of(wo, self.reduction);
        let (v, l) = (fold.apply(wo), fold.apply(wi));
        let Some(m) = half_vector(l, v) else { return Vec3::ZERO };
        let k = self.coords(v, m);
        let (s, _) = self.vndf.invert(k.u_m, &self.vndf.corners(k.params));
        self.value(s, &k) / l.z
    }

    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if !(wo.z > crate::bsdf::MIN_COS) {
            return None;
        }
        let fold = Fold::of(wo, self.reduction);
        let v = fold.apply(wo);
        let (theta_v, phi_v) = (elevation(v), v.y.atan2(v.x));
        let c = self.vndf.corners([phi_v, theta_v]);
        // The reference feeds the luminance warp (u1, u0).
        let (s, _) = self.luminance.sample([u[1], u[0]], &c);
        let (u_m, _) = self.vndf.sample(s, &c);
        let phi_m = u2phi(u_m[1]) + if self.isotropic { phi_v } else { 0.0 };
        let (sin_t, cos_t) = u2theta(u_m[0]).sin_cos();
        let m = Vec3::new(phi_m.cos() * sin_t, phi_m.sin() * sin_t, cos_t);
        let wi = fold.apply(2.0 * m.dot(v) * m - v);
        // The density from `pdf`, not from the two warps' densities on the way here: the same value
        // up to rounding in the round trip through the direction, and exactly what `pdf` returns.
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        let fold = Fold::of(wo, self.reduction);
        let (v, l) = (fold.apply(wo), fold.apply(wi));
        let Some(m) = half_vector(l, v) else { return 0.0 };
        let k = self.coords(v, m);
        let c = self.vndf.corners(k.params);
        let (s, vndf_pdf) = self.vndf.invert(k.u_m, &c);
        let lum_pdf = self.luminance.eval(s, &c);
        // From the tangential components: sqrt(1 - m.z^2) rounds to 0 in f32 within 3e-4 rad of
        // the normal (as in the reference loader and Mitsuba), where the density then blows up
        // against the Jacobian's floor; these keep full precision.
        let sin_m = (m.x * m.x + m.y * m.y).sqrt();
        let p = vndf_pdf * lum_pdf / jacobian(k.u_m[0], sin_m, v.dot(m));
        if p.is_finite() { p } else { 0.0 }
    }
}
