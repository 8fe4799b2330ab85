//! Directions from angles: spherical coordinates in the local frame, and the Rusinkiewicz
//! half/difference parameterisation (what plots slice by and fits sample over).

use glam::Vec3;

/// The unit direction with polar angle `theta` (from the normal) and azimuth `phi` (from the
/// tangent T toward B), both in radians, in the local frame x = T, y = B, z = N.
pub fn spherical(theta: f32, phi: f32) -> Vec3 {
    let s = theta.sin();
    Vec3::new(s * phi.cos(), s * phi.sin(), theta.cos())
}

/// Rusinkiewicz (1998, "A new change of variables for efficient BRDF representation", EGWR 98)
/// half/difference angles to the pair (wi, wo), all angles in radians.
///
/// h = spherical(theta_h, phi_h); d = spherical(theta_d, phi_d) is wi expressed in the frame whose
/// pole is h, that is wi = Rz(phi_h) Ry(theta_h) d; wo is wi reflected about h.
pub fn half_diff_to_dirs(theta_h: f32, phi_h: f32, theta_d: f32, phi_d: f32) -> (Vec3, Vec3) {
    let (sh, ch) = theta_h.sin_cos();
    let (sp, cp) = phi_h.sin_cos();
    let h = Vec3::new(sh * cp, sh * sp, ch);
    // Rz(phi_h) Ry(theta_h) applied to the x and y axes.
    let t = Vec3::new(ch * cp, ch * sp, -sh);
    let b = Vec3::new(-sp, cp, 0.0);
    let d = spherical(theta_d, phi_d);
    let wi = t * d.x + b * d.y + h * d.z;
    let wo = 2.0 * wi.dot(h) * h - wi;
    (wi, wo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_diff_round_trip() {
        let (wi, wo) = half_diff_to_dirs(0.3, 1.0, 0.5, 2.0);
        let h = (wi + wo).normalize();
        assert!((h.z.acos() - 0.3).abs() < 1e-5 && (h.y.atan2(h.x) - 1.0).abs() < 1e-5);
        assert!((wi.dot(h).acos() - 0.5).abs() < 1e-5);
        assert!((wi.length() - 1.0).abs() < 1e-6 && (wo.length() - 1.0).abs() < 1e-6);
    }
}
