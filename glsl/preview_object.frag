#version 450
// Preview: a mesh with object texels shows its lit colour, albedo × E, from the lit
// atlas (linear, bilinear; src/preview/objects.rs builds it).

layout(set = 0, binding = 2) uniform sampler2D lit_objects;

#include "preview_push.glsl"

layout(location = 0) in vec2 uv;
layout(location = 0) out vec4 color;

void main() {
    color = vec4(texture(lit_objects, uv).rgb, 1.0);
}
