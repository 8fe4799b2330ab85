//! Ray-torus intersection in object space: a tube of radius r (`minor`) around the ring of
//! radius R (`major`) in z = 0 about +z. Points are
//! p(phi, psi) = ((R + r cos psi) cos phi, (R + r cos psi) sin phi, r sin psi), with
//! u = phi / 2 pi, v = psi / 2 pi (psi = 0 on the outer equator, pi / 2 on top); the normal
//! (cos psi cos phi, cos psi sin phi, sin psi) points outward and dp/du is azimuthal.
//!
//! # The quartic
//!
//! Along the ray, g(t) = (|p|^2 + R^2 - r^2)^2 - 4 R^2 (p_x^2 + p_y^2) is a quartic, negative
//! inside the tube. It is solved in f64 by root isolation rather than a closed form (whose
//! cancellation loses grazing hits):
//!
//! 1. The ray is clipped to the torus's bounding sphere (radius R + r) and slab
//!    (|z| <= r), and the quartic is expanded about the clipped entry point, so that its
//!    coefficients are formed from a point within the torus's own scale even for distant
//!    rays.
//! 2. The roots of g'' (a quadratic, closed form) split the interval into pieces on which g'
//!    is monotone; a sign change of g' on a piece brackets one root of g', found by
//!    safeguarded Newton-bisection. Those critical points of g split the interval into pieces
//!    on which g is monotone, so each holds at most one root, bracketed by a sign change.
//! 3. The first bracketed root is refined by safeguarded Newton-bisection to f64 precision.
//!
//! Two roots closer than any sampling step (a ray clipping the tube's silhouette) are
//! separated by the critical point between them, so grazing hits are found; only an exact
//! tangency (a double root, measure zero) can be missed.

use super::{LocalHit, REL_ERROR};
use glam::{DVec3, Vec2, Vec3};
use std::f64::consts::PI;

/// The nearest intersection distance of `o + t d` with the torus, for 0 < t < t_max.
pub(super) fn hit_t(major: f32, minor: f32, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let (big_r, r) = (f64::from(major), f64::from(minor));
    let (lo, hi) = clip(big_r, r, o, d, f64::from(t_max))?;
    // g(lo + s) as a polynomial in s, coefficients from the shifted origin.
    let q = o + d * lo;
    let a = d.length_squared();
    let b = 2.0 * q.dot(d);
    let c = q.length_squared() + big_r * big_r - r * r;
    let dd = d.x * d.x + d.y * d.y;
    let e = 2.0 * (q.x * d.x + q.y * d.y);
    let f = q.x * q.x + q.y * q.y;
    let k = 4.0 * big_r * big_r;
    let poly = [c * c - k * f, 2.0 * b * c - k * e, b * b + 2.0 * a * c - k * dd, 2.0 * a * b, a * a];
    // Roots are refined to this fraction of the torus's size (f64 resolves about 1e-16).
    let tol = 1e-13 * (big_r + r);
    let s = first_root(&poly, 0.0, hi - lo, tol)?;
    let t = (lo + s) as f32;
    (t > 0.0 && t < t_max).then_some(t)
}

/// The part of (0, t_max) in which the ray is inside the bounding sphere and slab, or `None`.
fn clip(big_r: f64, r: f64, o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, f64)> {
    // The bounding sphere is widened by one part in 10^9 so that rounding of its own
    // intersection cannot clip a hit on the outer equator.
    let rb = (big_r + r) * (1.0 + 1e-9);
    let a = d.length_squared();
    let b = -o.dot(d);
    let l = o + d * (b / a);
    let disc = a * (rb * rb - l.length_squared());
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let c = o.length_squared() - rb * rb;
    let q = b + b.signum() * disc.sqrt();
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
    let (mut lo, mut hi) = (t0.min(t1), t0.max(t1));
    let rz = r * (1.0 + 1e-9);
    if d.z != 0.0 {
        let (z0, z1) = ((-rz - o.z) / d.z, (rz - o.z) / d.z);
        lo = lo.max(z0.min(z1));
        hi = hi.min(z0.max(z1));
    } else if o.z.abs() > rz {
        return None;
    }
    let lo = lo.max(0.0);
    let hi = hi.min(t_max);
    (lo < hi).then_some((lo, hi))
}

/// Horner evaluation of `c[0] + c[1] x + ...`.
fn eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
}

/// The smallest root of the quartic `c` in (lo, hi], or `None`.
fn first_root(c: &[f64; 5], lo: f64, hi: f64, tol: f64) -> Option<f64> {
    let d1 = [c[1], 2.0 * c[2], 3.0 * c[3], 4.0 * c[4]];
    let d2 = [d1[1], 2.0 * d1[2], 3.0 * d1[3]];
    // Critical points of g' (roots of the quadratic g'') split (lo, hi) into pieces where g'
    // is monotone.
    let mut breaks = [hi; 4];
    let mut nb = 1;
    breaks[0] = lo;
    for x in quadratic_roots(d2[0], d2[1], d2[2]).into_iter().flatten() {
        if x > lo && x < hi {
            breaks[nb] = x;
            nb += 1;
        }
    }
    breaks[nb] = hi;
    nb += 1;
    // Critical points of g: the roots of g' on those pieces.
    let mut pieces = [hi; 5];
    let mut np = 1;
    pieces[0] = lo;
    for w in breaks[..nb].windows(2) {
        if let Some(x) = bracketed_root(&d1, &d2, w[0], w[1], tol)
            && x > pieces[np - 1]
            && x < hi
        {
            pieces[np] = x;
            np += 1;
        }
    }
    pieces[np] = hi;
    np += 1;
    pieces[..np].windows(2).find_map(|w| {
        let (a, b) = (w[0], w[1]);
        let (ga, gb) = (eval(c, a), eval(c, b));
        if gb == 0.0 {
            // A root exactly at a piece boundary (a tangency, or the interval's end).
            Some(b)
        } else if ga != 0.0 && (ga < 0.0) != (gb < 0.0) {
            bracketed_root(c, &d1, a, b, tol)
        } else {
            None
        }
    })
}

/// The real roots of `c0 + c1 x + c2 x^2` in increasing order, by the non-cancelling formula.
fn quadratic_roots(c0: f64, c1: f64, c2: f64) -> [Option<f64>; 2] {
    if c2 == 0.0 {
        return [(c1 != 0.0).then(|| -c0 / c1), None];
    }
    let disc = c1 * c1 - 4.0 * c2 * c0;
    if disc.is_nan() || disc < 0.0 {
        return [None, None];
    }
    let q = -0.5 * (c1 + c1.signum() * disc.sqrt());
    if q == 0.0 {
        return [Some(0.0), None];
    }
    let (x0, x1) = (q / c2, c0 / q);
    [Some(x0.min(x1)), Some(x0.max(x1))]
}

/// The root of `f` (coefficients) in [a, b] when f(a) and f(b) have opposite signs, by Newton
/// steps kept inside the shrinking bracket (bisection when a step would leave it); `None`
/// without a sign change.
fn bracketed_root(f: &[f64], df: &[f64], a: f64, b: f64, tol: f64) -> Option<f64> {
    let (fa, fb) = (eval(f, a), eval(f, b));
    if fa == 0.0 {
        return Some(a);
    }
    if fb == 0.0 {
        return Some(b);
    }
    if (fa < 0.0) == (fb < 0.0) {
        return None;
    }
    let neg_at_a = fa < 0.0;
    let (mut a, mut b) = (a, b);
    let mut x = 0.5 * (a + b);
    // Bisection alone halves the bracket per step, so 200 steps exhaust f64 for any bracket.
    for _ in 0..200 {
        let fx = eval(f, x);
        if fx == 0.0 {
            return Some(x);
        }
        if (fx < 0.0) == neg_at_a {
            a = x;
        } else {
            b = x;
        }
        let newton = x - fx / eval(df, x);
        let next = if newton > a && newton < b { newton } else { 0.5 * (a + b) };
        if (next - x).abs() <= tol || b - a <= tol {
            return Some(next);
        }
        x = next;
    }
    Some(x)
}

/// The surface data of the hit at distance `t`: the point is recomputed in f64 and put
/// exactly on the torus through its (phi, psi).
pub(super) fn local_hit(major: f32, minor: f32, o: Vec3, d: Vec3, t: f32) -> LocalHit {
    let (big_r, r) = (f64::from(major), f64::from(minor));
    let p = o.as_dvec3() + d.as_dvec3() * f64::from(t);
    let mut phi = p.y.atan2(p.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let radial = p.x.hypot(p.y) - big_r;
    let mut psi = p.z.atan2(radial);
    if psi < 0.0 {
        psi += 2.0 * PI;
    }
    let (sin_phi, cos_phi) = phi.sin_cos();
    let (sin_psi, cos_psi) = psi.sin_cos();
    let ring = big_r + r * cos_psi;
    let on = DVec3::new(ring * cos_phi, ring * sin_phi, r * sin_psi);
    let n = DVec3::new(cos_psi * cos_phi, cos_psi * sin_phi, sin_psi);
    let dpdu = DVec3::new(-sin_phi, cos_phi, 0.0) * (2.0 * PI * ring);
    LocalHit {
        p: on.as_vec3(),
        p_error: REL_ERROR * (major + minor),
        n: n.as_vec3(),
        ns: None,
        uv: Vec2::new((phi / (2.0 * PI)) as f32, (psi / (2.0 * PI)) as f32),
        dpdu: dpdu.as_vec3(),
        tangent: None,
    }
}
