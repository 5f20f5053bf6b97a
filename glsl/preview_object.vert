#version 450
// Preview: the meshes with object texels, world-space triangles, each vertex with its
// atlas UV over the atlas size.

layout(location = 0) in vec3 position;
layout(location = 1) in vec2 atlas_uv;

#include "preview_push.glsl"

layout(location = 0) out vec2 uv;

void main() {
    gl_Position = pc.clip_from_world * vec4(position, 1.0);
    uv = atlas_uv;
}
