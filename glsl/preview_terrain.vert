#version 450
// Preview: terrain vertices in world space through the perspective camera; the
// texture coordinate is the vertex's horizontal position over the terrain side.

layout(location = 0) in vec3 position;

layout(push_constant) uniform Push {
    mat4 clip_from_world;
    vec4 params;     // x: material repetitions, y: 1 / S
    vec4 ambient;    // rgb: sum of the ambient lights
    vec4 sun_dir;    // xyz: toward the first sun
    vec4 sun_color;  // rgb: its colour (0 without a sun)
} pc;

layout(location = 0) out vec2 uv;

void main() {
    gl_Position = pc.clip_from_world * vec4(position, 1.0);
    uv = position.xz * pc.params.y;
}
