// lobes GLSL library: the sampling pieces every model's <model>_sample and <model>_pdf share.
//
// Mirrors crates/lobes/src/sampling.rs (cos^n lobes about an axis, the two-strategy pick, the fibre
// models' cone band and mixture), the samplers of crates/lobes/src/bsdf.rs (cosine hemisphere)
// and crates/lobes/src/microfacet.rs (Walter 2005's Beckmann half vectors, Heitz 2018's GGX
// visible normals, the specular/diffuse mixture). docs/sampling.md states the schemes and the
// contract: <model>_sample(m, wo, u) takes u in [0, 1)^3 and returns wi, weight = f cos_i / pdf and
// the solid-angle pdf (1/sr); a sample within LOBES_MIN_COS of either horizon, or with a pdf that
// is not a positive finite number, is lost (valid = false); <model>_pdf(m, wo, wi) is the same
// density, 0 below either horizon. The models whose sampler and density share work that depends
// on wo alone (lafortune's and fakefur's mixtures) also have the fused form
// <model>_sample_pdf(m, wo, u, wi, out pdf): <model>_sample(m, wo, u), and in pdf
// <model>_pdf(m, wo, wi) of a second direction, with that work done once, which multiple
// importance sampling wants (a light's direction and a sampled one at the same wo);
// lobes::glsl's lobes_material_sample_pdf calls it, or the two functions for the other models.
//
// The densities are the Rust ones formula for formula, so that the GPU's pdf is the CPU's to
// float32 rounding (crates/lobes-gpu/tests/sampling.rs checks 1e-4 relative). Logarithms and
// exponentials go through common.glsl's lobes_log2 / lobes_exp2 (the built-ins may carry large
// absolute errors); GLSL has no log1p or expm1, so lobes_ln_1p and lobes_exp_m1 below supply them.
// Needs common.glsl before it.

#ifndef LOBES_SAMPLING_GLSL
#define LOBES_SAMPLING_GLSL

const float LOBES_TAU = 6.28318548;
const float LOBES_FRAC_PI_2 = 1.57079637;
// f32::EPSILON / 2: the largest step below 1, so 1 - LOBES_HALF_EPSILON is the largest float < 1.
const float LOBES_HALF_EPSILON = 5.96046448e-8;

// A drawn direction (bsdf.rs Sample); valid = false is Rust's None (a lost sample).
struct LobesSample {
    vec3 wi;
    vec3 weight;
    float pdf;
    bool valid;
};

const LobesSample LOBES_SAMPLE_LOST = LobesSample(vec3(0.0), vec3(0.0), 0.0, false);

// The PCG hash (Jarzynski and Olano 2020, "Hash functions for GPU rendering", JCGT 9(3)): the
// random numbers of the GPU renderer and of the explorer's lit view.
uint lobes_pcg_hash(uint x) {
    uint s = x * 747796405u + 2891336453u;
    uint w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    return (w >> 22u) ^ w;
}

// A uniform float in [0, 1) from a PCG stream: the top 24 bits of the hash of the state (as
// lobes::rng::Rng::uniform keeps 24 bits), then the state's LCG step.
float lobes_uniform(inout uint state) {
    float u = float(lobes_pcg_hash(state) >> 8u) * (1.0 / 16777216.0);
    state = state * 747796405u + 2891336453u;
    return u;
}

// Rec. 709 luminance (sampling.rs LUMINANCE, lum): RGB reflectances to strategy weights.
const vec3 LOBES_LUMINANCE = vec3(0.2126, 0.7152, 0.0722);

float lobes_lum(vec3 c) {
    return dot(c, LOBES_LUMINANCE);
}

// The sample for a drawn wi, given f(wi, wo) and the density the model's pdf gives it (sampling.rs
// finish); GLSL passes no functions, so the caller evaluates f.
LobesSample lobes_finish(vec3 f, vec3 wo, vec3 wi, float pdf) {
    bool finite = !(lobes_is_nan(wi.x) || lobes_is_inf(wi.x) || lobes_is_nan(wi.y) || lobes_is_inf(wi.y)
        || lobes_is_nan(wi.z) || lobes_is_inf(wi.z));
    if (wo.z <= LOBES_MIN_COS || wi.z <= LOBES_MIN_COS || !(pdf > 0.0) || lobes_is_inf(pdf) || !finite) {
        return LOBES_SAMPLE_LOST;
    }
    return LobesSample(wi, f * wi.z / pdf, pdf, true);
}

// (sin, cos) of t turns, the polynomial of math.rs sin_cos_turns operation for operation.
vec2 lobes_sin_cos_turns(float t) {
    float q = floor(t * 4.0 + 0.5);
    float r = t - q * 0.25;
    float z = r * r;
    float s = r * (LOBES_TAU + z * (-41.3416595 + z * (81.5923538 + z * -75.3935623)));
    float c = 1.0 + z * (-19.7392082 + z * (64.9393158 + z * (-85.4428482 + z * 59.2204056)));
    int k = int(q) & 3;
    vec2 sc = (k & 1) == 1 ? vec2(c, -s) : vec2(s, c);
    return (k & 2) == 2 ? -sc : sc;
}

// ln(x) through lobes_log2.
float lobes_ln(float x) {
    return lobes_log2(x) * LOBES_LN_2;
}

// ln(1 + x) for x > -1, accurate where 1 + x rounds: for |x| < 1/2 the series 2 atanh(s),
// s = x / (2 + x) (|s| <= 1/3, eight odd terms leave < 2e-8), formed without 1 + x (the usual
// correction ln(w) x / (w - 1) relies on w - 1 surviving the shader compiler, which may fold it
// into x).
float lobes_ln_1p(float x) {
    if (abs(x) >= 0.5) {
        return lobes_ln(1.0 + x);
    }
    float s = x / (2.0 + x);
    float s2 = s * s;
    float p = 1.0 / 15.0;
    p = p * s2 + 1.0 / 13.0;
    p = p * s2 + 1.0 / 11.0;
    p = p * s2 + 1.0 / 9.0;
    p = p * s2 + 1.0 / 7.0;
    p = p * s2 + 1.0 / 5.0;
    p = p * s2 + 1.0 / 3.0;
    return 2.0 * (s + s * s2 * p);
}

// e^x - 1, accurate for small |x| (math.rs exp_m1, operation for operation): for |x| < 1/2 the
// Taylor series to x^10 (truncation below 1e-11) by Horner's rule, else e^x - 1 (at least 0.39
// in size, no cancellation); both computed and one selected, as lobes_pow does. The coefficients
// are the float values of 1/10!, 1/9!, ..., 1/2. `lobes_exp_m1_from` takes e^x from a caller
// that computes it anyway (fake fur's layer needs both of one argument), so that it is computed once.
float lobes_exp_m1_from(float x, float ex) {
    float p = 2.75573200e-7;
    p = p * x + 2.75573188e-6;
    p = p * x + 2.48015876e-5;
    p = p * x + 1.98412701e-4;
    p = p * x + 1.38888892e-3;
    p = p * x + 8.33333377e-3;
    p = p * x + 4.16666679e-2;
    p = p * x + 0.166666672;
    p = p * x + 0.5;
    p = p * x + 1.0;
    float direct = ex - 1.0;
    return abs(x) < 0.5 ? x * p : direct;
}

float lobes_exp_m1(float x) {
    return lobes_exp_m1_from(x, lobes_exp(x));
}

// A cosine-distributed direction (bsdf.rs cosine_hemisphere: Malley's method on the concentric
// disc of Shirley & Chiu 1997).
vec3 lobes_cosine_hemisphere(float u1, float u2) {
    float a = 2.0 * u1 - 1.0;
    float b = 2.0 * u2 - 1.0;
    float r = 0.0;
    float turns = 0.0;
    if (a == 0.0 && b == 0.0) {
        r = 0.0;
    } else if (abs(a) > abs(b)) {
        r = a;
        turns = 0.125 * (b / a);
    } else {
        r = b;
        turns = 0.25 - 0.125 * (a / b);
    }
    vec2 sc = lobes_sin_cos_turns(turns);
    float x = r * sc.y;
    float y = r * sc.x;
    return vec3(x, y, sqrt(max(1.0 - x * x - y * y, 0.0)));
}

// cos_i / pi above the horizon band, else 0 (bsdf.rs cosine_pdf).
float lobes_cosine_pdf(vec3 wi) {
    return wi.z > LOBES_MIN_COS ? wi.z * LOBES_FRAC_1_PI : 0.0;
}

// A uniformly distributed direction on the upper hemisphere (sampling.rs uniform_hemisphere).
vec3 lobes_uniform_hemisphere(float u1, float u2) {
    float z = 1.0 - u1;
    float r = sqrt(max(u1 * (2.0 - u1), 0.0));
    vec2 sc = lobes_sin_cos_turns(u2);
    return vec3(r * sc.y, r * sc.x, z);
}

// The density of lobes_uniform_hemisphere: 1 / (2 pi) above the horizon band, else 0.
float lobes_uniform_pdf(vec3 w) {
    return w.z > LOBES_MIN_COS ? 0.5 * LOBES_FRAC_1_PI : 0.0;
}

// Strategy 0 or 1 of a two-way mixture of probabilities p0 + p1 = 1 from u (sampling.rs pick on
// two entries: a strategy of probability 0 is never chosen).
int lobes_pick2(float u, float p0, float p1) {
    if (p0 > 0.0 && (u < p0 || !(p1 > 0.0))) {
        return 0;
    }
    return p1 > 0.0 ? 1 : 0;
}

// Two non-negative weights as probabilities, (1, 0) when neither is usable (sampling.rs normalise
// with fallback 0).
vec2 lobes_normalise2(float w0, float w1) {
    float a = (w0 > 0.0 && !lobes_is_inf(w0)) ? w0 : 0.0;
    float b = (w1 > 0.0 && !lobes_is_inf(w1)) ? w1 : 0.0;
    float total = a + b;
    if (!(total > 0.0) || lobes_is_inf(total)) {
        return vec2(1.0, 0.0);
    }
    return vec2(a / total, b / total);
}

// Two unit vectors t, s completing the unit axis to an orthonormal basis (sampling.rs basis; Duff
// et al. 2017).
void lobes_basis(vec3 axis, out vec3 t, out vec3 s) {
    float sgn = (floatBitsToUint(axis.z) & 0x80000000u) != 0u ? -1.0 : 1.0;
    float a = -1.0 / (sgn + axis.z);
    float b = axis.x * axis.y * a;
    t = vec3(1.0 + sgn * axis.x * axis.x * a, sgn * b, -sgn * axis.x);
    s = vec3(b, sgn + axis.y * axis.y * a, -axis.y);
}

// A direction from the cos^n lobe about the unit axis (sampling.rs lobe_sample): 1 - cos(alpha) =
// -expm1(ln(1 - u1) / (n + 1)) keeps narrow lobes (n up to 1e6) in shape; it may lie below the
// horizon.
vec3 lobes_lobe_sample(vec3 axis, float n, float u1, float u2) {
    float one_minus_cos = -lobes_exp_m1(lobes_ln(1.0 - u1) / (n + 1.0));
    float c = 1.0 - one_minus_cos;
    float s = sqrt(max(one_minus_cos * (2.0 - one_minus_cos), 0.0));
    vec2 sc = lobes_sin_cos_turns(u2);
    vec3 b1;
    vec3 b2;
    lobes_basis(axis, b1, b2);
    return lobes_normalize(b1 * (s * sc.y) + b2 * (s * sc.x) + axis * c);
}

// The density of lobes_lobe_sample at w: (n + 1) / (2 pi) cos(alpha)^n where cos(alpha) = axis.w
// is positive, else 0; 1 - cos(alpha) from the chord |w - axis| (sampling.rs lobe_pdf).
float lobes_lobe_pdf(vec3 axis, float n, vec3 w) {
    float c = dot(axis, w);
    if (c <= 0.0) {
        return 0.0;
    }
    float norm = (n + 1.0) * (0.5 * LOBES_FRAC_1_PI);
    if (n == 0.0) {
        return norm;
    }
    float la = lobes_length(axis);
    float lw = lobes_length(w);
    vec3 d = w - axis;
    float one_minus_cos = clamp((dot(d, d) - (lw - la) * (lw - la)) / (2.0 * la * lw), 0.0, 1.0);
    // ln(cos) from 1 - cos near the axis, else directly; then one exponential (the Rust powf of
    // the second case is the same exp(n ln(cos)) to rounding).
    float ln_cos = one_minus_cos < 0.5 ? lobes_ln_1p(-one_minus_cos) : lobes_ln(c / (la * lw));
    return norm * lobes_exp(n * ln_cos);
}

// sqrt(2 pi / (p + 0.6)), the width of a cos^p fall-off in one dimension (sampling.rs
// cos_power_width).
float lobes_cos_power_width(float p) {
    return sqrt(LOBES_TAU / (p + 0.6));
}

// ConeBand's azimuth (sampling.rs Azimuth).
const int LOBES_AZIMUTH_UNIFORM = 0;
const int LOBES_AZIMUTH_TOWARD_NORMAL = 1;

// How far (radians) the band reaches past |d| = pi/2 (sampling.rs BAND_MARGIN).
const float LOBES_BAND_MARGIN = 1e-3;

// Directions near a fibre's mirror cone (sampling.rs ConeBand, where the scheme is derived).
struct LobesConeBand {
    vec3 t;
    vec3 b1;
    vec3 b2;
    float theta_r;
    // cos(theta_r) and sin(theta_r), up to a common positive factor.
    float cos_r;
    float sin_r;
    float s;
    float lo;
    float hi;
    float cdf_lo;
    float mass;
    int azimuth;
};

// The logistic CDF 1 / (1 + e^(-x/s)) without overflow for either sign.
float lobes_logistic_cdf(float x, float s) {
    float z = x / s;
    return z >= 0.0 ? 1.0 / (1.0 + lobes_exp(-z)) : lobes_exp(z) / (1.0 + lobes_exp(z));
}

// The band for the unit fibre t, view wo and cone exponent p > 0 (sampling.rs ConeBand::new).
LobesConeBand lobes_cone_band(vec3 t, vec3 wo, float p, int azimuth, vec3 toward) {
    vec3 b1;
    vec3 b2;
    lobes_basis(t, b1, b2);
    if (azimuth == LOBES_AZIMUTH_TOWARD_NORMAL) {
        vec3 perp = toward - dot(toward, t) * t;
        float l = lobes_length(perp);
        // normalize_or_zero: a zero (or non-finite) remainder keeps the arbitrary basis.
        if (l > 0.0 && !lobes_is_inf(l)) {
            b2 = perp * (1.0 / l);
            b1 = cross(b2, t);
        }
    }
    float to = dot(t, wo);
    float so = lobes_length(wo - to * t);
    float theta_r = LOBES_PI - lobes_atan2(so, to);
    // The Gaussian approximation's scale, capped at 1 so broad lobes keep an accurate CDF.
    float s = min(sqrt(3.0 / max(p, 1e-12)) * LOBES_FRAC_1_PI, 1.0);
    float lo = max(-LOBES_FRAC_PI_2 - LOBES_BAND_MARGIN, -theta_r);
    float hi = min(LOBES_FRAC_PI_2 + LOBES_BAND_MARGIN, LOBES_PI - theta_r);
    float cdf_lo = lobes_logistic_cdf(lo, s);
    float mass = lobes_logistic_cdf(hi, s) - cdf_lo;
    return LobesConeBand(t, b1, b2, theta_r, -to, so, s, lo, hi, cdf_lo, mass, azimuth);
}

// A direction from the band (sampling.rs ConeBand::sample); it may lie below the horizon.
vec3 lobes_cone_band_sample(LobesConeBand b, float u1, float u2) {
    float c = clamp(b.cdf_lo + u1 * b.mass, 0.0, 1.0);
    float d = c <= 0.0 ? b.lo : (c >= 1.0 ? b.hi : clamp(b.s * lobes_ln(c / (1.0 - c)), b.lo, b.hi));
    float theta = b.theta_r + d;
    float st = sin(theta);
    float ct = cos(theta);
    vec2 sc;
    if (b.azimuth == LOBES_AZIMUTH_UNIFORM) {
        sc = lobes_sin_cos_turns(u2);
    } else {
        // cos(psi) = 1 - 2 u2 has density sin(psi) / 2 on (0, pi).
        sc = vec2(2.0 * sqrt(max(u2 * (1.0 - u2), 0.0)), 1.0 - 2.0 * u2);
    }
    return lobes_normalize(b.t * ct + (b.b1 * sc.y + b.b2 * sc.x) * max(st, 0.0));
}

// The solid-angle density of lobes_cone_band_sample at the unit w (sampling.rs ConeBand::pdf).
float lobes_cone_band_pdf(LobesConeBand b, vec3 w) {
    if (!(b.mass > 0.0)) {
        return 0.0;
    }
    float x = dot(w, b.t);
    float y = dot(w, b.b1);
    float z = dot(w, b.b2);
    float st = sqrt(y * y + z * z);
    // One atan2 of d's sine and cosine keeps d accurate near the cone (sampling.rs).
    float d = lobes_atan2(st * b.cos_r - x * b.sin_r, x * b.cos_r + st * b.sin_r);
    if (d < b.lo || d > b.hi) {
        return 0.0;
    }
    float e = lobes_exp(-abs(d) / b.s);
    float p_theta = e / (b.s * (1.0 + e) * (1.0 + e)) / b.mass;
    // Along the fibre itself the density is unbounded; keep it finite.
    st = max(st, 1e-20);
    float p_psi = 0.5 * LOBES_FRAC_1_PI;
    if (b.azimuth == LOBES_AZIMUTH_TOWARD_NORMAL) {
        if (z <= 0.0) {
            return 0.0;
        }
        p_psi = 0.5 * min(z / st, 1.0);
    }
    return p_theta * p_psi / st;
}

// The fibre models' mixture (Banks, Kajiya-Kay: f = kd sin(T, wi) + ks max(0, cone)^p with T = x;
// sampling.rs FibreMix): cosine hemisphere for kd, a cone band toward the normal for ks, weighted
// by the terms' albedo estimates.
struct LobesFibreMix {
    float p_cos;
    float p_band;
    LobesConeBand band;
};

LobesFibreMix lobes_fibre_mix(vec3 kd, vec3 ks, float p, vec3 wo) {
    LobesConeBand band = lobes_cone_band(vec3(1.0, 0.0, 0.0), wo, p, LOBES_AZIMUTH_TOWARD_NORMAL, vec3(0.0, 0.0, 1.0));
    float w0 = lobes_lum(kd) * (8.0 / 3.0);
    float w1 = 0.0;
    if (p == 0.0) {
        w0 += lobes_lum(ks) * LOBES_PI;
    } else {
        w1 = lobes_lum(ks) * 2.0 * max(1.0 - wo.x * wo.x, 0.0) * lobes_cos_power_width(p);
    }
    vec2 probs = lobes_normalise2(w0, w1);
    return LobesFibreMix(probs.x, probs.y, band);
}

vec3 lobes_fibre_mix_sample(LobesFibreMix mix, vec3 u) {
    if (lobes_pick2(u.z, mix.p_cos, mix.p_band) == 0) {
        return lobes_cosine_hemisphere(u.x, u.y);
    }
    return lobes_cone_band_sample(mix.band, u.x, u.y);
}

// The mixture's density at wi, both above the horizon (sampling.rs FibreMix::pdf_bsdf).
float lobes_fibre_mix_pdf(vec3 kd, vec3 ks, float p, vec3 wo, vec3 wi) {
    if (!lobes_above(wi, wo)) {
        return 0.0;
    }
    LobesFibreMix mix = lobes_fibre_mix(kd, ks, p, wo);
    float pdf = 0.0;
    if (mix.p_cos > 0.0) {
        pdf += mix.p_cos * lobes_cosine_pdf(wi);
    }
    if (mix.p_band > 0.0) {
        pdf += mix.p_band * lobes_cone_band_pdf(mix.band, wi);
    }
    return pdf;
}

// Smallest probability either part of a specular/diffuse mixture gets when both are present
// (microfacet.rs MIN_LOBE_PROBABILITY: larger than the 2^-24 step of u, so it is drawn).
const float LOBES_MIN_LOBE_PROBABILITY = 1e-6;

// The chance of the specular strategy from albedo estimates (microfacet.rs specular_probability).
float lobes_specular_probability(float spec, float diffuse) {
    if (!(diffuse > 0.0)) {
        return 1.0;
    } else if (!(spec > 0.0)) {
        return 0.0;
    }
    return clamp(spec / (spec + diffuse), LOBES_MIN_LOBE_PROBABILITY, 1.0 - LOBES_MIN_LOBE_PROBABILITY);
}

// p_spec spec + (1 - p_spec) cos_i / pi, spec ignored when p_spec = 0 (microfacet.rs mixture_pdf).
float lobes_mixture_pdf(float p_spec, float spec, vec3 wi) {
    float s = p_spec > 0.0 ? p_spec * spec : 0.0;
    float d = p_spec < 1.0 ? (1.0 - p_spec) * lobes_cosine_pdf(wi) : 0.0;
    return s + d;
}

// The mirror of wo about the unit h, renormalised (microfacet.rs reflect).
vec3 lobes_reflect(vec3 wo, vec3 h) {
    vec3 wi = 2.0 * dot(wo, h) * h - wo;
    float l2 = dot(wi, wi);
    return l2 > 0.0 ? wi / sqrt(l2) : wi;
}

// A unit half vector distributed as D(h) cos(theta_h) for the anisotropic Beckmann (Ward)
// distribution, through its slopes (microfacet.rs sample_beckmann_h; Walter 2005).
vec3 lobes_sample_beckmann_h(float ax, float ay, float u1, float u2) {
    float r = sqrt(max(-lobes_log2(1.0 - u1) * LOBES_LN_2, 0.0));
    vec2 sc = lobes_sin_cos_turns(u2);
    return lobes_normalize(vec3(ax * r * sc.y, ay * r * sc.x, 1.0));
}

// The density of wi reflected about a lobes_sample_beckmann_h half vector: e / (4 pi ax ay hz^3
// wo.h) with e the distribution's Gaussian factor as the model's eval computes it
// (microfacet.rs beckmann_reflection_pdf).
float lobes_beckmann_reflection_pdf(float e, float ax, float ay, float hz, float wo_h) {
    if (!(e > 0.0)) {
        return 0.0;
    }
    // e > 0 forces h near enough to the normal that this stays finite; the clamp is a backstop.
    return min(e / (4.0 * LOBES_PI * ax * ay * (hz * hz * hz) * wo_h), LOBES_FLOAT_MAX);
}

// A GGX normal visible from wo (microfacet.rs sample_ggx_vndf; Heitz 2018, sections 1 and 4).
vec3 lobes_sample_ggx_vndf(vec3 wo, float ax, float ay, float u1, float u2) {
    vec3 vh = lobes_normalize(vec3(ax * wo.x, ay * wo.y, wo.z));
    float lensq = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = lensq > 0.0 ? vec3(-vh.y, vh.x, 0.0) / sqrt(lensq) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(u1);
    vec2 sc = lobes_sin_cos_turns(u2);
    float p1 = r * sc.y;
    float s = 0.5 * (1.0 + vh.z);
    float p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * (r * sc.x);
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh;
    return lobes_normalize(vec3(ax * nh.x, ay * nh.y, max(nh.z, 0.0)));
}

#endif
