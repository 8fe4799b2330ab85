// Normalised Blinn-Phong.
//
// Citation: J. F. Blinn, 1977, "Models of light reflection for computer synthesized pictures",
// SIGGRAPH 77, with the approximate normalisation (n + 8) / (8 pi) (F. Giesen, 2009;
// Akenine-Moller et al., Real-Time Rendering, eq. 7.48):
// f = rho_d / pi + rho_s (n + 8) / (8 pi) (n.h)^n.
// Mirrors crates/lobes/src/models/blinn_phong.rs. Needs common.glsl before it.

#ifndef LOBES_BLINN_PHONG_GLSL
#define LOBES_BLINN_PHONG_GLSL

struct BlinnPhong {
    vec3 diffuse;
    vec3 specular;
    float exponent;
};

// (n.h)^n for the unit half vector h, with n.h also as 1 - h.z = (h.x^2 + h.y^2) / (1 + h.z)
// (blinn_phong.rs normal_lobe).
float blinn_phong_normal_lobe(vec3 h, float n) {
    return lobes_pow_cos(h.z, (h.x * h.x + h.y * h.y) / (1.0 + h.z), n);
}

vec3 blinn_phong_eval(BlinnPhong m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    // The half vector as bsdf.rs half_vector computes it; opposite directions (|wi + wo|^2 at
    // most 1e-20) have none, and such pairs are below a horizon anyway.
    vec3 hv = wi + wo;
    float l2 = dot(hv, hv);
    if (!(l2 > 1e-20)) {
        return vec3(0.0);
    }
    vec3 h = hv / sqrt(l2);
    float n = m.exponent;
    float lobe = (n + 8.0) / (8.0 * LOBES_PI) * blinn_phong_normal_lobe(h, n);
    return m.diffuse * LOBES_FRAC_1_PI + m.specular * lobe;
}

// Probabilities of the cosine and half-vector strategies (blinn_phong.rs strategy_probabilities).
vec2 blinn_phong_strategy_probabilities(BlinnPhong m) {
    return lobes_normalise2(lobes_lum(m.diffuse), lobes_lum(m.specular));
}

// p_d cos_i / pi + p_s (n + 1) / (2 pi) (n.h)^n / (4 wo.h) above both horizons (blinn_phong.rs
// pdf), h as eval computes it.
float blinn_phong_pdf(BlinnPhong m, vec3 wo, vec3 wi) {
    if (!lobes_above(wi, wo)) {
        return 0.0;
    }
    vec2 p = blinn_phong_strategy_probabilities(m);
    float pdf = p.x * lobes_cosine_pdf(wi);
    vec3 hv = wi + wo;
    float l2 = dot(hv, hv);
    if (p.y > 0.0 && l2 > 1e-20) {
        vec3 h = hv / sqrt(l2);
        float o_h = dot(wo, h);
        if (h.z > 0.0 && o_h > 0.0) {
            float n = m.exponent;
            pdf += p.y * (n + 1.0) / (2.0 * LOBES_PI) * blinn_phong_normal_lobe(h, n) / (4.0 * o_h);
        }
    }
    return pdf;
}

// Cosine hemisphere, or h from the cos^n lobe about the normal and wi the mirror of wo about it
// (docs/sampling/blinn_phong.md); h facing away from wo, or wi below the horizon, is lost.
LobesSample blinn_phong_sample(BlinnPhong m, vec3 wo, vec3 u) {
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    vec2 p = blinn_phong_strategy_probabilities(m);
    vec3 wi;
    if (lobes_pick2(u.z, p.x, p.y) == 0) {
        wi = lobes_cosine_hemisphere(u.x, u.y);
    } else {
        vec3 h = lobes_lobe_sample(vec3(0.0, 0.0, 1.0), m.exponent, u.x, u.y);
        float o_h = dot(wo, h);
        if (o_h <= 0.0) {
            return LOBES_SAMPLE_LOST;
        }
        wi = lobes_normalize(2.0 * o_h * h - wo);
    }
    return lobes_finish(blinn_phong_eval(m, wi, wo), wo, wi, blinn_phong_pdf(m, wo, wi));
}

#endif
