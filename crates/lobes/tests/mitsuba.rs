//! lobes' Cook-Torrance against Mitsuba 3's `roughconductor` on committed reference tables (see
//! tests/data/README.md for how `scripts/mitsuba-reference-table.sh` made them): anisotropic GGX
//! and Beckmann, F = 1, separable Smith G, 4096 pairs each, values f cos_i.

use lobes::batch::{SoaVec, eval_batch};
use lobes::{Bsdf, Material};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn read_npy(name: &str, cols: usize) -> Vec<f64> {
    let bytes = std::fs::read(data(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    assert_eq!(npy.shape()[1], cols as u64, "{name}: columns");
    npy.into_vec::<f64>().unwrap()
}

/// Largest relative difference allowed: both sides compute in f32.
const REL_TOL: f64 = 1e-4;
/// Mitsuba flushes D to 0 where D cos(theta_h) <= 1e-20 (its microfacet.h); lobes computes the
/// tiny true value. Where Mitsuba gives 0, lobes must give less than this.
const ZERO_FLUSH: f64 = 1e-15;

fn check(distribution: &str, ax: f64, ay: f64) {
    let dirs = read_npy("mitsuba_dirs.npy", 6);
    let want = read_npy(&format!("mitsuba_roughconductor_{distribution}_{ax}_{ay}.npy"), 3);
    let n = dirs.len() / 6;
    assert!(n >= 2000, "the table must have at least 2000 pairs, has {n}");
    let m = Material::from_json_str(
        &format!(
            r#"{{"model": "cook_torrance", "distribution": "{distribution}", "alpha_x": {ax}, "alpha_y": {ay},
                "fresnel": "none", "shadowing": "smith_separable"}}"#
        ),
        "mitsuba test",
    )
    .unwrap();
    let v = |r: usize, o: usize| {
        glam::Vec3::new(dirs[6 * r + o] as f32, dirs[6 * r + o + 1] as f32, dirs[6 * r + o + 2] as f32)
    };
    let (wi, wo): (Vec<_>, Vec<_>) = (0..n).map(|r| (v(r, 0), v(r, 3))).unzip();
    let (wi, wo) = (SoaVec::from_vecs(&wi), SoaVec::from_vecs(&wo));
    let mut batch = SoaVec::zeros(n);
    eval_batch(&m, wi.view(), wo.view(), batch.view_mut(), true);
    let (mut worst, mut compared, mut flushed) = (0.0f64, 0, 0);
    for r in 0..n {
        let scalar = m.eval(wi.get(r), wo.get(r)) * wi.get(r).z;
        assert_eq!(scalar, batch.get(r), "row {r}: batch and scalar evaluation differ");
        for c in 0..3 {
            let (got, want) = (batch.get(r)[c] as f64, want[3 * r + c]);
            if want == 0.0 {
                assert!(got < ZERO_FLUSH, "row {r}: Mitsuba gives 0 (flushed), lobes {got}");
                flushed += 1;
                continue;
            }
            let rel = ((got - want) / want).abs();
            assert!(
                rel <= REL_TOL,
                "{distribution} {ax}/{ay} row {r} channel {c}: lobes {got}, Mitsuba {want}, relative {rel:.2e}"
            );
            worst = worst.max(rel);
            compared += 1;
        }
    }
    assert!(compared > 3000, "too few non-zero values compared ({compared}; {flushed} flushed by Mitsuba)");
    eprintln!(
        "{distribution} {ax}/{ay}: {compared} values, worst relative difference {worst:.2e}, {flushed} flushed to 0 by Mitsuba"
    );
}

#[test]
fn ggx_matches_mitsuba_narrow_anisotropic() {
    check("ggx", 0.05, 0.3);
}

#[test]
fn ggx_matches_mitsuba_wide() {
    check("ggx", 0.5, 0.2);
}

#[test]
fn beckmann_matches_mitsuba_narrow_anisotropic() {
    check("beckmann", 0.05, 0.3);
}

#[test]
fn beckmann_matches_mitsuba_wide() {
    check("beckmann", 0.5, 0.2);
}
