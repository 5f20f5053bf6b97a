#version 450
// Turns one light direction's counts into light (SPEC §4):
// light += weight · count · (a_px / P) / A_patch, then clears the counts.
// `precise` keeps the arithmetic unfused, so every run gives the same bits.

layout(local_size_x = 256) in;

layout(set = 0, binding = 0) buffer Counts { uint counts[]; };
layout(set = 0, binding = 1) readonly buffer InvArea { float inv_area[]; };
layout(set = 0, binding = 2) buffer Light { float light[]; };

layout(push_constant) uniform Push {
    vec4 weight; // rgb: colour · (2/K for sky) · a_px / P
    uint lumels;
} pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.lumels) {
        return;
    }
    uint c = counts[i];
    counts[i] = 0u;
    if (c == 0u) {
        return;
    }
    precise float f = float(c) * inv_area[i];
    for (uint k = 0u; k < 3u; k++) {
        precise float add = pc.weight[k] * f;
        light[3u * i + k] += add;
    }
}
