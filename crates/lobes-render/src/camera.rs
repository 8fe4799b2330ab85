//! The perspective pinhole camera.

use crate::geometry::{Ray, RayLanes};
use glam::Vec3;
use lobes::lanes::Lanes3;

/// A pinhole camera at `position` looking at `target`, `up` giving the image's vertical.
/// `fov_deg` is the full field of view across the image's width (Mitsuba's default `fov_axis =
/// "x"`); the height's follows from the aspect ratio. Pixel (0, 0) is the top-left corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    /// Unit viewing direction.
    forward: Vec3,
    /// Image right and up, scaled to the half-extent of the image plane at distance 1.
    right: Vec3,
    up: Vec3,
}

/// Why a camera cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraError {
    /// `target` equals `position`.
    NoDirection,
    /// `up` is zero or parallel to the viewing direction.
    UpParallel,
    /// The field of view is not in (0, 180) degrees.
    Fov(f32),
}

impl std::fmt::Display for CameraError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CameraError::NoDirection => write!(f, "look_at equals position: the camera has no viewing direction"),
            CameraError::UpParallel => write!(f, "up is zero or parallel to the viewing direction"),
            CameraError::Fov(v) => write!(f, "fov must be in (0, 180) degrees, found {v}"),
        }
    }
}

impl Camera {
    /// The camera for an image of `width` x `height` pixels.
    pub fn look_at(
        position: Vec3,
        target: Vec3,
        up: Vec3,
        fov_deg: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, CameraError> {
        let forward = (target - position).try_normalize().ok_or(CameraError::NoDirection)?;
        let right = forward.cross(up).try_normalize().ok_or(CameraError::UpParallel)?;
        // Within 1e-3 of parallel the frame is numerically meaningless.
        if forward.cross(up).length() < 1e-3 * up.length() {
            return Err(CameraError::UpParallel);
        }
        if !(fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(CameraError::Fov(fov_deg));
        }
        let true_up = right.cross(forward);
        let tan_x = (fov_deg.to_radians() / 2.0).tan();
        let tan_y = tan_x * height as f32 / width as f32;
        Ok(Camera { position, forward, right: right * tan_x, up: true_up * tan_y })
    }

    /// The ray through film position (x, y), both in [0, 1] from the top-left corner.
    #[inline(always)]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let d = self.forward + self.right * (2.0 * x - 1.0) + self.up * (1.0 - 2.0 * y);
        Ray { o: self.position, d: d.normalize() }
    }

    /// [`Camera::ray`] for N film positions (`x[k]`, `y[k]`).
    #[inline(always)]
    pub fn ray_lanes<const N: usize>(&self, x: &[f32; N], y: &[f32; N]) -> RayLanes<N> {
        let mut rays = RayLanes { o: Lanes3::splat(self.position), d: Lanes3::ZERO };
        for k in 0..N {
            rays.d.set(k, self.ray(x[k], y[k]).d);
        }
        rays
    }
}
