// Light-pass push constants (terrain, occluders, meshes, objects); the host's
// `gpu::push::LightPush` is this block, #[repr(C)], 96 bytes.
layout(push_constant) uniform Push {
    mat4 clip_from_world;
    vec2 inv_size; // 1 / SX, 1 / SZ
    uvec4 atlas;   // objects: the first texel's index − 1 (the terrain's lumels), atlas W, H
} pc;
