//! Fitting a model to any material: measured data, a samples file, or another model.
//!
//! A fit is three pieces: [`FitData`] (direction pairs and the data's f there), a [`Space`] (the
//! model's free parameters, bounds and coordinates) and a [`Loss`]. [`fit`] minimises the loss by
//! bounded Levenberg-Marquardt ([`lm`]) from several starts and keeps the best. Every residual
//! evaluation goes through the batch SIMD evaluator ([`crate::batch::eval_batch`]).
//!
//! Derivatives ([`jacobian`]): Lafortune's from its lobes' analytic derivatives, every other
//! model's by central differences in the space's coordinates. Forward-mode dual numbers would
//! need every model written over a generic number type; the models are written over `f32` lanes
//! so that one source serves the SIMD batch path, the renderer and the GLSL cross-check. Either
//! way the Jacobian's structure is used: an RGB component of a parameter changes only its own
//! channel of f, so `J^T J` is assembled from per-channel blocks.
//!
//! The method, its losses and the measured results are described in `docs/fitting.md`.

pub mod albedo;
pub mod data;
mod jacobian;
pub mod lm;
pub mod space;

pub use albedo::{AlbedoData, DEFAULT_ALBEDO_WEIGHT};
pub use data::FitData;
pub use space::{Space, SpaceOptions};

use crate::batch::{Elementwise, SoaMut, SoaVec, dot, eval_batch, zip_map};
use crate::material::Material;
use crate::math;
use crate::rng::Rng;
use glam::Vec3;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde_json::Value;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// What a fit minimises: the RMS over all pairs and channels of `T(f_fit) - T(f_data)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Loss {
    /// `T = (f cos_i)^(1/3)`: Fores, Ferwerda & Gu 2012 found the cube-root metric the closest to
    /// perceived differences.
    Cbrt,
    /// `T = f cos_i`: the cosine-weighted RMS of Ngan, Durand & Matusik 2005.
    Ngan,
    /// `T = ln(1 + f cos_i)`: Low, Kronander, Ynnerman & Unger 2012.
    Log,
    /// `T = f`: plain least squares on the BRDF value, dominated by the specular peak.
    L2,
}

impl Loss {
    pub const ALL: [Loss; 4] = [Loss::Cbrt, Loss::Ngan, Loss::Log, Loss::L2];

    pub fn name(self) -> &'static str {
        match self {
            Loss::Cbrt => "cbrt",
            Loss::Ngan => "ngan",
            Loss::Log => "log",
            Loss::L2 => "l2",
        }
    }

    /// What it is, with its citation.
    pub fn description(self) -> &'static str {
        match self {
            Loss::Cbrt => "RMS of (f cos_i)^(1/3), Fores, Ferwerda & Gu 2012",
            Loss::Ngan => "cosine-weighted RMS of f, Ngan, Durand & Matusik 2005",
            Loss::Log => "RMS of ln(1 + f cos_i), Low et al. 2012",
            Loss::L2 => "RMS of f",
        }
    }

    pub fn parse(s: &str) -> Result<Loss, String> {
        Loss::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| format!("unknown loss {s:?}; losses: {}", Loss::ALL.map(Loss::name).join(", ")))
    }

    /// `out[k] = T(f[k], cos[k]) - t[k]` (with `t` zero: the compressed values themselves),
    /// through [`zip_map`] so that the pass vectorises.
    fn residuals(self, f: &mut [f32], cos: &[f32], t: &[f32]) {
        match self {
            Loss::Cbrt => zip_map(Compress::<0>, f, cos, t),
            Loss::Ngan => zip_map(Compress::<1>, f, cos, t),
            Loss::Log => zip_map(Compress::<2>, f, cos, t),
            Loss::L2 => zip_map(Compress::<3>, f, cos, t),
        }
    }

    /// `g[k]` (a tangent of f) becomes T's secant along it at `f[k]` ([`Secant`]), for steps
    /// `ahead` and `behind` with a positive sum.
    fn secants(self, g: &mut [f32], f: &[f32], cos: &[f32], ahead: f32, behind: f32) {
        let inv_width = 1.0 / (ahead + behind);
        match self {
            Loss::Cbrt => zip_map(Secant::<0> { ahead, behind, inv_width }, g, f, cos),
            Loss::Ngan => zip_map(Secant::<1> { ahead, behind, inv_width }, g, f, cos),
            Loss::Log => zip_map(Secant::<2> { ahead, behind, inv_width }, g, f, cos),
            Loss::L2 => zip_map(Secant::<3> { ahead, behind, inv_width }, g, f, cos),
        }
    }
}

/// The residual `T(f, cos) - t` of the loss [`Loss::ALL`]`[L]`, as a SIMD elementwise op.
#[derive(Clone, Copy)]
struct Compress<const L: u8>;

impl<const L: u8> Elementwise for Compress<L> {
    #[inline(always)]
    fn apply(&self, f: f32, cos: f32, t: f32) -> f32 {
        compress::<L>(f, cos) - t
    }
}

/// `T(f, cos)` of the loss [`Loss::ALL`]`[L]`.
#[inline(always)]
fn compress<const L: u8>(f: f32, cos: f32) -> f32 {
    let fc = f * cos;
    match L {
        0 => math::cbrt(fc),
        1 => fc,
        2 => math::log2(1.0 + fc) * std::f32::consts::LN_2,
        _ => f,
    }
}

/// T's secant along a tangent g of f: `(T(f + a g) - T(f - b g)) / (a + b)` ([`jacobian`]).
#[derive(Clone, Copy)]
struct Secant<const L: u8> {
    ahead: f32,
    behind: f32,
    inv_width: f32,
}

impl<const L: u8> Elementwise for Secant<L> {
    #[inline(always)]
    fn apply(&self, g: f32, f: f32, cos: f32) -> f32 {
        (compress::<L>(f + self.ahead * g, cos) - compress::<L>(f - self.behind * g, cos)) * self.inv_width
    }
}

/// How a fit runs.
#[derive(Debug, Clone, Copy)]
pub struct FitOptions {
    pub loss: Loss,
    /// Starts: the space's own start, then `starts - 1` drawn with `seed` ([`Space::random_start`]).
    pub starts: usize,
    pub seed: u64,
    pub settings: lm::Settings,
    /// Weight of the albedo term ([`albedo`]; 0 leaves it out). Data without a quadrature (a
    /// samples file) has no albedo term.
    pub albedo_weight: f64,
}

/// Largest weight of the albedo term: beyond it the term all but ignores the shape.
pub const MAX_ALBEDO_WEIGHT: f64 = 1000.0;

/// Whether `w` is an albedo weight a fit takes: finite, 0 to [`MAX_ALBEDO_WEIGHT`].
pub fn check_albedo_weight(w: f64) -> Result<(), String> {
    if (0.0..=MAX_ALBEDO_WEIGHT).contains(&w) {
        Ok(())
    } else {
        Err(format!("{w}; allowed 0 (no albedo term) to {MAX_ALBEDO_WEIGHT}"))
    }
}

/// Starts a fit makes unless told otherwise.
pub const DEFAULT_STARTS: usize = 8;

impl Default for FitOptions {
    fn default() -> FitOptions {
        FitOptions {
            loss: Loss::Cbrt,
            starts: DEFAULT_STARTS,
            seed: 1,
            settings: lm::Settings::default(),
            albedo_weight: DEFAULT_ALBEDO_WEIGHT,
        }
    }
}

/// Where a running fit is.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// The run, from 1: the starts, then the polishing runs ([`runs`] in all, `starts`).
    pub start: usize,
    pub starts: usize,
    pub iteration: usize,
    pub max_iterations: usize,
    /// The best objective so far over all starts ([`FitResult::objective`]).
    pub best: f64,
}

/// How one start ended: its loss and objective at the start and at the end.
#[derive(Debug, Clone, Copy)]
pub struct StartOutcome {
    pub start_loss: f64,
    pub loss: f64,
    pub start_objective: f64,
    pub objective: f64,
    pub iterations: usize,
}

/// A finished fit.
#[derive(Debug, Clone)]
pub struct FitResult {
    /// The fitted material table, numbers rounded to 6 significant digits: what FIT.toml holds.
    pub value: Value,
    pub material: Material,
    /// The loss of `material` (the rounded table) and its per-channel RMS.
    pub loss: f64,
    pub rms: [f64; 3],
    /// What the fit minimised, of `material`: the RMS over the pair residuals and the albedo
    /// term's, on the loss's scale (`sqrt(loss^2 + weight x mean square relative albedo error)`;
    /// the loss itself without an albedo term).
    pub objective: f64,
    /// The largest relative error of `material`'s albedo per channel over the albedo term's
    /// directions (by its quadrature), when the fit had one.
    pub albedo_error: Option<Vec3>,
    /// The loss and the objective at the first start (the defaults, or `--init`).
    pub start_loss: f64,
    pub start_objective: f64,
    pub best_start: usize,
    /// The iterations of the winning polish with the albedo term, when there was one.
    pub polish: Option<usize>,
    pub starts: Vec<StartOutcome>,
    /// BRDF evaluations made, and the wall time of the whole fit.
    pub evaluations: u64,
    pub seconds: f64,
}

/// The data side of a loss: the targets `T(f_data)` and the residuals of a material: one per
/// pair and channel, then (with an albedo term) one per albedo direction and channel.
pub struct Residuals<'a> {
    data: &'a FitData,
    loss: Loss,
    target: SoaVec,
    /// The albedo term and the scale of its residuals ([`albedo`]).
    albedo: Option<(&'a AlbedoData, f32)>,
    evaluations: AtomicU64,
}

/// A [`Residuals`] over a [`Space`]: the least-squares problem [`lm`] solves.
struct Objective<'a> {
    space: &'a Space,
    res: Residuals<'a>,
    buffers: Buffers,
    /// For a Lafortune space: what its analytic Jacobian needs ([`jacobian`]).
    tangents: Option<jacobian::Tangents>,
}

impl<'a> Objective<'a> {
    fn new(space: &'a Space, res: Residuals<'a>) -> Objective<'a> {
        Objective { space, buffers: Buffers::new(res.len()), tangents: jacobian::Tangents::new(space, &res), res }
    }
}

/// A material's loss, per-channel RMS, objective and largest relative albedo error per channel
/// (with an albedo term), as [`FitResult`] reports them.
struct Measure {
    loss: f64,
    rms: [f64; 3],
    objective: f64,
    albedo_error: Option<Vec3>,
}

/// Residual and Jacobian-column buffers of one length, kept from one evaluation of a fit to the
/// next: a Jacobian of a 3-lobe Lafortune takes 30 columns (192 KiB each at 16384 pairs), and
/// fresh ones cost page faults and zeroing (reusing them took the 3-lobe Lafortune fit of
/// iris_purple_gem from 9.5 to 7.6 s, when its Jacobian was differences).
struct Buffers {
    len: usize,
    free: std::sync::Mutex<Vec<SoaVec>>,
}

impl Buffers {
    fn new(len: usize) -> Buffers {
        Buffers { len, free: std::sync::Mutex::default() }
    }
    /// A buffer of `len` entries, its contents those of an earlier use (or zero).
    fn take(&self) -> SoaVec {
        self.free.lock().unwrap_or_else(|p| p.into_inner()).pop().unwrap_or_else(|| SoaVec::zeros(self.len))
    }
    fn give(&self, v: impl IntoIterator<Item = SoaVec>) {
        self.free.lock().unwrap_or_else(|p| p.into_inner()).extend(v);
    }
}

/// Sums of squared residuals: the pairs' per channel, and the albedo term's.
struct Squares {
    pairs: [f64; 3],
    albedo: f64,
}

impl Squares {
    /// Half the sum of squares: the least-squares cost.
    fn cost(&self) -> f64 {
        0.5 * (self.pairs.iter().sum::<f64>() + self.albedo)
    }
}

/// Pairs per parallel block of a residual evaluation.
const RESIDUAL_BLOCK: usize = 2048;

impl<'a> Residuals<'a> {
    pub fn new(data: &'a FitData, loss: Loss) -> Residuals<'a> {
        let mut target = data.f.clone();
        let zero = vec![0.0; data.len()];
        for t in [&mut target.x, &mut target.y, &mut target.z] {
            loss.residuals(t, &data.wi.z, &zero);
        }
        Residuals { data, loss, target, albedo: None, evaluations: AtomicU64::new(0) }
    }

    /// [`Residuals::new`] with the data's albedo term at `weight` (none if the weight is 0 or the
    /// data has no quadrature).
    pub fn with_albedo(data: &'a FitData, loss: Loss, weight: f64) -> Residuals<'a> {
        let albedo =
            albedo_term(data, weight).map(|a| (a, (weight * data.len() as f64 / a.len() as f64).sqrt() as f32));
        Residuals { albedo, ..Residuals::new(data, loss) }
    }

    /// Residuals per channel: the pairs', then the albedo term's.
    pub fn len(&self) -> usize {
        self.data.len() + self.albedo.map_or(0, |(a, _)| a.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The residuals of `m` into `out` (per channel, [`Residuals::len`] of them); half their sum
    /// of squares, or `None` when one is not finite.
    fn residuals(&self, m: &Material, out: &mut SoaVec) -> Option<f64> {
        self.residuals_keeping(m, out, None).map(|s| s.cost())
    }

    /// [`Residuals::residuals`] with their sums of squares apart, writing also f at the data's
    /// pairs into the first `data.len()` entries of `f` when given (the analytic Jacobian needs
    /// f itself).
    fn residuals_keeping(&self, m: &Material, out: &mut SoaVec, f: Option<&mut SoaVec>) -> Option<Squares> {
        let d = self.data;
        self.evaluations.fetch_add(d.len() as u64, Ordering::Relaxed);
        let loss = self.loss;
        let n = d.len();
        let SoaMut { x, y, z } = out.view_mut();
        let ((x, ax), (y, ay), (z, az)) = (x.split_at_mut(n), y.split_at_mut(n), z.split_at_mut(n));
        // Where f is kept, block by block.
        let mut kept: Vec<Option<[&mut [f32]; 3]>> = match f {
            Some(f) => {
                let SoaMut { x, y, z } = f.view_mut();
                let (x, y, z) = (blocks_of(x, n), blocks_of(y, n), blocks_of(z, n));
                x.into_iter().zip(y).zip(z).map(|((x, y), z)| Some([x, y, z])).collect()
            }
            None => (0..n.div_ceil(RESIDUAL_BLOCK)).map(|_| None).collect(),
        };
        // Blocks in parallel (eval_batch alone would run a fit's 16384 pairs as one chunk on one
        // thread); the sums are over blocks in order, so they do not depend on the thread count.
        let sums: Vec<[f64; 3]> = x
            .par_chunks_mut(RESIDUAL_BLOCK)
            .zip(y.par_chunks_mut(RESIDUAL_BLOCK))
            .zip(z.par_chunks_mut(RESIDUAL_BLOCK))
            .zip(kept.par_iter_mut())
            .enumerate()
            .map(|(b, (((x, y), z), keep))| {
                let r = b * RESIDUAL_BLOCK..b * RESIDUAL_BLOCK + x.len();
                eval_batch(
                    m,
                    d.wi.part(r.clone()),
                    d.wo.part(r.clone()),
                    crate::batch::SoaMut { x: &mut *x, y: &mut *y, z: &mut *z },
                    false,
                );
                if let Some([kx, ky, kz]) = keep {
                    kx.copy_from_slice(x);
                    ky.copy_from_slice(y);
                    kz.copy_from_slice(z);
                }
                let t = &self.target;
                [(x, &t.x), (y, &t.y), (z, &t.z)].map(|(out, t)| {
                    loss.residuals(out, &d.wi.z[r.clone()], &t[r.clone()]);
                    dot(out, out)
                })
            })
            .collect();
        let pairs = sums.iter().fold([0.0; 3], |acc, s| [acc[0] + s[0], acc[1] + s[1], acc[2] + s[2]]);
        let mut sum = 0.0;
        if let Some((a, scale)) = self.albedo {
            self.evaluations.fetch_add(a.wi.len() as u64, Ordering::Relaxed);
            let errors: Vec<Vec3> = (0..a.len()).into_par_iter().map(|k| a.relative_error(m, k)).collect();
            for (k, e) in errors.iter().enumerate() {
                let r = *e * scale;
                (ax[k], ay[k], az[k]) = (r.x, r.y, r.z);
                sum += f64::from(r.length_squared());
            }
        }
        let squares = Squares { pairs, albedo: sum };
        squares.cost().is_finite().then_some(squares)
    }

    /// The loss of `m` (the RMS over the pair residuals) and its per-channel RMS; `None` when a
    /// value is not finite.
    pub fn rms(&self, m: &Material) -> Option<(f64, [f64; 3])> {
        self.measure(m).map(|e| (e.loss, e.rms))
    }

    /// Everything a fit reports of `m`, from one evaluation of its residuals.
    fn measure(&self, m: &Material) -> Option<Measure> {
        let mut r = SoaVec::zeros(self.len());
        let sums = self.residuals_keeping(m, &mut r, None)?;
        let (n, squares, cost) = (self.data.len(), sums.pairs, sums.cost());
        // The albedo residuals are the relative errors times the term's scale.
        let albedo_error =
            self.albedo.map(|(_, scale)| (n..r.len()).fold(Vec3::ZERO, |worst, k| worst.max(r.get(k).abs() / scale)));
        Some(Measure {
            loss: (squares.iter().sum::<f64>() / (3.0 * n as f64)).sqrt(),
            rms: squares.map(|s| (s / n as f64).sqrt()),
            objective: self.objective_of_cost(cost),
            albedo_error,
        })
    }

    fn objective_of_cost(&self, cost: f64) -> f64 {
        (2.0 * cost / (3.0 * self.data.len() as f64)).sqrt()
    }
}

/// The first `n` entries of `c` in blocks of [`RESIDUAL_BLOCK`].
fn blocks_of(c: &mut [f32], n: usize) -> Vec<&mut [f32]> {
    c[..n].chunks_mut(RESIDUAL_BLOCK).collect()
}

fn channel(s: &SoaVec, c: usize) -> &[f32] {
    [&s.x, &s.y, &s.z][c]
}

impl lm::Problem for Objective<'_> {
    fn cost(&self, u: &[f64]) -> Option<f64> {
        let m = self.space.material(u).ok()?;
        let mut r = self.buffers.take();
        let cost = self.res.residuals(&m, &mut r);
        self.buffers.give([r]);
        cost
    }

    fn normal_equations(&self, u: &[f64]) -> Option<(f64, DMatrix<f64>, DVector<f64>)> {
        let (space, res) = (self.space, &self.res);
        let buffers = &self.buffers;
        let m = space.material(u).ok()?;
        let mut r = buffers.take();
        // f itself, for the analytic Jacobian.
        let mut f = self.tangents.as_ref().map(|_| buffers.take());
        let Some(cost) = res.residuals_keeping(&m, &mut r, f.as_mut()).map(|s| s.cost()) else {
            buffers.give([r].into_iter().chain(f));
            return None;
        };
        let cols = jacobian::columns(self, u, &m, &r, f.as_ref());
        buffers.give(f);
        let dim = space.slots.len();
        let entries: Vec<(usize, usize, f64)> = (0..dim)
            .into_par_iter()
            .flat_map_iter(|i| {
                let cols = &cols;
                (i..dim).map(move |j| {
                    let (ci, cj) = (space.slots[i].channel, space.slots[j].channel);
                    let sum = channels(ci)
                        .filter(|c| cj.is_none_or(|cj| cj == *c))
                        .map(|c| dot(channel(&cols[i], c), channel(&cols[j], c)))
                        .sum();
                    (i, j, sum)
                })
            })
            .collect();
        let mut a = DMatrix::zeros(dim, dim);
        for (i, j, s) in entries {
            a[(i, j)] = s;
            a[(j, i)] = s;
        }
        let g = DVector::from_iterator(
            dim,
            (0..dim).map(|i| channels(space.slots[i].channel).map(|c| dot(channel(&cols[i], c), channel(&r, c))).sum()),
        );
        buffers.give(cols.into_iter().chain([r]));
        Some((cost, a, g))
    }
}

fn channels(c: Option<usize>) -> impl Iterator<Item = usize> {
    let (a, b) = match c {
        Some(c) => (c, c + 1),
        None => (0, 3),
    };
    a..b
}

/// The loss of `m` on `data` and its per-channel RMS; `None` when a value is not finite.
pub fn loss_of(m: &Material, data: &FitData, loss: Loss) -> Option<(f64, [f64; 3])> {
    Residuals::new(data, loss).rms(m)
}

/// Bands of theta_i (degrees) in a report's error table, up to the fit's 80-degree cut.
pub const ERROR_BANDS: [(f32, f32); 4] = [(0.0, 20.0), (20.0, 40.0), (40.0, 60.0), (60.0, 80.0)];

/// One row of the error table: a theta_i band, its pairs, and the loss and per-channel RMS there
/// (`None` where the band holds no pair).
pub struct BandError {
    pub band: (f32, f32),
    pub pairs: usize,
    pub error: Option<(f64, [f64; 3])>,
}

/// `m`'s loss on `data`, band by band of theta_i ([`ERROR_BANDS`]).
pub fn error_table(m: &Material, data: &FitData, loss: Loss) -> Vec<BandError> {
    ERROR_BANDS
        .iter()
        .map(|&(lo, hi)| {
            let keep: Vec<usize> = (0..data.len())
                .filter(|&k| {
                    let t = data.wi.z[k].clamp(-1.0, 1.0).acos().to_degrees();
                    t >= lo && (t < hi || (hi == ERROR_BANDS[3].1 && t <= hi))
                })
                .collect();
            let pick = |s: &SoaVec| keep.iter().map(|&k| s.get(k)).collect::<Vec<_>>();
            let error =
                FitData::from_pairs(&pick(&data.wi), &pick(&data.wo), &pick(&data.f), data.isotropic, String::new())
                    .ok()
                    .and_then(|d| loss_of(m, &d, loss));
            BandError { band: (lo, hi), pairs: keep.len(), error }
        })
        .collect()
}

/// What [`fit`] says when its `progress` callback stopped it.
pub const STOPPED: &str = "the fit was stopped before it finished";

/// Starts whose ends are polished with the albedo term ([`fit`]).
pub const POLISHED: usize = 3;

/// Runs of Levenberg-Marquardt a fit makes: its starts, then (with an albedo term) the polishing
/// of the best [`POLISHED`] ends. What a progress bar counts.
pub fn runs(data: &FitData, opts: &FitOptions) -> usize {
    opts.starts + if albedo_term(data, opts.albedo_weight).is_some() { POLISHED.min(opts.starts) } else { 0 }
}

/// The albedo term a fit to `data` at `weight` has: none at weight 0 or without a quadrature.
fn albedo_term(data: &FitData, weight: f64) -> Option<&AlbedoData> {
    data.albedo.as_ref().filter(|a| weight > 0.0 && !a.is_empty())
}

/// Fits `space` to `data`. `progress` is called after every iteration and returns whether to go
/// on: false stops the fit, which then returns the error [`STOPPED`] (Python's Ctrl-C).
///
/// Every start minimises the loss alone. With an albedo term, the [`POLISHED`] best ends are then
/// minimised again with it, and the best of those wins. With the term from the first iteration,
/// the stiffer problem left the starts in poorer minima: for the 3-lobe Lafortune at weight 10,
/// objectives of 0.468 (cg_sunflower) and 0.229 (iris_purple_gem), against 0.449 and 0.181
/// polished (measured with the Jacobian by differences).
pub fn fit(
    data: &FitData,
    space: &Space,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) -> bool + Sync),
) -> Result<FitResult, String> {
    let clock = Instant::now();
    if opts.starts == 0 {
        return Err("--starts must be at least 1".into());
    }
    check_albedo_weight(opts.albedo_weight).map_err(|e| format!("the albedo weight is {e}"))?;
    let shape = Objective::new(space, Residuals::new(data, opts.loss));
    let full = Objective::new(space, Residuals::with_albedo(data, opts.loss, opts.albedo_weight));
    let res = &full.res;
    // The loss and the objective at coordinates u.
    let measure = |u: &[f64]| {
        let m = space.material(u).ok()?;
        res.measure(&m).map(|e| (e.loss, e.objective))
    };
    let (lo, hi) = space.bounds();
    let total_runs = runs(data, opts);
    // One run of Levenberg-Marquardt, reporting as run `run` of `total_runs`; `Err` when the
    // callback stopped it.
    let run = |objective: &Objective, run: usize, u0: &[f64], best_so_far: f64| {
        let mut stopped = false;
        let report = |iteration: usize, cost: f64| {
            stopped = !progress(&Progress {
                start: run + 1,
                starts: total_runs,
                iteration,
                max_iterations: opts.settings.max_iterations,
                best: objective.res.objective_of_cost(best_so_far.min(cost)),
            });
            !stopped
        };
        let out = lm::minimise(objective, u0, &lo, &hi, opts.settings, report);
        if stopped { Err(STOPPED.to_string()) } else { Ok(out) }
    };
    let mut rng = Rng::new(opts.seed ^ 0x5eed_f17);
    let first = space.start();
    let mut starts: Vec<Vec<f64>> = vec![first.clone()];
    starts.extend((1..opts.starts).map(|_| space.random_start(&mut rng)));
    // Each usable start's end, by the loss.
    let mut ends: Vec<(usize, lm::Outcome)> = Vec::new();
    let mut outcomes = Vec::new();
    for (s, u0) in starts.iter().enumerate() {
        let inf = f64::INFINITY;
        let unusable = StartOutcome { start_loss: inf, loss: inf, start_objective: inf, objective: inf, iterations: 0 };
        let Some(start_cost) = lm::Problem::cost(&shape, u0) else {
            if s == 0 {
                return Err(format!(
                    "the {} fit's start gives non-finite values on the data ({})",
                    space.model.name, data.sampling
                ));
            }
            outcomes.push(unusable);
            continue;
        };
        let best_so_far = ends.iter().map(|e| e.1.cost).fold(start_cost, f64::min);
        let Some(out) = run(&shape, s, u0, best_so_far)? else {
            outcomes.push(unusable);
            continue;
        };
        let (Some(start), Some(end)) = (measure(u0), measure(&out.u)) else {
            outcomes.push(unusable);
            continue;
        };
        outcomes.push(StartOutcome {
            start_loss: start.0,
            loss: end.0,
            start_objective: start.1,
            objective: end.1,
            iterations: out.iterations,
        });
        ends.push((s, out));
    }
    ends.sort_by(|a, b| a.1.cost.total_cmp(&b.1.cost));
    let (mut best_start, mut out) = ends.first().cloned().ok_or("no start of the fit could be evaluated")?;
    let mut polish = None;
    if res.albedo.is_some() {
        let mut best: Option<(usize, lm::Outcome)> = None;
        for (k, (s, end)) in ends.iter().take(POLISHED).enumerate() {
            let best_so_far = best.as_ref().map_or(f64::INFINITY, |b| b.1.cost);
            if let Some(p) = run(&full, opts.starts + k, &end.u, best_so_far)?
                && best.as_ref().is_none_or(|b| p.cost < b.1.cost)
            {
                best = Some((*s, p));
            }
        }
        if let Some((s, p)) = best {
            polish = Some(p.iterations);
            (best_start, out) = (s, p);
        }
    }
    let (start_loss, start_objective) = (outcomes[0].start_loss, outcomes[0].start_objective);
    let value = space.rounded_value(&out.u);
    let material = Material::from_value(&value, "the fitted material").map_err(|e| e.to_string())?;
    let Measure { loss, rms, objective, albedo_error } =
        res.measure(&material).ok_or("the fitted material gives non-finite values")?;
    let evaluations = shape.res.evaluations.load(Ordering::Relaxed) + res.evaluations.load(Ordering::Relaxed);
    Ok(FitResult {
        value,
        material,
        loss,
        rms,
        objective,
        albedo_error,
        start_loss,
        start_objective,
        best_start,
        polish,
        starts: outcomes,
        evaluations,
        seconds: clock.elapsed().as_secs_f64(),
    })
}

/// The model variants `lobes fit --all-models` ranks: every fittable model, Ward in each
/// normalisation and Cook-Torrance with each distribution (Schlick Fresnel, separable Smith, a
/// diffuse term), Lafortune with [`space::DEFAULT_LOBES`] lobes.
pub const ALL_MODELS: &[(&str, &[(&str, &str)])] = &[
    ("lambert", &[]),
    ("phong", &[]),
    ("blinn_phong", &[]),
    ("lafortune", &[]),
    ("ward", &[("variant", "ward")]),
    ("ward", &[("variant", "duer")]),
    ("ward", &[("variant", "balanced")]),
    ("cook_torrance", &[("distribution", "beckmann")]),
    ("cook_torrance", &[("distribution", "ggx")]),
    ("ashikhmin_shirley", &[]),
    ("banks", &[]),
    ("kajiya_kay", &[]),
];

/// A variant's name as the ranking prints it: the model, then its fixed choices (`ward duer`).
pub fn variant_label(model: &str, fixes: &[(&str, &str)]) -> String {
    std::iter::once(model).chain(fixes.iter().map(|f| f.1)).collect::<Vec<_>>().join(" ")
}

/// A material table's numbers at 4 significant digits, without its `model` key, as one line.
pub fn compact_parameters(v: &Value) -> String {
    fn round(v: &Value) -> Value {
        match v {
            Value::Number(n) => {
                let x = n.as_f64().unwrap_or(f64::NAN);
                serde_json::json!(format!("{x:.3e}").parse::<f64>().unwrap_or(x))
            }
            Value::Array(a) => Value::Array(a.iter().map(round).collect()),
            Value::Object(m) => {
                Value::Object(m.iter().filter(|(k, _)| *k != "model").map(|(k, v)| (k.clone(), round(v))).collect())
            }
            other => other.clone(),
        }
    }
    round(v).to_string()
}

/// The `--all-models` ranking as a Markdown table, best first (`rows` in the order given).
pub fn ranking_table(rows: &[(String, FitResult)]) -> String {
    let mut s = String::from(
        "| rank | model | loss | RMS r, g, b | time (s) | parameters |\n| --- | --- | --- | --- | --- | --- |\n",
    );
    for (k, (label, r)) in rows.iter().enumerate() {
        s.push_str(&format!(
            "| {} | {label} | {:.5} | {:.4}, {:.4}, {:.4} | {:.2} | `{}` |\n",
            k + 1,
            r.loss,
            r.rms[0],
            r.rms[1],
            r.rms[2],
            r.seconds,
            compact_parameters(&r.value)
        ));
    }
    s
}

/// A FIT.toml: a comment block (`header`, one line each), then the fitted material table.
pub fn fit_toml(result: &FitResult, header: &[String]) -> String {
    let mut s: String = header.iter().map(|l| format!("# {l}\n")).collect();
    s.push_str(&toml::to_string(&result.value).expect("a material table is TOML-shaped"));
    s
}

/// The comment block of a FIT.toml: what was fitted to what, how, and how well.
pub fn fit_header(data_name: &str, data: &FitData, space: &Space, opts: &FitOptions, r: &FitResult) -> Vec<String> {
    let fixed = if space.fixed.is_empty() { "none".to_string() } else { space.fixed.join(", ") };
    vec![
        format!("lobes {} fit", env!("CARGO_PKG_VERSION")),
        format!("data: {data_name} ({})", data.sampling),
        format!("model: {} ({} free numbers; fixed: {fixed})", space.model.name, space.slots.len()),
        format!("loss: {} ({})", opts.loss.name(), opts.loss.description()),
        format!("final loss: {:.6} (start {:.6})", r.loss, r.start_loss),
        format!("per-channel RMS: r {:.6}, g {:.6}, b {:.6}", r.rms[0], r.rms[1], r.rms[2]),
        match (&data.albedo, r.albedo_error) {
            (Some(a), Some(e)) => format!(
                "albedo term: weight {}, {} directions up to theta_o = {} degrees, {} quadrature directions each; \
                 largest relative error r {:.1}%, g {:.1}%, b {:.1}%; objective {:.6} (start {:.6})",
                opts.albedo_weight,
                a.len(),
                albedo::ALBEDO_THETAS[albedo::ALBEDO_THETAS.len() - 1],
                albedo::ALBEDO_SAMPLES,
                100.0 * e.x,
                100.0 * e.y,
                100.0 * e.z,
                r.objective,
                r.start_objective
            ),
            (Some(_), None) => "albedo term: none (weight 0)".to_string(),
            (None, _) => "albedo term: none (the data is known only at its samples)".to_string(),
        },
        format!(
            "starts: {} (seed {}), best: start {} after {} iterations{}",
            opts.starts,
            opts.seed,
            r.best_start + 1,
            r.starts[r.best_start].iterations,
            r.polish.map_or(String::new(), |k| format!(", then {k} with the albedo term"))
        ),
        format!("time: {:.2} s, {:.1} M BRDF evaluations", r.seconds, r.evaluations as f64 / 1e6),
    ]
}
