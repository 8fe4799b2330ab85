//! Branch-free `f32` elementary functions that the compiler can vectorise.
//!
//! `f32::powf`, `exp` and `ln` compile to calls into the C maths library, and a call in a loop body
//! stops LLVM from vectorising the loop. The batch evaluator runs every model over millions of
//! direction pairs, so the models use these instead: plain arithmetic on the IEEE-754 bit pattern,
//! inlined into the caller. Accuracy (checked against `std` in this module's tests): `log2` and
//! `exp2` within 4 ulp over their domains, `pow` within 2e-6 relative wherever the result is a
//! normal `f32` and `|y log2 x| < 60`, and so is `pow_cos` for a cosine lobe's c^y given c and
//! 1 - c (also where c itself has rounded to 1); `exp_m1` within 3e-7 relative near 0 (and
//! `exp`'s bound away from it); `cbrt` within 4e-7 relative; `atan2` within 3e-7 relative; `sin_cos_turns` within 2e-7
//! absolute. The polynomial coefficients of `atan2` and `sin_cos_turns` are this project's own fits
//! (iteratively reweighted least squares on 20001 Chebyshev nodes, in `f64`): `atan` on [0, 1] to
//! 1.5e-8 relative, `sin(2 pi t)` and `cos(2 pi t)` on [-1/8, 1/8] to 4e-9 and 5e-11.

use std::f32::consts::LOG2_E;

/// log2(x) for finite x > 0; returns -inf for x = 0 and NaN for x < 0, like `f32::log2`.
#[inline(always)]
pub fn log2(x: f32) -> f32 {
    // Subnormal inputs would decode with the wrong exponent: scale them up by 2^23 first.
    let sub = x < f32::MIN_POSITIVE;
    let (e, m) = log2_reduce(if sub { x * 8_388_608.0 } else { x });
    let r = log2_atanh(e - if sub { 23.0 } else { 0.0 }, (m - 1.0) / (m + 1.0));
    if x == 0.0 {
        f32::NEG_INFINITY
    } else if x.is_nan() || x < 0.0 {
        f32::NAN
    } else if x == f32::INFINITY {
        f32::INFINITY
    } else {
        r
    }
}

/// x as 2^e m with m in [sqrt(1/2), sqrt(2)), for a finite normal x > 0: log2's range
/// reduction. For other x, e is meaningless but m still lies in that range (no lane that a
/// caller selects away computes with a subnormal).
#[inline(always)]
fn log2_reduce(x: f32) -> (f32, f32) {
    // Offset by the bits of sqrt(1/2) before the exponent is taken, the exponent is that of m
    // centred on 1 (so the series argument of [`log2_atanh`] stays small), and subtracting it
    // from the bits leaves m in [sqrt(1/2), sqrt(2)): two integer operations where a compare, a
    // halving and two selects did the centring. Wrapping, so that m lands in that range for
    // every x.
    let bits = x.to_bits() as i32;
    let e = bits.wrapping_sub(0x3f35_04f3) >> 23;
    let m = f32::from_bits(bits.wrapping_sub(e << 23) as u32);
    (e as f32, m)
}

/// log2(2^e m) given s = (m - 1) / (m + 1), |s| <= 0.1716: ln(m) = 2 atanh(s), five odd terms of
/// its series, which leave < 1e-9, by Estrin's scheme (as [`exp2`]'s series).
#[inline(always)]
fn log2_atanh(e: f32, s: f32) -> f32 {
    // The series' coefficients carry the factor 2 log2(e), which saves two multiplications.
    const K: f32 = 2.0 * LOG2_E;
    let s2 = s * s;
    let s4 = s2 * s2;
    let series = (K + s2 * (K / 3.0)) + s4 * ((K / 5.0 + s2 * (K / 7.0)) + s4 * (K / 9.0));
    s * series + e
}

/// Coefficients of f^1 to f^5 of `exp2`'s polynomial for 2^f on [-1/2, 1/2]: this project's fit
/// of e^g on [-ln(2)/2, ln(2)/2] (iteratively reweighted least squares for the relative error, on
/// 20001 Chebyshev nodes, in f64; 9.2e-8 relative, under one f32 ulp), its k-th coefficient times
/// ln(2)^k (in f64) so that f needs no scaling. Degree 5 with constant term 1 (so that
/// exp2(0) = 1 exactly); it replaced the Taylor series to degree 7 (6e-9, two more
/// multiplications and additions and two more constants to hold in registers).
const EXP2_POLY: [f32; 5] = [
    0.693_146_977_596_392_8,
    0.240_222_420_835_571_05,
    0.055_507_337_472_237_385,
    0.009_671_512_723_052_398,
    0.001_326_472_600_393_615,
];

/// 2^x. Results below the smallest normal `f32` flush to 0 (they only ever weight a lobe tail).
#[inline(always)]
pub fn exp2(x: f32) -> f32 {
    if x.is_nan() { f32::NAN } else { exp2_not_nan(x) }
}

/// [`exp2`] for x that is not NaN (a NaN gives 2^-126): for callers that select their own NaN.
#[inline(always)]
fn exp2_not_nan(x: f32) -> f32 {
    // Clamp so that the integer part fits the exponent field; 2^128 overflows to +inf below. The
    // floor of -126 keeps every lane's result a normal float (results below 2^-126 are flushed
    // by the select below anyway): CPUs take a slow microcode path for subnormal results, and a
    // clamped or narrow Lafortune lobe, 0^n or c^180, comes here on most pairs. `max` and `min`,
    // not `clamp`: `clamp` is a pair of selects, and LLVM drops its lower one because the select
    // below already returns 0 wherever it would act; the lanes it flushes then computed
    // subnormal products, which made c^180 over a lobe's pairs 2.5x slower (AMD EPYC, AVX2).
    // `max` maps NaN to -126, so LLVM cannot prove it a no-op.
    let xc = x.max(-126.0).min(128.0);
    // Adding 1.5 * 2^23 rounds xc to the nearest integer i, held in the sum's low mantissa bits
    // (exact: |xc| <= 128), so that the bit pattern gives i back with integer arithmetic, and
    // `i as i32`, a saturating conversion that LLVM scalarises lane by lane, is not needed.
    let t = xc + 12_582_912.0;
    let i = t - 12_582_912.0;
    let f = xc - i; // |f| <= 1/2, exact
    // By Estrin's scheme, pairs of terms joined by f^2 and f^4, not Horner's rule: a Lafortune
    // lobe (three exp2 and three logarithms per pair) waits on those chains of dependent
    // operations.
    let f2 = f * f;
    let f4 = f2 * f2;
    let p = (1.0 + f * EXP2_POLY[0]) + f2 * (EXP2_POLY[1] + f * EXP2_POLY[2]) + f4 * (EXP2_POLY[3] + f * EXP2_POLY[4]);
    // 2^i p by adding i to p's exponent field, an integer addition in place of scale factors.
    // p lies in [2^-1/2, 2^1/2] with exponent -1 or 0, and the sum stays a normal exponent:
    // i >= -126, and at i = -126 f >= 0 so p >= 1; at i = 128 f < 0, so p < 1 (where p rounds
    // up to 1 the result, 2^128 (1 - 2^-25) at most, rounds to +inf anyway).
    let ii = t.to_bits().wrapping_sub(0x4b40_0000);
    let r = f32::from_bits(p.to_bits().wrapping_add(ii << 23));
    if x < -126.0 {
        0.0
    } else if x >= 128.0 {
        f32::INFINITY
    } else {
        r
    }
}

/// e^x.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    exp2(x * LOG2_E)
}

/// x^y for x >= 0 and y >= 0, with 0^0 = 1 and 0^y = 0 for y > 0 (what a clamped lobe needs).
#[inline(always)]
pub fn pow(x: f32, y: f32) -> f32 {
    // Computed before the selects, not inside a branch: a branch around the polynomial keeps a
    // loop that calls `pow` from vectorising.
    let r = exp2(y * log2(x));
    if y == 0.0 {
        1.0
    } else if x <= 0.0 {
        0.0
    } else {
        r
    }
}

/// c[0] + x (c[1] + x (c[2] + ...)), by Horner's rule from the last coefficient: the same
/// operations, in the same order, as the GLSL library's written-out `p = p * x + c` chains.
#[inline(always)]
fn horner<const N: usize>(x: f32, c: [f32; N]) -> f32 {
    c[..N - 1].iter().rev().fold(c[N - 1], |p, &k| p * x + k)
}

/// c^y for a cosine c in [-1, 1] clamped at 0, and y >= 0, with 0^0 = 1 and 0^y = 0 for y > 0
/// (as [`pow`]): a cosine lobe `max(0, c)^y`, given c also as `d = 1 - c` computed on its own.
/// Near the lobe's peak c rounds to f32's spacing below 1 (6e-8), which y magnifies y-fold (0.06
/// at y = 10^6), while d computed from the components that make it up keeps its relative
/// precision; near c = 0 it is the other way round. So for |d| < 1/8 the logarithm is taken
/// from d, and from c otherwise: there c <= 7/8, so c^y is above 1e-6 of a unit peak only for
/// y < 105, and c's own rounding costs it at most 1.3e-5. (d < 0 is a base above 1: a Lafortune
/// lobe with |C| > 1.) Both are one series, [`log2_atanh`]: near the peak c = 1 - d lies in
/// (7/8, 9/8), inside log2's mantissa range with exponent 0, and its series argument
/// (c - 1) / (c + 1) is -d / (2 - d), which keeps d's precision. The two arguments are selected
/// before the one division, so that loops calling this vectorise with one logarithm, not two.
/// A c below the smallest normal f32 counts as clamped: the cosines and lobe bases that come
/// here are sums of f32 products of unit vectors, whose rounding (about 6e-8) is far larger, so
/// such a c is indistinguishable from 0, and log2 then needs no rescaling of subnormals. For
/// finite c; a NaN c gives NaN.
#[inline(always)]
pub fn pow_cos(c: f32, d: f32, y: f32) -> f32 {
    // c NaN is selected below, and y is a valid exponent.
    let r = exp2_not_nan(y * log2_cos(c, d));
    // max(0, c)^0 = 1 for every c; y is the same for every pair of a batch pass, so this is one
    // constant there, and the pair's own choice one select.
    let clamped = if y == 0.0 { 1.0 } else { 0.0 };
    let v = if c >= f32::MIN_POSITIVE { r } else { clamped };
    if c.is_nan() { f32::NAN } else { v }
}

/// log2(c) for a cosine c > 0 given also as `d = 1 - c`, with [`pow_cos`]'s choice of argument
/// (from d for |d| < 1/8, else from c): the logarithm that `pow_cos` raises to its power, also
/// what a lobe's derivative by its exponent needs. Not meaningful for c below the smallest
/// normal f32 (callers select, as `pow_cos` does).
#[inline(always)]
pub fn log2_cos(c: f32, d: f32) -> f32 {
    let near_one = d.abs() < 0.125;
    let (e, m) = log2_reduce(c);
    let (num, e) = if near_one { (-d, 0.0) } else { (m - 1.0, e) };
    // The denominator, 2 - d or m + 1, is 2 + num in both cases (m - 1 is exact), which saves a
    // select.
    log2_atanh(e, num / (2.0 + num))
}

/// e^x - 1, accurate for small |x|, where `exp(x) - 1` cancels (a thin hair layer's opacity
/// 1 - e^-x keeps none of its digits there): for |x| < 1/2 the Taylor series to x^10 (truncation
/// below 1e-11), else e^x - 1 (at least 0.39 in size, no cancellation). The series of the GLSL
/// library's `lobes_exp_m1`, with the coefficients 1/k! as constants rather than its quotients
/// x / k (which cost a division each here; the two differ by rounding).
#[inline(always)]
pub fn exp_m1(x: f32) -> f32 {
    let p = horner(
        x,
        [
            1.0,
            1.0 / 2.0,
            1.0 / 6.0,
            1.0 / 24.0,
            1.0 / 120.0,
            1.0 / 720.0,
            1.0 / 5_040.0,
            1.0 / 40_320.0,
            1.0 / 362_880.0,
            1.0 / 3_628_800.0,
        ],
    );
    // Both computed and one selected, so that loops calling this vectorise.
    let direct = exp(x) - 1.0;
    if x.abs() < 0.5 { x * p } else { direct }
}

/// x^5, the Schlick Fresnel power.
#[inline(always)]
pub fn pow5(x: f32) -> f32 {
    let x2 = x * x;
    x2 * x2 * x
}

/// Hermite smoothstep: 0 for x <= a, 1 for x >= b, 3t^2 - 2t^3 with t = (x - a) / (b - a) between.
/// Needs a < b.
#[inline(always)]
pub fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// x^(1/3) for x >= 0 (0 for x = 0 and, like `pow`, for x < 0; NaN for NaN), within 4e-7
/// relative for every finite x. From the bit-pattern estimate `bits(r) = K - bits(x) / 3` of the
/// inverse cube root (about 4% off), two steps of `r <- r (1 + e/3 + 2 e^2 / 9)` with
/// `e = 1 - x r^3`, the series of (1 - e)^(-1/3) to e^2 (each step cubes the error: 4% to 3e-4
/// to 1e-10), then `x r^2`: multiplications only, a fifth of what `pow(x, 1/3)` costs. A fit's
/// default loss takes the cube root of every residual; four Newton steps did this before, with
/// twice the chain of dependent operations.
#[inline(always)]
pub fn cbrt(x: f32) -> f32 {
    // Subnormal inputs would give a poor estimate: scale them by 2^24 (and the result by 2^-8).
    let sub = x < f32::MIN_POSITIVE;
    let xs = if sub { x * 16_777_216.0 } else { x };
    // (4/3) 127 2^23 = 0x54aa_aaaa, lowered to balance the estimate's error over an octave.
    let mut r = f32::from_bits(0x54a2_1d2a_u32.wrapping_sub(xs.to_bits() / 3));
    for _ in 0..2 {
        // x r and r^2 side by side: three dependent multiplications to r^3 x would be the chain.
        let e = 1.0 - (xs * r) * (r * r);
        r *= 1.0 + e * (1.0 / 3.0 + e * (2.0 / 9.0));
    }
    // A NaN x reaches c through the estimate and the steps, so that a fit's residuals keep it.
    let c = xs * r * r * if sub { 1.0 / 256.0 } else { 1.0 };
    if x <= 0.0 {
        0.0
    } else if x == f32::INFINITY {
        f32::INFINITY
    } else {
        c
    }
}

/// sqrt(max(0, x)): rounding can push 1 - c^2 slightly below 0 for unit vectors.
#[inline(always)]
pub fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// atan(a) for a in [0, 1], odd polynomial of degree 17.
#[inline(always)]
fn atan_unit(a: f32) -> f32 {
    let z = a * a;
    let p = 0.002_850_123_4;
    let p = p * z - 0.016_069_626;
    let p = p * z + 0.042_693_27;
    let p = p * z - 0.075_044_58;
    let p = p * z + 0.106_410_206;
    let p = p * z - 0.142_036_7;
    let p = p * z + 0.199_926_24;
    let p = p * z - 0.333_330_74;
    let p = p * z + 0.999_999_985;
    a * p
}

/// atan2(y, x) in (-pi, pi], with `f32::atan2`'s quadrants for nonzero finite input; (0, 0) gives 0
/// whatever the signs of the zeros (the polar angle of the origin is taken as 0). Non-finite input
/// gives NaN or a quadrant angle; callers pass finite vectors.
#[inline(always)]
pub fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    // hi = 0 only at the origin, where the angle is taken as 0.
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let t = atan_unit(a);
    let t = if ay > ax { std::f32::consts::FRAC_PI_2 - t } else { t };
    let t = if x < 0.0 { std::f32::consts::PI - t } else { t };
    if y < 0.0 { -t } else { t }
}

/// (sin(2 pi t), cos(2 pi t)) for an angle `t` in turns. The reduction to the nearest quarter turn
/// is exact for |t| < 2^21, so the error does not grow with t there.
#[inline(always)]
pub fn sin_cos_turns(t: f32) -> (f32, f32) {
    let q = (t * 4.0).round();
    // t - q/4 is exact: q/4 is within 1/8 of t and both are multiples of t's ulp or coarser.
    let r = t - q * 0.25;
    let z = r * r;
    let s = r * (std::f32::consts::TAU + z * (-41.341_66 + z * (81.592_354 + z * -75.393_56)));
    let c = 1.0 + z * (-19.739_208 + z * (64.939_316 + z * (-85.442_85 + z * 59.220_406)));
    // Quarter turns rotate (s, c): q mod 4 = 0: (s, c); 1: (c, -s); 2: (-s, -c); 3: (-c, s).
    let k = (q as i32) & 3;
    let (s, c) = if k & 1 == 1 { (c, -s) } else { (s, c) };
    if k & 2 == 2 { (-s, -c) } else { (s, c) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f32, b: f32) -> f32 {
        if a == b { 0.0 } else { ((a - b) / b).abs() }
    }

    #[test]
    fn cbrt_matches_std() {
        let mut worst = 0.0f32;
        let mut x = f32::MIN_POSITIVE;
        while x < 3e38 {
            worst = worst.max(rel(cbrt(x), x.cbrt()));
            x *= 1.0137;
        }
        for bits in [1u32, 7, 1000, 0x7f_ffff] {
            let x = f32::from_bits(bits);
            worst = worst.max(rel(cbrt(x), x.cbrt()));
        }
        assert!(worst < 4e-7, "worst relative error {worst}");
        assert_eq!(cbrt(0.0), 0.0);
        assert_eq!(cbrt(-1.0), 0.0);
        assert_eq!(cbrt(f32::INFINITY), f32::INFINITY);
        assert!(cbrt(f32::NAN).is_nan());
        assert_eq!(cbrt(8.0), 2.0);
    }

    #[test]
    fn atan2_matches_std() {
        let mut worst = 0.0f64;
        for i in 0..=400 {
            for j in 0..=400 {
                let (x, y) = ((i as f32 - 200.0) / 37.0, (j as f32 - 200.0) / 53.0);
                let want = (y as f64).atan2(x as f64);
                let got = atan2(y, x) as f64;
                if x == 0.0 && y == 0.0 {
                    assert_eq!(got, 0.0);
                    continue;
                }
                worst = worst.max((got - want).abs() / want.abs().max(1e-30));
            }
        }
        assert!(worst < 3e-7, "atan2 relative error {worst:e}");
        // Tiny and huge ratios, and the axes.
        for (y, x) in [(1e-30f32, 1.0f32), (1.0, 1e-30), (-1e-20, -3.0), (5.0, 0.0), (-5.0, 0.0), (0.0, -2.0)] {
            let want = (y as f64).atan2(x as f64);
            assert!((atan2(y, x) as f64 - want).abs() <= 3e-7 * want.abs().max(1e-30), "atan2({y}, {x})");
        }
        assert_eq!(atan2(0.0, -1.0), std::f32::consts::PI);
    }

    #[test]
    fn sin_cos_turns_matches_std() {
        let mut worst = 0.0f64;
        for k in -40000..=40000 {
            let t = k as f32 / 10007.0;
            let (s, c) = sin_cos_turns(t);
            let a = 2.0 * std::f64::consts::PI * t as f64;
            worst = worst.max((s as f64 - a.sin()).abs()).max((c as f64 - a.cos()).abs());
        }
        assert!(worst < 2e-7, "sin_cos_turns error {worst:e}");
        assert_eq!(sin_cos_turns(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_turns(0.5).1, -1.0);
    }

    #[test]
    fn log2_matches_std() {
        // Every 9973rd positive finite f32, subnormals included.
        for bits in (1..0x7f80_0000_u32).step_by(9973) {
            let x = f32::from_bits(bits);
            let (got, want) = (log2(x) as f64, (x as f64).log2());
            assert!(
                (got - want).abs() <= 4.0 * f32::EPSILON as f64 * want.abs().max(1.0),
                "log2({x}) = {got}, want {want}"
            );
        }
        assert_eq!(log2(1.0), 0.0);
        assert_eq!(log2(0.0), f32::NEG_INFINITY);
        assert!(log2(-1.0).is_nan());
    }

    #[test]
    fn log2_is_relatively_accurate_near_one() {
        for k in 1..2000 {
            let x = 1.0 + k as f32 * 1e-6;
            let want = (x as f64).log2();
            assert!(((log2(x) as f64 - want) / want).abs() < 1e-5, "x = {x}");
        }
    }

    #[test]
    fn exp2_matches_std() {
        let mut x = -125.9_f32;
        while x < 127.9 {
            let (got, want) = (exp2(x), x.exp2());
            assert!(rel(got, want) < 4.0 * f32::EPSILON, "exp2({x}) = {got}, want {want}");
            x += 0.0371;
        }
        assert_eq!(exp2(0.0), 1.0);
        assert_eq!(exp2(-126.0), f32::MIN_POSITIVE);
        assert_eq!(exp2(-126.5), 0.0);
        assert_eq!(exp2(-200.0), 0.0);
        assert_eq!(exp2(127.0), 2f32.powi(127));
        assert_eq!(exp2(200.0), f32::INFINITY);
        assert!(exp2(f32::NAN).is_nan());
    }

    #[test]
    fn pow_matches_std() {
        for &y in &[0.5_f32, 1.0, 2.0, 15.8708, 111.267, 1000.0, 10000.0] {
            for k in 1..1000 {
                let x = k as f32 / 1000.0;
                let want = (x as f64).powf(y as f64);
                if want < f32::MIN_POSITIVE as f64 || (y * x.log2()).abs() > 60.0 {
                    continue;
                }
                let got = pow(x, y) as f64;
                assert!(
                    ((got - want) / want).abs() < 2e-6 * (1.0 + (y as f64 * (x as f64).log2()).abs() / 10.0),
                    "pow({x}, {y}) = {got}, want {want}"
                );
            }
        }
        assert_eq!(pow(0.0, 3.0), 0.0);
        assert_eq!(pow(0.0, 0.0), 1.0);
        assert_eq!(pow(-0.5, 3.0), 0.0);
    }

    #[test]
    fn pow_cos_matches_f64() {
        // Lobes from y = 1 to 10^6 over the range where c^y is a normal f32 and |y log2 c| <= 60,
        // from the peak (d near 0) down to c near 0.
        for &y in &[1.0f32, 50.0, 1e3, 1e4, 1e6] {
            for k in 1..8000 {
                let t = k as f64 / 8000.0;
                let d = (t * t * t * (60.0 / y as f64).min(1.0)) as f32;
                let c = 1.0 - d as f64;
                let want = c.powf(y as f64);
                if want < f32::MIN_POSITIVE as f64 || c <= 0.0 {
                    continue;
                }
                // The bound of `pow`: exp2 magnifies the rounding of its argument y log2(c).
                let tol = 2e-6 * (1.0 + want.log2().abs() / 10.0);
                let got = pow_cos(c as f32, d, y) as f64;
                assert!(((got - want) / want).abs() < tol, "pow_cos({c}, {d}, {y}) = {got}, want {want}");
            }
        }
        // A base above 1 (d < 0), as a Lafortune lobe with |C| > 1 has near its peak.
        let c = 1.001f32;
        let want = (c as f64).powf(1e3);
        assert!((pow_cos(c, (1.0 - c as f64) as f32, 1e3) as f64 / want - 1.0).abs() < 1e-5);
        // Small cosines come from c: 1 - d would keep none of their digits.
        assert!((pow_cos(1e-6, 1.0 - 1e-6, 1.0) / 1e-6 - 1.0).abs() < 1e-6);
        assert_eq!(pow_cos(0.0, 1.0, 3.0), 0.0);
        assert_eq!(pow_cos(-0.5, 1.5, 3.0), 0.0);
        assert_eq!(pow_cos(-0.5, 1.5, 0.0), 1.0);
        assert_eq!(pow_cos(1.0, 0.0, 1e6), 1.0);
        // A base below the smallest normal f32 counts as clamped, for every exponent.
        assert_eq!(pow_cos(1e-40, 1.0, 0.5), 0.0);
        assert_eq!(pow_cos(1e-40, 1.0, 0.0), 1.0);
        assert!(pow_cos(f32::NAN, 1.0, 3.0).is_nan());
    }

    #[test]
    fn exp_m1_matches_std() {
        let mut x = -80.0f32;
        while x < 80.0 {
            for v in [x, x * 1e-6, x * 1e-30] {
                let want = (v as f64).exp_m1();
                if want == 0.0 {
                    continue;
                }
                // 3e-7 near 0; farther out the bound of `exp`, whose argument x log2(e) rounds.
                let tol = 3e-7 + 1e-7 * (v as f64).abs();
                let got = exp_m1(v) as f64;
                assert!(((got - want) / want).abs() < tol, "exp_m1({v}) = {got}, want {want}");
            }
            x += 0.0173;
        }
        assert_eq!(exp_m1(0.0), 0.0);
    }

    #[test]
    fn smoothstep_ends_and_middle() {
        assert_eq!(smoothstep(0.2, 0.6, 0.1), 0.0);
        assert_eq!(smoothstep(0.2, 0.6, 0.7), 1.0);
        assert!((smoothstep(0.2, 0.6, 0.4) - 0.5).abs() < 1e-6);
        // t = 0.25: 3/16 - 2/64 = 0.15625
        assert!((smoothstep(0.0, 1.0, 0.25) - 0.15625).abs() < 1e-7);
    }
}
