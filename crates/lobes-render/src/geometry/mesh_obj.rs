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
    let totals = check_size(text, &name)?;
    check_faces(text, &name, totals)?;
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
/// anything is parsed or allocated. Returns the counts of positions, texture coordinates and
/// normals.
fn check_size(text: &[u8], name: &str) -> Result<[u64; 3], GeometryError> {
    let mut triangles = 0u64;
    let mut totals = [0u64; 3];
    for line in text.split(|&b| b == b'\n') {
        let mut words = line.split(|b| b.is_ascii_whitespace()).filter(|w| !w.is_empty());
        match words.next() {
            Some(b"f") => triangles += (words.count() as u64).saturating_sub(2),
            Some(b"v") => totals[0] += 1,
            Some(b"vt") => totals[1] += 1,
            Some(b"vn") => totals[2] += 1,
            _ => {}
        }
    }
    let too_large = |what, count, limit| GeometryError::TooLarge { mesh: name.to_string(), what, count, limit };
    if triangles > MAX_TRIANGLES {
        return Err(too_large("triangles", triangles, MAX_TRIANGLES));
    }
    if totals[0] > 3 * MAX_TRIANGLES {
        return Err(too_large("vertices", totals[0], 3 * MAX_TRIANGLES));
    }
    Ok(totals)
}

/// Checks that every index of every face names a position, texture coordinate or normal that
/// exists: a positive index one of the file's (`totals`, as OBJ lets a face refer ahead), a
/// negative one, counted back from the latest, one already read. tobj resolves a relative
/// index past the start to an enormous one, and then multiplies it (tobj 4.0 overflows there,
/// found by fuzzing: a panic in builds with overflow checks, and a wrapped index otherwise).
/// Indices that are not integers are left to tobj, which reports them.
fn check_faces(text: &[u8], name: &str, totals: [u64; 3]) -> Result<(), GeometryError> {
    const KINDS: [&str; 3] = ["position", "texture coordinate", "normal"];
    let mut seen = [0u64; 3];
    for (i, line) in text.split(|&b| b == b'\n').enumerate() {
        let mut words = line.split(|b| b.is_ascii_whitespace()).filter(|w| !w.is_empty());
        let kind = match words.next() {
            Some(b"v") => Some(0),
            Some(b"vt") => Some(1),
            Some(b"vn") => Some(2),
            Some(b"f") => None,
            _ => continue,
        };
        if let Some(k) = kind {
            seen[k] += 1;
            continue;
        }
        for word in words {
            for (k, part) in word.split(|&b| b == b'/').take(3).enumerate() {
                let Some(index) = std::str::from_utf8(part).ok().and_then(|p| p.parse::<i64>().ok()) else { continue };
                let (ok, available, counted) = if index > 0 {
                    (index.unsigned_abs() <= totals[k], totals[k], "in the file")
                } else {
                    (index != 0 && index.unsigned_abs() <= seen[k], seen[k], "before this line")
                };
                if !ok {
                    return Err(GeometryError::Parse {
                        mesh: name.to_string(),
                        line: Some(i + 1),
                        message: format!(
                            "face vertex `{}`: {} index {index} is out of range ({available} {}s {counted}; \
                             allowed 1 to {available}, or -1 to -{available} counting back)",
                            String::from_utf8_lossy(word),
                            KINDS[k],
                            KINDS[k]
                        ),
                    });
                }
            }
        }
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
