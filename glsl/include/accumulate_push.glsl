// Accumulate-shader push constants; the host's `gpu::push::AccumulatePush`, 44 bytes.
layout(push_constant) uniform Push {
    vec4 weight; // rgb: colour (· 2/K for a sky direction)
    uint lumels; // in the grid: the lightmap's, or the object atlas's
    uint width;  // lumels a row of it
    uint first;  // the first lumel accumulated (a region's first row · width)
    uint count;  // lumels accumulated from first on (the atlas: its texels facing the direction)
    uint reach;  // the widest neighbourhood radius a lumel without pixels borrows from
    uint base;   // the grid's first index (0, or the lightmap's lumels for the atlas)
    uint groups; // 1: a texel without pixels falls back to its chart's, then instance's
} pc;
