// Lafortune's generalised cosine lobes.
//
// Citation: E. P. F. Lafortune, S.-C. Foo, K. E. Torrance and D. P. Greenberg, 1997, "Non-linear
// approximation of reflectance functions", SIGGRAPH 97, eq. (4), per colour channel:
// f = rho_d / pi + sum_j max(0, Cx_j wi.x wo.x + Cy_j wi.y wo.y + Cz_j wi.z wo.z)^(n_j).
// Mirrors crates/lobes/src/models/lafortune.rs. Needs common.glsl before it.
//
// The Rust struct holds a list of lobes; here `lobes` is an array of LAFORTUNE_MAX_LOBES (the Rust
// MAX_LOBES) of which the first `lobe_count` are used (LAFORTUNE_LOBE_NONE fills the rest).

#ifndef LOBES_LAFORTUNE_GLSL
#define LOBES_LAFORTUNE_GLSL

// Most lobes a material may have (lafortune.rs MAX_LOBES).
const int LAFORTUNE_MAX_LOBES = 8;

// LAFORTUNE_LOBES: a shader may define it, before this file, as the most lobes any of its
// Lafortune materials has (lobes::glsl::material_source and shared_source do). The sampling
// mixture's loops then run to it rather than to LAFORTUNE_MAX_LOBES (SwiftShader runs a loop's
// body on every iteration up to its bound, and once more with no lane active), and the fast
// form's written-out slots past it are left out (a material's lobe_count is a literal, so a
// compiler drops those anyway). Without it, all LAFORTUNE_MAX_LOBES.
#ifndef LAFORTUNE_LOBES
#define LAFORTUNE_LOBES 8
#endif

// One lobe, per RGB channel (lafortune.rs Lobe).
struct LafortuneLobe {
    vec3 cx;
    vec3 cy;
    vec3 cz;
    vec3 n;
};

struct Lafortune {
    vec3 diffuse;
    LafortuneLobe lobes[LAFORTUNE_MAX_LOBES];
    int lobe_count;
};

// An unused lobe slot.
const LafortuneLobe LAFORTUNE_LOBE_NONE = LafortuneLobe(vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0));

// One axis's term of 2 (1 - base) for unit directions, a^2 + b^2 - 2 C a b, as
// (a - s b)^2 + 2 (1 - |C|) s a b with s the sign of C (lafortune.rs Lobe::eval says why).
vec3 lafortune_one_minus_term(vec3 c, float a, float b, float q) {
    vec3 s = vec3(c.x < 0.0 ? -1.0 : 1.0, c.y < 0.0 ? -1.0 : 1.0, c.z < 0.0 ? -1.0 : 1.0);
    vec3 t = vec3(a) - s * b;
    return t * t + 2.0 * (vec3(1.0) - abs(c)) * s * q;
}

// The lobe's value per channel, no diffuse (lafortune.rs Lobe::eval): the base and, on its own,
// 1 - base, which keeps its precision near the peak.
vec3 lafortune_lobe_eval(LafortuneLobe l, vec3 wi, vec3 wo) {
    float qx = wi.x * wo.x;
    float qy = wi.y * wo.y;
    float qz = wi.z * wo.z;
    vec3 base = l.cx * qx + l.cy * qy + l.cz * qz;
    vec3 d = 0.5 * (lafortune_one_minus_term(l.cx, wi.x, wo.x, qx) + lafortune_one_minus_term(l.cy, wi.y, wo.y, qy)
        + lafortune_one_minus_term(l.cz, wi.z, wo.z, qz));
    return lobes_pow_cos3(base, d, l.n);
}

vec3 lafortune_eval(Lafortune m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    // The lobes are added in order after the diffuse term, as in the Rust code.
    vec3 f = m.diffuse * LOBES_FRAC_1_PI;
#ifdef LOBES_NATIVE_MATH
    // The lit view's fast form: written out rather than looped, so that with constant indices a
    // compiler drops the unused slots and keeps the used lobes in registers where a loop over the
    // array copies it (SwiftShader: 15 -> 20 frames/s for a three-lobe preset at 512 x 512); and
    // only the LAFORTUNE_LOBES slots a material can use.
#if LAFORTUNE_LOBES > 0
    if (m.lobe_count > 0) { f += lafortune_lobe_eval(m.lobes[0], wi, wo); }
#endif
#if LAFORTUNE_LOBES > 1
    if (m.lobe_count > 1) { f += lafortune_lobe_eval(m.lobes[1], wi, wo); }
#endif
#if LAFORTUNE_LOBES > 2
    if (m.lobe_count > 2) { f += lafortune_lobe_eval(m.lobes[2], wi, wo); }
#endif
#if LAFORTUNE_LOBES > 3
    if (m.lobe_count > 3) { f += lafortune_lobe_eval(m.lobes[3], wi, wo); }
#endif
#if LAFORTUNE_LOBES > 4
    if (m.lobe_count > 4) { f += lafortune_lobe_eval(m.lobes[4], wi, wo); }
#endif
#if LAFORTUNE_LOBES > 5
    if (m.lobe_count > 5) { f += lafortune_lobe_eval(m.lobes[5], wi, wo); }
#endif
#if LAFORTUNE_LOBES > 6
    if (m.lobe_count > 6) { f += lafortune_lobe_eval(m.lobes[6], wi, wo); }
#endif
#if LAFORTUNE_LOBES > 7
    if (m.lobe_count > 7) { f += lafortune_lobe_eval(m.lobes[7], wi, wo); }
#endif
#else
    // The exact form keeps the loop: lavapipe's compiler rounds the written-out sum differently
    // (an ulp or two of a lobe's base, which exponents of 3000 magnify past the 1e-4 to which
    // crates/lobes-gpu/tests/sampling.rs holds the GPU to the CPU), and agreeing with the CPU is
    // what this form is for. The explorer's browser tests hold the two forms within 1e-4 of the
    // peak of each other.
    for (int j = 0; j < LAFORTUNE_MAX_LOBES; ++j) {
        if (j >= m.lobe_count) {
            break;
        }
        f += lafortune_lobe_eval(m.lobes[j], wi, wo);
    }
#endif
    return f;
}

// Most strategies of the sampling mixture besides the cosine one: one per lobe and distinct
// colour channel (lafortune.rs MAX_STRATEGIES).
const int LAFORTUNE_MAX_STRATEGIES = 3 * LAFORTUNE_MAX_LOBES;

// The share of the lobe mixture's probability spread evenly over its strategies (lafortune.rs
// DEFENSIVE_SHARE): every strategy keeps a density wherever f is.
const float LAFORTUNE_DEFENSIVE_SHARE = 1e-3;

// The sampling mixture for one view (lafortune.rs Mixture): the cosine strategy's probability and
// the cos^n lobe strategies (axis, exponent, probability). Strategy slot 3 j + c belongs to lobe j,
// channel c, and holds probability 0 when that channel has no strategy of its own (Rust's list of
// strategies is the live slots in order): fixed slots keep every array index a constant once the
// loops unroll, which shader compilers need to keep the arrays in registers.
struct LafortuneMixture {
    float p_cos;
    // Slots in use, 3 lobe_count: the loops over the strategies stop there rather than at
    // LAFORTUNE_MAX_STRATEGIES, since a shader compiler that cannot skip a slot whose test fails
    // on every pixel (SwiftShader runs both sides of a branch, masked) pays for all 24 otherwise.
    int slots;
    vec3 axis[LAFORTUNE_MAX_STRATEGIES];
    float n[LAFORTUNE_MAX_STRATEGIES];
    float p[LAFORTUNE_MAX_STRATEGIES];
};

// ln E[max(0, wi.z)] for wi from the cos^n lobe about a unit axis of z component az, by a Gaussian
// approximation (lafortune.rs ln_expected_cos).
float lafortune_ln_expected_cos(float az, float n) {
    float mean = az * (n + 1.0) / (n + 2.0);
    float sigma = sqrt(max(1.0 - az * az, 0.0) / (n + 2.0));
    // The four cases of the Rust code with one logarithm between them (each logarithm costs
    // shader compilers as much as the rest of the function).
    float x = 1.7 * mean / sigma;
    float arg = max(mean, 1e-30);
    float add = 0.0;
    if (sigma < 1e-12) {
        arg = max(mean, 1e-30);
    } else if (x > 15.0) {
        arg = mean;
    } else if (x < -15.0) {
        arg = sigma;
        add = x - lobes_ln(1.7);
    } else {
        arg = max(sigma * lobes_ln_1p(lobes_exp(x)) / 1.7, 1e-30);
    }
    return lobes_ln(arg) + add;
}

// The mixture for wo above the horizon (lafortune.rs Lafortune::mixture, where the weights are
// derived): per lobe and distinct channel, its albedo estimate in ln space; channels with n = 0
// join the cosine strategy; probabilities (1 - DEFENSIVE_SHARE) w / sum w + DEFENSIVE_SHARE / K.
LafortuneMixture lafortune_mixture(Lafortune m, vec3 wo) {
    LafortuneMixture mix;
    float ln_w[LAFORTUNE_MAX_STRATEGIES];
    int live = 0;
    float cos_weight = lobes_lum(m.diffuse);
    for (int k = 0; k < 3 * LAFORTUNE_LOBES; ++k) {
        mix.axis[k] = vec3(0.0, 0.0, 1.0);
        mix.n[k] = 0.0;
        mix.p[k] = 0.0;
        ln_w[k] = -lobes_infinity();
    }
    // Loops to lobe_count rather than LAFORTUNE_MAX_LOBES: a compiler that knows the count
    // (a material baked in as a constant) unrolls only the lobes there are.
    int count = min(m.lobe_count, LAFORTUNE_LOBES);
    mix.slots = 3 * count;
    for (int j = 0; j < count; ++j) {
        LafortuneLobe l = m.lobes[j];
        for (int c = 0; c < 3; ++c) {
            int k = 3 * j + c;
            vec4 ch = vec4(l.cx[c], l.cy[c], l.cz[c], l.n[c]);
            bool seen = false;
            for (int e = 0; e < c; ++e) {
                seen = seen || vec4(l.cx[e], l.cy[e], l.cz[e], l.n[e]) == ch;
            }
            if (seen) {
                continue; // counted with the first equal channel
            }
            float share = 0.0;
            for (int e = c; e < 3; ++e) {
                if (vec4(l.cx[e], l.cy[e], l.cz[e], l.n[e]) == ch) {
                    share += LOBES_LUMINANCE[e];
                }
            }
            float n = ch.w;
            if (n == 0.0) {
                cos_weight += share * LOBES_PI;
                continue;
            }
            vec3 v = vec3(ch.x * wo.x, ch.y * wo.y, ch.z * wo.z);
            float len = lobes_length(v);
            if (!(len > 0.0) || lobes_is_inf(len) || (v.x == 0.0 && v.y == 0.0 && v.z < 0.0)) {
                continue;
            }
            vec3 a = v / len;
            ln_w[k] = n * lobes_ln(len) + lobes_ln(LOBES_TAU / (n + 1.0)) + lobes_ln(share)
                + lafortune_ln_expected_cos(a.z, n);
            mix.axis[k] = a;
            mix.n[k] = n;
            live += 1;
        }
    }
    if (live == 0) {
        // Only the cosine strategy (f is rho_d / pi plus constant channels, or 0).
        mix.p_cos = 1.0;
        return mix;
    }
    float ln_cos = cos_weight > 0.0 ? lobes_ln(cos_weight) : -lobes_infinity();
    float top = ln_cos;
    for (int k = 0; k < 3 * count; ++k) {
        top = max(top, ln_w[k]);
    }
    float w_cos = cos_weight > 0.0 ? lobes_exp(ln_cos - top) : 0.0;
    float total = w_cos;
    for (int k = 0; k < 3 * count; ++k) {
        // A dead slot's -inf weight gives exactly 0 here.
        mix.p[k] = lobes_exp(ln_w[k] - top);
        total += mix.p[k];
    }
    float scale = 1.0 - LAFORTUNE_DEFENSIVE_SHARE;
    float floor_share = LAFORTUNE_DEFENSIVE_SHARE / float(live + 1);
    mix.p_cos = scale * w_cos / total + floor_share;
    for (int k = 0; k < 3 * count; ++k) {
        mix.p[k] = ln_w[k] > -lobes_infinity() ? scale * mix.p[k] / total + floor_share : 0.0;
    }
    return mix;
}

float lafortune_mixture_pdf(LafortuneMixture mix, vec3 wi) {
    float p = mix.p_cos * lobes_cosine_pdf(wi);
    for (int k = 0; k < mix.slots; ++k) {
        if (mix.p[k] > 0.0) {
            p += mix.p[k] * lobes_lobe_pdf(mix.axis[k], mix.n[k], wi);
        }
    }
    return p;
}

// p_cos cos_i / pi + sum_k p_k (n_k + 1) / (2 pi) max(0, a_k.wi)^n_k above both horizons.
float lafortune_pdf(Lafortune m, vec3 wo, vec3 wi) {
    if (!lobes_above(wi, wo)) {
        return 0.0;
    }
    return lafortune_mixture_pdf(lafortune_mixture(m, wo), wi);
}

// Lafortune et al. 1997's lobe mixture (docs/sampling/lafortune.md) for wo above the horizon,
// given its mixture for wo: u.z picks the cosine strategy or one lobe strategy; lobe samples below
// the horizon are lost.
LobesSample lafortune_mixture_sample(Lafortune m, LafortuneMixture mix, vec3 wo, vec3 u) {
    // sampling.rs pick over [p_cos, the live slots in order]; dead slots have probability 0.
    int chosen = 0;
    float start = mix.p_cos;
    if (!(mix.p_cos > 0.0 && u.z < start)) {
        chosen = -1;
        for (int k = 0; k < mix.slots; ++k) {
            if (mix.p[k] > 0.0) {
                chosen = k + 1;
                if (u.z < start + mix.p[k]) {
                    break;
                }
                start += mix.p[k];
            }
        }
        // Rounding left u just past the last interval: it belongs to the last live strategy.
        chosen = max(chosen, 0);
    }
    vec3 wi = chosen == 0 ? lobes_cosine_hemisphere(u.x, u.y)
                          : lobes_lobe_sample(mix.axis[chosen - 1], mix.n[chosen - 1], u.x, u.y);
    if (!lobes_above(wi, wo)) {
        return LOBES_SAMPLE_LOST;
    }
    return lobes_finish(lafortune_eval(m, wi, wo), wo, wi, lafortune_mixture_pdf(mix, wi));
}

LobesSample lafortune_sample(Lafortune m, vec3 wo, vec3 u) {
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    return lafortune_mixture_sample(m, lafortune_mixture(m, wo), wo, u);
}

// lafortune_sample(m, wo, u), and in pdf lafortune_pdf(m, wo, wi) of another direction, from one
// mixture (the sampling contract's fused form, sampling.glsl).
LobesSample lafortune_sample_pdf(Lafortune m, vec3 wo, vec3 u, vec3 wi, out float pdf) {
    LafortuneMixture mix = lafortune_mixture(m, wo);
    pdf = lobes_above(wi, wo) ? lafortune_mixture_pdf(mix, wi) : 0.0;
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    return lafortune_mixture_sample(m, mix, wo, u);
}

#endif
