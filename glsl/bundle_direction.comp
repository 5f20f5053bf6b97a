#version 450
// Ray bundles: one direction's counts to light. Per id and sign of the line (+v, −v):
// light += (2/D) · G · sum / count, G the exact Σ share · max(0, ±N·v) over the id's
// surface pieces, sum / count the mean ρE its fragments saw (docs/bounces.md). An id
// that faces the direction but got no fragment (seen almost edge-on: a ground lumel
// from a line 10° above the horizon is a tenth of a pixel tall) takes the mean of its
// 3×3, then 5×5, then 9×9 neighbourhood in the lightmap (the atlas for a texel),
// instead of losing the direction: without it the ground in front of a wall got 40 %
// too little from it at 7 wall heights' distance. The caller clears the sums.
// `precise`: the same bits every run.

layout(local_size_x = 64) in;

layout(set = 0, binding = 6) buffer Sums { uint sums[]; };
layout(set = 0, binding = 8) readonly buffer Facets { vec4 facets[]; };
layout(set = 0, binding = 9) readonly buffer Offsets { uint offsets[]; };
layout(set = 0, binding = 10) buffer Acc { vec4 acc[]; };

layout(push_constant) uniform Push {
    vec4 dir;    // v, then 2/D
    uvec4 grid;  // ids, lightmap W, H (lumels W·H come first), unused
    uvec4 atlas; // atlas W, H
} pc;

const uint WORDS = 14u;

float sum_of(uint id, uint s, uint c) {
    uint k = id * WORDS + s * 6u + c * 2u;
    return float(sums[k + 1u]) * 4294967296.0 + float(sums[k]);
}

// The mean ρE (per channel, in 2⁻²⁰ units) over id's square of radius r for sign s,
// in the grid it lies in; count 0 when no fragment fell there either.
vec4 ring_mean(uint id, uint s, int r) {
    uint lumels = pc.grid.y * pc.grid.z;
    bool texel = id >= lumels;
    uint local = texel ? id - lumels : id;
    ivec2 size = texel ? ivec2(pc.atlas.xy) : ivec2(pc.grid.yz);
    ivec2 at = ivec2(int(local % uint(size.x)), int(local / uint(size.x)));
    precise vec3 sum = vec3(0.0);
    uint count = 0u;
    for (int dy = -r; dy <= r; dy++) {
        for (int dx = -r; dx <= r; dx++) {
            ivec2 q = at + ivec2(dx, dy);
            if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) {
                continue;
            }
            uint n = uint(q.y * size.x + q.x) + (texel ? lumels : 0u);
            count += sums[n * WORDS + 12u + s];
            for (uint c = 0u; c < 3u; c++) {
                sum[c] += sum_of(n, s, c);
            }
        }
    }
    return vec4(sum, float(count));
}

void main() {
    uint i = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x
        + gl_LocalInvocationID.x;
    if (i >= pc.grid.x) {
        return;
    }
    precise float g[2] = float[2](0.0, 0.0);
    for (uint f = offsets[i]; f < offsets[i + 1u]; f++) {
        precise float c = dot(facets[f].xyz, pc.dir.xyz);
        g[0] += facets[f].w * max(c, 0.0);
        g[1] += facets[f].w * max(-c, 0.0);
    }
    precise vec3 e = acc[i].rgb;
    for (uint s = 0u; s < 2u; s++) {
        if (g[s] <= 0.0) {
            continue;
        }
        vec4 m = ring_mean(i, s, 0);
        for (int r = 1; m.w == 0.0 && r <= 4; r *= 2) {
            m = ring_mean(i, s, r);
        }
        if (m.w > 0.0) {
            e += pc.dir.w * g[s] * (m.rgb / 1048576.0) / m.w;
        }
    }
    acc[i] = vec4(e, 0.0);
}
