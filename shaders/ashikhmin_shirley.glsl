// Ashikhmin and Shirley's anisotropic Phong model.
//
// Citation: M. Ashikhmin and P. Shirley, 2000, "An anisotropic Phong BRDF model", Journal of
// Graphics Tools 5(2), eqs. (4) and (5): f = rho_s + rho_d,
// rho_s = sqrt((nu+1)(nv+1)) / (8 pi) (n.h)^(nu cos^2(phi_h) + nv sin^2(phi_h)) /
//         ((h.k) max(n.k1, n.k2)) F(k.h), F = Rs + (1 - Rs)(1 - k.h)^5,
// rho_d = 28 Rd / (23 pi) (1 - Rs) (1 - (1 - n.k1/2)^5) (1 - (1 - n.k2/2)^5).
// u = tangent, v = bitangent; cos^2(phi_h) = hx^2 / (hx^2 + hy^2).
// Mirrors crates/lobes/src/models/ashikhmin_shirley.rs. Needs common.glsl before it.

#ifndef LOBES_ASHIKHMIN_SHIRLEY_GLSL
#define LOBES_ASHIKHMIN_SHIRLEY_GLSL

struct AshikhminShirley {
    vec3 rs;
    vec3 rd;
    float nu;
    float nv;
};

// 28 / (23 pi) as the Rust code's f32 arithmetic gives it.
const float ASHIKHMIN_SHIRLEY_DIFFUSE_NORM = 0.387507707;

// The half-vector exponent nu cos^2(phi_h) + nv sin^2(phi_h) (ashikhmin_shirley.rs exponent).
float ashikhmin_shirley_exponent(AshikhminShirley m, vec3 h) {
    float r2 = h.x * h.x + h.y * h.y;
    // At h = n the azimuth is undefined and (n.h)^e = 1 for any e: take e = nu.
    if (r2 > 0.0) {
        return (m.nu * h.x * h.x + m.nv * h.y * h.y) / r2;
    }
    return m.nu;
}

vec3 ashikhmin_shirley_eval(AshikhminShirley m, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec3(0.0);
    }
    vec3 h = lobes_normalize(wi + wo);
    float kh = dot(wi, h);
    float norm = sqrt((m.nu + 1.0) * (m.nv + 1.0)) / (8.0 * LOBES_PI);
    float lobe = norm * lobes_pow(h.z, ashikhmin_shirley_exponent(m, h)) / (kh * max(wi.z, wo.z));
    vec3 fresnel = lobes_fresnel_schlick(m.rs, kh);
    float diffuse_shape = (1.0 - lobes_pow5(1.0 - 0.5 * wi.z)) * (1.0 - lobes_pow5(1.0 - 0.5 * wo.z));
    vec3 diffuse = m.rd * (vec3(1.0) - m.rs) * (ASHIKHMIN_SHIRLEY_DIFFUSE_NORM * diffuse_shape);
    return fresnel * lobe + diffuse;
}

#endif
