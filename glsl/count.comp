#version 450
// Counts the pixels of one light pass per lumel: counts[index − 1] += 1.
// 0 is background; indices above `lumels` (the occluder value) are not lumels.
//
// Each invocation walks a run of SEGMENT pixels along a row and adds each stretch of
// equal indices with one atomic: a lumel covers several neighbouring pixels, so this
// issues a fraction of the atomics of one-per-pixel counting (which lavapipe, and
// contended atomics on any device, make slow).

#define SEGMENT 16u

layout(local_size_x = 64) in;

// The tile's index image, copied on the device into a tightly packed buffer (plain
// loads are cheaper than storage-image loads on lavapipe).
layout(set = 0, binding = 0) readonly buffer Frame { uint frame[]; };
layout(set = 0, binding = 1) buffer Counts { uint counts[]; };

#include "count_push.glsl"

void flush(uint index, uint n) {
    if (n != 0u && index != 0u && index <= pc.lumels) {
        atomicAdd(counts[index - 1u], n);
    }
}

void main() {
    uint x0 = gl_GlobalInvocationID.x * SEGMENT;
    uint y = gl_GlobalInvocationID.y;
    if (x0 >= pc.extent.x || y >= pc.extent.y) {
        return;
    }
    uint x1 = min(x0 + SEGMENT, pc.extent.x);
    uint current = 0u;
    uint run = 0u;
    for (uint x = x0; x < x1; x++) {
        uint index = frame[y * pc.extent.x + x];
        if (index != current) {
            flush(current, run);
            current = index;
            run = 0u;
        }
        run++;
    }
    flush(current, run);
}
