//! Tangent fields: hand-worked values of every source, transforms, undefined points, rotation,
//! parameter checks, and the unit / perpendicular property over random inputs.

use glam::{Affine3A, Quat, Vec2, Vec3, Vec4};
use lobes::Frame;
use lobes_render::tangent::{Rotation, SurfacePoint, TangentField, TangentSource, project_to_tangent_plane};
use lobes_render::texture::{Channel, Encoding, Texture};
use proptest::prelude::*;
use std::f32::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

/// A point on an untransformed shape with normal `n`, no dp/du, uv 0 and no vertex tangent.
fn at(p: Vec3, n: Vec3) -> SurfacePoint {
    SurfacePoint {
        p,
        p_object: p,
        n,
        dpdu: Vec3::ZERO,
        uv: Vec2::ZERO,
        vertex_tangent: None,
        object_to_world: Affine3A::IDENTITY,
    }
}

/// The same shape point seen through `xf`: world position, normal (inverse transpose) and dp/du
/// transformed, object position kept.
fn transformed(sp: SurfacePoint, xf: Affine3A) -> SurfacePoint {
    let normal_matrix = xf.matrix3.inverse().transpose();
    SurfacePoint {
        p: xf.transform_point3(sp.p_object),
        n: (normal_matrix * sp.n).normalize(),
        dpdu: xf.transform_vector3(sp.dpdu),
        object_to_world: xf,
        ..sp
    }
}

fn field(source: TangentSource) -> TangentField {
    TangentField::new(source, Rotation::None).unwrap()
}

fn assert_close(got: Option<Vec3>, want: Vec3) {
    let got = got.unwrap_or_else(|| panic!("no tangent, expected {want}"));
    assert!((got - want).length() < 1e-5, "got {got}, expected {want}");
}

const RADIAL: TangentSource = TangentSource::Radial { axis: Vec3::Z, centre: Vec3::ZERO };
const CONCENTRIC: TangentSource = TangentSource::Concentric { axis: Vec3::Z, centre: Vec3::ZERO };

#[test]
fn radial_and_concentric_on_a_disc() {
    let (radial, concentric) = (field(RADIAL), field(CONCENTRIC));
    let sp = at(Vec3::X, Vec3::Z);
    assert_close(radial.tangent(&sp), Vec3::X);
    assert_close(concentric.tangent(&sp), Vec3::Y);
    // At (0, 2, 0): outward is +y, counter-clockwise about +z is -x.
    let sp = at(Vec3::new(0.0, 2.0, 0.0), Vec3::Z);
    assert_close(radial.tangent(&sp), Vec3::Y);
    assert_close(concentric.tangent(&sp), -Vec3::X);
    // An off-origin centre and an unnormalised axis: at (2, 1, 0) around (1, 1, 0).
    let off = field(TangentSource::Radial { axis: Vec3::new(0.0, 0.0, 3.0), centre: Vec3::new(1.0, 1.0, 0.0) });
    assert_close(off.tangent(&at(Vec3::new(2.0, 1.0, 0.0), Vec3::Z)), Vec3::X);
    // The point's height along the axis does not matter (the direction is from the axis line).
    assert_close(radial.tangent(&at(Vec3::new(1.0, 0.0, 5.0), Vec3::Z)), Vec3::X);
    // Axis flipped: circles turn the other way.
    let flipped = field(TangentSource::Concentric { axis: -Vec3::Z, centre: Vec3::ZERO });
    assert_close(flipped.tangent(&at(Vec3::X, Vec3::Z)), -Vec3::Y);
}

#[test]
fn radial_on_a_sphere_is_projected_onto_the_tangent_plane() {
    // On the unit sphere at 45 degrees latitude, the direction from the z axis (+x) projected onto
    // the tangent plane points down the meridian: (1, 0, -1) / sqrt 2.
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let p = Vec3::new(s, 0.0, s);
    assert_close(field(RADIAL).tangent(&at(p, p)), Vec3::new(s, 0.0, -s));
    // At the equator the radial direction is the normal itself: undefined.
    assert_eq!(field(RADIAL).tangent(&at(Vec3::X, Vec3::X)), None);
    // Concentric is already in the tangent plane: the parallel.
    assert_close(field(CONCENTRIC).tangent(&at(p, p)), Vec3::Y);
}

#[test]
fn transformed_shapes_give_transformed_tangents() {
    // Object rotated 90 degrees about z: object point (1, 0, 0) is at world (0, 1, 0).
    let rot = Affine3A::from_rotation_z(FRAC_PI_2);
    let sp = transformed(at(Vec3::X, Vec3::Z), rot);
    assert_close(field(RADIAL).tangent(&sp), Vec3::Y);
    assert_close(field(CONCENTRIC).tangent(&sp), -Vec3::X);
    // Rotated 90 degrees about x: the disc stands up facing -y; object (1, 0, 0) stays at world
    // (1, 0, 0); the circle's direction object +y becomes world +z.
    let rot = Affine3A::from_rotation_x(FRAC_PI_2);
    let sp = transformed(at(Vec3::X, Vec3::Z), rot);
    assert!((sp.n + Vec3::Y).length() < 1e-6);
    assert_close(field(RADIAL).tangent(&sp), Vec3::X);
    assert_close(field(CONCENTRIC).tangent(&sp), Vec3::Z);
    // Translated far away: the centre moves with the object.
    let xf = Affine3A::from_translation(Vec3::new(10.0, -4.0, 3.0));
    assert_close(field(RADIAL).tangent(&transformed(at(-Vec3::Y, Vec3::Z), xf)), -Vec3::Y);
    // Scaled 2 x 1 x 1 into an ellipse: the concentric field follows the ellipses
    // x^2 / 4 + y^2 = 1. At object (cos a, sin a) the ellipse point is (2 cos a, sin a) and its
    // tangent is (-2 sin a, cos a), normalised; a = 45 degrees gives (-2, 1) / sqrt 5.
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let xf = Affine3A::from_scale(Vec3::new(2.0, 1.0, 1.0));
    let sp = transformed(at(Vec3::new(s, s, 0.0), Vec3::Z), xf);
    assert_close(field(CONCENTRIC).tangent(&sp), Vec3::new(-2.0, 1.0, 0.0) / 5f32.sqrt());
}

#[test]
fn undefined_on_the_axis_line() {
    for f in [field(RADIAL), field(CONCENTRIC)] {
        assert_eq!(f.tangent(&at(Vec3::ZERO, Vec3::Z)), None);
        // Anywhere on the axis line, not only at the centre.
        assert_eq!(f.tangent(&at(Vec3::new(0.0, 0.0, 0.5), Vec3::Z)), None);
    }
    // Near a centre far from the origin, a distance smaller than the coordinates' rounding is
    // the axis: 1e-6 from (5, 5, 0) is under AXIS_EPS x (|q| + |c|) = 1.4e-4.
    let f = field(TangentSource::Radial { axis: Vec3::Z, centre: Vec3::new(5.0, 5.0, 0.0) });
    assert_eq!(f.tangent(&at(Vec3::new(5.0, 5.000001, 0.0), Vec3::Z)), None);
    assert_close(f.tangent(&at(Vec3::new(5.0, 5.01, 0.0), Vec3::Z)), Vec3::Y);
}

#[test]
fn axis_source_is_a_projected_world_direction() {
    let f = field(TangentSource::Axis(Vec3::new(1.0, 0.0, 1.0)));
    assert_close(f.tangent(&at(Vec3::ZERO, Vec3::Z)), Vec3::X);
    // World space: the object's transform does not turn it.
    let sp = transformed(at(Vec3::ZERO, Vec3::Z), Affine3A::from_rotation_z(1.0));
    assert_close(f.tangent(&sp), Vec3::X);
    // Parallel (or anti-parallel) to the normal: undefined.
    let f = field(TangentSource::Axis(Vec3::new(0.0, 0.0, -2.0)));
    assert_eq!(f.tangent(&at(Vec3::ZERO, Vec3::Z)), None);
    // Nearly parallel, below MIN_TANGENT_SIN = 1e-4: undefined; just above: defined.
    let f = field(TangentSource::Axis(Vec3::new(5e-5, 0.0, 1.0)));
    assert_eq!(f.tangent(&at(Vec3::ZERO, Vec3::Z)), None);
    let f = field(TangentSource::Axis(Vec3::new(2e-4, 0.0, 1.0)));
    assert_close(f.tangent(&at(Vec3::ZERO, Vec3::Z)), Vec3::X);
}

#[test]
fn uv_and_mikktspace_sources() {
    let uv = field(TangentSource::Uv);
    let mut sp = at(Vec3::ZERO, Vec3::Z);
    sp.dpdu = Vec3::new(2.0, 0.0, 1.0);
    assert_close(uv.tangent(&sp), Vec3::X);
    // Mitsuba's sphere: dp/du = 2 pi (-y, x, 0) at (x, y, z); at its pole dp/du = 0.
    let p = Vec3::new(0.6, 0.0, 0.8);
    let mut sp = at(p, p);
    sp.dpdu = 2.0 * PI * Vec3::new(-p.y, p.x, 0.0);
    assert_close(uv.tangent(&sp), Vec3::Y);
    assert_eq!(uv.tangent(&at(Vec3::Z, Vec3::Z)), None);
    sp.dpdu = Vec3::new(f32::NAN, 0.0, 0.0);
    assert_eq!(uv.tangent(&sp), None);

    let mikk = field(TangentSource::Mikktspace);
    let mut sp = at(Vec3::ZERO, Vec3::Z);
    assert_eq!(mikk.tangent(&sp), None);
    sp.vertex_tangent = Some(Vec4::new(0.0, 3.0, 0.5, -1.0));
    assert_close(mikk.tangent(&sp), Vec3::Y);
    assert!(mikk.needs_uv() && mikk.source.needs_vertex_tangents());
    assert!(!field(RADIAL).needs_uv());
}

/// A 2 x 2 tangent map: top row (1, 0.5) and (0.5, 1), bottom row (0.5, 0.5) and (1, 1).
fn tangent_map() -> Arc<Texture> {
    let t = |r, g| Vec4::new(r, g, 0.0, 1.0);
    let texels = vec![t(1.0, 0.5), t(0.5, 1.0), t(0.5, 0.5), t(1.0, 1.0)];
    Arc::new(Texture::from_texels("tangent map", 2, 2, texels).unwrap())
}

#[test]
fn tangent_map_encodes_directions_in_the_uv_frame() {
    let map = field(TangentSource::Map(tangent_map()));
    let mut sp = at(Vec3::ZERO, Vec3::Z);
    sp.dpdu = Vec3::X;
    let mut look = |u: f32, v: f32| {
        sp.uv = Vec2::new(u, v);
        map.tangent(&sp)
    };
    // T0 = +x, B0 = z x x = +y.
    assert_close(look(0.25, 0.25), Vec3::X);
    assert_close(look(0.75, 0.25), Vec3::Y);
    assert_eq!(look(0.25, 0.75), None);
    assert_close(look(0.75, 0.75), Vec3::new(1.0, 1.0, 0.0).normalize());
    // Another frame: dp/du = +y gives T0 = +y, B0 = z x y = -x.
    let mut sp = at(Vec3::ZERO, Vec3::Z);
    sp.dpdu = Vec3::Y;
    sp.uv = Vec2::new(0.25, 0.25);
    assert_close(map.tangent(&sp), Vec3::Y);
    sp.uv = Vec2::new(0.75, 0.25);
    assert_close(map.tangent(&sp), -Vec3::X);
    // A NaN texture coordinate: undefined, not NaN.
    sp.uv = Vec2::new(f32::NAN, 0.5);
    assert_eq!(map.tangent(&sp), None);
    // No dp/du: undefined.
    sp.uv = Vec2::new(0.25, 0.25);
    sp.dpdu = Vec3::ZERO;
    assert_eq!(map.tangent(&sp), None);
}

#[test]
fn eight_bit_tangent_map_file_and_its_neutral_texel() {
    let dir = std::env::temp_dir().join(format!("lobes-tangent-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tmap.png");
    image::RgbImage::from_raw(3, 1, vec![255, 128, 0, 128, 128, 0, 127, 127, 0]).unwrap().save(&path).unwrap();
    let tex = Arc::new(Texture::load(&path, Encoding::Linear).unwrap().with_wrap(lobes_render::texture::Wrap::Clamp));
    let map = field(TangentSource::Map(tex));
    let mut sp = at(Vec3::ZERO, Vec3::Z);
    sp.dpdu = Vec3::X;
    sp.uv = Vec2::new(1.0 / 6.0, 0.5);
    // (255, 128): 2 * 128 / 255 - 1 = 0.0039 along B0, a tilt of 0.22 degrees.
    let t = map.tangent(&sp).unwrap();
    assert!(t.x > 0.99999 && (t.y - 0.0039).abs() < 1e-4, "{t}");
    // Both 8-bit neutrals are in the dead zone.
    for u in [0.5, 5.0 / 6.0] {
        sp.uv = Vec2::new(u, 0.5);
        assert_eq!(map.tangent(&sp), None, "u = {u}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rotation_turns_the_tangent_toward_the_bitangent() {
    let sp = at(Vec3::X, Vec3::Z);
    let quarter = TangentField::new(RADIAL, Rotation::Constant(FRAC_PI_2)).unwrap();
    // T = +x, B = n x T = +y.
    assert_close(quarter.tangent(&sp), Vec3::Y);
    let half = TangentField::new(RADIAL, Rotation::Constant(PI)).unwrap();
    assert_close(half.tangent(&sp), -Vec3::X);
    // Concentric turned by -90 degrees is radial again.
    let back = TangentField::new(CONCENTRIC, Rotation::Constant(-FRAC_PI_2)).unwrap();
    assert_close(back.tangent(&sp), Vec3::X);

    // A rotation map: value 0.25 x 360 degrees = 90 degrees; 0.5 with a 90-degree scale = 45.
    let tex = Arc::new(Texture::from_texels("rotation", 1, 1, vec![Vec4::new(0.25, 0.5, 0.0, 1.0)]).unwrap());
    let mapped = TangentField::new(RADIAL, Rotation::map(tex.clone(), Channel::R)).unwrap();
    assert_close(mapped.tangent(&sp), Vec3::Y);
    assert!(mapped.needs_uv());
    let scaled = TangentField::new(RADIAL, Rotation::Map { tex, channel: Channel::G, scale_degrees: 90.0 }).unwrap();
    assert_close(scaled.tangent(&sp), Vec3::new(1.0, 1.0, 0.0).normalize());
    // On a tilted normal, the turn is about that normal.
    let n = Vec3::new(0.0, -1.0, 1.0).normalize();
    let mut sp = at(Vec3::ZERO, n);
    sp.dpdu = Vec3::X;
    let f = TangentField::new(TangentSource::Uv, Rotation::Constant(FRAC_PI_2)).unwrap();
    assert_close(f.tangent(&sp), n.cross(Vec3::X));
    // An undefined source stays undefined after rotation.
    assert_eq!(quarter.tangent(&at(Vec3::ZERO, Vec3::Z)), None);
}

#[test]
fn bad_parameters_are_refused_naming_them() {
    let check = |source: TangentSource, rotation: Rotation, field: &str, words: &str| {
        let e = TangentField::new(source, rotation).unwrap_err();
        assert_eq!(e.field, field);
        assert!(e.to_string().contains(words), "{e}");
    };
    check(TangentSource::Radial { axis: Vec3::ZERO, centre: Vec3::ZERO }, Rotation::None, "axis", "non-zero");
    check(
        TangentSource::Concentric { axis: Vec3::Z, centre: Vec3::new(0.0, f32::NAN, 0.0) },
        Rotation::None,
        "centre",
        "finite",
    );
    check(TangentSource::Axis(Vec3::new(f32::INFINITY, 0.0, 0.0)), Rotation::None, "axis", "finite");
    check(TangentSource::Uv, Rotation::Constant(f32::NAN), "rotation", "finite");
    let tex = tangent_map();
    check(
        TangentSource::Uv,
        Rotation::Map { tex: tex.clone(), channel: Channel::R, scale_degrees: f32::INFINITY },
        "rotation_scale",
        "finite",
    );

    let dir = std::env::temp_dir().join(format!("lobes-tangent-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rgb = dir.join("rgb.png");
    image::RgbImage::from_pixel(1, 1, image::Rgb([255, 128, 0])).save(&rgb).unwrap();
    let srgb = Arc::new(Texture::load(&rgb, Encoding::Srgb).unwrap());
    check(TangentSource::Map(srgb), Rotation::None, "map", "linear encoding");
    let grey = dir.join("grey.png");
    image::GrayImage::from_pixel(1, 1, image::Luma([200])).save(&grey).unwrap();
    let grey = Arc::new(Texture::load(&grey, Encoding::Linear).unwrap());
    check(TangentSource::Map(grey), Rotation::None, "map", "grey.png has 1 channel");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn projection_helper() {
    assert_eq!(project_to_tangent_plane(Vec3::Z, Vec3::new(3.0, 4.0, 7.0)), Some(Vec3::new(0.6, 0.8, 0.0)));
    assert_eq!(project_to_tangent_plane(Vec3::Z, Vec3::ZERO), None);
    assert_eq!(project_to_tangent_plane(Vec3::Z, Vec3::Z), None);
    assert_eq!(project_to_tangent_plane(Vec3::NAN, Vec3::X), None);
    assert_eq!(project_to_tangent_plane(Vec3::Z, Vec3::new(1.0, f32::INFINITY, 0.0)), None);
}

/// A unit vector from three numbers in [-1, 1], or `None` when they are too short to normalise well.
fn unit(v: [f32; 3]) -> Option<Vec3> {
    let v = Vec3::from(v);
    (v.length() > 0.1).then(|| v.normalize())
}

fn vec3() -> impl Strategy<Value = [f32; 3]> {
    [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 20000,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(7),
        ..ProptestConfig::default()
    })]

    /// Whatever the source, transform and rotation, a returned tangent is unit, perpendicular to
    /// the normal and makes a valid frame.
    #[test]
    fn tangents_are_unit_and_perpendicular(
        kind in 0usize..6,
        n in vec3(), p in vec3(), dir in vec3(), centre in vec3(), dpdu in vec3(), vt in vec3(),
        q in [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0],
        scale in [0.2f32..5.0, 0.2f32..5.0, 0.2f32..5.0],
        shift in vec3(),
        uv in [-2.0f32..3.0, -2.0f32..3.0],
        angle in -10.0f32..10.0,
        rot_kind in 0usize..3,
    ) {
        let (Some(n), Some(dir), Some(q)) = (unit(n), unit(dir), Vec4::from(q).try_normalize().map(Quat::from_vec4)) else {
            return Ok(());
        };
        let dir = dir * 3.0;
        let xf = Affine3A::from_scale_rotation_translation(Vec3::from(scale), q, Vec3::from(shift) * 10.0);
        let p_object = Vec3::from(p) * 2.0;
        let sp = SurfacePoint {
            p: xf.transform_point3(p_object),
            p_object,
            n,
            dpdu: Vec3::from(dpdu) * 4.0,
            uv: Vec2::from(uv),
            vertex_tangent: Some(Vec3::from(vt).extend(1.0)),
            object_to_world: xf,
        };
        let centre = Vec3::from(centre);
        let source = match kind {
            0 => TangentSource::Uv,
            1 => TangentSource::Mikktspace,
            2 => TangentSource::Radial { axis: dir, centre },
            3 => TangentSource::Concentric { axis: dir, centre },
            4 => TangentSource::Axis(dir),
            _ => TangentSource::Map(tangent_map()),
        };
        let rotation = match rot_kind {
            0 => Rotation::None,
            1 => Rotation::Constant(angle),
            _ => Rotation::map(tangent_map(), Channel::G),
        };
        let field = TangentField::new(source, rotation).unwrap();
        if let Some(t) = field.tangent(&sp) {
            prop_assert!((t.length() - 1.0).abs() < 2e-6, "|t| = {}", t.length());
            prop_assert!(t.dot(n).abs() < 2e-6, "t.n = {}", t.dot(n));
            let frame = Frame::from_normal_tangent(n, t).unwrap();
            prop_assert!((frame.t - t).length() < 1e-5);
        }
    }

    /// Directions within a few degrees of the normal still project to unit, perpendicular
    /// tangents (the case a single Gram-Schmidt pass gets wrong by up to 1e-4).
    #[test]
    fn nearly_normal_directions_project_cleanly(n in vec3(), perp in vec3(), log_sin in -3.9f32..-1.0, len in 0.01f32..100.0) {
        let (Some(n), Some(perp)) = (unit(n), unit(perp)) else { return Ok(()) };
        let Some(perp) = project_to_tangent_plane(n, perp) else { return Ok(()) };
        let sin = 10f32.powf(log_sin);
        let v = (n * (1.0 - sin * sin).sqrt() + perp * sin) * len;
        let t = project_to_tangent_plane(n, v).unwrap();
        prop_assert!((t.length() - 1.0).abs() < 2e-6 && t.dot(n).abs() < 2e-6, "t = {t}, t.n = {}", t.dot(n));
        prop_assert!((t - perp).length() < 1e-2, "t = {t}, expected about {perp}");
    }
}
