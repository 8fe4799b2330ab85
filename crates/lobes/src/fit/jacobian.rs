//! The Jacobian of a fit's residuals by the space's coordinates: one column per slot, each as long
//! as the residuals in all three channels.
//!
//! Every model but Lafortune: central differences. An RGB component of a parameter changes only
//! its own channel of f (a property every model has, tested in `tests/fit.rs`), so the three
//! components of one parameter are perturbed in one pair of evaluations.
//!
//! Lafortune: the lobes' own derivatives ([`Lobe::gradient`], tied to differences of the value by
//! a test in its file) give df/du at every pair, one pass per lobe; the diffuse term's is 1/pi
//! above the horizons. The column of the pair residuals `T(f cos) - t` is then T's secant along
//! that tangent, `(T(f + a df/du) - T(f - b df/du)) / (a + b)` with the same steps a, b as the
//! differences would take: the chain rule where T is smooth, and still finite where T's own
//! derivative is not (the cube root at f = 0, the diffuse term at its lower bound). The albedo
//! residuals are linear in f, so theirs are the quadrature of df/du, exactly. Where the
//! differences evaluate the whole material twice per parameter (20 evaluations of three lobes for
//! a 3-lobe fit), this is one pass per lobe; it took the 3-lobe fit of iris_purple_gem from
//! 13.2 s to the time `docs/fitting.md` reports.

use super::albedo::ALBEDO_SAMPLES;
use super::space::{LafortuneRole, LobeKey};
use super::{Buffers, Objective, RESIDUAL_BLOCK, Residuals, Space, channel};
use crate::batch::{SoaMut, SoaVec, dot, lobe_gradient_batch};
use crate::bsdf::above;
use crate::material::Material;
use crate::models::lafortune::{Lafortune, Lobe};
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::FRAC_1_PI;
use std::sync::atomic::Ordering;

/// What the analytic columns of a Lafortune fit need besides the residuals: every pair the
/// residuals evaluate (the data's, then the albedo quadrature's), each slot's role, and buffers
/// as long as those pairs.
pub(super) struct Tangents {
    wi: SoaVec,
    wo: SoaVec,
    /// df/d(diffuse) at each pair: 1/pi above both horizons, else 0.
    diffuse: Vec<f32>,
    /// `wi.k wo.k` at each pair for the coefficients cx, cy, cxy (the sum of the first two) and
    /// cz: the factor of their derivatives besides the lobe's `per_base`.
    products: [Vec<f32>; 4],
    roles: Vec<(LafortuneRole, usize)>,
    buffers: Buffers,
}

impl Tangents {
    /// For a Lafortune space; `None` for every other model.
    pub(super) fn new(space: &Space, res: &Residuals) -> Option<Tangents> {
        let roles = space.lafortune_roles()?;
        let d = res.data;
        let (mut wi, mut wo) = (Vec::new(), Vec::new());
        let mut push = |a: &SoaVec, b: &SoaVec| {
            for k in 0..a.len() {
                wi.push(a.get(k));
                wo.push(b.get(k));
            }
        };
        push(&d.wi, &d.wo);
        if let Some((a, _)) = res.albedo {
            push(&a.wi, &a.wo);
        }
        let diffuse = wi.iter().zip(&wo).map(|(&i, &o)| if above(i, o) { FRAC_1_PI } else { 0.0 }).collect();
        let product = |q: fn(Vec3, Vec3) -> f32| wi.iter().zip(&wo).map(|(&i, &o)| q(i, o)).collect();
        let products = [
            product(|i, o| i.x * o.x),
            product(|i, o| i.y * o.y),
            product(|i, o| i.x * o.x + i.y * o.y),
            product(|i, o| i.z * o.z),
        ];
        let buffers = Buffers::new(wi.len());
        Some(Tangents { wi: SoaVec::from_vecs(&wi), wo: SoaVec::from_vecs(&wo), diffuse, products, roles, buffers })
    }
}

/// The Jacobian's columns at `u` (the material `m`, residuals `r`, and for Lafortune f at the
/// data's pairs), in slot order.
pub(super) fn columns(obj: &Objective, u: &[f64], m: &Material, r: &SoaVec, f: Option<&SoaVec>) -> Vec<SoaVec> {
    match (m, &obj.tangents, f) {
        (Material::Lafortune(l), Some(t), Some(f)) => lafortune_columns(obj, t, u, f, l),
        _ => difference_columns(obj, u, r, 1.0),
    }
}

/// The steps ahead and behind `u[i]` of slot `i`'s differences, `scale` times the space's
/// [`Space::difference_step`], inside the bounds.
fn steps(obj: &Objective, u: &[f64], i: usize, lo: &[f64], hi: &[f64], scale: f64) -> (f64, f64) {
    let h = scale * obj.space.difference_step(i, u);
    ((u[i] + h).min(hi[i]) - u[i], u[i] - (u[i] - h).max(lo[i]))
}

/// Central differences, one pair of evaluations per group of slots, with steps `step_scale` times
/// the space's (1 in a fit; the test of the analytic columns takes larger steps, whose
/// differences drown less in f32 rounding).
fn difference_columns(obj: &Objective, u: &[f64], r: &SoaVec, step_scale: f64) -> Vec<SoaVec> {
    let (space, res, buffers) = (obj.space, &obj.res, &obj.buffers);
    let n = res.len();
    let (lo, hi) = space.bounds();
    let columns: Vec<(usize, SoaVec)> = space
        .groups
        .par_iter()
        .flat_map_iter(|group| {
            let (mut up, mut down) = (u.to_vec(), u.to_vec());
            for &i in group {
                let (ahead, behind) = steps(obj, u, i, &lo, &hi, step_scale);
                up[i] = u[i] + ahead;
                down[i] = u[i] - behind;
            }
            let eval = |p: &[f64]| {
                let m = space.material(p).ok()?;
                let mut out = buffers.take();
                match res.residuals(&m, &mut out) {
                    Some(_) => Some(out),
                    None => {
                        buffers.give([out]);
                        None
                    }
                }
            };
            // Where the model refuses one side (a Lafortune lobe past its peak limit), the
            // difference is one-sided from `u`; where it refuses both, the column is zero
            // and the step leaves those parameters alone.
            let (plus, minus, up, down) = match (eval(&up), eval(&down)) {
                (Some(p), Some(m)) => (p, m, up, down),
                (Some(p), None) => (p, r.clone(), up, u.to_vec()),
                (None, Some(m)) => (r.clone(), m, u.to_vec(), down),
                (None, None) => (r.clone(), r.clone(), u.to_vec(), u.to_vec()),
            };
            let cols = group
                .iter()
                .map(|&i| {
                    let width = up[i] - down[i];
                    let mut col = buffers.take();
                    for (c, out) in channels_mut(&mut col).into_iter().enumerate() {
                        if width > 0.0 && super::channels(space.slots[i].channel).any(|k| k == c) {
                            let (p, m) = (channel(&plus, c), channel(&minus, c));
                            for k in 0..n {
                                out[k] = ((f64::from(p[k]) - f64::from(m[k])) / width) as f32;
                            }
                        } else {
                            out.fill(0.0);
                        }
                    }
                    (i, col)
                })
                .collect::<Vec<_>>();
            buffers.give([plus, minus]);
            cols
        })
        .collect();
    let mut cols: Vec<Option<SoaVec>> = vec![None; space.slots.len()];
    for (i, c) in columns {
        cols[i] = Some(c);
    }
    cols.into_iter().map(|c| c.expect("every slot is in one group")).collect()
}

/// `[x, y, z]` of `s`, mutable, as slices.
fn channels_mut(s: &mut SoaVec) -> [&mut [f32]; 3] {
    let SoaMut { x, y, z } = s.view_mut();
    [x, y, z]
}

/// Splits two equally long outputs into blocks of at most `block` pairs: (first pair, outputs).
fn blocks(out: &mut [SoaVec; 2], block: usize) -> Vec<(usize, [SoaMut<'_>; 2])> {
    let [a, b] = out;
    let (mut a, mut b) = (a.view_mut(), b.view_mut());
    let mut blocks = Vec::new();
    let mut start = 0;
    while !a.x.is_empty() {
        let k = block.min(a.x.len());
        let ((ha, ta), (hb, tb)) = (a.split_at(k), b.split_at(k));
        blocks.push((start, [ha, hb]));
        (a, b) = (ta, tb);
        start += k;
    }
    blocks
}

/// The analytic columns of a Lafortune fit (see the module's text).
fn lafortune_columns(obj: &Objective, t: &Tangents, u: &[f64], f: &SoaVec, m: &Lafortune) -> Vec<SoaVec> {
    let (space, res) = (obj.space, &obj.res);
    let d = res.data;
    let n = d.len();
    res.evaluations.fetch_add(t.wi.len() as u64, Ordering::Relaxed);
    // Each lobe's derivatives at every pair, lobe and block in parallel.
    let mut grads: Vec<[SoaVec; 2]> = m.lobes.iter().map(|_| [t.buffers.take(), t.buffers.take()]).collect();
    let tasks: Vec<(Lobe, usize, [SoaMut; 2])> = grads
        .iter_mut()
        .zip(&m.lobes)
        .flat_map(|(g, lobe)| blocks(g, RESIDUAL_BLOCK).into_iter().map(move |(start, out)| (*lobe, start, out)))
        .collect();
    tasks.into_par_iter().for_each(|(lobe, start, [per_base, by_n])| {
        let r = start..start + per_base.x.len();
        lobe_gradient_batch(lobe, t.wi.part(r.clone()), t.wo.part(r), per_base, by_n);
    });
    let (lo, hi) = space.bounds();
    let cols = t
        .roles
        .par_iter()
        .enumerate()
        .map(|(i, &(role, c))| {
            let (ahead, behind) = steps(obj, u, i, &lo, &hi, 1.0);
            // df/du = df/dx dx/du.
            let scale = space.slots[i].coordinate.dx_du(u[i]) as f32;
            let tangent: Vec<f32> = match role {
                LafortuneRole::Diffuse => t.diffuse.iter().map(|g| g * scale).collect(),
                LafortuneRole::Lobe(l, LobeKey::N) => channel(&grads[l][1], c).iter().map(|g| g * scale).collect(),
                LafortuneRole::Lobe(l, key) => {
                    let q = &t.products[match key {
                        LobeKey::Cx => 0,
                        LobeKey::Cy => 1,
                        LobeKey::Cxy => 2,
                        _ => 3,
                    }];
                    channel(&grads[l][0], c).iter().zip(q).map(|(g, q)| g * q * scale).collect()
                }
            };
            let mut col = obj.buffers.take();
            let mut out = channels_mut(&mut col);
            for (k, o) in out.iter_mut().enumerate() {
                if k != c {
                    o.fill(0.0);
                }
            }
            let out = &mut out[c];
            if ahead + behind > 0.0 {
                out[..n].copy_from_slice(&tangent[..n]);
                res.loss.secants(&mut out[..n], &channel(f, c)[..n], &d.wi.z, ahead as f32, behind as f32);
                if let Some((a, s)) = res.albedo {
                    for k in 0..a.len() {
                        let r = k * ALBEDO_SAMPLES..(k + 1) * ALBEDO_SAMPLES;
                        let q = dot(&tangent[n + r.start..n + r.end], &a.weight[r]) as f32;
                        out[n + k] = s * a.inv_scale[k][c] * q;
                    }
                }
            } else {
                out.fill(0.0);
            }
            col
        })
        .collect();
    t.buffers.give(grads.into_iter().flatten());
    cols
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::eval_batch;
    use crate::fit::{FitData, Loss, SpaceOptions};
    use crate::rng::Rng;

    /// The analytic columns of Lafortune fits agree with central differences, for every loss,
    /// isotropic and anisotropic spaces, with and without the albedo term, at the start and at
    /// random points.
    #[test]
    fn analytic_columns_agree_with_differences() {
        for (data_name, lobes, isotropic) in
            [("matte_finished_steel", 3, true), ("ggx_anisotropic", 2, false), ("phong_plastic", 1, true)]
        {
            let m = Material::from_source(data_name).unwrap();
            let data = FitData::from_material(&m, 2048, 3).unwrap();
            let space =
                Space::new("lafortune", &SpaceOptions { lobes: Some(lobes), isotropic, ..SpaceOptions::default() })
                    .unwrap();
            let mut rng = Rng::new(2);
            let points: Vec<Vec<f64>> =
                [space.start(), space.random_start(&mut rng), space.random_start(&mut rng)].into();
            for loss in Loss::ALL {
                for weight in [0.0, 10.0] {
                    let obj = Objective::new(&space, Residuals::with_albedo(&data, loss, weight));
                    assert!(obj.tangents.is_some());
                    for u in &points {
                        let material = space.material(u).unwrap();
                        let (mut r, mut kept) = (obj.buffers.take(), obj.buffers.take());
                        obj.res.residuals_keeping(&material, &mut r, Some(&mut kept)).unwrap();
                        let analytic = columns(&obj, u, &material, &r, Some(&kept));
                        // Steps 5 and 10 times a fit's, combined by Richardson's extrapolation
                        // (to O(h^4) for central differences, O(h^2) for one-sided ones at a
                        // bound): the rounding error is then several times smaller than at a
                        // fit's own steps, and so is the truncation error, which a lobe's
                        // exponent of several hundred makes large over the wider steps.
                        let (lo, hi) = space.bounds();
                        let (d5, d10) = (difference_columns(&obj, u, &r, 5.0), difference_columns(&obj, u, &r, 10.0));
                        let differences: Vec<SoaVec> = (0..space.slots.len())
                            .map(|i| {
                                let central = [5.0, 10.0].iter().all(|&k| {
                                    let (a, b) = steps(&obj, u, i, &lo, &hi, k);
                                    a == b
                                });
                                let (w5, w10) = if central { (4.0 / 3.0, 1.0 / 3.0) } else { (2.0, 1.0) };
                                let mut d = SoaVec::zeros(d5[i].len());
                                for c in 0..3 {
                                    let out = &mut channels_mut(&mut d)[c];
                                    for k in 0..out.len() {
                                        out[k] = w5 * channel(&d5[i], c)[k] - w10 * channel(&d10[i], c)[k];
                                    }
                                }
                                d
                            })
                            .collect();
                        let f_at = |u: &[f64]| {
                            let mut f = SoaVec::zeros(data.len());
                            eval_batch(
                                &space.material(u).unwrap(),
                                data.wi.view(),
                                data.wo.view(),
                                f.view_mut(),
                                false,
                            );
                            f
                        };
                        let f = f_at(u);
                        for (i, (a, d)) in analytic.iter().zip(&differences).enumerate() {
                            let (ahead, behind) = steps(&obj, u, i, &lo, &hi, 10.0);
                            let (mut up, mut down) = (u.clone(), u.clone());
                            up[i] += ahead;
                            down[i] -= behind;
                            let (f_up, f_down) = (f_at(&up), f_at(&down));
                            for c in 0..3 {
                                for (k, (x, y)) in channel(a, c).iter().zip(channel(d, c)).enumerate() {
                                    // Where the step changes f by more than 2% (f all but 0, or
                                    // the diffuse term at its bound), T's secants of f and along
                                    // its tangent are different numbers, neither of them the
                                    // derivative.
                                    let change = |s: &SoaVec| (channel(s, c)[k] - channel(&f, c)[k]).abs();
                                    if k < data.len() && change(&f_up).max(change(&f_down)) > 0.02 * channel(&f, c)[k] {
                                        continue;
                                    }
                                    // So for an albedo: its residual is s (A - A_data) / A_data,
                                    // so A is proportional to r + s.
                                    let s = obj.res.albedo.map_or(0.0, |(_, s)| s);
                                    if k >= data.len()
                                        && (y * (ahead + behind) as f32).abs() > 0.02 * (channel(&r, c)[k] + s).abs()
                                    {
                                        continue;
                                    }
                                    // The differences' own error: the f32 rounding of T over the
                                    // step. A sharp lobe magnifies its base's rounding n-fold:
                                    // matte_finished_steel's start has a lobe of exponent 864.
                                    // ln(1 + f cos) is rounded relative to 1 + f cos, not to itself.
                                    let one = if loss == Loss::Log { 1.0 } else { 0.0 };
                                    let t = channel(&r, c)[k].abs()
                                        + if k < data.len() { channel(&obj.res.target, c)[k].abs() + one } else { 0.0 };
                                    let noise = 2e-5 * f64::from(t) / (ahead + behind);
                                    let err = f64::from(x - y).abs();
                                    assert!(
                                        err <= 2e-2 * f64::from(y.abs()) + noise + 1e-6,
                                        "{data_name}, {}, weight {weight}, slot {}, residual {k}: {x} analytic against {y} by differences (noise {noise})",
                                        loss.name(),
                                        space.slots[i].name
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}
