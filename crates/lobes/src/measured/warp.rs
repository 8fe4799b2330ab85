//! Bilinearly interpolated 2D tables over the unit square, optionally conditioned on two
//! parameters (the RGL tables' incident elevation and azimuth), with sampling by inversion and its
//! exact inverse.
//!
//! This is the marginal-conditional warp of Dupuy & Jakob 2018 (section 5; the reference loader's
//! `Marginal2D`, `powitacq_rgb.inl` in rgl-epfl/brdf-loader, and Mitsuba 3's `distr_2d.h`): a
//! table of `W x H` node values defines a bilinear density on [0, 1]^2; rows are drawn from the
//! marginal (trapezoid-integrated) and the column from the conditional, each by inverting the
//! linear density of its patch exactly (a quadratic). Between parameter nodes the tables are
//! interpolated linearly (the node values, their cumulative sums and the densities alike), as the
//! reference does; the sample is then exactly that of the interpolated tables.
//!
//! Written by hand: the warp is specific to this format and no crate offers it.

/// The parameter axes a table depends on: node values (increasing) per axis, in the order the
/// tables are laid out, outermost first (for RGL: azimuth phi_i, then elevation theta_i).
#[derive(Debug, Clone, PartialEq)]
pub struct Axes {
    pub values: [Vec<f32>; 2],
}

impl Axes {
    /// No parameters: one slice.
    pub fn none() -> Axes {
        Axes { values: [vec![0.0], vec![0.0]] }
    }

    fn slices(&self) -> usize {
        self.values[0].len() * self.values[1].len()
    }

    /// Where `param` falls: the first slice of its cell and the interpolation weights.
    fn locate(&self, param: [f32; 2]) -> Corners {
        let n1 = self.values[1].len();
        // Slices step by n1 along the outer axis and by one along the inner axis; a one-node axis
        // does not step (its weight is all on the node).
        let steps = [if self.values[0].len() > 1 { n1 } else { 0 }, usize::from(n1 > 1)];
        let mut c = Corners { base: 0, step: steps, w: [[1.0, 0.0]; 2] };
        for (d, values) in self.values.iter().enumerate() {
            if values.len() == 1 {
                continue;
            }
            let i = find_interval(values.len(), |k| values[k] <= param[d]);
            let (p0, p1) = (values[i], values[i + 1]);
            // Outside the nodes the table is held at the end value, as the reference does.
            let t = ((param[d] - p0) / (p1 - p0)).clamp(0.0, 1.0);
            c.w[d] = [1.0 - t, t];
            c.base += i * if d == 0 { n1 } else { 1 };
        }
        c
    }
}

/// The interpolation cell of a parameter pair: the first slice, the slice steps along each axis
/// and the weights of the cell's two nodes along each axis.
#[derive(Debug, Clone, Copy)]
pub struct Corners {
    base: usize,
    step: [usize; 2],
    w: [[f32; 2]; 2],
}

impl Corners {
    /// Element `i` of the tables in `data` (slices of `slice_len` values), interpolated between
    /// the cell's four slices: outer axis inside, as the reference nests it.
    #[inline]
    fn lookup(&self, data: &[f32], slice_len: usize, i: usize) -> f32 {
        let at = |s: usize| data[s * slice_len + i];
        let along0 = |s: usize| at(s) * self.w[0][0] + at(s + self.step[0]) * self.w[0][1];
        along0(self.base) * self.w[1][0] + along0(self.base + self.step[1]) * self.w[1][1]
    }
}

/// The index `i` in `[0, size - 2]` with `pred(i)` true and `pred(i + 1)` false for a predicate
/// that is true then false over `0..size`, by bisection; clamped to the ends when the predicate
/// is true or false throughout (so that `i, i + 1` is always a valid interval).
fn find_interval(size: usize, pred: impl Fn(usize) -> bool) -> usize {
    let (mut lo, mut hi) = (1, size - 1);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if pred(mid) { lo = mid + 1 } else { hi = mid }
    }
    (lo - 1).min(size - 2)
}

/// Samples are kept off the square's edges by this margin: at exactly 0 or 1 the inversion
/// divides zero by zero on a patch whose density vanishes at the edge.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// The root `t` in [0, 1] of the linear density `(1 - t) a + t b` whose integral from 0 reaches
/// `x` (with `x` already scaled to that density's integral).
#[inline]
fn invert_linear(x: f32, a: f32, b: f32) -> f32 {
    // Nearly constant densities divide by a - b near zero: take the constant density's root.
    if (a - b).abs() < 1e-4 * (a + b) { 2.0 * x / (a + b) } else { (a - (a * a - 2.0 * x * (a - b)).sqrt()) / (a - b) }
}

/// A `W x H` table (per parameter slice) with its sampling tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Warp2d {
    /// Nodes along x (columns, contiguous) and y (rows).
    width: usize,
    height: usize,
    /// Tables per parameter slice (3 for RGB, one after the other; 1 for a density).
    channels: usize,
    axes: Axes,
    /// Node values, slice after slice; normalised to integrate to 1 over the square when the
    /// table is a density.
    data: Vec<f32>,
    /// Per slice, per row: the running trapezoid integral along the row (`W` values); empty when
    /// the table is only interpolated.
    conditional: Vec<f32>,
    /// Per slice: the running integral over rows (`H` values).
    marginal: Vec<f32>,
}

impl Warp2d {
    /// Tables that are only interpolated (no sampling): `data` holds `slices x channels x height
    /// x width` values.
    pub fn interpolant(width: usize, height: usize, channels: usize, data: Vec<f32>, axes: Axes) -> Warp2d {
        debug_assert!(width >= 2 && height >= 2 && data.len() == axes.slices() * channels * width * height);
        Warp2d { width, height, channels, axes, data, conditional: Vec::new(), marginal: Vec::new() }
    }

    /// A density, normalised per slice to integrate to 1 over the square, with its sampling
    /// tables. A slice that integrates to zero stays zero (nothing can be drawn from it).
    pub fn density(width: usize, height: usize, mut data: Vec<f32>, axes: Axes) -> Warp2d {
        let (w, h) = (width, height);
        debug_assert!(w >= 2 && h >= 2 && data.len() == axes.slices() * w * h);
        let mut conditional = vec![0.0; data.len()];
        let mut marginal = vec![0.0; axes.slices() * h];
        for ((d, c), m) in
            data.chunks_exact_mut(w * h).zip(conditional.chunks_exact_mut(w * h)).zip(marginal.chunks_exact_mut(h))
        {
            // Sums in f64: a row of 128 nodes loses digits in f32.
            for (row, crow) in d.chunks_exact(w).zip(c.chunks_exact_mut(w)) {
                let mut sum = 0.0f64;
                for x in 0..w - 1 {
                    sum += 0.5 * (f64::from(row[x]) + f64::from(row[x + 1]));
                    crow[x + 1] = sum as f32;
                }
            }
            let mut sum = 0.0f64;
            for y in 0..h - 1 {
                sum += 0.5 * (f64::from(c[(y + 1) * w - 1]) + f64::from(c[(y + 2) * w - 1]));
                m[y + 1] = sum as f32;
            }
            let total = m[h - 1];
            let scale = if total > 0.0 { 1.0 / total } else { 0.0 };
            c.iter_mut().chain(m.iter_mut()).chain(d.iter_mut()).for_each(|v| *v *= scale);
        }
        Warp2d { width, height, channels: 1, axes, data, conditional, marginal }
    }

    /// The density's scale from node values to the square: (W - 1)(H - 1) patches of area
    /// 1 / ((W - 1)(H - 1)) each.
    fn patches(&self) -> f32 {
        ((self.width - 1) * (self.height - 1)) as f32
    }

    /// The cell of `pos` (in [0, 1]^2): patch corner index and the position inside the patch.
    #[inline]
    fn patch(&self, pos: [f32; 2]) -> (usize, usize, f32, f32) {
        let gx = pos[0] * (self.width - 1) as f32;
        let gy = pos[1] * (self.height - 1) as f32;
        // Truncation toward zero of a non-negative position; the last node belongs to the last patch.
        let x = (gx.max(0.0) as usize).min(self.width - 2);
        let y = (gy.max(0.0) as usize).min(self.height - 2);
        (x, y, gx - x as f32, gy - y as f32)
    }

    /// The four node values of patch `(x, y)` of channel `ch` at the parameter cell `c`.
    #[inline]
    fn nodes(&self, c: &Corners, x: usize, y: usize, ch: usize) -> [f32; 4] {
        let plane = self.width * self.height;
        let (n, i) = (plane * self.channels, ch * plane + x + y * self.width);
        [
            c.lookup(&self.data, n, i),
            c.lookup(&self.data, n, i + 1),
            c.lookup(&self.data, n, i + self.width),
            c.lookup(&self.data, n, i + self.width + 1),
        ]
    }

    /// The parameter cell of `param`.
    pub fn corners(&self, param: [f32; 2]) -> Corners {
        self.axes.locate(param)
    }

    /// The bilinear interpolant at `pos` (for a density: the density on the square).
    #[inline]
    pub fn eval(&self, pos: [f32; 2], c: &Corners) -> f32 {
        let v = self.eval_channel(pos, c, 0);
        if self.marginal.is_empty() { v } else { v * self.patches() }
    }

    /// Channel `ch` of an interpolant at `pos`.
    #[inline]
    pub fn eval_channel(&self, pos: [f32; 2], c: &Corners, ch: usize) -> f32 {
        let (x, y, tx, ty) = self.patch(pos);
        let [v00, v10, v01, v11] = self.nodes(c, x, y, ch);
        (1.0 - ty) * ((1.0 - tx) * v00 + tx * v10) + ty * ((1.0 - tx) * v01 + tx * v11)
    }

    /// The running integral of the conditional tables at element `i` of the slices, interpolated
    /// between two rows at `ty`.
    #[inline]
    fn conditional_at(&self, c: &Corners, i: usize, ty: f32) -> f32 {
        let n = self.width * self.height;
        (1.0 - ty) * c.lookup(&self.conditional, n, i) + ty * c.lookup(&self.conditional, n, i + self.width)
    }

    /// Draws a point of the square from `u` (uniform in [0, 1)^2) with the density; returns it and
    /// its density. Only for tables built by [`Warp2d::density`].
    pub fn sample(&self, u: [f32; 2], c: &Corners) -> ([f32; 2], f32) {
        let (w, h, n) = (self.width, self.height, self.width * self.height);
        let [mut ux, mut uy] = u.map(|v| v.clamp(1.0 - ONE_MINUS_EPSILON, ONE_MINUS_EPSILON));
        let marginal = |k: usize| c.lookup(&self.marginal, h, k);
        let row = find_interval(h, |k| marginal(k) < uy);
        uy -= marginal(row);
        let offset = row * w;
        let r0 = c.lookup(&self.conditional, n, offset + w - 1);
        let r1 = c.lookup(&self.conditional, n, offset + 2 * w - 1);
        let ty = invert_linear(uy, r0, r1);
        ux *= (1.0 - ty) * r0 + ty * r1;
        let col = find_interval(w, |k| self.conditional_at(c, offset + k, ty) < ux);
        ux -= self.conditional_at(c, offset + col, ty);
        let [v00, v10, v01, v11] = self.nodes(c, col, row, 0);
        let c0 = (1.0 - ty) * v00 + ty * v01;
        let c1 = (1.0 - ty) * v10 + ty * v11;
        let tx = invert_linear(ux, c0, c1);
        let pos = [(col as f32 + tx) / (w - 1) as f32, (row as f32 + ty) / (h - 1) as f32];
        (pos, ((1.0 - tx) * c0 + tx * c1) * self.patches())
    }

    /// The inverse of [`Warp2d::sample`]: the uniform numbers that draw `pos`, and the density
    /// there.
    pub fn invert(&self, pos: [f32; 2], c: &Corners) -> ([f32; 2], f32) {
        let (w, h, n) = (self.width, self.height, self.width * self.height);
        let (x, y, tx, ty) = self.patch(pos);
        let [v00, v10, v01, v11] = self.nodes(c, x, y, 0);
        let c0 = (1.0 - ty) * v00 + ty * v01;
        let c1 = (1.0 - ty) * v10 + ty * v11;
        let pdf = (1.0 - tx) * c0 + tx * c1;
        let i = x + y * w;
        let mut ux = tx * (c0 + 0.5 * tx * (c1 - c0)) + self.conditional_at(c, i, ty);
        let r0 = c.lookup(&self.conditional, n, y * w + w - 1);
        let r1 = c.lookup(&self.conditional, n, y * w + 2 * w - 1);
        ux /= (1.0 - ty) * r0 + ty * r1;
        let uy = ty * (r0 + 0.5 * ty * (r1 - r0)) + c.lookup(&self.marginal, h, y);
        ([ux, uy], pdf * self.patches())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn table() -> Warp2d {
        // Two parameter slices of a 4 x 3 table: a ramp and a bump.
        let a = [0.1, 0.5, 1.0, 2.0, 0.2, 0.6, 1.1, 2.1, 0.3, 0.7, 1.2, 2.2];
        let b = [0.0, 1.0, 1.0, 0.0, 0.5, 3.0, 3.0, 0.5, 0.0, 1.0, 1.0, 0.0];
        let data: Vec<f32> = a.iter().chain(b.iter()).copied().collect();
        Warp2d::density(4, 3, data, Axes { values: [vec![0.0], vec![0.0, 1.0]] })
    }

    #[test]
    fn find_interval_clamps_to_valid_intervals() {
        let v = [0.0f32, 1.0, 2.0, 3.0];
        assert_eq!(find_interval(4, |k| v[k] <= -1.0), 0);
        assert_eq!(find_interval(4, |k| v[k] <= 0.5), 0);
        assert_eq!(find_interval(4, |k| v[k] <= 1.0), 1);
        assert_eq!(find_interval(4, |k| v[k] <= 2.5), 2);
        assert_eq!(find_interval(4, |k| v[k] <= 9.0), 2);
        assert_eq!(find_interval(2, |k| v[k] <= 9.0), 0);
    }

    #[test]
    fn density_integrates_to_one_and_sample_inverts() {
        let t = table();
        let mut rng = Rng::new(3);
        for param in [0.0, 0.3, 1.0] {
            let c = t.corners([0.0, param]);
            // Midpoint rule over a fine grid: the bilinear density integrates to 1.
            let n = 400;
            let mut sum = 0.0f64;
            for i in 0..n {
                for j in 0..n {
                    let p = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                    sum += f64::from(t.eval(p, &c));
                }
            }
            assert!((sum / (n * n) as f64 - 1.0).abs() < 1e-4, "integral {}", sum / (n * n) as f64);
            for _ in 0..1000 {
                let u = [rng.uniform(), rng.uniform()];
                let (p, pdf) = t.sample(u, &c);
                let (back, pdf2) = t.invert(p, &c);
                assert!((back[0] - u[0]).abs() < 2e-4 && (back[1] - u[1]).abs() < 2e-4, "{u:?} -> {p:?} -> {back:?}");
                assert!((pdf - pdf2).abs() <= 1e-4 * pdf.max(1.0), "{pdf} vs {pdf2}");
                assert!((pdf - t.eval(p, &c)).abs() <= 1e-4 * pdf.max(1.0));
            }
        }
    }

    #[test]
    fn parameters_interpolate_linearly_and_hold_outside() {
        let data: Vec<f32> = [1.0f32; 4].iter().chain([3.0f32; 4].iter()).copied().collect();
        let t = Warp2d::interpolant(2, 2, 1, data, Axes { values: [vec![0.0, 2.0], vec![0.0]] });
        let at = |p: f32| t.eval([0.3, 0.7], &t.corners([p, 0.0]));
        assert_eq!(at(0.0), 1.0);
        assert_eq!(at(1.0), 2.0);
        assert_eq!(at(2.0), 3.0);
        assert_eq!(at(-5.0), 1.0);
        assert_eq!(at(7.0), 3.0);
    }
}
