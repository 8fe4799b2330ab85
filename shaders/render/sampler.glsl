// lobes GPU renderer: the Owen-scrambled Sobol' points of crates/lobes-render/src/sampler.rs (its
// module docs give the construction and its sources: Burley 2020's hash-based scrambles with
// Vegdahl 2021's multipliers, padded pairs of the sequence's first two dimensions), with the same
// function names. The functions give the CPU's points bit for bit for the same seeds and number
// the groups as the CPU does (crates/lobes-gpu/tests/sampler.rs); the seeds themselves are hashed
// here in 32 bits (`sampler_seeds`), as the shader has no 64-bit integers.

// The hash-based nested uniform scramble of a bit-reversed 32-bit value.
uint scramble_reversed(uint x, uint seed) {
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16u) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return x;
}

// Sample `index`'s shuffled index (a nested uniform permutation).
uint shuffle(uint index, uint seed) {
    return bitfieldReverse(scramble_reversed(bitfieldReverse(index), seed));
}

// A uniform float in [0, 1) from the top 24 bits of a 32-bit fraction.
float to_unit(uint x) {
    return float(x >> 8u) * (1.0 / 16777216.0);
}

// The Sobol' sequence's second dimension at index i, bit-reversed (sampler.rs
// sobol_second_reversed: Pascal's triangle mod 2 as a superset sum over the bit positions).
uint sobol_second_reversed(uint i) {
    uint y = i;
    y ^= (y >> 1u) & 0x55555555u;
    y ^= (y >> 2u) & 0x33333333u;
    y ^= (y >> 4u) & 0x0f0f0f0fu;
    y ^= (y >> 8u) & 0x00ff00ffu;
    y ^= (y >> 16u) & 0x0000ffffu;
    return y;
}

// Sample `index`'s point of a group whose seeds are (shuffle, x, y).
vec2 point(uint index, uvec3 seeds) {
    uint shuffled = shuffle(index, seeds.x);
    return vec2(to_unit(bitfieldReverse(scramble_reversed(shuffled, seeds.y))),
                to_unit(bitfieldReverse(scramble_reversed(sobol_second_reversed(shuffled), seeds.z))));
}

// What a vertex draws a group of numbers for (sampler.rs `Use`): light l's group is USE_LIGHT + l.
const uint USE_ENVIRONMENT = 0u;
const uint USE_MATERIAL = 1u;
const uint USE_STRATEGY = 2u;
const uint USE_ROULETTE = 3u;
const uint USE_LIGHT = 4u;

// The group of `what` at vertex `depth` (1 for the camera ray's hit) of a scene with `lights`
// lights: the film's is 0, then vertex after vertex.
uint group(uint depth, uint lights, uint what) {
    return 1u + (depth - 1u) * (4u + lights) + what;
}

// The seeds of group `id` of the pixel whose sampler seed is `pixel_seed`.
uvec3 sampler_seeds(uint pixel_seed, uint id) {
    uint h = lobes_pcg_hash(pixel_seed ^ lobes_pcg_hash(id + 1u));
    uint x = lobes_pcg_hash(h);
    return uvec3(h, x, lobes_pcg_hash(x));
}
