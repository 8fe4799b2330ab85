// lobes GPU renderer: the scene's words and their readers, and the environment map's accessors
// that shaders/environment.glsl reads its tables through (the table offsets OFF_ENV_* and the
// constants ENV_* come from crates/lobes-gpu/src/render.rs, which writes the tables in the layout
// of EnvMap::sampling_tables). Comes after the scene's constants and before environment.glsl and
// integrator.glsl.

layout(std430, set = 0, binding = 0) readonly buffer SceneWords { uint words[]; };

float wf(uint i) {
    return uintBitsToFloat(words[i]);
}

vec3 wv3(uint i) {
    return vec3(wf(i), wf(i + 1u), wf(i + 2u));
}

vec4 wv4(uint i) {
    return vec4(wf(i), wf(i + 1u), wf(i + 2u), wf(i + 3u));
}

// Texel records: four words (r, g, b, q) each, row-major.
vec4 env_texel(uint x, uint y) {
    return wv4(OFF_ENV_TEX + 4u * (y * ENV_W + x));
}

// Alias entries: two words each, the keep threshold (a float) and the alias (an integer).
vec2 env_row_alias(uint y) {
    uint b = OFF_ENV_ROWS + 2u * y;
    return vec2(wf(b), float(words[b + 1u]));
}

vec2 env_patch_alias(uint x, uint y) {
    uint b = OFF_ENV_ALIAS + 2u * (y * ENV_W + x);
    return vec2(wf(b), float(words[b + 1u]));
}
