#version 450
// Writes the index of the atlas texel under the fragment (after the terrain's lumels:
// base + y·W + x + 1) and counts it among all fragments, as light.frag does for
// lumels. Back faces occlude (the texel holds its front side's light); the pixel
// centre lies inside the triangle, so its texel is one the triangle covers.

layout(set = 0, binding = 1) buffer AllCounts { uint all_counts[]; };

layout(location = 0) in vec2 uv;
layout(location = 1) flat in uvec3 atlas;
layout(location = 0) out uint out_index;

void main() {
    if (!gl_FrontFacing) {
        out_index = 0xFFFFFFFFu;
        return;
    }
    uvec2 t = uvec2(clamp(floor(uv), vec2(0.0), vec2(atlas.yz) - 1.0));
    uint index = atlas.x + t.y * atlas.y + t.x + 1u;
    out_index = index;
    atomicAdd(all_counts[index - 1u], 1u);
}
