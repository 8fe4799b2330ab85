//! Shading frames: the local coordinate system every model is written in.
//!
//! Local frame: x = tangent T, y = bitangent B = N x T, z = normal N (right-handed). A world
//! direction `v` has local coordinates `(v.T, v.B, v.N)`.

use glam::Vec3;
use std::fmt;

/// Why a tangent could not define a frame.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameError {
    /// The normal is zero, infinite or NaN.
    BadNormal(Vec3),
    /// The tangent is zero, infinite or NaN.
    BadTangent(Vec3),
    /// The tangent is (nearly) parallel to the normal, so it has no direction in the tangent plane.
    TangentParallelToNormal { normal: Vec3, tangent: Vec3, sin_angle: f32 },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::BadNormal(n) => write!(f, "normal {n} is zero or not finite"),
            FrameError::BadTangent(t) => write!(f, "tangent {t} is zero or not finite"),
            FrameError::TangentParallelToNormal { normal, tangent, sin_angle } => write!(
                f,
                "tangent {tangent} is parallel to the normal {normal} (sine of the angle between them {sin_angle:.2e}, \
                 needs at least {MIN_TANGENT_SIN:.0e})"
            ),
        }
    }
}

impl std::error::Error for FrameError {}

/// Smallest sine between tangent and normal that still gives a usable tangent direction: below it
/// the Gram-Schmidt remainder is dominated by the rounding error of the normal's components
/// (about 1e-7 each in `f32`), so its direction would be noise.
pub const MIN_TANGENT_SIN: f32 = 1e-4;

/// An orthonormal, right-handed shading frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Tangent T: the local x axis.
    pub t: Vec3,
    /// Bitangent B = N x T: the local y axis.
    pub b: Vec3,
    /// Normal N: the local z axis.
    pub n: Vec3,
}

impl Frame {
    /// The frame of normal `n` and tangent `t`: `t` is made orthogonal to `n` by Gram-Schmidt and
    /// normalised, and B = N x T. A zero, non-finite or parallel tangent is an error: this is the
    /// constructor for tangents that come from user data.
    pub fn from_normal_tangent(n: Vec3, t: Vec3) -> Result<Frame, FrameError> {
        if !n.is_finite() || n.length_squared() == 0.0 {
            return Err(FrameError::BadNormal(n));
        }
        if !t.is_finite() || t.length_squared() == 0.0 {
            return Err(FrameError::BadTangent(t));
        }
        let n = n.normalize();
        let tu = t.normalize();
        let t_perp = tu - n * n.dot(tu);
        let sin_angle = t_perp.length();
        if sin_angle < MIN_TANGENT_SIN {
            return Err(FrameError::TangentParallelToNormal { normal: n, tangent: t, sin_angle });
        }
        let t = t_perp / sin_angle;
        Ok(Frame { t, b: n.cross(t), n })
    }

    /// A frame with a deterministic tangent derived from the normal alone (Duff et al. 2017,
    /// "Building an orthonormal basis, revisited", JCGT 6(1), listing 3). It is continuous except
    /// where n.z changes sign.
    pub fn from_normal(n: Vec3) -> Result<Frame, FrameError> {
        if !n.is_finite() || n.length_squared() == 0.0 {
            return Err(FrameError::BadNormal(n));
        }
        let n = n.normalize();
        let sign = 1.0_f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        Ok(Frame { t, b: n.cross(t), n })
    }

    /// The frame of `n` and `t` where `t` is usable, else the deterministic frame of
    /// [`Frame::from_normal`]. Only for callers that choose a fallback explicitly (procedural
    /// tangent fields with a singular point, say); user-supplied tangents use
    /// [`Frame::from_normal_tangent`] and report the error.
    pub fn from_normal_tangent_or_fallback(n: Vec3, t: Vec3) -> Result<Frame, FrameError> {
        match Frame::from_normal_tangent(n, t) {
            Ok(f) => Ok(f),
            Err(FrameError::BadNormal(n)) => Err(FrameError::BadNormal(n)),
            Err(_) => Frame::from_normal(n),
        }
    }

    /// The standard frame: T = +x, B = +y, N = +z.
    pub const IDENTITY: Frame = Frame { t: Vec3::X, b: Vec3::Y, n: Vec3::Z };

    /// World direction to local coordinates.
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.t), v.dot(self.b), v.dot(self.n))
    }

    /// Local coordinates to a world direction.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.t * v.x + self.b * v.y + self.n * v.z
    }

    /// The frame with its tangent rotated about N by `angle` radians, counter-clockwise seen from
    /// above the surface (from T toward B): the anisotropy rotation artists dial in.
    pub fn rotated(&self, angle: f32) -> Frame {
        let (s, c) = angle.sin_cos();
        let t = self.t * c + self.b * s;
        Frame { t, b: self.n.cross(t), n: self.n }
    }

    /// The notes' orientation angle of a world direction `v`: project `v` onto the tangent plane
    /// (V' = V - (V.N) N) and measure its angle from T toward B, `atan2(V'.B, V'.T)`, in (-pi, pi].
    /// The notes' `arccos(V'.T)` (for unit V') gives only its magnitude and loses the sign. Returns
    /// `None` when `v` is along the normal, where the angle is undefined.
    pub fn orientation_angle(&self, v: Vec3) -> Option<f32> {
        let p = v - self.n * v.dot(self.n);
        let (x, y) = (p.dot(self.t), p.dot(self.b));
        // A projection this short relative to |v| carries no usable direction (f32 rounding).
        if x.hypot(y) <= 1e-6 * v.length() { None } else { Some(y.atan2(x)) }
    }
}

/// Rotates a local direction about the normal (z) by `angle` radians, counter-clockwise from x to y.
#[inline]
pub fn rotate_about_normal(v: Vec3, angle: f32) -> Vec3 {
    let (s, c) = angle.sin_cos();
    Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_2, PI};

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn gram_schmidt_makes_an_orthonormal_right_handed_frame() {
        let f = Frame::from_normal_tangent(Vec3::new(0.0, 0.0, 2.0), Vec3::new(1.0, 0.0, 1.0)).unwrap();
        assert!(close(f.t, Vec3::X) && close(f.b, Vec3::Y) && close(f.n, Vec3::Z));
        let f = Frame::from_normal_tangent(Vec3::new(1.0, 2.0, 3.0), Vec3::new(-0.3, 0.9, 0.1)).unwrap();
        assert!(f.t.dot(f.n).abs() < 1e-6 && f.b.dot(f.n).abs() < 1e-6 && f.t.dot(f.b).abs() < 1e-6);
        assert!((f.t.length() - 1.0).abs() < 1e-6 && (f.b.length() - 1.0).abs() < 1e-6);
        assert!(close(f.t.cross(f.b), f.n));
    }

    #[test]
    fn local_world_round_trip() {
        let f = Frame::from_normal_tangent(Vec3::new(0.2, -0.5, 0.8), Vec3::new(1.0, 0.3, 0.0)).unwrap();
        let v = Vec3::new(0.3, -0.7, 0.2);
        assert!(close(f.to_world(f.to_local(v)), v));
        assert!(close(f.to_local(f.n), Vec3::Z) && close(f.to_local(f.t), Vec3::X));
    }

    #[test]
    fn degenerate_tangents_are_errors() {
        let n = Vec3::Z;
        assert!(matches!(Frame::from_normal_tangent(n, Vec3::ZERO), Err(FrameError::BadTangent(_))));
        assert!(matches!(Frame::from_normal_tangent(n, Vec3::new(f32::NAN, 0.0, 0.0)), Err(FrameError::BadTangent(_))));
        assert!(matches!(
            Frame::from_normal_tangent(n, Vec3::new(0.0, 0.0, -3.0)),
            Err(FrameError::TangentParallelToNormal { .. })
        ));
        assert!(matches!(Frame::from_normal_tangent(Vec3::ZERO, Vec3::X), Err(FrameError::BadNormal(_))));
        let msg = Frame::from_normal_tangent(n, Vec3::new(1e-6, 0.0, 1.0)).unwrap_err().to_string();
        assert!(msg.contains("parallel"), "{msg}");
    }

    #[test]
    fn fallback_is_deterministic_and_orthonormal() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(0.3, -0.4, 0.5), Vec3::new(-0.1, 0.0, -1.0)] {
            let a = Frame::from_normal_tangent_or_fallback(n, Vec3::ZERO).unwrap();
            let b = Frame::from_normal_tangent_or_fallback(n, n * 2.0).unwrap();
            assert_eq!(a, b);
            assert!(a.t.dot(a.n).abs() < 1e-6 && (a.t.length() - 1.0).abs() < 1e-5);
            assert!(close(a.t.cross(a.b), a.n));
        }
        // A usable tangent is kept.
        let f = Frame::from_normal_tangent_or_fallback(Vec3::Z, Vec3::Y).unwrap();
        assert!(close(f.t, Vec3::Y));
        assert!(Frame::from_normal_tangent_or_fallback(Vec3::ZERO, Vec3::X).is_err());
    }

    #[test]
    fn rotation_turns_tangent_toward_bitangent() {
        let f = Frame::IDENTITY.rotated(FRAC_PI_2);
        assert!(close(f.t, Vec3::Y) && close(f.b, -Vec3::X) && close(f.n, Vec3::Z));
        // A direction's local coordinates rotate the opposite way.
        let v = Vec3::new(0.6, 0.0, 0.8);
        assert!(close(f.to_local(v), rotate_about_normal(v, -FRAC_PI_2)));
    }

    #[test]
    fn orientation_angle_keeps_its_sign() {
        let f = Frame::IDENTITY;
        let a = f.orientation_angle(Vec3::new(1.0, 1.0, 5.0)).unwrap();
        let b = f.orientation_angle(Vec3::new(1.0, -1.0, 5.0)).unwrap();
        assert!((a - PI / 4.0).abs() < 1e-6 && (b + PI / 4.0).abs() < 1e-6);
        // arccos(V'.T) of the normalised projection gives the same magnitude for both.
        let acos = |v: Vec3| Vec3::new(v.x, v.y, 0.0).normalize().x.acos();
        assert!((acos(Vec3::new(1.0, -1.0, 5.0)) - b.abs()).abs() < 1e-6);
        assert!((f.orientation_angle(Vec3::new(-1.0, 0.0, 0.2)).unwrap() - PI).abs() < 1e-6);
        assert_eq!(f.orientation_angle(Vec3::new(0.0, 0.0, 1.0)), None);
        // Measured in the frame's own tangent plane, not the world's.
        let g = Frame::from_normal_tangent(Vec3::X, Vec3::Y).unwrap();
        assert!((g.orientation_angle(Vec3::new(0.4, 0.0, 1.0)).unwrap() - FRAC_PI_2).abs() < 1e-6);
    }
}
