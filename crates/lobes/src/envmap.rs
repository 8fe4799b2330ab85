//! Equirectangular environment maps: loading, lookup, importance sampling, and the generated maps
//! of `scenes/env/`.
//!
//! Full description, with the diagrams and citations: `docs/envmap.md`.
//!
//! # Mapping (Mitsuba 3's `envmap`)
//! World space is +y up. A direction `d` in the map's own frame has the texture coordinates
//!
//! ```text
//! u = atan2(d.x, -d.z) / (2 pi)  mod 1      (u = 0 when d.x = d.z = 0, as in Mitsuba)
//! v = acos(d.y / |d|) / pi                   (v = 0 straight up)
//! ```
//!
//! and the inverse, with phi = 2 pi u and theta = pi v, is
//! `d = (sin theta sin phi, cos theta, -sin theta cos phi)`: u = 0 looks along -z, u = 1/4 along
//! +x, u = 1/2 along +z, u = 3/4 along -x.
//!
//! # Lookup
//! [`EnvMap::eval`] interpolates bilinearly exactly as Mitsuba 3's `envmap` does: texel (x, y) of a
//! W x H map sits at `u = (x + 1/2) / W` (periodic: column W - 1 blends into column 0 across
//! u = 0) and at `v = y / (H - 1)` (row 0 on the zenith, the last row on the nadir; v is clamped,
//! not wrapped). Checked against Mitsuba's own `emitter.eval` in `tests/envmap.rs`.
//!
//! # Rotation and scale
//! [`EnvMap::rotation_deg`] turns the map about +y: a direction `m` of the map's frame is seen in
//! the world at `R_y(angle) m`, where a positive angle turns counter-clockwise seen from above
//! (from +y looking down; the right-hand rule about +y, so +z turns toward +x). A feature at map
//! coordinate u appears at world coordinate `u - angle / 360`. This is Mitsuba's
//! `to_world = rotate([0, 1, 0], angle)`. [`EnvMap::scale`] multiplies the radiance, like
//! Mitsuba's `scale`; the sampling density does not depend on either.
//!
//! # Sampling
//! The sampling density follows the bilinear lookup itself, as Mitsuba's does: each texel carries a
//! node value `q = luminance x sin theta` (theta at the texel's row), normalised so that the bilinear
//! interpolation of the `q` values, with the lookup's grid and weights, is the density in (u, v).
//! Its solid-angle value is `p_uv / (2 pi^2 sin theta)`. [`EnvMap::sample`] picks one of the
//! W x (H - 1) bilinear patches with probability proportional to the mean of its corners (a row by
//! one alias table, a patch in the row by that row's alias table), then a point inside it from the
//! bilinear density exactly (its linear marginal in v, then the linear conditional in u). Every step
//! is branch-light `f32` arithmetic on a few table reads, so a loop over many lanes vectorises.
//!
//! # Compensation
//! Every renderer in lobes samples the environment beside the material's own sampler and weighs
//! the two by multiple importance sampling, so the environment's sampler need not reach every
//! direction: the material's reaches every direction its BSDF lights (a property tested for every
//! model). By default ([`EnvSampling::Compensated`]) the node values are therefore
//! `max(0, luminance - mean) x sin theta`, with `mean` the map's mean luminance over the sphere:
//! MIS compensation (Karlik, Šik, Vévoda, Skřivan and Křivánek 2019, "MIS compensation:
//! optimizing sampling techniques in multiple importance sampling", ACM TOG 38(6) 151; pbrt-v4's
//! image infinite light does the same). The environment's samples go where it is brighter than
//! its mean, which the material's samples find least well, and the rest is left to the material's
//! samples, whose MIS weights there are 1. On the race scene (`scripts/race-mitsuba.sh`) this
//! lowers the variance at equal samples many times over. [`EnvSampling::Luminance`] keeps the
//! uncompensated density, Mitsuba's; a sampler used alone, without a second strategy, must use it.
//! A map with nothing above its mean (one luminance everywhere) is sampled by luminance either way.
//!
//! # Bad input
//! Every loading error is an [`EnvMapError`] naming the file. NaN, infinite or negative texel
//! channels are set to 0 with a warning in [`EnvMap::warnings`] when at most 0.1% of the texels
//! are affected (rounded down); more is an error. A map whose total luminance is zero is an error
//! (it lights nothing and has no sampling distribution).

use crate::io::{decode_checked, guarded};
use crate::lanes::Lanes3;
use crate::math::{atan2, sin_cos_turns};
use glam::{DVec3, Vec3};
use image::ImageFormat;
use std::f32::consts::{FRAC_1_PI as FRAC_1_PI_F32, PI as PI_F32};
use std::f64::consts::PI;
use std::fmt;
use std::io::Cursor;
use std::path::Path;

/// Widest map accepted (texels).
pub const MAX_WIDTH: u32 = 16384;
/// Highest map accepted (texels).
pub const MAX_HEIGHT: u32 = 8192;
/// Largest fraction of texels with NaN, infinite or negative values that is set to 0 with a
/// warning; more is an error.
pub const MAX_BAD_FRACTION: f64 = 0.001;

/// Rec. 709 / sRGB luminance weights of linear RGB, the weights the sampler uses.
pub const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// The first four bytes of every OpenEXR file.
const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];
/// The first two bytes of every Radiance RGBE file (`#?RADIANCE` or `#?RGBE`).
const HDR_MAGIC: &[u8; 2] = b"#?";

/// The density with which an environment map's sampler draws directions (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EnvSampling {
    /// Node values `max(0, luminance - mean) x sin theta`: MIS compensation, for a sampler
    /// weighed against the material's own by MIS (every renderer in lobes).
    #[default]
    Compensated,
    /// Node values `luminance x sin theta`, as Mitsuba 3's `envmap`: every lit direction can be
    /// drawn.
    Luminance,
}

impl EnvSampling {
    /// The names scene files use, the default first.
    pub const NAMES: [&'static str; 2] = ["compensated", "luminance"];

    /// The density of scene-file name `name`, if it is one of [`EnvSampling::NAMES`].
    pub fn from_name(name: &str) -> Option<EnvSampling> {
        match name {
            "compensated" => Some(EnvSampling::Compensated),
            "luminance" => Some(EnvSampling::Luminance),
            _ => None,
        }
    }

    /// The scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            EnvSampling::Compensated => "compensated",
            EnvSampling::Luminance => "luminance",
        }
    }
}

/// Why an environment map could not be made.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvMapError {
    /// The file (as given) or, for [`EnvMap::from_rgb`], the name given to the map.
    pub origin: String,
    pub kind: EnvMapErrorKind,
}

/// The cause of an [`EnvMapError`].
#[derive(Debug, Clone, PartialEq)]
pub enum EnvMapErrorKind {
    /// The file could not be opened or read (missing, a folder, no permission).
    Read { message: String },
    /// The file has no bytes.
    Empty,
    /// The name does not end in `.exr` or `.hdr`.
    UnsupportedExtension { extension: Option<String> },
    /// The content does not start with the signature of the format its name says.
    NotAnImage { expected: &'static str, found: String },
    /// The format's decoder rejected the data (truncated, corrupt, or a variant it cannot read,
    /// such as an OpenEXR file without R, G and B channels).
    Corrupt { format: &'static str, message: String },
    /// The width is not twice the height.
    WrongAspect { width: u64, height: u64 },
    /// Larger than [`MAX_WIDTH`] x [`MAX_HEIGHT`] (refused before the texels are allocated).
    TooLarge { width: u64, height: u64 },
    /// `from_rgb` was given a texel count that does not match width x height.
    DataLength { width: usize, height: usize, found: usize },
    /// More than [`MAX_BAD_FRACTION`] of the texels hold NaN, infinite or negative values.
    BadTexels { non_finite: usize, negative: usize, total: usize, first: (usize, usize, [f32; 3]) },
    /// Total luminance zero: the map lights nothing and cannot be importance-sampled.
    AllBlack,
    /// Fewer than 2 rows (the bilinear lookup needs a row on each pole).
    TooSmall { width: u64, height: u64 },
    /// The rotation angle is NaN or infinite.
    BadRotation { degrees: f32 },
    /// The radiance scale is NaN, infinite or negative.
    BadScale { scale: f32 },
}

impl fmt::Display for EnvMapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = &self.origin;
        match &self.kind {
            EnvMapErrorKind::Read { message } => write!(f, "cannot read environment map {o}: {message}"),
            EnvMapErrorKind::Empty => write!(f, "environment map {o} is empty (0 bytes)"),
            EnvMapErrorKind::UnsupportedExtension { extension } => write!(
                f,
                "environment map {o}: unsupported file type {}; environment maps are .exr (OpenEXR) or .hdr \
                 (Radiance RGBE) files",
                match extension {
                    Some(e) => format!("\".{e}\""),
                    None => "(the name has no extension)".to_string(),
                }
            ),
            EnvMapErrorKind::NotAnImage { expected, found } => {
                write!(f, "environment map {o} is not a valid {expected} file: {found}")
            }
            EnvMapErrorKind::Corrupt { format, message } => write!(
                f,
                "environment map {o}: cannot decode the {format} data (truncated, corrupt or an unsupported variant \
                 of the format): {message}"
            ),
            EnvMapErrorKind::WrongAspect { width, height } => write!(
                f,
                "environment map {o} is {width} x {height} texels; an equirectangular map must be twice as wide as \
                 it is high (width = 2 x height, e.g. {} x {height})",
                2 * height
            ),
            EnvMapErrorKind::TooLarge { width, height } => write!(
                f,
                "environment map {o} is {width} x {height} texels, larger than the {MAX_WIDTH} x {MAX_HEIGHT} this \
                 loader accepts"
            ),
            EnvMapErrorKind::DataLength { width, height, found } => write!(
                f,
                "environment map {o}: {width} x {height} texels need {} RGB values, got {found}",
                width * height
            ),
            EnvMapErrorKind::BadTexels { non_finite, negative, total, first } => write!(
                f,
                "environment map {o}: {} of {total} texels ({:.3}%) hold NaN, infinite or negative values \
                 ({non_finite} not finite, {negative} negative; the first at column {}, row {}: {:?}); up to {}% \
                 (isolated texels) would be set to 0, this many means the file is damaged",
                non_finite + negative,
                100.0 * (non_finite + negative) as f64 / *total as f64,
                first.0,
                first.1,
                first.2,
                100.0 * MAX_BAD_FRACTION
            ),
            EnvMapErrorKind::AllBlack => write!(
                f,
                "environment map {o} is black everywhere (total luminance 0): it lights nothing and cannot be \
                 importance-sampled"
            ),
            EnvMapErrorKind::TooSmall { width, height } => write!(
                f,
                "environment map {o} is {width} x {height} texels; it needs at least 2 rows (4 x 2 texels): the \
                 lookup puts the first row on the zenith and the last on the nadir"
            ),
            EnvMapErrorKind::BadRotation { degrees } => {
                write!(f, "environment map {o}: rotation {degrees} degrees is not a finite angle")
            }
            EnvMapErrorKind::BadScale { scale } => {
                write!(f, "environment map {o}: scale {scale} is not a finite number >= 0")
            }
        }
    }
}

impl std::error::Error for EnvMapError {}

/// An equirectangular environment map of linear RGB radiance, with its sampling distribution.
#[derive(Debug, Clone)]
pub struct EnvMap {
    origin: String,
    width: usize,
    height: usize,
    /// Row-major texels, row 0 straight up (+y of the map's frame): linear RGB radiance, then the
    /// node value of the sampling density in (u, v) (see the module docs). One 16-byte record per
    /// texel, so a lookup's radiance and density come from the same cache lines.
    texels: Vec<[f32; 4]>,
    rotation_deg: f32,
    /// cos and sin of the rotation angle.
    rot: (f32, f32),
    /// Radiance multiplier (Mitsuba's `scale`).
    scale: f32,
    /// The density the tables below hold (the one asked for, or luminance where a compensated
    /// one would be zero everywhere).
    sampling: EnvSampling,
    /// Alias table (Walker 1977, "An efficient method for generating discrete random variables with
    /// general distributions", ACM TOMS 3(3); Vose's construction) over the `height - 1` patch rows,
    /// weighted by the sum of their patches' weights.
    row_alias: Vec<Alias>,
    /// Per patch row, the alias table over its `width` patches, weighted by the mean node value of
    /// each patch's four corners.
    patch_alias: Vec<Alias>,
    /// What was repaired while loading (texels set to 0), one line each.
    pub warnings: Vec<String>,
}

/// Texture coordinates (u, v) in [0, 1) x [0, 1] of a direction in the map's own frame
/// (Mitsuba's mapping, see the module docs). The direction need not be unit length; `None` for a
/// zero or non-finite vector.
pub fn direction_to_uv(d: Vec3) -> Option<[f32; 2]> {
    let (u, v) = uv_f64(d.as_dvec3())?;
    // Rounding u just below 1 to f32 can give 1.0; that is u = 0 again.
    let u = u as f32;
    Some([if u >= 1.0 { 0.0 } else { u }, v as f32])
}

/// [`direction_to_uv`] in `f64`: u in [0, 1), v in [0, 1].
fn uv_f64(d: DVec3) -> Option<(f64, f64)> {
    let len = d.length();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    // On the poles the azimuth is undefined; Mitsuba's atan2 gives 0 for (0, 0) whatever the signs
    // of the zeros (IEEE atan2 would give pi for (+0, -0)), so u = 0 there.
    let u = if d.x == 0.0 && d.z == 0.0 {
        0.0
    } else {
        let u = d.x.atan2(-d.z) / (2.0 * PI);
        let u = u - u.floor();
        // u - floor(u) rounds to 1.0 for u a little below 0; that is u = 0.
        if u >= 1.0 { 0.0 } else { u }
    };
    // The clamp absorbs rounding of d.y / |d| past +-1.
    let v = (d.y / len).clamp(-1.0, 1.0).acos() / PI;
    Some((u, v))
}

/// The unit direction, in the map's own frame, of texture coordinates (u, v) (inverse of
/// [`direction_to_uv`]).
pub fn uv_to_direction(u: f32, v: f32) -> Vec3 {
    uv_to_direction_f64(u as f64, v as f64).as_vec3()
}

fn uv_to_direction_f64(u: f64, v: f64) -> DVec3 {
    let (sp, cp) = (2.0 * PI * u).sin_cos();
    let (st, ct) = (PI * v).sin_cos();
    DVec3::new(st * sp, ct, -st * cp)
}

fn luminance(c: Vec3) -> f64 {
    LUMINANCE[0] * c.x as f64 + LUMINANCE[1] * c.y as f64 + LUMINANCE[2] * c.z as f64
}

/// One column of an alias table: keep this column when the uniform fraction is below
/// `threshold`, else take `alias`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Alias {
    threshold: f32,
    alias: u32,
}

/// The alias table of `p` (non-negative, summing to 1), by Vose's method.
fn alias_table(p: &[f64]) -> Vec<Alias> {
    let n = p.len();
    let mut scaled: Vec<f64> = p.iter().map(|&x| x * n as f64).collect();
    let mut table = vec![Alias { threshold: 1.0, alias: 0 }; n];
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| scaled[i] < 1.0);
    while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
        small.pop();
        table[s] = Alias { threshold: scaled[s] as f32, alias: l as u32 };
        scaled[l] -= 1.0 - scaled[s];
        if scaled[l] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    // What is left holds (up to rounding) exactly one column's worth: keep it always.
    for i in small.into_iter().chain(large) {
        table[i] = Alias { threshold: 1.0, alias: i as u32 };
    }
    table
}

/// A hint to load the cache line holding `v[i]` (nothing when `i` is out of range); it changes no
/// state a program can observe.
#[inline(always)]
fn prefetch_at<T>(v: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(r) = v.get(i) {
        // SAFETY: a prefetch of a valid reference's address cannot fault and has no effect beyond
        // the cache.
        unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((r as *const T).cast()) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (v, i);
}

/// The largest `f32` below 1: keeps a uniform number's leftover fraction inside [0, 1).
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

/// Picks an entry of the alias table `table[start..start + n]` with `s` = u n (u uniform in
/// [0, 1)): the entry (0..n) and what is left of `s`, uniform in [0, 1) again, for the caller's
/// next step. Branch-free (entries past the table read as "keep"), so that loops over lanes
/// vectorise.
#[inline(always)]
fn alias_pick(table: &[Alias], start: u32, n: u32, s: f32) -> (u32, f32) {
    let column = (s as u32).min(n - 1);
    let frac = (s - column as f32).clamp(0.0, ONE_BELOW);
    // A 32-bit index (tables have at most 2^27 entries), as in `EnvMap::corners`.
    let a = table.get((start + column) as i32 as usize).copied().unwrap_or(Alias { threshold: 1.0, alias: 0 });
    if frac < a.threshold {
        (column, frac / a.threshold)
    } else {
        (a.alias, ((frac - a.threshold) / (1.0 - a.threshold)).min(ONE_BELOW))
    }
}

/// Inverts the cumulative distribution of the density proportional to `(1 - t) a + t b` on
/// [0, 1] (a, b >= 0) at `u`: `t = u (a + b) / (a + sqrt((1 - u) a^2 + u b^2))`, the root of
/// `(b - a) t^2 + 2 a t = u (a + b)` in a form without cancellation. Uniform when a = b = 0.
#[inline(always)]
fn sample_linear(u: f32, a: f32, b: f32) -> f32 {
    let den = a + ((1.0 - u) * a * a + u * b * b).sqrt();
    let t = if den > 0.0 { u * (a + b) / den } else { u };
    t.clamp(0.0, 1.0)
}

/// The bilinear blend of four corner values at (fx, fy): `c00` at (0, 0), `c10` at (1, 0), `c01`
/// at (0, 1), `c11` at (1, 1).
#[inline(always)]
fn bilerp(c00: f32, c10: f32, c01: f32, c11: f32, fx: f32, fy: f32) -> f32 {
    let top = c00 * (1.0 - fx) + c10 * fx;
    let bottom = c01 * (1.0 - fx) + c11 * fx;
    top * (1.0 - fy) + bottom * fy
}

/// An alias table as (keep threshold, alias index) pairs ([`EnvMap::sampling_tables`]).
pub type AliasPairs = Vec<(f32, u32)>;

/// What [`EnvMap::sample_lane`] draws: a world direction, its radiance and its solid-angle
/// density; `pdf` is 0 where no direction was drawn (the other fields are then meaningless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSample {
    pub d: Vec3,
    pub radiance: Vec3,
    pub pdf: f32,
}

/// What [`EnvMap::sample_lanes`] draws for N lanes: [`EnvSample`]'s fields, lane by lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvLanes<const N: usize> {
    pub d: Lanes3<N>,
    pub radiance: Lanes3<N>,
    pub pdf: [f32; N],
}

impl EnvMap {
    /// Loads an equirectangular `.exr` or `.hdr` file (linear RGB radiance, width = 2 x height)
    /// and turns it `rotation_deg` degrees about +y (see the module docs). Repairs of isolated
    /// bad texels are listed in [`EnvMap::warnings`].
    pub fn from_file(path: impl AsRef<Path>, rotation_deg: f32) -> Result<EnvMap, EnvMapError> {
        EnvMap::from_file_sampled(path, rotation_deg, EnvSampling::default())
    }

    /// [`EnvMap::from_file`] with the sampling tables built for density `sampling` (once, where
    /// [`EnvMap::set_sampling`] afterwards would build them twice).
    pub fn from_file_sampled(
        path: impl AsRef<Path>,
        rotation_deg: f32,
        sampling: EnvSampling,
    ) -> Result<EnvMap, EnvMapError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let err = |kind| EnvMapError { origin: origin.clone(), kind };
        let read_err = |e: std::io::Error| err(EnvMapErrorKind::Read { message: e.to_string() });

        let meta = std::fs::metadata(path).map_err(read_err)?;
        if meta.is_dir() {
            return Err(err(EnvMapErrorKind::Read { message: "it is a folder, not a file".into() }));
        }
        let extension = path.extension().map(|e| e.to_string_lossy().to_lowercase());
        let (format, name, magic): (ImageFormat, &'static str, &[u8]) = match extension.as_deref() {
            Some("exr") => (ImageFormat::OpenExr, "OpenEXR", &EXR_MAGIC),
            Some("hdr") => (ImageFormat::Hdr, "Radiance HDR (RGBE)", HDR_MAGIC),
            _ => return Err(err(EnvMapErrorKind::UnsupportedExtension { extension })),
        };
        if meta.len() == 0 {
            return Err(err(EnvMapErrorKind::Empty));
        }
        let bytes = std::fs::read(path).map_err(read_err)?;
        if bytes.is_empty() {
            return Err(err(EnvMapErrorKind::Empty));
        }
        if !bytes.starts_with(magic) {
            return Err(err(EnvMapErrorKind::NotAnImage { expected: name, found: describe_start(&bytes) }));
        }

        let corrupt = |message: String| err(EnvMapErrorKind::Corrupt { format: name, message });
        // The header alone first, so that absurd sizes are refused before anything is allocated.
        let reader = image::ImageReader::with_format(Cursor::new(bytes.as_slice()), format);
        let (w, h) = guarded(|| reader.into_dimensions()).map_err(corrupt)?;
        check_size(w as u64, h as u64).map_err(err)?;

        // Room for the largest accepted map as RGBA f32 plus the decoder's working copy.
        let max_alloc = 2 * MAX_WIDTH as u64 * MAX_HEIGHT as u64 * 16 + (64 << 20);
        let img = decode_checked(&bytes, format, (w, h), (MAX_WIDTH, MAX_HEIGHT), max_alloc).map_err(corrupt)?;
        drop(bytes);
        let rgb = img.into_rgb32f();
        let data: Vec<Vec3> = rgb.pixels().map(|p| Vec3::new(p.0[0], p.0[1], p.0[2])).collect();
        EnvMap::build(origin, w as usize, h as usize, data, rotation_deg, sampling)
    }

    /// A map from row-major texels (row 0 straight up), e.g. a generated sky; validated like a
    /// file (aspect, size, bad texels, all black). Errors and warnings call it "generated map".
    pub fn from_rgb(width: usize, height: usize, data: Vec<Vec3>, rotation_deg: f32) -> Result<EnvMap, EnvMapError> {
        EnvMap::from_rgb_named("generated map", width, height, data, rotation_deg)
    }

    /// [`EnvMap::from_rgb`] with the name that errors and warnings use.
    pub fn from_rgb_named(
        origin: &str,
        width: usize,
        height: usize,
        data: Vec<Vec3>,
        rotation_deg: f32,
    ) -> Result<EnvMap, EnvMapError> {
        let err = |kind| EnvMapError { origin: origin.to_string(), kind };
        check_size(width as u64, height as u64).map_err(err)?;
        if data.len() != width * height {
            return Err(err(EnvMapErrorKind::DataLength { width, height, found: data.len() }));
        }
        EnvMap::build(origin.to_string(), width, height, data, rotation_deg, EnvSampling::default())
    }

    /// Validates and repairs the texels and builds the sampling distribution for density
    /// `sampling`.
    fn build(
        origin: String,
        width: usize,
        height: usize,
        mut data: Vec<Vec3>,
        rotation_deg: f32,
        sampling: EnvSampling,
    ) -> Result<EnvMap, EnvMapError> {
        let err = |kind| EnvMapError { origin: origin.clone(), kind };
        if !rotation_deg.is_finite() {
            return Err(err(EnvMapErrorKind::BadRotation { degrees: rotation_deg }));
        }
        let total = width * height;

        // Bad texels: count, then either repair (few) or refuse (many).
        let (mut non_finite, mut negative, mut first) = (0usize, 0usize, None);
        for (i, t) in data.iter().enumerate() {
            let c = t.to_array();
            let bad = if c.iter().any(|x| !x.is_finite()) {
                non_finite += 1;
                true
            } else if c.iter().any(|&x| x < 0.0) {
                negative += 1;
                true
            } else {
                false
            };
            if bad && first.is_none() {
                first = Some((i % width, i / width, c));
            }
        }
        let bad = non_finite + negative;
        if bad > 0 {
            let first = first.expect("a bad texel was seen");
            if bad as f64 > MAX_BAD_FRACTION * total as f64 {
                return Err(err(EnvMapErrorKind::BadTexels { non_finite, negative, total, first }));
            }
            for t in data.iter_mut() {
                *t = Vec3::from_array(t.to_array().map(|x| if x.is_finite() && x > 0.0 { x } else { 0.0 }));
            }
        }
        let mut warnings = Vec::new();
        if bad > 0 {
            let first = first.expect("a bad texel was seen");
            warnings.push(format!(
                "environment map {origin}: {bad} of {total} texels ({:.3}%) held NaN, infinite or negative values \
                 ({non_finite} not finite, {negative} negative; the first at column {}, row {}: {:?}); those \
                 channels were set to 0",
                100.0 * bad as f64 / total as f64,
                first.0,
                first.1,
                first.2
            ));
        }

        let tables = Tables::new(width, height, &data, sampling).map_err(err)?;
        let r = (rotation_deg as f64).to_radians();
        Ok(EnvMap {
            origin,
            width,
            height,
            rotation_deg,
            rot: (r.cos() as f32, r.sin() as f32),
            scale: 1.0,
            sampling: tables.sampling,
            texels: tables.texels,
            row_alias: tables.row_alias,
            patch_alias: tables.patch_alias,
            warnings,
        })
    }

    /// The density the sampler draws with ([`EnvSampling`]): the one asked for, except that a map
    /// with nothing above its mean luminance is sampled by [`EnvSampling::Luminance`].
    pub fn sampling(&self) -> EnvSampling {
        self.sampling
    }

    /// Rebuilds the sampling tables for density `sampling`; the radiance does not change. (The
    /// texels passed the same checks when the map was made, so this fails only if they did not.)
    pub fn set_sampling(&mut self, sampling: EnvSampling) -> Result<(), EnvMapError> {
        let rgb: Vec<Vec3> = self.texels.iter().map(|t| Vec3::new(t[0], t[1], t[2])).collect();
        let tables = Tables::new(self.width, self.height, &rgb, sampling)
            .map_err(|kind| EnvMapError { origin: self.origin.clone(), kind })?;
        (self.texels, self.row_alias, self.patch_alias, self.sampling) =
            (tables.texels, tables.row_alias, tables.patch_alias, tables.sampling);
        Ok(())
    }

    /// The file or name the map came from.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The rotation about +y in degrees (counter-clockwise seen from above).
    pub fn rotation_deg(&self) -> f32 {
        self.rotation_deg
    }

    /// The same map turned to a new rotation (the distribution does not depend on it).
    pub fn set_rotation_deg(&mut self, rotation_deg: f32) -> Result<(), EnvMapError> {
        if !rotation_deg.is_finite() {
            return Err(EnvMapError {
                origin: self.origin.clone(),
                kind: EnvMapErrorKind::BadRotation { degrees: rotation_deg },
            });
        }
        let r = (rotation_deg as f64).to_radians();
        self.rotation_deg = rotation_deg;
        self.rot = (r.cos() as f32, r.sin() as f32);
        Ok(())
    }

    /// The radiance multiplier (1 unless set), Mitsuba's `scale`.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Multiplies every radiance [`EnvMap::eval`] and [`EnvMap::sample`] return by `scale`
    /// (finite, at least 0); the sampling density does not change.
    pub fn set_scale(&mut self, scale: f32) -> Result<(), EnvMapError> {
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(EnvMapError { origin: self.origin.clone(), kind: EnvMapErrorKind::BadScale { scale } });
        }
        self.scale = scale;
        Ok(())
    }

    /// The radiance of texel (column `x`, row `y`), after repairs, without the scale.
    pub fn texel(&self, x: usize, y: usize) -> Vec3 {
        let [r, g, b, _] = self.texels[y * self.width + x];
        Vec3::new(r, g, b)
    }

    /// A world direction in the map's own frame (undoes the rotation).
    #[inline]
    pub fn world_to_map(&self, d: Vec3) -> Vec3 {
        let (c, s) = self.rot;
        // R_y(-a): x' = c x - s z, z' = s x + c z.
        Vec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)
    }

    /// A direction of the map's frame in the world (applies the rotation).
    #[inline]
    pub fn map_to_world(&self, m: Vec3) -> Vec3 {
        let (c, s) = self.rot;
        // R_y(a): x' = c x + s z, z' = -s x + c z.
        Vec3::new(c * m.x + s * m.z, m.y, -s * m.x + c * m.z)
    }

    /// Texture coordinates of a world direction, rotation included.
    pub fn world_to_uv(&self, d: Vec3) -> Option<[f32; 2]> {
        direction_to_uv(self.world_to_map(d))
    }

    /// The world direction of texture coordinates (u, v), rotation included.
    pub fn uv_to_world(&self, u: f32, v: f32) -> Vec3 {
        self.map_to_world(uv_to_direction(u, v))
    }

    /// The world direction at which texel (column `x`, row `y`) is looked up unblended:
    /// `u = (x + 1/2) / W`, `v = y / (H - 1)` (rows 0 and H - 1 lie on the poles).
    pub fn texel_direction(&self, x: usize, y: usize) -> Vec3 {
        let u = (x as f64 + 0.5) / self.width as f64;
        let v = y as f64 / (self.height - 1) as f64;
        self.map_to_world(uv_to_direction_f64(u, v).as_vec3())
    }

    /// The radiance arriving from world direction `d` (toward the map; need not be unit length):
    /// the bilinear blend of the four nearest texels in Mitsuba's convention, times the scale.
    /// Zero for a zero or non-finite vector.
    #[inline]
    pub fn eval(&self, d: Vec3) -> Vec3 {
        self.eval_pdf_lane(d).0
    }

    /// Probability that [`EnvMap::sample`] picks patch (`x` in 0..W, `y` in 0..H - 1), the cell
    /// between texels (x, y), (x + 1 mod W, y), (x, y + 1) and (x + 1 mod W, y + 1), spanning
    /// `u` in [(x + 1/2) / W, (x + 3/2) / W] (mod 1) and `v` in [y / (H - 1), (y + 1) / (H - 1)]:
    /// the mean of its corners' node values over W (H - 1).
    pub fn patch_probability(&self, x: usize, y: usize) -> f64 {
        let w = self.width;
        let x1 = (x + 1) % w;
        let q = |i: usize| self.texels[i][3] as f64;
        0.25 * (q(y * w + x) + q(y * w + x1) + q((y + 1) * w + x) + q((y + 1) * w + x1))
            / (w * (self.height - 1)) as f64
    }

    /// Draws a direction toward the environment from `u` in [0, 1)^2: returns the world direction
    /// (unit), the radiance [`EnvMap::eval`] gives for it and its solid-angle density (1/sr).
    /// `None` only where the density would be infinite or zero (u exactly on a pole, or rounding).
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> Option<(Vec3, Vec3, f32)> {
        let s = self.sample_lane(u[0], u[1]);
        (s.pdf > 0.0).then_some((s.d, s.radiance, s.pdf))
    }

    /// [`EnvMap::sample`] for one lane: `pdf = 0` where it would return `None`.
    #[inline(always)]
    pub fn sample_lane(&self, u0: f32, u1: f32) -> EnvSample {
        let s = self.sample_lanes(&[u0], &[u1]);
        EnvSample { d: s.d.get(0), radiance: s.radiance.get(0), pdf: s.pdf[0] }
    }

    /// [`EnvMap::sample`] for N lanes at once (`pdf = 0` where it would return `None`). `u0[k]`
    /// picks the patch row and then places the point in v, `u1[k]` picks the patch in the row
    /// and then places the point in u (each number's leftover fraction after an alias pick is
    /// uniform again). The work runs in three passes over the lanes, each starting the memory
    /// reads the next one needs, so that the lanes' cache misses overlap: the row picks (a small
    /// table), the patch picks, then the blends of the four corners.
    #[inline(always)]
    pub fn sample_lanes<const N: usize>(&self, u0: &[f32; N], u1: &[f32; N]) -> EnvLanes<N> {
        let (w, rows) = (self.width, self.height - 1);
        // The prefetches run in loops of their own: a call inside a loop of arithmetic keeps the
        // compiler from vectorising it.
        let (mut y, mut uy, mut column) = ([0u32; N], [0.0f32; N], [0usize; N]);
        for k in 0..N {
            (y[k], uy[k]) = alias_pick(&self.row_alias, 0, rows as u32, u0[k].clamp(0.0, 1.0) * rows as f32);
            column[k] = y[k] as usize * w + (u1[k].clamp(0.0, 1.0) * w as f32) as usize;
        }
        for &c in &column {
            prefetch_at(&self.patch_alias, c);
        }
        let (mut x, mut ux) = ([0u32; N], [0.0f32; N]);
        for k in 0..N {
            (x[k], ux[k]) = alias_pick(&self.patch_alias, y[k] * w as u32, w as u32, u1[k].clamp(0.0, 1.0) * w as f32);
        }
        for k in 0..N {
            prefetch_at(&self.texels, y[k] as usize * w + x[k] as usize);
            prefetch_at(&self.texels, (y[k] as usize + 1) * w + x[k] as usize);
        }
        let mut out = EnvLanes { d: Lanes3::ZERO, radiance: Lanes3::ZERO, pdf: [0.0; N] };
        for k in 0..N {
            let [t00, t10, t01, t11] = self.corners(x[k], y[k]);
            // The bilinear density's marginal in fy is linear between the row sums of the corners,
            // its conditional in fx linear between the columns blended at fy.
            let fy = sample_linear(uy[k], t00[3] + t10[3], t01[3] + t11[3]);
            let fx = sample_linear(ux[k], t00[3] * (1.0 - fy) + t01[3] * fy, t10[3] * (1.0 - fy) + t11[3] * fy);
            let blend = |c: usize| bilerp(t00[c], t10[c], t01[c], t11[c], fx, fy);
            let uu = (x[k] as f32 + 0.5 + fx) / w as f32;
            let vv = (y[k] as f32 + fy) / rows as f32;
            let (sin_theta, cos_theta) = sin_cos_turns(0.5 * vv);
            let (sin_phi, cos_phi) = sin_cos_turns(uu);
            let pdf = blend(3) / (2.0 * PI_F32 * PI_F32 * sin_theta);
            let m = Vec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi);
            out.d.set(k, self.map_to_world(m));
            out.radiance.set(k, Vec3::new(blend(0), blend(1), blend(2)) * self.scale);
            // Zero (not drawn) where the density would be 0, infinite or NaN: on a pole, or a
            // black patch reached through rounding.
            out.pdf[k] = if pdf.is_finite() && pdf > 0.0 && sin_theta > 0.0 { pdf } else { 0.0 };
        }
        out
    }

    /// The four texel records around patch (x, y): (x, y), (x + 1 mod W, y), (x, y + 1),
    /// (x + 1 mod W, y + 1). Indices past the table (which callers never make) read zeros.
    #[inline(always)]
    fn corners(&self, x: u32, y: u32) -> [[f32; 4]; 4] {
        let w = self.width as u32;
        let x1 = if x + 1 >= w { 0 } else { x + 1 };
        let flat = self.texels.as_flattened();
        // 32-bit indices into the flat table (a map has at most 2^27 texels, 2^29 floats, so
        // they fit in an i32), so that the lanes' reads become 16-wide gathers with 32-bit
        // offsets rather than twice as many 8-wide ones with 64-bit offsets.
        let at = |i: u32| {
            let j = (4 * i) as i32 as usize;
            [0, 1, 2, 3].map(|c| flat.get(j + c).copied().unwrap_or(0.0))
        };
        [at(y * w + x), at(y * w + x1), at((y + 1) * w + x), at((y + 1) * w + x1)]
    }

    /// The solid-angle density (1/sr) with which [`EnvMap::sample`] draws world direction `d`:
    /// `p_uv / (2 pi^2 sin theta)`, 0 on the poles and for zero or non-finite vectors.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        self.eval_pdf_lane(d).1
    }

    /// [`EnvMap::eval`] and [`EnvMap::pdf`] of one direction, sharing its texture coordinates.
    #[inline]
    pub fn eval_pdf(&self, d: Vec3) -> (Vec3, f32) {
        self.eval_pdf_lane(d)
    }

    /// [`EnvMap::eval_pdf`] for one lane.
    #[inline(always)]
    pub fn eval_pdf_lane(&self, d: Vec3) -> (Vec3, f32) {
        let (radiance, pdf) = self.eval_pdf_lanes(&Lanes3::<1>::splat(d));
        (radiance.get(0), pdf[0])
    }

    /// [`EnvMap::eval_pdf`] for N lanes at once (radiance and density per lane), in two passes:
    /// the texture coordinates (starting the reads of the texels around them), then the blends.
    /// The coordinates are Mitsuba's, computed in `f32` with [`math::atan2`](crate::math::atan2)
    /// (theta as atan2(sin, cos), which keeps its precision near the poles).
    #[inline(always)]
    pub fn eval_pdf_lanes<const N: usize>(&self, d: &Lanes3<N>) -> (Lanes3<N>, [f32; N]) {
        let (w, rows) = (self.width, self.height - 1);
        // Per lane: patch (x, y), position (fx, fy) in it, sin(theta), and whether d is usable.
        let (mut x, mut y, mut fx, mut fy) = ([0u32; N], [0u32; N], [0.0f32; N], [0.0f32; N]);
        let (mut sin_theta, mut ok) = ([0.0f32; N], [false; N]);
        for k in 0..N {
            let m = self.world_to_map(d.get(k));
            let len2 = m.length_squared();
            ok[k] = len2.is_finite() && len2 > 0.0;
            let m = if ok[k] { m } else { Vec3::Y };
            let rho = (m.x * m.x + m.z * m.z).sqrt();
            // On the poles atan2(0, 0) = 0, so u = 0 there, as in Mitsuba.
            let u = atan2(m.x, -m.z) * (0.5 * FRAC_1_PI_F32);
            let u = if u < 0.0 { u + 1.0 } else { u };
            let v = atan2(rho, m.y) * FRAC_1_PI_F32;
            // Texel centres at u = (x + 1/2) / W: the grid coordinate is u W - 1/2, periodic in W
            // (u below 1/(2W) lies in the patch from column W - 1 to column 0).
            let gx = u * w as f32 - 0.5;
            let fl = gx.floor();
            x[k] = if fl < 0.0 { w as u32 - 1 } else { (fl as u32).min(w as u32 - 1) };
            // Rows at v = y / (H - 1); v = 1 is the far edge of the last patch row.
            let gy = v * rows as f32;
            y[k] = (gy as u32).min(rows as u32 - 1);
            (fx[k], fy[k]) = ((gx - fl).clamp(0.0, 1.0), (gy - y[k] as f32).clamp(0.0, 1.0));
            sin_theta[k] = rho / len2.sqrt();
        }
        // In a loop of their own, so that the one above vectorises.
        for k in 0..N {
            prefetch_at(&self.texels, y[k] as usize * w + x[k] as usize);
            prefetch_at(&self.texels, (y[k] as usize + 1) * w + x[k] as usize);
        }
        let (mut radiance, mut pdf) = (Lanes3::ZERO, [0.0f32; N]);
        for k in 0..N {
            let [t00, t10, t01, t11] = self.corners(x[k], y[k]);
            let blend = |c: usize| bilerp(t00[c], t10[c], t01[c], t11[c], fx[k], fy[k]);
            let r = Vec3::new(blend(0), blend(1), blend(2)) * self.scale;
            let p = blend(3) / (2.0 * PI_F32 * PI_F32 * sin_theta[k]);
            let p = if sin_theta[k] > 0.0 && p.is_finite() { p } else { 0.0 };
            radiance.set(k, if ok[k] { r } else { Vec3::ZERO });
            pdf[k] = if ok[k] { p } else { 0.0 };
        }
        (radiance, pdf)
    }

    /// The sampling tables, for a sampler outside this crate that must draw exactly as
    /// [`EnvMap::sample`] does (the GPU renderer uploads them): the texel records (r, g, b and
    /// the density's node value q; row-major, `width x height`), the alias table over the patch
    /// rows (keep threshold, alias row; `height - 1` entries) and each row's alias table over its
    /// patches (keep threshold, alias column; `width x (height - 1)`, row-major).
    pub fn sampling_tables(&self) -> (&[[f32; 4]], AliasPairs, AliasPairs) {
        let pairs = |t: &[Alias]| t.iter().map(|a| (a.threshold, a.alias)).collect();
        (&self.texels, pairs(&self.row_alias), pairs(&self.patch_alias))
    }
}

/// An environment map's texel records and alias tables ([`EnvMap`]'s fields of the same names).
struct Tables {
    texels: Vec<[f32; 4]>,
    row_alias: Vec<Alias>,
    patch_alias: Vec<Alias>,
    sampling: EnvSampling,
}

impl Tables {
    /// The tables of a `width x height` map of (repaired: finite, non-negative) texels `rgb` for
    /// density `sampling`.
    fn new(width: usize, height: usize, rgb: &[Vec3], sampling: EnvSampling) -> Result<Tables, EnvMapErrorKind> {
        // Node values luminance x sin(theta) at every texel (theta at its row, rows 0 and H - 1 on
        // the poles), compensated if asked; the patch weights (means of their corners); and the
        // normalisation that makes the bilinear interpolation of the nodes a density in (u, v):
        // its integral over the unit square is the mean patch weight.
        let rows = height - 1;
        let sin_theta: Vec<f64> = (0..height).map(|y| (PI * y as f64 / rows as f64).sin()).collect();
        let lum: Vec<f64> = rgb.iter().map(|&t| luminance(t)).collect();
        let patches = |node: &[f64]| {
            let mut patch = vec![0.0f64; rows * width];
            for y in 0..rows {
                for x in 0..width {
                    let x1 = (x + 1) % width;
                    patch[y * width + x] = 0.25
                        * (node[y * width + x]
                            + node[y * width + x1]
                            + node[(y + 1) * width + x]
                            + node[(y + 1) * width + x1]);
                }
            }
            patch
        };
        let mut node: Vec<f64> = lum.iter().enumerate().map(|(i, l)| l * sin_theta[i / width]).collect();
        let mut patch = patches(&node);
        let total_sum: f64 = patch.iter().sum();
        if total_sum.is_nan() || total_sum <= 0.0 {
            return Err(EnvMapErrorKind::AllBlack);
        }
        if !total_sum.is_finite() {
            // Only reachable with texels near f32::MAX; refuse rather than sample garbage.
            return Err(EnvMapErrorKind::Corrupt { format: "texel", message: "the total luminance overflows".into() });
        }
        let mut used = EnvSampling::Luminance;
        if sampling == EnvSampling::Compensated {
            // The mean luminance over the sphere: the integral over (u, v) of the bilinear blend
            // of luminance x sin theta over that of sin theta (each a sum over the nodes).
            let mean = node.iter().sum::<f64>() / (width as f64 * sin_theta.iter().sum::<f64>());
            // An excess within a millionth of the mean counts as none: the rounding of the mean's
            // sums must not turn a map of one luminance into a density made of rounding noise.
            let excess = |l: f64| if l - mean > 1e-6 * mean { l - mean } else { 0.0 };
            let compensated: Vec<f64> =
                lum.iter().enumerate().map(|(i, &l)| excess(l) * sin_theta[i / width]).collect();
            let p = patches(&compensated);
            // Zero everywhere when the luminance is the same everywhere: then there is nothing to
            // compensate, and the map keeps its luminance density.
            if p.iter().sum::<f64>() > 0.0 {
                (node, patch, used) = (compensated, p, EnvSampling::Compensated);
            }
        }
        let total_sum: f64 = patch.iter().sum();
        let mean = total_sum / (rows * width) as f64;
        let texels = rgb.iter().zip(&node).map(|(t, q)| [t.x, t.y, t.z, (q / mean) as f32]).collect();
        let row_sums: Vec<f64> = patch.chunks(width).map(|r| r.iter().sum::<f64>() / total_sum).collect();
        let row_alias = alias_table(&row_sums);
        let mut patch_alias = Vec::with_capacity(rows * width);
        for row in patch.chunks(width) {
            let sum: f64 = row.iter().sum();
            let p: Vec<f64> = if sum > 0.0 {
                row.iter().map(|w| w / sum).collect()
            } else {
                // Never chosen (the row's weight is 0); uniform keeps the table valid.
                vec![1.0 / width as f64; width]
            };
            patch_alias.extend(alias_table(&p));
        }
        Ok(Tables { texels, row_alias, patch_alias, sampling: used })
    }
}

/// The size rules: no larger than the maximum, width = 2 x height, at least 2 rows (the lookup puts
/// row 0 on the zenith and the last row on the nadir).
fn check_size(width: u64, height: u64) -> Result<(), EnvMapErrorKind> {
    if width > MAX_WIDTH as u64 || height > MAX_HEIGHT as u64 {
        return Err(EnvMapErrorKind::TooLarge { width, height });
    }
    if height == 0 || width != 2 * height {
        return Err(EnvMapErrorKind::WrongAspect { width, height });
    }
    if height < 2 {
        return Err(EnvMapErrorKind::TooSmall { width, height });
    }
    Ok(())
}

/// A short description of what a file that is not the expected image starts with.
fn describe_start(bytes: &[u8]) -> String {
    if bytes.starts_with(&EXR_MAGIC) {
        return "its content is an OpenEXR image (rename it to .exr)".into();
    }
    if bytes.starts_with(HDR_MAGIC) {
        return "its content is a Radiance HDR image (rename it to .hdr)".into();
    }
    if bytes.starts_with(b"\x89PNG") {
        return "its content is a PNG image (8- or 16-bit, not radiance)".into();
    }
    if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        return "its content is a JPEG image (8-bit, not radiance)".into();
    }
    let head = &bytes[..bytes.len().min(24)];
    if head.iter().all(|&b| b.is_ascii_graphic() || b == b' ' || b == b'\n' || b == b'\r' || b == b'\t') {
        let text = String::from_utf8_lossy(head);
        format!("it starts with the text {:?}", text)
    } else {
        let hex: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect();
        format!("it starts with the bytes {}", hex.join(" "))
    }
}

/// The benchmark sky that `write_env()` of `shared/anchors/mitsuba_render.py` writes (Mitsuba's
/// bench scene reads it from `/tmp/lobes-bench-env.exr`), texel for texel: row-major, `height`
/// rows of `width` texels. Texel (x, y) holds the radiance of the direction with
/// `u = (x + 1/2) / W`, `theta = pi (y + 1/2) / H`: a gradient `0.3 + 0.7 max(d.y, 0)` times
/// (0.6, 0.8, 1.0), plus 200 inside 3 degrees of the sun direction (0.5, 0.7, 0.5) / |.|. The
/// arithmetic follows the NumPy script operation by operation in `f64`, then rounds to `f32`, so
/// the texels are bit-identical to the file Mitsuba writes (checked in `tests/envmap.rs`).
pub fn bench_sky(width: usize, height: usize) -> Vec<Vec3> {
    let s = DVec3::new(0.5, 0.7, 0.5);
    let sun = s / (s.x * s.x + s.y * s.y + s.z * s.z).sqrt();
    let cos_sun = 3f64.to_radians().cos();
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height {
        let theta = (y as f64 + 0.5) / height as f64 * PI;
        let (st, ct) = (theta.sin(), theta.cos());
        for x in 0..width {
            let phi = 2.0 * PI * ((x as f64 + 0.5) / width as f64);
            let d = DVec3::new(st * phi.sin(), ct, -st * phi.cos());
            let sky = 0.3 + 0.7 * d.y.clamp(0.0, 1.0);
            let mut c = DVec3::new(sky * 0.6, sky * 0.8, sky);
            if d.x * sun.x + d.y * sun.y + d.z * sun.z > cos_sun {
                c += DVec3::splat(200.0);
            }
            out.push(c.as_vec3());
        }
    }
    out
}

/// A rectangular light of [`studio`], centred on the direction at `azimuth` (degrees from -z
/// toward +x, i.e. 360 u) and `elevation` (degrees above the horizon), spanning `width` x
/// `height` degrees seen from the centre, with edges that fade over `soft` degrees.
struct Softbox {
    azimuth: f64,
    elevation: f64,
    width: f64,
    height: f64,
    soft: f64,
    radiance: [f64; 3],
}

/// The direction at `azimuth` and `elevation` (degrees), and the unit vectors toward increasing
/// azimuth and elevation there.
fn azimuth_elevation_frame(azimuth: f64, elevation: f64) -> (DVec3, DVec3, DVec3) {
    let (sp, cp) = azimuth.to_radians().sin_cos();
    let (se, ce) = elevation.to_radians().sin_cos();
    (DVec3::new(ce * sp, se, -ce * cp), DVec3::new(cp, 0.0, sp), DVec3::new(-se * sp, ce, se * cp))
}

/// 0 below `-width / 2`, 1 above `width / 2`, smooth (cubic) in between.
fn smooth_edge(x: f64, width: f64) -> f64 {
    let t = (x / width + 0.5).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The gallery's studio environment, row-major, `height` rows of `width` texels: a soft sky (warm
/// grey at the horizon to blue-grey at the zenith), a dark floor below the horizon, three
/// softboxes (a large warm key light, a tall cool fill strip and a small orange rim light, at
/// different azimuths and elevations) and a small sun, all in linear RGB radiance. Texel (x, y)
/// holds the radiance of the direction [`EnvMap::texel_direction`] gives it in an unrotated map
/// (`u = (x + 1/2) / W`, `v = y / (H - 1)`), so the lookup reproduces the formula at every texel.
/// The file `scenes/env/studio.exr` is `studio(512, 256)`.
pub fn studio(width: usize, height: usize) -> Vec<Vec3> {
    let boxes = [
        // Key: large, warm, up and to the +x side of +z (behind a camera on +z looking at the origin).
        Softbox { azimuth: 145.0, elevation: 30.0, width: 34.0, height: 22.0, soft: 2.0, radiance: [14.0, 12.0, 9.5] },
        // Fill: a tall cool strip on the -x side of +z, low.
        Softbox { azimuth: 235.0, elevation: 12.0, width: 9.0, height: 40.0, soft: 1.5, radiance: [2.5, 3.8, 6.5] },
        // Rim: small and orange, high behind the subject (toward -z).
        Softbox { azimuth: 20.0, elevation: 50.0, width: 14.0, height: 8.0, soft: 1.0, radiance: [24.0, 9.0, 3.0] },
    ];
    let (sun, _, _) = azimuth_elevation_frame(100.0, 62.0);
    let (sun_radius, sun_soft) = (0.8f64.to_radians(), 0.3f64.to_radians());
    let frames: Vec<_> = boxes.iter().map(|b| azimuth_elevation_frame(b.azimuth, b.elevation)).collect();
    let (horizon, zenith, floor) =
        (DVec3::new(0.42, 0.40, 0.37), DVec3::new(0.20, 0.27, 0.40), DVec3::new(0.05, 0.045, 0.04));
    // Row spacings; a single row (not a loadable map, but a valid call) lies on the zenith.
    let rows = height.saturating_sub(1).max(1) as f64;
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height {
        for x in 0..width {
            let d = uv_to_direction_f64((x as f64 + 0.5) / width as f64, y as f64 / rows);
            let elevation = d.y.clamp(-1.0, 1.0).asin().to_degrees();
            let sky = horizon.lerp(zenith, (elevation.max(0.0) / 90.0).sqrt());
            // The floor meets the sky over 4 degrees around the horizon.
            let mut c = floor.lerp(sky, smooth_edge(elevation, 4.0));
            for (b, (centre, right, up)) in boxes.iter().zip(&frames) {
                let k = d.dot(*centre);
                if k <= 0.0 {
                    continue;
                }
                let a = (d.dot(*right) / k).atan().to_degrees().abs();
                let e = (d.dot(*up) / k).atan().to_degrees().abs();
                let inside = smooth_edge(0.5 * b.width - a, b.soft) * smooth_edge(0.5 * b.height - e, b.soft);
                c += DVec3::from_array(b.radiance) * inside;
            }
            let angle = d.dot(sun).clamp(-1.0, 1.0).acos();
            c += DVec3::new(320.0, 300.0, 270.0) * smooth_edge(sun_radius - angle, sun_soft);
            out.push(c.as_vec3());
        }
    }
    out
}

/// Writes linear RGB texels (row-major, `height` rows of `width`) as an OpenEXR file of 32-bit
/// float R, G, B channels, atomically ([`crate::io::write_bytes_atomic`]). Errors name the path:
/// a size that does not match the data, a non-finite or negative value, or the file system's own.
pub fn write_exr(path: impl AsRef<Path>, width: usize, height: usize, data: &[Vec3]) -> std::io::Result<()> {
    let path = path.as_ref();
    let invalid = |msg: String| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("cannot write {}: {msg}", path.display()))
    };
    if width == 0 || height == 0 || data.len() != width * height {
        return Err(invalid(format!(
            "{width} x {height} texels need {} RGB values, got {}",
            width * height,
            data.len()
        )));
    }
    if let Some(i) = data.iter().position(|c| !(c.is_finite() && c.min_element() >= 0.0)) {
        return Err(invalid(format!(
            "texel at column {}, row {} is {} (radiance must be finite and >= 0)",
            i % width,
            i / width,
            data[i]
        )));
    }
    let (w, h) = match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) => (w, h),
        _ => return Err(invalid(format!("{width} x {height} texels is too large for an image"))),
    };
    let flat: Vec<f32> = data.iter().flat_map(|c| c.to_array()).collect();
    let img = image::Rgb32FImage::from_raw(w, h, flat)
        .ok_or_else(|| invalid("the texel buffer does not match the size".into()))?;
    let mut bytes = Cursor::new(Vec::new());
    img.write_to(&mut bytes, ImageFormat::OpenExr)
        .map_err(|e| std::io::Error::other(format!("cannot encode {} as OpenEXR: {e}", path.display())))?;
    crate::io::write_bytes_atomic(path, bytes.get_ref())
}
