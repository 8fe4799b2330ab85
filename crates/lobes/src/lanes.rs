//! Packets of vectors in structure-of-arrays form, shared by the core's packet code (the
//! environment sampler) and the renderer's (rays, hits, shading): one definition, so that a
//! packet passes from one crate's stage to the other's without conversion.

use glam::Vec3;

/// `N` vectors as three fixed-size component arrays: the lanes of a packet of samples (the
/// renderer's and the environment sampler's). Loops over `0..N` that read and write lanes through
/// [`Lanes3::get`] and [`Lanes3::set`] vectorise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lanes3<const N: usize> {
    pub x: [f32; N],
    pub y: [f32; N],
    pub z: [f32; N],
}

impl<const N: usize> Lanes3<N> {
    pub const ZERO: Lanes3<N> = Lanes3 { x: [0.0; N], y: [0.0; N], z: [0.0; N] };

    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Lanes3<N> {
        Lanes3 { x: [v.x; N], y: [v.y; N], z: [v.z; N] }
    }

    #[inline(always)]
    pub fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    #[inline(always)]
    pub fn set(&mut self, k: usize, v: Vec3) {
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
    }
}
