// Light-pass push constants (terrain, occluders, meshes); the host's
// `gpu::push::LightPush` is this block, #[repr(C)], 72 bytes.
layout(push_constant) uniform Push {
    mat4 clip_from_world;
    vec2 inv_size; // 1 / SX, 1 / SZ
} pc;
