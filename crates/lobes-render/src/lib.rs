//! lobes-render: a CPU renderer for the lobes models.
//!
//! - [`scene`]: a scene ready to render; [`camera`], [`film`], [`light`]: its parts.
//! - [`scene_file`]: the TOML scene format, validated.
//! - [`geometry`]: rays, shapes, meshes and their acceleration structure.
//! - [`tangent`]: tangent fields; [`texture`]: image textures for parameters.
//! - [`integrator`]: path tracing with next-event estimation and MIS; [`packet`]: the path
//!   tracer over packets of samples; [`sampler`]: the numbers the samples draw.
//! - [`render`]: the parallel render loop.

pub mod camera;
pub mod film;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod packet;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod scene_file;
pub mod tangent;
pub mod texture;
