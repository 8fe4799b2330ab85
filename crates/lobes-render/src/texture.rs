//! Image textures for scene parameters: loading, bilinear lookup, and "a constant or a texture".
//!
//! # Files
//! [`Texture::load`] reads PNG (8 or 16 bits, grey, grey + alpha, RGB, RGBA, palette), JPEG,
//! OpenEXR and Radiance HDR files; the format is recognised from the content, not the name. Texels
//! are kept as linear `f32` RGBA ([`Vec4`], 16 bytes each):
//!
//! - integer images (PNG, JPEG) are read as `value / max` (255 or 65535) and then, with
//!   [`Encoding::Srgb`], their R, G and B pass through the sRGB decoding curve
//!   ([`srgb_to_linear`]); alpha is always linear. [`Encoding::Linear`] keeps `value / max` as is:
//!   the encoding for data (tangent maps, rotation maps, densities, roughness);
//! - float images (OpenEXR, HDR) are linear whatever the encoding says;
//! - a grey image's value goes to R, G and B; a missing alpha is 1.
//!
//! Every error names the file ([`TextureError`]): missing or unreadable file, a folder, an empty
//! file, content that is not an image in a supported format, a decoder error, a side larger than
//! [`MAX_SIDE`] (refused from the header, before the texels are allocated) and NaN or infinite
//! texels (with the first one's column, row and channel).
//!
//! # Lookup
//! [`Texture::eval`] filters bilinearly between the four nearest texel centres. Texel `(x, y)`
//! (column x from the left, row y from the top of the image) has its centre at
//!
//! ```text
//! u = (x + 0.5) / W,   v = (y + 0.5) / H      (VOrigin::Top, the default: glTF, Mitsuba)
//! u = (x + 0.5) / W,   v = 1 - (y + 0.5) / H  (VOrigin::Bottom: OBJ, OpenGL)
//! ```
//!
//! so with [`VOrigin::Top`] the image's top row is at v = 0 and with [`VOrigin::Bottom`] its
//! bottom row is. Outside [0, 1] (and between the last texel centre and the edge) the
//! coordinates [`Wrap::Repeat`] (the default: the image tiles, the last column blends into the
//! first) or [`Wrap::Clamp`] (the edge texels extend outward). A NaN or infinite coordinate gives
//! a NaN result, which the renderer counts as a bad sample.
//!
//! # Parameters
//! [`Scalar`] and [`Color`] are the scene parameters that may be either a constant or a texture
//! lookup, with [`Scalar::range`] / [`Color::range`] giving bounds for validation.

use glam::{Vec2, Vec3, Vec4};
use image::{ColorType, ImageFormat, ImageReader};
use lobes::io::{decode_checked, guarded};
use std::fmt;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest width and height accepted, in texels.
pub const MAX_SIDE: u32 = 16384;

/// How the integer texels of a PNG or JPEG file map to linear values (float formats are always
/// linear).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Colour: R, G and B pass through the sRGB decoding curve; alpha stays linear.
    Srgb,
    /// Data: `value / max` as is.
    Linear,
}

/// What a lookup does outside the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// The image tiles: u and v are taken modulo 1.
    #[default]
    Repeat,
    /// u and v are clamped to [0, 1]; the edge texels extend outward.
    Clamp,
}

/// Which edge of the image v = 0 is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VOrigin {
    /// v = 0 is the top row and v grows downward (glTF, Mitsuba, image files).
    #[default]
    Top,
    /// v = 0 is the bottom row and v grows upward (OBJ, OpenGL).
    Bottom,
}

/// One channel of a texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    R,
    G,
    B,
    A,
}

impl Channel {
    /// The channel's index in a texel: R 0, G 1, B 2, A 3.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The channel of index 0 to 3; `None` otherwise.
    pub fn from_index(i: usize) -> Option<Channel> {
        [Channel::R, Channel::G, Channel::B, Channel::A].get(i).copied()
    }

    /// The channel named `r`, `g`, `b` or `a` (either case); `None` otherwise.
    pub fn from_name(name: &str) -> Option<Channel> {
        match name.to_ascii_lowercase().as_str() {
            "r" => Some(Channel::R),
            "g" => Some(Channel::G),
            "b" => Some(Channel::B),
            "a" => Some(Channel::A),
            _ => None,
        }
    }
}

/// Why a texture could not be made: the file (or the name given to generated texels) and what
/// is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureError {
    pub path: PathBuf,
    pub message: String,
}

impl fmt::Display for TextureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "texture {}: {}", self.path.display(), self.message)
    }
}

impl std::error::Error for TextureError {}

/// An image texture: linear RGBA texels with a wrap mode and a v convention.
#[derive(Debug, Clone)]
pub struct Texture {
    path: PathBuf,
    width: u32,
    height: u32,
    /// Channels in the source: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA.
    channels: u8,
    /// Whether R, G and B went through the sRGB decoding curve.
    srgb_decoded: bool,
    wrap: Wrap,
    v_origin: VOrigin,
    /// Row-major, row 0 at the top of the image.
    texels: Vec<Vec4>,
    /// Per-channel minimum and maximum over all texels.
    min: Vec4,
    max: Vec4,
}

/// The sRGB decoding curve (IEC 61966-2-1): an encoded value in [0, 1] to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

impl Texture {
    /// Loads a PNG, JPEG, OpenEXR or Radiance HDR file (see the module docs), with the default
    /// [`Wrap::Repeat`] and [`VOrigin::Top`].
    pub fn load(path: &Path, encoding: Encoding) -> Result<Texture, TextureError> {
        let err = |message: String| TextureError { path: path.to_path_buf(), message };
        let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read the file: {e}")))?;
        if meta.is_dir() {
            return Err(err("it is a folder, not an image file".into()));
        }
        let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read the file: {e}")))?;
        if bytes.is_empty() {
            return Err(err("the file is empty (0 bytes)".into()));
        }
        let supported = "PNG, JPEG, OpenEXR or Radiance HDR";
        let reader = || {
            ImageReader::new(Cursor::new(bytes.as_slice()))
                .with_guessed_format()
                .map_err(|e| err(format!("cannot read the file: {e}")))
        };
        let format = match reader()?.format() {
            Some(f @ (ImageFormat::Png | ImageFormat::Jpeg | ImageFormat::OpenExr | ImageFormat::Hdr)) => f,
            Some(other) => {
                return Err(err(format!("it is a {other:?} image; textures are {supported} files")));
            }
            None => {
                return Err(err(format!(
                    "not an image in a supported format ({supported}): it starts with {}",
                    describe_start(&bytes)
                )));
            }
        };
        let name = format!("{format:?}");
        let corrupt = |m: String| err(format!("cannot decode the {name} data (truncated or corrupt): {m}"));

        // The header alone first, so that absurd sizes are refused before anything is allocated.
        let header = reader()?;
        let (w, h) = guarded(|| header.into_dimensions()).map_err(corrupt)?;
        check_size(w, h).map_err(err)?;

        // The decoder's buffer for the largest accepted image, RGBA f32 at most, plus its
        // working memory.
        let max_alloc = MAX_SIDE as u64 * MAX_SIDE as u64 * 16 + (64 << 20);
        let img = decode_checked(&bytes, format, (w, h), (MAX_SIDE, MAX_SIDE), max_alloc).map_err(corrupt)?;
        drop(bytes);

        let color = img.color();
        let channels = color.channel_count();
        let float = matches!(color, ColorType::Rgb32F | ColorType::Rgba32F);
        let srgb_decoded = !float && encoding == Encoding::Srgb;
        let texels: Vec<Vec4> = if float {
            img.into_rgba32f().into_raw().chunks_exact(4).map(Vec4::from_slice).collect()
        } else if color.bytes_per_pixel() / channels == 2 {
            let decode = |c: u16| {
                let x = c as f32 / 65535.0;
                if srgb_decoded { srgb_to_linear(x) } else { x }
            };
            img.into_rgba16()
                .into_raw()
                .chunks_exact(4)
                .map(|p| Vec4::new(decode(p[0]), decode(p[1]), decode(p[2]), p[3] as f32 / 65535.0))
                .collect()
        } else {
            let table: [f32; 256] = std::array::from_fn(|i| {
                let x = i as f32 / 255.0;
                if srgb_decoded { srgb_to_linear(x) } else { x }
            });
            img.into_rgba8()
                .into_raw()
                .chunks_exact(4)
                .map(|p| {
                    Vec4::new(table[p[0] as usize], table[p[1] as usize], table[p[2] as usize], p[3] as f32 / 255.0)
                })
                .collect()
        };
        Texture::build(path.to_path_buf(), w, h, channels, srgb_decoded, texels)
    }

    /// A texture from row-major linear RGBA texels (row 0 at the top), e.g. a generated one;
    /// validated like a file (size, texel count, NaN and infinities). `name` stands for the path
    /// in errors.
    pub fn from_texels(
        name: impl Into<PathBuf>,
        width: u32,
        height: u32,
        texels: Vec<Vec4>,
    ) -> Result<Texture, TextureError> {
        let path = name.into();
        check_size(width, height).map_err(|message| TextureError { path: path.clone(), message })?;
        if texels.len() as u64 != width as u64 * height as u64 {
            return Err(TextureError {
                path,
                message: format!("{width} x {height} texels need {} RGBA values, got {}", width * height, texels.len()),
            });
        }
        Texture::build(path, width, height, 4, false, texels)
    }

    /// Checks for NaN and infinities and records the channel ranges.
    fn build(
        path: PathBuf,
        width: u32,
        height: u32,
        channels: u8,
        srgb_decoded: bool,
        texels: Vec<Vec4>,
    ) -> Result<Texture, TextureError> {
        if let Some(i) = texels.iter().position(|t| !t.is_finite()) {
            let t = texels[i];
            let c = (0..4).find(|&c| !t[c].is_finite()).unwrap_or(0);
            let names = ["R", "G", "B", "A"];
            return Err(TextureError {
                path,
                message: format!(
                    "texel at column {}, row {} (from the top) has {} = {}; texels must be finite",
                    i % width as usize,
                    i / width as usize,
                    names[c],
                    t[c]
                ),
            });
        }
        let min = texels.iter().fold(Vec4::splat(f32::INFINITY), |m, t| m.min(*t));
        let max = texels.iter().fold(Vec4::splat(f32::NEG_INFINITY), |m, t| m.max(*t));
        Ok(Texture {
            path,
            width,
            height,
            channels,
            srgb_decoded,
            wrap: Wrap::default(),
            v_origin: VOrigin::default(),
            texels,
            min,
            max,
        })
    }

    /// The texture with wrap mode `wrap`.
    pub fn with_wrap(mut self, wrap: Wrap) -> Texture {
        self.wrap = wrap;
        self
    }

    /// The texture with v convention `v_origin`.
    pub fn with_v_origin(mut self, v_origin: VOrigin) -> Texture {
        self.v_origin = v_origin;
        self
    }

    /// The file it was loaded from (or the name given to [`Texture::from_texels`]).
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Channels in the source: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA (4 for generated texels).
    pub fn channels(&self) -> u8 {
        self.channels
    }

    /// Whether R, G and B went through the sRGB decoding curve (an integer image loaded with
    /// [`Encoding::Srgb`]).
    pub fn srgb_decoded(&self) -> bool {
        self.srgb_decoded
    }

    pub fn wrap(&self) -> Wrap {
        self.wrap
    }

    pub fn v_origin(&self) -> VOrigin {
        self.v_origin
    }

    /// The texel at column `x` from the left and row `y` from the top; `None` outside the image.
    pub fn texel(&self, x: u32, y: u32) -> Option<Vec4> {
        (x < self.width && y < self.height).then(|| self.texels[y as usize * self.width as usize + x as usize])
    }

    /// The smallest and largest value of `channel` over all texels. Bilinear lookups stay in this
    /// interval (up to one rounding step at its ends).
    pub fn channel_range(&self, channel: Channel) -> (f32, f32) {
        (self.min[channel.index()], self.max[channel.index()])
    }

    /// The bilinearly filtered linear RGBA value at `uv` (see the module docs for the texel
    /// centres, the v convention and the wrap modes).
    pub fn eval(&self, uv: Vec2) -> Vec4 {
        let v = match self.v_origin {
            VOrigin::Top => uv.y,
            VOrigin::Bottom => 1.0 - uv.y,
        };
        let (x0, x1, fx) = self.axis(uv.x, self.width);
        let (y0, y1, fy) = self.axis(v, self.height);
        let w = self.width as usize;
        let at = |x: usize, y: usize| self.texels[y * w + x];
        let top = at(x0, y0).lerp(at(x1, y0), fx);
        let bottom = at(x0, y1).lerp(at(x1, y1), fx);
        top.lerp(bottom, fy)
    }

    /// One channel of [`Texture::eval`].
    pub fn eval_channel(&self, uv: Vec2, channel: Channel) -> f32 {
        self.eval(uv)[channel.index()]
    }

    /// The two texel indices along one axis of `n` texels and the weight of the second, for the
    /// coordinate `t` (0 at the first edge, 1 at the last).
    fn axis(&self, t: f32, n: u32) -> (usize, usize, f32) {
        let t = match self.wrap {
            Wrap::Repeat => t - t.floor(),
            Wrap::Clamp => t.clamp(0.0, 1.0),
        };
        // Texel i's centre is at (i + 0.5) / n.
        let x = t * n as f32 - 0.5;
        let x0 = x.floor();
        let frac = x - x0;
        // A NaN coordinate casts to 0: the indices stay valid and the NaN weight carries through.
        let i0 = x0 as i64;
        let n = n as i64;
        let (a, b) = match self.wrap {
            Wrap::Repeat => (i0.rem_euclid(n), (i0 + 1).rem_euclid(n)),
            Wrap::Clamp => (i0.clamp(0, n - 1), (i0 + 1).clamp(0, n - 1)),
        };
        (a as usize, b as usize, frac)
    }
}

/// A scalar scene parameter: a constant, or one channel of a texture times a scale.
#[derive(Debug, Clone)]
pub enum Scalar {
    Constant(f32),
    Texture { tex: Arc<Texture>, channel: Channel, scale: f32 },
}

impl Scalar {
    /// The value at texture coordinates `uv` (ignored by a constant).
    pub fn eval(&self, uv: Vec2) -> f32 {
        match self {
            Scalar::Constant(c) => *c,
            Scalar::Texture { tex, channel, scale } => tex.eval_channel(uv, *channel) * scale,
        }
    }

    /// The smallest and largest value [`Scalar::eval`] can return (see
    /// [`Texture::channel_range`]), for checking a parameter's allowed range once at load time.
    pub fn range(&self) -> (f32, f32) {
        match self {
            Scalar::Constant(c) => (*c, *c),
            Scalar::Texture { tex, channel, scale } => {
                let (lo, hi) = tex.channel_range(*channel);
                let (a, b) = (lo * scale, hi * scale);
                (a.min(b), a.max(b))
            }
        }
    }
}

/// An RGB scene parameter: a constant, or a texture's RGB times a per-channel scale.
#[derive(Debug, Clone)]
pub enum Color {
    Constant(Vec3),
    Texture { tex: Arc<Texture>, scale: Vec3 },
}

impl Color {
    /// The value at texture coordinates `uv` (ignored by a constant).
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        match self {
            Color::Constant(c) => *c,
            Color::Texture { tex, scale } => tex.eval(uv).truncate() * *scale,
        }
    }

    /// Per channel, the smallest and largest value [`Color::eval`] can return.
    pub fn range(&self) -> (Vec3, Vec3) {
        match self {
            Color::Constant(c) => (*c, *c),
            Color::Texture { tex, scale } => {
                let (a, b) = (tex.min.truncate() * *scale, tex.max.truncate() * *scale);
                (a.min(b), a.max(b))
            }
        }
    }
}

/// Width and height both in 1..=MAX_SIDE.
fn check_size(width: u32, height: u32) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("the image is {width} x {height} texels; it needs at least one texel"));
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(format!(
            "the image is {width} x {height} texels; textures may be at most {MAX_SIDE} texels per side"
        ));
    }
    Ok(())
}

/// The first bytes of a file that is not a recognised image, as text when they are printable.
fn describe_start(bytes: &[u8]) -> String {
    let head = &bytes[..bytes.len().min(16)];
    if head.iter().all(|b| b.is_ascii_graphic() || *b == b' ') {
        format!("the text {:?}", String::from_utf8_lossy(head))
    } else {
        format!("the bytes {}", head.iter().map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" "))
    }
}
