//! Bounded Levenberg-Marquardt.
//!
//! The iteration is Madsen, Nielsen & Tingleff's (2004, "Methods for non-linear least squares
//! problems", 2nd ed., IMM DTU, algorithm 3.16: Nielsen's damping update) with Marquardt's (1963,
//! "An algorithm for least-squares estimation of nonlinear parameters", SIAM J. Appl. Math. 11(2))
//! diagonal scaling, kept inside box bounds by projection: a coordinate at a bound whose gradient
//! points outward is held there for the step (the active set of projected Newton methods,
//! Bertsekas 1982), and every step is clipped to the box.
//!
//! Written here, not taken from a crate: the `levenberg-marquardt` crate (a MINPACK port) has no
//! bounds and factors the dense m x n Jacobian by QR every iteration; a fit to 16384 pairs in three
//! channels has m = 49152 residuals, and factoring that for a 30-parameter Lafortune fit costs more
//! than the whole loss evaluation. Working on the normal equations lets [`super`] build `J^T J`
//! from the Jacobian's channel blocks (an RGB component touches one channel), an n x n system that
//! nalgebra's Cholesky solves in microseconds.

use nalgebra::{DMatrix, DVector};

/// A least-squares problem: half the sum of squared residuals and its normal equations.
pub trait Problem {
    /// `1/2 |r(u)|^2`, or `None` where `u` is not a valid point (the model refuses it, or a
    /// residual is not finite).
    fn cost(&self, u: &[f64]) -> Option<f64>;
    /// The cost, `J^T J` and `J^T r` at `u` (a point [`Problem::cost`] accepted).
    fn normal_equations(&self, u: &[f64]) -> Option<(f64, DMatrix<f64>, DVector<f64>)>;
}

/// When to stop.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub relative_decrease: f64,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings { max_iterations: 200, relative_decrease: 1e-7 }
    }
}

/// Where a run ended.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub u: Vec<f64>,
    pub cost: f64,
    pub iterations: usize,
}

/// Minimises `p` from `u0` within `[lo, hi]`; `on_iteration(iteration, cost)` is called after each
/// and returns whether to go on (false stops here, with the outcome so far).
pub fn minimise(
    p: &impl Problem,
    u0: &[f64],
    lo: &[f64],
    hi: &[f64],
    settings: Settings,
    mut on_iteration: impl FnMut(usize, f64) -> bool,
) -> Option<Outcome> {
    let n = u0.len();
    let mut u: Vec<f64> = (0..n).map(|i| u0[i].clamp(lo[i], hi[i])).collect();
    let (mut cost, mut a, mut g) = p.normal_equations(&u)?;
    // Initial damping: 1e-3 of the largest curvature (Madsen et al.'s tau), with Nielsen's nu.
    let mut mu = 1e-3;
    let mut nu = 2.0;
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        iterations += 1;
        // Coordinates at a bound whose descent direction leaves the box stay put this step.
        let held: Vec<bool> = (0..n).map(|i| (u[i] <= lo[i] && g[i] > 0.0) || (u[i] >= hi[i] && g[i] < 0.0)).collect();
        let max_diag = (0..n).map(|i| a[(i, i)]).fold(0.0, f64::max);
        if max_diag <= 0.0 || !max_diag.is_finite() {
            break;
        }
        let mut m = a.clone();
        let mut rhs = -g.clone();
        for i in 0..n {
            // Marquardt's scaling by the curvature itself, floored at 1e-12 of the largest so a
            // parameter the data does not see still gets a finite, damped step.
            let d = a[(i, i)].max(1e-12 * max_diag);
            m[(i, i)] += mu * d;
            if held[i] {
                for j in 0..n {
                    m[(i, j)] = 0.0;
                    m[(j, i)] = 0.0;
                }
                m[(i, i)] = 1.0;
                rhs[i] = 0.0;
            }
        }
        let Some(chol) = m.cholesky() else {
            mu *= nu;
            nu *= 2.0;
            continue;
        };
        let h = chol.solve(&rhs);
        let trial: Vec<f64> = (0..n).map(|i| (u[i] + h[i]).clamp(lo[i], hi[i])).collect();
        let step = DVector::from_iterator(n, (0..n).map(|i| trial[i] - u[i]));
        if step.norm() <= 1e-12 * (DVector::from_column_slice(&u).norm() + 1e-12) {
            break;
        }
        let predicted = -(g.dot(&step) + 0.5 * step.dot(&(&a * &step)));
        let accepted = match p.cost(&trial) {
            Some(c) if c < cost && predicted > 0.0 => Some(c),
            _ => None,
        };
        match accepted {
            Some(new_cost) => {
                let rho = (cost - new_cost) / predicted;
                let decrease = (cost - new_cost) / cost.max(f64::MIN_POSITIVE);
                match p.normal_equations(&trial) {
                    Some((c, a2, g2)) => (cost, a, g) = (c, a2, g2),
                    None => break,
                }
                u = trial;
                mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
                if !on_iteration(iterations, cost) || decrease < settings.relative_decrease {
                    break;
                }
            }
            None => {
                mu *= nu;
                nu *= 2.0;
                // Damping this large means no step along any direction lowers the cost.
                if !on_iteration(iterations, cost) || mu > 1e16 {
                    break;
                }
            }
        }
    }
    Some(Outcome { u, cost, iterations })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's valley as residuals (10 (y - x^2), 1 - x), with its Jacobian.
    struct Rosenbrock;

    impl Problem for Rosenbrock {
        fn cost(&self, u: &[f64]) -> Option<f64> {
            let r = [10.0 * (u[1] - u[0] * u[0]), 1.0 - u[0]];
            Some(0.5 * (r[0] * r[0] + r[1] * r[1]))
        }
        fn normal_equations(&self, u: &[f64]) -> Option<(f64, DMatrix<f64>, DVector<f64>)> {
            let r = DVector::from_vec(vec![10.0 * (u[1] - u[0] * u[0]), 1.0 - u[0]]);
            let j = DMatrix::from_row_slice(2, 2, &[-20.0 * u[0], 10.0, -1.0, 0.0]);
            Some((0.5 * r.norm_squared(), j.transpose() * &j, j.transpose() * r))
        }
    }

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let out = minimise(&Rosenbrock, &[-1.2, 1.0], &[-5.0; 2], &[5.0; 2], Settings::default(), |_, _| true).unwrap();
        assert!((out.u[0] - 1.0).abs() < 1e-6 && (out.u[1] - 1.0).abs() < 1e-6, "{:?}", out.u);
    }

    #[test]
    fn stays_in_bounds_and_stops_on_the_bound() {
        // The minimum (1, 1) is outside x <= 0.5: the bounded minimum has x = 0.5, y = 0.25.
        let out =
            minimise(&Rosenbrock, &[-1.2, 1.0], &[-5.0; 2], &[0.5, 5.0], Settings::default(), |_, _| true).unwrap();
        assert!((out.u[0] - 0.5).abs() < 1e-9 && (out.u[1] - 0.25).abs() < 1e-5, "{:?}", out.u);
    }
}
