// Accumulate-shader push constants; the host's `gpu::push::AccumulatePush`, 40 bytes.
layout(push_constant) uniform Push {
    vec4 weight; // rgb: colour (· 2/K for a sky direction)
    uint lumels;
    uint width;  // lumels a row
    uint first;  // the first lumel accumulated (a region's first row · width)
    uint count;  // lumels accumulated from first on
    uint reach;  // the widest neighbourhood radius a lumel without pixels borrows from
} pc;
