// Count-shader push constants; the host's `gpu::push::CountPush`, 12 bytes.
layout(push_constant) uniform Push {
    uvec2 extent;
    uint lumels;
} pc;
