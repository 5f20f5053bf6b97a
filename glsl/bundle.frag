#version 450
// Ray bundles: no depth test; every fragment of every surface on a pixel's line joins
// that pixel's list (a node: depth, the surface's lumel or texel and which side faces
// the camera, and for the terrain its lumel coordinates for a bilinear look-up).
// The pairs shader sorts each list by depth.

layout(set = 0, binding = 0) buffer Heads { uint heads[]; };
layout(set = 0, binding = 1) buffer Nodes { uvec4 nodes[]; };
layout(set = 0, binding = 2) buffer Next { uint next[]; };
layout(set = 0, binding = 3) buffer Counter { uint node_count; uint overflow; uint long_lists; };

#include "bundle_push.glsl"

layout(location = 0) in vec2 xz;
layout(location = 1) in vec2 uv;
layout(location = 0) out uint out_unused;

const uint BLOCKER = 0x3FFFFFFFu;
const uint FRONT = 0x80000000u;

void main() {
    out_unused = 0u;
    uint id;
    vec2 s = vec2(0.0);
    if (uv.x < -1.5) {
        id = BLOCKER;
    } else if (uv.x < 0.0) {
        vec2 f = xz * pc.inv_size * vec2(pc.grid.xy);
        ivec2 c = clamp(ivec2(floor(f)), ivec2(0), ivec2(pc.grid.xy) - 1);
        id = uint(c.y) * pc.grid.x + uint(c.x);
        s = f - 0.5;
    } else {
        uvec2 t = uvec2(clamp(floor(uv), vec2(0.0), vec2(pc.atlas.xy) - 1.0));
        id = pc.grid.z + t.y * pc.atlas.x + t.x;
    }
    uint n = atomicAdd(node_count, 1u);
    if (n >= pc.atlas.z) {
        atomicAdd(overflow, 1u);
        return;
    }
    uint px = uint(gl_FragCoord.y) * pc.grid.w + uint(gl_FragCoord.x);
    nodes[n] = uvec4(floatBitsToUint(gl_FragCoord.z), id | (gl_FrontFacing ? FRONT : 0u),
                     floatBitsToUint(s.x), floatBitsToUint(s.y));
    next[n] = atomicExchange(heads[px], n);
}
