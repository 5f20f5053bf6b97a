#version 450
// Object lightmaps (docs/objects.md): mesh triangles in world space, each vertex with
// its atlas coordinates in texels; the fragment shader turns them into the texel's
// index, as light.vert's lightmap UV becomes a lumel's.

layout(location = 0) in vec3 position;
layout(location = 1) in vec2 atlas_uv;

#include "light_push.glsl"

layout(location = 0) out vec2 uv;
layout(location = 1) flat out uvec3 atlas;

void main() {
    gl_Position = pc.clip_from_world * vec4(position, 1.0);
    uv = atlas_uv;
    atlas = pc.atlas.xyz;
}
