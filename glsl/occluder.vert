#version 450
// Occluder pass: like light.vert, without the lightmap UV the occluders do not use.

layout(location = 0) in vec3 position;

#include "light_push.glsl"

void main() {
    gl_Position = pc.clip_from_world * vec4(position, 1.0);
}
