//! The uniform numbers a render's samples draw.
//!
//! | `sampler` | what sample `i` of a pixel draws |
//! | --- | --- |
//! | `"sobol"` (the default) | Owen-scrambled Sobol' points, one independently shuffled and scrambled pair of dimensions per use (below) |
//! | `"independent"` | independent PCG32 numbers, one generator per pixel ([`Rng`]; the GPU: one 32-bit PCG per sample), as Mitsuba 3's `independent` sampler draws |
//!
//! Both give every pixel the same expected value; they differ in the noise. A pixel's estimate is
//! a sum of low-dimensional integrals (the pixel's area, and at each vertex the environment's, the
//! material's and each light's sample), and Sobol' points stratify each of them: the first `2^m`
//! samples of a pixel place exactly one point in every dyadic box of area `2^-m` of each pair of
//! dimensions (a (0, m, 2)-net). At 64 samples, with the environment sampled by luminance, that
//! lowered the RMSE of the path race's image from 0.0166 to 0.0120 against the same reference,
//! and the sphere race's from 0.140 to 0.113 (the README's race table has today's figures), at
//! about the same cost per sample.
//!
//! # The Sobol' sampler
//! A path's numbers come in groups ([`group`]): the film's pair, and at each vertex the
//! environment's pair, the material's pair (its direction), the material's strategy number, the
//! Russian roulette number and one pair per light. Group `g` of pixel `p` is the first two
//! dimensions of the Sobol' sequence (the van der Corput sequence and the one the polynomial
//! `x + 1` generates) with a seed of its own, hashed from the pixel's and `g`: the sample index is
//! shuffled by a nested uniform permutation, and each of the two coordinates then Owen-scrambled,
//! both with the hash-based scramble of Burley 2020 ("Practical Hash-based Owen Scrambling", JCGT
//! 9(4)), with the multipliers Vegdahl 2021 tuned for it ("Building a Better LK Hash"). Padding the
//! groups this way (pbrt-v4's `PaddedSobolSampler` does the same) keeps each pair as well
//! stratified as the sequence's first two dimensions are, and the groups independent of each
//! other. The shuffle maps the indices below `2^m` onto an aligned block of `2^m` indices, so
//! every power-of-two prefix of a pixel's samples is a (0, m, 2)-net in every group.
//!
//! The GPU renderer draws the same points (`shaders/render/sampler.glsl`, the same functions, tied
//! bit for bit by `crates/lobes-gpu/tests/sampler.rs`), with its group seeds hashed in 32 bits.
//!
//! Written here rather than taken from the `sobol_burley` crate, which implements the same
//! construction: its functions compute one number per call, with a loop whose length depends on
//! the index, and the packet tracer needs a group's numbers for its 16 lanes in one loop that the
//! compiler vectorises (and the shader needs the construction in GLSL).

// Lane loops index several arrays by the lane number: that is the form the vectoriser reads best.
#![allow(clippy::needless_range_loop)]

use lobes::rng::{MAX_LANE_DRAWS, Rng, to_unit};

/// How a render draws its samples' numbers (scene files' `[render] sampler`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sampler {
    #[default]
    Sobol,
    Independent,
}

impl Sampler {
    /// The scene file's names, the default first.
    pub const NAMES: [&'static str; 2] = ["sobol", "independent"];

    /// The sampler of scene-file name `name`, if it is one of [`Sampler::NAMES`].
    pub fn from_name(name: &str) -> Option<Sampler> {
        match name {
            "sobol" => Some(Sampler::Sobol),
            "independent" => Some(Sampler::Independent),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Sampler::Sobol => "sobol",
            Sampler::Independent => "independent",
        }
    }
}

/// What a vertex draws a group for ([`group`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Use {
    /// The environment's sample (a pair).
    Environment,
    /// The material sample's direction (a pair).
    Material,
    /// The material sample's strategy (one number).
    Strategy,
    /// Russian roulette (one number).
    Roulette,
    /// Light `l`'s sample (a pair).
    Light(usize),
}

/// The film's group.
pub const FILM: u32 = 0;

/// The group of `what` at vertex `depth` (1 for the camera ray's hit) of a scene with `lights`
/// lights: groups are numbered vertex after vertex, after the film's. (Wrapping: group numbers are
/// only hashed, and a scene's vertices and lights are far too few for them to wrap.)
#[inline(always)]
pub fn group(depth: u32, lights: usize, what: Use) -> u32 {
    let slot = match what {
        Use::Environment => 0,
        Use::Material => 1,
        Use::Strategy => 2,
        Use::Roulette => 3,
        Use::Light(l) => 4 + l as u32,
    };
    let per_vertex = 4u32.wrapping_add(lights as u32);
    1u32.wrapping_add(depth.wrapping_sub(1).wrapping_mul(per_vertex)).wrapping_add(slot)
}

/// One pixel's numbers.
#[derive(Debug, Clone)]
pub enum PixelSampler {
    /// One generator, drawn in order: a packet's lanes one after another.
    Independent(Rng),
    /// Owen-scrambled Sobol' points: any sample's numbers computed from its index alone.
    Sobol(SobolPixel),
}

impl PixelSampler {
    /// The numbers of pixel `seed` (the render's seed hashed with the pixel's index).
    pub fn new(sampler: Sampler, seed: u64) -> PixelSampler {
        match sampler {
            Sampler::Independent => PixelSampler::Independent(Rng::new(seed)),
            Sampler::Sobol => PixelSampler::Sobol(SobolPixel { seed }),
        }
    }

    /// The numbers of samples `first .. first + N` (`n` of them real) before their first vertex
    /// is shaded, seven per lane: the film's pair, then the first vertex's environment pair and
    /// material pair and strategy (the first vertex plays no roulette). The independent sampler
    /// draws them lane after lane.
    #[inline(always)]
    pub fn camera<const N: usize>(&mut self, first: u32, n: usize, lights: usize) -> [[f32; N]; 7] {
        match self {
            PixelSampler::Independent(rng) => rng.uniform_lanes(n),
            PixelSampler::Sobol(s) => {
                let [fx, fy] = s.pair(FILM, first);
                let [e0, e1, m0, m1, strategy, _] = s.vertex(first, 1, lights, false);
                [fx, fy, e0, e1, m0, m1, strategy]
            }
        }
    }

    /// Vertex `depth`'s six numbers per lane of samples `first .. first + N` (`n` of them real):
    /// the environment's pair, the material's pair and strategy, the roulette number.
    #[inline(always)]
    pub fn vertex<const N: usize>(&mut self, first: u32, n: usize, depth: u32, lights: usize) -> [[f32; N]; 6] {
        match self {
            PixelSampler::Independent(rng) => rng.uniform_lanes(n),
            PixelSampler::Sobol(s) => s.vertex(first, depth, lights, true),
        }
    }

    /// The pairs of vertex `depth`'s light samples for the lanes of `shaded` (samples `first ..`,
    /// `n` lanes real): [`LightNumbers::light`] gives light `l`'s. The independent sampler draws
    /// two numbers per light for each shaded lane, lane after lane, at most [`MAX_LANE_DRAWS`] in
    /// all (the caller's limit).
    #[inline(always)]
    pub fn lights<const N: usize>(
        &mut self,
        first: u32,
        n: usize,
        depth: u32,
        lights: usize,
        shaded: &[bool; N],
    ) -> LightNumbers<N> {
        match self {
            PixelSampler::Independent(rng) => {
                let mut start = [0usize; N];
                let mut count = 0;
                for k in 0..n.min(N) {
                    start[k] = count * 2 * lights;
                    count += shaded[k] as usize;
                }
                LightNumbers::Run { start, draws: rng.uniform_run(count * 2 * lights) }
            }
            PixelSampler::Sobol(s) => LightNumbers::Sobol { pixel: *s, first, depth, lights },
        }
    }

    /// Light `l`'s pair at vertex `depth` for sample `index`, for the lane-by-lane light sampling:
    /// the independent sampler's next two numbers.
    #[inline]
    pub fn light_pair(&mut self, index: u32, depth: u32, lights: usize, l: usize) -> [f32; 2] {
        match self {
            PixelSampler::Independent(rng) => [rng.uniform(), rng.uniform()],
            PixelSampler::Sobol(s) => s.pair_at(group(depth, lights, Use::Light(l)), index),
        }
    }
}

/// A vertex's light-sample pairs ([`PixelSampler::lights`]).
// The run's draws are large beside the Sobol' variant's seed, but a `LightNumbers` lives on the
// stack for one vertex's light stage and is never stored: boxing it would only add an allocation.
#[allow(clippy::large_enum_variant)]
pub enum LightNumbers<const N: usize> {
    /// The independent sampler's run: lane k's pair for light l is `draws[start[k] + 2 l ..]`.
    Run {
        start: [usize; N],
        draws: [f32; MAX_LANE_DRAWS],
    },
    Sobol {
        pixel: SobolPixel,
        first: u32,
        depth: u32,
        lights: usize,
    },
}

impl<const N: usize> LightNumbers<N> {
    /// Light `l`'s pair per lane (zeros in lanes that drew none).
    #[inline(always)]
    pub fn light(&self, l: usize) -> [[f32; N]; 2] {
        match self {
            LightNumbers::Run { start, draws } => {
                let mut u = [[0.0f32; N]; 2];
                for k in 0..N {
                    let j = start[k] + 2 * l;
                    u[0][k] = draws.get(j).copied().unwrap_or(0.0);
                    u[1][k] = draws.get(j + 1).copied().unwrap_or(0.0);
                }
                u
            }
            LightNumbers::Sobol { pixel, first, depth, lights } => {
                pixel.pair(group(*depth, *lights, Use::Light(l)), *first)
            }
        }
    }
}

/// A pixel's Owen-scrambled Sobol' points ([`PixelSampler::Sobol`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SobolPixel {
    pub seed: u64,
}

/// The Sobol' sequence's second dimension at index `i`, bit-reversed (its most significant digit
/// in bit 0). Its generator matrix is Pascal's triangle mod 2: index bit `j` adds (by XOR) digit
/// `d` when C(j, d) is odd, which by Lucas' theorem is when the bits of `d` are a subset of those
/// of `j`. So digit `d` is the XOR of the index bits `j` whose positions contain `d`'s, a
/// superset sum over the 5-bit positions, taken one position bit at a time: five shift-and-XOR
/// steps instead of a loop over the 32 index bits (the test `the_unscrambled_sequence_is_sobols`
/// checks it against the matrix's columns).
#[inline(always)]
fn sobol_second_reversed(i: u32) -> u32 {
    let mut y = i;
    y ^= (y >> 1) & 0x5555_5555;
    y ^= (y >> 2) & 0x3333_3333;
    y ^= (y >> 4) & 0x0f0f_0f0f;
    y ^= (y >> 8) & 0x00ff_00ff;
    y ^= (y >> 16) & 0x0000_ffff;
    y
}

/// The hash-based nested uniform scramble of a bit-reversed 32-bit value (Burley 2020, with
/// Vegdahl 2021's multipliers): each bit of the result is its bit flipped by a hash of the seed
/// and the bits below it, which in reversed order are the more significant digits.
#[inline(always)]
fn scramble_reversed(x: u32, seed: u32) -> u32 {
    let mut x = x ^ x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// SplitMix64's finaliser, a bijective 64-bit mix (the pixels' seeds, `render.rs`, and the
/// groups' here).
#[inline(always)]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Group seeds: the index shuffle's and the two coordinates' scrambles.
#[derive(Clone, Copy)]
struct Seeds {
    shuffle: u32,
    x: u32,
    y: u32,
}

/// Sample `index`'s shuffled index, a nested uniform permutation seeded with `seed`.
#[inline(always)]
fn shuffle(index: u32, seed: u32) -> u32 {
    scramble_reversed(index.reverse_bits(), seed).reverse_bits()
}

/// Sample `index`'s point of a group with `seeds`, as 32-bit fractions.
#[inline(always)]
fn point(index: u32, seeds: Seeds) -> [u32; 2] {
    let shuffled = shuffle(index, seeds.shuffle);
    // The van der Corput coordinate is the shuffled index reversed, so its reversed form, which the
    // scramble takes, is the shuffled index itself.
    [
        scramble_reversed(shuffled, seeds.x).reverse_bits(),
        scramble_reversed(sobol_second_reversed(shuffled), seeds.y).reverse_bits(),
    ]
}

/// Sample `index`'s point of a group whose index shuffle and two scrambles are seeded with
/// `seeds`: what the GPU's `point` (`shaders/render/sampler.glsl`) must give for the same seeds.
pub fn point_with_seeds(index: u32, [shuffle, x, y]: [u32; 3]) -> [f32; 2] {
    point(index, Seeds { shuffle, x, y }).map(to_unit)
}

impl SobolPixel {
    #[inline(always)]
    fn seeds(&self, group: u32) -> Seeds {
        let h = mix64(self.seed ^ (group as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        Seeds { shuffle: h as u32, x: (h >> 32) as u32, y: mix64(h) as u32 }
    }

    /// Group `group`'s pair for samples `first .. first + N`.
    #[inline(always)]
    pub fn pair<const N: usize>(&self, group: u32, first: u32) -> [[f32; N]; 2] {
        let seeds = self.seeds(group);
        let mut u = [[0.0f32; N]; 2];
        for k in 0..N {
            let [x, y] = point(first.wrapping_add(k as u32), seeds);
            (u[0][k], u[1][k]) = (to_unit(x), to_unit(y));
        }
        u
    }

    /// Group `group`'s number (the pair's first coordinate) for samples `first .. first + N`.
    #[inline(always)]
    pub fn single<const N: usize>(&self, group: u32, first: u32) -> [f32; N] {
        let seeds = self.seeds(group);
        std::array::from_fn(|k| {
            let shuffled = shuffle(first.wrapping_add(k as u32), seeds.shuffle);
            to_unit(scramble_reversed(shuffled, seeds.x).reverse_bits())
        })
    }

    /// Group `group`'s pair for sample `index`: what [`SobolPixel::pair`] gives in its lane.
    #[inline]
    pub fn pair_at(&self, group: u32, index: u32) -> [f32; 2] {
        point(index, self.seeds(group)).map(to_unit)
    }

    /// Vertex `depth`'s numbers for samples `first .. first + N`: the environment's pair, the
    /// material's pair and strategy, and (if `roulette`) the roulette number, else 0.
    #[inline(always)]
    fn vertex<const N: usize>(&self, first: u32, depth: u32, lights: usize, roulette: bool) -> [[f32; N]; 6] {
        let [e0, e1] = self.pair(group(depth, lights, Use::Environment), first);
        let [m0, m1] = self.pair(group(depth, lights, Use::Material), first);
        let strategy = self.single(group(depth, lights, Use::Strategy), first);
        let r = if roulette { self.single(group(depth, lights, Use::Roulette), first) } else { [0.0; N] };
        [e0, e1, m0, m1, strategy, r]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether `points` (2^m of them, as 32-bit fractions) put exactly one point in every dyadic
    /// box of area 2^-m: 2^a by 2^(m - a) cells for every a.
    fn is_net(points: &[[u32; 2]], m: u32) -> bool {
        (0..=m).all(|a| {
            let mut seen = vec![false; 1 << m];
            points.iter().all(|&[x, y]| {
                let cell = (((x as u64) >> (32 - a)) << (m - a)) | ((y as u64) >> (32 - (m - a)));
                !std::mem::replace(&mut seen[cell as usize], true)
            })
        })
    }

    #[test]
    fn every_power_of_two_prefix_of_every_group_is_a_net() {
        for seed in [0u64, 1, 0xdead_beef, u64::MAX] {
            let pixel = SobolPixel { seed };
            for g in [FILM, 1, 2, 7, 1000] {
                let seeds = pixel.seeds(g);
                let points: Vec<[u32; 2]> = (0..1024).map(|i| point(i, seeds)).collect();
                for m in 0..=10 {
                    assert!(is_net(&points[..1 << m], m), "seed {seed} group {g}: the first 2^{m} points");
                }
            }
        }
    }

    #[test]
    fn the_net_test_catches_points_that_are_not_one() {
        // Independent numbers are almost never a net of 64 points: the test can fail.
        let mut rng = Rng::new(3);
        let points: Vec<[u32; 2]> =
            (0..64).map(|_| [(rng.uniform() * 4294967296.0) as u32, (rng.uniform() * 4294967296.0) as u32]).collect();
        assert!(!is_net(&points, 6));
        // Nor is the unshuffled sequence with both coordinates equal.
        let diagonal: Vec<[u32; 2]> = (0..64u32).map(|i| [i.reverse_bits(), i.reverse_bits()]).collect();
        assert!(!is_net(&diagonal, 6));
    }

    #[test]
    fn the_unscrambled_sequence_is_sobols() {
        // The second dimension's first points before any scramble, worked by hand from the
        // columns of Pascal's triangle mod 2 (1/2 = 0.1b, 3/4 = 0.11b, 5/8 = 0.101b for indices 1,
        // 2 and 4, and their XORs).
        let y: Vec<f64> = (0..8u32).map(|i| sobol_second_reversed(i).reverse_bits() as f64 / 4294967296.0).collect();
        assert_eq!(y, [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875]);
        // Against the generator matrix itself: column j (what index bit j adds, most significant
        // digit first) is row j of Pascal's triangle mod 2, each row the one before it XOR itself
        // shifted by one digit.
        let mut columns = [0u32; 32];
        columns[0] = 1 << 31;
        for j in 1..32 {
            columns[j] = columns[j - 1] ^ (columns[j - 1] >> 1);
        }
        let mut rng = lobes::rng::Rng::new(3);
        let indices =
            (0..4096u32).chain((0..4096).map(|_| (rng.uniform_f64() * 4294967296.0) as u32)).chain([u32::MAX, 1 << 31]);
        for i in indices {
            let by_columns = (0..32).filter(|j| (i >> j) & 1 == 1).fold(0u32, |y, j| y ^ columns[j]);
            assert_eq!(sobol_second_reversed(i), by_columns.reverse_bits(), "index {i:#x}");
        }
    }

    #[test]
    fn lanes_and_single_samples_agree() {
        let pixel = SobolPixel { seed: 42 };
        for first in [0u32, 16, 48, 1 << 20] {
            let lanes = pixel.pair::<16>(5, first);
            let single = pixel.single::<16>(5, first);
            for k in 0..16 {
                let at = pixel.pair_at(5, first + k as u32);
                assert_eq!([lanes[0][k], lanes[1][k]], at);
                assert_eq!(single[k], at[0]);
            }
        }
    }

    #[test]
    fn groups_and_pixels_are_uncorrelated() {
        // Over many pixels, the product of two groups' first coordinates (or of one group's in two
        // pixels) averages 1/4, as for independent uniforms: E = 1/4, sd of the mean
        // sqrt(7/144 / n).
        let n = 20_000u64;
        let (mut groups, mut pixels) = (0.0f64, 0.0f64);
        for p in 0..n {
            let (a, b) = (SobolPixel { seed: p }, SobolPixel { seed: p + n });
            for i in 0..4 {
                groups += (a.pair_at(1, i)[0] * a.pair_at(2, i)[0]) as f64;
                pixels += (a.pair_at(1, i)[1] * b.pair_at(1, i)[1]) as f64;
            }
        }
        let sd = (7.0 / 144.0 / (4 * n) as f64).sqrt();
        for (what, sum) in [("groups", groups), ("pixels", pixels)] {
            let mean = sum / (4 * n) as f64;
            assert!((mean - 0.25).abs() < 5.0 * sd, "{what}: mean product {mean}");
        }
    }

    #[test]
    fn groups_are_numbered_without_overlap() {
        let lights = 3;
        let mut seen = std::collections::HashSet::new();
        assert!(seen.insert(FILM));
        for depth in 1..6 {
            for what in [Use::Environment, Use::Material, Use::Strategy, Use::Roulette]
                .into_iter()
                .chain((0..lights).map(Use::Light))
            {
                assert!(seen.insert(group(depth, lights, what)), "depth {depth} {what:?}");
            }
        }
    }
}
