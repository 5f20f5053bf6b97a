// Accumulate-shader push constants; the host's `gpu::push::AccumulatePush`, 24 bytes.
layout(push_constant) uniform Push {
    vec4 weight; // rgb: colour (· 2/K for a sky direction)
    uint lumels;
    uint width;  // lumels a row
} pc;
