//! glTF 2.0 input through the `gltf` crate (`.gltf` with external or embedded buffers, and
//! `.glb`). Every triangle primitive (triangles, strips and fans; points and lines are not
//! surfaces and are skipped) of every mesh reachable from the default scene (or the first
//! scene) is merged into one mesh, with its node's world transform applied: positions by the
//! matrix, normals by its inverse transpose, tangents by its linear part (w flipped, and the
//! winding reversed, where the matrix mirrors, as the glTF specification prescribes).
//! Attributes read: POSITION, NORMAL, TEXCOORD_0, TANGENT.

use super::error::GeometryError;
use super::mesh::{MAX_TRIANGLES, Mesh};
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use std::path::Path;

/// Where a glTF file's bytes and its external buffers come from.
pub(super) enum Source<'a> {
    /// A file; external buffers are files beside it.
    File(&'a Path),
    /// Bytes in memory; external buffers are looked up by their URI.
    Bytes { file: &'a [u8], resources: &'a [(&'a str, &'a [u8])] },
}

pub(super) fn load(source: Source<'_>, name: String) -> Result<Mesh, GeometryError> {
    // The gltf crate panics on some malformed files instead of returning an error (version 1.4
    // indexes past the accessors while validating a primitive whose POSITION names a missing one;
    // found by fuzzing): a panic in it is that file's error, and it prints nothing.
    QUIET.with(|q| q.set(true));
    install_quiet_hook();
    let result = std::panic::catch_unwind(|| read(&source, name.clone()));
    QUIET.with(|q| q.set(false));
    result.unwrap_or_else(|p| {
        let what = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
        Err(GeometryError::Parse {
            mesh: name,
            line: None,
            message: format!("malformed glTF: the glTF reader failed ({})", what.unwrap_or_default()),
        })
    })
}

thread_local! {
    /// Set while this thread reads a glTF file: the panic hook then stays silent.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Wraps the process's panic hook, once, so that it prints nothing for a panic on a thread that
/// is reading a glTF file ([`QUIET`]) and behaves as before everywhere else.
fn install_quiet_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(|q| q.get()) {
                previous(info);
            }
        }));
    });
}

fn read(source: &Source<'_>, name: String) -> Result<Mesh, GeometryError> {
    let parse = |message: String, line: Option<usize>| GeometryError::Parse { mesh: name.clone(), line, message };
    let opened = match source {
        Source::File(path) => gltf::Gltf::open(path),
        Source::Bytes { file, .. } => gltf::Gltf::from_slice(file),
    };
    let gltf = opened.map_err(|e| match e {
        gltf::Error::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
            GeometryError::Io { mesh: name.clone(), message: "no such file".to_string() }
        }
        gltf::Error::Io(io) => GeometryError::Io { mesh: name.clone(), message: io.to_string() },
        gltf::Error::Deserialize(json) => parse(json.to_string(), Some(json.line())),
        other => parse(other.to_string(), None),
    })?;
    let placed = placed_primitives(&gltf.document);
    // Count before any buffer is read.
    let mut triangles = 0u64;
    let mut vertices = 0u64;
    for (_, prim) in &placed {
        let Some(pos) = prim.get(&gltf::Semantic::Positions) else {
            return Err(parse(format!("mesh primitive {} has no POSITION", prim.index()), None));
        };
        let corners = prim.indices().map_or(pos.count(), |a| a.count()) as u64;
        triangles += match prim.mode() {
            Mode::Triangles => corners / 3,
            _ => corners.saturating_sub(2),
        };
        vertices += pos.count() as u64;
    }
    let too_large = |what, count, limit| GeometryError::TooLarge { mesh: name.clone(), what, count, limit };
    if triangles > MAX_TRIANGLES {
        return Err(too_large("triangles", triangles, MAX_TRIANGLES));
    }
    if vertices > 3 * MAX_TRIANGLES {
        return Err(too_large("vertices", vertices, 3 * MAX_TRIANGLES));
    }
    let buffers = match source {
        Source::File(path) => {
            let base = path.parent().unwrap_or(Path::new("."));
            gltf::import_buffers(&gltf.document, Some(base), gltf.blob).map_err(|e| parse(e.to_string(), None))?
        }
        Source::Bytes { resources, .. } => {
            let mut out = Vec::new();
            for b in gltf.document.buffers() {
                let data = match b.source() {
                    gltf::buffer::Source::Bin => gltf.blob.clone(),
                    gltf::buffer::Source::Uri(uri) => resources.iter().find(|r| r.0 == uri).map(|r| r.1.to_vec()),
                };
                let data =
                    data.ok_or_else(|| parse(format!("buffer {} ({:?}) is not given", b.index(), b.source()), None))?;
                if data.len() < b.length() {
                    return Err(parse(
                        format!("buffer {} holds {} bytes, less than its length {}", b.index(), data.len(), b.length()),
                        None,
                    ));
                }
                out.push(gltf::buffer::Data(data));
            }
            out
        }
    };
    let mut parts = Vec::with_capacity(placed.len());
    for (matrix, prim) in &placed {
        parts.push(read_primitive(prim, *matrix, &buffers, &name)?);
    }
    let all_normals = parts.iter().all(|p| p.normals.is_some());
    let all_uvs = parts.iter().all(|p| p.uvs.is_some());
    let all_tangents = parts.iter().all(|p| p.tangents.is_some());
    let mut mesh = Mesh { name, ..Default::default() };
    let (mut normals, mut uvs, mut tangents) = (Vec::new(), Vec::new(), Vec::new());
    for part in parts {
        let offset = mesh.positions.len() as u32;
        mesh.positions.extend(part.positions);
        mesh.indices.extend(part.indices.iter().map(|t| t.map(|i| i + offset)));
        if all_normals {
            normals.extend(part.normals.unwrap_or_default());
        }
        if all_uvs {
            uvs.extend(part.uvs.unwrap_or_default());
        }
        if all_tangents {
            tangents.extend(part.tangents.unwrap_or_default());
        }
    }
    if !mesh.positions.is_empty() {
        mesh.normals = all_normals.then_some(normals);
        mesh.uvs = all_uvs.then_some(uvs);
        mesh.tangents = all_tangents.then_some(tangents);
    }
    Ok(mesh)
}

/// Every triangle-based primitive under the scene, with its node's world matrix.
fn placed_primitives(doc: &gltf::Document) -> Vec<(Mat4, gltf::Primitive<'_>)> {
    fn visit<'a>(node: gltf::Node<'a>, parent: Mat4, out: &mut Vec<(Mat4, gltf::Primitive<'a>)>) {
        let m = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            let surfaces = mesh
                .primitives()
                .filter(|p| matches!(p.mode(), Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan));
            out.extend(surfaces.map(|p| (m, p)));
        }
        for child in node.children() {
            visit(child, m, out);
        }
    }
    let mut out = Vec::new();
    match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => scene.nodes().for_each(|n| visit(n, Mat4::IDENTITY, &mut out)),
        // A file without scenes: its meshes as they are.
        None => {
            for mesh in doc.meshes() {
                let surfaces = mesh
                    .primitives()
                    .filter(|p| matches!(p.mode(), Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan));
                out.extend(surfaces.map(|p| (Mat4::IDENTITY, p)));
            }
        }
    }
    out
}

struct Part {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    tangents: Option<Vec<Vec4>>,
    indices: Vec<[u32; 3]>,
}

/// Checks that an accessor has the layout its attribute needs and lies inside its buffer
/// (the `gltf` reader would otherwise stop silently or assert).
fn check_accessor(
    acc: &gltf::Accessor<'_>,
    what: &str,
    dims: Dimensions,
    types: &[DataType],
    buffers: &[gltf::buffer::Data],
    name: &str,
) -> Result<(), GeometryError> {
    let fail = |message: String| GeometryError::Parse { mesh: name.to_string(), line: None, message };
    if acc.dimensions() != dims || !types.contains(&acc.data_type()) {
        return Err(fail(format!(
            "accessor {} ({what}) is {:?} of {:?}, expected {dims:?} of one of {types:?}",
            acc.index(),
            acc.dimensions(),
            acc.data_type()
        )));
    }
    if acc.count() == 0 {
        return Err(fail(format!("accessor {} ({what}) is empty", acc.index())));
    }
    let Some(view) = acc.view() else {
        return Err(fail(format!(
            "accessor {} ({what}) has no buffer view (sparse-only data is not read)",
            acc.index()
        )));
    };
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem);
    let buffer_len = buffers.get(view.buffer().index()).map_or(0, |b| b.len());
    let end = (acc.count() as u64 - 1) * stride as u64 + elem as u64 + acc.offset() as u64;
    if stride < elem || end > view.length() as u64 || (view.offset() + view.length()) as u64 > buffer_len as u64 {
        return Err(fail(format!("accessor {} ({what}) lies outside its buffer", acc.index())));
    }
    Ok(())
}

fn read_primitive(
    prim: &gltf::Primitive<'_>,
    matrix: Mat4,
    buffers: &[gltf::buffer::Data],
    name: &str,
) -> Result<Part, GeometryError> {
    use gltf::Semantic;
    let f32_only = [DataType::F32];
    let uv_types = [DataType::F32, DataType::U8, DataType::U16];
    let index_types = [DataType::U8, DataType::U16, DataType::U32];
    let Some(pos) = prim.get(&Semantic::Positions) else {
        let message = format!("mesh primitive {} has no POSITION", prim.index());
        return Err(GeometryError::Parse { mesh: name.to_string(), line: None, message });
    };
    check_accessor(&pos, "POSITION", Dimensions::Vec3, &f32_only, buffers, name)?;
    let count = pos.count();
    let attribute = |sem: Semantic, what: &str, dims, types: &[DataType]| -> Result<bool, GeometryError> {
        match prim.get(&sem) {
            Some(acc) => {
                check_accessor(&acc, what, dims, types, buffers, name)?;
                if acc.count() != count {
                    return Err(GeometryError::AttributeCount {
                        mesh: name.to_string(),
                        attribute: if what == "NORMAL" {
                            "normal"
                        } else if what == "TANGENT" {
                            "tangent"
                        } else {
                            "texture coordinate"
                        },
                        count: acc.count(),
                        vertices: count,
                    });
                }
                Ok(true)
            }
            None => Ok(false),
        }
    };
    let has_n = attribute(Semantic::Normals, "NORMAL", Dimensions::Vec3, &f32_only)?;
    let has_uv = attribute(Semantic::TexCoords(0), "TEXCOORD_0", Dimensions::Vec2, &uv_types)?;
    let has_t = attribute(Semantic::Tangents, "TANGENT", Dimensions::Vec4, &f32_only)?;
    if let Some(acc) = prim.indices() {
        check_accessor(&acc, "indices", Dimensions::Scalar, &index_types, buffers, name)?;
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let lost = || GeometryError::Parse {
        mesh: name.to_string(),
        line: None,
        message: format!("mesh primitive {}: its data could not be read from the buffers", prim.index()),
    };
    let linear = Mat3::from_mat4(matrix);
    let normal_matrix = linear.inverse().transpose();
    let mirrors = linear.determinant() < 0.0;
    let positions: Vec<Vec3> =
        reader.read_positions().ok_or_else(lost)?.map(|p| matrix.transform_point3(Vec3::from(p))).collect();
    let normals = if has_n {
        let it = reader.read_normals().ok_or_else(lost)?;
        Some(it.map(|n| (normal_matrix * Vec3::from(n)).normalize_or_zero()).collect())
    } else {
        None
    };
    let uvs = if has_uv {
        Some(reader.read_tex_coords(0).ok_or_else(lost)?.into_f32().map(Vec2::from).collect())
    } else {
        None
    };
    let tangents = if has_t {
        let it = reader.read_tangents().ok_or_else(lost)?;
        Some(
            it.map(|t| {
                let xyz = (linear * Vec3::new(t[0], t[1], t[2])).normalize_or_zero();
                let w = if (t[3] < 0.0) != mirrors { -1.0 } else { 1.0 };
                xyz.extend(w)
            })
            .collect(),
        )
    } else {
        None
    };
    let corners: Vec<u32> = match reader.read_indices() {
        Some(ix) => ix.into_u32().collect(),
        None if prim.indices().is_some() => return Err(lost()),
        None => (0..count as u32).collect(),
    };
    let mut indices: Vec<[u32; 3]> = match prim.mode() {
        Mode::TriangleStrip => (0..corners.len().saturating_sub(2))
            .map(|i| {
                // Every other triangle of a strip is reversed to keep a consistent winding.
                if i % 2 == 0 {
                    [corners[i], corners[i + 1], corners[i + 2]]
                } else {
                    [corners[i + 1], corners[i], corners[i + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan => {
            (1..corners.len().saturating_sub(1)).map(|i| [corners[0], corners[i], corners[i + 1]]).collect()
        }
        _ => corners.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    };
    if mirrors {
        indices.iter_mut().for_each(|t| t.swap(1, 2));
    }
    if let Some((triangle, &index)) =
        indices.iter().enumerate().find_map(|(k, t)| t.iter().find(|&&i| i as usize >= count).map(|i| (k, i)))
    {
        return Err(GeometryError::IndexOutOfRange {
            mesh: name.to_string(),
            triangle,
            index: index.into(),
            vertices: count,
        });
    }
    Ok(Part { positions, normals, uvs, tangents, indices })
}
