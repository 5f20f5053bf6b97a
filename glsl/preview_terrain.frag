#version 450
// Preview: material (sRGB texture, repeated) × lightmap (linear, bilinear).

layout(set = 0, binding = 0) uniform sampler2D material;
layout(set = 0, binding = 1) uniform sampler2D lightmap;

#include "preview_push.glsl"

layout(location = 0) in vec2 uv;
layout(location = 0) out vec4 color;

void main() {
    vec3 m = texture(material, uv * pc.params.x).rgb;
    vec3 l = texture(lightmap, uv).rgb;
    color = vec4(m * l, 1.0);
}
