#version 450
// Preview: terrain vertices in world space through the perspective camera; the
// texture coordinate is the vertex's horizontal position over the terrain side.

layout(location = 0) in vec3 position;

#include "preview_push.glsl"

layout(location = 0) out vec2 uv;

void main() {
    gl_Position = pc.clip_from_world * vec4(position, 1.0);
    uv = position.xz * pc.params.yz;
}
