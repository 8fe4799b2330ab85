//! lobes-render: a CPU renderer for the lobes models (scenes, geometry, tangent fields, lights,
//! integrators, film).

pub mod tangent;
pub mod texture;
