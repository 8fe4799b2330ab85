//! Chi-square goodness-of-fit testing of direction samplers against their densities.
//!
//! [`chi2_test`] asks whether the directions a sampler draws are distributed as its claimed
//! solid-angle density says:
//!
//! 1. The sphere is cut into a grid of cells in (theta, phi): `theta_res` rings (half above the
//!    horizon, half below, so the horizon is always a ring edge) times `phi_res` sectors. Without a
//!    [`Focus`] the rings are equal-area (uniform in cos theta) and the sectors equal. With one, the
//!    edges sit at quantiles of a mixture of that uniform layout and a von Mises-Fisher lobe around
//!    the focus direction, so that a narrow lobe is split over many cells instead of falling into
//!    one. Where the edges lie never affects the test's validity, only its power.
//! 2. `samples` directions are drawn with a seeded [`Rng`] (in fixed chunks, each with its own
//!    seed, so the histogram does not depend on the thread count) and counted per cell; lost
//!    samples (`None`) are counted in a bin of their own.
//! 3. The density is integrated over every cell with an adaptive tensor Gauss-Legendre rule in
//!    (theta, phi), in `f64` around the `f32` density calls: expected count = samples * integral.
//!    The lost bin expects `samples * (1 - integral over the sphere)`, so a density whose mass
//!    disagrees with how often the sampler loses samples fails too.
//! 4. Bins expecting fewer than [`MIN_EXPECTED`] samples are pooled into one (merged into the
//!    smallest other bin if the pool itself expects too few); the statistic sum (o - e)^2 / e
//!    over the remaining bins is referred to the chi-square distribution with (bins - 1) degrees of
//!    freedom.
//! 5. The test passes when the p-value exceeds [`SIGNIFICANCE`] after Sidak's correction for the
//!    number of tests run together ([`sidak`]). It fails outright, whatever the statistic, when a
//!    sample lands in a cell where the density integrates to (nearly) zero, when a sampled
//!    direction is not a finite unit vector, or when the density is negative or not finite.
//!
//! After Mitsuba 3's `chi2.py` test (Jakob et al.), written from its description.

use crate::rng::Rng;
use glam::Vec3;
use rayon::prelude::*;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt::Write as _;

/// The family-wise significance level.
pub const SIGNIFICANCE: f64 = 0.01;

/// Bins expecting fewer samples than this are pooled.
pub const MIN_EXPECTED: f64 = 5.0;

/// A cell whose expected count is below this, yet holds a sample, fails the test: the sampler put
/// a direction where the density is (nearly) zero.
pub const ZERO_EXPECTED: f64 = 1e-7;

/// Largest angular size (radians) of the pieces a cell is split into before adaptive refinement,
/// so that a lobe narrower than a cell is not missed by the quadrature nodes.
const MAX_PIECE: f64 = 0.1;
/// Absolute tolerance on each cell's integral (a probability).
const CELL_TOL: f64 = 1e-10;
/// Relative tolerance on each cell's integral. An `f32` density is noisy near a sharp peak (one
/// ulp of a cosine near 1 changes cos^n by n 6e-8 relative), so a purely absolute tolerance would
/// refine such a peak to no end. 1e-4 is still far below the counts' statistical error (a cell
/// expecting k samples has a relative standard deviation of 1/sqrt(k) >= 1e-3 for k <= 10^6), and
/// the refined estimate that is kept is typically much better than the tolerance.
const REL_TOL: f64 = 1e-4;
/// Most refinements of one cell (each quarters a piece: 400 density calls).
const MAX_SPLITS: usize = 40;
/// Samples per independently seeded chunk.
const CHUNK: usize = 1 << 14;

/// Where to concentrate the grid's cells: around `dir`, over an angular width `width` (radians,
/// about the standard deviation of the lobe), with a fraction `weight` (at most 0.95) of the edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Focus {
    pub dir: Vec3,
    pub width: f32,
    pub weight: f64,
}

impl Focus {
    /// A focus with three quarters of the edges around `dir`.
    pub fn new(dir: Vec3, width: f32) -> Focus {
        Focus { dir, width, weight: 0.75 }
    }
}

/// What [`chi2_test`] draws and how finely it bins.
#[derive(Debug, Clone, PartialEq)]
pub struct Chi2Config {
    /// Directions drawn.
    pub samples: usize,
    /// Rings over the whole sphere (rounded up to even; half lie above the horizon).
    pub theta_res: usize,
    /// Sectors in phi.
    pub phi_res: usize,
    /// Seed of the generator that draws the sampler's uniform numbers.
    pub seed: u64,
    /// Optional refinement of the grid around a lobe.
    pub focus: Option<Focus>,
}

impl Default for Chi2Config {
    fn default() -> Self {
        Chi2Config { samples: 1_000_000, theta_res: 40, phi_res: 80, seed: 0x5eed_c412, focus: None }
    }
}

impl Chi2Config {
    pub fn new(samples: usize, theta_res: usize, phi_res: usize, seed: u64) -> Chi2Config {
        Chi2Config { samples, theta_res, phi_res, seed, focus: None }
    }

    /// The same configuration with the grid refined around `dir` over `width` radians.
    pub fn with_focus(mut self, dir: Vec3, width: f32) -> Chi2Config {
        self.focus = Some(Focus::new(dir, width));
        self
    }
}

/// The outcome of [`chi2_test`].
#[derive(Debug, Clone)]
pub struct Chi2Result {
    /// P(statistic >= observed) under the chi-square distribution; 0 after an outright failure.
    pub p_value: f64,
    /// `p_value > alpha` and no outright failure.
    pub passed: bool,
    pub statistic: f64,
    /// Degrees of freedom: bins after pooling, minus one.
    pub dof: usize,
    /// The per-test significance level after Sidak's correction.
    pub alpha: f64,
    /// The density integrated over the sphere by the quadrature.
    pub pdf_integral: f64,
    /// Fraction of the samples that were lost (`None`).
    pub lost_fraction: f64,
    /// Samples that were not finite unit vectors.
    pub invalid: usize,
    /// Samples in cells where the density integrates to (nearly) zero.
    pub in_zero_cells: u64,
    /// Quadrature nodes where the density was negative or not finite.
    pub bad_pdf: usize,
    /// Observed and expected counts per grid cell (ring-major), then the lost bin.
    pub observed: Vec<u64>,
    pub expected: Vec<f64>,
    /// A readable account: the summary, then the cells that deviate most.
    pub report: String,
}

/// The per-test level after Sidak's correction: `1 - (1 - alpha)^(1/n)`.
pub fn sidak(alpha: f64, n_tests: usize) -> f64 {
    // -expm1(ln(1 - alpha) / n) keeps precision for large n.
    -((-alpha).ln_1p() / n_tests.max(1) as f64).exp_m1()
}

/// The survival function of the chi-square distribution with `dof` degrees of freedom.
pub fn chi2_sf(statistic: f64, dof: usize) -> f64 {
    if !statistic.is_finite() {
        return 0.0;
    }
    if dof == 0 {
        return if statistic > 0.0 { 0.0 } else { 1.0 };
    }
    ChiSquared::new(dof as f64).expect("dof > 0").sf(statistic.max(0.0))
}

/// The cell layout of a [`Chi2Config`].
#[derive(Debug, Clone)]
pub struct Grid {
    /// Ring edges in theta, ascending from 0 to pi.
    pub theta: Vec<f64>,
    /// Sector edges in phi relative to `phi0`, ascending from -pi to pi.
    pub delta: Vec<f64>,
    pub phi0: f64,
    /// Finds the ring from cos theta (edges ascending, so ring = rings - 1 - index).
    z_lookup: Lookup,
    /// Finds the sector from the pseudo-angle of phi - phi0 + pi (see [`pseudo_angle`]).
    delta_lookup: Lookup,
    /// cos and sin of phi0.
    rot: (f64, f64),
}

/// A cheap strictly increasing function of the angle of (x, y) over [0, 2 pi), with values in
/// [0, 4) (the "diamond angle"): binning by it is binning by the angle, without an atan2.
#[inline]
fn pseudo_angle(x: f64, y: f64) -> f64 {
    if x == 0.0 && y == 0.0 {
        0.0
    } else if y >= 0.0 {
        if x >= 0.0 { y / (x + y) } else { 1.0 - x / (y - x) }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    }
}

/// Finds the interval between ascending edges that holds x, via a table of the intervals at
/// evenly spaced points (then a binary search between two table entries).
#[derive(Debug, Clone)]
struct Lookup {
    edges: Vec<f64>,
    lo: f64,
    scale: f64,
    first: Vec<u32>,
}

impl Lookup {
    fn new(edges: Vec<f64>) -> Lookup {
        let n = edges.len() - 1;
        let slots = 8 * n;
        let (lo, hi) = (edges[0], edges[n]);
        let scale = slots as f64 / (hi - lo);
        let first = (0..=slots).map(|k| edges[1..n].partition_point(|&e| e <= lo + k as f64 / scale) as u32).collect();
        Lookup { edges, lo, scale, first }
    }

    #[inline]
    fn find(&self, x: f64) -> usize {
        let slots = self.first.len() - 1;
        let k = (((x - self.lo) * self.scale) as isize).clamp(0, slots as isize - 1) as usize;
        let (a, b) = (self.first[k] as usize, self.first[k + 1] as usize);
        a + self.edges[a + 1..b + 1].partition_point(|&e| e <= x)
    }
}

impl Grid {
    pub fn new(cfg: &Chi2Config) -> Grid {
        let half = cfg.theta_res.div_ceil(2).max(1);
        let sectors = cfg.phi_res.max(1);
        let focus = cfg.focus.map(|f| {
            let d = f.dir.as_dvec3().normalize();
            let theta_c = d.z.clamp(-1.0, 1.0).acos();
            let phi_c = d.y.atan2(d.x);
            let sigma = (f.width as f64).clamp(1e-3, 2.0);
            // Keep part of the uniform layout, so that every ring and sector has a width.
            (theta_c, phi_c, 1.0 / (sigma * sigma), f.weight.clamp(0.0, 0.95))
        });
        let mut theta = vec![0.0];
        for (lo, hi) in [(0.0, FRAC_PI_2), (FRAC_PI_2, PI)] {
            let uniform = |t: f64| (lo.cos() - t.cos()) / (lo.cos() - hi.cos());
            let edges = match focus {
                None => quantiles(lo, hi, half, uniform, |_| 0.0, 0.0),
                Some((tc, _, kappa, m)) => quantiles(lo, hi, half, uniform, |t| vmf_theta(t, tc, kappa), m),
            };
            theta.extend(edges);
            theta.push(hi);
        }
        let z_lookup = Lookup::new(theta.iter().rev().map(|&t| if t == FRAC_PI_2 { 0.0 } else { t.cos() }).collect());
        let uniform = |d: f64| (d + PI) / TAU;
        let (mut delta, phi0) = match focus {
            None => (quantiles(-PI, PI, sectors, uniform, |_| 0.0, 0.0), 0.0),
            Some((tc, pc, kappa, m)) => {
                // The lobe's spread in phi at its own theta: a von Mises of concentration
                // kappa sin^2(theta_c); a lobe at the pole does not refine phi.
                let k = kappa * tc.sin().powi(2);
                let m = if k > 1e-2 { m } else { 0.0 };
                (quantiles(-PI, PI, sectors, uniform, |d| (k * (d.cos() - 1.0)).exp(), m), pc)
            }
        };
        delta.insert(0, -PI);
        delta.push(PI);
        let n = delta.len() - 1;
        let pseudo = (0..=n)
            .map(|k| match k {
                0 => 0.0,
                k if k == n => 4.0,
                k => pseudo_angle((delta[k] + PI).cos(), (delta[k] + PI).sin()),
            })
            .collect();
        let delta_lookup = Lookup::new(pseudo);
        Grid { theta, delta, phi0, z_lookup, delta_lookup, rot: (phi0.cos(), phi0.sin()) }
    }

    pub fn rings(&self) -> usize {
        self.theta.len() - 1
    }

    pub fn sectors(&self) -> usize {
        self.delta.len() - 1
    }

    pub fn cells(&self) -> usize {
        self.rings() * self.sectors()
    }

    /// The cell holding the unit direction `w` (computed in f64).
    pub fn cell_of(&self, w: glam::DVec3) -> usize {
        let ring = self.rings() - 1 - self.z_lookup.find(w.z);
        // Rotate by -phi0, then by pi: the angle of (x, y) is then phi - phi0 + pi.
        let (c, s) = self.rot;
        let (x, y) = (-(w.x * c + w.y * s), -(w.y * c - w.x * s));
        let sector = self.delta_lookup.find(pseudo_angle(x, y));
        ring * self.sectors() + sector
    }

    /// theta and phi ranges of cell `c`.
    pub fn bounds(&self, c: usize) -> ([f64; 2], [f64; 2]) {
        let (r, s) = (c / self.sectors(), c % self.sectors());
        ([self.theta[r], self.theta[r + 1]], [self.phi0 + self.delta[s], self.phi0 + self.delta[s + 1]])
    }
}

/// The von Mises-Fisher density of concentration kappa around polar angle `tc`, marginalised
/// over phi, as a function of theta (unnormalised, peak about 1).
fn vmf_theta(t: f64, tc: f64, kappa: f64) -> f64 {
    // sin(t) exp(kappa cos t cos tc) I0(kappa sin t sin tc), scaled by exp(-kappa).
    t.sin() * (kappa * ((t - tc).cos() - 1.0)).exp() * bessel_i0e(kappa * t.sin() * tc.sin())
}

/// exp(-x) I0(x) for x >= 0 (Abramowitz & Stegun 9.8.1-9.8.2, error below 2e-7 relative; it only
/// places grid edges).
fn bessel_i0e(x: f64) -> f64 {
    if x <= 3.75 {
        let t = (x / 3.75) * (x / 3.75);
        let i0 = 1.0
            + t * (3.5156229 + t * (3.0899424 + t * (1.2067492 + t * (0.2659732 + t * (0.0360768 + t * 0.0045813)))));
        i0 * (-x).exp()
    } else {
        let t = 3.75 / x;
        let p = 0.39894228
            + t * (0.01328592
                + t * (0.00225319
                    + t * (-0.00157565
                        + t * (0.00916281
                            + t * (-0.02057706 + t * (0.02635537 + t * (-0.01647633 + t * 0.00392377)))))));
        p / x.sqrt()
    }
}

/// The n - 1 interior edges splitting [lo, hi] into n parts of equal mass under the mixture
/// `(1 - m) uniform_cdf + m (normalised bump)`, the bump's cdf tabulated by the trapezoid rule.
fn quantiles(
    lo: f64,
    hi: f64,
    n: usize,
    uniform_cdf: impl Fn(f64) -> f64,
    bump: impl Fn(f64) -> f64,
    m: f64,
) -> Vec<f64> {
    const TABLE: usize = 8192;
    let xs: Vec<f64> = (0..=TABLE).map(|i| lo + (hi - lo) * i as f64 / TABLE as f64).collect();
    let mut bump_cdf = vec![0.0; TABLE + 1];
    if m > 0.0 {
        let b: Vec<f64> = xs.iter().map(|&x| bump(x)).collect();
        for i in 1..=TABLE {
            bump_cdf[i] = bump_cdf[i - 1] + 0.5 * (b[i] + b[i - 1]);
        }
    }
    let total = bump_cdf[TABLE];
    let m = if total > 1e-300 && total.is_finite() { m } else { 0.0 };
    let cdf: Vec<f64> = xs
        .iter()
        .zip(&bump_cdf)
        .map(|(&x, &b)| (1.0 - m) * uniform_cdf(x) + if m > 0.0 { m * b / total } else { 0.0 })
        .collect();
    (1..n)
        .map(|k| {
            let target = k as f64 / n as f64;
            let j = cdf.partition_point(|&c| c < target).clamp(1, TABLE);
            let (c0, c1) = (cdf[j - 1], cdf[j]);
            let t = if c1 > c0 { ((target - c0) / (c1 - c0)).clamp(0.0, 1.0) } else { 0.5 };
            xs[j - 1] + t * (xs[j] - xs[j - 1])
        })
        .collect()
}

/// Gauss-Legendre nodes and weights on [-1, 1], five points (exact to degree 9).
const GL_X: [f64; 5] =
    [-0.906_179_845_938_664, -0.538_469_310_105_683_1, 0.0, 0.538_469_310_105_683_1, 0.906_179_845_938_664];
const GL_W: [f64; 5] = [
    0.236_926_885_056_189_1,
    0.478_628_670_499_366_5,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_5,
    0.236_926_885_056_189_1,
];

/// Integrates a solid-angle density over grid cells.
struct Quadrature<'a, P> {
    pdf: &'a P,
    /// Nodes where the density was negative or not finite (counted as 0).
    bad: usize,
}

impl<P: Fn(Vec3) -> f32> Quadrature<'_, P> {
    #[inline]
    fn eval(&mut self, theta: f64, phi: f64) -> f64 {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        let v = (self.pdf)(Vec3::new((st * cp) as f32, (st * sp) as f32, ct as f32)) as f64;
        if v.is_finite() && v >= 0.0 {
            v * st
        } else {
            self.bad += 1;
            0.0
        }
    }

    /// The 5 x 5 Gauss-Legendre rule on [t0, t1] x [p0, p1] of pdf sin(theta).
    fn rule(&mut self, t: [f64; 2], p: [f64; 2]) -> f64 {
        let (tm, th) = (0.5 * (t[0] + t[1]), 0.5 * (t[1] - t[0]));
        let (pm, ph) = (0.5 * (p[0] + p[1]), 0.5 * (p[1] - p[0]));
        let mut sum = 0.0;
        for i in 0..5 {
            let theta = tm + th * GL_X[i];
            let mut row = 0.0;
            for j in 0..5 {
                row += GL_W[j] * self.eval(theta, pm + ph * GL_X[j]);
            }
            sum += GL_W[i] * row;
        }
        sum * th * ph
    }

    /// A piece [t] x [p] whose integral `whole` is known: its quarters' integrals, their sum and
    /// the error estimate |sum - whole|.
    fn piece(&mut self, t: [f64; 2], p: [f64; 2], whole: f64) -> Piece {
        let (tm, pm) = (0.5 * (t[0] + t[1]), 0.5 * (p[0] + p[1]));
        let quarters =
            [([t[0], tm], [p[0], pm]), ([t[0], tm], [pm, p[1]]), ([tm, t[1]], [p[0], pm]), ([tm, t[1]], [pm, p[1]])];
        let parts = quarters.map(|(a, b)| self.rule(a, b));
        let sum: f64 = parts.iter().sum();
        Piece { quarters, parts, sum, err: (sum - whole).abs() }
    }

    /// The integral over one cell: split into pieces no larger than [`MAX_PIECE`], then the piece
    /// with the largest error estimate is quartered until the errors add up to the tolerance or
    /// the cell's budget of splits is spent.
    fn cell(&mut self, t: [f64; 2], p: [f64; 2]) -> f64 {
        let max_sin = if t[0] <= FRAC_PI_2 && t[1] >= FRAC_PI_2 { 1.0 } else { t[0].sin().max(t[1].sin()) };
        let nt = ((t[1] - t[0]) / MAX_PIECE).ceil().max(1.0) as usize;
        let np = ((p[1] - p[0]) * max_sin / MAX_PIECE).ceil().max(1.0) as usize;
        let mut pieces = Vec::with_capacity(nt * np + 3 * MAX_SPLITS);
        for i in 0..nt {
            let ti = [t[0] + (t[1] - t[0]) * i as f64 / nt as f64, t[0] + (t[1] - t[0]) * (i + 1) as f64 / nt as f64];
            for j in 0..np {
                let pj =
                    [p[0] + (p[1] - p[0]) * j as f64 / np as f64, p[0] + (p[1] - p[0]) * (j + 1) as f64 / np as f64];
                let whole = self.rule(ti, pj);
                pieces.push(self.piece(ti, pj, whole));
            }
        }
        for _ in 0..MAX_SPLITS {
            let (sum, err) = pieces.iter().fold((0.0, 0.0), |(s, e), x| (s + x.sum, e + x.err));
            if err <= CELL_TOL.max(REL_TOL * sum.abs()) {
                break;
            }
            let worst = (0..pieces.len()).max_by(|&a, &b| pieces[a].err.total_cmp(&pieces[b].err)).expect("pieces");
            let w = pieces.swap_remove(worst);
            for k in 0..4 {
                let q = self.piece(w.quarters[k].0, w.quarters[k].1, w.parts[k]);
                pieces.push(q);
            }
        }
        pieces.iter().map(|x| x.sum).sum()
    }
}

/// A piece of a cell under refinement.
struct Piece {
    quarters: [([f64; 2], [f64; 2]); 4],
    parts: [f64; 4],
    sum: f64,
    err: f64,
}

/// The density integrated over every cell of `grid`, and the count of bad density values.
pub fn cell_integrals(pdf: &(impl Fn(Vec3) -> f32 + Sync), grid: &Grid) -> (Vec<f64>, usize) {
    let per_cell: Vec<(f64, usize)> = (0..grid.cells())
        .into_par_iter()
        .map(|c| {
            let mut q = Quadrature { pdf, bad: 0 };
            let (t, p) = grid.bounds(c);
            (q.cell(t, p), q.bad)
        })
        .collect();
    let bad = per_cell.iter().map(|x| x.1).sum();
    (per_cell.into_iter().map(|x| x.0).collect(), bad)
}

/// The density integrated over the sphere on `cfg`'s grid (the same quadrature [`chi2_test`]
/// uses).
pub fn pdf_integral(pdf: impl Fn(Vec3) -> f32 + Sync, cfg: &Chi2Config) -> f64 {
    cell_integrals(&pdf, &Grid::new(cfg)).0.iter().sum()
}

/// The seed of chunk `k` of a run seeded `seed`.
fn chunk_seed(seed: u64, k: usize) -> u64 {
    seed ^ (k as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// The uniform numbers of a run: `cfg.samples` triples, drawn in chunks of [`CHUNK`] with a
/// seeded [`Rng`] each, so they depend on the seed alone.
pub fn uniforms(cfg: &Chi2Config) -> Vec<[f32; 3]> {
    (0..cfg.samples.div_ceil(CHUNK))
        .into_par_iter()
        .flat_map_iter(|k| {
            let mut rng = Rng::new(chunk_seed(cfg.seed, k));
            let n = CHUNK.min(cfg.samples - k * CHUNK);
            (0..n).map(move |_| [rng.uniform(), rng.uniform(), rng.uniform()]).collect::<Vec<_>>()
        })
        .collect()
}

/// Bins drawn directions: per-cell counts, then lost (`None`), then invalid (not a finite unit
/// vector).
fn histogram(samples: &[Option<Vec3>], grid: &Grid) -> Vec<u64> {
    let bins = grid.cells() + 2;
    samples
        .par_iter()
        .fold(
            || vec![0u64; bins],
            |mut h, s| {
                let bin = match s {
                    None => bins - 2,
                    Some(w) => {
                        let w = w.as_dvec3();
                        let len = w.length();
                        if w.is_finite() && (len - 1.0).abs() <= 1e-3 { grid.cell_of(w / len) } else { bins - 1 }
                    }
                };
                h[bin] += 1;
                h
            },
        )
        .reduce(
            || vec![0u64; bins],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        )
}

/// Tests `sample` (uniform numbers to a direction, `None` when lost) against the solid-angle
/// density `pdf`, as one of `n_tests` tests run together (see the module docs).
pub fn chi2_test(
    sample: impl Fn([f32; 3]) -> Option<Vec3> + Sync,
    pdf: impl Fn(Vec3) -> f32 + Sync,
    cfg: &Chi2Config,
    n_tests: usize,
) -> Chi2Result {
    chi2_test_batch(|u| u.par_iter().map(|&u| sample(u)).collect(), pdf, cfg, n_tests)
}

/// As [`chi2_test`] for a sampler that draws a whole batch at once (a GPU): `sample_all` maps the
/// run's [`uniforms`] to one direction (or `None`) each, in order.
pub fn chi2_test_batch(
    sample_all: impl FnOnce(&[[f32; 3]]) -> Vec<Option<Vec3>> + Send,
    pdf: impl Fn(Vec3) -> f32 + Sync,
    cfg: &Chi2Config,
    n_tests: usize,
) -> Chi2Result {
    let grid = Grid::new(cfg);
    let cells = grid.cells();
    let (hist, (integrals, bad_pdf)) = rayon::join(
        || {
            let u = uniforms(cfg);
            let samples = sample_all(&u);
            assert_eq!(samples.len(), u.len(), "chi2_test_batch: one direction per uniform triple");
            histogram(&samples, &grid)
        },
        || cell_integrals(&pdf, &grid),
    );
    let n = cfg.samples as f64;
    let pdf_integral: f64 = integrals.iter().sum();
    let mut expected: Vec<f64> = integrals.iter().map(|p| p * n).collect();
    expected.push(n * (1.0 - pdf_integral).max(0.0));
    let observed: Vec<u64> = hist[..=cells].to_vec();
    let invalid = hist[cells + 1] as usize;
    let lost_fraction = observed[cells] as f64 / n.max(1.0);

    // (Not the lost bin: a density whose quadrature mass rounds to just above 1 while a sampler
    // loses a few samples is within the test's tolerance, and the lost bin's count enters the
    // statistic anyway.)
    let in_zero_cells: u64 = (0..cells).filter(|&c| expected[c] < ZERO_EXPECTED).map(|c| observed[c]).sum();

    // Pool the bins that expect too few samples.
    let mut bins: Vec<(f64, f64, usize)> = Vec::new(); // (observed, expected, bin index)
    let (mut pool_o, mut pool_e, mut pooled) = (0.0, 0.0, 0usize);
    // The bin the pool was merged into, when it expected too few samples to stand alone.
    let mut merged = None;
    for c in 0..=cells {
        let (o, e) = (observed[c] as f64, expected[c]);
        if e >= MIN_EXPECTED {
            bins.push((o, e, c));
        } else {
            pool_o += o;
            pool_e += e;
            pooled += 1;
        }
    }
    if pool_e >= MIN_EXPECTED || bins.is_empty() {
        if pool_e > 0.0 || pool_o > 0.0 {
            bins.push((pool_o, pool_e, usize::MAX));
        }
    } else if let Some(smallest) = bins.iter_mut().min_by(|a, b| a.1.total_cmp(&b.1)) {
        smallest.0 += pool_o;
        smallest.1 += pool_e;
        merged = Some(smallest.2);
    }
    let contribution = |o: f64, e: f64| {
        if e > 0.0 {
            (o - e) * (o - e) / e
        } else if o > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    };
    let statistic: f64 = bins.iter().map(|&(o, e, _)| contribution(o, e)).sum();
    let dof = bins.len().saturating_sub(1);
    let outright = invalid > 0 || in_zero_cells > 0 || bad_pdf > 0;
    let p_value = if outright { 0.0 } else { chi2_sf(statistic, dof) };
    let alpha = sidak(SIGNIFICANCE, n_tests);
    let passed = !outright && p_value > alpha;

    // The report.
    let mut r = String::new();
    let _ = writeln!(
        r,
        "chi2 = {statistic:.1}, dof = {dof}, p = {p_value:.3e} vs alpha = {alpha:.2e} (Sidak over {} tests): {}",
        n_tests.max(1),
        if passed { "passed" } else { "FAILED" }
    );
    let _ = writeln!(
        r,
        "pdf integral {pdf_integral:.7}, lost {lost_fraction:.7} (1 - integral = {:.7}); {} samples, \
         {} x {} cells, {pooled} bins pooled (observed {pool_o}, expected {pool_e:.2})",
        1.0 - pdf_integral,
        cfg.samples,
        grid.rings(),
        grid.sectors()
    );
    if invalid > 0 {
        let _ = writeln!(r, "{invalid} sampled directions were not finite unit vectors");
    }
    if bad_pdf > 0 {
        let _ = writeln!(r, "the pdf was negative or not finite at {bad_pdf} quadrature nodes");
    }
    let describe = |c: usize| {
        if c == cells {
            "lost samples".to_string()
        } else {
            let (t, p) = grid.bounds(c);
            format!(
                "theta [{:6.2}, {:6.2}] phi [{:7.2}, {:7.2}] deg",
                t[0].to_degrees(),
                t[1].to_degrees(),
                p[0].to_degrees(),
                p[1].to_degrees()
            )
        }
    };
    if in_zero_cells > 0 {
        let _ = writeln!(r, "{in_zero_cells} samples where the pdf is 0 (expected count < {ZERO_EXPECTED:e}):");
        for c in (0..cells).filter(|&c| expected[c] < ZERO_EXPECTED && observed[c] > 0).take(8) {
            let _ = writeln!(r, "  {}: observed {}, expected {:.3e}", describe(c), observed[c], expected[c]);
        }
    }
    let mut worst: Vec<&(f64, f64, usize)> = bins.iter().collect();
    worst.sort_by(|a, b| contribution(b.0, b.1).total_cmp(&contribution(a.0, a.1)));
    let _ = writeln!(r, "largest deviations (observed vs expected):");
    for &&(o, e, c) in worst.iter().take(if passed { 3 } else { 10 }) {
        let name = match c {
            usize::MAX => "pooled bins".to_string(),
            c if Some(c) == merged => format!("{} + the pooled bins", describe(c)),
            c => describe(c),
        };
        let _ = writeln!(
            r,
            "  {name}: observed {o}, expected {e:.1} ({:+.2} sigma, (o-e)^2/e = {:.1})",
            (o - e) / e.sqrt(),
            contribution(o, e)
        );
    }
    if !passed {
        // Per-ring sums point at errors in theta (a wrong exponent, a wrong normalisation).
        let _ = writeln!(r, "per ring (observed / expected):");
        for ring in 0..grid.rings() {
            let range = ring * grid.sectors()..(ring + 1) * grid.sectors();
            let (o, e): (u64, f64) = (observed[range.clone()].iter().sum(), expected[range].iter().sum());
            if e > 0.0 || o > 0 {
                let _ = writeln!(
                    r,
                    "  theta [{:6.2}, {:6.2}]: {o} / {e:.1} ({:+.2} sigma)",
                    grid.theta[ring].to_degrees(),
                    grid.theta[ring + 1].to_degrees(),
                    (o as f64 - e) / e.max(1.0).sqrt()
                );
            }
        }
    }

    Chi2Result {
        p_value,
        passed,
        statistic,
        dof,
        alpha,
        pdf_integral,
        lost_fraction,
        invalid,
        in_zero_cells,
        bad_pdf,
        observed,
        expected,
        report: r,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::{cosine_hemisphere, cosine_pdf};
    use std::f32::consts::{FRAC_1_PI, PI as PI32, TAU as TAU32};

    fn uniform_sphere(u: [f32; 3]) -> Vec3 {
        let z = 1.0 - 2.0 * u[0];
        let r = (1.0 - z * z).max(0.0).sqrt();
        let (s, c) = (TAU32 * u[1]).sin_cos();
        Vec3::new(r * c, r * s, z)
    }

    /// A frame's (t, b) for the unit axis `d`.
    fn basis(d: Vec3) -> (Vec3, Vec3) {
        let t = if d.z.abs() < 0.9 { Vec3::Z.cross(d).normalize() } else { Vec3::X.cross(d).normalize() };
        (t, d.cross(t))
    }

    /// Directions of density (n + 1) / (2 pi) max(0, w.d)^n around the unit axis `d`.
    fn phong_lobe(d: Vec3, n: f32, u: [f32; 3]) -> Vec3 {
        let c = (u[0] as f64).powf(1.0 / (n as f64 + 1.0)) as f32;
        let s = (1.0 - c * c).max(0.0).sqrt();
        let (sp, cp) = (TAU32 * u[1]).sin_cos();
        let (t, b) = basis(d);
        (t * (s * cp) + b * (s * sp) + d * c).normalize()
    }

    /// Its density, in f64 (an f32 dot product would make a sharp lobe's values noisy).
    fn phong_lobe_pdf(d: Vec3, n: f32, w: Vec3) -> f32 {
        let c = w.as_dvec3().normalize().dot(d.as_dvec3().normalize());
        if c > 0.0 { ((n as f64 + 1.0) / std::f64::consts::TAU * c.powf(n as f64)) as f32 } else { 0.0 }
    }

    fn cfg() -> Chi2Config {
        Chi2Config::default()
    }

    /// The chi-square runs in this module, for Sidak's correction.
    const TESTS: usize = 14;

    #[test]
    fn sidak_levels() {
        assert!((sidak(0.01, 1) - 0.01).abs() < 1e-15);
        let a = sidak(0.01, 100);
        assert!((1.0 - (1.0 - a).powi(100) - 0.01).abs() < 1e-12, "{a}");
        assert!(a < 0.01 / 100.0 * 1.01 && a > 0.01 / 100.0);
    }

    #[test]
    fn chi2_survival_function_matches_tables() {
        // Upper 1% points: dof 1 -> 6.635, dof 10 -> 23.209, dof 100 -> 135.807.
        for (x, k) in [(6.634_897, 1), (23.209_25, 10), (135.806_7, 100)] {
            let p = chi2_sf(x, k);
            assert!((p - 0.01).abs() < 1e-5, "dof {k}: {p}");
        }
        // Far tail of a large-dof statistic stays positive and tiny.
        let p = chi2_sf(3000.0, 1600);
        assert!(p > 0.0 && p < 1e-50, "{p}");
    }

    #[test]
    fn grid_covers_the_sphere_with_the_horizon_as_an_edge() {
        for focus in [None, Some(Focus::new(Vec3::new(0.6, -0.2, 0.3).normalize(), 0.02))] {
            let g = Grid::new(&Chi2Config { theta_res: 7, phi_res: 9, focus, ..cfg() });
            assert_eq!((g.rings(), g.sectors()), (8, 9));
            assert_eq!(g.theta[0], 0.0);
            assert_eq!(g.theta[4], FRAC_PI_2);
            assert_eq!(g.theta[8], PI);
            assert!(g.theta.windows(2).all(|w| w[0] < w[1]), "{:?}", g.theta);
            assert!(g.delta.windows(2).all(|w| w[0] < w[1]), "{:?}", g.delta);
            // Every direction's cell contains it.
            let mut rng = Rng::new(3);
            for _ in 0..10_000 {
                let w = uniform_sphere([rng.uniform(), rng.uniform(), 0.0]).as_dvec3().normalize();
                let (t, p) = g.bounds(g.cell_of(w));
                let theta = w.z.acos();
                assert!(theta >= t[0] - 1e-12 && theta <= t[1] + 1e-12);
                let phi = w.y.atan2(w.x);
                let inside = (0..3).any(|k| {
                    let q = phi + TAU * (k as f64 - 1.0);
                    q >= p[0] - 1e-12 && q <= p[1] + 1e-12
                });
                assert!(inside, "phi {phi} not in {p:?}");
            }
        }
        // A focused grid puts many more rings near the focus than the uniform one does.
        let d = Vec3::new(1.0, 0.0, 1.0).normalize();
        let g = Grid::new(&cfg().with_focus(d, 0.02));
        let tc = (d.z as f64).acos();
        let near = g.theta.iter().filter(|&&t| (t - tc).abs() < 0.05).count();
        assert!(near >= 8, "{near} edges near the focus: {:?}", g.theta);
    }

    #[test]
    fn quadrature_integrates_smooth_and_narrow_densities() {
        let c = cfg();
        let uniform = pdf_integral(|_| 1.0 / (4.0 * PI32), &c);
        assert!((uniform - 1.0).abs() < 1e-6, "{uniform}");
        let cosine = pdf_integral(cosine_pdf, &c);
        assert!((cosine - 1.0).abs() < 1e-6, "{cosine}");
        // Narrow lobes, with and without a focused grid, including one off any grid axis.
        for (d, n) in [(Vec3::Z, 20_000.0f32), (Vec3::new(0.7, 0.3, 0.2).normalize(), 5_000.0)] {
            for c in [cfg(), cfg().with_focus(d, 1.0 / n.sqrt())] {
                let i = pdf_integral(|w| phong_lobe_pdf(d, n, w), &c);
                assert!((i - 1.0).abs() < 1e-6, "lobe n = {n} around {d}: {i}");
            }
        }
        // The same lobe evaluated in f32 is noisy at 1e-3 relative (n ulp(1)): the quadrature
        // stays within its budget and still close.
        let noisy = |w: Vec3| ((20_001.0 / std::f64::consts::TAU) * (w.z.max(0.0) as f64).powf(20_000.0)) as f32;
        for c in [cfg(), cfg().with_focus(Vec3::Z, 0.007)] {
            let start = std::time::Instant::now();
            let i = pdf_integral(noisy, &c);
            assert!((i - 1.0).abs() < 2e-4, "noisy lobe: {i}");
            assert!(start.elapsed().as_secs_f64() < 10.0, "noisy lobe took {:?}", start.elapsed());
        }
    }

    #[test]
    fn uniform_sphere_sampler_passes() {
        let r = chi2_test(|u| Some(uniform_sphere(u)), |_| 1.0 / (4.0 * PI32), &cfg(), TESTS);
        println!("{}", r.report);
        assert!(r.passed, "{}", r.report);
        assert_eq!(r.lost_fraction, 0.0);
        assert!(r.dof > 3000, "{}", r.dof);
    }

    #[test]
    fn cosine_sampler_passes_against_cos_over_pi() {
        let r = chi2_test(|u| Some(cosine_hemisphere(u[0], u[1])), cosine_pdf, &cfg(), TESTS);
        println!("{}", r.report);
        assert!(r.passed, "{}", r.report);
        assert!((r.pdf_integral - 1.0).abs() < 1e-6, "{}", r.report);
    }

    #[test]
    fn cosine_sampler_fails_against_cos_squared() {
        let pdf = |w: Vec3| if w.z > 0.0 { 1.5 * FRAC_1_PI * w.z * w.z } else { 0.0 };
        assert!((pdf_integral(pdf, &cfg()) - 1.0).abs() < 1e-6);
        let r = chi2_test(|u| Some(cosine_hemisphere(u[0], u[1])), pdf, &cfg(), TESTS);
        println!("{}", r.report);
        assert!(!r.passed && r.p_value < 1e-100, "{}", r.report);
        assert!(r.report.contains("FAILED") && r.report.contains("per ring"), "{}", r.report);
    }

    #[test]
    fn cosine_sampler_fails_against_a_reshaped_pdf() {
        // The right pdf times (1 + 0.1 cos), renormalised: only the shape is wrong.
        let norm = 1.0 + 0.1 * 2.0 / 3.0;
        let pdf = move |w: Vec3| cosine_pdf(w) * (1.0 + 0.1 * w.z) / norm;
        assert!((pdf_integral(pdf, &cfg()) - 1.0).abs() < 1e-6);
        let r = chi2_test(|u| Some(cosine_hemisphere(u[0], u[1])), pdf, &cfg(), 100);
        println!("{}", r.report);
        assert!(!r.passed, "{}", r.report);
    }

    #[test]
    fn lost_samples_count_against_the_pdf_mass() {
        // Half the uniform-sphere samples are lost; the pdf that says so passes...
        let sample = |u| Some(uniform_sphere(u)).filter(|w| w.z > 0.0);
        let honest = |w: Vec3| if w.z > 0.0 { 1.0 / (4.0 * PI32) } else { 0.0 };
        let r = chi2_test(sample, honest, &cfg(), TESTS);
        println!("{}", r.report);
        assert!(r.passed, "{}", r.report);
        assert!((r.lost_fraction - 0.5).abs() < 0.005 && (r.pdf_integral - 0.5).abs() < 1e-6, "{}", r.report);
        // ... one that claims every sample survives (same shape, twice the mass) fails.
        let r = chi2_test(sample, |w| 2.0 * honest(w), &cfg(), TESTS);
        println!("{}", r.report);
        assert!(!r.passed, "{}", r.report);
    }

    #[test]
    fn samples_where_the_pdf_is_zero_fail() {
        // 1% of the cosine samples mirrored below the horizon, the pdf scaled to match the mass.
        let sample = |u: [f32; 3]| {
            let w = cosine_hemisphere(u[0], u[1]);
            Some(if u[2] < 0.01 { Vec3::new(w.x, w.y, -w.z) } else { w })
        };
        let r = chi2_test(sample, |w| 0.99 * cosine_pdf(w), &cfg(), TESTS);
        println!("{}", r.report);
        assert!(!r.passed && r.in_zero_cells > 5000, "{}", r.report);
        assert!(r.report.contains("where the pdf is 0"), "{}", r.report);
    }

    #[test]
    fn invalid_directions_fail() {
        let sample =
            |u: [f32; 3]| Some(if u[2] < 1e-4 { Vec3::splat(f32::NAN) } else { cosine_hemisphere(u[0], u[1]) });
        let r = chi2_test(sample, cosine_pdf, &cfg(), TESTS);
        println!("{}", r.report);
        assert!(!r.passed && r.invalid > 0, "{}", r.report);
    }

    #[test]
    fn narrow_lobe_passes_and_a_slightly_wrong_exponent_fails() {
        let d = Vec3::new(-0.6, 0.3, 0.5).normalize();
        let n = 2000.0f32;
        let c = Chi2Config { theta_res: 40, phi_res: 80, ..cfg() }.with_focus(d, 1.0 / n.sqrt());
        let r = chi2_test(|u| Some(phong_lobe(d, n, u)), |w| phong_lobe_pdf(d, n, w), &c, TESTS);
        println!("{}", r.report);
        assert!(r.passed, "{}", r.report);
        assert!(r.dof > 500, "the focused grid spreads the lobe over many cells: {}", r.report);
        let r = chi2_test(|u| Some(phong_lobe(d, n, u)), |w| phong_lobe_pdf(d, 1.05 * n, w), &c, TESTS);
        println!("{}", r.report);
        assert!(!r.passed, "{}", r.report);
    }

    #[test]
    fn results_are_reproducible_for_a_seed() {
        let c = Chi2Config { samples: 100_000, ..cfg() };
        let a = chi2_test(|u| Some(cosine_hemisphere(u[0], u[1])), cosine_pdf, &c, TESTS);
        let b = chi2_test(|u| Some(cosine_hemisphere(u[0], u[1])), cosine_pdf, &c, TESTS);
        assert_eq!(a.observed, b.observed);
        assert_eq!(a.statistic.to_bits(), b.statistic.to_bits());
        let c2 = Chi2Config { seed: c.seed + 1, ..c };
        let d = chi2_test(|u| Some(cosine_hemisphere(u[0], u[1])), cosine_pdf, &c2, TESTS);
        assert_ne!(a.observed, d.observed);
    }
}
