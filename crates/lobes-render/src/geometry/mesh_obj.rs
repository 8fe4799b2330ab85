//! Wavefront OBJ input through `tobj`: polygons triangulated, one index per vertex (positions,
//! normals and texture coordinates are re-indexed together), all objects merged.

use super::error::GeometryError;
use super::mesh::{MAX_TRIANGLES, Mesh};
use glam::{Vec2, Vec3};
use std::io::{BufReader, ErrorKind};
use std::path::Path;

pub(super) fn load(path: &Path, name: String) -> Result<Mesh, GeometryError> {
    let text = std::fs::read(path).map_err(|e| GeometryError::Io {
        mesh: name.clone(),
        message: if e.kind() == ErrorKind::NotFound { "no such file".to_string() } else { e.to_string() },
    })?;
    parse(&text, name)
}

/// The mesh of an OBJ file's bytes.
pub(super) fn parse(text: &[u8], name: String) -> Result<Mesh, GeometryError> {
    check_size(text, &name)?;
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    // Materials are not read: the scene file assigns them.
    let (models, _materials) =
        tobj::load_obj_buf(&mut BufReader::new(text), &options, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| GeometryError::Parse { mesh: name.clone(), line: locate(text, &e), message: e.to_string() })?;
    let all_normals = models.iter().all(|m| !m.mesh.normals.is_empty() || m.mesh.indices.is_empty());
    let all_uvs = models.iter().all(|m| !m.mesh.texcoords.is_empty() || m.mesh.indices.is_empty());
    let mut mesh = Mesh { name, ..Default::default() };
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    for m in models.iter().map(|m| &m.mesh).filter(|m| !m.indices.is_empty()) {
        let base = mesh.positions.len() as u32;
        let vertices = m.positions.len() / 3;
        mesh.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        if all_normals {
            normals.extend(m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2]).normalize_or_zero()));
        }
        if all_uvs {
            // OBJ's v grows upward; Mitsuba's (and ours) downward.
            uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], 1.0 - t[1])));
        }
        for (k, tri) in m.indices.chunks_exact(3).enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= vertices) {
                return Err(GeometryError::IndexOutOfRange {
                    mesh: mesh.name.clone(),
                    triangle: mesh.indices.len() + k,
                    index: index.into(),
                    vertices,
                });
            }
            mesh.indices.push([tri[0] + base, tri[1] + base, tri[2] + base]);
        }
    }
    if !mesh.positions.is_empty() {
        mesh.normals = all_normals.then_some(normals);
        mesh.uvs = all_uvs.then_some(uvs);
    }
    Ok(mesh)
}

/// Refuses files with more than [`MAX_TRIANGLES`] triangles (a polygon of n vertices makes
/// n - 2) or three times as many vertices, counted from the face and vertex lines before
/// anything is parsed or allocated.
fn check_size(text: &[u8], name: &str) -> Result<(), GeometryError> {
    let mut triangles = 0u64;
    let mut vertices = 0u64;
    for line in text.split(|&b| b == b'\n') {
        let mut words = line.split(|b| b.is_ascii_whitespace()).filter(|w| !w.is_empty());
        match words.next() {
            Some(b"f") => triangles += (words.count() as u64).saturating_sub(2),
            Some(b"v") => vertices += 1,
            _ => {}
        }
    }
    let too_large = |what, count, limit| GeometryError::TooLarge { mesh: name.to_string(), what, count, limit };
    if triangles > MAX_TRIANGLES {
        return Err(too_large("triangles", triangles, MAX_TRIANGLES));
    }
    if vertices > 3 * MAX_TRIANGLES {
        return Err(too_large("vertices", vertices, 3 * MAX_TRIANGLES));
    }
    Ok(())
}

/// The 1-based line of the first statement that could have caused `err` (tobj does not say
/// where it stopped), found by checking each statement of the kind the error names.
fn locate(text: &[u8], err: &tobj::LoadError) -> Option<usize> {
    use tobj::LoadError as E;
    let text = String::from_utf8_lossy(text);
    let floats = |words: &[&str], n: usize| words.len() >= n && words[..n].iter().all(|w| w.parse::<f32>().is_ok());
    let positions = text.lines().filter(|l| l.split_whitespace().next() == Some("v")).count() as i64;
    let face_index_ok = |word: &str| {
        word.split('/').next().and_then(|i| i.parse::<i64>().ok()).is_some_and(|i| i != 0 && i.abs() <= positions)
    };
    let bad = |keyword: &str, words: &[&str]| -> bool {
        match (err, keyword) {
            (E::PositionParseError, "v") => !floats(words, 3),
            (E::NormalParseError, "vn") => !floats(words, 3),
            (E::TexcoordParseError, "vt") => !floats(words, 2),
            (E::FaceParseError | E::InvalidPolygon, "f") => {
                words.len() < 3 || words.iter().any(|w| w.split('/').next().is_none_or(|i| i.parse::<i64>().is_err()))
            }
            (E::FaceVertexOutOfBounds, "f") => !words.iter().all(|w| face_index_ok(w)),
            _ => false,
        }
    };
    text.lines().enumerate().find_map(|(i, line)| {
        let mut words = line.split_whitespace();
        let keyword = words.next()?;
        let rest: Vec<&str> = words.collect();
        bad(keyword, &rest).then_some(i + 1)
    })
}
