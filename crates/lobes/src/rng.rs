//! The random numbers lobes uses: PCG32 (O'Neill 2014), reproducible for a seed on every platform.
//!
//! [`Rng::uniform_lanes`] draws a packet's numbers at once: PCG32's state is a linear
//! congruential generator, `s' = a s + c (mod 2^64)`, so the state `j` steps ahead is
//! `a^j s + c (1 + a + ... + a^(j-1))` (Brown 1994, "Random number generation with arbitrary
//! strides"), and every draw of the packet is computed from the current state independently of
//! the others, in vector registers, instead of one step after another.

use rand_core::{Rng as _, SeedableRng};
use rand_pcg::Pcg32;

/// PCG32's multiplier (rand_pcg's `Lcg64Xsh32`).
const MULTIPLIER: u64 = 6364136223846793005;

/// Most draws [`Rng::uniform_lanes`] makes at once.
pub const MAX_LANE_DRAWS: usize = 128;

/// `JUMP[j] = (a^j, 1 + a + ... + a^(j-1))` mod 2^64 for j = 0..=MAX_LANE_DRAWS: the state j
/// steps ahead of `s` is `JUMP[j].0 s + JUMP[j].1 c` for increment `c`.
const JUMP: [(u64, u64); MAX_LANE_DRAWS + 1] = {
    let mut t = [(1u64, 0u64); MAX_LANE_DRAWS + 1];
    let mut j = 1;
    while j <= MAX_LANE_DRAWS {
        t[j] = (t[j - 1].0.wrapping_mul(MULTIPLIER), t[j - 1].1.wrapping_mul(MULTIPLIER).wrapping_add(1));
        j += 1;
    }
    t
};

/// PCG32's output function (XSH RR) of a state.
#[inline(always)]
fn output(state: u64) -> u32 {
    let rot = (state >> 59) as u32;
    let xsh = (((state >> 18) ^ state) >> 27) as u32;
    xsh.rotate_right(rot)
}

/// A uniform `f32` in [0, 1) from a 32-bit draw (see [`Rng::uniform`]): its top 24 bits, so
/// every value is exact (the renderer's Sobol' points use it too).
#[inline(always)]
pub fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// A seeded generator of uniform numbers.
#[derive(Debug, Clone)]
pub struct Rng(Pcg32);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(Pcg32::seed_from_u64(seed))
    }

    /// Independent stream `k` of `seed`: work split into streams draws the same numbers whatever
    /// the thread count (albedo estimates, `sampling::draw`, Python's per-direction samples).
    pub fn stream(seed: u64, k: u64) -> Rng {
        Rng::new(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(k))
    }

    /// A uniform `f32` in [0, 1): the top 24 bits of a 32-bit draw, so every value is exact.
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        to_unit(self.0.next_u32())
    }

    /// The next `count` (at most [`MAX_LANE_DRAWS`]) uniform numbers, computed at once: exactly
    /// what `count` calls of [`Rng::uniform`] would give (entries from `count` on were not
    /// drawn), and the generator left where they would leave it.
    #[inline(always)]
    pub fn uniform_run(&mut self, count: usize) -> [f32; MAX_LANE_DRAWS] {
        let count = count.min(MAX_LANE_DRAWS);
        let (state, stream) = (self.0.state(), self.0.stream());
        let increment = (stream << 1) | 1;
        let mut out = [0.0f32; MAX_LANE_DRAWS];
        for (j, x) in out.iter_mut().enumerate() {
            let (a, g) = JUMP[j];
            *x = to_unit(output(a.wrapping_mul(state).wrapping_add(g.wrapping_mul(increment))));
        }
        let (a, g) = JUMP[count];
        self.0 = Pcg32::from_state(a.wrapping_mul(state).wrapping_add(g.wrapping_mul(increment)), stream);
        out
    }

    /// `D` uniform numbers for each of the first `n` (at most `N`) lanes, as `D` arrays of `N`:
    /// lane k's numbers are draws `k D .. k D + D`, so this gives exactly what `n D` calls of
    /// [`Rng::uniform`] would, and leaves the generator where they would. Lanes from `n` on hold
    /// numbers that were not drawn (and do not count). `N D` may be at most [`MAX_LANE_DRAWS`].
    #[inline(always)]
    pub fn uniform_lanes<const N: usize, const D: usize>(&mut self, n: usize) -> [[f32; N]; D] {
        const { assert!(N * D <= MAX_LANE_DRAWS, "uniform_lanes draws at most MAX_LANE_DRAWS numbers") };
        let flat = self.uniform_run(n.min(N) * D);
        let mut u = [[0.0f32; N]; D];
        for k in 0..N {
            for (d, ud) in u.iter_mut().enumerate() {
                ud[k] = flat[k * D + d];
            }
        }
        u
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The packet draws are the sequential draws, lane after lane, for full and partial packets,
    /// and the generator continues where the sequential one does.
    #[test]
    fn uniform_lanes_matches_sequential_draws() {
        for seed in [0u64, 1, 42, 0xDEAD_BEEF_1234_5678, u64::MAX] {
            for n in [0usize, 1, 5, 15, 16] {
                let (mut a, mut b) = (Rng::new(seed), Rng::new(seed));
                a.uniform();
                b.uniform();
                let u = a.uniform_lanes::<16, 7>(n);
                for k in 0..n {
                    for ud in &u {
                        assert_eq!(ud[k], b.uniform(), "seed {seed}, n {n}, lane {k}");
                    }
                }
                for _ in 0..10 {
                    assert_eq!(a.uniform(), b.uniform(), "seed {seed}, n {n}: the generators diverge after the packet");
                }
            }
        }
    }

    /// A run of draws is the sequential draws, and the generator continues after them.
    #[test]
    fn uniform_run_matches_sequential_draws() {
        for count in [0usize, 1, 31, MAX_LANE_DRAWS] {
            let (mut a, mut b) = (Rng::new(9), Rng::new(9));
            let run = a.uniform_run(count);
            for (j, x) in run.iter().take(count).enumerate() {
                assert_eq!(*x, b.uniform(), "count {count}, draw {j}");
            }
            assert_eq!(a.uniform(), b.uniform(), "count {count}: the generators diverge after the run");
        }
    }

    /// The jump table's last entry is the step applied MAX_LANE_DRAWS times.
    #[test]
    fn jump_table_composes_steps() {
        let (state, c) = (0x1234_5678_9ABC_DEF0u64, 0x0F0F_0F0F_0F0F_0F0Fu64 | 1);
        let mut s = state;
        for _ in 0..MAX_LANE_DRAWS {
            s = s.wrapping_mul(MULTIPLIER).wrapping_add(c);
        }
        let (a, g) = JUMP[MAX_LANE_DRAWS];
        assert_eq!(a.wrapping_mul(state).wrapping_add(g.wrapping_mul(c)), s);
    }
}
