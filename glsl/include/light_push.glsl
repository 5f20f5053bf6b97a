// Light-pass push constants (terrain, occluders, meshes); the host's
// `gpu::push::LightPush` is this block, #[repr(C)], 68 bytes.
layout(push_constant) uniform Push {
    mat4 clip_from_world;
    float inv_size; // 1 / S
} pc;
