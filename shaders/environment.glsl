// lobes GLSL library: an environment map's lookup and importance sampler, and the power heuristic
// that weighs it against a material's own sampler.
//
// Mirrors crates/lobes/src/envmap.rs (docs/envmap.md has the mapping, the bilinear lookup and the
// sampling density) and crates/lobes-render/src/lighting.rs power_heuristic. Needs common.glsl
// before it. Storage-agnostic: the includer defines, before this file,
// - ENV_W, ENV_H (uint): the map's size in texels; ENV_COS, ENV_SIN (float): the cosine and sine of
//   its rotation about +y; ENV_SCALE (float): its radiance scale;
// - vec4 env_texel(uint x, uint y): texel (x, y)'s record (r, g, b, q), q the node value of the
//   sampling density in (u, v) (EnvMap::sampling_tables, row-major);
// - vec2 env_row_alias(uint y): entry y of the alias table over the H - 1 patch rows (keep
//   threshold, alias row);
// - vec2 env_patch_alias(uint x, uint y): entry x of row y's alias table over its W patches (keep
//   threshold, alias column).
// The GPU renderer reads them from its scene words (shaders/render/words.glsl), the explorer's lit
// view from textures (crates/lobes-explore/web/explore.js).

#ifndef LOBES_ENVIRONMENT_GLSL
#define LOBES_ENVIRONMENT_GLSL

// The record of patch (x, y)'s four corners, blended at (fx, fy) as the lookup blends them.
vec4 env_blend(uint x, uint y, float fx, float fy) {
    uint x1 = x + 1u == ENV_W ? 0u : x + 1u;
    vec4 top = env_texel(x, y) * (1.0 - fx) + env_texel(x1, y) * fx;
    vec4 bottom = env_texel(x, y + 1u) * (1.0 - fx) + env_texel(x1, y + 1u) * fx;
    return top * (1.0 - fy) + bottom * fy;
}

// Radiance (xyz) and solid-angle density (w) toward world direction d (EnvMap::eval_pdf): theta
// as atan(sin, cos), as the CPU computes it.
vec4 env_eval_pdf(vec3 d) {
    vec3 m = vec3(ENV_COS * d.x - ENV_SIN * d.z, d.y, ENV_SIN * d.x + ENV_COS * d.z);
    float len = lobes_length(m);
    if (!(len > 0.0) || lobes_is_inf(len)) {
        return vec4(0.0);
    }
    float rho = sqrt(m.x * m.x + m.z * m.z);
    // On the poles the azimuth is taken as 0, as in Mitsuba.
    float u = 0.0;
    if (rho > 0.0) {
        u = atan(m.x, -m.z) / (2.0 * LOBES_PI);
        u = u < 0.0 ? u + 1.0 : u;
    }
    float v = atan(rho, m.y) / LOBES_PI;
    float gx = u * float(ENV_W) - 0.5;
    float fl = floor(gx);
    uint x = fl < 0.0 ? ENV_W - 1u : min(uint(fl), ENV_W - 1u);
    uint rows = ENV_H - 1u;
    float gy = v * float(rows);
    uint y = min(uint(gy), rows - 1u);
    vec4 b = env_blend(x, y, clamp(gx - fl, 0.0, 1.0), clamp(gy - float(y), 0.0, 1.0));
    float sin_theta = rho / len;
    float pdf = b.w / (2.0 * LOBES_PI * LOBES_PI * sin_theta);
    if (!(sin_theta > 0.0) || !(pdf > 0.0) || lobes_is_inf(pdf)) {
        pdf = 0.0;
    }
    return vec4(b.xyz * ENV_SCALE, pdf);
}

// An alias-table pick (envmap.rs alias_pick) with s = u n over a table of n entries, in two steps
// because the entry is read between them: the column s falls in, then, given that column's entry
// (threshold, alias), the pick (x) and the leftover fraction, uniform again (y).
uint env_alias_column(float s, uint n) {
    return min(uint(s), n - 1u);
}

vec2 env_alias_resolve(float s, uint column, vec2 entry) {
    // The largest float below 1 keeps the leftover inside [0, 1).
    const float ONE_BELOW = 1.0 - 5.9604645e-8;
    float frac = clamp(s - float(column), 0.0, ONE_BELOW);
    if (frac < entry.x) {
        return vec2(float(column), frac / entry.x);
    }
    return vec2(entry.y, min((frac - entry.x) / (1.0 - entry.x), ONE_BELOW));
}

// Inverse of the cumulative distribution of the density (1 - t) a + t b on [0, 1] at u
// (envmap.rs sample_linear).
float env_sample_linear(float u, float a, float b) {
    float den = a + sqrt((1.0 - u) * a * a + u * b * b);
    return clamp(den > 0.0 ? u * (a + b) / den : u, 0.0, 1.0);
}

// A direction drawn as EnvMap::sample draws it: xyz of `dir`, and radiance (xyz) with density (w);
// w = 0 for no sample.
vec4 env_sample(vec2 u, out vec3 dir) {
    dir = vec3(0.0, 1.0, 0.0);
    uint rows = ENV_H - 1u;
    float s_row = clamp(u.x, 0.0, 1.0) * float(rows);
    uint c_row = env_alias_column(s_row, rows);
    vec2 row = env_alias_resolve(s_row, c_row, env_row_alias(c_row));
    uint y = uint(row.x);
    float s_col = clamp(u.y, 0.0, 1.0) * float(ENV_W);
    uint c_col = env_alias_column(s_col, ENV_W);
    vec2 col = env_alias_resolve(s_col, c_col, env_patch_alias(c_col, y));
    uint x = uint(col.x);
    // The corners' node values: the marginal in fy is linear between the row sums, the
    // conditional in fx linear between the columns blended at fy.
    uint x1 = x + 1u == ENV_W ? 0u : x + 1u;
    float q00 = env_texel(x, y).w;
    float q10 = env_texel(x1, y).w;
    float q01 = env_texel(x, y + 1u).w;
    float q11 = env_texel(x1, y + 1u).w;
    float fy = env_sample_linear(row.y, q00 + q10, q01 + q11);
    float fx = env_sample_linear(col.y, q00 * (1.0 - fy) + q01 * fy, q10 * (1.0 - fy) + q11 * fy);
    vec4 b = env_blend(x, y, fx, fy);
    float uu = (float(x) + 0.5 + fx) / float(ENV_W);
    float vv = (float(y) + fy) / float(rows);
    float sin_theta = sin(LOBES_PI * vv);
    float cos_theta = cos(LOBES_PI * vv);
    float pdf = b.w / (2.0 * LOBES_PI * LOBES_PI * sin_theta);
    if (!(sin_theta > 0.0) || !(pdf > 0.0) || lobes_is_inf(pdf)) {
        return vec4(0.0);
    }
    vec3 m = vec3(sin_theta * sin(2.0 * LOBES_PI * uu), cos_theta, -sin_theta * cos(2.0 * LOBES_PI * uu));
    dir = lobes_normalize(vec3(ENV_COS * m.x + ENV_SIN * m.z, m.y, -ENV_SIN * m.x + ENV_COS * m.z));
    return vec4(b.xyz * ENV_SCALE, pdf);
}

// Veach's power heuristic for density a against b (lighting.rs power_heuristic), as a ratio so
// that large densities do not overflow.
float power_heuristic(float a, float b) {
    if (!(a > 0.0)) {
        return 0.0;
    }
    if (!(b > 0.0)) {
        return 1.0;
    }
    float r = b / a;
    return 1.0 / (1.0 + r * r);
}

#endif
