//! The random numbers lobes uses: PCG32 (O'Neill 2014), reproducible for a seed on every platform.

use rand_core::{Rng as _, SeedableRng};
use rand_pcg::Pcg32;

/// A seeded generator of uniform numbers.
#[derive(Debug, Clone)]
pub struct Rng(Pcg32);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(Pcg32::seed_from_u64(seed))
    }

    /// A uniform `f32` in [0, 1): the top 24 bits of a 32-bit draw, so every value is exact.
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.0.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// A uniform `f64` in [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform_f64(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// A direction uniformly distributed on the upper hemisphere (z >= 0).
    pub fn hemisphere(&mut self) -> glam::Vec3 {
        let z = self.uniform();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * self.uniform();
        glam::Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}
