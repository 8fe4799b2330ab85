//! The film: pixel filters, the image buffer, tone mapping and output files.

use glam::Vec3;
use image::{ImageEncoder, codecs::openexr::OpenExrEncoder, codecs::png::PngEncoder};
use lobes::io::write_bytes_atomic;
use std::io::Cursor;
use std::path::Path;

/// How a pixel weighs the film positions around its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Filter {
    /// Uniform over the pixel's square.
    Box,
    /// A Gaussian of standard deviation `stddev` pixels, truncated at 4 stddev (Mitsuba's
    /// radius), sampled by filter importance sampling (Ernst et al. 2006, "Filter importance
    /// sampling"): each sample's position is drawn from the filter, so every sample has weight 1
    /// and belongs to one pixel.
    Gaussian { stddev: f32 },
}

impl Filter {
    /// The offset from the pixel's centre for two uniform numbers in [0, 1).
    #[inline]
    pub fn offset(&self, u: [f32; 2]) -> [f32; 2] {
        match *self {
            Filter::Box => [u[0] - 0.5, u[1] - 0.5],
            Filter::Gaussian { stddev } => {
                // Box-Muller; 1 - u keeps the logarithm's argument in (0, 1].
                let r = stddev * (-2.0 * (1.0 - u[0]).ln()).sqrt();
                let (s, c) = (2.0 * std::f32::consts::PI * u[1]).sin_cos();
                let radius = 4.0 * stddev;
                // The truncation at 4 stddev moves the 3e-4 of the mass beyond it onto its edge.
                [(r * c).clamp(-radius, radius), (r * s).clamp(-radius, radius)]
            }
        }
    }
}

/// A linear RGB image, row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1].
#[inline]
pub fn srgb_encode(v: f32) -> f32 {
    if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image { width, height, pixels: vec![Vec3::ZERO; width as usize * height as usize] }
    }

    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }

    /// 8-bit sRGB, scaled by 2^exposure and clipped to [0, 1].
    pub fn to_srgb8(&self, exposure: f32) -> Vec<u8> {
        let k = exposure.exp2();
        self.pixels
            .iter()
            .flat_map(|p| p.to_array())
            .map(|v| (srgb_encode((v * k).clamp(0.0, 1.0)) * 255.0 + 0.5) as u8)
            .collect()
    }

    /// Writes `path`: `.png` (tone-mapped 8-bit sRGB with `exposure` in stops) or `.exr` (linear
    /// float RGB, exposure ignored), atomically.
    pub fn save(&self, path: &Path, exposure: f32) -> Result<(), String> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let mut bytes = Cursor::new(Vec::new());
        let encoded = match ext.as_deref() {
            Some("png") => PngEncoder::new(&mut bytes).write_image(
                &self.to_srgb8(exposure),
                self.width,
                self.height,
                image::ExtendedColorType::Rgb8,
            ),
            Some("exr") => {
                let floats: Vec<f32> = self.pixels.iter().flat_map(|p| p.to_array()).collect();
                OpenExrEncoder::new(&mut bytes).write_image(
                    bytemuck::cast_slice(&floats),
                    self.width,
                    self.height,
                    image::ExtendedColorType::Rgb32F,
                )
            }
            _ => return Err(format!("{}: the output must end in .png or .exr", path.display())),
        };
        encoded.map_err(|e| format!("{}: cannot encode the image: {e}", path.display()))?;
        write_bytes_atomic(path, bytes.get_ref()).map_err(|e| e.to_string())
    }
}
