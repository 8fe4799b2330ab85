//! Scene files: TOML in, [`Scene`] out. The format is documented in `docs/scene-format.md`.
//!
//! Everything is validated before anything large is allocated: image sizes and sample counts
//! against [`crate::scene`]'s limits, every number for finiteness and range, every key against
//! the keys its table knows. Paths inside a scene (maps, meshes, textures, material files) are
//! relative to the scene file's folder.

pub mod reader;

use crate::camera::{Camera, CameraError};
use crate::film::Filter;
use crate::geometry::{Geometry, GeometryError, Instance, Mesh, MeshAccel, Shape};
use crate::light::{Environment, Light};
use crate::sampler::Sampler;
use crate::scene::{FilmSettings, FurMaps, Integrator, MAX_DEPTH, MAX_PIXELS, MAX_SIDE, MAX_SPP, Object, Scene};
use crate::tangent::{DEFAULT_ROTATION_SCALE_DEGREES, Rotation, TangentField, TangentSource};
use crate::texture::{Channel, Encoding, Scalar, Texture};
use glam::{Affine3A, Quat, Vec3};
use lobes::Material;
use lobes::envmap::{EnvMap, EnvSampling};
use reader::{Doc, Path as FieldPath, SceneError, Table, describe};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Value;

/// Largest coordinate magnitude accepted anywhere in a scene: far beyond any scene's extent, and
/// small enough that squared distances stay finite in f32.
const MAX_COORD: f64 = 1e9;
/// Side of a `plane` shape by default: a floor that reaches the horizon of any preview scene.
const PLANE_SIZE: f64 = 1000.0;
/// Largest light intensity / radiance component accepted (f32 headroom for products with f).
const MAX_POWER: f64 = 1e12;

/// Reads and validates the scene file at `path`.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: file.clone(),
        position: None,
        field: String::new(),
        message: format!("cannot read the scene file: {e}"),
    })?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    from_str(&text, &file, &dir)
}

/// Reads a scene from TOML `text`; `file` names it in errors and `dir` resolves relative paths.
pub fn from_str(text: &str, file: &str, dir: &Path) -> Result<Scene, SceneError> {
    let (doc, table) = Doc::parse(file, text)?;
    let root = Table::new(&doc, FieldPath::default(), &table);
    let reader = Reader { dir: dir.to_path_buf(), materials: root.table("materials")? };
    let scene = reader.scene(&root)?;
    root.finish()?;
    Ok(scene)
}

struct Reader<'d, 't> {
    dir: PathBuf,
    /// The `[materials]` table of named materials.
    materials: Option<Table<'d, 't>>,
}

impl<'d, 't> Reader<'d, 't> {
    fn resolve(&self, p: &str) -> PathBuf {
        self.dir.join(p)
    }

    fn scene(&self, root: &Table<'d, 't>) -> Result<Scene, SceneError> {
        let film = match root.table("film")? {
            Some(t) => film(&t)?,
            None => FilmSettings { width: 512, height: 512, filter: Filter::Box, exposure: 0.0 },
        };
        let (integrator, spp, seed, sampler) = match root.table("render")? {
            Some(t) => render_settings(&t)?,
            None => (Integrator::Direct, 16, 0, Sampler::default()),
        };
        let camera = match root.table("camera")? {
            Some(t) => camera(&t, &film)?,
            None => return Err(root.err("camera", "missing; every scene needs a [camera] with position and look_at")),
        };
        let environment = match root.table("environment")? {
            Some(t) => Some(self.environment(&t)?),
            None => None,
        };
        let mut instances = Vec::new();
        let mut objects = Vec::new();
        let mut lights = Vec::new();
        for t in root.tables("lights")? {
            let (light, shape) = light(&t, instances.len() as u32)?;
            if let Some((shape, to_world)) = shape {
                instances.push(Instance::new(shape, to_world));
                objects.push(Object {
                    name: format!("{}", t.path),
                    material: black(),
                    tangent: TangentField { source: TangentSource::Uv, rotation: Rotation::None },
                    fur: None,
                    emitter: Some(lights.len() as u32),
                });
            }
            lights.push(light);
        }
        for t in root.tables("shapes")? {
            let (shape, to_world, object) = self.shape(&t)?;
            instances.push(Instance::new(shape, to_world));
            objects.push(object);
        }
        if let Some(m) = &self.materials {
            for key in m.table.keys() {
                // Named materials are read where shapes use them; reading each once here reports
                // errors in unused ones too.
                self.named_material(m, key)?;
            }
        }
        Ok(Scene {
            camera,
            film,
            integrator,
            spp,
            seed,
            sampler,
            geometry: Geometry::new(instances),
            objects,
            lights,
            environment,
        })
    }

    fn environment(&self, t: &Table) -> Result<Environment, SceneError> {
        let file =
            t.string("file")?.ok_or_else(|| t.err("file", "missing; the environment map's .exr or .hdr file"))?;
        let rotation = t.number_in("rotation", Some(0.0), -360.0, 360.0)? as f32;
        let scale = t.number_in("scale", Some(1.0), 0.0, MAX_POWER)? as f32;
        // The names of EnvSampling::NAMES (tests/scene_errors.rs ties the two).
        let sampling = EnvSampling::from_name(t.choice("sampling", &["compensated", "luminance"])?).unwrap_or_default();
        let mut map = EnvMap::from_file_sampled(self.resolve(file), rotation, sampling)
            .map_err(|e| t.err("file", e.to_string()))?;
        map.set_scale(scale).map_err(|e| t.err("scale", e.to_string()))?;
        for w in &map.warnings {
            eprintln!("warning: {}: {w}", t.path);
        }
        t.finish()?;
        Ok(map)
    }

    /// The material of a shape: a named material of `[materials]`, a preset name, a `.toml` or
    /// `.json` file, or an inline table.
    fn material(&self, t: &Table, key: &'static str) -> Result<Material, SceneError> {
        let at = t.path.key(key);
        match t.get(key) {
            None => Err(t.err(key, "missing; a preset name, a material file, a [materials] name or a table")),
            Some(Value::String(name)) => {
                if let Some(m) = &self.materials
                    && m.table.contains_key(name)
                {
                    return self.named_material(m, name);
                }
                if name.ends_with(".toml") || name.ends_with(".json") {
                    return Material::from_file(&self.resolve(name)).map_err(|e| t.doc.error(&at, e.to_string()));
                }
                Material::preset(name).ok_or_else(|| {
                    let names = lobes::presets::names();
                    let hint = lobes::params::closest(name, &names)
                        .map(|c| format!(" (did you mean {c:?}?)"))
                        .unwrap_or_default();
                    t.doc.error(
                        &at,
                        format!(
                            "unknown material {name:?}{hint}: not in [materials], not a preset, not a .toml/.json file"
                        ),
                    )
                })
            }
            Some(v @ Value::Table(_)) => inline_material(t.doc, &at, v),
            Some(other) => Err(t.err(key, format!("expected a material name or table, found {}", describe(other)))),
        }
    }

    /// An image texture named by `key` of `t`, relative to the scene's folder.
    fn texture(&self, t: &Table, key: &'static str, encoding: Encoding) -> Result<Arc<Texture>, SceneError> {
        let file = t.string(key)?.ok_or_else(|| t.err(key, "missing; an image file (.png, .jpg, .exr, .hdr)"))?;
        let tex = Texture::load(&self.resolve(file), encoding).map_err(|e| t.err(key, e.to_string()))?;
        Ok(Arc::new(tex))
    }

    /// A mesh shape's `file` (OBJ or glTF 2.0), with MikkTSpace tangents generated when the
    /// file has UVs but no tangents and the shape asks for them.
    fn mesh(&self, t: &Table) -> Result<Arc<MeshAccel>, SceneError> {
        let file = t.string("file")?.ok_or_else(|| t.err("file", "missing; an .obj, .gltf or .glb file"))?;
        let mut mesh = Mesh::load(&self.resolve(file)).map_err(|e| t.err("file", e.to_string()))?;
        let wants_tangents = matches!(t.table.get("tangent"), Some(Value::String(s)) if s == "mikktspace")
            || matches!(t.table.get("tangent"), Some(Value::Table(m)) if m.get("type").and_then(Value::as_str) == Some("mikktspace"));
        if wants_tangents && mesh.tangents.is_none() {
            mesh.generate_mikktspace().map_err(|e| t.err("tangent", e.to_string()))?;
        }
        MeshAccel::new(mesh).map(Arc::new).map_err(|e| t.err("file", e.to_string()))
    }

    /// A shape's `fur` table: the hair density, length and radii of its `fakefur` material, each a
    /// number or `{ file = ..., channel = ..., scale = ... }` (texel value x scale); those it
    /// leaves out keep the material's values.
    fn fur_maps(&self, t: &Table, material: &Material) -> Result<FurMaps, SceneError> {
        let Material::Fakefur(fur) = material else {
            return Err(t.doc.error(&t.path, "a fur table needs a fakefur material (see docs/fur.md)"));
        };
        let value = |key: &'static str, own: f32| -> Result<Scalar, SceneError> {
            let max = lobes::models::fakefur::MAX_SIZE;
            match t.get(key) {
                None => Ok(Scalar::Constant(own)),
                Some(Value::Integer(_) | Value::Float(_)) => {
                    Ok(Scalar::Constant(t.number_in(key, None, 0.0, max)? as f32))
                }
                Some(Value::Table(_)) => {
                    let m = t.table(key)?.expect("the key holds a table");
                    let tex = self.texture(&m, "file", Encoding::Linear)?;
                    let name = m.string("channel")?.unwrap_or("r");
                    let channel = Channel::from_name(name)
                        .ok_or_else(|| m.err("channel", format!("must be r, g, b or a, found {name:?}")))?;
                    let scale = m.number_in("scale", Some(1.0), 0.0, max)? as f32;
                    m.finish()?;
                    let s = Scalar::Texture { tex, channel, scale };
                    let (lo, hi) = s.range();
                    if !(lo >= 0.0 && hi as f64 <= max) {
                        return Err(m.err(
                            "file",
                            format!("texel values x scale span [{lo}, {hi}]; {key} must stay in [0, {max}]"),
                        ));
                    }
                    Ok(s)
                }
                Some(other) => {
                    Err(t.err(key, format!("expected a number or a texture table, found {}", describe(other))))
                }
            }
        };
        let own = fur.sizes;
        let maps = FurMaps {
            density: value("density", own.density)?,
            hair_length: value("hair_length", own.hair_length)?,
            radius_base: value("radius_base", own.radius_base)?,
            radius_top: value("radius_top", own.radius_top)?,
        };
        // Hairs taper, as the material reader requires: the tip may be no wider than the root
        // anywhere, which the two ranges guarantee.
        let (top_max, base_min) = (maps.radius_top.range().1, maps.radius_base.range().0);
        if top_max > base_min {
            return Err(t.err(
                "radius_top",
                format!("hairs taper: radius_top (up to {top_max}) must not exceed radius_base (down to {base_min})"),
            ));
        }
        t.finish()?;
        Ok(maps)
    }

    /// `tangent` (a source: a name, or a table with `type` and its parameters) and
    /// `tangent_rotation` (degrees, or a table naming a map) of a shape.
    fn tangent_field(&self, t: &Table) -> Result<TangentField, SceneError> {
        const SOURCES: &[&str] = &["uv", "mikktspace", "radial", "concentric", "axis", "map"];
        let source = match t.get("tangent") {
            None => TangentSource::Uv,
            Some(Value::String(_)) => match t.choice("tangent", SOURCES)? {
                "uv" => TangentSource::Uv,
                "mikktspace" => TangentSource::Mikktspace,
                other => {
                    return Err(t.err(
                        "tangent",
                        format!("{other:?} needs parameters: write tangent = {{ type = \"{other}\", ... }}"),
                    ));
                }
            },
            Some(Value::Table(_)) => {
                let s = t.table("tangent")?.expect("the key holds a table");
                let source = match s.choice("type", SOURCES)? {
                    "uv" => TangentSource::Uv,
                    "mikktspace" => TangentSource::Mikktspace,
                    kind @ ("radial" | "concentric") => {
                        let axis = s.vec3("axis", Some(Vec3::Z), MAX_COORD)?;
                        if axis == Vec3::ZERO {
                            return Err(s.err("axis", "must not be zero"));
                        }
                        let centre = s.vec3("centre", Some(Vec3::ZERO), MAX_COORD)?;
                        if kind == "radial" {
                            TangentSource::Radial { axis, centre }
                        } else {
                            TangentSource::Concentric { axis, centre }
                        }
                    }
                    "axis" => {
                        let d = s.vec3("direction", None, MAX_COORD)?;
                        if d == Vec3::ZERO {
                            return Err(s.err("direction", "must not be zero"));
                        }
                        TangentSource::Axis(d)
                    }
                    _ => TangentSource::Map(self.texture(&s, "file", Encoding::Linear)?),
                };
                s.finish()?;
                source
            }
            Some(other) => {
                return Err(t.err("tangent", format!("expected a source name or table, found {}", describe(other))));
            }
        };
        let rotation = match t.get("tangent_rotation") {
            None => Rotation::None,
            Some(Value::Integer(_) | Value::Float(_)) => {
                Rotation::Constant((t.number_in("tangent_rotation", None, -360.0, 360.0)? as f32).to_radians())
            }
            Some(Value::Table(_)) => {
                let r = t.table("tangent_rotation")?.expect("the key holds a table");
                let tex = self.texture(&r, "file", Encoding::Linear)?;
                let name = r.string("channel")?.unwrap_or("r");
                let channel = Channel::from_name(name)
                    .ok_or_else(|| r.err("channel", format!("must be r, g, b or a, found {name:?}")))?;
                let scale = r.number_in("scale", Some(DEFAULT_ROTATION_SCALE_DEGREES as f64), -3600.0, 3600.0)? as f32;
                r.finish()?;
                Rotation::Map { tex, channel, scale_degrees: scale }
            }
            Some(other) => {
                return Err(t.err(
                    "tangent_rotation",
                    format!(
                        "expected degrees or {{ file = ..., channel = ..., scale = ... }}, found {}",
                        describe(other)
                    ),
                ));
            }
        };
        TangentField::new(source, rotation).map_err(|e| t.err("tangent", e.to_string()))
    }

    fn named_material(&self, m: &Table, name: &str) -> Result<Material, SceneError> {
        let at = m.path.key(name);
        match &m.table[name] {
            v @ Value::Table(_) => inline_material(m.doc, &at, v),
            Value::String(s) if s.ends_with(".toml") || s.ends_with(".json") => {
                Material::from_file(&self.resolve(s)).map_err(|e| m.doc.error(&at, e.to_string()))
            }
            Value::String(s) => Material::preset(s).ok_or_else(|| m.doc.error(&at, format!("unknown preset {s:?}"))),
            other => Err(m.doc.error(&at, format!("expected a material table or name, found {}", describe(other)))),
        }
    }

    fn shape(&self, t: &Table) -> Result<(Shape, Affine3A, Object), SceneError> {
        let kind = t.choice("type", &["sphere", "disc", "quad", "plane", "cylinder", "torus", "mesh"])?;
        let len = |key: &'static str, default: Option<f64>| -> Result<f32, SceneError> {
            Ok(t.positive(key, default, MAX_COORD)? as f32)
        };
        let shape = match kind {
            "sphere" => Shape::Sphere { radius: len("radius", Some(1.0))? },
            "disc" => Shape::Disc { radius: len("radius", Some(1.0))? },
            "quad" => Shape::Quad { width: len("width", Some(1.0))?, height: len("height", Some(1.0))? },
            "plane" => {
                let size = len("size", Some(PLANE_SIZE))?;
                Shape::Quad { width: size, height: size }
            }
            "cylinder" => Shape::Cylinder { radius: len("radius", Some(1.0))?, height: len("height", Some(1.0))? },
            "torus" => Shape::Torus { major: len("major", Some(1.0))?, minor: len("minor", Some(0.25))? },
            _ => Shape::Mesh(self.mesh(t)?),
        };
        shape.validate().map_err(|e| match e {
            GeometryError::Parameter { field, .. } => t.err(field, e.to_string()),
            other => t.err("type", other.to_string()),
        })?;
        let to_world = transform(t)?;
        let material = self.material(t, "material")?;
        let tangent = self.tangent_field(t)?;
        if tangent.source.needs_vertex_tangents() && !matches!(shape, Shape::Mesh(_)) {
            return Err(t.err(
                "tangent",
                format!("mikktspace tangents exist only on meshes; a {kind} has uv, radial, concentric, axis or map"),
            ));
        }
        if let Shape::Mesh(m) = &shape {
            let mesh = m.mesh();
            if tangent.needs_uv() && !mesh.has_uvs() {
                let key = if tangent.source.needs_uv() { "tangent" } else { "tangent_rotation" };
                return Err(t.err(
                    key,
                    format!(
                        "this {} reads uv coordinates, and {} has none; use radial, concentric or axis",
                        if key == "tangent" { "tangent field" } else { "rotation map" },
                        mesh.name
                    ),
                ));
            }
        }
        let fur = match t.table("fur")? {
            Some(f) => Some(self.fur_maps(&f, &material)?),
            None => None,
        };
        if let (Shape::Mesh(m), Some(maps)) = (&shape, &fur) {
            let sizes = [
                ("density", &maps.density),
                ("hair_length", &maps.hair_length),
                ("radius_base", &maps.radius_base),
                ("radius_top", &maps.radius_top),
            ];
            let textured = sizes.iter().find(|(_, s)| matches!(s, Scalar::Texture { .. }));
            if let (Some((key, _)), false) = (textured, m.mesh().has_uvs()) {
                return Err(t.doc.error(
                    &t.path.key("fur").key(key),
                    format!("fur textures are looked up by uv coordinates, and {} has none", m.mesh().name),
                ));
            }
        }
        let name = t.string("name")?.map_or_else(|| format!("{} ({kind})", t.path), str::to_string);
        t.finish()?;
        Ok((shape, to_world, Object { name, material, tangent, fur, emitter: None }))
    }
}

/// A black Lambert surface: what an area light is made of when rays continue from it.
fn black() -> Material {
    Material::from_json_str(r#"{"model": "lambert", "albedo": 0}"#, "built-in black")
        .expect("a zero-albedo Lambert material is valid")
}

fn inline_material(doc: &Doc, at: &FieldPath, v: &Value) -> Result<Material, SceneError> {
    let json = lobes::params::toml_to_json(v.clone());
    Material::from_value(&json, &doc.file).map_err(|e| {
        let mut field = at.clone();
        if !e.field.is_empty() {
            field.0.push(reader::Step::Key(e.field.clone()));
        }
        SceneError { file: doc.file.clone(), position: doc.position(at), field: field.to_string(), message: e.message }
    })
}

fn film(t: &Table) -> Result<FilmSettings, SceneError> {
    let width = t.integer_in("width", 512, 1, MAX_SIDE as u64)? as u32;
    let height = t.integer_in("height", 512, 1, MAX_SIDE as u64)? as u32;
    if width as u64 * height as u64 > MAX_PIXELS {
        return Err(t.err("height", format!("{width} x {height} exceeds the limit of {MAX_PIXELS} pixels")));
    }
    let filter = match t.choice("filter", &["box", "gaussian"])? {
        "box" => Filter::Box,
        _ => Filter::Gaussian { stddev: t.positive("stddev", Some(0.5), 4.0)? as f32 },
    };
    let exposure = t.number_in("exposure", Some(0.0), -30.0, 30.0)? as f32;
    t.finish()?;
    Ok(FilmSettings { width, height, filter, exposure })
}

fn render_settings(t: &Table) -> Result<(Integrator, u32, u64, Sampler), SceneError> {
    let spp = t.integer_in("spp", 16, 1, MAX_SPP as u64)? as u32;
    let seed = t.integer_in("seed", 0, 0, i64::MAX as u64)?;
    let integrator = match t.choice("integrator", &["direct", "path"])? {
        "direct" => Integrator::Direct,
        _ => Integrator::Path { max_depth: t.integer_in("max_depth", 8, 1, MAX_DEPTH as u64)? as u32 },
    };
    let sampler = match t.choice("sampler", &["sobol", "independent"])? {
        "independent" => Sampler::Independent,
        _ => Sampler::Sobol,
    };
    t.finish()?;
    Ok((integrator, spp, seed, sampler))
}

fn camera(t: &Table, film: &FilmSettings) -> Result<Camera, SceneError> {
    let position = t.vec3("position", None, MAX_COORD)?;
    let target = t.vec3("look_at", None, MAX_COORD)?;
    let up = t.vec3("up", Some(Vec3::Y), MAX_COORD)?;
    let fov = t.number_in("fov", Some(40.0), 0.0, 180.0)? as f32;
    t.finish()?;
    Camera::look_at(position, target, up, fov, film.width, film.height).map_err(|e| {
        let field = match e {
            CameraError::NoDirection => "look_at",
            CameraError::UpParallel => "up",
            CameraError::Fov(_) => "fov",
        };
        t.err(field, e.to_string())
    })
}

/// A light, and for a quad the shape (a unit quad, placed) that makes it visible.
fn light(t: &Table, instance: u32) -> Result<(Light, Option<(Shape, Affine3A)>), SceneError> {
    let kind = t.choice("type", &["point", "directional", "quad"])?;
    let (light, shape) = match kind {
        "point" => (
            Light::Point {
                position: t.vec3("position", None, MAX_COORD)?,
                intensity: t.color("intensity", None, MAX_POWER)?,
            },
            None,
        ),
        "directional" => {
            let d = t.vec3("direction", None, MAX_COORD)?;
            let direction = d.try_normalize().ok_or_else(|| t.err("direction", "must not be zero"))?;
            (Light::Directional { direction, irradiance: t.color("irradiance", None, MAX_POWER)? }, None)
        }
        _ => {
            let corner = t.vec3("corner", None, MAX_COORD)?;
            let edge_u = t.vec3("edge_u", None, MAX_COORD)?;
            let edge_v = t.vec3("edge_v", None, MAX_COORD)?;
            // Edges this close to parallel (or zero) span no area that f32 can hold.
            if edge_u.cross(edge_v).length() <= 1e-12 * edge_u.length_squared().max(edge_v.length_squared()).max(1e-30)
            {
                return Err(t.err("edge_v", "edge_u and edge_v must be non-zero and not parallel"));
            }
            let light = Light::Quad {
                corner,
                edge_u,
                edge_v,
                radiance: t.color("radiance", None, MAX_POWER)?,
                two_sided: t.boolean("two_sided", false)?,
                instance,
            };
            let to_world = Light::quad_to_world(corner, edge_u, edge_v);
            (light, Some((Shape::Quad { width: 1.0, height: 1.0 }, to_world)))
        }
    };
    t.finish()?;
    Ok((light, shape))
}

/// The shape's placement: `scale`, then each `rotate` in order, then `translate`.
fn transform(t: &Table) -> Result<Affine3A, SceneError> {
    let scale = match t.get("scale") {
        None => Vec3::ONE,
        Some(Value::Integer(_) | Value::Float(_)) => Vec3::splat(t.positive("scale", None, MAX_COORD)? as f32),
        Some(_) => {
            let s = t.vec3("scale", None, MAX_COORD)?;
            if s.min_element() <= 0.0 {
                return Err(t.err("scale", format!("every component must be > 0, found {s}")));
            }
            s
        }
    };
    let mut rotation = Quat::IDENTITY;
    let rotations: Vec<Table> = match t.get("rotate") {
        Some(Value::Table(_)) => t.table("rotate")?.into_iter().collect(),
        Some(Value::Array(_)) => t.tables("rotate")?,
        None => Vec::new(),
        Some(other) => {
            return Err(t.err(
                "rotate",
                format!(
                    "expected {{ axis = [x, y, z], angle = degrees }} or an array of them, found {}",
                    describe(other)
                ),
            ));
        }
    };
    for r in &rotations {
        let axis = r.vec3("axis", None, MAX_COORD)?;
        let axis = axis.try_normalize().ok_or_else(|| r.err("axis", "must not be zero"))?;
        let angle = r.number_in("angle", None, -360.0, 360.0)? as f32;
        r.finish()?;
        rotation = Quat::from_axis_angle(axis, angle.to_radians()) * rotation;
    }
    let translate = t.vec3("translate", Some(Vec3::ZERO), MAX_COORD)?;
    Ok(Affine3A::from_scale_rotation_translation(scale, rotation, translate))
}
