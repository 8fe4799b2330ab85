//! The shipped meshes of `scenes/meshes/` as lit-view objects. The files are embedded in the
//! binary (no path from a request reaches the file system) and read by the renderer's own mesh
//! readers ([`Mesh::from_bytes`]); each is placed in the unit ball (centred on its bounding box,
//! scaled by the largest distance from that centre) and given the shading attributes `lobes render`
//! uses for it: interpolated vertex normals (the face normal where the file has none) and the
//! mikktspace tangent where it has texture coordinates (glTF's TANGENT, or generated), else the
//! fixed axis +x projected onto the surface.

use glam::Vec3;
use lobes_render::geometry::Mesh;

/// Name, file name, the file, and the external buffers of a glTF file.
type Shipped = (&'static str, &'static str, &'static [u8], &'static [(&'static str, &'static [u8])]);

const SHIPPED: [Shipped; 3] = [
    ("blob", "blob.obj", include_bytes!("../../../scenes/meshes/blob.obj"), &[]),
    ("pillow", "pillow.obj", include_bytes!("../../../scenes/meshes/pillow.obj"), &[]),
    (
        "knot",
        "knot.gltf",
        include_bytes!("../../../scenes/meshes/knot.gltf"),
        &[("knot.bin", include_bytes!("../../../scenes/meshes/knot.bin"))],
    ),
];

/// Where the tangent of a lit-view mesh comes from, as a scene file's `tangent` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tangent {
    /// `tangent = "mikktspace"`.
    Mikktspace,
    /// `tangent = { type = "axis", direction = [1, 0, 0] }`.
    AxisX,
}

/// A shipped mesh ready for the lit view.
pub struct LitMesh {
    pub name: &'static str,
    /// The file in `scenes/meshes/`.
    pub file: &'static str,
    /// The placement into the unit ball: world = (object - centre) / radius.
    pub centre: Vec3,
    pub radius: f32,
    pub tangent: Tangent,
    /// Every triangle's three corners, each (position, normal, tangent) in world space: nine
    /// floats a corner.
    pub corners: Vec<f32>,
}

impl LitMesh {
    pub fn triangles(&self) -> usize {
        self.corners.len() / 27
    }
}

/// Every shipped mesh, read and placed.
pub fn all() -> Vec<LitMesh> {
    SHIPPED
        .iter()
        .map(|&(name, file, bytes, resources)| {
            let mesh = Mesh::from_bytes(file, bytes, resources)
                .unwrap_or_else(|e| panic!("the shipped mesh {file} is readable (the tests read it): {e}"));
            place(name, file, mesh)
        })
        .collect()
}

fn place(name: &'static str, file: &'static str, mut mesh: Mesh) -> LitMesh {
    let tangent = if mesh.has_uvs() { Tangent::Mikktspace } else { Tangent::AxisX };
    if tangent == Tangent::Mikktspace && mesh.tangents.is_none() {
        mesh.generate_mikktspace()
            .unwrap_or_else(|e| panic!("the shipped mesh {file} has normals and UVs for MikkTSpace: {e}"));
    }
    let (lo, hi) =
        mesh.positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let centre = 0.5 * (lo + hi);
    let radius = mesh.positions.iter().map(|&p| (p - centre).length()).fold(0.0, f32::max);
    let mut corners = Vec::with_capacity(mesh.indices.len() * 27);
    for tri in &mesh.indices {
        let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize]);
        let face = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        for &i in tri {
            let i = i as usize;
            let p = (mesh.positions[i] - centre) / radius;
            let n = mesh.normals.as_ref().map_or(face, |n| n[i]);
            let t = match tangent {
                Tangent::Mikktspace => mesh.tangents.as_ref().expect("set above")[i].truncate(),
                Tangent::AxisX => Vec3::X,
            };
            corners.extend(p.to_array().into_iter().chain(n.to_array()).chain(t.to_array()));
        }
    }
    LitMesh { name, file, centre, radius, tangent, corners }
}
