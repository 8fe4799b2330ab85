// Banks' anisotropic reflection for surfaces with an embedded direction (brushed, scratched).
//
// Citation: D. C. Banks, 1994, "Illumination in diverse codimensions", SIGGRAPH 94, section 4:
// I = kd (L.N') + ks max(0, V.R')^n with N' the projection of L onto the plane perpendicular to T,
// so that L.N' = sqrt(1 - (L.T)^2) and V.R' = sqrt(1 - (L.T)^2) sqrt(1 - (V.T)^2) - (L.T)(V.T).
// Banks' self-shadowing factor max(0, N.L) is the cosine the renderer applies, so f = I.
// Mirrors crates/lobes/src/models/banks.rs. Needs common.glsl before it.

#ifndef LOBES_BANKS_GLSL
#define LOBES_BANKS_GLSL

struct Banks {
    vec3 kd;
    vec3 ks;
    float exponent;
};

vec3 banks_eval(Banks m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    // sin(T, wi) from the components across the tangent, and V.R' also as 1 - V.R' from
    // differences of nearly equal numbers (banks.rs says why).
    float l_n = lobes_safe_sqrt(wi.y * wi.y + wi.z * wi.z);
    float v_n = lobes_safe_sqrt(wo.y * wo.y + wo.z * wo.z);
    float sin_diff = ((wi.y - wo.y) * (wi.y + wo.y) + (wi.z - wo.z) * (wi.z + wo.z)) / (l_n + v_n);
    float cos_sum = wi.x + wo.x;
    float one_minus_v_r = 0.5 * (cos_sum * cos_sum + sin_diff * sin_diff);
    float v_r = l_n * v_n - wi.x * wo.x;
    return m.kd * l_n + m.ks * lobes_pow_cos(v_r, one_minus_v_r, m.exponent);
}

// The fibre mixture of sampling.glsl: cosine hemisphere for kd, a band about the mirror cone
// T.wi = -T.wo for ks (banks.rs; docs/sampling/banks.md).
float banks_pdf(Banks m, vec3 wo, vec3 wi) {
    return lobes_fibre_mix_pdf(m.kd, m.ks, m.exponent, wo, wi);
}

LobesSample banks_sample(Banks m, vec3 wo, vec3 u) {
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    vec3 wi = lobes_fibre_mix_sample(lobes_fibre_mix(m.kd, m.ks, m.exponent, wo), u);
    return lobes_finish(banks_eval(m, wi, wo), wo, wi, banks_pdf(m, wo, wi));
}

#endif
