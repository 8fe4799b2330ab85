// lobes GLSL library: constants and helpers shared by every model file.
//
// Mirrors crates/lobes/src/math.rs (the vectorisable f32 log2 / exp2 / exp / pow / pow5,
// smoothstep, safe_sqrt), crates/lobes/src/bsdf.rs (MIN_COS, the horizon test, the half vector),
// crates/lobes/src/frame.rs (shading frames) and the Fresnel terms of
// crates/lobes/src/models/cook_torrance.rs and ashikhmin_shirley.rs. lobes_log2 and lobes_exp2 are
// the same polynomial approximations as math.rs, operation for operation, so that the GPU gives
// the CPU's values to float32 rounding even for lobes with exponents of 1e4 and more (the built-in
// pow / exp2 / log2 of GPUs carry an absolute error near 1 that such exponents magnify).
//
// Frame contract (bsdf.rs): local frame x = tangent T, y = bitangent B = N x T, z = normal N; wi
// toward the light, wo toward the viewer, both pointing away from the surface; every <model>_eval
// returns f per RGB channel in 1/sr WITHOUT the cosine, exactly 0 when wi.z or wo.z is at most
// LOBES_MIN_COS.
//
// Pure functions and constants only (no uniforms, bindings, textures, #version or #include), so a
// target preamble (crates/lobes/src/glsl.rs, Target) turns it into OpenGL 3.3 core, OpenGL 4.5,
// OpenGL ES 3.00 or Vulkan GLSL. Float constants are written with nine significant digits: each
// is exactly the f32 value Rust uses.

#ifndef LOBES_COMMON_GLSL
#define LOBES_COMMON_GLSL

const float LOBES_PI = 3.14159274;
const float LOBES_FRAC_1_PI = 0.318309873;
const float LOBES_LN_2 = 0.693147182;
const float LOBES_LOG2_E = 1.44269502;
const float LOBES_SQRT_2 = 1.41421354;
// f32::MIN_POSITIVE, the smallest normal float.
const float LOBES_MIN_POSITIVE = 1.17549435e-38;
// f32::MAX.
const float LOBES_FLOAT_MAX = 3.40282347e38;

// Smallest cosine to the normal that counts as above the horizon (bsdf.rs MIN_COS): below it f32
// cannot hold these models' values (powers of h.z underflow, 1 / cos overflows).
const float LOBES_MIN_COS = 1e-8;

// Smallest sine between tangent and normal that still gives a usable tangent direction
// (frame.rs MIN_TANGENT_SIN): below it the Gram-Schmidt remainder is rounding noise.
const float LOBES_MIN_TANGENT_SIN = 1e-4;

float lobes_infinity() {
    return uintBitsToFloat(0x7f800000u);
}

float lobes_nan() {
    return uintBitsToFloat(0x7fc00000u);
}

// NaN and infinity tests on the bit pattern: unlike the built-in isnan / isinf they survive
// fast-math compilers, and naga's GLSL front end accepts them.
bool lobes_is_nan(float x) {
    return (floatBitsToUint(x) & 0x7fffffffu) > 0x7f800000u;
}

bool lobes_is_inf(float x) {
    return (floatBitsToUint(x) & 0x7fffffffu) == 0x7f800000u;
}

// Both directions above the horizon (bsdf.rs above).
bool lobes_above(vec3 wi, vec3 wo) {
    return wi.z > LOBES_MIN_COS && wo.z > LOBES_MIN_COS;
}

// |v| as glam computes it: sqrt of the dot product.
float lobes_length(vec3 v) {
    return sqrt(dot(v, v));
}

// v / |v| as glam computes it, v times 1 / |v| (the built-in normalize may use the less exact
// inversesqrt).
vec3 lobes_normalize(vec3 v) {
    return v * (1.0 / lobes_length(v));
}

// log2(x) for finite x > 0; -inf for x = 0 and NaN for x < 0 (math.rs log2).
//
// LOBES_NATIVE_MATH (the explorer's lit view, lobes::glsl::fragment_library_fast) makes
// lobes_log2, lobes_exp2 and lobes_pow the driver's log2, exp2 and pow: faster (SwiftShader, the
// driver's exp2 and log2 against these: fake fur from 27 to 29 frames/s), to the driver's
// precision rather than the CPU's (the explorer's browser tests state the difference).
// x as 2^e m with m in [sqrt(1/2), sqrt(2)), returned as (e, m), for finite x > 0: lobes_log2's
// range reduction (math.rs log2_reduce).
vec2 lobes_log2_reduce(float x) {
    // Subnormal inputs would decode with the wrong exponent: scale them up by 2^23 first.
    bool sub = x < LOBES_MIN_POSITIVE;
    float xs = sub ? x * 8388608.0 : x;
    uint bits = floatBitsToUint(xs);
    int e = int((bits >> 23u) & 0xffu) - 127;
    float m = uintBitsToFloat((bits & 0x007fffffu) | 0x3f800000u);
    // Centre the mantissa on 1 so the series argument of lobes_log2_atanh stays small.
    if (m > LOBES_SQRT_2) {
        m *= 0.5;
        e += 1;
    }
    return vec2(float(e) - (sub ? 23.0 : 0.0), m);
}

// log2(2^e m) given s = (m - 1) / (m + 1), |s| <= 0.1716: ln(m) = 2 atanh(s), five odd terms of
// its series, which leave < 1e-9, by Estrin's scheme (math.rs log2_atanh). The coefficients are
// the f32 values of 1/3, 1/5, 1/7 and 1/9.
float lobes_log2_atanh(float e, float s) {
    float s2 = s * s;
    float s4 = s2 * s2;
    float series = (1.0 + s2 * 0.333333343) + s4 * ((0.200000003 + s2 * 0.142857149) + s4 * 0.111111112);
    return 2.0 * s * series * LOBES_LOG2_E + e;
}

float lobes_log2(float x) {
#ifdef LOBES_NATIVE_MATH
    float r = log2(x);
    // The driver's log2 is undefined at and below 0.
    r = x < 0.0 ? lobes_nan() : r;
    return x == 0.0 ? -lobes_infinity() : r;
#else
    vec2 em = lobes_log2_reduce(x);
    float r = lobes_log2_atanh(em.x, (em.y - 1.0) / (em.y + 1.0));
    // The special cases as selects, in reverse order of precedence (see lobes_pow).
    r = lobes_is_inf(x) ? lobes_infinity() : r;
    r = lobes_is_nan(x) || x < 0.0 ? lobes_nan() : r;
    return x == 0.0 ? -lobes_infinity() : r;
#endif
}

// 2^x; results below the smallest normal float flush to 0 (math.rs exp2).
float lobes_exp2(float x) {
#ifdef LOBES_NATIVE_MATH
    // Flushed below the smallest normal float as the polynomial form is.
    return x < -126.0 ? 0.0 : exp2(x);
#else
    // Clamp so that the integer part fits the exponent field; 2^128 overflows to +inf below.
    float xc = clamp(x, -127.0, 128.0);
    float i = floor(xc + 0.5);
    // |f| <= ln(2) / 2
    float f = (xc - i) * LOBES_LN_2;
    // Taylor series of e^f to degree 7 (truncation error below 6e-9 for |f| <= 0.347), by
    // Estrin's scheme as math.rs exp2; the coefficients are the f32 values of 1/6, 1/24, 1/120,
    // 1/720 and 1/5040.
    float f2 = f * f;
    float f4 = f2 * f2;
    float p = (1.0 + f) + f2 * (0.5 + f * 0.166666672)
        + f4 * ((0.0416666679 + f * 0.00833333377) + f2 * (0.00138888892 + f * 0.000198412701));
    int ii = int(i);
    // Split the scale in two factors so that i = 128 (p < 1 there) still yields a finite value.
    int half_ii = ii >> 1;
    float s1 = intBitsToFloat((half_ii + 127) << 23);
    float s2 = intBitsToFloat(max(ii - half_ii + 127, 0) << 23);
    float r = p * s1 * s2;
    // The special cases as selects, in reverse order of precedence (see lobes_pow).
    r = x >= 128.0 ? lobes_infinity() : r;
    r = x < -126.0 ? 0.0 : r;
    return lobes_is_nan(x) ? lobes_nan() : r;
#endif
}

// e^x (math.rs exp).
float lobes_exp(float x) {
    return lobes_exp2(x * LOBES_LOG2_E);
}

// x^y for x >= 0 and y >= 0, with 0^0 = 1 and 0^y = 0 for y > 0 (math.rs pow).
//
// With LOBES_NATIVE_MATH (see lobes_log2) it is the driver's pow (SwiftShader: a three-lobe
// Lafortune fit from 19 to 31 frames/s).
float lobes_pow(float x, float y) {
    // Both branches' values are computed and one selected: divergent branches cost more than
    // the arithmetic on software rasterisers (SwiftShader: 19 against 34 frames/s for Phong).
#ifdef LOBES_NATIVE_MATH
    float r = pow(x, y);
#else
    float r = lobes_exp2(y * lobes_log2(x));
#endif
    r = x <= 0.0 ? 0.0 : r;
    return y == 0.0 ? 1.0 : r;
}

// lobes_pow per channel; with LOBES_NATIVE_MATH one vector pow and vector selects, which
// software rasterisers run faster than three scalar calls.
vec3 lobes_pow3(vec3 x, vec3 y) {
#ifdef LOBES_NATIVE_MATH
    // GLSL leaves pow(0, 0) undefined (exp2(0 log2 0) is NaN on many drivers): x is raised to
    // the smallest normal float first, which gives 1 for y = 0 and, for y > 0, at most
    // 1.2e-38^y where 0 is exact (invisible in any image).
    return pow(max(x, vec3(LOBES_MIN_POSITIVE)), y);
#else
    return vec3(lobes_pow(x.x, y.x), lobes_pow(x.y, y.y), lobes_pow(x.z, y.z));
#endif
}

// c^y for a finite cosine c clamped at 0, given also as d = 1 - c computed on its own (math.rs
// pow_cos): for |d| < 1/8, where c itself rounds to float's spacing below 1 and y magnifies that
// (0.06 at y = 1e6), the logarithm's series argument (c - 1) / (c + 1) is -d / (2 - d), with
// exponent 0; otherwise it comes from c's mantissa, as in lobes_log2. One series for both. 0^0 = 1
// and 0^y = 0 for y > 0, as lobes_pow.
float lobes_pow_cos(float c, float d, float y) {
#ifdef LOBES_NATIVE_MATH
    return lobes_pow(max(c, 0.0), y);
#else
    bool near_one = abs(d) < 0.125;
    vec2 em = lobes_log2_reduce(c);
    float num = near_one ? -d : em.y - 1.0;
    float den = near_one ? 2.0 - d : em.y + 1.0;
    float r = lobes_exp2(y * lobes_log2_atanh(near_one ? 0.0 : em.x, num / den));
    // The special cases as selects, in reverse order of precedence (see lobes_pow).
    r = !near_one && lobes_is_nan(c) ? lobes_nan() : r;
    r = !near_one && c <= 0.0 ? 0.0 : r;
    return y == 0.0 ? 1.0 : r;
#endif
}

// lobes_pow_cos per channel; with LOBES_NATIVE_MATH lobes_pow3 of c (see lobes_pow3).
vec3 lobes_pow_cos3(vec3 c, vec3 d, vec3 y) {
#ifdef LOBES_NATIVE_MATH
    return lobes_pow3(max(c, vec3(0.0)), y);
#else
    return vec3(lobes_pow_cos(c.x, d.x, y.x), lobes_pow_cos(c.y, d.y, y.y), lobes_pow_cos(c.z, d.z, y.z));
#endif
}

// x^5, the Schlick Fresnel power (math.rs pow5).
float lobes_pow5(float x) {
    float x2 = x * x;
    return x2 * x2 * x;
}

// atan2(y, x) in [-pi, pi] to 3e-7 relative, where GPUs' built-in atan carries about 1e-5 (the
// fibre band's density divides angles by widths of 1e-2 and less). The argument is reduced to
// [0, tan(pi/8)] (octant symmetries and atan(a) = pi/4 + atan((a - 1)/(a + 1))), then
// atan(a) = a + a^3 P(a^2) with P of degree 4, a weighted least-squares fit to atan's relative
// error on that interval (made for lobes; its largest float32 error there is 6.3e-8). 0 for
// (0, 0).
float lobes_atan2(float y, float x) {
    float ax = abs(x);
    float ay = abs(y);
    float hi = max(ax, ay);
    float a = hi > 0.0 ? min(ax, ay) / hi : 0.0;
    bool shifted = a > 0.414213562;
    float t = shifted ? (a - 1.0) / (a + 1.0) : a;
    float t2 = t * t;
    float p = -0.0606607124;
    p = p * t2 + 0.105885722;
    p = p * t2 - 0.142427444;
    p = p * t2 + 0.199984238;
    p = p * t2 - 0.333333135;
    float r = t + t * t2 * p;
    r = shifted ? 0.785398163 + r : r;
    r = ay > ax ? 1.57079637 - r : r;
    r = x < 0.0 ? LOBES_PI - r : r;
    return (floatBitsToUint(y) & 0x80000000u) != 0u ? -r : r;
}

// Hermite smoothstep, 0 for x <= a, 1 for x >= b; needs a < b (math.rs smoothstep; the built-in
// smoothstep may divide differently).
float lobes_smoothstep(float a, float b, float x) {
    float t = clamp((x - a) / (b - a), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// sqrt(max(0, x)): rounding can push 1 - c^2 slightly below 0 for unit vectors (math.rs safe_sqrt).
float lobes_safe_sqrt(float x) {
    return sqrt(max(x, 0.0));
}

// Schlick's Fresnel approximation F0 + (1 - F0)(1 - c)^5 at cosine c.
vec3 lobes_fresnel_schlick(vec3 f0, float c) {
    return f0 + (vec3(1.0) - f0) * lobes_pow5(1.0 - c);
}

// Unpolarised Fresnel reflectance of a conductor with index eta + i k at incidence cosine c
// (exact; cook_torrance.rs fresnel_conductor).
float lobes_fresnel_conductor(float c, float eta, float k) {
    float c2 = c * c;
    float s2 = 1.0 - c2;
    float eta2 = eta * eta;
    float k2 = k * k;
    float t0 = eta2 - k2 - s2;
    float a2b2 = lobes_safe_sqrt(t0 * t0 + 4.0 * eta2 * k2);
    float t1 = a2b2 + c2;
    float a = lobes_safe_sqrt(0.5 * (a2b2 + t0));
    float t2 = 2.0 * c * a;
    float rs = (t1 - t2) / (t1 + t2);
    float t3 = c2 * a2b2 + s2 * s2;
    float t4 = t2 * s2;
    float rp = rs * (t3 - t4) / (t3 + t4);
    return 0.5 * (rs + rp);
}

// An orthonormal, right-handed shading frame (frame.rs Frame): t = local x, b = N x T = local y,
// n = local z.
struct LobesFrame {
    vec3 t;
    vec3 b;
    vec3 n;
};

// The frame of a normal alone, with the deterministic tangent of Duff et al. 2017, "Building an
// orthonormal basis, revisited", JCGT 6(1), listing 3 (frame.rs Frame::from_normal); n must be
// non-zero.
LobesFrame lobes_frame_from_normal(vec3 n) {
    vec3 nu = lobes_normalize(n);
    // 1 with the sign of n.z, -0 included (Rust's 1.0.copysign(n.z)).
    float sgn = (floatBitsToUint(nu.z) & 0x80000000u) != 0u ? -1.0 : 1.0;
    float a = -1.0 / (sgn + nu.z);
    float b = nu.x * nu.y * a;
    vec3 t = vec3(1.0 + sgn * nu.x * nu.x * a, sgn * b, -sgn * nu.x);
    return LobesFrame(t, cross(nu, t), nu);
}

// The frame of normal n and tangent t: t made orthogonal to n (Gram-Schmidt) and normalised; where
// t is zero or (nearly) parallel to n, the frame of n alone (frame.rs
// Frame::from_normal_tangent_or_fallback). n must be non-zero.
LobesFrame lobes_frame_from_normal_tangent_or_fallback(vec3 n, vec3 t) {
    vec3 nu = lobes_normalize(n);
    float tl = lobes_length(t);
    // Zero, infinite or NaN tangents have no direction.
    if (!(tl > 0.0) || lobes_is_inf(tl)) {
        return lobes_frame_from_normal(nu);
    }
    vec3 tu = t * (1.0 / tl);
    vec3 t_perp = tu - nu * dot(nu, tu);
    float sin_angle = lobes_length(t_perp);
    if (sin_angle < LOBES_MIN_TANGENT_SIN) {
        return lobes_frame_from_normal(nu);
    }
    vec3 tn = t_perp / sin_angle;
    return LobesFrame(tn, cross(nu, tn), nu);
}

// A world direction in the frame's local coordinates (v.T, v.B, v.N).
vec3 lobes_to_local(LobesFrame f, vec3 v) {
    return vec3(dot(v, f.t), dot(v, f.b), dot(v, f.n));
}

// A local direction back in world coordinates.
vec3 lobes_to_world(LobesFrame f, vec3 v) {
    return f.t * v.x + f.b * v.y + f.n * v.z;
}

#endif
