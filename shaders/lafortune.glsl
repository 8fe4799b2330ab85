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

// The lobe's value per channel, no diffuse (lafortune.rs Lobe::eval).
vec3 lafortune_lobe_eval(LafortuneLobe l, vec3 wi, vec3 wo) {
    vec3 base = l.cx * (wi.x * wo.x) + l.cy * (wi.y * wo.y) + l.cz * (wi.z * wo.z);
    return vec3(lobes_pow(max(base.x, 0.0), l.n.x), lobes_pow(max(base.y, 0.0), l.n.y),
        lobes_pow(max(base.z, 0.0), l.n.z));
}

vec3 lafortune_eval(Lafortune m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    // The lobes are added in order after the diffuse term, as in the Rust code.
    vec3 f = m.diffuse * LOBES_FRAC_1_PI;
    for (int j = 0; j < LAFORTUNE_MAX_LOBES; ++j) {
        if (j >= m.lobe_count) {
            break;
        }
        f += lafortune_lobe_eval(m.lobes[j], wi, wo);
    }
    return f;
}

#endif
