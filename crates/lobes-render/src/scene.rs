//! A scene ready to render: camera, film settings, geometry with the material of each instance,
//! lights and the environment. Scene files (`crate::scene_file`) build one of these.

use crate::camera::Camera;
use crate::film::Filter;
use crate::geometry::Geometry;
use crate::light::{Environment, Light};
use crate::sampler::Sampler;
use crate::tangent::TangentField;
use crate::texture::Scalar;
use glam::Vec2;
use lobes::Material;
use lobes::models::fakefur::{FurAt, HairLayer, HairSizes};

/// Largest image side accepted, and largest pixel count: far beyond any preview, and small enough
/// that the film's buffers (12 bytes a pixel) stay under a gigabyte.
pub const MAX_SIDE: u32 = 16384;
pub const MAX_PIXELS: u64 = 1 << 26;
/// Largest sample count per pixel accepted: 2^20 samples per pixel is beyond any converged image.
pub const MAX_SPP: u32 = 1 << 20;
/// Largest path depth accepted (a path this long carries nothing measurable in these scenes).
pub const MAX_DEPTH: u32 = 1024;

/// The light transport algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Direct lighting with MIS: every light and the environment sampled at the first hit, plus
    /// one BSDF sample weighted against them (a path of depth 2).
    Direct,
    /// A path tracer with next-event estimation and MIS, `max_depth` counted as Mitsuba does: 1
    /// sees only emitters, 2 is direct lighting, each further step one more bounce.
    Path { max_depth: u32 },
}

impl Integrator {
    /// The maximum path depth in Mitsuba's counting.
    pub fn max_depth(&self) -> u32 {
        match *self {
            Integrator::Direct => 2,
            Integrator::Path { max_depth } => max_depth,
        }
    }
}

/// What an instance is made of.
#[derive(Debug, Clone)]
pub struct Object {
    pub name: String,
    pub material: Material,
    /// Where the shading frame's tangent comes from.
    pub tangent: TangentField,
    /// Textured hair sizes for a `fakefur` material.
    pub fur: Option<FurMaps>,
    /// The light this instance is (a quad area light), if any.
    pub emitter: Option<u32>,
}

/// Film settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmSettings {
    pub width: u32,
    pub height: u32,
    pub filter: Filter,
    /// Exposure of PNG output in stops (2^exposure scales the linear values).
    pub exposure: f32,
}

/// Everything needed to render an image.
#[derive(Debug, Clone)]
pub struct Scene {
    pub camera: Camera,
    pub film: FilmSettings,
    pub integrator: Integrator,
    pub spp: u32,
    pub seed: u64,
    pub sampler: Sampler,
    pub geometry: Geometry,
    /// One per geometry instance, same order.
    pub objects: Vec<Object>,
    pub lights: Vec<Light>,
    pub environment: Option<Environment>,
}

/// A fur's hair density, length and radii as constants or textures over the shape's uv.
#[derive(Debug, Clone)]
pub struct FurMaps {
    pub density: Scalar,
    pub hair_length: Scalar,
    pub radius_base: Scalar,
    pub radius_top: Scalar,
}

impl FurMaps {
    /// `hair` with the coverage of the hairs at `uv`.
    #[inline]
    pub fn layer(&self, hair: HairLayer, uv: Vec2) -> HairLayer {
        hair.with_coverage(HairSizes {
            density: self.density.eval(uv),
            hair_length: self.hair_length.eval(uv),
            radius_base: self.radius_base.eval(uv),
            radius_top: self.radius_top.eval(uv),
        })
    }
}

/// The material at one shading point: the object's own, or its fur with textured hair sizes.
#[derive(Debug, Clone, Copy)]
pub enum Shader<'a> {
    Plain(&'a Material),
    Fur(FurAt<'a>),
}

impl Object {
    /// The material at texture coordinates `uv`.
    #[inline]
    pub fn shader(&self, uv: Vec2) -> Shader<'_> {
        match (&self.fur, &self.material) {
            (Some(maps), Material::Fakefur(f)) => Shader::Fur(f.at(maps.layer(f.hair, uv))),
            _ => Shader::Plain(&self.material),
        }
    }
}

impl lobes::Bsdf for Shader<'_> {
    #[inline]
    fn eval(&self, wi: glam::Vec3, wo: glam::Vec3) -> glam::Vec3 {
        match self {
            Shader::Plain(m) => m.eval(wi, wo),
            Shader::Fur(f) => f.eval(wi, wo),
        }
    }

    #[inline]
    fn sample(&self, wo: glam::Vec3, u: [f32; 3]) -> Option<lobes::bsdf::Sample> {
        match self {
            Shader::Plain(m) => m.sample(wo, u),
            Shader::Fur(f) => f.sample(wo, u),
        }
    }

    #[inline]
    fn pdf(&self, wo: glam::Vec3, wi: glam::Vec3) -> f32 {
        match self {
            Shader::Plain(m) => m.pdf(wo, wi),
            Shader::Fur(f) => f.pdf(wo, wi),
        }
    }
}
