// Normalised (modified) Phong.
//
// Citation: E. P. Lafortune and Y. D. Willems, 1994, "Using the modified Phong reflectance model
// for physically based rendering", Tech. Rep. CW197, KU Leuven, eq. (3):
// f = rho_d / pi + rho_s (n + 2) / (2 pi) max(0, r.wo)^n, r = (-wi.x, -wi.y, wi.z) the mirror of wi.
// Mirrors crates/lobes/src/models/phong.rs. Needs common.glsl before it.

#ifndef LOBES_PHONG_GLSL
#define LOBES_PHONG_GLSL

struct Phong {
    vec3 diffuse;
    vec3 specular;
    float exponent;
};

// max(0, r.wo)^n with r the mirror of wi, and r.wo also as 1 - r.wo = |r - wo|^2 / 2, which keeps
// its precision near the peak (phong.rs mirror_lobe).
float phong_mirror_lobe(vec3 wi, vec3 wo, float n) {
    float r_dot_o = -wi.x * wo.x - wi.y * wo.y + wi.z * wo.z;
    vec3 dr = vec3(wi.x + wo.x, wi.y + wo.y, wi.z - wo.z);
    return lobes_pow_cos(r_dot_o, 0.5 * (dr.x * dr.x + dr.y * dr.y + dr.z * dr.z), n);
}

vec3 phong_eval(Phong m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    float n = m.exponent;
    float lobe = (n + 2.0) / (2.0 * LOBES_PI) * phong_mirror_lobe(wi, wo, n);
    return m.diffuse * LOBES_FRAC_1_PI + m.specular * lobe;
}

// Probabilities of the cosine and lobe strategies (phong.rs strategy_probabilities): the terms'
// luminances; with n = 0 the lobe is constant and joins the cosine share.
vec2 phong_strategy_probabilities(Phong m) {
    if (m.exponent == 0.0) {
        return lobes_normalise2(lobes_lum(m.diffuse) + lobes_lum(m.specular), 0.0);
    }
    return lobes_normalise2(lobes_lum(m.diffuse), lobes_lum(m.specular));
}

// p_d cos_i / pi + p_s (n + 1) / (2 pi) max(0, r.wi)^n above both horizons (phong.rs pdf).
float phong_pdf(Phong m, vec3 wo, vec3 wi) {
    if (!lobes_above(wi, wo)) {
        return 0.0;
    }
    vec2 p = phong_strategy_probabilities(m);
    float pdf = p.x * lobes_cosine_pdf(wi);
    if (p.y > 0.0) {
        float n = m.exponent;
        pdf += p.y * (n + 1.0) / (2.0 * LOBES_PI) * phong_mirror_lobe(wi, wo, n);
    }
    return pdf;
}

// Cosine hemisphere or the cos^n lobe about the mirror direction (Lafortune & Willems 1994;
// docs/sampling/phong.md); lobe samples below the horizon are lost.
LobesSample phong_sample(Phong m, vec3 wo, vec3 u) {
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    vec2 p = phong_strategy_probabilities(m);
    vec3 wi = lobes_pick2(u.z, p.x, p.y) == 0 ? lobes_cosine_hemisphere(u.x, u.y)
                                                : lobes_lobe_sample(vec3(-wo.x, -wo.y, wo.z), m.exponent, u.x, u.y);
    return lobes_finish(phong_eval(m, wi, wo), wo, wi, phong_pdf(m, wo, wi));
}

#endif
