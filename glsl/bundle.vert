#version 450
// Ray bundles (docs/bounces.md): every surface drawn from one parallel direction,
// terrain and meshes alike, as world positions with a second coordinate: the atlas
// texel coordinates of a mesh with texels, (−1, ·) for the terrain, (−2, ·) for a
// mesh that only blocks.

layout(location = 0) in vec3 position;
layout(location = 1) in vec2 atlas_uv;

#include "bundle_push.glsl"

layout(location = 0) out vec2 xz;
layout(location = 1) out vec2 uv;

void main() {
    gl_Position = pc.clip_from_world * vec4(position, 1.0);
    xz = position.xz;
    uv = atlas_uv;
}
