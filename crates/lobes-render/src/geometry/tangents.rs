//! Per-vertex tangents by mikktspace.

use super::error::GeometryError;
use super::mesh::Mesh;
use glam::{Vec3, Vec4};

/// The mesh as mikktspace sees it: read-only attributes and one output tangent per corner.
struct Corners<'a> {
    mesh: &'a Mesh,
    normals: &'a [Vec3],
    uvs: &'a [glam::Vec2],
    out: Vec<Vec4>,
}

impl mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.mesh.indices[face][vert] as usize].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.normals[self.mesh.indices[face][vert] as usize].to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.mesh.indices[face][vert] as usize].to_array()
    }

    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        self.out[3 * face + vert] = Vec4::from_array(tangent);
    }
}

/// Two corner tangents are the same vertex tangent when their handedness agrees and their
/// directions differ by less than about 0.1 degree (cos > 1 - 1e-6).
fn same(a: Vec4, b: Vec4) -> bool {
    a.w == b.w && a.truncate().dot(b.truncate()) > 1.0 - 1e-6
}

/// Fills `mesh.tangents` (the mesh has normals and UVs). Each vertex takes the tangent of its
/// first corner; a corner whose tangent differs gets a copy of the vertex (matching copies
/// are shared), so that per-vertex interpolation reproduces mikktspace's per-corner result.
pub(super) fn mikktspace(mesh: &mut Mesh) -> Result<(), GeometryError> {
    let (Some(normals), Some(uvs)) = (mesh.normals.as_deref(), mesh.uvs.as_deref()) else {
        return Err(GeometryError::NeedsUvs { mesh: mesh.name.clone() });
    };
    let mut corners = Corners { mesh, normals, uvs, out: vec![Vec4::ZERO; 3 * mesh.indices.len()] };
    if !mikktspace::generate_tangents(&mut corners) {
        return Err(GeometryError::Mikktspace { mesh: mesh.name.clone() });
    }
    // Unit xyz and w = +-1; a corner mikktspace could not orient (degenerate uv or
    // geometry) comes out zero or non-finite and is given a zero tangent, which hits report
    // as no vertex tangent.
    let Corners { out: raw, .. } = corners;
    let out: Vec<Vec4> = raw
        .iter()
        .map(|t| match t.truncate().try_normalize() {
            Some(xyz) => xyz.extend(if t.w < 0.0 { -1.0 } else { 1.0 }),
            None => Vec4::ZERO,
        })
        .collect();
    let n = mesh.positions.len();
    let mut tangents: Vec<Option<Vec4>> = vec![None; n];
    // Copies made of each original vertex, with their tangents.
    let mut copies: Vec<Vec<(u32, Vec4)>> = vec![Vec::new(); n];
    let mut extra: Vec<(usize, Vec4)> = Vec::new();
    for (face, tri) in mesh.indices.iter_mut().enumerate() {
        for (vert, index) in tri.iter_mut().enumerate() {
            let t = out[3 * face + vert];
            let v = *index as usize;
            match tangents[v] {
                None => tangents[v] = Some(t),
                Some(first) if same(first, t) => {}
                Some(_) => {
                    if let Some(&(copy, _)) = copies[v].iter().find(|(_, c)| same(*c, t)) {
                        *index = copy;
                    } else {
                        let copy = (n + extra.len()) as u32;
                        extra.push((v, t));
                        copies[v].push((copy, t));
                        *index = copy;
                    }
                }
            }
        }
    }
    for &(v, _) in &extra {
        mesh.positions.push(mesh.positions[v]);
        if let Some(normals) = &mut mesh.normals {
            normals.push(normals[v]);
        }
        if let Some(uvs) = &mut mesh.uvs {
            uvs.push(uvs[v]);
        }
    }
    let mut all: Vec<Vec4> = tangents.into_iter().map(|t| t.unwrap_or(Vec4::ZERO)).collect();
    all.extend(extra.iter().map(|&(_, t)| t));
    mesh.tangents = Some(all);
    Ok(())
}
