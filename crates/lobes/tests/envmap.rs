//! Environment maps: Mitsuba's mapping, the rotation, the importance sampler against its density,
//! the MIS estimator (white furnace and a single bright texel) and bad input.

use glam::Vec3;
use lobes::bsdf::Bsdf;
use lobes::envmap::{EnvMap, EnvMapErrorKind, direction_to_uv, uv_to_direction};
use lobes::lighting::{power_heuristic, reflected_radiance_env, reflected_radiance_env_visible};
use lobes::rng::Rng;
use lobes::{Frame, Material};
use std::f64::consts::PI;
use std::path::PathBuf;

// ---------------------------------------------------------------------------------------------
// Helpers

/// Mitsuba's inverse mapping, as `write_env()` in shared/anchors/mitsuba_render.py writes it:
/// phi = 2 pi u, d = (sin T sin phi, cos T, -sin T cos phi), theta = pi v.
fn mitsuba_direction(u: f64, v: f64) -> glam::DVec3 {
    let (t, phi) = (PI * v, 2.0 * PI * u);
    glam::DVec3::new(t.sin() * phi.sin(), t.cos(), -t.sin() * phi.cos())
}

/// The same, for a map turned `deg` degrees counter-clockwise about +y seen from above: a feature
/// at map coordinate u is seen at world coordinate u - deg / 360.
fn mitsuba_direction_rotated(u: f64, v: f64, deg: f64) -> Vec3 {
    mitsuba_direction(u - deg / 360.0, v).as_vec3()
}

/// Solid angle of a texel of row `y` of an H-row map of width W.
fn texel_solid_angle(w: usize, h: usize, y: usize) -> f64 {
    2.0 * PI / w as f64 * ((PI * y as f64 / h as f64).cos() - (PI * (y + 1) as f64 / h as f64).cos())
}

fn lum(c: Vec3) -> f64 {
    0.2126 * c.x as f64 + 0.7152 * c.y as f64 + 0.0722 * c.z as f64
}

fn material(json: &str) -> Material {
    Material::from_json_str(json, "envmap test").unwrap_or_else(|e| panic!("{e}"))
}

fn uniform_sphere(rng: &mut Rng) -> Vec3 {
    let z = 2.0 * rng.uniform() - 1.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * rng.uniform();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A fresh folder for one test's files, removed when the test ends (pass or fail).
struct TestDir(PathBuf);

impl TestDir {
    fn join(&self, name: impl AsRef<std::path::Path>) -> PathBuf {
        self.0.join(name)
    }
}

impl std::ops::Deref for TestDir {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn test_dir(name: &str) -> TestDir {
    let d = std::env::temp_dir().join(format!("lobes-envmap-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TestDir(d)
}

fn write_image(path: &PathBuf, w: usize, h: usize, data: &[Vec3]) {
    let flat: Vec<f32> = data.iter().flat_map(|c| c.to_array()).collect();
    let img = image::Rgb32FImage::from_raw(w as u32, h as u32, flat).unwrap();
    img.save(path).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
}

/// A sky: gradient toward +y, dim ground, and a small bright sun, all positive.
fn sky(w: usize, h: usize, sun: Vec3, sun_cos: f64, sun_radiance: f32) -> Vec<Vec3> {
    let sun = sun.normalize().as_dvec3();
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let d = mitsuba_direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let s = (0.3 + 0.7 * d.y.max(0.0)) as f32;
            let mut c = Vec3::new(0.6, 0.8, 1.0) * s;
            if d.y < 0.0 {
                c = Vec3::new(0.1, 0.08, 0.05);
            }
            if d.dot(sun) > sun_cos {
                c += Vec3::splat(sun_radiance);
            }
            out.push(c);
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// 1. The mapping

#[test]
fn mapping_round_trips() {
    let mut rng = Rng::new(1);
    for _ in 0..20_000 {
        let d = uniform_sphere(&mut rng);
        let [u, v] = direction_to_uv(d).unwrap();
        assert!((0.0..1.0).contains(&u) && (0.0..=1.0).contains(&v), "{d} -> ({u}, {v})");
        let back = uv_to_direction(u, v);
        assert!((back - d).length() < 2e-5, "{d} -> ({u}, {v}) -> {back}");
        // Non-unit input maps to the same coordinates.
        let [u2, v2] = direction_to_uv(d * 3.5).unwrap();
        assert!((u2 - u).abs() < 1e-6 && (v2 - v).abs() < 1e-6);
    }
    for _ in 0..20_000 {
        let (u, v) = (rng.uniform(), 0.001 + 0.998 * rng.uniform());
        let [u2, v2] = direction_to_uv(uv_to_direction(u, v)).unwrap();
        let du = (u2 - u).abs().min(1.0 - (u2 - u).abs()); // u wraps at 1
        assert!(du < 1e-5 && (v2 - v).abs() < 1e-5, "({u}, {v}) -> ({u2}, {v2})");
    }
    // With a rotation, world <-> uv still round-trips.
    let env = EnvMap::from_rgb(8, 4, vec![Vec3::ONE; 32], 37.0).unwrap();
    for _ in 0..5_000 {
        let d = uniform_sphere(&mut rng);
        let [u, v] = env.world_to_uv(d).unwrap();
        assert!((env.uv_to_world(u, v) - d).length() < 2e-5);
        assert!((env.map_to_world(env.world_to_map(d)) - d).length() < 1e-5);
    }
    assert_eq!(direction_to_uv(Vec3::ZERO), None);
    assert_eq!(direction_to_uv(Vec3::new(f32::NAN, 0.0, 1.0)), None);
}

#[test]
fn directions_land_where_mitsuba_puts_them() {
    let uv = |d: Vec3| direction_to_uv(d).unwrap();
    let close = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6;
    // u = atan2(d.x, -d.z) / (2 pi) mod 1, v = acos(d.y) / pi.
    assert!(close(uv(Vec3::new(0.0, 0.0, -1.0)), [0.0, 0.5]), "-z is u = 0 on the horizon");
    assert!(close(uv(Vec3::X), [0.25, 0.5]), "+x is u = 1/4");
    assert!(close(uv(Vec3::Z), [0.5, 0.5]), "+z is u = 1/2");
    assert!(close(uv(-Vec3::X), [0.75, 0.5]), "-x is u = 3/4");
    assert!(uv(Vec3::Y)[1].abs() < 1e-6, "+y is v = 0 (row 0)");
    assert!((uv(-Vec3::Y)[1] - 1.0).abs() < 1e-6, "-y is v = 1 (last row)");
    let s = std::f32::consts::FRAC_1_SQRT_2;
    assert!(close(uv(Vec3::new(s, s, 0.0)), [0.25, 0.25]), "45 degrees up toward +x");

    // Every texel centre of Mitsuba's mapping looks up that texel.
    let (w, h) = (16, 8);
    let data: Vec<Vec3> = (0..w * h).map(|i| Vec3::new((i % w) as f32, (i / w) as f32, 1.0)).collect();
    let env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    for y in 0..h {
        for x in 0..w {
            let d = mitsuba_direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64).as_vec3();
            assert_eq!(env.eval(d), Vec3::new(x as f32, y as f32, 1.0), "texel ({x}, {y}) from {d}");
            assert!((env.texel_direction(x, y) - d).length() < 1e-6);
        }
    }
    // Row 0 holds the zenith, the last row the nadir; directions need not be unit length.
    assert_eq!(env.eval(Vec3::new(0.01, 1.0, 0.0)).y, 0.0);
    assert_eq!(env.eval(Vec3::new(0.01, -1.0, 0.0)).y, (h - 1) as f32);
    assert_eq!(env.eval(Vec3::new(0.0, 0.0, -5.0) + Vec3::new(0.01, 0.01, 0.0)), Vec3::new(0.0, 3.0, 1.0));
    assert_eq!(env.eval(Vec3::ZERO), Vec3::ZERO);
}

#[test]
fn rotation_moves_a_bright_texel_counter_clockwise_seen_from_above() {
    let (w, h) = (64, 32);
    let (x0, y0) = (40, 11);
    let mut data = vec![Vec3::ZERO; w * h];
    data[y0 * w + x0] = Vec3::splat(100.0);
    let centre_u = (x0 as f64 + 0.5) / w as f64;
    let centre_v = (y0 as f64 + 0.5) / h as f64;
    for deg in [0.0f32, 90.0, -30.0, 137.5, 360.0] {
        let env = EnvMap::from_rgb(w, h, data.clone(), deg).unwrap();
        assert_eq!(env.rotation_deg(), deg);
        let seen = mitsuba_direction_rotated(centre_u, centre_v, deg as f64);
        assert_eq!(env.eval(seen), Vec3::splat(100.0), "rotation {deg}: the texel is seen at {seen}");
        assert!((env.texel_direction(x0, y0) - seen).length() < 1e-5);
        // Its world u moved by -deg/360.
        let [u, _] = env.world_to_uv(seen).unwrap();
        assert!((u as f64 - centre_u).abs() < 1e-5, "{u}");
        let [uw, _] = direction_to_uv(seen).unwrap();
        let expect = (centre_u - deg as f64 / 360.0).rem_euclid(1.0);
        assert!((uw as f64 - expect).abs() < 1e-5, "rotation {deg}: world u {uw}, expected {expect}");
        // Every sample of this one-texel map comes from the turned texel.
        let mut rng = Rng::new(7);
        for _ in 0..2000 {
            let (d, l, pdf) = env.sample([rng.uniform(), rng.uniform()]).unwrap();
            assert_eq!(l, Vec3::splat(100.0));
            assert!(d.dot(seen) > (2.0 * PI / w as f64).cos() as f32, "rotation {deg}: sample {d} far from {seen}");
            assert!(pdf > 0.0);
        }
        if deg == 90.0 {
            // The turn is counter-clockwise seen from above: +z goes to +x, +x to -z.
            assert!((env.map_to_world(Vec3::Z) - Vec3::X).length() < 1e-6);
            assert!((env.map_to_world(Vec3::X) + Vec3::Z).length() < 1e-6);
            assert!((env.map_to_world(Vec3::Y) - Vec3::Y).length() < 1e-6);
            // And the unrotated direction of the texel is now dark.
            assert_eq!(env.eval(mitsuba_direction(centre_u, centre_v).as_vec3()), Vec3::ZERO);
        }
    }
    let mut env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    env.set_rotation_deg(90.0).unwrap();
    assert_eq!(env.eval(mitsuba_direction_rotated(centre_u, centre_v, 90.0)), Vec3::splat(100.0));
    assert!(env.set_rotation_deg(f32::NAN).is_err());
}

// ---------------------------------------------------------------------------------------------
// 2. The sampler against its density

/// The chi-square harness's grid is in theta about +z and phi = atan2(y, x); this orthogonal map
/// sends the environment's +y to +z and its Mitsuba azimuth atan2(d.x, -d.z) to phi, so texel
/// columns fall on sector edges.
fn to_chi2(d: Vec3) -> Vec3 {
    Vec3::new(-d.z, d.x, d.y)
}

fn from_chi2(w: Vec3) -> Vec3 {
    Vec3::new(w.y, w.z, -w.x)
}

#[test]
fn sampler_passes_the_chi_square_harness() {
    // 12 x 6 texels, all lit, luminance over three decades, turned 30 degrees (a whole column, so
    // the column edges stay on the harness's 24 sectors). The harness integrates the density with
    // adaptive quadrature, which is exact where pdf sin(theta) is constant (inside a texel) and
    // on cell edges, but converges slowly across a jump inside a cell. Row edges at 60, 90 and 120
    // degrees fall on ring edges of a 20-ring grid (cos = 0.5, 0, -0.5); those at 30 and 150
    // degrees cannot, so the polar rows are scaled to make pdf continuous there
    // (L_0 sin 15 = L_1 sin 45, likewise rows 5 and 4): every other texel is free.
    let (w, h) = (12, 6);
    let mut rng = Rng::new(11);
    let mut data: Vec<Vec3> = (0..w * h)
        .map(|_| {
            let s = 10f32.powf(3.0 * rng.uniform() - 1.5);
            Vec3::new(s * (0.5 + rng.uniform()), s * (0.5 + rng.uniform()), s * (0.5 + rng.uniform()))
        })
        .collect();
    let ratio = 45f32.to_radians().sin() / 15f32.to_radians().sin();
    for x in 0..w {
        data[x] = data[w + x] * ratio;
        data[5 * w + x] = data[4 * w + x] * ratio;
    }
    let env = EnvMap::from_rgb(w, h, data, 30.0).unwrap();
    let cfg = lobes::chi2::Chi2Config::new(1_000_000, 20, 24, 0xe11);
    let r = lobes::chi2::chi2_test(
        |u| env.sample([u[0], u[1]]).map(|(d, _, _)| to_chi2(d)),
        |w| env.pdf(from_chi2(w)),
        &cfg,
        1,
    );
    assert!(r.passed, "{}", r.report);
    assert!((r.pdf_integral - 1.0).abs() < 1e-6, "{}", r.report);
}

#[test]
fn sampler_matches_the_texel_distribution() {
    // A 64 x 32 sky with a sun and a black band: counts per quarter texel against the exact
    // probabilities luminance x sin(theta_row) / total (uniform in (u, v) inside the texel).
    let (w, h) = (64, 32);
    let mut data = sky(w, h, Vec3::new(0.5, 0.7, 0.5), (4.0f64).to_radians().cos(), 50.0);
    for y in 20..24 {
        for x in 0..w {
            data[y * w + x] = Vec3::ZERO;
        }
    }
    let env = EnvMap::from_rgb(w, h, data.clone(), 0.0).unwrap();
    let weights: Vec<f64> = (0..w * h).map(|i| lum(data[i]) * (PI * ((i / w) as f64 + 0.5) / h as f64).sin()).collect();
    let total: f64 = weights.iter().sum();
    let sub = 2; // sub-bins per texel side
    let (bw, bh) = (w * sub, h * sub);
    let mut expected = vec![0.0f64; bw * bh];
    for by in 0..bh {
        for bx in 0..bw {
            let p = weights[(by / sub) * w + bx / sub] / total / (sub * sub) as f64;
            expected[by * bw + bx] = p;
            // The density integrates to the same over the sub-bin: pdf sin(theta) is constant in
            // a texel, so the integral is pdf(centre) sin(theta_centre) dtheta dphi.
            let (u, v) = ((bx as f64 + 0.5) / bw as f64, (by as f64 + 0.5) / bh as f64);
            let d = mitsuba_direction(u, v).as_vec3();
            let integral = env.pdf(d) as f64 * (PI * v).sin() * (PI / bh as f64) * (2.0 * PI / bw as f64);
            assert!(
                (integral - p).abs() <= 1e-5 * p + 1e-12,
                "sub-bin ({bx}, {by}): pdf integrates to {integral:e}, the texel weights give {p:e}"
            );
        }
    }
    for y in 0..h {
        for x in 0..w {
            let p = weights[y * w + x] / total;
            assert!((env.texel_pdf(x, y) - p).abs() <= 1e-12 + 1e-9 * p);
        }
    }

    let n = 2_000_000usize;
    let mut observed = vec![0u64; bw * bh];
    let mut rng = Rng::new(0x5a);
    let mut worst_pdf = 0.0f64;
    for _ in 0..n {
        let (d, l, pdf) = env.sample([rng.uniform(), rng.uniform()]).expect("a lit map always samples");
        let [u, v] = direction_to_uv(d).unwrap();
        let (bx, by) = (((u * bw as f32) as usize).min(bw - 1), ((v * bh as f32) as usize).min(bh - 1));
        observed[by * bw + bx] += 1;
        // The returned pdf and radiance are the ones pdf() and eval() give for the direction.
        let rel = (env.pdf(d) as f64 / pdf as f64 - 1.0).abs();
        if env.eval(d) == l {
            worst_pdf = worst_pdf.max(rel);
        }
    }
    assert!(worst_pdf < 1e-3, "sample's pdf differs from pdf() by {worst_pdf:e}");

    // Pooled chi-square, referred to the chi-square distribution through Wilson-Hilferty.
    let (mut stat, mut dof, mut pool_o, mut pool_e, mut in_zero) = (0.0, 0usize, 0.0, 0.0, 0u64);
    for (o, p) in observed.iter().zip(&expected) {
        let (o, e) = (*o as f64, p * n as f64);
        if e == 0.0 {
            in_zero += o as u64;
        } else if e < 5.0 {
            pool_o += o;
            pool_e += e;
        } else {
            stat += (o - e) * (o - e) / e;
            dof += 1;
        }
    }
    if pool_e > 0.0 {
        stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        dof += 1;
    }
    dof -= 1;
    // Black texels get no samples (a few may round across an edge from a lit neighbour).
    assert!(in_zero <= 10, "{in_zero} samples in black texels");
    let k = dof as f64;
    let z = ((stat / k).powf(1.0 / 3.0) - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    assert!(z < 3.7, "chi2 = {stat:.1} on {dof} dof (z = {z:.2}): the sampler does not follow the texel weights");
}

#[test]
fn pdf_is_zero_on_black_texels_and_at_the_poles() {
    let (w, h) = (16, 8);
    let mut data = vec![Vec3::ONE; w * h];
    data[3 * w + 5] = Vec3::ZERO;
    let env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    assert_eq!(env.pdf(env.texel_direction(5, 3)), 0.0);
    assert!(env.pdf(env.texel_direction(6, 3)) > 0.0);
    assert_eq!(env.pdf(Vec3::Y), 0.0);
    assert_eq!(env.pdf(Vec3::ZERO), 0.0);
    // A uniform white map is close to uniform on the sphere, 1 / (4 pi), at the equator.
    let white = EnvMap::from_rgb(w, h, vec![Vec3::ONE; w * h], 0.0).unwrap();
    let p = white.pdf(white.texel_direction(0, h / 2)) as f64;
    assert!((p * 4.0 * PI - 1.0).abs() < 0.01, "{p}");
}

// ---------------------------------------------------------------------------------------------
// 3. The MIS estimator

/// sum over strata of f(wi, wo) cos_i, cosine-distributed jittered strata (Malley's method with
/// the polar map): an estimate of the directional albedo independent of every sampler in the
/// crate, with the standard error it would have as plain Monte Carlo (an upper bound).
fn albedo_reference(m: &Material, wo: Vec3, n_side: usize, seed: u64) -> (Vec3, Vec3) {
    let mut rng = Rng::new(seed);
    let (mut s, mut s2) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
    for i in 0..n_side {
        for j in 0..n_side {
            let u1 = (i as f64 + rng.uniform_f64()) / n_side as f64;
            let u2 = (j as f64 + rng.uniform_f64()) / n_side as f64;
            let r = u1.sqrt();
            let phi = 2.0 * PI * u2;
            let wi = glam::DVec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt()).as_vec3();
            // f cos / (cos / pi) = pi f.
            let x = m.eval(wi, wo).as_dvec3() * PI;
            s += x;
            s2 += x * x;
        }
    }
    let n = (n_side * n_side) as f64;
    let mean = s / n;
    let var = (s2 / n - mean * mean).max(glam::DVec3::ZERO) * (n / (n - 1.0));
    (mean.as_vec3(), (var / n).map(f64::sqrt).as_vec3())
}

#[test]
fn white_furnace_gives_the_directional_albedo() {
    let white = EnvMap::from_rgb(64, 32, vec![Vec3::ONE; 64 * 32], 23.0).unwrap();
    let frame = Frame::from_normal_tangent(Vec3::new(0.3, 0.8, -0.5), Vec3::new(1.0, 0.2, 0.0)).unwrap();
    let cases = [
        ("lambert", r#"{"model": "lambert", "albedo": [0.8, 0.5, 0.2]}"#),
        (
            "ward",
            r#"{"model": "ward", "variant": "balanced", "diffuse": 0.1, "specular": [0.5, 0.4, 0.3],
                "alpha_x": 0.15, "alpha_y": 0.35}"#,
        ),
        (
            "ggx cook_torrance",
            r#"{"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.2, "alpha_y": 0.45,
                "fresnel": "none", "shadowing": "smith_correlated"}"#,
        ),
        ("lafortune fit (skin)", "skin"),
    ];
    let wos =
        [Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.55, -0.45, 0.70).normalize(), Vec3::new(-0.9, 0.1, 0.3).normalize()];
    let mut seed = 100;
    for (name, src) in cases {
        let m = if src.starts_with('{') { material(src) } else { Material::preset(src).expect("preset") };
        for wo in wos {
            seed += 1;
            let wo_world = frame.to_world(wo);
            let mut rng = Rng::new(seed);
            let est = reflected_radiance_env_visible(&m, &frame, wo_world, &white, &mut rng, 40_000, |_| true);
            let (reference, ref_se) = albedo_reference(&m, wo, 512, seed ^ 0xabc);
            for c in 0..3 {
                let sigma = (est.std_error[c].powi(2) + ref_se[c].powi(2)).sqrt();
                let diff = (est.mean[c] - reference[c]).abs();
                assert!(
                    diff <= 4.0 * sigma + 1e-4,
                    "{name}, wo {wo}, channel {c}: MIS {} +- {}, reference {} +- {} ({:.1} sigma)",
                    est.mean[c],
                    est.std_error[c],
                    reference[c],
                    ref_se[c],
                    diff / sigma
                );
            }
            if name == "lambert" {
                // Exactly its albedo (the horizon band of MIN_COS carries no measurable energy).
                let albedo = Vec3::new(0.8, 0.5, 0.2);
                for c in 0..3 {
                    let diff = (est.mean[c] - albedo[c]).abs();
                    assert!(diff <= 4.0 * est.std_error[c] + 1e-4, "lambert: {} vs {}", est.mean, albedo);
                }
            }
            // The plain entry point gives the same numbers for the same seed.
            let mut rng = Rng::new(seed);
            let plain = reflected_radiance_env(&m, &frame, wo_world, &white, &mut rng, 1000);
            let mut rng = Rng::new(seed);
            let with = reflected_radiance_env_visible(&m, &frame, wo_world, &white, &mut rng, 1000, |_| true);
            assert!((plain - with.mean).length() <= 1e-6 * (1.0 + plain.length()));
        }
    }
}

#[test]
fn a_single_bright_texel_acts_as_a_point_light() {
    let (w, h) = (256, 128);
    let (x0, y0) = (150, 40);
    let radiance = Vec3::new(3000.0, 2000.0, 1000.0);
    let mut data = vec![Vec3::ZERO; w * h];
    data[y0 * w + x0] = radiance;
    let deg = 45.0;
    let env = EnvMap::from_rgb(w, h, data, deg as f32).unwrap();
    let (uc, vc) = ((x0 as f64 + 0.5) / w as f64, (y0 as f64 + 0.5) / h as f64);
    let wi_world = mitsuba_direction_rotated(uc, vc, deg);
    let omega = texel_solid_angle(w, h, y0);
    // A normal about 40 degrees from the texel, and a viewer on the other side.
    let axis = wi_world.cross(Vec3::Y).normalize();
    let rot = |v: Vec3, a: f32| glam::Quat::from_axis_angle(axis, a) * v;
    let n = rot(wi_world, 0.7);
    let frame = Frame::from_normal_tangent(n, Vec3::new(0.2, 0.1, 1.0)).unwrap();
    let wo_world = rot(n, 0.5);
    let wi = frame.to_local(wi_world);
    let wo = frame.to_local(wo_world);
    assert!(wi.z > 0.6 && wo.z > 0.8);

    for (name, m) in [
        ("lambert", material(r#"{"model": "lambert", "albedo": [0.9, 0.6, 0.3]}"#)),
        (
            "rough ggx",
            material(
                r#"{"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.5, "alpha_y": 0.7,
                    "fresnel": "none", "shadowing": "smith_correlated"}"#,
            ),
        ),
    ] {
        let point = m.eval(wi, wo).as_dvec3() * wi.z as f64 * radiance.as_dvec3() * omega;
        // The exact integral over the texel (midpoint rule, 32 x 32 nodes), for a tight check.
        let mut exact = glam::DVec3::ZERO;
        let k = 32;
        for a in 0..k {
            for b in 0..k {
                let u = (x0 as f64 + (a as f64 + 0.5) / k as f64) / w as f64;
                let v = (y0 as f64 + (b as f64 + 0.5) / k as f64) / h as f64;
                let d = mitsuba_direction_rotated(u, v, deg);
                let l = frame.to_local(d);
                let dw = (PI * v).sin() * (PI / (h * k) as f64) * (2.0 * PI / (w * k) as f64);
                exact += m.eval(l, wo).as_dvec3() * l.z as f64 * radiance.as_dvec3() * dw;
            }
        }
        let mut rng = Rng::new(77);
        let est = reflected_radiance_env_visible(&m, &frame, wo_world, &env, &mut rng, 20_000, |_| true);
        for c in 0..3 {
            let (e, p, x) = (est.mean[c] as f64, point[c], exact[c]);
            // The texel spans about 1.4 degrees: f cos_i varies by about a percent across it, and
            // to first order that averages out.
            assert!((e - p).abs() <= 0.01 * p + 4.0 * est.std_error[c] as f64, "{name} ch {c}: {e} vs point {p}");
            assert!(
                (e - x).abs() <= 1e-3 * x + 4.0 * est.std_error[c] as f64,
                "{name} ch {c}: {e} +- {} vs texel integral {x}",
                est.std_error[c]
            );
        }
        // Occluded, it gives nothing.
        let mut rng = Rng::new(78);
        let dark = reflected_radiance_env_visible(&m, &frame, wo_world, &env, &mut rng, 500, |_| false);
        assert_eq!(dark.mean, Vec3::ZERO);
        // Occluding only the texel's direction, too.
        let mut rng = Rng::new(79);
        let shadow =
            reflected_radiance_env_visible(&m, &frame, wo_world, &env, &mut rng, 500, |d| d.dot(wi_world) < 0.99);
        assert_eq!(shadow.mean, Vec3::ZERO);
    }
    // Seen from below the surface, nothing is reflected; a texel below the horizon lights nothing.
    let m = material(r#"{"model": "lambert"}"#);
    let mut rng = Rng::new(80);
    assert_eq!(reflected_radiance_env(&m, &frame, -n, &env, &mut rng, 100), Vec3::ZERO);
    let flipped = Frame::from_normal_tangent(-n, Vec3::new(0.2, 0.1, 1.0)).unwrap();
    assert_eq!(reflected_radiance_env(&m, &flipped, -wo_world, &env, &mut rng, 2000), Vec3::ZERO);
}

#[test]
fn power_heuristic_is_safe() {
    assert_eq!(power_heuristic(0.0, 1.0), 0.0);
    assert_eq!(power_heuristic(1.0, 0.0), 1.0);
    assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-7);
    assert!((power_heuristic(3.0, 1.0) - 0.9).abs() < 1e-6);
    // No overflow for huge densities.
    assert!((power_heuristic(1e30, 1e30) - 0.5).abs() < 1e-6);
    assert!((power_heuristic(1e-30, 1e30)) < 1e-30);
    assert_eq!(power_heuristic(f32::NAN, 1.0), 0.0);
}

// ---------------------------------------------------------------------------------------------
// 4. Bad input

fn load_err(path: &PathBuf) -> lobes::envmap::EnvMapError {
    match EnvMap::from_file(path, 0.0) {
        Ok(_) => panic!("{} loaded, expected an error", path.display()),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(&path.display().to_string()), "the error does not name the file: {msg}");
            e
        }
    }
}

#[test]
fn valid_files_load() {
    let dir = test_dir("valid");
    let (w, h) = (64, 32);
    let data = sky(w, h, Vec3::new(0.2, 0.9, 0.1), 0.995, 80.0);
    let exr = dir.join("sky.exr");
    write_image(&exr, w, h, &data);
    let env = EnvMap::from_file(&exr, 15.0).unwrap();
    assert!(env.warnings.is_empty(), "{:?}", env.warnings);
    assert_eq!((env.width(), env.height(), env.rotation_deg()), (w, h, 15.0));
    assert_eq!(env.origin(), exr.display().to_string());
    for y in 0..h {
        for x in 0..w {
            assert_eq!(env.texel(x, y), data[y * w + x], "OpenEXR keeps f32 exactly");
        }
    }
    let hdr = dir.join("sky.HDR");
    write_image(&hdr, w, h, &data);
    let env = EnvMap::from_file(&hdr, 0.0).unwrap();
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (env.texel(x, y), data[y * w + x]);
            assert!((a - b).abs().max_element() <= 0.01 * b.max_element(), "RGBE is within 1%: {a} vs {b}");
        }
    }
}

#[test]
fn missing_empty_and_non_image_files_are_clear_errors() {
    let dir = test_dir("missing");
    let e = load_err(&dir.join("no-such-map.exr"));
    assert!(matches!(e.kind, EnvMapErrorKind::Read { .. }), "{e}");
    assert!(e.to_string().contains("cannot read"), "{e}");

    let e = load_err(&dir);
    assert!(matches!(e.kind, EnvMapErrorKind::Read { .. }), "{e}");

    for name in ["empty.exr", "empty.hdr"] {
        let p = dir.join(name);
        std::fs::write(&p, b"").unwrap();
        let e = load_err(&p);
        assert_eq!(e.kind, EnvMapErrorKind::Empty, "{e}");
        assert!(e.to_string().contains("empty"), "{e}");
    }

    let p = dir.join("notes.hdr");
    std::fs::write(&p, "this is not an image\nat all\n").unwrap();
    let e = load_err(&p);
    assert!(matches!(e.kind, EnvMapErrorKind::NotAnImage { .. }), "{e}");
    assert!(
        e.to_string().contains("is not a valid Radiance HDR") && e.to_string().contains("this is not an image"),
        "{e}"
    );

    let p = dir.join("notes.exr");
    std::fs::write(&p, [0u8, 1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    let e = load_err(&p);
    assert!(matches!(e.kind, EnvMapErrorKind::NotAnImage { .. }), "{e}");

    // An OpenEXR file named .hdr says what it really is.
    let exr = dir.join("real.exr");
    write_image(&exr, 8, 4, &[Vec3::ONE; 32]);
    let p = dir.join("real-exr.hdr");
    std::fs::copy(&exr, &p).unwrap();
    let e = load_err(&p);
    assert!(e.to_string().contains("OpenEXR"), "{e}");

    for name in ["sky.png", "sky.jpg", "sky"] {
        let p = dir.join(name);
        std::fs::write(&p, b"whatever").unwrap();
        let e = load_err(&p);
        assert!(matches!(e.kind, EnvMapErrorKind::UnsupportedExtension { .. }), "{e}");
        assert!(e.to_string().contains(".exr") && e.to_string().contains(".hdr"), "{e}");
    }
}

#[test]
fn truncated_files_are_errors_not_panics() {
    let dir = test_dir("truncated");
    let (w, h) = (64, 32);
    let data = sky(w, h, Vec3::new(0.2, 0.9, 0.1), 0.99, 80.0);
    for ext in ["exr", "hdr"] {
        let full = dir.join(format!("full.{ext}"));
        write_image(&full, w, h, &data);
        let bytes = std::fs::read(&full).unwrap();
        let len = bytes.len();
        let mut cuts = vec![4, 12, 40, 100, len / 4, len / 2, len - 100, len - 1];
        cuts.retain(|&c| c > 0 && c < len);
        for cut in cuts {
            let p = dir.join(format!("cut-{cut}.{ext}"));
            std::fs::write(&p, &bytes[..cut]).unwrap();
            let e = load_err(&p);
            assert!(
                matches!(e.kind, EnvMapErrorKind::Corrupt { .. } | EnvMapErrorKind::NotAnImage { .. }),
                "{ext} cut at {cut} of {len}: {e}"
            );
        }
    }
    // A header that promises far more texels than any map may have is refused before decoding.
    let p = dir.join("huge.hdr");
    std::fs::write(&p, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 200000\n").unwrap();
    let e = load_err(&p);
    assert!(matches!(e.kind, EnvMapErrorKind::TooLarge { width: 200000, height: 100000 }), "{e}");
    assert!(e.to_string().contains("200000 x 100000") && e.to_string().contains("16384 x 8192"), "{e}");
    let p = dir.join("wide.hdr");
    std::fs::write(&p, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 8192 +X 32768\n").unwrap();
    assert!(matches!(load_err(&p).kind, EnvMapErrorKind::TooLarge { .. }));
}

#[test]
fn wrong_aspect_is_an_error_naming_the_size() {
    let dir = test_dir("aspect");
    for (ext, w, h) in [("exr", 30, 20), ("hdr", 64, 64), ("exr", 33, 16)] {
        let p = dir.join(format!("map-{w}x{h}.{ext}"));
        write_image(&p, w, h, &vec![Vec3::ONE; w * h]);
        let e = load_err(&p);
        assert_eq!(e.kind, EnvMapErrorKind::WrongAspect { width: w as u64, height: h as u64 }, "{e}");
        let msg = e.to_string();
        assert!(msg.contains(&format!("{w} x {h}")) && msg.contains("twice as wide"), "{msg}");
    }
    let e = EnvMap::from_rgb(10, 10, vec![Vec3::ONE; 100], 0.0).unwrap_err();
    assert!(matches!(e.kind, EnvMapErrorKind::WrongAspect { .. }), "{e}");
    let e = EnvMap::from_rgb(0, 0, vec![], 0.0).unwrap_err();
    assert!(matches!(e.kind, EnvMapErrorKind::WrongAspect { .. }), "{e}");
    let e = EnvMap::from_rgb(8, 4, vec![Vec3::ONE; 31], 0.0).unwrap_err();
    assert!(matches!(e.kind, EnvMapErrorKind::DataLength { found: 31, .. }), "{e}");
    let e = EnvMap::from_rgb(40000, 20000, vec![], 0.0).unwrap_err();
    assert!(matches!(e.kind, EnvMapErrorKind::TooLarge { .. }), "{e}");
    let e = EnvMap::from_rgb(8, 4, vec![Vec3::ONE; 32], f32::INFINITY).unwrap_err();
    assert!(matches!(e.kind, EnvMapErrorKind::BadRotation { .. }), "{e}");
}

#[test]
fn isolated_bad_texels_are_clamped_with_a_warning_and_many_are_an_error() {
    let dir = test_dir("texels");
    let (w, h) = (64, 32); // 2048 texels: up to 2 may be repaired
    let base = vec![Vec3::new(0.5, 0.6, 0.7); w * h];

    // Two isolated texels: one NaN, one with a negative and an infinite channel.
    let mut data = base.clone();
    data[5 * w + 7] = Vec3::new(f32::NAN, 1.0, 1.0);
    data[20 * w + 33] = Vec3::new(-2.0, 0.5, f32::INFINITY);
    let p = dir.join("two-bad.exr");
    write_image(&p, w, h, &data);
    let env = EnvMap::from_file(&p, 0.0).unwrap();
    assert_eq!(env.warnings.len(), 1, "{:?}", env.warnings);
    let warn = &env.warnings[0];
    assert!(
        warn.contains(&p.display().to_string()) && warn.contains("2 of 2048") && warn.contains("set to 0"),
        "{warn}"
    );
    assert_eq!(env.texel(7, 5), Vec3::new(0.0, 1.0, 1.0));
    assert_eq!(env.texel(33, 20), Vec3::new(0.0, 0.5, 0.0));
    let d = env.texel_direction(7, 5);
    assert!(env.eval(d).is_finite() && env.pdf(d).is_finite());
    let mut rng = Rng::new(3);
    for _ in 0..10_000 {
        let (d, l, pdf) = env.sample([rng.uniform(), rng.uniform()]).unwrap();
        assert!(d.is_finite() && l.is_finite() && pdf.is_finite() && pdf > 0.0);
    }

    // One negative texel alone, from memory.
    let mut data = base.clone();
    data[0] = Vec3::new(0.5, -1e-3, 0.5);
    let env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    assert_eq!(env.texel(0, 0), Vec3::new(0.5, 0.0, 0.5));
    assert!(env.warnings[0].contains("1 negative"), "{:?}", env.warnings);

    // Many NaNs (1%): an error naming the file and the counts.
    let mut data = base.clone();
    for i in 0..20 {
        data[i * 97 % (w * h)] = Vec3::splat(f32::NAN);
    }
    let p = dir.join("many-nan.exr");
    write_image(&p, w, h, &data);
    let e = load_err(&p);
    assert!(matches!(e.kind, EnvMapErrorKind::BadTexels { non_finite: 20, negative: 0, total: 2048, .. }), "{e}");
    assert!(e.to_string().contains("20 of 2048"), "{e}");

    // Many negative texels: an error too.
    let mut data = base.clone();
    for i in 0..3 {
        data[i * 301] = Vec3::new(-0.1, 0.2, 0.2);
    }
    let e = EnvMap::from_rgb(w, h, data, 0.0).unwrap_err();
    assert!(matches!(e.kind, EnvMapErrorKind::BadTexels { negative: 3, .. }), "{e}");

    // Black everywhere: cannot be importance-sampled.
    let p = dir.join("black.exr");
    write_image(&p, w, h, &vec![Vec3::ZERO; w * h]);
    let e = load_err(&p);
    assert_eq!(e.kind, EnvMapErrorKind::AllBlack, "{e}");
    assert!(e.to_string().contains("black"), "{e}");
    // Black once the bad texels are cleared counts as black too.
    let mut data = vec![Vec3::ZERO; w * h];
    data[9] = Vec3::splat(f32::NAN);
    assert_eq!(EnvMap::from_rgb(w, h, data, 0.0).unwrap_err().kind, EnvMapErrorKind::AllBlack);
}
