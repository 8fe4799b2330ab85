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
    // k.h = |wi + wo| / 2 for unit directions: dot(wi, h) cancels when wi ~ -wo (ashikhmin_shirley.rs).
    float kh = 0.5 * lobes_length(wi + wo);
    float norm = sqrt((m.nu + 1.0) * (m.nv + 1.0)) / (8.0 * LOBES_PI);
    // (n.h)^e with n.h also as 1 - n.h = (h.x^2 + h.y^2) / (1 + h.z).
    float n_h = lobes_pow_cos(h.z, (h.x * h.x + h.y * h.y) / (1.0 + h.z), ashikhmin_shirley_exponent(m, h));
    float lobe = norm * n_h / (kh * max(wi.z, wo.z));
    vec3 fresnel = lobes_fresnel_schlick(m.rs, kh);
    float diffuse_shape = (1.0 - lobes_pow5(1.0 - 0.5 * wi.z)) * (1.0 - lobes_pow5(1.0 - 0.5 * wo.z));
    vec3 diffuse = m.rd * (vec3(1.0) - m.rs) * (ASHIKHMIN_SHIRLEY_DIFFUSE_NORM * diffuse_shape);
    return fresnel * lobe + diffuse;
}

// The chance of the half-vector strategy (ashikhmin_shirley.rs specular_probability): Schlick's F
// at wo.z against Rd (1 - Rs).
float ashikhmin_shirley_specular_probability(AshikhminShirley m, vec3 wo) {
    vec3 f = lobes_fresnel_schlick(m.rs, min(wo.z, 1.0));
    return lobes_specular_probability(lobes_lum(f), lobes_lum(m.rd * (vec3(1.0) - m.rs)));
}

// A half vector from the paper's p_h (eq. 9; ashikhmin_shirley.rs sample_h): quarters of u1 pick
// the quadrant (odd ones mirrored, so the map is continuous), the azimuth is atan(sqrt((nu + 1) /
// (nv + 1)) tan(pi xi / 2)) without tan's pole, and cos(theta_h) = u2^(1 / (e + 1)) through expm1.
vec3 ashikhmin_shirley_sample_h(AshikhminShirley m, float u1, float u2) {
    float k = sqrt((m.nu + 1.0) / (m.nv + 1.0));
    float v = 4.0 * u1;
    int q = min(int(v), 3);
    float xi = v - float(q);
    if (q == 1 || q == 3) {
        xi = 1.0 - xi;
    }
    vec2 sc = lobes_sin_cos_turns(0.25 * xi);
    float c = max(sc.y, 0.0);
    float s = k * sc.x;
    float l = sqrt(c * c + s * s);
    float c1 = c / l;
    float s1 = s / l;
    float cp = (q == 1 || q == 2) ? -c1 : c1;
    float sp = q >= 2 ? -s1 : s1;
    float e = m.nu * cp * cp + m.nv * sp * sp;
    float one_minus_cos = -lobes_exp_m1(lobes_ln(u2) / (e + 1.0));
    float sin_t = sqrt(max(one_minus_cos * (2.0 - one_minus_cos), 0.0));
    return vec3(sin_t * cp, sin_t * sp, 1.0 - one_minus_cos);
}

// p_h(h) / (4 wo.h) at wi, both above the horizon (ashikhmin_shirley.rs specular_pdf), in the log
// domain with ln(n.h) from the tangential part near the normal.
float ashikhmin_shirley_specular_pdf(AshikhminShirley m, vec3 wo, vec3 wi) {
    vec3 h = lobes_normalize(wi + wo);
    float wo_h = 0.5 * lobes_length(wi + wo);
    float e = ashikhmin_shirley_exponent(m, h);
    float r2 = h.x * h.x + h.y * h.y;
    float ln_hz = r2 < 0.5 ? 0.5 * lobes_ln_1p(-r2) : lobes_ln(h.z);
    float norm = sqrt((m.nu + 1.0) * (m.nv + 1.0)) / (2.0 * LOBES_PI);
    return min(lobes_exp(e * ln_hz + lobes_ln(norm / (4.0 * wo_h))), LOBES_FLOAT_MAX);
}

float ashikhmin_shirley_pdf(AshikhminShirley m, vec3 wo, vec3 wi) {
    if (!lobes_above(wi, wo)) {
        return 0.0;
    }
    return lobes_mixture_pdf(ashikhmin_shirley_specular_probability(m, wo), ashikhmin_shirley_specular_pdf(m, wo, wi),
        wi);
}

// u.z picks the strategy (the half-vector lobe with ashikhmin_shirley_specular_probability).
LobesSample ashikhmin_shirley_sample(AshikhminShirley m, vec3 wo, vec3 u) {
    if (lobes_is_nan(wo.z) || wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    vec3 wi = u.z < ashikhmin_shirley_specular_probability(m, wo)
        ? lobes_reflect(wo, ashikhmin_shirley_sample_h(m, u.x, u.y))
        : lobes_cosine_hemisphere(u.x, u.y);
    return lobes_finish(ashikhmin_shirley_eval(m, wi, wo), wo, wi, ashikhmin_shirley_pdf(m, wo, wi));
}

#endif
