#version 450
// Preview: a mesh file's vertices, once per placement (instanced, as in the bake).

layout(location = 0) in vec3 position;
layout(location = 1) in vec4 world_row0;
layout(location = 2) in vec4 world_row1;
layout(location = 3) in vec4 world_row2;

#include "preview_push.glsl"

layout(location = 0) out vec3 world;

void main() {
    vec4 p = vec4(position, 1.0);
    world = vec3(dot(world_row0, p), dot(world_row1, p), dot(world_row2, p));
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
