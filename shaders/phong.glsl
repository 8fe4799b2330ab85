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

vec3 phong_eval(Phong m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    float r_dot_o = -wi.x * wo.x - wi.y * wo.y + wi.z * wo.z;
    float n = m.exponent;
    float lobe = (n + 2.0) / (2.0 * LOBES_PI) * lobes_pow(max(r_dot_o, 0.0), n);
    return m.diffuse * LOBES_FRAC_1_PI + m.specular * lobe;
}

#endif
