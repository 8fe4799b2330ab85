//! Tangent fields: where a shape's anisotropy points.
//!
//! A [`TangentField`] is a [`TangentSource`] followed by a [`Rotation`]. Evaluated at a
//! [`SurfacePoint`], it gives a unit world-space tangent perpendicular to the shading normal, or
//! `None` where the field is undefined; the renderer then falls back to
//! [`lobes::Frame::from_normal`] and counts the event. The full description, with figures, is
//! `docs/tangents.md`.
//!
//! # Projection
//! Every source first produces a direction `d` and then projects it onto the tangent plane,
//! `t = (d - (d.n) n) / |d - (d.n) n|`. The result is `None` when `d` is zero or not finite, or
//! when the projection is shorter than [`lobes::frame::MIN_TANGENT_SIN`] x `|d|` (`d` within
//! about 0.006 degrees of the normal), the same rule as [`lobes::Frame::from_normal_tangent`], so
//! every tangent returned here makes a valid frame.
//!
//! # Sources
//! - [`TangentSource::Uv`]: `d = dp/du` of the shape's parameterisation (for the sphere, the
//!   azimuthal direction about its object-space +z axis, as in Mitsuba). `None` where dp/du is
//!   zero (a sphere's poles).
//! - [`TangentSource::Mikktspace`]: `d` = the interpolated per-vertex tangent's xyz (glTF
//!   `TANGENT`, or generated with MikkTSpace from the normals and UVs); its handedness w is not
//!   needed for the tangent. `None` on a point without vertex tangents.
//! - [`TangentSource::Radial`] about the line through `centre` along `axis`, both in the shape's
//!   **object space**: `r = q - c - ((q - c).a) a` with `q` the point in object space and `a` the
//!   unit axis: the direction from the axis line toward the point. `d` = `r` carried to world space
//!   by the linear part of the object-to-world transform (a tangent vector transforms like that),
//!   so the field is attached to the shape and follows its rotation and scale.
//! - [`TangentSource::Concentric`]: the same with `a x r` in place of `r`: circles about the axis,
//!   counter-clockwise seen from the tip of `a` (the brushed-disc look).
//!
//!   For both, `None` on the axis line itself, where `|r|` is at most [`AXIS_EPS`] x
//!   (`|q|` + `|c|`), the size of the rounding error in `q - c`.
//! - [`TangentSource::Axis`]: `d` = a fixed direction in **world space**.
//!   `None` where it is parallel to the normal.
//! - [`TangentSource::Map`]: a tangent map, a texture loaded with
//!   [`Encoding::Linear`](crate::texture::Encoding) (data, not colour) whose R and G channels give
//!   the tangent in the frame of the uv tangent: `T0` = the projected, normalised dp/du (as
//!   `Uv`), `B0 = n x T0`, and
//!
//!   ```text
//!   d = (2 R - 1) T0 + (2 G - 1) B0
//!   ```
//!
//!   so (R, G) = (1, 0.5) is dp/du itself, (0.5, 1) is B0, (0, 0.5) is -dp/du. Blue and alpha are
//!   ignored. `None` where dp/du is degenerate or where `|(2R - 1, 2G - 1)|` is below
//!   [`MAP_DEAD_ZONE`] (the neutral texel (0.5, 0.5), with room for its 8-bit rounding to 127 or
//!   128).
//!
//! # Rotation
//! The source's tangent `t` is then turned about the normal by an angle `phi`, counter-clockwise
//! seen from above the surface (from `t` toward `n x t`):
//! `t' = cos(phi) t + sin(phi) (n x t)` ([`lobes::frame::rotate_about_normal`] in the frame
//! (t, n x t, n)). [`Rotation::Constant`] gives `phi` in radians; [`Rotation::Map`] reads one
//! channel of a texture, in [0, 1] for an integer image, and turns it into
//! `phi = value x scale_degrees` degrees ([`DEFAULT_ROTATION_SCALE_DEGREES`] = 360: the whole
//! turn, since a fibre direction and its opposite differ for fur).
//!
//! # Preconditions
//! [`SurfacePoint::n`] must be unit length (the geometry normalises interpolated normals); the
//! results are unit and perpendicular to it to within `f32` rounding.

use crate::texture::{Channel, Texture};
use glam::{Affine3A, Vec2, Vec3, Vec4};
use lobes::frame::{MIN_TANGENT_SIN, rotate_about_normal};
use std::fmt;
use std::sync::Arc;

/// Relative distance from the axis line below which radial and concentric fields are undefined:
/// about 100 `f32` rounding steps of the coordinates, where the direction of `r` is noise.
pub const AXIS_EPS: f32 = 1e-5;

/// Length of `(2R - 1, 2G - 1)` below which a tangent map texel encodes no direction: twice the
/// 8-bit step of `2R - 1` (2 / 255), so the 8-bit neutral texels (127 or 128 in each channel, at
/// most sqrt(2) / 255 away from zero) are all undefined.
pub const MAP_DEAD_ZONE: f32 = 2.0 / 255.0;

/// The default scale of a rotation map: a texel value of 1 turns a full circle.
pub const DEFAULT_ROTATION_SCALE_DEGREES: f32 = 360.0;

/// What a tangent field needs to know about a surface point. The geometry's hit record converts
/// to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Position in world space.
    pub p: Vec3,
    /// Position in the shape's object space.
    pub p_object: Vec3,
    /// Unit shading normal in world space.
    pub n: Vec3,
    /// dp/du in world space; may be zero (a sphere's poles) or absent (zero) on meshes without UVs.
    pub dpdu: Vec3,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Interpolated per-vertex tangent (glTF or MikkTSpace): world xyz and handedness w.
    pub vertex_tangent: Option<Vec4>,
    /// The shape's object-to-world transform.
    pub object_to_world: Affine3A,
}

/// Where a shape's tangent comes from (definitions in the module docs).
#[derive(Debug, Clone)]
pub enum TangentSource {
    /// dp/du of the shape's parameterisation.
    Uv,
    /// The interpolated per-vertex tangent.
    Mikktspace,
    /// Away from the line through `centre` along `axis` (object space).
    Radial { axis: Vec3, centre: Vec3 },
    /// Circles about the line through `centre` along `axis` (object space).
    Concentric { axis: Vec3, centre: Vec3 },
    /// A fixed world-space direction.
    Axis(Vec3),
    /// A tangent map: R and G in the frame (dp/du, n x dp/du).
    Map(Arc<Texture>),
}

/// A turn of the tangent about the normal (module docs).
#[derive(Debug, Clone)]
pub enum Rotation {
    None,
    /// An angle in radians.
    Constant(f32),
    /// `angle = channel value x scale_degrees` degrees.
    Map {
        tex: Arc<Texture>,
        channel: Channel,
        scale_degrees: f32,
    },
}

/// A tangent source and the rotation applied to it.
#[derive(Debug, Clone)]
pub struct TangentField {
    pub source: TangentSource,
    pub rotation: Rotation,
}

/// A tangent field parameter that cannot work, naming the parameter (`axis`, `centre`, `map`,
/// `rotation`, `rotation_scale`).
#[derive(Debug, Clone, PartialEq)]
pub struct TangentFieldError {
    pub field: &'static str,
    pub message: String,
}

impl fmt::Display for TangentFieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "tangent field `{}`: {}", self.field, self.message)
    }
}

impl std::error::Error for TangentFieldError {}

/// `v` projected onto the plane perpendicular to the unit normal `n` (Gram-Schmidt, applied twice)
/// and normalised; `None` when `v` is zero, not finite, or within [`MIN_TANGENT_SIN`] of the
/// normal (module docs).
#[inline(always)]
pub fn project_to_tangent_plane(n: Vec3, v: Vec3) -> Option<Vec3> {
    let (t, defined) = project_lane(n, v);
    defined.then_some(t)
}

/// [`project_to_tangent_plane`] without branches, for loops over lanes: the projection and
/// whether it is defined (where it is not, the vector is meaningless).
#[inline(always)]
pub fn project_lane(n: Vec3, v: Vec3) -> (Vec3, bool) {
    let len = v.length();
    let t = v - n * n.dot(v);
    let t_len = t.length();
    // NaN when the normal is not finite.
    let defined = len.is_finite() && len > 0.0 && !(t_len.is_nan() || t_len < MIN_TANGENT_SIN * len);
    // A second pass: when `v` is close to the normal, the first leaves a normal component of
    // the rounding error of `n.v` (about 1e-7 |v|), which is large next to a short `t`.
    let t = t - n * n.dot(t);
    (t / t.length(), defined)
}

impl TangentSource {
    /// The source's unit world tangent at `sp`, before any rotation; `None` where it is undefined.
    pub fn tangent(&self, sp: &SurfacePoint) -> Option<Vec3> {
        match self {
            TangentSource::Uv => project_to_tangent_plane(sp.n, sp.dpdu),
            TangentSource::Mikktspace => project_to_tangent_plane(sp.n, sp.vertex_tangent?.truncate()),
            TangentSource::Radial { axis, centre } => {
                let r = from_axis(sp.p_object, *axis, *centre)?;
                project_to_tangent_plane(sp.n, sp.object_to_world.transform_vector3(r))
            }
            TangentSource::Concentric { axis, centre } => {
                let r = from_axis(sp.p_object, *axis, *centre)?;
                let d = axis.normalize_or_zero().cross(r);
                project_to_tangent_plane(sp.n, sp.object_to_world.transform_vector3(d))
            }
            TangentSource::Axis(d) => project_to_tangent_plane(sp.n, *d),
            TangentSource::Map(tex) => {
                let t0 = project_to_tangent_plane(sp.n, sp.dpdu)?;
                let b0 = sp.n.cross(t0);
                let texel = tex.eval(sp.uv);
                let (x, y) = (2.0 * texel.x - 1.0, 2.0 * texel.y - 1.0);
                let len = x.hypot(y);
                // NaN for a NaN texture coordinate.
                if len.is_nan() || len < MAP_DEAD_ZONE {
                    return None;
                }
                // T0 and B0 are orthonormal, so this is already unit length.
                Some((t0 * x + b0 * y) / len)
            }
        }
    }

    /// Whether the source reads texture coordinates or dp/du (a mesh without UVs cannot use it).
    pub fn needs_uv(&self) -> bool {
        matches!(self, TangentSource::Uv | TangentSource::Mikktspace | TangentSource::Map(_))
    }

    /// Whether the source reads per-vertex tangents ([`SurfacePoint::vertex_tangent`]).
    pub fn needs_vertex_tangents(&self) -> bool {
        matches!(self, TangentSource::Mikktspace)
    }
}

/// The object-space vector from the axis line (through `centre` along `axis`) to `q`,
/// perpendicular to the axis; `None` on the line (module docs) or for a zero or non-finite axis.
#[inline]
fn from_axis(q: Vec3, axis: Vec3, centre: Vec3) -> Option<Vec3> {
    let (r, defined) = from_axis_lane(q, axis.try_normalize()?, centre);
    defined.then_some(r)
}

/// [`from_axis`] without branches, for loops over lanes, with the axis `a` already unit: the
/// vector and whether it is defined.
#[inline(always)]
pub(crate) fn from_axis_lane(q: Vec3, a: Vec3, centre: Vec3) -> (Vec3, bool) {
    let d = q - centre;
    let r = d - a * d.dot(a);
    let len = r.length();
    (r, len.is_finite() && len > AXIS_EPS * (q.length() + centre.length()))
}

impl Rotation {
    /// The angle in radians at texture coordinates `uv`.
    pub fn angle(&self, uv: Vec2) -> f32 {
        match self {
            Rotation::None => 0.0,
            Rotation::Constant(a) => *a,
            Rotation::Map { tex, channel, scale_degrees } => {
                (tex.eval_channel(uv, *channel) * scale_degrees).to_radians()
            }
        }
    }

    /// A rotation map with the default scale ([`DEFAULT_ROTATION_SCALE_DEGREES`]).
    pub fn map(tex: Arc<Texture>, channel: Channel) -> Rotation {
        Rotation::Map { tex, channel, scale_degrees: DEFAULT_ROTATION_SCALE_DEGREES }
    }
}

impl TangentField {
    /// A field after checking its parameters: axes finite and non-zero, centres finite, a tangent
    /// map with R, G and B channels loaded as linear data, finite rotation angle and scale.
    pub fn new(source: TangentSource, rotation: Rotation) -> Result<TangentField, TangentFieldError> {
        let err = |field, message: String| Err(TangentFieldError { field, message });
        let axis_ok = |a: Vec3| a.is_finite() && a.length_squared() > 0.0;
        match &source {
            TangentSource::Radial { axis, centre } | TangentSource::Concentric { axis, centre } => {
                if !axis_ok(*axis) {
                    return err("axis", format!("{axis} must be a finite, non-zero vector"));
                }
                if !centre.is_finite() {
                    return err("centre", format!("{centre} must be a finite point"));
                }
            }
            TangentSource::Axis(axis) if !axis_ok(*axis) => {
                return err("axis", format!("{axis} must be a finite, non-zero vector"));
            }
            TangentSource::Map(tex) => {
                if tex.channels() < 3 {
                    return err(
                        "map",
                        format!(
                            "{} has {} channel(s); a tangent map needs R and G (an RGB or RGBA image)",
                            tex.path().display(),
                            tex.channels()
                        ),
                    );
                }
                if tex.srgb_decoded() {
                    return err(
                        "map",
                        format!(
                            "{} was decoded as sRGB colour; a tangent map holds data and must be loaded with linear \
                             encoding",
                            tex.path().display()
                        ),
                    );
                }
            }
            _ => {}
        }
        match &rotation {
            Rotation::Constant(a) if !a.is_finite() => {
                return err("rotation", format!("angle {a} must be finite"));
            }
            Rotation::Map { scale_degrees, .. } if !scale_degrees.is_finite() => {
                return err("rotation_scale", format!("{scale_degrees} degrees must be finite"));
            }
            _ => {}
        }
        Ok(TangentField { source, rotation })
    }

    /// The unit world tangent at `sp`, perpendicular to `sp.n`: the source's tangent turned by the
    /// rotation; `None` where the source is undefined.
    pub fn tangent(&self, sp: &SurfacePoint) -> Option<Vec3> {
        let t = self.source.tangent(sp)?;
        let angle = self.rotation.angle(sp.uv);
        if angle == 0.0 {
            return Some(t);
        }
        let l = rotate_about_normal(Vec3::X, angle);
        let t = t * l.x + sp.n.cross(t) * l.y;
        // A NaN angle (a bad value the loader should have refused) gives no tangent, not a NaN.
        t.is_finite().then_some(t)
    }

    /// Whether the field reads texture coordinates or dp/du (source or rotation map).
    pub fn needs_uv(&self) -> bool {
        self.source.needs_uv() || matches!(self.rotation, Rotation::Map { .. })
    }
}
