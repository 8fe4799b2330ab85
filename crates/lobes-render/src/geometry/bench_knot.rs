//! The path race's mesh: a (2, 3) torus-knot tube as Wavefront OBJ text, byte for byte the file
//! that `write_knot` of `../shared/anchors/mitsuba_path.py` writes for Mitsuba 3 (the race script
//! compares the two), so that both renderers read the same triangles.
//!
//! The knot's centre line, for t in [0, 2 pi): r = 0.7 (2 + cos 3t) / 3 * 1.2 and
//! c(t) = (r cos 2t, 0.33 sin 3t + 1.35, r sin 2t). Its tangent is the central difference of c
//! over t +- 1e-4, normalised; the ring's axes are n = normalise(tangent x +y) and
//! b = tangent x n; the tube's points are c + 0.15 (cos s n + sin s b). `N_U` rings of `N_V`
//! points, u along the knot and v around the tube (vt (i / N_U, j / N_V), the seams doubled),
//! vn the ring direction, two triangles per quad. Every operation is the anchor's, in its order, in
//! f64, and printed as C's `%.7f` prints (Rust's `{:.7}` rounds the exact binary value the same
//! way), so that a difference can only come from the last bit of a sine or cosine landing on a
//! rounding boundary of the seventh decimal.
//!
//! Hand-written: it is the anchor's own formula, which no library holds.

use std::fmt::Write;

/// Rings along the knot.
pub const N_U: usize = 720;
/// Points around each ring.
pub const N_V: usize = 40;
/// The tube's radius.
pub const TUBE: f64 = 0.15;

fn curve(t: f64) -> [f64; 3] {
    let r = 0.7 * (2.0 + (3.0 * t).cos()) / 3.0 * 1.2;
    [r * (2.0 * t).cos(), 0.55 * 0.6 * (3.0 * t).sin() + 1.35, r * (2.0 * t).sin()]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalised(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

/// The OBJ text (v, vt, vn and f lines, in the anchor's order, each line ending in a newline).
pub fn bench_knot_obj() -> String {
    let mut out = String::with_capacity(6 << 20);
    let ring_dirs: Vec<[[f64; 3]; N_V]> = (0..N_U)
        .map(|i| {
            let t = i as f64 / N_U as f64 * 2.0 * std::f64::consts::PI;
            let (a, b) = (curve(t + 1e-4), curve(t - 1e-4));
            let tangent = normalised([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
            let n = normalised(cross(tangent, [0.0, 1.0, 0.0]));
            let bn = cross(tangent, n);
            std::array::from_fn(|j| {
                let s = j as f64 / N_V as f64 * 2.0 * std::f64::consts::PI;
                let (c, sn) = (s.cos(), s.sin());
                [c * n[0] + sn * bn[0], c * n[1] + sn * bn[1], c * n[2] + sn * bn[2]]
            })
        })
        .collect();
    for (i, ring) in ring_dirs.iter().enumerate() {
        let c = curve(i as f64 / N_U as f64 * 2.0 * std::f64::consts::PI);
        for d in ring {
            let p = [c[0] + TUBE * d[0], c[1] + TUBE * d[1], c[2] + TUBE * d[2]];
            let _ = writeln!(out, "v {:.7} {:.7} {:.7}", p[0], p[1], p[2]);
        }
    }
    for i in 0..=N_U {
        for j in 0..=N_V {
            let _ = writeln!(out, "vt {:.7} {:.7}", i as f64 / N_U as f64, j as f64 / N_V as f64);
        }
    }
    for ring in &ring_dirs {
        for d in ring {
            let _ = writeln!(out, "vn {:.7} {:.7} {:.7}", d[0], d[1], d[2]);
        }
    }
    for i in 0..N_U {
        for j in 0..N_V {
            let (i1, j1) = ((i + 1) % N_U, (j + 1) % N_V);
            let (v00, v10, v11, v01) = (i * N_V + j + 1, i1 * N_V + j + 1, i1 * N_V + j1 + 1, i * N_V + j1 + 1);
            let (t00, t10, t11, t01) = (
                i * (N_V + 1) + j + 1,
                (i + 1) * (N_V + 1) + j + 1,
                (i + 1) * (N_V + 1) + j + 2,
                i * (N_V + 1) + j + 2,
            );
            let _ = writeln!(out, "f {v00}/{t00}/{v00} {v01}/{t01}/{v01} {v11}/{t11}/{v11}");
            let _ = writeln!(out, "f {v00}/{t00}/{v00} {v11}/{t11}/{v11} {v10}/{t10}/{v10}");
        }
    }
    out
}
