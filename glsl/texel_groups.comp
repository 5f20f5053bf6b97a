#version 450
// Sums one direction's counts over each atlas chart and each instance (see
// accumulate.comp, whose texels without pixels fall back to them): the visible and the
// all-fragment counts of every facing texel that got pixels, added to both of its
// groups. Integer atomics, so the sums are the same whatever the order.

layout(local_size_x = 256) in;

layout(set = 0, binding = 0) readonly buffer Counts { uint counts[]; };
layout(set = 0, binding = 1) readonly buffer AllCounts { uint all_counts[]; };
layout(set = 0, binding = 2) readonly buffer Facing { float facing[]; };
// (Bindings 3–5 are the accumulation's light planes, unused here: one set for both.)
layout(set = 0, binding = 6) readonly buffer Groups { uvec2 groups[]; };
layout(set = 0, binding = 7) buffer GroupCounts { uint group_counts[]; };
// The atlas texels facing the direction (see accumulate.comp): pc.count of them.
layout(set = 0, binding = 8) readonly buffer FacingTexels { uint facing_texels[]; };

#include "accumulate_push.glsl"

void main() {
    uint n = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x
        + gl_LocalInvocationID.x;
    if (n >= pc.count) {
        return;
    }
    // The terrain's lumels in order; the atlas's texels from the list of facing ones.
    uint i = pc.groups != 0u ? pc.base + facing_texels[n] : pc.first + n;
    uint a = all_counts[i];
    if (a == 0u || facing[i] == 0.0) {
        return;
    }
    uint c = counts[i];
    uvec2 g = groups[i - pc.base];
    atomicAdd(group_counts[2u * g.x], c);
    atomicAdd(group_counts[2u * g.x + 1u], a);
    atomicAdd(group_counts[2u * g.y], c);
    atomicAdd(group_counts[2u * g.y + 1u], a);
}
