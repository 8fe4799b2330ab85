//! Equirectangular environment maps: loading, lookup and importance sampling.
//!
//! Full description, with the diagram and citations: `docs/envmap.md`.
//!
//! # Mapping (Mitsuba 3's `envmap`)
//! World space is +y up. A direction `d` in the map's own frame has the texture coordinates
//!
//! ```text
//! u = atan2(d.x, -d.z) / (2 pi)  mod 1      (column: x = floor(u W))
//! v = acos(d.y) / pi                          (row:    y = floor(v H); row 0 is straight up)
//! ```
//!
//! and the inverse, with phi = 2 pi u and theta = pi v, is
//! `d = (sin theta sin phi, cos theta, -sin theta cos phi)`: u = 0 looks along -z, u = 1/4 along
//! +x, u = 1/2 along +z, u = 3/4 along -x.
//!
//! # Rotation
//! [`EnvMap::rotation_deg`] turns the map about +y: a direction `m` of the map's frame is seen in
//! the world at `R_y(angle) m`, where a positive angle turns counter-clockwise seen from above
//! (from +y looking down; the right-hand rule about +y, so +z turns toward +x). A feature at map
//! coordinate u appears at world coordinate `u - angle / 360`. This is Mitsuba's
//! `to_world = rotate([0, 1, 0], angle)`.
//!
//! # Lookup
//! [`EnvMap::eval`] is piecewise constant: the radiance of the texel a direction falls in (no
//! filtering), the same function the sampler's density is built from.
//!
//! # Sampling
//! A piecewise-constant 2D distribution over texels with weight `luminance x sin(theta_row)`
//! (marginal over rows, then conditional over the columns of the row, cumulative tables in `f64`),
//! uniform in (u, v) inside the chosen texel (Pharr, Jakob & Humphreys, PBR 3rd ed., 13.6.7 and
//! 14.2.4). The solid-angle density is `pdf_uv / (2 pi^2 sin theta)`.
//!
//! # Bad input
//! Every loading error is an [`EnvMapError`] naming the file. NaN, infinite or negative texel
//! channels are set to 0 with a warning in [`EnvMap::warnings`] when at most 0.1% of the texels
//! are affected (rounded down); more is an error. A map whose total luminance is zero is an error
//! (it lights nothing and has no sampling distribution).

use glam::{DVec3, Vec3};
use image::ImageFormat;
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
    /// The rotation angle is NaN or infinite.
    BadRotation { degrees: f32 },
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
            EnvMapErrorKind::BadRotation { degrees } => {
                write!(f, "environment map {o}: rotation {degrees} degrees is not a finite angle")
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
    /// Row-major texels, row 0 straight up (+y of the map's frame).
    data: Vec<Vec3>,
    rotation_deg: f32,
    /// cos and sin of the rotation angle.
    rot: (f32, f32),
    /// Marginal cumulative distribution over rows: `height + 1` entries from 0 to 1.
    marginal: Vec<f64>,
    /// Per row, the conditional cumulative distribution over its columns: `width + 1` entries each.
    conditional: Vec<f64>,
    /// Sum of luminance x sin(theta_row) x texel area in (u, v); total luminous power up to a
    /// constant, for diagnostics.
    total_weight: f64,
    /// What was repaired while loading (texels set to 0), one line each.
    pub warnings: Vec<String>,
}

/// Texture coordinates (u, v) in [0, 1)^2 x [0, 1] of a direction in the map's own frame
/// (Mitsuba's mapping, see the module docs). The direction need not be unit length; `None` for a
/// zero or non-finite vector.
pub fn direction_to_uv(d: Vec3) -> Option<[f32; 2]> {
    let d = d.as_dvec3();
    let len = d.length();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    let mut u = d.x.atan2(-d.z) / (2.0 * PI);
    if u < 0.0 {
        u += 1.0;
    }
    let mut u = u as f32;
    if u >= 1.0 {
        u = 0.0;
    }
    let v = ((d.y / len).clamp(-1.0, 1.0).acos() / PI) as f32;
    Some([u, v])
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

/// The index `i` with `cdf[i] <= u < cdf[i + 1]` (`cdf` ascending from 0 to 1; entries of zero
/// width are never chosen for u in [0, 1)).
fn find_interval(cdf: &[f64], u: f64) -> usize {
    let n = cdf.len() - 1;
    cdf.partition_point(|&c| c <= u).saturating_sub(1).min(n - 1)
}

impl EnvMap {
    /// Loads an equirectangular `.exr` or `.hdr` file (linear RGB radiance, width = 2 x height)
    /// and turns it `rotation_deg` degrees about +y (see the module docs). Repairs of isolated
    /// bad texels are listed in [`EnvMap::warnings`].
    pub fn from_file(path: impl AsRef<Path>, rotation_deg: f32) -> Result<EnvMap, EnvMapError> {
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

        let mut reader = image::ImageReader::with_format(Cursor::new(bytes.as_slice()), format);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_WIDTH);
        limits.max_image_height = Some(MAX_HEIGHT);
        // Room for the largest accepted map as RGBA f32 plus the decoder's working copy.
        limits.max_alloc = Some(2 * MAX_WIDTH as u64 * MAX_HEIGHT as u64 * 16 + (64 << 20));
        reader.limits(limits);
        let img = guarded(|| reader.decode()).map_err(corrupt)?;
        if (img.width(), img.height()) != (w, h) {
            return Err(corrupt(format!(
                "the header says {w} x {h} texels but the decoder produced {} x {}",
                img.width(),
                img.height()
            )));
        }
        drop(bytes);
        let rgb = img.into_rgb32f();
        let data: Vec<Vec3> = rgb.pixels().map(|p| Vec3::new(p.0[0], p.0[1], p.0[2])).collect();
        EnvMap::build(origin, w as usize, h as usize, data, rotation_deg)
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
        EnvMap::build(origin.to_string(), width, height, data, rotation_deg)
    }

    /// Validates and repairs the texels and builds the sampling distribution.
    fn build(
        origin: String,
        width: usize,
        height: usize,
        mut data: Vec<Vec3>,
        rotation_deg: f32,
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

        // Sampling distribution: weight luminance x sin(theta) per texel, rows then columns.
        let mut conditional = vec![0.0f64; height * (width + 1)];
        let mut marginal = vec![0.0f64; height + 1];
        for y in 0..height {
            let row = &data[y * width..(y + 1) * width];
            let cdf = &mut conditional[y * (width + 1)..(y + 1) * (width + 1)];
            let mut sum = 0.0;
            for (x, t) in row.iter().enumerate() {
                sum += luminance(*t);
                cdf[x + 1] = sum;
            }
            if sum > 0.0 {
                cdf.iter_mut().for_each(|c| *c /= sum);
            } else {
                // Never chosen (the row's marginal weight is 0); uniform keeps the table valid.
                cdf.iter_mut().enumerate().for_each(|(x, c)| *c = x as f64 / width as f64);
            }
            cdf[width] = 1.0;
            let sin_theta = (PI * (y as f64 + 0.5) / height as f64).sin();
            marginal[y + 1] = marginal[y] + sum * sin_theta;
        }
        let total_sum = marginal[height];
        if total_sum.is_nan() || total_sum <= 0.0 {
            return Err(err(EnvMapErrorKind::AllBlack));
        }
        if !total_sum.is_finite() {
            // Only reachable with texels near f32::MAX; refuse rather than sample garbage.
            return Err(err(EnvMapErrorKind::Corrupt {
                format: "texel",
                message: "the total luminance overflows".into(),
            }));
        }
        marginal.iter_mut().for_each(|c| *c /= total_sum);
        marginal[height] = 1.0;
        let total_weight = total_sum / (width * height) as f64;

        let r = (rotation_deg as f64).to_radians();
        Ok(EnvMap {
            origin,
            width,
            height,
            data,
            rotation_deg,
            rot: (r.cos() as f32, r.sin() as f32),
            marginal,
            conditional,
            total_weight,
            warnings,
        })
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

    /// The radiance of texel (column `x`, row `y`), after repairs.
    pub fn texel(&self, x: usize, y: usize) -> Vec3 {
        self.data[y * self.width + x]
    }

    /// Mean of luminance x sin(theta_row) over the texels (the normalisation of the sampling
    /// weights).
    pub fn mean_weight(&self) -> f64 {
        self.total_weight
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

    /// The texel (column, row) holding texture coordinates (u, v).
    #[inline]
    pub fn texel_of_uv(&self, uv: [f32; 2]) -> (usize, usize) {
        let x = ((uv[0] * self.width as f32) as usize).min(self.width - 1);
        let y = ((uv[1] * self.height as f32) as usize).min(self.height - 1);
        (x, y)
    }

    /// The world direction through the centre of texel (column `x`, row `y`).
    pub fn texel_direction(&self, x: usize, y: usize) -> Vec3 {
        let u = (x as f64 + 0.5) / self.width as f64;
        let v = (y as f64 + 0.5) / self.height as f64;
        self.map_to_world(uv_to_direction_f64(u, v).as_vec3())
    }

    /// The solid angle of a texel of row `y` (sr): `(2 pi / W) (cos theta_0 - cos theta_1)`.
    pub fn texel_solid_angle(&self, y: usize) -> f64 {
        let t0 = PI * y as f64 / self.height as f64;
        let t1 = PI * (y + 1) as f64 / self.height as f64;
        2.0 * PI / self.width as f64 * (t0.cos() - t1.cos())
    }

    /// The radiance arriving from world direction `d` (toward the map; need not be unit length):
    /// the texel it falls in, piecewise constant. Zero for a zero or non-finite vector.
    pub fn eval(&self, d: Vec3) -> Vec3 {
        match self.world_to_uv(d) {
            Some(uv) => {
                let (x, y) = self.texel_of_uv(uv);
                self.data[y * self.width + x]
            }
            None => Vec3::ZERO,
        }
    }

    /// Probability of choosing texel (x, y) in the discrete 2D distribution.
    #[inline]
    fn texel_probability(&self, x: usize, y: usize) -> f64 {
        let p_row = self.marginal[y + 1] - self.marginal[y];
        let c = &self.conditional[y * (self.width + 1)..];
        p_row * (c[x + 1] - c[x])
    }

    /// Probability that [`EnvMap::sample`] picks texel (column `x`, row `y`).
    pub fn texel_pdf(&self, x: usize, y: usize) -> f64 {
        self.texel_probability(x, y)
    }

    /// Draws a direction toward the environment from `u` in [0, 1)^2: returns the world direction
    /// (unit), the radiance from it and its solid-angle density (1/sr). `None` only where the
    /// density would be infinite or zero (u exactly on a pole, or rounding).
    pub fn sample(&self, u: [f32; 2]) -> Option<(Vec3, Vec3, f32)> {
        let (w, h) = (self.width, self.height);
        let u0 = (u[0] as f64).clamp(0.0, 1.0);
        let u1 = (u[1] as f64).clamp(0.0, 1.0);
        let y = find_interval(&self.marginal, u0);
        let p_row = self.marginal[y + 1] - self.marginal[y];
        let c = &self.conditional[y * (w + 1)..(y + 1) * (w + 1)];
        let x = find_interval(c, u1);
        let p_col = c[x + 1] - c[x];
        if !(p_row > 0.0 && p_col > 0.0) {
            return None;
        }
        // The position inside the texel, reusing what is left of each number.
        let dv = ((u0 - self.marginal[y]) / p_row).clamp(0.0, 1.0);
        let du = ((u1 - c[x]) / p_col).clamp(0.0, 1.0);
        let uu = (x as f64 + du) / w as f64;
        let vv = (y as f64 + dv) / h as f64;
        let sin_theta = (PI * vv).sin();
        if sin_theta.is_nan() || sin_theta <= 0.0 {
            return None;
        }
        let pdf_uv = p_row * p_col * (w * h) as f64;
        let pdf = (pdf_uv / (2.0 * PI * PI * sin_theta)) as f32;
        if !(pdf.is_finite() && pdf > 0.0) {
            return None;
        }
        let d = self.map_to_world(uv_to_direction_f64(uu, vv).as_vec3()).normalize();
        Some((d, self.data[y * w + x], pdf))
    }

    /// The solid-angle density (1/sr) with which [`EnvMap::sample`] draws world direction `d`:
    /// `pdf_uv / (2 pi^2 sin theta)`, 0 on the poles and for zero or non-finite vectors.
    pub fn pdf(&self, d: Vec3) -> f32 {
        let m = self.world_to_map(d).as_dvec3();
        let len = m.length();
        if !(len.is_finite() && len > 0.0) {
            return 0.0;
        }
        let sin_theta = m.x.hypot(m.z) / len;
        if sin_theta.is_nan() || sin_theta <= 0.0 {
            return 0.0;
        }
        let Some(uv) = direction_to_uv(m.as_vec3()) else { return 0.0 };
        let (x, y) = self.texel_of_uv(uv);
        let pdf_uv = self.texel_probability(x, y) * (self.width * self.height) as f64;
        (pdf_uv / (2.0 * PI * PI * sin_theta)) as f32
    }
}

/// The size rules: both sides at least 1, no larger than the maximum, width = 2 x height.
fn check_size(width: u64, height: u64) -> Result<(), EnvMapErrorKind> {
    if width > MAX_WIDTH as u64 || height > MAX_HEIGHT as u64 {
        return Err(EnvMapErrorKind::TooLarge { width, height });
    }
    if height == 0 || width != 2 * height {
        return Err(EnvMapErrorKind::WrongAspect { width, height });
    }
    Ok(())
}

/// Runs a decoder call, turning its error, or a panic inside it, into a message.
fn guarded<T>(f: impl FnOnce() -> image::ImageResult<T>) -> Result<T, String> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(e.to_string()),
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown cause".into());
            Err(format!("the decoder failed: {what}"))
        }
    }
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
