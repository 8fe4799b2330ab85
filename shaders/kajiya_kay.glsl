// Kajiya and Kay's fibre shading, for a surface whose fibres lie along the tangent T.
//
// Citation: J. T. Kajiya and T. L. Kay, 1989, "Rendering fur with three dimensional textures",
// SIGGRAPH 89, section 4.3 (diffuse, eq. 14; specular, eq. 15):
// I = kd sin(T, L) + ks max(0, cos(cone))^p, sin(T, L) = sqrt(1 - (T.L)^2), and with L and V both
// pointing away from the fibre cos(cone) = sin(T,L) sin(T,V) - (T.L)(T.V). As with Banks, f = I.
// Mirrors crates/lobes/src/models/kajiya_kay.rs. Needs common.glsl before it.

#ifndef LOBES_KAJIYA_KAY_GLSL
#define LOBES_KAJIYA_KAY_GLSL

struct KajiyaKay {
    vec3 kd;
    vec3 ks;
    float exponent;
};

// The fibre terms shared with Goldman's fur (kajiya_kay.rs FibreTerms and fibre_terms) for the
// unit fibre direction t.
struct KajiyaKayFibreTerms {
    float sin_i;
    float sin_o;
    float cone;
    float one_minus_cone;
    float cross_dot;
};

KajiyaKayFibreTerms kajiya_kay_fibre_terms(vec3 t, vec3 wi, vec3 wo) {
    vec3 ci = cross(t, wi);
    vec3 co = cross(t, wo);
    // The sines as |t x w|, and 1 - cone from (t.wi + t.wo)^2 and the difference of the sines
    // (kajiya_kay.rs says why).
    float si = lobes_length(ci);
    float so = lobes_length(co);
    float ti = dot(t, wi);
    float to = dot(t, wo);
    float sum = ti + to;
    float s = si + so;
    float sin_diff = s > 0.0 ? dot(ci - co, ci + co) / s : 0.0;
    return KajiyaKayFibreTerms(si, so, si * so - ti * to, 0.5 * (sum * sum + sin_diff * sin_diff), dot(ci, co));
}

vec3 kajiya_kay_eval(KajiyaKay m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    KajiyaKayFibreTerms ft = kajiya_kay_fibre_terms(vec3(1.0, 0.0, 0.0), wi, wo);
    return m.kd * ft.sin_i + m.ks * lobes_pow_cos(ft.cone, ft.one_minus_cone, m.exponent);
}

// The same fibre mixture as Banks (kajiya_kay.rs; docs/sampling/kajiya_kay.md).
float kajiya_kay_pdf(KajiyaKay m, vec3 wo, vec3 wi) {
    return lobes_fibre_mix_pdf(m.kd, m.ks, m.exponent, wo, wi);
}

LobesSample kajiya_kay_sample(KajiyaKay m, vec3 wo, vec3 u) {
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    vec3 wi = lobes_fibre_mix_sample(lobes_fibre_mix(m.kd, m.ks, m.exponent, wo), u);
    return lobes_finish(kajiya_kay_eval(m, wi, wo), wo, wi, kajiya_kay_pdf(m, wo, wi));
}

#endif
