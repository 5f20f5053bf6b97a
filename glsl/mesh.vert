#version 450
// Mesh occluders: one mesh file's vertices in its own coordinates, drawn once per
// placement (instanced); the placement's local → world transform arrives per instance
// as the three rows of an affine 3×4 matrix.

layout(location = 0) in vec3 position;
layout(location = 1) in vec4 world_row0;
layout(location = 2) in vec4 world_row1;
layout(location = 3) in vec4 world_row2;

#include "light_push.glsl"

void main() {
    vec4 p = vec4(position, 1.0);
    vec3 world = vec3(dot(world_row0, p), dot(world_row1, p), dot(world_row2, p));
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
