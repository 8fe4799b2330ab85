//! Lights: point, directional, quad area lights, and the environment map.
//!
//! Units: a point light's `intensity` is radiant intensity (W/sr), a directional light's
//! `irradiance` is the irradiance (W/m^2) on a surface facing it, a quad's `radiance` is emitted
//! radiance (W/(m^2 sr)), and the environment map holds radiance, times `scale`.

use glam::{Affine3A, Vec3};
use lobes::envmap::EnvMap;

/// A light other than the environment.
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    Point {
        position: Vec3,
        intensity: Vec3,
    },
    /// Light travelling along the unit vector `direction` (from the light toward the scene).
    Directional {
        direction: Vec3,
        irradiance: Vec3,
    },
    /// A parallelogram `corner + s edge_u + t edge_v`, s, t in [0, 1], emitting `radiance` from
    /// the side its normal `edge_u x edge_v` faces (both sides when `two_sided`). It is also in
    /// the scene's geometry, as the instance `instance`, so that rays can see it.
    Quad {
        corner: Vec3,
        edge_u: Vec3,
        edge_v: Vec3,
        radiance: Vec3,
        two_sided: bool,
        instance: u32,
    },
}

/// A light sample at a shading point: the direction toward the light, the radiance-like
/// contribution `Li / pdf` already divided by the density, the density in solid angle (infinite
/// for delta lights, which MIS does not weigh) and the distance to the light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSample {
    pub wi: Vec3,
    /// Incident radiance divided by the solid-angle density (for delta lights: the irradiance
    /// at normal incidence).
    pub li_over_pdf: Vec3,
    /// Solid-angle density; `f32::INFINITY` for point and directional lights.
    pub pdf: f32,
    pub distance: f32,
}

impl Light {
    /// The quad's unit normal and area.
    fn quad_frame(edge_u: Vec3, edge_v: Vec3) -> (Vec3, f32) {
        let c = edge_u.cross(edge_v);
        let area = c.length();
        (c / area, area)
    }

    /// [`Light::sample`] of a point light at `position` (it needs no uniform numbers).
    #[inline(always)]
    pub fn sample_point(position: Vec3, intensity: Vec3, p: Vec3) -> Option<LightSample> {
        let d = position - p;
        let d2 = d.length_squared();
        // A shading point on the light itself receives nothing defined.
        if d2 <= 0.0 {
            return None;
        }
        let distance = d2.sqrt();
        Some(LightSample { wi: d / distance, li_over_pdf: intensity / d2, pdf: f32::INFINITY, distance })
    }

    /// A sample of this light as seen from `p`, from two uniform numbers.
    #[inline]
    pub fn sample(&self, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
        match *self {
            Light::Point { position, intensity } => Light::sample_point(position, intensity, p),
            Light::Directional { direction, irradiance } => Some(LightSample {
                wi: -direction,
                li_over_pdf: irradiance,
                pdf: f32::INFINITY,
                distance: f32::INFINITY,
            }),
            Light::Quad { corner, edge_u, edge_v, radiance, two_sided, .. } => {
                let q = corner + edge_u * u[0] + edge_v * u[1];
                let d = q - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let distance = d2.sqrt();
                let wi = d / distance;
                let (n, area) = Light::quad_frame(edge_u, edge_v);
                let cos_l = -wi.dot(n);
                let cos_l = if two_sided { cos_l.abs() } else { cos_l };
                if cos_l <= 0.0 {
                    return None;
                }
                let pdf = d2 / (cos_l * area);
                Some(LightSample { wi, li_over_pdf: radiance / pdf, pdf, distance })
            }
        }
    }

    /// The quad's emitted radiance toward `-d` at a point reached along `d` (from the side `d`
    /// arrives), and the solid-angle density with which [`Light::sample`] would pick that point
    /// from a point `distance` away. Zero for other lights and for the back of a one-sided quad.
    pub fn quad_emission(&self, d: Vec3, distance: f32) -> (Vec3, f32) {
        match *self {
            Light::Quad { edge_u, edge_v, radiance, two_sided, .. } => {
                let (n, area) = Light::quad_frame(edge_u, edge_v);
                let cos_l = -d.dot(n);
                let cos_l = if two_sided { cos_l.abs() } else { cos_l };
                if cos_l <= 0.0 {
                    return (Vec3::ZERO, 0.0);
                }
                (radiance, distance * distance / (cos_l * area))
            }
            _ => (Vec3::ZERO, 0.0),
        }
    }

    /// The quad's placement: the unit square centred at the origin in z = 0 (`Shape::Quad` of
    /// width and height 1) mapped onto the parallelogram, its +z onto the emitting side.
    pub fn quad_to_world(corner: Vec3, edge_u: Vec3, edge_v: Vec3) -> Affine3A {
        let (n, _) = Light::quad_frame(edge_u, edge_v);
        let centre = corner + (edge_u + edge_v) * 0.5;
        Affine3A::from_cols(edge_u.into(), edge_v.into(), n.into(), centre.into())
    }
}

/// The environment: a map of radiance at infinity (with its own scale,
/// [`EnvMap::set_scale`]), and its importance sampler.
pub type Environment = EnvMap;
