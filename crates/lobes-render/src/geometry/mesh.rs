//! Triangle meshes: data, validation, loading (OBJ, glTF 2.0) and the intersection structure.
//!
//! Texture coordinates follow Mitsuba's convention, v growing downward in the image ((0, 0)
//! is the image's top-left corner, as in glTF and as Mitsuba's sphere, whose v = 0 is its +z
//! pole): glTF's are kept, OBJ's (whose v grows upward) are flipped, v' = 1 - v, as Mitsuba's
//! OBJ reader does.

use super::aabb::Aabb;
use super::bvh::Bvh;
use super::error::GeometryError;
use super::triangle::{self, ShearRay, Tri4};
use super::{Candidate, LocalHit, REL_ERROR};
use glam::{Vec2, Vec3, Vec3A, Vec4};
use std::path::Path;

/// The most triangles a mesh may have (2^26, about 67 million: some 5 GB once loaded with
/// its BVH). Larger files are refused before their triangles are allocated; vertices are
/// limited to three per triangle.
pub const MAX_TRIANGLES: u64 = 1 << 26;

/// An indexed triangle mesh. Per-vertex attributes, when present, have one entry per
/// position. Triangles wind counter-clockwise seen from their front (the side `ng` faces).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// What the mesh is called in messages: the file it came from, or a name given in code.
    pub name: String,
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Option<Vec<Vec3>>,
    /// Texture coordinates (Mitsuba's convention, see the module documentation).
    pub uvs: Option<Vec<Vec2>>,
    /// Unit tangents (xyz) with the bitangent's sign in w (bitangent = w n x t), as glTF's
    /// TANGENT and mikktspace give them.
    pub tangents: Option<Vec<Vec4>>,
    pub indices: Vec<[u32; 3]>,
}

impl Mesh {
    /// Reads an OBJ (`.obj`; polygons triangulated, one index per vertex) or glTF 2.0 file
    /// (`.gltf` with its buffers, or `.glb`; every triangle primitive of every mesh in the
    /// default scene, with its node's transform applied), and checks it ([`Mesh::validate`]).
    pub fn load(path: &Path) -> Result<Mesh, GeometryError> {
        let name = path.display().to_string();
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let mesh = match ext.as_deref() {
            Some("obj") => super::mesh_obj::load(path, name)?,
            Some("gltf") | Some("glb") => super::mesh_gltf::load(super::mesh_gltf::Source::File(path), name)?,
            _ => return Err(GeometryError::Format { mesh: name }),
        };
        mesh.validate()?;
        Ok(mesh)
    }

    /// [`Mesh::load`] from the bytes of a file called `name` (its extension picks the reader), for
    /// meshes a program carries inside it (the explorer embeds the shipped meshes); a `.gltf`
    /// file's external buffers are taken from `resources` by their URI.
    pub fn from_bytes(name: &str, bytes: &[u8], resources: &[(&str, &[u8])]) -> Result<Mesh, GeometryError> {
        let ext = Path::new(name).extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let mesh = match ext.as_deref() {
            Some("obj") => super::mesh_obj::parse(bytes, name.to_string())?,
            Some("gltf") | Some("glb") => {
                super::mesh_gltf::load(super::mesh_gltf::Source::Bytes { file: bytes, resources }, name.to_string())?
            }
            _ => return Err(GeometryError::Format { mesh: name.to_string() }),
        };
        mesh.validate()?;
        Ok(mesh)
    }

    pub fn has_uvs(&self) -> bool {
        self.uvs.is_some()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// Checks that there are triangles (at most [`MAX_TRIANGLES`]), that every index names a
    /// vertex, that attribute arrays match the positions, and that every value is finite.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let mesh = || self.name.clone();
        let limit = |what: &'static str, count: usize, limit: u64| {
            if count as u64 > limit {
                Err(GeometryError::TooLarge { mesh: mesh(), what, count: count as u64, limit })
            } else {
                Ok(())
            }
        };
        limit("triangles", self.indices.len(), MAX_TRIANGLES)?;
        limit("vertices", self.positions.len(), 3 * MAX_TRIANGLES)?;
        if self.indices.is_empty() {
            return Err(GeometryError::NoTriangles { mesh: mesh() });
        }
        let vertices = self.positions.len();
        for (triangle, tri) in self.indices.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= vertices) {
                return Err(GeometryError::IndexOutOfRange { mesh: mesh(), triangle, index: index.into(), vertices });
            }
        }
        let count = |attribute: &'static str, count: usize| {
            if count == vertices {
                Ok(())
            } else {
                Err(GeometryError::AttributeCount { mesh: mesh(), attribute, count, vertices })
            }
        };
        let finite = |attribute: &'static str, bad: Option<usize>| match bad {
            Some(vertex) => Err(GeometryError::NonFinite { mesh: mesh(), attribute, vertex }),
            None => Ok(()),
        };
        finite("position", self.positions.iter().position(|p| !p.is_finite()))?;
        if let Some(n) = &self.normals {
            count("normal", n.len())?;
            finite("normal", n.iter().position(|v| !v.is_finite()))?;
        }
        if let Some(uv) = &self.uvs {
            count("texture coordinate", uv.len())?;
            finite("texture coordinate", uv.iter().position(|v| !v.is_finite()))?;
        }
        if let Some(t) = &self.tangents {
            count("tangent", t.len())?;
            finite("tangent", t.iter().position(|v| !v.is_finite()))?;
        }
        Ok(())
    }

    /// The box around the positions.
    pub fn bounds(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for &p in &self.positions {
            b.grow(p.into());
        }
        b
    }

    /// Sets area-weighted vertex normals: each vertex gets the normalised sum of the
    /// (unnormalised, so area-weighted) cross products of the triangles around it. A vertex
    /// whose sum vanishes (faces that cancel) takes its first non-degenerate triangle's
    /// normal; one that belongs only to degenerate triangles (which no ray hits) gets +z.
    pub fn generate_normals(&mut self) {
        let mut sum = vec![Vec3::ZERO; self.positions.len()];
        let mut first = vec![Vec3::ZERO; self.positions.len()];
        for tri in &self.indices {
            let [p0, p1, p2] = tri.map(|i| self.positions[i as usize]);
            let n = triangle::normal(p0, p1, p2);
            for &i in tri {
                sum[i as usize] += n;
                if first[i as usize] == Vec3::ZERO {
                    first[i as usize] = n;
                }
            }
        }
        let normals = sum
            .iter()
            .zip(&first)
            .map(|(&s, &f)| s.try_normalize().or_else(|| f.try_normalize()).unwrap_or(Vec3::Z))
            .collect();
        self.normals = Some(normals);
    }

    /// Sets per-vertex tangents by mikktspace (Mikkelsen, "Simulation of wrinkled surfaces
    /// revisited", 2008), generating normals first when the mesh has none. Vertices whose
    /// corners receive different tangents (at mirrored UV seams) are split.
    pub fn generate_mikktspace(&mut self) -> Result<(), GeometryError> {
        if !self.has_uvs() {
            return Err(GeometryError::NeedsUvs { mesh: self.name.clone() });
        }
        if self.normals.is_none() {
            self.generate_normals();
        }
        super::tangents::mikktspace(self)
    }
}

/// Triangles a leaf test takes at once ([`Tri4`]).
const TRI_LANES: usize = 4;

/// A mesh ready for intersection: the BVH over its triangles and their positions in packets of
/// four, each leaf's slots in packets of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshAccel {
    mesh: Mesh,
    bvh: Bvh,
    packets: Vec<Tri4>,
    /// The first packet of the leaf whose first slot is the index (other entries are unused).
    leaf_packet: Vec<u32>,
}

impl MeshAccel {
    /// Checks the mesh ([`Mesh::validate`]) and builds its BVH.
    pub fn new(mesh: Mesh) -> Result<MeshAccel, GeometryError> {
        mesh.validate()?;
        let corners = |tri: &[u32; 3]| tri.map(|i| Vec3A::from(mesh.positions[i as usize]));
        let bounds: Vec<Aabb> = mesh
            .indices
            .iter()
            .map(|tri| {
                let mut b = Aabb::EMPTY;
                corners(tri).into_iter().for_each(|p| b.grow(p));
                b
            })
            .collect();
        let bvh = Bvh::build(&bounds, TRI_LANES);
        let mut packets = Vec::new();
        let mut leaf_packet = vec![0; bvh.order.len()];
        for leaf in bvh.nodes().iter().filter(|n| n.count > 0) {
            leaf_packet[leaf.first as usize] = packets.len() as u32;
            let slots = &bvh.order[leaf.first as usize..(leaf.first + leaf.count) as usize];
            for group in slots.chunks(TRI_LANES) {
                let tris: [[Vec3A; 3]; TRI_LANES] =
                    std::array::from_fn(|k| corners(&mesh.indices[group[k.min(group.len() - 1)] as usize]));
                packets.push(Tri4::new(&tris[..group.len()]));
            }
        }
        Ok(MeshAccel { mesh, bvh, packets, leaf_packet })
    }

    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The BVH over the triangles: its nodes (root first) and the triangle in each leaf slot
    /// (slot `s` holds triangle `order[s]`), for renderers that traverse it elsewhere (the GPU).
    /// Traversal needs a stack of [`super::BVH_STACK`] entries.
    pub fn bvh(&self) -> (&[super::BvhNode], &[u32]) {
        (self.bvh.nodes(), &self.bvh.order)
    }

    /// The mesh's bounds in its own coordinates.
    pub fn bounds(&self) -> Aabb {
        self.bvh.bounds().unwrap_or(Aabb::EMPTY)
    }

    /// The packets of the leaf of `count` triangles from slot `first`, each with the slot of its
    /// first lane and how many lanes it uses.
    #[inline(always)]
    fn leaf(&self, first: u32, count: u32) -> impl Iterator<Item = (u32, &Tri4, usize)> {
        let start = self.leaf_packet[first as usize] as usize;
        let packets = &self.packets[start..start + (count as usize).div_ceil(TRI_LANES)];
        packets.iter().enumerate().map(move |(j, p)| {
            let done = (j * TRI_LANES) as u32;
            (first + done, p, (count - done).min(TRI_LANES as u32) as usize)
        })
    }

    /// The nearest triangle hit in (0, `t_max`), by the object-space ray `o + t d`.
    #[inline(always)]
    pub(super) fn intersect(&self, o: Vec3A, d: Vec3A, t_max: f32) -> Option<Candidate> {
        let ray = ShearRay::new(o, d);
        let mut best: Option<(u32, f32, f32, f32)> = None;
        self.bvh.traverse_leaves(o, d, t_max, |first, count, mut limit| {
            let mut nearest = None;
            for (slot, packet, lanes) in self.leaf(first, count) {
                if let Some((k, t, b1, b2)) = ray.hit4(packet, lanes, limit) {
                    best = Some((slot + k as u32, t, b1, b2));
                    (nearest, limit) = (Some(t), t);
                }
            }
            nearest
        });
        best.map(|(slot, t, b1, b2)| Candidate { t, prim: self.bvh.order[slot as usize], bary: Vec2::new(b1, b2) })
    }

    /// Whether some triangle lies in (0, `t_max`) along `o + t d`.
    #[inline(always)]
    pub(super) fn occluded(&self, o: Vec3A, d: Vec3A, t_max: f32) -> bool {
        let ray = ShearRay::new(o, d);
        self.bvh.any_leaf(o, d, t_max, |first, count| {
            self.leaf(first, count).any(|(_, packet, lanes)| ray.hit4(packet, lanes, t_max).is_some())
        })
    }

    /// The surface data at barycentric weights `bary` (of vertices 1 and 2) of triangle `prim`.
    #[inline(always)]
    pub(super) fn local_hit(&self, prim: u32, bary: Vec2) -> LocalHit {
        let m = &self.mesh;
        let tri = m.indices[prim as usize].map(|i| i as usize);
        let w = [1.0 - bary.x - bary.y, bary.x, bary.y];
        let lerp3 = |v: &[Vec3]| v[tri[0]] * w[0] + v[tri[1]] * w[1] + v[tri[2]] * w[2];
        let [p0, p1, p2] = tri.map(|i| m.positions[i]);
        let p = lerp3(&m.positions);
        // Barycentric interpolation: a few roundings of terms no larger than the largest
        // vertex coordinate.
        let p_error = REL_ERROR * p0.abs().max(p1.abs()).max(p2.abs()).max_element();
        let ns = m.normals.as_deref().map(lerp3);
        let (uv, dpdu) = match &m.uvs {
            Some(uvs) => {
                let [t0, t1, t2] = tri.map(|i| uvs[i]);
                let uv = t0 * w[0] + t1 * w[1] + t2 * w[2];
                (uv, dpdu_of(p0, p1, p2, t0, t1, t2))
            }
            None => (Vec2::ZERO, Vec3::ZERO),
        };
        let tangent = m.tangents.as_deref().map(|t| t[tri[0]] * w[0] + t[tri[1]] * w[1] + t[tri[2]] * w[2]);
        LocalHit { p, p_error, n: triangle::normal(p0, p1, p2), ns, uv, dpdu, tangent }
    }
}

/// dp/du of the triangle's linear uv mapping, from p_i - p_2 = (u_i - u_2) dp/du +
/// (v_i - v_2) dp/dv; zero when the uv triangle is degenerate.
fn dpdu_of(p0: Vec3, p1: Vec3, p2: Vec3, t0: Vec2, t1: Vec2, t2: Vec2) -> Vec3 {
    let (d02, d12) = (t0 - t2, t1 - t2);
    let det = d02.x * d12.y - d02.y * d12.x;
    // The cross product's rounding is about 2^-23 of the squared edge lengths; a uv triangle
    // whose doubled area is below 1e-6 of them (8 times that) is treated as degenerate.
    let scale = d02.length_squared().max(d12.length_squared());
    if det.is_nan() || det.abs() <= 1e-6 * scale {
        return Vec3::ZERO;
    }
    let dpdu = ((p0 - p2) * d12.y - (p1 - p2) * d02.y) / det;
    if dpdu.is_finite() { dpdu } else { Vec3::ZERO }
}
