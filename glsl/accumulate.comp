#version 450
// Turns one light direction's counts into light (docs/lumels.md, the ratio estimator):
// light += weight · G · visible / all. G is the lumel's max(0, N·s)-weighted surface
// area over its patch area, exact from the triangles; visible / all, the depth-tested
// over every fragment's count, is its lit fraction. A lumel that no pixel centre fell
// on (small, or seen edge-on) takes the lit fraction of its 3×3 neighbourhood instead
// of losing its light (the sky-view factor's lumels then 5×5 and 9×9; an atlas texel its
// chart's, then its instance's: glsl/texel_groups.comp). The counts are cleared by the
// caller afterwards (neighbours read them here).
// `precise` keeps the arithmetic unfused, so every run gives the same bits.

layout(local_size_x = 256) in;

layout(set = 0, binding = 0) buffer Counts { uint counts[]; };
layout(set = 0, binding = 1) buffer AllCounts { uint all_counts[]; };
layout(set = 0, binding = 2) readonly buffer Facing { float facing[]; };
// One buffer per channel, each within maxStorageBufferRange.
layout(set = 0, binding = 3) buffer LightR { float light_r[]; };
layout(set = 0, binding = 4) buffer LightG { float light_g[]; };
layout(set = 0, binding = 5) buffer LightB { float light_b[]; };
// Atlas texels: each one's [chart, charts + instance], and each group's summed
// [visible, all] counts of this direction.
layout(set = 0, binding = 6) readonly buffer Groups { uvec2 groups[]; };
layout(set = 0, binding = 7) readonly buffer GroupCounts { uint group_counts[]; };
// The atlas texels facing the direction (indices in the atlas), written by the host:
// the texel dispatch runs over these alone (pc.count of them).
layout(set = 0, binding = 8) readonly buffer FacingTexels { uint facing_texels[]; };
// Each lumel's exposed share (SPEC §2; a texel's above the ground), written once: only
// the wholly exposed (1) lend their counts to a neighbour without pixels.
layout(set = 0, binding = 9) readonly buffer Shares { float shares[]; };

#include "accumulate_push.glsl"

void main() {
    // Workgroups are spread over x and y (at most 65 535 along each).
    uint n = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x
        + gl_LocalInvocationID.x;
    if (n >= pc.count) {
        return;
    }
    // The terrain's lumels in order; the atlas's texels from the list of facing ones.
    uint i = pc.groups != 0u ? pc.base + facing_texels[n] : pc.first + n;
    // A lumel (or atlas texel) that faces away, or that no triangle maps to, takes no
    // light: skip its neighbourhood search (the atlas's padding texels would walk the
    // widest rings every direction: 23 s of a 26 s village bake with objects).
    if (facing[i] == 0.0) {
        return;
    }
    uint c = counts[i];
    uint a = all_counts[i];
    // Rings of radius 1, then (pc.reach > 1: the sky-view factor) 2 and 4: a lumel seen
    // almost edge-on (a face nearly parallel to the direction) can have no pixel in its
    // 3×3 neighbourhood, whose neighbours lie in the same face; losing its share biased
    // the sky-view factor, where such directions weigh 1/K each and not N·s/K, by
    // −0.004 in a V valley (tests/gis.rs). Light keeps 3×3 (its bakes are unchanged).
    // Only lumels wholly exposed lend their counts (SPEC §2): a covered one's fragments
    // are all hidden by the mesh over it, and beside a wall at `draft` (0.75 pixels a
    // lumel side, so about half the lumels borrow each direction) lending them took
    // 25–30 % off its neighbours' sky on village-sky (docs/lumels.md). A ring with no
    // lender's pixel takes every neighbour's, as before. A lit fraction borrowed from
    // lenders is their exposed part's: times the lumel's own share it is a patch
    // fraction like its own pixels' (the host divides every patch mean by the share).
    uint u = (i - pc.base) % pc.width;
    uint v = (i - pc.base) / pc.width;
    uint rows = pc.lumels / pc.width;
    float scale = 1.0;
    for (uint r = 1u; a == 0u && r <= pc.reach; r *= 2u) {
        uvec2 lent = uvec2(0u);
        uvec2 any = uvec2(0u);
        for (uint y = max(v, r) - r; y <= min(v + r, rows - 1u); y++) {
            for (uint x = max(u, r) - r; x <= min(u + r, pc.width - 1u); x++) {
                uint j = pc.base + y * pc.width + x;
                uvec2 n = uvec2(counts[j], all_counts[j]);
                any += n;
                lent += shares[j] >= 1.0 ? n : uvec2(0u);
            }
        }
        bool lenders = lent.y > 0u;
        scale = lenders ? shares[i] : 1.0;
        uvec2 took = lenders ? lent : any;
        c += took.x;
        a += took.y;
    }
    // A texel whose 3×3 neighbourhood got no pixel (a face seen almost edge-on: a box's
    // top under a low sky direction has none in its whole chart) takes its chart's lit
    // fraction, else its instance's other faces'. (tests/objects.rs: with the 3×3 alone
    // the top of an open box held 0.991 of its sky at K = 32, the lowest three
    // directions lost; a 17×17 search instead cost 13.5 s of the forest's 46 s bake with
    // objects at `normal`, `lumel bake scenes/forest.ini --objects --stats`.)
    if (a == 0u && pc.groups != 0u) {
        uvec2 g = groups[i - pc.base];
        c = group_counts[2u * g.x];
        a = group_counts[2u * g.x + 1u];
        if (a == 0u) {
            c = group_counts[2u * g.y];
            a = group_counts[2u * g.y + 1u];
        }
    }
    if (c == 0u || a == 0u) {
        return;
    }
    precise float f = facing[i] * scale * (float(c) / float(a));
    precise float r = pc.weight.r * f;
    precise float g = pc.weight.g * f;
    precise float b = pc.weight.b * f;
    light_r[i] += r;
    light_g[i] += g;
    light_b[i] += b;
}
