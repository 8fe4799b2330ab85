//! Texture loading and lookup: hand-worked bilinear values, wrap modes, the v convention, sRGB
//! decoding, and every kind of bad file.

use glam::{Vec2, Vec3, Vec4};
use image::{ImageBuffer, Luma, Rgb, Rgba};
use lobes_render::texture::{
    Channel, Color, Encoding, MAX_SIDE, Scalar, Texture, TextureError, VOrigin, Wrap, srgb_to_linear,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lobes-texture-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A 2 x 2 texture whose R channel is 0 1 (top row) and 2 3 (bottom row); G = 10 R, B = -R, A = 1.
fn two_by_two() -> Texture {
    let t = |r: f32| Vec4::new(r, 10.0 * r, -r, 1.0);
    Texture::from_texels("2x2", 2, 2, vec![t(0.0), t(1.0), t(2.0), t(3.0)]).unwrap()
}

fn r_at(tex: &Texture, u: f32, v: f32) -> f32 {
    tex.eval(Vec2::new(u, v)).x
}

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn bilinear_at_and_between_texel_centres() {
    let tex = two_by_two();
    // Texel centres: u, v in {0.25, 0.75}; v = 0 is the top row.
    for (u, v, want) in [(0.25, 0.25, 0.0), (0.75, 0.25, 1.0), (0.25, 0.75, 2.0), (0.75, 0.75, 3.0)] {
        assert_eq!(tex.eval(Vec2::new(u, v)), Vec4::new(want, 10.0 * want, -want, 1.0), "at ({u}, {v})");
    }
    // Half-way between the two top centres; between all four; a quarter of the way along u:
    // x = 0.375 * 2 - 0.5 = 0.25 texels from the first centre.
    assert!(close(r_at(&tex, 0.5, 0.25), 0.5, 1e-6));
    assert!(close(r_at(&tex, 0.5, 0.5), 1.5, 1e-6));
    assert!(close(r_at(&tex, 0.375, 0.25), 0.25, 1e-6));
    // (0.375, 0.625): weight 0.25 along u gives 0.25 on the top row and 2.25 on the bottom row;
    // weight 0.75 along v gives 0.25 + 0.75 * (2.25 - 0.25) = 1.75.
    assert!(close(r_at(&tex, 0.375, 0.625), 1.75, 1e-6));
    assert_eq!(tex.eval_channel(Vec2::new(0.75, 0.75), Channel::G), 30.0);
    assert_eq!(tex.eval_channel(Vec2::new(0.75, 0.75), Channel::A), 1.0);
}

#[test]
fn bilinear_reproduces_a_linear_ramp_inside_the_image() {
    // value = x + 10 y at texel (x, y); inside the centres, the lookup is that plane exactly.
    let (w, h) = (5u32, 3u32);
    let texels = (0..h).flat_map(|y| (0..w).map(move |x| Vec4::splat(x as f32 + 10.0 * y as f32))).collect();
    let tex = Texture::from_texels("ramp", w, h, texels).unwrap();
    for i in 0..=20 {
        for j in 0..=20 {
            let u = (0.5 + (w as f32 - 1.0) * i as f32 / 20.0) / w as f32;
            let v = (0.5 + (h as f32 - 1.0) * j as f32 / 20.0) / h as f32;
            let want = (u * w as f32 - 0.5) + 10.0 * (v * h as f32 - 0.5);
            assert!(close(r_at(&tex, u, v), want, 1e-4), "({u}, {v}): {} vs {want}", r_at(&tex, u, v));
        }
    }
}

#[test]
fn v_origin_bottom_flips_the_rows() {
    let tex = two_by_two().with_v_origin(VOrigin::Bottom);
    assert_eq!(tex.v_origin(), VOrigin::Bottom);
    assert_eq!(r_at(&tex, 0.25, 0.25), 2.0);
    assert_eq!(r_at(&tex, 0.75, 0.75), 1.0);
    // v = 0.375 from the bottom is 0.625 from the top: the 1.75 of the test above.
    assert!(close(r_at(&tex, 0.375, 0.375), 1.75, 1e-6));
    assert_eq!(two_by_two().v_origin(), VOrigin::Top);
}

#[test]
fn repeat_wraps_and_clamp_extends_the_edges() {
    let rep = two_by_two();
    assert_eq!(rep.wrap(), Wrap::Repeat);
    let clamp = two_by_two().with_wrap(Wrap::Clamp);
    // At u = 0 (the left edge), repeat blends the last column into the first half and half.
    assert!(close(r_at(&rep, 0.0, 0.25), 0.5, 1e-6));
    assert_eq!(r_at(&clamp, 0.0, 0.25), 0.0);
    // The same at the right edge, and at the top edge along v: rows 1 (2) and 0 (0).
    assert!(close(r_at(&rep, 1.0, 0.25), 0.5, 1e-6));
    assert_eq!(r_at(&clamp, 1.0, 0.25), 1.0);
    assert!(close(r_at(&rep, 0.25, 0.0), 1.0, 1e-6));
    assert_eq!(r_at(&clamp, 0.25, 0.0), 0.0);
    // Outside [0, 1]: repeat is periodic, clamp holds the edge.
    for (u, v) in [(0.25, 0.25), (0.4, 0.7), (0.9, 0.1)] {
        for (du, dv) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 3.0), (-2.0, -5.0)] {
            assert!(close(r_at(&rep, u + du, v + dv), r_at(&rep, u, v), 1e-5), "({u}+{du}, {v}+{dv})");
        }
    }
    assert_eq!(r_at(&clamp, 1.25, 0.25), 1.0);
    assert_eq!(r_at(&clamp, -0.3, 7.0), 2.0);
    assert!(close(r_at(&rep, -0.25, 0.25), 1.0, 1e-6));
    // A NaN coordinate gives NaN (counted by the renderer), not a panic or a made-up value.
    assert!(r_at(&rep, f32::NAN, 0.5).is_nan());
    assert!(r_at(&clamp, 0.5, f32::NAN).is_nan());
    assert!(r_at(&rep, f32::INFINITY, 0.5).is_nan());
}

#[test]
fn srgb_curve_known_values() {
    assert_eq!(srgb_to_linear(0.0), 0.0);
    assert!(close(srgb_to_linear(1.0), 1.0, 1e-6));
    // 128 / 255 = 0.50196: ((0.50196 + 0.055) / 1.055)^2.4 = 0.21586.
    assert!(close(srgb_to_linear(128.0 / 255.0), 0.21586, 1e-5));
    // The linear segment: 10 / 255 = 0.0392 < 0.04045, so 0.0392 / 12.92 = 0.0030353.
    assert!(close(srgb_to_linear(10.0 / 255.0), 0.0030353, 1e-6));
}

#[test]
fn eight_bit_png_decodes_as_srgb_or_linear() {
    let dir = scratch("png8");
    let path = dir.join("c.png");
    let img = ImageBuffer::<Rgba<u8>, _>::from_raw(2, 1, vec![128, 0, 255, 128, 10, 64, 200, 255]).unwrap();
    img.save(&path).unwrap();

    let srgb = Texture::load(&path, Encoding::Srgb).unwrap();
    assert_eq!((srgb.width(), srgb.height(), srgb.channels()), (2, 1, 4));
    assert!(srgb.srgb_decoded());
    let t = srgb.texel(0, 0).unwrap();
    assert!(close(t.x, 0.21586, 1e-5) && t.y == 0.0 && close(t.z, 1.0, 1e-6), "{t}");
    // Alpha is never sRGB-decoded.
    assert!(close(t.w, 128.0 / 255.0, 1e-6));
    assert!(close(srgb.texel(1, 0).unwrap().x, 0.0030353, 1e-6));

    let lin = Texture::load(&path, Encoding::Linear).unwrap();
    assert!(!lin.srgb_decoded());
    let t = lin.texel(0, 0).unwrap();
    assert!(close(t.x, 128.0 / 255.0, 1e-6) && close(t.w, 128.0 / 255.0, 1e-6));
    assert_eq!(lin.texel(2, 0), None);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sixteen_bit_and_grey_pngs() {
    let dir = scratch("png16");
    let path = dir.join("c16.png");
    ImageBuffer::<Rgb<u16>, _>::from_raw(1, 1, vec![32768u16, 65535, 0]).unwrap().save(&path).unwrap();
    let t = Texture::load(&path, Encoding::Srgb).unwrap().texel(0, 0).unwrap();
    // 32768 / 65535 = 0.5000076 -> ((0.5000076 + 0.055) / 1.055)^2.4 = 0.21404; no alpha -> 1.
    assert!(close(t.x, 0.21404, 1e-5) && close(t.y, 1.0, 1e-6) && t.z == 0.0 && t.w == 1.0, "{t}");
    let t = Texture::load(&path, Encoding::Linear).unwrap().texel(0, 0).unwrap();
    assert!(close(t.x, 32768.0 / 65535.0, 1e-7));

    let grey = dir.join("g.png");
    ImageBuffer::<Luma<u8>, _>::from_raw(1, 1, vec![51u8]).unwrap().save(&grey).unwrap();
    let tex = Texture::load(&grey, Encoding::Linear).unwrap();
    assert_eq!(tex.channels(), 1);
    let t = tex.texel(0, 0).unwrap();
    assert!(close(t.x, 0.2, 1e-6) && t.x == t.y && t.y == t.z && t.w == 1.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn jpeg_loads() {
    let dir = scratch("jpeg");
    let path = dir.join("flat.jpg");
    ImageBuffer::<Rgb<u8>, _>::from_pixel(16, 16, Rgb([128, 128, 128])).save(&path).unwrap();
    let tex = Texture::load(&path, Encoding::Srgb).unwrap();
    let t = tex.eval(Vec2::new(0.5, 0.5));
    // A flat grey survives JPEG compression to within a step or two of 128.
    assert!(close(t.x, 0.21586, 0.005), "{t}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn exr_is_linear_whatever_the_encoding() {
    let dir = scratch("exr");
    let path = dir.join("d.exr");
    ImageBuffer::<Rgb<f32>, _>::from_raw(2, 1, vec![0.5, -2.0, 7.25, 0.0, 1.0, 0.125]).unwrap().save(&path).unwrap();
    let tex = Texture::load(&path, Encoding::Srgb).unwrap();
    assert!(!tex.srgb_decoded());
    assert_eq!(tex.texel(0, 0), Some(Vec4::new(0.5, -2.0, 7.25, 1.0)));
    assert_eq!(tex.channel_range(Channel::G), (-2.0, 1.0));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The error of loading `path`, checked to name it.
fn load_err(path: &Path) -> TextureError {
    let e = Texture::load(path, Encoding::Srgb).expect_err("should fail");
    let msg = e.to_string();
    assert_eq!(e.path, path);
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    e
}

#[test]
fn nan_and_infinite_texels_are_refused_with_their_position() {
    let dir = scratch("nan");
    let path = dir.join("nan.exr");
    let mut data = vec![0.5f32; 3 * 3 * 2];
    // Column 1, row 1 (from the top), green.
    data[(3 + 1) * 3 + 1] = f32::NAN;
    ImageBuffer::<Rgb<f32>, _>::from_raw(3, 2, data.clone()).unwrap().save(&path).unwrap();
    let msg = load_err(&path).message;
    assert!(msg.contains("column 1, row 1") && msg.contains("G = NaN"), "{msg}");

    data[(3 + 1) * 3 + 1] = 0.5;
    data[2] = f32::INFINITY;
    ImageBuffer::<Rgb<f32>, _>::from_raw(3, 2, data).unwrap().save(&path).unwrap();
    let msg = load_err(&path).message;
    assert!(msg.contains("column 0, row 0") && msg.contains("B = inf"), "{msg}");

    let e = Texture::from_texels("generated", 1, 1, vec![Vec4::new(0.0, 0.0, 0.0, f32::NEG_INFINITY)]).unwrap_err();
    assert!(e.to_string().contains("generated") && e.message.contains("A = -inf"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_folder_empty_and_non_image_files() {
    let dir = scratch("bad");
    let msg = load_err(&dir.join("missing.png")).message;
    assert!(msg.contains("cannot read"), "{msg}");
    let msg = load_err(&dir).message;
    assert!(msg.contains("folder"), "{msg}");
    let empty = dir.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    assert!(load_err(&empty).message.contains("empty"));
    let text = dir.join("notes.png");
    std::fs::write(&text, b"this is not an image").unwrap();
    let msg = load_err(&text).message;
    assert!(msg.contains("not an image") && msg.contains("this is not an"), "{msg}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The fuzzed OpenEXR file of `crates/lobes/tests/data` (tiles of 2^31 bytes declared in 588
/// bytes) is refused as a texture too, before the decoder reserves anything.
#[test]
fn an_exr_declaring_huge_blocks_is_refused() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../lobes/tests/data/fuzz-huge-tiles.exr");
    let msg = load_err(&path).message;
    assert!(msg.contains("OpenEXR header 0 describes blocks of up to 128849068032 bytes"), "{msg}");
}

#[test]
fn corrupt_png_is_a_decode_error() {
    let dir = scratch("corrupt");
    let good = dir.join("good.png");
    let texels: Vec<u8> = (0..64 * 64 * 3).map(|i| (i * 7 % 251) as u8).collect();
    ImageBuffer::<Rgb<u8>, _>::from_raw(64, 64, texels).unwrap().save(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.png");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let msg = load_err(&cut).message;
    assert!(msg.contains("cannot decode the Png data"), "{msg}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// CRC-32 (ISO-HDLC, the one PNG uses), bit by bit.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

#[test]
fn too_large_images_are_refused_from_the_header() {
    let dir = scratch("large");
    // A real file one texel wider than allowed.
    let wide = dir.join("wide.png");
    ImageBuffer::<Luma<u8>, _>::new(MAX_SIDE + 1, 1).save(&wide).unwrap();
    let msg = load_err(&wide).message;
    assert!(msg.contains("16385 x 1") && msg.contains("at most 16384"), "{msg}");

    // A small PNG whose header claims 1,000,000 x 1,000,000 texels (4 TB as RGBA): refused
    // without decoding, so no allocation is attempted.
    let small = dir.join("small.png");
    ImageBuffer::<Rgb<u8>, _>::new(2, 2).save(&small).unwrap();
    let mut bytes = std::fs::read(&small).unwrap();
    // Signature (8), IHDR length (4) and type (4), then width and height, then the CRC of type + data.
    assert_eq!(&bytes[12..16], b"IHDR");
    bytes[16..20].copy_from_slice(&1_000_000u32.to_be_bytes());
    bytes[20..24].copy_from_slice(&1_000_000u32.to_be_bytes());
    let crc = crc32(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    let huge = dir.join("huge.png");
    std::fs::write(&huge, &bytes).unwrap();
    let msg = load_err(&huge).message;
    assert!(msg.contains("1000000 x 1000000"), "{msg}");

    let e = Texture::from_texels("gen", MAX_SIDE + 1, 1, vec![]).unwrap_err();
    assert!(e.message.contains("at most"), "{e}");
    let e = Texture::from_texels("gen", 0, 3, vec![]).unwrap_err();
    assert!(e.message.contains("at least one texel"), "{e}");
    let e = Texture::from_texels("gen", 2, 2, vec![Vec4::ZERO; 3]).unwrap_err();
    assert!(e.message.contains("need 4") && e.message.contains("got 3"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scalar_and_color_parameters() {
    let tex = Arc::new(two_by_two());
    assert_eq!(Scalar::Constant(0.7).eval(Vec2::new(0.3, 0.9)), 0.7);
    assert_eq!(Scalar::Constant(0.7).range(), (0.7, 0.7));
    let s = Scalar::Texture { tex: tex.clone(), channel: Channel::G, scale: 0.5 };
    assert!(close(s.eval(Vec2::new(0.5, 0.5)), 7.5, 1e-5));
    assert_eq!(s.range(), (0.0, 15.0));
    // A negative scale swaps the ends.
    let s = Scalar::Texture { tex: tex.clone(), channel: Channel::R, scale: -2.0 };
    assert_eq!(s.range(), (-6.0, 0.0));

    let c = Color::Constant(Vec3::new(0.1, 0.2, 0.3));
    assert_eq!(c.eval(Vec2::ZERO), Vec3::new(0.1, 0.2, 0.3));
    let c = Color::Texture { tex, scale: Vec3::new(1.0, 0.1, 2.0) };
    assert_eq!(c.eval(Vec2::new(0.75, 0.75)), Vec3::new(3.0, 3.0, -6.0));
    assert_eq!(c.range(), (Vec3::new(0.0, 0.0, -6.0), Vec3::new(3.0, 3.0, 0.0)));
}

#[test]
fn channels_by_index_and_name() {
    assert_eq!(Channel::from_index(2), Some(Channel::B));
    assert_eq!(Channel::from_index(4), None);
    assert_eq!(Channel::from_name("A"), Some(Channel::A));
    assert_eq!(Channel::from_name("x"), None);
    assert_eq!(Channel::G.index(), 1);
}
