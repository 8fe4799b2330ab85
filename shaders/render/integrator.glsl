// lobes GPU renderer: path tracing with next-event estimation and MIS (direct lighting at
// MAX_DEPTH 2), one invocation per pixel, `sample_count` samples each per dispatch, the mirror of
// crates/lobes-render/src/integrator.rs, packet.rs and render.rs. crates/lobes-gpu/src/render.rs puts in front
// of this file: the model library, the scene's constants (sizes, offsets into `words`, camera,
// film, seed; see there), `material_eval(id, coverage, wi, wo)`, `material_sample(id, coverage,
// wo, u)` and `material_pdf(id, coverage, wo, wi)` (each model's <model>_eval, <model>_sample and
// <model>_pdf), shaders/render/words.glsl (the scene words and their readers),
// shaders/environment.glsl (the environment's lookup and sampler, and the power heuristic) and
// shaders/render/sampler.glsl (the Sobol' points).
//
// With LOBES_TORUS defined, shaders/render/torus.glsl comes before this file and the torus
// (instance kind 5) is intersected in double precision.
//
// Scene data is one array of 32-bit words (floats through uintBitsToFloat); the record layouts
// are documented next to the Rust code that writes them (render.rs `Packer`). Differences from
// the CPU, none of which changes the expected value of a pixel:
// - random numbers: the scene's sampler, with seeds hashed in 32 bits: the Sobol' points of
//   sampler.glsl (the CPU's construction, bit for bit for the same seeds), or independent ones
//   from a 32-bit PCG (LCG step, RXS-M-XS output) per (seed, pixel, sample) instead of one PCG32
//   stream per pixel; the draws of a path are grouped as the CPU groups them (`draw2`);
// - the BSDF-side strategy (the MIS partner of the environment and the quad lights, and the path's
//   continuation) is the models' own importance sampler, as on the CPU, but with the driver's
//   sin, cos and sqrt, so individual directions differ by rounding;
// - triangles are intersected by Moller-Trumbore (the CPU's watertight test needs f64 for its
//   fallback); instances are tested one after another behind their world boxes.

layout(local_size_x = 8, local_size_y = 8) in;

// Per pixel: RGB sum of the good samples, and their count.
layout(std430, set = 0, binding = 1) buffer Accum { vec4 accum[]; };
// Per pixel: samples dropped as NaN or infinite, shading points without a tangent (per pixel
// rather than global counters: naga's GLSL front end has no atomics).
layout(std430, set = 0, binding = 2) buffer Stats { uvec2 stats[]; };
layout(std140, set = 0, binding = 3) uniform Pass {
    uint sample_start;
    uint sample_count;
    uint row_start;
    uint row_count;
};

const uint NONE = 0xffffffffu;
// Relative rounding error of a computed coordinate (geometry/mod.rs REL_ERROR, 2^-20).
const float REL_ERROR = 9.53674316e-7;
// Box exit widening of the slab test (aabb.rs EXIT_WIDEN: 1 + 2 gamma_3).
const float EXIT_WIDEN = 1.00000036;
// Shadow rays stop this fraction short of a point light (integrator.rs SHADOW_SHORTEN).
const float SHADOW_SHORTEN = 0.9999;
// Relative distance from a radial field's axis below which it is undefined (tangent.rs AXIS_EPS).
const float AXIS_EPS = 1e-5;
// Tangent-map texels closer than this to neutral encode no direction (tangent.rs MAP_DEAD_ZONE).
const float MAP_DEAD_ZONE = 0.00784313772;

bool finite3(vec3 v) {
    return !(lobes_is_nan(v.x) || lobes_is_nan(v.y) || lobes_is_nan(v.z) || lobes_is_inf(v.x) ||
             lobes_is_inf(v.y) || lobes_is_inf(v.z));
}

float max3(vec3 v) {
    return max(v.x, max(v.y, v.z));
}

// ---- Random numbers ----

uint rng_state;
uint tangent_fallbacks;

// The sample's index in its pixel's sequence and the pixel's sampler seed (Sobol' points).
uint sample_index;
uint sampler_seed;

// A uniform float in [0, 1) from the pixel's stream (sampling.glsl lobes_uniform).
float uniform1() {
    return lobes_uniform(rng_state);
}

// Group `id`'s pair (sampler.glsl `group`): its Sobol' point, or the next two independent numbers.
vec2 draw2(uint id) {
    if (SAMPLER_SOBOL) {
        return point(sample_index, sampler_seeds(sampler_seed, id));
    }
    float u0 = uniform1();
    float u1 = uniform1();
    return vec2(u0, u1);
}

// Group `id`'s number: its point's first coordinate, or the next independent number.
float draw1(uint id) {
    if (SAMPLER_SOBOL) {
        return point(sample_index, sampler_seeds(sampler_seed, id)).x;
    }
    return uniform1();
}

// ---- Textures (texture.rs Texture::eval) ----

// Record: width, height, wrap (0 repeat, 1 clamp), v origin (0 top, 1 bottom), texel offset.
// The two texel indices along one axis of n texels and the weight of the second.
vec3 tex_axis(float t, uint n, uint wrap) {
    float tt = wrap == 0u ? t - floor(t) : clamp(t, 0.0, 1.0);
    float x = tt * float(n) - 0.5;
    float x0 = floor(x);
    float frac = x - x0;
    // A NaN coordinate: index 0, and the NaN weight carries through (as on the CPU).
    int i0 = lobes_is_nan(x0) ? 0 : int(x0);
    int ni = int(n);
    int a;
    int b;
    if (wrap == 0u) {
        a = ((i0 % ni) + ni) % ni;
        b = (((i0 + 1) % ni) + ni) % ni;
    } else {
        a = clamp(i0, 0, ni - 1);
        b = clamp(i0 + 1, 0, ni - 1);
    }
    return vec3(float(a), float(b), frac);
}

vec4 tex_eval(uint rec, vec2 uv) {
    uint w = words[rec];
    uint h = words[rec + 1u];
    uint wrap = words[rec + 2u];
    float v = words[rec + 3u] == 0u ? uv.y : 1.0 - uv.y;
    uint base = words[rec + 4u];
    vec3 ax = tex_axis(uv.x, w, wrap);
    vec3 ay = tex_axis(v, h, wrap);
    uint x0 = uint(ax.x);
    uint x1 = uint(ax.y);
    uint y0 = uint(ay.x);
    uint y1 = uint(ay.y);
    vec4 t00 = wv4(base + 4u * (y0 * w + x0));
    vec4 t10 = wv4(base + 4u * (y0 * w + x1));
    vec4 t01 = wv4(base + 4u * (y1 * w + x0));
    vec4 t11 = wv4(base + 4u * (y1 * w + x1));
    vec4 top = t00 + (t10 - t00) * ax.z;
    vec4 bottom = t01 + (t11 - t01) * ax.z;
    return top + (bottom - top) * ay.z;
}

float tex_channel(uint rec, vec2 uv, uint channel) {
    vec4 t = tex_eval(rec, uv);
    return channel == 0u ? t.x : (channel == 1u ? t.y : (channel == 2u ? t.z : t.w));
}

// A scalar parameter record: kind (0 constant, 1 texture), value or texture record, channel,
// scale (scene.rs Scalar::eval).
float scalar_eval(uint rec, vec2 uv) {
    if (words[rec] == 0u) {
        return wf(rec + 1u);
    }
    return tex_channel(words[rec + 1u], uv, words[rec + 2u]) * wf(rec + 3u);
}

// ---- Rays and hits ----

struct Hit {
    float t;
    vec3 p;
    vec3 ng;
    vec3 n;
    vec2 uv;
    vec3 dpdu;
    vec4 vtan;
    bool has_vtan;
    vec3 p_object;
    uint inst;
    float p_error;
};

// Instance record offsets (render.rs INST_*).
vec3 inst_apply(uint base, vec3 p, float w) {
    return wv3(base) * p.x + wv3(base + 3u) * p.y + wv3(base + 6u) * p.z + wv3(base + 9u) * w;
}

// The entry distance into box (lo, hi), or -1 when the ray misses it within t_max
// (aabb.rs Aabb::hit).
float box_hit(vec3 lo, vec3 hi, vec3 o, vec3 inv_d, float t_max) {
    vec3 t0 = (lo - o) * inv_d;
    vec3 t1 = (hi - o) * inv_d;
    vec3 tn = min(t0, t1);
    vec3 tf = max(t0, t1);
    float near = max(max(tn.x, tn.y), max(tn.z, 0.0));
    float far = min(tf.x, min(tf.y, tf.z)) * EXIT_WIDEN;
    return (near <= far && near < t_max) ? near : -1.0;
}

vec3 inv_dir(vec3 d) {
    // A zero component's infinite reciprocal is clamped to the largest float, so that 0 * it is 0
    // (aabb.rs SlabRay::new).
    return clamp(vec3(1.0) / d, vec3(-LOBES_FLOAT_MAX), vec3(LOBES_FLOAT_MAX));
}

// Sphere (sphere.rs hit_t): the nearest t in (0, t_max), or -1.
float sphere_t(float radius, vec3 o, vec3 d, float t_max) {
    float a = dot(d, d);
    float b = -dot(o, d);
    float r2 = radius * radius;
    vec3 l = o + d * (b / a);
    float disc = a * (r2 - dot(l, l));
    if (!(disc >= 0.0)) {
        return -1.0;
    }
    float c = dot(o, o) - r2;
    float q = b + (b >= 0.0 ? 1.0 : -1.0) * sqrt(disc);
    float t0 = q == 0.0 ? 0.0 : c / q;
    float t1 = q == 0.0 ? 0.0 : q / a;
    float lo = min(t0, t1);
    float hi = max(t0, t1);
    float t = lo > 0.0 ? lo : hi;
    return (t > 0.0 && t < t_max) ? t : -1.0;
}

// Disc and quad (disc.rs, quad.rs hit_t); a = radius or width, b = height.
float planar_t(uint kind, float a, float b, vec3 o, vec3 d, float t_max) {
    float t = -o.z / d.z;
    if (!(t > 0.0 && t < t_max)) {
        return -1.0;
    }
    float x = o.x + t * d.x;
    float y = o.y + t * d.y;
    bool inside = kind == 1u ? x * x + y * y <= a * a : abs(x) <= 0.5 * a && abs(y) <= 0.5 * b;
    return inside ? t : -1.0;
}

// Open cylinder (cylinder.rs hit_t).
float cylinder_t(float radius, float height, vec3 o, vec3 d, float t_max) {
    float a = d.x * d.x + d.y * d.y;
    if (!(a > 0.0)) {
        return -1.0;
    }
    float b = -(o.x * d.x + o.y * d.y);
    float r2 = radius * radius;
    float lx = o.x + d.x * (b / a);
    float ly = o.y + d.y * (b / a);
    float disc = a * (r2 - (lx * lx + ly * ly));
    if (!(disc >= 0.0)) {
        return -1.0;
    }
    float c = o.x * o.x + o.y * o.y - r2;
    float q = b + (b >= 0.0 ? 1.0 : -1.0) * sqrt(disc);
    float t0 = q == 0.0 ? 0.0 : c / q;
    float t1 = q == 0.0 ? 0.0 : q / a;
    float lo = min(t0, t1);
    float hi = max(t0, t1);
    float z = o.z + lo * d.z;
    if (lo > 0.0 && lo < t_max && z >= 0.0 && z <= height) {
        return lo;
    }
    z = o.z + hi * d.z;
    if (hi > 0.0 && hi < t_max && z >= 0.0 && z <= height) {
        return hi;
    }
    return -1.0;
}

// Moller-Trumbore, both sides: (t, b1, b2) with t in (0, t_max), or t = -1.
vec3 triangle_hit(uint slot, vec3 o, vec3 d, float t_max) {
    vec3 p0 = wv3(slot);
    vec3 e1 = wv3(slot + 3u) - p0;
    vec3 e2 = wv3(slot + 6u) - p0;
    vec3 pv = cross(d, e2);
    float det = dot(e1, pv);
    if (det == 0.0) {
        return vec3(-1.0);
    }
    float inv = 1.0 / det;
    vec3 s = o - p0;
    float b1 = dot(s, pv) * inv;
    if (b1 < 0.0 || b1 > 1.0) {
        return vec3(-1.0);
    }
    vec3 qv = cross(s, e1);
    float b2 = dot(d, qv) * inv;
    if (b2 < 0.0 || b1 + b2 > 1.0) {
        return vec3(-1.0);
    }
    float t = dot(e2, qv) * inv;
    return (t > 0.0 && t < t_max) ? vec3(t, b1, b2) : vec3(-1.0);
}

// Nearest triangle of mesh record `mesh` along the object-space ray: (t, b1, b2) and the slot in
// `slot_out`; t = -1 for none. With `any`, the first hit found.
vec3 mesh_hit(uint mesh, vec3 o, vec3 d, float t_max, bool any, out uint slot_out) {
    uint node_base = words[mesh];
    uint tri_base = words[mesh + 1u];
    vec3 inv_d = inv_dir(d);
    vec3 best = vec3(-1.0);
    float t_best = t_max;
    slot_out = 0u;
    uint stack[BVH_STACK];
    uint sp = 0u;
    uint node = 0u;
    if (box_hit(wv3(node_base), wv3(node_base + 4u), o, inv_d, t_best) < 0.0) {
        return best;
    }
    for (;;) {
        uint nb = node_base + 8u * node;
        uint first = words[nb + 3u];
        uint count = words[nb + 7u];
        bool descended = false;
        if (count > 0u) {
            for (uint s = first; s < first + count; ++s) {
                vec3 h = triangle_hit(tri_base + 12u * s, o, d, t_best);
                if (h.x > 0.0) {
                    best = h;
                    t_best = h.x;
                    slot_out = s;
                    if (any) {
                        return best;
                    }
                }
            }
        } else {
            uint lb = node_base + 8u * first;
            uint rb = lb + 8u;
            float tl = box_hit(wv3(lb), wv3(lb + 4u), o, inv_d, t_best);
            float tr = box_hit(wv3(rb), wv3(rb + 4u), o, inv_d, t_best);
            if (tl >= 0.0 && tr >= 0.0) {
                bool left_first = tl <= tr;
                stack[sp] = left_first ? first + 1u : first;
                sp += 1u;
                node = left_first ? first : first + 1u;
                descended = true;
            } else if (tl >= 0.0) {
                node = first;
                descended = true;
            } else if (tr >= 0.0) {
                node = first + 1u;
                descended = true;
            }
        }
        if (!descended) {
            if (sp == 0u) {
                return best;
            }
            sp -= 1u;
            node = stack[sp];
        }
    }
    return best;
}

// The candidate hit of instance record `ib`: (t, b1, b2) and the slot; t = -1 for none.
vec3 instance_hit(uint ib, vec3 ro, vec3 rd, float t_max, bool any, out uint slot) {
    slot = 0u;
    uint kind = words[ib];
    vec3 o = inst_apply(ib + INST_TO_OBJECT, ro, 1.0);
    vec3 d = inst_apply(ib + INST_TO_OBJECT, rd, 0.0);
    float a = wf(ib + 2u);
    float b = wf(ib + 3u);
    if (kind == 0u) {
        return vec3(sphere_t(a, o, d, t_max), 0.0, 0.0);
    } else if (kind == 1u || kind == 2u) {
        return vec3(planar_t(kind, a, b, o, d, t_max), 0.0, 0.0);
    } else if (kind == 3u) {
        return vec3(cylinder_t(a, b, o, d, t_max), 0.0, 0.0);
    }
#ifdef LOBES_TORUS
    if (kind == 5u) {
        return vec3(torus_t(a, b, o, d, t_max), 0.0, 0.0);
    }
#endif
    return mesh_hit(OFF_MESHES + MESH_WORDS * words[ib + 1u], o, d, t_max, any, slot);
}

// Nearest candidate over all instances: (t, b1, b2), instance and slot; t = -1 for none.
vec3 nearest(vec3 ro, vec3 rd, float t_max, out uint inst, out uint slot) {
    vec3 inv_d = inv_dir(rd);
    vec3 best = vec3(-1.0);
    float t_best = t_max;
    inst = 0u;
    slot = 0u;
    for (uint i = 0u; i < N_INST; ++i) {
        uint ib = OFF_INST + INST_WORDS * i;
        if (box_hit(wv3(ib + INST_BOUNDS), wv3(ib + INST_BOUNDS + 3u), ro, inv_d, t_best) < 0.0) {
            continue;
        }
        uint s;
        vec3 h = instance_hit(ib, ro, rd, t_best, false, s);
        if (h.x > 0.0) {
            best = h;
            t_best = h.x;
            inst = i;
            slot = s;
        }
    }
    return best;
}

bool occluded(vec3 ro, vec3 rd, float t_max) {
    if (!(finite3(ro) && finite3(rd))) {
        return false;
    }
    vec3 inv_d = inv_dir(rd);
    for (uint i = 0u; i < N_INST; ++i) {
        uint ib = OFF_INST + INST_WORDS * i;
        if (box_hit(wv3(ib + INST_BOUNDS), wv3(ib + INST_BOUNDS + 3u), ro, inv_d, t_max) < 0.0) {
            continue;
        }
        uint s;
        if (instance_hit(ib, ro, rd, t_max, true, s).x > 0.0) {
            return true;
        }
    }
    return false;
}

float azimuth(vec2 xy) {
    float phi = atan(xy.y, xy.x);
    return phi < 0.0 ? phi + 2.0 * LOBES_PI : phi;
}

// dp/du of a triangle's uv mapping (mesh.rs dpdu_of); zero for a degenerate uv triangle.
vec3 dpdu_of(vec3 p0, vec3 p1, vec3 p2, vec2 t0, vec2 t1, vec2 t2) {
    vec2 d02 = t0 - t2;
    vec2 d12 = t1 - t2;
    float det = d02.x * d12.y - d02.y * d12.x;
    // As on the CPU: a uv triangle of doubled area below 1e-6 of its squared edges is degenerate.
    float scale = max(dot(d02, d02), dot(d12, d12));
    if (lobes_is_nan(det) || abs(det) <= 1e-6 * scale) {
        return vec3(0.0);
    }
    vec3 r = ((p0 - p2) * d12.y - (p1 - p2) * d02.y) / det;
    return finite3(r) ? r : vec3(0.0);
}

// The full hit record of a candidate (geometry/mod.rs Instance::finish and each shape's
// local_hit).
Hit finish(vec3 ro, vec3 rd, vec3 c, uint inst, uint slot) {
    uint ib = OFF_INST + INST_WORDS * inst;
    uint kind = words[ib];
    vec3 o = inst_apply(ib + INST_TO_OBJECT, ro, 1.0);
    vec3 d = inst_apply(ib + INST_TO_OBJECT, rd, 0.0);
    float a = wf(ib + 2u);
    float b = wf(ib + 3u);
    float t = c.x;
    vec3 p;
    float p_err;
    vec3 n;
    vec3 ns = vec3(0.0);
    bool has_ns = false;
    vec2 uv;
    vec3 dpdu;
    vec4 tan4 = vec4(0.0);
    bool has_tan = false;
    if (kind == 0u) {
        p = o + d * t;
        p *= a / lobes_length(p);
        float phi = azimuth(p.xy);
        uv = vec2(phi / (2.0 * LOBES_PI), acos(clamp(p.z / a, -1.0, 1.0)) / LOBES_PI);
        dpdu = vec3(-p.y, p.x, 0.0) * (2.0 * LOBES_PI);
        p_err = REL_ERROR * a;
        n = p;
    } else if (kind == 1u) {
        p = vec3(o.x + t * d.x, o.y + t * d.y, 0.0);
        float rho = sqrt(p.x * p.x + p.y * p.y);
        float phi = azimuth(p.xy);
        vec2 cs = rho > 0.0 ? p.xy / rho : vec2(1.0, 0.0);
        uv = vec2(min(rho / a, 1.0), phi / (2.0 * LOBES_PI));
        dpdu = vec3(cs, 0.0) * a;
        p_err = 0.0;
        n = vec3(0.0, 0.0, 1.0);
    } else if (kind == 2u) {
        p = vec3(o.x + t * d.x, o.y + t * d.y, 0.0);
        uv = vec2(clamp(p.x / a + 0.5, 0.0, 1.0), clamp(p.y / b + 0.5, 0.0, 1.0));
        dpdu = vec3(a, 0.0, 0.0);
        p_err = 0.0;
        n = vec3(0.0, 0.0, 1.0);
    } else if (kind == 3u) {
        p = o + d * t;
        float s = a / sqrt(p.x * p.x + p.y * p.y);
        p = vec3(p.x * s, p.y * s, clamp(p.z, 0.0, b));
        uv = vec2(azimuth(p.xy) / (2.0 * LOBES_PI), p.z / b);
        dpdu = vec3(-p.y, p.x, 0.0) * (2.0 * LOBES_PI);
        p_err = REL_ERROR * a;
        n = vec3(p.x, p.y, 0.0);
#ifdef LOBES_TORUS
    } else if (kind == 5u) {
        p = torus_local(a, b, o, d, t, n, uv, dpdu);
        p_err = REL_ERROR * (a + b);
#endif
    } else {
        uint mesh = OFF_MESHES + MESH_WORDS * words[ib + 1u];
        uint tb = words[mesh + 1u] + 12u * slot;
        uint i0 = words[tb + 9u];
        uint i1 = words[tb + 10u];
        uint i2 = words[tb + 11u];
        float w0 = 1.0 - c.y - c.z;
        vec3 p0 = wv3(tb);
        vec3 p1 = wv3(tb + 3u);
        vec3 p2 = wv3(tb + 6u);
        p = p0 * w0 + p1 * c.y + p2 * c.z;
        p_err = REL_ERROR * max3(max(abs(p0), max(abs(p1), abs(p2))));
        n = cross(p1 - p0, p2 - p0);
        uint no = words[mesh + 2u];
        if (no != NONE) {
            ns = wv3(no + 3u * i0) * w0 + wv3(no + 3u * i1) * c.y + wv3(no + 3u * i2) * c.z;
            has_ns = true;
        }
        uint uo = words[mesh + 3u];
        if (uo != NONE) {
            vec2 t0 = vec2(wf(uo + 2u * i0), wf(uo + 2u * i0 + 1u));
            vec2 t1 = vec2(wf(uo + 2u * i1), wf(uo + 2u * i1 + 1u));
            vec2 t2 = vec2(wf(uo + 2u * i2), wf(uo + 2u * i2 + 1u));
            uv = t0 * w0 + t1 * c.y + t2 * c.z;
            dpdu = dpdu_of(p0, p1, p2, t0, t1, t2);
        } else {
            uv = vec2(0.0);
            dpdu = vec3(0.0);
        }
        uint to = words[mesh + 4u];
        if (to != NONE) {
            tan4 = wv4(to + 4u * i0) * w0 + wv4(to + 4u * i1) * c.y + wv4(to + 4u * i2) * c.z;
            has_tan = true;
        }
    }
    Hit h;
    h.t = t;
    h.inst = inst;
    h.uv = uv;
    h.p_object = p;
    uint nw = ib + INST_NORMAL;
    vec3 ng = lobes_normalize(wv3(nw) * n.x + wv3(nw + 3u) * n.y + wv3(nw + 6u) * n.z);
    h.ng = ng;
    h.n = ng;
    if (has_ns) {
        vec3 sn = wv3(nw) * ns.x + wv3(nw + 3u) * ns.y + wv3(nw + 6u) * ns.z;
        float len = lobes_length(sn);
        if (len > 0.0 && finite3(sn * (1.0 / len))) {
            sn *= 1.0 / len;
            float cs = dot(sn, ng);
            // Mirrored across ng's tangent plane when below it (geometry/mod.rs).
            h.n = cs < 0.0 ? sn - ng * (2.0 * cs) : sn;
        }
    }
    uint mw = ib + INST_TO_WORLD;
    h.p = inst_apply(mw, p, 1.0);
    vec3 mag = abs(wv3(mw)) * abs(p.x) + abs(wv3(mw + 3u)) * abs(p.y) + abs(wv3(mw + 6u)) * abs(p.z) +
               abs(wv3(mw + 9u));
    h.p_error = REL_ERROR * max3(mag) + p_err * wf(ib + INST_ROW_SUM);
    h.dpdu = inst_apply(mw, dpdu, 0.0);
    h.has_vtan = false;
    h.vtan = vec4(0.0);
    if (has_tan) {
        vec3 xyz = inst_apply(mw, tan4.xyz, 0.0);
        float len = lobes_length(xyz);
        if (len > 0.0 && finite3(xyz * (1.0 / len))) {
            bool mirrors = words[ib + 4u] != 0u;
            float w = ((tan4.w < 0.0) != mirrors) ? -1.0 : 1.0;
            h.vtan = vec4(xyz * (1.0 / len), w);
            h.has_vtan = true;
        }
    }
    return h;
}

bool intersect(vec3 ro, vec3 rd, out Hit h) {
    if (!(finite3(ro) && finite3(rd))) {
        return false;
    }
    uint inst;
    uint slot;
    vec3 c = nearest(ro, rd, lobes_infinity(), inst, slot);
    if (c.x <= 0.0) {
        return false;
    }
    h = finish(ro, rd, c, inst, slot);
    return true;
}

// One step toward +-infinity along the sign of `dir` (Rust's next_up / next_down); from zero
// the step is the smallest normal float, since GPUs may flush subnormals to zero.
float push(float x, float dir) {
    if (dir == 0.0) {
        return x;
    }
    if (x == 0.0) {
        return dir > 0.0 ? LOBES_MIN_POSITIVE : -LOBES_MIN_POSITIVE;
    }
    uint bits = floatBitsToUint(x);
    bool up = dir > 0.0;
    bool positive = x > 0.0;
    return uintBitsToFloat(up == positive ? bits + 1u : bits - 1u);
}

// A ray origin off the surface toward the side d leaves on (geometry/mod.rs Hit::spawn).
vec3 spawn(Hit h, vec3 d) {
    vec3 away = dot(d, h.ng) >= 0.0 ? h.ng : -h.ng;
    vec3 o = h.p + away * (2.0 * h.p_error);
    return vec3(push(o.x, away.x), push(o.y, away.y), push(o.z, away.z));
}

// ---- Tangent fields (tangent.rs) ----

// v projected onto the plane perpendicular to n and normalised; w = 0 where undefined.
vec4 project_tangent(vec3 n, vec3 v) {
    float len = lobes_length(v);
    if (!(len > 0.0) || lobes_is_inf(len)) {
        return vec4(0.0);
    }
    vec3 t = v - n * dot(n, v);
    float tl = lobes_length(t);
    if (lobes_is_nan(tl) || tl < LOBES_MIN_TANGENT_SIN * len) {
        return vec4(0.0);
    }
    t = t - n * dot(n, t);
    return vec4(t / lobes_length(t), 1.0);
}

// The object-space vector from the axis line to q (tangent.rs from_axis); w = 0 on the line.
vec4 from_axis(vec3 q, vec3 axis, vec3 centre) {
    vec3 d = q - centre;
    vec3 r = d - axis * dot(d, axis);
    float len = lobes_length(r);
    bool ok = !lobes_is_inf(len) && len > AXIS_EPS * (lobes_length(q) + lobes_length(centre));
    return ok ? vec4(r, 1.0) : vec4(0.0);
}

// Field record (render.rs FIELD_*): source kind (0 uv, 1 mikktspace, 2 radial, 3 concentric,
// 4 axis, 5 map), map texture, axis (unit for radial/concentric), centre, rotation kind (0 none,
// 1 constant, 2 map), angle, rotation texture, channel, scale in degrees.
vec4 field_tangent(uint fb, Hit h, vec3 n) {
    uint kind = words[fb];
    vec4 t;
    if (kind == 0u) {
        t = project_tangent(n, h.dpdu);
    } else if (kind == 1u) {
        t = h.has_vtan ? project_tangent(n, h.vtan.xyz) : vec4(0.0);
    } else if (kind == 2u || kind == 3u) {
        vec3 axis = wv3(fb + 2u);
        vec4 r = from_axis(h.p_object, axis, wv3(fb + 5u));
        if (r.w == 0.0) {
            return vec4(0.0);
        }
        vec3 dv = kind == 2u ? r.xyz : cross(axis, r.xyz);
        t = project_tangent(n, inst_apply(OFF_INST + INST_WORDS * h.inst + INST_TO_WORLD, dv, 0.0));
    } else if (kind == 4u) {
        t = project_tangent(n, wv3(fb + 2u));
    } else {
        vec4 t0 = project_tangent(n, h.dpdu);
        if (t0.w == 0.0) {
            return vec4(0.0);
        }
        vec3 b0 = cross(n, t0.xyz);
        vec4 texel = tex_eval(words[fb + 1u], h.uv);
        float x = 2.0 * texel.x - 1.0;
        float y = 2.0 * texel.y - 1.0;
        float len = sqrt(x * x + y * y);
        if (lobes_is_nan(len) || len < MAP_DEAD_ZONE) {
            return vec4(0.0);
        }
        t = vec4((t0.xyz * x + b0 * y) / len, 1.0);
    }
    if (t.w == 0.0) {
        return t;
    }
    uint rk = words[fb + 8u];
    float angle = 0.0;
    if (rk == 1u) {
        angle = wf(fb + 9u);
    } else if (rk == 2u) {
        angle = radians(tex_channel(words[fb + 10u], h.uv, words[fb + 11u]) * wf(fb + 12u));
    }
    if (angle == 0.0) {
        return t;
    }
    vec3 r = t.xyz * cos(angle) + cross(n, t.xyz) * sin(angle);
    return finite3(r) ? vec4(r, 1.0) : vec4(0.0);
}

// ---- The integrator ----

// The offset from the pixel centre (film.rs Filter::offset).
vec2 filter_offset(vec2 u) {
    if (!FILTER_GAUSSIAN) {
        return u - 0.5;
    }
    float r = FILTER_STDDEV * sqrt(-2.0 * log(1.0 - u.x));
    float phi = 2.0 * LOBES_PI * u.y;
    float radius = 4.0 * FILTER_STDDEV;
    return clamp(vec2(r * cos(phi), r * sin(phi)), vec2(-radius), vec2(radius));
}

// The quad light record lb's emitted radiance (xyz) toward -d at a point reached along d from
// `dist` away, and the density (w) with which light sampling picks it (light.rs quad_emission).
vec4 quad_emission(uint lb, vec3 d, float dist) {
    vec3 c = cross(wv3(lb + 4u), wv3(lb + 7u));
    float area = lobes_length(c);
    vec3 n = c / area;
    float cos_l = -dot(d, n);
    cos_l = words[lb + 13u] != 0u ? abs(cos_l) : cos_l;
    if (!(cos_l > 0.0)) {
        return vec4(0.0);
    }
    return vec4(wv3(lb + 10u), dist * dist / (cos_l * area));
}

// Light sampling at a shading point: every light once and the environment once, MIS against
// the BSDF-side density for the quads and the environment (packet.rs stages 3 to 5).
vec3 direct(Hit h, LobesFrame fr, vec3 ng, uint material, float coverage, vec3 wo, uint depth) {
    vec3 l = vec3(0.0);
    for (uint k = 0u; k < N_LIGHTS; ++k) {
        uint lb = OFF_LIGHTS + LIGHT_WORDS * k;
        uint kind = words[lb];
        vec2 u = draw2(group(depth, N_LIGHTS, USE_LIGHT + k));
        float u0 = u.x;
        float u1 = u.y;
        vec3 wi_w;
        vec3 li_over_pdf;
        float dist;
        float pdf = lobes_infinity();
        if (kind == 0u) {
            vec3 dv = wv3(lb + 1u) - h.p;
            float d2 = dot(dv, dv);
            if (!(d2 > 0.0)) {
                continue;
            }
            dist = sqrt(d2);
            wi_w = dv / dist;
            li_over_pdf = wv3(lb + 4u) / d2;
        } else if (kind == 1u) {
            wi_w = -wv3(lb + 1u);
            li_over_pdf = wv3(lb + 4u);
            dist = lobes_infinity();
        } else {
            vec3 q = wv3(lb + 1u) + wv3(lb + 4u) * u0 + wv3(lb + 7u) * u1;
            vec3 dv = q - h.p;
            float d2 = dot(dv, dv);
            if (!(d2 > 0.0)) {
                continue;
            }
            dist = sqrt(d2);
            wi_w = dv / dist;
            vec4 e = quad_emission(lb, wi_w, dist);
            if (!(e.w > 0.0)) {
                continue;
            }
            pdf = e.w;
            li_over_pdf = e.xyz / pdf;
        }
        vec3 wi = lobes_to_local(fr, wi_w);
        if (wi.z <= LOBES_MIN_COS || dot(wi_w, ng) <= 0.0) {
            continue;
        }
        vec3 f = material_eval(material, coverage, wi, wo);
        if (f == vec3(0.0)) {
            continue;
        }
        if (occluded(spawn(h, wi_w), wi_w, dist * SHADOW_SHORTEN)) {
            continue;
        }
        float w = kind == 2u ? power_heuristic(pdf, material_pdf(material, coverage, wo, wi)) : 1.0;
        l += f * li_over_pdf * (wi.z * w);
    }
    if (HAS_ENV) {
        vec3 wi_w;
        vec4 s = env_sample(draw2(group(depth, N_LIGHTS, USE_ENVIRONMENT)), wi_w);
        if (s.w > 0.0) {
            vec3 wi = lobes_to_local(fr, wi_w);
            if (wi.z > LOBES_MIN_COS && dot(wi_w, ng) > 0.0) {
                vec3 f = material_eval(material, coverage, wi, wo);
                if (f != vec3(0.0) && !occluded(spawn(h, wi_w), wi_w, lobes_infinity())) {
                    float w = power_heuristic(s.w, material_pdf(material, coverage, wo, wi));
                    l += f * s.xyz * (wi.z * w / s.w);
                }
            }
        }
    }
    return l;
}

// The radiance arriving along the camera ray: a path tracer with next-event estimation and MIS,
// depth counted as Mitsuba does (MAX_DEPTH 2 is Integrator::Direct), Russian roulette from the
// fourth vertex (packet.rs packet).
vec3 radiance(vec3 ro, vec3 rd) {
    vec3 l = vec3(0.0);
    vec3 throughput = vec3(1.0);
    // Density of the BSDF sample that produced the ray; negative for the camera ray, whose
    // emitter hits are not weighted.
    float prev_pdf = -1.0;
    for (uint depth = 1u;; ++depth) {
        Hit h;
        if (!intersect(ro, rd, h)) {
            if (HAS_ENV) {
                vec4 e = env_eval_pdf(rd);
                l += throughput * e.xyz * (prev_pdf < 0.0 ? 1.0 : power_heuristic(prev_pdf, e.w));
            }
            break;
        }
        uint ib = OFF_INST + INST_WORDS * h.inst;
        uint emitter = words[ib + 6u];
        if (emitter != NONE) {
            vec4 e = quad_emission(OFF_LIGHTS + LIGHT_WORDS * emitter, rd, h.t);
            l += throughput * e.xyz * (prev_pdf < 0.0 ? 1.0 : power_heuristic(prev_pdf, e.w));
        }
        if (depth >= MAX_DEPTH) {
            break;
        }
        vec3 wo_w = -rd;
        vec3 n = h.n;
        vec3 ng = h.ng;
        if (dot(wo_w, h.ng) < 0.0) {
            n = -n;
            ng = -ng;
        }
        vec4 t = field_tangent(OFF_FIELDS + FIELD_WORDS * h.inst, h, n);
        LobesFrame fr;
        if (t.w != 0.0) {
            fr = LobesFrame(t.xyz, cross(n, t.xyz), n);
        } else {
            tangent_fallbacks += 1u;
            fr = lobes_frame_from_normal(n);
        }
        uint material = words[ib + 5u];
        uint fur = words[ib + 7u];
        float coverage = -1.0;
        if (fur != NONE) {
            // HairLayer::with_coverage: D l (r_base + r_top) / 2.
            float density = scalar_eval(fur, h.uv);
            float len = scalar_eval(fur + 4u, h.uv);
            float rb = scalar_eval(fur + 8u, h.uv);
            float rt = scalar_eval(fur + 12u, h.uv);
            coverage = density * (len * (rb + rt) / 2.0);
        }
        vec3 wo = lobes_to_local(fr, wo_w);
        if (wo.z <= LOBES_MIN_COS) {
            break;
        }
        l += throughput * direct(h, fr, ng, material, coverage, wo, depth);
        // The next vertex adds only what it sees of emitters and the environment, and then only
        // through the BSDF sample; without either, and with no bounce after it, it adds nothing.
        if (depth + 1u >= MAX_DEPTH && !HAS_ENV && !HAS_EMITTERS) {
            break;
        }
        // The material's own importance sampler (sampling.glsl and the model files).
        vec2 um = draw2(group(depth, N_LIGHTS, USE_MATERIAL));
        float u2 = draw1(group(depth, N_LIGHTS, USE_STRATEGY));
        LobesSample bs = material_sample(material, coverage, wo, vec3(um, u2));
        if (!bs.valid || bs.weight == vec3(0.0)) {
            break;
        }
        vec3 wi_w = lobes_to_world(fr, bs.wi);
        if (dot(wi_w, ng) <= 0.0) {
            break;
        }
        throughput *= bs.weight;
        if (depth >= 4u) {
            float q = min(dot(throughput, vec3(0.2126, 0.7152, 0.0722)), 0.95);
            // A NaN throughput ends the path (its sample is then counted as bad).
            if (lobes_is_nan(q) || draw1(group(depth, N_LIGHTS, USE_ROULETTE)) >= q) {
                break;
            }
            throughput /= q;
        }
        prev_pdf = bs.pdf;
        ro = spawn(h, wi_w);
        rd = wi_w;
    }
    return l;
}

void main() {
    uint x = gl_GlobalInvocationID.x;
    uint y = row_start + gl_GlobalInvocationID.y;
    if (x >= FILM_W || gl_GlobalInvocationID.y >= row_count || y >= FILM_H) {
        return;
    }
    uint pixel = y * FILM_W + x;
    uint pixel_seed = lobes_pcg_hash(lobes_pcg_hash(SEED_LO ^ lobes_pcg_hash(SEED_HI)) + pixel);
    tangent_fallbacks = 0u;
    vec3 sum = vec3(0.0);
    uint good = 0u;
    uint bad = 0u;
    for (uint k = 0u; k < sample_count; ++k) {
        rng_state = lobes_pcg_hash(pixel_seed ^ lobes_pcg_hash(sample_start + k));
        sample_index = sample_start + k;
        sampler_seed = pixel_seed;
        vec2 off = filter_offset(draw2(0u));
        float fx = (float(x) + 0.5 + off.x) / float(FILM_W);
        float fy = (float(y) + 0.5 + off.y) / float(FILM_H);
        vec3 d = lobes_normalize(CAM_FORWARD + CAM_RIGHT * (2.0 * fx - 1.0) + CAM_UP * (1.0 - 2.0 * fy));
        vec3 l = radiance(CAM_POSITION, d);
        if (finite3(l)) {
            sum += l;
            good += 1u;
        } else {
            bad += 1u;
        }
    }
    accum[pixel] += vec4(sum, float(good));
    stats[pixel] += uvec2(bad, tangent_fallbacks);
}
