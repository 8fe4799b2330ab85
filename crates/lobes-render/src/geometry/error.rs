//! Errors of shape parameters, mesh files and mesh data.

use std::fmt;

/// What is wrong with a shape or a mesh. `mesh` names the file a mesh came from (or the name
/// it was given when built in code).
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryError {
    /// A shape parameter outside its range.
    Parameter { shape: &'static str, field: &'static str, value: f32, allowed: &'static str },
    /// The file could not be opened or read.
    Io { mesh: String, message: String },
    /// The file is not a valid mesh file of its kind; `line` is 1-based where known.
    Parse { mesh: String, line: Option<usize>, message: String },
    /// The file's extension is not one of the mesh formats read here.
    Format { mesh: String },
    /// The mesh has no triangles.
    NoTriangles { mesh: String },
    /// A triangle refers to a vertex that does not exist.
    IndexOutOfRange { mesh: String, triangle: usize, index: u64, vertices: usize },
    /// A vertex attribute is NaN or infinite.
    NonFinite { mesh: String, attribute: &'static str, vertex: usize },
    /// Per-vertex attribute arrays whose length differs from the position count.
    AttributeCount { mesh: String, attribute: &'static str, count: usize, vertices: usize },
    /// More triangles (or vertices) than [`super::MAX_TRIANGLES`] allows; refused before
    /// the mesh is allocated.
    TooLarge { mesh: String, what: &'static str, count: u64, limit: u64 },
    /// Tangent generation asked of a mesh without texture coordinates.
    NeedsUvs { mesh: String },
    /// The mikktspace algorithm gave up on the mesh.
    Mikktspace { mesh: String },
}

impl fmt::Display for GeometryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GeometryError::Parameter { shape, field, value, allowed } => {
                write!(f, "{shape}: `{field}` = {value} is out of range (allowed: {allowed})")
            }
            GeometryError::Io { mesh, message } => write!(f, "{mesh}: cannot read the mesh: {message}"),
            GeometryError::Parse { mesh, line: Some(line), message } => write!(f, "{mesh}: line {line}: {message}"),
            GeometryError::Parse { mesh, line: None, message } => write!(f, "{mesh}: {message}"),
            GeometryError::Format { mesh } => {
                write!(f, "{mesh}: unknown mesh format (allowed extensions: .obj, .gltf, .glb)")
            }
            GeometryError::NoTriangles { mesh } => write!(f, "{mesh}: the mesh has no triangles"),
            GeometryError::IndexOutOfRange { mesh, triangle, index, vertices } => write!(
                f,
                "{mesh}: triangle {triangle} refers to vertex {index}, but there are {vertices} vertices (allowed: 0 to {})",
                vertices.saturating_sub(1)
            ),
            GeometryError::NonFinite { mesh, attribute, vertex } => {
                write!(f, "{mesh}: vertex {vertex} has a non-finite {attribute} (NaN or infinite)")
            }
            GeometryError::AttributeCount { mesh, attribute, count, vertices } => {
                write!(f, "{mesh}: {count} {attribute} values for {vertices} vertices (they must match)")
            }
            GeometryError::TooLarge { mesh, what, count, limit } => {
                write!(f, "{mesh}: the mesh is too large: {count} {what} (allowed: at most {limit})")
            }
            GeometryError::NeedsUvs { mesh } => {
                write!(f, "{mesh}: mikktspace tangents need UVs, and the mesh has no texture coordinates")
            }
            GeometryError::Mikktspace { mesh } => write!(f, "{mesh}: mikktspace could not generate tangents"),
        }
    }
}

impl std::error::Error for GeometryError {}
