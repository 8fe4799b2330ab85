// Cook-Torrance microfacet reflection with anisotropic distributions.
//
// Citations:
// - R. L. Cook and K. E. Torrance, 1982, "A reflectance model for computer graphics", ACM TOG 1(1),
//   eq. (4): f = D(h) G(wi, wo) F(wo.h) / (4 cos_i cos_o); V-cavity G, their eq. (5).
// - Anisotropic Beckmann = the Ward NDF: D = exp(-(hx^2/ax^2 + hy^2/ay^2) / hz^2) / (pi ax ay hz^4).
// - Anisotropic GGX / Trowbridge-Reitz: D = 1 / (pi ax ay (hx^2/ax^2 + hy^2/ay^2 + hz^2)^2)
//   (B. Walter, S. Marschner, H. Li, K. Torrance, 2007, "Microfacet models for refraction through
//   rough surfaces", EGSR, eq. 33; anisotropic form as in E. Heitz, 2014, "Understanding the
//   masking-shadowing function in microfacet-based BRDFs", JCGT 3(2), eq. 85).
// - Smith G with alpha(phi)^2 = cos^2(phi) ax^2 + sin^2(phi) ay^2 (Heitz 2014, section 5): GGX
//   Lambda = (-1 + sqrt(1 + alpha^2 tan^2 theta)) / 2; Beckmann Lambda from Walter et al. 2007's
//   rational fit, eq. 27. Separable G = G1(wi) G1(wo), G1 = 1 / (1 + Lambda); correlated
//   G = 1 / (1 + Lambda(wi) + Lambda(wo)) (Heitz 2014, eq. 99).
// - Fresnel: none (F = 1), Schlick 1994 F0 + (1 - F0)(1 - wo.h)^5, or the exact unpolarised
//   conductor Fresnel for a complex index eta + i k.
// An optional Lambertian `diffuse` term (zero when the material has none) is added as is.
// Mirrors crates/lobes/src/models/cook_torrance.rs, including the fused one-division form for GGX
// with Smith shadowing (cook_torrance_ggx_smith). Needs common.glsl before it.

#ifndef LOBES_COOK_TORRANCE_GLSL
#define LOBES_COOK_TORRANCE_GLSL

// Values of CookTorrance.distribution (cook_torrance.rs Distribution).
const int COOK_TORRANCE_BECKMANN = 0;
const int COOK_TORRANCE_GGX = 1;
// Values of CookTorrance.fresnel (cook_torrance.rs Fresnel).
const int COOK_TORRANCE_FRESNEL_NONE = 0;
const int COOK_TORRANCE_FRESNEL_SCHLICK = 1;
const int COOK_TORRANCE_FRESNEL_CONDUCTOR = 2;
// Values of CookTorrance.shadowing (cook_torrance.rs Shadowing).
const int COOK_TORRANCE_SMITH_SEPARABLE = 0;
const int COOK_TORRANCE_SMITH_CORRELATED = 1;
const int COOK_TORRANCE_V_CAVITY = 2;

struct CookTorrance {
    int distribution;
    float alpha_x;
    float alpha_y;
    int fresnel;
    // Schlick's normal-incidence reflectance (used when fresnel is COOK_TORRANCE_FRESNEL_SCHLICK).
    vec3 f0;
    // Conductor index, real and imaginary parts (used when fresnel is
    // COOK_TORRANCE_FRESNEL_CONDUCTOR).
    vec3 eta;
    vec3 k;
    int shadowing;
    // The Lambertian term's reflectance; zero when the material leaves `diffuse` out.
    vec3 diffuse;
};

// D(h) for a unit half vector h with h.z > 0 (cook_torrance.rs CookTorrance::d).
float cook_torrance_d(CookTorrance m, vec3 h) {
    float ax = m.alpha_x;
    float ay = m.alpha_y;
    float sx = h.x / ax;
    float sy = h.y / ay;
    if (m.distribution == COOK_TORRANCE_GGX) {
        float q = sx * sx + sy * sy + h.z * h.z;
        return 1.0 / (LOBES_PI * ax * ay * q * q);
    }
    float hz2 = h.z * h.z;
    // Divided by hz^2 twice: hz^4 alone underflows f32 near grazing (0/0).
    return lobes_exp(-(sx * sx + sy * sy) / hz2) / hz2 / (LOBES_PI * ax * ay * hz2);
}

// Smith's Lambda(w) for a direction with w.z > 0 (cook_torrance.rs CookTorrance::lambda).
float cook_torrance_lambda(CookTorrance m, vec3 w) {
    // alpha^2 tan^2(theta) = (wx^2 ax^2 + wy^2 ay^2) / wz^2
    float tx = w.x * m.alpha_x;
    float ty = w.y * m.alpha_y;
    float a2t2 = (tx * tx + ty * ty) / (w.z * w.z);
    if (m.distribution == COOK_TORRANCE_GGX) {
        return 0.5 * (sqrt(1.0 + a2t2) - 1.0);
    }
    // Walter et al. 2007 eq. 27 with a = 1 / (alpha tan theta): the fit for a < 1.6, else 0
    // (a is +inf for w = N, which takes the second branch).
    float a = 1.0 / sqrt(a2t2);
    if (a < 1.6) {
        return (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a);
    }
    return 0.0;
}

// G(wi, wo) for the unit half vector h (cook_torrance.rs CookTorrance::g).
float cook_torrance_g(CookTorrance m, vec3 wi, vec3 wo, vec3 h) {
    if (m.shadowing == COOK_TORRANCE_SMITH_SEPARABLE) {
        return 1.0 / ((1.0 + cook_torrance_lambda(m, wi)) * (1.0 + cook_torrance_lambda(m, wo)));
    } else if (m.shadowing == COOK_TORRANCE_SMITH_CORRELATED) {
        return 1.0 / (1.0 + cook_torrance_lambda(m, wi) + cook_torrance_lambda(m, wo));
    }
    // wo.h = |wi + wo| / 2 for unit directions: dot(wo, h) cancels when wi ~ -wo (cook_torrance.rs).
    float k = 2.0 * h.z / (0.5 * lobes_length(wi + wo));
    return min(min(k * wo.z, k * wi.z), 1.0);
}

// F at c = wo.h (cook_torrance.rs CookTorrance::f).
vec3 cook_torrance_f(CookTorrance m, float c) {
    if (m.fresnel == COOK_TORRANCE_FRESNEL_SCHLICK) {
        return lobes_fresnel_schlick(m.f0, c);
    } else if (m.fresnel == COOK_TORRANCE_FRESNEL_CONDUCTOR) {
        return vec3(lobes_fresnel_conductor(c, m.eta.x, m.k.x), lobes_fresnel_conductor(c, m.eta.y, m.k.y),
            lobes_fresnel_conductor(c, m.eta.z, m.k.z));
    }
    return vec3(1.0);
}

// S(w) = sqrt(w.z^2 + (w.x ax)^2 + (w.y ay)^2), with 1 + Lambda_GGX(w) = (w.z + S(w)) / (2 w.z).
float cook_torrance_ggx_s(CookTorrance m, vec3 w) {
    float tx = w.x * m.alpha_x;
    float ty = w.y * m.alpha_y;
    return sqrt(w.z * w.z + tx * tx + ty * ty);
}

// D G / (4 cos_i cos_o) for GGX with Smith shadowing in the form with one division
// (cook_torrance.rs CookTorrance::ggx_smith, the CPU's hot path): with h = wi + wo unnormalised and
// q = hx^2/ax^2 + hy^2/ay^2 + hz^2, D = |h|^4 / (pi ax ay q^2); separable: D / ((cos_i + S_i)
// (cos_o + S_o)); correlated: D / (2 (S_i cos_o + S_o cos_i)).
float cook_torrance_ggx_smith(CookTorrance m, bool correlated, vec3 wi, vec3 wo) {
    float ax = m.alpha_x;
    float ay = m.alpha_y;
    float iax = 1.0 / ax;
    float iay = 1.0 / ay;
    vec3 h = wi + wo;
    float h2 = dot(h, h);
    float sx = h.x * iax;
    float sy = h.y * iay;
    float q = sx * sx + sy * sy + h.z * h.z;
    float si = cook_torrance_ggx_s(m, wi);
    float so = cook_torrance_ggx_s(m, wo);
    float g_denominator = correlated ? 2.0 * (si * wo.z + so * wi.z) : (wi.z + si) * (wo.z + so);
    // |h|^2 / q first: q^2 alone underflows f32 at grazing mirror pairs of very smooth surfaces.
    float r = h2 / q;
    return r * r / (LOBES_PI * ax * ay * g_denominator);
}

vec3 cook_torrance_eval(CookTorrance m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    float spec;
    if (m.distribution == COOK_TORRANCE_GGX && m.shadowing != COOK_TORRANCE_V_CAVITY) {
        spec = cook_torrance_ggx_smith(m, m.shadowing == COOK_TORRANCE_SMITH_CORRELATED, wi, wo);
    } else {
        // Both directions are above the horizon, so wi + wo has z > 0 and a unit half vector
        // exists.
        vec3 h = lobes_normalize(wi + wo);
        spec = cook_torrance_d(m, h) * cook_torrance_g(m, wi, wo, h) / (4.0 * wi.z * wo.z);
    }
    // wo.h = |wi + wo| / 2 for unit directions (exact, no cancellation).
    vec3 f = m.fresnel == COOK_TORRANCE_FRESNEL_NONE ? vec3(1.0) : cook_torrance_f(m, 0.5 * lobes_length(wi + wo));
    return f * spec + m.diffuse * LOBES_FRAC_1_PI;
}

// The chance of the microfacet strategy (cook_torrance.rs specular_probability): the lobe's albedo
// estimated by F(wo.z), the diffuse term's by its luminance.
float cook_torrance_specular_probability(CookTorrance m, vec3 wo) {
    float d = lobes_lum(m.diffuse);
    if (!(d > 0.0)) {
        return 1.0;
    }
    return lobes_specular_probability(lobes_lum(cook_torrance_f(m, min(wo.z, 1.0))), d);
}

// The microfacet strategy's density at wi, both above the horizon (cook_torrance.rs specular_pdf):
// GGX visible normals G1(wo) D(h) / (4 wo.z), Beckmann D(h) h.z / (4 wo.h).
float cook_torrance_specular_pdf(CookTorrance m, vec3 wo, vec3 wi) {
    vec3 h = lobes_normalize(wi + wo);
    if (m.distribution == COOK_TORRANCE_GGX) {
        float g1 = 1.0 / (1.0 + cook_torrance_lambda(m, wo));
        return min(g1 * cook_torrance_d(m, h) / (4.0 * wo.z), LOBES_FLOAT_MAX);
    }
    float sx = h.x / m.alpha_x;
    float sy = h.y / m.alpha_y;
    float e = lobes_exp(-(sx * sx + sy * sy) / (h.z * h.z));
    // wo.h = |wi + wo| / 2 for unit wi, wo: positive even where dot(wo, h) cancels.
    return lobes_beckmann_reflection_pdf(e, m.alpha_x, m.alpha_y, h.z, 0.5 * lobes_length(wi + wo));
}

float cook_torrance_pdf(CookTorrance m, vec3 wo, vec3 wi) {
    if (!lobes_above(wi, wo)) {
        return 0.0;
    }
    return lobes_mixture_pdf(cook_torrance_specular_probability(m, wo), cook_torrance_specular_pdf(m, wo, wi), wi);
}

// u.z picks the strategy (microfacet with cook_torrance_specular_probability); the half vector
// comes from GGX's visible normals (Heitz 2018) or Beckmann's D(h) cos(theta_h) (Walter 2005).
LobesSample cook_torrance_sample(CookTorrance m, vec3 wo, vec3 u) {
    if (lobes_is_nan(wo.z) || wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    vec3 wi;
    if (u.z < cook_torrance_specular_probability(m, wo)) {
        vec3 h = m.distribution == COOK_TORRANCE_GGX ? lobes_sample_ggx_vndf(wo, m.alpha_x, m.alpha_y, u.x, u.y)
                                                     : lobes_sample_beckmann_h(m.alpha_x, m.alpha_y, u.x, u.y);
        wi = lobes_reflect(wo, h);
    } else {
        wi = lobes_cosine_hemisphere(u.x, u.y);
    }
    return lobes_finish(cook_torrance_eval(m, wi, wo), wo, wi, cook_torrance_pdf(m, wo, wi));
}

#endif
