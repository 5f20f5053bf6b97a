// Ray-bundle push constants (docs/bounces.md); the host's `gpu::push::BundlePush` is
// this block, #[repr(C)], 112 bytes.
layout(push_constant) uniform Push {
    mat4 clip_from_world;
    vec2 inv_size;   // 1 / SX, 1 / SZ
    vec2 pad;
    uvec4 grid;      // lightmap W, H, lumels W·H, framebuffer width
    uvec4 atlas;     // atlas W, H, node capacity, framebuffer height
} pc;
