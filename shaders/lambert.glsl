// Lambert's ideal diffuse reflector: f = albedo / pi.
//
// Citation: J. H. Lambert, 1760, "Photometria"; f = rho_d / pi.
// Mirrors crates/lobes/src/models/lambert.rs. Needs common.glsl before it.

#ifndef LOBES_LAMBERT_GLSL
#define LOBES_LAMBERT_GLSL

struct Lambert {
    vec3 albedo;
};

vec3 lambert_eval(Lambert m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    return m.albedo * LOBES_FRAC_1_PI;
}

// Cosine-hemisphere sampling (lambert.rs; docs/sampling/lambert.md): the weight is the albedo.
float lambert_pdf(Lambert m, vec3 wo, vec3 wi) {
    return lobes_above(wi, wo) ? lobes_cosine_pdf(wi) : 0.0;
}

LobesSample lambert_sample(Lambert m, vec3 wo, vec3 u) {
    vec3 wi = lobes_cosine_hemisphere(u.x, u.y);
    return lobes_finish(lambert_eval(m, wi, wo), wo, wi, lambert_pdf(m, wo, wi));
}

#endif
