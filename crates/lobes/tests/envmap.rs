//! Environment maps: Mitsuba's mapping and bilinear lookup (against Mitsuba's own emitter), the
//! rotation and scale, the importance sampler against its density, the MIS estimator (white
//! furnace and a single bright texel), the generated maps of `scenes/env/`, and bad input.

use glam::{DVec3, Vec3};
use lobes::bsdf::Bsdf;
use lobes::envmap::{
    EnvMap, EnvMapErrorKind, EnvSampling, bench_sky, direction_to_uv, studio, uv_to_direction, write_exr,
};
use lobes::lighting::{power_heuristic, reflected_radiance_env, reflected_radiance_env_visible};
use lobes::rng::Rng;
use lobes::{Frame, Material};
use std::f64::consts::PI;
use std::path::PathBuf;

// ---------------------------------------------------------------------------------------------
// Helpers

/// Mitsuba's inverse mapping, as `write_env()` in shared/anchors/mitsuba_render.py writes it:
/// phi = 2 pi u, d = (sin T sin phi, cos T, -sin T cos phi), theta = pi v.
fn mitsuba_direction(u: f64, v: f64) -> DVec3 {
    let (t, phi) = (PI * v, 2.0 * PI * u);
    DVec3::new(t.sin() * phi.sin(), t.cos(), -t.sin() * phi.cos())
}

/// The same, for a map turned `deg` degrees counter-clockwise about +y seen from above: a feature
/// at map coordinate u is seen at world coordinate u - deg / 360.
fn mitsuba_direction_rotated(u: f64, v: f64, deg: f64) -> Vec3 {
    mitsuba_direction(u - deg / 360.0, v).as_vec3()
}

/// Where Mitsuba's lookup reads texel (x, y) of a W x H map unblended: u = (x + 1/2) / W,
/// v = y / (H - 1).
fn texel_uv(w: usize, h: usize, x: usize, y: usize) -> (f64, f64) {
    ((x as f64 + 0.5) / w as f64, y as f64 / (h - 1) as f64)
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
            let (u, v) = texel_uv(w, h, x, y);
            let d = mitsuba_direction(u, v);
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

fn data_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn scenes_env(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes/env").join(name)
}

/// A float64 .npy file with `cols` columns (or the given trailing shape), as a flat vector.
fn read_npy(name: &str, shape_tail: &[u64]) -> (Vec<u64>, Vec<f64>) {
    let bytes = std::fs::read(data_file(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = npy.shape().to_vec();
    assert!(shape.ends_with(shape_tail), "{name}: shape {shape:?}, expected ... x {shape_tail:?}");
    (shape, npy.into_vec::<f64>().unwrap())
}

// ---------------------------------------------------------------------------------------------
// 1. The mapping and the lookup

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
    // On the poles u = 0 whatever the signs of the zero components (Mitsuba's atan2(0, 0) = 0).
    for d in [Vec3::Y, Vec3::new(-0.0, 1.0, -0.0), Vec3::new(0.0, 1.0, -0.0), Vec3::new(-0.0, 1.0, 0.0)] {
        assert_eq!(uv(d), [0.0, 0.0], "{d:?} is (0, 0)");
        assert_eq!(uv(-d), [0.0, 1.0], "{:?} is (0, 1)", -d);
    }
    let s = std::f32::consts::FRAC_1_SQRT_2;
    assert!(close(uv(Vec3::new(s, s, 0.0)), [0.25, 0.25]), "45 degrees up toward +x");

    // Every texel's position (Mitsuba's u = (x + 1/2) / W, v = y / (H - 1)) looks up that texel.
    // Row 0's positions are all the zenith, where u is lost (u = 0 there), so that row is looked
    // up a hair below it.
    let (w, h) = (16, 8);
    let data: Vec<Vec3> = (0..w * h).map(|i| Vec3::new((i % w) as f32, (i / w) as f32, 1.0)).collect();
    let env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    for y in 0..h {
        for x in 0..w {
            let (u, v) = texel_uv(w, h, x, y);
            let d = mitsuba_direction(u, if y == 0 { 1e-9 } else { v }).as_vec3();
            let got = env.eval(d);
            // Rounding of the direction to f32 moves the lookup by ~1e-6 texel.
            assert!((got - Vec3::new(x as f32, y as f32, 1.0)).abs().max_element() < 1e-4, "texel ({x}, {y}): {got}");
            assert!((env.texel_direction(x, y) - d).length() < 1e-6);
        }
    }
    assert_eq!(env.eval(Vec3::ZERO), Vec3::ZERO);
}

/// Values worked by hand for an 8 x 4 map whose texel (x, y) holds (x, y, 1); all but the one off
/// the nadir are also what Mitsuba 3.9.1's `envmap` returned for the same map and direction (to
/// 1e-6).
#[test]
fn bilinear_lookup_by_hand() {
    let (w, h) = (8, 4);
    let data: Vec<Vec3> = (0..w * h).map(|i| Vec3::new((i % w) as f32, (i / w) as f32, 1.0)).collect();
    let env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    let at = |u: f64, v: f64| env.eval(mitsuba_direction(u, v).as_vec3());
    let near = |a: Vec3, b: [f32; 3]| (a - Vec3::from_array(b)).abs().max_element() < 2e-5;
    // Along the equator (v = 1/2: halfway between rows 1 and 2, so G = 1.5).
    for (u, r) in [
        (0.0, 3.5),         // the seam: halfway between column 7 (R = 7) and column 0 (R = 0)
        (1.0 / 32.0, 1.75), // a quarter texel right of the seam: 7 x 1/4 + 0 x 3/4
        (1.0 / 16.0, 0.0),  // column 0's centre
        (0.1, 0.3),         // grid 0.8 - 0.5 = 0.3 between columns 0 and 1
        (0.125, 0.5),       // halfway between the centres of columns 0 and 1
        (0.9375, 7.0),      // column 7's centre
        (0.96875, 5.25),    // a quarter texel right of it: 7 x 3/4 + 0 x 1/4
    ] {
        assert!(near(at(u, 0.5), [r, 1.5, 1.0]), "u = {u}: {}", at(u, 0.5));
    }
    // Down column 0 (u = 1/16): rows at v = 0, 1/3, 2/3, 1; v clamps, never wraps.
    for (v, g) in [
        (1e-9, 0.0),
        (0.01, 0.03),
        (1.0 / 6.0, 0.5),
        (0.25, 0.75),
        (1.0 / 3.0, 1.0),
        (0.75, 2.25),
        (0.99, 2.97),
        (1.0, 3.0),
    ] {
        assert!(near(at(1.0 / 16.0, v), [0.0, g, 1.0]), "v = {v}: {}", at(1.0 / 16.0, v));
    }
    // The exact poles have u = 0: the seam blend of row 0 or row 3 (v = 0 above is the pole).
    assert!(near(at(1.0 / 16.0, 0.0), [3.5, 0.0, 1.0]), "{}", at(1.0 / 16.0, 0.0));
    assert!(near(env.eval(Vec3::Y), [3.5, 0.0, 1.0]), "{}", env.eval(Vec3::Y));
    assert!(near(env.eval(-Vec3::Y), [3.5, 3.0, 1.0]), "{}", env.eval(-Vec3::Y));
    // 1e-4 radians off the nadir toward +x: u = 1/4 (grid 1.5). The lookup finds theta as
    // atan2(sin, cos), which keeps the small angle to the pole: G = 3 - 3e-4 / pi (Mitsuba's f32
    // acos(d.y / |d|) rounds d.y / |d| to -1 there and gives G = 3).
    let off_nadir = env.eval(Vec3::new(1e-4, -1.0, 0.0));
    assert!(near(off_nadir, [1.5, 3.0 - 3e-4 / std::f32::consts::PI, 1.0]), "{off_nadir}");
    // Directions need not be unit length.
    assert_eq!(env.eval(Vec3::new(0.0, 0.0, -5.0)), env.eval(Vec3::new(0.0, 0.0, -1.0)));
}

#[test]
fn rotation_moves_a_bright_texel_counter_clockwise_seen_from_above() {
    let (w, h) = (64, 32);
    let (x0, y0) = (40, 11);
    let mut data = vec![Vec3::ZERO; w * h];
    data[y0 * w + x0] = Vec3::splat(100.0);
    let (centre_u, centre_v) = texel_uv(w, h, x0, y0);
    // The lookup is nonzero only within one texel spacing of the texel's position.
    let reach = ((2.0 * PI / w as f64).powi(2) + (PI / (h - 1) as f64).powi(2)).sqrt();
    for deg in [0.0f32, 90.0, -30.0, 137.5, 360.0] {
        let env = EnvMap::from_rgb(w, h, data.clone(), deg).unwrap();
        assert_eq!(env.rotation_deg(), deg);
        let seen = mitsuba_direction_rotated(centre_u, centre_v, deg as f64);
        let peak = env.eval(seen);
        assert!((peak - Vec3::splat(100.0)).abs().max_element() < 0.01, "rotation {deg}: {peak} at {seen}");
        assert!((env.texel_direction(x0, y0) - seen).length() < 1e-5);
        // Its world u moved by -deg/360.
        let [u, _] = env.world_to_uv(seen).unwrap();
        assert!((u as f64 - centre_u).abs() < 1e-5, "{u}");
        let [uw, _] = direction_to_uv(seen).unwrap();
        let expect = (centre_u - deg as f64 / 360.0).rem_euclid(1.0);
        assert!((uw as f64 - expect).abs() < 1e-5, "rotation {deg}: world u {uw}, expected {expect}");
        // Every sample of this one-texel map comes from around the turned texel, with the
        // radiance eval gives there.
        let mut rng = Rng::new(7);
        for _ in 0..2000 {
            let (d, l, pdf) = env.sample([rng.uniform(), rng.uniform()]).unwrap();
            assert!((l - env.eval(d)).abs().max_element() < 0.01, "rotation {deg}: sample {l}, eval {}", env.eval(d));
            assert!(d.dot(seen) > reach.cos() as f32, "rotation {deg}: sample {d} far from {seen}");
            assert!(pdf > 0.0 && l.max_element() > 0.0);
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
    let peak = env.eval(mitsuba_direction_rotated(centre_u, centre_v, 90.0));
    assert!((peak - Vec3::splat(100.0)).abs().max_element() < 0.01, "{peak}");
    assert!(env.set_rotation_deg(f32::NAN).is_err());
}

#[test]
fn scale_multiplies_the_radiance_and_not_the_density() {
    let (w, h) = (64, 32);
    let data = sky(w, h, Vec3::new(0.3, 0.8, -0.2), 0.995, 40.0);
    let plain = EnvMap::from_rgb(w, h, data.clone(), 20.0).unwrap();
    let mut scaled = EnvMap::from_rgb(w, h, data, 20.0).unwrap();
    assert_eq!(scaled.scale(), 1.0);
    scaled.set_scale(2.5).unwrap();
    assert_eq!(scaled.scale(), 2.5);
    let mut rng = Rng::new(21);
    for _ in 0..2000 {
        let d = uniform_sphere(&mut rng);
        assert!((scaled.eval(d) - 2.5 * plain.eval(d)).abs().max_element() <= 1e-6 * plain.eval(d).max_element());
        assert_eq!(scaled.pdf(d), plain.pdf(d));
        let u = [rng.uniform(), rng.uniform()];
        let (a, b) = (plain.sample(u).unwrap(), scaled.sample(u).unwrap());
        assert_eq!((a.0, a.2), (b.0, b.2));
        assert!((b.1 - 2.5 * a.1).abs().max_element() <= 1e-6 * a.1.max_element());
    }
    scaled.set_scale(0.0).unwrap();
    assert_eq!(scaled.eval(Vec3::Y), Vec3::ZERO);
    for bad in [-1.0, f32::NAN, f32::INFINITY] {
        let e = scaled.set_scale(bad).unwrap_err();
        assert!(matches!(e.kind, EnvMapErrorKind::BadScale { .. }), "{e}");
        assert!(e.to_string().contains("scale") && e.to_string().contains("generated map"), "{e}");
    }
    assert_eq!(scaled.scale(), 0.0, "a refused scale leaves the old one");
}

// ---------------------------------------------------------------------------------------------
// 2. Against Mitsuba 3's envmap emitter

/// Mitsuba's (u, v) of a direction, as its `envmap` computes them: u = atan2(x, -z) / (2 pi)
/// mod 1 (0 when x = z = 0), v = acos(y) / pi (the direction is taken as unit length).
fn mitsuba_uv(d: DVec3) -> (f64, f64) {
    let u = if d.x == 0.0 && d.z == 0.0 { 0.0 } else { (d.x.atan2(-d.z) / (2.0 * PI)).rem_euclid(1.0) };
    (u, d.y.clamp(-1.0, 1.0).acos() / PI)
}

/// Compares `env` with one column block of the reference table: row by row, for each channel,
/// |lobes - Mitsuba| <= 1e-5 x the largest value of that channel among the texels within one
/// texel of the direction (at least the four that enter the blend). Returns the largest error in
/// those units and the largest error relative to Mitsuba's value itself.
fn check_against_mitsuba(env: &EnvMap, map: &[Vec3], table: &[f64], col: usize, deg: f64, scale: f32) -> (f64, f64) {
    let (w, h) = (env.width(), env.height());
    let (mut worst_local, mut worst_rel) = (0.0f64, 0.0f64);
    for (i, row) in table.chunks_exact(9).enumerate() {
        let d = DVec3::new(row[0], row[1], row[2]);
        // Mitsuba reads a float32 direction as if it were unit length: its polar angle is
        // acos(y) even where |d| differs from 1 by float32 rounding, which near a pole moves v by
        // far more than the rounding of the lookup itself (1e-7 / sin theta). The unit vector
        // with Mitsuba's own u and v is the direction it looked up; lobes is given that one.
        // Exact poles stay as they are (their u comes from the signs of zeros).
        let (u, v) = mitsuba_uv(d);
        let seen = if d.x == 0.0 && d.z == 0.0 { d } else { mitsuba_direction(u, v) };
        let got = env.eval(seen.as_vec3());
        let want = Vec3::new(row[col] as f32, row[col + 1] as f32, row[col + 2] as f32);
        // The texels around the direction, in the map's frame (map u = world u + deg / 360).
        let gx = ((u + deg / 360.0) * w as f64 - 0.5).round() as i64;
        let gy = (v * (h - 1) as f64).round() as i64;
        let mut local = Vec3::ZERO;
        for dy in -1..=1 {
            for dx in -1..=1 {
                let y = (gy + dy).clamp(0, h as i64 - 1) as usize;
                let x = (gx + dx).rem_euclid(w as i64) as usize;
                local = local.max(map[y * w + x] * scale);
            }
        }
        for c in 0..3 {
            let err = (got[c] - want[c]).abs() as f64;
            let bound = 1e-5 * local[c] as f64;
            assert!(
                err <= bound,
                "row {i}, direction {d} (rotation {deg}, scale {scale}), channel {c}: lobes {} vs Mitsuba {} \
                 (error {err:e}, allowed {bound:e})",
                got[c],
                want[c]
            );
            if local[c] > 0.0 {
                worst_local = worst_local.max(err / local[c] as f64);
            }
            if want[c] > 0.0 {
                worst_rel = worst_rel.max(err / want[c] as f64);
            }
        }
    }
    (worst_local, worst_rel)
}

/// `scripts/mitsuba-envmap-table.py` evaluated Mitsuba 3.9.1's `envmap` emitter (scalar_rgb) on a
/// 32 x 16 map with sharp features at 2133 directions: 2000 uniform, the poles and directions near
/// them, the u = 0 seam and either side of it, texel positions; once as loaded and once with
/// scale 2.5 and to_world = rotate([0, 1, 0], 37.5).
#[test]
fn eval_matches_mitsuba_envmap() {
    let (shape, texels) = read_npy("mitsuba_env_map.npy", &[3]);
    let (h, w) = (shape[0] as usize, shape[1] as usize);
    let map: Vec<Vec3> = texels.chunks_exact(3).map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)).collect();
    assert!(map.iter().zip(texels.chunks_exact(3)).all(|(a, b)| a.as_dvec3() == DVec3::from_slice(b)), "f32 texels");
    let (_, table) = read_npy("mitsuba_env_eval.npy", &[9]);
    assert!(table.len() / 9 >= 2000, "{} rows", table.len() / 9);
    let poles = table.chunks_exact(9).filter(|r| r[0] == 0.0 && r[2] == 0.0).count();
    assert!(poles >= 4, "the table holds the exact poles ({poles} rows)");

    let mut env = EnvMap::from_rgb(w, h, map.clone(), 0.0).unwrap();
    let (local, rel) = check_against_mitsuba(&env, &map, &table, 3, 0.0, 1.0);
    eprintln!("as loaded: largest error {local:.2e} of the local texel scale, {rel:.2e} of the value");

    env.set_rotation_deg(37.5).unwrap();
    env.set_scale(2.5).unwrap();
    let (local, rel) = check_against_mitsuba(&env, &map, &table, 6, 37.5, 2.5);
    eprintln!("rotated 37.5, scale 2.5: largest error {local:.2e} of the local texel scale, {rel:.2e} of the value");

    // The table tells conventions apart: the nearest-texel lookup lobes had before (texel
    // floor(u W), floor(v H)) misses it by far more than the tolerance on most rows.
    let misses = table
        .chunks_exact(9)
        .filter(|r| {
            let (u, v) = mitsuba_uv(DVec3::new(r[0], r[1], r[2]));
            let x = ((u * w as f64) as usize).min(w - 1);
            let y = ((v * h as f64) as usize).min(h - 1);
            (0..3).any(|c| (map[y * w + x][c] as f64 - r[3 + c]).abs() > 1e-3 * r[3 + c])
        })
        .count();
    assert!(misses > table.len() / 9 / 2, "only {misses} rows tell nearest-texel from bilinear");
}

// ---------------------------------------------------------------------------------------------
// 3. The sampler against its density

/// The chi-square harness's grid is in theta about +z and phi = atan2(y, x); this orthogonal map
/// sends the environment's +y to +z and its Mitsuba azimuth atan2(d.x, -d.z) to phi, so patch
/// columns fall on sector edges.
fn to_chi2(d: Vec3) -> Vec3 {
    Vec3::new(-d.z, d.x, d.y)
}

fn from_chi2(w: Vec3) -> Vec3 {
    Vec3::new(w.y, w.z, -w.x)
}

#[test]
fn sampler_passes_the_chi_square_harness() {
    // 8 x 4 texels, all lit, luminance over three decades. The sampler is piecewise constant over
    // the 8 x 3 patches between texel positions: u from (x + 1/2) / 8, v = 0, 1/3, 2/3, 1. Turned
    // 22.5 degrees (half a column), the patch columns start at world u = x / 8, on the edges of
    // the harness's 24 sectors; the patch rows end at 60 and 120 degrees, on ring edges of a
    // 20-ring grid (cos = 0.5, -0.5). The harness integrates the density with adaptive quadrature,
    // exact where pdf sin(theta) is constant (inside a patch), so every cell edge of the density
    // lies on a grid edge.
    let (w, h) = (8, 4);
    let mut rng = Rng::new(11);
    let data: Vec<Vec3> = (0..w * h)
        .map(|_| {
            let s = 10f32.powf(3.0 * rng.uniform() - 1.5);
            Vec3::new(s * (0.5 + rng.uniform()), s * (0.5 + rng.uniform()), s * (0.5 + rng.uniform()))
        })
        .collect();
    let env = EnvMap::from_rgb(w, h, data, 22.5).unwrap();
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

/// The node values of every texel as docs/envmap.md defines them: luminance times sin(theta) at
/// the texel's row, compensated (less the mean luminance over the sphere, clamped at 0) if asked.
fn nodes(data: &[Vec3], w: usize, h: usize, sampling: EnvSampling) -> Vec<f64> {
    let sin = |i: usize| (PI * (i / w) as f64 / (h - 1) as f64).sin();
    let mean = match sampling {
        EnvSampling::Luminance => 0.0,
        EnvSampling::Compensated => {
            (0..w * h).map(|i| lum(data[i]) * sin(i)).sum::<f64>() / (0..w * h).map(sin).sum::<f64>()
        }
    };
    // An excess within a millionth of the mean counts as none (as the map's own tables have it).
    let excess = |l: f64| if l - mean > 1e-6 * mean { l - mean } else { 0.0 };
    (0..w * h).map(|i| excess(lum(data[i])) * sin(i)).collect()
}

/// The bilinear blend of node values `q` at grid point (gx, gy): gx in [0, W) (periodic, column
/// x at gx = x), gy in [0, H - 1].
fn node_blend(q: &[f64], w: usize, h: usize, gx: f64, gy: f64) -> f64 {
    let (x, y) = (gx.floor() as usize % w, (gy.floor() as usize).min(h - 2));
    let (fx, fy) = (gx - gx.floor(), gy - y as f64);
    let x1 = (x + 1) % w;
    let top = q[y * w + x] * (1.0 - fx) + q[y * w + x1] * fx;
    let bottom = q[(y + 1) * w + x] * (1.0 - fx) + q[(y + 1) * w + x1] * fx;
    top * (1.0 - fy) + bottom * fy
}

#[test]
fn sampler_matches_the_bilinear_density() {
    for sampling in [EnvSampling::Luminance, EnvSampling::Compensated] {
        sampler_matches_the_bilinear_density_of(sampling);
    }
}

fn sampler_matches_the_bilinear_density_of(sampling: EnvSampling) {
    // A 64 x 32 sky with a sun and a black band: counts per quarter patch against the exact
    // probabilities of the bilinear density of the node values (a bilinear function's mean over
    // a rectangle inside one patch is its value at the rectangle's centre).
    let (w, h) = (64, 32);
    let rows = h - 1;
    let mut data = sky(w, h, Vec3::new(0.5, 0.7, 0.5), (4.0f64).to_radians().cos(), 50.0);
    for y in 20..24 {
        for x in 0..w {
            data[y * w + x] = Vec3::ZERO;
        }
    }
    let mut env = EnvMap::from_rgb(w, h, data.clone(), 0.0).unwrap();
    env.set_sampling(sampling).unwrap();
    assert_eq!(env.sampling(), sampling);
    let q = nodes(&data, w, h, sampling);
    let weights: Vec<f64> = (0..w * rows)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let x1 = (x + 1) % w;
            0.25 * (q[y * w + x] + q[y * w + x1] + q[(y + 1) * w + x] + q[(y + 1) * w + x1])
        })
        .collect();
    let total: f64 = weights.iter().sum();
    let sub = 2; // sub-bins per patch side
    let (bw, bh) = (w * sub, rows * sub);
    let mut expected = vec![0.0f64; bw * bh];
    for by in 0..bh {
        for bx in 0..bw {
            // Sub-bin (bx, by) is centred on grid point (gx, gy): u = (gx + 1/2) / W, v = gy / (H - 1).
            let (gx, gy) = ((bx as f64 + 0.5) / sub as f64, (by as f64 + 0.5) / sub as f64);
            let p = node_blend(&q, w, h, gx, gy) / total / (sub * sub) as f64;
            expected[by * bw + bx] = p;
            // pdf() is that density in (u, v) over 2 pi^2 sin(theta).
            let (u, v) = ((gx + 0.5) / w as f64, gy / rows as f64);
            let d = mitsuba_direction(u, v).as_vec3();
            let p_uv = env.pdf(d) as f64 * 2.0 * PI * PI * (PI * v).sin();
            let want = p * (bw * bh) as f64;
            assert!(
                (p_uv - want).abs() <= 1e-5 * want + 1e-9,
                "{sampling:?}, sub-bin ({bx}, {by}): pdf gives the density {p_uv:e} in (u, v), the node values {want:e}"
            );
        }
    }
    for y in 0..rows {
        for x in 0..w {
            let p = weights[y * w + x] / total;
            // The node values are stored in f32.
            assert!((env.patch_probability(x, y) - p).abs() <= 1e-6 * p + 1e-12, "{sampling:?}, patch ({x}, {y})");
        }
    }

    let n = 2_000_000usize;
    let mut observed = vec![0u64; bw * bh];
    let mut rng = Rng::new(0x5a);
    let (mut worst_pdf, mut worst_radiance, mut lost) = (0.0f64, 0.0f64, 0u64);
    for _ in 0..n {
        // A draw is lost only when a uniform number rounds onto the edge of a black region (the
        // density is 0 there), a chance of about 1e-7 per draw.
        let Some((d, l, pdf)) = env.sample([rng.uniform(), rng.uniform()]) else {
            lost += 1;
            continue;
        };
        let [u, v] = direction_to_uv(d).unwrap();
        let gx = (u as f64 * w as f64 - 0.5).rem_euclid(w as f64);
        let gy = v as f64 * rows as f64;
        let (bx, by) = (((gx * sub as f64) as usize).min(bw - 1), ((gy * sub as f64) as usize).min(bh - 1));
        observed[by * bw + bx] += 1;
        // The returned pdf and radiance are the ones pdf() and eval() give for the direction, to
        // rounding: the direction is rounded to f32 and looked up again (the density is
        // continuous, so rounding across a patch edge changes it little).
        worst_pdf = worst_pdf.max((env.pdf(d) as f64 / pdf as f64 - 1.0).abs());
        worst_radiance = worst_radiance.max((env.eval(d) - l).abs().max_element() as f64 / 50.0);
    }
    assert!(lost <= 10, "{lost} of {n} draws lost");
    assert!(worst_pdf < 1e-3, "sample's pdf differs from pdf() by {worst_pdf:e}");
    assert!(worst_radiance < 1e-4, "sample's radiance differs from eval() by {worst_radiance:e} of the sun");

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
    // Black patches get no samples (a few may round across an edge from a lit neighbour).
    assert!(in_zero <= 10, "{in_zero} samples in black patches");
    let k = dof as f64;
    let z = ((stat / k).powf(1.0 / 3.0) - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    assert!(
        z < 3.7,
        "{sampling:?}: chi2 = {stat:.1} on {dof} dof (z = {z:.2}): the sampler does not follow the patch weights"
    );
}

#[test]
fn compensation_by_hand() {
    // An 8 x 4 map: rows at theta = 0, 60, 120 and 180 degrees (sin theta = 0, s, s, 0 with
    // s = sqrt(3) / 2), white but for one texel of luminance 9 at (2, 1). Its mean luminance over
    // the sphere weighs rows 1 and 2 alike: (15 + 9) / 16 = 1.5. Compensated, only that texel's
    // node is above 0, (9 - 1.5) s, so each of the four patches around it is drawn with
    // probability 1/4, and the density in (u, v) at the texel is its node over the mean patch
    // weight (4 x q / 4 over 8 x 3 patches): 24, or 24 / (2 pi^2 s) per steradian.
    let (w, h) = (8, 4);
    let mut data = vec![Vec3::ONE; w * h];
    data[w + 2] = Vec3::splat(9.0);
    let mut env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    assert_eq!(env.sampling(), EnvSampling::Compensated, "the default");
    let s = 3f64.sqrt() / 2.0;
    for y in 0..h - 1 {
        for x in 0..w {
            let want = if [(1, 0), (2, 0), (1, 1), (2, 1)].contains(&(x, y)) { 0.25 } else { 0.0 };
            assert!(
                (env.patch_probability(x, y) - want).abs() < 1e-7,
                "patch ({x}, {y}): {}",
                env.patch_probability(x, y)
            );
        }
    }
    let bright = env.texel_direction(2, 1);
    let want = 24.0 / (2.0 * PI * PI * s);
    assert!((env.pdf(bright) as f64 / want - 1.0).abs() < 1e-5, "{} against {want}", env.pdf(bright));
    // White texels away from it are left to the material's sampler; with the luminance density
    // they are drawn.
    let white = env.texel_direction(6, 2);
    assert_eq!(env.pdf(white), 0.0);
    let radiance = env.eval(white);
    env.set_sampling(EnvSampling::Luminance).unwrap();
    assert_eq!(env.sampling(), EnvSampling::Luminance);
    assert!(env.pdf(white) > 0.0);
    assert_eq!(env.eval(white), radiance, "the radiance does not change with the density");
    // Luminance: the nodes are 1 s but 9 s at (2, 1), 24 s in all, so that texel's patches are
    // drawn with (1 + 1 + 1 + 9) / 4 / 24 = 1/8 each, the others with 1/24.
    assert!((env.patch_probability(2, 1) - 0.125).abs() < 1e-7);
    assert!((env.patch_probability(5, 1) - 1.0 / 24.0).abs() < 1e-7);
    // One luminance everywhere has nothing above its mean: the luminance density serves, also
    // where the mean's sums round below the texels' luminance.
    let mut even = EnvMap::from_rgb(w, h, vec![Vec3::splat(0.5); w * h], 0.0).unwrap();
    assert_eq!(even.sampling(), EnvSampling::Luminance);
    even.set_sampling(EnvSampling::Compensated).unwrap();
    assert_eq!(even.sampling(), EnvSampling::Luminance);
    assert!(even.pdf(white) > 0.0);
    for (side, value) in [(32, 0.37f32), (64, 1.0 / 3.0), (256, 7.7), (512, 0.1), (1000, 0.013)] {
        let map =
            EnvMap::from_rgb(2 * side, side, vec![Vec3::new(value, 0.5 * value, 2.0 * value); 2 * side * side], 0.0);
        assert_eq!(map.unwrap().sampling(), EnvSampling::Luminance, "{side} rows of {value}");
    }
    // A file loaded for a density has the tables `set_sampling` would give it.
    let studio = scenes_env("studio.exr");
    let mut rebuilt = EnvMap::from_file(&studio, 10.0).unwrap();
    rebuilt.set_sampling(EnvSampling::Luminance).unwrap();
    let loaded = EnvMap::from_file_sampled(&studio, 10.0, EnvSampling::Luminance).unwrap();
    assert_eq!(loaded.sampling(), EnvSampling::Luminance);
    assert_eq!(loaded.sampling_tables(), rebuilt.sampling_tables());
    assert_ne!(loaded.sampling_tables(), EnvMap::from_file(&studio, 10.0).unwrap().sampling_tables());
    // The names scene files use.
    for s in [EnvSampling::Compensated, EnvSampling::Luminance] {
        assert_eq!(EnvSampling::from_name(s.name()), Some(s));
    }
    assert_eq!(EnvSampling::NAMES[0], EnvSampling::default().name());
    assert_eq!(EnvSampling::from_name("uniform"), None);
}

#[test]
fn compensated_sampling_gives_the_same_light_with_less_noise() {
    // A sky with a sun 30 degrees from the normal: the MIS estimate of the reflected light with
    // the compensated density agrees with the luminance one within the noise, and its standard
    // error is lower, for a diffuse and a glossy material.
    let data = sky(128, 64, Vec3::new(0.4, 0.9, 0.2), (3.0f64).to_radians().cos(), 400.0);
    let mut env = EnvMap::from_rgb(128, 64, data, 0.0).unwrap();
    let frame = Frame::from_normal_tangent(Vec3::new(0.1, 0.9, -0.3), Vec3::new(1.0, 0.0, 0.2)).unwrap();
    // The largest ratio of the standard errors (compensated over luminance) each must reach:
    // measured 0.29 for Lambert, where the sun's samples carry most of the noise, and 0.88 to 0.91
    // for the glossy lobe, whose own samples find the sun.
    let cases = [
        ("lambert", r#"{"model": "lambert", "albedo": [0.8, 0.5, 0.2]}"#, 0.5),
        (
            "glossy ggx",
            r#"{"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.05, "alpha_y": 0.3,
                "fresnel": "none", "shadowing": "smith_separable"}"#,
            1.0,
        ),
    ];
    for (name, src, bound) in cases {
        let m = material(src);
        for (i, wo) in [Vec3::Z, Vec3::new(0.5, -0.3, 0.8).normalize()].into_iter().enumerate() {
            let wo_world = frame.to_world(wo);
            let mut est = Vec::new();
            for sampling in [EnvSampling::Luminance, EnvSampling::Compensated] {
                env.set_sampling(sampling).unwrap();
                let mut rng = Rng::new(900 + i as u64);
                est.push(reflected_radiance_env_visible(&m, &frame, wo_world, &env, &mut rng, 40_000, |_| true));
            }
            let (plain, comp) = (&est[0], &est[1]);
            for c in 0..3 {
                let sigma = (plain.std_error[c].powi(2) + comp.std_error[c].powi(2)).sqrt();
                let diff = (plain.mean[c] - comp.mean[c]).abs();
                assert!(
                    diff <= 4.0 * sigma,
                    "{name}, wo {wo}, channel {c}: luminance {} +- {}, compensated {} +- {}",
                    plain.mean[c],
                    plain.std_error[c],
                    comp.mean[c],
                    comp.std_error[c]
                );
            }
            let ratio = comp.std_error.length() / plain.std_error.length();
            eprintln!("{name}, wo {wo}: standard error compensated / luminance = {ratio:.3}");
            assert!(ratio < bound, "{name}, wo {wo}: compensated / luminance standard error {ratio:.3}");
        }
    }
}

#[test]
fn pdf_vanishes_where_the_lookup_does_and_at_the_poles() {
    let (w, h) = (16, 8);
    let mut data = vec![Vec3::ONE; w * h];
    // A black 2 x 2 block: the patch between its texels is black throughout.
    for (x, y) in [(5, 3), (6, 3), (5, 4), (6, 4)] {
        data[y * w + x] = Vec3::ZERO;
    }
    // A single black texel: the lookup, and with it the density, rises from 0 at its position
    // into lit neighbours.
    data[2 * w + 11] = Vec3::ZERO;
    let env = EnvMap::from_rgb(w, h, data, 0.0).unwrap();
    let patch_centre = mitsuba_direction(6.0 / w as f64, 3.5 / (h - 1) as f64).as_vec3();
    assert_eq!(env.patch_probability(5, 3), 0.0);
    assert_eq!(env.pdf(patch_centre), 0.0);
    assert_eq!(env.eval(patch_centre), Vec3::ZERO);
    // Next to the block, and at the lone black texel, the lookup and the density are both > 0.
    let beside = mitsuba_direction(6.0 / w as f64, 2.5 / (h - 1) as f64).as_vec3();
    assert!(env.pdf(beside) > 0.0 && env.eval(beside).min_element() > 0.0);
    let lone = env.texel_direction(11, 2);
    let off = mitsuba_direction(11.8 / w as f64, 2.3 / (h - 1) as f64).as_vec3();
    assert!(env.eval(off).min_element() > 0.1 && env.pdf(off) > 0.0);
    assert!(env.eval(lone).max_element() < 1e-5 && env.pdf(lone) < 1e-4 * env.pdf(off));
    assert_eq!(env.pdf(Vec3::Y), 0.0);
    assert_eq!(env.pdf(-Vec3::Y), 0.0);
    assert_eq!(env.pdf(Vec3::ZERO), 0.0);
    // A uniform white map is close to uniform on the sphere, 1 / (4 pi), at the equator (the
    // middle of a patch row there).
    let white = EnvMap::from_rgb(w, h, vec![Vec3::ONE; w * h], 0.0).unwrap();
    let p = white.pdf(white.uv_to_world(0.3, 0.5)) as f64;
    assert!((p * 4.0 * PI - 1.0).abs() < 0.01, "{p}");
}

// ---------------------------------------------------------------------------------------------
// 4. The MIS estimator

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
    let (uc, vc) = texel_uv(w, h, x0, y0);
    let wi_world = mitsuba_direction_rotated(uc, vc, deg);
    // The lookup spreads the texel as a tent over one texel spacing each way (du = 1 / W,
    // dv = 1 / (H - 1)); its solid angle is about that of one spacing around the texel.
    let (du, dv) = (1.0 / w as f64, 1.0 / (h - 1) as f64);
    let omega = 2.0 * PI * PI * (PI * vc).sin() * du * dv;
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
        // The exact integral over the tent (midpoint rule, 64 x 64 nodes), for a tight check.
        let mut exact = DVec3::ZERO;
        let k = 64;
        for a in 0..k {
            for b in 0..k {
                let (su, sv) = (2.0 * (a as f64 + 0.5) / k as f64 - 1.0, 2.0 * (b as f64 + 0.5) / k as f64 - 1.0);
                let tent = (1.0 - su.abs()) * (1.0 - sv.abs());
                let (u, v) = (uc + su * du, vc + sv * dv);
                let d = mitsuba_direction_rotated(u, v, deg);
                let l = frame.to_local(d);
                let dw = 2.0 * PI * PI * (PI * v).sin() * (2.0 * du / k as f64) * (2.0 * dv / k as f64);
                exact += m.eval(l, wo).as_dvec3() * l.z as f64 * radiance.as_dvec3() * tent * dw;
            }
        }
        let mut rng = Rng::new(77);
        let est = reflected_radiance_env_visible(&m, &frame, wo_world, &env, &mut rng, 20_000, |_| true);
        for c in 0..3 {
            let (e, p, x) = (est.mean[c] as f64, point[c], exact[c]);
            // The tent spans about 2.8 degrees: f cos_i varies by a few percent across it, and to
            // first order that averages out.
            assert!((e - p).abs() <= 0.01 * p + 4.0 * est.std_error[c] as f64, "{name} ch {c}: {e} vs point {p}");
            assert!(
                (e - x).abs() <= 1e-3 * x + 4.0 * est.std_error[c] as f64,
                "{name} ch {c}: {e} +- {} vs tent integral {x}",
                est.std_error[c]
            );
        }
        // Occluded, it gives nothing.
        let mut rng = Rng::new(78);
        let dark = reflected_radiance_env_visible(&m, &frame, wo_world, &env, &mut rng, 500, |_| false);
        assert_eq!(dark.mean, Vec3::ZERO);
        // Occluding only the texel's surroundings, too.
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
// 5. The generated maps

/// FNV-1a, 64 bits, over the little-endian bytes of the f32 channels, row-major RGB (the checksum
/// `scripts/mitsuba-envmap-table.py` records for Mitsuba's file).
fn fnv1a64(data: &[Vec3]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in data.iter().flat_map(|c| c.to_array()).flat_map(f32::to_le_bytes) {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// `bench_sky` writes the texels `write_env()` of shared/anchors/mitsuba_render.py writes: the
/// checksum, extremes and sun size of Mitsuba's file were recorded by
/// `scripts/mitsuba-envmap-table.py` (the largest difference there was 0: the files are
/// bit-identical), and the committed scenes/env/bench-sky.exr is that map.
#[test]
fn bench_sky_is_the_mitsuba_anchors_map() {
    let text = std::fs::read_to_string(data_file("mitsuba_env_bench_sky.json")).unwrap();
    let want: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (w, h) = (want["width"].as_u64().unwrap() as usize, want["height"].as_u64().unwrap() as usize);
    assert_eq!((w, h), (512, 256));
    let sky = bench_sky(w, h);
    assert_eq!(sky.len(), w * h);
    let max = sky.iter().map(|c| c.max_element()).fold(0.0f32, f32::max);
    let min = sky.iter().map(|c| c.min_element()).fold(f32::INFINITY, f32::min);
    let sun = sky.iter().filter(|c| c.x > 100.0).count();
    // The JSON holds the f32 values printed as f64; compare in f32.
    assert_eq!(max, want["max"].as_f64().unwrap() as f32);
    assert_eq!(min, want["min"].as_f64().unwrap() as f32);
    assert_eq!(sun as u64, want["texels_in_sun"].as_u64().unwrap());
    let sum = format!("{:016x}", fnv1a64(&sky));
    assert_eq!(sum, want["fnv1a64_f32_le_rgb_row_major"].as_str().unwrap(), "texels differ from Mitsuba's file");
    // A known texel by hand: row 0, column 0 looks almost straight up (theta = pi / 512), so the
    // gradient is 0.3 + 0.7 cos(pi / 512) and there is no sun.
    let g = 0.3 + 0.7 * (PI / 512.0).cos();
    assert_eq!(sky[0], DVec3::new(0.6 * g, 0.8 * g, g).as_vec3());

    let committed = EnvMap::from_file(scenes_env("bench-sky.exr"), 0.0).unwrap();
    assert_eq!((committed.width(), committed.height()), (w, h));
    for (i, c) in sky.iter().enumerate() {
        assert_eq!(committed.texel(i % w, i / w), *c, "scenes/env/bench-sky.exr texel {i} (rerun make-envmaps)");
    }
}

#[test]
fn studio_map_is_current_and_lights_what_it_says() {
    let (w, h) = (512, 256);
    let studio_map = studio(w, h);
    let committed = EnvMap::from_file(scenes_env("studio.exr"), 0.0).unwrap();
    assert_eq!((committed.width(), committed.height()), (w, h));
    for (i, c) in studio_map.iter().enumerate() {
        let t = committed.texel(i % w, i / w);
        // Equal up to the last bits the platform's libm may give sin / atan differently.
        assert!((t - *c).abs().max_element() <= 1e-6 * c.max_element(), "scenes/env/studio.exr texel {i}: {t} vs {c}");
    }
    let env = EnvMap::from_rgb(w, h, studio_map, 0.0).unwrap();
    let at = |azimuth: f64, elevation: f64| {
        let (a, e) = (azimuth.to_radians(), elevation.to_radians());
        env.eval(Vec3::new((e.cos() * a.sin()) as f32, e.sin() as f32, (-e.cos() * a.cos()) as f32))
    };
    // The floor is darker than the sky, the softboxes much brighter, the sun brightest.
    let (floor, sky) = (at(70.0, -40.0), at(300.0, 20.0));
    assert!(lum(floor) < 0.1 && lum(sky) > 0.25 && lum(sky) < 0.5, "floor {floor}, sky {sky}");
    let key = at(145.0, 30.0);
    let fill = at(235.0, 12.0);
    let rim = at(20.0, 50.0);
    let sun = at(100.0, 62.0);
    assert!(lum(key) > 10.0 && key.x > key.z, "the key light is bright and warm: {key}");
    assert!(lum(fill) > 3.0 && fill.z > fill.x, "the fill light is cool: {fill}");
    assert!(rim.x > 2.0 * rim.y && lum(rim) > 10.0, "the rim light is orange: {rim}");
    assert!(lum(sun) > 200.0, "the sun: {sun}");
    // The softboxes have edges: a few degrees outside the key light is sky again.
    assert!(lum(at(145.0 + 22.0, 30.0)) < 1.0 && lum(at(145.0, 30.0 + 15.0)) < 1.0);
}

#[test]
fn write_exr_round_trips_and_refuses_bad_data() {
    let dir = test_dir("write-exr");
    let (w, h) = (64, 32);
    let data = sky(w, h, Vec3::new(0.2, 0.9, 0.1), 0.995, 80.0);
    let p = dir.join("sky.exr");
    write_exr(&p, w, h, &data).unwrap();
    let env = EnvMap::from_file(&p, 0.0).unwrap();
    for (i, c) in data.iter().enumerate() {
        assert_eq!(env.texel(i % w, i / w), *c, "32-bit float channels keep every texel");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&*dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 1, "no temporary file is left: {leftovers:?}");

    let e = write_exr(dir.join("short.exr"), w, h, &data[1..]).unwrap_err();
    assert!(e.to_string().contains("short.exr") && e.to_string().contains("2048 RGB values, got 2047"), "{e}");
    let mut bad = data.clone();
    bad[70] = Vec3::new(1.0, f32::NAN, 0.0);
    let e = write_exr(dir.join("nan.exr"), w, h, &bad).unwrap_err();
    assert!(e.to_string().contains("nan.exr") && e.to_string().contains("column 6, row 1"), "{e}");
    bad[70] = Vec3::new(1.0, -1.0, 0.0);
    assert!(write_exr(dir.join("negative.exr"), w, h, &bad).is_err());
    let e = write_exr(dir.join("no-such-folder/sky.exr"), w, h, &data).unwrap_err();
    assert!(e.to_string().contains("no-such-folder/sky.exr"), "{e}");
    assert!(!dir.join("short.exr").exists() && !dir.join("nan.exr").exists());
}

// ---------------------------------------------------------------------------------------------
// 6. Bad input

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

/// Found by fuzzing: a 588-byte OpenEXR file whose header declares tiles of 2^31 bytes made the
/// exr crate reserve gigabytes for one block; the header is checked against the file's size first.
#[test]
fn an_exr_header_declaring_huge_blocks_is_refused() {
    let e = load_err(&data_file("fuzz-huge-tiles.exr")).to_string();
    assert!(e.contains("describes blocks of up to 128849068032 bytes, which a file of 588 bytes cannot hold"), "{e}");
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
    let e = EnvMap::from_rgb(2, 1, vec![Vec3::ONE; 2], 0.0).unwrap_err();
    assert_eq!(e.kind, EnvMapErrorKind::TooSmall { width: 2, height: 1 }, "{e}");
    assert!(e.to_string().contains("2 x 1") && e.to_string().contains("at least 2 rows"), "{e}");
    assert!(EnvMap::from_rgb(4, 2, vec![Vec3::ONE; 8], 0.0).is_ok(), "4 x 2 is the smallest map");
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
