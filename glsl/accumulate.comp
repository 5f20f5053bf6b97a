#version 450
// Turns one light direction's counts into light (SPEC §4):
// light += weight · count · (a_px / P) / A_patch, then clears the counts.
// `precise` keeps the arithmetic unfused, so every run gives the same bits.

layout(local_size_x = 256) in;

layout(set = 0, binding = 0) buffer Counts { uint counts[]; };
layout(set = 0, binding = 1) readonly buffer InvArea { float inv_area[]; };
// One buffer per channel, each within maxStorageBufferRange.
layout(set = 0, binding = 2) buffer LightR { float light_r[]; };
layout(set = 0, binding = 3) buffer LightG { float light_g[]; };
layout(set = 0, binding = 4) buffer LightB { float light_b[]; };

layout(push_constant) uniform Push {
    vec4 weight; // rgb: colour · (2/K for sky) · a_px / P
    uint lumels;
} pc;

void main() {
    // Workgroups are spread over x and y (at most 65 535 along each).
    uint i = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x
        + gl_LocalInvocationID.x;
    if (i >= pc.lumels) {
        return;
    }
    uint c = counts[i];
    counts[i] = 0u;
    if (c == 0u) {
        return;
    }
    precise float f = float(c) * inv_area[i];
    precise float r = pc.weight.r * f;
    precise float g = pc.weight.g * f;
    precise float b = pc.weight.b * f;
    light_r[i] += r;
    light_g[i] += g;
    light_b[i] += b;
}
