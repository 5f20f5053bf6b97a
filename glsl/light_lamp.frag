#version 450
// A lamp's cube-face pass over the terrain, drawn two-sided: front faces are the lumel
// index (as light.frag, counted among all fragments), back faces — the underside of
// the ground seen from a lamp below it or inside a hill — are occluders, so that a
// buried lamp lights only what it sees.

layout(set = 0, binding = 0) uniform usampler2D lumel_index;
layout(set = 0, binding = 1) buffer AllCounts { uint all_counts[]; };

layout(location = 0) in vec2 lightmap_uv;
layout(location = 0) out uint out_index;

void main() {
    if (!gl_FrontFacing) {
        out_index = 0xFFFFFFFFu;
        return;
    }
    uint index = texture(lumel_index, lightmap_uv).r;
    out_index = index;
    atomicAdd(all_counts[index - 1u], 1u);
}
