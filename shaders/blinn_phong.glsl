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
    float lobe = (n + 8.0) / (8.0 * LOBES_PI) * lobes_pow(h.z, n);
    return m.diffuse * LOBES_FRAC_1_PI + m.specular * lobe;
}

#endif
