// Preview push constants (terrain and mesh, vertex and fragment); the host's
// `gpu::push::PreviewPush`, 128 bytes.
layout(push_constant) uniform Push {
    mat4 clip_from_world;
    vec4 params;     // x: material repetitions, y, z: 1 / SX, 1 / SZ
    vec4 ambient;    // rgb: sum of the ambient lights
    vec4 sun_dir;    // xyz: toward the first sun
    vec4 sun_color;  // rgb: its colour (0 without a sun)
} pc;
