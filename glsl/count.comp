#version 450
// Counts the pixels of one light pass per lumel: counts[index − 1] += 1.
// 0 is background; indices above `lumels` (the mesh occluder value) are not lumels.

layout(local_size_x = 16, local_size_y = 16) in;

layout(set = 0, binding = 0, r32ui) uniform readonly uimage2D index_image;
layout(set = 0, binding = 1) buffer Counts { uint counts[]; };

layout(push_constant) uniform Push {
    uvec2 extent;
    uint lumels;
} pc;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.extent.x || p.y >= pc.extent.y) {
        return;
    }
    uint index = imageLoad(index_image, ivec2(p)).r;
    if (index != 0u && index <= pc.lumels) {
        atomicAdd(counts[index - 1u], 1u);
    }
}
