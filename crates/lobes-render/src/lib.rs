//! lobes-render: a CPU renderer for the lobes models.
//!
//! - [`scene`]: a scene ready to render; [`camera`], [`film`], [`light`]: its parts.
//! - [`geometry`]: rays, shapes, meshes and their acceleration structure.
//! - [`integrator`]: path tracing with next-event estimation and MIS.
//! - [`render`]: the parallel render loop.

pub mod camera;
pub mod film;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod render;
pub mod scene;
pub mod scene_file;
