//! Ashikhmin and Shirley's anisotropic Phong model.
//!
//! Citation: M. Ashikhmin and P. Shirley, 2000, "An anisotropic Phong BRDF model", Journal of
//! Graphics Tools 5(2), eqs. (4) and (5):
//! `f = rho_s + rho_d`,
//! `rho_s = sqrt((nu+1)(nv+1)) / (8 pi) (n.h)^(nu cos^2(phi_h) + nv sin^2(phi_h)) /
//!          ((h.k) max(n.k1, n.k2)) F(k.h)`, `F = Rs + (1 - Rs)(1 - k.h)^5`,
//! `rho_d = 28 Rd / (23 pi) (1 - Rs) (1 - (1 - n.k1/2)^5) (1 - (1 - n.k2/2)^5)`.
//! u = tangent, v = bitangent; k is either direction (h.k1 = h.k2). The exponent is written with
//! cos^2(phi_h) = hx^2 / (hx^2 + hy^2), avoiding the paper's quotient form (0/0 at h = n).
//!
//! Sampling (the paper's section 3, eqs. 9-10; see `docs/sampling/ashikhmin_shirley.md`): h from
//! `p_h = sqrt((nu+1)(nv+1)) / (2 pi) (n.h)^(nu cos^2(phi) + nv sin^2(phi))` by the quadrant
//! mapping, mirrored, `pdf(wi) = p_h / (4 wo.h)`; mixed with cosine sampling for the diffuse term
//! with `p_spec = lum(F(wo.z)) / (lum(F(wo.z)) + lum(Rd (1 - Rs)))`.

use crate::bsdf::{Bsdf, MIN_COS, Sample, above, cosine_hemisphere};
use crate::math::{pow_cos, pow5};
use crate::microfacet::{mixture_pdf, reflect, specular_probability};
use crate::models::phong::MAX_EXPONENT;
use crate::params::{Default, Fields, Kind, MaterialError, ModelInfo, Param, Reciprocity};
use crate::sampling::{finish, lum};
use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI};

pub const PARAMS: &[Param] = &[
    Param::new("rs", "specular reflectance at normal incidence Rs", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.05; 3])),
    Param::new("rd", "diffuse reflectance Rd", Kind::Rgb, 0.0, 1.0, Default::Rgb([0.5; 3])),
    Param::new("nu", "Phong exponent along the tangent T", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(100.0)),
    Param::new("nv", "Phong exponent along the bitangent B", Kind::Number, 0.0, MAX_EXPONENT, Default::Number(10.0)),
];

pub const INFO: ModelInfo = ModelInfo {
    name: "ashikhmin_shirley",
    title: "Ashikhmin-Shirley anisotropic Phong",
    citation: "M. Ashikhmin, P. Shirley, 2000, An anisotropic Phong BRDF model, Journal of Graphics Tools 5(2), eqs. 4-5",
    params: PARAMS,
    reciprocity: Reciprocity::Reciprocal,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AshikhminShirley {
    pub rs: Vec3,
    pub rd: Vec3,
    pub nu: f32,
    pub nv: f32,
}

impl AshikhminShirley {
    pub fn from_fields(f: &Fields) -> Result<Self, MaterialError> {
        Ok(AshikhminShirley { rs: f.rgb("rs")?, rd: f.rgb("rd")?, nu: f.number("nu")?, nv: f.number("nv")? })
    }

    /// The half-vector exponent nu cos^2(phi_h) + nv sin^2(phi_h).
    #[inline(always)]
    pub fn exponent(&self, h: Vec3) -> f32 {
        let r2 = h.x * h.x + h.y * h.y;
        // At h = n the azimuth is undefined and (n.h)^e = 1 for any e: take e = nu.
        if r2 > 0.0 { (self.nu * h.x * h.x + self.nv * h.y * h.y) / r2 } else { self.nu }
    }
}

impl Bsdf for AshikhminShirley {
    #[inline(always)]
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let h = (wi + wo).normalize();
        // k.h = |wi + wo| / 2 for unit directions: wi.dot(h) cancels when wi ~ -wo (grazing, from
        // opposite sides), where it is off by 500 times for cosines near 1e-4.
        let kh = 0.5 * (wi + wo).length();
        let norm = ((self.nu + 1.0) * (self.nv + 1.0)).sqrt() / (8.0 * PI);
        // (n.h)^e with n.h also as 1 - n.h = (h.x^2 + h.y^2) / (1 + h.z): n.h itself rounds to
        // f32's spacing below 1, which e magnifies (`math::pow_cos`).
        let n_h = pow_cos(h.z, (h.x * h.x + h.y * h.y) / (1.0 + h.z), self.exponent(h));
        let lobe = norm * n_h / (kh * wi.z.max(wo.z));
        let fresnel = self.rs + (Vec3::ONE - self.rs) * pow5(1.0 - kh);
        let diffuse_shape = (1.0 - pow5(1.0 - 0.5 * wi.z)) * (1.0 - pow5(1.0 - 0.5 * wo.z));
        let diffuse = self.rd * (Vec3::ONE - self.rs) * (28.0 / (23.0 * PI) * diffuse_shape);
        fresnel * lobe + diffuse
    }

    /// `u[2]` picks the strategy (the half-vector lobe with
    /// [`AshikhminShirley::specular_probability`]), `u[0]`, `u[1]` draw the direction.
    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        if wo.z.is_nan() || wo.z <= MIN_COS {
            return None;
        }
        let wi = if u[2] < self.specular_probability(wo) {
            reflect(wo, self.sample_h(u[0], u[1]))
        } else {
            cosine_hemisphere(u[0], u[1])
        };
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) {
            return 0.0;
        }
        mixture_pdf(self.specular_probability(wo), self.specular_pdf(wo, wi), wi)
    }
}

impl AshikhminShirley {
    /// The chance that [`Bsdf::sample`] draws from the half-vector lobe rather than the cosine:
    /// the specular albedo is estimated by Schlick's F at wo.z (the lobe without F has albedo
    /// about 1 and F is what grows toward grazing), the diffuse one by Rd (1 - Rs), the factor
    /// the paper's diffuse term carries (its remaining factors integrate to about 1).
    #[inline]
    pub fn specular_probability(&self, wo: Vec3) -> f32 {
        let f = self.rs + (Vec3::ONE - self.rs) * pow5(1.0 - wo.z.min(1.0));
        specular_probability(lum(f), lum(self.rd * (Vec3::ONE - self.rs)))
    }

    /// A half vector drawn from p_h (the paper's eq. 9): the azimuth from
    /// `atan(sqrt((nu+1)/(nv+1)) tan(pi xi / 2))` in the first quadrant, the four quadrants taken
    /// by quarters of `u1` (mirrored so the map is continuous in u1); then
    /// `cos(theta_h) = u2^(1 / (nu cos^2(phi) + nv sin^2(phi) + 1))`.
    #[inline]
    pub fn sample_h(&self, u1: f32, u2: f32) -> Vec3 {
        let k = ((self.nu + 1.0) / (self.nv + 1.0)).sqrt();
        let v = 4.0 * u1;
        let q = (v as u32).min(3);
        let xi = v - q as f32;
        // Odd quadrants run backwards: phi = pi - phi1(1 - xi), 2 pi - phi1(1 - xi).
        let xi = if q % 2 == 1 { 1.0 - xi } else { xi };
        let (sa, ca) = (FRAC_PI_2 * xi).sin_cos();
        // (cos phi1, sin phi1) = normalize(cos a, k sin a), the same angle as atan(k tan a) without
        // tan's pole (f32's pi/2 lies just past the true one, where cos a < 0).
        let (c, s) = (ca.max(0.0), k * sa);
        let l = (c * c + s * s).sqrt();
        let (c1, s1) = (c / l, s / l);
        let (cp, sp) = match q {
            0 => (c1, s1),
            1 => (-c1, s1),
            2 => (-c1, -s1),
            _ => (c1, -s1),
        };
        let e = self.nu * cp * cp + self.nv * sp * sp;
        // 1 - cos(theta) = 1 - u2^(1/(e+1)) through exp_m1, so that sin(theta) keeps its digits
        // when e is large and cos(theta) rounds to 1.
        let one_minus_cos = -(u2.ln() / (e + 1.0)).exp_m1();
        let sin_t = (one_minus_cos * (2.0 - one_minus_cos)).max(0.0).sqrt();
        Vec3::new(sin_t * cp, sin_t * sp, 1.0 - one_minus_cos)
    }

    /// The density of the half-vector strategy at `wi`, p_h(h) / (4 wo.h); both above the
    /// horizon.
    #[inline]
    fn specular_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        // The half vector exactly as `eval` computes it.
        let h = (wi + wo).normalize();
        // wo.h = |wi + wo| / 2 for unit wi, wo: positive even where wo.dot(h) cancels (wi ~ -wo
        // at grazing).
        let wo_h = 0.5 * (wi + wo).length();
        let e = self.exponent(h);
        // ln(n.h) from the tangential part when h is near n: n.h itself has rounded to ~1 there,
        // and e up to 1e6 would magnify its rounding.
        let r2 = h.x * h.x + h.y * h.y;
        let ln_hz = if r2 < 0.5 { 0.5 * (-r2).ln_1p() } else { h.z.ln() };
        let norm = ((self.nu + 1.0) * (self.nv + 1.0)).sqrt() / (2.0 * PI);
        // In the log domain: (n.h)^e alone can underflow where the product would not.
        (e * ln_hz + (norm / (4.0 * wo_h)).ln()).exp().min(f32::MAX)
    }
}

#[cfg(test)]
mod sampling_tests {
    use super::*;
    use crate::microfacet::testutil::{assert_fits, assert_robust};
    use crate::rng::Rng;

    fn model(rs: f32, rd: f32, nu: f32, nv: f32) -> AshikhminShirley {
        AshikhminShirley { rs: Vec3::splat(rs), rd: Vec3::splat(rd), nu, nv }
    }

    #[test]
    fn samples_follow_the_pdf() {
        let wos = [Vec3::Z, Vec3::new(0.5, 0.3, 0.81240386).normalize(), Vec3::new(-0.2, 0.9, 0.15).normalize()];
        let mut seed = 300;
        for m in [
            model(0.05, 0.5, 100.0, 10.0),
            model(1.0, 0.0, 20.0, 5.0),
            model(0.3, 0.2, 1.0, 60.0),
            model(0.1, 0.0, 0.0, 0.0),
        ] {
            for &wo in &wos {
                seed += 1;
                assert_fits(&m, wo, 100_000, seed, 0.01);
            }
        }
    }

    /// p_h is a density on the hemisphere of h (exactly: its azimuthal marginal integrates the
    /// cos^e sin over theta to 1 / (e + 1)).
    #[test]
    fn half_vector_density_integrates_to_one() {
        for &(nu, nv) in &[(0.0f32, 0.0f32), (10.0, 100.0), (1000.0, 3.0), (5e4, 5e4)] {
            let m = model(0.05, 0.5, nu, nv);
            let norm = (((nu + 1.0) * (nv + 1.0)) as f64).sqrt() / (2.0 * std::f64::consts::PI);
            let (nt, np) = (3000usize, 400usize);
            let mut acc = 0.0;
            for i in 0..nt {
                let t = (i as f64 + 0.5) / nt as f64;
                // theta = (pi/2) t^3 for the sharpest lobes.
                let th = std::f64::consts::FRAC_PI_2 * t * t * t;
                let jac =
                    th.sin() * 1.5 * std::f64::consts::PI * t * t / nt as f64 * 2.0 * std::f64::consts::PI / np as f64;
                for j in 0..np {
                    let ph = (j as f64 + 0.5) / np as f64 * 2.0 * std::f64::consts::PI;
                    let h = Vec3::new((th.sin() * ph.cos()) as f32, (th.sin() * ph.sin()) as f32, th.cos() as f32);
                    acc += norm * th.cos().powf(m.exponent(h) as f64) * jac;
                }
            }
            assert!((acc - 1.0).abs() < 2e-3, "nu {nu} nv {nv}: {acc}");
        }
    }

    /// The sampled half vectors: unit, in the quadrant of u1, and with the density's moments.
    #[test]
    fn half_vector_sampler() {
        let m = model(0.05, 0.5, 80.0, 8.0);
        let mut rng = Rng::new(5);
        let n = 400_000;
        let (mut mx2, mut my2, mut mz) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..n {
            let (u1, u2) = (rng.uniform(), rng.uniform());
            let h = m.sample_h(u1, u2);
            assert!((h.length() - 1.0).abs() < 1e-5 && h.z >= 0.0);
            let q = (4.0 * u1) as u32;
            let (sx, sy) = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)][q.min(3) as usize];
            assert!(h.x * sx >= 0.0 && h.y * sy >= 0.0, "u1 {u1}: {h}");
            mx2 += (h.x * h.x) as f64;
            my2 += (h.y * h.y) as f64;
            mz += h.z as f64;
        }
        let norm = (81.0f64 * 9.0).sqrt() / (2.0 * std::f64::consts::PI);
        let (nt, np) = (2000usize, 400usize);
        let (mut wx2, mut wy2, mut wz) = (0.0, 0.0, 0.0);
        for i in 0..nt {
            let th = (i as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
            for j in 0..np {
                let ph = (j as f64 + 0.5) / np as f64 * 2.0 * std::f64::consts::PI;
                let e = 80.0 * ph.cos().powi(2) + 8.0 * ph.sin().powi(2);
                let w = norm * th.cos().powf(e) * th.sin() * std::f64::consts::FRAC_PI_2 / nt as f64
                    * 2.0
                    * std::f64::consts::PI
                    / np as f64;
                wx2 += w * (th.sin() * ph.cos()).powi(2);
                wy2 += w * (th.sin() * ph.sin()).powi(2);
                wz += w * th.cos();
            }
        }
        let nf = n as f64;
        assert!(
            (mx2 / nf - wx2).abs() < 2e-4 && (my2 / nf - wy2).abs() < 5e-4 && (mz / nf - wz).abs() < 5e-4,
            "{} {} {} vs {wx2} {wy2} {wz}",
            mx2 / nf,
            my2 / nf,
            mz / nf
        );
    }

    #[test]
    fn pdf_is_the_papers() {
        let m = model(0.05, 0.0, 100.0, 10.0);
        let wo = Vec3::new(0.2, 0.1, 0.9).normalize();
        let wi = Vec3::new(-0.1, 0.05, 0.95).normalize();
        let h = (wi + wo).normalize();
        let e = m.exponent(h) as f64;
        let want =
            (101.0f64 * 11.0).sqrt() / (2.0 * std::f64::consts::PI) * (h.z as f64).powf(e) / (4.0 * wo.dot(h) as f64);
        assert!((m.pdf(wo, wi) as f64 / want - 1.0).abs() < 1e-4, "{} vs {want}", m.pdf(wo, wi));
    }

    #[test]
    fn robust_at_extreme_exponents() {
        for &(nu, nv) in &[(0.0f32, 0.0f32), (1e6, 1e6), (0.0, 1e6), (1e6, 1.0), (1e4, 300.0)] {
            for &(rs, rd) in &[(0.05f32, 0.5f32), (1.0, 0.0), (0.0, 0.0), (0.0, 1.0)] {
                assert_robust(&model(rs, rd, nu, nv), 11);
            }
        }
    }

    #[test]
    fn mixture_probability() {
        assert_eq!(model(0.5, 0.0, 10.0, 10.0).specular_probability(Vec3::Z), 1.0);
        assert_eq!(model(1.0, 0.7, 10.0, 10.0).specular_probability(Vec3::Z), 1.0);
        // Rs 0.25, Rd (1 - Rs) = 0.75 * 0.5 at normal incidence: 0.25 / 0.625.
        assert!((model(0.25, 0.5, 10.0, 10.0).specular_probability(Vec3::Z) - 0.4).abs() < 1e-6);
    }
}
