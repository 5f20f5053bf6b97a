#version 450
// Light pass: terrain vertices in world space, projected by the orthographic light
// camera; the lightmap UV is the vertex's horizontal position over the terrain side.

layout(location = 0) in vec3 position;

#include "light_push.glsl"

layout(location = 0) out vec2 lightmap_uv;

void main() {
    gl_Position = pc.clip_from_world * vec4(position, 1.0);
    lightmap_uv = position.xz * pc.inv_size;
}
